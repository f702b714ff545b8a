//! `LanternSystems::Pack`: the per-frame constants, and `pack_light_arrays`,
//! the light array the shader reads (directional lights first, then the kept
//! point and spot lights in ranked order), which `Assign` calls while its
//! helper threads work. Input: [`VisibleLights`] and the view; output:
//! [`PackedLights::lights`], `bounds`, `entities`, `kinds` and `frame`.

use super::{Candidate, PackedLights, ViewportSize, VisibleLights};
use crate::error;
use crate::gpu::{GpuFrame, GpuLight, LIGHT_POINT, LIGHT_SPOT};
use crate::light::AmbientLight;
use crate::render::LightKinds;
use crate::settings::LightingStats;
use bevy_ecs::prelude::*;
use glam::{Mat3, Vec3};
use std::time::Instant;

/// `Pack`: the frame constants. The light array itself (`lights`, `bounds`,
/// `entities`, `kinds`) is written in `Assign` by `pack_light_arrays`, on
/// the calling thread while the assignment helpers take their first blocks,
/// so its cost is shared between the threads instead of following theirs.
pub fn pack_lights(
    ambient: Res<AmbientLight>,
    size: Res<ViewportSize>,
    mut stats: ResMut<LightingStats>,
    mut packed: ResMut<PackedLights>,
    visible: Res<VisibleLights>,
    mut bad_ambient: Local<Option<[u32; 3]>>,
) {
    let start = Instant::now();
    if visible.reused {
        // The same lights, view, viewport and ambient term as last frame.
        stats.timings.pack = start.elapsed();
        return;
    }
    let packed = &mut *packed;
    let Some(view) = &packed.view else {
        packed.lights.clear();
        packed.bounds.clear();
        packed.entities.clear();
        packed.kinds = LightKinds::default();
        return;
    };
    stats.lights_kept = packed.lights.len();
    let l = &view.layout;
    packed.frame = GpuFrame {
        view_proj: view.view_proj.to_cols_array_2d(),
        camera_forward: view.forward.to_array(),
        directional_count: visible.directional.len() as u32,
        ambient: checked_ambient(ambient.color, &mut bad_ambient).to_array(),
        light_count: packed.lights.len() as u32,
        grid: l.dims,
        first_slice_depth: l.first_slice_depth,
        viewport: [size.width as f32, size.height as f32],
        slice_scale: l.slice_scale,
        cluster_count: l.cluster_count() as u32,
        orthographic: u32::from(l.orthographic),
        outside_offset: packed.lists.outside.offset,
        outside_count: packed.lists.outside_grid.lights,
        tile_columns: size.width.div_ceil(crate::render::TILE_SIZE),
        inv_view_proj: view.view_proj.as_dmat4().inverse().as_mat4().to_cols_array_2d(),
        outside_min: packed.lists.outside_grid.min.to_array(),
        _pad0: 0,
        outside_inv_cell: packed.lists.outside_grid.inv_cell.to_array(),
        _pad1: 0,
        outside_dims: packed.lists.outside_grid.dims,
        _pad2: 0,
    };
    stats.timings.pack = start.elapsed();
}

/// The light array the shader reads: the directional lights, then the kept
/// point and spot lights in ranked order, with each light's bounding sphere
/// in camera-relative world axes (`to_world`: the view rotation's
/// transpose) and its entity. Returns the kinds present. One pass over the
/// kept lights (each a 150-byte candidate) for all three arrays.
pub(super) fn pack_light_arrays(
    directional: &[GpuLight],
    directional_entities: &[Entity],
    candidates: &[Candidate],
    to_world: Mat3,
    (lights, bounds, entities): (&mut Vec<GpuLight>, &mut Vec<[f32; 4]>, &mut Vec<Entity>),
) -> LightKinds {
    lights.clear();
    bounds.clear();
    entities.clear();
    lights.extend_from_slice(directional);
    bounds.resize(directional.len(), [0.0, 0.0, 0.0, -1.0]);
    entities.extend_from_slice(directional_entities);
    let (mut point, mut spot) = (false, false);
    let n = candidates.len();
    lights.reserve(n);
    bounds.reserve(n);
    entities.reserve(n);
    for c in candidates {
        // In camera-relative world axes: the light's own position (exactly
        // what the shader uses); a point light's sphere is centred on it, a
        // spot's is offset from its apex, rotated back from view space.
        let w = match &c.bound.cone {
            None => Vec3::from(c.gpu.position),
            Some(k) => Vec3::from(c.gpu.position) + to_world * (c.bound.center - k.apex),
        };
        lights.push(c.gpu);
        bounds.push([w.x, w.y, w.z, c.bound.radius]);
        entities.push(c.entity);
        point |= c.gpu.kind == LIGHT_POINT;
        spot |= c.gpu.kind == LIGHT_SPOT;
    }
    LightKinds {
        directional: !directional.is_empty(),
        point,
        spot,
    }
}

/// The ambient colour to shade with: `color` if it is finite, ≥ 0 and at most
/// [`MAX_COLOR`](error::MAX_COLOR), else black. A bad value is logged when it
/// first appears (`last_bad` holds its bits), not every frame.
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
