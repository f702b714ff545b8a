//! Per-vertex against per-pixel shading in the same build, on the GPU
//! adapter: frame times for the benches' floor scene (N point lights) at two
//! tessellations, the fixed cost of a frame (the same scene without point
//! lights), each mode's error against the f64 reference, and what culling
//! drawables outside the view saves per-vertex shading in a scene with many
//! of them.
//!
//! `cargo run --release -p lantern-benches --bin vertex_cost -- [--frames 3] [--lights 1000] [--width 1280] [--height 720] [--single-sided]`
//!
//! `--single-sided`: every drawable is [`SingleSided`](lantern::SingleSided)
//! (back faces culled; the scene shows none).

/// The command line, for `--help`.
const USAGE: &str = "cargo run --release -p lantern-benches --bin vertex_cost -- [--frames 3] [--lights 1000] [--width 1280] [--height 720] [--single-sided]";

use bevy_app::App;
use glam::Vec3;
use lantern::GpuContext;
use lantern::prelude::*;
use lantern_benches::{Tessellation, floor_scene_tessellated, median_frame_time};
use std::time::Duration;

struct Args {
    frames: usize,
    lights: usize,
    width: u32,
    height: u32,
    single_sided: bool,
}

fn args() -> Args {
    let mut a = Args {
        frames: 3,
        lights: 1000,
        width: 1280,
        height: 720,
        single_sided: false,
    };
    let mut it = std::env::args().skip(1);
    while let Some(k) = it.next() {
        let mut v = || {
            it.next()
                .and_then(|v| v.parse::<usize>().ok())
                .unwrap_or_else(|| panic!("{k} N"))
        };
        if k == "--single-sided" {
            a.single_sided = true;
            continue;
        }
        match k.as_str() {
            "--frames" => a.frames = v(),
            "--lights" => a.lights = v(),
            "--width" => a.width = v() as u32,
            "--height" => a.height = v() as u32,
            other => lantern_benches::usage_exit(USAGE, other),
        }
    }
    a
}

fn scene(ctx: &GpuContext, a: &Args, lights: usize, tess: Tessellation, mode: ShadingMode, aov: bool) -> App {
    let mut app = floor_scene_tessellated(ctx, a.width, a.height, lights, ClusterGrid::default(), aov, None, tess);
    app.world_mut().resource_mut::<LightingSettings>().shading = mode;
    if a.single_sided {
        lantern_benches::make_single_sided(&mut app);
    }
    app
}

/// Vertices submitted per frame: every drawable's mesh.
fn vertices(app: &mut App) -> usize {
    let world = app.world_mut();
    let handles: Vec<MeshHandle> = world.query::<&MeshHandle>().iter(world).copied().collect();
    let meshes = world.resource::<Meshes>();
    handles
        .iter()
        .filter_map(|h| meshes.get(*h))
        .map(|m| m.positions.len())
        .sum()
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// All GPU passes of a frame (timestamp queries), or "–" without them.
fn gpu(t: Option<lantern::render::GpuTimings>) -> String {
    t.map_or_else(|| "–".into(), |t| format!("{:.1} ms", ms(t.total())))
}

/// Covered pixels and the error against the f64 reference, from an AOV frame.
fn error(ctx: &GpuContext, a: &Args, tess: Tessellation, mode: ShadingMode) -> (usize, lantern_tests::ErrorReport) {
    let mut app = scene(ctx, a, a.lights, tess, mode, true);
    app.update();
    let image = app
        .world()
        .resource::<LanternRenderer>()
        .renderer
        .read_back()
        .expect("read back");
    let covered = image.position.iter().filter(|p| p[3] >= 0.5).count();
    (covered, lantern_tests::compare_with_reference(&mut app, &image))
}

fn main() {
    if let Err(e) = lantern::runtime_dir::ensure_private_runtime_dir() {
        eprintln!("warning: {e}");
    }
    let a = args();
    let ctx = GpuContext::new_headless().expect("a GPU adapter");
    println!(
        "vertex_cost on {}, {}x{}, {} point lights, median of {} frames (update + GPU wait){}",
        ctx.describe(),
        a.width,
        a.height,
        a.lights,
        a.frames,
        if a.single_sided { ", single-sided drawables" } else { "" }
    );
    println!(
        "| tessellation | vertices | covered px | px / vertex | fixed (0 lights) | per-pixel | per-vertex | per-pixel ÷ per-vertex | GPU per-pixel | GPU per-vertex | GPU ratio | RMSE per-pixel | RMSE per-vertex | max abs per-vertex |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    // About 1 vertex per 8 covered pixels at 1280×720 (the mesh).
    let fine = Tessellation { floor: 192, sphere: 48 };
    for (name, tess) in [
        ("floor 64, spheres 32", Tessellation::default()),
        ("floor 192, spheres 48", fine),
    ] {
        let verts = vertices(&mut scene(&ctx, &a, 0, tess, ShadingMode::PerPixel, false));
        let fixed = median_frame_time(&mut scene(&ctx, &a, 0, tess, ShadingMode::PerPixel, false), a.frames);
        let mut pixel_app = scene(&ctx, &a, a.lights, tess, ShadingMode::PerPixel, false);
        let pixel = median_frame_time(&mut pixel_app, a.frames);
        let pixel_gpu = lantern_benches::pass_times(&mut pixel_app, a.frames);
        drop(pixel_app);
        let mut vertex_app = scene(&ctx, &a, a.lights, tess, ShadingMode::PerVertex, false);
        let vertex = median_frame_time(&mut vertex_app, a.frames);
        let vertex_gpu = lantern_benches::pass_times(&mut vertex_app, a.frames);
        drop(vertex_app);
        let (covered, e_pixel) = error(&ctx, &a, tess, ShadingMode::PerPixel);
        let (_, e_vertex) = error(&ctx, &a, tess, ShadingMode::PerVertex);
        println!(
            "| {name} | {verts} | {covered} | {:.1} | {:.1} ms | {:.1} ms | {:.1} ms | {:.2}× | {} | {} | {} | {:.2e} | {:.2e} | {:.2e} |",
            covered as f64 / verts as f64,
            ms(fixed),
            ms(pixel),
            ms(vertex),
            ms(pixel) / ms(vertex),
            gpu(pixel_gpu),
            gpu(vertex_gpu),
            match (pixel_gpu, vertex_gpu) {
                (Some(p), Some(v)) => format!("{:.2}×", ms(p.total()) / ms(v.total())),
                _ => "–".into(),
            },
            e_pixel.rmse,
            e_vertex.rmse,
            e_vertex.max_abs
        );
    }
    // Culling: the same scene with 200 spheres behind the camera.
    println!();
    println!("| per-vertex, 200 extra spheres out of view | culled | frame |");
    println!("|---|---|---|");
    for cull in [false, true] {
        let mut app = scene(&ctx, &a, a.lights, fine, ShadingMode::PerVertex, false);
        let ball = app
            .world_mut()
            .resource_mut::<Meshes>()
            .add(Mesh::uv_sphere(1.0, 32, 16));
        for i in 0..200 {
            let f = i as f32;
            let angle = f * 2.399;
            let p = Vec3::new(
                angle.cos() * 40.0,
                1.0 + (f * 0.1).fract() * 10.0,
                40.0 + angle.sin() * 30.0 + 30.0,
            );
            app.world_mut().spawn((
                ball,
                Transform::from_translation(p),
                PhongMaterial::matte(Vec3::splat(0.5)),
            ));
        }
        if a.single_sided {
            lantern_benches::make_single_sided(&mut app);
        }
        app.world_mut().resource_mut::<LightingSettings>().cull_objects = cull;
        let t = median_frame_time(&mut app, a.frames);
        let culled = app.world().resource::<LightingStats>().objects_culled;
        println!("| cull_objects = {cull} | {culled} | {:.1} ms |", ms(t));
    }
}
