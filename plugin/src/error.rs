//! Validation of lights and materials: where bad scene input is stopped.
//!
//! Implements the "Invalid input" rules of `docs/LIGHTING.md`. The one
//! setting that can be out of range, [`LightingSettings::exposure`](crate::LightingSettings::exposure),
//! is not an entity's: `Cull` checks it where it is used, shades with 1.0
//! instead of a bad value and logs that once. A rejected
//! light or material is left out of the frame, counted in
//! [`LightingStats`](crate::LightingStats), recorded in [`LightingErrors`] and
//! logged once (not every frame). Nothing else is affected, so the GPU may
//! assume finite maths. A rejected camera is handled the same way, and
//! without a valid camera no frame is drawn.

use crate::gpu::{GpuLight, GpuObject};
use crate::light::{DirectionalLight, PointLight, SpotLight};
use crate::material::{MAX_SHININESS, PhongMaterial};
use crate::transform::{Camera, GlobalTransform};
use bevy_ecs::prelude::*;
use glam::Vec3;
use std::collections::HashMap;
use std::f32::consts::FRAC_PI_2;

/// The largest colour channel accepted: light colours (before and after the
/// exposure), material coefficients and the ambient colour. With it, every
/// sum the shader forms stays far inside f32: at most 1e12 × 1e12 × 1e4
/// (`1 / MIN_DIST_SQ`) × 2 terms per light × 1,025 lights ≈ 2e31.
pub const MAX_COLOR: f32 = 1e12;

/// The largest camera-relative coordinate accepted: a light's position and
/// each entry of a drawable's camera-relative model matrix. Squared distances
/// then stay below about 1.2e37, inside f32.
pub const MAX_DISTANCE: f32 = 1e18;

/// Why a light or material was rejected. Each variant names the entity and the field.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LightingError {
    /// A NaN or ±Inf value.
    #[error("entity {entity}: field `{field}` is not finite")]
    NonFinite {
        /// The offending entity.
        entity: Entity,
        /// The field, e.g. `PointLight.diffuse` or `GlobalTransform.translation`.
        field: &'static str,
    },
    /// A colour with a negative channel.
    #[error("entity {entity}: colour `{field}` is negative ({value:?})")]
    NegativeColor {
        /// The offending entity.
        entity: Entity,
        /// The field.
        field: &'static str,
        /// The colour given.
        value: Vec3,
    },
    /// A range ≤ 0.
    #[error("entity {entity}: `{field}` must be > 0, got {value}")]
    NonPositiveRange {
        /// The offending entity.
        entity: Entity,
        /// The field.
        field: &'static str,
        /// The range given.
        value: f32,
    },
    /// Shininess outside `[0, 2048]`.
    #[error("entity {entity}: `PhongMaterial.shininess` must be in [0, 2048], got {value}")]
    ShininessOutOfRange {
        /// The offending entity.
        entity: Entity,
        /// The shininess given.
        value: f32,
    },
    /// A light direction of zero length (a degenerate rotation).
    #[error("entity {entity}: `{field}` gives a zero-length light direction")]
    ZeroDirection {
        /// The offending entity.
        entity: Entity,
        /// The field the direction comes from.
        field: &'static str,
    },
    /// Finite inputs whose GPU record is not finite: a colour times the
    /// exposure, `1 / range`, or a position (or model matrix) made relative to
    /// the camera, past `f32::MAX`.
    #[error("entity {entity}: `{field}` overflows f32 in the GPU record (after exposure, 1/range or camera-relative)")]
    Overflow {
        /// The offending entity.
        entity: Entity,
        /// The field, e.g. `PointLight.diffuse`.
        field: &'static str,
    },
    /// A finite value past the magnitude limits ([`MAX_COLOR`], [`MAX_DISTANCE`]).
    #[error("entity {entity}: `{field}` is {value:e}, past the limit {limit:e}")]
    TooLarge {
        /// The offending entity.
        entity: Entity,
        /// The field, e.g. `PointLight.diffuse`.
        field: &'static str,
        /// The largest magnitude found.
        value: f32,
        /// The limit it passed.
        limit: f32,
    },
    /// Spot angles outside `0 ≤ inner ≤ outer ≤ π/2`.
    #[error("entity {entity}: spot angles need 0 <= inner <= outer <= pi/2, got inner {inner}, outer {outer}")]
    InvalidConeAngles {
        /// The offending entity.
        entity: Entity,
        /// θ given.
        inner: f32,
        /// φ given.
        outer: f32,
    },
    /// A camera parameter out of range (the frame is not drawn from it).
    #[error("entity {entity}: `{field}` {expected}, got {value}")]
    InvalidCamera {
        /// The camera entity.
        entity: Entity,
        /// The field, e.g. `Camera.near`.
        field: &'static str,
        /// What the field must be.
        expected: &'static str,
        /// The value given.
        value: f32,
    },
}

impl LightingError {
    /// The entity the error is about.
    pub fn entity(&self) -> Entity {
        match *self {
            Self::NonFinite { entity, .. }
            | Self::NegativeColor { entity, .. }
            | Self::NonPositiveRange { entity, .. }
            | Self::ShininessOutOfRange { entity, .. }
            | Self::ZeroDirection { entity, .. }
            | Self::InvalidConeAngles { entity, .. }
            | Self::Overflow { entity, .. }
            | Self::TooLarge { entity, .. }
            | Self::InvalidCamera { entity, .. } => entity,
        }
    }
}

/// The errors standing after the last frame, by entity: what that frame's
/// `Cull` and `Objects` reported. An entry is logged when it first appears,
/// and removed at the end of the first frame that does not report it again
/// (the entity was fixed or despawned), so after a frame the table is that
/// frame's errors. A frame without a valid camera validates no light or
/// material and keeps every standing error.
#[derive(Resource, Default, Debug)]
pub struct LightingErrors {
    /// By [`Source`]: the lights' (and the camera's), then the drawables'.
    current: [HashMap<Entity, LightingError>; 2],
    seen_this_frame: Vec<(Entity, Source)>,
}

/// Which stage's check an error comes from: an entity that is both a light
/// and a drawable can have one of each, and each stands (and is logged) on
/// its own.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
enum Source {
    /// `Cull`: a light or the camera.
    View,
    /// `Objects`: a drawable's material or transform.
    Object,
}

impl LightingErrors {
    /// The standing error for an entity, if any: its light's (or camera's)
    /// error if it has one, else its drawable's.
    pub fn get(&self, entity: Entity) -> Option<&LightingError> {
        self.current.iter().find_map(|m| m.get(&entity))
    }

    /// The standing error of the light (or camera) `entity`, if any.
    pub(crate) fn light_error(&self, entity: Entity) -> Option<&LightingError> {
        self.current[Source::View as usize].get(&entity)
    }

    /// Whether a light (or the camera) has a standing error.
    pub(crate) fn has_light_errors(&self) -> bool {
        !self.current[Source::View as usize].is_empty()
    }

    /// Every standing error.
    pub fn iter(&self) -> impl Iterator<Item = &LightingError> {
        self.current.iter().flat_map(HashMap::values)
    }

    /// Number of standing errors.
    pub fn len(&self) -> usize {
        self.current.iter().map(HashMap::len).sum()
    }

    /// Whether there is no standing error.
    pub fn is_empty(&self) -> bool {
        self.current.iter().all(HashMap::is_empty)
    }

    /// Records a light's or the camera's error (`Cull`); logs it only if it
    /// is new for this entity.
    pub(crate) fn report(&mut self, error: LightingError) {
        self.record(Source::View, error);
    }

    /// Records a drawable's error (`Objects`); logs it only if it is new for this entity.
    pub(crate) fn report_object(&mut self, error: LightingError) {
        self.record(Source::Object, error);
    }

    fn record(&mut self, source: Source, error: LightingError) {
        let entity = error.entity();
        self.seen_this_frame.push((entity, source));
        let map = &mut self.current[source as usize];
        if map.get(&entity) != Some(&error) {
            log::warn!("lantern: {error}; it is left out of the frame");
            map.insert(entity, error);
        }
    }

    /// Keeps every standing error for one more frame: for a frame that
    /// validates no light (no valid camera), so that a light's error does not
    /// lapse while nothing looks at it. (The fused pass validates an unchanged
    /// light in full only while it has a standing error.)
    pub(crate) fn keep_standing(&mut self) {
        for (map, source) in self.current.iter().zip([Source::View, Source::Object]) {
            self.seen_this_frame.extend(map.keys().map(|&e| (e, source)));
        }
    }

    /// Ends a frame, after every system that reports (`Objects` is the
    /// last): forgets the errors this frame did not report (fixed or despawned).
    pub(crate) fn end_frame(&mut self) {
        let standing = self.len();
        let seen = &mut self.seen_this_frame;
        if !seen.is_empty() || standing > 0 {
            // Every key seen is standing, so once the repeats are gone (an
            // error reported twice, or kept standing after a new camera
            // error), equal counts mean that every standing error was seen.
            seen.sort_unstable();
            seen.dedup();
            if seen.len() != standing {
                for (map, source) in self.current.iter_mut().zip([Source::View, Source::Object]) {
                    map.retain(|&e, _| seen.binary_search(&(e, source)).is_ok());
                }
            }
        }
        seen.clear();
    }
}

fn finite3(entity: Entity, field: &'static str, v: Vec3) -> Result<(), LightingError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(LightingError::NonFinite { entity, field })
    }
}

fn color(entity: Entity, field: &'static str, v: Vec3) -> Result<(), LightingError> {
    finite3(entity, field, v)?;
    if v.min_element() < 0.0 {
        return Err(LightingError::NegativeColor {
            entity,
            field,
            value: v,
        });
    }
    at_most(entity, field, v.max_element(), MAX_COLOR)
}

fn at_most(entity: Entity, field: &'static str, value: f32, limit: f32) -> Result<(), LightingError> {
    if value > limit {
        return Err(LightingError::TooLarge {
            entity,
            field,
            value,
            limit,
        });
    }
    Ok(())
}

/// The largest magnitude in `values`.
fn max_abs(values: &[f32]) -> f32 {
    values.iter().fold(0.0, |m: f32, v| m.max(v.abs()))
}

fn range(entity: Entity, field: &'static str, r: Option<f32>) -> Result<(), LightingError> {
    match r {
        None => Ok(()),
        Some(r) if !r.is_finite() => Err(LightingError::NonFinite { entity, field }),
        Some(r) if r <= 0.0 => Err(LightingError::NonPositiveRange {
            entity,
            field,
            value: r,
        }),
        Some(_) => Ok(()),
    }
}

/// Checks the direction a transform gives (its −Z) and returns it normalized.
fn direction(entity: Entity, t: &GlobalTransform) -> Result<Vec3, LightingError> {
    let d = crate::transform::forward(t);
    if !d.is_finite() {
        return Err(LightingError::NonFinite {
            entity,
            field: "GlobalTransform.rotation",
        });
    }
    if d.length_squared() < 1e-12 {
        return Err(LightingError::ZeroDirection {
            entity,
            field: "GlobalTransform.rotation",
        });
    }
    Ok(d.normalize())
}

/// Validates a camera: `fov_y` in (0, π) (perspective) or `ortho_half_height`
/// finite and > 0 (orthographic), `near` finite and > 0 (perspective) or ≥ 0
/// (orthographic), `far` finite and > `near`, and a finite transform.
pub fn validate_camera(entity: Entity, cam: &Camera, t: &GlobalTransform) -> Result<(), LightingError> {
    let bad = |field, expected, value| {
        Err(LightingError::InvalidCamera {
            entity,
            field,
            expected,
            value,
        })
    };
    match cam.ortho_half_height {
        Some(h) if !(h.is_finite() && h > 0.0) => return bad("Camera.ortho_half_height", "must be finite and > 0", h),
        None if !(cam.fov_y.is_finite() && cam.fov_y > 0.0 && cam.fov_y < std::f32::consts::PI) => {
            return bad("Camera.fov_y", "must be in (0, pi)", cam.fov_y);
        }
        _ => {}
    }
    if cam.is_orthographic() {
        if !(cam.near.is_finite() && cam.near >= 0.0) {
            return bad("Camera.near", "must be finite and >= 0 (orthographic)", cam.near);
        }
    } else if !(cam.near.is_finite() && cam.near > 0.0) {
        return bad("Camera.near", "must be finite and > 0 (perspective)", cam.near);
    }
    if !(cam.far.is_finite() && cam.far > cam.near) {
        return bad("Camera.far", "must be finite and > near", cam.far);
    }
    position(entity, t)?;
    let (_, rotation, _) = t.to_scale_rotation_translation();
    if !rotation.is_finite() {
        return Err(LightingError::NonFinite {
            entity,
            field: "GlobalTransform.rotation",
        });
    }
    Ok(())
}

/// Validates only a light's position (what changes every frame for a moving light).
pub fn validate_position(entity: Entity, t: &GlobalTransform) -> Result<(), LightingError> {
    position(entity, t)
}

fn position(entity: Entity, t: &GlobalTransform) -> Result<(), LightingError> {
    // The same test as `finite3`'s, on the translation as a `Vec3A`: one
    // vector compare and a mask, where `Vec3::is_finite` tested each
    // coordinate's bits in turn (about 17 instructions, on every light
    // `Cull` visits): scene 2's `Cull` 5% fewer instructions, 0–4% faster (median 1.7%)
    // within one process (`benches/results/2026-12-25/position-check-vec3a.txt`).
    if t.translation_vec3a().is_finite() {
        Ok(())
    } else {
        Err(LightingError::NonFinite {
            entity,
            field: "GlobalTransform.translation",
        })
    }
}

/// Validates only a spot light's position and direction (what changes every
/// frame for a moving or turning light); returns its unit axis. The checks
/// and their order are the last two of [`validate_spot`].
pub fn validate_spot_placement(entity: Entity, t: &GlobalTransform) -> Result<Vec3, LightingError> {
    position(entity, t)?;
    direction(entity, t)
}

/// Validates a directional light; returns its unit direction of travel.
pub fn validate_directional(entity: Entity, l: &DirectionalLight, t: &GlobalTransform) -> Result<Vec3, LightingError> {
    color(entity, "DirectionalLight.diffuse", l.diffuse)?;
    color(entity, "DirectionalLight.specular", l.specular)?;
    direction(entity, t)
}

/// Validates a point light.
pub fn validate_point(entity: Entity, l: &PointLight, t: &GlobalTransform) -> Result<(), LightingError> {
    color(entity, "PointLight.diffuse", l.diffuse)?;
    color(entity, "PointLight.specular", l.specular)?;
    range(entity, "PointLight.range", l.range)?;
    position(entity, t)
}

/// Validates a spot light; returns its unit axis.
pub fn validate_spot(entity: Entity, l: &SpotLight, t: &GlobalTransform) -> Result<Vec3, LightingError> {
    color(entity, "SpotLight.diffuse", l.diffuse)?;
    color(entity, "SpotLight.specular", l.specular)?;
    range(entity, "SpotLight.range", l.range)?;
    if !l.inner_angle.is_finite() {
        return Err(LightingError::NonFinite {
            entity,
            field: "SpotLight.inner_angle",
        });
    }
    if !l.outer_angle.is_finite() {
        return Err(LightingError::NonFinite {
            entity,
            field: "SpotLight.outer_angle",
        });
    }
    let (inner, outer) = (l.inner_angle, l.outer_angle);
    if !(0.0 <= inner && inner <= outer && outer <= FRAC_PI_2) {
        return Err(LightingError::InvalidConeAngles { entity, inner, outer });
    }
    validate_spot_placement(entity, t)
}

/// Validates a material.
pub fn validate_material(entity: Entity, m: &PhongMaterial) -> Result<(), LightingError> {
    color(entity, "PhongMaterial.k_a", m.k_a)?;
    color(entity, "PhongMaterial.k_d", m.k_d)?;
    color(entity, "PhongMaterial.k_s", m.k_s)?;
    if !m.shininess.is_finite() {
        return Err(LightingError::NonFinite {
            entity,
            field: "PhongMaterial.shininess",
        });
    }
    if !(0.0..=MAX_SHININESS).contains(&m.shininess) {
        return Err(LightingError::ShininessOutOfRange {
            entity,
            value: m.shininess,
        });
    }
    Ok(())
}

fn all_finite(values: &[f32]) -> bool {
    values.iter().all(|v| v.is_finite())
}

/// Whether a light's peak intensity after the exposure is acceptable
/// (finite and at most [`MAX_COLOR`]).
pub fn exposed_ok(intensity: f32) -> bool {
    intensity <= MAX_COLOR
}

/// The error for a light whose colour times the exposure is past
/// [`MAX_COLOR`] ([`LightingError::TooLarge`]) or overflows f32 ([`LightingError::Overflow`]).
pub fn exposed_too_large(entity: Entity, intensity: f32) -> LightingError {
    if intensity.is_finite() {
        LightingError::TooLarge {
            entity,
            field: EXPOSED,
            value: intensity,
            limit: MAX_COLOR,
        }
    } else {
        LightingError::Overflow { entity, field: EXPOSED }
    }
}

const EXPOSED: &str = "diffuse/specular × exposure";

/// Whether the error is a colour times the exposure out of range
/// ([`exposed_too_large`]): another exposure can mend it, or cause it.
pub fn follows_exposure(error: &LightingError) -> bool {
    matches!(
        error,
        LightingError::TooLarge { field: EXPOSED, .. } | LightingError::Overflow { field: EXPOSED, .. }
    )
}

/// Checks the light record the GPU reads (exposed colours, `1 / range`,
/// camera-relative position): finite inputs can still overflow there.
///
/// A record inside every limit passes one branch-free test of its four
/// 16-byte lanes, inlined into the light loops; only a record that fails it
/// goes through the field-by-field checks that name the field.
#[inline(always)]
pub fn validate_gpu_light(entity: Entity, l: &GpuLight) -> Result<(), LightingError> {
    if gpu_light_in_limits(l) {
        Ok(())
    } else {
        gpu_light_error(entity, l)
    }
}

/// Whether every field of `l` is finite, its colours at most [`MAX_COLOR`]
/// and its position at most [`MAX_DISTANCE`] in magnitude: then
/// [`gpu_light_error`] finds nothing (a NaN fails every `<=`, so it fails
/// here too). The `kind` lane is an integer; its bit patterns (0 to 3) are
/// tiny floats, within any limit.
#[inline(always)]
fn gpu_light_in_limits(l: &GpuLight) -> bool {
    use glam::Vec4;
    let [position, direction, diffuse, specular]: [Vec4; 4] = bytemuck::cast(*l);
    let color = Vec4::new(MAX_COLOR, MAX_COLOR, MAX_COLOR, f32::MAX);
    let place = Vec4::new(MAX_DISTANCE, MAX_DISTANCE, MAX_DISTANCE, f32::MAX);
    (position.abs().cmple(place)
        & direction.abs().cmple(Vec4::splat(f32::MAX))
        & diffuse.abs().cmple(color)
        & specular.abs().cmple(color))
    .all()
}

/// [`validate_gpu_light`]'s field-by-field checks, for a record outside the limits.
#[cold]
#[inline(never)]
fn gpu_light_error(entity: Entity, l: &GpuLight) -> Result<(), LightingError> {
    const POSITION: &str = "GlobalTransform.translation (camera-relative)";
    let field = if !(all_finite(&l.diffuse) && all_finite(&l.specular)) {
        EXPOSED
    } else if !all_finite(&l.position) {
        POSITION
    } else if !all_finite(&[l.inv_range, l.cos_outer, l.inv_cone_span]) || !all_finite(&l.direction) {
        "range (1 / range)"
    } else {
        at_most(
            entity,
            EXPOSED,
            max_abs(&l.diffuse).max(max_abs(&l.specular)),
            MAX_COLOR,
        )?;
        return at_most(entity, POSITION, max_abs(&l.position), MAX_DISTANCE);
    };
    Err(LightingError::Overflow { entity, field })
}

/// Checks the object record the GPU reads: its camera-relative model matrix
/// (the material was validated before).
pub fn validate_gpu_object(entity: Entity, t: &GlobalTransform, o: &GpuObject) -> Result<(), LightingError> {
    if !t.affine().is_finite() {
        return Err(LightingError::NonFinite {
            entity,
            field: "GlobalTransform",
        });
    }
    const MODEL: &str = "GlobalTransform (camera-relative model matrix)";
    if !(all_finite(o.model.as_flattened()) && all_finite(o.normal_matrix.as_flattened())) {
        return Err(LightingError::Overflow { entity, field: MODEL });
    }
    at_most(entity, MODEL, max_abs(o.model.as_flattened()), MAX_DISTANCE)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn e() -> Entity {
        Entity::from_raw_u32(7).unwrap()
    }

    /// The inlined test of the GPU record gives exactly what the
    /// field-by-field checks give, for every field set to every edge value
    /// (the limits, just past them, infinities, NaN), on point and spot records.
    #[test]
    fn the_gpu_record_fast_test_agrees_with_the_field_checks() {
        let values = [
            0.0,
            -0.0,
            1.0,
            -3.5,
            MAX_COLOR,
            MAX_COLOR * 1.001,
            -MAX_COLOR * 1.001,
            MAX_DISTANCE,
            MAX_DISTANCE * 1.001,
            -MAX_DISTANCE * 1.001,
            f32::MAX,
            f32::MIN_POSITIVE / 2.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ];
        let bases = [
            GpuLight::from_lanes([
                glam::Vec4::new(1.0, -2.0, 3.0, f32::from_bits(crate::gpu::LIGHT_POINT)),
                glam::Vec4::new(0.0, 0.0, 0.0, 0.5),
                glam::Vec4::new(1.0, 2.0, 3.0, 0.0),
                glam::Vec4::new(0.5, 0.5, 0.5, 0.0),
            ]),
            GpuLight::from_lanes([
                glam::Vec4::new(-10.0, 4.0, 0.25, f32::from_bits(crate::gpu::LIGHT_SPOT)),
                glam::Vec4::new(0.0, 0.0, -1.0, 0.0),
                glam::Vec4::new(4.0, 4.0, 4.0, 0.7),
                glam::Vec4::new(1.0, 0.0, 2.0, 12.0),
            ]),
        ];
        let mut accepted = 0;
        for base in bases {
            for field in 0..16 {
                if field == 3 {
                    continue; // `kind`, an integer
                }
                for v in values {
                    let mut floats: [f32; 16] = bytemuck::cast(base);
                    floats[field] = v;
                    let l: GpuLight = bytemuck::cast(floats);
                    let fast = validate_gpu_light(e(), &l);
                    assert_eq!(fast, gpu_light_error(e(), &l), "field {field} = {v}");
                    accepted += usize::from(gpu_light_in_limits(&l));
                }
            }
        }
        assert!(
            accepted > 100,
            "the fast test accepts the ordinary records ({accepted})"
        );
    }

    #[test]
    fn rejects_each_rule() {
        let t = GlobalTransform::IDENTITY;
        let p = PointLight::new(Vec3::ONE);
        assert!(validate_point(e(), &p, &t).is_ok());
        let bad = PointLight {
            diffuse: Vec3::new(f32::NAN, 0.0, 0.0),
            ..p
        };
        assert_eq!(
            validate_point(e(), &bad, &t),
            Err(LightingError::NonFinite {
                entity: e(),
                field: "PointLight.diffuse"
            })
        );
        let bad = PointLight {
            specular: Vec3::new(0.0, -1.0, 0.0),
            ..p
        };
        assert!(matches!(
            validate_point(e(), &bad, &t),
            Err(LightingError::NegativeColor {
                field: "PointLight.specular",
                ..
            })
        ));
        for r in [0.0, -1.0] {
            let bad = p.with_range(r);
            assert!(matches!(
                validate_point(e(), &bad, &t),
                Err(LightingError::NonPositiveRange { .. })
            ));
        }
        let bad = p.with_range(f32::INFINITY);
        assert!(matches!(
            validate_point(e(), &bad, &t),
            Err(LightingError::NonFinite {
                field: "PointLight.range",
                ..
            })
        ));
        let far = GlobalTransform::from_xyz(f32::INFINITY, 0.0, 0.0);
        assert!(matches!(
            validate_point(e(), &p, &far),
            Err(LightingError::NonFinite {
                field: "GlobalTransform.translation",
                ..
            })
        ));
        // The position alone, each coordinate non-finite in turn.
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            for axis in 0..3 {
                let mut at = Vec3::new(1.0, -2.0, f32::MAX);
                at[axis] = bad;
                let t = GlobalTransform::from_translation(at);
                assert!(matches!(
                    validate_position(e(), &t),
                    Err(LightingError::NonFinite {
                        field: "GlobalTransform.translation",
                        ..
                    })
                ));
            }
        }
        assert!(validate_position(e(), &GlobalTransform::from_xyz(f32::MAX, -f32::MAX, 0.0)).is_ok());

        let s = SpotLight::new(Vec3::ONE);
        assert!(validate_spot(e(), &s, &t).is_ok());
        assert!(
            validate_spot(e(), &s.with_angles(0.3, 0.3), &t).is_ok(),
            "inner == outer is a hard edge"
        );
        assert!(validate_spot(e(), &s.with_angles(0.0, FRAC_PI_2), &t).is_ok());
        for (i, o) in [(0.5, 0.4), (-0.1, 0.4), (0.1, 1.6)] {
            assert!(matches!(
                validate_spot(e(), &s.with_angles(i, o), &t),
                Err(LightingError::InvalidConeAngles { .. })
            ));
        }
        let zero = GlobalTransform::from_scale(Vec3::ZERO);
        assert!(matches!(
            validate_spot(e(), &s, &zero),
            Err(LightingError::ZeroDirection { .. })
        ));
        let d = DirectionalLight::new(Vec3::ONE);
        assert!(matches!(
            validate_directional(e(), &d, &zero),
            Err(LightingError::ZeroDirection { .. })
        ));

        let m = PhongMaterial::default();
        assert!(validate_material(e(), &m).is_ok());
        for a in [-1.0, 2048.5] {
            let bad = PhongMaterial { shininess: a, ..m };
            assert!(matches!(
                validate_material(e(), &bad),
                Err(LightingError::ShininessOutOfRange { .. })
            ));
        }
        assert!(validate_material(e(), &PhongMaterial { shininess: 2048.0, ..m }).is_ok());
        let msg = LightingError::NonFinite {
            entity: e(),
            field: "PointLight.diffuse",
        }
        .to_string();
        assert!(msg.contains("PointLight.diffuse"), "{msg}");
    }

    #[test]
    fn errors_are_forgotten_when_fixed() {
        let mut errs = LightingErrors::default();
        errs.report(LightingError::ZeroDirection {
            entity: e(),
            field: "x",
        });
        errs.end_frame();
        assert_eq!(errs.len(), 1);
        errs.end_frame();
        assert!(errs.is_empty());
    }

    #[test]
    fn a_light_and_a_drawable_on_one_entity_keep_an_error_each() {
        let mut errs = LightingErrors::default();
        let light = LightingError::ZeroDirection {
            entity: e(),
            field: "DirectionalLight.direction",
        };
        let material = LightingError::ShininessOutOfRange {
            entity: e(),
            value: 5000.0,
        };
        for _ in 0..3 {
            errs.report(light.clone());
            errs.report_object(material.clone());
            errs.end_frame();
            assert_eq!(errs.len(), 2);
            assert_eq!(errs.get(e()), Some(&light));
            assert_eq!(errs.light_error(e()), Some(&light));
            assert!(errs.has_light_errors());
        }
        // The light fixed: the drawable's error stands alone.
        errs.report_object(material.clone());
        errs.end_frame();
        assert_eq!(
            (errs.len(), errs.get(e()), errs.light_error(e())),
            (1, Some(&material), None)
        );
        assert!(!errs.has_light_errors());
        // One error reported twice in a frame while another is fixed: the fixed one goes.
        let other = Entity::from_raw_u32(8).unwrap();
        let light_other = LightingError::ZeroDirection {
            entity: other,
            field: "DirectionalLight.direction",
        };
        errs.report(light.clone());
        errs.report(light_other.clone());
        errs.end_frame();
        assert_eq!(errs.len(), 2);
        errs.report(light_other.clone());
        errs.report(light_other.clone());
        errs.end_frame();
        assert_eq!(errs.iter().collect::<Vec<_>>(), [&light_other]);
    }
}
