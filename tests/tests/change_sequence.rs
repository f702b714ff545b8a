//! The two `Cull` paths against each other and against a from-scratch
//! rebuild. Four apps run the same seeded random sequence of spawns,
//! despawns, moves and component edits (lights made invalid and valid again,
//! ranges changed, exposure and `E_min` changed, components removed, a second
//! light kind added to an entity, the camera moved and switched between
//! perspective and orthographic), with quiet stretches and bursts in which
//! most lights move:
//!
//! - `scan` takes [`CullPath::Rebuild`]: every light validated in full and
//!   tested every frame, trusting no change tick, the from-scratch rebuild
//!   (three assignment threads, and no cluster runs kept between frames:
//!   `LightingSettings::reuse_runs` off);
//! - `auto` takes [`CullPath::Auto`] (one thread) and so switches between the
//!   fused pass and the indexed path as the bursts come and go;
//! - `indexed` takes [`CullPath::Indexed`] (two threads): the change-driven
//!   store and the world-space index on every frame, bursts included;
//! - `fused` takes [`CullPath::Fused`] (two threads): the fused pass with its
//!   change-tick shortcuts on every frame.
//!
//! Every frame the packed lights, their entities, the cluster lists, the frame
//! constants, the counters and the standing errors must be identical in all
//! four. CPU only: the plugin runs without a renderer (the images follow
//! from the packed arrays; `static_frames.rs` checks them on the GPU).

use bevy_app::App;
use bevy_ecs::prelude::*;
use glam::Vec3;
use lantern::gpu::{LIGHT_POINT, LIGHT_SPOT};
use lantern::prelude::*;
use lantern::{CullPath, PackedLights, VisibleLights};

use lantern_tests::rng::Lcg as Rng;

/// A point within `r` of `c` along each axis.
fn around(rng: &mut Rng, c: Vec3, r: f32) -> Vec3 {
    c + (Vec3::new(rng.f(), rng.f(), rng.f()) - 0.5) * 2.0 * r
}

fn app(path: CullPath, threads: usize) -> App {
    let mut app = App::new();
    app.add_plugins(LanternPlugin::headless(640, 360).without_renderer());
    {
        let mut s = app.world_mut().resource_mut::<LightingSettings>();
        s.max_lights = 60;
        s.threads = threads;
        s.cull_path = path;
        // The rebuild walks every light every frame: no runs kept from one frame to the next.
        s.reuse_runs = path != CullPath::Rebuild;
    }
    app.world_mut()
        .spawn((Camera::perspective(1.0, 0.1, 80.0), Transform::from_xyz(0.0, 2.0, 0.0)));
    app
}

thread_local! {
    /// The share of the random lights (and of the random range edits) with
    /// an infinite range, whose reach follows the exposure: 0.1, unless a
    /// test sets it (each test runs on its own thread).
    static RANGELESS: std::cell::Cell<f32> = const { std::cell::Cell::new(0.1) };
}

/// No range with probability `share`, else a range in `[lo, lo + span)`.
fn random_range(rng: &mut Rng, share: f32, lo: f32, span: f32) -> Option<f32> {
    if rng.f() < share {
        None
    } else {
        Some(lo + rng.f() * span)
    }
}

fn random_light(rng: &mut Rng, e: &mut EntityWorldMut) {
    let color = Vec3::new(rng.f(), rng.f(), rng.f()) * 3.0;
    let range = random_range(rng, RANGELESS.get(), 0.3, 6.0);
    if rng.f() < 0.3 {
        let outer = rng.f() * 1.5;
        e.insert(SpotLight {
            range,
            ..SpotLight::new(color).with_angles(outer * rng.f(), outer)
        });
    } else {
        e.insert(PointLight {
            range,
            ..PointLight::new(color)
        });
    }
}

/// Anywhere on a 600 m × 600 m level, or (half the time) near the camera's path.
fn random_position(rng: &mut Rng) -> Vec3 {
    if rng.f() < 0.5 {
        around(rng, Vec3::new(0.0, 2.0, -20.0), 30.0)
    } else {
        around(rng, Vec3::new(0.0, 0.0, -30.0), 1.0) * Vec3::new(300.0, 10.0, 300.0)
    }
}

/// One random change to the world.
fn step(world: &mut World, rng: &mut Rng, lights: &mut Vec<Entity>) {
    let pick = |rng: &mut Rng, lights: &[Entity]| lights[rng.below(lights.len())];
    match rng.below(14) {
        0 | 1 => spawn(world, rng, lights),
        2 if !lights.is_empty() => {
            let e = lights.swap_remove(rng.below(lights.len()));
            world.despawn(e);
        }
        3 | 4 if !lights.is_empty() => {
            let e = pick(rng, lights);
            world.get_mut::<Transform>(e).unwrap().translation = random_position(rng);
        }
        5 if !lights.is_empty() => {
            // Invalid, then (at a later step) valid again through the same edit.
            let e = pick(rng, lights);
            if let Some(mut l) = world.get_mut::<PointLight>(e) {
                l.diffuse.x = if l.diffuse.x.is_finite() { f32::NAN } else { 1.0 };
            } else if let Some(mut s) = world.get_mut::<SpotLight>(e) {
                let s = &mut *s;
                std::mem::swap(&mut s.inner_angle, &mut s.outer_angle);
            }
        }
        6 if !lights.is_empty() => {
            let e = pick(rng, lights);
            let range = random_range(rng, 2.0 * RANGELESS.get(), 0.1, 10.0);
            if let Some(mut l) = world.get_mut::<PointLight>(e) {
                l.range = range;
            } else if let Some(mut s) = world.get_mut::<SpotLight>(e) {
                s.range = range;
            }
        }
        7 if !lights.is_empty() => {
            // Take the light component away, or give the entity a second light of the other kind.
            let e = pick(rng, lights);
            let mut ent = world.entity_mut(e);
            if rng.f() < 0.5 {
                ent.remove::<PointLight>();
                ent.remove::<SpotLight>();
            }
            random_light(rng, &mut ent);
        }
        8 if rng.f() < 0.3 => {
            let mut s = world.resource_mut::<LightingSettings>();
            match rng.below(3) {
                0 => s.exposure = [1.0, 0.5, 2.0, f32::NAN][rng.below(4)],
                1 => s.min_irradiance = [1e-3, 1e-2, 1e-4][rng.below(3)],
                _ => s.max_lights = [60, 200, 5000][rng.below(3)],
            }
        }
        9 if rng.f() < 0.3 => {
            let mut cam = world.query::<&mut Camera>().single_mut(world).unwrap();
            *cam = if rng.f() < 0.3 {
                Camera::orthographic(5.0 + rng.f() * 20.0, 0.0, 80.0)
            } else {
                Camera::perspective(0.6 + rng.f(), 0.1, 40.0 + rng.f() * 60.0)
            };
        }
        10 if !lights.is_empty() => {
            // A light far outside any view, and one past what the GPU record can hold once camera-relative.
            let e = pick(rng, lights);
            let far = if rng.f() < 0.5 { 1e5 } else { 1e37 };
            world.get_mut::<Transform>(e).unwrap().translation = Vec3::new(far, 0.0, -far);
        }
        _ => {}
    }
}

/// A new light somewhere around the camera's path.
fn spawn(world: &mut World, rng: &mut Rng, lights: &mut Vec<Entity>) {
    let t = Transform::from_translation(random_position(rng))
        .looking_to(around(rng, Vec3::ZERO, 1.0) + Vec3::NEG_Y * 0.1, Vec3::Y);
    let mut e = world.spawn(t);
    random_light(rng, &mut e);
    lights.push(e.id());
}

/// A burst: most lights move this frame (the auto choice must leave the indexed path).
fn burst(world: &mut World, rng: &mut Rng, lights: &[Entity]) {
    for &e in lights {
        if rng.f() < 0.6 {
            world.get_mut::<Transform>(e).unwrap().translation = random_position(rng);
        }
    }
}

fn move_camera(world: &mut World, frame: usize) {
    let a = frame as f32 * 0.07;
    let mut t = world
        .query_filtered::<&mut Transform, With<Camera>>()
        .single_mut(world)
        .unwrap();
    *t = Transform::from_xyz(a.sin() * 20.0, 2.0 + a.cos(), -20.0 + a.cos() * 15.0)
        .looking_to(Vec3::new(a.cos(), -0.1, -a.sin().abs() - 0.2), Vec3::Y);
}

/// Everything the frame handed the renderer, the counters and the standing errors, as comparable values.
struct Snapshot {
    lights: Vec<u8>,
    entities: Vec<Entity>,
    bounds: Vec<u8>,
    kinds: lantern::render::LightKinds,
    lists: lantern::cluster::ClusterLists,
    frame: Vec<u8>,
    counts: [usize; 10],
    errors: Vec<String>,
}

fn snapshot(app: &App) -> Snapshot {
    let p = app.world().resource::<PackedLights>();
    kept_in_array_order(p, app.world().resource::<VisibleLights>());
    let s = app.world().resource::<LightingStats>();
    let mut errors: Vec<String> = app
        .world()
        .resource::<LightingErrors>()
        .iter()
        .map(|e| format!("{e:?}"))
        .collect();
    errors.sort();
    Snapshot {
        lights: bytemuck::cast_slice(&p.lights).to_vec(),
        entities: p.entities.clone(),
        bounds: bytemuck::cast_slice(&p.bounds).to_vec(),
        kinds: p.kinds,
        lists: p.lists.clone(),
        frame: bytemuck::bytes_of(&p.frame).to_vec(),
        counts: [
            s.lights_seen,
            s.lights_valid,
            s.lights_invalid,
            s.lights_visible,
            s.lights_kept,
            s.lights_dropped,
            s.clusters,
            s.cluster_light_pairs,
            s.max_lights_per_cluster,
            s.mean_lights_per_cluster.to_bits() as usize,
        ],
        errors,
    }
}

/// The light array is the kept candidates', in their order: `Cull` writes
/// the records in the order it finds the lights and `Assign` rearranges them
/// where `Rank` reordered or dropped some (the rebuild does the same, so the
/// comparison with it would not see a rearrangement skipped or wrong).
fn kept_in_array_order(p: &PackedLights, v: &VisibleLights) {
    let base = v.directional.len();
    assert_eq!(
        p.entities.len(),
        base + v.candidates.len(),
        "one array entry per kept light"
    );
    assert_eq!(p.lights.len(), p.entities.len());
    assert_eq!(p.bounds.len(), p.entities.len());
    assert_eq!(p.entities[..base], v.directional_entities[..]);
    for (i, c) in v.candidates.iter().enumerate() {
        assert_eq!(p.entities[base + i], c.entity, "kept light {i}");
        assert_eq!(p.bounds[base + i][3], c.bound.radius, "kept light {i}'s bound");
        let kind = if c.bound.cone.is_some() {
            LIGHT_SPOT
        } else {
            LIGHT_POINT
        };
        let record = &p.lights[base + i];
        assert_eq!(record.kind, kind, "kept light {i}'s record");
        // The record's camera-relative position, turned into view space, is
        // where the bound was built from (with the same arithmetic).
        let apex = c.bound.cone.map_or(c.bound.center, |k| k.apex);
        let rotation = p.view.as_ref().expect("a view").view_rotation;
        assert_eq!(rotation * Vec3::from(record.position), apex, "kept light {i}'s record");
    }
    let kinds = lantern::render::LightKinds {
        directional: base > 0,
        point: v.candidates.iter().any(|c| c.bound.cone.is_none()),
        spot: v.candidates.iter().any(|c| c.bound.cone.is_some()),
    };
    assert_eq!(p.kinds, kinds);
}

/// Moves every light of `lights` a little around its rest position, differently each frame.
fn wobble(world: &mut World, lights: &[Entity], rests: &[Vec3], frame: usize) {
    let t = frame as f32 * 0.1;
    for (k, (&e, &rest)) in lights.iter().zip(rests).enumerate() {
        let a = t + k as f32;
        world.get_mut::<Transform>(e).unwrap().translation =
            rest + Vec3::new(a.sin(), (a * 1.3).cos(), (a * 0.7).sin()) * 0.5;
    }
}

/// Despawns a random light of `lights` and spawns a random one, with its rest position.
fn replace_one(world: &mut World, rng: &mut Rng, lights: &mut Vec<Entity>, rests: &mut Vec<Vec3>) {
    let k = rng.below(lights.len());
    world.despawn(lights.swap_remove(k));
    rests.swap_remove(k);
    spawn(world, rng, lights);
    rests.push(world.get::<Transform>(*lights.last().unwrap()).unwrap().translation);
}

/// One frame's changes of the random sequence: spawns first, then a few
/// random changes per frame; every tenth frame nothing changes; in frames
/// `burst_at..burst_at + 3` of every 100, most lights move.
fn random_frame(world: &mut World, rng: &mut Rng, lights: &mut Vec<Entity>, frame: usize, burst_at: usize) {
    let changes = if frame.is_multiple_of(10) { 0 } else { 1 + frame * 7 % 5 };
    if frame < 4 {
        (0..250).for_each(|_| spawn(world, rng, lights));
    }
    for _ in 0..changes {
        step(world, rng, lights);
    }
    if (burst_at..burst_at + 3).contains(&(frame % 100)) {
        burst(world, rng, lights);
    }
    if !frame.is_multiple_of(10) {
        move_camera(world, frame);
    }
}

/// The rebuild (three assignment threads), auto (one), indexed (two) and
/// fused (two) apps of the random sequences.
fn four_apps() -> [App; 4] {
    [
        app(CullPath::Rebuild, 3),
        app(CullPath::Auto, 1),
        app(CullPath::Indexed, 2),
        app(CullPath::Fused, 2),
    ]
}

/// An auto app and an always-fused one on one thread, and an always-indexed
/// one on `indexed_threads`, with every random light given a range.
fn auto_indexed_fused(indexed_threads: usize) -> [App; 3] {
    RANGELESS.set(0.0);
    [
        app(CullPath::Auto, 1),
        app(CullPath::Indexed, indexed_threads),
        app(CullPath::Fused, 1),
    ]
}

/// Runs one frame of the rebuild, auto, indexed and fused apps and asserts
/// the last three equal the first.
fn four_equal(apps: &mut [App; 4], frame: usize) {
    let snaps = update_all(apps);
    same(&snaps[0], &snaps[1], &format!("frame {frame}: the auto app"));
    same(&snaps[0], &snaps[2], &format!("frame {frame}: the indexed app"));
    same(&snaps[0], &snaps[3], &format!("frame {frame}: the fused app"));
}

/// Runs one frame of every app and snapshots each.
fn update_all(apps: &mut [App]) -> Vec<Snapshot> {
    apps.iter_mut()
        .map(|a| {
            a.update();
            snapshot(a)
        })
        .collect()
}

/// Asserts two snapshots equal, naming the first part that differs (the arrays are too long to print).
fn same(want: &Snapshot, got: &Snapshot, who: &str) {
    assert_eq!(want.counts, got.counts, "{who}: counters differ from the rebuild");
    assert_eq!(
        want.errors, got.errors,
        "{who}: standing errors differ from the rebuild"
    );
    assert!(
        want.entities == got.entities,
        "{who}: kept entities differ from the rebuild"
    );
    assert!(want.lights == got.lights, "{who}: light arrays differ from the rebuild");
    assert!(want.bounds == got.bounds, "{who}: light bounds differ from the rebuild");
    assert_eq!(want.kinds, got.kinds, "{who}: light kinds differ from the rebuild");
    assert!(want.lists == got.lists, "{who}: cluster lists differ from the rebuild");
    assert!(
        want.frame == got.frame,
        "{who}: frame constants differ from the rebuild"
    );
}

/// What the auto app did over the run.
#[derive(Default, Debug)]
struct Seen {
    over_budget: usize,
    under_budget: usize,
    ortho: usize,
    invalid: usize,
    auto_indexed: usize,
    auto_fused: usize,
    switches: usize,
    counted: usize,
}

#[test]
fn both_paths_equal_a_rebuild_every_frame() {
    let mut apps = four_apps();
    let mut rngs = [Rng(0x5eed), Rng(0x5eed), Rng(0x5eed), Rng(0x5eed)];
    let mut lights: [Vec<Entity>; 4] = Default::default();
    let mut seen = Seen::default();
    let mut was_indexed = false;
    for frame in 0..500 {
        for i in 0..4 {
            random_frame(apps[i].world_mut(), &mut rngs[i], &mut lights[i], frame, 60);
        }
        assert!(
            lights[0] == lights[1] && lights[1] == lights[2] && lights[2] == lights[3],
            "the worlds hold the same entities"
        );
        four_equal(&mut apps, frame);
        let s = *apps[1].world().resource::<LightingStats>();
        let changed = apps[2].world().resource::<LightingStats>().lights_changed;
        assert!(
            changed.is_some() || s.lights_seen == 0,
            "the indexed path counts every frame"
        );
        if s.lights_changed.is_some() {
            assert_eq!(
                s.lights_changed, changed,
                "frame {frame}: both paths count the same changes"
            );
            seen.counted += 1;
        }
        assert!(!apps[0].world().resource::<LightingStats>().indexed);
        assert!(apps[2].world().resource::<LightingStats>().indexed || s.lights_seen == 0);
        seen.switches += usize::from(s.indexed != was_indexed);
        was_indexed = s.indexed;
        seen.auto_indexed += usize::from(s.indexed);
        seen.auto_fused += usize::from(!s.indexed);
        seen.over_budget += usize::from(s.lights_dropped > 0);
        seen.under_budget += usize::from(s.lights_dropped == 0 && s.lights_kept > 20);
        seen.invalid += usize::from(s.lights_invalid > 0);
        seen.ortho += usize::from(apps[1].world().resource::<PackedLights>().frame.orthographic != 0);
        if frame % 50 == 0 {
            println!(
                "frame {frame}: {} lights, visible {}, kept {}, dropped {}, invalid {}, changed {changed:?}, indexed {}",
                s.lights_seen, s.lights_visible, s.lights_kept, s.lights_dropped, s.lights_invalid, s.indexed
            );
        }
    }
    println!("{seen:?}");
    // The sequence exercised what it is meant to: both paths in the auto app, and switches both ways.
    assert!(
        seen.over_budget > 20 && seen.under_budget > 20 && seen.ortho > 20 && seen.invalid > 100,
        "{seen:?}"
    );
    assert!(
        seen.auto_indexed > 100 && seen.auto_fused > 20 && seen.switches >= 8 && seen.counted > 100,
        "{seen:?}"
    );
}

/// The fused pass where its batched test pays: most lights out of view, all
/// valid, and only their transforms moving, so the summary tick says no light
/// component changed and whole batches are passed over from the test's mask.
/// Now and then a range edit, a light made invalid (and later valid again), a
/// despawn and a spawn break that up. Every frame the fused app must equal the
/// indexed app (which has no batched test), and most frames must have run the
/// mask path's conditions.
#[test]
fn the_fused_pass_passing_batches_over_equals_the_indexed_path() {
    let mut apps = [app(CullPath::Fused, 1), app(CullPath::Indexed, 1)];
    let mut rngs = [Rng(0xba7c), Rng(0xba7c)];
    let mut lights: [Vec<Entity>; 2] = Default::default();
    let mut rests: [Vec<Vec3>; 2] = Default::default();
    for i in 0..2 {
        apps[i].world_mut().resource_mut::<LightingSettings>().max_lights = 5000;
        for _ in 0..2000 {
            spawn(apps[i].world_mut(), &mut rngs[i], &mut lights[i]);
        }
        let world = apps[i].world_mut();
        rests[i] = lights[i]
            .iter()
            .map(|&e| world.get::<Transform>(e).unwrap().translation)
            .collect();
    }
    let (mut masked, mut invalid) = (0, None);
    for frame in 0..120 {
        // What changes besides the transforms this frame (the same in both apps).
        let edit = frame % 7 == 3;
        let toggle = frame % 29 == 11;
        let swap = frame % 17 == 8;
        for i in 0..2 {
            let world = apps[i].world_mut();
            let rng = &mut rngs[i];
            wobble(world, &lights[i], &rests[i], frame);
            if edit {
                let e = lights[i][rng.below(lights[i].len())];
                if let Some(mut l) = world.get_mut::<PointLight>(e) {
                    l.range = Some(0.3 + rng.f() * 6.0);
                } else if let Some(mut s) = world.get_mut::<SpotLight>(e) {
                    s.range = Some(0.3 + rng.f() * 6.0);
                }
            }
            if toggle {
                // A point light made invalid, and valid again at the next toggle.
                let e = *invalid.get_or_insert_with(|| {
                    *lights[i]
                        .iter()
                        .find(|&&e| world.get::<PointLight>(e).is_some())
                        .unwrap()
                });
                let mut l = world.get_mut::<PointLight>(e).unwrap();
                l.diffuse.x = if l.diffuse.x.is_finite() { f32::NAN } else { 1.0 };
                if i == 1 && l.diffuse.x.is_finite() {
                    invalid = None;
                }
            }
            if swap {
                replace_one(world, rng, &mut lights[i], &mut rests[i]);
            }
            move_camera(world, frame);
        }
        let before = *apps[0].world().resource::<LightingStats>();
        let errors_before = apps[0].world().resource::<LightingErrors>().iter().count();
        let snaps = update_all(&mut apps);
        same(&snaps[1], &snaps[0], &format!("frame {frame}: the fused app"));
        // The batched test ran (under half visible last frame), no light component
        // changed and no light had a standing error: the mask path ran.
        let batch = before.lights_visible * 2 < before.lights_seen;
        masked += usize::from(frame > 0 && batch && !edit && !toggle && !swap && errors_before == 0);
    }
    assert!(masked > 40, "the mask path ran on {masked} frames");
}

/// `Assign`'s helper starting on the cluster lists while `Cull` runs
/// (`LightingSettings::assign_during_cull`) against one thread, every frame:
/// 6,000 lights around the camera's path, all moving, 30% spots and 10%
/// without a range, through frames that use the helper's work and frames
/// that must drop it (over the budget for one frame; 300 despawns and spawns
/// that leave the kept lights out of `Cull`'s order), with exact cells,
/// per-vertex shading, another field of view and an orthographic view
/// switched on for a while.
#[test]
fn assigning_during_cull_equals_one_thread_every_frame() {
    // The indexed path (its candidates in index-cell order, which `Rank`
    // reorders every frame) assigns during `Cull` too.
    let mut apps = [
        app(CullPath::Fused, 1),
        app(CullPath::Fused, 2),
        app(CullPath::Indexed, 2),
    ];
    let mut rngs = [Rng(0xa4ead), Rng(0xa4ead), Rng(0xa4ead)];
    let mut lights: [Vec<Entity>; 3] = Default::default();
    let mut rests: [Vec<Vec3>; 3] = Default::default();
    for i in 0..3 {
        let world = apps[i].world_mut();
        world.resource_mut::<LightingSettings>().max_lights = 20_000;
        for _ in 0..6000 {
            let p = around(&mut rngs[i], Vec3::new(0.0, 2.0, -20.0), 24.0);
            let mut e = world.spawn(Transform::from_translation(p));
            random_light(&mut rngs[i], &mut e);
            lights[i].push(e.id());
            rests[i].push(p);
        }
    }
    let (mut used, mut dropped, mut used_ortho, mut reordered) = (0, 0, 0, 0);
    let mut last_visible = 0;
    for frame in 0..90 {
        // Over the budget: most lights dropped, or (frames 85 and 86) a fifth.
        let budget = match frame {
            f if f % 11 == 5 => 500,
            85 | 86 => last_visible * 4 / 5,
            _ => 20_000,
        };
        let over = budget < 20_000;
        let swap = frame == 70;
        for i in 0..3 {
            let world = apps[i].world_mut();
            {
                let mut s = world.resource_mut::<LightingSettings>();
                s.max_lights = budget;
                s.exact_cells = (30..40).contains(&frame);
                s.shading = if (45..55).contains(&frame) {
                    lantern::ShadingMode::PerVertex
                } else {
                    lantern::ShadingMode::PerPixel
                };
            }
            if matches!(frame, 20 | 24 | 58 | 64) {
                // Another field of view for four frames, an orthographic view for six.
                let mut cam = world.query::<&mut Camera>().single_mut(world).unwrap();
                *cam = match frame {
                    20 => Camera::perspective(1.3, 0.1, 60.0),
                    58 => Camera::orthographic(20.0, 0.0, 80.0),
                    _ => Camera::perspective(1.0, 0.1, 80.0),
                };
            }
            wobble(world, &lights[i], &rests[i], frame);
            if swap {
                for _ in 0..300 {
                    replace_one(world, &mut rngs[i], &mut lights[i], &mut rests[i]);
                }
            }
            move_camera(world, frame);
        }
        let snaps = update_all(&mut apps);
        same(
            &snaps[0],
            &snaps[1],
            &format!("frame {frame}: two threads, assigning during Cull"),
        );
        same(
            &snaps[0],
            &snaps[2],
            &format!("frame {frame}: the indexed path on two threads"),
        );
        let split = apps[2].world().resource::<LightingStats>().timings.assign_split;
        assert!(
            !split.ahead && !split.ahead_dropped,
            "frame {frame}: the indexed path: {split:?}"
        );
        let stats = apps[1].world().resource::<LightingStats>();
        let split = stats.timings.assign_split;
        last_visible = stats.lights_visible;
        used += usize::from(split.ahead);
        let ortho = apps[1].world().resource::<PackedLights>().frame.orthographic != 0;
        used_ortho += usize::from(split.ahead && ortho);
        dropped += usize::from(split.ahead_dropped);
        assert!(
            !(split.ahead && split.ahead_dropped),
            "frame {frame}: both used and dropped"
        );
        assert_eq!(
            stats.lights_dropped > 0,
            over,
            "frame {frame}: {} dropped",
            stats.lights_dropped
        );
        if (over && frame < 70) || swap {
            // The helper was started (the frame before kept `Cull`'s order,
            // so it did not record each light's end), and its work must go.
            assert!(
                split.ahead_dropped,
                "frame {frame}: the kept lights were reordered, but the helper's work was not dropped: {split:?}"
            );
        }
        reordered += usize::from(split.ahead_reordered);
        assert!(
            split.ahead || !split.ahead_reordered,
            "frame {frame}: reordered but not used: {split:?}"
        );
        if frame < 70 {
            // The lights were spawned in order: `Cull`'s order is the kept order.
            assert!(!split.ahead_reordered, "frame {frame}: {split:?}");
        } else if budget == 500 || swap {
            assert!(split.ahead_dropped, "frame {frame}: {split:?}");
        } else if frame == 72 || frame == 83 {
            // After a frame that dropped most lights, the helper is not started.
            assert!(!split.ahead && !split.ahead_dropped, "frame {frame}: {split:?}");
        } else {
            // The despawn and the spawn left the table out of key order:
            // `Rank` reorders every frame since (and drops a few on frames 85
            // and 86), and the helper's work is joined in the kept order.
            assert!(split.ahead && split.ahead_reordered, "frame {frame}: {split:?}");
        }
    }
    assert!(used >= 50, "the helper's work was used on {used} frames");
    assert!(
        used_ortho >= 3,
        "the helper's work was used on {used_ortho} orthographic frames"
    );
    assert!(dropped >= 6, "the helper's work was dropped on {dropped} frames");
    assert_eq!(
        reordered, 15,
        "the helper's work was joined in the kept order on {reordered} frames"
    );
}

/// A new `E_min`, or a new exposure while more than a quarter of the lights
/// have an infinite range (two fifths of these: their reach follows the
/// exposure), makes every light's record new, so the auto app leaves the
/// indexed path on the frame it changes and stays on the fused pass while it
/// keeps changing (each such frame would rebuild the indexed path's whole
/// store), then returns once it settles. Every frame it equals an
/// always-fused app.
#[test]
fn a_changing_exposure_the_records_follow_keeps_the_auto_choice_on_the_fused_pass() {
    RANGELESS.set(0.4);
    let mut apps = [app(CullPath::Auto, 1), app(CullPath::Fused, 1)];
    let mut rngs = [Rng(0xe4b0), Rng(0xe4b0)];
    let mut lights: [Vec<Entity>; 2] = Default::default();
    for i in 0..2 {
        for _ in 0..1500 {
            spawn(apps[i].world_mut(), &mut rngs[i], &mut lights[i]);
        }
    }
    let (mut indexed_before, mut fused_while_changing, mut indexed_after) = (false, 0, false);
    for frame in 0..80 {
        // Still, then the exposure changing every frame (an auto-exposure),
        // then `E_min` once, then still again.
        let changing = (20..40).contains(&frame);
        for a in &mut apps {
            let mut s = a.world_mut().resource_mut::<LightingSettings>();
            if changing {
                s.exposure = 1.0 + 0.01 * (frame - 19) as f32;
            }
            if frame == 50 {
                s.min_irradiance *= 1.5;
            }
        }
        let snaps = update_all(&mut apps);
        same(&snaps[1], &snaps[0], &format!("frame {frame}: the auto app"));
        let indexed = apps[0].world().resource::<LightingStats>().indexed;
        match frame {
            19 => indexed_before = indexed,
            20..40 => {
                assert!(!indexed, "frame {frame}: a new exposure, yet the indexed path ran");
                fused_while_changing += 1;
            }
            50 => assert!(!indexed, "frame {frame}: a new E_min, yet the indexed path ran"),
            79 => indexed_after = indexed,
            _ => {}
        }
    }
    assert!(
        indexed_before,
        "the still lights took the indexed path before the exposure changed"
    );
    assert_eq!(fused_while_changing, 20);
    assert!(
        indexed_after,
        "the indexed path again once the exposure and E_min settled"
    );
}

/// The indexed path's records hold the colours before the exposure, and a new
/// exposure changes only the reach of the lights of infinite range: an
/// exposure changing every frame over 1,500 lights with a range and 300
/// without keeps the auto app on the indexed path, and neither it nor an
/// always-indexed app builds its store for it. 400 more lights of infinite
/// range (more than a quarter in all) make the next new exposures build the
/// store, and the auto app leave the path. Every frame both equal an
/// always-fused app.
#[test]
fn a_changing_exposure_keeps_the_indexed_path_unless_a_quarter_has_an_infinite_range() {
    let mut apps = auto_indexed_fused(2);
    let mut rngs = [Rng(0xe4b1), Rng(0xe4b1), Rng(0xe4b1)];
    let mut lights: [Vec<Entity>; 3] = Default::default();
    for i in 0..3 {
        for _ in 0..1500 {
            spawn(apps[i].world_mut(), &mut rngs[i], &mut lights[i]);
        }
    }
    for frame in 0..70 {
        for (i, a) in apps.iter_mut().enumerate() {
            let world = a.world_mut();
            let spawns = match frame {
                15 => 300,
                45 => 400,
                _ => 0,
            };
            RANGELESS.set(1.0);
            (0..spawns).for_each(|_| spawn(world, &mut rngs[i], &mut lights[i]));
            RANGELESS.set(0.0);
            if (20..40).contains(&frame) || (50..55).contains(&frame) {
                world.resource_mut::<LightingSettings>().exposure = 1.0 + 0.01 * (frame - 19) as f32;
            }
        }
        let snaps = update_all(&mut apps);
        same(&snaps[2], &snaps[0], &format!("frame {frame}: the auto app"));
        same(&snaps[2], &snaps[1], &format!("frame {frame}: the indexed app"));
        let [auto, indexed] = [0, 1].map(|i| *apps[i].world().resource::<LightingStats>());
        assert!(indexed.indexed);
        match frame {
            19..40 => {
                assert!(
                    auto.indexed,
                    "frame {frame}: a new exposure, yet the auto app left the indexed path"
                );
                assert!(
                    !auto.store_built && !indexed.store_built,
                    "frame {frame}: a new exposure built the store ({auto:?}, {indexed:?})"
                );
            }
            50..55 => {
                assert!(
                    !auto.indexed,
                    "frame {frame}: a new exposure over 700 lights of infinite range in 2,200, yet the auto app stayed on the indexed path"
                );
                assert!(
                    indexed.store_built,
                    "frame {frame}: a new exposure over 700 lights of infinite range in 2,200, yet the store stood"
                );
            }
            _ => {}
        }
    }
    assert!(
        apps[0].world().resource::<LightingStats>().indexed,
        "the auto app came back once the exposure settled"
    );
}

/// `both_paths_equal_a_rebuild_every_frame`'s random sequence with the
/// exposure fading over stretches of frames, a new value every frame; now
/// and then it jumps to a value at which most lights' exposed colours
/// overflow (they are reported, and mend when it falls). Every frame the four
/// apps are identical; the indexed app takes most new exposures without
/// building its store (giving the lights of infinite range, `rangeless` of
/// them, their new reach), and the auto app stays on the indexed path
/// through most of them.
fn exposure_fades_equal_a_rebuild_every_frame(rangeless: f32) {
    RANGELESS.set(rangeless);
    let mut apps = four_apps();
    let mut rngs = [Rng(0xfade), Rng(0xfade), Rng(0xfade), Rng(0xfade)];
    let mut lights: [Vec<Entity>; 4] = Default::default();
    let (mut fading, mut store_kept, mut auto_indexed, mut overflowed) = (0, 0, 0, 0);
    let mut last_exposure = 1.0;
    for frame in 0..300 {
        let exposure = match frame % 100 {
            40..80 if frame % 23 == 0 => 1e12,
            40..80 => 1.0 + 0.5 * (frame as f32 * 0.2).sin(),
            _ => 1.0,
        };
        for i in 0..4 {
            let world = apps[i].world_mut();
            random_frame(world, &mut rngs[i], &mut lights[i], frame, 20);
            world.resource_mut::<LightingSettings>().exposure = exposure;
        }
        four_equal(&mut apps, frame);
        let [auto, indexed] = [1, 2].map(|i| *apps[i].world().resource::<LightingStats>());
        overflowed += usize::from(exposure == 1e12 && indexed.lights_invalid > indexed.lights_seen / 2);
        if exposure != last_exposure && frame >= 4 {
            fading += 1;
            store_kept += usize::from(!indexed.store_built);
            auto_indexed += usize::from(auto.indexed);
        }
        last_exposure = exposure;
    }
    println!(
        "{rangeless} of infinite range, {fading} new exposures: the indexed app kept its store on {store_kept}, the auto app took the indexed path on {auto_indexed}; {overflowed} overflowing"
    );
    assert!(overflowed >= 3, "{overflowed} frames overflowed most lights");
    assert!(
        store_kept * 4 >= fading * 3,
        "the store was kept on {store_kept} of {fading} new exposures"
    );
    assert!(
        auto_indexed * 2 >= fading,
        "the auto app was indexed on {auto_indexed} of {fading} new exposures"
    );
}

#[test]
fn exposure_fades_over_ranged_lights_equal_a_rebuild_every_frame() {
    exposure_fades_equal_a_rebuild_every_frame(0.0);
}

/// The same with a tenth of the lights of infinite range, whose reach the
/// indexed path updates for each new exposure.
#[test]
fn exposure_fades_over_lights_of_infinite_range_equal_a_rebuild_every_frame() {
    exposure_fades_equal_a_rebuild_every_frame(0.1);
}

/// A light of infinite range 150 m behind the camera, among 1,000 lights with
/// a range spread over a square kilometre (so the index's coarse query, not a
/// pass over every light, finds the candidates): its reach (`r_cull`, 31.6 m at exposure 1) grows with the
/// exposure until it reaches the view, at 32. The indexed path takes each new
/// exposure without a build, so it must move the light's index entry as its
/// reach grows, or its coarse query would not find it. Every frame the auto
/// and the indexed app equal an always-fused app, and the light is visible
/// at the end.
#[test]
fn a_light_of_infinite_range_reaches_the_view_as_the_exposure_rises() {
    let mut apps = auto_indexed_fused(1);
    let far = apps.each_mut().map(|a| {
        let world = a.world_mut();
        world.resource_mut::<LightingSettings>().min_irradiance = 1e-3;
        for i in 0..1000 {
            let (x, z) = ((i % 40) as f32 * 25.0 - 500.0, (i / 40) as f32 * 40.0 - 500.0);
            let light = PointLight::new(Vec3::ONE).with_range(1.0);
            world.spawn((light, Transform::from_xyz(x, 0.5, z)));
        }
        world
            .spawn((PointLight::new(Vec3::ONE), Transform::from_xyz(0.0, 2.0, 150.0)))
            .id()
    });
    for frame in 0..12 {
        let exposure = if frame < 5 { 1.0 } else { (1 << (frame - 5)) as f32 };
        for a in &mut apps {
            a.world_mut().resource_mut::<LightingSettings>().exposure = exposure;
        }
        let snaps = update_all(&mut apps);
        same(&snaps[2], &snaps[0], &format!("frame {frame}: the auto app"));
        same(&snaps[2], &snaps[1], &format!("frame {frame}: the indexed app"));
        let indexed = *apps[1].world().resource::<LightingStats>();
        // Frame 0 builds the store with every light new; frame 1 numbers
        // them again by cell, since none moved (`LightStore::renumber_due`).
        assert_eq!(
            indexed.store_built,
            frame <= 1,
            "frame {frame}: whether the store was built"
        );
        let seen = apps[2]
            .world()
            .resource::<VisibleLights>()
            .candidates
            .iter()
            .any(|c| c.entity == far[2]);
        assert_eq!(seen, exposure >= 32.0, "frame {frame}: exposure {exposure}");
    }
    assert!(apps[0].world().resource::<LightingStats>().indexed);
}

/// An always-indexed app (two threads) and an always-fused one (one), each
/// with the same `n` random lights of a range spawned from `seed`, and their
/// random number generators.
fn indexed_and_fused_with_lights(seed: u64, n: usize) -> ([App; 2], [Rng; 2], [Vec<Entity>; 2]) {
    RANGELESS.set(0.0);
    let mut apps = [app(CullPath::Indexed, 2), app(CullPath::Fused, 1)];
    let mut rngs = [Rng(seed), Rng(seed)];
    let mut lights: [Vec<Entity>; 2] = Default::default();
    for i in 0..2 {
        for _ in 0..n {
            spawn(apps[i].world_mut(), &mut rngs[i], &mut lights[i]);
        }
    }
    (apps, rngs, lights)
}

/// With `CullPath::Indexed` from the first frame, that frame's build finds
/// every light new, so it numbers them all as moving lights, in the order
/// the change scan meets them, not by cell. On the first frame on which most
/// of them sit still (a quarter or fewer of those changed), the store is
/// numbered again, the still ones by cell (`LightStore::renumber_due`,
/// counted as a build by `LightingStats::store_built`); then no more while
/// the same few lights move, nor after a burst (most lights moving on one
/// frame, which the indexed path takes light by light). Every frame equals
/// an always-fused app.
#[test]
fn a_forced_indexed_store_is_numbered_by_cell_once_its_lights_sit_still() {
    let (mut apps, mut rngs, lights) = indexed_and_fused_with_lights(0x5eed, 2000);
    let mut built = Vec::new();
    for frame in 0..40 {
        for (i, a) in apps.iter_mut().enumerate() {
            let world = a.world_mut();
            if frame == 20 {
                burst(world, &mut rngs[i], &lights[i]);
            }
            // Every fiftieth light moves on every frame.
            for &e in lights[i].iter().step_by(50) {
                world.get_mut::<Transform>(e).unwrap().translation += Vec3::new(0.05, 0.0, 0.02);
            }
        }
        let snaps = update_all(&mut apps);
        same(&snaps[1], &snaps[0], &format!("frame {frame}: the indexed app"));
        let stats = *apps[0].world().resource::<LightingStats>();
        assert!(stats.indexed);
        if stats.store_built {
            built.push(frame);
        }
    }
    assert_eq!(built, [0, 1], "the frames that built or renumbered the store");
}

/// Bursts every other frame under `CullPath::Indexed`, from the first
/// frame: the first quiet frame numbers the store by cell, with the lights
/// it changed (none) as the moving ones, so the bursts after it (which the
/// indexed path takes light by light) find it in order and it is not
/// numbered again. (Built on the next frame instead, it would land on a
/// burst and find as many lights moving, every other frame.) Every frame
/// equals an always-fused app.
#[test]
fn bursts_every_other_frame_do_not_build_the_store_every_other_frame() {
    let (mut apps, mut rngs, lights) = indexed_and_fused_with_lights(0xb0b, 2000);
    let mut built = Vec::new();
    for frame in 0..200 {
        if frame % 2 == 0 {
            for (i, a) in apps.iter_mut().enumerate() {
                burst(a.world_mut(), &mut rngs[i], &lights[i]);
            }
        }
        let snaps = update_all(&mut apps);
        same(&snaps[1], &snaps[0], &format!("frame {frame}: the indexed app"));
        if apps[0].world().resource::<LightingStats>().store_built {
            built.push(frame);
        }
    }
    assert_eq!(built, [0, 1], "the frames that built or renumbered the store");
}
