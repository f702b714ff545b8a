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
use std::time::{Duration, Instant};

const W: u32 = 1280;
const H: u32 = 720;

fn scene(ctx: &GpuContext, lights: usize, grid: ClusterGrid, aov: bool) -> App {
    let mut app = App::new();
    app.insert_resource(ctx.clone());
    let plugin = LanternPlugin::headless(W, H);
    app.add_plugins(if aov { plugin.with_aov() } else { plugin });
    {
        let mut s = app.world_mut().resource_mut::<LightingSettings>();
        s.grid = grid;
        s.max_lights = lights;
    }
    app.insert_resource(AmbientLight {
        color: Vec3::splat(0.02),
    });
    let world = app.world_mut();
    let floor = world.resource_mut::<Meshes>().add(Mesh::plane(60.0, 64));
    let ball = world.resource_mut::<Meshes>().add(Mesh::uv_sphere(1.0, 32, 16));
    world.spawn((
        floor,
        Transform::IDENTITY,
        PhongMaterial::glossy(Vec3::splat(0.7), 0.2, 16.0),
    ));
    for i in 0..25 {
        let (x, z) = ((i % 5) as f32 * 10.0 - 20.0, (i / 5) as f32 * 10.0 - 20.0);
        world.spawn((
            ball,
            Transform::from_xyz(x, 1.0, z),
            PhongMaterial::glossy(Vec3::new(0.8, 0.5, 0.3), 0.5, 64.0),
        ));
    }
    // Lights scattered over the floor; range grows as they get sparser.
    let side = (lights as f32).sqrt().ceil() as usize;
    let spacing = 56.0 / side as f32;
    for i in 0..lights {
        let (gx, gz) = ((i % side) as f32, (i / side) as f32);
        let jitter = ((i * 2654435761) % 1000) as f32 / 1000.0 - 0.5;
        let p = Vec3::new(
            -28.0 + (gx + 0.5 + jitter * 0.5) * spacing,
            0.4 + jitter.abs(),
            -28.0 + (gz + 0.5) * spacing,
        );
        let c = Vec3::new(0.5 + (i % 3) as f32 * 0.5, 0.5 + (i % 5) as f32 * 0.25, 0.8);
        world.spawn((
            PointLight::new(c).with_range(spacing * 1.2),
            Transform::from_translation(p),
        ));
    }
    world.spawn((
        Camera {
            fov_y: 1.0,
            near: 0.1,
            far: 200.0,
        },
        Transform::from_xyz(0.0, 18.0, 34.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    app
}

fn wait(app: &App) {
    let ctx = app.world().resource::<LanternRenderer>().renderer.context().clone();
    ctx.device
        .poll(wgpu::PollType::wait_indefinitely())
        .expect("device poll");
}

fn time_frames(app: &mut App, frames: usize) -> Duration {
    app.update();
    wait(app);
    let mut times = Vec::new();
    for _ in 0..frames {
        let start = Instant::now();
        app.update();
        wait(app);
        times.push(start.elapsed());
    }
    times.sort();
    times[times.len() / 2]
}

/// Mean lights evaluated per covered pixel (directional + the pixel's cluster list)
/// and mean lights that truly reach it (att · cone > 0), over every 7th pixel.
fn per_pixel_counts(app: &mut App) -> (f64, f64) {
    app.update();
    let frame = app
        .world()
        .resource::<LanternRenderer>()
        .renderer
        .read_back()
        .expect("readback");
    let world = app.world_mut();
    let cam_t = world
        .query_filtered::<&Transform, bevy_ecs::query::With<Camera>>()
        .single(world)
        .copied()
        .unwrap();
    let lights: Vec<RefLight> = world
        .query::<(&PointLight, &Transform)>()
        .iter(world)
        .map(|(l, t)| RefLight::point(l, t).relative_to(cam_t.translation.as_dvec3()))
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
        let clustered = time_frames(&mut scene(&ctx, n, grid, false), frames);
        let brute = (n <= 1000).then(|| time_frames(&mut scene(&ctx, n, ClusterGrid::BRUTE_FORCE, false), frames));
        let (evaluated, reaching) = per_pixel_counts(&mut scene(&ctx, n, grid, true));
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
