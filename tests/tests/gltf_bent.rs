//! Real exporters bend the schema: values the glTF schema forbids but Lantern
//! can render are accepted with a typed [`GltfWarning`] naming the element,
//! strict mode ([`LoadOptions::strict`]) rejects them, and values that cannot
//! be rendered are errors in both modes. Files: `tests/corpus/gltf/ok-bent-*`
//! (see `make_corpus.py` there).

use glam::Vec3;
use lantern::gltf::{self, GltfError, GltfWarning, LightKind, LoadOptions, SpawnOptions};
use lantern::prelude::*;
use lantern::{FrameImage, GpuContext};
use lantern_tests::*;
use std::path::{Path, PathBuf};

fn corpus(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus/gltf").join(name)
}

fn lenient(name: &str) -> gltf::GltfScene {
    gltf::load(corpus(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn strict(name: &str) -> GltfError {
    match gltf::load_with(corpus(name), &LoadOptions::strict()) {
        Ok(_) => panic!("{name}: strict mode accepted it"),
        Err(e) => e,
    }
}

#[test]
fn a_light_colour_above_one_is_more_intensity_with_a_warning() {
    // Blender's [1, 0.28, 1.1] at intensity 5, on light 1 (light 0 is a valid point light).
    let s = lenient("ok-bent-light-color-over-one.gltf");
    let light = s.lights.iter().find(|l| l.light == 1).expect("light 1 is placed");
    match light.kind {
        LightKind::Point(p) => {
            assert_eq!(p.diffuse, Vec3::new(1.0, 0.28, 1.1) * 5.0);
            assert_eq!(p.specular, p.diffuse);
        }
        k => panic!("{k:?}"),
    }
    assert_eq!(
        s.warnings,
        vec![GltfWarning::LightColorAboveOne {
            light: 1,
            color: [1.0, 0.28, 1.1]
        }]
    );
    let text = s.warnings[0].to_string();
    assert!(text.contains("light 1") && text.contains("above 1"), "{text}");
    match strict("ok-bent-light-color-over-one.gltf") {
        GltfError::InvalidLight { light: 1, field, .. } => assert_eq!(field, "color"),
        e => panic!("{e:?}"),
    }
}

#[test]
fn what_cannot_be_rendered_is_rejected_in_both_modes() {
    for options in [LoadOptions::default(), LoadOptions::strict()] {
        let load = |name: &str| gltf::load_with(corpus(name), &options);
        assert!(
            matches!(
                load("bad-InvalidLight-color-negative.gltf"),
                Err(GltfError::InvalidLight {
                    light: 1,
                    field: "color",
                    ..
                })
            ),
            "{options:?}"
        );
        assert!(matches!(
            load("bad-InvalidLight-inner-gt-outer.gltf"),
            Err(GltfError::InvalidLight {
                field: "spot.innerConeAngle",
                ..
            })
        ));
        assert!(matches!(
            load("bad-InvalidLight-intensity-overflow.gltf"),
            Err(GltfError::InvalidLight { field: "intensity", .. })
        ));
        assert!(matches!(
            load("bad-InvalidMaterial-base-color-negative.gltf"),
            Err(GltfError::InvalidMaterial { material: 0, .. })
        ));
    }
}

#[test]
fn a_base_colour_above_one_is_a_brighter_albedo_with_a_warning() {
    let s = lenient("ok-bent-base-color-over-one.gltf");
    assert_eq!(s.materials[0].phong.k_d, Vec3::new(1.0, 1.0, 5.0));
    assert_eq!(
        s.warnings,
        vec![GltfWarning::BaseColorAboveOne {
            material: 0,
            factor: [1.0, 1.0, 5.0, 1.0]
        }]
    );
    assert!(matches!(
        strict("ok-bent-base-color-over-one.gltf"),
        GltfError::InvalidMaterial { material: 0, .. }
    ));
}

/// Renders a corpus quad from above, lit by a point light, at 48×48.
fn render_quad(ctx: &GpuContext, scene: &gltf::GltfScene) -> FrameImage {
    let mut app = app(ctx, 48, 48);
    let options = SpawnOptions {
        ev100: None,
        camera: None,
        ..Default::default()
    };
    gltf::spawn_scene(app.world_mut(), scene, &options);
    set_camera(
        &mut app,
        Camera {
            fov_y: 0.6,
            ..Camera::default()
        },
        Transform::from_xyz(0.3, 4.0, 0.5).looking_at(Vec3::ZERO, Vec3::NEG_Z),
    );
    app.world_mut()
        .spawn((PointLight::new(Vec3::splat(3.0)), Transform::from_xyz(0.4, 1.0, -0.3)));
    render(&mut app)
}

#[test]
fn nan_normals_become_zero_and_shade_with_the_face_normal() {
    let s = lenient("ok-bent-nan-normals.gltf");
    let n = &s.meshes[0].normals;
    assert_eq!(n.len(), 4);
    assert_eq!((n[1], n[2]), (Vec3::ZERO, Vec3::ZERO), "the NaN normals");
    assert_eq!((n[0], n[3]), (Vec3::Y, Vec3::Y), "the others are kept");
    assert_eq!(
        s.warnings,
        vec![GltfWarning::NonFiniteNormals {
            mesh: 0,
            primitive: 0,
            count: 2
        }]
    );
    assert!(matches!(
        strict("ok-bent-nan-normals.gltf"),
        GltfError::BadPrimitive {
            mesh: 0,
            primitive: 0,
            ..
        }
    ));
    // The quad's face normal is +Y, its good normals too: the image matches the unbent quad's.
    let Some(ctx) = gpu() else { return };
    let bent = render_quad(&ctx, &s);
    let good = render_quad(&ctx, &lenient("ok-indices-u16.gltf"));
    let covered = bent.position.iter().filter(|p| p[3] > 0.5).count();
    assert!(covered > 400, "the quad covers {covered} pixels");
    let mut max_diff = 0f32;
    for (a, b) in bent.color.iter().zip(&good.color) {
        assert!(a.iter().all(|c| c.is_finite()), "{a:?}");
        for c in 0..3 {
            max_diff = max_diff.max((a[c] - b[c]).abs());
        }
    }
    println!("bent vs good quad: max colour difference {max_diff:e} over {covered} covered pixels");
    assert!(max_diff < 1e-4, "{max_diff}");
}
