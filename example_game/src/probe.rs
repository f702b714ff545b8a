//! The one place the game asks how lit a point is: Lantern's light probe
//! ([`lantern::probe`]).
//!
//! The probe answers from [`PackedLights`]: the lights Lantern validated,
//! culled, ranked under the budget and packed for the GPU this frame, with
//! the exposure applied, looked up the way the shader looks them up (the
//! point's cluster when it is in view). A light the budget dropped lights
//! nothing here either, so what decides the game is what is on screen.
//!
//! The light level is the Rec. 709 luminance of the irradiance on a white
//! Lambertian surface (`k_a = k_d = 1`, `k_s = 0`), ambient included. A
//! query the probe refuses (a non-finite point, a zero normal) counts as
//! darkness.

use glam::{DVec3, Vec3};
use lantern::{PackedLights, PhongMaterial};

/// The light level at world-space `point` on a surface facing `normal`.
pub fn light_level(packed: &PackedLights, point: Vec3, normal: Vec3) -> f32 {
    packed.probe().light_level(point, normal).unwrap_or(0.0)
}

/// The irradiance (white Lambertian colour, ambient included) at `point`.
pub fn irradiance(packed: &PackedLights, point: DVec3, normal: Vec3) -> Vec3 {
    packed.probe().irradiance(point, normal).unwrap_or(Vec3::ZERO)
}

/// The linear colour the shader gives `material` at `point` with `normal`, seen from the camera.
pub fn color(packed: &PackedLights, point: DVec3, normal: Vec3, material: &PhongMaterial) -> Vec3 {
    packed.probe().color(point, normal, material).unwrap_or(Vec3::ZERO)
}
