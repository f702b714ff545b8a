//! Orthographic cluster layouts on the CPU: box tiles and linear slices
//! against the lookup the fragment shader makes, over thousands of random
//! scenes (near planes at 0, far planes up to 1e4 beyond them, lights behind
//! the camera, beyond the far plane and the sides, spot cones from every
//! direction), with every miss reported; culling against the view box; the
//! budget; camera validation; the layout cache switching projections.
//! The GPU side is in `orthographic.rs`.

use glam::Vec3;
use lantern::PackedLights;
use lantern::cluster::{ClusterLayout, ClusterLists, LightBound, assign_lights};
use lantern::prelude::*;
use lantern_tests::rng::Rng;
use lantern_tests::test_light::TestLight as Light;

/// The cluster the fragment shader picks for a view-space point inside the
/// orthographic view box: the screen tile of the pixel, the linear slice.
fn shader_cluster(l: &ClusterLayout, p: Vec3) -> Option<usize> {
    let depth = -p.z;
    let (nx, ny) = (p.x / l.tan_half_x, p.y / l.tan_half_y);
    if depth < l.near || depth > l.far || nx.abs() > 1.0 || ny.abs() > 1.0 {
        return None;
    }
    let [gx, gy, _] = l.dims;
    let tx = (((nx + 1.0) * 0.5 * gx as f32) as u32).min(gx - 1);
    let ty = (((1.0 - ny) * 0.5 * gy as f32) as u32).min(gy - 1);
    Some(l.index(tx, ty, l.slice_of(depth)))
}

/// A random point in cluster `(x, y, z)`'s box.
fn point_in_cluster(l: &ClusterLayout, x: u32, y: u32, z: u32, rng: &mut Rng) -> Vec3 {
    let (zn, zf) = l.slice_depths(z);
    let [gx, gy, _] = l.dims;
    let nx = -1.0 + 2.0 * (x as f32 + rng.f()) / gx as f32;
    let ny = 1.0 - 2.0 * (y as f32 + rng.f()) / gy as f32;
    Vec3::new(nx * l.tan_half_x, ny * l.tan_half_y, -rng.range(zn, zf))
}

fn random_scene(rng: &mut Rng) -> (ClusterLayout, Vec<Light>) {
    let near = rng.pick(&[0.0, 0.1, 5.0]);
    let far = near + rng.pick(&[20.0, 100.0, 1e4]);
    let half_h = rng.range(0.5, 1.0) * rng.pick(&[1.0, 10.0, 200.0]);
    let aspect = rng.range(0.5, 2.5);
    let grid = ClusterGrid {
        x: 1 + (rng.f() * 8.0) as u32,
        y: 1 + (rng.f() * 6.0) as u32,
        z: 1 + (rng.f() * 24.0) as u32,
        first_slice_depth: rng.range(0.5, 8.0),
    };
    let layout = ClusterLayout::orthographic(&grid, half_h, aspect, near, far);
    let (half_w, span) = (half_h * aspect, far - near);
    let lights = (0..12)
        .map(|_| {
            // Behind the camera to beyond the far plane, and beyond the sides.
            let depth = near + rng.range(-0.2, 1.1) * span;
            let position = Vec3::new(rng.range(-1.3, 1.3) * half_w, rng.range(-1.3, 1.3) * half_h, -depth);
            let scale = if rng.f() < 0.5 { half_h } else { span.min(4.0 * half_h) };
            let reach = scale * rng.range(0.005, 0.5);
            let spot = (rng.f() < 0.5).then(|| (rng.unit(), rng.range(0.0, std::f32::consts::FRAC_PI_2)));
            Light { position, reach, spot }
        })
        .collect();
    (layout, lights)
}

#[test]
fn orthographic_assignment_is_conservative_and_reasonably_tight() {
    let mut rng = Rng(0x2545_F491_4F6C_DD1D);
    let (mut checked, mut missed, mut culled_wrongly) = (0usize, Vec::new(), 0usize);
    let (mut pairs, mut false_pos) = (0usize, 0usize);
    let mut lists = ClusterLists::default();
    for scene in 0..2000 {
        let (layout, lights) = random_scene(&mut rng);
        let bounds: Vec<LightBound> = lights.iter().map(Light::bound).collect();
        assign_lights(&layout, &bounds, 0, &mut lists);
        for (i, light) in lights.iter().enumerate() {
            let mut seen_in_view = false;
            for _ in 0..200 {
                // Biased towards the rim, where misses hide.
                let p = light.position + rng.unit() * light.reach * rng.f().powf(0.2);
                if !light.influences(p) {
                    continue;
                }
                let Some(c) = shader_cluster(&layout, p) else { continue };
                seen_in_view = true;
                checked += 1;
                if !lists.lights(c).contains(&(i as u32)) {
                    missed.push(format!(
                        "scene {scene}: light {i} reaches {p:?} in cluster {c} but is not listed"
                    ));
                }
            }
            let b = &bounds[i];
            culled_wrongly += usize::from(seen_in_view && !layout.sphere_visible(b.center, b.radius));
        }
        if scene % 4 == 0 {
            let [gx, gy, gz] = layout.dims;
            for z in 0..gz {
                for y in 0..gy {
                    for x in 0..gx {
                        for &light in lists.lights(layout.index(x, y, z)) {
                            pairs += 1;
                            let hit = (0..300).any(|_| {
                                lights[light as usize].influences(point_in_cluster(&layout, x, y, z, &mut rng))
                            });
                            false_pos += usize::from(!hit);
                        }
                    }
                }
            }
        }
    }
    let rate = false_pos as f64 / pairs.max(1) as f64;
    println!(
        "orthographic, conservative: {checked} influenced samples checked, {} missed",
        missed.len()
    );
    for m in missed.iter().take(20) {
        println!("  {m}");
    }
    println!("orthographic, culling: {culled_wrongly} lights seen in view but culled");
    println!(
        "orthographic, tight: {pairs} pairs listed, {false_pos} with no sampled overlap ({:.1}%)",
        100.0 * rate
    );
    assert!(checked > 100_000, "too few samples landed in view: {checked}");
    assert!(missed.is_empty(), "{} misses, first: {}", missed.len(), missed[0]);
    assert_eq!(culled_wrongly, 0);
    assert!(rate < 0.5, "false-positive rate {rate}");
}

/// An app without a renderer, for the CPU stages only.
fn cpu_app(camera: Camera) -> bevy_app::App {
    let mut app = bevy_app::App::new();
    app.add_plugins(LanternPlugin::headless(160, 90).without_renderer());
    app.world_mut().spawn((
        camera,
        Transform::from_xyz(0.0, 20.0, 0.0).looking_at(Vec3::ZERO, Vec3::NEG_Z),
    ));
    app
}

#[test]
fn the_layout_and_frame_follow_the_projection() {
    let mut app = cpu_app(Camera::orthographic(5.0, 0.0, 40.0));
    // Outside the 10 × 17.8 box at x = 12 (a perspective camera at this height would see it).
    app.world_mut().spawn((
        PointLight::new(Vec3::ONE).with_range(1.0),
        Transform::from_xyz(12.0, 0.0, 0.0),
    ));
    app.world_mut().spawn((
        PointLight::new(Vec3::ONE).with_range(1.0),
        Transform::from_xyz(3.0, 0.0, 0.0),
    ));
    for (cam, visible) in [
        (Camera::orthographic(5.0, 0.0, 40.0), 1),
        (Camera::perspective(1.2, 0.1, 40.0), 2),
        (Camera::orthographic(5.0, 0.0, 40.0), 1),
    ] {
        let world = app.world_mut();
        let e = world
            .query_filtered::<bevy_ecs::entity::Entity, bevy_ecs::query::With<Camera>>()
            .single(world);
        world.entity_mut(e.unwrap()).insert(cam);
        app.update();
        let p = app.world().resource::<PackedLights>();
        let view = p.view.as_ref().expect("a view");
        assert_eq!(view.layout.orthographic, cam.is_orthographic());
        assert_eq!(p.frame.orthographic, u32::from(cam.is_orthographic()));
        assert_eq!(
            app.world().resource::<LightingStats>().lights_visible,
            visible,
            "{cam:?}"
        );
        if cam.is_orthographic() {
            // Linear slices from the near plane: first_slice_depth holds near, scale z / (far − near).
            let z = view.layout.dims[2] as f32;
            assert_eq!((p.frame.first_slice_depth, p.frame.slice_scale), (0.0, z / 40.0));
        }
    }
}

#[test]
fn the_budget_ranks_by_intensity_under_orthographic() {
    let mut app = cpu_app(Camera::orthographic(10.0, 0.0, 40.0));
    app.world_mut().resource_mut::<LightingSettings>().max_lights = 3;
    // Depth does not make a light look larger or brighter in an orthographic view.
    let mut by_intensity = Vec::new();
    for (i, (y, intensity)) in [(5.0, 1.0), (-5.0, 4.0), (0.0, 2.0), (8.0, 0.5), (-8.0, 3.0)]
        .into_iter()
        .enumerate()
    {
        let e = app
            .world_mut()
            .spawn((
                PointLight::new(Vec3::splat(intensity)).with_range(2.0),
                Transform::from_xyz(i as f32 * 2.0 - 4.0, y, 0.0),
            ))
            .id();
        by_intensity.push((intensity, e));
    }
    app.update();
    by_intensity.sort_by(|a, b| b.0.total_cmp(&a.0));
    let kept = &app.world().resource::<PackedLights>().entities;
    assert_eq!(kept, &by_intensity[..3].iter().map(|x| x.1).collect::<Vec<_>>());
}

#[test]
fn an_invalid_camera_is_a_typed_error_and_draws_nothing() {
    for bad in [
        Camera::orthographic(0.0, 0.0, 10.0),
        Camera::orthographic(f32::NAN, 0.0, 10.0),
        Camera::orthographic(1.0, -1.0, 10.0),
        Camera::orthographic(1.0, 5.0, 5.0),
        Camera::perspective(1.0, 0.0, 10.0),
    ] {
        let mut app = cpu_app(bad);
        app.world_mut().spawn((PointLight::new(Vec3::ONE), Transform::IDENTITY));
        app.update();
        let errors: Vec<_> = app.world().resource::<LightingErrors>().iter().cloned().collect();
        assert!(
            matches!(errors.as_slice(), [LightingError::InvalidCamera { .. }]),
            "{bad:?}: {errors:?}"
        );
        println!("{}", errors[0]);
        assert!(app.world().resource::<PackedLights>().view.is_none());
    }
    // An orthographic camera may have its near plane at 0; a perspective one may not.
    let mut app = cpu_app(Camera::orthographic(1.0, 0.0, 10.0));
    app.update();
    assert!(app.world().resource::<LightingErrors>().is_empty());
}
