//! A glTF scene in a window, with a free-flying camera.
//!
//! ```sh
//! cargo run --release -p lantern --example window -- [SCENE.glb] [--width W] [--height H] \
//!     [--tone none|aces|agx] [--ev100 X] [--no-vsync] [--frames N] [--screenshot out.png]
//! ```
//!
//! The scene defaults to the repository's `tests/assets/lamp-room.glb`.
//! Controls: WASD to move, Q/E (or Space/Ctrl) down/up, Shift to go faster,
//! the mouse with a button held (or the arrow keys) to look around, R to go
//! back to the start, Escape to quit. The title shows the frame time and the
//! light stats. `--frames N` quits after N frames; `--screenshot` also saves
//! that last frame (copied back from the window) as PNG.
//!
//! Without a display it prints why and exits with status 2 (no headless
//! fallback: the `render` example is the headless path).

use bevy_app::{App, AppExit, Update};
use bevy_ecs::prelude::*;
use glam::{EulerRot, Quat, Vec3};
use lantern::gltf::{self, SpawnOptions};
use lantern::prelude::*;
use lantern::window::{
    Input, Key, LanternWindowPlugin, MouseButton, WindowControl, WindowInfo, WindowSettings, WindowUnavailable,
};
use std::process::ExitCode;
use std::time::Instant;

const USAGE: &str = "usage: window [SCENE.(glb|gltf)] [--width W] [--height H] [--tone none|aces|agx] [--ev100 X] \
[--no-vsync] [--frames N] [--screenshot out.png]";

struct Args {
    scene: String,
    width: u32,
    height: u32,
    tone: ToneMapping,
    ev100: f32,
    vsync: bool,
    frames: Option<u64>,
    screenshot: Option<String>,
}

fn parse() -> Result<Args, String> {
    let default_scene = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/assets/lamp-room.glb");
    let mut a = Args {
        scene: default_scene.into(),
        width: 1280,
        height: 720,
        tone: ToneMapping::AcesFitted,
        ev100: gltf::BLENDER_EV100,
        vsync: true,
        frames: None,
        screenshot: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(arg) = it.next() {
        let mut value = || it.next().ok_or_else(|| format!("{arg} needs a value"));
        let num = |v: String| v.parse::<f64>().map_err(|e| format!("{arg}: {e}"));
        match arg.as_str() {
            "--width" => a.width = num(value()?)?.max(1.0) as u32,
            "--height" => a.height = num(value()?)?.max(1.0) as u32,
            "--ev100" => a.ev100 = num(value()?)? as f32,
            "--frames" => a.frames = Some(num(value()?)? as u64),
            "--screenshot" => a.screenshot = Some(value()?),
            "--no-vsync" => a.vsync = false,
            "--tone" => {
                a.tone = match value()?.as_str() {
                    "none" => ToneMapping::None,
                    "aces" => ToneMapping::AcesFitted,
                    "agx" => ToneMapping::AgX,
                    t => return Err(format!("unknown tone mapping {t}")),
                }
            }
            "-h" | "--help" => return Err(USAGE.into()),
            s if s.starts_with("--") => return Err(format!("unknown option {s}\n{USAGE}")),
            s => a.scene = s.into(),
        }
    }
    Ok(a)
}

/// The free-flying camera's state: where it started, and its yaw and pitch.
#[derive(Component, Clone, Copy)]
struct FreeFly {
    start: Transform,
    yaw: f32,
    pitch: f32,
    speed: f32,
}

impl FreeFly {
    fn new(start: Transform, speed: f32) -> Self {
        let (yaw, pitch, _) = start.rotation.to_euler(EulerRot::YXZ);
        Self {
            start,
            yaw,
            pitch,
            speed,
        }
    }
}

/// Seconds since the last update.
#[derive(Resource)]
struct Clock {
    last: Instant,
    dt: f32,
}

fn tick(mut clock: ResMut<Clock>) {
    let now = Instant::now();
    clock.dt = (now - clock.last).as_secs_f32().min(0.1);
    clock.last = now;
}

fn fly(
    input: Res<Input>,
    clock: Res<Clock>,
    mut exit: MessageWriter<AppExit>,
    mut cameras: Query<(&mut Transform, &mut FreeFly)>,
) {
    if input.just_pressed(Key::Escape) {
        exit.write(AppExit::Success);
    }
    let Ok((mut t, mut fly)) = cameras.single_mut() else {
        return;
    };
    if input.just_pressed(Key::R) {
        *fly = FreeFly::new(fly.start, fly.speed);
        *t = fly.start;
        return;
    }
    let held = |k| input.is_pressed(k) as i32 as f32;
    let (turn, look) = (1.5 * clock.dt, 0.003);
    fly.yaw += turn * (held(Key::Left) - held(Key::Right));
    fly.pitch += turn * (held(Key::Up) - held(Key::Down));
    if input.buttons.contains(&MouseButton::Left) || input.buttons.contains(&MouseButton::Right) {
        fly.yaw -= look * input.mouse_delta.x;
        fly.pitch -= look * input.mouse_delta.y;
    }
    fly.pitch = fly.pitch.clamp(-1.55, 1.55);
    t.rotation = Quat::from_euler(EulerRot::YXZ, fly.yaw, fly.pitch, 0.0);
    let local = Vec3::new(
        held(Key::D) - held(Key::A),
        held(Key::E) + held(Key::Space) - held(Key::Q) - held(Key::ControlLeft),
        held(Key::S) - held(Key::W),
    );
    let boost = if input.is_pressed(Key::ShiftLeft) { 4.0 } else { 1.0 };
    let step = t.rotation * local.normalize_or_zero() * fly.speed * boost * clock.dt;
    t.translation += step;
}

/// Frame time (mean over half a second) and light stats in the title; quits after `--frames`.
#[derive(Resource)]
struct Title {
    name: String,
    frames: u64,
    window_start: Instant,
    window_frames: u32,
    quit_after: Option<u64>,
    screenshot: Option<String>,
}

fn title(
    mut t: ResMut<Title>,
    stats: Res<LightingStats>,
    size: Res<ViewportSize>,
    info: Res<WindowInfo>,
    mut control: ResMut<WindowControl>,
    mut exit: MessageWriter<AppExit>,
) {
    if t.frames == 0 {
        println!(
            "window {}x{}, surface {:?} ({:?} sRGB encoding), present mode {:?}",
            info.size.0, info.size.1, info.format, info.encoding, info.present_mode
        );
    }
    t.frames += 1;
    t.window_frames += 1;
    let elapsed = t.window_start.elapsed().as_secs_f64();
    if elapsed >= 0.5 {
        let ms = elapsed * 1e3 / t.window_frames as f64;
        control.title = Some(format!(
            "Lantern: {} | {ms:.1} ms ({:.0} fps) | lights {} kept of {} seen, {} dropped | {} clusters, {} pairs | {}x{}",
            t.name,
            1e3 / ms,
            stats.lights_kept,
            stats.lights_seen,
            stats.lights_dropped,
            stats.clusters,
            stats.cluster_light_pairs,
            size.width,
            size.height
        ));
        (t.window_start, t.window_frames) = (Instant::now(), 0);
    }
    if let Some(n) = t.quit_after {
        if t.screenshot.is_some() && t.frames + 1 == n {
            control.capture_next = true;
        }
        if t.frames >= n {
            if let (Some(path), Some(c)) = (&t.screenshot, &control.captured) {
                match c.image.save_png(path) {
                    Ok(()) => println!("wrote {path}"),
                    Err(e) => eprintln!("{path}: {e}"),
                }
            }
            exit.write(AppExit::Success);
        }
    }
}

fn run(a: Args) -> Result<ExitCode, String> {
    let scene = gltf::load(&a.scene).map_err(|e| format!("{}: {e}", a.scene))?;
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    let mut app = App::new();
    let settings = WindowSettings {
        title: "Lantern".into(),
        width: a.width,
        height: a.height,
        present_mode: if a.vsync {
            wgpu::PresentMode::Fifo
        } else {
            wgpu::PresentMode::AutoNoVsync
        },
        capture: a.screenshot.is_some(),
        ..Default::default()
    };
    app.add_plugins(LanternWindowPlugin::default().with_settings(settings));
    if let Some(WindowUnavailable(e)) = app.world().get_resource::<WindowUnavailable>() {
        eprintln!("{e}");
        eprintln!("this example needs a display (X11: set DISPLAY, e.g. run it under `xvfb-run -a`)");
        return Ok(ExitCode::from(2));
    }
    app.world_mut().resource_mut::<LightingSettings>().tone_mapping = a.tone;
    let options = SpawnOptions {
        ev100: Some(a.ev100),
        camera: Some(0),
        aspect: a.width as f32 / a.height as f32,
    };
    let spawned = gltf::spawn_scene(app.world_mut(), &scene, &options);
    let Some(camera) = spawned.camera else {
        return Err("the scene spawned no camera".into());
    };
    let start = *app
        .world()
        .get::<Transform>(camera)
        .ok_or("the camera has no Transform")?;
    // Fly at about a fifth of the scene's size per second.
    let speed = (scene.bounds().map_or(10.0, |(lo, hi)| (hi - lo).length()) * 0.2).max(0.5);
    app.world_mut().entity_mut(camera).insert(FreeFly::new(start, speed));
    let name = std::path::Path::new(&a.scene)
        .file_name()
        .map_or(a.scene.clone(), |n| n.to_string_lossy().into_owned());
    app.insert_resource(Clock {
        last: Instant::now(),
        dt: 0.0,
    })
    .insert_resource(Title {
        name,
        frames: 0,
        window_start: Instant::now(),
        window_frames: 0,
        quit_after: a.frames,
        screenshot: a.screenshot.clone(),
    })
    .add_systems(Update, (tick, fly, title).chain());
    Ok(match app.run() {
        AppExit::Success => ExitCode::SUCCESS,
        AppExit::Error(code) => ExitCode::from(code.get()),
    })
}

fn main() -> ExitCode {
    match parse().and_then(run) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}
