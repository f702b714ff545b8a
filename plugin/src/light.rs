//! Light components and the scene's ambient term.
//!
//! Every light carries a **diffuse** colour `i_d` and a **specular** colour
//! `i_s` (linear RGB, unitless shading range). The two can differ. Positions
//! and directions come from the entity's `GlobalTransform` (each light
//! requires a [`Transform`], so it can be parented with `ChildOf` and follows
//! its parent in the same frame): point and spot lights sit at its
//! translation, and spot and directional lights shine down its local −Z (the
//! glTF convention). Scale never changes a light's colour, range or cone; a
//! parent's scale moves a child light as it moves any child.
//!
//! See `docs/LIGHTING.md` (mirrored in [`crate::reference`]) for the exact
//! equations.

use crate::transform::Transform;
use bevy_ecs::prelude::*;
use glam::Vec3;

/// The scene's ambient light `i_a`. One per world; it belongs to the scene,
/// not to any single light. Default: black (no ambient).
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct AmbientLight {
    /// Ambient intensity `i_a`, linear RGB.
    pub color: Vec3,
}

impl Default for AmbientLight {
    fn default() -> Self {
        Self { color: Vec3::ZERO }
    }
}

/// A light infinitely far away, shining down its transform's local −Z.
/// No attenuation and no cone.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
#[require(Transform)]
pub struct DirectionalLight {
    /// Diffuse colour `i_d`.
    pub diffuse: Vec3,
    /// Specular colour `i_s`.
    pub specular: Vec3,
}

impl DirectionalLight {
    /// A light whose diffuse and specular colours are both `color`.
    pub fn new(color: Vec3) -> Self {
        Self {
            diffuse: color,
            specular: color,
        }
    }

    /// Replaces the specular colour.
    pub fn with_specular(mut self, specular: Vec3) -> Self {
        self.specular = specular;
        self
    }
}

/// An omnidirectional punctual light at its transform's translation.
///
/// Attenuation is `window(d) / max(d², 1e-4)` with the KHR_lights_punctual
/// window `clamp(1 − (d/range)⁴, 0, 1)`. With `range: None` the window is 1
/// and the light is culled at `r_cull = sqrt(max_channel(i_d, i_s) / E_min)`
/// (see [`LightingSettings::min_irradiance`](crate::LightingSettings)).
#[derive(Component, Clone, Copy, Debug, PartialEq)]
#[require(Transform)]
// A per-table "latest change" tick, so `Cull` passes over a table none of
// whose lights changed without reading their change ticks.
#[component(summary_tick)]
pub struct PointLight {
    /// Diffuse colour `i_d`.
    pub diffuse: Vec3,
    /// Specular colour `i_s`.
    pub specular: Vec3,
    /// Range in world units; `None` is infinite.
    pub range: Option<f32>,
}

impl PointLight {
    /// A light of infinite range whose diffuse and specular colours are both `color`.
    pub fn new(color: Vec3) -> Self {
        Self {
            diffuse: color,
            specular: color,
            range: None,
        }
    }

    /// Sets a finite range.
    pub fn with_range(mut self, range: f32) -> Self {
        self.range = Some(range);
        self
    }

    /// Replaces the specular colour.
    pub fn with_specular(mut self, specular: Vec3) -> Self {
        self.specular = specular;
        self
    }
}

/// A punctual light with a cone, shining down its transform's local −Z.
///
/// The cone factor is `t²` with
/// `t = clamp((cos α − cos φ) / max(cos θ − cos φ, 1e-4), 0, 1)`, where `α` is
/// the angle from the axis. `θ == φ` is a hard edge (accepted: Blender writes
/// it). Valid angles satisfy `0 ≤ θ ≤ φ ≤ π/2`.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
#[require(Transform)]
// A per-table "latest change" tick, so `Cull` passes over a table none of
// whose lights changed without reading their change ticks.
#[component(summary_tick)]
pub struct SpotLight {
    /// Diffuse colour `i_d`.
    pub diffuse: Vec3,
    /// Specular colour `i_s`.
    pub specular: Vec3,
    /// Range in world units; `None` is infinite.
    pub range: Option<f32>,
    /// Inner half-angle θ in radians: full intensity inside it.
    pub inner_angle: f32,
    /// Outer half-angle φ in radians: no light past it.
    pub outer_angle: f32,
}

impl SpotLight {
    /// A spot light of infinite range with the glTF default cone (θ = 0, φ = π/4).
    pub fn new(color: Vec3) -> Self {
        Self {
            diffuse: color,
            specular: color,
            range: None,
            inner_angle: 0.0,
            outer_angle: std::f32::consts::FRAC_PI_4,
        }
    }

    /// Sets the inner and outer half-angles, in radians.
    pub fn with_angles(mut self, inner: f32, outer: f32) -> Self {
        self.inner_angle = inner;
        self.outer_angle = outer;
        self
    }

    /// Sets a finite range.
    pub fn with_range(mut self, range: f32) -> Self {
        self.range = Some(range);
        self
    }

    /// Replaces the specular colour.
    pub fn with_specular(mut self, specular: Vec3) -> Self {
        self.specular = specular;
        self
    }
}

macro_rules! impl_exposed {
    ($($t:ty),*) => {$(
        impl $t {
            /// The same light with both colours scaled by `exposure`.
            pub fn exposed(&self, exposure: f32) -> Self {
                if exposure == 1.0 {
                    return *self;
                }
                // The update is empty for the directional light, which has no other fields.
                #[allow(clippy::needless_update)]
                Self { diffuse: self.diffuse * exposure, specular: self.specular * exposure, ..*self }
            }
        }
    )*};
}
impl_exposed!(DirectionalLight, PointLight, SpotLight);

/// The largest channel of the two colours: the light's peak intensity.
pub(crate) fn peak_intensity(diffuse: Vec3, specular: Vec3) -> f32 {
    diffuse.max(specular).max_element()
}
