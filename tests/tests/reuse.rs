//! Kept cluster runs (`LightingSettings::reuse_runs`, `lantern::cluster`'s
//! `reuse` module) against fresh walks.
//!
//! - The claim the cache rests on: where the walk gives the same runs for a
//!   light's sphere shrunk and grown by `M` ([`reuse_margins_at`], at each level; a spot's
//!   cone tests too, [`reuse_growths`]), it gives them for the light moved
//!   by up to `m` in any direction. Checked
//!   over random grids, perspective and orthographic projections, box and
//!   exact cells, near planes down to 1e-3 and far planes up to 1e5, lights
//!   behind the camera, across the near plane and at the frustum's edges,
//!   each moved to the margin's edge along the axes and in random directions.
//! - Through the plugin: wobbling lights, assigned during `Cull` with the
//!   runs kept, give the lists of an app that walks every light every frame,
//!   frame after frame, while most lights' runs are reused, and while
//!   lights leaving the view and coming back, despawns and spawns shrink,
//!   shift and grow the chunks the runs are kept by; most frames' lists are
//!   last frame's patched with the lights whose runs changed
//!   (`AssignSplit::patched`).

use bevy_app::App;
use bevy_ecs::prelude::*;
use glam::Vec3;
use lantern::ClusterGrid;
use lantern::PackedLights;
use lantern::cluster::{ClusterLayout, LightBound, REUSE_LEVELS, reuse_growths, reuse_margins_at};
use lantern::prelude::*;
use lantern_tests::rng::Rng;

fn runs(l: &ClusterLayout, b: &LightBound, exact: bool) -> Vec<(usize, usize)> {
    let mut v = Vec::new();
    l.for_each_run(b, exact, |a, n| v.push((a, n)));
    v
}

/// The narrower (`sign` −1) or wider (1) certifying walk, as the cache makes it.
fn certifying(l: &ClusterLayout, b: &LightBound, big: f32, sign: f32, exact: bool) -> Vec<(usize, usize)> {
    let (radius, grow) = reuse_growths(b.radius, big, b.cone.as_ref(), sign);
    let mut v = Vec::new();
    l.for_each_run_grown(&LightBound { radius, ..*b }, exact, grow, |a, n| v.push((a, n)));
    v
}

/// A point light at `at`, or a spot with its apex there.
fn light_at(at: Vec3, r: f32, spot: Option<(Vec3, f32)>) -> LightBound {
    match spot {
        None => LightBound::point(at, r),
        Some((axis, outer)) => LightBound::spot(at, axis, r, outer),
    }
}

fn random_layout(rng: &mut Rng) -> (ClusterLayout, f32) {
    let near = rng.pick(&[1e-3, 0.1, 1.0]);
    let far = rng.pick(&[20.0, 100.0, 1e5]);
    let grid = ClusterGrid {
        x: 1 + rng.below(32) as u32,
        y: 1 + rng.below(18) as u32,
        z: 1 + rng.below(48) as u32,
        first_slice_depth: rng.range(0.5, 8.0),
    };
    let aspect = rng.range(0.5, 2.5);
    let layout = if rng.f() < 0.2 {
        ClusterLayout::orthographic(&grid, rng.range(1.0, 50.0), aspect, near, far)
    } else {
        ClusterLayout::new(&grid, rng.range(0.3, 2.2), aspect, near, far)
    };
    (layout, far.min(100.0))
}

#[test]
fn runs_certified_at_a_point_hold_for_every_move_within_the_margin() {
    let mut rng = Rng(0x5eed_f4e0_5e00);
    let (mut certified, mut spots, mut moves) = (0usize, 0usize, 0usize);
    for _ in 0..3000 {
        let (layout, scale) = random_layout(&mut rng);
        let exact = rng.f() < 0.3;
        for _ in 0..8 {
            // From behind the camera to deep in the view, some across the
            // near plane, some near the frustum's sides.
            let depth = rng.range(-0.2, 1.0) * scale;
            let lateral = depth.abs().max(1.0) * rng.pick(&[0.2, 1.0, 1.5]);
            let apex = Vec3::new(rng.range(-lateral, lateral), rng.range(-lateral, lateral), -depth);
            let r = scale * rng.pick(&[0.003, 0.01, 0.05, 0.3]) * rng.range(0.5, 1.0);
            let spot = (rng.f() < 0.5).then(|| (rng.unit(), rng.range(0.02, std::f32::consts::FRAC_PI_2)));
            let b0 = light_at(apex, r, spot);
            // Every margin level a certification may try.
            let level = (rng.f() * REUSE_LEVELS as f32) as u32 % REUSE_LEVELS;
            let (m, big) = reuse_margins_at(b0.center, b0.radius, level);
            if b0.radius <= big {
                continue;
            }
            let lists = certifying(&layout, &b0, big, -1.0, exact);
            if lists != certifying(&layout, &b0, big, 1.0, exact) {
                continue;
            }
            certified += 1;
            spots += spot.is_some() as usize;
            // The runs certified are those of the light itself.
            assert_eq!(runs(&layout, &b0, exact), lists);
            let axes = [Vec3::X, Vec3::NEG_X, Vec3::Y, Vec3::NEG_Y, Vec3::Z, Vec3::NEG_Z];
            let dirs = axes.into_iter().chain((0..10).map(|_| rng.unit()));
            for dir in dirs {
                // At the margin's edge (as far as the cache's own f32 test
                // of the bound's centre lets a light go).
                let moved = [1.0, 1.0 - 1e-6, 1.0 - 1e-4]
                    .map(|k| light_at(apex + dir * (m * k), r, spot))
                    .into_iter()
                    .find(|b| (b.center - b0.center).length_squared() <= m * m);
                let Some(b) = moved else { continue };
                moves += 1;
                assert_eq!(
                    runs(&layout, &b, exact),
                    lists,
                    "a light certified at {b0:?} (level {level}, m {m}, M {big}, exact {exact}) walked to other runs at {b:?}, \
                     on {layout:?}"
                );
            }
        }
    }
    // Most lights certify, so the claim was checked for many.
    println!("{certified} lights certified ({spots} spots), {moves} moves checked");
    assert!(
        certified > 10_000 && spots > 4_000,
        "only {certified} lights certified ({spots} spots)"
    );
    assert!(moves > 100_000, "only {moves} moves checked");
}

/// Lights on a wobble, as the benches move them: about 0.0015 units a
/// frame. With `true`, the light blinks as [`Blink`] makes it.
#[derive(Component)]
struct Wobble(Vec3, f32, bool);

/// The last lights spawned leave the view on every fifth frame and come
/// back on the next: the last chunk loses them and gets them back. As a
/// component it also puts them in a table of their own, which `Cull` visits
/// first, so `Rank` reorders the candidates every frame.
#[derive(Component)]
struct Blink;

fn wobble(time: Res<Tick>, mut q: Query<(&Wobble, &mut Transform, Has<Blink>)>) {
    let frame = (time.0 * 60.0).round() as u32;
    for (w, mut t, blink) in &mut q {
        let a = w.1 + time.0;
        t.translation = w.0 + Vec3::new(a.sin(), (a * 1.3).cos(), (a * 0.7).sin()) * 0.05;
        if (blink || w.2) && frame % 5 == 4 {
            t.translation = Vec3::new(0.0, 0.0, 100.0);
        }
    }
}

#[derive(Resource, Default)]
struct Tick(f32);

fn app(reuse: bool, lights: usize, blink_component: bool) -> App {
    let mut app = App::new();
    app.add_plugins(LanternPlugin::headless(640, 360).without_renderer());
    {
        let mut s = app.world_mut().resource_mut::<LightingSettings>();
        s.threads = 2;
        s.reuse_runs = reuse;
        s.assign_during_cull = reuse;
        s.grid = ClusterGrid {
            x: 16,
            y: 9,
            z: 24,
            first_slice_depth: 5.0,
        };
        s.max_lights = lights;
    }
    app.init_resource::<Tick>();
    app.add_systems(bevy_app::Update, wobble);
    app.world_mut().spawn((
        Camera::perspective(std::f32::consts::FRAC_PI_4, 0.1, 200.0),
        Transform::default(),
    ));
    let mut rng = Rng(0x001a_7e55);
    for i in 0..lights {
        let depth = rng.range(1.0, 60.0);
        let rest = Vec3::new(rng.range(-0.8, 0.8) * depth, rng.range(-0.45, 0.45) * depth, -depth);
        let range = rng.pick(&[0.5, 1.0, 4.0, 10.0]);
        let mut e = app.world_mut().spawn((
            PointLight::new(Vec3::ONE).with_range(range),
            Wobble(rest, i as f32 * 0.618, !blink_component && i + 3 >= lights),
            Transform::from_translation(rest),
        ));
        if blink_component && i + 3 >= lights {
            e.insert(Blink);
        }
    }
    app
}

#[test]
fn kept_runs_give_the_lists_of_a_walk_every_frame() {
    kept_runs_against_walks(false);
}

#[test]
fn kept_runs_give_the_lists_of_a_walk_every_frame_as_rank_reorders_them() {
    kept_runs_against_walks(true);
}

/// `reordered`: the blinking lights are in a table of their own, and `Rank`
/// reorders the candidates every frame (the lists are then joined in the
/// kept order, never patched).
fn kept_runs_against_walks(reordered: bool) {
    let lights = 5000;
    let (mut kept, mut walked) = (app(true, lights, reordered), app(false, lights, reordered));
    let (mut reused, mut ahead_frames, mut patched, mut reordered_frames) = (0usize, 0usize, 0usize, 0usize);
    let frames = 60;
    for frame in 0..frames {
        for a in [&mut kept, &mut walked] {
            a.world_mut().resource_mut::<Tick>().0 = frame as f32 / 60.0;
            if frame == 20 || frame == 35 {
                // Fewer candidates: the last chunks shrink and the lights after a gap shift.
                let mut q = a.world_mut().query_filtered::<Entity, With<Wobble>>();
                let mut gone: Vec<Entity> = q.iter(a.world()).collect();
                gone.sort();
                for e in gone.into_iter().step_by(7) {
                    a.world_mut().despawn(e);
                }
            }
            if frame == 45 {
                // More again, into the freed entity slots.
                let mut rng = Rng(0xadd);
                for i in 0..600 {
                    let rest = Vec3::new(rng.range(-10.0, 10.0), rng.range(-5.0, 5.0), -rng.range(2.0, 40.0));
                    a.world_mut().spawn((
                        PointLight::new(Vec3::ONE).with_range(rng.pick(&[0.5, 2.0])),
                        Wobble(rest, i as f32, false),
                        Transform::from_translation(rest),
                    ));
                }
            }
            a.update();
        }
        let lists = |a: &App| a.world().resource::<PackedLights>().lists.clone();
        assert_eq!(lists(&kept), lists(&walked), "frame {frame}: the lists differ");
        let ids = |a: &App| a.world().resource::<PackedLights>().entities.clone();
        assert_eq!(ids(&kept), ids(&walked), "frame {frame}: the kept lights differ");
        let split = kept.world().resource::<LightingStats>().timings.assign_split;
        assert!(
            split.reused <= lights,
            "frame {frame}: {} reused of {lights}",
            split.reused
        );
        if split.ahead {
            ahead_frames += 1;
            reordered_frames += split.ahead_reordered as usize;
            reused += split.reused;
            patched += split.patched as usize;
        }
        assert_eq!(
            walked.world().resource::<LightingStats>().timings.assign_split.reused,
            0
        );
    }
    let stats = kept.world().resource::<LightingStats>();
    assert!(stats.lights_kept > lights / 2, "only {} lights kept", stats.lights_kept);
    // Assigned during `Cull` on most frames (not the first, nor those after
    // the despawns and spawns, which change the candidates' order), with a
    // good part of the lights' runs reused (not the nearest: at depth 1 to 5
    // a light moves more in a frame than its margin; nor on the frames
    // after the chunks shifted, which certify again).
    assert!(
        ahead_frames >= frames - 12,
        "assigned during Cull on {ahead_frames} of {frames} frames"
    );
    println!(
        "{reused} runs reused over {ahead_frames} frames of {} lights ({:.0}%); lists patched on {patched} frames, reordered on {reordered_frames}",
        stats.lights_kept,
        100.0 * reused as f64 / (ahead_frames * stats.lights_kept) as f64
    );
    // Last frame's lists patched with the changes on most frames that
    // follow one assigned the same way (not after the chunks shifted).
    if reordered {
        assert!(
            reordered_frames * 2 >= ahead_frames,
            "reordered on {reordered_frames} of {ahead_frames} frames"
        );
    } else {
        // Patched until the first despawns, but on the frames the blinking
        // lights change the candidates (after that `Rank` reorders them).
        assert!(patched >= 8, "lists patched on {patched} of {ahead_frames} frames");
    }
    assert!(
        reused > ahead_frames * stats.lights_kept / 4,
        "{reused} runs reused over {ahead_frames} frames of {} lights",
        stats.lights_kept
    );
}
