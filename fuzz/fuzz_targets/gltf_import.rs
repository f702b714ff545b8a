//! Fuzzes the glTF importer: any bytes (JSON or GLB) must give a scene or a
//! `GltfError` in both lenient and strict mode, never a panic; a loaded scene
//! is spawned and run for a frame, and what the GPU would read must be finite.
//! Memory follows the input's size (libFuzzer's `-rss_limit_mb` and
//! `-malloc_limit_mb` catch a file that asks for more). The body is
//! `lantern_tests::fuzz::gltf_import`. Seed corpus: `tests/corpus/gltf/`
//! (relative URIs resolve there).
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/corpus/gltf");
    let _loaded = lantern_tests::fuzz::gltf_import(data, Some(&base), None);
});
