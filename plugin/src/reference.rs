//! The f64 reference evaluation of `docs/LIGHTING.md`, the lighting contract.
//!
//! This is the contract in code. The WGSL shader (`shaders/phong.wgsl`)
//! mirrors it function by function; tests, reports and the game's light probe
//! compare against it. It is written for reading: plain f64, one function per
//! term, no culling, no clusters, no budget. What follows walks through the
//! contract's equations in the order [`shade`] evaluates them.
//!
//! # 1. Inputs at a surface point
//! `P` is the position, `N` the unit normal, `V` the unit vector to the
//! camera. [`surface_normal`] renormalizes an interpolated normal and falls
//! back to the face normal when `|N|² < 1e-12` ([`DEGENERATE_SQ`]);
//! [`view_vector`] gives `V = normalize(cam − P)`, or `V = N` when the camera
//! is at `P`. The material ([`RefMaterial`]) holds `k_a`, `k_d`, `k_s` and the
//! shininess `a ∈ [0, 2048]`; each light ([`RefLight`]) a diffuse `i_d` and a
//! specular `i_s`, already multiplied by the exposure.
//!
//! # 2. The equation
//! ```text
//! I = k_a ⊙ i_a + Σ_m att_m · cone_m · ( k_d ⊙ i_d,m · NdL_m + k_s ⊙ i_s,m · spec_m )
//! ```
//! [`shade`] starts from the ambient term `k_a ⊙ i_a` (the scene's, not a
//! light's) and adds [`light_contribution`] for every light; `⊙` is
//! per-channel multiplication.
//!
//! # 3. Direction and distance: [`incidence`]
//! `L` is the unit vector from `P` towards the light. For a directional light
//! it is `−direction` and `att · cone = 1`. For point and spot lights
//! `d = |position − P|` and `L = (position − P) / d`.
//!
//! # 4. Attenuation: [`window`], [`attenuation`]
//! ```text
//! att       = window(d) / max(d², 1e-4)
//! window(d) = clamp(1 − (d / range)⁴, 0, 1)      (range finite)
//! window(d) = 1                                  (range infinite)
//! ```
//! The KHR_lights_punctual form. The `1e-4` floor ([`MIN_DIST_SQ`]) treats a
//! punctual light as a 1 cm ball, so a light on the surface is large but
//! finite. (An unranged light is culled at `r_cull = sqrt(max_channel(i_d,
//! i_s) / E_min)` by the plugin; the reference has no culling, which is how
//! the speed-against-error bench measures what culling costs.)
//!
//! # 5. Spot cone: [`cone`]
//! ```text
//! cd   = axis · (−L)
//! t    = clamp((cd − cos φ) / max(cos θ − cos φ, 1e-4), 0, 1)
//! cone = t²
//! ```
//! `θ` is the inner half-angle (full intensity), `φ` the outer (no light past
//! it). The `1e-4` floor ([`MIN_CONE_SPAN`]) makes `θ == φ` a hard edge, not a
//! NaN.
//!
//! # 6. Lambert and specular: [`specular_factor`]
//! ```text
//! NdL  = max(N · L, 0)
//! R    = 2 (N · L) N − L                 (= reflect(−L, N))
//! r    = R · V
//! spec = 0 if NdL == 0, else (r > 0 ? r^a : 0)
//! ```
//! The gate means `0^0` never occurs and a surface facing away from the
//! light has no highlight. The lecture's `pow(min(0.0, dot(R, E)), p)` is
//! wrong: `min` makes the base ≤ 0, so there is never a highlight (and `pow`
//! of a negative base is undefined); `reflect(L, N)` is right only for `L`
//! pointing from the light to the surface, while here `L` points to the
//! light. `tests/tests/specular.rs` renders the highlight at the mirror
//! direction to keep both mistakes out of the shader.
//!
//! # 6b. The view vector: [`RefView`]
//! `V` is the unit vector from `P` towards the camera ([`RefView`]):
//! - **Perspective**: `V = normalize(cam − P)`; if `|cam − P|² < 1e-12`, `V = N`.
//! - **Orthographic**: every view ray is parallel, so `V` is the same at every
//!   point: `V = −forward`, the negation of the camera's unit view direction
//!   (its local −Z). It does not depend on `P` and never degenerates.
//!
//! # 7. Two guards, which the shader copies
//! - `r` is clamped to at most 1. For unit `R` and `V` it cannot exceed 1;
//!   the clamp only removes rounding, which `r^2048` would amplify.
//! - A light closer than `1e-12` ([`MIN_LIGHT_DIST`]) to `P` has no
//!   direction; `L = N` is used (the light shines straight into the surface).
//!   Attenuation still uses the 1 cm floor, so the value is large but finite.
//!
//! # 8. Comparing with the GPU
//! The GPU shades in camera-relative f32. [`RefLight::relative_to`] moves a
//! light into the same space and [`RefLight::rounded_to_f32`] rounds it as
//! the upload does, so a comparison measures the shading error at the inputs
//! the GPU was given. The tests evaluate [`shade`] at the position and normal
//! each pixel was shaded with (read back from the AOVs) and hold the result to
//! the contract's target: max abs error ≤ 1e-3 · max(1, |reference|).

use crate::light::{DirectionalLight, PointLight, SpotLight};
use crate::material::PhongMaterial;
use crate::transform::{Camera, GlobalTransform};
use glam::DVec3;

// The contract's values, exact in f64. The GPU uses the nearest f32 of each
// (`crate::gpu`, checked against the WGSL with naga); a unit test below checks
// that the two agree.
/// Below this squared length a normal (or `cam − P`) is degenerate ([`crate::gpu::DEGENERATE_SQ`]).
pub const DEGENERATE_SQ: f64 = 1e-12;
/// Floor of `d²` in the attenuation: a punctual light acts as a 1 cm ball ([`crate::gpu::MIN_DIST_SQ`]).
pub const MIN_DIST_SQ: f64 = 1e-4;
/// Floor of `cos θ − cos φ` in the cone: `θ == φ` is a hard edge, not a NaN ([`crate::gpu::MIN_CONE_SPAN`]).
pub const MIN_CONE_SPAN: f64 = 1e-4;
/// Below this distance a light has no direction from `P`; `L = N` is used ([`crate::gpu::MIN_LIGHT_DIST`]).
pub const MIN_LIGHT_DIST: f64 = 1e-12;

/// What kind of light, with its kind-specific parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RefLightKind {
    /// `direction` is the way the light travels (its −Z).
    Directional {
        /// Unit direction of travel.
        direction: DVec3,
    },
    /// A point light.
    Point {
        /// Position.
        position: DVec3,
        /// Range; `None` is infinite.
        range: Option<f64>,
    },
    /// A spot light.
    Spot {
        /// Position.
        position: DVec3,
        /// Unit axis (the way it shines).
        axis: DVec3,
        /// Range; `None` is infinite.
        range: Option<f64>,
        /// Inner half-angle θ.
        inner: f64,
        /// Outer half-angle φ.
        outer: f64,
    },
}

/// One light in f64.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefLight {
    /// Kind and geometry.
    pub kind: RefLightKind,
    /// Diffuse colour `i_d`.
    pub diffuse: DVec3,
    /// Specular colour `i_s`.
    pub specular: DVec3,
}

/// A Phong material in f64.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefMaterial {
    /// `k_a`.
    pub k_a: DVec3,
    /// `k_d`.
    pub k_d: DVec3,
    /// `k_s`.
    pub k_s: DVec3,
    /// Shininess `a`.
    pub shininess: f64,
}

impl From<&PhongMaterial> for RefMaterial {
    fn from(m: &PhongMaterial) -> Self {
        Self {
            k_a: m.k_a.as_dvec3(),
            k_d: m.k_d.as_dvec3(),
            k_s: m.k_s.as_dvec3(),
            shininess: m.shininess as f64,
        }
    }
}

impl RefLight {
    /// From a directional light component and its transform.
    pub fn directional(l: &DirectionalLight, t: &GlobalTransform) -> Self {
        Self {
            kind: RefLightKind::Directional {
                direction: crate::transform::forward(t).as_dvec3().normalize(),
            },
            diffuse: l.diffuse.as_dvec3(),
            specular: l.specular.as_dvec3(),
        }
    }

    /// From a point light component and its transform.
    pub fn point(l: &PointLight, t: &GlobalTransform) -> Self {
        Self {
            kind: RefLightKind::Point {
                position: t.translation().as_dvec3(),
                range: l.range.map(f64::from),
            },
            diffuse: l.diffuse.as_dvec3(),
            specular: l.specular.as_dvec3(),
        }
    }

    /// From a spot light component and its transform.
    pub fn spot(l: &SpotLight, t: &GlobalTransform) -> Self {
        Self {
            kind: RefLightKind::Spot {
                position: t.translation().as_dvec3(),
                axis: crate::transform::forward(t).as_dvec3().normalize(),
                range: l.range.map(f64::from),
                inner: l.inner_angle as f64,
                outer: l.outer_angle as f64,
            },
            diffuse: l.diffuse.as_dvec3(),
            specular: l.specular.as_dvec3(),
        }
    }

    /// The same light with every position moved by `-origin` (camera-relative evaluation).
    pub fn relative_to(mut self, origin: DVec3) -> Self {
        match &mut self.kind {
            RefLightKind::Directional { .. } => {}
            RefLightKind::Point { position, .. } | RefLightKind::Spot { position, .. } => *position -= origin,
        }
        self
    }

    /// The light as an f32 pipeline can receive it: camera-relative position
    /// and direction rounded to f32. Comparing a GPU frame against this
    /// measures the shading error at the inputs the GPU was given; the
    /// rounding itself is at most half an f32 ulp of the distance to the camera.
    pub fn rounded_to_f32(mut self) -> Self {
        let round = |v: &mut DVec3| *v = v.as_vec3().as_dvec3();
        match &mut self.kind {
            RefLightKind::Directional { direction } => round(direction),
            RefLightKind::Point { position, .. } => round(position),
            RefLightKind::Spot { position, axis, .. } => {
                round(position);
                round(axis);
            }
        }
        self
    }
}

/// The unit surface normal from an interpolated one: renormalized, or the
/// face normal if its squared length is below 1e-12.
pub fn surface_normal(n: DVec3, face_normal: DVec3) -> DVec3 {
    if n.length_squared() < DEGENERATE_SQ {
        face_normal.normalize()
    } else {
        n.normalize()
    }
}

/// The unit view vector from `p` to a perspective camera at `camera`, or `n`
/// when the camera is at `p`. For an orthographic camera use [`RefView`].
pub fn view_vector(p: DVec3, camera: DVec3, n: DVec3) -> DVec3 {
    let to_cam = camera - p;
    if to_cam.length_squared() < DEGENERATE_SQ {
        n
    } else {
        to_cam.normalize()
    }
}

/// How `V` is found at a surface point: from the eye of a perspective camera,
/// or the constant view direction of an orthographic one (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RefView {
    /// A perspective camera at `eye`.
    Perspective {
        /// The camera's position (the origin, for camera-relative evaluation).
        eye: DVec3,
    },
    /// An orthographic camera looking down `forward`.
    Orthographic {
        /// The camera's unit view direction (its local −Z).
        forward: DVec3,
    },
}

impl RefView {
    /// The view of a camera component at its transform, for points relative to
    /// `origin` (pass the camera's position for camera-relative points, or
    /// `DVec3::ZERO` for world-space ones). The direction is computed in f64
    /// from the transform's rotation.
    pub fn from_camera(cam: &Camera, t: &GlobalTransform, origin: DVec3) -> Self {
        let (_, rotation, translation) = t.to_scale_rotation_translation();
        if cam.is_orthographic() {
            Self::Orthographic {
                forward: (rotation.as_dquat().normalize() * DVec3::NEG_Z).normalize(),
            }
        } else {
            Self::Perspective {
                eye: translation.as_dvec3() - origin,
            }
        }
    }

    /// The unit view vector at `p` with unit normal `n`.
    pub fn view_vector(&self, p: DVec3, n: DVec3) -> DVec3 {
        match *self {
            Self::Perspective { eye } => view_vector(p, eye, n),
            Self::Orthographic { forward } => orthographic_view_vector(forward),
        }
    }
}

/// The view vector of an orthographic camera looking down unit `forward`: `−forward`, at every point.
pub fn orthographic_view_vector(forward: DVec3) -> DVec3 {
    -forward
}

/// KHR_lights_punctual range window.
pub fn window(d: f64, range: Option<f64>) -> f64 {
    match range {
        None => 1.0,
        Some(r) => (1.0 - (d / r).powi(4)).clamp(0.0, 1.0),
    }
}

/// Distance attenuation `window(d) / max(d², 1e-4)`.
pub fn attenuation(d: f64, range: Option<f64>) -> f64 {
    window(d, range) / (d * d).max(MIN_DIST_SQ)
}

/// Spot cone factor for the unit vector `l` from the surface to the light.
pub fn cone(axis: DVec3, l: DVec3, inner: f64, outer: f64) -> f64 {
    let cd = axis.dot(-l);
    let (cos_in, cos_out) = (inner.cos(), outer.cos());
    let t = ((cd - cos_out) / (cos_in - cos_out).max(MIN_CONE_SPAN)).clamp(0.0, 1.0);
    t * t
}

/// The Phong specular factor, with the gating of `docs/LIGHTING.md`.
pub fn specular_factor(n: DVec3, l: DVec3, v: DVec3, shininess: f64) -> f64 {
    let ndl = n.dot(l);
    if ndl <= 0.0 {
        return 0.0;
    }
    let r = 2.0 * ndl * n - l;
    let rv = r.dot(v).min(1.0);
    if rv > 0.0 { rv.powf(shininess) } else { 0.0 }
}

/// The unit vector `L` from `p` towards the light and the factor `att · cone`.
pub fn incidence(light: &RefLight, p: DVec3, n: DVec3) -> (DVec3, f64) {
    match light.kind {
        RefLightKind::Directional { direction } => (-direction, 1.0),
        RefLightKind::Point { position, range } => {
            let (l, d) = to_light(position, p, n);
            (l, attenuation(d, range))
        }
        RefLightKind::Spot {
            position,
            axis,
            range,
            inner,
            outer,
        } => {
            let (l, d) = to_light(position, p, n);
            (l, attenuation(d, range) * cone(axis, l, inner, outer))
        }
    }
}

/// The contribution of one light at `p` (unit `n`, unit `v`), without ambient.
pub fn light_contribution(light: &RefLight, p: DVec3, n: DVec3, v: DVec3, m: &RefMaterial) -> DVec3 {
    let (l, factor) = incidence(light, p, n);
    let ndl = n.dot(l).max(0.0);
    let spec = specular_factor(n, l, v, m.shininess);
    factor * (m.k_d * light.diffuse * ndl + m.k_s * light.specular * spec)
}

fn to_light(position: DVec3, p: DVec3, n: DVec3) -> (DVec3, f64) {
    let to = position - p;
    let d = to.length();
    if d < MIN_LIGHT_DIST { (n, d) } else { (to / d, d) }
}

/// The full Phong equation at one surface point.
pub fn shade(p: DVec3, n: DVec3, v: DVec3, m: &RefMaterial, ambient: DVec3, lights: &[RefLight]) -> DVec3 {
    let mut c = m.k_a * ambient;
    for light in lights {
        c += light_contribution(light, p, n, v, m);
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

    use crate::gpu;

    const EPS: f64 = 1e-12;

    #[test]
    fn the_gpu_guards_are_the_contract_values_in_f32() {
        assert_eq!(DEGENERATE_SQ as f32, gpu::DEGENERATE_SQ);
        assert_eq!(MIN_DIST_SQ as f32, gpu::MIN_DIST_SQ);
        assert_eq!(MIN_CONE_SPAN as f32, gpu::MIN_CONE_SPAN);
        assert_eq!(MIN_LIGHT_DIST as f32, gpu::MIN_LIGHT_DIST);
    }

    fn close(a: DVec3, b: DVec3) {
        assert!(a.is_finite(), "{a:?} not finite");
        assert!(
            (a - b).abs().max_element() <= EPS * b.abs().max_element().max(1.0),
            "{a:?} != {b:?}"
        );
    }

    fn white(kind: RefLightKind) -> RefLight {
        RefLight {
            kind,
            diffuse: DVec3::ONE,
            specular: DVec3::ONE,
        }
    }

    fn matte(c: DVec3) -> RefMaterial {
        RefMaterial {
            k_a: c,
            k_d: c,
            k_s: DVec3::ZERO,
            shininess: 0.0,
        }
    }

    #[test]
    fn lecture_red_ball() {
        // k_a = k_d = (1,0,0), i_a = 0.25 grey, white diffuse light straight above.
        let m = matte(DVec3::X);
        let sun = white(RefLightKind::Directional {
            direction: DVec3::NEG_Y,
        });
        let top = shade(DVec3::Y, DVec3::Y, DVec3::Y, &m, DVec3::splat(0.25), &[sun]);
        close(top, DVec3::new(1.25, 0.0, 0.0));
        // 60° from the light: N·L = 0.5.
        let n = DVec3::new(3f64.sqrt() / 2.0, 0.5, 0.0);
        close(
            shade(n, n, n, &m, DVec3::splat(0.25), &[sun]),
            DVec3::new(0.75, 0.0, 0.0),
        );
        // The far side gets ambient only.
        close(
            shade(-DVec3::Y, -DVec3::Y, -DVec3::Y, &m, DVec3::splat(0.25), &[sun]),
            DVec3::new(0.25, 0.0, 0.0),
        );
    }

    #[test]
    fn point_light_inverse_square_and_window() {
        let m = matte(DVec3::ONE);
        let l = white(RefLightKind::Point {
            position: DVec3::new(0.0, 2.0, 0.0),
            range: None,
        });
        close(
            shade(DVec3::ZERO, DVec3::Y, DVec3::Y, &m, DVec3::ZERO, &[l]),
            DVec3::splat(0.25),
        );
        let l = white(RefLightKind::Point {
            position: DVec3::new(0.0, 2.0, 0.0),
            range: Some(4.0),
        });
        // window = 1 - (2/4)^4 = 15/16.
        close(
            shade(DVec3::ZERO, DVec3::Y, DVec3::Y, &m, DVec3::ZERO, &[l]),
            DVec3::splat(0.25 * 15.0 / 16.0),
        );
        // d exactly at range, and just beyond: zero.
        let at = white(RefLightKind::Point {
            position: DVec3::new(0.0, 4.0, 0.0),
            range: Some(4.0),
        });
        close(
            shade(DVec3::ZERO, DVec3::Y, DVec3::Y, &m, DVec3::ZERO, &[at]),
            DVec3::ZERO,
        );
        let beyond = white(RefLightKind::Point {
            position: DVec3::new(0.0, 4.0 + 1e-9, 0.0),
            range: Some(4.0),
        });
        close(
            shade(DVec3::ZERO, DVec3::Y, DVec3::Y, &m, DVec3::ZERO, &[beyond]),
            DVec3::ZERO,
        );
        // Sideways by 45°: N·L = cos 45°, d² = 2.
        let side = white(RefLightKind::Point {
            position: DVec3::new(1.0, 1.0, 0.0),
            range: None,
        });
        close(
            shade(DVec3::ZERO, DVec3::Y, DVec3::Y, &m, DVec3::ZERO, &[side]),
            DVec3::splat(FRAC_PI_4.cos() / 2.0),
        );
    }

    #[test]
    fn light_on_the_surface_is_large_but_finite() {
        let m = matte(DVec3::ONE);
        let on = white(RefLightKind::Point {
            position: DVec3::ZERO,
            range: None,
        });
        // d = 0: L = N, att = 1 / 1e-4.
        close(
            shade(DVec3::ZERO, DVec3::Y, DVec3::Y, &m, DVec3::ZERO, &[on]),
            DVec3::splat(1e4),
        );
        // d = 1e-6 straight above: att floor again.
        let near = white(RefLightKind::Point {
            position: DVec3::new(0.0, 1e-6, 0.0),
            range: Some(1.0),
        });
        close(
            shade(DVec3::ZERO, DVec3::Y, DVec3::Y, &m, DVec3::ZERO, &[near]),
            DVec3::splat(1e4 * (1.0 - 1e-24)),
        );
    }

    #[test]
    fn spot_cone() {
        let m = matte(DVec3::ONE);
        let spot = |inner: f64, outer: f64, x: f64| {
            let l = white(RefLightKind::Spot {
                position: DVec3::new(0.0, 1.0, 0.0),
                axis: DVec3::NEG_Y,
                range: None,
                inner,
                outer,
            });
            let p = DVec3::new(x, 0.0, 0.0);
            let d2 = 1.0 + x * x;
            shade(p, DVec3::Y, DVec3::Y, &m, DVec3::ZERO, &[l]).x * d2 * d2.sqrt() // undo att and N·L
        };
        // Inside the inner cone: full.
        assert!((spot(0.3, 0.6, 0.0) - 1.0).abs() < EPS);
        // Halfway in cos between inner and outer: t = 0.5, cone = 0.25.
        let (ci, co) = (0.3f64.cos(), 0.6f64.cos());
        let c = 0.5 * (ci + co);
        let x = (1.0 - c * c).sqrt() / c;
        assert!((spot(0.3, 0.6, x) - 0.25).abs() < 1e-9);
        // Outside: nothing.
        assert_eq!(spot(0.3, 0.6, 1.0), 0.0);
        // θ == φ: a hard edge, no NaN.
        let edge = 0.4f64;
        assert!((spot(edge, edge, edge.tan() * 0.99) - 1.0).abs() < EPS);
        assert_eq!(spot(edge, edge, edge.tan() * 1.01), 0.0);
        // φ = π/2 and an axis exactly perpendicular to L: cd = 0 = cos φ, t = 0.
        let perp = white(RefLightKind::Spot {
            position: DVec3::new(0.0, 0.0, 1.0),
            axis: DVec3::X,
            range: None,
            inner: 0.0,
            outer: FRAC_PI_2,
        });
        let c = shade(DVec3::ZERO, DVec3::Z, DVec3::Z, &m, DVec3::ZERO, &[perp]);
        assert!(c.is_finite() && c.max_element().abs() < 1e-15, "{c:?}");
    }

    #[test]
    fn specular_gating_and_exponents() {
        let n = DVec3::Y;
        let l = DVec3::new(1.0, 1.0, 0.0).normalize();
        let mirror = DVec3::new(-1.0, 1.0, 0.0).normalize();
        // R·V exactly 1.
        for a in [0.0, 1.0, 2048.0] {
            assert!((specular_factor(n, l, mirror, a) - 1.0).abs() < 1e-12);
        }
        // R·V exactly 0: 0 for every shininess, including 0 (never 0^0).
        let ortho = DVec3::new(1.0, 1.0, 0.0).normalize();
        for a in [0.0, 1.0, 2048.0] {
            assert_eq!(specular_factor(n, l, ortho, a), 0.0);
        }
        // Shininess 0 with r > 0 is 1; shininess 1 is r.
        let v = DVec3::Y;
        let r = (2.0 * n.dot(l) * n - l).dot(v);
        assert_eq!(specular_factor(n, l, v, 0.0), 1.0);
        assert!((specular_factor(n, l, v, 1.0) - r).abs() < 1e-15);
        // A surface facing away from the light has no specular, even with R·V > 0.
        assert_eq!(specular_factor(-n, l, -mirror, 0.0), 0.0);
        // The lecture's min(0, R·E) bug would give no highlight at all: check we have one.
        let m = RefMaterial {
            k_a: DVec3::ZERO,
            k_d: DVec3::ZERO,
            k_s: DVec3::ONE,
            shininess: 16.0,
        };
        let sun = white(RefLightKind::Directional { direction: -l });
        close(shade(DVec3::ZERO, n, mirror, &m, DVec3::ZERO, &[sun]), DVec3::ONE);
    }

    #[test]
    fn grazing_and_back_faces() {
        let m = RefMaterial {
            k_a: DVec3::ZERO,
            k_d: DVec3::ONE,
            k_s: DVec3::ONE,
            shininess: 8.0,
        };
        for eps in [1e-7, 0.0, -1e-7] {
            let dir = -DVec3::new(1.0, eps, 0.0).normalize();
            let sun = white(RefLightKind::Directional { direction: dir });
            let c = shade(DVec3::ZERO, DVec3::Y, DVec3::Y, &m, DVec3::ZERO, &[sun]);
            assert!(c.is_finite());
            let expect = (-dir).dot(DVec3::Y).max(0.0);
            // Diffuse equals N·L; the specular r^8 is negligible here (R·V ≈ 1e-7).
            assert!((c.x - expect).abs() < 1e-15, "eps {eps}: {c:?}");
        }
        // A back face (normal away from the light): ambient only.
        let sun = white(RefLightKind::Directional { direction: DVec3::Y });
        close(
            shade(DVec3::ZERO, DVec3::Y, DVec3::Y, &m, DVec3::splat(0.1), &[sun]),
            DVec3::ZERO,
        );
    }

    #[test]
    fn degenerate_inputs() {
        // Camera at P: V = N.
        assert_eq!(view_vector(DVec3::ONE, DVec3::ONE, DVec3::Z), DVec3::Z);
        // Orthographic: V = −forward everywhere, even at the camera's position.
        let ortho = RefView::Orthographic {
            forward: DVec3::new(0.0, -1.0, 0.0),
        };
        for p in [DVec3::ZERO, DVec3::new(5.0, -3.0, 1e5), DVec3::new(-2.0, 0.0, 0.0)] {
            assert_eq!(ortho.view_vector(p, DVec3::X), DVec3::Y);
        }
        let persp = RefView::Perspective { eye: DVec3::Y };
        assert_eq!(persp.view_vector(DVec3::ZERO, DVec3::X), DVec3::Y);
        // A zero normal falls back to the face normal; a denormal component is fine.
        assert_eq!(surface_normal(DVec3::ZERO, DVec3::new(0.0, 2.0, 0.0)), DVec3::Y);
        let n = surface_normal(DVec3::new(1e-310, 1.0, 0.0), DVec3::X);
        assert!(n.is_finite() && (n.length() - 1.0).abs() < 1e-15);
        // Intensity 1e6 stays finite and linear.
        let m = matte(DVec3::ONE);
        let hot = RefLight {
            kind: RefLightKind::Point {
                position: DVec3::new(0.0, 10.0, 0.0),
                range: None,
            },
            diffuse: DVec3::splat(1e6),
            specular: DVec3::splat(1e6),
        };
        close(
            shade(DVec3::ZERO, DVec3::Y, DVec3::Y, &m, DVec3::ZERO, &[hot]),
            DVec3::splat(1e4),
        );
        // No lights: ambient only.
        close(
            shade(DVec3::ZERO, DVec3::Y, DVec3::Y, &m, DVec3::splat(0.3), &[]),
            DVec3::splat(0.3),
        );
    }

    #[test]
    fn diffuse_and_specular_colours_are_separate() {
        let m = RefMaterial {
            k_a: DVec3::ZERO,
            k_d: DVec3::ONE,
            k_s: DVec3::ONE,
            shininess: 1.0,
        };
        let l = RefLight {
            kind: RefLightKind::Directional {
                direction: DVec3::NEG_Y,
            },
            diffuse: DVec3::X,
            specular: DVec3::Z,
        };
        // N·L = 1 and R = N = V, so the result is i_d + i_s.
        close(
            shade(DVec3::ZERO, DVec3::Y, DVec3::Y, &m, DVec3::ZERO, &[l]),
            DVec3::new(1.0, 0.0, 1.0),
        );
    }
}
