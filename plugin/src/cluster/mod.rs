//! The CPU side of clustered shading: view-space light bounds, frustum
//! culling, ranking under the budget N, and cluster assignment. Pure glam, no
//! wgpu, so every step is testable without a device.
//!
//! # The grid
//! The view frustum is cut into `x × y` screen tiles and `z` depth slices
//! ([`ClusterGrid`]). Slice 0 spans `[near, first_slice_depth]`; slices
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
//! # Per frame
//! 1. [`LightBound`]: a sphere for a point light; a sphere plus a cone for a
//!    spot light. The radius is the light's range, or `r_cull` from `E_min`.
//! 2. [`ClusterLayout::sphere_visible`]: sphere against the six frustum planes.
//! 3. [`rank_lights`]: when more than N survive, keep the N with the largest
//!    [`contribution_estimate`], ties broken by entity bits.
//! 4. [`assign_lights_threaded`]: for each light, slice by slice, the
//!    candidate tiles of the sphere's cross-section, each tested tightly
//!    (sphere against the cluster's AABB; for spots also the cone against the
//!    cluster's bounding sphere). Pairs are counted, prefix-summed and filled
//!    into flat arrays; batches of lights run on scoped threads.
//!
//! Steps 1 and 2 run in one pass over the lights (the `Prepare` set), so the
//! bounds of lights outside the view are never stored: with 100k lights of
//! which 7k are visible, that pass is the frame's largest cost.

use crate::gpu::GpuCluster;
use crate::settings::ClusterGrid;
use glam::{Mat3, Vec3};

/// Relative inflation of cluster bounds against rounding in the shader's lookup.
const INFLATE: f32 = 1e-4;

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
        let (sin, cos) = outer.sin_cos();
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

/// The grid fitted to one camera and viewport, with per-cluster bounds
/// precomputed. It depends only on the grid and the projection (not on the
/// camera's pose, since bounds are in view space), so a frame with an
/// unchanged projection reuses it ([`ClusterLayout::fits`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ClusterLayout {
    /// Tiles across, tiles down, depth slices (each ≥ 1).
    pub dims: [u32; 3],
    /// Near plane distance.
    pub near: f32,
    /// Far plane distance.
    pub far: f32,
    /// End of slice 0, clamped into `[near, far]`.
    pub first_slice_depth: f32,
    /// `(z − 1) / ln(far / first_slice_depth)`.
    pub slice_scale: f32,
    /// `tan(fov_x / 2)`.
    pub tan_half_x: f32,
    /// `tan(fov_y / 2)`.
    pub tan_half_y: f32,
    /// What the layout was built from: grid, fov_y, aspect.
    source: (ClusterGrid, f32, f32),
    /// Frustum side planes (outward unit normals through the origin): right, left, top, bottom.
    side_planes: [Vec3; 4],
    /// Tiles per unit of view slope, across and down: `n / (2 tan_half)`.
    tiles_per_slope: [f32; 2],
    /// Per screen column: the unit normals of its left and right boundary
    /// planes (through the eye, pointing into the column, padded like the bounds).
    col_planes: Vec<[Vec3; 2]>,
    /// Per screen row (from the top): the same for its top and bottom planes.
    row_planes: Vec<[Vec3; 2]>,
    /// Slice boundaries: `slice_edges[k]..slice_edges[k + 1]` is slice k.
    slice_edges: Vec<f32>,
    /// Per cluster: inflated view-space AABB (min, max).
    aabbs: Vec<(Vec3, Vec3)>,
    /// Per cluster: bounding sphere of the AABB (centre, radius), for the cone test.
    spheres: Vec<(Vec3, f32)>,
}

impl ClusterLayout {
    /// Fits `grid` to a perspective view with vertical field of view `fov_y`, `aspect = w / h`.
    pub fn new(grid: &ClusterGrid, fov_y: f32, aspect: f32, near: f32, far: f32) -> Self {
        let dims = [grid.x.max(1), grid.y.max(1), grid.z.max(1)];
        // A NaN split depth (a bad setting) falls back to the default one.
        let first = if grid.first_slice_depth.is_nan() {
            ClusterGrid::default().first_slice_depth
        } else {
            grid.first_slice_depth
        };
        let first = first.clamp(near, far);
        let slice_scale = if dims[2] > 1 && far > first {
            (dims[2] - 1) as f32 / (far / first).ln()
        } else {
            0.0
        };
        let tan_half_y = (fov_y * 0.5).tan();
        let tan_half_x = tan_half_y * aspect;
        let plane = |n: Vec3| n.normalize();
        let z = dims[2];
        let slice_edges: Vec<f32> = (0..=z)
            .map(|i| match i {
                0 => near,
                _ if i == z => far,
                _ if z == 1 => far,
                _ => first * ((i - 1) as f32 / slice_scale).exp(),
            })
            .collect();
        let mut layout = Self {
            dims,
            near,
            far,
            first_slice_depth: first,
            slice_scale,
            tan_half_x,
            tan_half_y,
            source: (*grid, fov_y, aspect),
            side_planes: [
                plane(Vec3::new(1.0, 0.0, tan_half_x)),
                plane(Vec3::new(-1.0, 0.0, tan_half_x)),
                plane(Vec3::new(0.0, 1.0, tan_half_y)),
                plane(Vec3::new(0.0, -1.0, tan_half_y)),
            ],
            tiles_per_slope: [dims[0] as f32 * 0.5 / tan_half_x, dims[1] as f32 * 0.5 / tan_half_y],
            col_planes: (0..dims[0])
                .map(|i| {
                    let slope = |k: u32| (-1.0 + 2.0 * k as f32 / dims[0] as f32) * tan_half_x;
                    let (l, r) = (slope(i) - INFLATE * tan_half_x, slope(i + 1) + INFLATE * tan_half_x);
                    [Vec3::new(1.0, 0.0, l).normalize(), Vec3::new(-1.0, 0.0, -r).normalize()]
                })
                .collect(),
            row_planes: (0..dims[1])
                .map(|j| {
                    let slope = |k: u32| (1.0 - 2.0 * k as f32 / dims[1] as f32) * tan_half_y;
                    let (t, b) = (slope(j) + INFLATE * tan_half_y, slope(j + 1) - INFLATE * tan_half_y);
                    [Vec3::new(0.0, -1.0, -t).normalize(), Vec3::new(0.0, 1.0, b).normalize()]
                })
                .collect(),
            slice_edges,
            aabbs: Vec::new(),
            spheres: Vec::new(),
        };
        let n = layout.cluster_count();
        layout.aabbs.reserve_exact(n);
        for zi in 0..z {
            for yi in 0..dims[1] {
                for xi in 0..dims[0] {
                    layout.aabbs.push(layout.compute_aabb(xi, yi, zi));
                }
            }
        }
        layout.spheres = layout
            .aabbs
            .iter()
            .map(|&(lo, hi)| ((lo + hi) * 0.5, (hi - lo).length() * 0.5))
            .collect();
        layout
    }

    /// Whether this layout was built for exactly these parameters.
    pub fn fits(&self, grid: &ClusterGrid, fov_y: f32, aspect: f32, near: f32, far: f32) -> bool {
        self.source == (*grid, fov_y, aspect) && self.near == near && self.far == far
    }

    /// Number of clusters.
    pub fn cluster_count(&self) -> usize {
        self.dims.iter().map(|&d| d as usize).product()
    }

    /// Flat index of cluster `(x, y, z)`, as the shader computes it.
    pub fn index(&self, x: u32, y: u32, z: u32) -> usize {
        ((z * self.dims[1] + y) * self.dims[0] + x) as usize
    }

    /// The slice holding `depth`, by binary search over the slice edges
    /// (no logarithm; used for candidate ranges, which are inflated anyway).
    fn slice_search(&self, depth: f32) -> u32 {
        let k = self.slice_edges[1..self.dims[2] as usize].partition_point(|&e| e <= depth);
        k as u32
    }

    /// The depth slice of a view depth (mirrors the shader).
    pub fn slice_of(&self, depth: f32) -> u32 {
        if depth < self.first_slice_depth || self.dims[2] == 1 {
            return 0;
        }
        let k = 1.0 + ((depth / self.first_slice_depth).ln() * self.slice_scale).floor();
        (k.max(0.0) as u32).min(self.dims[2] - 1)
    }

    /// Near and far view depth of slice `k`.
    pub fn slice_depths(&self, k: u32) -> (f32, f32) {
        (self.slice_edges[k as usize], self.slice_edges[k as usize + 1])
    }

    fn compute_aabb(&self, x: u32, y: u32, z: u32) -> (Vec3, Vec3) {
        let (zn, zf) = self.slice_depths(z);
        let (zn, zf) = (zn * (1.0 - INFLATE), zf * (1.0 + INFLATE));
        let [gx, gy, _] = self.dims;
        let sx0 = (-1.0 + 2.0 * x as f32 / gx as f32) * self.tan_half_x;
        let sx1 = (-1.0 + 2.0 * (x + 1) as f32 / gx as f32) * self.tan_half_x;
        // Row 0 is the top of the screen.
        let sy1 = (1.0 - 2.0 * y as f32 / gy as f32) * self.tan_half_y;
        let sy0 = (1.0 - 2.0 * (y + 1) as f32 / gy as f32) * self.tan_half_y;
        let pad_x = INFLATE * self.tan_half_x;
        let pad_y = INFLATE * self.tan_half_y;
        let (sx0, sx1, sy0, sy1) = (sx0 - pad_x, sx1 + pad_x, sy0 - pad_y, sy1 + pad_y);
        let lo = |s: f32| if s < 0.0 { s * zf } else { s * zn };
        let hi = |s: f32| if s > 0.0 { s * zf } else { s * zn };
        (Vec3::new(lo(sx0), lo(sy0), -zf), Vec3::new(hi(sx1), hi(sy1), -zn))
    }

    /// The view-space AABB of cluster `(x, y, z)`, inflated for rounding.
    pub fn cluster_aabb(&self, x: u32, y: u32, z: u32) -> (Vec3, Vec3) {
        self.aabbs[self.index(x, y, z)]
    }

    /// Whether a sphere touches the view frustum (conservative: exact for the
    /// near, far and side planes taken one at a time).
    pub fn sphere_visible(&self, center: Vec3, radius: f32) -> bool {
        let depth = -center.z;
        if depth + radius < self.near || depth - radius > self.far {
            return false;
        }
        self.side_planes.iter().all(|n| n.dot(center) <= radius)
    }

    /// Inclusive range of tiles along one axis covered by view-space extent
    /// `[lo, hi]` over depths with reciprocals `inv_d0 ≥ inv_d1 > 0`, where
    /// `tiles_per_slope = n / (2 tan_half)` and the axis has `n` tiles.
    fn tile_range(lo: f32, hi: f32, inv_d0: f32, inv_d1: f32, tiles_per_slope: f32, n: u32, flip: bool) -> (u32, u32) {
        let s_lo = lo * if lo < 0.0 { inv_d0 } else { inv_d1 };
        let s_hi = hi * if hi > 0.0 { inv_d0 } else { inv_d1 };
        // Padded like the cluster bounds (2·INFLATE of the half-slope), so rounding cannot drop an edge tile.
        let half = 0.5 * n as f32;
        let pad = INFLATE * n as f32;
        // `as i32` truncates instead of flooring; after clamping to [0, n − 1] the result is the same
        // (and avoids a libm call on baseline x86-64). Clamping to [−1, n] first changes nothing after
        // that, and keeps a huge bound's `last − b` from overflowing.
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

    /// Calls `f(cluster_index)` for every cluster the bound touches, in ascending cluster order.
    ///
    /// Slice by slice, the sphere is cut to the slab of that slice; the slab
    /// piece's screen extent gives the candidate tiles, and each candidate is
    /// tested against the cluster's AABB (and, for spots, the cone against the
    /// cluster's bounding sphere).
    pub fn for_each_cluster(&self, bound: &LightBound, mut f: impl FnMut(usize)) {
        let (c, r) = (bound.center, bound.radius);
        let depth = -c.z;
        let d_lo = (depth - r).max(self.near);
        let d_hi = (depth + r).min(self.far);
        if d_lo > d_hi {
            return;
        }
        let (z0, z1) = (
            self.slice_search(d_lo * (1.0 - INFLATE)),
            self.slice_search(d_hi * (1.0 + INFLATE)),
        );
        let r2 = r * r;
        // Columns and rows the sphere can touch, exactly against their boundary planes:
        // the slope range of the whole sphere, then trimmed at both ends.
        let [gx, gy, _] = self.dims;
        let (inv_lo, inv_hi) = (1.0 / d_lo, 1.0 / d_hi);
        let touches = |planes: &[Vec3; 2]| planes[0].dot(c) >= -r && planes[1].dot(c) >= -r;
        let trim = |(mut a, mut b): (u32, u32), planes: &[[Vec3; 2]]| {
            while a <= b && !touches(&planes[a as usize]) {
                a += 1;
            }
            while b > a && !touches(&planes[b as usize]) {
                b -= 1;
            }
            (a, b)
        };
        let (px0, px1) = trim(
            Self::tile_range(c.x - r, c.x + r, inv_lo, inv_hi, self.tiles_per_slope[0], gx, false),
            &self.col_planes,
        );
        let (py0, py1) = trim(
            Self::tile_range(c.y - r, c.y + r, inv_lo, inv_hi, self.tiles_per_slope[1], gy, true),
            &self.row_planes,
        );
        if px0 > px1 || py0 > py1 {
            return;
        }
        for z in z0..=z1 {
            let (zn, zf) = self.slice_depths(z);
            let (zn, zf) = (zn * (1.0 - INFLATE), zf * (1.0 + INFLATE));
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
                let (inv_lo, inv_hi) = (1.0 / lo, 1.0 / hi);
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

/// Keeps the `budget` candidates with the largest score; ties break by the
/// smaller key. `candidates` holds `(score, key, payload)`; returns how many
/// were dropped.
///
/// Under budget nothing is reordered: the candidates keep Prepare's order
/// (query order, deterministic for a given world). Over budget, the selection
/// runs on 16-byte keys and the kept N are ordered by (score descending, key
/// ascending), so the kept set and its order are the same on every run.
pub fn rank_lights<T: Copy>(candidates: &mut Vec<(f32, u64, T)>, budget: usize) -> usize {
    let dropped = candidates.len().saturating_sub(budget);
    if dropped == 0 {
        return 0;
    }
    if budget == 0 {
        candidates.clear();
        return dropped;
    }
    let order = |a: &(f32, u64, u32), b: &(f32, u64, u32)| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1));
    let mut keys: Vec<(f32, u64, u32)> = candidates
        .iter()
        .enumerate()
        .map(|(i, c)| (c.0, c.1, i as u32))
        .collect();
    keys.select_nth_unstable_by(budget - 1, order);
    keys.truncate(budget);
    keys.sort_unstable_by(order);
    let kept: Vec<(f32, u64, T)> = keys.iter().map(|&(_, _, i)| candidates[i as usize]).collect();
    *candidates = kept;
    dropped
}

/// Flat per-cluster light lists.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ClusterLists {
    /// `(offset, count)` into `indices`, one per cluster.
    pub ranges: Vec<GpuCluster>,
    /// Light indices, cluster by cluster.
    pub indices: Vec<u32>,
}

impl ClusterLists {
    /// The lights listed by one cluster.
    pub fn lights(&self, cluster: usize) -> &[u32] {
        let r = self.ranges[cluster];
        &self.indices[r.offset as usize..(r.offset + r.count) as usize]
    }

    /// Largest list.
    pub fn max_count(&self) -> usize {
        self.ranges.iter().map(|r| r.count as usize).max().unwrap_or(0)
    }
}

/// Below this many lights per thread, assignment stays on one thread
/// (spawning a scoped thread costs more than it saves).
pub const MIN_LIGHTS_PER_THREAD: usize = 2048;

/// Builds the cluster lists for `bounds` on one thread. Light `i` is written
/// as `index_base + i`. See [`assign_lights_threaded`].
pub fn assign_lights(layout: &ClusterLayout, bounds: &[LightBound], index_base: u32, out: &mut ClusterLists) {
    assign_lights_threaded(layout, bounds, index_base, 1, &mut Vec::new(), out);
}

/// Builds the cluster lists for `bounds` with up to `threads` scoped threads
/// (crossbeam), each taking a contiguous batch of lights and emitting
/// `(cluster, light)` pairs in light order. A count pass over all batches, a
/// prefix sum, then a fill pass in batch order: within every cluster the
/// lights are ascending, so the result is identical for every thread count.
/// `scratch` holds the per-thread pair buffers between frames.
pub fn assign_lights_threaded(
    layout: &ClusterLayout,
    bounds: &[LightBound],
    index_base: u32,
    threads: usize,
    scratch: &mut Vec<Vec<(u32, u32)>>,
    out: &mut ClusterLists,
) {
    let threads = threads
        .clamp(1, 64)
        .min(bounds.len().div_ceil(MIN_LIGHTS_PER_THREAD).max(1));
    scratch.resize_with(threads, Vec::new);
    let chunk = bounds.len().div_ceil(threads).max(1);
    let generate = |t: usize, pairs: &mut Vec<(u32, u32)>| {
        pairs.clear();
        let start = (t * chunk).min(bounds.len());
        let end = (start + chunk).min(bounds.len());
        for (j, b) in bounds[start..end].iter().enumerate() {
            let light = index_base + (start + j) as u32;
            layout.for_each_cluster(b, |c| pairs.push((c as u32, light)));
        }
    };
    if threads == 1 {
        generate(0, &mut scratch[0]);
    } else {
        // The calling thread takes the first batch; scoped threads take the rest.
        let (first, rest) = scratch.split_at_mut(1);
        crossbeam::thread::scope(|s| {
            for (t, pairs) in rest.iter_mut().enumerate() {
                let generate = &generate;
                s.spawn(move |_| generate(t + 1, pairs));
            }
            generate(0, &mut first[0]);
        })
        .expect("a cluster assignment thread panicked");
    }
    let n = layout.cluster_count();
    out.ranges.clear();
    out.ranges.resize(n, GpuCluster::default());
    for &(c, _) in scratch.iter().flatten() {
        out.ranges[c as usize].count += 1;
    }
    let mut offset = 0;
    for r in &mut out.ranges {
        r.offset = offset;
        offset += r.count;
    }
    out.indices.clear();
    out.indices.resize(offset as usize, 0);
    // Reuse `count` as the fill cursor, then restore it.
    for r in &mut out.ranges {
        r.count = 0;
    }
    for &(c, light) in scratch.iter().flatten() {
        let r = &mut out.ranges[c as usize];
        out.indices[(r.offset + r.count) as usize] = light;
        r.count += 1;
    }
}

/// World (camera-relative) to view space for a camera rotation.
pub fn view_rotation(camera_rotation: glam::Quat) -> Mat3 {
    Mat3::from_quat(camera_rotation.inverse())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout(grid: ClusterGrid) -> ClusterLayout {
        ClusterLayout::new(&grid, 1.0, 16.0 / 9.0, 0.1, 100.0)
    }

    #[test]
    fn slices_partition_the_depth_range() {
        let l = layout(ClusterGrid {
            x: 16,
            y: 9,
            z: 24,
            first_slice_depth: 5.0,
        });
        assert_eq!(l.slice_of(0.1), 0);
        assert_eq!(l.slice_of(4.999), 0);
        assert_eq!(l.slice_of(5.0), 1);
        assert_eq!(l.slice_of(100.0), 23);
        for k in 0..24 {
            let (a, b) = l.slice_depths(k);
            assert!(a < b);
            let mid = (a * b).sqrt();
            assert_eq!(l.slice_of(mid), k, "slice {k} [{a}, {b}]");
            assert_eq!(l.slice_search(mid), k);
            assert_eq!(l.slice_search(a * (1.0 + 1e-5)), k);
            if k + 1 < 24 {
                assert!((l.slice_depths(k + 1).0 - b).abs() <= 1e-4 * b);
            }
        }
        let tiny = ClusterLayout::new(
            &ClusterGrid {
                x: 16,
                y: 9,
                z: 24,
                first_slice_depth: 5.0,
            },
            1.0,
            1.0,
            1e-3,
            1e5,
        );
        assert_eq!(tiny.slice_of(1e-3), 0);
        assert_eq!(tiny.slice_of(1e5), 23);
    }

    #[test]
    fn rank_is_top_n_with_entity_ties() {
        let mut c: Vec<(f32, u64, ())> = vec![(1.0, 5, ()), (3.0, 9, ()), (3.0, 2, ()), (0.5, 1, ()), (2.0, 7, ())];
        let dropped = rank_lights(&mut c, 3);
        assert_eq!(dropped, 2);
        assert_eq!(c.iter().map(|x| x.1).collect::<Vec<_>>(), vec![2, 9, 7]);
        let mut none: Vec<(f32, u64, ())> = vec![(1.0, 1, ())];
        assert_eq!(rank_lights(&mut none, 0), 1);
        assert!(none.is_empty());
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
