//! [`LightStore`]: every valid point and spot light's GPU record and
//! world-space bound, kept between frames by the indexed `Cull` path
//! ([`super::cull_indexed`]) and changed only where the world changed, plus
//! the world-space [`LightIndex`] of those bounds.
//!
//! # Layout
//! Records live in one packed array indexed by a stable slot number (freed
//! slots are reused), so the index and the slot map hold plain `u32`s and a
//! record moves only when the whole store is built. A build numbers the
//! slots in the order a query visits the index's cells
//! ([`LightIndex::visit_order`]), with the lights that changed on the
//! build's frame after the others in the order the change scan meets them
//! (`LightStore::finish_build`): a view's lights then sit together in
//! memory, where slots in spawn order scatter them over the whole store,
//! and the lights that move every frame are rewritten in order.
//! The slot map is an array indexed by the entity's index
//! (8 bytes per entity index up to the largest with a light; the record's
//! entity confirms the generation), so the lookups of a frame's changed lights
//! run in the ECS's table order instead of hashing. A record is what a
//! visible light needs each frame: the [`GpuLight`] with its world position
//! (made camera-relative per frame) and its colours before the exposure, the
//! peak intensity before the exposure, the reach and, for a spot, the outer
//! angle. Invalid lights are kept apart with their error, so they are
//! reported every frame without being validated again.
//!
//! A record is built by [`point_record`] / [`spot_record`], which validate
//! exactly as the fused pass does ([`super::cull`]) and build the GPU record
//! with the same helpers ([`point_gpu`], [`spot_gpu`]); the visible lights'
//! colours and intensities are exposed when they are read
//! ([`GpuLight::at_exposed`]), with the fused pass's own products, so both
//! paths produce bit-identical lights. What the exposure still decides in a
//! record is whether its exposed intensity is in range and, for a light of
//! infinite range, its reach; `E_min` decides that reach too. The store
//! remembers the values it was built with: a new `E_min` rebuilds every
//! record, and so does a new exposure unless [`LightStore::takes_exposure`]
//! (at most a quarter of the lights of infinite range, which then get their
//! new reach one by one, in slot order; no light whose error follows the
//! exposure; the brightest light's exposed intensity in range).
//!
//! A build (`LightStore::begin_build` … `finish_build`) stores every light
//! again over what the store holds: a light already stored keeps its slot,
//! the lights the build does not meet go, and where the slots are still in
//! cell order the records stay where they are and the index only follows the
//! bounds that changed: about half the time of a build from an empty store
//! (benches/README, "A build over the last one").

use crate::cluster::{LightBound, LightIndex};
use crate::error::{self, LightingError, LightingErrors};
use crate::gpu::{GpuLight, LIGHT_POINT, LIGHT_SPOT, MIN_CONE_SPAN};
use crate::light::{PointLight, SpotLight, peak_intensity};
use crate::transform::GlobalTransform;
use bevy_ecs::entity::EntityHashMap;
use bevy_ecs::prelude::*;
use glam::{Vec3, Vec4};

/// How many entity indices ahead of the light it stores a build prefetches
/// the stored record ([`LightStore::prefetch_entity`]).
const BUILD_AHEAD: u32 = 16;

/// How many lights of infinite range ahead [`LightStore::expose`] prefetches the record.
const EXPOSE_AHEAD: usize = 8;

/// The positions of the set bits of `words`, ascending.
fn set_bits(words: &[u64]) -> impl Iterator<Item = u32> + '_ {
    (0u32..).zip(words).flat_map(|(w, &word)| {
        let mut bits = word;
        std::iter::from_fn(move || {
            (bits != 0).then(|| {
                let b = bits.trailing_zeros();
                bits &= bits - 1;
                w * 64 + b
            })
        })
    })
}

/// No slot: an entity index without a stored light of that kind.
const NO_SLOT: u32 = u32::MAX;

/// Point or spot: the two kinds a store holds (an entity may carry both).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum StoredKind {
    /// A [`PointLight`].
    Point,
    /// A [`SpotLight`].
    Spot,
}

/// One valid light, as the visible-set stages need it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightRecord {
    /// Its entity.
    pub entity: Entity,
    /// The packed light, with `position` in world space (not yet camera-relative).
    pub gpu: GpuLight,
    /// Largest channel of `i_d` and `i_s`, before the exposure.
    pub intensity: f32,
    /// Bound radius: the range, or `r_cull` from `E_min` and the exposed intensity.
    pub reach: f32,
    /// Spot outer half-angle φ (0 for a point light).
    pub outer: f32,
}

impl LightRecord {
    /// The light's kind.
    pub fn kind(&self) -> StoredKind {
        if self.gpu.kind == LIGHT_SPOT {
            StoredKind::Spot
        } else {
            StoredKind::Point
        }
    }

    /// World position.
    pub fn position(&self) -> Vec3 {
        Vec3::from_array(self.gpu.position)
    }

    /// The bound at `position` with the axis turned by `rotate`, as
    /// [`LightBound::point`] / [`LightBound::spot`] define it.
    #[inline]
    pub fn bound(&self, position: Vec3, rotate: impl Fn(Vec3) -> Vec3) -> LightBound {
        match self.kind() {
            StoredKind::Point => LightBound::point(position, self.reach),
            StoredKind::Spot => LightBound::spot(
                position,
                rotate(Vec3::from_array(self.gpu.direction)),
                self.reach,
                self.outer,
            ),
        }
    }

    /// The world-space bounding sphere.
    pub fn world_sphere(&self) -> (Vec3, f32) {
        let b = self.bound(self.position(), |v| v);
        (b.center, b.radius)
    }

    /// The bits of what the world-space bound is made from (position,
    /// direction, reach, outer angle): equal bits, equal bounds.
    fn bound_bits(&self) -> [u32; 8] {
        let [p, d] = [self.gpu.position, self.gpu.direction].map(|v| v.map(f32::to_bits));
        [
            p[0],
            p[1],
            p[2],
            d[0],
            d[1],
            d[2],
            self.reach.to_bits(),
            self.outer.to_bits(),
        ]
    }
}

/// The radius of a light's bound: its range, or the distance past which it adds less than `E_min`.
#[inline]
pub fn reach(range: Option<f32>, intensity: f32, e_min: f32) -> f32 {
    range.unwrap_or_else(|| (intensity / e_min.max(f32::MIN_POSITIVE)).sqrt())
}

/// The GPU record of a point light whose colours are already exposed, at `position`.
#[inline]
pub fn point_gpu(l: &PointLight, position: Vec3) -> GpuLight {
    // Built as four 16-byte lanes: field by field, the record was stored in
    // 4- and 8-byte pieces that the 16-byte loads of its copies could not
    // forward from.
    GpuLight::from_lanes([
        position.extend(f32::from_bits(LIGHT_POINT)),
        Vec4::new(0.0, 0.0, 0.0, l.range.map_or(0.0, |r| 1.0 / r)),
        l.diffuse.extend(0.0),
        l.specular.extend(0.0),
    ])
}

/// The GPU record of a spot light whose colours are already exposed, at `position`, shining along `axis`.
#[inline]
pub fn spot_gpu(l: &SpotLight, axis: Vec3, position: Vec3) -> GpuLight {
    spot_gpu_with(l, axis, position, (l.inner_angle.cos(), l.outer_angle.cos()))
}

/// [`spot_gpu`] with the half-angles' cosines `(cos θ, cos φ)` already
/// computed ([`ConeTrig`](crate::cluster::ConeTrig)).
#[inline]
pub fn spot_gpu_with(l: &SpotLight, axis: Vec3, position: Vec3, (cos_in, cos_out): (f32, f32)) -> GpuLight {
    GpuLight::from_lanes([
        position.extend(f32::from_bits(LIGHT_SPOT)),
        axis.extend(l.range.map_or(0.0, |r| 1.0 / r)),
        l.diffuse.extend(cos_out),
        l.specular.extend(1.0 / (cos_in - cos_out).max(MIN_CONE_SPAN)),
    ])
}

/// Validates a point light as the fused pass does (with `exposure`) and
/// builds its record, with the colours and intensity before the exposure.
pub fn point_record(
    entity: Entity,
    light: &PointLight,
    t: &GlobalTransform,
    exposure: f32,
    e_min: f32,
) -> Result<LightRecord, LightingError> {
    error::validate_point(entity, light, t)?;
    let intensity = peak_intensity(light.diffuse, light.specular);
    // The fused pass's product (its peak of the exposed colours is the same
    // number: scaling by an exposure ≥ 0 keeps the largest channel largest).
    let exposed = intensity * exposure;
    if !error::exposed_ok(exposed) {
        return Err(error::exposed_too_large(entity, exposed));
    }
    Ok(LightRecord {
        entity,
        gpu: point_gpu(light, t.translation()),
        intensity,
        reach: reach(light.range, exposed, e_min),
        outer: 0.0,
    })
}

/// Validates a spot light as the fused pass does (with `exposure`) and
/// builds its record, with the colours and intensity before the exposure.
pub fn spot_record(
    entity: Entity,
    light: &SpotLight,
    t: &GlobalTransform,
    exposure: f32,
    e_min: f32,
) -> Result<LightRecord, LightingError> {
    let axis = error::validate_spot(entity, light, t)?;
    let intensity = peak_intensity(light.diffuse, light.specular);
    let exposed = intensity * exposure;
    if !error::exposed_ok(exposed) {
        return Err(error::exposed_too_large(entity, exposed));
    }
    Ok(LightRecord {
        entity,
        gpu: spot_gpu(light, axis, t.translation()),
        intensity,
        reach: reach(light.range, exposed, e_min),
        outer: light.outer_angle,
    })
}

/// The valid point and spot lights' records and their world-space index, and
/// the standing errors of the invalid ones. Kept by the indexed `Cull` path;
/// stale (and built again over what it holds on its next use) while the fused path runs.
#[derive(Resource, Default, Debug)]
pub struct LightStore {
    records: Vec<LightRecord>,
    live: Vec<bool>,
    free: Vec<u32>,
    /// Per entity index: the slot of its point light and of its spot light (`NO_SLOT`: none).
    slot_of: Vec<[u32; 2]>,
    stored: usize,
    invalid: EntityHashMap<[Option<LightingError>; 2]>,
    invalid_count: usize,
    index: LightIndex,
    /// Bumped by every change to the records: an unchanged value means the
    /// store holds exactly what it held last frame.
    generation: u64,
    /// One bit per slot: it holds a light whose reach follows the exposure
    /// (infinite range). Slot order, so [`Self::expose`] reads the records in memory order.
    rangeless: Vec<u64>,
    /// How many bits of `rangeless` are set.
    rangeless_count: usize,
    /// At least the largest stored intensity (before the exposure): raised
    /// by every record stored, found again by every build.
    max_intensity: f32,
    /// The `(exposure, E_min)` bits the records were built with; `None`: the
    /// store is stale (the fused path ran) and must be rebuilt before use.
    pub(super) build_key: Option<(u32, u32)>,
    /// Between [`Self::begin_build`] and [`Self::finish_build`]: records are
    /// stored without touching the index...
    building: bool,
    /// ... and, per slot, whether the build met its light, and whether that
    /// light changed on the build's frame (`UNSEEN`, `STILL`, `MOVING`).
    build_marks: Vec<u8>,
    /// The slots are as the last build numbered them: none taken or freed
    /// since, no still light's record changed outside a build.
    orderly: bool,
    /// The first slot of the lights the last build found changed (the still
    /// ones before it, in cell order).
    moving_from: usize,
    /// During a build: a slot was taken or freed, a still light's bound
    /// changed, or a light changed from still to moving or back, so the
    /// slots are to be numbered again ([`Self::finish_build`]).
    build_reorder: bool,
    /// Whether the last build kept every slot and every still light's index
    /// entry as they were (`finish_build`'s short way).
    #[cfg(test)]
    last_build_kept: bool,
}

/// A [`LightStore::build_marks`] entry: a slot whose light the build has not met...
const UNSEEN: u8 = 0;
/// ... one it met, unchanged on the build's frame...
const STILL: u8 = 1;
/// ... and one it met, changed on the build's frame.
const MOVING: u8 = 2;

impl LightStore {
    fn slot(&self, kind: StoredKind, entity: Entity) -> Option<u32> {
        let s = self.slot_of.get(entity.index_u32() as usize)?[kind as usize];
        (s != NO_SLOT && self.records[s as usize].entity == entity).then_some(s)
    }

    /// Number of valid stored lights.
    pub fn len(&self) -> usize {
        self.stored
    }

    /// Whether no valid light is stored.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of invalid lights.
    pub fn invalid_len(&self) -> usize {
        self.invalid_count
    }

    /// Reports the standing errors of the invalid lights, a point light's before a
    /// spot light's of the same entity (the fused pass's order, which decides
    /// which error an entity with two bad lights keeps).
    pub(super) fn report_errors(&self, errors: &mut LightingErrors) {
        for e in self.invalid.values().flatten().flatten() {
            errors.report(e.clone());
        }
    }

    /// The record in `slot`, if that slot holds a light.
    pub fn get(&self, slot: u32) -> Option<&LightRecord> {
        let i = slot as usize;
        self.live.get(i).copied().unwrap_or(false).then(|| &self.records[i])
    }

    /// Asks for the record in `slot` to be brought into cache (a software
    /// prefetch, a hint only); a slot past the end is ignored.
    #[inline(always)]
    pub fn prefetch(&self, slot: u32) {
        if let Some(r) = self.records.get(slot as usize) {
            super::prefetch::prefetch(r);
        }
    }

    /// [`Self::prefetch`] for the `kind` light of the entity with index
    /// `index`, if the store holds one. [`Self::build_set`] calls it for the
    /// entity index [`BUILD_AHEAD`] past the light it stores: the ECS hands
    /// out the lights of one table in the order they were spawned, usually
    /// with consecutive indices, while the records are in the index's cell order.
    #[inline(always)]
    fn prefetch_entity(&self, kind: StoredKind, index: u32) {
        if let Some(slots) = self.slot_of.get(index as usize) {
            self.prefetch(slots[kind as usize]);
        }
    }

    /// The slots that hold a light, ascending.
    pub fn live_slots(&self) -> impl Iterator<Item = u32> + '_ {
        (0..).zip(&self.live).filter_map(|(s, &l)| l.then_some(s))
    }

    /// The world-space index of the records' bounds (ids are slots).
    pub fn index(&self) -> &LightIndex {
        &self.index
    }

    /// Whether the store is up to date for the indexed path (it goes stale while the fused path runs).
    pub fn is_current(&self) -> bool {
        self.build_key.is_some()
    }

    /// Forgets everything (records, index, errors) and marks the store stale,
    /// keeping the allocations for the next build.
    pub fn clear(&mut self) {
        self.records.clear();
        self.live.clear();
        self.free.clear();
        self.slot_of.clear();
        self.stored = 0;
        self.invalid.clear();
        self.invalid_count = 0;
        self.index.clear();
        self.generation += 1;
        self.rangeless.clear();
        self.rangeless_count = 0;
        self.max_intensity = 0.0;
        self.build_key = None;
        self.building = false;
        self.orderly = false;
        self.moving_from = 0;
    }

    /// Makes room for `lights` records in all (a build knows the count up front).
    pub(super) fn reserve(&mut self, lights: usize) {
        self.records.reserve(lights.saturating_sub(self.records.len()));
        self.live.reserve(lights.saturating_sub(self.live.len()));
        // The cell map grows to the cells a build uses (a quarter of the
        // lights, reserved once, was ten times the cells of a million lights over 1 km²).
        self.index.reserve(lights, 0);
    }

    /// Starts a build of the whole store: every light is to be stored again
    /// with [`Self::build_set`], and [`Self::finish_build`] then drops the
    /// stored lights the build did not meet. A light already stored keeps
    /// its slot, so a build over a store that still holds last build's lights
    /// (a new `E_min`, or the indexed path coming back after the fused one)
    /// finds them in place; the standing errors are found again by the build.
    pub(super) fn begin_build(&mut self) {
        self.building = true;
        // Every light is stored again.
        self.max_intensity = 0.0;
        self.invalid.clear();
        self.invalid_count = 0;
        self.build_marks.clear();
        self.build_marks.resize(self.records.len(), UNSEEN);
        self.build_reorder = !self.orderly;
    }

    /// [`Self::set`] during a build; `moving`: the light changed on this
    /// frame (its component or transform), so it is likely to change again.
    pub(super) fn build_set(
        &mut self,
        kind: StoredKind,
        entity: Entity,
        state: Result<LightRecord, LightingError>,
        moving: bool,
    ) {
        self.prefetch_entity(kind, entity.index_u32().wrapping_add(BUILD_AHEAD));
        let old = self
            .slot(kind, entity)
            .map(|s| (s, self.records[s as usize].bound_bits()));
        let slot = self.set(kind, entity, state);
        match (old, slot) {
            (Some((s, bits)), Some(t)) if s == t => {
                // Numbered by cell while still, by slot while moving: the
                // order holds while a still light's bound stays and no light
                // turns still or moving.
                let was_moving = s as usize >= self.moving_from;
                if was_moving != moving || !moving && bits != self.records[t as usize].bound_bits() {
                    self.build_reorder = true;
                }
            }
            // Neither stored before nor now (an invalid light).
            (None, None) => {}
            // A slot taken or freed.
            _ => self.build_reorder = true,
        }
        if let Some(slot) = slot {
            let i = slot as usize;
            if self.build_marks.len() <= i {
                self.build_marks.resize(i + 1, UNSEEN);
            }
            self.build_marks[i] = if moving { MOVING } else { STILL };
        }
    }

    /// Ends a build. First the stored lights the build did not meet go
    /// (despawned, or their component removed, while the store was stale).
    /// Then the slots are numbered in the order a query visits the index's
    /// cells ([`LightIndex::visit_order`]), the lights that changed on the
    /// build's frame after the others. A query then finds the records of one
    /// cell, and of the cells beside it along a row, next to each other in
    /// memory (and each cell's list allocated after its neighbour's), where
    /// slots in spawn order scatter a view's lights over the whole store; the
    /// lights that move every frame are rewritten every frame, and stay
    /// together.
    ///
    /// Where the slots already are in that order (a build over last build's
    /// lights, none of them moved to another cell, none added or gone), the
    /// records stay where they are and the index only follows the bounds
    /// that changed. Otherwise the records are permuted in place and indexed
    /// again from scratch, in their new order.
    pub(super) fn finish_build(&mut self) {
        let marks = std::mem::take(&mut self.build_marks);
        let met = |s: usize| marks.get(s).copied().unwrap_or(UNSEEN);
        for s in 0..self.records.len() {
            if self.live[s] && met(s) == UNSEEN {
                self.remove_slot(s as u32);
                self.build_reorder = true;
            }
        }
        self.building = false;
        self.orderly = true;
        #[cfg(test)]
        {
            self.last_build_kept = !self.build_reorder;
        }
        if !self.build_reorder {
            // Every slot as the last build numbered it, no still light's
            // bound changed: only the moving lights' index entries follow.
            for slot in self.moving_from..self.stored {
                let (center, radius) = self.records[slot].world_sphere();
                self.index.set(slot as u32, center, radius);
            }
            return;
        }
        // The live slots by where a query meets them, then the moving ones
        // in the order the change scan meets them, the free ones last.
        let mut order: Vec<(u64, u32)> = (0u32..)
            .zip(self.records.iter().zip(&self.live))
            .map(|(s, (r, &live))| {
                let key = if !live {
                    u64::MAX
                } else if met(s as usize) == MOVING {
                    // In the order the change scan meets them (the build's).
                    (1 << 63) | u64::from(s)
                } else {
                    let (center, radius) = r.world_sphere();
                    LightIndex::visit_order(center, radius)
                };
                (key, s)
            })
            .collect();
        order.sort_unstable();
        let live = self.stored;
        self.moving_from = order[..live].partition_point(|&(key, _)| key < 1 << 63);
        let in_place = (0u32..).zip(&order[..live]).all(|(i, &(_, s))| s == i);
        if !in_place {
            // Slot `i` takes the record in slot `order[i]`: each cycle of the
            // permutation moved through one held record. The index starts afresh.
            const MOVED: u32 = u32::MAX;
            let mut from: Vec<u32> = order.iter().map(|&(_, s)| s).collect();
            drop(order);
            for i in 0..from.len() {
                if from[i] == MOVED {
                    continue;
                }
                let held = self.records[i];
                let mut j = i;
                loop {
                    let k = std::mem::replace(&mut from[j], MOVED) as usize;
                    if k == i {
                        self.records[j] = held;
                        break;
                    }
                    self.records[j] = self.records[k];
                    j = k;
                }
            }
            self.index.clear();
            // The lights of infinite range moved with their records.
            self.rangeless.iter_mut().for_each(|w| *w = 0);
            self.rangeless_count = 0;
            for slot in 0..live as u32 {
                self.mark_rangeless(slot, self.records[slot as usize].gpu.reach_follows_exposure());
            }
        }
        // In place, the index keeps its entries and follows the bounds that changed.
        self.index.begin_bulk();
        for (slot, r) in (0u32..).zip(&self.records[..live]) {
            self.slot_of[r.entity.index_u32() as usize][r.kind() as usize] = slot;
            let (center, radius) = r.world_sphere();
            self.index.set(slot, center, radius);
        }
        self.index.end_bulk();
        self.live.iter_mut().enumerate().for_each(|(s, l)| *l = s < live);
        self.free.clear();
        self.free.extend((live as u32..self.records.len() as u32).rev());
    }

    /// Whether a build would number the store better than it stands, after a
    /// frame on which `changed` lights changed: more than a quarter of the
    /// stored lights sit among the moving ones, which a build numbers in the
    /// order the change scan meets them, not by cell (every light, where
    /// the build's frame changed them all: a level's first frame, with
    /// `CullPath::Indexed` forced), and at most a quarter of those changed.
    /// The slots of a query's still lights are then scattered through the
    /// store, and a build numbers them by cell (with `CullPath::Indexed`
    /// forced at a million lights, still frames took 2.9–5.2 ms numbered
    /// so, against 2.0–3.1 ms by cell, on `light_cost --exposure-fade`).
    /// The indexed path then numbers the store again at once (`LightStore::renumber`).
    /// `renumber_due(0)`: whether a frame's changes could make it due.
    pub fn renumber_due(&self, changed: usize) -> bool {
        let moving = self.stored.saturating_sub(self.moving_from);
        moving * 4 > self.stored && changed * 4 <= moving
    }

    /// Numbers the slots again as a build would on this frame, the records
    /// as they stand (each current): by cell, the lights in `changed` (the
    /// slots this frame's changes set) after the others, as moving ones
    /// ([`Self::finish_build`]). Without the pass over every light a build
    /// makes, its records or its errors. The moving lights it leaves are at
    /// most a quarter of the store where [`Self::renumber_due`] asked, so it
    /// does not ask again until a build numbers more as moving.
    pub(super) fn renumber(&mut self, changed: &[u32]) {
        self.generation += 1;
        self.build_marks.clear();
        self.build_marks.resize(self.records.len(), STILL);
        for &s in changed {
            self.build_marks[s as usize] = MOVING;
        }
        self.build_reorder = true;
        self.finish_build();
    }

    /// Whether the store takes `exposure` without a build. The records
    /// hold the colours and intensities before the exposure, so what a new
    /// one changes is the reach of the lights of infinite range, which
    /// `expose` updates, one by one. So it does unless more than a
    /// quarter of the lights have an infinite range (more than the changes
    /// the indexed path takes on a frame, [`LEAVE_INDEXED_ABOVE`](super::cull::LEAVE_INDEXED_ABOVE)),
    /// a light's error follows the exposure ([`error::follows_exposure`]:
    /// it may mend), or the brightest light's exposed intensity is out of
    /// range (then so may others' be). At most a few invalid lights are read.
    pub fn takes_exposure(&self, exposure: f32) -> bool {
        self.rangeless_len() * 4 <= self.stored
            && error::exposed_ok(self.max_intensity * exposure)
            && !self.invalid.values().flatten().flatten().any(error::follows_exposure)
    }

    /// Whether records built with the `(exposure, E_min)` bits `built` stand
    /// for `exposure` and `e_min`: the same `E_min`, and the same exposure or
    /// one the store [takes](Self::takes_exposure). The one test of both the
    /// auto choice (from the last frame's values) and the indexed path (from
    /// the store's).
    pub fn takes(&self, built: (u32, u32), exposure: f32, e_min: f32) -> bool {
        built.1 == e_min.to_bits() && (built.0 == exposure.to_bits() || self.takes_exposure(exposure))
    }

    /// Stored lights of infinite range, whose reach follows the exposure.
    pub fn rangeless_len(&self) -> usize {
        self.rangeless_count
    }

    /// Marks whether `slot` holds a light of infinite range.
    fn mark_rangeless(&mut self, slot: u32, rangeless: bool) {
        let (word, bit) = (slot as usize / 64, 1u64 << (slot % 64));
        if self.rangeless.len() <= word {
            if !rangeless {
                return;
            }
            self.rangeless.resize(word + 1, 0);
        }
        let w = &mut self.rangeless[word];
        if (*w & bit != 0) != rangeless {
            *w ^= bit;
            if rangeless {
                self.rangeless_count += 1;
            } else {
                self.rangeless_count -= 1;
            }
        }
    }

    /// Gives each stored light of infinite range its reach at `exposure`
    /// (`r_cull` from the exposed intensity, as the fused pass computes it)
    /// and its index entry; the other records do not depend on the
    /// exposure. For a new exposure that [`Self::takes_exposure`].
    pub(super) fn expose(&mut self, exposure: f32, e_min: f32) {
        if self.rangeless_count == 0 {
            return;
        }
        self.generation += 1;
        let Self {
            rangeless,
            records,
            index,
            orderly,
            moving_from,
            ..
        } = self;
        // The slots are ascending, but the gaps between them are irregular
        // where the records are in cell order: the records are prefetched.
        let mut ahead = set_bits(rangeless).skip(EXPOSE_AHEAD);
        for slot in set_bits(rangeless) {
            if let Some(a) = ahead.next() {
                super::prefetch::prefetch(&records[a as usize]);
                if let Some(entry) = index.entry(a) {
                    super::prefetch::prefetch(entry);
                }
            }
            let r = &mut records[slot as usize];
            r.reach = reach(None, r.intensity * exposure, e_min);
            let (center, radius) = r.world_sphere();
            index.set(slot, center, radius);
            // A still light's bound changed: the next build numbers the slots again.
            *orderly &= slot as usize >= *moving_from;
        }
    }

    /// Marks the store stale without freeing it: the next indexed frame rebuilds it.
    pub(super) fn invalidate(&mut self) {
        self.build_key = None;
    }

    /// A counter that changes whenever the stored lights change.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Applies a light's new state: stores a valid record (in place when the
    /// light was already stored; returns its slot) or its error.
    pub fn set(&mut self, kind: StoredKind, entity: Entity, state: Result<LightRecord, LightingError>) -> Option<u32> {
        self.generation += 1;
        match state {
            Ok(record) => {
                self.clear_error(kind, entity);
                let slot = match self.slot(kind, entity) {
                    Some(s) => s,
                    None => self.allocate(kind, entity),
                };
                self.mark_rangeless(slot, record.gpu.reach_follows_exposure());
                self.max_intensity = self.max_intensity.max(record.intensity);
                if !self.building {
                    let (center, radius) = record.world_sphere();
                    self.index.set(slot, center, radius);
                    // A still light changed: the next build numbers the slots again.
                    self.orderly &= slot as usize >= self.moving_from;
                }
                self.records[slot as usize] = record;
                Some(slot)
            }
            Err(e) => {
                self.remove_record(kind, entity);
                let errors = self.invalid.entry(entity).or_default();
                if errors[kind as usize].is_none() {
                    self.invalid_count += 1;
                }
                errors[kind as usize] = Some(e);
                None
            }
        }
    }

    /// Forgets a light of `kind` on `entity` (removed or despawned).
    pub fn remove(&mut self, kind: StoredKind, entity: Entity) {
        self.generation += 1;
        self.remove_record(kind, entity);
        self.clear_error(kind, entity);
    }

    fn allocate(&mut self, kind: StoredKind, entity: Entity) -> u32 {
        self.orderly &= self.building;
        let slot = self.free.pop().unwrap_or_else(|| {
            self.records.push(LightRecord {
                entity,
                gpu: GpuLight::default(),
                intensity: 0.0,
                reach: 0.0,
                outer: 0.0,
            });
            self.live.push(false);
            (self.records.len() - 1) as u32
        });
        self.live[slot as usize] = true;
        self.records[slot as usize].entity = entity;
        let i = entity.index_u32() as usize;
        if self.slot_of.len() <= i {
            self.slot_of.resize(i + 1, [NO_SLOT; 2]);
        }
        self.slot_of[i][kind as usize] = slot;
        self.stored += 1;
        slot
    }

    fn remove_record(&mut self, kind: StoredKind, entity: Entity) {
        if let Some(slot) = self.slot(kind, entity) {
            self.remove_slot(slot);
        }
    }

    /// Frees a live slot (and its entity's entry in the slot map, unless the
    /// entity index has since been given to another entity's light).
    fn remove_slot(&mut self, slot: u32) {
        self.orderly &= self.building;
        let r = &self.records[slot as usize];
        let (kind, i) = (r.kind() as usize, r.entity.index_u32() as usize);
        if let Some(slots) = self.slot_of.get_mut(i)
            && slots[kind] == slot
        {
            slots[kind] = NO_SLOT;
        }
        self.mark_rangeless(slot, false);
        self.stored -= 1;
        self.live[slot as usize] = false;
        self.index.remove(slot);
        self.free.push(slot);
    }

    fn clear_error(&mut self, kind: StoredKind, entity: Entity) {
        if self.invalid_count == 0 {
            return;
        }
        if let Some(errors) = self.invalid.get_mut(&entity)
            && errors[kind as usize].take().is_some()
        {
            self.invalid_count -= 1;
            if errors.iter().all(Option::is_none) {
                self.invalid.remove(&entity);
            }
        }
    }

    /// Heap bytes held by the store and its index (capacities), for memory reports.
    pub fn heap_bytes(&self) -> usize {
        self.records.capacity() * size_of::<LightRecord>()
            + self.live.capacity()
            + self.free.capacity() * 4
            + self.slot_of.capacity() * size_of::<[u32; 2]>()
            + self.invalid.capacity() * (size_of::<(Entity, [Option<LightingError>; 2])>() + 1)
            + self.rangeless.capacity() * 8
            + self.index.heap_bytes()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cluster::xorshift_unit;

    fn record(entity: Entity, p: Vec3, reach: f32) -> LightRecord {
        LightRecord {
            entity,
            gpu: GpuLight {
                position: p.to_array(),
                kind: LIGHT_POINT,
                ..GpuLight::default()
            },
            intensity: 1.0,
            reach,
            outer: 0.0,
        }
    }

    /// Every slot's record, by entity, and the index's ids of the whole world.
    fn check(store: &LightStore, lights: &[(Entity, Vec3, f32)]) {
        assert_eq!(store.len(), lights.len());
        // The bits of the lights of infinite range (every test record: `inv_range` 0) follow their slots.
        let bit = |s: usize| store.rangeless.get(s / 64).is_some_and(|w| w & (1 << (s % 64)) != 0);
        for s in 0..store.records.len() {
            let want = store.live[s] && store.records[s].gpu.reach_follows_exposure();
            assert_eq!(bit(s), want, "slot {s}'s bit of infinite range");
        }
        assert_eq!(store.rangeless_len(), lights.len());
        for &(e, p, r) in lights {
            let slot = store.slot(StoredKind::Point, e).expect("a stored light");
            assert_eq!(store.get(slot), Some(&record(e, p, r)), "{e:?}");
        }
        let mut found = Vec::new();
        let everything = |_: f32| (Vec3::splat(-1e4), Vec3::splat(1e4));
        store.index().query(everything, |_, _| true, &mut found);
        found.sort_unstable();
        let live: Vec<u32> = store.live_slots().collect();
        assert_eq!(found, live, "the index holds every live slot once");
        // Each in the cell that holds its centre.
        for &(e, p, _) in lights {
            let slot = store.slot(StoredKind::Point, e).expect("a stored light");
            let mut near = Vec::new();
            store.index().query(|_| (p - 0.01, p + 0.01), |_, _| true, &mut near);
            assert!(near.contains(&slot), "{e:?} indexed where it is");
        }
    }

    /// 3,000 point lights over 400 m × 400 m, entities 1 to 3,000: mostly
    /// small, some for the coarser levels, one too large for the grid.
    fn scattered(seed: u64) -> Vec<(Entity, Vec3, f32)> {
        let mut rnd = xorshift_unit(seed);
        (0..3000u32)
            .map(|i| {
                let p = Vec3::new(rnd() * 400.0 - 200.0, rnd() * 5.0, rnd() * 400.0 - 200.0);
                let r = match i % 50 {
                    0 => 40.0,
                    1 if i == 1 => 1e9,
                    _ => 0.3 + rnd() * 2.7,
                };
                (Entity::from_raw_u32(i + 1).unwrap(), p, r)
            })
            .collect()
    }

    fn broken(entity: Entity) -> Result<LightRecord, LightingError> {
        Err(LightingError::NonFinite {
            entity,
            field: "PointLight.diffuse",
        })
    }

    /// A whole build: `lights` valid, `invalid` not, every tenth entity index changed on the build's frame.
    fn build(store: &mut LightStore, lights: &[(Entity, Vec3, f32)], invalid: &[Entity]) {
        build_moving(store, lights, invalid, |e| e.index_u32() % 10 == 3);
    }

    /// [`build`] with the lights `moving` says changed on the build's frame.
    fn build_moving(
        store: &mut LightStore,
        lights: &[(Entity, Vec3, f32)],
        invalid: &[Entity],
        moving: impl Fn(Entity) -> bool,
    ) {
        store.begin_build();
        for &(e, p, r) in lights {
            store.build_set(StoredKind::Point, e, Ok(record(e, p, r)), moving(e));
        }
        for &e in invalid {
            store.build_set(StoredKind::Point, e, broken(e), false);
        }
        store.finish_build();
    }

    /// A build over a store that still holds the last build's lights (a new
    /// `E_min`, or the indexed path back after the fused one) keeps every
    /// slot where nothing changed, and otherwise gives what a build from an
    /// empty store gives: the lights it did not meet gone (also one whose
    /// entity index went to a new entity), moved, new, fixed and broken
    /// lights where they belong, the errors found again, the index right.
    #[test]
    fn a_build_over_the_last_one_matches_a_build_from_nothing() {
        let mut lights = scattered(0x5e_ed);
        let mut invalid: Vec<Entity> = (0..20).map(|i| Entity::from_raw_u32(5000 + i).unwrap()).collect();
        let mut store = LightStore::default();
        build(&mut store, &lights, &invalid);
        check(&store, &lights);
        let slots = |store: &LightStore, lights: &[(Entity, Vec3, f32)]| -> Vec<u32> {
            lights
                .iter()
                .map(|l| store.slot(StoredKind::Point, l.0).unwrap())
                .collect()
        };
        assert!(!store.last_build_kept, "a build from an empty store numbers its slots");
        let before = slots(&store, &lights);
        build(&mut store, &lights, &invalid);
        assert!(store.last_build_kept, "nothing changed");
        assert_eq!(
            slots(&store, &lights),
            before,
            "nothing changed: every light kept its slot"
        );
        check(&store, &lights);
        assert_eq!(store.invalid_len(), 20);

        // While the store was stale: lights gone, moved to other cells, new,
        // an entity index given to a new entity, invalid lights fixed, valid ones broken.
        let gone: Vec<Entity> = lights.drain(400..700).map(|l| l.0).collect();
        for (i, l) in lights.iter_mut().enumerate().step_by(11) {
            l.1 += Vec3::new(37.0, 0.0, (i % 5) as f32 * 9.0);
        }
        let reused = Entity::from_index_and_generation(gone[7].index(), gone[7].generation().after_versions(1));
        lights.push((reused, Vec3::new(1.0, 2.0, 3.0), 1.5));
        lights.extend((0..200u32).map(|i| {
            (
                Entity::from_raw_u32(8000 + i).unwrap(),
                Vec3::new(i as f32, 1.0, -50.0),
                2.0,
            )
        }));
        lights.extend(invalid.drain(..5).map(|e| (e, Vec3::new(-60.0, 1.0, 60.0), 1.0)));
        invalid.extend(lights.drain(1000..1010).map(|l| l.0));
        build(&mut store, &lights, &invalid);
        assert!(!store.last_build_kept, "lights moved, came and went");
        check(&store, &lights);
        assert!(
            gone.iter()
                .all(|&e| e == gone[7] || store.slot(StoredKind::Point, e).is_none())
        );
        assert_eq!(
            store.slot(StoredKind::Point, gone[7]),
            None,
            "the old entity of a reused index is gone"
        );
        let fresh_of = |lights: &[(Entity, Vec3, f32)], invalid: &[Entity]| {
            let mut fresh = LightStore::default();
            build(&mut fresh, lights, invalid);
            fresh
        };
        let fresh = fresh_of(&lights, &invalid);
        assert_eq!(store.len(), fresh.len());
        assert_eq!(store.invalid_len(), fresh.invalid_len());
        let mut errors: Vec<Entity> = store.invalid.keys().copied().collect();
        let mut fresh_errors: Vec<Entity> = fresh.invalid.keys().copied().collect();
        errors.sort_unstable();
        fresh_errors.sort_unstable();
        assert_eq!(errors, fresh_errors, "the same lights in error");
        // Numbered as a fresh build numbers them: the same cells slot by slot, then the moving ones.
        let kinds = |store: &LightStore| -> Vec<(bool, u64)> {
            (0..store.len() as u32)
                .map(|s| {
                    let r = store.get(s).expect("the live slots first");
                    let (c, radius) = r.world_sphere();
                    let moving = r.entity.index_u32() % 10 == 3;
                    (moving, if moving { 0 } else { LightIndex::visit_order(c, radius) })
                })
                .collect()
        };
        assert_eq!(kinds(&store), kinds(&fresh));
        // And a build after that keeps every slot again, the index following
        // the moving lights (numbered by slot, not by cell) that moved far.
        for l in lights.iter_mut().filter(|l| l.0.index_u32() % 10 == 3) {
            l.1 += Vec3::new(0.0, 0.0, 150.0);
        }
        let before = slots(&store, &lights);
        build(&mut store, &lights, &invalid);
        assert!(store.last_build_kept, "only moving lights moved");
        assert_eq!(slots(&store, &lights), before);
        check(&store, &lights);
        // A still light moved while the store was stale: the build sees it
        // and numbers the slots again.
        lights[7].1 += Vec3::new(0.0, 0.0, 70.0);
        assert!(lights[7].0.index_u32() % 10 != 3);
        build(&mut store, &lights, &invalid);
        assert!(!store.last_build_kept, "a still light moved");
        check(&store, &lights);
        assert_eq!(kinds(&store), kinds(&fresh_of(&lights, &invalid)));
        // A new light that changed on the build's frame (its slot after the
        // others, in order) while the moving lights moved far: the slots
        // stay, and the index follows the moved bounds.
        let newcomer = Entity::from_raw_u32(9003).unwrap();
        lights.push((newcomer, Vec3::new(5.0, 1.0, 5.0), 1.0));
        for l in lights.iter_mut().filter(|l| l.0.index_u32() % 10 == 3) {
            l.1 += Vec3::new(0.0, 0.0, -120.0);
        }
        let before = slots(&store, &lights[..lights.len() - 1]);
        build(&mut store, &lights, &invalid);
        assert!(!store.last_build_kept, "a light came");
        assert_eq!(slots(&store, &lights[..lights.len() - 1]), before, "in place");
        check(&store, &lights);
        // Lights gone while the store was stale, nothing else: the slots close up.
        lights.truncate(lights.len() - 40);
        lights.drain(10..30);
        build(&mut store, &lights, &invalid);
        assert!(!store.last_build_kept, "lights went");
        check(&store, &lights);
        assert_eq!(kinds(&store), kinds(&fresh_of(&lights, &invalid)));
        // A still light changed on the build's frame, far: it joins the moving ones.
        let turned = lights[9].0;
        assert!(turned.index_u32() % 10 != 3);
        lights[9].1 += Vec3::new(-80.0, 0.0, 0.0);
        build_moving(&mut store, &lights, &invalid, |e| {
            e.index_u32() % 10 == 3 || e == turned
        });
        assert!(!store.last_build_kept, "a still light turned moving");
        check(&store, &lights);
        build(&mut store, &lights, &invalid);
        assert!(!store.last_build_kept, "and back");
        check(&store, &lights);
        assert_eq!(kinds(&store), kinds(&fresh_of(&lights, &invalid)));
        // A still light changed between builds, as the indexed path changes
        // it: the next build numbers the slots again, by its new cell.
        let l = &mut lights[5];
        assert!(l.0.index_u32() % 10 != 3);
        l.1 += Vec3::new(90.0, 0.0, 0.0);
        store.set(StoredKind::Point, l.0, Ok(record(l.0, l.1, l.2)));
        build(&mut store, &lights, &invalid);
        assert!(!store.last_build_kept, "a still light moved since the last build");
        check(&store, &lights);
        assert_eq!(kinds(&store), kinds(&fresh_of(&lights, &invalid)));
    }

    /// A build numbers the slots in the order a query visits the cells,
    /// keeps every light findable by its entity and in the index, and the
    /// store goes on as before after it: moves, removals, reused slots.
    /// A new exposure stands on the stored records unless too many of them
    /// have an infinite range (more than a quarter: counted through stores,
    /// changes, removals and builds, each given its new reach by `expose`),
    /// an exposed colour's error stands, or the brightest light would
    /// overflow at the new exposure (judged by the largest intensity stored,
    /// which a build finds again).
    #[test]
    fn the_store_takes_a_new_exposure_unless_a_record_follows_it() {
        let mut store = LightStore::default();
        let e = |i: u32| Entity::from_raw_u32(i).unwrap();
        let at = |x: f32| GlobalTransform::from_translation(Vec3::new(x, 0.0, 0.0));
        let (ranged, infinite) = (PointLight::new(Vec3::ONE).with_range(2.0), PointLight::new(Vec3::ONE));
        let bright = PointLight::new(Vec3::splat(1e11)).with_range(2.0);
        let set = |store: &mut LightStore, i: u32, l: &PointLight| {
            store.set(StoredKind::Point, e(i), point_record(e(i), l, &at(i as f32), 1.0, 1e-3));
        };
        let reach_of = |store: &LightStore, i: u32| {
            let slot = store.slot(StoredKind::Point, e(i)).expect("stored");
            store.get(slot).unwrap().reach
        };
        (1..=9).for_each(|i| set(&mut store, i, &ranged));
        assert!(store.takes_exposure(2.0));
        assert_eq!(
            store.get(0).unwrap().gpu.diffuse,
            [1.0; 3],
            "the colours before the exposure"
        );
        // Three of twelve with an infinite range: a quarter, taken.
        (10..=12).for_each(|i| set(&mut store, i, &infinite));
        assert_eq!(store.rangeless_len(), 3);
        assert!(store.takes_exposure(2.0), "a quarter of infinite range");
        assert_eq!(reach_of(&store, 10), reach(None, 1.0, 1e-3));
        store.expose(4.0, 1e-3);
        assert_eq!(
            reach_of(&store, 10),
            reach(None, 4.0, 1e-3),
            "the reach at the new exposure"
        );
        assert_eq!(reach_of(&store, 1), 2.0, "a range stands");
        set(&mut store, 4, &infinite);
        assert!(!store.takes_exposure(2.0), "four of twelve: more than a quarter");
        set(&mut store, 4, &ranged);
        assert!(store.takes_exposure(2.0), "given a range");
        set(&mut store, 4, &infinite);
        store.remove(StoredKind::Point, e(4));
        assert_eq!(store.rangeless_len(), 3, "removed");
        set(&mut store, 13, &infinite);
        assert!(!store.takes_exposure(2.0), "four of twelve");
        // Every light but 4, 12 and 13 again, with a range.
        let rebuild = |store: &mut LightStore| {
            store.begin_build();
            for i in (1..=11).filter(|&i| i != 4) {
                let r = point_record(e(i), &ranged, &at(i as f32), 1.0, 1e-3);
                store.build_set(StoredKind::Point, e(i), r, false);
            }
            store.finish_build();
        };
        rebuild(&mut store);
        assert_eq!(store.rangeless_len(), 0, "given ranges, or not met by the build");
        set(&mut store, 3, &bright);
        assert!(
            store.takes_exposure(10.0) && !store.takes_exposure(20.0),
            "1e11 times 20 is past MAX_COLOR"
        );
        store.set(
            StoredKind::Point,
            e(3),
            point_record(e(3), &bright, &at(3.0), 20.0, 1e-3),
        );
        assert_eq!(store.invalid_len(), 1, "too bright at exposure 20");
        assert!(!store.takes_exposure(1.0), "an exposed colour out of range may mend");
        set(&mut store, 3, &ranged);
        assert!(!store.takes_exposure(20.0), "the largest intensity stays until a build");
        rebuild(&mut store);
        assert!(store.takes_exposure(20.0), "found again by the build");
    }

    /// Asserts that slots `0..still` hold lights `moving` says are not, in
    /// the order a query visits their cells; returns those orders.
    fn still_lights_by_cell(store: &LightStore, still: usize, moving: impl Fn(Entity) -> bool) -> Vec<u64> {
        let orders: Vec<u64> = (0..still as u32)
            .map(|s| {
                let r = store.get(s).unwrap();
                assert!(!moving(r.entity), "slot {s}: the still lights first");
                let (c, radius) = r.world_sphere();
                LightIndex::visit_order(c, radius)
            })
            .collect();
        assert!(orders.is_sorted(), "the still lights' slots in visit order");
        orders
    }

    /// A build on whose frame every light changed numbers them all as
    /// moving: once a quarter or fewer of them change on a frame, the store
    /// asks to be numbered again. A build with a tenth moving does not ask,
    /// however few change. Renumbered with a twentieth changed, the store
    /// holds the same lights, the still ones by cell and the changed ones
    /// after them, and does not ask again.
    #[test]
    fn a_store_numbered_as_moving_asks_to_be_renumbered_once_its_lights_sit_still() {
        let lights = scattered(0x0dd);
        let n = lights.len();
        let mut store = LightStore::default();
        build_moving(&mut store, &lights, &[], |_| true);
        assert!(!store.renumber_due(n), "every light changed again");
        assert!(!store.renumber_due(n / 4 + 1), "more than a quarter changed");
        assert!(store.renumber_due(n / 4), "a quarter changed");
        assert!(store.renumber_due(0), "none changed");
        build(&mut store, &lights, &[]);
        assert!(!store.renumber_due(0), "a tenth moving, numbered by cell");
        check(&store, &lights);
        // Renumbered instead: every twentieth light changed on this frame.
        build_moving(&mut store, &lights, &[], |_| true);
        let changed: Vec<u32> = store.live_slots().filter(|s| s % 20 == 7).collect();
        let moving: Vec<Entity> = changed.iter().map(|&s| store.get(s).unwrap().entity).collect();
        let generation = store.generation();
        store.renumber(&changed);
        assert!(store.generation() > generation, "the slots changed");
        check(&store, &lights);
        assert!(!store.renumber_due(0), "a twentieth moving");
        let still = n - moving.len();
        still_lights_by_cell(&store, still, |e| moving.contains(&e));
        let after: Vec<Entity> = (still as u32..n as u32).map(|s| store.get(s).unwrap().entity).collect();
        assert_eq!(after, moving, "then the changed ones, in their old slots' order");
    }

    #[test]
    fn a_build_numbers_the_slots_in_cell_order() {
        let mut lights = scattered(0xb0_11d);
        let mut store = LightStore::default();
        store.begin_build();
        // Every tenth light changed on the build's frame.
        let moving = |e: Entity| e.index_u32() % 10 == 3;
        for &(e, p, r) in &lights {
            store.build_set(StoredKind::Point, e, Ok(record(e, p, r)), moving(e));
        }
        assert!(store.index().is_empty(), "nothing indexed before the build ends");
        store.finish_build();
        check(&store, &lights);
        let still = lights.len() - lights.iter().filter(|l| moving(l.0)).count();
        let orders = still_lights_by_cell(&store, still, moving);
        assert!(
            orders.windows(2).filter(|w| w[0] == w[1]).count() > 1000,
            "cells shared"
        );
        let after: Vec<u32> = (still as u32..lights.len() as u32)
            .map(|s| store.get(s).unwrap().entity.index_u32())
            .collect();
        assert!(after.iter().all(|&i| i % 10 == 3), "then the moving ones");
        assert!(after.is_sorted(), "in the order they were stored");
        // Afterwards: moved lights stay in their slots, removed ones free theirs for new ones.
        for (i, l) in lights.iter_mut().enumerate().step_by(7) {
            l.1 += Vec3::new(30.0, 0.0, (i % 3) as f32);
            store.set(StoredKind::Point, l.0, Ok(record(l.0, l.1, l.2)));
        }
        for l in lights.drain(100..200) {
            store.remove(StoredKind::Point, l.0);
        }
        for i in 0..150u32 {
            let (e, p) = (Entity::from_raw_u32(10_000 + i).unwrap(), Vec3::new(i as f32, 1.0, 0.0));
            store.set(StoredKind::Point, e, Ok(record(e, p, 1.0)));
            lights.push((e, p, 1.0));
        }
        check(&store, &lights);
        assert_eq!(store.records.len(), 3050, "the freed slots were reused first");
    }
}
