//! Speed against error: what each approximation buys in frame time and costs
//! in error against the f64 reference (all lights, no culling), on the GPU
//! adapter. Sweeps the error budget `E_min` (infinite-range lights), the light
//! budget N, the cluster grid, and per-vertex shading. Prints a table and
//! writes `out/speed_vs_error.svg`.
//!
//! `cargo run --release -p lantern-benches --bin speed_vs_error -- [--frames 3]`

use bevy_app::App;
use bevy_ecs::prelude::*;
use glam::DVec3;
use lantern::prelude::*;
use lantern::reference::{self, RefLight, RefMaterial};
use lantern::{DrawList, GpuContext};
use lantern_benches::{floor_scene, median_frame_time};
use plotters::prelude::*;
use std::time::Duration;

const W: u32 = 640;
const H: u32 = 360;

struct Row {
    experiment: &'static str,
    setting: String,
    time: Duration,
    max_abs: f64,
    rmse: f64,
    kept: usize,
}

/// Max abs error and RMSE of the last frame against the reference with every light.
fn error(app: &mut App) -> (f64, f64) {
    let img = app
        .world()
        .resource::<LanternRenderer>()
        .renderer
        .read_back()
        .expect("readback");
    let world = app.world_mut();
    let origin = world
        .query_filtered::<&GlobalTransform, With<Camera>>()
        .single(world)
        .unwrap()
        .translation()
        .as_dvec3();
    let lights: Vec<RefLight> = world
        .query::<(&PointLight, &GlobalTransform)>()
        .iter(world)
        .map(|(l, t)| RefLight::point(l, t).relative_to(origin).rounded_to_f32())
        .collect();
    let ambient = world.resource::<AmbientLight>().color.as_dvec3();
    let draws = world.resource::<DrawList>();
    let materials: Vec<RefMaterial> = draws
        .entities
        .iter()
        .map(|&e| RefMaterial::from(world.get::<PhongMaterial>(e).unwrap()))
        .collect();
    let (mut max, mut sq, mut n) = (0.0f64, 0.0f64, 0usize);
    for i in 0..img.len() {
        let pos = img.position[i];
        if pos[3] < 0.5 {
            continue;
        }
        let p = DVec3::new(pos[0] as f64, pos[1] as f64, pos[2] as f64);
        let nv = img.normal[i];
        let nn = DVec3::new(nv[0] as f64, nv[1] as f64, nv[2] as f64).normalize();
        let want = reference::shade(
            p,
            nn,
            reference::view_vector(p, DVec3::ZERO, nn),
            &materials[pos[3] as usize - 1],
            ambient,
            &lights,
        );
        for k in 0..3 {
            let e = (img.color[i][k] as f64 - want[k]).abs();
            max = max.max(e);
            sq += e * e;
        }
        n += 3;
    }
    (max, (sq / n.max(1) as f64).sqrt())
}

fn run(
    ctx: &GpuContext,
    frames: usize,
    experiment: &'static str,
    setting: String,
    lights: usize,
    range: Option<Option<f32>>,
    configure: impl FnOnce(&mut LightingSettings),
) -> Row {
    let mut app = floor_scene(ctx, W, H, lights, ClusterGrid::default(), true, range);
    configure(&mut app.world_mut().resource_mut::<LightingSettings>());
    let time = median_frame_time(&mut app, frames);
    let kept = app.world().resource::<LightingStats>().lights_kept;
    let (max_abs, rmse) = error(&mut app);
    let row = Row {
        experiment,
        setting,
        time,
        max_abs,
        rmse,
        kept,
    };
    println!(
        "{:<10} {:<14} {:>6} {:>10.1} {:>11.3e} {:>11.3e}",
        row.experiment,
        row.setting,
        row.kept,
        row.time.as_secs_f64() * 1e3,
        row.max_abs,
        row.rmse
    );
    row
}

fn plot(rows: &[Row], path: &str) -> Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let max_t = rows.iter().map(|r| r.time.as_secs_f64() * 1e3).fold(0.0, f64::max) * 1.5;
    let min_t = rows
        .iter()
        .map(|r| r.time.as_secs_f64() * 1e3)
        .fold(f64::INFINITY, f64::min)
        / 1.5;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Lantern: frame time against RMSE vs the f64 reference (640x360, lavapipe)",
            ("sans-serif", 18),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((1e-8f64..10.0f64).log_scale(), (min_t..max_t).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("RMSE against the f64 reference (log)")
        .x_label_formatter(&|x| format!("{x:.0e}"))
        .y_desc("frame time, ms (log)")
        .draw()?;
    let colors = [RED, BLUE, GREEN, MAGENTA];
    for (k, exp) in ["E_min", "budget N", "grid", "shading"].into_iter().enumerate() {
        let pts: Vec<(f64, f64, String)> = rows
            .iter()
            .filter(|r| r.experiment == exp)
            .map(|r| (r.rmse.max(1e-8), r.time.as_secs_f64() * 1e3, r.setting.clone()))
            .collect();
        let c = colors[k];
        chart
            .draw_series(pts.iter().map(|(x, y, _)| Circle::new((*x, *y), 5, c.filled())))?
            .label(exp)
            .legend(move |(x, y)| Circle::new((x, y), 5, c.filled()));
        chart.draw_series(
            pts.iter()
                .map(|(x, y, s)| Text::new(s.clone(), (*x, *y), ("sans-serif", 12))),
        )?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerLeft)
        .border_style(BLACK)
        .background_style(WHITE)
        .draw()?;
    root.present()?;
    Ok(())
}

fn main() {
    // First, before any thread starts: a private XDG_RUNTIME_DIR when none is set
    // (see lantern::runtime_dir), so the Vulkan driver's display probe stays quiet.
    if let Err(e) = lantern::runtime_dir::ensure_private_runtime_dir() {
        eprintln!("warning: {e}");
    }
    let mut frames = 3usize;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--frames" => frames = args.next().and_then(|v| v.parse().ok()).expect("--frames N"),
            other => panic!("unknown argument {other}"),
        }
    }
    let ctx = GpuContext::new_headless().unwrap_or_else(|e| {
        eprintln!("no GPU adapter: {e}");
        std::process::exit(1)
    });
    println!("adapter: {}; {W}x{H}; median of {frames} frames", ctx.describe());
    println!(
        "{:<10} {:<14} {:>6} {:>10} {:>11} {:>11}",
        "experiment", "setting", "kept", "frame ms", "max abs", "rmse"
    );
    let mut rows = Vec::new();
    for e_min in [1e-1f32, 3e-2, 1e-2, 3e-3, 1e-3, 1e-4] {
        rows.push(run(
            &ctx,
            frames,
            "E_min",
            format!("{e_min:.0e}"),
            400,
            Some(None),
            |s| s.min_irradiance = e_min,
        ));
    }
    for n in [1000usize, 500, 250, 125] {
        rows.push(run(&ctx, frames, "budget N", format!("N={n}"), 1000, None, |s| {
            s.max_lights = n
        }));
    }
    for (x, y, z) in [(1, 1, 1), (8, 4, 12), (16, 9, 24), (32, 18, 48), (64, 36, 48)] {
        let grid = ClusterGrid {
            x,
            y,
            z,
            ..ClusterGrid::default()
        };
        rows.push(run(&ctx, frames, "grid", format!("{x}x{y}x{z}"), 1000, None, |s| {
            s.grid = grid
        }));
    }
    for mode in [ShadingMode::PerPixel, ShadingMode::PerVertex] {
        rows.push(run(&ctx, frames, "shading", format!("{mode:?}"), 1000, None, |s| {
            s.shading = mode
        }));
    }
    std::fs::create_dir_all("out").expect("create out/");
    match plot(&rows, "out/speed_vs_error.svg") {
        Ok(()) => println!("wrote out/speed_vs_error.svg"),
        Err(e) => eprintln!("plot failed: {e}"),
    }
}
