//! The budget N (top-N by the documented estimator, deterministic across runs
//! and thread counts) and moving lights (every frame's lists equal a rebuild
//! from scratch). CPU only: the plugin runs without a renderer.

use bevy_app::{App, Update};
use bevy_ecs::prelude::*;
use glam::Vec3;
use lantern::PackedLights;
use lantern::cluster::{ClusterLayout, ClusterLists, LightBound, assign_lights};
use lantern::prelude::*;

const W: u32 = 1280;
const H: u32 = 720;

fn camera() -> Camera {
    Camera::perspective(1.0, 0.1, 200.0)
}

/// `count` point lights in front of the camera, all inside the frustum, with
/// intensities that repeat so that equal scores occur (ties by entity).
fn app(count: usize, budget: usize, threads: usize) -> App {
    let mut app = App::new();
    app.add_plugins(LanternPlugin::headless(W, H).without_renderer());
    {
        let mut s = app.world_mut().resource_mut::<LightingSettings>();
        s.max_lights = budget;
        s.threads = threads;
    }
    app.world_mut().spawn((camera(), Transform::IDENTITY));
    for i in 0..count {
        let depth = 5.0 + (i % 37) as f32 * 2.0;
        let x = ((i * 7919) % 101) as f32 / 101.0 - 0.5;
        let y = ((i * 104_729) % 89) as f32 / 89.0 - 0.5;
        let intensity = 1.0 + (i % 5) as f32;
        app.world_mut().spawn((
            PointLight::new(Vec3::splat(intensity)).with_range(0.5 + (i % 3) as f32 * 0.25),
            Transform::from_xyz(x * depth * 0.6, y * depth * 0.4, -depth),
        ));
    }
    app
}

/// The documented estimator, computed here from the components:
/// `I / max(d_min, near)²`, `d_min` = distance from the camera to the nearest point of the bound.
fn expected_top(app: &mut App, budget: usize) -> Vec<Entity> {
    let world = app.world_mut();
    let near = camera().near;
    let mut scored: Vec<(f32, u64, Entity)> = world
        .query::<(Entity, &PointLight, &Transform)>()
        .iter(world)
        .map(|(e, l, t)| {
            let intensity = l.diffuse.max(l.specular).max_element();
            let d_min = (t.translation.length() - l.range.unwrap()).max(near);
            (intensity / (d_min * d_min), e.to_bits(), e)
        })
        .collect();
    scored.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    scored.truncate(budget);
    scored.into_iter().map(|s| s.2).collect()
}

#[test]
fn budget_keeps_exactly_the_top_n() {
    let n = 1024;
    for count in [n - 1, n, n + 1, 10 * n] {
        let mut a = app(count, n, 2);
        a.update();
        let stats = *a.world().resource::<LightingStats>();
        assert_eq!(stats.lights_visible, count, "all lights are in view");
        assert_eq!(stats.lights_kept, count.min(n));
        assert_eq!(stats.lights_dropped, count.saturating_sub(n));
        let kept: Vec<Entity> = a.world().resource::<PackedLights>().entities.clone();
        if count > n {
            // Over budget: exactly the top N, in (score desc, entity) order.
            assert_eq!(kept, expected_top(&mut a, n), "{count} lights");
        } else {
            let mut all = expected_top(&mut a, n);
            let mut k = kept.clone();
            all.sort();
            k.sort();
            assert_eq!(k, all, "under budget every light is kept");
        }
        println!(
            "budget {n}, {count} lights: kept {}, dropped {}",
            stats.lights_kept, stats.lights_dropped
        );
    }
}

fn packed(a: &App) -> (Vec<lantern::gpu::GpuLight>, ClusterLists, Vec<Entity>) {
    let p = a.world().resource::<PackedLights>();
    (p.lights.clone(), p.lists.clone(), p.entities.clone())
}

#[test]
fn results_are_identical_across_runs_and_thread_counts() {
    let mut reference = None;
    for threads in [1, 2, 1, 2, 4] {
        let mut a = app(10 * 1024, 4096, threads);
        a.update();
        let p = packed(&a);
        assert!(p.1.indices.len() > 1000);
        match &reference {
            None => reference = Some(p),
            Some(r) => {
                // Bit-identical: compare the raw bytes of the light array.
                assert_eq!(
                    bytemuck::cast_slice::<_, u8>(&p.0),
                    bytemuck::cast_slice::<_, u8>(&r.0),
                    "{threads} threads"
                );
                assert_eq!(p.1, r.1, "{threads} threads: cluster lists differ");
                assert_eq!(p.2, r.2);
            }
        }
    }
}

#[derive(Component)]
struct Orbit(Vec3, f32);

#[derive(Resource, Default)]
struct Tick(f32);

fn orbit(mut tick: ResMut<Tick>, mut q: Query<(&Orbit, &mut Transform)>) {
    tick.0 += 0.05;
    for (o, mut t) in &mut q {
        let a = o.1 + tick.0;
        t.translation = o.0 + Vec3::new(a.cos(), (a * 0.7).sin(), a.sin()) * 3.0;
    }
}

#[test]
fn moving_lights_match_a_rebuild_every_frame() {
    let mut a = app(0, 3000, 2);
    a.init_resource::<Tick>().add_systems(Update, orbit);
    // Spots and points spread around and behind the camera, some straddling the near plane.
    for i in 0..6000 {
        let f = i as f32;
        let centre = Vec3::new((f * 0.37).sin() * 20.0, (f * 0.11).cos() * 8.0, -(f % 60.0) + 5.0);
        let t =
            Transform::from_translation(centre).looking_to(Vec3::new((f * 0.3).cos(), -1.0, (f * 0.5).sin()), Vec3::Y);
        let mut e = a.world_mut().spawn((t, Orbit(centre, f)));
        if i % 3 == 0 {
            e.insert(
                SpotLight::new(Vec3::ONE)
                    .with_angles(0.1, 0.2 + (f % 7.0) * 0.15)
                    .with_range(4.0),
            );
        } else {
            e.insert(PointLight::new(Vec3::splat(0.5)).with_range(1.0 + (f % 4.0)));
        }
    }
    let mut layout_rebuilds_seen = 0;
    for frame in 0..100 {
        // Change the projection now and then: the cached grid must follow.
        if frame % 25 == 24 {
            let world = a.world_mut();
            let mut cam = world.query::<&mut Camera>().single_mut(world).unwrap();
            cam.fov_y += 0.05;
            layout_rebuilds_seen += 1;
        }
        a.update();
        let world = a.world_mut();
        let (cam, cam_t) = world
            .query::<(&Camera, &GlobalTransform)>()
            .single(world)
            .map(|(c, t)| (*c, *t))
            .unwrap();
        let settings = *world.resource::<LightingSettings>();
        let layout = ClusterLayout::new(&settings.grid, cam.fov_y, W as f32 / H as f32, cam.near, cam.far);
        let p = world.resource::<PackedLights>();
        let view_rot = lantern::cluster::view_rotation(cam_t.to_scale_rotation_translation().1.normalize());
        // Independent bounds from the components of the kept entities, in kept order.
        let bounds: Vec<LightBound> = p
            .entities
            .iter()
            .map(|&e| {
                let t = world.get::<GlobalTransform>(e).unwrap();
                let pos = view_rot * (t.translation() - cam_t.translation());
                if let Some(s) = world.get::<SpotLight>(e) {
                    let axis = lantern::transform::forward(t).normalize();
                    LightBound::spot(pos, view_rot * axis, s.range.unwrap(), s.outer_angle)
                } else {
                    LightBound::point(pos, world.get::<PointLight>(e).unwrap().range.unwrap())
                }
            })
            .collect();
        let mut rebuilt = ClusterLists::default();
        assign_lights(&layout, &bounds, p.frame.directional_count, &mut rebuilt);
        assert_eq!(p.lists, rebuilt, "frame {frame}: lists differ from a rebuild");
        assert_eq!(p.frame.grid, layout.dims);
        assert!((p.frame.slice_scale - layout.slice_scale).abs() <= 1e-6 * layout.slice_scale.abs());
        let stats = world.resource::<LightingStats>();
        if frame % 33 == 0 {
            println!(
                "frame {frame}: visible {}, kept {}, dropped {}, pairs {}",
                stats.lights_visible, stats.lights_kept, stats.lights_dropped, stats.cluster_light_pairs
            );
        }
        assert!(
            stats.lights_kept > lantern::cluster::MIN_LIGHTS_PER_THREAD && stats.lights_kept <= 3000,
            "{stats:?}: two assignment threads need more than MIN_LIGHTS_PER_THREAD lights"
        );
    }
    assert_eq!(layout_rebuilds_seen, 4);
}

/// `Assign` lends the kept candidates to its helper threads and hands them
/// back: after a frame, [`lantern::systems::VisibleLights`] still holds the
/// kept lights, in the order of the packed light array, for one thread and two.
#[test]
fn the_kept_candidates_stay_in_visible_lights_after_assign() {
    for threads in [1, 2] {
        let mut a = app(10 * 1024, 4096, threads);
        for _ in 0..2 {
            a.update();
            let v = a.world().resource::<lantern::systems::VisibleLights>();
            let p = a.world().resource::<PackedLights>();
            let kept: Vec<Entity> = v.candidates.iter().map(|c| c.entity).collect();
            assert_eq!(kept.len(), 4096, "{threads} threads");
            assert_eq!(
                kept[..],
                p.entities[p.frame.directional_count as usize..],
                "{threads} threads"
            );
            let radii: Vec<f32> = v.candidates.iter().map(|c| c.bound.radius).collect();
            let packed_radii: Vec<f32> = p.bounds[p.frame.directional_count as usize..]
                .iter()
                .map(|b| b[3])
                .collect();
            assert_eq!(radii, packed_radii, "{threads} threads");
        }
    }
}

/// `StageTimings::assign_split` says how `Assign` shared its work: the
/// threads, the blocks (all of them on one thread), parts that add up to no
/// more than the stage, a helper that started before the frame's lists were
/// joined; and all zero on a frame that reused last frame's lists.
#[test]
fn assign_reports_where_its_time_went() {
    for threads in [1, 2] {
        let mut a = app(10 * 1024, 4096, threads);
        a.update();
        let t = a.world().resource::<LightingStats>().timings;
        let s = t.assign_split;
        assert_eq!(s.threads, threads, "4,096 kept lights are worth {threads} threads");
        let block = lantern::cluster::assign_block(4096, threads);
        assert_eq!(s.blocks, 4096usize.div_ceil(block), "{threads} threads");
        if threads == 1 {
            assert_eq!(s.own_blocks, s.blocks, "one thread assigns every block");
            assert_eq!(s.helper_start, std::time::Duration::ZERO);
        } else {
            assert!(s.own_blocks <= s.blocks, "{s:?}");
            assert!(s.helper_start <= t.assign, "{s:?} within {:?}", t.assign);
        }
        assert!(
            s.pack > std::time::Duration::ZERO && s.share > std::time::Duration::ZERO,
            "{s:?}"
        );
        assert!(
            s.start + s.pack + s.share + s.wait + s.join <= t.assign,
            "{s:?} within {:?}",
            t.assign
        );
        // Nothing moved: on the indexed path the next frame reuses the lists, and says so.
        a.world_mut().resource_mut::<LightingSettings>().cull_path = lantern::CullPath::Indexed;
        a.update();
        a.update();
        assert!(a.world().resource::<lantern::systems::VisibleLights>().reused);
        let again = a.world().resource::<LightingStats>().timings.assign_split;
        assert_eq!(again, lantern::AssignSplit::default(), "{threads} threads");
    }
}
