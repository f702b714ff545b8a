//! `cargo run --release -p example_game`: the safe-path game. In a window
//! when a display is there, else headless with the bot; see `--help`.

use example_game::cli::{self, Args, USAGE};
use example_game::game::{Controller, GameConfig, Outcome};
use example_game::headless::{self, HeadlessOptions, RunResult};
use example_game::scene::SpawnReport;
use example_game::{GameError, build_app, load_level, window};
use lantern::prelude::*;
use std::process::ExitCode;

fn main() -> ExitCode {
    // First, before any thread starts: a private XDG_RUNTIME_DIR when none is set
    // (see lantern::runtime_dir), so the Vulkan driver's display probe stays quiet.
    if let Err(e) = lantern::runtime_dir::ensure_private_runtime_dir() {
        eprintln!("warning: {e}");
    }
    let args = match cli::parse(std::env::args().skip(1)) {
        Ok(a) if a.help => {
            println!("{USAGE}");
            return ExitCode::SUCCESS;
        }
        Ok(a) => a,
        Err(e) => {
            eprintln!("error: {e}\n\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    let has_display = ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|d| !d.is_empty()));
    if !args.headless && has_display {
        match play_windowed(&args) {
            Ok(code) => return code,
            Err(Windowed::NoWindow(e)) => eprintln!("no window ({e}); playing headless with the bot"),
            Err(Windowed::Game(e)) => return fail(e),
        }
    }
    match play_headless(&args) {
        Ok(r) if r.won() => ExitCode::SUCCESS,
        Ok(_) => ExitCode::from(1),
        Err(e) => fail(e),
    }
}

fn fail(e: GameError) -> ExitCode {
    eprintln!("error: {e}");
    match e {
        GameError::Level(_) | GameError::Gltf { .. } => ExitCode::from(2),
        _ => ExitCode::from(3),
    }
}

enum Windowed {
    NoWindow(lantern::window::WindowError),
    Game(GameError),
}

/// Plays in a window until it is closed or Escape; 0 on a clean exit.
fn play_windowed(args: &Args) -> Result<ExitCode, Windowed> {
    let source = load_level(&args.level).map_err(Windowed::Game)?;
    let cfg = GameConfig {
        controller: if args.bot {
            Controller::Bot
        } else {
            Controller::Keyboard
        },
        fireflies: args.lights,
        path_lights: args.path_lights,
        seed: 1,
    };
    let opts = window::WindowOptions {
        size: args.size.unwrap_or((1280, 720)),
        vsync: args.vsync,
        any_thread: false,
        screenshot: args
            .screenshot
            .clone()
            .map(|p| (if args.frames_given { args.max_frames } else { 300 }, p)),
        max_frames: (args.frames_given && args.screenshot.is_none()).then_some(args.max_frames),
    };
    let mut app = window::build(&source, cfg, args.budget, &opts).map_err(Windowed::NoWindow)?;
    println!(
        "level: {} (windowed{})",
        source.level().name,
        if args.bot { ", bot playing" } else { "" }
    );
    let exit = app.run();
    Ok(if exit.is_success() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(3)
    })
}

fn play_headless(args: &Args) -> Result<RunResult, GameError> {
    let source = load_level(&args.level)?;
    let (w, h) = args.size.unwrap_or((640, 360));
    let cfg = GameConfig {
        controller: Controller::Bot,
        fireflies: args.lights,
        path_lights: args.path_lights,
        seed: 1,
    };
    let mut app = build_app(&source, cfg, LanternPlugin::headless(w, h), args.budget);
    let spawn = *app.world().resource::<SpawnReport>();
    let out_dir = args.frames_out.then(|| args.out.clone());
    let opts = HeadlessOptions {
        out_dir,
        every: args.every,
        max_frames: args.max_frames,
        ..HeadlessOptions::default()
    };
    println!("level: {} ({}x{} headless, bot playing)", source.level().name, w, h);
    let r = headless::run(&mut app, &opts)?;
    report(&r, &spawn, app.world().resource::<LightingSettings>().max_lights);
    Ok(r)
}

fn report(r: &RunResult, spawn: &SpawnReport, budget: usize) {
    let secs = r.frames as f64 / 60.0;
    let outcome = match r.outcome {
        Outcome::Playing => "ran out of frames (counts as a loss)".to_string(),
        o => o.describe().to_string(),
    };
    println!(
        "outcome: {outcome}; {} frames ({secs:.1} s of game time), {} steps, {} refills",
        r.frames, r.state.steps, r.state.refills
    );
    match &r.adapter {
        Some(a) => println!("adapter: {a}"),
        None => println!("adapter: none (no GPU: lighting ran, nothing was drawn)"),
    }
    if let Some(first) = r.saved.first() {
        let dir = first.parent().map(|d| d.display().to_string()).unwrap_or_default();
        println!(
            "frames: {} PNGs in {dir}/ (every Nth frame and the last)",
            r.saved.len()
        );
    }
    if let Some(s) = &r.strip {
        println!("strip: {}", s.display());
    }
    let s = &r.last_stats;
    println!(
        "lights: {} path, {} fireflies (each {:.2e}); budget {budget}",
        spawn.path_lights, spawn.fireflies, spawn.firefly_intensity
    );
    println!(
        "  last frame: {} seen, {} visible, {} kept, {} dropped; {} clusters, {} pairs, max {} per cluster",
        s.lights_seen,
        s.lights_visible,
        s.lights_kept,
        s.lights_dropped,
        s.clusters,
        s.cluster_light_pairs,
        s.max_lights_per_cluster
    );
    println!(
        "  peaks: {} visible, {} kept, {} dropped, {} pairs",
        r.peaks.visible, r.peaks.kept, r.peaks.dropped, r.peaks.pairs
    );
    println!(
        "  path lights in view kept by the ranking: {} of {} this frame; frames dropping one: {}",
        r.path_lights.kept, r.path_lights.visible, r.path_lights.frames_dropping
    );
    println!("timing over {} frames:\n{}", r.frames, r.timings.table());
}
