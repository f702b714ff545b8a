//! The importer against the glTF / KHR_lights_punctual spec, on small
//! hand-made files from `tests/corpus/gltf/` (see `make_corpus.py` there):
//! spec defaults, index widths, flat normals, node hierarchies, strips,
//! skipped modes, KHR_materials_specular, textures and samplers, external
//! buffers, spawning, and one textured render against the reference.

use glam::{Quat, Vec3};
use lantern::gltf::{self, BLENDER_EV100, GltfError, GltfWarning, LightKind, SpawnOptions};
use lantern::prelude::*;
use lantern::{AddressMode, FilterMode};
use lantern_tests::*;
use std::f32::consts::{FRAC_PI_2, FRAC_PI_4};
use std::path::{Path, PathBuf};

fn corpus(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus/gltf").join(name)
}

fn load(name: &str) -> gltf::GltfScene {
    gltf::load(corpus(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn spot_without_angles_and_point_without_range_take_the_spec_defaults() {
    let s = load("ok-spec-defaults.gltf");
    assert_eq!(s.lights.len(), 3);
    match s.lights[0].kind {
        LightKind::Spot(l) => {
            assert_eq!((l.inner_angle, l.outer_angle), (0.0, FRAC_PI_4));
            assert_eq!(l.range, None);
            assert_eq!(l.diffuse, Vec3::new(10.0, 5.0, 2.5));
            assert_eq!(l.specular, l.diffuse);
        }
        k => panic!("{k:?}"),
    }
    match s.lights[1].kind {
        LightKind::Point(l) => {
            assert_eq!(l.range, None, "no range is infinite");
            assert_eq!(l.diffuse, Vec3::splat(3.0), "default colour is white");
        }
        k => panic!("{k:?}"),
    }
    match s.lights[2].kind {
        LightKind::Directional(l) => assert_eq!(l.diffuse, Vec3::ONE, "default intensity is 1"),
        k => panic!("{k:?}"),
    }
}

#[test]
fn hard_edged_and_quarter_turn_spots_are_accepted() {
    let s = load("ok-inner-equals-outer.gltf");
    let angles: Vec<(f32, f32, Option<f32>)> = s
        .lights
        .iter()
        .map(|l| match l.kind {
            LightKind::Spot(s) => (s.inner_angle, s.outer_angle, s.range),
            k => panic!("{k:?}"),
        })
        .collect();
    assert_eq!(angles, vec![(0.3, 0.3, Some(5.0)), (0.0, FRAC_PI_2, None)]);
}

#[test]
fn u8_u16_u32_and_no_indices_give_the_same_triangles() {
    let triangles = |name: &str| {
        let s = load(name);
        assert_eq!(s.meshes.len(), 1);
        let m = &s.meshes[0];
        m.indices
            .chunks(3)
            .map(|t| {
                t.iter()
                    .map(|&i| m.positions[i as usize].to_array())
                    .collect::<Vec<_>>()
            })
            .collect::<Vec<_>>()
    };
    let want = triangles("ok-indices-u16.gltf");
    assert_eq!(want.len(), 2);
    assert_eq!(triangles("ok-indices-u8.gltf"), want);
    assert_eq!(triangles("ok-indices-u32.gltf"), want);
    assert_eq!(triangles("ok-flat-normals-unindexed.gltf"), want);
    assert_eq!(triangles("ok-binary.glb"), want);
    assert_eq!(triangles("ok-external.gltf"), want);
}

#[test]
fn missing_normals_become_flat_face_normals() {
    let s = load("ok-flat-normals-unindexed.gltf");
    let m = &s.meshes[0];
    assert_eq!(m.normals.len(), m.positions.len());
    assert!(
        m.normals.iter().all(|&n| (n - Vec3::Y).length() < 1e-6),
        "{:?}",
        m.normals
    );
}

#[test]
fn strips_convert_and_points_are_skipped_with_a_warning() {
    let strip = load("ok-triangle-strip.gltf");
    assert_eq!(strip.meshes[0].triangle_count(), 2);
    let points = load("ok-points-skipped.gltf");
    assert_eq!(points.meshes.len(), 1, "only the triangle primitive");
    assert!(
        points
            .warnings
            .iter()
            .any(|w| matches!(w, GltfWarning::NotTriangles { mode: "Points", .. }) && w.to_string().contains("Points")),
        "{:?}",
        points.warnings
    );
}

#[test]
fn node_hierarchy_flattens_and_scale_never_touches_lights() {
    let s = load("ok-hierarchy.gltf");
    // parent: T(10,0,0) R(90° about Y) S(2); mesh child: T(0,0,-1).
    let parent = Transform::from_xyz(10.0, 0.0, 0.0)
        .with_rotation(Quat::from_rotation_y(FRAC_PI_2))
        .with_scale(Vec3::splat(2.0))
        .to_matrix();
    let child = parent * Transform::from_xyz(0.0, 0.0, -1.0).to_matrix();
    let o = &s.objects[0];
    assert!(o.transform.to_matrix().abs_diff_eq(child, 1e-5), "{:?}", o.transform);
    // Spot child: T(0,1,0), S(5): at parent·(0,1,0) = (10,2,0), shining down the parent's −Z = −X.
    let l = &s.lights[0];
    assert!((l.transform.translation - Vec3::new(10.0, 2.0, 0.0)).length() < 1e-5);
    assert!(
        (*l.transform.forward() - Vec3::NEG_X).length() < 1e-5,
        "{:?}",
        l.transform.forward()
    );
    assert_eq!(l.transform.scale, Vec3::ONE);
    match l.kind {
        LightKind::Spot(sp) => assert_eq!((sp.range, sp.inner_angle, sp.outer_angle), (Some(4.0), 0.1, 0.4)),
        k => panic!("{k:?}"),
    }
    // Camera from a matrix; infinite zfar → znear · 1e6.
    let c = &s.cameras[0];
    assert_eq!(c.transform.translation, Vec3::new(0.0, 3.0, 8.0));
    assert_eq!((c.camera.fov_y, c.camera.near, c.aspect_ratio), (0.8, 0.05, Some(1.5)));
    assert!((c.camera.far - 0.05e6).abs() < 1.0);
}

#[test]
fn khr_materials_specular_sets_f0() {
    let s = load("ok-specular-extension.gltf");
    let m = s.materials[0].phong;
    let a = gltf::shininess_from_roughness(0.5);
    assert_eq!(m.shininess, a);
    let f0 = Vec3::new(0.04, 0.02, 0.01) * 0.5;
    assert!((m.k_s - f0 * (a + 2.0) / 2.0).length() < 1e-5, "{:?}", m.k_s);
    assert_eq!(m.k_d, Vec3::splat(0.5));
    // Without the extension, F0 = 0.04.
    assert!(
        gltf::phong_from_pbr([0.5; 3], 0.0, 0.5, None)
            .k_s
            .abs_diff_eq(Vec3::splat(0.04 * (a + 2.0) / 2.0), 1e-6)
    );
}

#[test]
fn textures_keep_their_sampler_and_texels() {
    let s = load("ok-textured.gltf");
    assert_eq!(s.textures.len(), 1);
    let t = &s.textures[0];
    assert_eq!((t.width(), t.height()), (2, 2));
    let sm = t.sampler();
    assert_eq!(
        (sm.mag_filter, sm.min_filter, sm.mipmap_filter),
        (FilterMode::Nearest, FilterMode::Nearest, None)
    );
    assert_eq!(
        (sm.wrap_u, sm.wrap_v),
        (AddressMode::ClampToEdge, AddressMode::ClampToEdge)
    );
    assert_eq!(t.texel_linear(0, 0), Vec3::X);
    assert_eq!(t.texel_linear(1, 1), Vec3::ONE);
    assert_eq!(s.objects[0].texture, Some(0));
    assert_eq!(s.meshes[0].uvs.len(), 4);
}

#[test]
fn external_buffers_need_a_base_directory() {
    let bytes = std::fs::read(corpus("ok-external.gltf")).unwrap();
    assert!(matches!(
        gltf::load_slice(&bytes, None),
        Err(GltfError::MissingBuffer { buffer: 0, .. })
    ));
    assert!(gltf::load_slice(&bytes, Some(&corpus(""))).is_ok());
}

#[test]
fn spawning_makes_lantern_entities_and_sets_the_exposure() {
    let s = load("ok-hierarchy.gltf");
    let mut app = bevy_app::App::new();
    app.add_plugins(LanternPlugin::headless(64, 64).without_renderer());
    let spawned = gltf::spawn_scene(app.world_mut(), &s, &SpawnOptions::default());
    assert_eq!(spawned.objects.len(), 1);
    assert_eq!(spawned.lights.len(), 1);
    assert!(spawned.camera.is_some() && !spawned.framing_camera);
    let w = app.world();
    assert_eq!(
        w.resource::<LightingSettings>().exposure,
        lantern::exposure_from_ev100(BLENDER_EV100)
    );
    assert_eq!(w.resource::<Meshes>().len(), 1);
    assert!(w.get::<SpotLight>(spawned.lights[0]).is_some());
    assert_eq!(w.get::<gltf::GltfLight>(spawned.lights[0]), Some(&gltf::GltfLight(0)));
    assert!(w.get::<MeshHandle>(spawned.objects[0]).is_some());
    app.update();
    let stats = *app.world().resource::<LightingStats>();
    assert_eq!((stats.lights_seen, stats.lights_invalid), (1, 0));
    // No camera in the file: one framing the bounds is spawned.
    let quad = load("ok-indices-u16.gltf");
    let mut app = bevy_app::App::new();
    app.add_plugins(LanternPlugin::headless(64, 64).without_renderer());
    let spawned = gltf::spawn_scene(
        app.world_mut(),
        &quad,
        &SpawnOptions {
            ev100: None,
            ..Default::default()
        },
    );
    assert!(spawned.framing_camera);
    let t = *app.world().get::<Transform>(spawned.camera.unwrap()).unwrap();
    assert!(
        t.forward().dot((Vec3::ZERO - t.translation).normalize()) > 0.999,
        "looks at the centre"
    );
    assert_eq!(app.world().resource::<LightingSettings>().exposure, 1.0);
}

#[test]
fn textured_quad_renders_its_texels_in_the_right_corners() {
    let Some(ctx) = gpu() else { return };
    let s = load("ok-textured.gltf");
    let mut app = app(&ctx, 64, 64);
    app.insert_resource(AmbientLight {
        color: Vec3::splat(0.1),
    });
    let spawned = gltf::spawn_scene(
        app.world_mut(),
        &s,
        &SpawnOptions {
            ev100: None,
            ..Default::default()
        },
    );
    assert!(spawned.framing_camera);
    // Look straight down with screen-up = −Z: top-left of the screen is world (−1, 0, −1), uv (0, 0).
    set_camera(
        &mut app,
        Camera {
            fov_y: 0.5,
            ..Camera::default()
        },
        Transform::from_xyz(0.0, 5.0, 0.0).looking_at(Vec3::ZERO, Vec3::NEG_Z),
    );
    app.world_mut().spawn((
        DirectionalLight::new(Vec3::splat(0.8)),
        Transform::IDENTITY.looking_to(Vec3::new(0.2, -1.0, 0.1), Vec3::Y),
    ));
    app.world_mut().spawn((
        PointLight::new(Vec3::splat(2.0)).with_range(6.0),
        Transform::from_xyz(0.3, 1.0, 0.2),
    ));
    let img = render(&mut app);
    img.save_png(image_dir().join("gltf-textured-quad.png")).unwrap();
    let px = |x: u32, y: u32| img.albedo[(y * 64 + x) as usize];
    let rgb = |p: [f32; 4]| Vec3::new(p[0], p[1], p[2]);
    assert_eq!(rgb(px(24, 24)), Vec3::X, "top-left: red");
    assert_eq!(rgb(px(40, 24)), Vec3::Y, "top-right: green");
    assert_eq!(rgb(px(24, 40)), Vec3::Z, "bottom-left: blue");
    assert_eq!(rgb(px(40, 40)), Vec3::ONE, "bottom-right: white");
    compare_with_reference(&mut app, &img).assert_within_target("textured quad vs reference");
}

#[test]
fn single_sided_materials_spawn_single_sided_drawables() {
    use lantern::SingleSided;
    // Three primitives of the triangle: a single-sided material, a double-sided
    // one, and none (the specification's default material, single-sided).
    let mut doc = lantern_tests::gltf_gen::triangle_doc();
    let prim = |material: Option<usize>| match material {
        Some(m) => serde_json::json!({"attributes": {"POSITION": 0, "NORMAL": 1}, "material": m}),
        None => serde_json::json!({"attributes": {"POSITION": 0, "NORMAL": 1}}),
    };
    doc["meshes"] = serde_json::json!([{"primitives": [prim(Some(0)), prim(Some(1)), prim(None)]}]);
    doc["materials"] = serde_json::json!([{"doubleSided": false}, {"doubleSided": true}]);
    let s = gltf::load_slice(&lantern_tests::gltf_gen::bytes(&doc), None).unwrap();
    assert_eq!(
        s.materials.iter().map(|m| m.double_sided).collect::<Vec<_>>(),
        [false, true, false],
        "the two materials and the default one"
    );
    let mut app = bevy_app::App::new();
    app.add_plugins(LanternPlugin::headless(64, 64).without_renderer());
    let spawned = gltf::spawn_scene(app.world_mut(), &s, &SpawnOptions::default());
    assert_eq!(spawned.objects.len(), 3);
    let sided: Vec<bool> = spawned
        .objects
        .iter()
        .map(|&e| app.world().get::<SingleSided>(e).is_some())
        .collect();
    assert_eq!(sided, [true, false, true]);
}
