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

/// A triangle whose three vertices lie outside the view, each with a ranged
/// light (two points and a wide spot) just above it that also reaches into
/// the view, so all three are outside lights. Per-vertex shading must give
/// every pixel the interpolation of the three vertex colours, each computed
/// from every light that reaches that vertex (f64 reference): what the
/// outside grid keeps at a vertex far outside the view.
#[test]
fn vertices_outside_the_view_get_the_lights_that_reach_them() {
    let ctx = require_gpu!();
    for camera in [Camera::default(), Camera::orthographic(2.0, 0.1, 50.0)] {
        outside_vertices_against_the_reference(&ctx, camera);
    }
}

fn outside_vertices_against_the_reference(ctx: &lantern::GpuContext, camera: Camera) {
    let mut app = app(ctx, W, H);
    let ambient = Vec3::splat(0.02);
    app.insert_resource(AmbientLight { color: ambient });
    let corners = [
        Vec3::new(-8.0, 0.0, -6.0),
        Vec3::new(8.0, 0.0, -6.0),
        Vec3::new(0.0, 0.0, 9.0),
    ];
    let mesh = Mesh {
        positions: corners.to_vec(),
        normals: vec![Vec3::Y; 3],
        uvs: vec![glam::Vec2::ZERO; 3],
        indices: vec![0, 2, 1],
    };
    let material = PhongMaterial::glossy(Vec3::splat(0.8), 0.3, 8.0);
    spawn_mesh(&mut app, mesh, Transform::IDENTITY, material);
    let w = app.world_mut();
    w.spawn((
        PointLight::new(Vec3::new(0.8, 0.6, 0.4)).with_range(11.0),
        Transform::from_xyz(-8.0, 1.0, -6.0),
    ));
    w.spawn((
        PointLight::new(Vec3::new(0.2, 0.6, 0.8)).with_range(11.0),
        Transform::from_xyz(0.0, 1.0, 9.0),
    ));
    w.spawn((
        SpotLight::new(Vec3::new(2.4, 2.4, 0.8))
            .with_angles(1.2, 1.45)
            .with_range(12.0),
        Transform::from_xyz(8.0, 2.0, -6.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    set_camera(
        &mut app,
        camera,
        Transform::from_xyz(0.0, 3.0, 0.01).looking_at(Vec3::ZERO, Vec3::Y),
    );
    let image = render_mode(&mut app, ShadingMode::PerVertex);
    let name = if camera.is_orthographic() {
        "orthographic"
    } else {
        "perspective"
    };
    image
        .save_png(image_dir().join(format!("per_vertex_outside_{name}.png")))
        .unwrap();
    let packed = app.world().resource::<lantern::PackedLights>();
    assert_eq!(packed.frame.outside_count, 3, "all three lights reach outside the view");
    let (lights, origin) = reference_lights(&mut app);
    let view = reference_view(&app);
    let m = lantern::reference::RefMaterial::from(&material);
    let rel: Vec<glam::DVec3> = corners.iter().map(|c| c.as_dvec3() - origin).collect();
    let colour: Vec<glam::DVec3> = rel
        .iter()
        .map(|&p| {
            let n = glam::DVec3::Y;
            lantern::reference::shade(p, n, view.view_vector(p, n), &m, ambient.as_dvec3(), &lights)
        })
        .collect();
    // Each vertex is lit by the light above it: well above the ambient term alone (0.016).
    for (k, c) in colour.iter().enumerate() {
        assert!(c.max_element() > 0.04, "vertex {k}: {c}");
    }
    let (a, b, c) = (rel[0], rel[1], rel[2]);
    let area = (b - a).cross(c - a).y;
    let (mut worst, mut covered) = (0.0f64, 0);
    for (px, pos) in image.color.iter().zip(&image.position) {
        if pos[3] < 0.5 {
            continue;
        }
        covered += 1;
        let p = glam::DVec3::new(pos[0] as f64, pos[1] as f64, pos[2] as f64);
        // Barycentric weights in the triangle's plane (y = 0): perspective-correct interpolation is linear there.
        let l0 = (b - p).cross(c - p).y / area;
        let l1 = (c - p).cross(a - p).y / area;
        let expected = colour[0] * l0 + colour[1] * l1 + colour[2] * (1.0 - l0 - l1);
        for k in 0..3 {
            let e = expected[k];
            worst = worst.max((px[k] as f64 - e).abs() / e.abs().max(1.0));
        }
    }
    println!("outside vertices, {name}: {covered} px, worst relative error {worst:.2e}");
    assert_eq!(covered, (W * H) as usize, "the triangle fills the view");
    assert!(worst < 1e-3, "worst relative error {worst:.3e}");
}
