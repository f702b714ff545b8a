//! `LanternSystems::Pack`: the per-frame constants; and the light array the
//! shader reads (directional lights first, then the kept point and spot
//! lights in ranked order): `Cull` writes the records as it finds the
//! lights (`start_records`), and `Assign`, while its helper threads work,
//! puts them in the kept order where `Rank` reordered or dropped lights and
//! adds the bounds and entities (`finish_light_arrays`). Input: [`VisibleLights`] and the view;
//! output: [`PackedLights::frame`] (and `lights`, `bounds`, `entities`,
//! `kinds`, through the two stages above).

use super::{Candidate, PackedLights, ViewportSize, VisibleLights};
use crate::cluster::LightBound;
use crate::error;
use crate::gpu::{GpuFrame, GpuLight};
use crate::light::AmbientLight;
use crate::render::LightKinds;
use crate::settings::LightingStats;
use bevy_ecs::prelude::*;
use glam::{Mat3, Vec3};
use std::time::Instant;

/// `Pack`: the frame constants. The light array itself (`lights`, `bounds`,
/// `entities`, `kinds`) is written by `Cull` (`start_records`) and finished
/// in `Assign` (`finish_light_arrays`) on the calling thread while the
/// assignment helpers take their first blocks.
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

/// Starts the GPU records of a frame as `Cull` writes them into
/// [`PackedLights::lights`]: the directional lights here, then `Cull`
/// pushes each visible point and spot light's as it finds the light, so
/// candidate `order` `i` is entry `directional count + i`. Where `Rank`
/// keeps every candidate in `Cull`'s order (every frame of a scene under the
/// budget whose lights are in table order), that is the array the shader
/// reads and nothing copies it again; else `Assign` rearranges it
/// ([`finish_light_arrays`]).
pub(super) fn start_records(records: &mut Vec<GpuLight>, directional: &[GpuLight]) {
    records.clear();
    records.extend_from_slice(directional);
}

/// A light's bounding sphere in camera-relative world axes (`to_world`: the
/// view rotation's transpose): a point light's sphere is centred on its own
/// position (exactly what the shader uses); a spot's is offset from its
/// apex, rotated back from view space.
#[inline(always)]
fn world_bound(gpu: &GpuLight, bound: &LightBound, to_world: Mat3) -> [f32; 4] {
    let w = match &bound.cone {
        None => Vec3::from(gpu.position),
        Some(k) => Vec3::from(gpu.position) + to_world * (bound.center - k.apex),
    };
    [w.x, w.y, w.z, bound.radius]
}

/// Finishes the light array the shader reads for the kept `candidates`:
/// the records `Cull` wrote ([`start_records`]), put in the kept order unless
/// `in_order` says they are in it already (each kept candidate's record found
/// by its place among `Cull`'s candidates, [`Candidate::order`]), and each
/// light's bounding sphere in camera-relative world axes (`to_world`: the
/// view rotation's transpose) and entity, the directional lights first.
/// `spare` is the records' second buffer, kept between frames for its
/// capacity. Returns the
/// kinds present. (Written in `Cull`, the spheres and entities cost it
/// about as much as they take here: within one process on `peer-bevy`'s
/// scenes 1, 2 and 4 the stages measured 0.98–1.02× either way, and on
/// scene 5, whose kept lights are always rearranged, `Cull`'s exact test
/// took 30 µs more with them.)
pub(super) fn finish_light_arrays(
    directional_entities: &[Entity],
    candidates: &[Candidate],
    in_order: bool,
    to_world: Mat3,
    (lights, bounds, entities): (&mut Vec<GpuLight>, &mut Vec<[f32; 4]>, &mut Vec<Entity>),
    spare: &mut Vec<GpuLight>,
) -> LightKinds {
    let directional = directional_entities.len();
    if !in_order {
        let found = lights.len() - directional;
        if candidates.len() * 2 >= found {
            // Most are kept (reordered): gathered into the second buffer,
            // which then takes the first's place.
            std::mem::swap(lights, spare);
            lights.clear();
            lights.reserve(directional + candidates.len());
            lights.extend_from_slice(&spare[..directional]);
            lights.extend(candidates.iter().map(|c| spare[directional + c.order as usize]));
        } else {
            // Most were dropped: the kept records gathered aside, then
            // copied back over the front, so the second buffer holds only
            // the kept ones (a frame over the budget may find far more
            // lights in view than it keeps).
            spare.clear();
            spare.extend(candidates.iter().map(|c| lights[directional + c.order as usize]));
            lights.truncate(directional);
            lights.extend_from_slice(spare);
            if lights.capacity() > 4 * lights.len().max(1024) {
                // Far more in view than kept (a million lights in view): no
                // buffer of that size is kept between frames, so Lantern's
                // memory stays bounded by the budget plus one candidate per
                // visible light (as `cluster::rank_lights_with` does).
                lights.shrink_to(lights.len().max(1024));
            }
        }
    }
    bounds.clear();
    entities.clear();
    let n = directional + candidates.len();
    bounds.reserve(n);
    entities.reserve(n);
    bounds.resize(directional, [0.0, 0.0, 0.0, -1.0]);
    entities.extend_from_slice(directional_entities);
    let (mut point, mut spot) = (false, false);
    for (c, gpu) in candidates.iter().zip(&lights[directional..]) {
        bounds.push(world_bound(gpu, &c.bound, to_world));
        entities.push(c.entity);
        point |= c.bound.cone.is_none();
        spot |= c.bound.cone.is_some();
    }
    LightKinds {
        directional: directional > 0,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::{LIGHT_DIRECTIONAL, LIGHT_POINT, LIGHT_SPOT};

    fn record(kind: u32, x: f32) -> GpuLight {
        GpuLight {
            kind,
            position: [x, 0.0, 0.0],
            ..Default::default()
        }
    }

    /// `Cull`'s order is kept where `Rank` left it, and rearranged (the
    /// kept lights by their places, the dropped ones gone, the kinds of the
    /// kept ones) where it did not; the bounds and entities follow.
    #[test]
    fn the_light_array_follows_the_kept_order() {
        let mut world = World::new();
        let e: Vec<Entity> = (0..4).map(|_| world.spawn_empty().id()).collect();
        let rotation = Mat3::from_rotation_y(0.5);
        let point = |x: f32| LightBound::point(Vec3::new(x, 0.0, -5.0), 1.0 + x);
        let spot = LightBound::spot(Vec3::new(0.0, 1.0, -5.0), Vec3::NEG_Z, 3.0, 0.4);
        let found = [
            (record(LIGHT_POINT, 1.0), point(1.0), e[1]),
            (record(LIGHT_SPOT, 2.0), spot, e[2]),
            (record(LIGHT_POINT, 3.0), point(3.0), e[3]),
        ];
        let candidate = |order: u32| Candidate {
            score: 0.0,
            order,
            entity: found[order as usize].2,
            bound: found[order as usize].1,
            intensity: 1.0,
        };
        let cull = |lights: &mut Vec<GpuLight>| {
            start_records(lights, &[record(LIGHT_DIRECTIONAL, 0.0)]);
            lights.extend(found.iter().map(|(gpu, _, _)| *gpu));
        };
        let (mut lights, mut bounds, mut entities, mut spare) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let arrays = (&mut lights, &mut bounds, &mut entities);
        cull(arrays.0);
        let all = [candidate(0), candidate(1), candidate(2)];
        let kinds = finish_light_arrays(&e[..1], &all, true, rotation.transpose(), arrays, &mut spare);
        assert_eq!(entities, e);
        assert_eq!(
            kinds,
            LightKinds {
                directional: true,
                point: true,
                spot: true
            }
        );
        assert_eq!(bounds[0], [0.0, 0.0, 0.0, -1.0]);
        assert_eq!(bounds[1], [1.0, 0.0, 0.0, 2.0]);
        // The spot's sphere, from its apex (its record's position) in world axes.
        let w = Vec3::new(2.0, 0.0, 0.0) + rotation.transpose() * (spot.center - spot.cone.unwrap().apex);
        assert_eq!(bounds[2], [w.x, w.y, w.z, spot.radius]);
        // `Rank` kept the third, then the first: the spot is dropped.
        let want_bounds = [bounds[0], bounds[3], bounds[1]];
        cull(&mut lights);
        let kept = [candidate(2), candidate(0)];
        let arrays = (&mut lights, &mut bounds, &mut entities);
        let kinds = finish_light_arrays(&e[..1], &kept, false, rotation.transpose(), arrays, &mut spare);
        assert_eq!(entities, [e[0], e[3], e[1]]);
        assert_eq!(
            lights.iter().map(|l| l.position[0]).collect::<Vec<_>>(),
            [0.0, 3.0, 1.0]
        );
        assert_eq!(bounds, want_bounds);
        assert_eq!(
            kinds,
            LightKinds {
                directional: true,
                point: true,
                spot: false
            }
        );
        // Most dropped (the records gathered aside and copied back): the spot alone.
        cull(&mut lights);
        let arrays = (&mut lights, &mut bounds, &mut entities);
        finish_light_arrays(&e[..1], &all, true, rotation.transpose(), arrays, &mut spare);
        let want_bounds = [bounds[0], bounds[2]];
        cull(&mut lights);
        let arrays = (&mut lights, &mut bounds, &mut entities);
        let kinds = finish_light_arrays(
            &e[..1],
            &[candidate(1)],
            false,
            rotation.transpose(),
            arrays,
            &mut spare,
        );
        assert_eq!(entities, [e[0], e[2]]);
        assert_eq!(lights.iter().map(|l| l.position[0]).collect::<Vec<_>>(), [0.0, 2.0]);
        assert_eq!(bounds, want_bounds);
        assert_eq!(
            kinds,
            LightKinds {
                directional: true,
                point: false,
                spot: true
            }
        );
    }
}
