//! The per-light walk of a [`ClusterLayout`]: every cluster a [`LightBound`]
//! touches, in ascending cluster order.
//!
//! The sphere's depth range gives the slices; its slope range, trimmed
//! against the exact column and row planes, the tiles it can reach at all.
//! Slice by slice the sphere is then cut to that slice's slab, whose
//! cross-section can cover fewer tiles, and each remaining cluster is tested:
//! its AABB against the sphere and, for spots, its bounding sphere against the
//! cone. The walk is one `#[inline(always)]` function with the projection a
//! const parameter, so each projection compiles to one loop nest without
//! branches on the other.

use super::{ClusterLayout, TileAxis};
use crate::cluster::{LightBound, cone_touches_sphere};
use glam::Vec3;

/// How a spot's cone test sees each cluster's bounding sphere in
/// [`ClusterLayout::for_each_run_grown`]: radius `r` as `r · scale + add`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConeGrowth {
    /// Factor on the radius.
    pub scale: f32,
    /// Added after.
    pub add: f32,
}

impl ConeGrowth {
    /// The cone test as it is (`r · 1 + 0` is `r` for every radius ≥ 0).
    pub const NONE: Self = Self { scale: 1.0, add: 0.0 };

    /// The radius the cone test sees.
    #[inline(always)]
    pub fn apply(self, r: f32) -> f32 {
        r * self.scale + self.add
    }
}

impl ClusterLayout {
    /// Inclusive range of tiles along one axis covered by view-space extent
    /// `[lo, hi]` over depths with reciprocals `inv_d0 ≥ inv_d1 > 0`, the
    /// axis's tiles described by `axis` ([`TileAxis`]).
    /// (Orthographic: both reciprocals are 1, and `axis` counts tiles per
    /// unit of extent.)
    #[inline(always)]
    fn tile_range(lo: f32, hi: f32, inv_d0: f32, inv_d1: f32, axis: &TileAxis, flip: bool) -> (u32, u32) {
        let s_lo = lo * if lo < 0.0 { inv_d0 } else { inv_d1 };
        let s_hi = hi * if hi > 0.0 { inv_d0 } else { inv_d1 };
        // Padded like the cluster bounds (2·INFLATE of the half-slope, `axis.pad`), so rounding cannot drop an edge tile.
        let TileAxis {
            per_slope,
            half,
            pad,
            last,
            last_f,
        } = *axis;
        // Clamped to [0, n − 1] as a float, then truncated: for a value in that
        // range truncating is flooring (and avoids a libm call on baseline
        // x86-64), and below it or above it the clamp gives the edge tile, as
        // flooring and then clamping would. NaN becomes 0 (`max` takes the
        // number), as the cast would make it; and with `max` and `min` instead
        // of `clamp` the compiler knows no NaN reaches the cast.
        let edge = |s: f32| s.max(0.0).min(last_f) as u32;
        let (a, b) = (edge(s_lo * per_slope + half - pad), edge(s_hi * per_slope + half + pad));
        if flip {
            // Screen rows grow downwards.
            (last - b, last - a)
        } else {
            (a, b)
        }
    }

    /// The reciprocals of a depth range for [`Self::tile_range`] (1 for an orthographic view).
    fn inv<const ORTHO: bool>(lo: f32, hi: f32) -> (f32, f32) {
        if ORTHO { (1.0, 1.0) } else { (1.0 / lo, 1.0 / hi) }
    }

    /// Whether the sphere `(c, r)` reaches the perspective cell of column `x`,
    /// row `y` (`[x, y]`), between the (padded) view depths `zn` and `zf`: whether the
    /// distance from `c` to the cell is at most `r`. Exact up to f32
    /// rounding and accepting when in doubt: the cell is the padded one the
    /// AABBs are built from, and the reach allows a relative `1e-5` more.
    ///
    /// The cell is `{(u·d, v·d, −d) : u ∈ [u0, u1], v ∈ [v0, v1], d ∈ [zn, zf]}`.
    /// At depth `d` the nearest point clamps `c.x / d` and `c.y / d` into the
    /// slope ranges, so the squared distance there is
    /// `h(d) = dx(d)² + dy(d)² + (d + c.z)²`. `h` is convex (the distance to
    /// a convex set, minimised over each cross-section) and continuously
    /// differentiable, and on each piece where the clamps do not change it is
    /// a quadratic with its stationary point at
    /// `d* = (a·c.x + b·c.y − c.z) / (a² + b² + 1)`, `a` the clamped `u`
    /// slope or 0, `b` likewise. Its minimum over `[zn, zf]` is therefore at
    /// one of those `d*` (clamped into the slab), each evaluated with the
    /// true clamps; only the clamp states the slab passes through need one.
    ///
    /// Cheapest first. The walk itself tests the cross-section at the
    /// centre's own depth (with the row's and the slab's parts computed once
    /// per row) and then the box; this makes the rest: a boundary plane the
    /// centre is beyond by more than `r`, then the candidates of the clamp
    /// states met between `zn` and `zf` (usually one). `reach2` is the
    /// squared reach, [`Self::cell_reach`]. Out of line: inlined, it made the
    /// walk's loop 5% slower on `light_cost`'s scene 5.
    #[inline(never)]
    fn sphere_reaches_cell(&self, c: Vec3, r: f32, reach2: f32, [x, y]: [u32; 2], [zn, zf]: [f32; 2]) -> bool {
        let ([u0, u1], [v0, v1]) = (self.col_slopes[x as usize], self.row_slopes[y as usize]);
        let h = |d: f32| {
            let dx = (u0 * d - c.x).max(c.x - u1 * d).max(0.0);
            let dy = (v0 * d - c.y).max(c.y - v1 * d).max(0.0);
            let dz = d + c.z;
            dx * dx + dy * dy + dz * dz
        };
        let [cl, cr] = self.col_planes[x as usize];
        let [rt, rb] = self.row_planes[y as usize];
        if cl.dot(c) < -r || cr.dot(c) < -r || rt.dot(c) < -r || rb.dot(c) < -r {
            return false;
        }
        // Only the clamp states the slab passes through: as d grows, c.x / d
        // moves one way, so x's state (0: clamped to u0, 1: free, 2: clamped to
        // u1) runs monotonically from its value at zn to its value at zf; y's too.
        let state = |p: f32, lo: f32, hi: f32, d: f32| {
            if p < lo * d {
                0usize
            } else if p > hi * d {
                2
            } else {
                1
            }
        };
        let (ax, bx) = (state(c.x, u0, u1, zn), state(c.x, u0, u1, zf));
        let (ay, by) = (state(c.y, v0, v1, zn), state(c.y, v0, v1, zf));
        let (sx, sy) = ([u0, 0.0, u1], [v0, 0.0, v1]);
        for a in sx.iter().take(ax.max(bx) + 1).skip(ax.min(bx)) {
            for b in sy.iter().take(ay.max(by) + 1).skip(ay.min(by)) {
                let d = (a * c.x + b * c.y - c.z) / (a * a + b * b + 1.0);
                if h(d.max(zn).min(zf)) <= reach2 {
                    return true;
                }
            }
        }
        false
    }

    /// The squared distance within which a cell counts as reached by a
    /// sphere of radius `r` at view depth `depth`: `r` plus a relative `1e-5`.
    #[inline]
    fn cell_reach(r: f32, depth: f32) -> f32 {
        let reach = r * (1.0 + 1e-5) + 1e-5 * (depth.abs() + r);
        reach * reach
    }

    /// Calls `f(cluster_index)` for every cluster the bound touches, in ascending cluster order.
    ///
    /// Slice by slice, the sphere is cut to the slab of that slice; the slab
    /// piece's screen extent gives the candidate tiles, and each candidate is
    /// tested against the cluster's AABB (and, for spots, the cone against the
    /// cluster's bounding sphere).
    ///
    /// `exact`: a perspective candidate whose box the sphere reaches is also
    /// tested against the cell itself (`sphere_reaches_cell`), so
    /// only the pairs whose sphere truly reaches the cell are listed
    /// (`LightingSettings::exact_cells`). An orthographic cell is its box, so
    /// there the lists are exact either way.
    #[inline(always)]
    pub fn for_each_cluster(&self, bound: &LightBound, exact: bool, mut f: impl FnMut(usize)) {
        self.for_each_run(bound, exact, |start, len| (start..start + len).for_each(&mut f));
    }

    /// [`Self::for_each_cluster`] in runs: `f(first, count)` for each run of
    /// consecutive clusters the bound touches (within a row of one slice),
    /// in ascending cluster order. A spot light's runs break where its cone
    /// misses a cluster.
    #[inline(always)]
    pub fn for_each_run(&self, bound: &LightBound, exact: bool, f: impl FnMut(usize, usize)) {
        self.dispatch::<false>(bound, exact, ConeGrowth::NONE, f);
    }

    /// [`Self::for_each_run`] with a spot's cone test given a sphere of
    /// radius `grow.apply(r)` for each cluster's bounding sphere of radius
    /// `r` (the bound's own sphere is the bound's): the wider and narrower
    /// walks that certify kept runs (`cluster::reuse`). With
    /// [`ConeGrowth::NONE`] it is `for_each_run`.
    #[inline(never)]
    pub fn for_each_run_grown(&self, bound: &LightBound, exact: bool, grow: ConeGrowth, f: impl FnMut(usize, usize)) {
        self.dispatch::<true>(bound, exact, grow, f);
    }

    /// `GROWN`: the cone test sees `grow.apply(r)`; otherwise `r` itself (the
    /// plain walk carries no extra arithmetic: `r · 1 + 0` cost the spot
    /// scene's walk 1.2% more instructions).
    #[inline(always)]
    fn dispatch<const GROWN: bool>(
        &self,
        bound: &LightBound,
        exact: bool,
        grow: ConeGrowth,
        f: impl FnMut(usize, usize),
    ) {
        // One walk per projection and test, so the default path carries no
        // orthographic or exact branches; the others are out of line so this
        // stays small enough to inline.
        if self.orthographic {
            self.walk_orthographic::<GROWN>(bound, grow, f);
        } else if exact {
            self.walk_exact::<GROWN>(bound, grow, f);
        } else {
            self.walk::<false, false, GROWN>(bound, grow, f);
        }
    }

    #[inline(never)]
    fn walk_orthographic<const GROWN: bool>(&self, bound: &LightBound, grow: ConeGrowth, f: impl FnMut(usize, usize)) {
        self.walk::<true, false, GROWN>(bound, grow, f);
    }

    #[inline(never)]
    fn walk_exact<const GROWN: bool>(&self, bound: &LightBound, grow: ConeGrowth, f: impl FnMut(usize, usize)) {
        self.walk::<false, true, GROWN>(bound, grow, f);
    }

    // One function on purpose: split into helpers (each `#[inline(always)]`),
    // the walk measured 4-7% slower inside `assign_lights` (LLVM lays the
    // inlined loops out differently), so it stays whole; the steps are the
    // module docs' list.
    #[inline(always)]
    fn walk<const ORTHO: bool, const EXACT: bool, const GROWN: bool>(
        &self,
        bound: &LightBound,
        grow: ConeGrowth,
        mut f: impl FnMut(usize, usize),
    ) {
        let (c, r) = (bound.center, bound.radius);
        let depth = -c.z;
        let d_lo = (depth - r).max(self.near);
        let d_hi = (depth + r).min(self.far);
        if d_lo > d_hi {
            return;
        }
        let (s_lo, s_hi) = self.pad::<ORTHO>(d_lo, d_hi);
        let (z0, z1) = (self.slice_search(s_lo), self.slice_search(s_hi));
        let r2 = r * r;
        let reach2 = if EXACT { Self::cell_reach(r, depth) } else { 0.0 };
        // Columns and rows the sphere can touch, exactly against their boundary planes:
        // the slope range of the whole sphere, then trimmed at both ends.
        let [gx, gy, _] = self.dims;
        let (inv_lo, inv_hi) = Self::inv::<ORTHO>(d_lo, d_hi);
        // The offsets are read only for an orthographic view. A column's
        // boundary planes contain the y axis and a row's the x axis (their
        // normals have no y part, or no x part), so that zero term of the dot
        // product is left out: without it no comparison changes (at most
        // the sign of a zero).
        let touches = |planes: &[[Vec3; 2]], offsets: &[[f32; 2]], i: u32, row: bool| {
            let p = &planes[i as usize];
            let dot = |n: Vec3| {
                if row {
                    n.y * c.y + n.z * c.z
                } else {
                    n.x * c.x + n.z * c.z
                }
            };
            if ORTHO {
                let w = &offsets[i as usize];
                dot(p[0]) + w[0] >= -r && dot(p[1]) + w[1] >= -r
            } else {
                dot(p[0]) >= -r && dot(p[1]) >= -r
            }
        };
        let trim = |(mut a, mut b): (u32, u32), planes: &[[Vec3; 2]], offsets: &[[f32; 2]], row: bool| {
            while a <= b && !touches(planes, offsets, a, row) {
                a += 1;
            }
            while b > a && !touches(planes, offsets, b, row) {
                b -= 1;
            }
            (a, b)
        };
        let (px0, px1) = trim(
            Self::tile_range(c.x - r, c.x + r, inv_lo, inv_hi, &self.tile_axes[0], false),
            &self.col_planes,
            &self.col_offsets,
            false,
        );
        let (py0, py1) = trim(
            Self::tile_range(c.y - r, c.y + r, inv_lo, inv_hi, &self.tile_axes[1], true),
            &self.row_planes,
            &self.row_offsets,
            true,
        );
        if px0 > px1 || py0 > py1 {
            return;
        }
        for z in z0..=z1 {
            let (zn, zf) = self.slice_depths(z);
            let (zn, zf) = self.pad::<ORTHO>(zn, zf);
            let (lo, hi) = (d_lo.max(zn), d_hi.min(zf));
            if lo > hi {
                continue;
            }
            // Radius of the sphere's cross-section nearest its centre within the slab.
            let dz = if depth < zn {
                zn - depth
            } else if depth > zf {
                depth - zf
            } else {
                0.0
            };
            let rs = (r2 - dz * dz).max(0.0).sqrt();
            // The depth in the slab nearest the centre, and its part of the squared distance.
            let (dc, dz2) = (depth.max(zn).min(zf), dz * dz);
            // With several slices, the cross-section in this slab can cover fewer tiles.
            let (x0, x1, y0, y1) = if z0 == z1 {
                (px0, px1, py0, py1)
            } else {
                let (inv_lo, inv_hi) = Self::inv::<ORTHO>(lo, hi);
                let (x0, x1) = Self::tile_range(c.x - rs, c.x + rs, inv_lo, inv_hi, &self.tile_axes[0], false);
                let (y0, y1) = Self::tile_range(c.y - rs, c.y + rs, inv_lo, inv_hi, &self.tile_axes[1], true);
                (x0.max(px0), x1.min(px1), y0.max(py0), y1.min(py1))
            };
            if x0 > x1 || y0 > y1 {
                continue;
            }
            // The cluster boxes are put together from this slice's column and
            // row extents (the numbers `compute_aabb` builds the stored ones from) instead
            // of read from the per-cluster array, whose lines a walk mostly
            // misses in cache.
            let slice_cols = &self.slab_cols[(z * gx) as usize..][..gx as usize];
            for y in y0..=y1 {
                let row = self.index(0, y, z);
                let [row_lo, row_hi] = self.slab_rows[(z * gy + y) as usize];
                // The row's and the slab's parts of the squared distance from the
                // centre to the cell's cross-section at depth `dc`.
                let row_part = if EXACT {
                    let [v0, v1] = self.row_slopes[y as usize];
                    let dy = (v0 * dc - c.y).max(c.y - v1 * dc).max(0.0);
                    dy * dy + dz2
                } else {
                    0.0
                };
                // Whether the sphere reaches cluster (x, y, z): its box; exact, a
                // point of the cell's cross-section at the centre's depth within
                // reach settles it first, and a box reached is then checked
                // against the cell. (An orthographic cell is its box.)
                let reaches = |x: u32| {
                    if EXACT {
                        let [u0, u1] = self.col_slopes[x as usize];
                        let dx = (u0 * dc - c.x).max(c.x - u1 * dc).max(0.0);
                        if dx * dx + row_part <= reach2 {
                            return true;
                        }
                    }
                    let [col_lo, col_hi] = slice_cols[x as usize];
                    let (lo, hi) = (Vec3::new(col_lo, row_lo, -zf), Vec3::new(col_hi, row_hi, -zn));
                    c.clamp(lo, hi).distance_squared(c) <= r2
                        && (!EXACT || self.sphere_reaches_cell(c, r, reach2, [x, y], [zn, zf]))
                };
                // The columns reached in this row and slab are contiguous (the
                // sphere's piece there is convex, so its slopes form an interval):
                // find the first and the last, and take every column between.
                let mut a = x0;
                while a <= x1 && !reaches(a) {
                    a += 1;
                }
                if a > x1 {
                    continue;
                }
                let mut b = x1;
                while b > a && !reaches(b) {
                    b -= 1;
                }
                let (first, last) = (row + a as usize, row + b as usize);
                let Some(cone) = &bound.cone else {
                    f(first, last - first + 1);
                    continue;
                };
                // A spot: the runs of clusters whose bounding sphere the cone touches.
                let mut run = None;
                for i in first..=last {
                    let (sc, sr) = self.spheres[i];
                    let sr = if GROWN { grow.apply(sr) } else { sr };
                    if cone_touches_sphere(cone, sc, sr) {
                        run = run.or(Some(i));
                    } else if let Some(start) = run.take() {
                        f(start, i - start);
                    }
                }
                if let Some(start) = run {
                    f(start, last + 1 - start);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::INFLATE;
    use super::*;

    /// `tile_range` as it was written before it clamped as a float:
    /// truncated, then clamped to the tiles as integers.
    fn tile_range_by_integers(
        lo: f32,
        hi: f32,
        inv_d0: f32,
        inv_d1: f32,
        tiles_per_slope: f32,
        n: u32,
        flip: bool,
    ) -> (u32, u32) {
        let s_lo = lo * if lo < 0.0 { inv_d0 } else { inv_d1 };
        let s_hi = hi * if hi > 0.0 { inv_d0 } else { inv_d1 };
        let (half, pad) = (0.5 * n as f32, INFLATE * n as f32);
        let edge = |s: f32| s.clamp(-1.0, n as f32) as i32;
        let (mut a, mut b) = (
            edge(s_lo * tiles_per_slope + half - pad),
            edge(s_hi * tiles_per_slope + half + pad),
        );
        let last = n as i32 - 1;
        if flip {
            (a, b) = (last - b, last - a);
        }
        (a.clamp(0, last) as u32, b.clamp(0, last) as u32)
    }

    #[test]
    fn tile_ranges_clamped_as_floats_equal_those_clamped_as_integers() {
        let mut values = vec![f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 1e30, -1e30, -0.0, 0.0];
        for k in -3..40 {
            let v = k as f32 * 0.5;
            values.extend([v, v.next_up(), v.next_down(), v * 0.01]);
        }
        let mut f = crate::cluster::xorshift_unit(0x9e37_79b9_7f4a_7c15);
        values.extend((0..200).map(|_| 60.0 * f() - 30.0));
        let mut checked = 0;
        for n in [1, 2, 7, 16, 32] {
            for flip in [false, true] {
                for &lo in &values {
                    for &hi in values.iter().step_by(3) {
                        for (inv_d0, inv_d1, per) in [(1.0, 1.0, 1.0), (0.5, 0.25, 3.0), (10.0, 0.1, 0.7)] {
                            assert_eq!(
                                ClusterLayout::tile_range(lo, hi, inv_d0, inv_d1, &TileAxis::new(per, n), flip),
                                tile_range_by_integers(lo, hi, inv_d0, inv_d1, per, n, flip),
                                "lo {lo}, hi {hi}, n {n}, flip {flip}, inverses {inv_d0} {inv_d1}, {per} a slope"
                            );
                            checked += 1;
                        }
                    }
                }
            }
        }
        assert!(checked > 100_000, "{checked}");
    }
}
