//! What decides the game is what is on screen: at floor points in view next
//! to the player, the probe's colour for the floor's material and the
//! normal there equals the pixel the GPU shaded (per-pixel mode, read back
//! with the position and normal AOVs) within 1e-3 relative; and the light
//! level the judge used is the probe's irradiance at the player.

mod common;

use bevy_app::App;
use common::*;
use example_game::LevelSpec;
use example_game::game::{GameConfig, GameState, Player};
use example_game::probe;
use glam::{DVec3, Vec3};
use lantern::prelude::*;
use lantern::{DrawList, PackedLights};
use lantern_tests::require_gpu;

fn check_frame(app: &mut App, label: &str) -> usize {
    app.update();
    let image = app
        .world()
        .resource::<LanternRenderer>()
        .renderer
        .read_back()
        .expect("readback");
    let world = app.world_mut();
    let player = world
        .query::<(&Player, &Transform)>()
        .single(world)
        .expect("player")
        .1
        .translation;
    let world = app.world();
    let packed = world.resource::<PackedLights>();
    let origin = packed.view.as_ref().expect("camera").origin;
    let draws = world.resource::<DrawList>();
    let (mut n, mut worst) = (0, 0.0f32);
    for (i, pos) in image.position.iter().enumerate() {
        if pos[3] < 0.5 {
            continue;
        }
        let p = origin + DVec3::new(pos[0] as f64, pos[1] as f64, pos[2] as f64);
        let normal = Vec3::new(image.normal[i][0], image.normal[i][1], image.normal[i][2]);
        // The floor: the tops of the slabs (y = 0, facing up) within a tile and a half of the player.
        let flat = (p.as_vec3() - player) * Vec3::new(1.0, 0.0, 1.0);
        if p.y.abs() > 1e-3 || normal.y < 0.999 || flat.length() > 1.5 {
            continue;
        }
        let entity = draws.entities[pos[3] as usize - 1];
        let material = world.get::<PhongMaterial>(entity).expect("material");
        let want = probe::color(packed, p, normal, material);
        let got = Vec3::new(image.color[i][0], image.color[i][1], image.color[i][2]);
        for k in 0..3 {
            let rel = (got[k] - want[k]).abs() / want[k].abs().max(1e-4);
            worst = worst.max(rel);
            assert!(
                rel <= 1e-3,
                "{label}: pixel {i} channel {k}: GPU {} probe {} ({rel:.2e})",
                got[k],
                want[k]
            );
        }
        n += 1;
    }
    println!("{label}: {n} floor pixels next to the player, worst relative difference {worst:.2e}");
    let state = *world.resource::<GameState>();
    let e = probe::irradiance(packed, (player * Vec3::new(1.0, 0.0, 1.0)).as_dvec3(), Vec3::Y);
    let level = e.dot(Vec3::new(0.2126, 0.7152, 0.0722));
    assert!(
        (state.light_level - level).abs() <= 1e-6 * level.max(1.0),
        "{label}: judge {} probe {level}",
        state.light_level
    );
    n
}

#[test]
fn the_probe_equals_the_gpu_pixels_next_to_the_player() {
    let ctx = require_gpu!();
    for spec in [LevelSpec::Shipped(1), LevelSpec::Shipped(3)] {
        let source = example_game::load_level(&spec).expect("level");
        let mut app = App::new();
        app.insert_resource(ctx.clone());
        app.add_plugins(LanternPlugin::headless(W, H).with_aov());
        example_game::configure(&mut app, &source, GameConfig::default(), None);
        // Standing at the start, then walking, then somewhere along the level.
        let mut total = 0;
        for (k, frames) in [1, 20, 300].into_iter().enumerate() {
            for _ in 1..frames {
                app.update();
            }
            total += check_frame(&mut app, &format!("{spec:?} check {k}"));
        }
        assert!(total > 300, "{spec:?}: enough floor pixels were compared ({total})");
    }
}
