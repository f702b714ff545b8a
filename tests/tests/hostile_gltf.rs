//! Hostile glTF, generated here (`lantern_tests::gltf_gen`; nothing large is
//! committed): files that claim huge buffers, alias one buffer from many
//! accessors, instance a many-primitive mesh from many nodes, nest 100,000
//! levels deep or loop, hold 65,536 lights, put an overflowing value in every
//! float field or NaN in binary data, or carry images that fail to decode.
//! Each gives a typed error or a clean load whose data is finite.
//!
//! Memory is bounded by construction (the importer's budgets, see
//! `lantern::gltf::LoadOptions`). To check it, each file is loaded in a fresh
//! child process (this test binary again, running `hostile_case_child`),
//! which reads the file, resets its peak resident memory
//! (`/proc/self/clear_refs`) and reports how far `VmHWM` rose above `VmRSS`
//! during the load; a fresh process has no freed memory to hide a peak in.
//! The peak must stay within 16 MiB + 16 × the file's size (plus the geometry
//! budget for the case that runs into it). Times are printed, not asserted.
//!
//! Meanwhile the parent keeps an app with `LanternPlugin` running: it loads
//! every file too, and its frames stay unchanged across all the failed loads.
//! The deep-chain propagation runs in a child as well, since a stack overflow
//! aborts the process.

use bevy_app::App;
use glam::Vec3;
use lantern::gltf::{self, GltfError, LoadOptions, SpawnOptions};
use lantern::prelude::*;
use lantern_tests::fuzz;
use lantern_tests::gltf_gen::*;
use serde_json::{Value, json};
use std::process::{Command, Output};
use std::time::Instant;

fn status_kib(field: &str) -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix(field))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0)
}

fn unlimited() -> LoadOptions {
    LoadOptions {
        max_depth: usize::MAX,
        ..LoadOptions::default()
    }
}

/// Run by the parent as a child process: loads `LANTERN_HOSTILE_FILE` and
/// prints `time_ms peak_kib outcome`, where the outcome is the error's
/// variant or `Ok` with the scene's counts. An `Ok` scene is spawned and,
/// within the default depth, run for a frame through the fuzz body's checks.
#[test]
fn hostile_case_child() {
    let Ok(path) = std::env::var("LANTERN_HOSTILE_FILE") else {
        return;
    };
    let options = match std::env::var("LANTERN_HOSTILE_DEPTH").ok().and_then(|d| d.parse().ok()) {
        Some(max_depth) => LoadOptions {
            max_depth,
            ..LoadOptions::default()
        },
        None => LoadOptions::default(),
    };
    let data = std::fs::read(&path).unwrap();
    let reset = std::fs::write("/proc/self/clear_refs", "5").is_ok();
    assert!(reset, "cannot reset VmHWM");
    let before = status_kib("VmRSS:");
    let start = Instant::now();
    let result = gltf::load_slice_with(&data, None, &options);
    let ms = start.elapsed().as_secs_f64() * 1e3;
    let peak = status_kib("VmHWM:").saturating_sub(before);
    let outcome = match &result {
        Ok(s) => format!(
            "Ok nodes={} objects={} lights={} textures={}",
            s.nodes.len(),
            s.objects.len(),
            s.lights.len(),
            s.textures.len()
        ),
        Err(e) => format!("{} {e}", variant(e)),
    };
    println!("HOSTILE {ms:.1} {peak} {outcome}");
    let Ok(scene) = result else { return };
    fuzz::check_scene(&scene);
    let mut app = App::new();
    app.add_plugins(LanternPlugin::headless(32, 18).without_renderer());
    let spawned = gltf::spawn_scene(app.world_mut(), &scene, &SpawnOptions::default());
    assert_eq!(spawned.nodes.len(), scene.nodes.len());
    // Past the default depth a frame would overflow bevy's propagation (see the last test).
    if options.max_depth <= gltf::DEFAULT_MAX_DEPTH {
        app.update();
        fuzz::check_frame(&app);
    }
}

fn variant(e: &GltfError) -> String {
    format!("{e:?}")
        .split(|c: char| !c.is_alphanumeric())
        .next()
        .unwrap()
        .to_string()
}

fn run_child(test: &str, env: &[(&str, String)]) -> Output {
    let mut cmd = Command::new(std::env::current_exe().unwrap());
    cmd.args(["--exact", test, "--nocapture", "--test-threads=1"]);
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().unwrap()
}

/// One hostile file and what it must give.
struct Case {
    name: &'static str,
    data: Vec<u8>,
    /// `Some(depth)`: load with this `max_depth`.
    depth: Option<usize>,
    /// The error variant, or "Ok" followed by the counts that must appear.
    expect: &'static str,
    /// Extra peak memory allowed beyond 16 MiB + 16 × the file's size.
    extra_mib: f64,
}

fn case(name: &'static str, data: Vec<u8>, expect: &'static str) -> Case {
    Case {
        name,
        data,
        depth: None,
        expect,
        extra_mib: 0.0,
    }
}

fn cases() -> Vec<Case> {
    let mut v = Vec::new();
    let mut d = triangle_doc();
    d["buffers"][0]["byteLength"] = json!(1u64 << 60);
    v.push(case(
        "buffer byteLength 2^60, 72 bytes present",
        bytes(&d),
        "BufferTooShort",
    ));
    let mut d = triangle_doc();
    d["buffers"][0] = json!({"byteLength": 1u64 << 40});
    d["bufferViews"][0]["byteLength"] = json!(1u64 << 40);
    v.push(case(
        "GLB: 72-byte BIN chunk, buffer claims 2^40",
        glb(&d, Some(&triangle_bytes())),
        "BufferTooShort",
    ));
    let mut d = triangle_doc();
    d["accessors"][0]["count"] = json!(1u64 << 40);
    v.push(case("accessor count 2^40", bytes(&d), "HugeCount"));
    let budget = (gltf::MAX_GEOMETRY_BASE + gltf::MAX_GEOMETRY_PER_BYTE * (1 << 20)) as f64 / (1 << 20) as f64;
    v.push(Case {
        extra_mib: budget,
        ..case(
            "500 meshes aliasing one 1 MiB buffer",
            aliased_accessors(500),
            "TooLarge",
        )
    });
    v.push(case(
        "4 meshes aliasing one 1 MiB buffer",
        aliased_accessors(4),
        "Ok nodes=4 objects=4",
    ));
    v.push(case(
        "1,000 primitives × 1,000 nodes",
        instanced_primitives(1000, 1000),
        "TooLarge",
    ));
    v.push(case("100,000-deep chain", chain(100_000), "TooDeep"));
    v.push(Case {
        depth: Some(usize::MAX),
        ..case(
            "100,000-deep chain, max_depth unlimited",
            chain(100_000),
            "Ok nodes=100000 objects=1",
        )
    });
    let mut d = triangle_doc();
    d["nodes"][0]["children"] = json!([0]);
    v.push(case("node 0 is its own child", bytes(&d), "InvalidNode"));
    let mut ring: Value = serde_json::from_slice(&chain(100_000)).unwrap();
    ring["nodes"][99_999]["children"] = json!([0]);
    v.push(Case {
        depth: Some(usize::MAX),
        ..case("100,000-node ring, max_depth unlimited", bytes(&ring), "InvalidNode")
    });
    v.push(case("100,000-node ring", bytes(&ring), "TooDeep"));
    v.push(case(
        "65,536 point lights",
        many_lights(65_536),
        "Ok nodes=65537 objects=1 lights=65536",
    ));
    v.push(case(
        "PNG header claims 16384 × 16384",
        bytes(&textured_doc(png_uri(&lying_png(16384, 16384)), 1)),
        "Image",
    ));
    v.push(case(
        "PNG header claims 4096 × 4096 (64 MiB), no data",
        bytes(&textured_doc(png_uri(&lying_png(4096, 4096)), 1)),
        "Image",
    ));
    let mut truncated = png_rgba(2, 2, [9; 4]);
    truncated.truncate(40);
    v.push(case(
        "truncated PNG",
        bytes(&textured_doc(png_uri(&truncated), 1)),
        "Image",
    ));
    let jpeg = format!("data:image/jpeg;base64,{}", b64(&[0xFF, 0xD8, 0xFF, 0x00, 1, 2, 3]));
    v.push(case(
        "JPEG mime type, random bytes",
        bytes(&textured_doc(jpeg, 1)),
        "Image",
    ));
    v.push(case(
        "1,000 textures of one 64 × 64 image",
        bytes(&textured_doc(png_uri(&png_rgba(64, 64, [200; 4])), 1000)),
        "Ok nodes=1 objects=1 lights=0 textures=1",
    ));
    v
}

/// A lit cube: the game that must keep running.
fn game() -> App {
    let mut app = App::new();
    app.add_plugins(LanternPlugin::headless(32, 18).without_renderer());
    let cube = app.world_mut().resource_mut::<Meshes>().add(Mesh::cube(1.0));
    let world = app.world_mut();
    world.spawn((cube, Transform::IDENTITY, PhongMaterial::default()));
    world.spawn((
        Camera::default(),
        Transform::from_xyz(0.0, 0.0, 5.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    world.spawn((PointLight::new(Vec3::ONE), Transform::from_xyz(1.0, 2.0, 2.0)));
    app.update();
    app
}

fn frame_summary(app: &App) -> (usize, usize, usize, usize) {
    let s = app.world().resource::<LightingStats>();
    let objects = app.world().resource::<lantern::DrawList>().objects.len();
    (s.lights_seen, s.lights_kept, s.cluster_light_pairs, objects)
}

#[test]
fn hostile_files_give_typed_errors_or_clean_loads_within_bounded_memory() {
    let dir = std::env::temp_dir().join(format!("lantern-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut app = game();
    let steady = frame_summary(&app);
    println!(
        "{:<48} {:>9} {:>10} {:>10}  outcome",
        "case", "file", "time", "peak mem"
    );
    for (i, c) in cases().iter().enumerate() {
        let path = dir.join(format!("{i}.bin"));
        std::fs::write(&path, &c.data).unwrap();
        let mut env = vec![("LANTERN_HOSTILE_FILE", path.display().to_string())];
        if let Some(d) = c.depth {
            env.push(("LANTERN_HOSTILE_DEPTH", d.to_string()));
        }
        let out = run_child("hostile_case_child", &env);
        let stdout = String::from_utf8_lossy(&out.stdout);
        let line = stdout
            .lines()
            .find_map(|l| l.split_once("HOSTILE ").map(|(_, r)| r))
            .unwrap_or_else(|| {
                panic!(
                    "{}: {:?}\n{stdout}\n{}",
                    c.name,
                    out.status,
                    String::from_utf8_lossy(&out.stderr)
                )
            });
        assert!(
            out.status.success(),
            "{}: {:?}\n{}",
            c.name,
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
        let mut parts = line.splitn(3, ' ');
        let ms: f64 = parts.next().unwrap().parse().unwrap();
        let peak_mib = parts.next().unwrap().parse::<f64>().unwrap() / 1024.0;
        let outcome = parts.next().unwrap();
        let file_mib = c.data.len() as f64 / (1 << 20) as f64;
        println!(
            "{:<48} {file_mib:>5.1} MiB {ms:>7.1} ms {peak_mib:>6.1} MiB  {outcome}",
            c.name
        );
        let mut want = c.expect.split(' ');
        assert!(outcome.starts_with(want.next().unwrap()), "{}: {outcome}", c.name);
        for count in want {
            assert!(
                outcome.split(' ').any(|w| w == count),
                "{}: {outcome} lacks {count}",
                c.name
            );
        }
        let bound = 16.0 + 16.0 * file_mib + c.extra_mib;
        assert!(
            peak_mib <= bound,
            "{}: peak +{peak_mib:.1} MiB > {bound:.1} MiB",
            c.name
        );
        // The game loads it too, and runs on.
        let _ = gltf::load_slice_with(&c.data, None, &LoadOptions::default());
        app.update();
        assert_eq!(frame_summary(&app), steady, "{}: the game's frame changed", c.name);
        std::fs::remove_file(&path).unwrap();
    }
    std::fs::remove_dir(&dir).unwrap();
    many_lights_in_the_game(&mut app);
}

/// A successful hostile load, spawned into the running game.
fn many_lights_in_the_game(app: &mut App) {
    let n = 65_536;
    let scene = gltf::load_slice(&many_lights(n), None).unwrap();
    let options = SpawnOptions {
        ev100: None,
        camera: None,
        ..SpawnOptions::default()
    };
    let start = Instant::now();
    gltf::spawn_scene(app.world_mut(), &scene, &options);
    app.update();
    println!(
        "65,536 lights spawned into the game, first frame: {:.1} ms",
        start.elapsed().as_secs_f64() * 1e3
    );
    let stats = *app.world().resource::<LightingStats>();
    assert_eq!((stats.lights_seen, stats.lights_invalid), (n + 1, 0), "{stats:?}");
    assert!(stats.lights_visible > 1024, "{stats:?}");
    assert_eq!(stats.lights_kept, 1024, "{stats:?}");
    assert_eq!(stats.lights_dropped, stats.lights_visible - 1024, "{stats:?}");
    fuzz::check_frame(app);
}

/// Every float field of a light, material, camera and node, one at a time,
/// set to 1e39 (which becomes +∞ as f32) and to −1e39: a typed error or a
/// clean, finite load. `NaN` itself is not JSON; NaN in binary positions is
/// an error.
#[test]
fn every_float_field_overflowing_gives_an_error_or_a_finite_scene() {
    let mut base = triangle_doc();
    base["extensionsUsed"] = json!(["KHR_lights_punctual", "KHR_materials_specular"]);
    base["extensions"] = json!({"KHR_lights_punctual": {"lights": [
        {"type": "spot", "color": [1, 1, 1], "intensity": 2, "range": 4, "spot": {"innerConeAngle": 0.1, "outerConeAngle": 0.5}}
    ]}});
    base["materials"] = json!([{"pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0.5, "roughnessFactor": 0.5},
        "extensions": {"KHR_materials_specular": {"specularFactor": 1, "specularColorFactor": [1, 1, 1]}}}]);
    base["meshes"][0]["primitives"][0]["material"] = json!(0);
    base["cameras"] =
        json!([{"type": "perspective", "perspective": {"yfov": 1, "znear": 0.1, "zfar": 100, "aspectRatio": 1.5}}]);
    base["nodes"] = json!([
        {"mesh": 0, "translation": [0, 0, 0], "rotation": [0, 0, 0, 1], "scale": [1, 1, 1]},
        {"camera": 0, "matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,5,1]},
        {"translation": [0, 3, 0], "extensions": {"KHR_lights_punctual": {"light": 0}}}
    ]);
    base["scenes"][0]["nodes"] = json!([0, 1, 2]);
    assert!(gltf::load_slice(&bytes(&base), None).is_ok(), "the base file loads");
    let mut paths = Vec::new();
    collect_numbers(&base, String::new(), &mut paths);
    assert!(paths.len() >= 50, "{} float fields", paths.len());
    let start = Instant::now();
    let (mut errors, mut loads) = (0, 0);
    for path in &paths {
        for value in [1e39, -1e39] {
            let mut d = base.clone();
            *d.pointer_mut(path).unwrap() = json!(value);
            let data = bytes(&d);
            match gltf::load_slice(&data, None) {
                Ok(scene) => {
                    fuzz::check_scene(&scene);
                    loads += 1;
                }
                Err(_) => errors += 1,
            }
            // Both modes, spawned and run for a frame when it loads.
            let _ = fuzz::gltf_import(&data, None, None);
        }
    }
    println!(
        "{} float fields × ±1e39: {errors} typed errors, {loads} finite loads, {:.0} ms",
        paths.len(),
        start.elapsed().as_secs_f64() * 1e3
    );
    let text = String::from_utf8(bytes(&base)).unwrap();
    let nan = text.replace("\"intensity\":2", "\"intensity\":NaN");
    assert_ne!(nan, text);
    assert!(matches!(
        gltf::load_slice(nan.as_bytes(), None),
        Err(GltfError::Json(_))
    ));
    let mut bin = triangle_bytes();
    bin[..4].copy_from_slice(&f32::NAN.to_le_bytes());
    let mut d = triangle_doc();
    d["buffers"][0]["uri"] = json!(data_uri(&bin));
    assert!(matches!(
        gltf::load_slice(&bytes(&d), None),
        Err(GltfError::BadPrimitive { .. })
    ));
}

/// Run as a child process: loads a chain of `LANTERN_DEEP_CHAIN` nodes,
/// spawns it and runs one frame (transform propagation) on a thread with a
/// 2 MiB stack, the Rust default for spawned threads.
#[test]
fn deep_chain_child() {
    let Some(depth) = std::env::var("LANTERN_DEEP_CHAIN")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    else {
        return;
    };
    let scene = gltf::load_slice_with(&chain(depth), None, &unlimited()).unwrap();
    let t = std::thread::Builder::new().stack_size(2 << 20).spawn(move || {
        let mut app = App::new();
        app.add_plugins(LanternPlugin::headless(32, 18).without_renderer());
        gltf::spawn_scene(app.world_mut(), &scene, &SpawnOptions::default());
        app.update();
        println!("propagated {depth} levels");
    });
    t.unwrap().join().unwrap();
}

/// A chain that overflows the 2 MiB stack in this build: debug frames are
/// about three times the size of release ones.
const OVERFLOW_DEPTH: usize = if cfg!(debug_assertions) { 8_000 } else { 32_000 };

/// Why `LoadOptions::max_depth` exists: `bevy_transform` propagates
/// recursively, one call per level (and marks a freshly spawned chain dirty in
/// quadratic time), so a deep chain overflows a 2 MiB stack: on this machine
/// at about 5,650 levels in a debug build (about 370 bytes a level) and
/// between 16,000 and 20,000 in a release build, whose frames are smaller.
/// The default limit (256) propagates fine, and so does 16× it; 8,000 levels
/// abort in a debug build, 32,000 in a release one ([`OVERFLOW_DEPTH`]). (The
/// importer and `spawn_scene` themselves handle 100,000 levels: see the cases
/// above.)
#[test]
fn bevy_propagation_overflows_on_a_deep_chain_but_not_at_the_limit() {
    for depth in [gltf::DEFAULT_MAX_DEPTH, 16 * gltf::DEFAULT_MAX_DEPTH] {
        let out = run_child("deep_chain_child", &[("LANTERN_DEEP_CHAIN", depth.to_string())]);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success() && stdout.contains(&format!("propagated {depth} levels")),
            "{depth}: {:?}\n{stdout}\n{}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let out = run_child(
        "deep_chain_child",
        &[("LANTERN_DEEP_CHAIN", OVERFLOW_DEPTH.to_string())],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "{OVERFLOW_DEPTH} levels propagated without overflowing"
    );
    assert!(stderr.contains("has overflowed its stack"), "{stderr}");
    println!("{OVERFLOW_DEPTH} levels: {:?}, the stack overflowed", out.status);
}
