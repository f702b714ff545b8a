//! `LanternSystems::Objects`: the drawables of the frame. Each entity with a
//! [`MeshHandle`] and a [`PhongMaterial`] has its material validated and its
//! per-object constants built, camera-relative ([`gpu_object`]). Input: the
//! view's origin; output: [`DrawList`].

use super::{DrawList, PackedLights};
use crate::error::{self, LightingErrors};
use crate::gpu::GpuObject;
use crate::material::PhongMaterial;
use crate::mesh::MeshHandle;
use crate::settings::LightingStats;
use crate::texture::BaseColorTexture;
use crate::transform::{self, GlobalTransform};
use bevy_ecs::prelude::*;
use glam::{DMat3, DVec3};
use std::time::Instant;

/// `Objects`: validate every drawable's material and transform and build
/// its [`GpuObject`]; a rejected one is reported and left out of the frame.
pub fn collect_draws(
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
) {
    let start = Instant::now();
    draws.clear();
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
        draws.textures.push(texture.map(|t| t.0));
    }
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
