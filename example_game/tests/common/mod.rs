//! Shared set-up for the game's tests: an app on the shared test device (or
//! on the CPU only), a level, and a headless run with no files written.

#![allow(dead_code)]

use bevy_app::App;
use example_game::game::GameConfig;
use example_game::headless::{self, HeadlessOptions, RunResult};
use example_game::{LevelSpec, configure, load_level};
use lantern::prelude::*;

/// Small frames keep the suite fast on two cores.
pub const W: u32 = 320;
/// Height.
pub const H: u32 = 180;
/// No shipped level takes the bot longer than this (about 50 s of game time).
pub const FRAME_LIMIT: u64 = 3000;

/// An app playing `spec` on `ctx` (drawn) or on the CPU only (`None`).
pub fn app(spec: &LevelSpec, cfg: GameConfig, budget: Option<usize>, ctx: Option<&lantern::GpuContext>) -> App {
    let source = load_level(spec).expect("level");
    let mut app = App::new();
    let plugin = match ctx {
        Some(ctx) => {
            app.insert_resource(ctx.clone());
            LanternPlugin::headless(W, H)
        }
        None => LanternPlugin::headless(W, H).without_renderer(),
    };
    app.add_plugins(plugin);
    configure(&mut app, &source, cfg, budget);
    app
}

/// Plays to the end (or [`FRAME_LIMIT`]) without writing frames.
pub fn play(app: &mut App) -> RunResult {
    let opts = HeadlessOptions {
        out_dir: None,
        max_frames: FRAME_LIMIT,
        linger: 0,
        ..HeadlessOptions::default()
    };
    headless::run(app, &opts).expect("run")
}
