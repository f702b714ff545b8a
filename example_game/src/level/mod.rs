//! Levels: a grid of tiles (a safe path through hazards), the lights that
//! reveal it, and the knobs that make one level harder than another.
//!
//! A level comes from a seed ([`generate()`]) or from a glTF file
//! ([`gltf::from_scene`]); either way the game sees the same [`Level`]. Tile
//! `(col, row)` is centred at world `(col, 0, −row)`: the path runs from the
//! start towards −Z, the way the camera looks. Everything off the path is a
//! hazard, and nothing in a level tells the player which tile is which
//! except light: a tile counts as *seen* when the light probe says its light
//! level is at least [`SAFE_LEVEL`].
//!
//! The animated lights are described here as data ([`Torch`], [`Spot`]) with
//! their motion as pure functions of game time, so the generator can check a
//! level before anyone plays it ([`verify`]) with exactly the poses the
//! animation systems will give the entities.

pub mod generate;
pub mod gltf;
pub mod verify;

pub use generate::generate;

use glam::{IVec2, Quat, Vec3};
use lantern::Transform;
use std::f32::consts::TAU;

/// Edge of a tile in world units.
pub const TILE: f32 = 1.0;
/// The light level (luminance of the irradiance on a white Lambertian floor)
/// at or above which a tile is seen, and the player standing on it is safe.
pub const SAFE_LEVEL: f32 = 0.12;
/// Torch flicker: the light's colour is scaled by a factor in `1 ± FLICKER`.
pub const FLICKER: f32 = 0.2;
/// Torch sway: the flame moves up to this far from its rest position.
pub const SWAY: f32 = 0.06;

/// What kills the player.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Hazard {
    /// A hole.
    Pit,
    /// Deep water.
    Water,
    /// A bed of spikes.
    Spikes,
}

/// One tile of the grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Tile {
    /// Solid floor: safe.
    Floor,
    /// A shrine: safe, and it refills the lantern.
    Shrine,
    /// The way out: reaching it wins.
    Exit,
    /// A hazard: stepping onto it loses.
    Hazard(Hazard),
}

impl Tile {
    /// Whether standing here is allowed.
    pub fn is_safe(self) -> bool {
        !matches!(self, Tile::Hazard(_))
    }
}

/// The tiles, row-major; outside the grid is a bottomless pit.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// Columns.
    pub width: i32,
    /// Rows.
    pub rows: i32,
    tiles: Vec<Tile>,
}

impl Grid {
    /// A grid filled with `tile`.
    pub fn new(width: i32, rows: i32, tile: Tile) -> Self {
        let (width, rows) = (width.max(1), rows.max(1));
        Self {
            width,
            rows,
            tiles: vec![tile; (width * rows) as usize],
        }
    }

    /// Whether `t` is on the grid.
    pub fn contains(&self, t: IVec2) -> bool {
        t.x >= 0 && t.y >= 0 && t.x < self.width && t.y < self.rows
    }

    /// The tile at `t` (a pit off the grid).
    pub fn get(&self, t: IVec2) -> Tile {
        if self.contains(t) {
            self.tiles[(t.y * self.width + t.x) as usize]
        } else {
            Tile::Hazard(Hazard::Pit)
        }
    }

    /// Sets the tile at `t`; ignored off the grid.
    pub fn set(&mut self, t: IVec2, tile: Tile) {
        if self.contains(t) {
            self.tiles[(t.y * self.width + t.x) as usize] = tile;
        }
    }

    /// Every cell with its tile, row by row.
    pub fn iter(&self) -> impl Iterator<Item = (IVec2, Tile)> + '_ {
        self.tiles
            .iter()
            .enumerate()
            .map(|(i, &t)| (IVec2::new(i as i32 % self.width, i as i32 / self.width), t))
    }
}

/// World position of the centre of tile `t`, on the floor (y = 0).
pub fn tile_center(t: IVec2) -> Vec3 {
    Vec3::new(t.x as f32 * TILE, 0.0, -(t.y as f32) * TILE)
}

/// The tile under world point `p`.
pub fn tile_of(p: Vec3) -> IVec2 {
    IVec2::new((p.x / TILE).round() as i32, (-p.z / TILE).round() as i32)
}

/// The four grid directions: forward (towards the exit, −Z), back, left, right.
pub const DIRECTIONS: [IVec2; 4] = [IVec2::new(0, 1), IVec2::new(0, -1), IVec2::new(-1, 0), IVec2::new(1, 0)];

/// How hard a level is, beyond its layout.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// 1 (gentle) to 3 (hard).
    pub difficulty: u32,
    /// Lantern fuel, in seconds of burning, when full.
    pub fuel_max: f32,
    /// Seconds the player survives below [`SAFE_LEVEL`].
    pub dark_grace: f32,
    /// Ambient light at the start and at the exit (grey, linear).
    pub ambient: (f32, f32),
    /// Moonlight at the start and at the exit (luminance-ish scale of a cold blue).
    pub moon: (f32, f32),
}

impl Params {
    /// The knobs for difficulty 1, 2 or 3 (clamped).
    pub fn for_difficulty(difficulty: u32) -> Self {
        let d = difficulty.clamp(1, 3);
        let k = (d - 1) as f32;
        Self {
            difficulty: d,
            fuel_max: 24.0 - 5.0 * k,
            dark_grace: 2.0 - 0.4 * k,
            ambient: (0.006 - 0.001 * k, 0.002 - 0.0005 * k),
            moon: (0.014 - 0.002 * k, 0.005 - 0.001 * k),
        }
    }

    /// Ambient and moon at fraction `progress` (0 at the start, 1 at the exit): the level gets darker as it goes.
    pub fn mood(&self, progress: f32) -> (f32, f32) {
        let t = progress.clamp(0.0, 1.0);
        let lerp = |(a, b): (f32, f32)| a + (b - a) * t;
        (lerp(self.ambient), lerp(self.moon))
    }
}

/// What a point light along the path is, which sets its look and motion.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TorchKind {
    /// A torch on a pole: flickers and sways.
    Torch,
    /// A low lamp post lighting one tile: flickers and sways a little.
    Post,
    /// The soft blue light of a shrine: steady.
    Shrine,
    /// The green light over the exit: steady.
    Exit,
}

/// A point light at a fixed rest position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Torch {
    /// What it is.
    pub kind: TorchKind,
    /// Rest position of the light.
    pub position: Vec3,
    /// Linear colour at rest (diffuse and specular).
    pub color: Vec3,
    /// Range.
    pub range: f32,
    /// Noise key of its flicker and sway.
    pub key: u64,
}

impl Torch {
    /// Whether it flickers and sways.
    pub fn animated(&self) -> bool {
        matches!(self.kind, TorchKind::Torch | TorchKind::Post)
    }
}

/// The flicker factor of light `key` at time `t`, in `1 ± FLICKER`.
pub fn flicker(key: u64, t: f32) -> f32 {
    let n = 0.65 * crate::rng::noise1(key, t * 7.0) + 0.35 * crate::rng::noise1(key ^ 0xF11C, t * 17.0);
    1.0 + FLICKER * n
}

/// The sway offset of light `key` at time `t`, at most [`SWAY`] long.
pub fn sway(key: u64, t: f32) -> Vec3 {
    let a = crate::rng::noise1(key ^ 0x5A, t * 1.3) * std::f32::consts::PI;
    let r = SWAY * (0.5 + 0.5 * crate::rng::noise1(key ^ 0x5B, t * 2.1)).clamp(0.0, 1.0);
    Vec3::new(a.cos() * r, 0.0, a.sin() * r)
}

/// A sweeping lighthouse beam: a head on a tower that turns about +Y.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lighthouse {
    /// Where the tower stands (floor).
    pub base: Vec3,
    /// Height of the head.
    pub height: f32,
    /// Horizontal distance from the tower at which the beam's axis meets the floor.
    pub reach: f32,
    /// Turning speed in rad/s (the sign picks the direction).
    pub speed: f32,
    /// Yaw at t = 0.
    pub phase: f32,
}

/// A guard walking to and fro, holding a lamp aimed across the path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Guard {
    /// One end of the walk (feet).
    pub from: Vec3,
    /// The other end.
    pub to: Vec3,
    /// Walking speed, units per second.
    pub speed: f32,
    /// The floor point the lamp aims at, relative to the feet.
    pub aim: Vec3,
}

/// A lamp swinging on a chain: the chain turns about +X at its anchor and
/// the lamp hangs at its end, shining along it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chain {
    /// The pivot.
    pub anchor: Vec3,
    /// Chain length.
    pub length: f32,
    /// Swing amplitude in radians.
    pub amplitude: f32,
    /// Swing period in seconds.
    pub period: f32,
    /// Phase at t = 0, radians.
    pub phase: f32,
}

/// A moving spot light and its rig.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Spot {
    /// A lighthouse.
    Lighthouse(Lighthouse),
    /// A patrolling guard.
    Guard(Guard),
    /// A lamp on a chain.
    Chain(Chain),
}

/// The look of a spot light: colour, cone and range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpotLook {
    /// Linear colour.
    pub color: Vec3,
    /// Inner half-angle.
    pub inner: f32,
    /// Outer half-angle.
    pub outer: f32,
    /// Range.
    pub range: f32,
}

impl Spot {
    /// The animated parent's transform at time `t` (the head, the guard, the chain).
    pub fn rig(&self, t: f32) -> Transform {
        match *self {
            Spot::Lighthouse(l) => Transform::from_translation(l.base + Vec3::Y * l.height)
                .with_rotation(Quat::from_rotation_y(l.phase + l.speed * t)),
            Spot::Guard(g) => Transform::from_translation(g.position(t)),
            Spot::Chain(c) => Transform::from_translation(c.anchor).with_rotation(Quat::from_rotation_x(c.angle(t))),
        }
    }

    /// The lamp's transform relative to the rig (a spot shines down its local −Z).
    pub fn lamp_local(&self) -> Transform {
        match *self {
            Spot::Lighthouse(l) => Transform::IDENTITY.looking_to(Vec3::new(0.0, -l.height, -l.reach), Vec3::Y),
            Spot::Guard(g) => {
                let hand = Vec3::new(0.0, GUARD_LAMP_HEIGHT, 0.0);
                Transform::from_translation(hand).looking_to(g.aim - hand, Vec3::Y)
            }
            Spot::Chain(c) => Transform::from_xyz(0.0, -c.length, 0.0)
                .with_rotation(Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2)),
        }
    }

    /// The lamp's world transform at `t`, as propagation will compute it.
    pub fn lamp_world(&self, t: f32) -> Transform {
        self.rig(t).mul_transform(self.lamp_local())
    }

    /// Its light.
    pub fn look(&self) -> SpotLook {
        match self {
            Spot::Lighthouse(_) => SpotLook {
                color: Vec3::new(0.95, 0.95, 1.0) * 17.0,
                inner: 0.14,
                outer: 0.3,
                range: 10.0,
            },
            Spot::Guard(_) => SpotLook {
                color: Vec3::new(1.0, 0.85, 0.55) * 3.6,
                inner: 0.2,
                outer: 0.42,
                range: 4.5,
            },
            Spot::Chain(_) => SpotLook {
                color: Vec3::new(1.0, 0.75, 0.4) * 2.6,
                inner: 0.2,
                outer: 0.4,
                range: 4.5,
            },
        }
    }

    /// How long until its motion repeats.
    pub fn period(&self) -> f32 {
        match *self {
            Spot::Lighthouse(l) => TAU / l.speed.abs().max(1e-3),
            Spot::Guard(g) => 2.0 * g.from.distance(g.to) / g.speed.max(1e-3) + 2.0 * GUARD_PAUSE,
            Spot::Chain(c) => c.period,
        }
    }
}

/// Height of the guard's lamp above his feet.
pub const GUARD_LAMP_HEIGHT: f32 = 1.35;
/// Seconds the guard stands at each end of his walk.
pub const GUARD_PAUSE: f32 = 0.4;

impl Guard {
    /// Where the guard's feet are at `t`: there and back, pausing at the ends, eased.
    pub fn position(&self, t: f32) -> Vec3 {
        let walk = self.from.distance(self.to) / self.speed.max(1e-3);
        let cycle = 2.0 * (walk + GUARD_PAUSE);
        let u = t.rem_euclid(cycle);
        let s = if u < walk {
            u / walk
        } else if u < walk + GUARD_PAUSE {
            1.0
        } else if u < 2.0 * walk + GUARD_PAUSE {
            1.0 - (u - walk - GUARD_PAUSE) / walk
        } else {
            0.0
        };
        let eased = s * s * (3.0 - 2.0 * s);
        self.from.lerp(self.to, eased)
    }
}

impl Chain {
    /// The swing angle at `t`.
    pub fn angle(&self, t: f32) -> f32 {
        self.amplitude * (TAU * t / self.period.max(1e-3) + self.phase).sin()
    }
}

/// A level, ready to spawn and play.
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    /// A name for the HUD and the logs.
    pub name: String,
    /// The tiles.
    pub grid: Grid,
    /// Where the player starts.
    pub start: IVec2,
    /// Where the exit is.
    pub exit: IVec2,
    /// The safe path from start to exit, in order (generated levels; empty for glTF ones).
    pub path: Vec<IVec2>,
    /// Path tiles that only moving spot lights reveal, with the index of their spot.
    pub spot_tiles: Vec<(IVec2, usize)>,
    /// Point lights (generated levels; a glTF level brings its own).
    pub torches: Vec<Torch>,
    /// Moving spot lights (generated levels; a glTF level brings its own).
    pub spots: Vec<Spot>,
    /// Difficulty knobs.
    pub params: Params,
}

impl Level {
    /// How far along the level `p` is: 0 at the start row, 1 at the exit row.
    pub fn progress(&self, p: Vec3) -> f32 {
        let row = -p.z / TILE;
        let span = (self.exit.y - self.start.y).max(1) as f32;
        ((row - self.start.y as f32) / span).clamp(0.0, 1.0)
    }
}

/// What can go wrong making a level.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LevelError {
    /// No layout passed the checks for this seed.
    #[error("no playable layout for seed {seed} at difficulty {difficulty} after {attempts} attempts: {last}")]
    Unplayable {
        /// The seed.
        seed: u64,
        /// The difficulty.
        difficulty: u32,
        /// Layouts tried.
        attempts: u32,
        /// Why the last one failed.
        last: String,
    },
    /// A glTF level lacks a node the game needs, or has a malformed one.
    #[error("level file: {0}")]
    Gltf(String),
}
