//! Per-stage CPU cost of Lantern's lights with every light moving: a table of
//! median times per stage over many frames, for both benchmark layouts.
//! `read-only` is a floor: one query pass that only reads each light's
//! translation and range, repeated on the same data (so the lights are in
//! cache). `in-frame` is the same pass run inside the frame where `Cull`
//! runs, on extra frames interleaved with the kept ones: it finds the lights
//! just written by the motion system and the propagation, as `Cull` does.
//! `update` is the whole `App::update()`: the bench's own motion system,
//! transform propagation and Lantern's stages.
//!
//! The level scenes follow (5: a static level of 100k lights with 1k moving
//! near a walking camera; 6: the same with nothing moving; 7: a million
//! lights, 1% moving, budget 1024), with the visible and kept counts, the
//! lights that changed per frame, the share of frames `Cull` took its indexed
//! path, the bytes a renderer would upload (the arrays that changed since the
//! last frame, as `Renderer::render` decides), the memory of Lantern's light
//! store per light, the slowest frame's light stages (`worst`: on the indexed
//! path, the frame that built the store), and `added`: the whole update minus the same app without
//! Lantern (same motion, same propagation), run interleaved frame by frame.
//!
//! `--crossover` instead prints the light-stage time of each `Cull` path,
//! forced, on a 100k-light level with a given share of its lights moving:
//! the measurement behind the auto choice's thresholds.
//!
//! `--exposure-fade` runs levels 5 and 7 (or the one `--level` names)
//! through three exposure fades of 20 frames each, as an auto-exposure
//! makes them: the auto path's light stages on still frames, on the
//! frames of a fade, and the worst frame after it (where the indexed path's
//! store would be built again if the fade had left that path); then the
//! same fade with `CullPath::Indexed` forced; and how many frames built the
//! store (`LightingStats::store_built`), and which warm-up frames built it,
//! with what each took. Every light of these levels has a range, so the
//! store's records take a new exposure as they are; then both again with
//! every tenth point light of infinite range (its colours scaled so that
//! its reach at exposure 1 is its range), whose reach the indexed path
//! updates on each new exposure.
//!
//! `--store-builds` times the indexed path's store builds alone on levels 5
//! and 7 (or the one `--level` names), `CullPath::Indexed` forced: `Cull`
//! on frames that build it from an empty store (`LightStore::clear` before
//! the frame), and on frames with a new `E_min`, which build it over the
//! last build (medians of `--frames`, at most 40 for level 5 and 10 for 7).
//!
//! `cargo run --release -p lantern-benches --bin light_cost -- [--frames 200] [--threads N] [--exact-cells] [--rebuild] [--level 5|6|7] [--grid 16x9x24] [--levels-only] [--no-levels] [--layout a|b] [--count N] [--crossover] [--exposure-fade] [--store-builds]`

/// The command line, for `--help`.
const USAGE: &str = "cargo run --release -p lantern-benches --bin light_cost -- [--frames 200] [--threads N] [--exact-cells] [--rebuild] [--level 5|6|7] [--grid 16x9x24] [--levels-only] [--no-levels] [--layout a|b] [--count N] [--crossover] [--exposure-fade] [--store-builds]";

use bevy_ecs::prelude::*;
use lantern::prelude::*;
use lantern::{CullPath, LightStore, PackedLights};
use lantern_benches::{Layout, Level, app, level_app};
use std::time::Duration;

/// The arrays a renderer uploads, as last frame left them.
type Arrays = (
    lantern::gpu::GpuFrame,
    Vec<lantern::gpu::GpuLight>,
    lantern::cluster::ClusterLists,
);

fn arrays(a: &bevy_app::App) -> Arrays {
    let p = a.world().resource::<PackedLights>();
    (p.frame, p.lights.clone(), p.lists.clone())
}

/// Bytes of the arrays in `now` that differ from `last` (all of them on the first frame).
fn changed_bytes(now: &Arrays, last: Option<&Arrays>) -> usize {
    let sizes = [
        size_of_val(&now.0),
        size_of_val(now.1.as_slice()),
        size_of_val(now.2.ranges.as_slice()),
        size_of_val(now.2.indices.as_slice()),
    ];
    let Some(l) = last else { return sizes.iter().sum() };
    let same = [
        now.0 == l.0,
        now.1 == l.1,
        now.2.ranges == l.2.ranges,
        now.2.indices == l.2.indices,
    ];
    sizes.iter().zip(same).filter(|(_, s)| !s).map(|(n, _)| n).sum()
}

/// The in-frame floor: on the frames it is switched on, one pass that only
/// reads every point light's translation and range, run where `Cull` runs
/// (after transform propagation, before Lantern's stages), so it finds the
/// lights in the cache state `Cull` finds them in: just written by the motion
/// system and the propagation. Those frames' own stage times are not kept.
#[derive(Resource, Default)]
struct InFrameFloor {
    on: bool,
    times: Vec<Duration>,
}

fn in_frame_floor(mut floor: ResMut<InFrameFloor>, lights: Query<(&PointLight, &GlobalTransform)>) {
    if !floor.on {
        return;
    }
    let t0 = std::time::Instant::now();
    std::hint::black_box(read_lights(lights.iter()));
    floor.times.push(t0.elapsed());
}

/// Both floors' pass: every light's translation and range read, and summed.
fn read_lights<'a>(lights: impl Iterator<Item = (&'a PointLight, &'a GlobalTransform)>) -> f32 {
    lights.map(|(l, t)| t.translation().x + l.range.unwrap_or(0.0)).sum()
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

/// The settings the command line changes: `--threads N`, `--exact-cells`,
/// `--rebuild` (`CullPath::Rebuild`, which trusts no change tick) and
/// `--level N` (only that level scene, for profiling).
#[derive(Clone, Copy, Default)]
struct Tuning {
    threads: Option<usize>,
    exact_cells: bool,
    rebuild: bool,
    level: Option<u32>,
    exposure_fade: bool,
    store_builds: bool,
}

impl Tuning {
    fn apply(self, a: &mut bevy_app::App) {
        let mut s = a.world_mut().resource_mut::<LightingSettings>();
        if let Some(t) = self.threads {
            s.threads = t;
        }
        s.exact_cells = self.exact_cells;
        if self.rebuild {
            s.cull_path = lantern::CullPath::Rebuild;
        }
    }
}

/// Runs one level scene and prints its row.
fn run_level(name: &str, level: Level, frames: usize, tune: Tuning) {
    let mut a = level_app(level, true);
    tune.apply(&mut a);
    let mut bare = level_app(level, false);
    let mut per = [(); 5].map(|_| Vec::new());
    let (mut updates, mut bare_updates, mut changed, mut bytes) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut last, mut indexed) = (None, 0);
    for i in 0..frames + 3 {
        // Interleaved: the app without Lantern runs the same frame right after.
        let t0 = std::time::Instant::now();
        a.update();
        let d = t0.elapsed();
        let t1 = std::time::Instant::now();
        bare.update();
        let bare_d = t1.elapsed();
        let now = arrays(&a);
        let uploaded = changed_bytes(&now, last.as_ref());
        last = Some(now);
        if i < 3 {
            continue;
        }
        let s = a.world().resource::<LightingStats>();
        let t = s.timings;
        for (k, d) in [t.cull, t.rank, t.assign, t.pack, t.lights()].into_iter().enumerate() {
            per[k].push(d);
        }
        indexed += usize::from(s.indexed);
        changed.extend(s.lights_changed);
        updates.push(d);
        bare_updates.push(bare_d);
        bytes.push(uploaded);
    }
    let s = *a.world().resource::<LightingStats>();
    let worst = per[4].iter().max().copied().unwrap_or_default();
    let m: Vec<Duration> = per.into_iter().map(median).collect();
    let us = |d: Duration| format!("{:.1}us", d.as_secs_f64() * 1e6);
    let (update, bare_update) = (median(updates), median(bare_updates));
    changed.sort();
    bytes.sort();
    let store = a.world().resource::<LightStore>().heap_bytes();
    println!(
        "{:<16} {:>8} {:>8} {:>6} {:>8} {:>8} {:>7.0}% {:>9} {:>9} {:>9} {:>9} {:>9} {:>10} {:>10} {:>10} {:>7.0} {:>10}",
        name,
        s.lights_seen,
        s.lights_visible,
        s.lights_kept,
        s.lights_dropped,
        changed
            .get(changed.len() / 2)
            .map_or("-".to_string(), |c| c.to_string()),
        100.0 * indexed as f64 / frames as f64,
        bytes[bytes.len() / 2],
        us(m[0]),
        us(m[1]),
        us(m[2]),
        us(m[3]),
        us(m[4]),
        us(update),
        us(update.saturating_sub(bare_update)),
        store as f64 / s.lights_seen.max(1) as f64,
        us(worst),
    );
}

fn levels(frames: usize, tune: Tuning) {
    println!(
        "\n{:<16} {:>8} {:>8} {:>6} {:>8} {:>8} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10} {:>10} {:>7} {:>10}",
        "scene",
        "lights",
        "visible",
        "kept",
        "dropped",
        "changed",
        "indexed",
        "bytes",
        "cull",
        "rank",
        "assign",
        "pack",
        "total",
        "update",
        "added",
        "B/light",
        "worst"
    );
    if tune.level.is_none_or(|l| l == 5) {
        run_level("5-static_level", Level::static_level(), frames, tune);
    }
    if tune.level.is_none_or(|l| l == 6) {
        run_level("6-nothing_moves", Level::nothing_moves(), frames, tune);
    }
    if tune.level.is_some_and(|l| l != 7) {
        return;
    }
    run_level("7-a_million", Level::a_million(), (frames / 5).max(10), tune);
}

/// Median light-stage time of `frames` frames of a level app forced onto one `Cull` path.
fn level_lights_time(level: Level, path: CullPath, frames: usize) -> Duration {
    let mut a = level_app(level, true);
    a.world_mut().resource_mut::<LightingSettings>().cull_path = path;
    let mut times = Vec::new();
    for i in 0..frames + 3 {
        a.update();
        if i >= 3 {
            times.push(a.world().resource::<LightingStats>().timings.lights());
        }
    }
    median(times)
}

/// A duration as milliseconds, two decimals.
fn ms(d: Duration) -> String {
    format!("{:.2}ms", d.as_secs_f64() * 1e3)
}

/// `--exposure-fade`: the light stages of a level through three exposure
/// fades, on the auto path and with `CullPath::Indexed` forced (see the module docs).
fn exposure_fade(name: &str, level: Level) {
    for (path, rangeless) in [
        (CullPath::Auto, false),
        (CullPath::Indexed, false),
        (CullPath::Auto, true),
        (CullPath::Indexed, true),
    ] {
        let mut a = level_app(level, true);
        a.world_mut().resource_mut::<LightingSettings>().cull_path = path;
        if rangeless {
            // Every tenth point light of infinite range, its reach (`r_cull`)
            // at exposure 1 what its range was (its colours scaled to match),
            // so the view sees about the same lights: its reach follows the exposure.
            let world = a.world_mut();
            let e_min = world.resource::<LightingSettings>().min_irradiance;
            let mut lights = world.query::<&mut PointLight>();
            for mut l in lights.iter_mut(world).step_by(10) {
                let range = l.range.take().expect("the level's lights have a range");
                let scale = range * range * e_min / l.diffuse.max(l.specular).max_element();
                l.diffuse *= scale;
                l.specular *= scale;
            }
        }
        let (mut still, mut fading, mut settles) = (Vec::new(), Vec::new(), Vec::new());
        let mut builds = 0;
        let mut exposure = 1.0f32;
        // Past the auto path's first store build. The warm-up's builds, and what each took.
        let mut warm_builds = Vec::new();
        for i in 0..30 {
            a.update();
            let stats = a.world().resource::<LightingStats>();
            if stats.store_built {
                warm_builds.push(format!("{i} ({})", ms(stats.timings.lights())));
            }
        }
        for _ in 0..3 {
            // 10 still frames, 20 of the fade, then 30 still: the worst of those is the settling build.
            let mut after = Duration::ZERO;
            for i in 0..60 {
                if (10..30).contains(&i) {
                    exposure *= 1.01;
                    a.world_mut().resource_mut::<LightingSettings>().exposure = exposure;
                }
                a.update();
                let stats = a.world().resource::<LightingStats>();
                builds += usize::from(stats.store_built);
                let t = stats.timings.lights();
                match i {
                    10..30 => fading.push(t),
                    30.. => after = after.max(t),
                    _ => {}
                }
                // Still: 20 frames or more after a fade.
                if !(10..50).contains(&i) {
                    still.push(t);
                }
            }
            settles.push(after);
        }
        println!(
            "{name:<16} {:<8} {:<16} still {:>9}  fading {:>9}  the frame that settles (three fades) {}  store builds {builds}  (warm-up frames that built: {})",
            format!("{path:?}"),
            if rangeless { "a tenth infinite" } else { "all ranged" },
            ms(median(still)),
            ms(median(fading)),
            settles.iter().map(|&d| ms(d)).collect::<Vec<_>>().join(" "),
            warm_builds.join(", ")
        );
    }
}

/// `--store-builds`: `Cull`'s time on frames that build the store from an
/// empty one, and on frames with a new `E_min` (see the module docs).
fn store_builds(name: &str, level: Level, frames: usize) {
    let mut a = level_app(level, true);
    a.world_mut().resource_mut::<LightingSettings>().cull_path = CullPath::Indexed;
    a.update();
    let cull = |a: &bevy_app::App| a.world().resource::<LightingStats>().timings.cull;
    let (mut empty, mut over) = (Vec::new(), Vec::new());
    for i in 0..frames {
        a.world_mut().resource_mut::<LightStore>().clear();
        a.update();
        empty.push(cull(&a));
        a.world_mut().resource_mut::<LightingSettings>().min_irradiance = 1e-3 * (1.0 + 0.01 * (i + 1) as f32);
        a.update();
        assert!(
            a.world().resource::<LightingStats>().store_built,
            "a new E_min builds the store"
        );
        over.push(cull(&a));
    }
    println!(
        "{name:<16} Cull building the store from an empty one {:>9}, over the last build (a new E_min) {:>9}  (medians of {frames})",
        ms(median(empty)),
        ms(median(over))
    );
}

/// Where the indexed path stops paying: a 100k-light level in which a given
/// share of the lights move every frame, each `Cull` path forced in turn.
fn crossover(frames: usize) {
    println!("\n{:<10} {:>10} {:>10} {:>8}", "moving", "fused", "indexed", "ratio");
    for percent in [0.5f32, 1.0, 2.0, 5.0, 10.0, 15.0, 20.0, 30.0, 50.0] {
        let level = Level {
            static_lights: 100_000,
            moving_lights: (1000.0 * percent) as usize,
            side: 1000.0,
            camera_speed: 5.0,
            wobble_in_place: true,
            budget: 1024,
            lights_move: true,
        };
        let fused = level_lights_time(level, CullPath::Fused, frames);
        let indexed = level_lights_time(level, CullPath::Indexed, frames);
        println!(
            "{:<10} {:>10} {:>10} {:>8.2}",
            format!("{percent}%"),
            format!("{:.1}us", fused.as_secs_f64() * 1e6),
            format!("{:.1}us", indexed.as_secs_f64() * 1e6),
            indexed.as_secs_f64() / fused.as_secs_f64()
        );
    }
}

fn main() {
    // First, before any thread starts: a private XDG_RUNTIME_DIR when none is set
    // (see lantern::runtime_dir), so the Vulkan driver's display probe stays quiet.
    if let Err(e) = lantern::runtime_dir::ensure_private_runtime_dir() {
        eprintln!("warning: {e}");
    }
    let mut frames = 200usize;
    let mut tune = Tuning::default();
    let mut grid = ClusterGrid::default();
    let (mut with_levels, mut with_layouts) = (true, true);
    // `--layout` and `--count` run only that layout or light count (for profiling).
    let (mut only_layout, mut only_count) = (None::<String>, None::<usize>);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--frames" => frames = args.next().and_then(|v| v.parse().ok()).expect("--frames N"),
            "--threads" => tune.threads = Some(args.next().and_then(|v| v.parse().ok()).expect("--threads N")),
            "--exact-cells" => tune.exact_cells = true,
            "--rebuild" => tune.rebuild = true,
            "--level" => {
                tune.level = Some(args.next().and_then(|v| v.parse().ok()).expect("--level 5|6|7"));
                with_layouts = false;
            }
            "--grid" => {
                let d: Vec<u32> = args
                    .next()
                    .expect("--grid XxYxZ")
                    .split('x')
                    .map(|d| d.parse().expect("grid dimension"))
                    .collect();
                grid = ClusterGrid {
                    x: d[0],
                    y: d[1],
                    z: d[2],
                    ..ClusterGrid::default()
                };
            }
            "--layout" => {
                only_layout = Some(args.next().filter(|v| v == "a" || v == "b").expect("--layout a|b"));
                with_levels = false;
            }
            "--count" => {
                only_count = Some(args.next().and_then(|v| v.parse().ok()).expect("--count N"));
                with_levels = false;
            }
            "--levels-only" => with_layouts = false,
            "--no-levels" => with_levels = false,
            "--crossover" => {
                crossover(frames);
                return;
            }
            "--exposure-fade" => tune.exposure_fade = true,
            "--store-builds" => tune.store_builds = true,
            other => lantern_benches::usage_exit(USAGE, other),
        }
    }
    if tune.store_builds {
        for (n, name, level, most) in [
            (5, "5-static_level", Level::static_level(), 40),
            (7, "7-a_million", Level::a_million(), 10),
        ] {
            if tune.level.is_none_or(|l| l == n) {
                store_builds(name, level, frames.min(most));
            }
        }
        return;
    }
    if tune.exposure_fade {
        for (n, name, level) in [
            (5, "5-static_level", Level::static_level()),
            (7, "7-a_million", Level::a_million()),
        ] {
            if tune.level.is_none_or(|l| l == n) {
                exposure_fade(name, level);
            }
        }
        return;
    }
    if !with_layouts {
        levels(frames, tune);
        return;
    }
    println!(
        "{:<14} {:>7} {:>8} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10} {:>10} {:>10} {:>10}",
        "layout",
        "lights",
        "visible",
        "pairs",
        "cull",
        "rank",
        "assign",
        "pack",
        "total",
        "ns/light",
        "read-only",
        "in-frame",
        "update"
    );
    // Last column: the whole `App::update()` (the bench's motion system, transform propagation if any, Lantern).
    for (layout, name) in [(Layout::Frustum, "a-frustum"), (Layout::ManyLights, "b-many_lights")] {
        if only_layout.as_ref().is_some_and(|l| !name.starts_with(l.as_str())) {
            continue;
        }
        for count in [1_000usize, 10_000, 100_000] {
            if only_count.is_some_and(|c| c != count) {
                continue;
            }
            let mut a = app(layout, count, grid);
            tune.apply(&mut a);
            a.init_resource::<InFrameFloor>().add_systems(
                bevy_app::PostUpdate,
                in_frame_floor
                    .after(bevy_transform::TransformSystems::Propagate)
                    .before(LanternSystems::Cull),
            );
            let mut per = [Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new()];
            let mut updates = Vec::new();
            for i in 0..frames + 10 {
                // After each kept frame, one more with the in-frame floor switched on (its times not kept).
                if i >= 10 {
                    a.world_mut().resource_mut::<InFrameFloor>().on = true;
                    a.update();
                    a.world_mut().resource_mut::<InFrameFloor>().on = false;
                }
                let t0 = std::time::Instant::now();
                a.update();
                if i >= 10 {
                    updates.push(t0.elapsed());
                }
                let t = a.world().resource::<LightingStats>().timings;
                if i >= 10 {
                    for (k, d) in [t.cull, t.rank, t.assign, t.pack, t.lights()].into_iter().enumerate() {
                        per[k].push(d);
                    }
                }
            }
            // The floor: one pass that only reads every light's translation and range.
            let world = a.world_mut();
            let mut q = world.query::<(&PointLight, &GlobalTransform)>();
            let mut reads = Vec::new();
            for _ in 0..20 {
                let t0 = std::time::Instant::now();
                std::hint::black_box(read_lights(q.iter(world)));
                reads.push(t0.elapsed());
            }
            let read_floor = median(reads);
            let in_frame = median(std::mem::take(&mut a.world_mut().resource_mut::<InFrameFloor>().times));
            let s = *a.world().resource::<LightingStats>();
            let m: Vec<Duration> = per.into_iter().map(median).collect();
            let us = |d: Duration| format!("{:.1}us", d.as_secs_f64() * 1e6);
            println!(
                "{:<14} {:>7} {:>8} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10.1} {:>10} {:>10} {:>10}",
                name,
                count,
                s.lights_visible,
                s.cluster_light_pairs,
                us(m[0]),
                us(m[1]),
                us(m[2]),
                us(m[3]),
                us(m[4]),
                m[4].as_secs_f64() * 1e9 / count as f64,
                us(read_floor),
                us(in_frame),
                us(median(updates))
            );
        }
    }
    if with_levels {
        levels(frames, tune);
    }
}
