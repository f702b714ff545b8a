//! The bot against the shipped levels, drawn on the GPU (lavapipe here):
//! it wins every one within a bounded number of frames, and it loses the
//! same level once the path lights are gone or the light budget is 0.

mod common;

use common::*;
use example_game::LevelSpec;
use example_game::game::{GameConfig, LossReason, Outcome};
use lantern_tests::require_gpu;

#[test]
fn the_bot_wins_every_shipped_level() {
    let ctx = require_gpu!();
    for n in 1..=example_game::SHIPPED_LEVELS {
        let mut app = app(&LevelSpec::Shipped(n), GameConfig::default(), None, Some(&ctx));
        let r = play(&mut app);
        println!(
            "level {n}: {:?} after {} frames, {} steps, {} refills",
            r.outcome, r.frames, r.state.steps, r.state.refills
        );
        assert_eq!(r.outcome, Outcome::Won, "level {n}");
        assert!(r.frames < FRAME_LIMIT);
        assert!(r.state.refills >= 1, "level {n}: the run passes shrines");
        assert!(r.last_stats.draws > 0, "level {n}: frames were drawn");
        assert_eq!(
            r.path_lights.frames_dropping, 0,
            "level {n}: the budget never dropped a path light"
        );
    }
}

#[test]
fn without_the_path_lights_the_bot_is_lost_in_the_dark() {
    let ctx = require_gpu!();
    for n in [1, 3] {
        let cfg = GameConfig {
            path_lights: false,
            ..GameConfig::default()
        };
        let mut app = app(&LevelSpec::Shipped(n), cfg, None, Some(&ctx));
        let r = play(&mut app);
        println!(
            "level {n} without path lights: {:?} after {} frames",
            r.outcome, r.frames
        );
        assert_eq!(r.outcome, Outcome::Lost(LossReason::Dark), "level {n}");
        // The lantern alone shows no neighbour: the bot never dares a step.
        assert_eq!(r.state.steps, 0, "level {n}");
    }
}

#[test]
fn with_a_budget_of_zero_the_bot_is_lost_in_the_dark() {
    let ctx = require_gpu!();
    let mut app = app(&LevelSpec::Shipped(2), GameConfig::default(), Some(0), Some(&ctx));
    let r = play(&mut app);
    assert_eq!(r.outcome, Outcome::Lost(LossReason::Dark));
    assert_eq!(r.state.steps, 0);
    assert_eq!(
        r.last_stats.lights_kept, 1,
        "only the moon (directional lights are outside the budget)"
    );
    assert!(r.last_stats.lights_dropped > 0);
}
