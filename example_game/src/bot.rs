//! The bot: it sees only what the light shows.
//!
//! Standing on a tile, it asks the probe for the light level at the centre
//! of each of the four neighbours, as they were drawn last frame (what is on
//! screen now). A neighbour at or above [`SAFE_LEVEL`] is *seen*, and then
//! it is known whether it is floor or a hazard; a darker one is unknown and
//! never stepped on. Of the seen, safe tiles it has not stood on yet, it takes
//! the brightest (the exit first, if it is seen). With none, it waits: a
//! moving spot will come by, or the lantern will run out.

use crate::game::*;
use crate::level::{DIRECTIONS, SAFE_LEVEL, tile_center};
use crate::player::floor_light;
use bevy_ecs::prelude::*;
use glam::IVec2;
use lantern::PackedLights;

/// What the bot knows about a neighbour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Seen {
    /// Direction from the player.
    pub dir: IVec2,
    /// Its light level.
    pub level: f32,
}

/// The step the bot takes from `tile`, if any: the brightest seen, safe, unvisited neighbour.
pub fn choose(packed: &PackedLights, level: &crate::level::Level, memory: &BotMemory, tile: IVec2) -> Option<Seen> {
    let mut best: Option<(f32, Seen)> = None;
    for dir in DIRECTIONS {
        let n = tile + dir;
        let light = floor_light(packed, tile_center(n));
        if light < SAFE_LEVEL || !level.grid.contains(n) || !level.grid.get(n).is_safe() {
            continue;
        }
        if memory.visited.contains(&n) {
            continue;
        }
        let score = light
            + if level.grid.get(n) == crate::level::Tile::Exit {
                1e6
            } else {
                0.0
            };
        if best.is_none_or(|(s, _)| score > s) {
            best = Some((score, Seen { dir, level: light }));
        }
    }
    best.map(|(_, s)| s)
}

/// Picks the next step when the player stands still.
pub fn decide(
    packed: Res<PackedLights>,
    level: Res<CurrentLevel>,
    state: Res<GameState>,
    players: Query<&Player>,
    mut memory: ResMut<BotMemory>,
    mut intent: ResMut<MoveIntent>,
) {
    let Some(p) = players.iter().next() else { return };
    if p.moving() || state.outcome != Outcome::Playing {
        return;
    }
    memory.visited.insert(p.tile);
    match choose(&packed, &level.0, &memory, p.tile) {
        Some(step) => {
            intent.0 = Some(step.dir);
            memory.waiting = 0;
        }
        None => memory.waiting += 1,
    }
}
