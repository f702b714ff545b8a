//! The per-frame systems, one per [`LanternSystems`](crate::LanternSystems) set,
//! in the order they run, and the resources they hand each other
//! ([`PackedLights`], [`DrawList`]).
//!
//! - [`prepare_lights`] (`Prepare`) is the long one: it finds the camera,
//!   validates every light ([`crate::error`]), computes its view-space bound
//!   and frustum-tests it in one pass over the lights, and builds the GPU
//!   record of each visible one.
//! - [`cull_lights`] (`Cull`) ranks the visible lights under the budget N.
//! - [`assign_clusters`] (`Assign`) builds the per-cluster lists.
//! - [`pack_lights`] (`Pack`) concatenates the light array and fills the frame constants.
//! - [`render_frame`] (`Render`) validates materials, builds the per-object
//!   constants, uploads and draws.
//!
//! The maths (bounds, ranking, assignment) lives in [`crate::cluster`]; these
//! systems move data between the ECS and it.

use crate::cluster::{self, ClusterLayout, ClusterLists, LightBound};
use crate::error::{self, LightingErrors};
use crate::gpu::{GpuFrame, GpuLight, GpuObject, LIGHT_DIRECTIONAL, LIGHT_POINT, LIGHT_SPOT, MIN_CONE_SPAN};
use crate::light::{AmbientLight, DirectionalLight, PointLight, SpotLight, peak_intensity};
use crate::material::{BaseColorTexture, PhongMaterial, TextureHandle, Textures};
use crate::mesh::{MeshHandle, Meshes};
use crate::render::{FrameData, LightKinds, RenderError, Renderer};
use crate::settings::{LightingSettings, LightingStats};
use crate::transform::{self, Camera, GlobalTransform};
use bevy_ecs::prelude::*;
use glam::{DMat3, DVec3, Mat3, Mat4, Vec3};
use std::time::Instant;

/// Size of the render target in pixels; the renderer follows it.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct ViewportSize {
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
}

/// The camera as the lighting systems see it this frame.
#[derive(Clone, Debug)]
pub struct ViewState {
    /// Camera position (the origin of camera-relative space), f64.
    pub origin: DVec3,
    /// Camera-relative world to view space.
    pub view_rotation: Mat3,
    /// Unit forward (−Z) in world axes.
    pub forward: Vec3,
    /// Camera-relative view-projection, reversed Z.
    pub view_proj: Mat4,
    /// The cluster grid fitted to this view.
    pub layout: ClusterLayout,
}

/// A point or spot light that passed validation, ready to cull.
#[derive(Clone, Copy, Debug)]
pub struct Candidate {
    /// Its entity.
    pub entity: Entity,
    /// The packed light (camera-relative).
    pub gpu: GpuLight,
    /// Its influence volume in view space.
    pub bound: LightBound,
    /// Largest channel of `i_d` and `i_s`.
    pub intensity: f32,
}

/// What the lighting systems hand each other within a frame, and the packed
/// result that the render stage uploads.
#[derive(Resource, Default, Debug)]
pub struct PackedLights {
    /// The view, if a camera exists.
    pub view: Option<ViewState>,
    /// Valid directional lights.
    pub directional: Vec<GpuLight>,
    /// Entities of `directional`, in the same order.
    pub directional_entities: Vec<Entity>,
    /// Valid point and spot lights (Prepare), then the kept ones, ranked (Cull).
    pub candidates: Vec<(f32, u64, Candidate)>,
    /// Per-cluster lists; indices point into `lights`.
    pub lists: ClusterLists,
    /// Directional lights, then the kept clustered lights.
    pub lights: Vec<GpuLight>,
    /// Entities of `lights`, in the same order (directional first, then the
    /// kept clustered lights): `entities[i]` is the light of `lights[i]`.
    pub entities: Vec<Entity>,
    /// Per-frame constants.
    pub frame: GpuFrame,
    /// Light kinds present in `lights`.
    pub kinds: LightKinds,
}

impl PackedLights {
    /// The number of lights the fragment shader evaluates at pixel `(x, y)`
    /// (pixel centre) for a camera-relative surface point `p`: the directional
    /// lights plus the list of the cluster the shader looks up.
    pub fn lights_evaluated_at(&self, x: u32, y: u32, p: Vec3, width: u32, height: u32) -> usize {
        let Some(view) = &self.view else { return 0 };
        let l = &view.layout;
        let [gx, gy, _] = l.dims;
        let tx = (((x as f32 + 0.5) / width as f32 * gx as f32) as u32).min(gx - 1);
        let ty = (((y as f32 + 0.5) / height as f32 * gy as f32) as u32).min(gy - 1);
        let cluster = l.index(tx, ty, l.slice_of(p.dot(view.forward)));
        self.frame.directional_count as usize + self.lists.lights(cluster).len()
    }

    /// Mean lights evaluated per covered pixel of a frame rendered with AOVs
    /// (the per-fragment light count); `None` without AOVs or coverage.
    pub fn mean_lights_per_fragment(&self, image: &crate::FrameImage) -> Option<f64> {
        if image.position.is_empty() {
            return None;
        }
        let (mut sum, mut n) = (0usize, 0usize);
        for (i, pos) in image.position.iter().enumerate() {
            if pos[3] < 0.5 {
                continue;
            }
            let (x, y) = (i as u32 % image.width, i as u32 / image.width);
            sum += self.lights_evaluated_at(x, y, Vec3::new(pos[0], pos[1], pos[2]), image.width, image.height);
            n += 1;
        }
        (n > 0).then(|| sum as f64 / n as f64)
    }
}

/// The objects drawn last frame: `objects[i]` has `object_id == i` (the
/// position AOV stores `i + 1`), drawn with `meshes[i]`; `entities[i]` is its entity.
#[derive(Resource, Default, Debug)]
pub struct DrawList {
    /// Per-object constants.
    pub objects: Vec<GpuObject>,
    /// Their meshes.
    pub meshes: Vec<MeshHandle>,
    /// Their entities.
    pub entities: Vec<Entity>,
}

/// The renderer, when a GPU is available.
#[derive(Resource)]
pub struct LanternRenderer {
    /// The renderer.
    pub renderer: Renderer,
    /// The render-stage error of the last frame, if it was not drawn; logged once.
    pub last_error: Option<RenderError>,
}

impl LanternRenderer {
    /// Records a render-stage error, logging it only when it is new.
    fn report(&mut self, e: RenderError) {
        if self.last_error.as_ref() != Some(&e) {
            log::warn!("lantern: {e}");
            self.last_error = Some(e);
        }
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
/// Out of line: it runs once per frame, and keeps `prepare_lights`' light loops as they were.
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

/// Keeps a validated point or spot light if its bound touches the frustum
/// and its GPU record is finite. Its score is the perspective estimate;
/// [`cull_lights`] replaces it for an orthographic view.
fn consider(
    packed: &mut PackedLights,
    view: &ViewState,
    entity: Entity,
    bound: LightBound,
    intensity: f32,
    gpu: impl FnOnce() -> GpuLight,
) -> Result<(), error::LightingError> {
    let layout = &view.layout;
    if layout.sphere_visible(bound.center, bound.radius) {
        let score = cluster::contribution_estimate(intensity, &bound, layout.near);
        let gpu = gpu();
        error::validate_gpu_light(entity, &gpu)?;
        packed.candidates.push((
            score,
            entity.to_bits(),
            Candidate {
                entity,
                gpu,
                bound,
                intensity,
            },
        ));
    }
    Ok(())
}

/// The exposure to shade with: `exposure` if it is finite and ≥ 0, else 1.0.
/// A bad value is logged when it first appears (`last_bad` holds its bits),
/// not every frame; the returned flag says whether this call logged.
fn checked_exposure(exposure: f32, last_bad: &mut Option<u32>) -> (f32, bool) {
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

/// `Prepare`: find and validate the camera (an invalid one is reported and
/// no frame is drawn); validate every light; compute its view-space
/// bound and test it against the frustum in the same pass, so only visible
/// lights are stored.
#[allow(clippy::too_many_arguments)]
pub fn prepare_lights(
    settings: Res<LightingSettings>,
    size: Res<ViewportSize>,
    mut stats: ResMut<LightingStats>,
    mut errors: ResMut<LightingErrors>,
    mut packed: ResMut<PackedLights>,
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
    let packed = &mut *packed;
    packed.directional.clear();
    packed.directional_entities.clear();
    packed.candidates.clear();
    let previous = packed.view.take();
    packed.view = cameras
        .iter()
        .next()
        .and_then(|(e, c, t)| checked_view(e, c, t, &settings, *size, previous, &mut errors));
    stats.lights_seen = directional.iter().len() + points.iter().len() + spots.iter().len();
    let Some(view) = packed.view.take() else { return };
    let e_min = settings.min_irradiance;
    let (exposure, _) = checked_exposure(settings.exposure, &mut bad_exposure);
    let mut invalid = 0;
    for (entity, l, t) in &directional {
        let checked = error::validate_directional(entity, l, t).and_then(|dir| {
            let l = l.exposed(exposure);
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
                packed.directional.push(gpu);
                packed.directional_entities.push(entity);
            }
            Err(e) => {
                invalid += 1;
                errors.report(e);
            }
        }
    }
    for (entity, light, t) in &points {
        // A light whose component is unchanged and was valid only needs its position checked.
        let check = if light.is_changed() || (!errors.is_empty() && errors.get(entity).is_some()) {
            error::validate_point(entity, &light, t)
        } else {
            error::validate_position(entity, t)
        };
        if let Err(e) = check {
            invalid += 1;
            errors.report(e);
            continue;
        }
        let intensity = peak_intensity(light.diffuse, light.specular) * exposure;
        if !error::exposed_ok(intensity) {
            invalid += 1;
            errors.report(error::exposed_too_large(entity, intensity));
            continue;
        }
        let pos = relative(t.translation(), view.origin);
        let bound = LightBound::point(view.view_rotation * pos, reach(light.range, intensity, e_min));
        let considered = consider(packed, &view, entity, bound, intensity, || {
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
            invalid += 1;
            errors.report(e);
        }
    }
    for (entity, l, t) in &spots {
        let axis = match error::validate_spot(entity, l, t) {
            Ok(axis) => axis,
            Err(e) => {
                invalid += 1;
                errors.report(e);
                continue;
            }
        };
        let l = &l.exposed(exposure);
        let intensity = peak_intensity(l.diffuse, l.specular);
        if !error::exposed_ok(intensity) {
            invalid += 1;
            errors.report(error::exposed_too_large(entity, intensity));
            continue;
        }
        let pos = relative(t.translation(), view.origin);
        let r = reach(l.range, intensity, e_min);
        let bound = LightBound::spot(view.view_rotation * pos, view.view_rotation * axis, r, l.outer_angle);
        let considered = consider(packed, &view, entity, bound, intensity, || {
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
            invalid += 1;
            errors.report(e);
        }
    }
    packed.view = Some(view);
    stats.lights_invalid = invalid;
    stats.lights_valid = stats.lights_seen - invalid;
    stats.lights_visible = packed.directional.len() + packed.candidates.len();
    stats.timings.prepare = start.elapsed();
}

/// `Cull`: when more than N visible lights remain, keep the N with the
/// largest estimated contribution ([`cluster::contribution_estimate`]; the
/// intensity for an orthographic view), in a deterministic order. The first frame
/// that drops lights (and the first after it stops) is logged; every frame's
/// count is in [`LightingStats::lights_dropped`].
pub fn cull_lights(
    settings: Res<LightingSettings>,
    mut stats: ResMut<LightingStats>,
    mut packed: ResMut<PackedLights>,
    mut was_over: Local<bool>,
) {
    let start = Instant::now();
    let visible = packed.candidates.len();
    let orthographic = packed.view.as_ref().is_some_and(|v| v.layout.orthographic);
    if orthographic && visible > settings.max_lights {
        // Distance to an orthographic camera changes neither how large nor how
        // bright a light appears: rank by intensity (the irradiance at unit distance).
        for (score, _, c) in &mut packed.candidates {
            *score = c.intensity;
        }
    }
    stats.lights_dropped = cluster::rank_lights(&mut packed.candidates, settings.max_lights);
    let over = stats.lights_dropped > 0;
    if over != *was_over {
        if over {
            log::warn!(
                "lantern: {visible} point/spot lights are visible but the budget is {}; dropping the {} with the \
                 smallest estimated contribution (see LightingStats::lights_dropped)",
                settings.max_lights,
                stats.lights_dropped
            );
        } else {
            log::info!("lantern: visible lights are within the budget again");
        }
        *was_over = over;
    }
    stats.timings.cull = start.elapsed();
}

/// Scratch buffers for [`assign_clusters`], kept between frames.
#[derive(Default)]
pub struct AssignScratch {
    bounds: Vec<LightBound>,
    pairs: Vec<Vec<(u32, u32)>>,
}

/// `Assign`: build the per-cluster light lists for the kept lights.
pub fn assign_clusters(
    settings: Res<LightingSettings>,
    mut stats: ResMut<LightingStats>,
    mut packed: ResMut<PackedLights>,
    mut scratch: Local<AssignScratch>,
) {
    let start = Instant::now();
    let packed = &mut *packed;
    let Some(view) = &packed.view else {
        packed.lists = ClusterLists::default();
        return;
    };
    let scratch = &mut *scratch;
    scratch.bounds.clear();
    scratch.bounds.extend(packed.candidates.iter().map(|(_, _, c)| c.bound));
    let base = packed.directional.len() as u32;
    cluster::assign_lights_threaded(
        &view.layout,
        &scratch.bounds,
        base,
        settings.threads,
        &mut scratch.pairs,
        &mut packed.lists,
    );
    let n = view.layout.cluster_count();
    stats.clusters = n;
    stats.cluster_light_pairs = packed.lists.indices.len();
    stats.max_lights_per_cluster = packed.lists.max_count();
    stats.mean_lights_per_cluster = packed.lists.indices.len() as f32 / n as f32;
    stats.timings.assign = start.elapsed();
}

/// The ambient colour to shade with: `color` if it is finite, ≥ 0 and at most
/// [`MAX_COLOR`](error::MAX_COLOR), else
/// black. A bad value is logged when it first appears (`last_bad` holds its
/// bits), not every frame.
fn checked_ambient(color: Vec3, last_bad: &mut Option<[u32; 3]>) -> Vec3 {
    if color.is_finite() && color.min_element() >= 0.0 && color.max_element() <= error::MAX_COLOR {
        *last_bad = None;
        return color;
    }
    let bits = color.to_array().map(f32::to_bits);
    if *last_bad != Some(bits) {
        log::warn!("lantern: AmbientLight::color {color} is not finite, >= 0 and <= MAX_COLOR; using black");
        *last_bad = Some(bits);
    }
    Vec3::ZERO
}

/// `Pack`: the light array (directional first) and the per-frame constants.
pub fn pack_lights(
    ambient: Res<AmbientLight>,
    size: Res<ViewportSize>,
    mut stats: ResMut<LightingStats>,
    mut packed: ResMut<PackedLights>,
    mut bad_ambient: Local<Option<[u32; 3]>>,
) {
    let start = Instant::now();
    let packed = &mut *packed;
    packed.lights.clear();
    packed.entities.clear();
    let Some(view) = &packed.view else {
        packed.kinds = LightKinds::default();
        return;
    };
    packed.lights.extend_from_slice(&packed.directional);
    packed.lights.extend(packed.candidates.iter().map(|(_, _, c)| c.gpu));
    packed.entities.extend_from_slice(&packed.directional_entities);
    packed
        .entities
        .extend(packed.candidates.iter().map(|(_, _, c)| c.entity));
    packed.kinds = LightKinds {
        directional: !packed.directional.is_empty(),
        point: packed.candidates.iter().any(|(_, _, c)| c.gpu.kind == LIGHT_POINT),
        spot: packed.candidates.iter().any(|(_, _, c)| c.gpu.kind == LIGHT_SPOT),
    };
    stats.lights_kept = packed.lights.len();
    let l = &view.layout;
    packed.frame = GpuFrame {
        view_proj: view.view_proj.to_cols_array_2d(),
        camera_forward: view.forward.to_array(),
        directional_count: packed.directional.len() as u32,
        ambient: checked_ambient(ambient.color, &mut bad_ambient).to_array(),
        light_count: packed.lights.len() as u32,
        grid: l.dims,
        first_slice_depth: l.first_slice_depth,
        viewport: [size.width as f32, size.height as f32],
        slice_scale: l.slice_scale,
        cluster_count: l.cluster_count() as u32,
        orthographic: u32::from(l.orthographic),
        ..Default::default()
    };
    stats.timings.pack = start.elapsed();
}

/// The per-object constants for a drawable, camera-relative.
pub fn gpu_object(t: &GlobalTransform, m: &PhongMaterial, origin: DVec3, object_id: u32) -> GpuObject {
    let affine = transform::relative_affine(t, origin);
    let normal = affine.matrix3.inverse().transpose();
    let normal = if normal.is_finite() { normal } else { DMat3::IDENTITY };
    let col = |v: DVec3| [v.x as f32, v.y as f32, v.z as f32, 0.0];
    GpuObject {
        model: glam::DMat4::from(affine).as_mat4().to_cols_array_2d(),
        normal_matrix: [col(normal.x_axis), col(normal.y_axis), col(normal.z_axis)],
        k_a: m.k_a.to_array(),
        shininess: m.shininess,
        k_d: m.k_d.to_array(),
        object_id,
        k_s: m.k_s.to_array(),
        _pad: 0,
    }
}

/// `Render`: collect the draws, upload what changed (meshes, textures, buffers) and draw the frame.
#[allow(clippy::too_many_arguments)]
pub fn render_frame(
    renderer: Option<ResMut<LanternRenderer>>,
    meshes: Res<Meshes>,
    textures: Option<Res<Textures>>,
    settings: Res<LightingSettings>,
    size: Res<ViewportSize>,
    packed: Res<PackedLights>,
    mut stats: ResMut<LightingStats>,
    mut errors: ResMut<LightingErrors>,
    drawables: Query<(
        Entity,
        &MeshHandle,
        &GlobalTransform,
        &PhongMaterial,
        Option<&BaseColorTexture>,
    )>,
    mut draws: ResMut<DrawList>,
    mut draw_textures: Local<Vec<Option<TextureHandle>>>,
    output: Option<Res<crate::output::OutputTarget>>,
) {
    let start = Instant::now();
    draws.objects.clear();
    draws.meshes.clear();
    draws.entities.clear();
    draw_textures.clear();
    let Some(view) = &packed.view else { return };
    for (entity, mesh, t, m, texture) in &drawables {
        if let Err(e) = error::validate_material(entity, m) {
            stats.materials_invalid += 1;
            errors.report(e);
            continue;
        }
        let object = gpu_object(t, m, view.origin, draws.objects.len() as u32);
        if let Err(e) = error::validate_gpu_object(entity, t, &object) {
            stats.objects_invalid += 1;
            errors.report(e);
            continue;
        }
        draws.objects.push(object);
        draws.meshes.push(*mesh);
        draws.entities.push(entity);
        draw_textures.push(texture.map(|t| t.0));
    }
    let Some(mut r) = renderer else { return };
    if output.is_some_and(|o| o.skip_render) {
        return;
    }
    // A lost device draws nothing more; every frame says why.
    if let Err(e) = r.renderer.context().check_device() {
        r.report(e);
        return;
    }
    if let Err(e) = r.renderer.resize(size.width, size.height) {
        r.report(e);
        return;
    }
    stats.bytes_uploaded += r.renderer.sync_meshes(&meshes);
    if let Some(textures) = &textures {
        stats.bytes_uploaded += r.renderer.sync_textures(textures);
    }
    let result = r.renderer.render(&FrameData {
        frame: packed.frame,
        lights: &packed.lights,
        clusters: &packed.lists.ranges,
        indices: &packed.lists.indices,
        objects: &draws.objects,
        meshes: &draws.meshes,
        textures: &draw_textures,
        kinds: packed.kinds,
        mode: settings.shading,
    });
    let report = match result {
        Ok(report) => report,
        Err(e) => {
            stats.over_buffer_limit = true;
            r.report(e);
            return;
        }
    };
    r.last_error = None;
    stats.bytes_uploaded += report.bytes_uploaded;
    stats.draws = report.draws;
    stats.timings.render = start.elapsed();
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
