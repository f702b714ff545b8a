//! `--lights 10000`: the fireflies are culled and assigned like any light,
//! the ranking keeps every path light in view, and the bot still wins.

mod common;

use common::*;
use example_game::LevelSpec;
use example_game::game::{GameConfig, Outcome};
use lantern_tests::require_gpu;

#[test]
fn ten_thousand_fireflies_are_culled_and_assigned_and_the_bot_still_wins() {
    let ctx = require_gpu!();
    let cfg = GameConfig {
        fireflies: 10_000,
        ..GameConfig::default()
    };
    let mut app = app(&LevelSpec::Shipped(1), cfg, None, Some(&ctx));
    let r = play(&mut app);
    let (s, p) = (r.last_stats, r.peaks);
    println!(
        "{:?} after {} frames; last frame {s:?}; peaks {p:?}",
        r.outcome, r.frames
    );
    assert_eq!(r.outcome, Outcome::Won);
    assert!(s.lights_seen > 10_000);
    assert!(s.lights_visible < s.lights_seen / 2, "the frustum culled most of them");
    assert!(
        p.visible > 1024 && p.dropped > 0,
        "over the budget at times: the ranking chose"
    );
    assert!(p.kept > 1000, "about the budget was kept");
    assert!(
        s.cluster_light_pairs > s.lights_kept,
        "kept lights were assigned to clusters"
    );
    assert_eq!(
        r.path_lights.frames_dropping, 0,
        "no path light in view was ever dropped"
    );
}
