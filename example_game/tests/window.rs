//! The windowed game under X11: it opens, takes scripted key presses (W
//! walks, R restarts), draws its HUD over Lantern's frame in the window,
//! survives a resize to 0×0 and back, and ends cleanly on Escape, with no
//! wgpu validation error.
//!
//! An event loop can be created once per process, so this binary has one
//! test. Without `DISPLAY` it starts its own `Xvfb` and runs itself again
//! inside it; without Xvfb it skips with a message, unless `CI` or
//! `LANTERN_REQUIRE_GPU=1` is set, which makes it fail.

use bevy_app::{AppExit, Update};
use bevy_ecs::prelude::*;
use example_game::game::{Controller, GameConfig, GameState, Outcome, Player};
use example_game::window::{self, WindowOptions};
use example_game::{LevelSpec, load_level};
use lantern::window::{Key, WindowControl, WindowInput};
use lantern::{GpuContext, LightingStats, OutputStatus, OutputTarget, ViewportSize};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

const TEST_NAME: &str = "windowed_game_end_to_end";
const SIZE: (u32, u32) = (320, 180);
/// Updates after which the script gives up (a count, not a time).
const MAX_UPDATES: u32 = 2000;

#[test]
fn windowed_game_end_to_end() {
    lantern_tests::xvfb::in_a_display(TEST_NAME, "the windowed game", run_in_window);
}

/// What the script saw, handed out of the app (which `run` consumes).
#[derive(Default)]
struct Seen {
    step: usize,
    failure: Option<String>,
    hud_pixel: Option<[u8; 4]>,
    walked: u32,
    skipped_updates: u32,
}

#[derive(Resource, Clone)]
struct Shared(Arc<Mutex<Seen>>);

#[derive(Resource, Default)]
struct Script {
    step: usize,
    updates: u32,
    since: u32,
    presented: u64,
}

/// The last step: Escape was pressed.
const STEPS: usize = 8;

fn key(control: &mut WindowControl, key: Key, pressed: bool) {
    control.inject.push(WindowInput::Key { key, pressed });
}

#[allow(clippy::too_many_arguments)]
fn script(
    mut s: ResMut<Script>,
    mut control: ResMut<WindowControl>,
    state: Res<GameState>,
    stats: Res<LightingStats>,
    target: Res<OutputTarget>,
    size: Res<ViewportSize>,
    players: Query<&Player>,
    shared: Res<Shared>,
    mut exit: MessageWriter<AppExit>,
) {
    s.updates += 1;
    let mut seen = shared.0.lock().unwrap();
    let presented = stats.surface.presented;
    let waited = s.updates - s.since;
    // The first update of a step (steps advance at the end of an update).
    let first = waited == 1;
    if s.updates > MAX_UPDATES {
        seen.failure
            .get_or_insert(format!("stuck at step {} after {MAX_UPDATES} updates", s.step));
        exit.write(AppExit::error());
        return;
    }
    let player = players.iter().next().copied();
    let next = match s.step {
        // Frames are presented.
        0 => presented >= 3,
        // W held: the player walks.
        1 => {
            if first {
                key(&mut control, Key::W, true);
            }
            state.steps >= 2
        }
        2 => {
            key(&mut control, Key::W, false);
            seen.walked = state.steps;
            true
        }
        // R: back to the start.
        3 => {
            if first {
                key(&mut control, Key::R, true);
                key(&mut control, Key::R, false);
            }
            state.steps == 0 && waited > 3 && player.is_some_and(|p| !p.moving())
        }
        // A 0×0 window: the game goes on, nothing is written or presented.
        4 => {
            if first {
                control.inject.push(WindowInput::Resized { width: 0, height: 0 });
            }
            if !matches!(target.last, OutputStatus::Written { .. }) {
                if seen.skipped_updates == 0 {
                    s.presented = presented;
                }
                seen.skipped_updates += 1;
            }
            // Ten updates in a row drew nothing and presented nothing.
            seen.skipped_updates >= 10 && presented == s.presented
        }
        // Back to full size: frames again, at that size, with the HUD over them.
        5 => {
            if first {
                control.inject.push(WindowInput::Resized {
                    width: SIZE.0,
                    height: SIZE.1,
                });
            }
            let ok = presented >= s.presented + 3 && (size.width, size.height) == SIZE;
            if ok {
                control.capture_next = true;
            }
            ok
        }
        6 => match control.captured.take() {
            Some(frame) => {
                // Inside the DARK bar's empty track (HUD scale 1 at 180 rows).
                let p = frame.image.image.get_pixel(100, 33).0;
                seen.hud_pixel = Some(p);
                let _ = frame.image.save_png(lantern_tests::image_dir().join("game_window.png"));
                true
            }
            None => false,
        },
        // Escape ends the app.
        7 => {
            if first {
                key(&mut control, Key::Escape, true);
            }
            false
        }
        _ => false,
    };
    if next {
        s.step += 1;
        s.since = s.updates;
        seen.step = s.step;
    }
    if s.step == 7 && waited > 1 {
        seen.step = STEPS;
    }
}

fn run_in_window() {
    if lantern_tests::gpu().is_none() {
        return;
    }
    let source = load_level(&LevelSpec::Shipped(1)).expect("level 1");
    let cfg = GameConfig {
        controller: Controller::Keyboard,
        ..GameConfig::default()
    };
    let opts = WindowOptions {
        size: SIZE,
        any_thread: true,
        screenshot: Some((u64::MAX, std::env::temp_dir().join("unused.png"))),
        ..WindowOptions::default()
    };
    let mut app = window::build(&source, cfg, None, &opts).expect("DISPLAY is set: the window opens");
    let ctx = app.world().resource::<GpuContext>().clone();
    let errors = Arc::new(AtomicUsize::new(0));
    let counter = errors.clone();
    ctx.device.on_uncaptured_error(Arc::new(move |e| {
        eprintln!("wgpu error: {e}");
        counter.fetch_add(1, Ordering::SeqCst);
    }));
    let seen = Arc::new(Mutex::new(Seen::default()));
    app.insert_resource(Shared(seen.clone()));
    app.init_resource::<Script>();
    app.add_systems(Update, script.before(example_game::player::move_player));
    let exit = app.run();
    let seen = seen.lock().unwrap();
    if let Some(f) = &seen.failure {
        panic!("script failed at step {}: {f}", seen.step);
    }
    assert_eq!(exit, AppExit::Success, "Escape ends the game with success");
    assert_eq!(seen.step, STEPS, "every step ran");
    assert!(seen.walked >= 2, "W walked the player");
    assert!(seen.skipped_updates >= 10, "the game kept updating at 0×0");
    assert_eq!(errors.load(Ordering::SeqCst), 0, "wgpu validation errors");
    // The HUD's track colour (0.18, 0.18, 0.2) at 95% over the dark scene: sRGB about (46, 46, 50).
    let p = seen.hud_pixel.expect("a frame was captured");
    for (k, want) in [46u8, 46, 50].into_iter().enumerate() {
        assert!(
            p[k].abs_diff(want) <= 6,
            "HUD pixel {p:?} is not the bar track (~[46, 46, 50])"
        );
    }
    let _ = Outcome::Playing;
}
