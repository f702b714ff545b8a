//! Checking a level before it is played: every torch-lit path tile must be
//! seen at the dimmest flicker, every spot-lit tile must be lit by its spot
//! at some moment of each cycle and by nothing else, so the bot (and a
//! player) can always get through, and only when the lights do their job.
//!
//! The light maths is Lantern's own f64 reference ([`lantern::reference`]),
//! the contract the shader and the light probe follow; the spot poses come
//! from [`Spot::lamp_world`], the function the animation systems use.

use super::{FLICKER, Level, SAFE_LEVEL, SWAY, Spot, Torch, tile_center};
use glam::{DVec3, IVec2, Vec3};
use lantern::Transform;
use lantern::reference::{self, RefLight, RefLightKind};

/// A torch-lit path tile must get at least this multiple of [`SAFE_LEVEL`] at the dimmest flicker.
pub const LIT_MARGIN: f32 = 2.0;
/// A spot-lit tile may get at most this level from the static lights.
pub const MAX_SPILL: f32 = 0.015;

/// Rec. 709 luminance of a linear colour (the probe's light level).
pub fn luminance(c: Vec3) -> f32 {
    c.dot(Vec3::new(0.2126, 0.7152, 0.0722))
}

fn floor_level(light: &RefLight, p: Vec3) -> f32 {
    let n = DVec3::Y;
    let (l, factor) = reference::incidence(light, p.as_dvec3(), n);
    (factor * n.dot(l).max(0.0)) as f32 * luminance(light.diffuse.as_vec3())
}

/// Light level on the floor at `p` from a point light.
pub fn point_level(position: Vec3, color: Vec3, range: f32, p: Vec3) -> f32 {
    let light = RefLight {
        kind: RefLightKind::Point {
            position: position.as_dvec3(),
            range: Some(range as f64),
        },
        diffuse: color.as_dvec3(),
        specular: color.as_dvec3(),
    };
    floor_level(&light, p)
}

/// Light level on the floor at `p` from a spot light placed by `world`.
pub fn spot_level(spot: &Spot, world: &Transform, p: Vec3) -> f32 {
    let look = spot.look();
    let light = RefLight {
        kind: RefLightKind::Spot {
            position: world.translation.as_dvec3(),
            axis: (world.rotation * Vec3::NEG_Z).as_dvec3().normalize(),
            range: Some(look.range as f64),
            inner: look.inner as f64,
            outer: look.outer as f64,
        },
        diffuse: look.color.as_dvec3(),
        specular: look.color.as_dvec3(),
    };
    floor_level(&light, p)
}

/// Sway offsets sampled for the bounds: the rest position and a ring at full sway.
fn sway_samples() -> impl Iterator<Item = Vec3> {
    std::iter::once(Vec3::ZERO).chain((0..12).map(|k| {
        let a = k as f32 / 12.0 * std::f32::consts::TAU;
        Vec3::new(a.cos(), 0.0, a.sin()) * SWAY
    }))
}

/// The least level `torch` can give `p` over its flicker and sway.
pub fn torch_min(t: &Torch, p: Vec3) -> f32 {
    if !t.animated() {
        return point_level(t.position, t.color, t.range, p);
    }
    let low = sway_samples()
        .map(|o| point_level(t.position + o, t.color, t.range, p))
        .fold(f32::INFINITY, f32::min);
    low * (1.0 - FLICKER)
}

/// The most level `torch` can give `p` over its flicker and sway.
pub fn torch_max(t: &Torch, p: Vec3) -> f32 {
    if !t.animated() {
        return point_level(t.position, t.color, t.range, p);
    }
    let high = sway_samples()
        .map(|o| point_level(t.position + o, t.color, t.range, p))
        .fold(0.0, f32::max);
    high * (1.0 + FLICKER)
}

/// The brightest level `spot` gives `p` over one cycle, sampled at the game's 1/60 s steps.
pub fn spot_peak(spot: &Spot, p: Vec3) -> f32 {
    let steps = (spot.period() * 60.0).ceil() as u32;
    (0..steps.max(1))
        .map(|k| spot_level(spot, &spot.lamp_world(k as f32 / 60.0), p))
        .fold(0.0, f32::max)
}

/// The static (torch) level bounds at a tile: `(least, most)`.
pub fn static_bounds(torches: &[Torch], tile: IVec2) -> (f32, f32) {
    let p = tile_center(tile);
    torches
        .iter()
        .fold((0.0, 0.0), |(lo, hi), t| (lo + torch_min(t, p), hi + torch_max(t, p)))
}

/// Checks a generated level; the error says which tile fails and why.
pub fn check(level: &Level) -> Result<(), String> {
    for &tile in &level.path {
        if level.spot_tiles.iter().any(|&(t, _)| t == tile) {
            continue;
        }
        let (lo, _) = static_bounds(&level.torches, tile);
        if lo < LIT_MARGIN * SAFE_LEVEL {
            return Err(format!("path tile {tile} gets only {lo:.3} from the torches"));
        }
    }
    for &(tile, spot) in &level.spot_tiles {
        let (_, hi) = static_bounds(&level.torches, tile);
        if hi > MAX_SPILL {
            return Err(format!("spot tile {tile} gets {hi:.3} from the torches"));
        }
        let Some(s) = level.spots.get(spot) else {
            return Err(format!("spot tile {tile} names spot {spot}, which does not exist"));
        };
        let peak = spot_peak(s, tile_center(tile));
        if peak < LIT_MARGIN * SAFE_LEVEL {
            return Err(format!("spot tile {tile} peaks at {peak:.3} under its spot"));
        }
    }
    Ok(())
}
