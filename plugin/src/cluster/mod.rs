//! The CPU side of clustered shading: view-space light bounds, frustum
//! culling, ranking under the budget N, and cluster assignment. Pure glam, no
//! wgpu, so every step is testable without a device.
//!
//! # The grid
//! The view frustum is cut into `x × y` screen tiles and `z` depth slices
//! ([`ClusterGrid`](crate::ClusterGrid)). Slice 0 spans `[near, first_slice_depth]`; slices
//! `1..z` are exponential from `first_slice_depth` to `far`:
//!
//! ```text
//! slice(depth) = 0                                             if depth < first
//!              = 1 + floor(ln(depth / first) · (z − 1) / ln(far / first))   otherwise
//! ```
//!
//! The fragment shader computes the same index from the pixel and the view
//! depth (`dot(P, camera_forward)`), so cluster bounds here are inflated by a
//! relative 1e-4 to stay conservative against f32 rounding at cluster edges.
//!
//! # Orthographic views
//! For an orthographic camera ([`ClusterLayout::orthographic`]) the view
//! volume is a box, so each screen tile is an axis-aligned box in view space
//! (not a pyramid through the eye), and the slices are linear in depth,
//! since an object's size on screen does not change with its depth:
//!
//! ```text
//! slice(depth) = clamp(floor((depth − near) · z / (far − near)), 0, z − 1)
//! ```
//!
//! The same code paths serve both views: a tile's boundary is a plane with
//! an offset (0 through the eye in perspective), a tile range is computed
//! from view-space extents instead of slopes, and depths are padded by an
//! absolute `1e-4 · (far + half-width + half-height)` (the near plane may be 0).
//! Culling tests a sphere against the box, and the budget ranks by intensity
//! (the `Rank` system replaces [`contribution_estimate`]: distance to an
//! orthographic camera changes neither how large nor how bright a light
//! appears). The shader picks linear slices when `GpuFrame::orthographic` is set.
//!
//! # Per frame
//! 1. [`LightBound`]: a sphere for a point light; a sphere plus a cone for a
//!    spot light. The radius is the light's range, or `r_cull` from `E_min`.
//! 2. [`ClusterLayout::sphere_visible`]: sphere against the six frustum planes.
//! 3. [`rank_lights`]: when more than N survive, keep the N with the largest
//!    [`contribution_estimate`] (the intensity for an orthographic view),
//!    ties broken by the order key (kind, then entity bits); otherwise keep
//!    all of them, in descending key order: the point lights, then the spot
//!    lights, each in descending entity-bits order.
//! 4. [`assign_lights_threaded`]: for each light, slice by slice, the
//!    candidate tiles of the sphere's cross-section, each tested tightly
//!    (sphere against the cluster's AABB; for spots also the cone against the
//!    cluster's bounding sphere). Pairs are counted, prefix-summed and filled
//!    into flat arrays; threads claim blocks of lights from a shared counter.
//!
//! Steps 1 and 2 run in one pass over the lights (the `Cull` set), so the
//! bounds of lights outside the view are never stored: with 100k lights of
//! which 7k are visible, that pass is the frame's largest cost. While few
//! lights change, `Cull` instead keeps every light's record between frames
//! and narrows step 2 with a world-space [`LightIndex`] (a loose hierarchical
//! grid of the lights' world bounds, updated only for lights that changed),
//! so the frame costs what changed plus what is near the view.

mod index;
mod layout;
mod reuse;

pub use index::{BASE_CELL, LEVELS, LightIndex};
pub use layout::{ClusterLayout, ConeGrowth, FrustumTest};
pub use reuse::{
    REUSE_CONE_ROUNDING, REUSE_LEVELS, REUSE_MARGIN, REUSE_NARROWING, REUSE_RETRY, REUSE_ROUNDING, ReuseCache,
    ReuseCounts, patch_lists, reuse_growths, reuse_margins, reuse_margins_at,
};

use crate::gpu::GpuCluster;
use glam::{Mat3, Vec3};
use std::sync::atomic::{AtomicUsize, Ordering};

/// A light's influence volume in view space (camera at the origin, looking down −Z).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightBound {
    /// Bounding sphere centre.
    pub center: Vec3,
    /// Bounding sphere radius.
    pub radius: f32,
    /// For spot lights: the cone.
    pub cone: Option<ConeBound>,
}

/// Anything that carries a [`LightBound`]: the assignment reads the bounds
/// through it, so `Assign` can hand the helper threads the kept candidates
/// themselves instead of a gathered copy of their bounds.
pub trait HasBound {
    /// The light's bound.
    fn bound(&self) -> &LightBound;
}

impl HasBound for LightBound {
    #[inline(always)]
    fn bound(&self) -> &LightBound {
        self
    }
}

/// A spot light's cone (a spherical sector: within `range` of the apex and `outer` of the axis).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConeBound {
    /// Apex (the light's position).
    pub apex: Vec3,
    /// Unit axis.
    pub axis: Vec3,
    /// Reach along any ray from the apex.
    pub range: f32,
    /// `cos φ`.
    pub cos_outer: f32,
    /// `sin φ`.
    pub sin_outer: f32,
}

impl LightBound {
    /// A point light at `position` (view space) reaching `radius`.
    pub fn point(position: Vec3, radius: f32) -> Self {
        Self {
            center: position,
            radius,
            cone: None,
        }
    }

    /// A spot light: apex, unit axis, reach and outer half-angle φ ≤ π/2.
    /// The sphere is the smallest of the two classic bounds of a spherical sector.
    pub fn spot(apex: Vec3, axis: Vec3, range: f32, outer: f32) -> Self {
        Self::spot_with(apex, axis, range, outer.sin_cos())
    }

    /// [`Self::spot`] with the outer half-angle's `(sin φ, cos φ)` already computed
    /// ([`ConeTrig::sin_cos_outer`]).
    #[inline]
    pub fn spot_with(apex: Vec3, axis: Vec3, range: f32, (sin, cos): (f32, f32)) -> Self {
        let (offset, radius) = if cos > std::f32::consts::FRAC_1_SQRT_2 {
            // Narrow cone: the sphere through the apex and the rim circle.
            let r = range / (2.0 * cos);
            (r, r)
        } else {
            // Wide cone: the sphere around the rim circle.
            (range * cos, range * sin)
        };
        // Never worse than the sphere around the apex.
        let (offset, radius) = if radius > range { (0.0, range) } else { (offset, radius) };
        Self {
            center: apex + axis * offset,
            radius,
            cone: Some(ConeBound {
                apex,
                axis,
                range,
                cos_outer: cos,
                sin_outer: sin,
            }),
        }
    }
}

/// A spot cone's trigonometry: what [`LightBound::spot`] and the GPU
/// record compute from its two half-angles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConeTrig {
    /// `cos θ`, the inner half-angle's cosine.
    pub cos_inner: f32,
    /// `cos φ`, the outer half-angle's cosine.
    pub cos_outer: f32,
    /// `φ.sin_cos()`, as [`LightBound::spot`] computes it.
    pub sin_cos_outer: (f32, f32),
}

impl ConeTrig {
    /// The trigonometry of the half-angles `inner` (θ) and `outer` (φ).
    #[inline(never)]
    pub fn of(inner: f32, outer: f32) -> Self {
        Self {
            cos_inner: inner.cos(),
            cos_outer: outer.cos(),
            sin_cos_outer: outer.sin_cos(),
        }
    }
}

/// The last cone's [`ConeTrig`], reused while the spots that follow have the
/// same two half-angles (spots made from one template share them): the same
/// numbers, without the three libm calls per spot and frame.
#[derive(Clone, Copy, Debug, Default)]
pub struct ConeMemo(Option<([u32; 2], ConeTrig)>);

impl ConeMemo {
    /// [`ConeTrig::of`]`(inner, outer)`, reusing the last one when the angles' bits match.
    #[inline(always)]
    pub fn get(&mut self, inner: f32, outer: f32) -> ConeTrig {
        let key = [inner.to_bits(), outer.to_bits()];
        match self.0 {
            Some((k, trig)) if k == key => trig,
            _ => {
                let trig = ConeTrig::of(inner, outer);
                self.0 = Some((key, trig));
                trig
            }
        }
    }
}

/// Whether a spherical-sector cone can touch a sphere (conservative).
pub fn cone_touches_sphere(cone: &ConeBound, center: Vec3, radius: f32) -> bool {
    let v = center - cone.apex;
    let len_sq = v.length_squared();
    let along = v.dot(cone.axis);
    let across = (len_sq - along * along).max(0.0).sqrt();
    let closest = cone.cos_outer * across - along * cone.sin_outer;
    !(closest > radius || along > radius + cone.range || along < -radius)
}

/// The budget estimator: peak irradiance the light can deliver to the
/// visible part of its bound, `I / max(d_min, near)²`, where `I` is the largest
/// channel of `i_d` and `i_s` and `d_min` is the distance from the camera to
/// the nearest point of the bounding sphere.
pub fn contribution_estimate(intensity: f32, bound: &LightBound, near: f32) -> f32 {
    let d_min = (bound.center.length() - bound.radius).max(near);
    intensity / (d_min * d_min)
}

/// What [`rank_lights`] orders by: a score (larger is kept first) and an
/// order key (smaller first).
pub trait Ranked {
    /// The ranking score.
    fn score(&self) -> f32;
    /// The order key, unique per candidate: Lantern's candidates give the
    /// light kind (points above spots), then the entity bits (an entity may
    /// carry a point and a spot light).
    fn key(&self) -> (u32, u64);
}

/// Keeps the `budget` candidates with the largest score and puts them in an
/// order that depends only on the candidates, not on the order they came in
/// (so the fused and the indexed `Cull` paths, which find the visible lights
/// in different orders, give the same kept array). Returns how many were dropped.
///
/// Under budget, every candidate is kept, in descending key order: the order
/// ECS queries already return each kind of light in, in a world that spawned
/// them in order (bevy's entity bits decrease with spawn order), and the
/// fused `Cull` walks the points before the spots; so the input is checked
/// first (one pass, skipped when the caller knows: `descending`) and only
/// sorted when it is not. Over budget, the selection
/// runs on small keys and the kept N are ordered by (score descending, key ascending).
pub fn rank_lights<T: Ranked + Copy>(candidates: &mut Vec<T>, budget: usize, descending: bool) -> usize {
    rank_lights_with(candidates, budget, descending, &mut Vec::new(), &mut Vec::new())
}

/// [`rank_lights`] with spare buffers kept by the caller between frames:
/// the kept candidates are written to `spare`, which is then swapped with
/// `candidates` (`keys` holds the sort keys under the budget). They keep
/// their capacity, so the next frame's visible
/// lights fit without growing a fresh vector (on `light_cost`'s scene 5,
/// whose 1,241 visible lights outgrew the 1,024 kept each frame, that was
/// 28 µs of `Cull`: pages faulted in past the allocator's mmap threshold).
/// A spare over 4× the budget (at least 4,096) is freed instead of kept.
pub fn rank_lights_with<T: Ranked + Copy>(
    candidates: &mut Vec<T>,
    budget: usize,
    descending: bool,
    spare: &mut Vec<T>,
    keys: &mut Vec<(u64, u32)>,
) -> usize {
    let dropped = candidates.len().saturating_sub(budget);
    if dropped == 0 {
        if !descending {
            sort_by_key(candidates, spare, keys);
        }
        return 0;
    }
    if budget == 0 {
        candidates.clear();
        return dropped;
    }
    // Sorted as integers: the score in (descending) total order above the
    // candidate's index. Equal scores then come in index order, which the
    // candidates' arrival order decides; they are put in key order after.
    // (Sorting `(score, key)` tuples with `total_cmp` took 21 µs of Rank's 30
    // for 1,024 kept lights on `light_cost`'s scene 5; with the integers the
    // whole of Rank takes 15.)
    let index = |k: u64| (k & u64::from(u32::MAX)) as usize;
    let key_of = |k: &u64| candidates[index(*k)].key();
    let mut keys: Vec<u64> = (0u64..)
        .zip(candidates.iter())
        .map(|(i, c)| (u64::from(descending_bits(c.score())) << 32) | i)
        .collect();
    keys.select_nth_unstable(budget - 1);
    // Ties with the last kept score may sit on both sides of the cut, split
    // by index: keep the ones with the smallest keys instead.
    let cut = keys[budget - 1] >> 32;
    let kept_ties = keys[..budget].iter().filter(|&&k| k >> 32 == cut).count();
    let mut ties: Vec<u64> = keys.iter().copied().filter(|&k| k >> 32 == cut).collect();
    if ties.len() > kept_ties {
        ties.sort_unstable_by_key(key_of);
        let mut w = 0;
        for j in 0..budget {
            if keys[j] >> 32 != cut {
                keys[w] = keys[j];
                w += 1;
            }
        }
        keys[w..budget].copy_from_slice(&ties[..kept_ties]);
    }
    keys.truncate(budget);
    keys.sort_unstable();
    for run in keys.chunk_by_mut(|a, b| a >> 32 == b >> 32) {
        if run.len() > 1 {
            run.sort_unstable_by_key(key_of);
        }
    }
    spare.clear();
    spare.extend(keys.iter().map(|&k| candidates[index(k)]));
    std::mem::swap(candidates, spare);
    if spare.capacity() > 4 * budget.max(1024) {
        // Far over the budget (a million lights in view): keep no second
        // buffer of that size, so Lantern's memory stays bounded by the budget
        // plus one candidate per visible light.
        *spare = Vec::new();
    }
    dropped
}

/// `score`'s place in descending [`f32::total_cmp`] order, as an integer:
/// a larger score (or a positive NaN) gives a smaller value.
fn descending_bits(score: f32) -> u32 {
    let b = score.to_bits();
    // Ascending total order: negative values have every bit flipped, positive ones the sign bit set.
    let ascending = if b >> 31 == 1 { !b } else { b | (1 << 31) };
    !ascending
}

/// Orders `items` by descending [`Ranked::key`] (keys are unique, so the
/// order is fully determined), into `spare` and swapped back, so no vector
/// is allocated once both have grown.
///
/// The input usually comes in a few descending runs: one per light kind and
/// table, since each is walked in spawn order. So the runs are found in one
/// pass (none to do when there is one), and up to [`MERGE_RUNS`] of them are
/// merged; more are sorted through their keys. (`peer-bevy`'s scene 4, 5,000
/// spots and 500 points in two runs: Rank 0.10 ms with the sort into a fresh
/// vector of 5,500 candidates.)
fn sort_by_key<T: Ranked + Copy>(items: &mut Vec<T>, spare: &mut Vec<T>, keys: &mut Vec<(u64, u32)>) {
    let mut starts = [0usize; MERGE_RUNS + 1];
    let mut runs = 1;
    for i in 1..items.len() {
        if items[i - 1].key() < items[i].key() {
            if runs == MERGE_RUNS {
                runs = usize::MAX;
                break;
            }
            starts[runs] = i;
            runs += 1;
        }
    }
    if runs == 1 {
        return;
    }
    spare.clear();
    spare.reserve(items.len());
    if runs == usize::MAX {
        // The keys' complements ascending are the keys descending; a radix
        // sort skips the bytes every key shares (the kind, the entity
        // generations), so it makes three or four passes. A key fits one
        // integer, the kind above the entity bits, unless the kind is over 1
        // or the bits use their top bit (an entity generation of 2³¹ or more):
        // then the places are sorted by the pair. (The integers, into a buffer kept between
        // frames, against the pairs into a fresh one: building and sorting
        // the keys took 112–137 against 148–193 µs a frame for 6,400–9,746
        // candidates, `peer-bevy --churn`, an instrumented build.)
        keys.clear();
        let mut fits = true;
        keys.extend((0u32..).zip(items.iter()).map(|(i, c)| {
            let (kind, bits) = c.key();
            fits &= kind <= 1 && bits >> 63 == 0;
            (!((u64::from(kind) << 63) | bits), i)
        }));
        if fits {
            radsort::sort_by_key(&mut keys[..], |&(k, _)| k);
        } else {
            keys.sort_unstable_by_key(|&(_, i)| std::cmp::Reverse(items[i as usize].key()));
        }
        spare.extend(keys.iter().map(|&(_, i)| items[i as usize]));
    } else {
        // Merge: each step takes the largest key among the runs' heads.
        starts[runs] = items.len();
        let mut heads = starts;
        for _ in 0..items.len() {
            let mut best = usize::MAX;
            for r in 0..runs {
                if heads[r] < starts[r + 1] && (best == usize::MAX || items[heads[r]].key() > items[heads[best]].key())
                {
                    best = r;
                }
            }
            spare.push(items[heads[best]]);
            heads[best] += 1;
        }
    }
    std::mem::swap(items, spare);
}

/// The most descending runs [`sort_by_key`] merges; more are sorted.
const MERGE_RUNS: usize = 8;

/// Flat per-cluster light lists.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ClusterLists {
    /// `(offset, count)` into `indices`, one per cluster.
    pub ranges: Vec<GpuCluster>,
    /// Light indices, cluster by cluster, then the outside lights' words.
    pub indices: Vec<u32>,
    /// `(offset, count)` of the outside lights' words in `indices` (the
    /// [`OutsideGrid`]'s cell table and lists, see [`append_outside_grid`]):
    /// the kept point and spot lights whose bound reaches outside the view,
    /// which a per-vertex vertex outside the view evaluates (`Assign` appends
    /// them). Empty unless shading is per-vertex.
    pub outside: GpuCluster,
    /// The grid the outside lights are bucketed in.
    pub outside_grid: OutsideGrid,
}

impl ClusterLists {
    /// The lights listed by one cluster.
    pub fn lights(&self, cluster: usize) -> &[u32] {
        let r = self.ranges[cluster];
        &self.indices[r.offset as usize..(r.offset + r.count) as usize]
    }

    /// Entries of the per-cluster lists (the outside lights not counted).
    pub fn pair_count(&self) -> usize {
        self.indices.len() - self.outside.count as usize
    }

    /// The outside lights listed in cell `cell` of [`Self::outside_grid`].
    pub fn outside_cell(&self, cell: usize) -> &[u32] {
        let at = self.outside.offset as usize + 2 * cell;
        let (start, count) = (self.indices[at] as usize, self.indices[at + 1] as usize);
        &self.indices[start..start + count]
    }

    /// Largest list.
    pub fn max_count(&self) -> usize {
        self.ranges.iter().map(|r| r.count as usize).max().unwrap_or(0)
    }
}

/// Below this many lights per thread, assignment stays on one thread
/// (spawning a scoped thread costs more than it saves)...
pub const MIN_LIGHTS_PER_THREAD: usize = 2048;

/// ... unless the last frame's lists held at least this many pairs per
/// thread: lights that each reach many clusters are worth a thread sooner
/// (`light_cost`'s scene 5, 1,024 lights of about 29 pairs each, assigns
/// faster on 2 threads; 1,000 lights of 3.6 pairs each 20% slower).
pub const MIN_PAIRS_PER_THREAD: usize = 8192;

/// Builds the cluster lists for `bounds` on one thread. Light `i` is written
/// as `index_base + i`. See [`assign_lights_threaded`].
pub fn assign_lights(layout: &ClusterLayout, bounds: &[LightBound], index_base: u32, out: &mut ClusterLists) {
    assign_lights_threaded(layout, bounds, index_base, 1, false, &mut Vec::new(), out);
}

/// The fewest lights per block of the threaded assignment. The threads
/// claim blocks in turn from a shared counter ([`assign_share`]), so a
/// thread that started late or runs slower takes fewer; blocks are sized to
/// give each thread about [`BLOCKS_PER_THREAD`] claims, and no smaller than
/// this. The kept lights come ranked, the largest (nearest, brightest: the
/// most clusters each) first, so the last claims are the smallest.
pub const ASSIGN_BLOCK: usize = 16;

/// About how many blocks each assignment thread claims (see [`ASSIGN_BLOCK`]).
pub const BLOCKS_PER_THREAD: usize = 32;

/// One assignment thread's buffers, kept between frames (see [`assign_lights_threaded`]).
#[derive(Clone, Debug, Default)]
pub struct AssignBuffers {
    /// `(cluster, light)`, light after light, block after block (see [`assign_in_runs`]).
    pairs: Vec<(u32, u32)>,
    /// Or `(first cluster, clusters, light)`: runs of consecutive clusters.
    runs: Vec<(u32, u32, u32)>,
    /// The blocks this thread claimed, in the order it claimed them, and where each ends in `pairs` (or `runs`).
    blocks: Vec<(u32, u32)>,
    /// Pairs per cluster; recording runs, their differences instead: each
    /// run adds 1 at its first cluster and takes 1 off after its last (so
    /// a run costs two counts whatever its length; [`start_lists`] sums
    /// them). One more than the clusters, and wrapping.
    counts: Vec<u32>,
    /// Where each light's pairs (or runs) end, light after light, when the
    /// blocks were added with `ends` ([`join_shares_permuted`] reads them).
    ends: Vec<u32>,
}

impl AssignBuffers {
    /// The blocks this share claimed.
    pub fn blocks_claimed(&self) -> usize {
        self.blocks.len()
    }

    /// Empties the buffers (a share that claimed no block).
    pub fn clear(&mut self) {
        self.pairs.clear();
        self.runs.clear();
        self.blocks.clear();
        self.counts.clear();
        self.ends.clear();
    }
}

/// Builds the cluster lists for `bounds` with up to `threads` scoped threads
/// (crossbeam; fewer when the work is small: [`assign_thread_count`]). The
/// lights are cut into blocks, which the threads claim from a shared
/// counter; each thread emits `(cluster, light)` pairs for its blocks and
/// counts them per cluster ([`assign_share`]). The counts are summed and
/// prefix-summed, and the pairs filled in block order ([`join_shares`]):
/// within every cluster the lights are ascending, so the result is
/// identical for every thread count and every claiming order. `scratch`
/// holds the per-thread buffers between frames. `exact`: list only the
/// pairs whose sphere truly reaches the cluster (see
/// [`ClusterLayout::for_each_cluster`]).
///
/// `Assign` itself runs the same shares on helper threads it keeps between
/// frames (starting a thread each frame costs about 10 µs before it runs and
/// 15 µs more to join it on the machine this project is measured on).
pub fn assign_lights_threaded(
    layout: &ClusterLayout,
    bounds: &[LightBound],
    index_base: u32,
    threads: usize,
    exact: bool,
    scratch: &mut Vec<AssignBuffers>,
    out: &mut ClusterLists,
) {
    let threads = assign_thread_count(bounds.len(), out.pair_count(), threads);
    scratch.resize_with(threads, AssignBuffers::default);
    let next = AtomicUsize::new(0);
    let share = AssignShare {
        layout,
        bounds,
        index_base,
        exact,
        block: assign_block(bounds.len(), threads),
        runs: assign_in_runs(bounds.len(), out.pair_count()),
        next: &next,
    };
    if threads == 1 {
        assign_share(&share, &mut scratch[0]);
    } else {
        // The calling thread works too; scoped threads take the rest.
        let (first, rest) = scratch.split_at_mut(1);
        crossbeam::thread::scope(|s| {
            for buf in rest.iter_mut() {
                let share = &share;
                s.spawn(move |_| assign_share(share, buf));
            }
            assign_share(&share, &mut first[0]);
        })
        .expect("a cluster assignment thread panicked");
    }
    join_shares(&share, &mut scratch[..threads], out);
}

/// How many threads assign `lights` lights, given `threads` allowed and
/// `last_pairs` pairs in last frame's lists (the best guess of this frame's
/// work): see [`MIN_LIGHTS_PER_THREAD`] and [`MIN_PAIRS_PER_THREAD`].
pub fn assign_thread_count(lights: usize, last_pairs: usize, threads: usize) -> usize {
    let worth = lights
        .div_ceil(MIN_LIGHTS_PER_THREAD)
        .max(last_pairs / MIN_PAIRS_PER_THREAD);
    let blocks = lights.div_ceil(ASSIGN_BLOCK);
    threads.clamp(1, 64).min(worth.max(1)).min(blocks.max(1))
}

/// At or above this many pairs a light in last frame's lists, the
/// assignment records runs of consecutive clusters instead of single pairs.
/// Measured with `peer-bevy --bevy-config matched`: runs took scene 3
/// (1,000 lights of range 10, 38 pairs each) from 0.191 to 0.161 ms, but
/// scene 2 (10,000 of range 1, 2 pairs each) from 0.539 to 0.558 ms.
pub const RUN_PAIRS_PER_LIGHT: usize = 8;

/// Whether an assignment of `lights` lights records runs (see [`RUN_PAIRS_PER_LIGHT`]).
pub fn assign_in_runs(lights: usize, last_pairs: usize) -> bool {
    lights > 0 && last_pairs >= RUN_PAIRS_PER_LIGHT * lights
}

/// Lights per block when `threads` threads assign `lights` lights (see [`ASSIGN_BLOCK`]).
pub fn assign_block(lights: usize, threads: usize) -> usize {
    (lights / (threads * BLOCKS_PER_THREAD).max(1)).max(ASSIGN_BLOCK)
}

/// What every share of one assignment reads.
#[derive(Clone, Copy)]
pub struct AssignShare<'a, B: HasBound = LightBound> {
    /// The view's cluster grid.
    pub layout: &'a ClusterLayout,
    /// The kept lights (their bounds, read through [`HasBound`]).
    pub bounds: &'a [B],
    /// Light `i` is written as `index_base + i`.
    pub index_base: u32,
    /// List only the pairs whose sphere truly reaches the cluster.
    pub exact: bool,
    /// Lights per block ([`assign_block`]).
    pub block: usize,
    /// Record runs of clusters, not single pairs ([`assign_in_runs`]).
    pub runs: bool,
    /// The next block to claim, shared by every share (0 at the start).
    pub next: &'a AtomicUsize,
}

/// One thread's share of an assignment: it claims blocks from
/// `share.next` until none is left, and writes their pairs into `buf`, with
/// their counts per cluster.
pub fn assign_share<B: HasBound>(share: &AssignShare<B>, buf: &mut AssignBuffers) {
    if share.runs {
        assign_share_as::<true, B>(share, buf);
    } else {
        assign_share_as::<false, B>(share, buf);
    }
}

fn assign_share_as<const RUNS: bool, B: HasBound>(share: &AssignShare<B>, buf: &mut AssignBuffers) {
    let AssignShare {
        layout,
        bounds,
        index_base,
        exact,
        block,
        next,
        ..
    } = *share;
    let blocks = bounds.len().div_ceil(block);
    let mut own = buf.begin(layout.cluster_count());
    loop {
        let k = next.fetch_add(1, Ordering::Relaxed);
        if k >= blocks {
            break;
        }
        let start = k * block;
        let end = (start + block).min(bounds.len());
        let lights = bounds[start..end].iter().map(HasBound::bound);
        own.add_block::<RUNS>(layout, exact, k, lights, index_base + start as u32, false);
    }
    own.end(buf);
}

impl AssignBuffers {
    /// Empties the buffers for an assignment over `clusters` clusters and
    /// takes them onto the assigning thread's own stack while it assigns
    /// blocks, until [`Self::end`] puts them back: the scratch buffers'
    /// headers sit side by side, and each push writes a length, so two
    /// threads pushing through them in place would share a cache line.
    pub fn begin(&mut self, clusters: usize) -> AssignBuffers {
        let mut own = std::mem::take(self);
        own.clear();
        own.counts.resize(clusters + 1, 0);
        own
    }

    /// Assigns block `k`, the lights `lights` (their bounds), the first
    /// written as light `first`: their pairs (or runs, with `RUNS`) and their
    /// counts per cluster; with `ends`, where each light's end.
    #[inline(always)]
    pub fn add_block<const RUNS: bool>(
        &mut self,
        layout: &ClusterLayout,
        exact: bool,
        k: usize,
        lights: impl Iterator<Item = impl std::borrow::Borrow<LightBound>>,
        first: u32,
        ends: bool,
    ) {
        let Self {
            pairs,
            runs,
            blocks: claimed,
            counts,
            ends: light_ends,
        } = self;
        for (light, b) in (first..).zip(lights) {
            let b = b.borrow();
            if RUNS {
                layout.for_each_run(b, exact, |c, n| {
                    counts[c] = counts[c].wrapping_add(1);
                    counts[c + n] = counts[c + n].wrapping_sub(1);
                    runs.push((c as u32, n as u32, light));
                });
            } else {
                layout.for_each_cluster(b, exact, |c| {
                    counts[c] += 1;
                    pairs.push((c as u32, light));
                });
            }
            if ends {
                light_ends.push(if RUNS { runs.len() } else { pairs.len() } as u32);
            }
        }
        claimed.push((k as u32, if RUNS { runs.len() } else { pairs.len() } as u32));
    }

    /// Puts the buffers taken by [`Self::begin`] back into `buf`.
    pub fn end(self, buf: &mut AssignBuffers) {
        *buf = self;
    }
}

/// Empties `out` for the lists of the pairs `shares` hold: each cluster's
/// offset, with a count of 0 (the fill cursor, which ends as the count),
/// and the indices to fill. The shares' counts (with `runs`, their
/// differences: [`AssignBuffers`]' `counts`) are summed as the offsets are
/// laid out, in one pass over the clusters for one or two shares (wrapping,
/// so a share's counts may hold what the others make up for).
fn start_lists(layout: &ClusterLayout, shares: &mut [AssignBuffers], runs: bool, out: &mut ClusterLists) {
    let clusters = layout.cluster_count();
    let (first, rest) = shares.split_first_mut().expect("at least one share");
    first.counts.resize(clusters + 1, 0);
    match rest {
        [] => lay_out(first.counts.iter().copied(), clusters, runs, out),
        [b] if b.counts.len() == first.counts.len() => {
            let totals = first.counts.iter().zip(&b.counts).map(|(a, b)| a.wrapping_add(*b));
            lay_out(totals, clusters, runs, out);
        }
        _ => {
            for b in rest.iter() {
                for (t, &c) in first.counts.iter_mut().zip(&b.counts) {
                    *t = t.wrapping_add(c);
                }
            }
            lay_out(first.counts.iter().copied(), clusters, runs, out);
        }
    }
}

/// [`start_lists`] from the summed counts (or differences) of the first `clusters` clusters.
#[inline(always)]
fn lay_out(totals: impl Iterator<Item = u32>, clusters: usize, runs: bool, out: &mut ClusterLists) {
    let (mut offset, mut count) = (0u32, 0u32);
    out.ranges.clear();
    out.ranges.extend(totals.take(clusters).map(|t| {
        count = if runs { count.wrapping_add(t) } else { t };
        let r = GpuCluster { offset, count: 0 };
        offset += count;
        r
    }));
    out.outside = GpuCluster::default();
    out.outside_grid = OutsideGrid::default();
    out.indices.clear();
    out.indices.resize(offset as usize, 0);
}

/// Joins the shares of the assignment `share` describes into `out`: the
/// counts summed, the offsets, and the pairs filled in block order,
/// whichever share claimed each block.
pub fn join_shares<B: HasBound>(share: &AssignShare<B>, shares: &mut [AssignBuffers], out: &mut ClusterLists) {
    let blocks = share.bounds.len().div_ceil(share.block.max(1));
    start_lists(share.layout, shares, share.runs, out);
    // Where each block's pairs are: (share, start, end).
    let mut at = vec![(0u32, 0u32, 0u32); blocks];
    for (t, s) in (0u32..).zip(shares.iter()) {
        let mut start = 0;
        for &(k, end) in &s.blocks {
            at[k as usize] = (t, start, end);
            start = end;
        }
    }
    for &(t, start, end) in &at {
        let (start, end) = (start as usize, end as usize);
        if share.runs {
            for &(c, n, light) in &shares[t as usize].runs[start..end] {
                for r in &mut out.ranges[c as usize..(c + n) as usize] {
                    out.indices[(r.offset + r.count) as usize] = light;
                    r.count += 1;
                }
            }
        } else {
            for &(c, light) in &shares[t as usize].pairs[start..end] {
                let r = &mut out.ranges[c as usize];
                out.indices[(r.offset + r.count) as usize] = light;
                r.count += 1;
            }
        }
    }
}

/// [`join_shares`] for kept lights that are a reordering of a subset of
/// the lights the shares assigned (their blocks added with `ends`): kept
/// light `j` is assigned light `order[j]`, and is written as
/// `index_base + j`. `lights`: how many were assigned; `block`: lights per
/// block (every block but the last full); `runs`: the shares recorded runs.
/// Within every cluster the kept lights come in ascending `j`, as
/// [`join_shares`] lists them for the kept lights themselves, so the lists
/// are the same. `order` must hold distinct lights below `lights`, and
/// `kept[i]` say whether light `i` is among them.
pub fn join_shares_permuted(
    layout: &ClusterLayout,
    (lights, block, runs): (usize, usize, bool),
    shares: &mut [AssignBuffers],
    (order, kept): (&[u32], &[bool]),
    index_base: u32,
    out: &mut ClusterLists,
) {
    // Where each assigned light's pairs (or runs) are: (share, start, end).
    let mut at = vec![(0u32, 0u32, 0u32); lights];
    for (t, s) in (0u32..).zip(shares.iter()) {
        let (mut start, mut e) = (0, 0);
        for &(k, _) in &s.blocks {
            let first = k as usize * block;
            for slot in &mut at[first..(first + block).min(lights)] {
                let end = s.ends[e];
                *slot = (t, start, end);
                (start, e) = (end, e + 1);
            }
        }
    }
    let mut totals = std::mem::take(&mut shares[0].counts);
    totals.resize(layout.cluster_count() + 1, 0);
    // The lights left out: their pairs come off the first share's counts
    // (the shares' counts are summed wrapping, so which share's does not matter).
    for (&(t, start, end), _) in at.iter().zip(kept).filter(|(_, k)| !**k) {
        let (s, range) = (&shares[t as usize], start as usize..end as usize);
        if runs {
            for &(c, n, _) in &s.runs[range] {
                totals[c as usize] = totals[c as usize].wrapping_sub(1);
                totals[(c + n) as usize] = totals[(c + n) as usize].wrapping_add(1);
            }
        } else {
            for &(c, _) in &s.pairs[range] {
                totals[c as usize] = totals[c as usize].wrapping_sub(1);
            }
        }
    }
    shares[0].counts = totals;
    start_lists(layout, shares, runs, out);
    for (light, &i) in (index_base..).zip(order) {
        let (t, start, end) = at[i as usize];
        let (s, range) = (&shares[t as usize], start as usize..end as usize);
        if runs {
            for &(c, n, _) in &s.runs[range] {
                for r in &mut out.ranges[c as usize..(c + n) as usize] {
                    out.indices[(r.offset + r.count) as usize] = light;
                    r.count += 1;
                }
            }
        } else {
            for &(c, _) in &s.pairs[range] {
                let r = &mut out.ranges[c as usize];
                out.indices[(r.offset + r.count) as usize] = light;
                r.count += 1;
            }
        }
    }
}

/// The world-space grid over the outside lights (the kept lights whose bound
/// is not entirely inside the view), which a per-vertex vertex outside the
/// view looks its lights up in. Camera-relative world axes. `dims` all 0: no
/// outside light, and an outside vertex evaluates none.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OutsideGrid {
    /// The grid's lowest corner.
    pub min: Vec3,
    /// Cells per world unit along each axis.
    pub inv_cell: Vec3,
    /// Cells along each axis.
    pub dims: [u32; 3],
    /// Distinct outside lights.
    pub lights: u32,
}

impl OutsideGrid {
    /// The most cells along one axis.
    pub const MAX_DIM: u32 = 64;
    /// Cells per outside light the grid aims at.
    pub const CELLS_PER_LIGHT: usize = 8;
    /// The most cells (a cell table of 256 KiB).
    pub const MAX_CELLS: usize = 32_768;
    /// The grid is coarsened (each axis halved) while its entries, the
    /// cells each box overlaps summed, exceed this many per outside light
    /// (and 65,536 in all): large bounds then share fewer, larger cells.
    pub const MAX_ENTRIES_PER_LIGHT: usize = 32;

    /// The cell holding `p`, as the shader finds it (`outside_cell` in
    /// `phong.wgsl`, the same f32 arithmetic); `None` outside the grid.
    pub fn cell_of(&self, p: Vec3) -> Option<usize> {
        let g = (p - self.min) * self.inv_cell;
        let d = self.dims;
        let inside = (0..3).all(|a| g[a] >= 0.0 && g[a] < d[a] as f32);
        if !inside {
            return None;
        }
        let c = [0, 1, 2].map(|a| (g[a] as u32).min(d[a] - 1));
        Some(((c[2] * d[1] + c[1]) * d[0] + c[0]) as usize)
    }

    /// Number of cells.
    pub fn cell_count(&self) -> usize {
        self.dims.iter().map(|&d| d as usize).product()
    }
}

/// Appends the outside lights to `lists`, bucketed in an [`OutsideGrid`]:
/// every kept light whose bound is not entirely inside the view (so it may
/// reach a point outside it), listed in each grid cell its bound's box
/// overlaps (light `i` written as `base + i`, as in the cluster lists).
/// `to_world` turns the view-space `bounds` into camera-relative world axes.
///
/// The words go after the cluster lists: one `(offset, count)` pair per
/// cell (offsets absolute in `indices`), then the cells' lights.
/// `lists.outside` spans them all. Only per-vertex shading reads them (for
/// vertices outside the view), so `Assign` builds them only then.
///
/// A vertex far outside the view used to loop over every outside light (the
/// whole edge of the view); now it loops over the few whose bound's box
/// holds its cell, and over none outside the grid. Each light's box is
/// padded for rounding, so the shader's f32 cell of any point within the
/// bound lists the light (`the_outside_grid_lists_every_light_reaching_a_point`).
pub fn append_outside_grid<B: HasBound>(
    layout: &ClusterLayout,
    bounds: &[B],
    base: u32,
    to_world: Mat3,
    lists: &mut ClusterLists,
    scratch: &mut Vec<(u32, Vec3, Vec3)>,
) {
    let offset = lists.indices.len() as u32;
    scratch.clear();
    // Finite, however bad the bound (validation keeps bounds finite; a huge
    // box only makes the grid coarse).
    const FAR: f32 = 1e18;
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for (i, b) in bounds.iter().enumerate() {
        let b = b.bound();
        if layout.sphere_inside(b.center, b.radius) {
            continue;
        }
        let c = to_world * b.center;
        // The rotation's rounding and the shader's window just inside the range.
        let r = b.radius * (1.0 + 1e-4) + 1e-5 * c.abs().max_element();
        let (a, z) = (
            (c - r).clamp(Vec3::splat(-FAR), Vec3::splat(FAR)),
            (c + r).clamp(Vec3::splat(-FAR), Vec3::splat(FAR)),
        );
        lo = lo.min(a);
        hi = hi.max(z);
        scratch.push((base + i as u32, a, z));
    }
    lists.outside_grid = OutsideGrid::default();
    if scratch.is_empty() {
        lists.outside = GpuCluster { offset, count: 0 };
        return;
    }
    // Every box grows by a margin of the grid's own size, well above the
    // rounding of the shader's cell arithmetic (a few ulps of the cell
    // coordinate), and the grid holds the grown boxes.
    let pad = Vec3::splat(1e-5 * ((hi - lo).max_element() + lo.abs().max(hi.abs()).max_element()) + 1e-6);
    for (_, a, z) in scratch.iter_mut() {
        (*a, *z) = (*a - pad, *z + pad);
    }
    let (lo, hi) = (lo - 2.0 * pad, hi + 2.0 * pad);
    let ext = (hi - lo).max(Vec3::splat(1e-6));
    let target = (scratch.len() * OutsideGrid::CELLS_PER_LIGHT).min(OutsideGrid::MAX_CELLS) as f32;
    let cell = (ext.x * ext.y * ext.z / target).cbrt();
    let mut dims = [0, 1, 2].map(|a| ((ext[a] / cell).ceil() as u32).clamp(1, OutsideGrid::MAX_DIM));
    let grid_of = |dims: [u32; 3]| OutsideGrid {
        min: lo,
        inv_cell: Vec3::from_array([0, 1, 2].map(|a| dims[a] as f32 / ext[a])),
        dims,
        lights: scratch.len() as u32,
    };
    // The cells a box overlaps, per axis: those the shader's arithmetic gives its corners.
    let span = |grid: &OutsideGrid, a: Vec3, z: Vec3| {
        let d = grid.dims;
        let f = |p: Vec3, k: usize| (((p[k] - grid.min[k]) * grid.inv_cell[k]).max(0.0) as u32).min(d[k] - 1);
        ([f(a, 0), f(a, 1), f(a, 2)], [f(z, 0), f(z, 1), f(z, 2)])
    };
    let max_entries = (scratch.len() * OutsideGrid::MAX_ENTRIES_PER_LIGHT).max(65_536) as u64;
    let mut grid = grid_of(dims);
    while dims.iter().any(|&d| d > 1) {
        let entries: u64 = scratch
            .iter()
            .map(|&(_, a, z)| {
                let (a, z) = span(&grid, a, z);
                (0..3).map(|k| (z[k] - a[k] + 1) as u64).product::<u64>()
            })
            .sum();
        if entries <= max_entries {
            break;
        }
        dims = dims.map(|d| d.div_ceil(2));
        grid = grid_of(dims);
    }
    let cells = grid.cell_count();
    let span = |a: Vec3, z: Vec3| span(&grid, a, z);
    let table = offset as usize;
    let first = table + 2 * cells;
    lists.indices.resize(first, 0);
    // Count into the table's count words, turn them into offsets, then fill
    // with the count words as each cell's cursor.
    let each_cell = |a: [u32; 3], z: [u32; 3], f: &mut dyn FnMut(usize)| {
        for cz in a[2]..=z[2] {
            for cy in a[1]..=z[1] {
                let row = ((cz * dims[1] + cy) * dims[0]) as usize;
                for cx in a[0]..=z[0] {
                    f(row + cx as usize);
                }
            }
        }
    };
    for &(_, a, z) in scratch.iter() {
        let (a, z) = span(a, z);
        each_cell(a, z, &mut |k| lists.indices[table + 2 * k + 1] += 1);
    }
    let mut at = first as u32;
    for cell in lists.indices[table..first].chunks_exact_mut(2) {
        (cell[0], at) = (at, at + cell[1]);
        cell[1] = 0;
    }
    lists.indices.resize(at as usize, 0);
    for &(light, a, z) in scratch.iter() {
        let (a, z) = span(a, z);
        each_cell(a, z, &mut |k| {
            let start = lists.indices[table + 2 * k] as usize;
            let n = &mut lists.indices[table + 2 * k + 1];
            let slot = start + *n as usize;
            *n += 1;
            lists.indices[slot] = light;
        });
    }
    lists.outside = GpuCluster {
        offset,
        count: lists.indices.len() as u32 - offset,
    };
    lists.outside_grid = grid;
}

/// World (camera-relative) to view space for a camera rotation.
pub fn view_rotation(camera_rotation: glam::Quat) -> Mat3 {
    Mat3::from_quat(camera_rotation.inverse())
}

/// Uniform numbers in `[0, 1)` from Marsaglia's xorshift64 (shifts 13, 7,
/// 17; the top 24 bits), for this crate's randomised unit tests: the stream of
/// `lantern_tests::rng::Rng::f`. The seed must not be zero.
#[cfg(test)]
pub(crate) fn xorshift_unit(mut seed: u64) -> impl FnMut() -> f32 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 40) as f32 / (1u64 << 24) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::settings::ClusterGrid;

    fn layout(grid: ClusterGrid) -> ClusterLayout {
        ClusterLayout::new(&grid, 1.0, 16.0 / 9.0, 0.1, 100.0)
    }

    /// The memo gives what `ConeTrig::of` gives for every spot of a
    /// sequence whose angles repeat, change and come back, and the bound
    /// built from it is `LightBound::spot`'s.
    #[test]
    fn the_cone_memo_gives_the_cone_trigonometry_of_each_spot() {
        let angles = [
            (0.1, 0.3),
            (0.1, 0.3),
            (0.0, 0.3),
            (0.3, 0.3),
            (0.1, 0.3),
            (0.2, 1.5),
            (0.2, 1.5),
            (0.0, 0.0),
        ];
        let mut memo = ConeMemo::default();
        for (i, &(inner, outer)) in angles.iter().enumerate() {
            let trig = memo.get(inner, outer);
            assert_eq!(trig, ConeTrig::of(inner, outer), "spot {i}");
            assert_eq!((trig.cos_inner, trig.cos_outer), (inner.cos(), outer.cos()), "spot {i}");
            let (apex, axis) = (Vec3::new(1.0, -2.0, -8.0), Vec3::new(0.0, 0.6, -0.8));
            assert_eq!(
                LightBound::spot_with(apex, axis, 4.0, trig.sin_cos_outer),
                LightBound::spot(apex, axis, 4.0, outer),
                "spot {i}"
            );
        }
    }

    #[derive(Clone, Copy)]
    struct C(f32, u64);
    impl Ranked for C {
        fn score(&self) -> f32 {
            self.0
        }
        fn key(&self) -> (u32, u64) {
            (0, self.1)
        }
    }

    #[test]
    fn rank_is_top_n_with_entity_ties() {
        let mut c = vec![C(1.0, 5), C(3.0, 9), C(3.0, 2), C(0.5, 1), C(2.0, 7)];
        let dropped = rank_lights(&mut c, 3, false);
        assert_eq!(dropped, 2);
        assert_eq!(c.iter().map(|x| x.1).collect::<Vec<_>>(), vec![2, 9, 7]);
        let mut under = vec![C(1.0, 5), C(3.0, 9), C(3.0, 2)];
        assert_eq!(rank_lights(&mut under, 3, false), 0);
        assert_eq!(
            under.iter().map(|x| x.1).collect::<Vec<_>>(),
            vec![9, 5, 2],
            "under budget: descending key order"
        );
        let mut none = vec![C(1.0, 1)];
        assert_eq!(rank_lights(&mut none, 0, false), 1);
        assert!(none.is_empty());
    }

    #[test]
    fn rank_matches_a_sort_of_score_and_key_with_many_ties() {
        let mut state = 7u64;
        let mut below = |n: usize| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 33) % n as u64) as usize
        };
        for n in [2usize, 10, 100, 1300] {
            for budget in [1, n / 3 + 1, n - 1] {
                // Few distinct scores (ties everywhere, straddling the cut), signed zeros,
                // infinities and NaN, in a random arrival order.
                let values = [0.5f32, 1.0, -0.0, 0.0, 2.0, f32::INFINITY, f32::NAN, -1.0];
                let cands: Vec<C> = (0..n)
                    .map(|i| C(values[below(values.len())], (i as u64 * 2_654_435_761) % 1_000_003))
                    .collect();
                let mut want = cands.clone();
                want.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
                want.truncate(budget);
                let mut got = cands.clone();
                assert_eq!(rank_lights(&mut got, budget, false), n - budget);
                let bits = |v: &[C]| v.iter().map(|c| (c.0.to_bits(), c.1)).collect::<Vec<_>>();
                assert_eq!(bits(&got), bits(&want), "{n} candidates, budget {budget}");
            }
        }
        let mut sorted = [3.0f32, -0.0, 0.0, f32::NAN, -f32::NAN, f32::NEG_INFINITY, 1e-45, -1e-45];
        sorted.sort_by(|a, b| b.total_cmp(a));
        assert!(sorted.windows(2).all(|w| descending_bits(w[0]) < descending_bits(w[1])));
    }

    #[test]
    fn under_budget_the_order_is_descending_keys_from_any_number_of_runs() {
        let mut state = 11u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            state >> 20
        };
        let (mut spare, mut sort_keys) = (Vec::new(), Vec::new());
        // Keys that fit one integer with the kind, and keys with the top bit
        // set (a generation of 2³¹ or more), which are sorted as pairs.
        for (runs, top) in [1usize, 2, 3, 8, 9, 40]
            .into_iter()
            .flat_map(|r| [(r, 0), (r, 1u64 << 63)])
        {
            for n in [runs, 50, 1000] {
                // `runs` descending runs of distinct keys, interleaved in value.
                let mut keys: Vec<u64> = (0..n).map(|_| next() | if n % 2 == 0 { top } else { 0 }).collect();
                keys.sort_unstable();
                keys.dedup();
                let mut parts = vec![Vec::new(); runs];
                for (i, k) in keys.iter().enumerate() {
                    parts[(i * 7 + (*k as usize)) % runs].push(C(1.0, *k));
                }
                let mut got: Vec<C> = parts
                    .into_iter()
                    .flat_map(|mut p| {
                        p.reverse();
                        p
                    })
                    .collect();
                let mut want: Vec<u64> = got.iter().map(|c| c.1).collect();
                want.sort_unstable_by(|a, b| b.cmp(a));
                assert_eq!(rank_lights_with(&mut got, n + 5, false, &mut spare, &mut sort_keys), 0);
                assert_eq!(got.iter().map(|c| c.1).collect::<Vec<_>>(), want, "{runs} runs of {n}");
            }
        }
    }

    #[test]
    fn runs_and_pairs_give_the_same_lists() {
        let l = layout(ClusterGrid::default());
        // Points and spots from tiny to large, some straddling the near plane.
        let bounds: Vec<LightBound> = (0..300)
            .map(|i| {
                let f = i as f32;
                let c = Vec3::new((f * 0.37).sin() * 20.0, (f * 0.11).cos() * 8.0, -(f % 60.0) + 2.0);
                let r = [0.3, 1.0, 4.0, 12.0][i % 4];
                if i % 3 == 0 {
                    let axis = Vec3::new((f * 0.3).cos(), -1.0, (f * 0.5).sin()).normalize();
                    LightBound::spot(c, axis, r, 0.2 + (f % 7.0) * 0.18)
                } else {
                    LightBound::point(c, r)
                }
            })
            .collect();
        for exact in [false, true] {
            let lists = |runs: bool, threads: usize| {
                let next = AtomicUsize::new(0);
                let share = AssignShare {
                    layout: &l,
                    bounds: &bounds,
                    index_base: 2,
                    exact,
                    block: assign_block(bounds.len(), threads),
                    runs,
                    next: &next,
                };
                let mut shares = vec![AssignBuffers::default(); threads];
                // Threads claiming blocks from the shared counter as they go.
                crossbeam::thread::scope(|s| {
                    for buf in &mut shares {
                        let share = &share;
                        s.spawn(move |_| assign_share(share, buf));
                    }
                })
                .unwrap();
                let mut out = ClusterLists::default();
                join_shares(&share, &mut shares, &mut out);
                out
            };
            let pairs = lists(false, 1);
            assert!(pairs.pair_count() > 3000, "{} pairs", pairs.pair_count());
            assert_eq!(lists(true, 1), pairs, "exact {exact}: runs on one thread");
            for round in 0..5 {
                assert_eq!(
                    lists(true, 3),
                    pairs,
                    "exact {exact}: runs on three threads, round {round}"
                );
                assert_eq!(
                    lists(false, 3),
                    pairs,
                    "exact {exact}: pairs on three threads, round {round}"
                );
            }
        }
    }

    /// The shares of every light, their blocks claimed by two shares in a
    /// mixed order and joined for a reordered subset, give the lists of that
    /// subset assigned itself: with runs and with pairs, exact or not, for
    /// every light kept, most, and half.
    #[test]
    fn a_reordered_subset_joins_as_its_own_lists() {
        let l = layout(ClusterGrid::default());
        let mut rnd = xorshift_unit(0x5eed);
        let bounds: Vec<LightBound> = (0..300)
            .map(|i| {
                let c = Vec3::new(rnd() * 40.0 - 20.0, rnd() * 16.0 - 8.0, 2.0 - rnd() * 60.0);
                let r = [0.3, 1.0, 4.0, 12.0][i % 4];
                if i % 3 == 0 {
                    let axis = Vec3::new(rnd() - 0.5, -1.0, rnd() - 0.5).normalize();
                    LightBound::spot(c, axis, r, 0.2 + rnd() * 1.2)
                } else {
                    LightBound::point(c, r)
                }
            })
            .collect();
        let (n, block, base) = (bounds.len(), 16, 2);
        for exact in [false, true] {
            for runs in [false, true] {
                let mut shares = vec![AssignBuffers::default(); 2];
                let mut owns: Vec<_> = shares.iter_mut().map(|b| b.begin(l.cluster_count())).collect();
                for k in 0..n.div_ceil(block) {
                    let range = k * block..((k + 1) * block).min(n);
                    let (own, first) = (&mut owns[(k * 7 / 3) % 2], base + range.start as u32);
                    if runs {
                        own.add_block::<true>(&l, exact, k, bounds[range].iter(), first, true);
                    } else {
                        own.add_block::<false>(&l, exact, k, bounds[range].iter(), first, true);
                    }
                }
                owns.into_iter().zip(&mut shares).for_each(|(own, buf)| own.end(buf));
                for keep in [n, n * 4 / 5, n / 2] {
                    // A random order of `keep` of the lights.
                    let mut order: Vec<u32> = (0..n as u32).collect();
                    for i in (1..n).rev() {
                        order.swap(i, (rnd() * (i + 1) as f32) as usize % (i + 1));
                    }
                    order.truncate(keep);
                    let kept: Vec<LightBound> = order.iter().map(|&i| bounds[i as usize]).collect();
                    let mut expected = ClusterLists::default();
                    assign_lights_threaded(&l, &kept, base, 1, exact, &mut Vec::new(), &mut expected);
                    assert!(expected.pair_count() > 1000, "{} pairs", expected.pair_count());
                    let mut got = ClusterLists::default();
                    let mut joined = shares.clone();
                    let mut kept_flags = vec![false; n];
                    order.iter().for_each(|&i| kept_flags[i as usize] = true);
                    join_shares_permuted(&l, (n, block, runs), &mut joined, (&order, &kept_flags), base, &mut got);
                    assert_eq!(got, expected, "exact {exact}, runs {runs}, {keep} kept");
                }
            }
        }
    }

    /// Every point within an outside light's bound finds the light in its
    /// outside-grid cell (by the shader's f32 cell arithmetic), and no light
    /// entirely inside the view is in any cell; on random perspective and
    /// orthographic views and lights, near the view and far from it.
    #[test]
    fn the_outside_grid_lists_every_light_reaching_a_point() {
        let mut f = xorshift_unit(0x2545_f491_4f6c_dd1du64);
        let (mut checked, mut outside_lights) = (0, 0);
        for case in 0..40 {
            let l = match case % 4 {
                3 => ClusterLayout::orthographic(&ClusterGrid::default(), 10.0, 16.0 / 9.0, 0.1, 100.0),
                _ => layout(ClusterGrid::default()),
            };
            let q = glam::Quat::from_euler(glam::EulerRot::YXZ, f() * 6.3, f() * 3.0 - 1.5, f() * 0.5);
            let to_world = Mat3::from_quat(q);
            let scale = [1.0, 30.0, 1000.0][case % 3];
            let bounds: Vec<LightBound> = (0..60)
                .map(|_| {
                    let c = Vec3::new(f() - 0.5, f() - 0.5, -f()) * 2.0 * scale;
                    LightBound::point(c, (f() * f()) * 0.3 * scale + 1e-3)
                })
                .collect();
            let mut lists = ClusterLists::default();
            assign_lights(&l, &bounds, 3, &mut lists);
            let pairs = lists.pair_count();
            append_outside_grid(&l, &bounds, 3, to_world, &mut lists, &mut Vec::new());
            assert_eq!(lists.pair_count(), pairs, "the outside words are not pairs");
            let grid = lists.outside_grid;
            for cell in 0..grid.cell_count() {
                let ids = lists.outside_cell(cell);
                assert!(ids.windows(2).all(|w| w[0] < w[1]), "ascending, no repeats");
            }
            for (i, b) in bounds.iter().enumerate() {
                let id = 3 + i as u32;
                let listed = (0..grid.cell_count()).any(|k| lists.outside_cell(k).contains(&id));
                if l.sphere_inside(b.center, b.radius) {
                    assert!(!listed, "case {case}: light {i} is inside the view");
                    continue;
                }
                outside_lights += 1;
                let c = to_world * b.center;
                for k in 0..40 {
                    let d = Vec3::new(f() - 0.5, f() - 0.5, f() - 0.5).normalize_or(Vec3::X);
                    // On the sphere, then inside it.
                    let t = if k < 20 { 1.0 } else { f().cbrt() };
                    let p = c + d * b.radius * t;
                    let cell = grid.cell_of(p);
                    assert!(
                        cell.is_some_and(|cell| lists.outside_cell(cell).contains(&id)),
                        "case {case}: light {i} (centre {c}, radius {}) reaches {p}, cell {cell:?}",
                        b.radius
                    );
                    checked += 1;
                }
            }
        }
        assert!(outside_lights > 500, "{outside_lights} outside lights");
        println!("{outside_lights} outside lights, {checked} points within them found");
    }

    /// Outside lights whose bounds each cover most of the grid coarsen it:
    /// the words stay bounded, and every light is still found at its centre.
    #[test]
    fn large_outside_bounds_coarsen_the_grid() {
        let l = layout(ClusterGrid::default());
        let bounds: Vec<LightBound> = (0..1000)
            .map(|i| {
                let a = i as f32 * 0.61;
                LightBound::point(Vec3::new(a.cos() * 50.0, a.sin() * 20.0, -40.0 - (i % 7) as f32), 60.0)
            })
            .collect();
        let mut lists = ClusterLists::default();
        append_outside_grid(&l, &bounds, 0, Mat3::IDENTITY, &mut lists, &mut Vec::new());
        let grid = lists.outside_grid;
        let words = lists.outside.count as usize;
        let entries = words - 2 * grid.cell_count();
        println!("dims {:?}, {} cells, {entries} entries", grid.dims, grid.cell_count());
        assert_eq!(grid.lights, 1000);
        assert!(
            entries <= 1000 * OutsideGrid::MAX_ENTRIES_PER_LIGHT,
            "{entries} entries"
        );
        for (i, b) in bounds.iter().enumerate() {
            let cell = grid.cell_of(b.center).expect("a centre is in the grid");
            assert!(lists.outside_cell(cell).contains(&(i as u32)));
        }
    }

    #[test]
    fn a_light_in_front_reaches_its_clusters_only() {
        let l = layout(ClusterGrid {
            x: 16,
            y: 9,
            z: 24,
            first_slice_depth: 5.0,
        });
        let mut lists = ClusterLists::default();
        let far_left = LightBound::point(Vec3::new(-8.0, 0.0, -10.0), 0.5);
        let centre = LightBound::point(Vec3::new(0.0, 0.0, -10.0), 0.5);
        assign_lights(&l, &[far_left, centre], 3, &mut lists);
        let centre_cluster = l.index(8, 4, l.slice_of(10.0));
        assert!(lists.lights(centre_cluster).contains(&4));
        assert!(!lists.lights(centre_cluster).contains(&3));
        assert!(lists.indices.len() < 40, "{} pairs", lists.indices.len());
        let brute = layout(ClusterGrid::BRUTE_FORCE);
        assign_lights(&brute, &[far_left, centre], 0, &mut lists);
        assert_eq!(lists.lights(0), &[0, 1]);
    }

    #[test]
    fn spot_bounds_contain_the_sector() {
        // 1.5707: just under π/2, on purpose.
        #[allow(clippy::approx_constant)]
        for outer in [0.05f32, 0.4, 0.785, 1.0, 1.5707] {
            let b = LightBound::spot(Vec3::ZERO, Vec3::NEG_Z, 2.0, outer);
            for i in 0..=20 {
                let a = outer * i as f32 / 20.0;
                for dist in [0.0, 1.0, 2.0] {
                    let p = Vec3::new(a.sin(), 0.0, -a.cos()) * dist;
                    assert!(
                        p.distance(b.center) <= b.radius * 1.0001,
                        "outer {outer} a {a} d {dist}"
                    );
                }
            }
        }
    }
}
