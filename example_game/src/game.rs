//! The game's components, resources and the [`GamePlugin`] that orders its
//! systems around Lantern's.
//!
//! # One update
//! Game time advances exactly [`DT`] = 1/60 s per `App::update()`, whatever
//! the wall clock does, so a headless run gives the same frames on any
//! machine. In `Update`, chained: the clock ticks; torches flicker and sway,
//! the spot rigs move, fireflies drift ([`crate::lights`]); the bot or the
//! keyboard picks a step, reading the lights as they were drawn last frame,
//! i.e. what is on screen ([`crate::bot`]); the player moves, the lantern
//! burns, the moon dims with progress, the camera follows
//! ([`crate::player`]). In `PostUpdate`, after Lantern's `Pack` (this
//! frame's lights, exactly those about to be drawn), the judge reads the
//! light level at the player from the probe and decides: safe, in the dark
//! too long, fallen into a hazard, refilled at a shrine, or out.

use crate::level::{Hazard, Level, Params};
use bevy_app::{App, Plugin, PostUpdate, Update};
use bevy_ecs::prelude::*;
use glam::{IVec2, Vec3};
use lantern::LanternSystems;
use std::collections::HashSet;

/// Seconds of game time per update.
pub const DT: f32 = 1.0 / 60.0;
/// Seconds a step from one tile to the next takes.
pub const STEP_TIME: f32 = 0.2;

/// Frame counter and game time (`frame · DT`).
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct GameClock {
    /// Updates since the (re)start.
    pub frame: u64,
    /// Seconds of game time.
    pub time: f32,
}

/// The level being played.
#[derive(Resource, Clone, Debug)]
pub struct CurrentLevel(pub Level);

/// Who moves the player.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Controller {
    /// The bot ([`crate::bot`]).
    #[default]
    Bot,
    /// The keyboard (windowed play).
    Keyboard,
}

/// How the game was set up.
#[derive(Resource, Clone, Debug, PartialEq)]
pub struct GameConfig {
    /// Who moves.
    pub controller: Controller,
    /// Decorative fireflies to add (`--lights N`).
    pub fireflies: usize,
    /// Keep the path lights (torches, shrine and exit lights, spots). `false` is for showing that they matter.
    pub path_lights: bool,
    /// Seed of the fireflies' placement and motion.
    pub seed: u64,
}

impl Default for GameConfig {
    fn default() -> Self {
        Self {
            controller: Controller::Bot,
            fireflies: 0,
            path_lights: true,
            seed: 1,
        }
    }
}

/// Why the player lost.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LossReason {
    /// Stepped onto a hazard.
    Hazard(Hazard),
    /// Walked off the level.
    Void,
    /// Stayed below the safe light level for longer than the grace.
    Dark,
}

/// How the game stands.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Outcome {
    /// Still going.
    #[default]
    Playing,
    /// Reached the exit.
    Won,
    /// Lost.
    Lost(LossReason),
}

impl Outcome {
    /// A line for the HUD and the report.
    pub fn describe(&self) -> &'static str {
        match self {
            Outcome::Playing => "playing",
            Outcome::Won => "won: reached the exit",
            Outcome::Lost(LossReason::Hazard(Hazard::Pit)) => "lost: fell into a pit",
            Outcome::Lost(LossReason::Hazard(Hazard::Water)) => "lost: drowned",
            Outcome::Lost(LossReason::Hazard(Hazard::Spikes)) => "lost: walked onto spikes",
            Outcome::Lost(LossReason::Void) => "lost: walked off the edge",
            Outcome::Lost(LossReason::Dark) => "lost: swallowed by the dark",
        }
    }
}

/// The player's state of play.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct GameState {
    /// Win, loss, or still playing.
    pub outcome: Outcome,
    /// The frame the outcome was decided.
    pub end_frame: Option<u64>,
    /// Lantern fuel left, seconds.
    pub fuel: f32,
    /// Light level at the player this frame (from the probe).
    pub light_level: f32,
    /// Seconds spent below the safe level in a row.
    pub dark_time: f32,
    /// Steps taken.
    pub steps: u32,
    /// Shrines visited (refills).
    pub refills: u32,
}

impl GameState {
    /// The state at the start of a level.
    pub fn new(params: &Params) -> Self {
        Self {
            outcome: Outcome::Playing,
            end_frame: None,
            fuel: params.fuel_max,
            light_level: 0.0,
            dark_time: 0.0,
            steps: 0,
            refills: 0,
        }
    }
}

/// The step the controller asks for this update (a unit grid direction).
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MoveIntent(pub Option<IVec2>);

/// The player: on `tile`, or moving to it from `from`.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Player {
    /// The tile the player stands on or is stepping onto.
    pub tile: IVec2,
    /// The tile the step started from.
    pub from: IVec2,
    /// Progress of the step, 0 to 1 (1: standing).
    pub step: f32,
    /// The step ended this update (the judge looks at the tile, then clears it).
    pub arrived: bool,
}

impl Player {
    /// Standing on `tile`.
    pub fn at(tile: IVec2) -> Self {
        Self {
            tile,
            from: tile,
            step: 1.0,
            arrived: false,
        }
    }

    /// Whether a step is under way.
    pub fn moving(&self) -> bool {
        self.step < 1.0
    }
}

/// The player's lantern: a point light, child of the player.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Lantern {
    /// Colour with a full tank.
    pub color: Vec3,
}

/// A light whose colour flickers around `color` ([`crate::level::flicker`]).
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Flicker {
    /// Colour at rest.
    pub color: Vec3,
    /// Noise key.
    pub key: u64,
}

/// An entity that sways around `rest` ([`crate::level::sway`]).
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Sway {
    /// Rest translation.
    pub rest: Vec3,
    /// Noise key.
    pub key: u64,
}

/// An animated spot rig (lighthouse head, guard, chain): its transform is `Spot::rig(time)`.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Rig(pub crate::level::Spot);

/// A light that is part of the level's path lighting (counted in the budget report).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PathLight;

/// The moon (its colour follows the level's mood).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Moon;

/// The camera that follows the player.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FollowCamera;

/// How many path lights Lantern saw in view and kept, this frame and over the run.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PathLightReport {
    /// Path lights in view this frame (after frustum culling, before the budget).
    pub visible: usize,
    /// Path lights packed this frame.
    pub kept: usize,
    /// Frames in which the budget dropped a path light in view.
    pub frames_dropping: u64,
    /// Most path lights dropped in one frame.
    pub max_dropped: usize,
}

/// The bot's memory: the tiles it has stood on.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct BotMemory {
    /// Tiles visited.
    pub visited: HashSet<IVec2>,
    /// Updates spent waiting for light since the last step.
    pub waiting: u32,
}

/// A request to start the level over (R); handled at the start of the next update.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RestartRequest(pub bool);

/// The game's systems. Expects `LanternPlugin`, a [`CurrentLevel`] and a
/// [`GameConfig`]; [`crate::scene::spawn_level`] spawns the rest.
pub struct GamePlugin;

impl Plugin for GamePlugin {
    fn build(&self, app: &mut App) {
        use crate::{bot, lights, player};
        app.init_resource::<GameClock>()
            .init_resource::<MoveIntent>()
            .init_resource::<BotMemory>()
            .init_resource::<PathLightReport>()
            .init_resource::<RestartRequest>()
            .add_systems(
                Update,
                (
                    player::restart,
                    tick,
                    lights::flicker_torches,
                    lights::sway_torches,
                    lights::move_rigs,
                    lights::drift_fireflies,
                    bot::decide.run_if(controlled_by(Controller::Bot)),
                    player::move_player,
                    player::burn_lantern,
                    lights::set_mood,
                    player::follow_camera,
                )
                    .chain(),
            )
            .add_systems(
                PostUpdate,
                (
                    lights::count_visible_path_lights
                        .after(LanternSystems::Cull)
                        .before(LanternSystems::Rank),
                    (lights::count_kept_path_lights, player::judge)
                        .chain()
                        .after(LanternSystems::Pack)
                        .before(LanternSystems::Render),
                ),
            );
    }
}

/// Run condition: the config names this controller.
pub fn controlled_by(c: Controller) -> impl Fn(Res<GameConfig>) -> bool + Clone {
    move |cfg: Res<GameConfig>| cfg.controller == c
}

fn tick(mut clock: ResMut<GameClock>) {
    clock.frame += 1;
    clock.time = clock.frame as f32 * DT;
}
