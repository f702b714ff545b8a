//! Pipeline specialization changes speed, never the image: a frame rendered
//! with every `HAS_*` flag forced on (the generic pipeline, see
//! `lantern::render::ForcedFeatures`) equals the specialized frame within f32
//! rounding, per pixel and per vertex, on scenes that leave some flag out
//! (no spot lights, matte draws next to glossy ones, untextured draws).

use glam::Vec3;
use lantern::prelude::*;
use lantern::render::ForcedFeatures;
use lantern_tests::*;

fn render_with(app: &mut bevy_app::App, forced: ForcedFeatures) -> lantern::FrameImage {
    app.world_mut()
        .resource_mut::<LanternRenderer>()
        .renderer
        .set_forced_features(forced);
    render(app)
}

#[test]
fn the_generic_pipeline_draws_the_same_image() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, 160, 90);
    // A glossy floor, a matte cube, point and directional lights only: the
    // specialized pipelines leave out HAS_SPOT and HAS_TEXTURE everywhere and
    // HAS_SPECULAR for the cube.
    spawn_mesh(
        &mut app,
        Mesh::plane(6.0, 12),
        Transform::IDENTITY,
        PhongMaterial::glossy(Vec3::splat(0.6), 0.5, 32.0),
    );
    spawn_mesh(
        &mut app,
        Mesh::cube(1.0),
        Transform::from_xyz(0.0, 0.5, 0.0),
        PhongMaterial::matte(Vec3::new(0.8, 0.4, 0.2)),
    );
    app.world_mut().spawn((
        PointLight::new(Vec3::splat(3.0)).with_range(6.0),
        Transform::from_xyz(1.0, 2.0, 1.0),
    ));
    app.world_mut().spawn((
        DirectionalLight::new(Vec3::splat(0.2)),
        Transform::IDENTITY.looking_to(Vec3::new(-0.3, -1.0, -0.2), Vec3::Y),
    ));
    set_camera(
        &mut app,
        Camera::default(),
        Transform::from_xyz(0.0, 3.0, 4.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
    for mode in [ShadingMode::PerPixel, ShadingMode::PerVertex] {
        app.world_mut().resource_mut::<LightingSettings>().shading = mode;
        let specialized = render_with(&mut app, ForcedFeatures::NONE);
        let keys = |app: &bevy_app::App| {
            let r = &app.world().resource::<LanternRenderer>().renderer;
            let mut k: Vec<_> = r.pipeline_keys().into_iter().filter(|k| k.mode == mode).collect();
            k.sort_by_key(|k| format!("{k:?}"));
            k
        };
        // Specialized: no spot, no texture, and the matte cube without the specular term.
        let before = keys(&app);
        assert!(before.iter().all(|k| !k.kinds.spot && !k.textured), "{before:?}");
        assert!(before.iter().any(|k| !k.specular), "{before:?}");
        let generic = render_with(&mut app, ForcedFeatures::ALL);
        let added: Vec<_> = keys(&app).into_iter().filter(|k| !before.contains(k)).collect();
        assert_eq!(added.len(), 1, "one generic pipeline for every draw: {added:?}");
        let k = added[0];
        assert!(k.kinds.directional && k.kinds.point && k.kinds.spot && k.specular && k.textured);
        let kinds = app.world().resource::<lantern::PackedLights>().kinds;
        assert!(kinds.point && kinds.directional && !kinds.spot, "{kinds:?}");
        let diff = max_rel_diff(&generic, &specialized);
        println!("{mode:?}: generic vs specialized max rel diff {diff:.3e}");
        assert!(
            diff <= 1e-6,
            "{mode:?}: the generic pipeline changed the image by {diff}"
        );
        assert!(covered_colors(&generic).len() > 5000);
        if mode == ShadingMode::PerPixel {
            compare_with_reference(&mut app, &generic).assert_within_target("generic pipeline");
        }
    }
    assert_eq!(
        app.world().resource::<LanternRenderer>().renderer.forced_features(),
        ForcedFeatures::ALL
    );
}
