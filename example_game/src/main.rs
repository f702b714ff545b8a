//! `cargo run --release -p example_game`: the safe-path game. In a window
//! when a display is there, else headless with the bot; see `--help`.

use example_game::cli::{self, Args, USAGE};
use example_game::game::{Controller, GameConfig, Outcome};
use example_game::headless::{self, HeadlessOptions, RunResult};
use example_game::scene::SpawnReport;
use example_game::{GameError, build_app, load_level};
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
    let has_display = std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some();
    if !args.headless && has_display {
        eprintln!("windowed play is not built yet; playing headless");
    }
    match play_headless(&args) {
        Ok(r) if r.won() => ExitCode::SUCCESS,
        Ok(_) => ExitCode::from(1),
        Err(GameError::Level(e)) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
        Err(e @ GameError::Gltf { .. }) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(3)
        }
    }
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
