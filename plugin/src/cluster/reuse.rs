//! A light's cluster runs kept from an earlier frame, reused while the
//! light has moved less than a margin that cannot change them.
//!
//! **Why the runs cannot change.** Every test of the walk
//! ([`ClusterLayout::for_each_run`]) asks whether the light's sphere reaches
//! some convex set (a cluster's box, a column's or a row's half-space, a
//! slice's slab and the tiles its cross-section covers) or is built from such answers
//! (the first and the last column reached in a row, and every one between).
//! In exact arithmetic each answer can only go from "no" to "yes" as the
//! sphere grows. A sphere of radius `r` whose centre moved from `c0` by at
//! most `m` lies inside the sphere `(c0, r + m)` and holds the sphere
//! `(c0, r − m)`. So if the walk gives the same runs for `(c0, r − M)` and
//! `(c0, r + M)`, with `M` a little more than `m`, it gives those runs for
//! every sphere `(c, r)` with `|c − c0| ≤ m` as well: they are squeezed
//! between two equal sets.
//!
//! `M − m` ([`REUSE_ROUNDING`] of the coordinates' size) covers f32
//! rounding: the walk's comparisons are of distances, slopes and depths
//! computed in a few operations each, whose error is a few units in the last
//! place of the largest coordinate (about `6e-8` of it), and the allowance is
//! some 60 times that. Where the walk takes a square root of a difference
//! (a slab's cross-section, near the sphere's tangent), the error is in the
//! radicand, and growing the radius by `M − m` grows the radicand by
//! `2r(M − m)`, more than that error. `tests/tests/reuse.rs` checks the claim
//! directly: certified runs against a fresh walk of the moved sphere, over
//! random grids, projections and moves up to the margin in every direction.
//!
//! The margin `m` is [`REUSE_MARGIN`] of the light's view depth, so it scales
//! with the clusters (a tile is about 0.09 depths wide on the default
//! grid). A light whose two walks differ has a cluster boundary within `M`
//! of its sphere: it is walked plainly, and its next certification tries a
//! margin [`REUSE_NARROWING`] as wide, down to [`REUSE_LEVELS`] levels; each
//! time its runs expire (it moved past the margin), it steps a level back
//! up. A light certified then moved more than `m` on the very next frame
//! moves too fast to gain; it, and a light whose walks differ at the
//! narrowest level, is walked plainly for [`REUSE_RETRY`] frames before it
//! is tried again at the widest.
//!
//! **Spot lights.** The cone test ([`super::cone_touches_sphere`]) is a
//! distance too: `cos φ · across − sin φ · along`, with `along` and
//! `across` the cluster sphere's centre's coordinates along and off the
//! axis, both 1-Lipschitz in the apex, so it only passes more as the tested
//! sphere grows. The two certifying walks grow (and shrink) the bound's
//! sphere by `M` and each cluster sphere the cone is tested against by `M`
//! and by [`REUSE_CONE_ROUNDING`] of itself and of the range
//! ([`reuse_growths`]). That covers `across`'s rounding: it is the square
//! root of `|v|² − along²`, which cancels when the centre is near the axis
//! (there its error is up to `8e-4 · |v|`, and a pair the cone test does
//! not settle by `along` alone has `|v| < 1.2 · (sphere + range)`). A
//! spot's runs are kept only while its cone (axis, range, angles) is the
//! same to the bit.

use super::{AssignBuffers, ClusterLayout, ClusterLists, ConeBound, ConeGrowth, LightBound};
use crate::gpu::GpuCluster;
use glam::Vec3;

/// How far a light may move before its runs are walked again, as a fraction
/// of its view depth, at the widest level ([`REUSE_LEVELS`]). Chosen by
/// simulating `peer-bevy`'s scenes 2 and 3 (10,000 lights of range 1 and
/// 1,000 of range 10 at depths 1 to 100, through [`AssignBuffers::add_block_reusing`]
/// itself, 180 frames), with the lights wobbling as there and moving in
/// straight lines at 0.0015, 0.01 and 0.05 units a frame: see
/// `benches/README.md`, "Narrower margins where a certification fails".
pub const REUSE_MARGIN: f32 = 2e-3;

/// The rounding allowance: `M − m`, as a fraction of `1 + max |c| + r`.
pub const REUSE_ROUNDING: f32 = 4e-6;

/// The cone test's extra allowance ([`reuse_growths`]): this fraction of the
/// tested sphere's radius plus the range, twice the bound on the rounding of
/// `across` in the module docs, for the walk at the kept centre and the one
/// at the moved one.
pub const REUSE_CONE_ROUNDING: f32 = 4e-3;

/// Frames a light whose certification failed at the narrowest margin, or
/// expired on the next frame, is walked plainly.
pub const REUSE_RETRY: u32 = 8;

/// Margins a light's certification may narrow through: level `k` keeps
/// runs within `m · REUSE_NARROWING^k` ([`reuse_margins_at`]). A light
/// whose walks at one level differ has a cluster boundary within `M` of its
/// sphere; it tries the next level on the next frame, and steps back a
/// level each time its runs expire after it moved past the margin.
pub const REUSE_LEVELS: u32 = 5;

/// Each margin level's width against the one before ([`REUSE_LEVELS`]).
pub const REUSE_NARROWING: f32 = 0.35;

/// One light's kept runs (see the module docs).
#[derive(Clone, Copy, Debug)]
struct Entry {
    /// The centre the runs were certified at.
    center: Vec3,
    /// The radius's bits (the runs hold for that radius only).
    radius: u32,
    /// A spot's cone, to the bit: 1, the axis, range, `cos φ` and `sin φ` (all 0 for a point light).
    cone: [u32; 7],
    /// The squared distance the centre may move; negative: the runs are
    /// not to be reused (walked plainly, or none).
    move2: f32,
    /// The runs the light at this place had on frame `emitted`, in the cache's pool.
    start: u32,
    len: u32,
    /// The frame those runs were listed on (`u32::MAX`: none yet).
    emitted: u32,
    /// The frame they were certified on.
    certified: u32,
    /// No certification is tried before this frame.
    retry: u32,
    /// The margin's level ([`REUSE_LEVELS`]) the next certification tries.
    level: u32,
}

impl Entry {
    const EMPTY: Self = Self {
        center: Vec3::ZERO,
        radius: 0,
        cone: [0; 7],
        move2: -1.0,
        start: 0,
        len: 0,
        emitted: u32::MAX,
        certified: 0,
        retry: 0,
        level: 0,
    };
}

/// The kept runs of one chunk of lights (the `n`-th light of the chunk in
/// entry `n`), valid for one cluster grid: [`AssignBuffers::add_block_reusing`].
#[derive(Debug, Default)]
pub struct ReuseCache {
    /// What the entries were made for (a grid and its `exact` flag, numbered by the caller).
    generation: u64,
    entries: Vec<Entry>,
    /// The entries' runs, `(first cluster, clusters)`: appended to as
    /// lights are certified, and compacted once it has doubled.
    pool: Vec<(u32, u32)>,
    /// The pool's length after the last compaction.
    compacted: usize,
    /// The compacted pool, while it is made.
    spare: Vec<(u32, u32)>,
    /// The wider walk of a certification.
    check: Vec<(u32, u32)>,
    /// This frame's changes against the last: `(cluster, light, listed)`,
    /// the light taken out of the cluster's list (`false`) or put in.
    changes: Vec<(u32, u32, bool)>,
}

/// What a chunk's lights took: runs reused, certified (two walks), or walked plainly.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReuseCounts {
    /// Lights whose runs came from the cache.
    pub reused: u32,
    /// Lights certified this frame (two walks each).
    pub certified: u32,
    /// Lights walked once: lights too small or too fast, and those whose certification failed (three walks).
    pub walked: u32,
    /// Certifications that failed (two walks each, counted in `walked` too).
    pub failed: u32,
    /// Lights whose place had no runs listed on the frame before (the changes do not cover them).
    pub unknown: u32,
    /// Cluster–light changes against the frame before ([`ReuseCache::changes`]).
    pub changes: u32,
}

impl ReuseCounts {
    /// Both counts added.
    pub fn add(&mut self, o: ReuseCounts) {
        self.reused += o.reused;
        self.certified += o.certified;
        self.walked += o.walked;
        self.failed += o.failed;
        self.unknown += o.unknown;
        self.changes += o.changes;
    }
}

/// `m` and `M` for a light at view-space `center` with radius `radius` ([`REUSE_MARGIN`], [`REUSE_ROUNDING`]).
#[inline]
pub fn reuse_margins(center: Vec3, radius: f32) -> (f32, f32) {
    reuse_margins_at(center, radius, 0)
}

/// [`reuse_margins`] at margin level `level` ([`REUSE_LEVELS`]): `m`
/// narrowed by [`REUSE_NARROWING`] a level, `M − m` the same rounding allowance.
#[inline]
pub fn reuse_margins_at(center: Vec3, radius: f32, level: u32) -> (f32, f32) {
    let m = REUSE_MARGIN * center.z.abs().max(1.0) * REUSE_NARROWING.powi(level as i32);
    let rounding = REUSE_ROUNDING * (1.0 + center.abs().max_element() + radius);
    (m, m + rounding)
}

/// The bound's sphere radius and the cone tests' [`ConeGrowth`] of the
/// narrower (`sign` −1) or the wider (`sign` 1) certifying walk of a light
/// with radius `radius`, margin `big` (`M`, [`reuse_margins`]) and, for a spot, cone `cone`.
#[inline]
pub fn reuse_growths(radius: f32, big: f32, cone: Option<&ConeBound>, sign: f32) -> (f32, ConeGrowth) {
    let range = cone.map_or(0.0, |c| c.range);
    let grow = ConeGrowth {
        scale: 1.0 + sign * REUSE_CONE_ROUNDING,
        add: sign * (big + REUSE_CONE_ROUNDING * range),
    };
    (radius + sign * big, grow)
}

/// A cone's bits for [`Entry::cone`].
#[inline(always)]
fn cone_key(cone: Option<&ConeBound>) -> [u32; 7] {
    match cone {
        None => [0; 7],
        Some(c) => [
            1,
            c.axis.x.to_bits(),
            c.axis.y.to_bits(),
            c.axis.z.to_bits(),
            c.range.to_bits(),
            c.cos_outer.to_bits(),
            c.sin_outer.to_bits(),
        ],
    }
}

/// Whether `frame` is at or after `at` (frame numbers wrap).
#[inline]
fn reached(frame: u32, at: u32) -> bool {
    frame.wrapping_sub(at) < 1 << 31
}

impl AssignBuffers {
    /// [`Self::add_block`], reusing each light's runs from `cache`
    /// where it moved less than its margin since they were certified, and
    /// certifying them again where it did not (see the module docs).
    /// `generation` names the grid and `exact` flag the cache is valid for
    /// (the entries are dropped when it changes); `frame` counts frames.
    /// The lists are the same as [`Self::add_block`]'s.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn add_block_reusing<const RUNS: bool>(
        &mut self,
        layout: &ClusterLayout,
        exact: bool,
        k: usize,
        lights: impl Iterator<Item = impl std::borrow::Borrow<LightBound>>,
        first: u32,
        ends: bool,
        cache: &mut ReuseCache,
        (generation, frame): (u64, u32),
    ) -> ReuseCounts {
        if cache.generation != generation {
            cache.generation = generation;
            cache.entries.clear();
            cache.pool.clear();
            cache.compacted = 0;
        }
        let ReuseCache {
            entries,
            pool,
            spare,
            check,
            changes,
            compacted,
            ..
        } = cache;
        changes.clear();
        let last_frame = frame.wrapping_sub(1);
        let mut counts = ReuseCounts::default();
        let mut lights_seen = 0;
        for (n, (light, b)) in (first..).zip(lights).enumerate() {
            lights_seen = n + 1;
            let b = b.borrow();
            if entries.len() <= n {
                entries.resize(n + 1, Entry::EMPTY);
            }
            let e = &mut entries[n];
            let known = e.emitted == last_frame;
            let same_cone = match &b.cone {
                None => e.cone[0] == 0,
                Some(c) => e.cone == cone_key(Some(c)),
            };
            let same = e.move2 >= 0.0 && e.radius == b.radius.to_bits() && same_cone;
            if same && (b.center - e.center).length_squared() <= e.move2 {
                self.push_runs::<RUNS>(light, &pool[e.start as usize..(e.start + e.len) as usize]);
                e.emitted = frame;
                counts.reused += 1;
                counts.unknown += !known as u32;
            } else {
                if same && frame.wrapping_sub(e.certified) <= 1 {
                    // Moved past the margin within a frame: too fast to gain.
                    e.retry = frame.wrapping_add(REUSE_RETRY);
                    e.level = 0;
                } else if e.move2 >= 0.0 {
                    // Its runs held until it moved past the margin: a wider one may hold too.
                    e.level = e.level.saturating_sub(1);
                }
                let (mut m, mut big) = reuse_margins_at(b.center, b.radius, e.level);
                while b.radius <= big && e.level + 1 < REUSE_LEVELS {
                    // A light smaller than the margin (far away): a narrower one.
                    e.level += 1;
                    (m, big) = reuse_margins_at(b.center, b.radius, e.level);
                }
                let start = pool.len();
                let mut kept = false;
                if b.radius > big && reached(frame, e.retry) {
                    let walk = |sign: f32, out: &mut Vec<(u32, u32)>| {
                        let (radius, grow) = reuse_growths(b.radius, big, b.cone.as_ref(), sign);
                        let grown = LightBound { radius, ..*b };
                        layout.for_each_run_grown(&grown, exact, grow, |c, n| out.push((c as u32, n as u32)));
                    };
                    walk(-1.0, pool);
                    check.clear();
                    walk(1.0, check);
                    kept = pool[start..] == check[..];
                    if kept {
                        counts.certified += 1;
                    } else {
                        pool.truncate(start);
                        counts.failed += 1;
                        // A boundary within `M`: a narrower margin next frame, or, past the narrowest, a rest.
                        if e.level + 1 < REUSE_LEVELS {
                            e.level += 1;
                        } else {
                            e.retry = frame.wrapping_add(REUSE_RETRY);
                            e.level = 0;
                        }
                    }
                }
                if !kept {
                    layout.for_each_run(b, exact, |c, n| pool.push((c as u32, n as u32)));
                    counts.walked += 1;
                }
                let now = start..pool.len();
                self.push_runs::<RUNS>(light, &pool[now.clone()]);
                // Its listing against last frame's (those runs stay in the
                // pool, left for the next compaction).
                let before = e.start as usize..(e.start + e.len) as usize;
                if !known {
                    counts.unknown += 1;
                } else if pool[before.clone()] != pool[now.clone()] {
                    record_difference(&pool[before], &pool[now.clone()], light, changes);
                }
                *e = Entry {
                    center: b.center,
                    radius: b.radius.to_bits(),
                    cone: cone_key(b.cone.as_ref()),
                    move2: if kept { m * m } else { -1.0 },
                    start: start as u32,
                    len: (pool.len() - start) as u32,
                    emitted: frame,
                    certified: if kept { frame } else { e.certified },
                    retry: e.retry,
                    level: e.level,
                };
            }
            if ends {
                self.ends
                    .push(if RUNS { self.runs.len() } else { self.pairs.len() } as u32);
            }
        }
        counts.changes = changes.len() as u32;
        // Entries past this chunk's lights are dropped with their runs.
        entries.truncate(lights_seen);
        if pool.len() > 2 * *compacted + 256 {
            // Each light walked appends its runs, and its last ones are left
            // behind: copied out, the pool holds only the current ones.
            spare.clear();
            for e in entries.iter_mut() {
                let start = spare.len() as u32;
                spare.extend_from_slice(&pool[e.start as usize..(e.start + e.len) as usize]);
                e.start = start;
            }
            std::mem::swap(pool, spare);
            *compacted = pool.len();
        }
        self.blocks
            .push((k as u32, if RUNS { self.runs.len() } else { self.pairs.len() } as u32));
        counts
    }

    /// One light's runs into the buffers: as runs, or (`RUNS` false) as single pairs.
    #[inline(always)]
    fn push_runs<const RUNS: bool>(&mut self, light: u32, runs: &[(u32, u32)]) {
        for &(c, n) in runs {
            let (c, n) = (c as usize, n as usize);
            if RUNS {
                self.counts[c] = self.counts[c].wrapping_add(1);
                self.counts[c + n] = self.counts[c + n].wrapping_sub(1);
                self.runs.push((c as u32, n as u32, light));
            } else {
                for c in c..c + n {
                    self.counts[c] += 1;
                    self.pairs.push((c as u32, light));
                }
            }
        }
    }
}

/// The clusters in exactly one of `old` and `new` (runs `(first, count)`,
/// ascending and disjoint, as the walk gives them) onto `changes` as
/// `(cluster, light, listed)`: listed where only `new` holds the cluster,
/// taken out where only `old` does, in ascending cluster order. A light
/// crossing one cluster boundary changes a few clusters of its dozens.
fn record_difference(old: &[(u32, u32)], new: &[(u32, u32)], light: u32, changes: &mut Vec<(u32, u32, bool)>) {
    let mut emit = |from: u32, to: u32, listed: bool| changes.extend((from..to).map(|c| (c, light, listed)));
    let (mut olds, mut news) = (
        old.iter().map(|&(c, n)| (c, c + n)),
        new.iter().map(|&(c, n)| (c, c + n)),
    );
    let (mut a, mut b) = (olds.next(), news.next());
    loop {
        match (a, b) {
            (None, None) => break,
            (Some((s, e)), None) => {
                emit(s, e, false);
                a = olds.next();
            }
            (None, Some((s, e))) => {
                emit(s, e, true);
                b = news.next();
            }
            (Some((s0, e0)), Some((s1, e1))) => {
                if e0 <= s1 {
                    emit(s0, e0, false);
                    a = olds.next();
                } else if e1 <= s0 {
                    emit(s1, e1, true);
                    b = news.next();
                } else {
                    // They overlap on `max(s0, s1)..end`, which stays listed.
                    if s0 < s1 {
                        emit(s0, s1, false);
                    } else {
                        emit(s1, s0, true);
                    }
                    let end = e0.min(e1);
                    a = if e0 == end { olds.next() } else { Some((end, e0)) };
                    b = if e1 == end { news.next() } else { Some((end, e1)) };
                }
            }
        }
    }
}

impl ReuseCache {
    /// This chunk's changes against the frame before, as
    /// [`AssignBuffers::add_block_reusing`] left them: `(cluster, light,
    /// listed)` (see [`patch_lists`]).
    pub fn changes(&self) -> &[(u32, u32, bool)] {
        &self.changes
    }
}

/// Last frame's lists `out` made this frame's by `changes`, `(cluster,
/// light, listed)`: the light taken out of the cluster's list (`listed`
/// false) or put into it, at most once a cluster and light: the caches
/// record the clusters a light's runs left or entered (`record_difference`).
/// The unchanged clusters' lights are copied in spans and their offsets
/// shifted; a changed cluster's list is merged with its changes, so it stays
/// in ascending light order, as [`super::join_shares`] lists it. The result
/// goes through `spare`, which is swapped with `out`. `false` (and `out`
/// untouched) where a change does not fit the lists (a light taken out of a
/// cluster that does not list it, put into one that does, or changed twice
/// in one cluster): then the lists are to be joined afresh.
pub fn patch_lists(out: &mut ClusterLists, changes: &mut [(u32, u32, bool)], spare: &mut ClusterLists) -> bool {
    changes.sort_unstable();
    let clusters = out.ranges.len();
    spare.ranges.clear();
    spare.indices.clear();
    spare.indices.reserve(out.indices.len() + changes.len());
    let mut done = 0;
    let mut rest = &changes[..];
    while let Some(&(c, _, _)) = rest.first() {
        let c = c as usize;
        if c >= clusters {
            return false;
        }
        copy_span(out, done..c, spare);
        let here = rest.iter().take_while(|x| x.0 as usize == c).count();
        let (mine, next) = rest.split_at(here);
        let offset = spare.indices.len() as u32;
        if !merge_cluster(out.lights(c), mine, &mut spare.indices) {
            return false;
        }
        let count = spare.indices.len() as u32 - offset;
        spare.ranges.push(GpuCluster { offset, count });
        (done, rest) = (c + 1, next);
    }
    copy_span(out, done..clusters, spare);
    spare.outside = GpuCluster::default();
    spare.outside_grid = Default::default();
    std::mem::swap(out, spare);
    true
}

/// Clusters `span` of `out`, unchanged, onto the end of `spare`.
fn copy_span(out: &ClusterLists, span: std::ops::Range<usize>, spare: &mut ClusterLists) {
    if span.is_empty() {
        return;
    }
    let from = out.ranges[span.start].offset as usize;
    let to = out.ranges[span.end - 1].offset as usize + out.ranges[span.end - 1].count as usize;
    let at = spare.indices.len() as u32;
    spare.indices.extend_from_slice(&out.indices[from..to]);
    let shift = at.wrapping_sub(from as u32);
    spare.ranges.extend(out.ranges[span].iter().map(|r| GpuCluster {
        offset: r.offset.wrapping_add(shift),
        count: r.count,
    }));
}

/// One cluster's list `old` (ascending) with its changes `mine` (sorted by
/// light, at most one a light), onto `into`: the lights between changes
/// copied in slices. `false` where a change does not fit.
fn merge_cluster(old: &[u32], mine: &[(u32, u32, bool)], into: &mut Vec<u32>) -> bool {
    let mut rest = old;
    for (i, &(_, x, put_in)) in mine.iter().enumerate() {
        if mine.get(i + 1).is_some_and(|next| next.1 == x) {
            return false;
        }
        let k = rest.partition_point(|&l| l < x);
        into.extend_from_slice(&rest[..k]);
        rest = &rest[k..];
        let listed = rest.first() == Some(&x);
        if listed == put_in {
            return false;
        }
        if listed {
            rest = &rest[1..];
        } else {
            into.push(x);
        }
    }
    into.extend_from_slice(rest);
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lists of lights `0..sets.len()`, light `l` in the clusters of `sets[l]`.
    fn lists_of(sets: &[Vec<u32>], clusters: usize) -> ClusterLists {
        let mut out = ClusterLists::default();
        for c in 0..clusters as u32 {
            let offset = out.indices.len() as u32;
            out.indices
                .extend((0u32..).zip(sets).filter(|(_, s)| s.contains(&c)).map(|(l, _)| l));
            out.ranges.push(GpuCluster {
                offset,
                count: out.indices.len() as u32 - offset,
            });
        }
        out
    }

    /// Ascending clusters as runs `(first, count)`.
    fn runs_of(set: &[u32]) -> Vec<(u32, u32)> {
        let mut runs: Vec<(u32, u32)> = Vec::new();
        for &c in set {
            match runs.last_mut() {
                Some((first, n)) if *first + *n == c => *n += 1,
                _ => runs.push((c, 1)),
            }
        }
        runs
    }

    #[test]
    fn the_recorded_difference_is_the_clusters_left_and_entered() {
        let mut next = crate::cluster::xorshift_unit(0x51d3);
        let mut rand = |n: usize| ((next() * n as f32) as usize).min(n - 1);
        let mut changes = Vec::new();
        for round in 0..2000 {
            let clusters = 1 + rand(30);
            let mut pick = || -> Vec<u32> { (0..clusters as u32).filter(|_| rand(3) == 0).collect() };
            let (old, new) = (pick(), pick());
            // Runs split at random, as the walk splits them at rows.
            let split = |set: &[u32], rand: &mut dyn FnMut(usize) -> usize| -> Vec<(u32, u32)> {
                let mut runs = Vec::new();
                for (c, n) in runs_of(set) {
                    let cut = rand(n as usize + 1) as u32;
                    runs.extend([(c, cut), (c + cut, n - cut)].into_iter().filter(|r| r.1 > 0));
                }
                runs
            };
            changes.clear();
            record_difference(&split(&old, &mut rand), &split(&new, &mut rand), 7, &mut changes);
            let expected: Vec<(u32, u32, bool)> = (0..clusters as u32)
                .filter(|c| old.contains(c) != new.contains(c))
                .map(|c| (c, 7, new.contains(&c)))
                .collect();
            assert_eq!(changes, expected, "round {round}: {old:?} -> {new:?}");
        }
    }

    #[test]
    fn a_light_smaller_than_the_widest_margin_is_certified_at_a_narrower_one() {
        let grid = crate::settings::ClusterGrid::default();
        let layout = ClusterLayout::new(&grid, std::f32::consts::FRAC_PI_4, 16.0 / 9.0, 0.1, 1000.0);
        // At depth 900 the widest margin is 1.8, more than the radius.
        let at = Vec3::new(3.0, -2.0, -900.0);
        assert!(reuse_margins(at, 1.0).1 > 1.0);
        let (mut cache, mut buffers) = (ReuseCache::default(), AssignBuffers::default());
        let mut total = ReuseCounts::default();
        for frame in 0..10u32 {
            let light = LightBound::point(at + Vec3::X * (frame as f32 * 1e-3), 1.0);
            let mut own = buffers.begin(layout.cluster_count());
            total.add(own.add_block_reusing::<true>(
                &layout,
                false,
                0,
                [light].iter(),
                0,
                false,
                &mut cache,
                (1, frame),
            ));
            buffers = own;
        }
        assert_eq!(total.certified, 1, "{total:?}");
        assert_eq!(total.reused, 9, "{total:?}");
        // What `systems::assign`'s docs say a candidate costs.
        assert_eq!(size_of::<Entry>(), 72);
    }

    #[test]
    fn patched_lists_are_the_lists_of_the_changed_lights() {
        let mut next = crate::cluster::xorshift_unit(0x9a7c);
        let mut rand = |n: usize| ((next() * n as f32) as usize).min(n - 1);
        let (mut spare, mut changes) = (ClusterLists::default(), Vec::new());
        for round in 0..300 {
            let (clusters, lights) = (1 + rand(40), 1 + rand(60));
            let pick = |rand: &mut dyn FnMut(usize) -> usize| {
                let mut s: Vec<u32> = (0..rand(6)).map(|_| rand(clusters) as u32).collect();
                s.sort_unstable();
                s.dedup();
                s
            };
            let before: Vec<Vec<u32>> = (0..lights).map(|_| pick(&mut rand)).collect();
            let mut after = before.clone();
            changes.clear();
            for _ in 0..rand(8) {
                let l = rand(lights);
                after[l] = pick(&mut rand);
            }
            for (l, (old, new)) in (0u32..).zip(before.iter().zip(&after)) {
                // The clusters left and entered, as the caches record them.
                record_difference(&runs_of(old), &runs_of(new), l, &mut changes);
            }
            let mut out = lists_of(&before, clusters);
            assert!(patch_lists(&mut out, &mut changes, &mut spare), "round {round}");
            assert_eq!(out, lists_of(&after, clusters), "round {round}");
        }
    }

    #[test]
    fn a_change_that_does_not_fit_leaves_the_lists_alone() {
        let sets = vec![vec![0, 2], vec![1], vec![2]];
        let lists = lists_of(&sets, 3);
        let mut spare = ClusterLists::default();
        // Light 1 taken out of cluster 0, which does not list it; light 0
        // put into cluster 2, which does; a cluster past the grid; a light
        // changed twice in one cluster.
        for bad in [
            vec![(0, 1, false)],
            vec![(2, 0, true)],
            vec![(3, 1, true)],
            vec![(1, 1, true), (1, 1, true)],
            vec![(0, 0, false), (0, 0, true)],
        ] {
            let (mut out, mut bad) = (lists.clone(), bad);
            assert!(!patch_lists(&mut out, &mut bad, &mut spare), "{bad:?}");
            assert_eq!(out, lists);
        }
    }
}
