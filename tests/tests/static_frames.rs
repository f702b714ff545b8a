//! Frames in which nothing changed, rendered on the GPU: the showcase plus a
//! grid of small point lights, in an app whose `Cull` picks its path
//! ([`CullPath::Auto`]) and one that always takes the fused pass. Once the
//! world stands still, the auto app takes the indexed path and reuses the
//! whole frame, so a static frame uploads 0 bytes
//! ([`LightingStats::bytes_uploaded`]), and both apps' images stay
//! bit-identical through still frames, a moved light, a moved camera, and
//! still frames again.

use glam::Vec3;
use lantern::prelude::*;
use lantern::{CullPath, FrameImage};
use lantern_tests::{app, render, require_gpu, set_camera, showcase};

fn scene(ctx: &lantern::GpuContext, path: CullPath) -> bevy_app::App {
    let mut a = app(ctx, 160, 90);
    showcase(&mut a, Vec3::ZERO);
    a.world_mut().resource_mut::<LightingSettings>().cull_path = path;
    let w = a.world_mut();
    for i in 0..200 {
        let (x, z) = ((i % 20) as f32 * 0.7 - 7.0, (i / 20) as f32 * 0.7 - 3.5);
        w.spawn((
            PointLight::new(Vec3::new(0.2, 0.15 + (i % 3) as f32 * 0.05, 0.1)).with_range(0.9),
            Transform::from_xyz(x, 0.3, z),
        ));
    }
    set_camera(
        &mut a,
        Camera::perspective(0.9, 0.1, 60.0),
        Transform::from_xyz(0.0, 5.0, 9.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
    a
}

fn stats(a: &bevy_app::App) -> LightingStats {
    *a.world().resource::<LightingStats>()
}

/// Renders one frame in both apps; asserts the images are bit-identical.
fn frame(auto: &mut bevy_app::App, fused: &mut bevy_app::App, what: &str) -> FrameImage {
    let (ia, ib) = (render(auto), render(fused));
    let bits = |i: &FrameImage| i.color.iter().flatten().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert!(bits(&ia) == bits(&ib), "{what}: the two paths' images differ");
    assert!(ia.color.iter().any(|c| c[0] > 0.0), "{what}: something is lit");
    ia
}

fn move_first_point_light(a: &mut bevy_app::App) {
    let w = a.world_mut();
    let e = w
        .query_filtered::<bevy_ecs::entity::Entity, bevy_ecs::query::With<PointLight>>()
        .iter(w)
        .next()
        .unwrap();
    w.get_mut::<Transform>(e).unwrap().translation += Vec3::new(0.5, 0.2, 0.0);
}

#[test]
fn a_static_frame_uploads_nothing_and_both_paths_draw_the_same() {
    let ctx = require_gpu!();
    let (mut auto, mut fused) = (scene(&ctx, CullPath::Auto), scene(&ctx, CullPath::Fused));
    // The spawn frame changes everything; then the world stands still (the
    // fused pass counts changes on one frame in `COUNT_EVERY` while many change).
    for i in 0..lantern::systems::cull::COUNT_EVERY + 3 {
        frame(&mut auto, &mut fused, &format!("start {i}"));
    }
    let s = stats(&auto);
    assert!(s.indexed, "after still frames the auto app takes the indexed path");
    assert_eq!(s.lights_changed, Some(0));
    assert_eq!(s.bytes_uploaded, 0, "a static frame uploads nothing: {s:?}");
    assert!(s.lights_kept > 50, "{s:?}");
    assert_eq!(
        stats(&fused).bytes_uploaded,
        0,
        "the fused pass rebuilds the same arrays"
    );
    let (k, p) = (stats(&auto), stats(&fused));
    assert_eq!(
        (k.lights_visible, k.lights_kept, k.cluster_light_pairs),
        (p.lights_visible, p.lights_kept, p.cluster_light_pairs)
    );

    // One light moves: its record is re-uploaded, on the indexed path still.
    move_first_point_light(&mut auto);
    move_first_point_light(&mut fused);
    frame(&mut auto, &mut fused, "a light moved");
    let s = stats(&auto);
    assert!(s.indexed && s.lights_changed == Some(1), "{s:?}");
    assert!(s.bytes_uploaded > 0, "the moved light is uploaded");
    frame(&mut auto, &mut fused, "still after the move");
    assert_eq!(stats(&auto).bytes_uploaded, 0);

    // The camera moves: the frame is recomputed (and uploaded), then still again.
    for a in [&mut auto, &mut fused] {
        set_camera(
            a,
            Camera::perspective(0.9, 0.1, 60.0),
            Transform::from_xyz(2.0, 4.0, 8.0).looking_at(Vec3::ZERO, Vec3::Y),
        );
    }
    frame(&mut auto, &mut fused, "the camera moved");
    assert!(stats(&auto).bytes_uploaded > 0);
    frame(&mut auto, &mut fused, "still after the camera moved");
    let s = stats(&auto);
    assert!(s.indexed && s.bytes_uploaded == 0, "{s:?}");
}
