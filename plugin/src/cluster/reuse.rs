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
//! grid). A light certified then moved more than `m` on the very next frame
//! moves too fast to gain; it, and a light whose two walks differ (a
//! cluster boundary within `M` of its sphere), is walked plainly for
//! [`REUSE_RETRY`] frames before it is tried again.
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

use super::{AssignBuffers, ClusterLayout, ConeBound, ConeGrowth, LightBound};
use glam::Vec3;

/// How far a light may move before its runs are walked again, as a fraction
/// of its view depth. Simulated on `peer-bevy`'s scenes 2 and 3 (lights
/// moving about 0.0015 units a frame at depths 1 to 100, the walk itself over
/// 120 frames), `3e-4` walked the least: 0.14 and 0.22 walks a light and
/// frame (certifications counting two), against 0.30 and 0.32 at `1e-4` and
/// 0.15 and 0.38 at `1e-3`.
pub const REUSE_MARGIN: f32 = 3e-4;

/// The rounding allowance: `M − m`, as a fraction of `1 + max |c| + r`.
pub const REUSE_ROUNDING: f32 = 4e-6;

/// The cone test's extra allowance ([`reuse_growths`]): this fraction of the
/// tested sphere's radius plus the range, twice the bound on the rounding of
/// `across` in the module docs, for the walk at the kept centre and the one
/// at the moved one.
pub const REUSE_CONE_ROUNDING: f32 = 4e-3;

/// Frames a light whose certification failed, or expired on the next frame, is walked plainly.
pub const REUSE_RETRY: u32 = 8;

/// One light's kept runs (see the module docs).
#[derive(Clone, Copy, Debug)]
struct Entry {
    /// The centre the runs were certified at.
    center: Vec3,
    /// The radius's bits (the runs hold for that radius only).
    radius: u32,
    /// A spot's cone, to the bit: 1, the axis, range, `cos φ` and `sin φ` (all 0 for a point light).
    cone: [u32; 7],
    /// The squared distance the centre may move; negative: no runs kept.
    move2: f32,
    /// The runs, in the cache's pool.
    start: u32,
    len: u32,
    /// The frame they were certified on.
    certified: u32,
    /// No certification is tried before this frame.
    retry: u32,
}

impl Entry {
    const EMPTY: Self = Self {
        center: Vec3::ZERO,
        radius: 0,
        cone: [0; 7],
        move2: -1.0,
        start: 0,
        len: 0,
        certified: 0,
        retry: 0,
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
    /// The wider walk of a certification, or a plain walk.
    check: Vec<(u32, u32)>,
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
}

impl ReuseCounts {
    /// Both counts added.
    pub fn add(&mut self, o: ReuseCounts) {
        self.reused += o.reused;
        self.certified += o.certified;
        self.walked += o.walked;
    }
}

/// `m` and `M` for a light at view-space `center` with radius `radius` ([`REUSE_MARGIN`], [`REUSE_ROUNDING`]).
#[inline]
pub fn reuse_margins(center: Vec3, radius: f32) -> (f32, f32) {
    let m = REUSE_MARGIN * center.z.abs().max(1.0);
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
            compacted,
            ..
        } = cache;
        let mut counts = ReuseCounts::default();
        let mut lights_seen = 0;
        for (n, (light, b)) in (first..).zip(lights).enumerate() {
            lights_seen = n + 1;
            let b = b.borrow();
            if entries.len() <= n {
                entries.resize(n + 1, Entry::EMPTY);
            }
            let e = &mut entries[n];
            let same_cone = match &b.cone {
                None => e.cone[0] == 0,
                Some(c) => e.cone == cone_key(Some(c)),
            };
            let same = e.move2 >= 0.0 && e.radius == b.radius.to_bits() && same_cone;
            if same && (b.center - e.center).length_squared() <= e.move2 {
                self.push_runs::<RUNS>(light, &pool[e.start as usize..(e.start + e.len) as usize]);
                counts.reused += 1;
            } else {
                if same && frame.wrapping_sub(e.certified) <= 1 {
                    // Moved past the margin within a frame: too fast to gain.
                    e.retry = frame.wrapping_add(REUSE_RETRY);
                }
                // Its runs in the pool are left for the next compaction.
                e.move2 = -1.0;
                let (m, big) = reuse_margins(b.center, b.radius);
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
                        *e = Entry {
                            center: b.center,
                            radius: b.radius.to_bits(),
                            cone: cone_key(b.cone.as_ref()),
                            move2: m * m,
                            start: start as u32,
                            len: (pool.len() - start) as u32,
                            certified: frame,
                            retry: e.retry,
                        };
                        counts.certified += 1;
                        self.push_runs::<RUNS>(light, &pool[start..]);
                    } else {
                        pool.truncate(start);
                        e.retry = frame.wrapping_add(REUSE_RETRY);
                    }
                }
                if !kept {
                    check.clear();
                    layout.for_each_run(b, exact, |c, n| check.push((c as u32, n as u32)));
                    self.push_runs::<RUNS>(light, check);
                    counts.walked += 1;
                }
            }
            if ends {
                self.ends
                    .push(if RUNS { self.runs.len() } else { self.pairs.len() } as u32);
            }
        }
        // Entries past this chunk's lights are dropped with their runs.
        entries.truncate(lights_seen);
        if pool.len() > 2 * *compacted + 256 {
            // Runs of entries certified again, or dropped, pile up at the
            // pool's end: copied out, the pool holds only the live ones.
            spare.clear();
            for e in entries.iter_mut().filter(|e| e.move2 >= 0.0) {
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
