//! The Blender exports in `tests/assets/`: imported lights checked
//! against the file's own JSON, rendered on the GPU, every pixel compared with
//! the f64 reference through the AOVs (the textured floor through the albedo
//! AOV), no NaN, and each light's contribution visible.

use bevy_app::App;
use glam::{Quat, Vec3};
use lantern::gltf::{self, GltfScene, LightKind, SpawnOptions};
use lantern::prelude::*;
use lantern_tests::*;
use serde_json::Value;
use std::path::PathBuf;

const W: u32 = 320;
const H: u32 = 180;

fn asset(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets").join(name)
}

/// The JSON of a .gltf or .glb, read independently of the importer.
fn json_of(name: &str) -> Value {
    let bytes = std::fs::read(asset(name)).expect("asset exists");
    let text = if bytes.starts_with(b"glTF") {
        let len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
        assert_eq!(&bytes[16..20], b"JSON");
        bytes[20..20 + len].to_vec()
    } else {
        bytes
    };
    serde_json::from_slice(&text).expect("valid JSON")
}

fn f(v: &Value) -> f32 {
    v.as_f64().expect("number") as f32
}

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() <= 1e-5 * a.abs().max(b.abs()).max(1.0)
}

/// Checks every imported light against the file: kind, colour × intensity, range,
/// cone angles (with the spec defaults), position and −Z direction of its node.
fn check_lights_against_json(scene: &GltfScene, json: &Value) -> usize {
    let lights = json["extensions"]["KHR_lights_punctual"]["lights"]
        .as_array()
        .expect("lights");
    let nodes = json["nodes"].as_array().unwrap();
    let light_nodes: Vec<(usize, &Value)> = nodes
        .iter()
        .enumerate()
        .filter(|(_, n)| n["extensions"]["KHR_lights_punctual"]["light"].is_u64())
        .collect();
    assert_eq!(scene.lights.len(), light_nodes.len(), "one light per light node");
    for (node_index, node) in light_nodes {
        let li = node["extensions"]["KHR_lights_punctual"]["light"].as_u64().unwrap() as usize;
        let j = &lights[li];
        let l = scene
            .lights
            .iter()
            .find(|l| l.node == node_index)
            .expect("light of node");
        assert_eq!(l.light, li);
        assert_eq!(l.name.as_deref(), j["name"].as_str());
        let color = j["color"]
            .as_array()
            .map_or(Vec3::ONE, |c| Vec3::new(f(&c[0]), f(&c[1]), f(&c[2])));
        let want = color * j["intensity"].as_f64().map_or(1.0, |v| v as f32);
        let range = j["range"].as_f64().map(|r| r as f32);
        let (diffuse, specular, got_range) = match (&l.kind, j["type"].as_str().unwrap()) {
            (LightKind::Point(p), "point") => (p.diffuse, p.specular, p.range),
            (LightKind::Directional(d), "directional") => (d.diffuse, d.specular, None),
            (LightKind::Spot(s), "spot") => {
                let inner = j["spot"]["innerConeAngle"].as_f64().map_or(0.0, |v| v as f32);
                let outer = j["spot"]["outerConeAngle"]
                    .as_f64()
                    .map_or(std::f32::consts::FRAC_PI_4, |v| v as f32);
                assert!(
                    close(s.inner_angle, inner) && close(s.outer_angle, outer),
                    "light {li}: {s:?}"
                );
                (s.diffuse, s.specular, s.range)
            }
            (k, t) => panic!("light {li}: imported {k:?}, file says {t}"),
        };
        for k in 0..3 {
            assert!(
                close(diffuse[k], want[k]) && close(specular[k], want[k]),
                "light {li}: {diffuse} vs {want}"
            );
        }
        assert_eq!(got_range, range, "light {li} range");
        // All light nodes in these files are roots: world = local.
        let t = node["translation"]
            .as_array()
            .map_or(Vec3::ZERO, |v| Vec3::new(f(&v[0]), f(&v[1]), f(&v[2])));
        let r = node["rotation"].as_array().map_or(Quat::IDENTITY, |v| {
            Quat::from_xyzw(f(&v[0]), f(&v[1]), f(&v[2]), f(&v[3]))
        });
        assert!((l.transform.translation - t).length() < 1e-5, "light {li} position");
        let want_dir = (r * Vec3::NEG_Z).normalize();
        assert!(
            (*l.transform.forward() - want_dir).length() < 1e-5,
            "light {li} direction"
        );
        assert_eq!(l.transform.scale, Vec3::ONE);
    }
    lights.len()
}

fn spawn(ctx: &lantern::GpuContext, scene: &GltfScene, skip_light: Option<usize>, mode: ShadingMode) -> App {
    let mut app = app(ctx, W, H);
    app.world_mut().resource_mut::<LightingSettings>().shading = mode;
    let spawned = gltf::spawn_scene(app.world_mut(), scene, &SpawnOptions::default());
    assert!(spawned.camera.is_some() && !spawned.framing_camera, "the file's camera");
    if let Some(i) = skip_light {
        app.world_mut().despawn(spawned.lights[i]);
    }
    app
}

/// Imports, checks the lights, renders per pixel against the reference, checks
/// each light shows, and renders per vertex. Returns the reference report.
fn check_asset(name: &str, textured_objects: usize) -> Option<ErrorReport> {
    let scene = gltf::load(asset(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    let json = json_of(name);
    let n_lights = check_lights_against_json(&scene, &json);
    assert_eq!(scene.cameras.len(), json["cameras"].as_array().unwrap().len());
    let cam = &json["cameras"][0]["perspective"];
    assert!(close(scene.cameras[0].camera.fov_y, f(&cam["yfov"])));
    assert!(close(scene.cameras[0].camera.near, f(&cam["znear"])));
    assert_eq!(scene.objects.len(), json["meshes"].as_array().unwrap().len());
    assert_eq!(
        scene.objects.iter().filter(|o| o.texture.is_some()).count(),
        textured_objects
    );
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);

    let ctx = gpu()?;
    let mut full = spawn(&ctx, &scene, None, ShadingMode::PerPixel);
    let img = render(&mut full);
    let stem = name.split('.').next().unwrap();
    img.save_png(image_dir().join(format!("gltf-{stem}.png"))).unwrap();
    assert_eq!(img.non_finite_count(), 0, "{name}: NaN/Inf pixels");
    let stats = *full.world().resource::<LightingStats>();
    assert_eq!(stats.lights_invalid, 0, "{stats:?}");
    assert_eq!(stats.lights_kept, n_lights, "{stats:?}");
    let report = compare_with_reference(&mut full, &img);
    report.assert_within_target(&format!("{name} per-pixel vs f64 reference"));
    // BLENDER_EV100 gives a readable image: few clipped pixels, and the lit
    // areas (the brightest 5% of pixels) well above black.
    let covered = covered_colors(&img);
    let mut peak: Vec<f32> = covered.iter().map(|c| c[0].max(c[1]).max(c[2])).collect();
    peak.sort_by(f32::total_cmp);
    let p95 = peak[peak.len() * 95 / 100];
    let clipped = peak.iter().filter(|&&v| v > 1.0).count();
    println!(
        "{name}: {} covered px, 95th percentile {p95:.3}, {:.2}% with a channel over 1.0",
        covered.len(),
        100.0 * clipped as f64 / covered.len() as f64
    );
    assert!(
        clipped * 20 < covered.len(),
        "{name}: more than 5% of pixels clip at BLENDER_EV100"
    );
    assert!(p95 > 0.2, "{name}: too dark at BLENDER_EV100 (95th percentile {p95})");

    // Each light visibly contributes: removing it changes the 8-bit image.
    let base8 = img.to_srgb8();
    for i in 0..scene.lights.len() {
        let mut without = spawn(&ctx, &scene, Some(i), ShadingMode::PerPixel);
        let other = render(&mut without);
        let other8 = other.to_srgb8();
        let changed = base8
            .pixels()
            .zip(other8.pixels())
            .filter(|(a, b)| a.0.iter().zip(b.0.iter()).any(|(x, y)| x.abs_diff(*y) >= 3))
            .count();
        println!(
            "{name}: without light {i} ({:?}): {changed} px change by >= 3/255",
            scene.lights[i].name
        );
        assert!(changed >= 50, "{name}: light {i} is not visible ({changed} px change)");
        compare_with_reference(&mut without, &other).assert_within_target(&format!("{name} without light {i}"));
    }

    // Per-vertex (textures sampled per fragment): finite. Its mean is reported, not
    // bounded: the lamp room's floor is one quad, so Gouraud misses the bulb's pool.
    let mut pv = spawn(&ctx, &scene, None, ShadingMode::PerVertex);
    let vimg = render(&mut pv);
    vimg.save_png(image_dir().join(format!("gltf-{stem}-per-vertex.png")))
        .unwrap();
    assert_eq!(vimg.non_finite_count(), 0);
    let mean = |im: &lantern::FrameImage| {
        covered_colors(im)
            .iter()
            .map(|c| (c[0] + c[1] + c[2]) as f64)
            .sum::<f64>()
            / covered.len() as f64
    };
    let (mp, mv) = (mean(&img), mean(&vimg));
    println!("{name}: mean colour per-pixel {mp:.4}, per-vertex {mv:.4}");
    assert!(mv > 0.0, "per-vertex image is black");
    Some(report)
}

#[test]
fn lamp_room_glb_imports_and_renders_against_the_reference() {
    if let Some(r) = check_asset("lamp-room.glb", 1) {
        r.print("lamp-room.glb final");
    }
}

#[test]
fn spot_gallery_gltf_imports_and_renders_against_the_reference() {
    if let Some(r) = check_asset("spot-gallery.gltf", 0) {
        r.print("spot-gallery.gltf final");
    }
    // spot0 is the Blender hard edge: inner == outer, accepted as is.
    let scene = gltf::load(asset("spot-gallery.gltf")).unwrap();
    let spot0 = scene
        .lights
        .iter()
        .find(|l| l.name.as_deref() == Some("spot0"))
        .unwrap();
    let LightKind::Spot(s) = spot0.kind else {
        panic!("spot0 is a spot")
    };
    assert_eq!(s.inner_angle, s.outer_angle);
}

#[test]
fn the_textured_floor_samples_its_checker() {
    // The lamp room's floor texture (a 2x2 checker with markers) must reach the
    // pixels: the albedo AOV on the floor takes several distinct values, none on the rest.
    let Some(ctx) = gpu() else { return };
    let scene = gltf::load(asset("lamp-room.glb")).unwrap();
    assert_eq!(scene.textures.len(), 1);
    assert_eq!((scene.textures[0].width(), scene.textures[0].height()), (64, 64));
    let mut app = spawn(&ctx, &scene, None, ShadingMode::PerPixel);
    let img = render(&mut app);
    let world = app.world();
    let draws = world.resource::<lantern::DrawList>();
    let floors: Vec<usize> = (0..draws.entities.len())
        .filter(|&i| world.get::<lantern::BaseColorTexture>(draws.entities[i]).is_some())
        .collect();
    assert_eq!(floors.len(), 1);
    let floor = floors[0] as f32 + 1.0;
    let mut floor_albedo = std::collections::BTreeSet::new();
    for (p, a) in img.position.iter().zip(&img.albedo) {
        if p[3] == floor {
            floor_albedo.insert((a[0] * 50.0) as i32);
        } else if p[3] > 0.5 {
            assert_eq!(&a[..3], &[1.0, 1.0, 1.0], "untextured draws sample exactly white");
        }
    }
    println!("floor albedo levels (x50): {floor_albedo:?}");
    assert!(floor_albedo.len() >= 3, "{floor_albedo:?}");
}
