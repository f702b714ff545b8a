//! Texture support in the renderer: the vertex layout matches the WGSL,
//! untextured draws are unchanged (a white texture renders bit-identically),
//! and a trilinear-filtered texture is checked against the f64 reference
//! through the albedo AOV, per pixel, in both shading modes' finiteness.

use glam::{Vec2, Vec3};
use lantern::gpu::GpuVertex;
use lantern::prelude::*;
use lantern::{BaseColorTexture, Texture, TextureSampler, Textures};
use lantern_tests::*;

#[test]
fn vertex_input_matches_gpu_vertex_attributes() {
    let module = naga::front::wgsl::parse_str(lantern::render::PHONG_WGSL).expect("parse");
    let (_, ty) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some("VertexIn"))
        .expect("VertexIn");
    let naga::TypeInner::Struct { members, .. } = &ty.inner else {
        panic!("VertexIn is a struct")
    };
    let locations: Vec<(u32, u32)> = members
        .iter()
        .filter_map(|m| match (&m.binding, &module.types[m.ty].inner) {
            (Some(naga::Binding::Location { location, .. }), naga::TypeInner::Vector { size, scalar })
                if scalar.kind == naga::ScalarKind::Float && scalar.width == 4 =>
            {
                Some((*location, *size as u32))
            }
            (Some(naga::Binding::Location { .. }), other) => panic!("unexpected vertex input type {other:?}"),
            _ => None,
        })
        .collect();
    let rust: Vec<(u32, u32)> = lantern::render::VERTEX_ATTRIBUTES
        .iter()
        .map(|a| {
            let n = match a.format {
                wgpu::VertexFormat::Float32x2 => 2,
                wgpu::VertexFormat::Float32x3 => 3,
                f => panic!("{f:?}"),
            };
            (a.shader_location, n)
        })
        .collect();
    assert_eq!(locations, rust);
    assert_eq!(std::mem::size_of::<GpuVertex>(), 32);
}

fn checker(n: u32) -> Texture {
    let mut px = Vec::new();
    for y in 0..n {
        for x in 0..n {
            let c = if (x / 4 + y / 4) % 2 == 0 {
                [230, 180, 40, 255]
            } else {
                [30, 60, 200, 255]
            };
            px.extend_from_slice(&c);
        }
    }
    Texture::new(n, n, px, TextureSampler::default()).unwrap()
}

#[test]
fn a_white_texture_renders_bit_identically_to_no_texture() {
    let Some(ctx) = gpu() else { return };
    let mut app = app(&ctx, 160, 90);
    showcase(&mut app, Vec3::ZERO);
    set_camera(
        &mut app,
        Camera::default(),
        Transform::from_xyz(5.0, 4.0, 8.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
    let plain = render(&mut app);
    assert!(
        plain
            .albedo
            .iter()
            .zip(&plain.position)
            .all(|(a, p)| p[3] < 0.5 || a[..3] == [1.0; 3])
    );
    let white = app
        .world_mut()
        .get_resource_or_insert_with(Textures::default)
        .add(Texture::solid([255; 4]));
    lantern_tests::insert_on_drawables(&mut app, BaseColorTexture(white));
    let textured = render(&mut app);
    assert_eq!(plain.color, textured.color, "per-pixel: k_d · 1.0 is exact");
    compare_with_reference(&mut app, &textured).assert_within_target("white-textured showcase");
    // Per-vertex splits ambient + diffuse from specular for textured draws: same within rounding.
    app.world_mut().resource_mut::<LightingSettings>().shading = ShadingMode::PerVertex;
    let textured_v = render(&mut app);
    lantern_tests::for_each_drawable(&mut app, |e| {
        e.remove::<BaseColorTexture>();
    });
    let plain_v = render(&mut app);
    let worst = plain_v
        .color
        .iter()
        .zip(&textured_v.color)
        .flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs() / a[k].abs().max(1.0)))
        .fold(0.0f32, f32::max);
    println!("per-vertex, white texture vs none: max rel difference {worst:.3e}");
    assert!(worst < 1e-5);
}

#[test]
fn trilinear_texture_matches_the_reference_through_the_albedo_aov() {
    let Some(ctx) = gpu() else { return };
    let mut app = app(&ctx, 192, 108);
    app.insert_resource(AmbientLight {
        color: Vec3::splat(0.05),
    });
    let tex = app
        .world_mut()
        .get_resource_or_insert_with(Textures::default)
        .add(checker(32));
    let mut plane = Mesh::plane(12.0, 8);
    for uv in &mut plane.uvs {
        *uv *= Vec2::splat(3.0); // repeat 3×: wrapping and mip levels are exercised at grazing angles
    }
    let floor = spawn_mesh(
        &mut app,
        plane,
        Transform::IDENTITY,
        PhongMaterial::glossy(Vec3::splat(0.9), 0.3, 16.0),
    );
    app.world_mut().entity_mut(floor).insert(BaseColorTexture(tex));
    let ball = spawn_mesh(
        &mut app,
        Mesh::uv_sphere(1.0, 48, 24),
        Transform::from_xyz(0.0, 1.0, 0.0),
        PhongMaterial::glossy(Vec3::new(1.0, 0.8, 0.8), 0.5, 64.0),
    );
    app.world_mut().entity_mut(ball).insert(BaseColorTexture(tex));
    app.world_mut().spawn((
        PointLight::new(Vec3::splat(6.0)).with_range(10.0),
        Transform::from_xyz(2.0, 3.0, 2.0),
    ));
    app.world_mut().spawn((
        SpotLight::new(Vec3::new(2.0, 1.0, 0.5))
            .with_angles(0.3, 0.5)
            .with_range(15.0),
        Transform::from_xyz(-3.0, 5.0, 1.0).looking_at(Vec3::new(-2.0, 0.0, 0.0), Vec3::Y),
    ));
    set_camera(
        &mut app,
        Camera::default(),
        Transform::from_xyz(0.0, 2.5, 7.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
    let img = render(&mut app);
    img.save_png(image_dir().join("textured-trilinear.png")).unwrap();
    let distinct: std::collections::BTreeSet<i32> = img.albedo.iter().map(|a| (a[2] * 100.0) as i32).collect();
    assert!(distinct.len() > 10, "the texture varies across the image: {distinct:?}");
    compare_with_reference(&mut app, &img).assert_within_target("trilinear textured scene");
    app.world_mut().resource_mut::<LightingSettings>().shading = ShadingMode::PerVertex;
    let v = render(&mut app);
    assert_eq!(v.non_finite_count(), 0);
}
