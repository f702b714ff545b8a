//! Lantern's demo. Renders a lit scene headless and writes a PNG (and the raw
//! HDR frame as OpenEXR), then prints what the lighting systems did.
//!
//! ```text
//! cargo run --release -p example_game -- [--out out/demo.png] [--width 1280] [--height 720]
//!                                        [--mode per-pixel|per-vertex] [--frames 60] [--grid 16x9x24]
//! ```
//!
//! Every light kind is in view: a soft-edged spot cone, a point light's pool,
//! a directional "moon", and Phong highlights on the spheres. The lights move
//! for `--frames` frames; the last frame is written.

use bevy_app::{App, Update};
use bevy_ecs::prelude::*;
use glam::Vec3;
use lantern::prelude::*;
use std::path::PathBuf;
use std::time::Instant;

struct Args {
    out: PathBuf,
    width: u32,
    height: u32,
    mode: ShadingMode,
    frames: u32,
    grid: ClusterGrid,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        out: PathBuf::from("out/demo.png"),
        width: 1280,
        height: 720,
        mode: ShadingMode::PerPixel,
        frames: 60,
        grid: ClusterGrid::default(),
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--out" => args.out = value()?.into(),
            "--width" => args.width = value()?.parse().map_err(|e| format!("--width: {e}"))?,
            "--height" => args.height = value()?.parse().map_err(|e| format!("--height: {e}"))?,
            "--frames" => args.frames = value()?.parse().map_err(|e| format!("--frames: {e}"))?,
            "--grid" => {
                let v = value()?;
                let dims: Vec<u32> = v
                    .split('x')
                    .map(|d| d.parse())
                    .collect::<Result<_, _>>()
                    .map_err(|e| format!("--grid {v}: {e}"))?;
                let [x, y, z] = dims[..] else {
                    return Err(format!("--grid {v}: expected XxYxZ, e.g. 16x9x24"));
                };
                args.grid = ClusterGrid {
                    x,
                    y,
                    z,
                    ..ClusterGrid::default()
                };
            }
            "--mode" => {
                args.mode = match value()?.as_str() {
                    "per-pixel" => ShadingMode::PerPixel,
                    "per-vertex" => ShadingMode::PerVertex,
                    other => return Err(format!("--mode: expected per-pixel or per-vertex, got {other}")),
                }
            }
            "-h" | "--help" => {
                println!(
                    "usage: example_game [--out FILE.png] [--width W] [--height H] [--mode per-pixel|per-vertex] [--frames N]"
                );
                std::process::exit(0);
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    Ok(args)
}

/// Marks the lights that orbit, with their orbit radius, height and speed.
#[derive(Component)]
struct Orbit {
    radius: f32,
    height: f32,
    speed: f32,
    phase: f32,
}

#[derive(Resource, Default)]
struct Clock(f32);

fn orbit_lights(mut clock: ResMut<Clock>, mut lights: Query<(&Orbit, &mut Transform)>) {
    clock.0 += 1.0 / 60.0;
    for (o, mut t) in &mut lights {
        let a = o.phase + clock.0 * o.speed;
        t.translation = Vec3::new(o.radius * a.cos(), o.height, o.radius * a.sin());
    }
}

fn spawn_scene(world: &mut World) {
    world.insert_resource(AmbientLight {
        color: Vec3::splat(0.03),
    });
    let mut meshes = world.resource_mut::<Meshes>();
    let floor = meshes.add(Mesh::plane(24.0, 48));
    let sphere = meshes.add(Mesh::uv_sphere(0.8, 64, 32));
    let cube = meshes.add(Mesh::cube(1.4));
    world.spawn((
        floor,
        Transform::IDENTITY,
        PhongMaterial::glossy(Vec3::splat(0.6), 0.15, 12.0),
    ));
    let balls = [
        (Vec3::new(-3.0, 0.8, 0.5), Vec3::new(0.85, 0.15, 0.1), 24.0),
        (Vec3::new(0.0, 0.8, -0.5), Vec3::new(0.9, 0.9, 0.9), 96.0),
        (Vec3::new(3.0, 0.8, 0.5), Vec3::new(0.1, 0.35, 0.85), 256.0),
    ];
    for (p, c, a) in balls {
        world.spawn((sphere, Transform::from_translation(p), PhongMaterial::glossy(c, 0.7, a)));
    }
    world.spawn((
        cube,
        Transform::from_xyz(1.5, 0.7, -4.0).with_rotation(glam::Quat::from_rotation_y(0.6)),
        PhongMaterial::glossy(Vec3::new(0.7, 0.6, 0.3), 0.3, 32.0),
    ));
    // The moon: a cool directional light from high on the left.
    world.spawn((
        DirectionalLight::new(Vec3::new(0.07, 0.08, 0.14)).with_specular(Vec3::splat(0.3)),
        Transform::IDENTITY.looking_to(Vec3::new(0.6, -1.0, -0.4), Vec3::Y),
    ));
    // A soft-edged spot on the floor in front.
    world.spawn((
        SpotLight::new(Vec3::new(30.0, 26.0, 18.0))
            .with_angles(0.14, 0.3)
            .with_range(14.0),
        Transform::from_xyz(-1.0, 6.0, 4.0).looking_at(Vec3::new(-1.0, 0.0, 2.6), Vec3::Y),
    ));
    // Two orbiting point lights: an amber pool and a green one.
    for (color, phase) in [(Vec3::new(1.6, 0.7, 0.15), 0.4), (Vec3::new(0.2, 1.2, 0.4), 3.0)] {
        world.spawn((
            PointLight::new(color).with_range(4.5),
            Transform::IDENTITY,
            Orbit {
                radius: 4.5,
                height: 0.9,
                speed: 0.5,
                phase,
            },
        ));
    }
    world.spawn((
        Camera::default(),
        Transform::from_xyz(0.0, 5.5, 11.0).looking_at(Vec3::new(0.0, 0.5, 0.0), Vec3::Y),
    ));
}

fn main() {
    // First, before any thread starts: a private XDG_RUNTIME_DIR when none is set
    // (see lantern::runtime_dir), so the Vulkan driver's display probe stays quiet.
    if let Err(e) = lantern::runtime_dir::ensure_private_runtime_dir() {
        eprintln!("warning: {e}");
    }
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let mut app = App::new();
    app.add_plugins(LanternPlugin::headless(args.width, args.height))
        .init_resource::<Clock>()
        .add_systems(Update, orbit_lights);
    app.world_mut().resource_mut::<LightingSettings>().shading = args.mode;
    app.world_mut().resource_mut::<LightingSettings>().grid = args.grid;
    spawn_scene(app.world_mut());

    let start = Instant::now();
    for _ in 0..args.frames.max(1) {
        app.update();
    }
    let elapsed = start.elapsed();
    let stats = *app.world().resource::<LightingStats>();
    println!("frames: {} in {:.2} s", args.frames.max(1), elapsed.as_secs_f64());
    println!(
        "lights: {} seen, {} valid, {} invalid, {} visible, {} kept, {} dropped",
        stats.lights_seen,
        stats.lights_valid,
        stats.lights_invalid,
        stats.lights_visible,
        stats.lights_kept,
        stats.lights_dropped
    );
    println!(
        "clusters: {}, pairs {}, max per cluster {}, mean {:.3}; draws {}; bytes uploaded last frame {}",
        stats.clusters,
        stats.cluster_light_pairs,
        stats.max_lights_per_cluster,
        stats.mean_lights_per_cluster,
        stats.draws,
        stats.bytes_uploaded
    );
    let Some(r) = app.world().get_resource::<LanternRenderer>() else {
        eprintln!("no GPU adapter was found, so nothing was drawn (install mesa-vulkan-drivers for lavapipe)");
        std::process::exit(1);
    };
    println!("adapter: {}", r.renderer.context().describe());
    let frame = match r.renderer.read_back() {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    };
    if let Some(dir) = args.out.parent() {
        let _ = std::fs::create_dir_all(dir);
    }
    let exr = args.out.with_extension("exr");
    for result in [frame.save_png(&args.out), frame.save_exr(&exr)] {
        if let Err(e) = result {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
    println!("wrote {} and {}", args.out.display(), exr.display());
}
