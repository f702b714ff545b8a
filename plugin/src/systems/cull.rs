//! `LanternSystems::Cull`: find and validate the camera, then one pass over
//! the lights that validates each ([`crate::error`]), computes its
//! view-space bound, tests the bound against the view frustum and, for a
//! visible light, builds its GPU record. The validation and the frustum test
//! are fused on purpose: one pass over the lights was measured faster than
//! two. Output: [`PackedLights::view`] and [`VisibleLights`].

use super::{Candidate, PackedLights, ViewState, ViewportSize, VisibleLights};
use crate::cluster::{self, ClusterLayout, LightBound};
use crate::error::{self, LightingError, LightingErrors};
use crate::gpu::{GpuLight, LIGHT_DIRECTIONAL, LIGHT_POINT, LIGHT_SPOT, MIN_CONE_SPAN};
use crate::light::{DirectionalLight, PointLight, SpotLight, peak_intensity};
use crate::settings::{LightingSettings, LightingStats};
use crate::transform::{Camera, GlobalTransform};
use bevy_ecs::prelude::*;
use glam::{DVec3, Mat4, Vec3};
use std::time::Instant;

/// `Cull`: the camera's view, and every valid light whose bound touches the
/// frustum, with its GPU record. An invalid camera is reported and gives no
/// view (nothing is drawn); an invalid light is reported and left out.
#[allow(clippy::too_many_arguments)]
pub fn cull_lights(
    settings: Res<LightingSettings>,
    size: Res<ViewportSize>,
    mut stats: ResMut<LightingStats>,
    mut errors: ResMut<LightingErrors>,
    mut packed: ResMut<PackedLights>,
    mut visible: ResMut<VisibleLights>,
    cameras: Query<(Entity, &Camera, &GlobalTransform)>,
    directional: Query<(Entity, &DirectionalLight, &GlobalTransform)>,
    points: Query<(Entity, Ref<PointLight>, &GlobalTransform)>,
    spots: Query<(Entity, &SpotLight, &GlobalTransform)>,
    mut bad_exposure: Local<Option<u32>>,
) {
    let start = Instant::now();
    *stats = LightingStats {
        surface: stats.surface,
        ..LightingStats::default()
    };
    errors.end_frame();
    visible.clear();
    let previous = packed.view.take();
    packed.view = cameras
        .iter()
        .next()
        .and_then(|(e, c, t)| checked_view(e, c, t, &settings, *size, previous, &mut errors));
    stats.lights_seen = directional.iter().len() + points.iter().len() + spots.iter().len();
    let Some(view) = &packed.view else { return };
    let mut pass = LightPass {
        view,
        exposure: checked_exposure(settings.exposure, &mut bad_exposure).0,
        e_min: settings.min_irradiance,
        visible: &mut visible,
        errors: &mut errors,
        invalid: 0,
    };
    pass.directional(&directional);
    pass.points(&points);
    pass.spots(&spots);
    let invalid = pass.invalid;
    stats.lights_invalid = invalid;
    stats.lights_valid = stats.lights_seen - invalid;
    stats.lights_visible = visible.directional.len() + visible.candidates.len();
    stats.timings.cull = start.elapsed();
}

/// One frame's pass over the lights: what every light is tested against,
/// and where the visible ones and the errors go.
struct LightPass<'a> {
    view: &'a ViewState,
    exposure: f32,
    e_min: f32,
    visible: &'a mut VisibleLights,
    errors: &'a mut LightingErrors,
    invalid: usize,
}

impl LightPass<'_> {
    fn reject(&mut self, e: LightingError) {
        self.invalid += 1;
        self.errors.report(e);
    }

    /// Directional lights are always visible: validate and pack.
    fn directional(&mut self, lights: &Query<(Entity, &DirectionalLight, &GlobalTransform)>) {
        for (entity, l, t) in lights {
            let checked = error::validate_directional(entity, l, t).and_then(|dir| {
                let l = l.exposed(self.exposure);
                let gpu = GpuLight {
                    kind: LIGHT_DIRECTIONAL,
                    direction: dir.to_array(),
                    diffuse: l.diffuse.to_array(),
                    specular: l.specular.to_array(),
                    ..Default::default()
                };
                error::validate_gpu_light(entity, &gpu).map(|()| gpu)
            });
            match checked {
                Ok(gpu) => {
                    self.visible.directional.push(gpu);
                    self.visible.directional_entities.push(entity);
                }
                Err(e) => self.reject(e),
            }
        }
    }

    fn points(&mut self, lights: &Query<(Entity, Ref<PointLight>, &GlobalTransform)>) {
        let (view, exposure) = (self.view, self.exposure);
        for (entity, light, t) in lights {
            // A light whose component is unchanged and was valid only needs its position checked.
            let check = if light.is_changed() || (!self.errors.is_empty() && self.errors.get(entity).is_some()) {
                error::validate_point(entity, &light, t)
            } else {
                error::validate_position(entity, t)
            };
            if let Err(e) = check {
                self.reject(e);
                continue;
            }
            let intensity = peak_intensity(light.diffuse, light.specular) * exposure;
            if !error::exposed_ok(intensity) {
                self.reject(error::exposed_too_large(entity, intensity));
                continue;
            }
            let pos = relative(t.translation(), view.origin);
            let bound = LightBound::point(view.view_rotation * pos, reach(light.range, intensity, self.e_min));
            let considered = self.consider(entity, bound, intensity, || {
                let l = light.exposed(exposure);
                GpuLight {
                    position: pos.to_array(),
                    kind: LIGHT_POINT,
                    inv_range: l.range.map_or(0.0, |r| 1.0 / r),
                    diffuse: l.diffuse.to_array(),
                    specular: l.specular.to_array(),
                    ..Default::default()
                }
            });
            if let Err(e) = considered {
                self.reject(e);
            }
        }
    }

    fn spots(&mut self, lights: &Query<(Entity, &SpotLight, &GlobalTransform)>) {
        let view = self.view;
        for (entity, l, t) in lights {
            let axis = match error::validate_spot(entity, l, t) {
                Ok(axis) => axis,
                Err(e) => {
                    self.reject(e);
                    continue;
                }
            };
            let l = &l.exposed(self.exposure);
            let intensity = peak_intensity(l.diffuse, l.specular);
            if !error::exposed_ok(intensity) {
                self.reject(error::exposed_too_large(entity, intensity));
                continue;
            }
            let pos = relative(t.translation(), view.origin);
            let r = reach(l.range, intensity, self.e_min);
            let bound = LightBound::spot(view.view_rotation * pos, view.view_rotation * axis, r, l.outer_angle);
            let considered = self.consider(entity, bound, intensity, || {
                let (cos_in, cos_out) = (l.inner_angle.cos(), l.outer_angle.cos());
                GpuLight {
                    position: pos.to_array(),
                    kind: LIGHT_SPOT,
                    direction: axis.to_array(),
                    inv_range: l.range.map_or(0.0, |r| 1.0 / r),
                    diffuse: l.diffuse.to_array(),
                    cos_outer: cos_out,
                    specular: l.specular.to_array(),
                    inv_cone_span: 1.0 / (cos_in - cos_out).max(MIN_CONE_SPAN),
                }
            });
            if let Err(e) = considered {
                self.reject(e);
            }
        }
    }

    /// Keeps a validated point or spot light if its bound touches the frustum
    /// and its GPU record is in range. Its score is the perspective estimate;
    /// `Rank` replaces it for an orthographic view.
    fn consider(
        &mut self,
        entity: Entity,
        bound: LightBound,
        intensity: f32,
        gpu: impl FnOnce() -> GpuLight,
    ) -> Result<(), LightingError> {
        let layout = &self.view.layout;
        if layout.sphere_visible(bound.center, bound.radius) {
            let gpu = gpu();
            error::validate_gpu_light(entity, &gpu)?;
            self.visible.candidates.push(Candidate {
                score: cluster::contribution_estimate(intensity, &bound, layout.near),
                key: entity.to_bits(),
                entity,
                gpu,
                bound,
                intensity,
            });
        }
        Ok(())
    }
}

fn camera_view(
    cam: &Camera,
    t: &GlobalTransform,
    settings: &LightingSettings,
    size: ViewportSize,
    previous: Option<ViewState>,
) -> ViewState {
    let aspect = size.width.max(1) as f32 / size.height.max(1) as f32;
    let (_, rotation, translation) = t.to_scale_rotation_translation();
    let rotation = rotation.normalize();
    let view_rotation = cluster::view_rotation(rotation);
    let view = Mat4::from_mat3(view_rotation);
    // The cluster bounds depend on the projection only: reuse them while it is unchanged.
    let layout = match previous {
        Some(v) if v.layout.fits_camera(&settings.grid, cam, aspect) => v.layout,
        _ => ClusterLayout::for_camera(&settings.grid, cam, aspect),
    };
    ViewState {
        origin: translation.as_dvec3(),
        view_rotation,
        forward: (rotation * Vec3::NEG_Z).normalize(),
        view_proj: cam.projection(aspect) * view,
        layout,
    }
}

/// The view of a valid camera; an invalid one is reported and gives no view.
/// Out of line: it runs once per frame, and keeps the light loops as they were.
#[inline(never)]
fn checked_view(
    entity: Entity,
    cam: &Camera,
    t: &GlobalTransform,
    settings: &LightingSettings,
    size: ViewportSize,
    previous: Option<ViewState>,
    errors: &mut LightingErrors,
) -> Option<ViewState> {
    let view = error::validate_camera(entity, cam, t).and_then(|()| {
        let view = camera_view(cam, t, settings, size, previous);
        let finite = view.view_proj.is_finite() && view.forward.is_finite() && view.origin.is_finite();
        finite.then_some(view).ok_or(error::LightingError::InvalidCamera {
            entity,
            field: "Camera.near",
            expected: "must keep the projection finite (too small for the far plane)",
            value: cam.near,
        })
    });
    view.map_err(|e| errors.report(e)).ok()
}

/// `p − origin`, rounded once to f32. The origin is the camera's f32
/// translation, so a single f32 subtraction gives exactly the correctly rounded
/// difference that f64 would.
fn relative(p: Vec3, origin: DVec3) -> Vec3 {
    p - origin.as_vec3()
}

fn reach(range: Option<f32>, intensity: f32, e_min: f32) -> f32 {
    range.unwrap_or_else(|| (intensity / e_min.max(f32::MIN_POSITIVE)).sqrt())
}

/// The exposure to shade with: `exposure` if it is finite and ≥ 0, else 1.0.
/// A bad value is logged when it first appears (`last_bad` holds its bits),
/// not every frame; the returned flag says whether this call logged.
pub(super) fn checked_exposure(exposure: f32, last_bad: &mut Option<u32>) -> (f32, bool) {
    if exposure.is_finite() && exposure >= 0.0 {
        *last_bad = None;
        return (exposure, false);
    }
    if *last_bad == Some(exposure.to_bits()) {
        return (1.0, false);
    }
    log::warn!("lantern: LightingSettings::exposure {exposure} is not a finite value >= 0; using 1.0");
    *last_bad = Some(exposure.to_bits());
    (1.0, true)
}

#[cfg(test)]
mod tests {
    use super::checked_exposure;

    #[test]
    fn a_bad_exposure_is_replaced_and_logged_once() {
        let mut last = None;
        assert_eq!(checked_exposure(2.0, &mut last), (2.0, false));
        assert_eq!(checked_exposure(f32::NAN, &mut last), (1.0, true), "first frame logs");
        for _ in 0..3 {
            assert_eq!(
                checked_exposure(f32::NAN, &mut last),
                (1.0, false),
                "later frames do not"
            );
        }
        assert_eq!(
            checked_exposure(-1.0, &mut last),
            (1.0, true),
            "a different bad value logs"
        );
        assert_eq!(checked_exposure(0.5, &mut last), (0.5, false));
        assert_eq!(
            checked_exposure(-1.0, &mut last),
            (1.0, true),
            "bad again after a good value logs"
        );
    }
}
