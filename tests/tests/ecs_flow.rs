//! The plugin in a headless App driven by `app.update()`: moving, despawning
//! and invalid lights.

use bevy_ecs::prelude::*;
use glam::{Quat, Vec3};
use lantern::prelude::*;
use lantern::{FrameImage, PackedLights};
use lantern_tests::*;

const W: u32 = 128;
const H: u32 = 96;

fn scene(ctx: &lantern::GpuContext) -> (bevy_app::App, Entity) {
    let mut app = app(ctx, W, H);
    app.insert_resource(AmbientLight {
        color: Vec3::splat(0.1),
    });
    spawn_mesh(
        &mut app,
        Mesh::plane(8.0, 16),
        Transform::IDENTITY,
        PhongMaterial::glossy(Vec3::splat(0.8), 0.3, 16.0),
    );
    let light = app
        .world_mut()
        .spawn((
            PointLight::new(Vec3::splat(2.0)).with_range(4.0),
            Transform::from_xyz(-1.0, 1.0, 0.0),
        ))
        .id();
    app.world_mut().spawn((
        SpotLight::new(Vec3::new(0.2, 0.4, 1.5))
            .with_angles(0.2, 0.4)
            .with_range(8.0),
        Transform::from_xyz(1.5, 3.0, 0.0).looking_at(Vec3::new(1.5, 0.0, 0.0), Vec3::Z),
    ));
    set_camera(
        &mut app,
        Camera::default(),
        Transform::from_xyz(0.0, 4.0, 4.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
    (app, light)
}

fn packed_lights(app: &bevy_app::App) -> Vec<lantern::gpu::GpuLight> {
    app.world().resource::<PackedLights>().lights.clone()
}

#[test]
fn moving_a_light_changes_the_buffer_and_the_image() {
    let ctx = require_gpu!();
    let (mut app, light) = scene(&ctx);
    let before = render(&mut app);
    let packed_before = packed_lights(&app);
    // A static frame uploads no light data.
    render(&mut app);
    let static_bytes = app.world().resource::<LightingStats>().bytes_uploaded;
    assert_eq!(static_bytes, 0, "a static scene must upload nothing");

    app.world_mut().get_mut::<Transform>(light).unwrap().translation = Vec3::new(1.0, 1.0, 1.0);
    let after = render(&mut app);
    assert_ne!(packed_lights(&app), packed_before, "the packed light array must change");
    assert!(app.world().resource::<LightingStats>().bytes_uploaded > 0);
    let changed = before.color.iter().zip(&after.color).filter(|(a, b)| a != b).count();
    println!("moving one light changed {changed} of {} pixels", before.len());
    assert!(changed > 100);
    compare_with_reference(&mut app, &after).assert_within_target("after the move");
}

#[test]
fn despawning_every_light_leaves_ambient_only() {
    let ctx = require_gpu!();
    let (mut app, _) = scene(&ctx);
    render(&mut app);
    let world = app.world_mut();
    let lights: Vec<Entity> = world
        .query_filtered::<Entity, Or<(With<PointLight>, With<SpotLight>, With<DirectionalLight>)>>()
        .iter(world)
        .collect();
    for e in lights {
        world.despawn(e);
    }
    let img = render(&mut app);
    assert_eq!(app.world().resource::<LightingStats>().lights_kept, 0);
    let covered = covered_colors(&img);
    assert!(covered.len() > 1000);
    // k_a (0.8) ⊙ i_a (0.1) everywhere.
    assert!(
        covered.iter().all(|c| c[..3].iter().all(|&v| (v - 0.08).abs() < 1e-6)),
        "{:?}",
        covered[0]
    );
}

#[test]
fn an_invalid_light_changes_nothing_and_is_counted() {
    let ctx = require_gpu!();
    let (mut app, _) = scene(&ctx);
    let before: FrameImage = render(&mut app);
    let bad = app
        .world_mut()
        .spawn((
            PointLight::new(Vec3::new(f32::NAN, 1.0, 1.0)),
            Transform::from_xyz(0.0, 1.0, 0.0),
        ))
        .id();
    let bad_spot = app
        .world_mut()
        .spawn((
            SpotLight::new(Vec3::ONE).with_angles(0.6, 0.3),
            Transform::from_xyz(0.0, 2.0, 0.0),
        ))
        .id();
    let after = render(&mut app);
    assert_eq!(before.color, after.color, "an invalid light must not change any pixel");
    assert_eq!(after.non_finite_count(), 0);
    let stats = *app.world().resource::<LightingStats>();
    assert_eq!(stats.lights_invalid, 2, "{stats:?}");
    assert_eq!(stats.lights_valid, 2);
    let errors = app.world().resource::<LightingErrors>();
    assert_eq!(
        errors.get(bad),
        Some(&LightingError::NonFinite {
            entity: bad,
            field: "PointLight.diffuse"
        })
    );
    assert!(matches!(
        errors.get(bad_spot),
        Some(LightingError::InvalidConeAngles { .. })
    ));
    // Fixing the light brings it back, and the error goes away on that frame.
    *app.world_mut().get_mut::<PointLight>(bad).unwrap() = PointLight::new(Vec3::ONE);
    render(&mut app);
    assert!(app.world().resource::<LightingErrors>().get(bad).is_none());
    assert_eq!(app.world().resource::<LightingStats>().lights_valid, 3);
}

#[test]
fn an_invalid_material_leaves_the_rest_of_the_scene() {
    let ctx = require_gpu!();
    let (mut app, _) = scene(&ctx);
    let before = render(&mut app);
    let bad = spawn_mesh(
        &mut app,
        Mesh::cube(1.0),
        Transform::from_xyz(0.0, 0.5, 0.0),
        PhongMaterial {
            shininess: 5000.0,
            ..Default::default()
        },
    );
    let after = render(&mut app);
    assert_eq!(before.color, after.color);
    assert_eq!(app.world().resource::<LightingStats>().materials_invalid, 1);
    assert!(matches!(
        app.world().resource::<LightingErrors>().get(bad),
        Some(LightingError::ShininessOutOfRange { value: 5000.0, .. })
    ));
}

#[test]
fn a_zero_sized_target_is_refused_and_rendering_resumes() {
    let ctx = require_gpu!();
    let (mut app, _) = scene(&ctx);
    let before = render(&mut app);
    app.insert_resource(ViewportSize { width: 0, height: H });
    app.update();
    let err = app.world().resource::<LanternRenderer>().last_error.clone();
    assert_eq!(err, Some(lantern::RenderError::ZeroSize { width: 0, height: H }));
    app.insert_resource(ViewportSize { width: W, height: H });
    let after = render(&mut app);
    assert_eq!(before.color, after.color);
}

#[test]
fn budget_keeps_the_brightest_and_counts_the_rest() {
    let ctx = require_gpu!();
    let (mut app, _) = scene(&ctx);
    app.world_mut().resource_mut::<LightingSettings>().max_lights = 1;
    let img = render(&mut app);
    let stats = *app.world().resource::<LightingStats>();
    assert_eq!((stats.lights_kept, stats.lights_dropped), (1, 1), "{stats:?}");
    assert_eq!(img.non_finite_count(), 0);
}

#[test]
fn exposure_scales_every_light_but_not_ambient() {
    let ctx = require_gpu!();
    let (mut app, _) = scene(&ctx);
    let full = render(&mut app);
    app.world_mut().resource_mut::<LightingSettings>().exposure = 0.5;
    let half = render(&mut app);
    compare_with_reference(&mut app, &half).assert_within_target("exposure 0.5");
    // ambient = 0.08 on every covered pixel; the lit part halves.
    for (f, h) in covered_colors(&full).iter().zip(covered_colors(&half)) {
        let want = 0.08 + (f[0] - 0.08) * 0.5;
        assert!((h[0] - want).abs() <= 1e-5 * want.max(1.0), "{} vs {want}", h[0]);
    }
    assert!((lantern::exposure_from_ev100(0.0) - 1.0 / 1.2).abs() < 1e-7);
}

#[test]
fn a_light_array_over_the_buffer_limit_is_reported_not_truncated() {
    let ctx = require_gpu!();
    let (mut app, _) = scene(&ctx);
    let before = render(&mut app);
    // Room for one light only (64 bytes); the scene packs two.
    app.world_mut()
        .resource_mut::<LanternRenderer>()
        .renderer
        .set_max_buffer_bytes(64);
    app.update();
    let stats = *app.world().resource::<LightingStats>();
    assert!(stats.over_buffer_limit, "{stats:?}");
    assert!(matches!(
        app.world().resource::<LanternRenderer>().last_error,
        Some(lantern::RenderError::BufferLimit {
            buffer: "lights",
            bytes: 128,
            limit: 64
        })
    ));
    // Lifting the limit draws the same frame again, and the error clears.
    app.world_mut()
        .resource_mut::<LanternRenderer>()
        .renderer
        .set_max_buffer_bytes(u64::MAX);
    let after = render(&mut app);
    assert_eq!(before.color, after.color);
    assert!(!app.world().resource::<LightingStats>().over_buffer_limit);
}

/// An invalid light stays invalid across frames without a camera: those
/// frames validate no light, and the standing error must not lapse, or the
/// light's unchanged (and never fixed) component would be taken as valid.
#[test]
fn an_invalid_light_stays_out_across_frames_without_a_camera() {
    for path in THREE_PATHS {
        let mut app = bevy_app::App::new();
        app.add_plugins(LanternPlugin::headless(W, H).without_renderer());
        app.world_mut().resource_mut::<LightingSettings>().cull_path = path;
        let camera = (
            Camera::default(),
            Transform::from_xyz(0.0, 4.0, 4.0).looking_at(Vec3::ZERO, Vec3::Y),
        );
        let cam = app.world_mut().spawn(camera).id();
        let bad = app
            .world_mut()
            .spawn((
                PointLight::new(Vec3::new(-1.0, 1.0, 1.0)).with_range(4.0),
                Transform::from_xyz(0.0, 1.0, 0.0),
            ))
            .id();
        app.world_mut().spawn((
            PointLight::new(Vec3::ONE).with_range(4.0),
            Transform::from_xyz(1.0, 1.0, 0.0),
        ));
        for _ in 0..4 {
            app.update();
        }
        let check = |app: &bevy_app::App, when: &str| {
            let stats = *app.world().resource::<LightingStats>();
            assert_eq!(
                (stats.lights_invalid, stats.lights_valid),
                (1, 1),
                "{path:?} {when}: {stats:?}"
            );
            assert!(
                matches!(
                    app.world().resource::<LightingErrors>().get(bad),
                    Some(LightingError::NegativeColor { .. })
                ),
                "{path:?} {when}"
            );
            assert!(
                !app.world().resource::<PackedLights>().entities.contains(&bad),
                "{path:?} {when}: the invalid light is packed"
            );
        };
        check(&app, "before");
        app.world_mut().despawn(cam);
        app.update();
        app.update();
        app.world_mut().spawn(camera);
        for frame in 0..4 {
            app.update();
            check(&app, &format!("frame {frame} after the camera came back"));
        }
    }
}

/// The three `Cull` paths a game picks between (the fourth, `Rebuild`, trusts no change tick).
const THREE_PATHS: [lantern::CullPath; 3] = [
    lantern::CullPath::Fused,
    lantern::CullPath::Indexed,
    lantern::CullPath::Auto,
];

/// A CPU-only app (no renderer) on `Cull` path `path`, and a camera to spawn
/// that looks at the origin from above.
fn cpu_app(path: lantern::CullPath) -> (bevy_app::App, (Camera, Transform)) {
    let mut app = bevy_app::App::new();
    app.add_plugins(LanternPlugin::headless(W, H).without_renderer());
    app.world_mut().resource_mut::<LightingSettings>().cull_path = path;
    let camera = (
        Camera::default(),
        Transform::from_xyz(0.0, 4.0, 4.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
    (app, camera)
}

/// A white point light of range `range` at `at`.
fn spawn_point(app: &mut bevy_app::App, range: f32, at: Vec3) -> Entity {
    let light = (
        PointLight::new(Vec3::ONE).with_range(range),
        Transform::from_translation(at),
    );
    app.world_mut().spawn(light).id()
}

/// A white spot light of range `range` at `at`, shining at the origin.
fn spawn_spot(app: &mut bevy_app::App, range: f32, at: Vec3) -> Entity {
    let light = (
        SpotLight::new(Vec3::ONE).with_range(range),
        Transform::from_translation(at).looking_at(Vec3::ZERO, Vec3::Y),
    );
    app.world_mut().spawn(light).id()
}

/// A light that becomes invalid during a frame without a camera is found
/// invalid when the camera comes back: that frame validated no light, so the
/// change must not be taken as seen (on either path, and for both kinds).
#[test]
fn a_light_broken_while_there_is_no_camera_is_found_when_it_comes_back() {
    for path in THREE_PATHS {
        let (mut app, camera) = cpu_app(path);
        let cam = app.world_mut().spawn(camera).id();
        let point = spawn_point(&mut app, 4.0, Vec3::new(0.0, 1.0, 0.0));
        let spot = spawn_spot(&mut app, 4.0, Vec3::new(1.0, 1.0, 0.0));
        for _ in 0..4 {
            app.update();
        }
        assert_eq!(app.world().resource::<LightingStats>().lights_valid, 2, "{path:?}");
        app.world_mut().despawn(cam);
        app.update();
        app.world_mut().get_mut::<PointLight>(point).unwrap().diffuse = Vec3::new(-1.0, 1.0, 1.0);
        app.world_mut().get_mut::<SpotLight>(spot).unwrap().specular = Vec3::new(f32::NAN, 1.0, 1.0);
        app.update();
        app.update();
        app.world_mut().spawn(camera);
        for frame in 0..3 {
            app.update();
            let stats = *app.world().resource::<LightingStats>();
            assert_eq!(
                (stats.lights_invalid, stats.lights_valid),
                (2, 0),
                "{path:?} frame {frame} after the camera came back: {stats:?}"
            );
            let errors = app.world().resource::<LightingErrors>();
            assert!(
                matches!(errors.get(point), Some(LightingError::NegativeColor { .. })),
                "{path:?} frame {frame}: {:?}",
                errors.get(point)
            );
            assert!(
                matches!(errors.get(spot), Some(LightingError::NonFinite { .. })),
                "{path:?} frame {frame}: {:?}",
                errors.get(spot)
            );
            let packed = app.world().resource::<PackedLights>();
            assert!(
                !packed.entities.contains(&point) && !packed.entities.contains(&spot),
                "{path:?} frame {frame}: an invalid light is packed"
            );
        }
    }
}

/// After a frame, `LightingErrors` holds that frame's errors: a light or a
/// material fixed before a frame has no error after it, on every `Cull`
/// path, while the errors still standing stay; a frame without a camera
/// keeps them all.
#[test]
fn an_error_is_gone_after_the_frame_that_finds_it_fixed() {
    for path in [
        lantern::CullPath::Fused,
        lantern::CullPath::Indexed,
        lantern::CullPath::Rebuild,
    ] {
        let (mut app, camera) = cpu_app(path);
        let cam = app.world_mut().spawn(camera).id();
        let point = spawn_point(&mut app, 4.0, Vec3::new(0.0, 1.0, 0.0));
        let other = spawn_point(&mut app, 4.0, Vec3::new(1.0, 1.0, 0.0));
        let glossy = PhongMaterial::glossy(Vec3::ONE, 0.5, 16.0);
        let bad_material = PhongMaterial {
            shininess: 5000.0,
            ..glossy
        };
        let mesh = spawn_mesh(&mut app, Mesh::cube(1.0), Transform::IDENTITY, bad_material);
        app.world_mut().get_mut::<PointLight>(point).unwrap().diffuse = Vec3::new(f32::NAN, 1.0, 1.0);
        app.world_mut().get_mut::<PointLight>(other).unwrap().specular = Vec3::splat(-1.0);
        app.update();
        let standing = |app: &bevy_app::App| {
            let errors = app.world().resource::<LightingErrors>();
            [point, other, mesh].map(|e| errors.get(e).is_some())
        };
        assert_eq!(standing(&app), [true, true, true], "{path:?}");
        // A frame without a camera validates nothing and keeps every error.
        app.world_mut().despawn(cam);
        app.update();
        assert_eq!(standing(&app), [true, true, true], "{path:?} without a camera");
        let cam = app.world_mut().spawn(camera).id();
        app.update();
        assert_eq!(standing(&app), [true, true, true], "{path:?} with the camera back");
        // The first light and the material are fixed: gone after the next frame.
        app.world_mut().get_mut::<PointLight>(point).unwrap().diffuse = Vec3::ONE;
        *app.world_mut().get_mut::<PhongMaterial>(mesh).unwrap() = glossy;
        app.update();
        assert_eq!(standing(&app), [false, true, false], "{path:?} after the fix");
        let stats = *app.world().resource::<LightingStats>();
        assert_eq!(
            (stats.lights_valid, stats.lights_invalid, stats.materials_invalid),
            (1, 1, 0),
            "{path:?}"
        );
        // Despawned: gone after the next frame too.
        app.world_mut().despawn(other);
        app.update();
        assert_eq!(standing(&app), [false, false, false], "{path:?} after the despawn");
        assert!(app.world().resource::<LightingErrors>().is_empty(), "{path:?}");
        // A lamp: one entity that is a light and a drawable, both invalid, keeps both errors.
        let lamp = spawn_mesh(
            &mut app,
            Mesh::cube(0.2),
            Transform::from_xyz(0.0, 1.5, 0.0),
            bad_material,
        );
        app.world_mut()
            .entity_mut(lamp)
            .insert(PointLight::new(Vec3::new(-1.0, 1.0, 1.0)).with_range(4.0));
        for _ in 0..2 {
            app.update();
            let errors = app.world().resource::<LightingErrors>();
            let mut kinds: Vec<_> = errors.iter().map(|e| (e.entity(), std::mem::discriminant(e))).collect();
            kinds.dedup();
            assert_eq!(kinds.len(), 2, "{path:?}: {:?}", errors.iter().collect::<Vec<_>>());
            assert!(
                matches!(errors.get(lamp), Some(LightingError::NegativeColor { .. })),
                "{path:?}"
            );
        }
        *app.world_mut().get_mut::<PhongMaterial>(lamp).unwrap() = glossy;
        app.update();
        let errors = app.world().resource::<LightingErrors>();
        assert_eq!(errors.len(), 1, "{path:?}");
        assert!(
            matches!(errors.get(lamp), Some(LightingError::NegativeColor { .. })),
            "{path:?}"
        );
        app.world_mut().despawn(cam);
    }
}

/// Lights out of view whose exposed colour overflows once the exposure
/// rises are reported on the frame it rises, even though nothing about them
/// changed and the fused pass's batched test passes them over; they come
/// back when it falls, and an exposure changed while there is no camera
/// counts the same. On every path: the indexed path keeps the colours before
/// the exposure, and must still see that the brightest light overflows, and
/// that the lights invalid at one exposure mend at another.
#[test]
fn an_exposure_that_overflows_lights_out_of_view_reports_them() {
    for path in THREE_PATHS {
        let (mut app, camera) = cpu_app(path);
        let cam = app.world_mut().spawn(camera).id();
        // 64 bright lights behind the camera (out of view), 8 ordinary ones in view.
        for i in 0..64 {
            app.world_mut().spawn((
                PointLight::new(Vec3::splat(6e11)).with_range(1.0),
                Transform::from_xyz(i as f32 * 0.5 - 16.0, 4.0, 30.0),
            ));
        }
        for i in 0..8 {
            app.world_mut().spawn((
                PointLight::new(Vec3::ONE).with_range(2.0),
                Transform::from_xyz(i as f32 - 4.0, 0.5, 0.0),
            ));
        }
        let invalid = |app: &mut bevy_app::App, exposure: f32| {
            app.world_mut().resource_mut::<LightingSettings>().exposure = exposure;
            app.update();
            let s = *app.world().resource::<LightingStats>();
            assert_eq!(s.lights_visible, 8, "{path:?}: {s:?}");
            if s.lights_invalid > 0 {
                let too_large = app
                    .world()
                    .resource::<LightingErrors>()
                    .iter()
                    .filter(|e| matches!(e, LightingError::TooLarge { .. }))
                    .count();
                assert_eq!(too_large, s.lights_invalid, "{path:?}: {s:?}");
            }
            s.lights_invalid
        };
        // Exposures that differ but keep every light in range (the indexed
        // path's records stand), then one past what the bright lights allow.
        for (frame, e) in [1.0, 1.25, 1.0].into_iter().enumerate() {
            assert_eq!(invalid(&mut app, e), 0, "{path:?}: frame {frame} at exposure {e}");
        }
        for frame in 0..3 {
            assert_eq!(invalid(&mut app, 2.0), 64, "{path:?}: frame {frame} at exposure 2");
        }
        for frame in 0..3 {
            assert_eq!(invalid(&mut app, 1.0), 0, "{path:?}: frame {frame} back at exposure 1");
        }
        app.world_mut().despawn(cam);
        app.world_mut().resource_mut::<LightingSettings>().exposure = 2.0;
        app.update();
        app.world_mut().spawn(camera);
        for frame in 0..3 {
            assert_eq!(
                invalid(&mut app, 2.0),
                64,
                "{path:?}: frame {frame} after the camera came back at exposure 2"
            );
        }
    }
}

/// A light component changed without change detection
/// (`bypass_change_detection`) is seen by [`lantern::CullPath::Rebuild`],
/// which trusts no change tick: a colour made NaN that way is reported and
/// the light left out, and the light comes back when the colour is mended
/// the same way. (The other paths take an unchanged tick to mean an
/// unchanged light; `CullPath::Rebuild` is for games that bypass it.)
#[test]
fn the_rebuild_path_sees_a_light_changed_without_change_detection() {
    let (mut app, camera) = cpu_app(lantern::CullPath::Rebuild);
    app.world_mut().spawn(camera);
    // Enough lights out of view that the batched test would pass them over.
    for i in 0..40 {
        app.world_mut().spawn((
            PointLight::new(Vec3::ONE).with_range(1.0),
            Transform::from_xyz(i as f32 - 20.0, 4.0, 30.0),
        ));
    }
    let near = spawn_point(&mut app, 2.0, Vec3::new(0.0, 0.5, 0.0));
    let far = spawn_point(&mut app, 1.0, Vec3::new(0.0, 4.0, 40.0));
    for _ in 0..3 {
        app.update();
    }
    assert_eq!(app.world().resource::<LightingStats>().lights_invalid, 0);
    for e in [near, far] {
        let mut l = app.world_mut().get_mut::<PointLight>(e).unwrap();
        l.bypass_change_detection().diffuse = Vec3::new(f32::NAN, 1.0, 1.0);
    }
    for frame in 0..3 {
        app.update();
        let s = *app.world().resource::<LightingStats>();
        assert_eq!(s.lights_invalid, 2, "frame {frame}: {s:?}");
        let errors = app.world().resource::<LightingErrors>();
        for e in [near, far] {
            assert!(
                matches!(errors.get(e), Some(LightingError::NonFinite { .. })),
                "frame {frame}"
            );
        }
        assert!(
            !app.world().resource::<PackedLights>().entities.contains(&near),
            "frame {frame}"
        );
    }
    for e in [near, far] {
        let mut l = app.world_mut().get_mut::<PointLight>(e).unwrap();
        l.bypass_change_detection().diffuse = Vec3::ONE;
    }
    app.update();
    assert_eq!(app.world().resource::<LightingStats>().lights_invalid, 0);
    assert!(app.world().resource::<PackedLights>().entities.contains(&near));
}

/// A spot light whose component is unchanged has only its transform checked
/// by the fused pass; an edit to the component is still validated in full.
/// On every path: an edit to invalid cone angles is reported and the light
/// left out on that frame, a rotation made NaN (component untouched) too,
/// and the light comes back once each is mended. Moving neighbours keep the
/// frames busy, as in a game loop.
#[test]
fn a_spot_light_is_checked_in_full_when_edited_and_by_its_transform_otherwise() {
    for path in THREE_PATHS {
        let (mut app, camera) = cpu_app(path);
        app.world_mut().spawn(camera);
        let spot = spawn_spot(&mut app, 4.0, Vec3::new(1.0, 1.0, 0.0));
        let others: Vec<Entity> = (0..20)
            .map(|i| spawn_spot(&mut app, 2.0, Vec3::new(i as f32 * 0.2 - 2.0, 0.5, 0.0)))
            .collect();
        let mut frame = 0;
        let mut step = |app: &mut bevy_app::App| {
            frame += 1;
            for &e in &others {
                app.world_mut().get_mut::<Transform>(e).unwrap().translation.z = 0.01 * frame as f32;
            }
            app.update();
            let kept = app.world().resource::<PackedLights>().entities.contains(&spot);
            let error = app.world().resource::<LightingErrors>().get(spot).cloned();
            (kept, error)
        };
        for _ in 0..4 {
            assert_eq!(step(&mut app), (true, None), "{path:?}");
        }
        app.world_mut().get_mut::<SpotLight>(spot).unwrap().outer_angle = 2.0;
        for _ in 0..3 {
            let (kept, error) = step(&mut app);
            assert!(!kept, "{path:?}");
            assert!(
                matches!(error, Some(LightingError::InvalidConeAngles { .. })),
                "{path:?}: {error:?}"
            );
        }
        app.world_mut().get_mut::<SpotLight>(spot).unwrap().outer_angle = 0.6;
        assert_eq!(step(&mut app), (true, None), "{path:?}");
        for _ in 0..3 {
            assert_eq!(step(&mut app), (true, None), "{path:?}");
        }
        let good = *app.world().get::<Transform>(spot).unwrap();
        app.world_mut().get_mut::<Transform>(spot).unwrap().rotation = Quat::from_xyzw(f32::NAN, 0.0, 0.0, 1.0);
        for _ in 0..3 {
            let (kept, error) = step(&mut app);
            assert!(!kept, "{path:?}");
            assert_eq!(
                error,
                Some(LightingError::NonFinite {
                    entity: spot,
                    field: "GlobalTransform.rotation"
                }),
                "{path:?}"
            );
        }
        *app.world_mut().get_mut::<Transform>(spot).unwrap() = good;
        assert_eq!(step(&mut app), (true, None), "{path:?}");
    }
}
