//! Single-sided drawables (`SingleSided`): back faces are culled, front
//! faces drawn, under a mirroring transform too; double-sided ones draw both.
//! With the depth-aware tile lists the pre-pass culls the same faces, so a
//! culled face hides nothing behind it. Rendered through wgpu and read back.

use bevy_app::App;
use bevy_ecs::entity::Entity;
use glam::Vec3;
use lantern::prelude::*;
use lantern::{FrameImage, LightLists};

const W: u32 = 64;
const H: u32 = 48;

/// A camera 3 units above (`from_above`) or below the origin, looking at it,
/// a point light on its side, and the lists chosen (the depth-aware lists
/// run the depth pre-pass).
fn app(ctx: &lantern::GpuContext, from_above: bool, lists: LightLists) -> App {
    let mut app = lantern_tests::app(ctx, W, H);
    app.world_mut().resource_mut::<LightingSettings>().light_lists = lists;
    let y = if from_above { 3.0 } else { -3.0 };
    lantern_tests::set_camera(
        &mut app,
        Camera::default(),
        Transform::from_xyz(0.0, y, 0.01).looking_at(Vec3::ZERO, Vec3::Y),
    );
    app.world_mut().spawn((
        PointLight::new(Vec3::splat(5.0)).with_range(20.0),
        Transform::from_xyz(0.5, y * 0.5, 0.5),
    ));
    app
}

/// A 12×12 plane facing +Y (its front faces counter-clockwise seen from above) at height `y`.
fn plane(app: &mut App, t: Transform, single_sided: bool) -> Entity {
    let mesh = app.world_mut().resource_mut::<Meshes>().add(Mesh::plane(12.0, 2));
    let mut e = app.world_mut().spawn((mesh, t, PhongMaterial::matte(Vec3::splat(0.8))));
    if single_sided {
        e.insert(SingleSided);
    }
    e.id()
}

/// How many pixels show `e`.
fn pixels_of(app: &App, image: &FrameImage, e: Entity) -> usize {
    lantern_tests::drawn_entities(app, image)
        .iter()
        .filter(|&&d| d == Some(e))
        .count()
}

const LISTS: [LightLists; 2] = [LightLists::Clustered, LightLists::DepthAware];

#[test]
fn a_single_sided_plane_shows_its_front_and_not_its_back() {
    let ctx = lantern_tests::require_gpu!();
    for lists in LISTS {
        for (from_above, single_sided, visible) in [
            (true, true, true),
            (false, true, false),
            (true, false, true),
            (false, false, true),
        ] {
            let mut app = app(&ctx, from_above, lists);
            let p = plane(&mut app, Transform::IDENTITY, single_sided);
            let image = lantern_tests::render(&mut app);
            let n = pixels_of(&app, &image, p);
            let case = format!(
                "{lists:?}, seen from {}, single-sided {single_sided}",
                if from_above { "above" } else { "below" }
            );
            println!("{case}: {n} pixels");
            if visible {
                // The plane fills the view from 3 units away.
                assert_eq!(n, (W * H) as usize, "{case}: the plane covers the view");
                if from_above {
                    // Its front faces the light (from below, the light is behind the plane).
                    let lit = lantern_tests::covered_colors(&image)
                        .iter()
                        .filter(|c| c[0] > 0.0)
                        .count();
                    assert_eq!(lit, (W * H) as usize, "{case}: it is lit");
                }
            } else {
                assert_eq!(n, 0, "{case}: the back face is culled");
                assert!(
                    image.color.iter().all(|c| c[..3] == [0.0; 3]),
                    "{case}: nothing else is drawn"
                );
            }
            assert!(image.color.iter().flatten().all(|x| x.is_finite()));
        }
    }
}

#[test]
fn a_mirrored_single_sided_plane_still_shows_its_front() {
    let ctx = lantern_tests::require_gpu!();
    for lists in LISTS {
        for from_above in [true, false] {
            let mut app = app(&ctx, from_above, lists);
            // Mirrored in X: the triangles' winding flips, the front still faces +Y.
            let p = plane(&mut app, Transform::from_scale(Vec3::new(-1.0, 1.0, 1.0)), true);
            let image = lantern_tests::render(&mut app);
            let n = pixels_of(&app, &image, p);
            let want = if from_above { (W * H) as usize } else { 0 };
            assert_eq!(
                n, want,
                "{lists:?}, from above {from_above}: {n} pixels of the mirrored plane"
            );
        }
    }
}

#[test]
fn what_lies_behind_a_culled_face_is_drawn() {
    let ctx = lantern_tests::require_gpu!();
    let mut floors = Vec::new();
    for lists in LISTS {
        let mut app = app(&ctx, true, lists);
        // A single-sided plane turned face down between the camera and a floor:
        // the camera sees its back, which is culled, and the floor through it.
        let lid = plane(
            &mut app,
            Transform::from_xyz(0.0, 1.0, 0.0).with_rotation(glam::Quat::from_rotation_x(std::f32::consts::PI)),
            true,
        );
        let floor = plane(
            &mut app,
            Transform::from_xyz(0.0, -0.5, 0.0).with_scale(Vec3::splat(3.0)),
            false,
        );
        let image = lantern_tests::render(&mut app);
        assert_eq!(pixels_of(&app, &image, lid), 0, "{lists:?}: the lid's back is culled");
        assert_eq!(
            pixels_of(&app, &image, floor),
            (W * H) as usize,
            "{lists:?}: the floor shows through it"
        );
        let stats = *app.world().resource::<LightingStats>();
        assert_eq!(stats.draws, 2, "{lists:?}: both are drawn (culling is per face)");
        floors.push(image);
    }
    // The depth pre-pass culls as the shading pass does: the same image on both lists.
    assert!(
        lantern_tests::max_rel_diff(&floors[0], &floors[1]) <= 1e-5,
        "cluster and tile lists agree: {}",
        lantern_tests::max_rel_diff(&floors[0], &floors[1])
    );
}
