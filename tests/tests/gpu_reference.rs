//! GPU against the f64 reference, on a real adapter (lavapipe in CI): every
//! light kind, a sweep of camera angles, and the hard cases of `docs/LIGHTING.md`.
//! Each pixel's colour is compared with the reference evaluated at the
//! position and normal that pixel was shaded with (read back from the AOVs).

use glam::Vec3;
use lantern::prelude::*;
use lantern_tests::*;

const W: u32 = 192;
const H: u32 = 108;

#[test]
fn showcase_matches_reference_from_every_angle() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, W, H);
    showcase(&mut app, Vec3::ZERO);
    let mut worst = ErrorReport::default();
    for i in 0..8 {
        let a = i as f32 * std::f32::consts::TAU / 8.0;
        let eye = Vec3::new(9.0 * a.cos(), 2.0 + 2.5 * (i % 3) as f32, 9.0 * a.sin());
        set_camera(
            &mut app,
            Camera::default(),
            Transform::from_translation(eye).looking_at(Vec3::ZERO, Vec3::Y),
        );
        let img = render(&mut app);
        if i == 0 {
            img.save_png(image_dir().join("showcase.png")).unwrap();
        }
        let r = compare_with_reference(&mut app, &img);
        r.assert_within_target(&format!("showcase angle {i}"));
        if r.max_rel > worst.max_rel {
            worst = r;
        }
        let stats = *app.world().resource::<LightingStats>();
        assert_eq!(stats.lights_invalid, 0);
        assert!(stats.lights_kept >= 4, "{stats:?}");
    }
    worst.print("showcase worst angle");
}

#[test]
fn far_from_the_origin_with_camera_relative_positions() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, W, H);
    hard_cases::far_from_the_origin(&mut app);
    let img = render(&mut app);
    img.save_png(image_dir().join("far_from_origin.png")).unwrap();
    compare_with_reference(&mut app, &img).assert_within_target("scene at 1e5");
}

#[test]
fn light_on_the_surface() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, W, H);
    hard_cases::light_on_the_surface(&mut app);
    let img = render(&mut app);
    let r = compare_with_reference(&mut app, &img);
    r.assert_within_target("light on the surface");
    assert!(
        r.max_ref > 1.0,
        "the light 1e-6 above the floor should light it brightly: {}",
        r.max_ref
    );
}

#[test]
fn light_in_the_plane_of_the_surface() {
    // Every floor pixel sees this light at N·L = 0: all of them sit on the
    // specular terminator. They must stay finite and within the jump bound.
    let ctx = require_gpu!();
    let mut app = app(&ctx, W, H);
    hard_cases::light_in_the_plane_of_the_surface(&mut app);
    let img = render(&mut app);
    let r = compare_with_reference(&mut app, &img);
    r.print("light in the plane");
    assert_eq!(r.non_finite, 0);
    assert_eq!(img.non_finite_count(), 0);
    assert!(r.terminator_pixels > 1000, "{r:?}");
}

#[test]
fn grazing_light() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, W, H);
    hard_cases::grazing_light(&mut app);
    let img = render(&mut app);
    compare_with_reference(&mut app, &img).assert_within_target("grazing light");
}

#[test]
fn tiny_near_plane_huge_far_plane() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, W, H);
    hard_cases::tiny_near_plane_huge_far_plane(&mut app);
    let img = render(&mut app);
    img.save_png(image_dir().join("near_far.png")).unwrap();
    compare_with_reference(&mut app, &img).assert_within_target("near 1e-3, far 1e5");
}

#[test]
fn hdr_intensity_1e6() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, W, H);
    hard_cases::hdr_intensity_1e6(&mut app);
    let img = render(&mut app);
    let r = compare_with_reference(&mut app, &img);
    r.assert_within_target("intensity 1e6");
    assert!(r.max_ref > 1e4);
}

#[test]
fn degenerate_and_denormal_normals() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, W, H);
    // A quad whose normals are zero (face normal is used) and one with a denormal component.
    hard_cases::degenerate_and_denormal_normals(&mut app);
    let img = render(&mut app);
    let r = compare_with_reference(&mut app, &img);
    r.assert_within_target("zero and denormal normals");
    // The face normal of the zero-normal quad faces the camera (+Y here).
    let lit = img
        .normal
        .iter()
        .zip(&img.position)
        .filter(|(_, p)| p[3] == 1.0)
        .all(|(n, _)| n[1] > 0.999);
    assert!(lit, "zero normals must fall back to the camera-facing face normal");
}

#[test]
fn zero_lights_is_ambient_only() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, W, H);
    app.insert_resource(AmbientLight {
        color: Vec3::new(0.2, 0.3, 0.4),
    });
    spawn_mesh(
        &mut app,
        Mesh::cube(1.0),
        Transform::IDENTITY,
        PhongMaterial::matte(Vec3::new(1.0, 0.5, 0.25)),
    );
    set_camera(
        &mut app,
        Camera::default(),
        Transform::from_xyz(2.0, 2.0, 2.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
    let img = render(&mut app);
    compare_with_reference(&mut app, &img).assert_within_target("zero lights");
    let covered = covered_colors(&img);
    assert!(!covered.is_empty());
    assert!(
        covered
            .iter()
            .all(|c| (c[0] - 0.2).abs() < 1e-6 && (c[1] - 0.15).abs() < 1e-6 && (c[2] - 0.1).abs() < 1e-6)
    );
}

#[test]
fn shininess_2048_highlight() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, W, H);
    hard_cases::shininess_2048(&mut app);
    let img = render(&mut app);
    let r = compare_with_reference(&mut app, &img);
    r.assert_within_target("shininess 2048");
    // The mirror highlight is in view. Green has k_d = 0.2, so diffuse alone
    // gives at most 0.2 · 6 / 3² ≈ 0.13 there; the highlight adds up to k_s · i_s / 3² ≈ 0.67.
    let green = covered_colors(&img).iter().map(|c| c[1]).fold(0.0f32, f32::max);
    assert!(green > 0.2, "no highlight in view: max green {green}");
}

#[test]
fn hard_edged_and_half_space_spots() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, W, H);
    hard_cases::hard_spot_cone(&mut app);
    let img = render(&mut app);
    compare_with_reference(&mut app, &img).assert_within_target("inner == outer, φ = π/2");
    let stats = *app.world().resource::<LightingStats>();
    assert_eq!((stats.lights_invalid, stats.lights_kept), (0, 3), "{stats:?}");
}
