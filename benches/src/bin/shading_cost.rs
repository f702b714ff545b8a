//! Full frames on the GPU adapter at 1280×720: the cluster lists against the
//! depth-aware tile lists against brute force (one cluster holding every
//! light), in the same run, and the lights each pixel evaluates with each
//! against the number that truly reach it (tightness: Σ evaluated ÷ Σ
//! reaching), the per-pixel excess, and the lights missed against brute force
//! with the same culling radii.
//!
//! `cargo run --release -p lantern-benches --bin shading_cost -- [--frames 3] [--counts 256,1000,10000] [--grid 16x9x24] [--heat-map docs/light-lists-heatmap.png] [--single-sided] [--light-order grid|distance|shuffled]`
//!
//! `--single-sided`: every drawable is [`SingleSided`](lantern::SingleSided)
//! (back faces culled; the scene shows none).
//!
//! `--light-order`: the order the lights take in the packed array, and so in
//! every cluster and tile list (ascending in light index): `grid` (the
//! default, row by row over the floor), `distance` (nearest the camera
//! first) or `shuffled` (a fixed random permutation). The scene is the same.
//!
//! Brute force is skipped above 1,000 lights (on lavapipe it would take
//! minutes per frame).

/// The command line, for `--help`.
const USAGE: &str = "cargo run --release -p lantern-benches --bin shading_cost -- [--frames 3] [--counts 256,1000,10000] [--grid 16x9x24] [--heat-map docs/light-lists-heatmap.png] [--single-sided] [--light-order grid|distance|shuffled]";

use bevy_app::App;
use glam::{DVec3, Vec3};
use lantern::prelude::*;
use lantern::reference::{self, RefLight};
use lantern::{GpuContext, LightLists, PackedLights};
use lantern_benches::{floor_scene, frame_renderer, median_frame_time, read_frame};
use std::time::Duration;

/// `--light-order`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum LightOrder {
    Grid,
    Distance,
    Shuffled,
}

/// Hands the scene's point lights (each light with its transform) to its
/// light entities in `order`. The kept lights are packed in entity order, so
/// this sets the order of every list without changing the scene. Call it
/// before the first update.
fn reorder_lights(app: &mut App, order: LightOrder) {
    if order == LightOrder::Grid {
        return;
    }
    let world = app.world_mut();
    let eye = world
        .query_filtered::<&Transform, bevy_ecs::query::With<Camera>>()
        .single(world)
        .expect("one camera")
        .translation;
    let mut lights: Vec<(bevy_ecs::entity::Entity, PointLight, Transform)> = world
        .query::<(bevy_ecs::entity::Entity, &PointLight, &Transform)>()
        .iter(world)
        .map(|(e, l, t)| (e, *l, *t))
        .collect();
    lights.sort_by_key(|l| l.0);
    let entities: Vec<_> = lights.iter().map(|l| l.0).collect();
    let mut pairs: Vec<(PointLight, Transform)> = lights.into_iter().map(|(_, l, t)| (l, t)).collect();
    match order {
        LightOrder::Grid => {}
        LightOrder::Distance => pairs.sort_by(|a, b| {
            let d = |t: &Transform| t.translation.distance_squared(eye);
            d(&a.1).total_cmp(&d(&b.1))
        }),
        LightOrder::Shuffled => {
            // Fisher–Yates with a fixed LCG: the same permutation every run.
            let mut state = 0x9e37_79b9_7f4a_7c15u64;
            for i in (1..pairs.len()).rev() {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                pairs.swap(i, ((state >> 33) % (i as u64 + 1)) as usize);
            }
        }
    }
    for (e, pair) in entities.into_iter().zip(pairs) {
        world.entity_mut(e).insert(pair);
    }
}

const W: u32 = 1280;
const H: u32 = 720;

/// Per-pixel light counts of one frame drawn with the depth-aware tile lists
/// (AOVs on), against the cluster lists of the same frame.
struct Counts {
    /// Σ lights evaluated with the cluster lists, over the sampled pixels.
    clustered: usize,
    /// Σ lights evaluated with the tile lists.
    tiles: usize,
    /// Σ lights that truly reach the pixel (att · cone > 0, f64 reference).
    reaching: usize,
    /// Sampled covered pixels.
    pixels: usize,
    /// Per sampled pixel: tile-list lights evaluated minus lights reaching.
    excess: Vec<usize>,
    /// Lights whose culling sphere contains the pixel but which its list lacks.
    missed: usize,
    /// Tiles that fell back to the cluster lists.
    fallback_tiles: usize,
    /// Lights evaluated per pixel, every pixel (0 where nothing is drawn): cluster lists, tile lists.
    maps: (Vec<u32>, Vec<u32>),
}

/// Counts over every 7th pixel (every pixel for the maps).
fn per_pixel_counts(app: &mut App) -> Counts {
    app.world_mut().resource_mut::<LightingSettings>().light_lists = LightLists::DepthAware;
    // A few frames first: the tile-list buffer settles at the size the view needs.
    for _ in 0..4 {
        app.update();
    }
    let frame = read_frame(app).expect("readback");
    let tiles = frame_renderer(app)
        .expect("renderer")
        .read_tile_lists()
        .expect("tile list readback")
        .expect("tile lists drawn");
    let world = app.world_mut();
    let cam_t = world
        .query_filtered::<&GlobalTransform, bevy_ecs::query::With<Camera>>()
        .single(world)
        .copied()
        .unwrap();
    let lights: Vec<RefLight> = world
        .query::<(&PointLight, &GlobalTransform)>()
        .iter(world)
        .map(|(l, t)| RefLight::point(l, t).relative_to(cam_t.translation().as_dvec3()))
        .collect();
    let p = world.resource::<PackedLights>();
    let base = p.frame.directional_count as usize;
    let mut c = Counts {
        clustered: 0,
        tiles: 0,
        reaching: 0,
        pixels: 0,
        excess: Vec::new(),
        missed: 0,
        fallback_tiles: tiles.fallback_tiles(),
        maps: (vec![0; frame.len()], vec![0; frame.len()]),
    };
    for i in 0..frame.len() {
        let pos = frame.position[i];
        if pos[3] < 0.5 {
            continue;
        }
        let (x, y) = (i as u32 % W, i as u32 / W);
        let pv = Vec3::new(pos[0], pos[1], pos[2]);
        let clustered = p.lights_evaluated_at(x, y, pv, W, H);
        let with_tiles = p.lights_evaluated_with_tiles(&tiles, x, y, pv, W, H);
        c.maps.0[i] = clustered as u32;
        c.maps.1[i] = with_tiles as u32;
        if i % 7 != 0 {
            continue;
        }
        let nv = frame.normal[i];
        let (pd, nd) = (pv.as_dvec3(), DVec3::new(nv[0] as f64, nv[1] as f64, nv[2] as f64));
        let reaching = lights
            .iter()
            .filter(|l| reference::incidence(l, pd, nd).1 > 0.0)
            .count();
        // Brute force with the same culling radii: every kept light whose bound contains P.
        let list = tiles
            .lights_at(x, y)
            .unwrap_or_else(|| p.cluster_lights_at(x, y, pv, W, H));
        for (l, b) in p.bounds.iter().enumerate().skip(base) {
            if pv.distance(Vec3::new(b[0], b[1], b[2])) <= b[3] && list.binary_search(&(l as u32)).is_err() {
                c.missed += 1;
            }
        }
        c.clustered += clustered;
        c.tiles += with_tiles;
        c.reaching += reaching;
        c.excess.push(with_tiles.saturating_sub(reaching));
        c.pixels += 1;
    }
    c.excess.sort_unstable();
    c
}

/// The `q` quantile of sorted values.
fn quantile(sorted: &[usize], q: f64) -> usize {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// Writes the two per-pixel maps side by side, coloured on a log scale.
fn write_heat_map(path: &std::path::Path, counts: &Counts, lights: usize) {
    let max = counts
        .maps
        .0
        .iter()
        .chain(&counts.maps.1)
        .copied()
        .max()
        .unwrap_or(1)
        .max(1) as f32;
    let mut img = image::RgbImage::new(W, H * 2 + 8);
    let color = |v: u32| -> image::Rgb<u8> {
        if v == 0 {
            return image::Rgb([0, 0, 0]);
        }
        let t = ((v as f32).ln_1p() / max.ln_1p()).clamp(0.0, 1.0);
        // Dark blue, through green and yellow, to white.
        let stops = [
            [20.0, 20.0, 90.0],
            [20.0, 150.0, 90.0],
            [240.0, 220.0, 40.0],
            [255.0, 255.0, 255.0],
        ];
        let s = t * 3.0;
        let k = (s as usize).min(2);
        let f = s - k as f32;
        let mix = |a: f32, b: f32| (a + (b - a) * f) as u8;
        image::Rgb([
            mix(stops[k][0], stops[k + 1][0]),
            mix(stops[k][1], stops[k + 1][1]),
            mix(stops[k][2], stops[k + 1][2]),
        ])
    };
    for (panel, map) in [&counts.maps.0, &counts.maps.1].into_iter().enumerate() {
        for (i, &v) in map.iter().enumerate() {
            let (x, y) = (i as u32 % W, i as u32 / W);
            img.put_pixel(x, y + panel as u32 * (H + 8), color(v));
        }
    }
    img.save(path).expect("write the heat map");
    println!(
        "heat map ({lights} lights; top: cluster lists, bottom: depth-aware tile lists; log scale, white = {max} lights): {}",
        path.display()
    );
}

/// Parses `XxYxZ`.
fn parse_grid(v: &str) -> ClusterGrid {
    let d: Vec<u32> = v.split('x').map(|d| d.parse().expect("grid dimension")).collect();
    ClusterGrid {
        x: d[0],
        y: d[1],
        z: d[2],
        ..ClusterGrid::default()
    }
}

fn main() {
    // First, before any thread starts: a private XDG_RUNTIME_DIR when none is set
    // (see lantern::runtime_dir), so the Vulkan driver's display probe stays quiet.
    if let Err(e) = lantern::runtime_dir::ensure_private_runtime_dir() {
        eprintln!("warning: {e}");
    }
    let (mut frames, mut counts) = (3usize, vec![256usize, 1000, 10_000]);
    let mut grid = ClusterGrid::default();
    let mut heat_map: Option<std::path::PathBuf> = None;
    let mut single_sided = false;
    let mut order = LightOrder::Grid;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--frames" => frames = args.next().and_then(|v| v.parse().ok()).expect("--frames N"),
            "--counts" => {
                counts = args
                    .next()
                    .expect("--counts A,B")
                    .split(',')
                    .map(|v| v.parse().expect("a count"))
                    .collect()
            }
            "--grid" => grid = parse_grid(&args.next().expect("--grid XxYxZ")),
            "--heat-map" => heat_map = Some(args.next().expect("--heat-map FILE").into()),
            "--single-sided" => single_sided = true,
            "--light-order" => {
                order = match args.next().as_deref() {
                    Some("grid") => LightOrder::Grid,
                    Some("distance") => LightOrder::Distance,
                    Some("shuffled") => LightOrder::Shuffled,
                    _ => lantern_benches::usage_exit(USAGE, "--light-order"),
                }
            }
            other => lantern_benches::usage_exit(USAGE, other),
        }
    }
    let ctx = match GpuContext::new_headless() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("no GPU adapter: {e}");
            std::process::exit(1);
        }
    };
    println!(
        "adapter: {}; {W}x{H}; median of {frames} frames (update + GPU wait){}; light order {order:?}",
        ctx.describe(),
        if single_sided { "; single-sided drawables" } else { "" }
    );
    let floor_scene = |ctx: &GpuContext, w, h, n, grid, aov, range| {
        let mut app = floor_scene(ctx, w, h, n, grid, aov, range);
        reorder_lights(&mut app, order);
        if single_sided {
            lantern_benches::make_single_sided(&mut app);
        }
        app
    };
    println!(
        "{:>7} {:>10} {:>10} {:>8} {:>10} | {:>9} {:>9} {:>9} | {:>9} {:>9} | {:>14} {:>6} {:>8}",
        "lights",
        "clustered",
        "depth",
        "speedup",
        "brute",
        "eval/px c",
        "eval/px d",
        "reach/px",
        "tight c",
        "tight d",
        "excess p50/99/max",
        "missed",
        "fallback"
    );
    let ms = |d: Duration| format!("{:.1} ms", d.as_secs_f64() * 1e3);
    let mut last = None;
    let mut pass_rows = Vec::new();
    for &n in &counts {
        let mut passes = Vec::new();
        let mut timed = |lists: LightLists, grid: ClusterGrid| {
            let mut app = floor_scene(&ctx, W, H, n, grid, false, None);
            app.world_mut().resource_mut::<LightingSettings>().light_lists = lists;
            let t = median_frame_time(&mut app, frames);
            if grid != ClusterGrid::BRUTE_FORCE {
                passes.push((lists, lantern_benches::pass_times(&mut app, frames)));
            }
            t
        };
        // Interleaved: clustered, depth-aware, clustered, depth-aware; the median of each pair's frames.
        let (c1, d1) = (timed(LightLists::Clustered, grid), timed(LightLists::DepthAware, grid));
        let (c2, d2) = (timed(LightLists::Clustered, grid), timed(LightLists::DepthAware, grid));
        let (clustered, depth) = (c1.min(c2), d1.min(d2));
        let brute = (n <= 1000).then(|| timed(LightLists::Clustered, ClusterGrid::BRUTE_FORCE));
        pass_rows.push((n, passes));
        let c = per_pixel_counts(&mut floor_scene(&ctx, W, H, n, grid, true, None));
        let (pixels, reaching) = (c.pixels as f64, c.reaching as f64);
        println!(
            "{:>7} {:>10} {:>10} {:>7.2}x {:>10} | {:>9.2} {:>9.2} {:>9.2} | {:>9.2} {:>9.2} | {:>14} {:>6} {:>8}",
            n,
            ms(clustered),
            ms(depth),
            clustered.as_secs_f64() / depth.as_secs_f64(),
            brute.map_or("skipped".into(), ms),
            c.clustered as f64 / pixels,
            c.tiles as f64 / pixels,
            reaching / pixels,
            c.clustered as f64 / reaching.max(1e-9),
            c.tiles as f64 / reaching.max(1e-9),
            format!(
                "{}/{}/{}",
                quantile(&c.excess, 0.5),
                quantile(&c.excess, 0.99),
                c.excess.last().copied().unwrap_or(0)
            ),
            c.missed,
            c.fallback_tiles
        );
        last = Some((n, c));
    }
    println!("\nGPU pass times (timestamp queries, median of {frames} frames; the second run of each path):");
    println!(
        "{:>7} {:>12} | {:>10} {:>11} {:>10} {:>10}",
        "lights", "lists", "pre-pass", "tile lists", "shading", "total"
    );
    for (n, passes) in &pass_rows {
        for (lists, t) in passes.iter().skip(2) {
            match t {
                Some(t) => println!(
                    "{:>7} {:>12} | {:>10} {:>11} {:>10} {:>10}",
                    n,
                    format!("{lists:?}"),
                    ms(t.prepass),
                    ms(t.tile_lists),
                    ms(t.shading),
                    ms(t.total())
                ),
                None => println!(
                    "{n:>7} {:>12} | no timestamp queries on this device",
                    format!("{lists:?}")
                ),
            }
        }
    }
    if let (Some(path), Some((n, c))) = (heat_map, last) {
        write_heat_map(&path, &c, n);
    }
}
