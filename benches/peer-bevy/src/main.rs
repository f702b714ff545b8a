//! Side-by-side CPU cost of Lantern's light clustering and Bevy 0.20's CPU
//! light clusterer (`bevy_light::cluster::assign`), same lights, same camera,
//! same grid, one process, frames interleaved.
//!
//! ```text
//! cargo run --release -- [--frames 200] [--warmup 20] [--scenes 1,2,3,4]
//!     [--grid 16x9x24] [--bevy-config matched|default] [--lantern-threads N]
//!     [--exact-cells] [--no-reuse] [--alternate-ahead] [--churn] [--levels] [--sweep PLOT.svg [--sweep-counts 1000,10000,100000]]
//! ```
//!
//! `--alternate-ahead` switches `LightingSettings::assign_during_cull` on
//! and off every two frames and prints Lantern's (and Bevy's) medians for
//! each half: a comparison within one process, where this machine's speed
//! holds steadier than from one process to the next.
//!
//! `--sweep` runs scene 2's layout (lights of range 1 spread through the
//! frustum) at each light count, every light moving and then none, and
//! writes the stage times against the light count as a log–log plot
//! (`PLOT.svg` and the same drawing as PNG beside it). `--levels` runs
//! `light_cost`'s scenes 5 and 6 (a static level, and nothing moving) on both
//! engines, with the time each engine's lighting adds to a frame (`level.rs`).
//!
//! Per frame, each side's `app.update()` is timed whole; inside it, Bevy's
//! `AssignLightsToClusters` set (its one system, `assign_objects_to_clusters`)
//! is timed by a system right before and one right after it, and Lantern's
//! `StageTimings::lights()` (Cull + Rank + Assign + Pack) is read from
//! `LightingStats`. The two apps alternate (A B, then B A) every frame; every
//! light moves every frame on both sides with the same motion.

mod bevy_side;
mod crosscheck;
mod lantern_side;
mod level;
mod scenes;
mod sweep;

use bevy_math::UVec3;
use lantern::ClusterGrid;
use scenes::{LightKind, SceneId};
use std::time::{Duration, Instant};

/// The command line, as `--help` prints it.
const USAGE: &str = "cargo run --release -- [--frames 200] [--warmup 20] [--scenes 1,2,3,4] [--grid 16x9x24] \
[--bevy-config matched|default] [--lantern-threads N] [--exact-cells] [--no-reuse] [--alternate-ahead] [--churn] [--levels] \
[--sweep PLOT.svg [--sweep-counts 1000,10000,100000]]";

/// Median and 90th percentile of a set of frame times.
#[derive(Clone, Copy, Debug)]
struct Summary {
    median: Duration,
    p90: Duration,
}

fn summarize(mut v: Vec<Duration>) -> Summary {
    v.sort();
    let n = v.len();
    let p90 = ((n as f64 * 0.9).ceil() as usize).clamp(1, n) - 1;
    Summary {
        median: v[n / 2],
        p90: v[p90],
    }
}

fn ms(d: Duration) -> String {
    format!("{:.3}", d.as_secs_f64() * 1e3)
}

/// The medians of Lantern's `Assign` split ([`lantern::AssignSplit`]), one line.
fn split_line(splits: &[lantern::AssignSplit]) -> String {
    if splits.is_empty() {
        return "no frames".into();
    }
    let med = |f: fn(&lantern::AssignSplit) -> Duration| ms(summarize(splits.iter().map(f).collect()).median);
    let count = |f: fn(&lantern::AssignSplit) -> usize| {
        let mut v: Vec<usize> = splits.iter().map(f).collect();
        v.sort_unstable();
        v[v.len() / 2]
    };
    format!(
        "start {}, pack {}, own share {}, wait {}, join {} ms; helpers started {} ms after their jobs; \
         this thread took {} of {} blocks; {} threads; assigned during Cull on {} of {} frames ({} dropped); \
         lights' runs reused {}, certified {} (medians a frame); lists patched on {} frames",
        med(|s| s.start),
        med(|s| s.pack),
        med(|s| s.share),
        med(|s| s.wait),
        med(|s| s.join),
        med(|s| s.helper_start),
        count(|s| s.own_blocks),
        count(|s| s.blocks),
        count(|s| s.threads),
        splits.iter().filter(|s| s.ahead).count(),
        splits.len(),
        splits.iter().filter(|s| s.ahead_dropped).count(),
        count(|s| s.reused),
        count(|s| s.certified),
        splits.iter().filter(|s| s.patched).count(),
    )
}

struct Args {
    frames: usize,
    warmup: usize,
    scenes: Vec<SceneId>,
    grid: ClusterGrid,
    bevy_config: bevy_side::BevyConfig,
    lantern_threads: Option<usize>,
    /// `LightingSettings::exact_cells` on Lantern's side.
    exact_cells: bool,
    /// `--no-reuse`: `LightingSettings::reuse_runs` off on Lantern's side.
    no_reuse: bool,
    /// `--sweep PLOT.svg`: the light-count sweep instead of the scenes.
    sweep: Option<std::path::PathBuf>,
    /// Light counts of the sweep.
    sweep_counts: Vec<usize>,
    /// `--levels`: scenes 5 and 6 instead of the scenes.
    levels: bool,
    /// `--alternate-ahead`: `LightingSettings::assign_during_cull` switched
    /// on and off every two frames, and Lantern's medians printed for each
    /// (a comparison within one process, where this machine's speed is steady).
    alternate_ahead: bool,
    /// `--churn`: scenes 1–4 with Lantern's lights out of their entity order
    /// in their tables ([`lantern_side::churn`]), as after despawns and spawns.
    churn: bool,
}

fn parse_args() -> Args {
    let mut a = Args {
        frames: 200,
        warmup: 20,
        scenes: SceneId::ALL.to_vec(),
        grid: ClusterGrid {
            x: 16,
            y: 9,
            z: 24,
            first_slice_depth: 5.0,
        },
        bevy_config: bevy_side::BevyConfig::Matched,
        lantern_threads: None,
        exact_cells: false,
        no_reuse: false,
        sweep: None,
        sweep_counts: vec![1_000, 3_000, 10_000, 30_000, 100_000],
        levels: false,
        alternate_ahead: false,
        churn: false,
    };
    let mut it = std::env::args().skip(1);
    while let Some(arg) = it.next() {
        let mut value = || it.next().unwrap_or_else(|| panic!("{arg} needs a value"));
        match arg.as_str() {
            "--frames" => a.frames = value().parse().expect("--frames N"),
            "--warmup" => a.warmup = value().parse().expect("--warmup N"),
            "--scenes" => {
                a.scenes = value()
                    .split(',')
                    .map(|s| SceneId::parse(s).unwrap_or_else(|| panic!("unknown scene {s}")))
                    .collect()
            }
            "--grid" => {
                let d: Vec<u32> = value().split('x').map(|d| d.parse().expect("grid dimension")).collect();
                assert_eq!(d.len(), 3, "--grid XxYxZ");
                a.grid.x = d[0];
                a.grid.y = d[1];
                a.grid.z = d[2];
            }
            "--bevy-config" => {
                a.bevy_config = match value().as_str() {
                    "matched" => bevy_side::BevyConfig::Matched,
                    "default" => bevy_side::BevyConfig::Default,
                    other => panic!("unknown --bevy-config {other}"),
                }
            }
            "--lantern-threads" => a.lantern_threads = Some(value().parse().expect("--lantern-threads N")),
            "--exact-cells" => a.exact_cells = true,
            "--no-reuse" => a.no_reuse = true,
            "--levels" => a.levels = true,
            "--alternate-ahead" => a.alternate_ahead = true,
            "--churn" => a.churn = true,
            "--sweep" => a.sweep = Some(value().into()),
            "--sweep-counts" => {
                a.sweep_counts = value().split(',').map(|v| v.parse().expect("a light count")).collect()
            }
            "--help" | "-h" => {
                println!("{USAGE}");
                std::process::exit(0);
            }
            other => {
                eprintln!("unknown argument {other}\n{USAGE}");
                std::process::exit(2);
            }
        }
    }
    assert!(a.frames > 0, "--frames must be positive");
    a
}

/// One scene's measurements.
struct Row {
    name: String,
    bevy_stage: Summary,
    bevy_update: Summary,
    bevy_vis: Summary,
    bevy_bounds: Summary,
    lantern_stage: Summary,
    /// Lantern's Cull, Rank, Assign and Pack, each summarized on its own.
    lantern_parts: [Summary; 4],
    /// The medians of Assign's split ([`split_line`]).
    assign_split: String,
    lantern_update: Summary,
    /// Whole updates of each engine's app without its lighting.
    bevy_bare: Summary,
    lantern_bare: Summary,
    bevy: bevy_side::Produced,
    lantern: lantern_side::Produced,
    check: Option<crosscheck::Report>,
}

/// The largest coordinate difference between the two apps' light positions
/// (spawn order), and Lantern's positions.
fn position_difference(bevy: &mut bevy_app::App, lantern: &mut bevy_app::App) -> (f32, Vec<glam::Vec3>) {
    let pb = bevy_side::positions(bevy);
    let pl = lantern_side::positions(lantern);
    assert_eq!(pb.len(), pl.len(), "light counts differ");
    let worst = pb
        .iter()
        .zip(&pl)
        .map(|(a, b)| (*a - *b).abs().max_element())
        .fold(0.0f32, f32::max);
    (worst, pl)
}

impl Row {
    /// The time an engine's lighting adds to a frame: the median whole update
    /// minus the median update of the same app without its lighting.
    fn added(&self, lantern: bool) -> Duration {
        if lantern {
            self.lantern_update.median.saturating_sub(self.lantern_bare.median)
        } else {
            self.bevy_update.median.saturating_sub(self.bevy_bare.median)
        }
    }
}

fn run_scene(scene: SceneId, args: &Args) -> Row {
    let (mut lantern_app, lights) = lantern_side::build(scene, args.grid, args.lantern_threads);
    if args.churn {
        let moved = lantern_side::churn(&mut lantern_app);
        println!("--churn: {moved} of Lantern's lights moved to the end of their tables");
    }
    run_apps(scene.name().to_string(), lantern_app, &lights, false, args)
}

/// Builds Bevy's app for `lights`, runs both apps interleaved and checks
/// them against each other. `still`: no light moves on either side.
fn run_apps(
    name: String,
    mut lantern_app: bevy_app::App,
    lights: &[scenes::LightSpec],
    still: bool,
    args: &Args,
) -> Row {
    {
        let mut settings = lantern_app.world_mut().resource_mut::<lantern::LightingSettings>();
        settings.exact_cells = args.exact_cells;
        settings.reuse_runs = !args.no_reuse;
    }
    let dims = UVec3::new(args.grid.x, args.grid.y, args.grid.z);
    let config = args
        .bevy_config
        .cluster_config(dims, args.grid.first_slice_depth, scenes::FAR);
    let mut bevy_app = bevy_side::build(lights, config);
    let mut bevy_bare = bevy_side::build_with(lights, config, bevy_side::CameraSpec::scenes(), false);
    let mut lantern_bare = lantern_side::bare_app(lights);
    if still {
        bevy_side::hold_still(&mut bevy_app);
        bevy_side::hold_still(&mut bevy_bare);
        lantern_side::hold_still(&mut lantern_app);
        lantern_side::hold_still(&mut lantern_bare);
    }
    let spots = lights
        .iter()
        .filter(|l| matches!(l.kind, LightKind::Spot { .. }))
        .count();
    println!();
    println!(
        "## scene {}: {} lights ({} point, {} spot){}; Lantern threads {}, exact cells {}; Bevy {:?}",
        name,
        lights.len(),
        lights.len() - spots,
        spots,
        if still { ", none moving" } else { ", every one moving" },
        lantern_side::threads(&lantern_app),
        args.exact_cells,
        config
    );

    let mut bevy_stage = Vec::with_capacity(args.frames);
    let mut bevy_update = Vec::with_capacity(args.frames);
    let mut bevy_vis = Vec::with_capacity(args.frames);
    let mut bevy_bounds = Vec::with_capacity(args.frames);
    let mut lantern_stage = Vec::with_capacity(args.frames);
    let mut lantern_parts: [Vec<Duration>; 4] = Default::default();
    let mut assign_split = Vec::with_capacity(args.frames);
    let mut lantern_update = Vec::with_capacity(args.frames);
    let (mut bevy_bare_update, mut lantern_bare_update) = (Vec::new(), Vec::new());
    let time_bare = |app: &mut bevy_app::App| {
        let t = Instant::now();
        app.update();
        t.elapsed()
    };
    // `--alternate-ahead`: (cull, assign, stages, Bevy's stage) with assign_during_cull on, and off.
    let mut alternated: [Vec<[Duration; 4]>; 2] = Default::default();
    for frame in 0..args.warmup + args.frames {
        let ahead_on = (frame / 2) % 2 == 0;
        if args.alternate_ahead {
            lantern_app
                .world_mut()
                .resource_mut::<lantern::LightingSettings>()
                .assign_during_cull = ahead_on;
        }
        let mut time_bevy = || {
            let t = Instant::now();
            bevy_app.update();
            let whole = t.elapsed();
            (whole, bevy_app.world().resource::<bevy_side::SetTimers>().last)
        };
        let mut time_lantern = || {
            let t = Instant::now();
            lantern_app.update();
            let whole = t.elapsed();
            (whole, lantern_side::timings(&lantern_app).lights())
        };
        let (b, l) = if frame % 2 == 0 {
            let b = time_bevy();
            (b, time_lantern())
        } else {
            let l = time_lantern();
            (time_bevy(), l)
        };
        let (bb, lb) = if frame % 2 == 0 {
            let bb = time_bare(&mut bevy_bare);
            (bb, time_bare(&mut lantern_bare))
        } else {
            let lb = time_bare(&mut lantern_bare);
            (time_bare(&mut bevy_bare), lb)
        };
        if frame == 0 {
            for (name, systems) in bevy_side::window::NAMES
                .iter()
                .zip(bevy_side::systems_in_timed_windows(&bevy_app))
            {
                println!("Bevy systems inside the {name} timer (executable order): {systems:?}");
            }
        }
        if frame >= args.warmup {
            bevy_update.push(b.0);
            bevy_stage.push(b.1[bevy_side::window::ASSIGN]);
            bevy_vis.push(b.1[bevy_side::window::CHECK_VISIBILITY]);
            bevy_bounds.push(b.1[bevy_side::window::UPDATE_BOUNDS]);
            lantern_update.push(l.0);
            lantern_stage.push(l.1);
            let st = lantern_side::timings(&lantern_app);
            for (v, d) in lantern_parts.iter_mut().zip([st.cull, st.rank, st.assign, st.pack]) {
                v.push(d);
            }
            assign_split.push(st.assign_split);
            alternated[usize::from(!ahead_on)].push([st.cull, st.assign, l.1, b.1[bevy_side::window::ASSIGN]]);
            bevy_bare_update.push(bb);
            lantern_bare_update.push(lb);
        }
    }

    if args.alternate_ahead {
        print_alternated(&alternated);
    }
    // Same motion on both sides: positions after the last frame must agree.
    let (max_diff, pl) = position_difference(&mut bevy_app, &mut lantern_app);
    println!("max |position difference| between the two apps after the last frame: {max_diff:e}");
    assert!(max_diff <= 1e-5, "the two apps' lights are not at the same positions");
    let check = crosscheck::compare(&mut bevy_app, &mut lantern_app, lights, &pl);

    Row {
        name,
        bevy_stage: summarize(bevy_stage),
        bevy_update: summarize(bevy_update),
        bevy_vis: summarize(bevy_vis),
        bevy_bounds: summarize(bevy_bounds),
        lantern_stage: summarize(lantern_stage),
        lantern_parts: lantern_parts.map(summarize),
        assign_split: split_line(&assign_split),
        lantern_update: summarize(lantern_update),
        bevy_bare: summarize(bevy_bare_update),
        lantern_bare: summarize(lantern_bare_update),
        bevy: bevy_side::produced(&mut bevy_app),
        lantern: lantern_side::produced(&lantern_app),
        check,
    }
}

fn print_row(r: &Row) {
    let b = &r.bevy;
    let l = &r.lantern;
    println!(
        "{:<20} {:<8} {:>9} {:>9} {:>9} {:>9} {:>8} {:>8} {:>11} {:>8} {:>5}",
        "scene",
        "side",
        "stage med",
        "stage p90",
        "upd med",
        "upd p90",
        "visible",
        "in-clus",
        "clusters",
        "pairs",
        "max/c"
    );
    println!(
        "{:<20} {:<8} {:>9} {:>9} {:>9} {:>9} {:>8} {:>8} {:>11} {:>8} {:>5}",
        r.name,
        "bevy",
        ms(r.bevy_stage.median),
        ms(r.bevy_stage.p90),
        ms(r.bevy_update.median),
        ms(r.bevy_update.p90),
        b.visible,
        b.in_clusters,
        format!("{}x{}x{}", b.dims.x, b.dims.y, b.dims.z),
        b.pairs,
        b.max_per_cluster
    );
    println!(
        "{:<20} {:<8} {:>9} {:>9} {:>9} {:>9} {:>8} {:>8} {:>11} {:>8} {:>5}",
        "",
        "lantern",
        ms(r.lantern_stage.median),
        ms(r.lantern_stage.p90),
        ms(r.lantern_update.median),
        ms(r.lantern_update.p90),
        l.visible,
        l.in_clusters,
        l.clusters,
        l.pairs,
        l.max_per_cluster
    );
    let ratio = |a: Duration, b: Duration| a.as_secs_f64() / b.as_secs_f64().max(1e-12);
    println!(
        "{:<20} {:<8} {:>9} {:>9} {:>9} {:>9}   (Bevy: {} clusters, index count {}, far {}; Lantern kept {})",
        "",
        "bevy/lan",
        format!("{:.2}x", ratio(r.bevy_stage.median, r.lantern_stage.median)),
        format!("{:.2}x", ratio(r.bevy_stage.p90, r.lantern_stage.p90)),
        format!("{:.2}x", ratio(r.bevy_update.median, r.lantern_update.median)),
        format!("{:.2}x", ratio(r.bevy_update.p90, r.lantern_update.p90)),
        b.dims.x * b.dims.y * b.dims.z,
        b.index_count,
        b.far,
        l.kept
    );
    let (b_added, l_added) = (r.added(false), r.added(true));
    println!(
        "{:<20} added (whole update minus the same app without its lighting, medians): Bevy {} ms, Lantern {} ms, {:.2}x",
        "",
        ms(b_added),
        ms(l_added),
        ratio(b_added, l_added)
    );
    println!(
        "{:<20} Bevy's other light sets, median / p90: CheckVisibility {} / {} ms, UpdateBounds {} / {} ms",
        "",
        ms(r.bevy_vis.median),
        ms(r.bevy_vis.p90),
        ms(r.bevy_bounds.median),
        ms(r.bevy_bounds.p90)
    );
    let [cull, rank, assign, pack] = r.lantern_parts.map(|p| ms(p.median));
    println!(
        "{:<20} Lantern's stages, medians: cull {cull}, rank {rank}, assign {assign}, pack {pack} ms",
        ""
    );
    println!("{:<20} Lantern's Assign, medians: {}", "", r.assign_split);
    match &r.check {
        Some(c) => println!(
            "{:<20} pairs: both {}, only Bevy {}, only Lantern {}; point pairs vs exact sphere-cluster distance: \
             Lantern misses {} (worst {:.1e} r, {} confirmed by sampling), Bevy misses {} (worst {:.1e} r, {} confirmed), \
             not touching: Bevy lists {}, Lantern lists {}; one-sided spot pairs Bevy {} ({} reach the cluster) / Lantern {} ({} reach it)",
            "",
            c.both,
            c.bevy_only,
            c.lantern_only,
            c.lantern_misses,
            c.lantern_worst_miss,
            c.misses_confirmed.0,
            c.bevy_misses,
            c.bevy_worst_miss,
            c.misses_confirmed.1,
            c.bevy_extra,
            c.lantern_extra,
            c.spot_one_sided.0,
            c.spot_one_sided_touching.0,
            c.spot_one_sided.1,
            c.spot_one_sided_touching.1
        ),
        None => println!("{:<20} (pair-by-pair check skipped: the grids differ)", ""),
    }
}

fn main() {
    let args = parse_args();
    println!(
        "# Lantern vs Bevy 0.20 CPU clustering: build {}, bevy executor {}, {} frames (+{} warm-up) per side, interleaved",
        if cfg!(feature = "multi_threaded") {
            "multi_threaded"
        } else {
            "single-threaded (default)"
        },
        if cfg!(feature = "multi_threaded") {
            "multi-threaded"
        } else {
            "single-threaded"
        },
        args.frames,
        args.warmup
    );
    println!(
        "# {}x{}, fov pi/4, near {}, far {}; Lantern grid {}x{}x{} first slice {}; Bevy config {:?}; available_parallelism {}",
        scenes::WIDTH,
        scenes::HEIGHT,
        scenes::NEAR,
        scenes::FAR,
        args.grid.x,
        args.grid.y,
        args.grid.z,
        args.grid.first_slice_depth,
        args.bevy_config,
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    println!(
        "# stage = Bevy: AssignLightsToClusters set (assign_objects_to_clusters); Lantern: StageTimings::lights() (Cull+Rank+Assign+Pack)"
    );
    println!(
        "# upd = one whole app.update(); times in ms; visible = Bevy: lights with ViewVisibility, Lantern: LightingStats::lights_visible"
    );
    println!(
        "# in-clus = distinct lights listed by >= 1 cluster; pairs = cluster-light index entries; max/c = most lights in one cluster"
    );
    if args.levels {
        level::run(&args);
        return;
    }
    if let Some(plot) = &args.sweep {
        sweep::run(&args, plot);
        return;
    }
    let rows: Vec<Row> = args.scenes.iter().map(|&s| run_scene(s, &args)).collect();
    println!();
    println!("## summary");
    for r in &rows {
        print_row(r);
    }
}

/// `--alternate-ahead`'s line: the medians of the frames with
/// `assign_during_cull` on, and off (each `[cull, assign, stages, Bevy's stage]`).
fn print_alternated(alternated: &[Vec<[Duration; 4]>; 2]) {
    let [on, off] = [0, 1].map(|i| {
        std::array::from_fn::<f64, 4, _>(|k| {
            summarize(alternated[i].iter().map(|x| x[k]).collect()).median.as_secs_f64() * 1e3
        })
    });
    println!(
        "assign during Cull, switched every two frames: on: cull {:.3}, assign {:.3}, stages {:.3} ms \
         (Bevy's stage {:.3}); off: cull {:.3}, assign {:.3}, stages {:.3} ms (Bevy's stage {:.3}); \
         stages on/off {:.3}, Bevy's on/off {:.3}",
        on[0],
        on[1],
        on[2],
        on[3],
        off[0],
        off[1],
        off[2],
        off[3],
        on[2] / off[2],
        on[3] / off[3]
    );
}
