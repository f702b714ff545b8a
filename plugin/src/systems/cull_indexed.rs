//! The indexed path of `Cull`, for frames in which few lights changed (the
//! choice is made in [`super::cull`]). Its cost follows what changed and what
//! is near the view, not the light count:
//!
//! 1. **Changes only.** A point or spot light is validated and its record
//!    and world-space bound rebuilt only when its light component or its
//!    `GlobalTransform` changed or it was added (ECS change ticks, read as
//!    slices table by table: `for_each_changed`); a
//!    removed light (component, transform or entity gone) leaves the
//!    [`LightStore`]. A stale store (the fused path ran last frame) or a new
//!    `E_min` rebuilds every record once, over the records it holds: a light
//!    still stored keeps its slot, and where no light moved to another cell,
//!    came or went, the records and the index stay in place. A new exposure
//!    does so only where the records cannot take it
//!    ([`LightStore::takes_exposure`]): they hold the colours before the
//!    exposure, which step 4 applies to the visible lights, and only the
//!    lights of infinite range get a new reach (`LightStore::expose`).
//! 2. **Nothing changed, nothing to do.** When the store, the directional
//!    lights, the camera, the viewport, the settings and the ambient term are
//!    as last frame, last frame's visible set, cluster lists and packed array
//!    stand ([`VisibleLights::reused`]): `Rank`, `Assign` and `Pack` skip, and
//!    the renderer finds every array unchanged (0 bytes uploaded).
//! 3. **The coarse query.** The store's world-space
//!    [`LightIndex`](crate::cluster::LightIndex) returns the lights in grid
//!    cells that can touch the view frustum (a conservative test of each
//!    loose cell's bounding sphere). When that is more than a quarter of all
//!    lights, a pass over the records in slot order replaces it.
//! 4. **The exact test**, the fused pass's own: each candidate's view-space
//!    bound against the frustum ([`ClusterLayout::sphere_visible`]), its
//!    camera-relative, exposed GPU record checked, with the same arithmetic, so a light
//!    comes out bit-identical whichever path found it. `Rank` then orders the
//!    visible lights by keys both paths share.

use super::light_store::{LightStore, StoredKind, point_record, spot_record};
use super::pack::start_records;
use super::{Candidate, ViewState, ViewportSize, VisibleLights};
use crate::cluster::ClusterLayout;
use crate::error::{self, LightingError, LightingErrors};
use crate::gpu::{GpuLight, LIGHT_SPOT};
use crate::light::{AmbientLight, PointLight, SpotLight};
use crate::settings::{LightingSettings, LightingStats};
use crate::transform::{Camera, GlobalTransform};
use bevy_ecs::change_detection::{ContiguousRef, Tick};
use bevy_ecs::prelude::*;
use bevy_ecs::system::SystemParam;
use glam::Vec3;

/// The lights of kind `L` as `Cull` reads them, with their change ticks
/// (both paths read changes from them).
pub type LightQuery<'w, 's, L> = Query<'w, 's, (Entity, Ref<'static, L>, Ref<'static, GlobalTransform>)>;
/// The point lights as `Cull` reads them.
pub type PointQuery<'w, 's> = LightQuery<'w, 's, PointLight>;
/// The spot lights as `Cull` reads them.
pub type SpotQuery<'w, 's> = LightQuery<'w, 's, SpotLight>;

/// Ticks per block of the change scan: a block whose ticks are all older
/// than the last run is passed over with one test.
const SCAN_BLOCK: usize = 32;

/// Calls `f` for every light of `query` whose component or `GlobalTransform`
/// changed (or was added) since `Cull` last ran, in query order, and returns
/// how many there were. It reads the change-tick columns table by table
/// (contiguous iteration) in blocks of [`SCAN_BLOCK`], so a block with no
/// change costs one pass over its ticks; `Or<(Changed<L>, Changed<GlobalTransform>)>`
/// tests each entity's ticks through the query's fetch.
pub(super) fn for_each_changed<L: Component>(
    query: &LightQuery<L>,
    mut f: impl FnMut(Entity, &L, &GlobalTransform),
) -> usize {
    let mut changed = 0;
    let Ok(tables) = query.contiguous_iter() else {
        // Not dense (no table holds both components): every entity through the query.
        for (e, l, t) in query {
            if l.is_changed() || t.is_changed() {
                f(e, &l, &t);
                changed += 1;
            }
        }
        return changed;
    };
    for (entities, l, t) in tables {
        let rows = Rows::open(entities, l, t);
        let (last, this) = rows.ticks;
        let new = |k: &Tick| k.is_newer_than(last, this);
        // If the summary tick says none of this table's lights changed, only
        // the transforms' ticks are read.
        let lights_changed = !rows.lights_unchanged;
        let Rows {
            lights,
            light_ticks,
            transforms,
            transform_ticks,
            ..
        } = rows;
        let mut visit = |i: usize| {
            f(entities[i], &lights[i], &transforms[i]);
            changed += 1;
        };
        // Two loops written out: one helper over one or two tick columns
        // measured 9 → 12 µs on `light_cost`'s scene 6.
        if lights_changed {
            let blocks = light_ticks.chunks(SCAN_BLOCK).zip(transform_ticks.chunks(SCAN_BLOCK));
            for (b, (lb, tb)) in blocks.enumerate() {
                if !lb.iter().chain(tb).fold(false, |any, k| any | new(k)) {
                    continue;
                }
                for (j, (lk, tk)) in lb.iter().zip(tb).enumerate() {
                    if new(lk) | new(tk) {
                        visit(b * SCAN_BLOCK + j);
                    }
                }
            }
        } else {
            for (b, tb) in transform_ticks.chunks(SCAN_BLOCK).enumerate() {
                if !tb.iter().fold(false, |any, k| any | new(k)) {
                    continue;
                }
                for (j, tk) in tb.iter().enumerate() {
                    if new(tk) {
                        visit(b * SCAN_BLOCK + j);
                    }
                }
            }
        }
    }
    changed
}

/// One table's lights of a kind, as contiguous iteration gives them (both
/// `Cull` paths read them so).
pub(super) struct Rows<'w, L> {
    pub entities: &'w [Entity],
    pub lights: &'w [L],
    pub light_ticks: &'w [Tick],
    /// The query's last and this run, against which the ticks are read.
    pub ticks: (Tick, Tick),
    pub transforms: &'w [GlobalTransform],
    pub transform_ticks: &'w [Tick],
    /// The light components' summary tick (`#[component(summary_tick)]`)
    /// says none of this table's lights changed since the last run.
    pub lights_unchanged: bool,
}

impl<'w, L> Rows<'w, L> {
    /// One table of a [`LightQuery`]'s contiguous iteration.
    pub fn open(entities: &'w [Entity], l: ContiguousRef<'w, L>, t: ContiguousRef<'w, GlobalTransform>) -> Self {
        let ticks = (l.last_run_tick(), l.this_run_tick());
        let (lights, light_ticks) = ContiguousRef::split(l);
        Self {
            entities,
            lights,
            lights_unchanged: light_ticks.summary_tick_is_changed() == Some(false),
            light_ticks: light_ticks.changed(),
            ticks,
            transform_ticks: t.changed_ticks_slice(),
            transforms: t.into_inner(),
        }
    }
}

/// What the indexed path reads besides the light queries (whose change ticks
/// say which lights changed): the store, the removals, and the ambient term
/// (for the reuse test).
#[derive(SystemParam)]
pub struct IndexedLights<'w, 's> {
    store: ResMut<'w, LightStore>,
    ambient: Res<'w, AmbientLight>,
    removed_points: RemovedComponents<'w, 's, PointLight>,
    removed_spots: RemovedComponents<'w, 's, SpotLight>,
    removed_transforms: RemovedComponents<'w, 's, GlobalTransform>,
    state: Local<'s, IndexedState>,
}

/// What a frame's result depends on besides the store: the camera, the
/// viewport, the settings, the ambient term (bits) and the store's generation.
type ReuseKey = (
    Entity,
    Camera,
    GlobalTransform,
    ViewportSize,
    LightingSettings,
    [u32; 3],
    u64,
);

/// The indexed path's memory between frames.
#[derive(Default)]
pub struct IndexedState {
    /// The inputs of the last frame the indexed path computed (`None` after a fused frame).
    last: Option<ReuseKey>,
    /// The camera-relative record errors of visible lights last frame, points then spots.
    gpu_errors: [Vec<LightingError>; 2],
    slots: Vec<u32>,
    directional: Vec<GpuLight>,
    directional_entities: Vec<Entity>,
    /// The slots a frame changed, where the store may be numbered again ([`LightStore::renumber_due`]).
    changed_slots: Vec<u32>,
}

/// One frame's inputs to the indexed path.
pub struct FrameInputs<'a> {
    /// The valid view.
    pub view: &'a ViewState,
    /// The exposure to shade with (already checked).
    pub exposure: f32,
    /// The settings.
    pub settings: &'a LightingSettings,
    /// The viewport.
    pub size: ViewportSize,
    /// The camera entity and its components.
    pub camera: (Entity, Camera, GlobalTransform),
    /// Last frame's stats (a reused frame keeps its counts).
    pub previous: &'a LightingStats,
}

impl IndexedLights<'_, '_> {
    /// Whether the store's records, built with the bits `built`, stand for
    /// `exposure` and `e_min` ([`LightStore::takes`]; while the fused path
    /// runs, as the last indexed frame left them).
    pub(super) fn takes(&self, built: (u32, u32), exposure: f32, e_min: f32) -> bool {
        self.store.takes(built, exposure, e_min)
    }

    /// The fused path runs instead this frame: consume the removals and mark the store stale.
    pub(super) fn stand_down(&mut self) {
        self.removed_points.clear();
        self.removed_spots.clear();
        self.removed_transforms.clear();
        self.store.invalidate();
        self.state.last = None;
    }

    /// The indexed `Cull` (see the module docs). Returns how many point and
    /// spot lights changed since the last run.
    pub(super) fn cull(
        &mut self,
        f: &FrameInputs,
        (directional, points, spots): (&super::cull::DirectionalQuery, &PointQuery, &SpotQuery),
        (visible, records): (&mut VisibleLights, &mut Vec<GpuLight>),
        errors: &mut LightingErrors,
        stats: &mut LightingStats,
    ) -> usize {
        let (changed, built) = self.update_store(f, points, spots);
        stats.store_built = built;
        let state = &mut *self.state;
        let dir_invalid = super::cull::directional_lights(
            directional,
            f.exposure,
            errors,
            &mut state.directional,
            &mut state.directional_entities,
        );
        let (cam, camera, transform) = f.camera;
        let ambient = self.ambient.color.to_array().map(f32::to_bits);
        let key = (
            cam,
            camera,
            transform,
            f.size,
            *f.settings,
            ambient,
            self.store.generation(),
        );
        let same = state.last == Some(key)
            && state.directional == visible.directional
            && state.directional_entities == visible.directional_entities;
        if !same {
            visible.clear();
            std::mem::swap(&mut visible.directional, &mut state.directional);
            std::mem::swap(&mut visible.directional_entities, &mut state.directional_entities);
            state.gpu_errors.iter_mut().for_each(Vec::clear);
            coarse_candidates(&self.store, f.view, &mut state.slots);
            start_records(records, &visible.directional);
            exact_test(
                &self.store,
                (f.view, f.exposure),
                &state.slots,
                (visible, records),
                &mut state.gpu_errors,
            );
            state.last = Some(key);
        }
        visible.reused = same;
        // The fused pass's order: directional, then point lights, then spot lights.
        let [point_errors, spot_errors] = &state.gpu_errors;
        point_errors.iter().for_each(|e| errors.report(e.clone()));
        self.store.report_errors(errors);
        spot_errors.iter().for_each(|e| errors.report(e.clone()));
        stats.lights_invalid = dir_invalid + self.store.invalid_len() + point_errors.len() + spot_errors.len();
        stats.lights_valid = stats.lights_seen - stats.lights_invalid;
        if same {
            let p = f.previous;
            stats.lights_visible = p.lights_visible;
            stats.lights_kept = p.lights_kept;
            stats.lights_dropped = p.lights_dropped;
            stats.clusters = p.clusters;
            stats.cluster_light_pairs = p.cluster_light_pairs;
            stats.max_lights_per_cluster = p.max_lights_per_cluster;
            stats.mean_lights_per_cluster = p.mean_lights_per_cluster;
        } else {
            stats.lights_visible = visible.directional.len() + visible.candidates.len();
        }
        changed
    }

    /// Brings the store up to date; returns how many lights changed since
    /// the last run, and whether the whole store was built.
    ///
    /// This and the two steps below are out of line: with them inlined into
    /// `cull_lights`, scene 6 of `light_cost` (101k lights, none changed)
    /// measured 73.7 against 57.7 µs when the change scan was a `Changed`
    /// query (code placement moves this path by up to 15% between builds).
    #[inline(never)]
    fn update_store(&mut self, f: &FrameInputs, points: &PointQuery, spots: &SpotQuery) -> (usize, bool) {
        let (exposure, e_min) = (f.exposure, f.settings.min_irradiance);
        let key = Some((exposure.to_bits(), e_min.to_bits()));
        let store = &mut *self.store;
        // Only the exposure is new, and the records take it: they stand, but
        // for the reach of the lights of infinite range.
        if let Some(built) = store.build_key
            && store.build_key != key
            && store.takes(built, exposure, e_min)
        {
            store.expose(exposure, e_min);
            store.build_key = key;
        }
        if store.build_key != key {
            // Stale, or built with another E_min, or another exposure that
            // the records cannot take: every record again, each light still
            // stored keeping its slot.
            self.removed_points.clear();
            self.removed_spots.clear();
            self.removed_transforms.clear();
            store.build_key = key;
            store.reserve(points.iter().len() + spots.iter().len());
            store.begin_build();
            let mut changed = 0;
            for (e, l, t) in points {
                let moved = l.is_changed() || t.is_changed();
                changed += usize::from(moved);
                store.build_set(StoredKind::Point, e, point_record(e, &l, &t, exposure, e_min), moved);
            }
            for (e, l, t) in spots {
                let moved = l.is_changed() || t.is_changed();
                changed += usize::from(moved);
                store.build_set(StoredKind::Spot, e, spot_record(e, &l, &t, exposure, e_min), moved);
            }
            store.finish_build();
            return (changed, true);
        }
        for e in self.removed_points.read() {
            if !points.contains(e) {
                store.remove(StoredKind::Point, e);
            }
        }
        for e in self.removed_spots.read() {
            if !spots.contains(e) {
                store.remove(StoredKind::Spot, e);
            }
        }
        for e in self.removed_transforms.read() {
            if !points.contains(e) {
                store.remove(StoredKind::Point, e);
            }
            if !spots.contains(e) {
                store.remove(StoredKind::Spot, e);
            }
        }
        // Where the store may be due to be numbered again by cell, the slots
        // this frame changes (`LightStore::renumber_due`).
        let mut marks = store
            .renumber_due(0)
            .then(|| std::mem::take(&mut self.state.changed_slots));
        let points_changed = for_each_changed(points, |e, l, t| {
            let slot = store.set(StoredKind::Point, e, point_record(e, l, t, exposure, e_min));
            if let Some(m) = &mut marks {
                m.extend(slot);
            }
        });
        let spots_changed = for_each_changed(spots, |e, l, t| {
            let slot = store.set(StoredKind::Spot, e, spot_record(e, l, t, exposure, e_min));
            if let Some(m) = &mut marks {
                m.extend(slot);
            }
        });
        let changed = points_changed + spots_changed;
        let Some(mut marks) = marks else {
            return (changed, false);
        };
        let renumber = store.renumber_due(changed);
        if renumber {
            store.renumber(&marks);
        }
        marks.clear();
        self.state.changed_slots = marks;
        (changed, renumber)
    }
}

/// A world-space box holding the centre of every sphere of radius `r` that
/// [`ClusterLayout::sphere_visible`] accepts: the view volume with each of its
/// planes pushed out by `r` (the test takes the planes one at a time), padded for rounding.
fn view_box(view: &ViewState, r: f32) -> (Vec3, Vec3) {
    let l: &ClusterLayout = &view.layout;
    let to_world = view.view_rotation.transpose();
    let origin = view.origin.as_vec3();
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    let (sec_x, sec_y) = ((1.0 + l.tan_half_x.powi(2)).sqrt(), (1.0 + l.tan_half_y.powi(2)).sqrt());
    for d in [l.near - r, l.far + r] {
        let (x, y) = if l.orthographic {
            (l.tan_half_x + r, l.tan_half_y + r)
        } else {
            (
                (l.tan_half_x * d + r * sec_x).max(0.0),
                (l.tan_half_y * d + r * sec_y).max(0.0),
            )
        };
        for (sx, sy) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
            let p = origin + to_world * Vec3::new(sx * x, sy * y, -d);
            (lo, hi) = (lo.min(p), hi.max(p));
        }
    }
    let pad = 1e-3 * (hi - lo).max_element() + 1e-5 * origin.abs().max_element() + 1e-3;
    (lo - pad, hi + pad)
}

/// The stored slots whose bounds may touch the view: the index's coarse
/// query, or every slot when that query returns over a quarter of them.
#[inline(never)]
fn coarse_candidates(store: &LightStore, view: &ViewState, out: &mut Vec<u32>) {
    out.clear();
    let origin = view.origin.as_vec3();
    let grow = 1e-5 * origin.abs().max_element() + 1e-3;
    let touches = |c: Vec3, r: f32| {
        let rel = c - origin;
        let pad = r * 1e-3 + 1e-5 * (c.abs().max_element() + rel.length()) + grow;
        view.layout.sphere_visible(view.view_rotation * rel, r + pad)
    };
    store.index().query(|r| view_box(view, r), touches, out);
    if out.len() > store.len() / 4 {
        // The view sees much of the world: a pass over the records in memory
        // order is cheaper than visiting a large share of them in cell order.
        out.clear();
        out.extend(store.live_slots());
    }
}

/// How many coarse candidates ahead `exact_test` prefetches the records:
/// they come in index-cell order, scattered over the store, and in a game
/// the store is out of cache by the next frame. Measured in one process on
/// `peer-bevy --levels` scene 5 (1,154 visible of 101,000), prefetch switched
/// on and off every two frames in an experiment build: `Cull` 18–24% faster
/// over eight runs; 16 ahead measured the same.
const RECORDS_AHEAD: usize = 8;

/// The fused pass's exact test on the coarse candidates (their colours and
/// intensities exposed as the fused pass exposes them), into
/// `visible.candidates` and their records into `records`; a visible light
/// whose camera-relative record is out of range goes to `gpu_errors`
/// (points, spots) instead.
#[inline(never)]
fn exact_test(
    store: &LightStore,
    (view, exposure): (&ViewState, f32),
    slots: &[u32],
    (visible, records): (&mut VisibleLights, &mut Vec<GpuLight>),
    gpu_errors: &mut [Vec<LightingError>; 2],
) {
    let layout = &view.layout;
    let rot = view.view_rotation;
    let mut last_key = None;
    visible.descending = true;
    for (i, &slot) in slots.iter().enumerate() {
        if let Some(&ahead) = slots.get(i + RECORDS_AHEAD) {
            store.prefetch(ahead);
        }
        let r = store.get(slot).expect("an indexed slot");
        let pos = super::cull::relative(r.position(), view.origin);
        let bound = r.bound(rot * pos, |v| rot * v);
        if !layout.sphere_visible(bound.center, bound.radius) {
            continue;
        }
        let gpu = r.gpu.at_exposed(pos, exposure);
        if let Err(e) = error::validate_gpu_light(r.entity, &gpu) {
            gpu_errors[usize::from(gpu.kind == LIGHT_SPOT)].push(e);
            continue;
        }
        let c = Candidate {
            score: 0.0,
            order: visible.candidates.len() as u32,
            entity: r.entity,
            bound,
            intensity: r.intensity * exposure,
        };
        let key = c.order_key();
        visible.descending &= last_key.is_none_or(|last| last > key);
        last_key = Some(key);
        records.push(gpu);
        visible.candidates.push(c);
    }
}
