//! Full frames on the GPU adapter at 1280×720: clustered shading against
//! brute force (one cluster holding every light) in the same run, and the mean
//! number of lights each pixel evaluates against the number that truly reach it.
//!
//! `cargo run --release -p lantern-benches --bin shading_cost -- [--frames 3] [--counts 256,1000,10000] [--grid 16x9x24]`
//!
//! Brute force is skipped above 1,000 lights (on lavapipe it would take
//! minutes per frame).

use bevy_app::App;
use glam::{DVec3, Vec3};
use lantern::prelude::*;
use lantern::reference::{self, RefLight};
use lantern::{GpuContext, PackedLights};
use lantern_benches::{floor_scene, median_frame_time, read_frame};
use std::time::Duration;

const W: u32 = 1280;
const H: u32 = 720;

/// Mean lights evaluated per covered pixel (directional + the pixel's cluster list)
/// and mean lights that truly reach it (att · cone > 0), over every 7th pixel.
fn per_pixel_counts(app: &mut App) -> (f64, f64) {
    app.update();
    let frame = read_frame(app).expect("readback");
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
    let (mut evaluated, mut reaching, mut n) = (0usize, 0usize, 0usize);
    for i in (0..frame.len()).step_by(7) {
        let pos = frame.position[i];
        if pos[3] < 0.5 {
            continue;
        }
        let pv = Vec3::new(pos[0], pos[1], pos[2]);
        evaluated += p.lights_evaluated_at(i as u32 % W, i as u32 / W, pv, W, H);
        let nv = frame.normal[i];
        let (pd, nd) = (pv.as_dvec3(), DVec3::new(nv[0] as f64, nv[1] as f64, nv[2] as f64));
        reaching += lights
            .iter()
            .filter(|l| reference::incidence(l, pd, nd).1 > 0.0)
            .count();
        n += 1;
    }
    (evaluated as f64 / n as f64, reaching as f64 / n as f64)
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
            other => panic!("unknown argument {other}"),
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
        "adapter: {}; {W}x{H}; median of {frames} frames (update + GPU wait)",
        ctx.describe()
    );
    println!(
        "{:>7} {:>12} {:>12} {:>9} {:>14} {:>14} {:>7}",
        "lights", "clustered", "brute", "speedup", "evaluated/px", "reaching/px", "ratio"
    );
    for &n in &counts {
        let clustered = median_frame_time(&mut floor_scene(&ctx, W, H, n, grid, false, None), frames);
        let brute = (n <= 1000).then(|| {
            median_frame_time(
                &mut floor_scene(&ctx, W, H, n, ClusterGrid::BRUTE_FORCE, false, None),
                frames,
            )
        });
        let (evaluated, reaching) = per_pixel_counts(&mut floor_scene(&ctx, W, H, n, grid, true, None));
        let ms = |d: Duration| format!("{:.1} ms", d.as_secs_f64() * 1e3);
        println!(
            "{:>7} {:>12} {:>12} {:>9} {:>14.2} {:>14.2} {:>7.2}",
            n,
            ms(clustered),
            brute.map_or("skipped".into(), ms),
            brute.map_or("-".into(), |b| format!(
                "{:.1}x",
                b.as_secs_f64() / clustered.as_secs_f64()
            )),
            evaluated,
            reaching,
            evaluated / reaching.max(1e-9)
        );
    }
}
