//! Drawables outside the view frustum are left out before the vertex stage
//! (`LightingSettings::cull_objects`, on by default), and the image is bit
//! for bit the one drawn without culling: same colour, same AOVs, the same
//! entity at every pixel. Per-pixel and per-vertex shading both.

use bevy_app::App;
use glam::Vec3;
use lantern::prelude::*;

fn scene(ctx: &lantern::GpuContext, mode: ShadingMode) -> App {
    let mut app = lantern_tests::app(ctx, 160, 90);
    app.world_mut().resource_mut::<LightingSettings>().shading = mode;
    lantern_tests::showcase(&mut app, Vec3::ZERO);
    lantern_tests::set_camera(
        &mut app,
        Camera::default(),
        Transform::from_xyz(0.0, 3.0, 8.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
    // Cubes all around the camera: in front, behind, above, below, beside,
    // some straddling the edges of the view.
    let cube = app.world_mut().resource_mut::<Meshes>().add(Mesh::cube(0.6));
    for i in 0..400 {
        let f = i as f32;
        let angle = f * 0.618 * std::f32::consts::TAU;
        let r = 2.0 + (f * 0.37).fract() * 30.0;
        let p = Vec3::new(angle.cos() * r, -4.0 + (f * 0.23).fract() * 12.0, 8.0 + angle.sin() * r);
        let color = Vec3::new(0.3 + (f * 0.11).fract() * 0.6, 0.5, 0.8 - (f * 0.07).fract() * 0.5);
        app.world_mut().spawn((
            cube,
            Transform::from_translation(p).with_scale(Vec3::splat(0.5 + (f * 0.13).fract() * 2.0)),
            PhongMaterial::glossy(color, 0.3, 16.0),
        ));
    }
    app
}

use lantern_tests::drawn_entities as entities;

fn bits(v: &[[f32; 4]], xyz_only: bool) -> Vec<u32> {
    v.iter()
        .flat_map(|c| {
            c[..if xyz_only { 3 } else { 4 }]
                .iter()
                .map(|x| x.to_bits())
                .collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn culled_drawables_change_no_pixel() {
    let ctx = lantern_tests::require_gpu!();
    for mode in [ShadingMode::PerPixel, ShadingMode::PerVertex] {
        let mut app = scene(&ctx, mode);
        let culled = lantern_tests::render(&mut app);
        let (n_culled, drawn) = {
            let s = app.world().resource::<LightingStats>();
            (s.objects_culled, s.draws)
        };
        let who_culled = entities(&app, &culled);
        app.world_mut().resource_mut::<LightingSettings>().cull_objects = false;
        let all = lantern_tests::render(&mut app);
        let s = app.world().resource::<LightingStats>();
        assert_eq!(s.objects_culled, 0);
        println!("{mode:?}: {n_culled} of {} drawables culled, {drawn} drawn", s.draws);
        assert!(
            n_culled > 150,
            "{mode:?}: most cubes are out of view ({n_culled} culled)"
        );
        assert_eq!(drawn + n_culled, s.draws, "every drawable is drawn or culled");
        assert!(
            drawn > 20,
            "{mode:?}: the showcase and the cubes in view are drawn ({drawn})"
        );
        assert_eq!(
            bits(&culled.color, false),
            bits(&all.color, false),
            "{mode:?}: colour differs"
        );
        assert_eq!(
            bits(&culled.normal, true),
            bits(&all.normal, true),
            "{mode:?}: normals differ"
        );
        assert_eq!(
            bits(&culled.albedo, true),
            bits(&all.albedo, true),
            "{mode:?}: albedo differs"
        );
        assert_eq!(
            bits(&culled.position, true),
            bits(&all.position, true),
            "{mode:?}: positions differ"
        );
        assert_eq!(
            who_culled,
            entities(&app, &all),
            "{mode:?}: another entity at some pixel"
        );
        assert_eq!(culled.non_finite_count(), 0);
    }
}
