//! `LanternSystems::Assign`: the per-cluster light lists of the kept lights
//! ([`cluster::assign_lights_threaded`]) and, for per-vertex shading, the
//! outside list ([`cluster::append_outside_list`]). Input: the ranked
//! [`VisibleLights`] and the view's cluster grid; output: [`PackedLights::lists`].

use super::{PackedLights, VisibleLights};
use crate::cluster::{self, ClusterLists, LightBound};
use crate::settings::{LightingSettings, LightingStats, ShadingMode};
use bevy_ecs::prelude::*;
use std::time::Instant;

/// Scratch buffers for [`assign_clusters`], kept between frames.
#[derive(Default)]
pub struct AssignScratch {
    bounds: Vec<LightBound>,
    pairs: Vec<cluster::AssignBuffers>,
}

/// `Assign`: build the per-cluster light lists for the kept lights. Light
/// `i` of the kept set is written as index `directional count + i`, its
/// place in the packed array.
pub fn assign_clusters(
    settings: Res<LightingSettings>,
    mut stats: ResMut<LightingStats>,
    mut packed: ResMut<PackedLights>,
    visible: Res<VisibleLights>,
    mut scratch: Local<AssignScratch>,
) {
    let start = Instant::now();
    if visible.reused {
        // The kept lights and the view are last frame's: so are the lists.
        stats.timings.assign = start.elapsed();
        return;
    }
    let packed = &mut *packed;
    let Some(view) = &packed.view else {
        packed.lists = ClusterLists::default();
        return;
    };
    let scratch = &mut *scratch;
    scratch.bounds.clear();
    scratch.bounds.extend(visible.candidates.iter().map(|c| c.bound));
    let base = visible.directional.len() as u32;
    cluster::assign_lights_threaded(
        &view.layout,
        &scratch.bounds,
        base,
        settings.threads,
        settings.exact_cells,
        &mut scratch.pairs,
        &mut packed.lists,
    );
    if settings.shading == ShadingMode::PerVertex {
        cluster::append_outside_list(&view.layout, &scratch.bounds, base, &mut packed.lists);
    }
    let n = view.layout.cluster_count();
    stats.clusters = n;
    stats.cluster_light_pairs = packed.lists.pair_count();
    stats.max_lights_per_cluster = packed.lists.max_count();
    stats.mean_lights_per_cluster = packed.lists.pair_count() as f32 / n as f32;
    stats.timings.assign = start.elapsed();
}
