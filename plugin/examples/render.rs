//! Renders a glTF scene headless and prints the lighting stats.
//!
//! ```sh
//! cargo run --release -p lantern --example render -- tests/assets/lamp-room.glb --out out.png \
//!     [--exr out.exr] [--aov DIR] [--width W] [--height H] [--camera N] \
//!     [--mode per-pixel|per-vertex] [--grid XxYxZ] [--budget N] [--ev100 X] \
//!     [--tone none|aces|agx]
//! ```
//!
//! - `--camera N`: the file's N-th camera (in node order); default 0. With no
//!   camera in the file, a camera framing the scene's bounds is used.
//! - `--width`/`--height`: default 1280 wide, and the camera's `aspectRatio`
//!   (else 16:9) for the height.
//! - `--ev100`: default `lantern::gltf::BLENDER_EV100`.
//! - `--tone`: the display transform of the PNG (default `none`, clamping);
//!   the PNG goes through the same output pass as a window. The EXR and
//!   AOVs stay linear.
//! - `--aov DIR` writes `DIR/position.exr` (**world-space** position: the
//!   renderer's camera-relative AOV plus the camera position, in f64; `w` is
//!   the object id + 1, 0 for background), `DIR/normal.exr` (world-space unit
//!   normal; camera-relative space keeps world axes) and `DIR/albedo.exr`
//!   (the sampled base-colour texture, 1 where untextured).
//!
//! Timing: import, spawn, each `app.update()` (the first frame also compiles
//! pipelines and uploads meshes and textures) and the readback (which waits
//! for the GPU) are measured around the calls; the CPU time of each of
//! Lantern's stages comes from [`LightingStats::timings`].

use bevy_app::App;
use lantern::gltf::{self, SpawnOptions};
use lantern::prelude::*;
use std::process::ExitCode;
use std::time::Instant;

struct Args {
    input: String,
    out: Option<String>,
    exr: Option<String>,
    aov: Option<String>,
    width: Option<u32>,
    height: Option<u32>,
    camera: usize,
    mode: ShadingMode,
    grid: Option<ClusterGrid>,
    budget: Option<usize>,
    ev100: f32,
    tone: ToneMapping,
}

const USAGE: &str = "usage: render SCENE.(glb|gltf) [--out out.png] [--exr out.exr] [--aov DIR] [--width W] [--height H] \
[--camera N] [--mode per-pixel|per-vertex] [--grid XxYxZ] [--budget N] [--ev100 X] [--tone none|aces|agx]";

fn parse() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mut a = Args {
        input: String::new(),
        out: None,
        exr: None,
        aov: None,
        width: None,
        height: None,
        camera: 0,
        mode: ShadingMode::PerPixel,
        grid: None,
        budget: None,
        ev100: gltf::BLENDER_EV100,
        tone: ToneMapping::None,
    };
    while let Some(arg) = it.next() {
        let mut value = || it.next().ok_or_else(|| format!("{arg} needs a value"));
        let num = |v: String| v.parse::<f64>().map_err(|e| format!("{arg}: {e}"));
        match arg.as_str() {
            "--out" => a.out = Some(value()?),
            "--exr" => a.exr = Some(value()?),
            "--aov" => a.aov = Some(value()?),
            "--width" => a.width = Some(num(value()?)? as u32),
            "--height" => a.height = Some(num(value()?)? as u32),
            "--camera" => a.camera = num(value()?)? as usize,
            "--budget" => a.budget = Some(num(value()?)? as usize),
            "--ev100" => a.ev100 = num(value()?)? as f32,
            "--tone" => {
                a.tone = match value()?.as_str() {
                    "none" => ToneMapping::None,
                    "aces" => ToneMapping::AcesFitted,
                    "agx" => ToneMapping::AgX,
                    t => return Err(format!("unknown tone mapping {t}")),
                }
            }
            "--mode" => {
                a.mode = match value()?.as_str() {
                    "per-pixel" => ShadingMode::PerPixel,
                    "per-vertex" => ShadingMode::PerVertex,
                    m => return Err(format!("unknown mode {m}")),
                }
            }
            "--grid" => {
                let v = value()?;
                let dims: Vec<u32> = v
                    .split('x')
                    .map(|d| d.parse().map_err(|_| format!("bad grid {v}")))
                    .collect::<Result<_, _>>()?;
                let [x, y, z] = dims[..] else {
                    return Err(format!("bad grid {v}: want XxYxZ"));
                };
                a.grid = Some(ClusterGrid {
                    x,
                    y,
                    z,
                    ..ClusterGrid::default()
                });
            }
            "-h" | "--help" => return Err(USAGE.into()),
            s if s.starts_with("--") => return Err(format!("unknown option {s}\n{USAGE}")),
            s if a.input.is_empty() => a.input = s.to_string(),
            s => return Err(format!("unexpected argument {s}\n{USAGE}")),
        }
    }
    if a.input.is_empty() {
        return Err(USAGE.into());
    }
    Ok(a)
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn run(a: Args) -> Result<(), String> {
    let t = Instant::now();
    let scene = gltf::load(&a.input).map_err(|e| format!("{}: {e}", a.input))?;
    let t_import = ms(t);
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    let aspect = scene
        .cameras
        .get(a.camera)
        .and_then(|c| c.aspect_ratio)
        .unwrap_or(16.0 / 9.0);
    let width = a.width.unwrap_or(1280).max(1);
    let height = a
        .height
        .unwrap_or_else(|| (width as f32 / aspect).round() as u32)
        .max(1);
    let mut app = App::new();
    let plugin = LanternPlugin::headless(width, height);
    app.add_plugins(if a.aov.is_some() { plugin.with_aov() } else { plugin });
    {
        let mut s = app.world_mut().resource_mut::<LightingSettings>();
        s.shading = a.mode;
        if let Some(g) = a.grid {
            s.grid = g;
        }
        if let Some(b) = a.budget {
            s.max_lights = b;
        }
    }
    let t = Instant::now();
    let options = SpawnOptions {
        ev100: Some(a.ev100),
        camera: Some(a.camera),
        aspect: width as f32 / height as f32,
    };
    let spawned = gltf::spawn_scene(app.world_mut(), &scene, &options);
    let t_spawn = ms(t);
    if spawned.framing_camera {
        eprintln!(
            "note: no camera {} in the file; using one that frames the scene bounds",
            a.camera
        );
    }
    let t = Instant::now();
    app.update();
    let t_first = ms(t);
    let t = Instant::now();
    app.update();
    let t_second = ms(t);
    // The PNG: the frame through the output pass, as a window would show it.
    let png = a.out.as_ref().and_then(|_| {
        let mut r = app.world_mut().get_resource_mut::<LanternRenderer>()?;
        let format = lantern::render::output::SRGB8_FORMAT;
        Some(r.renderer.read_back_output(format, OutputLoad::default(), a.tone))
    });
    let world = app.world();
    let Some(r) = world.get_resource::<LanternRenderer>() else {
        return Err("no GPU adapter: nothing was rendered".into());
    };
    if let Some(e) = &r.last_error {
        return Err(e.to_string());
    }
    let t = Instant::now();
    let frame = r.renderer.read_back().map_err(|e| e.to_string())?;
    let t_read = ms(t);
    let stats = *world.resource::<LightingStats>();
    let errors = world.resource::<LightingErrors>();
    let count = |f: fn(&gltf::LightKind) -> bool| scene.lights.iter().filter(|l| f(&l.kind)).count();
    println!("scene: {}", a.input);
    println!("device: {}", r.renderer.context().describe());
    println!(
        "image: {width}x{height}, mode {:?}, ev100 {} (exposure {:.3e})",
        a.mode,
        a.ev100,
        lantern::exposure_from_ev100(a.ev100)
    );
    println!(
        "meshes {}, drawables {}, textures {}, cameras {}",
        scene.meshes.len(),
        scene.objects.len(),
        scene.textures.len(),
        scene.cameras.len()
    );
    println!(
        "lights loaded {} (directional {}, point {}, spot {}), valid {}, invalid {}, visible {}, kept {}, dropped {}",
        scene.lights.len(),
        count(|k| matches!(k, gltf::LightKind::Directional(_))),
        count(|k| matches!(k, gltf::LightKind::Point(_))),
        count(|k| matches!(k, gltf::LightKind::Spot(_))),
        stats.lights_valid,
        stats.lights_invalid,
        stats.lights_visible,
        stats.lights_kept,
        stats.lights_dropped
    );
    for e in errors.iter() {
        println!("  lighting error: {e}");
    }
    println!(
        "clusters {}, pairs {}, max per cluster {}, mean per cluster {:.3}, draws {}",
        stats.clusters,
        stats.cluster_light_pairs,
        stats.max_lights_per_cluster,
        stats.mean_lights_per_cluster,
        stats.draws
    );
    println!(
        "time (measured around the calls): import {t_import:.2} ms, spawn {t_spawn:.2} ms, \
first update {t_first:.2} ms (incl. pipeline builds and uploads), second update {t_second:.2} ms, readback {t_read:.2} ms"
    );
    let t = stats.timings;
    let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
    println!(
        "stages (second update, CPU): cull {:.3} ms, rank {:.3} ms, assign {:.3} ms, pack {:.3} ms, objects {:.3} ms, render {:.3} ms",
        ms(t.cull),
        ms(t.rank),
        ms(t.assign),
        ms(t.pack),
        ms(t.objects),
        ms(t.render)
    );
    let covered: Vec<f32> = frame
        .color
        .iter()
        .filter(|c| c[3] > 0.0)
        .map(|c| c[0].max(c[1]).max(c[2]))
        .collect();
    let over = covered.iter().filter(|&&v| v > 1.0).count();
    println!(
        "pixels covered {}, non-finite {}, clipped (>1) {:.1}%, max {:.3}",
        covered.len(),
        frame.non_finite_count(),
        100.0 * over as f64 / covered.len().max(1) as f64,
        covered.iter().fold(0.0f32, |m, &v| m.max(v))
    );
    if let Some(out) = &a.out {
        let png = png.ok_or("no renderer")?.map_err(|e| e.to_string())?;
        png.save_png(out).map_err(|e| e.to_string())?;
        println!("wrote {out}");
    }
    if let Some(exr) = &a.exr {
        frame.save_exr(exr).map_err(|e| e.to_string())?;
        println!("wrote {exr}");
    }
    if let Some(dir) = &a.aov {
        // The AOV is camera-relative; add the camera position back in f64 for world space.
        let origin = {
            let world = app.world_mut();
            let mut q = world.query::<(&Camera, &GlobalTransform)>();
            q.iter(world)
                .next()
                .map(|(_, t)| t.translation().as_dvec3())
                .unwrap_or_default()
        };
        let mut world_frame = frame.clone();
        for p in &mut world_frame.position {
            if p[3] > 0.0 {
                for k in 0..3 {
                    p[k] = (p[k] as f64 + origin[k]) as f32;
                }
            }
        }
        world_frame.save_aovs(dir).map_err(|e| e.to_string())?;
        println!("wrote {dir}/position.exr (world space), {dir}/normal.exr, {dir}/albedo.exr");
    }
    Ok(())
}

fn main() -> ExitCode {
    // First, before any thread starts: a private XDG_RUNTIME_DIR when none is set
    // (see lantern::runtime_dir), so the Vulkan driver's display probe stays quiet.
    if let Err(e) = lantern::runtime_dir::ensure_private_runtime_dir() {
        eprintln!("warning: {e}");
    }
    match parse().and_then(run) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}
