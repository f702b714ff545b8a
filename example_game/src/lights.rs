//! The moving lights: torches that flicker and sway, the spot rigs, the
//! decorative fireflies, and the moon and ambient that dim as the player
//! gets further. Every motion is a pure function of game time and a noise
//! key, so frame `n` of a run is the same on every machine.
//!
//! # Fireflies never make a hazard safe
//! `--lights N` adds `N` fireflies. Each keeps to its own cell of a grid laid
//! over the level (cells of size `c`, one firefly each), drifting at most
//! `w < c/2` from its cell's centre at a height of at least
//! [`FIREFLY_MIN_HEIGHT`], with range [`FIREFLY_RANGE`]. The irradiance a
//! firefly of intensity `I` gives any floor point is at most `I / d²`, and
//! `d² ≥ h_min² + s²` where `s` is the horizontal gap between the point's
//! cell and the firefly's cell; summing that over the cells within range
//! gives a bound `B(c)` per unit intensity ([`firefly_bound`]). The
//! intensity is then set so that `I · lum · B(c)` is [`FIREFLY_SHARE`] of
//! [`SAFE_LEVEL`]: all fireflies together, wherever they are, add at most
//! that much light to any tile. (So they get dimmer as `N` grows; they are
//! a light-count benchmark, not a light source.)

use crate::game::*;
use crate::level::{self, SAFE_LEVEL, verify};
use bevy_ecs::prelude::*;
use glam::{IVec2, Vec3};
use lantern::prelude::*;
use lantern::{DirectionalLight, PackedLights, VisibleLights};

/// Lowest a firefly flies.
pub const FIREFLY_MIN_HEIGHT: f32 = 0.45;
/// Highest a firefly flies.
pub const FIREFLY_MAX_HEIGHT: f32 = 1.4;
/// A firefly's range.
pub const FIREFLY_RANGE: f32 = 1.2;
/// The most all fireflies together may add to a tile's light level, as a fraction of [`SAFE_LEVEL`].
pub const FIREFLY_SHARE: f32 = 0.2;
/// The brightest a single firefly gets (few fireflies).
pub const FIREFLY_MAX_INTENSITY: f32 = 0.012;
/// The fireflies' colour (scaled by their intensity).
pub const FIREFLY_TINT: Vec3 = Vec3::new(0.75, 1.0, 0.35);
/// The moon's colour per unit of floor light level.
pub const MOON_TINT: Vec3 = Vec3::new(0.55, 0.65, 1.0);
/// The moon's direction of travel (from high front-left).
pub const MOON_DIRECTION: Vec3 = Vec3::new(0.35, -1.0, 0.45);

/// A decorative firefly: drifts within `wander` of `center`.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Firefly {
    /// Centre of its cell, at mid height.
    pub center: Vec3,
    /// Largest horizontal drift.
    pub wander: f32,
    /// Noise key.
    pub key: u64,
}

/// `B(c)`: the most summed `1/d²` that fireflies on a grid of cell size `c`
/// can give a floor point (see the module docs).
pub fn firefly_bound(cell: f32) -> f32 {
    let c = cell.max(1e-3);
    let h2 = FIREFLY_MIN_HEIGHT * FIREFLY_MIN_HEIGHT;
    let reach = ((FIREFLY_RANGE * FIREFLY_RANGE - h2).max(0.0)).sqrt();
    let n = (reach / c).ceil() as i32 + 1;
    let mut sum = 0.0;
    for i in -n..=n {
        for j in -n..=n {
            let gap = |k: i32| c * (k.abs() - 1).max(0) as f32;
            let s2 = gap(i).powi(2) + gap(j).powi(2);
            if s2 < reach * reach {
                sum += 1.0 / (h2 + s2);
            }
        }
    }
    sum
}

/// The intensity of each of `count` fireflies spread over `area` square units.
pub fn firefly_intensity(count: usize, area: f32) -> (f32, f32) {
    let cell = (area / count.max(1) as f32).sqrt();
    let lum = verify::luminance(FIREFLY_TINT);
    let i = (FIREFLY_SHARE * SAFE_LEVEL / (lum * firefly_bound(cell))).min(FIREFLY_MAX_INTENSITY);
    (i, cell)
}

/// Spawns `count` fireflies over the level's rectangle (one tile of margin), seeded.
pub fn spawn_fireflies(world: &mut World, grid: &level::Grid, count: usize, seed: u64) -> f32 {
    if count == 0 {
        return 0.0;
    }
    let lo = level::tile_center(IVec2::new(-1, grid.rows)) + Vec3::new(-0.5, 0.0, -0.5);
    let hi = level::tile_center(IVec2::new(grid.width, -1)) + Vec3::new(0.5, 0.0, 0.5);
    let size = hi - lo;
    let (intensity, cell) = firefly_intensity(count, size.x * size.z);
    let (nx, nz) = ((size.x / cell).ceil() as usize, (size.z / cell).ceil() as usize);
    let mut rng = crate::rng::SplitMix64::new(seed).fork(0xF1AEF1E5);
    let wander = (cell * 0.3).min(0.6);
    let mut batch = Vec::with_capacity(count);
    for k in 0..count {
        // Cells in order; with more cells than fireflies, spread evenly over them.
        let idx = k * (nx * nz) / count;
        let (cx, cz) = ((idx % nx) as f32, (idx / nx) as f32);
        let jitter = cell * 0.5 - wander;
        let x = lo.x + (cx + 0.5) * cell + rng.range_f32(-jitter, jitter);
        let z = lo.z + (cz + 0.5) * cell + rng.range_f32(-jitter, jitter);
        let y = 0.5 * (FIREFLY_MIN_HEIGHT + FIREFLY_MAX_HEIGHT);
        let center = Vec3::new(x, y, z);
        batch.push((
            PointLight::new(FIREFLY_TINT * intensity).with_range(FIREFLY_RANGE),
            Transform::from_translation(center),
            Firefly {
                center,
                wander,
                key: rng.next_u64(),
            },
        ));
    }
    world.spawn_batch(batch);
    intensity
}

/// Torch colours: `Flicker` around their rest colour.
pub fn flicker_torches(clock: Res<GameClock>, mut lights: Query<(&Flicker, &mut PointLight)>) {
    for (f, mut l) in &mut lights {
        let c = f.color * level::flicker(f.key, clock.time);
        l.diffuse = c;
        l.specular = c;
    }
}

/// Torch flames: `Sway` around their rest position.
pub fn sway_torches(clock: Res<GameClock>, mut q: Query<(&Sway, &mut Transform)>) {
    for (s, mut t) in &mut q {
        t.translation = s.rest + level::sway(s.key, clock.time);
    }
}

/// Lighthouse heads, guards and chains: their transform is their rig's pose now.
pub fn move_rigs(clock: Res<GameClock>, mut q: Query<(&Rig, &mut Transform)>) {
    for (r, mut t) in &mut q {
        *t = r.0.rig(clock.time);
    }
}

/// Fireflies wander inside their cells and bob between the height limits.
pub fn drift_fireflies(clock: Res<GameClock>, mut q: Query<(&Firefly, &mut Transform)>) {
    let t = clock.time;
    let half = 0.5 * (FIREFLY_MAX_HEIGHT - FIREFLY_MIN_HEIGHT);
    for (f, mut tr) in &mut q {
        let n = |salt: u64, speed: f32| crate::rng::noise1(f.key ^ salt, t * speed);
        tr.translation = f.center + Vec3::new(f.wander * n(1, 0.6), half * n(2, 0.4), f.wander * n(3, 0.6));
    }
}

/// Moon and ambient follow the player's progress: darker further in.
pub fn set_mood(
    level: Res<CurrentLevel>,
    players: Query<&Transform, With<Player>>,
    mut ambient: ResMut<AmbientLight>,
    mut moons: Query<&mut DirectionalLight, With<Moon>>,
) {
    let Some(p) = players.iter().next() else { return };
    let (a, m) = level.0.params.mood(level.0.progress(p.translation));
    ambient.color = Vec3::splat(a);
    for mut moon in &mut moons {
        *moon = moon_light(m);
    }
}

/// The moon that gives the floor light level `level`: a cold blue, no highlight
/// (a glint would give water away).
pub fn moon_light(level: f32) -> DirectionalLight {
    let n_dot_l = MOON_DIRECTION.normalize().y.abs();
    let color = MOON_TINT * (level / (verify::luminance(MOON_TINT) * n_dot_l));
    DirectionalLight::new(color).with_specular(Vec3::ZERO)
}

/// After Cull: how many path lights are in view (before the budget).
pub fn count_visible_path_lights(
    visible: Res<VisibleLights>,
    path: Query<(), With<PathLight>>,
    mut report: ResMut<PathLightReport>,
) {
    report.visible = visible.candidates.iter().filter(|c| path.contains(c.entity)).count();
}

/// After Pack: how many of them were kept.
pub fn count_kept_path_lights(
    packed: Res<PackedLights>,
    path: Query<(), With<PathLight>>,
    mut report: ResMut<PathLightReport>,
) {
    report.kept = packed.entities.iter().filter(|e| path.contains(**e)).count();
    let dropped = report.visible.saturating_sub(report.kept);
    if dropped > 0 {
        report.frames_dropping += 1;
        report.max_dropped = report.max_dropped.max(dropped);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bound_holds_for_a_dense_worst_case() {
        // Place fireflies at the worst spots the rules allow for a point at a cell
        // corner: each cell's firefly as close as its cell lets it get, at the
        // lowest height, and sum their real contributions.
        for count in [10usize, 1_000, 10_000, 100_000] {
            let area = 11.0 * 40.0;
            let (i, c) = firefly_intensity(count, area);
            let q = Vec3::ZERO; // a cell corner
            let mut sum = 0.0;
            for a in -40..40 {
                for b in -40..40 {
                    let (x0, z0) = (a as f32 * c, b as f32 * c);
                    let nearest = Vec3::new(q.x.clamp(x0, x0 + c), FIREFLY_MIN_HEIGHT, q.z.clamp(z0, z0 + c));
                    sum += verify::point_level(nearest, FIREFLY_TINT * i, FIREFLY_RANGE, q);
                }
            }
            assert!(sum <= FIREFLY_SHARE * SAFE_LEVEL * 1.0001, "{count}: {sum}");
            assert!(i > 0.0 && i <= FIREFLY_MAX_INTENSITY);
        }
    }

    #[test]
    fn moon_gives_the_level_it_is_asked_for() {
        let moon = moon_light(0.03);
        let n_dot_l = MOON_DIRECTION.normalize().y.abs();
        assert!((verify::luminance(moon.diffuse) * n_dot_l - 0.03).abs() < 1e-6);
    }
}
