//! `--levels`: `light_cost`'s scenes 5 and 6 side by side with Bevy.
//!
//! Scene 5 is a static level: 100,000 static point lights (range 0.3 to 3)
//! over 1 km × 1 km, 1,000 more wobbling within 50 m of the camera's path,
//! the camera 2 m above the ground walking along −Z at 5 m/s (fov 1 rad,
//! far 100 m). Scene 6 is the same with nothing moving. Lantern's app is
//! `lantern_benches::level_app` (budget 1,024); Bevy's gets the same lights,
//! read back from it, and the same camera and motion. Bevy has no light
//! budget: it clusters every visible light.
//!
//! Four apps run interleaved, in a rotating order, every frame: each
//! engine's app, and each engine's app without its lighting (Lantern: the
//! same lights and motion without `LanternPlugin`, as `light_cost` does;
//! Bevy: the same entities, transforms and motion without the light
//! components). "Added" is the median whole update minus the median update
//! of the app without lighting: the time each engine's lighting adds to a frame.

use crate::bevy_side::{self, CameraSpec, window};
use crate::scenes::{LightKind, LightSpec};
use crate::{Args, Summary, ms, summarize};
use bevy_app::App;
use bevy_ecs::prelude::*;
use bevy_math::UVec3;
use glam::Vec3;
use lantern::prelude::*;
use lantern_benches::{Level, level_app};
use std::time::{Duration, Instant};

/// The lights of a level app, in spawn order, with their motion.
fn lights_of(app: &mut App) -> Vec<LightSpec> {
    let world = app.world_mut();
    let mut q = world.query::<(Entity, &PointLight, &Transform, Option<&lantern_benches::Wobble>)>();
    let mut found: Vec<(Entity, LightSpec)> = q
        .iter(world)
        .map(|(e, l, t, w)| {
            let spec = LightSpec {
                rest: w.map_or(t.translation, |w| w.rest()),
                rotation: glam::Quat::IDENTITY,
                range: l.range.expect("level lights have a range"),
                kind: LightKind::Point,
                phase: w.map_or(0.0, |w| w.phase()),
                moves: w.is_some(),
            };
            (e, spec)
        })
        .collect();
    found.sort_by_key(|(e, _)| e.index());
    found.into_iter().map(|(_, s)| s).collect()
}

fn time(app: &mut App) -> Duration {
    let t = Instant::now();
    app.update();
    t.elapsed()
}

/// The level scenes' camera: vertical field of view (radians), near and far planes.
const LEVEL_FOV: f32 = 1.0;
const LEVEL_NEAR: f32 = 0.1;
const LEVEL_FAR: f32 = 100.0;

/// Runs scenes 5 and 6 and prints their table.
pub fn run(args: &Args) {
    println!();
    let grid = LightingSettings::default().grid;
    println!("## level scenes (light_cost's 5 and 6); median ms per frame; added = update - update without lighting");
    println!(
        "# these scenes: fov {LEVEL_FOV} rad, near {LEVEL_NEAR}, far {LEVEL_FAR}; Lantern's default grid {}x{}x{} first slice {} (not --grid), Bevy's config from it",
        grid.x, grid.y, grid.z, grid.first_slice_depth
    );
    println!(
        "{:<18} {:<8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8} {:>6} {:>8}",
        "scene", "side", "stage", "other", "update", "bare upd", "added", "visible", "kept", "pairs"
    );
    for (name, level) in [
        ("5 static level", Level::static_level()),
        ("6 nothing moves", Level::nothing_moves()),
    ] {
        run_level(name, level, args);
    }
}

fn run_level(name: &str, level: Level, args: &Args) {
    let mut lantern = level_app(level, true);
    lantern.world_mut().resource_mut::<LightingSettings>().exact_cells = args.exact_cells;
    lantern.world_mut().resource_mut::<LightingSettings>().reuse_runs = !args.no_reuse;
    if let Some(t) = args.lantern_threads {
        lantern.world_mut().resource_mut::<LightingSettings>().threads = t;
    }
    let mut lantern_bare = level_app(level, false);
    let lights = lights_of(&mut lantern);
    let grid = lantern.world().resource::<LightingSettings>().grid;
    let camera = CameraSpec {
        translation: Vec3::new(0.0, 2.0, 0.0),
        fov: LEVEL_FOV,
        near: LEVEL_NEAR,
        far: LEVEL_FAR,
        speed: level.camera_speed,
    };
    let config =
        args.bevy_config
            .cluster_config(UVec3::new(grid.x, grid.y, grid.z), grid.first_slice_depth, camera.far);
    let mut bevy = bevy_side::build_with(&lights, config, camera, true);
    let mut bevy_bare = bevy_side::build_with(&lights, config, camera, false);

    let mut t = [(); 7].map(|_| Vec::with_capacity(args.frames));
    // Lantern's stages one by one: Cull, Rank, Assign, Pack.
    let mut parts = [(); 4].map(|_| Vec::with_capacity(args.frames));
    let mut splits = Vec::with_capacity(args.frames);
    // `--alternate-ahead`: (cull, assign, stages, Bevy's stage) with assign_during_cull on, and off.
    let mut alternated: [Vec<[Duration; 4]>; 2] = Default::default();
    for frame in 0..args.warmup + args.frames {
        let ahead_on = (frame / 2) % 2 == 0;
        if args.alternate_ahead {
            lantern.world_mut().resource_mut::<LightingSettings>().assign_during_cull = ahead_on;
        }
        // A rotating order, so no app always runs right after another.
        let mut took = [Duration::ZERO; 4];
        for k in 0..4 {
            let which = (frame + k) % 4;
            took[which] = match which {
                0 => time(&mut lantern),
                1 => time(&mut lantern_bare),
                2 => time(&mut bevy),
                _ => time(&mut bevy_bare),
            };
        }
        if frame < args.warmup {
            continue;
        }
        let sets = bevy.world().resource::<bevy_side::SetTimers>().last;
        let values = [
            took[0],
            lantern.world().resource::<LightingStats>().timings.lights(),
            took[1],
            took[2],
            sets[window::ASSIGN],
            sets[window::CHECK_VISIBILITY] + sets[window::UPDATE_BOUNDS],
            took[3],
        ];
        for (v, d) in t.iter_mut().zip(values) {
            v.push(d);
        }
        let st = lantern.world().resource::<LightingStats>().timings;
        for (v, d) in parts.iter_mut().zip([st.cull, st.rank, st.assign, st.pack]) {
            v.push(d);
        }
        splits.push(st.assign_split);
        alternated[usize::from(!ahead_on)].push([st.cull, st.assign, values[1], values[4]]);
    }
    if args.alternate_ahead {
        crate::print_alternated(&alternated);
    }
    let [l_upd, l_stage, l_bare, b_upd, b_stage, b_other, b_bare] = t.map(summarize);

    // Same lights, same motion: positions agree after the last frame.
    let worst = crate::position_difference(&mut bevy, &mut lantern).0;
    assert!(
        worst <= 1e-4,
        "{name}: the two apps' lights are not at the same positions ({worst})"
    );

    let stats = *lantern.world().resource::<LightingStats>();
    let produced = bevy_side::produced(&mut bevy);
    let added = |upd: Summary, bare: Summary| upd.median.saturating_sub(bare.median);
    let (b_added, l_added) = (added(b_upd, b_bare), added(l_upd, l_bare));
    println!(
        "{:<18} {:<8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8} {:>6} {:>8}",
        name,
        "bevy",
        ms(b_stage.median),
        ms(b_other.median),
        ms(b_upd.median),
        ms(b_bare.median),
        ms(b_added),
        produced.visible,
        "all",
        produced.pairs
    );
    println!(
        "{:<18} {:<8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8} {:>6} {:>8}",
        "",
        "lantern",
        ms(l_stage.median),
        "",
        ms(l_upd.median),
        ms(l_bare.median),
        ms(l_added),
        stats.lights_visible,
        stats.lights_kept,
        stats.cluster_light_pairs
    );
    let [cull, rank, assign, pack] = parts.map(summarize);
    println!(
        "{:<18} {:<8} cull {}, rank {}, assign {}, pack {} (medians)",
        "",
        "lantern",
        ms(cull.median),
        ms(rank.median),
        ms(assign.median),
        ms(pack.median)
    );
    println!("{:<18} {:<8} Assign: {}", "", "lantern", crate::split_line(&splits));
    let ratio = |a: Duration, b: Duration| a.as_secs_f64() / b.as_secs_f64().max(1e-9);
    println!(
        "{:<18} {:<8} {:>9} {:>9} {:>9} {:>9} {:>9}   (stage: Bevy assign_objects_to_clusters, other: its CheckVisibility + UpdateBounds; Lantern Cull+Rank+Assign+Pack; positions agree to {worst:.0e})",
        "",
        "bevy/lan",
        format!("{:.1}x", ratio(b_stage.median, l_stage.median)),
        "",
        format!("{:.1}x", ratio(b_upd.median, l_upd.median)),
        "",
        format!("{:.1}x", ratio(b_added, l_added)),
    );
}
