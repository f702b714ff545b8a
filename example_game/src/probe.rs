//! The one place the game asks how lit a point is.
//!
//! The answer comes from [`PackedLights`]: the lights Lantern validated,
//! culled, ranked under the budget and packed for the GPU this frame, with
//! the exposure applied, camera-relative. A light the budget dropped lights
//! nothing here either, so what decides the game is what is on screen.
//!
//! The level is the Rec. 709 luminance of the irradiance on a white
//! Lambertian surface (`k_a = k_d = 1`, `k_s = 0`) with normal `normal`,
//! ambient included, in f32 exactly as the shader sums it.

use glam::{DVec3, Vec3};
use lantern::PackedLights;
use lantern::gpu::{LIGHT_DIRECTIONAL, LIGHT_SPOT};

/// Rec. 709 luminance weights.
const LUMINANCE: Vec3 = Vec3::new(0.2126, 0.7152, 0.0722);

/// The light level at world-space `point` on a surface facing `normal`; 0
/// without a camera (Lantern packs nothing then) or for a bad input.
pub fn light_level(packed: &PackedLights, point: Vec3, normal: Vec3) -> f32 {
    LUMINANCE.dot(irradiance(packed, point.as_dvec3(), normal))
}

/// The irradiance (white Lambertian colour) at `point`, ambient included.
pub fn irradiance(packed: &PackedLights, point: DVec3, normal: Vec3) -> Vec3 {
    let Some(view) = &packed.view else { return Vec3::ZERO };
    if !point.is_finite() || !normal.is_finite() || normal.length_squared() < 1e-12 {
        return Vec3::ZERO;
    }
    let n = normal.normalize();
    let p = (point - view.origin).as_vec3();
    let mut e = Vec3::from(packed.frame.ambient);
    for light in &packed.lights {
        let (l, factor) = incidence(light, p, n);
        e += factor * Vec3::from(light.diffuse) * n.dot(l).max(0.0);
    }
    e
}

/// Unit `L` from camera-relative `p` towards `light`, and `att · cone`, as the shader computes them.
fn incidence(light: &lantern::gpu::GpuLight, p: Vec3, n: Vec3) -> (Vec3, f32) {
    if light.kind == LIGHT_DIRECTIONAL {
        return (-Vec3::from(light.direction), 1.0);
    }
    let to = Vec3::from(light.position) - p;
    let d2 = to.dot(to);
    let d = d2.sqrt();
    let l = if d >= 1e-12 { to / d } else { n };
    let x = d * light.inv_range;
    let window = (1.0 - (x * x) * (x * x)).clamp(0.0, 1.0);
    let mut f = window / d2.max(1e-4);
    if light.kind == LIGHT_SPOT {
        let t = ((Vec3::from(light.direction).dot(-l) - light.cos_outer) * light.inv_cone_span).clamp(0.0, 1.0);
        f *= t * t;
    }
    (l, f)
}

/// The linear colour the shader gives `material` at world-space `point` with
/// `normal`, seen from the camera (Phong, ambient included).
pub fn color(packed: &PackedLights, point: DVec3, normal: Vec3, material: &lantern::PhongMaterial) -> Vec3 {
    let Some(view) = &packed.view else { return Vec3::ZERO };
    if !point.is_finite() || !normal.is_finite() || normal.length_squared() < 1e-12 {
        return Vec3::ZERO;
    }
    let n = normal.normalize();
    let p = (point - view.origin).as_vec3();
    let v = if p.dot(p) < 1e-12 {
        n
    } else {
        -p * (1.0 / p.dot(p).sqrt())
    };
    let mut c = material.k_a * Vec3::from(packed.frame.ambient);
    for light in &packed.lights {
        let (l, factor) = incidence(light, p, n);
        let ndl_raw = n.dot(l);
        let mut term = material.k_d * Vec3::from(light.diffuse) * ndl_raw.max(0.0);
        if material.has_specular() && ndl_raw > 0.0 {
            let r = 2.0 * ndl_raw * n - l;
            let rv = r.dot(v).min(1.0);
            if rv > 0.0 {
                term += material.k_s * Vec3::from(light.specular) * rv.powf(material.shininess);
            }
        }
        c += factor * term;
    }
    c
}
