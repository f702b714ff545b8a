//! `LanternSystems::Rank`: when more visible point and spot lights remain
//! than the budget N ([`LightingSettings::max_lights`]), keep the N with the
//! largest estimated contribution ([`cluster::rank_lights`]); under it,
//! keep all of them, the point lights first and then the spot lights, each
//! in descending entity-bits order (the fused pass's own walk order for
//! lights spawned in order, so usually no reordering). Either order depends only on the
//! candidates, not on which `Cull` path found them. Input and output:
//! [`VisibleLights::candidates`], ranked in place.

use super::{AssignScratch, PackedLights, VisibleLights};
use crate::cluster;
use crate::settings::{LightingSettings, LightingStats};
use bevy_ecs::prelude::*;
use std::time::Instant;

/// [`cluster::rank_lights_with`]'s buffers, kept between frames: the spare
/// candidates and the sort keys.
type RankBuffers = (Vec<super::Candidate>, Vec<(u64, u32)>);

/// `Rank`: keep the best N visible lights, in a deterministic order. The
/// score is [`cluster::contribution_estimate`], or the intensity for an
/// orthographic view. The first frame that drops lights (and the first after
/// it stops) is logged; every frame's count is in
/// [`LightingStats::lights_dropped`].
pub fn rank_visible_lights(
    settings: Res<LightingSettings>,
    mut stats: ResMut<LightingStats>,
    packed: Res<PackedLights>,
    mut visible: ResMut<VisibleLights>,
    mut assign: ResMut<AssignScratch>,
    mut was_over: Local<bool>,
    mut buffers: Local<RankBuffers>,
) {
    let start = Instant::now();
    if visible.reused {
        // Last frame's kept lights, already ranked (`Cull` restored the counts).
        stats.timings.rank = start.elapsed();
        return;
    }
    let count = visible.candidates.len();
    let before = visible.last_changed();
    if let Some(view) = packed.view.as_ref().filter(|_| count > settings.max_lights) {
        // Scores are needed only over the budget, so they are computed here
        // and not by `Cull` for every visible light (a square root and a
        // division each: a fifth of the fused pass's time for a visible light).
        if view.layout.orthographic {
            // Distance to an orthographic camera changes neither how large nor how
            // bright a light appears: rank by intensity (the irradiance at unit distance).
            for c in &mut visible.candidates {
                c.score = c.intensity;
            }
        } else {
            let near = view.layout.near;
            for c in &mut visible.candidates {
                c.score = cluster::contribution_estimate(c.intensity, &c.bound, near);
            }
        }
    }
    let descending = visible.descending;
    stats.lights_dropped = if count <= settings.max_lights && descending {
        // Already the kept order: `VisibleLights` is left unmarked, which
        // tells `Assign` the kept lights are `Cull`'s own candidates (the
        // condition for assigning them while `Cull` runs, `assign`'s docs).
        0
    } else {
        let (spare, keys) = &mut *buffers;
        cluster::rank_lights_with(&mut visible.candidates, settings.max_lights, descending, spare, keys)
    };
    // Whether `Assign` can use the assignment started during `Cull` on the reordered lights.
    assign.end_rank(before, visible.last_changed());
    let over = stats.lights_dropped > 0;
    if over != *was_over {
        if over {
            log::warn!(
                "lantern: {count} point/spot lights are visible but the budget is {}; dropping the {} with the \
                 smallest estimated contribution (see LightingStats::lights_dropped)",
                settings.max_lights,
                stats.lights_dropped
            );
        } else {
            log::info!("lantern: visible lights are within the budget again");
        }
        *was_over = over;
    }
    stats.timings.rank = start.elapsed();
}
