//! The light sets both sides get: positions, ranges, kinds and the per-frame motion.
//!
//! Scenes (1) and (2) come from `lantern_benches::app`, Lantern's own benchmark
//! scenes: the light set is read back out of that app's world, so Bevy gets the
//! very same lights. Scenes (3) and (4) are generated here with the same
//! frustum sampling as `Layout::Frustum`.

use bevy_ecs::prelude::*;
use glam::{Quat, Vec3};
use lantern_benches::{Layout, Lcg, frustum_point};

/// Render target width in pixels (both sides).
pub const WIDTH: u32 = 1920;
/// Render target height in pixels (both sides).
pub const HEIGHT: u32 = 1080;
/// Vertical field of view (both sides).
pub const FOV_Y: f32 = std::f32::consts::FRAC_PI_4;
/// Near plane (both sides).
pub const NEAR: f32 = 0.1;
/// Far plane (both sides).
pub const FAR: f32 = 1000.0;

/// What kind of light a [`LightSpec`] is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    /// An omnidirectional light.
    Point,
    /// A spot light shining down its local −Z (both engines use that convention).
    Spot {
        /// Inner half-angle, radians.
        inner: f32,
        /// Outer half-angle, radians.
        outer: f32,
    },
}

/// One light, as both apps spawn it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSpec {
    /// Rest position (world space; the camera sits at the origin looking down −Z).
    pub rest: Vec3,
    /// Orientation (spot lights shine down `rotation * −Z`).
    pub rotation: Quat,
    /// Range in world units.
    pub range: f32,
    /// Point or spot.
    pub kind: LightKind,
    /// Phase of the wobble.
    pub phase: f32,
    /// Whether it wobbles (every light of scenes 1 to 4 does).
    pub moves: bool,
}

/// A light's rest position and phase; [`wobble_offset`] moves it every frame.
#[derive(Component, Clone, Copy, Debug)]
pub struct Wobble {
    /// Rest position.
    pub rest: Vec3,
    /// Phase.
    pub phase: f32,
}

/// Frame clock of the motion: advanced by 1/60 each update, as `lantern_benches::Tick`.
#[derive(Resource, Default, Debug)]
pub struct Tick(pub f32);

/// The offset from the rest position at time `t`, the same expression as
/// `lantern_benches::wobble` (so both sides compute bit-identical positions).
pub fn wobble_offset(phase: f32, t: f32) -> Vec3 {
    let a = phase + t;
    Vec3::new(a.sin(), (a * 1.3).cos(), (a * 0.7).sin()) * 0.05
}

/// The phase `lantern_benches::app` gives its `i`-th light.
pub fn bench_phase(i: usize) -> f32 {
    i as f32 * 0.618
}

/// The scenes of the comparison.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneId {
    /// (1) Bevy's many_lights layout, 100k point lights of range 0.3 on a sphere of radius 50.
    ManyLights100k,
    /// (2) 10k point lights of range 1 uniform by volume in the frustum, depth 1–100.
    Frustum10k,
    /// (3) 1,000 point lights of range 10 uniform by volume in the frustum, depth 1–100.
    Large1k,
    /// (4) 5,000 spot lights (range 5, cone 22.5°/30°, random directions) and
    /// 500 point lights (range 1), uniform by volume in the frustum, depth 1–100.
    Spots5k,
}

impl SceneId {
    /// Every scene, in the order they are run.
    pub const ALL: [SceneId; 4] = [
        SceneId::ManyLights100k,
        SceneId::Frustum10k,
        SceneId::Large1k,
        SceneId::Spots5k,
    ];

    /// Short name for the table.
    pub fn name(self) -> &'static str {
        match self {
            SceneId::ManyLights100k => "1 many_lights 100k",
            SceneId::Frustum10k => "2 frustum 10k r=1",
            SceneId::Large1k => "3 large 1k r=10",
            SceneId::Spots5k => "4 spots 5k+500pt",
        }
    }

    /// Parses a command-line name (`1`..`4` or a prefix of the short name's words).
    pub fn parse(s: &str) -> Option<SceneId> {
        match s {
            "1" | "many_lights" => Some(SceneId::ManyLights100k),
            "2" | "frustum" => Some(SceneId::Frustum10k),
            "3" | "large" => Some(SceneId::Large1k),
            "4" | "spots" => Some(SceneId::Spots5k),
            _ => None,
        }
    }

    /// For the scenes that are `lantern_benches` scenes: the layout and count.
    pub fn bench_layout(self) -> Option<(Layout, usize)> {
        match self {
            SceneId::ManyLights100k => Some((Layout::ManyLights, 100_000)),
            SceneId::Frustum10k => Some((Layout::Frustum, 10_000)),
            SceneId::Large1k | SceneId::Spots5k => None,
        }
    }
}

/// Uniform by volume in the view frustum between depth 1 and 100 (as `Layout::Frustum`).
fn in_frustum(rng: &mut Lcg) -> Vec3 {
    frustum_point(rng, (FOV_Y * 0.5).tan(), WIDTH as f32 / HEIGHT as f32, 1.0)
}

/// A uniformly distributed unit vector.
fn direction(rng: &mut Lcg) -> Vec3 {
    let z = rng.f() * 2.0 - 1.0;
    let phi = rng.f() * std::f32::consts::TAU;
    let r = (1.0 - z * z).max(0.0).sqrt();
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// The light set of a scene generated here (scenes 3 and 4). `None` for the
/// `lantern_benches` scenes, whose lights are read from the Lantern app.
pub fn generated_lights(scene: SceneId) -> Option<Vec<LightSpec>> {
    match scene {
        SceneId::ManyLights100k | SceneId::Frustum10k => None,
        SceneId::Large1k => {
            let mut rng = Lcg(7);
            Some(
                (0..1_000)
                    .map(|i| LightSpec {
                        rest: in_frustum(&mut rng),
                        rotation: Quat::IDENTITY,
                        range: 10.0,
                        kind: LightKind::Point,
                        phase: bench_phase(i),
                        moves: true,
                    })
                    .collect(),
            )
        }
        SceneId::Spots5k => {
            let mut rng = Lcg(11);
            let mut lights = Vec::with_capacity(5_500);
            for i in 0..5_500 {
                let rest = in_frustum(&mut rng);
                let light = if i % 11 == 10 {
                    LightSpec {
                        rest,
                        rotation: Quat::IDENTITY,
                        range: 1.0,
                        kind: LightKind::Point,
                        phase: bench_phase(i),
                        moves: true,
                    }
                } else {
                    LightSpec {
                        rest,
                        rotation: Quat::from_rotation_arc(Vec3::NEG_Z, direction(&mut rng)),
                        range: 5.0,
                        kind: LightKind::Spot {
                            inner: std::f32::consts::PI / 8.0,
                            outer: std::f32::consts::PI / 6.0,
                        },
                        phase: bench_phase(i),
                        moves: true,
                    }
                };
                lights.push(light);
            }
            Some(lights)
        }
    }
}
