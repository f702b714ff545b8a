//! A repro matrix of light-culling failures known from other engines. Each
//! scene is rendered with the depth-aware tile lists (the default), with the
//! cluster lists, both again with exact cells (`LightingSettings::exact_cells`),
//! and brute force (one cluster holding every kept light: the same lights with
//! the same culling radii, no culling beyond them), and the images must agree
//! within 1e-5 at every pixel. A light lost by either
//! culling path shows up as a difference.

use bevy_app::App;
use glam::Vec3;
use lantern::LightLists;
use lantern::prelude::*;
use lantern_tests::*;

fn floor_and_ball(app: &mut App) {
    app.insert_resource(AmbientLight {
        color: Vec3::splat(0.02),
    });
    spawn_mesh(
        app,
        Mesh::plane(40.0, 32),
        Transform::IDENTITY,
        PhongMaterial::glossy(Vec3::splat(0.7), 0.3, 16.0),
    );
    spawn_mesh(
        app,
        Mesh::uv_sphere(1.0, 32, 16),
        Transform::from_xyz(0.0, 1.0, 0.0),
        PhongMaterial::glossy(Vec3::new(0.8, 0.5, 0.3), 0.5, 64.0),
    );
}

/// Renders with tile lists, cluster lists and brute force; returns the worst relative difference.
fn compare(app: &mut App, label: &str) -> f32 {
    let mut images = Vec::new();
    for (lists, grid, exact_cells) in [
        (LightLists::DepthAware, ClusterGrid::default(), false),
        (LightLists::Clustered, ClusterGrid::default(), false),
        (LightLists::Clustered, ClusterGrid::BRUTE_FORCE, false),
        (LightLists::Clustered, ClusterGrid::default(), true),
        (LightLists::DepthAware, ClusterGrid::default(), true),
    ] {
        {
            let mut s = app.world_mut().resource_mut::<LightingSettings>();
            s.light_lists = lists;
            s.grid = grid;
            s.exact_cells = exact_cells;
        }
        images.push(render(app));
    }
    let stats = *app.world().resource::<LightingStats>();
    let brute = &images[2];
    let lit = brute
        .color
        .iter()
        .zip(&brute.position)
        .filter(|(c, p)| p[3] > 0.5 && c[0] + c[1] + c[2] > 0.2)
        .count();
    let mut worst = 0.0f32;
    for (name, img) in [
        ("tile lists", &images[0]),
        ("cluster lists", &images[1]),
        ("exact-cell cluster lists", &images[3]),
        ("exact-cell tile lists", &images[4]),
    ] {
        assert!(
            img.color.iter().flatten().all(|v| v.is_finite()),
            "{label}: {name}: NaN or inf"
        );
        let max = max_rel_diff(img, brute);
        println!(
            "{label}: {name} vs brute force: max rel diff {max:.2e} ({} lights kept, {lit} lit pixels)",
            stats.lights_kept
        );
        assert!(max <= 1e-5, "{label}: {name} differ from brute force by {max}");
        worst = worst.max(max);
    }
    assert!(
        lit > 100,
        "{label}: the scene is not lit ({lit} pixels), so the comparison shows nothing"
    );
    let mut s = app.world_mut().resource_mut::<LightingSettings>();
    (s.light_lists, s.grid, s.exact_cells) = (LightLists::DepthAware, ClusterGrid::default(), false);
    worst
}

fn look(app: &mut App, camera: Camera, eye: Vec3, at: Vec3) {
    set_camera(app, camera, Transform::from_translation(eye).looking_at(at, Vec3::Y));
}

#[test]
fn orthographic_camera_with_spot_lights() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, 320, 180);
    floor_and_ball(&mut app);
    for i in 0..12 {
        let x = i as f32 * 1.5 - 8.0;
        app.world_mut().spawn((
            SpotLight::new(Vec3::new(0.8, 0.7, 0.4))
                .with_angles(0.1, 0.4)
                .with_range(5.0),
            Transform::from_xyz(x, 2.5, 1.0).looking_at(Vec3::new(x + 0.5, 0.0, 0.0), Vec3::Y),
        ));
    }
    look(
        &mut app,
        Camera::orthographic(6.0, 0.1, 60.0),
        Vec3::new(3.0, 8.0, 10.0),
        Vec3::ZERO,
    );
    compare(&mut app, "orthographic + spots");
}

#[test]
fn wide_150_degree_field_of_view() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, 320, 180);
    floor_and_ball(&mut app);
    for i in 0..40 {
        let a = i as f32 * 0.157;
        app.world_mut().spawn((
            PointLight::new(Vec3::new(0.6, 0.5, 0.8)).with_range(2.5),
            Transform::from_xyz(4.0 * a.cos(), 0.5, 4.0 * a.sin()),
        ));
    }
    look(
        &mut app,
        Camera::perspective(150f32.to_radians(), 0.05, 100.0),
        Vec3::new(0.0, 2.0, 3.0),
        Vec3::new(0.0, 0.5, 0.0),
    );
    compare(&mut app, "150° fov");
}

#[test]
fn spot_cone_grazing_a_tile_corner() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, 320, 180);
    floor_and_ball(&mut app);
    // Narrow cones whose rims pass just by the corners of the 10 px cluster
    // columns (32 x 18 over 320 x 180) and the 4 px tiles.
    for i in 0..9 {
        let x = -2.0 + i as f32 * 0.5;
        app.world_mut().spawn((
            SpotLight::new(Vec3::splat(40.0))
                .with_angles(0.02, 0.05)
                .with_range(12.0),
            Transform::from_xyz(x, 6.0, 0.2 * i as f32).looking_at(Vec3::new(x + 0.013 * i as f32, 0.0, 0.0), Vec3::Y),
        ));
    }
    look(&mut app, Camera::default(), Vec3::new(0.0, 7.0, 6.0), Vec3::ZERO);
    compare(&mut app, "spot grazing a tile corner");
}

#[test]
fn point_light_just_behind_the_near_plane() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, 320, 180);
    floor_and_ball(&mut app);
    let eye = Vec3::new(0.0, 1.2, 3.0);
    look(
        &mut app,
        Camera::perspective(1.0, 0.5, 50.0),
        eye,
        Vec3::new(0.0, 1.0, 0.0),
    );
    // Behind the near plane, its range reaching the ball in front of it.
    let forward = (Vec3::new(0.0, 1.0, 0.0) - eye).normalize();
    app.world_mut().spawn((
        PointLight::new(Vec3::splat(2.0)).with_range(3.0),
        Transform::from_translation(eye + forward * 0.45),
    ));
    app.world_mut().spawn((
        PointLight::new(Vec3::new(1.0, 0.3, 0.3)).with_range(3.5),
        Transform::from_translation(eye - forward * 0.3),
    ));
    compare(&mut app, "point light behind the near plane");
}

#[test]
fn light_far_beyond_the_last_slice() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, 320, 180);
    floor_and_ball(&mut app);
    // The far plane at 30: the light sits at 45, its range reaching back into the view.
    app.world_mut().spawn((
        PointLight::new(Vec3::splat(400.0)).with_range(40.0),
        Transform::from_xyz(0.0, 3.0, -40.0),
    ));
    look(
        &mut app,
        Camera::perspective(1.0, 0.1, 30.0),
        Vec3::new(0.0, 2.0, 5.0),
        Vec3::new(0.0, 0.5, -5.0),
    );
    compare(&mut app, "light beyond the last slice");
}

#[test]
fn light_range_equal_to_its_distance_to_the_surface() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, 320, 180);
    floor_and_ball(&mut app);
    // Range exactly the height above the floor: it touches the floor at one point.
    for (i, h) in [0.5f32, 1.0, 2.0, 3.0].into_iter().enumerate() {
        let x = i as f32 * 3.0 - 4.5;
        app.world_mut().spawn((
            PointLight::new(Vec3::splat(3.0)).with_range(h),
            Transform::from_xyz(x, h, 3.0),
        ));
        // And one a hair closer, which lights a small disc.
        app.world_mut().spawn((
            PointLight::new(Vec3::splat(3.0)).with_range(h * 1.05),
            Transform::from_xyz(x, h, 5.0),
        ));
    }
    look(
        &mut app,
        Camera::default(),
        Vec3::new(0.0, 5.0, 11.0),
        Vec3::new(0.0, 0.0, 3.0),
    );
    compare(&mut app, "range equal to the distance");
}

#[test]
fn ten_thousand_lights_in_one_tile() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, 320, 180);
    floor_and_ball(&mut app);
    app.world_mut().resource_mut::<LightingSettings>().max_lights = 100_000;
    // 10,000 ranged lights packed into a few centimetres over one spot of
    // the floor: a handful of pixels, one tile, one cluster column.
    let mut rng = lantern_tests::rng::Rng(7);
    for _ in 0..10_000 {
        let p = Vec3::new(rng.range(0.0, 0.04), rng.range(0.05, 0.09), rng.range(0.0, 0.04));
        app.world_mut().spawn((
            PointLight::new(Vec3::splat(0.0004)).with_range(0.3),
            Transform::from_translation(p + Vec3::new(2.0, 0.0, 2.0)),
        ));
    }
    look(
        &mut app,
        Camera::default(),
        Vec3::new(2.0, 4.0, 6.0),
        Vec3::new(2.0, 0.0, 2.0),
    );
    compare(&mut app, "10,000 lights in one tile");
}
