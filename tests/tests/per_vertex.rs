//! Per-vertex (Gouraud) against per-pixel shading: measured and printed, with
//! the two properties that must hold asserted.

use bevy_app::App;
use glam::Vec3;
use lantern::FrameImage;
use lantern::prelude::*;
use lantern_tests::*;

const W: u32 = 192;
const H: u32 = 192;

fn render_mode(app: &mut App, mode: ShadingMode) -> FrameImage {
    app.world_mut().resource_mut::<LightingSettings>().shading = mode;
    render(app)
}

/// Max and mean absolute difference over pixels covered in both frames.
fn difference(a: &FrameImage, b: &FrameImage) -> (f32, f32, usize) {
    let (mut max, mut sum, mut n) = (0.0f32, 0.0f32, 0);
    for i in 0..a.len() {
        if a.position[i][3] < 0.5 || b.position[i][3] < 0.5 {
            continue;
        }
        for k in 0..3 {
            let d = (a.color[i][k] - b.color[i][k]).abs();
            max = max.max(d);
            sum += d;
        }
        n += 1;
    }
    (max, sum / (3 * n.max(1)) as f32, n)
}

#[test]
fn fine_sphere_under_a_directional_light_agrees() {
    let ctx = require_gpu!();
    // Linear interpolation across the kink of max(N·L, 0) errs by up to about
    // Δθ/4 with Δθ = π/128 between vertices (6.1e-3); the bound allows 1e-2.
    // A highlight of exponent 16 spans many triangles, so it is bounded too.
    for (label, material, bound) in [
        ("matte", PhongMaterial::matte(Vec3::new(0.9, 0.5, 0.3)), 1e-2),
        (
            "glossy a=16",
            PhongMaterial::glossy(Vec3::new(0.9, 0.5, 0.3), 0.5, 16.0),
            3e-2,
        ),
    ] {
        let mut app = app(&ctx, W, H);
        app.insert_resource(AmbientLight {
            color: Vec3::splat(0.05),
        });
        spawn_mesh(&mut app, Mesh::uv_sphere(1.0, 256, 128), Transform::IDENTITY, material);
        app.world_mut().spawn((
            DirectionalLight::new(Vec3::ONE),
            Transform::IDENTITY.looking_to(Vec3::new(-1.0, -0.7, -0.8), Vec3::Y),
        ));
        set_camera(
            &mut app,
            Camera::default(),
            Transform::from_xyz(0.0, 0.0, 3.2).looking_at(Vec3::ZERO, Vec3::Y),
        );
        let pixel = render_mode(&mut app, ShadingMode::PerPixel);
        compare_with_reference(&mut app, &pixel).assert_within_target(&format!("sphere {label} per-pixel"));
        let vertex = render_mode(&mut app, ShadingMode::PerVertex);
        let (max, mean, n) = difference(&pixel, &vertex);
        println!("sphere 256x128 {label}: per-vertex vs per-pixel over {n} px: max {max:.3e}, mean {mean:.3e}");
        assert!(n > 5_000);
        assert!(max < bound, "{label}: per-vertex differs by {max} (bound {bound})");
    }
}

#[test]
fn one_big_quad_misses_a_small_light_pool() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, W, H);
    app.insert_resource(AmbientLight {
        color: Vec3::splat(0.02),
    });
    // Two triangles, 20 × 20; a point light of range 1 just above the middle.
    spawn_mesh(
        &mut app,
        Mesh::plane(20.0, 1),
        Transform::IDENTITY,
        PhongMaterial::matte(Vec3::ONE),
    );
    app.world_mut().spawn((
        PointLight::new(Vec3::ONE).with_range(1.0),
        Transform::from_xyz(0.0, 0.3, 0.0),
    ));
    set_camera(
        &mut app,
        Camera::default(),
        Transform::from_xyz(0.0, 3.0, 0.01).looking_at(Vec3::ZERO, Vec3::Y),
    );
    let pixel = render_mode(&mut app, ShadingMode::PerPixel);
    compare_with_reference(&mut app, &pixel).assert_within_target("quad per-pixel");
    pixel.save_png(image_dir().join("pool_per_pixel.png")).unwrap();
    let vertex = render_mode(&mut app, ShadingMode::PerVertex);
    vertex.save_png(image_dir().join("pool_per_vertex.png")).unwrap();
    let centre = (H / 2 * W + W / 2) as usize;
    let (p, v) = (pixel.color[centre][0], vertex.color[centre][0]);
    let (max, mean, n) = difference(&pixel, &vertex);
    println!(
        "quad pool: centre per-pixel {p:.4}, per-vertex {v:.4}; difference over {n} px: max {max:.3e}, mean {mean:.3e}"
    );
    assert!(p > 5.0, "per-pixel shows the pool: {p}");
    assert!((v - 0.02).abs() < 1e-4, "per-vertex misses it (ambient only): {v}");
}

/// The showcase (every light kind, specular and matte materials), half of
/// its drawables textured, per-vertex, in an app with AOVs or without.
fn showcase_per_vertex(ctx: &lantern::GpuContext, aov: bool) -> FrameImage {
    let mut app = App::new();
    app.insert_resource(ctx.clone());
    let plugin = LanternPlugin::headless(W, H);
    app.add_plugins(if aov { plugin.with_aov() } else { plugin });
    test_overrides(&mut app);
    showcase(&mut app, Vec3::ZERO);
    let mut px = Vec::new();
    for i in 0..64u32 {
        px.extend_from_slice(&[(i * 4) as u8, 200 - (i * 3) as u8, 90, 255]);
    }
    let tex = app
        .world_mut()
        .get_resource_or_insert_with(lantern::Textures::default)
        .add(lantern::Texture::new(8, 8, px, lantern::TextureSampler::default()).unwrap());
    let mut k = 0;
    for_each_drawable(&mut app, |e| {
        k += 1;
        if k % 2 == 0 {
            e.insert(lantern::BaseColorTexture(tex));
        }
    });
    set_camera(
        &mut app,
        Camera::default(),
        Transform::from_xyz(5.0, 4.0, 8.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
    render_mode(&mut app, ShadingMode::PerVertex)
}

/// Without AOVs per-vertex shading passes only the colour (textured: the
/// specular sum and uv too) to the fragment stage, through other entry
/// points than the AOV pipelines: the colours must be the same bits.
#[test]
fn per_vertex_colours_are_the_same_with_and_without_aovs() {
    let ctx = require_gpu!();
    let with = showcase_per_vertex(&ctx, true);
    let without = showcase_per_vertex(&ctx, false);
    let covered = with.position.iter().filter(|p| p[3] >= 0.5).count();
    assert!(
        covered > (W * H / 4) as usize,
        "the scene covers the frame: {covered} px"
    );
    let textured = with.albedo.iter().filter(|a| a[3] > 0.0 && a[..3] != [1.0; 3]).count();
    assert!(textured > 1000, "textured drawables are in view: {textured} px");
    let differing = with
        .color
        .iter()
        .zip(&without.color)
        .filter(|(a, b)| a[..3] != b[..3])
        .count();
    assert_eq!(differing, 0, "pixels whose colour differs with and without AOVs");
}
