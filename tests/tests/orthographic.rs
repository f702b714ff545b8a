//! Orthographic cameras end to end on the GPU (the CPU cluster layout is
//! tested in `orthographic_clusters.rs`).
//!
//! On lavapipe: top-down and isometric views of every light kind against
//! the f64 reference through the AOVs (with `V = −forward`), a glossy plane
//! whose colour must be uniform because `V` is constant, clustered equal to
//! brute force bit for bit, spot lights and their footprints, and a glTF file
//! with an orthographic camera.

use glam::{Vec3, Vec4Swizzles};
use lantern::gltf::{self, SpawnOptions};
use lantern::prelude::*;
use lantern::{FrameImage, PackedLights};
use lantern_tests::*;

const W: u32 = 192;
const H: u32 = 128;

/// Straight down from 20 above the origin, screen-up = −Z: world (x, z) is on screen at (x, −z).
fn top_down(half_height: f32) -> (Camera, Transform) {
    (
        Camera::orthographic(half_height, 0.0, 40.0),
        Transform::from_xyz(0.0, 20.0, 0.0).looking_at(Vec3::ZERO, Vec3::NEG_Z),
    )
}

/// A true isometric view from azimuth `quarter · 90° + 45°`, 35.26° above the horizon.
fn isometric(quarter: u32, half_height: f32) -> (Camera, Transform) {
    let a = std::f32::consts::FRAC_PI_4 + quarter as f32 * std::f32::consts::FRAC_PI_2;
    let dir = Vec3::new(a.cos(), std::f32::consts::FRAC_1_SQRT_2, a.sin()).normalize();
    (
        Camera::orthographic(half_height, 0.0, 80.0),
        Transform::from_translation(dir * 30.0).looking_at(Vec3::ZERO, Vec3::Y),
    )
}

fn place(app: &mut bevy_app::App, (cam, t): (Camera, Transform)) {
    set_camera(app, cam, t);
}

#[test]
fn top_down_showcase_matches_the_reference() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, W, H);
    showcase(&mut app, Vec3::ZERO);
    place(&mut app, top_down(8.0));
    let img = render(&mut app);
    img.save_png(image_dir().join("ortho_top_down.png")).unwrap();
    let stats = *app.world().resource::<LightingStats>();
    assert_eq!((stats.lights_invalid, stats.lights_kept), (0, 6), "{stats:?}");
    compare_with_reference(&mut app, &img).assert_within_target("orthographic top-down showcase");
    // The 14 × 14 floor fills 14 / 16 of the height and 14 / 24 of the width, at every depth alike.
    let covered = |x: u32, y: u32| img.position[(y * W + x) as usize][3] > 0.5;
    assert!(covered(W / 2, 10) && covered(W / 2, H - 10) && covered(45, H / 2) && covered(W - 45, H / 2));
    assert!(!covered(W / 2, 6) && !covered(W / 2, H - 6) && !covered(38, H / 2) && !covered(W - 38, H / 2));
}

#[test]
fn far_from_the_origin_with_camera_relative_positions() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, W, H);
    let offset = Vec3::new(1e5, 0.0, -1e5);
    showcase(&mut app, offset);
    let (cam, t) = isometric(2, 7.0);
    place(&mut app, (cam, t.with_translation(t.translation + offset)));
    let img = render(&mut app);
    compare_with_reference(&mut app, &img).assert_within_target("isometric at 1e5");
}

#[test]
fn isometric_views_match_the_reference() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, W, H);
    showcase(&mut app, Vec3::ZERO);
    let mut worst = ErrorReport::default();
    for quarter in 0..4 {
        place(&mut app, isometric(quarter, 7.0));
        let img = render(&mut app);
        if quarter == 0 {
            img.save_png(image_dir().join("ortho_isometric.png")).unwrap();
        }
        let r = compare_with_reference(&mut app, &img);
        r.assert_within_target(&format!("isometric view {quarter}"));
        if r.max_rel >= worst.max_rel {
            worst = r;
        }
    }
    worst.print("isometric worst view");
}

/// A glossy plane under one directional light: with `V` constant, every pixel
/// of it has the same colour, the closed form; a perspective view of the same
/// plane does not (the test can tell the two apart).
#[test]
fn a_constant_view_vector_makes_a_lit_plane_uniform() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, W, H);
    app.insert_resource(AmbientLight {
        color: Vec3::splat(0.1),
    });
    let m = PhongMaterial::glossy(Vec3::new(0.6, 0.5, 0.4), 0.8, 8.0);
    spawn_mesh(&mut app, Mesh::plane(40.0, 4), Transform::IDENTITY, m);
    let to_light = Vec3::new(0.3, 1.0, 0.2).normalize();
    app.world_mut().spawn((
        DirectionalLight::new(Vec3::splat(0.9)),
        Transform::IDENTITY.looking_to(-to_light, Vec3::Y),
    ));
    let spread = |img: &FrameImage| {
        let c = covered_colors(img);
        assert_eq!(c.len(), img.len(), "the plane fills the view");
        let (lo, hi) = c
            .iter()
            .fold((f32::MAX, f32::MIN), |(lo, hi), p| (lo.min(p[0]), hi.max(p[0])));
        (lo, hi, c[c.len() / 2])
    };
    place(&mut app, top_down(5.0));
    let img = render(&mut app);
    compare_with_reference(&mut app, &img).assert_within_target("uniform plane");
    let (lo, hi, mid) = spread(&img);
    // N = V = +Y: N·L = R·V = to_light.y.
    let ndl = to_light.y;
    let want = m.k_a * 0.1 + (m.k_d * ndl + m.k_s * ndl.powf(8.0)) * 0.9;
    println!("orthographic plane: red in [{lo}, {hi}], want {}", want.x);
    assert!(hi - lo <= 1e-6 * hi, "orthographic: red varies in [{lo}, {hi}]");
    assert!(
        (Vec3::from_slice(&mid[..3]) - want).abs().max_element() <= 1e-5,
        "{mid:?} vs {want}"
    );
    set_camera(
        &mut app,
        Camera::perspective(1.2, 0.1, 40.0),
        Transform::from_xyz(0.0, 5.0, 0.0).looking_at(Vec3::ZERO, Vec3::NEG_Z),
    );
    let (plo, phi, _) = spread(&render(&mut app));
    println!("perspective plane: red in [{plo}, {phi}]");
    assert!(phi - plo > 0.05, "a perspective view varies V and the highlight");
}

/// A floor with spheres, 150 small ranged point lights, ranged spots and a
/// directional light. Only ranged lights: a light not listed for a cluster
/// then contributes exactly 0 there, so clustered and brute force agree bit for bit.
fn ranged_field(app: &mut bevy_app::App) {
    app.insert_resource(AmbientLight {
        color: Vec3::splat(0.05),
    });
    spawn_mesh(
        app,
        Mesh::plane(16.0, 32),
        Transform::IDENTITY,
        PhongMaterial::glossy(Vec3::splat(0.7), 0.3, 16.0),
    );
    for i in 0..5 {
        let x = -4.0 + 2.0 * i as f32;
        let m = PhongMaterial::glossy(Vec3::new(0.9 - 0.15 * i as f32, 0.4, 0.3 + 0.1 * i as f32), 0.6, 32.0);
        spawn_mesh(app, Mesh::uv_sphere(0.6, 32, 16), Transform::from_xyz(x, 0.6, 1.0), m);
    }
    let w = app.world_mut();
    for i in 0..150 {
        let (x, z) = ((i % 15) as f32 - 7.0, (i / 15) as f32 - 4.5);
        let color = Vec3::new(0.2 + 0.1 * (i % 3) as f32, 0.3, 0.2 + 0.1 * (i % 5) as f32);
        w.spawn((PointLight::new(color).with_range(1.3), Transform::from_xyz(x, 0.3, z)));
    }
    for (i, (x, z, inner, outer)) in [
        (-5.0, -3.0, 0.2, 0.4),
        (0.0, -3.0, 0.35, 0.35),
        (5.0, -3.0, 0.8, std::f32::consts::FRAC_PI_2),
    ]
    .into_iter()
    .enumerate()
    {
        w.spawn((
            SpotLight::new(Vec3::new(1.5, 1.0 + i as f32 * 0.5, 0.8))
                .with_angles(inner, outer)
                .with_range(7.0),
            Transform::from_xyz(x, 4.0, z).looking_at(Vec3::new(x + 0.5, 0.0, z + 1.0), Vec3::Y),
        ));
    }
    w.spawn((
        DirectionalLight::new(Vec3::splat(0.2)),
        Transform::IDENTITY.looking_to(Vec3::new(-0.4, -1.0, -0.3), Vec3::Y),
    ));
}

#[test]
fn clustered_equals_brute_force_bit_for_bit() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, W, H);
    ranged_field(&mut app);
    let tilted = (
        Camera::orthographic(6.0, 0.0, 60.0),
        Transform::from_xyz(3.0, 12.0, 14.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
    for (name, view) in [
        ("top-down", top_down(7.0)),
        ("isometric", isometric(1, 7.0)),
        ("tilted", tilted),
    ] {
        place(&mut app, view);
        app.world_mut().resource_mut::<LightingSettings>().grid = ClusterGrid::default();
        let clustered = render(&mut app);
        let stats = *app.world().resource::<LightingStats>();
        let mean = app
            .world()
            .resource::<PackedLights>()
            .mean_lights_per_fragment(&clustered)
            .unwrap();
        check_lists_cover_reaching_lights(&mut app, &clustered);
        app.world_mut().resource_mut::<LightingSettings>().grid = ClusterGrid::BRUTE_FORCE;
        let brute = render(&mut app);
        let differing = clustered
            .color
            .iter()
            .zip(&brute.color)
            .filter(|(a, b)| a.map(f32::to_bits) != b.map(f32::to_bits))
            .count();
        println!(
            "{name}: {differing} of {} pixels differ from brute force; {} lights kept, {} pairs, max {} per \
             cluster, {mean:.2} lights per fragment",
            clustered.len(),
            stats.lights_kept,
            stats.cluster_light_pairs,
            stats.max_lights_per_cluster
        );
        if name == "tilted" {
            clustered
                .save_png(image_dir().join("ortho_clustered_field.png"))
                .unwrap();
        }
        assert!(stats.lights_kept > 50, "{name}: {stats:?}");
        assert_eq!(differing, 0, "{name}: clustered differs from brute force");
        assert!(
            mean < stats.lights_kept as f64 / 4.0,
            "{name}: clustering must cut the per-fragment count"
        );
        compare_with_reference(&mut app, &clustered).assert_within_target(&format!("orthographic field, {name}"));
    }
}

/// Every covered pixel's cluster (as the CPU mirrors the shader's lookup, linear slices
/// included) lists at least the lights that reach it.
fn check_lists_cover_reaching_lights(app: &mut bevy_app::App, img: &FrameImage) {
    let (lights, _) = reference_lights(app);
    let packed = app.world().resource::<PackedLights>();
    for (k, pos) in img.position.iter().enumerate() {
        if pos[3] < 0.5 {
            continue;
        }
        let p = glam::Vec4::from(*pos).xyz();
        let n = glam::Vec4::from(img.normal[k]).xyz().as_dvec3();
        let reaching = lights
            .iter()
            .filter(|l| lantern::reference::incidence(l, p.as_dvec3(), n).1 > 0.0)
            .count();
        let evaluated =
            packed.lights_evaluated_at(k as u32 % img.width, k as u32 / img.width, p, img.width, img.height);
        assert!(
            evaluated >= reaching,
            "pixel {k}: {evaluated} evaluated < {reaching} reaching"
        );
    }
}

#[test]
fn spot_lights_under_orthographic() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, W, H);
    app.insert_resource(AmbientLight {
        color: Vec3::splat(0.1),
    });
    let floor = PhongMaterial::glossy(Vec3::splat(0.8), 0.4, 24.0);
    spawn_mesh(&mut app, Mesh::plane(20.0, 40), Transform::IDENTITY, floor);
    spawn_mesh(
        &mut app,
        Mesh::cube(1.0),
        Transform::from_xyz(0.0, 0.5, 3.0),
        PhongMaterial::glossy(Vec3::new(0.3, 0.6, 0.9), 0.5, 64.0),
    );
    // Straight down from 3 above: (x, z, inner, outer): soft, hard-edged (θ == φ), and φ = π/2.
    let spots = [
        (-5.0f32, -1.0f32, 0.15f32, 0.35f32),
        (0.0, -1.0, 0.3, 0.3),
        (5.0, -1.0, 0.6, std::f32::consts::FRAC_PI_2),
    ];
    for &(x, z, inner, outer) in &spots {
        app.world_mut().spawn((
            SpotLight::new(Vec3::new(3.0, 2.5, 2.0))
                .with_angles(inner, outer)
                .with_range(if outer > 1.0 { 3.5 } else { 8.0 }),
            Transform::from_xyz(x, 3.0, z).looking_to(Vec3::NEG_Y, Vec3::Z),
        ));
    }
    // A tilted spot lighting the cube from the front (its range ends before the footprints checked below).
    app.world_mut().spawn((
        SpotLight::new(Vec3::splat(2.0)).with_angles(0.2, 0.5).with_range(5.0),
        Transform::from_xyz(0.0, 4.0, 6.0).looking_at(Vec3::new(0.0, 0.5, 3.0), Vec3::Y),
    ));
    let (half_h, aspect) = (8.0, W as f32 / H as f32);
    place(&mut app, top_down(half_h));
    let img = render(&mut app);
    img.save_png(image_dir().join("ortho_spots.png")).unwrap();
    compare_with_reference(&mut app, &img).assert_within_target("orthographic spots, top-down");
    // Footprints: world (x, z) is at pixel ((x / w + 1) / 2 · W, (z / h + 1) / 2 · H).
    let pixel = |x: f32, z: f32| {
        let px = ((x / (half_h * aspect) + 1.0) * 0.5 * W as f32) as u32;
        let py = ((z / half_h + 1.0) * 0.5 * H as f32) as u32;
        Vec3::from_slice(&img.color[(py * W + px) as usize][..3])
    };
    let ambient_only = floor.k_a * 0.1;
    for &(x, z, _, outer) in &spots[..2] {
        let lit = pixel(x, z);
        // Just outside the outer cone on the floor (radius 3 tan φ), towards the gap between spots.
        let dark = pixel(x + 3.0 * outer.tan() * 1.15 + 0.1, z);
        println!("spot at x {x}: centre {lit}, outside the cone {dark}");
        assert!(lit.x > 0.3, "spot at x {x}: its centre is lit ({lit})");
        assert!(
            (dark - ambient_only).abs().max_element() < 1e-6,
            "spot at x {x}: beyond φ only ambient ({dark})"
        );
    }
    place(&mut app, isometric(3, 8.0));
    let img = render(&mut app);
    compare_with_reference(&mut app, &img).assert_within_target("orthographic spots, isometric");
}

#[test]
fn a_gltf_orthographic_camera_imports_and_renders() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus/gltf/ok-orthographic-camera.gltf");
    let scene = gltf::load(&path).expect("imports");
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let c = &scene.cameras[0];
    assert_eq!(c.camera, Camera::orthographic(1.0, 0.0, 10.0));
    assert_eq!(c.aspect_ratio, Some(2.0));
    assert!((c.transform.translation - Vec3::new(0.0, 5.0, 0.0)).length() < 1e-6);
    assert!((*c.transform.forward() - Vec3::NEG_Y).length() < 1e-6);
    let ctx = require_gpu!();
    let (w, h) = (128, 64);
    let mut app = app(&ctx, w, h);
    let spawned = gltf::spawn_scene(
        app.world_mut(),
        &scene,
        &SpawnOptions {
            ev100: None,
            ..Default::default()
        },
    );
    assert!(!spawned.framing_camera);
    let img = render(&mut app);
    img.save_png(image_dir().join("ortho_gltf_quad.png")).unwrap();
    compare_with_reference(&mut app, &img).assert_within_target("glTF orthographic camera");
    // xmag 2 → 4 units across, ymag 1 → 2 units down: the 2 × 2 quad fills the middle half of each row.
    let covered = |x: u32, y: u32| img.position[(y * w + x) as usize][3] > 0.5;
    for y in [0, h / 2, h - 1] {
        assert!(covered(33, y) && covered(64, y) && covered(94, y), "row {y}");
        assert!(!covered(30, y) && !covered(97, y), "row {y}");
    }
}
