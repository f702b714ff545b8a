//! The player: stepping from tile to tile, the lantern and its fuel, the
//! camera that follows, and the judge that decides from the light probe.

use crate::game::*;
use crate::level::{SAFE_LEVEL, Tile, tile_center};
use crate::probe;
use bevy_ecs::prelude::*;
use glam::{IVec2, Vec3};
use lantern::PackedLights;
use lantern::prelude::*;

/// Seconds of fuel over which the lantern fades out before it dies.
pub const FADE: f32 = 3.0;
/// Where the camera sits relative to the player, and where it looks.
pub const CAMERA_OFFSET: Vec3 = Vec3::new(0.0, 6.0, 4.6);
/// The point the camera looks at, relative to the player.
pub const CAMERA_LOOK: Vec3 = Vec3::new(0.0, 0.0, -2.4);
/// How fast the camera catches up (1/s).
pub const CAMERA_STIFFNESS: f32 = 5.0;

/// R: back to the start, full fuel, the clock at zero (the lights replay from the beginning).
#[allow(clippy::too_many_arguments)]
pub fn restart(
    mut request: ResMut<RestartRequest>,
    level: Res<CurrentLevel>,
    mut clock: ResMut<GameClock>,
    mut state: ResMut<GameState>,
    mut bot: ResMut<BotMemory>,
    mut intent: ResMut<MoveIntent>,
    mut players: Query<(&mut Player, &mut Transform)>,
    mut cameras: Query<&mut Transform, (With<FollowCamera>, Without<Player>)>,
) {
    if !std::mem::take(&mut request.0) {
        return;
    }
    *clock = GameClock::default();
    *state = GameState::new(&level.0.params);
    *bot = BotMemory::default();
    intent.0 = None;
    for (mut p, mut t) in &mut players {
        *p = Player::at(level.0.start);
        t.translation = tile_center(level.0.start);
        for mut c in &mut cameras {
            *c = camera_pose(t.translation);
        }
    }
}

/// The camera's resting pose for a player at `p`.
pub fn camera_pose(p: Vec3) -> Transform {
    Transform::from_translation(p + CAMERA_OFFSET).looking_at(p + CAMERA_LOOK, Vec3::Y)
}

/// Starts the step the controller asked for, and advances the one under way.
pub fn move_player(
    mut intent: ResMut<MoveIntent>,
    mut state: ResMut<GameState>,
    mut players: Query<(&mut Player, &mut Transform)>,
) {
    for (mut p, mut t) in &mut players {
        // The intent waits while a step is under way (a key tapped mid-step is the next step).
        let ready = !p.moving() && state.outcome == Outcome::Playing;
        if ready && let Some(dir) = intent.0.take().filter(|d| d.abs().element_sum() == 1) {
            p.from = p.tile;
            p.tile += dir;
            p.step = 0.0;
            state.steps += 1;
        }
        if p.moving() {
            p.step = (p.step + DT / STEP_TIME).min(1.0);
            p.arrived = !p.moving();
        }
        let s = p.step * p.step * (3.0 - 2.0 * p.step);
        let hop = 0.12 * (std::f32::consts::PI * p.step).sin();
        t.translation = tile_center(p.from).lerp(tile_center(p.tile), s) + Vec3::Y * hop;
    }
}

/// The lantern burns while the game is on; it fades over the last [`FADE`] seconds.
pub fn burn_lantern(
    clock: Res<GameClock>,
    mut state: ResMut<GameState>,
    mut lanterns: Query<(&Lantern, &mut PointLight)>,
) {
    if state.outcome == Outcome::Playing {
        state.fuel = (state.fuel - DT).max(0.0);
    }
    let glow = (state.fuel / FADE).clamp(0.0, 1.0);
    let flicker = 1.0 + 0.05 * crate::rng::noise1(0x1A47E5, clock.time * 9.0);
    for (l, mut light) in &mut lanterns {
        let c = l.color * glow * flicker;
        light.diffuse = c;
        light.specular = c;
    }
}

/// The camera eases towards its pose behind and above the player.
pub fn follow_camera(
    players: Query<&Transform, With<Player>>,
    mut cameras: Query<&mut Transform, (With<FollowCamera>, Without<Player>)>,
) {
    let Some(p) = players.iter().next() else { return };
    let ground = p.translation * Vec3::new(1.0, 0.0, 1.0);
    let k = 1.0 - (-CAMERA_STIFFNESS * DT).exp();
    for mut c in &mut cameras {
        let want = camera_pose(ground);
        c.translation = c.translation.lerp(want.translation, k);
        c.rotation = want.rotation;
    }
}

/// The light level on the floor under world point `p`, from the probe.
pub fn floor_light(packed: &PackedLights, p: Vec3) -> f32 {
    probe::light_level(packed, p * Vec3::new(1.0, 0.0, 1.0), Vec3::Y)
}

/// After Pack: reads the light at the player from exactly the lights about
/// to be drawn, and decides the game.
pub fn judge(
    packed: Res<PackedLights>,
    level: Res<CurrentLevel>,
    clock: Res<GameClock>,
    mut state: ResMut<GameState>,
    mut players: Query<(&mut Player, &Transform)>,
) {
    let Some((mut p, t)) = players.iter_mut().next() else {
        return;
    };
    state.light_level = floor_light(&packed, t.translation);
    if state.outcome != Outcome::Playing {
        p.arrived = false;
        return;
    }
    if state.light_level >= SAFE_LEVEL {
        state.dark_time = 0.0;
    } else {
        state.dark_time += DT;
    }
    let mut outcome = Outcome::Playing;
    if std::mem::take(&mut p.arrived) {
        outcome = arrive(&level, &mut state, p.tile);
    }
    if outcome == Outcome::Playing && state.dark_time > level.0.params.dark_grace {
        outcome = Outcome::Lost(LossReason::Dark);
    }
    if outcome != Outcome::Playing {
        state.outcome = outcome;
        state.end_frame = Some(clock.frame);
    }
}

fn arrive(level: &CurrentLevel, state: &mut GameState, tile: IVec2) -> Outcome {
    if !level.0.grid.contains(tile) {
        return Outcome::Lost(LossReason::Void);
    }
    match level.0.grid.get(tile) {
        Tile::Hazard(h) => Outcome::Lost(LossReason::Hazard(h)),
        Tile::Exit => Outcome::Won,
        Tile::Shrine => {
            state.fuel = level.0.params.fuel_max;
            state.refills += 1;
            Outcome::Playing
        }
        Tile::Floor => Outcome::Playing,
    }
}
