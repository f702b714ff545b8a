//! Per-stage CPU cost of Lantern's lights with every light moving: a table of
//! median times per stage over many frames, for both benchmark layouts.
//! `read-only` is a floor: one query pass that only reads each light's
//! translation and range. `update` is the whole `App::update()`: the bench's
//! own motion system, transform propagation and Lantern's stages.
//!
//! `cargo run --release -p lantern-benches --bin light_cost -- [--frames 200] [--threads N] [--grid 16x9x24]`

use lantern::prelude::*;
use lantern_benches::{Layout, app};
use std::time::Duration;

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn main() {
    // First, before any thread starts: a private XDG_RUNTIME_DIR when none is set
    // (see lantern::runtime_dir), so the Vulkan driver's display probe stays quiet.
    if let Err(e) = lantern::runtime_dir::ensure_private_runtime_dir() {
        eprintln!("warning: {e}");
    }
    let mut frames = 200usize;
    let mut threads = None;
    let mut grid = ClusterGrid::default();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--frames" => frames = args.next().and_then(|v| v.parse().ok()).expect("--frames N"),
            "--threads" => threads = Some(args.next().and_then(|v| v.parse().ok()).expect("--threads N")),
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
            other => panic!("unknown argument {other}"),
        }
    }
    println!(
        "{:<14} {:>7} {:>8} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10} {:>10} {:>10}",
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
        "update"
    );
    // Last column: the whole `App::update()` (the bench's motion system, transform propagation if any, Lantern).
    for (layout, name) in [(Layout::Frustum, "a-frustum"), (Layout::ManyLights, "b-many_lights")] {
        for count in [1_000usize, 10_000, 100_000] {
            let mut a = app(layout, count, grid);
            if let Some(t) = threads {
                a.world_mut().resource_mut::<LightingSettings>().threads = t;
            }
            let mut per = [Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new()];
            let mut updates = Vec::new();
            for i in 0..frames + 10 {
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
                let sum: f32 = q
                    .iter(world)
                    .map(|(l, t)| t.translation().x + l.range.unwrap_or(0.0))
                    .sum();
                std::hint::black_box(sum);
                reads.push(t0.elapsed());
            }
            let read_floor = median(reads);
            let s = *a.world().resource::<LightingStats>();
            let m: Vec<Duration> = per.into_iter().map(median).collect();
            let us = |d: Duration| format!("{:.1}us", d.as_secs_f64() * 1e6);
            println!(
                "{:<14} {:>7} {:>8} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10.1} {:>10} {:>10}",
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
                us(median(updates))
            );
        }
    }
}
