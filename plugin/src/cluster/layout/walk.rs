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

use super::{ClusterLayout, INFLATE};
use crate::cluster::{LightBound, cone_touches_sphere};
use glam::Vec3;

impl ClusterLayout {
    /// Inclusive range of tiles along one axis covered by view-space extent
    /// `[lo, hi]` over depths with reciprocals `inv_d0 ≥ inv_d1 > 0`, where
    /// `tiles_per_slope = n / (2 tan_half)` and the axis has `n` tiles.
    /// (Orthographic: both reciprocals are 1 and `tan_half` is the half-extent.)
    fn tile_range(lo: f32, hi: f32, inv_d0: f32, inv_d1: f32, tiles_per_slope: f32, n: u32, flip: bool) -> (u32, u32) {
        let s_lo = lo * if lo < 0.0 { inv_d0 } else { inv_d1 };
        let s_hi = hi * if hi > 0.0 { inv_d0 } else { inv_d1 };
        // Padded like the cluster bounds (2·INFLATE of the half-slope), so rounding cannot drop an edge tile.
        let half = 0.5 * n as f32;
        let pad = INFLATE * n as f32;
        // `as i32` truncates instead of flooring; after clamping to [0, n − 1] the result is the same
        // (and avoids a libm call on baseline x86-64).
        // Clamping to [−1, n] before the cast changes nothing after the final clamp to
        // [0, n − 1], and keeps a huge bound's `last − b` from overflowing.
        let edge = |s: f32| s.clamp(-1.0, n as f32) as i32;
        let (mut a, mut b) = (
            edge(s_lo * tiles_per_slope + half - pad),
            edge(s_hi * tiles_per_slope + half + pad),
        );
        let last = n as i32 - 1;
        if flip {
            // Screen rows grow downwards.
            (a, b) = (last - b, last - a);
        }
        (a.clamp(0, last) as u32, b.clamp(0, last) as u32)
    }

    /// The reciprocals of a depth range for [`Self::tile_range`] (1 for an orthographic view).
    fn inv<const ORTHO: bool>(lo: f32, hi: f32) -> (f32, f32) {
        if ORTHO { (1.0, 1.0) } else { (1.0 / lo, 1.0 / hi) }
    }

    /// Calls `f(cluster_index)` for every cluster the bound touches, in ascending cluster order.
    ///
    /// Slice by slice, the sphere is cut to the slab of that slice; the slab
    /// piece's screen extent gives the candidate tiles, and each candidate is
    /// tested against the cluster's AABB (and, for spots, the cone against the
    /// cluster's bounding sphere).
    #[inline(always)]
    pub fn for_each_cluster(&self, bound: &LightBound, f: impl FnMut(usize)) {
        // One walk per projection, so the perspective path carries no orthographic
        // branches; the orthographic one is out of line so this stays small enough to inline.
        if self.orthographic {
            self.walk_orthographic(bound, f);
        } else {
            self.walk::<false>(bound, f);
        }
    }

    #[inline(never)]
    fn walk_orthographic(&self, bound: &LightBound, f: impl FnMut(usize)) {
        self.walk::<true>(bound, f);
    }

    // One function on purpose: split into helpers (each `#[inline(always)]`),
    // the walk measured 4-7% slower inside `assign_lights` (LLVM lays the
    // inlined loops out differently), so it stays whole; the steps are the
    // module docs' list.
    #[inline(always)]
    fn walk<const ORTHO: bool>(&self, bound: &LightBound, mut f: impl FnMut(usize)) {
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
        // Columns and rows the sphere can touch, exactly against their boundary planes:
        // the slope range of the whole sphere, then trimmed at both ends.
        let [gx, gy, _] = self.dims;
        let (inv_lo, inv_hi) = Self::inv::<ORTHO>(d_lo, d_hi);
        // The offsets are read only for an orthographic view.
        let touches = |planes: &[[Vec3; 2]], offsets: &[[f32; 2]], i: u32| {
            let p = &planes[i as usize];
            if ORTHO {
                let w = &offsets[i as usize];
                p[0].dot(c) + w[0] >= -r && p[1].dot(c) + w[1] >= -r
            } else {
                p[0].dot(c) >= -r && p[1].dot(c) >= -r
            }
        };
        let trim = |(mut a, mut b): (u32, u32), planes: &[[Vec3; 2]], offsets: &[[f32; 2]]| {
            while a <= b && !touches(planes, offsets, a) {
                a += 1;
            }
            while b > a && !touches(planes, offsets, b) {
                b -= 1;
            }
            (a, b)
        };
        let (px0, px1) = trim(
            Self::tile_range(c.x - r, c.x + r, inv_lo, inv_hi, self.tiles_per_slope[0], gx, false),
            &self.col_planes,
            &self.col_offsets,
        );
        let (py0, py1) = trim(
            Self::tile_range(c.y - r, c.y + r, inv_lo, inv_hi, self.tiles_per_slope[1], gy, true),
            &self.row_planes,
            &self.row_offsets,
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
            // With several slices, the cross-section in this slab can cover fewer tiles.
            let (x0, x1, y0, y1) = if z0 == z1 {
                (px0, px1, py0, py1)
            } else {
                let (inv_lo, inv_hi) = Self::inv::<ORTHO>(lo, hi);
                let (x0, x1) = Self::tile_range(c.x - rs, c.x + rs, inv_lo, inv_hi, self.tiles_per_slope[0], gx, false);
                let (y0, y1) = Self::tile_range(c.y - rs, c.y + rs, inv_lo, inv_hi, self.tiles_per_slope[1], gy, true);
                (x0.max(px0), x1.min(px1), y0.max(py0), y1.min(py1))
            };
            if x0 > x1 || y0 > y1 {
                continue;
            }
            for y in y0..=y1 {
                let row = self.index(0, y, z);
                for x in x0..=x1 {
                    let i = row + x as usize;
                    let (lo, hi) = self.aabbs[i];
                    if c.clamp(lo, hi).distance_squared(c) > r2 {
                        continue;
                    }
                    if let Some(cone) = &bound.cone {
                        let (sc, sr) = self.spheres[i];
                        if !cone_touches_sphere(cone, sc, sr) {
                            continue;
                        }
                    }
                    f(i);
                }
            }
        }
    }
}
