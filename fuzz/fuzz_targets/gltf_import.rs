//! Fuzzes the glTF importer: any bytes (JSON or GLB) must give a scene or a
//! `GltfError`, never a panic, and memory must follow the input's size.
//! Seed corpus: `tests/corpus/gltf/` (relative URIs resolve there).
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/corpus/gltf");
    if let Ok(scene) = lantern::gltf::load_slice(data, Some(&base)) {
        // Exercise what a game does next with a loaded scene.
        let _ = scene.bounds();
        let _ = scene.framing_camera(16.0 / 9.0);
    }
});
