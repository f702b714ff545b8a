//! The rules, on the CPU (Lantern's lighting systems run without a
//! renderer, and the probe reads the same packed lights): hazards kill,
//! shrines refill, the chain lamp hangs in the hierarchy, runs are
//! deterministic, and a glTF level is read from its node names.

mod common;

use bevy_ecs::prelude::*;
use common::*;
use example_game::LevelSpec;
use example_game::game::*;
use example_game::level::{self, DIRECTIONS, Hazard, Spot, Tile};
use glam::IVec2;
use lantern::prelude::*;

fn player(app: &mut bevy_app::App) -> Player {
    let w = app.world_mut();
    *w.query::<&Player>().single(w).expect("one player")
}

#[test]
fn a_step_onto_a_hazard_loses_and_a_shrine_refills() {
    let spec = LevelSpec::Shipped(1);
    let mut app = app(
        &spec,
        GameConfig {
            controller: Controller::Keyboard,
            ..GameConfig::default()
        },
        None,
        None,
    );
    app.update();
    let start = player(&mut app).tile;
    let level = app.world().resource::<CurrentLevel>().0.clone();
    let hazard = DIRECTIONS
        .into_iter()
        .find(|d| !level.grid.get(start + *d).is_safe())
        .expect("a hazard next to the start");
    app.world_mut().resource_mut::<MoveIntent>().0 = Some(hazard);
    for _ in 0..20 {
        app.update();
    }
    let state = *app.world().resource::<GameState>();
    assert!(
        matches!(state.outcome, Outcome::Lost(LossReason::Hazard(_))),
        "{state:?}"
    );

    // Walk the path by hand to the first shrine: the fuel comes back.
    app.world_mut().resource_mut::<RestartRequest>().0 = true;
    app.update();
    let shrine = level
        .path
        .iter()
        .position(|t| level.grid.get(*t) == Tile::Shrine)
        .expect("a shrine");
    for w in level.path[..=shrine].windows(2) {
        app.world_mut().resource_mut::<MoveIntent>().0 = Some(w[1] - w[0]);
        for _ in 0..13 {
            app.update();
        }
    }
    let state = *app.world().resource::<GameState>();
    assert_eq!(state.outcome, Outcome::Playing, "{state:?}");
    assert_eq!(state.refills, 1);
    assert!(state.fuel > level.params.fuel_max - 0.1);
}

#[test]
fn the_chain_lamp_is_a_child_of_the_chain_and_swings_with_it() {
    let mut app = app(&LevelSpec::Shipped(1), GameConfig::default(), None, None);
    for _ in 0..37 {
        app.update();
    }
    let time = app.world().resource::<GameClock>().time;
    let w = app.world_mut();
    let mut q = w.query::<(&Rig, &Children)>();
    let (spot, children) = q
        .iter(w)
        .find(|(r, _)| matches!(r.0, Spot::Chain(_)))
        .map(|(r, c)| (r.0, c.to_vec()))
        .expect("a chain");
    let lamp = children
        .iter()
        .copied()
        .find(|e| w.get::<SpotLight>(*e).is_some())
        .expect("the lamp is a child of the chain");
    let g = w.get::<GlobalTransform>(lamp).expect("propagated");
    let want = spot.lamp_world(time);
    assert!(
        g.translation().distance(want.translation) < 1e-4,
        "{} vs {}",
        g.translation(),
        want.translation
    );
    let Spot::Chain(c) = spot else { unreachable!() };
    assert!(c.angle(time).abs() > 0.01, "it is swinging at t = {time}");
}

#[test]
fn a_run_is_the_same_every_time() {
    let run = || {
        let mut app = app(
            &LevelSpec::Seed {
                seed: 99,
                difficulty: 2,
            },
            GameConfig::default(),
            None,
            None,
        );
        let r = play(&mut app);
        (
            r.outcome,
            r.frames,
            r.state.steps,
            r.state.fuel.to_bits(),
            player(&mut app).tile,
        )
    };
    let a = run();
    assert_eq!(a.0, Outcome::Won, "{a:?}");
    assert_eq!(a, run());
}

#[test]
fn the_crypt_is_read_from_its_node_names() {
    let source = example_game::load_level(&LevelSpec::Shipped(3)).expect("the shipped glTF level");
    let l = source.level();
    assert_eq!(l.params.difficulty, 3);
    assert_eq!(l.grid.get(l.exit), Tile::Exit);
    assert!(l.grid.get(l.start).is_safe());
    let count = |t: Tile| l.grid.iter().filter(|(_, x)| *x == t).count();
    assert_eq!(count(Tile::Shrine), 4);
    for h in [Hazard::Pit, Hazard::Water, Hazard::Spikes] {
        assert!(count(Tile::Hazard(h)) > 10, "{h:?}");
    }
    let kinds: Vec<&str> = l
        .spots
        .iter()
        .map(|s| match s {
            Spot::Lighthouse(_) => "lighthouse",
            Spot::Guard(_) => "guard",
            Spot::Chain(_) => "chain",
        })
        .collect();
    assert_eq!(kinds, ["chain", "lighthouse", "guard", "chain"]);
    // Safe tiles form one walk from start to exit.
    let safe: Vec<IVec2> = l.grid.iter().filter(|(_, t)| t.is_safe()).map(|(p, _)| p).collect();
    for t in &safe {
        let n = DIRECTIONS.iter().filter(|d| l.grid.get(*t + **d).is_safe()).count();
        let ends = *t == l.start || *t == l.exit;
        assert_eq!(n, if ends { 1 } else { 2 }, "tile {t}");
    }
    let _ = level::SAFE_LEVEL;
}
