//! `LanternSystems::Objects`: the drawables of the frame. Each entity with a
//! [`MeshHandle`] and a [`PhongMaterial`] has its material validated and its
//! per-object constants built, camera-relative ([`gpu_object`]). A drawable
//! whose bounding sphere (the mesh's bounds, transformed, cached per mesh)
//! lies outside the view frustum is left out, so its vertices never reach
//! the vertex stage; that matters most for per-vertex shading, where every
//! vertex runs the lighting. Input: the view; output: [`DrawList`].

use super::{DrawList, PackedLights, ViewState};
use crate::error::{self, LightingErrors};
use crate::gpu::GpuObject;
use crate::material::{PhongMaterial, SingleSided};
use crate::mesh::{MeshHandle, Meshes};
use crate::render::Faces;
use crate::settings::{LightingSettings, LightingStats};
use crate::texture::BaseColorTexture;
use crate::transform::{self, GlobalTransform};
use bevy_ecs::prelude::*;
use glam::{DMat3, DVec3, Mat3, Mat4, Vec3};
use std::collections::HashMap;
use std::time::Instant;

/// Bounding spheres of the meshes drawn so far, in object space (`None`: an
/// empty mesh or a handle not in the store). Cleared when the store changes.
#[derive(Default)]
pub struct MeshBounds {
    revision: Option<(u64, u64)>,
    spheres: HashMap<MeshHandle, Option<(Vec3, f32)>>,
}

impl MeshBounds {
    fn sphere(&mut self, meshes: &Meshes, handle: MeshHandle) -> Option<(Vec3, f32)> {
        if self.revision != Some(meshes.revision()) {
            self.revision = Some(meshes.revision());
            self.spheres.clear();
        }
        *self.spheres.entry(handle).or_insert_with(|| {
            let mesh = meshes.get(handle)?;
            let (lo, hi) = mesh.bounds()?;
            let center = (lo + hi) * 0.5;
            let radius = mesh.positions.iter().fold(0.0f32, |r, p| r.max(p.distance(center)));
            Some((center, radius))
        })
    }
}

/// Whether an object-space sphere, drawn with the camera-relative `model`
/// matrix, can cover a pixel of `view`. Conservative: the radius grows by
/// the largest axis scale and a relative margin for rounding.
fn in_view(view: &ViewState, model: &Mat4, (center, radius): (Vec3, f32)) -> bool {
    let c = model.transform_point3(center);
    let scale = model
        .x_axis
        .truncate()
        .length()
        .max(model.y_axis.truncate().length())
        .max(model.z_axis.truncate().length());
    let r = radius * scale * (1.0 + 1e-4) + 1e-6 * (1.0 + c.abs().max_element());
    view.layout.sphere_visible(view.view_rotation * c, r)
}

/// A drawable as `Objects` reads it.
type Drawable = (
    Entity,
    &'static MeshHandle,
    &'static GlobalTransform,
    &'static PhongMaterial,
    Option<&'static BaseColorTexture>,
    Has<SingleSided>,
);

/// `Objects`: validate every drawable's material and transform and build
/// its [`GpuObject`]; a rejected one is reported and left out of the frame.
#[allow(clippy::too_many_arguments)]
pub fn collect_draws(
    settings: Res<LightingSettings>,
    packed: Res<PackedLights>,
    meshes: Res<Meshes>,
    mut stats: ResMut<LightingStats>,
    mut errors: ResMut<LightingErrors>,
    drawables: Query<Drawable>,
    mut draws: ResMut<DrawList>,
    mut bounds: Local<MeshBounds>,
) {
    let start = Instant::now();
    draws.clear();
    let Some(view) = &packed.view else {
        // No camera: `Cull` kept every standing error (`keep_standing`).
        errors.end_frame();
        return;
    };
    for (entity, mesh, t, m, texture, single_sided) in &drawables {
        if let Err(e) = error::validate_material(entity, m) {
            stats.materials_invalid += 1;
            errors.report_object(e);
            continue;
        }
        let object = gpu_object(t, m, view.origin, draws.objects.len() as u32);
        if let Err(e) = error::validate_gpu_object(entity, t, &object) {
            stats.objects_invalid += 1;
            errors.report_object(e);
            continue;
        }
        let model = Mat4::from_cols_array_2d(&object.model);
        if settings.cull_objects && bounds.sphere(&meshes, *mesh).is_some_and(|s| !in_view(view, &model, s)) {
            stats.objects_culled += 1;
            continue;
        }
        draws.objects.push(object);
        draws.meshes.push(*mesh);
        draws.entities.push(entity);
        draws.textures.push(texture.map(|t| t.0));
        draws
            .faces
            .push(Faces::of(single_sided, || Mat3::from_mat4(model).determinant()));
    }
    // The last stage that reports: the errors this frame did not report are gone.
    errors.end_frame();
    stats.timings.objects = start.elapsed();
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
