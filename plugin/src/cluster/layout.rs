//! [`ClusterLayout`]: the cluster grid fitted to one projection, with every
//! cluster's view-space bounds and the boundary planes of every tile column
//! and row precomputed, and the per-light walk over the clusters a bound
//! touches (`layout/walk.rs`). Perspective tiles are pyramids through the eye with exponential
//! slices; orthographic tiles are boxes with linear slices (see the parent
//! module's docs).

use crate::settings::ClusterGrid;
use crate::transform::Camera;
use glam::{BVec4A, Vec3, Vec4};

/// Relative inflation of cluster bounds against rounding in the shader's lookup.
const INFLATE: f32 = 1e-4;

mod walk;

pub use walk::ConeGrowth;

/// The view frustum's near, far and side planes, copied out of a
/// [`ClusterLayout`] ([`ClusterLayout::frustum_test`]).
#[derive(Clone, Copy, Debug)]
pub struct FrustumTest {
    near: f32,
    far: f32,
    /// The side planes' normals are `(a, 0, b)`, `(−a, 0, b)`, `(0, c, d)`
    /// and `(0, −c, d)` (`ClusterLayout::side_planes`): `[a, b, c, d]`.
    normals: [f32; 4],
    offsets: [f32; 4],
}

impl FrustumTest {
    /// [`ClusterLayout::sphere_visible`]: the sphere is not wholly beyond
    /// the near or far plane, nor beyond any side plane. Without branches;
    /// [`Self::spheres_visible`] is the same test on four spheres at once.
    ///
    /// The side planes' dot products share their products (`a·x` and `b·z`
    /// for the two column planes, `c·y` and `d·z` for the two row planes)
    /// and leave out the zero terms: against the full dot products this
    /// changes no comparison (at most the sign of a zero).
    #[inline(always)]
    pub fn sphere_visible(&self, center: Vec3, radius: f32) -> bool {
        let depth = -center.z;
        let [a, b, c, d] = self.normals;
        let [o0, o1, o2, o3] = self.offsets;
        let (ax, bz, cy, dz) = (a * center.x, b * center.z, c * center.y, d * center.z);
        !((depth + radius < self.near) | (depth - radius > self.far))
            & (ax + bz + o0 <= radius)
            & (bz - ax + o1 <= radius)
            & (cy + dz + o2 <= radius)
            & (dz - cy + o3 <= radius)
    }

    /// [`Self::sphere_visible`] for four spheres at once, lane by lane: the
    /// same operations in the same order, so each lane's answer is the
    /// scalar test's (a NaN coordinate or radius fails a comparison, and
    /// the sphere is not visible, in both).
    #[inline(always)]
    pub fn spheres_visible(&self, x: Vec4, y: Vec4, z: Vec4, radius: Vec4) -> BVec4A {
        let depth = -z;
        let [a, b, c, d] = self.normals.map(Vec4::splat);
        let [o0, o1, o2, o3] = self.offsets.map(Vec4::splat);
        let (ax, bz, cy, dz) = (a * x, b * z, c * y, d * z);
        !((depth + radius).cmplt(Vec4::splat(self.near)) | (depth - radius).cmpgt(Vec4::splat(self.far)))
            & (ax + bz + o0).cmple(radius)
            & (bz - ax + o1).cmple(radius)
            & (cy + dz + o2).cmple(radius)
            & (dz - cy + o3).cmple(radius)
    }
}

/// How many of a sorted list of edges lie at or below a depth, in one table
/// load and one comparison instead of a binary search's chain of loads.
///
/// The buckets are the depths sharing their float's sign, exponent and top
/// `bits` mantissa bits (for positive depths the bits order like the
/// values), clamped to the buckets from the first edge's to the last's. The
/// table is built only with `bits` large enough that no bucket holds two
/// edges; each bucket then stores how many edges lie below it and the one
/// edge inside it (or +∞), so the count is `below + (edge ≤ depth)`.
/// A depth under the first bucket counts 0 (no edge lies below its bucket,
/// and the first edge is above it); one over the last bucket counts every
/// edge. Negative depths (an orthographic pad below 0) have negative bits as
/// `i32` and clamp to the first bucket.
#[derive(Clone, Debug, PartialEq)]
struct SliceTable {
    shift: u32,
    first: i32,
    buckets: Vec<(u32, f32)>,
}

impl SliceTable {
    /// The most buckets a table may have; past it, the binary search is kept.
    const MAX_BUCKETS: usize = 4096;

    /// The table for `edges` (sorted ascending, positive), or `None` where
    /// there are no edges, two are equal or too close for any table, or an
    /// edge is not a positive finite number.
    fn new(edges: &[f32]) -> Option<Self> {
        if edges.is_empty() || !edges.iter().all(|e| e.is_finite() && *e > 0.0) {
            return None;
        }
        (0..=23).find_map(|bits| {
            let shift = 23 - bits;
            let bucket = |e: f32| (e.to_bits() as i32) >> shift;
            let (first, last) = (bucket(edges[0]), bucket(*edges.last()?));
            let len = (last - first) as usize + 1;
            if len > Self::MAX_BUCKETS {
                return Some(None);
            }
            if edges.windows(2).any(|w| bucket(w[0]) >= bucket(w[1])) {
                return None;
            }
            let mut buckets = vec![(0, f32::INFINITY); len];
            let mut below = 0;
            let mut next = edges.iter().peekable();
            for (b, slot) in buckets.iter_mut().enumerate() {
                slot.0 = below;
                if let Some(&&e) = next.peek()
                    && bucket(e) - first == b as i32
                {
                    slot.1 = e;
                    below += 1;
                    next.next();
                }
            }
            Some(Some(Self { shift, first, buckets }))
        })?
    }

    /// How many edges are `≤ depth`.
    #[inline(always)]
    fn count_at_or_below(&self, depth: f32) -> u32 {
        let b = ((depth.to_bits() as i32) >> self.shift) - self.first;
        let (below, edge) = self.buckets[(b.max(0) as usize).min(self.buckets.len() - 1)];
        below + u32::from(edge <= depth)
    }
}

/// One screen axis of `n` tiles, as the walk turns a bound's view slopes
/// into a tile range: the numbers it would otherwise compute from `n` for
/// every bound.
#[derive(Clone, Copy, Debug, PartialEq)]
struct TileAxis {
    /// Tiles per unit of view slope (perspective) or of view-space extent
    /// (orthographic): `n / (2 tan_half)`.
    per_slope: f32,
    /// `n / 2`, the tile coordinate of the axis's centre.
    half: f32,
    /// An edge's padding in tiles, `INFLATE · n`.
    pad: f32,
    /// The last tile, `n − 1`.
    last: u32,
    /// The last tile as a float.
    last_f: f32,
}

impl TileAxis {
    /// An axis of `n ≥ 1` tiles, `per_slope` of them per unit of slope.
    fn new(per_slope: f32, n: u32) -> Self {
        Self {
            per_slope,
            half: 0.5 * n as f32,
            pad: INFLATE * n as f32,
            last: n - 1,
            last_f: (n - 1) as f32,
        }
    }
}

/// The grid fitted to one camera and viewport, with per-cluster bounds
/// precomputed. It depends only on the grid and the projection (not on the
/// camera's pose, since bounds are in view space), so a frame with an
/// unchanged projection reuses it ([`ClusterLayout::fits_camera`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ClusterLayout {
    /// Tiles across, tiles down, depth slices (each ≥ 1).
    pub dims: [u32; 3],
    /// Near plane distance.
    pub near: f32,
    /// Far plane distance.
    pub far: f32,
    /// An orthographic view: tiles are boxes and slices are linear in depth.
    pub orthographic: bool,
    /// Perspective: end of slice 0, clamped into `[near, far]`.
    /// Orthographic: `near` (where the linear slices start).
    pub first_slice_depth: f32,
    /// Perspective: `(z − 1) / ln(far / first_slice_depth)`.
    /// Orthographic: `z / (far − near)`, slices per unit of depth.
    pub slice_scale: f32,
    /// Perspective: `tan(fov_x / 2)`. Orthographic: the view box's half-width.
    pub tan_half_x: f32,
    /// Perspective: `tan(fov_y / 2)`. Orthographic: the view box's half-height.
    pub tan_half_y: f32,
    /// What the layout was built from: grid, fov_y or half-height, aspect, orthographic.
    source: (ClusterGrid, f32, f32, bool),
    /// Frustum side planes, outward unit normals `n`: right, left, top,
    /// bottom. A point `c` is outside when `n·c + w > 0`, with the offset `w`
    /// from `side_offsets` (0 for a perspective view, whose planes pass
    /// through the eye: one branch-free test serves both projections).
    side_planes: [Vec3; 4],
    /// The side planes' offsets `w`.
    side_offsets: [f32; 4],
    /// The tiles across and down, as the walk finds a bound's tile range.
    tile_axes: [TileAxis; 2],
    /// Per screen column: the unit normals of its left and right boundary
    /// planes (pointing into the column, padded like the bounds).
    col_planes: Vec<[Vec3; 2]>,
    /// Per screen row (from the top): the same for its top and bottom planes.
    row_planes: Vec<[Vec3; 2]>,
    /// The column planes' offsets (orthographic; 0 in perspective).
    col_offsets: Vec<[f32; 2]>,
    /// The row planes' offsets.
    row_offsets: Vec<[f32; 2]>,
    /// Per column: its padded left and right view slopes `x / depth`
    /// (perspective; the exact cell test builds the cell's corners from them).
    col_slopes: Vec<[f32; 2]>,
    /// Per row (from the top): its padded bottom and top view slopes `y / depth`.
    row_slopes: Vec<[f32; 2]>,
    /// Slice boundaries: `slice_edges[k]..slice_edges[k + 1]` is slice k.
    slice_edges: Vec<f32>,
    /// The slice search as a table over the depth's float bits, where the
    /// interior edges allow one (see [`SliceTable`]).
    slice_table: Option<SliceTable>,
    /// Orthographic: absolute padding of slice depths (perspective pads relatively).
    depth_pad: f32,
    /// Per slice and column (`z · columns + x`): the column's extent over
    /// the slice's padded slab, the x range of every box in that column and
    /// slice (`slab_extent`), which the walk reads instead of rebuilding.
    slab_cols: Vec<[f32; 2]>,
    /// Per slice and row (`z · rows + y`, rows from the top): the same in y.
    slab_rows: Vec<[f32; 2]>,
    /// Per cluster: inflated view-space AABB (min, max).
    aabbs: Vec<(Vec3, Vec3)>,
    /// Per cluster: bounding sphere of the AABB (centre, radius), for the cone test.
    spheres: Vec<(Vec3, f32)>,
}

impl ClusterLayout {
    /// Fits `grid` to a perspective view with vertical field of view `fov_y`, `aspect = w / h`.
    pub fn new(grid: &ClusterGrid, fov_y: f32, aspect: f32, near: f32, far: f32) -> Self {
        Self::build(grid, false, (fov_y * 0.5).tan(), aspect, near, far, fov_y)
    }

    /// Fits `grid` to an orthographic view `2 · half_height` tall and
    /// `2 · half_height · aspect` wide, from `near` (≥ 0) to `far`. Slices are
    /// linear in depth; `grid.first_slice_depth` is not used.
    pub fn orthographic(grid: &ClusterGrid, half_height: f32, aspect: f32, near: f32, far: f32) -> Self {
        Self::build(grid, true, half_height, aspect, near, far, half_height)
    }

    /// Fits `grid` to a camera's projection.
    pub fn for_camera(grid: &ClusterGrid, cam: &Camera, aspect: f32) -> Self {
        match cam.ortho_half_height {
            Some(h) => Self::orthographic(grid, h, aspect, cam.near, cam.far),
            None => Self::new(grid, cam.fov_y, aspect, cam.near, cam.far),
        }
    }

    /// `half_y`: `tan(fov_y / 2)` or the half-height; `param`: what `fits` compares (fov_y or the half-height).
    fn build(grid: &ClusterGrid, ortho: bool, half_y: f32, aspect: f32, near: f32, far: f32, param: f32) -> Self {
        let dims = [grid.x.max(1), grid.y.max(1), grid.z.max(1)];
        let z = dims[2];
        let (first, slice_scale) = Self::slicing(grid, ortho, z, near, far);
        let tan_half_y = half_y;
        let tan_half_x = half_y * aspect;
        let slice_edges = Self::slice_edges(ortho, z, near, far, first, slice_scale);
        let sides = Self::side_planes(ortho, tan_half_x, tan_half_y);
        let (cols, rows) = Self::tile_planes(ortho, dims, tan_half_x, tan_half_y);
        let mut layout = Self {
            dims,
            near,
            far,
            orthographic: ortho,
            first_slice_depth: first,
            slice_scale,
            tan_half_x,
            tan_half_y,
            source: (*grid, param, aspect, ortho),
            side_planes: sides.map(|p| p.0),
            side_offsets: sides.map(|p| p.1),
            tile_axes: [
                TileAxis::new(dims[0] as f32 * 0.5 / tan_half_x, dims[0]),
                TileAxis::new(dims[1] as f32 * 0.5 / tan_half_y, dims[1]),
            ],
            col_planes: cols.iter().map(|p| [p[0].0, p[1].0]).collect(),
            col_offsets: cols.iter().map(|p| [p[0].1, p[1].1]).collect(),
            row_planes: rows.iter().map(|p| [p[0].0, p[1].0]).collect(),
            row_offsets: rows.iter().map(|p| [p[0].1, p[1].1]).collect(),
            col_slopes: (0..dims[0])
                .map(|i| Self::tile_slopes(dims[0], tan_half_x, i, false))
                .collect(),
            row_slopes: (0..dims[1])
                .map(|j| Self::tile_slopes(dims[1], tan_half_y, j, true))
                .collect(),
            slice_table: SliceTable::new(&slice_edges[1..z as usize]),
            slice_edges,
            // The shader's view depth `dot(P, forward)` rounds relative to |P|, which
            // inside the box is at most far + half-width + half-height.
            depth_pad: if ortho {
                INFLATE * (far.abs() + tan_half_x + tan_half_y)
            } else {
                0.0
            },
            slab_cols: Vec::new(),
            slab_rows: Vec::new(),
            aabbs: Vec::new(),
            spheres: Vec::new(),
        };
        layout.compute_bounds();
        layout
    }

    /// Where the slices start and how many there are per unit of depth
    /// (`first_slice_depth`, `slice_scale`): linear from `near` for an
    /// orthographic view; else exponential from the grid's first slice depth,
    /// clamped into `[near, far]`.
    fn slicing(grid: &ClusterGrid, ortho: bool, z: u32, near: f32, far: f32) -> (f32, f32) {
        if ortho {
            return (near, if far > near { z as f32 / (far - near) } else { 0.0 });
        }
        // A NaN split depth (a bad setting) falls back to the default one.
        let first = if grid.first_slice_depth.is_nan() {
            ClusterGrid::default().first_slice_depth
        } else {
            grid.first_slice_depth
        };
        let first = first.clamp(near, far);
        let scale = if z > 1 && far > first {
            (z - 1) as f32 / (far / first).ln()
        } else {
            0.0
        };
        (first, scale)
    }

    /// The `z + 1` slice boundaries from `near` to `far`.
    fn slice_edges(ortho: bool, z: u32, near: f32, far: f32, first: f32, slice_scale: f32) -> Vec<f32> {
        (0..=z)
            .map(|i| match i {
                0 => near,
                _ if i == z => far,
                _ if ortho => near + (far - near) * (i as f32 / z as f32),
                // No room for exponential slices (the first slice depth clamped to `far`):
                // slice 0 is the whole range and the others are empty.
                _ if z == 1 || slice_scale == 0.0 => far,
                _ => first * ((i - 1) as f32 / slice_scale).exp(),
            })
            .collect()
    }

    /// Fills the per-slice column and row extents, then from them the
    /// per-cluster AABBs and their bounding spheres, in cluster order.
    fn compute_bounds(&mut self) {
        let [gx, gy, gz] = self.dims;
        let extent = if self.orthographic {
            Self::slab_extent::<true>
        } else {
            Self::slab_extent::<false>
        };
        let slabs: Vec<(f32, f32)> = (0..gz)
            .map(|z| {
                let (zn, zf) = self.slice_depths(z);
                self.pad_depths(zn, zf)
            })
            .collect();
        let per_slice = |slopes: &[[f32; 2]]| -> Vec<[f32; 2]> {
            slabs
                .iter()
                .flat_map(|&(zn, zf)| slopes.iter().map(move |&s| extent(s, zn, zf).into()))
                .collect()
        };
        self.slab_cols = per_slice(&self.col_slopes);
        self.slab_rows = per_slice(&self.row_slopes);
        self.aabbs.reserve_exact(self.cluster_count());
        for zi in 0..gz {
            for yi in 0..gy {
                for xi in 0..gx {
                    self.aabbs.push(self.compute_aabb(xi, yi, zi));
                }
            }
        }
        self.spheres = self
            .aabbs
            .iter()
            .map(|&(lo, hi)| ((lo + hi) * 0.5, (hi - lo).length() * 0.5))
            .collect();
    }

    /// The boundary planes (unit normal into the tile, offset) of every tile
    /// column (left, right) and row (top, bottom), padded like the bounds.
    #[allow(clippy::type_complexity)]
    fn tile_planes(
        ortho: bool,
        dims: [u32; 3],
        tan_half_x: f32,
        tan_half_y: f32,
    ) -> (Vec<[(Vec3, f32); 2]>, Vec<[(Vec3, f32); 2]>) {
        let cols = (0..dims[0])
            .map(|i| {
                let [l, r] = Self::tile_slopes(dims[0], tan_half_x, i, false);
                if ortho {
                    [(Vec3::X, -l), (Vec3::NEG_X, r)]
                } else {
                    [
                        (Vec3::new(1.0, 0.0, l).normalize(), 0.0),
                        (Vec3::new(-1.0, 0.0, -r).normalize(), 0.0),
                    ]
                }
            })
            .collect();
        let rows = (0..dims[1])
            .map(|j| {
                let [b, t] = Self::tile_slopes(dims[1], tan_half_y, j, true);
                if ortho {
                    [(Vec3::NEG_Y, t), (Vec3::Y, -b)]
                } else {
                    [
                        (Vec3::new(0.0, -1.0, -t).normalize(), 0.0),
                        (Vec3::new(0.0, 1.0, b).normalize(), 0.0),
                    ]
                }
            })
            .collect();
        (cols, rows)
    }

    /// The padded low and high slope (or, orthographic, extent) of tile `i`
    /// of `n` across `[-tan_half, tan_half]`; `down`: tile 0 is the top (rows).
    fn tile_slopes(n: u32, tan_half: f32, i: u32, down: bool) -> [f32; 2] {
        let pad = INFLATE * tan_half;
        if down {
            let slope = |k: u32| (1.0 - 2.0 * k as f32 / n as f32) * tan_half;
            [slope(i + 1) - pad, slope(i) + pad]
        } else {
            let slope = |k: u32| (-1.0 + 2.0 * k as f32 / n as f32) * tan_half;
            [slope(i) - pad, slope(i + 1) + pad]
        }
    }

    fn side_planes(ortho: bool, tan_half_x: f32, tan_half_y: f32) -> [(Vec3, f32); 4] {
        if ortho {
            [
                (Vec3::X, -tan_half_x),
                (Vec3::NEG_X, -tan_half_x),
                (Vec3::Y, -tan_half_y),
                (Vec3::NEG_Y, -tan_half_y),
            ]
        } else {
            let plane = |n: Vec3| (n.normalize(), 0.0);
            [
                plane(Vec3::new(1.0, 0.0, tan_half_x)),
                plane(Vec3::new(-1.0, 0.0, tan_half_x)),
                plane(Vec3::new(0.0, 1.0, tan_half_y)),
                plane(Vec3::new(0.0, -1.0, tan_half_y)),
            ]
        }
    }

    /// Whether this layout was built for exactly this perspective view.
    pub fn fits(&self, grid: &ClusterGrid, fov_y: f32, aspect: f32, near: f32, far: f32) -> bool {
        self.source == (*grid, fov_y, aspect, false) && self.near == near && self.far == far
    }

    /// Whether `other` was built from the same grid and projection, so holds
    /// the same clusters (cheaper than comparing the cluster bounds).
    pub fn same_projection(&self, other: &ClusterLayout) -> bool {
        self.source == other.source && self.near == other.near && self.far == other.far
    }

    /// Whether this layout was built for exactly this camera's projection.
    pub fn fits_camera(&self, grid: &ClusterGrid, cam: &Camera, aspect: f32) -> bool {
        let param = cam.ortho_half_height.unwrap_or(cam.fov_y);
        self.source == (*grid, param, aspect, cam.is_orthographic()) && self.near == cam.near && self.far == cam.far
    }

    /// Number of clusters.
    pub fn cluster_count(&self) -> usize {
        self.dims.iter().map(|&d| d as usize).product()
    }

    /// The column `(x, y)` of pixel `(px, py)` (its centre) on a `width × height`
    /// target (mirrors the shader's `cluster_column`).
    pub fn column_of_pixel(&self, px: u32, py: u32, width: u32, height: u32) -> (u32, u32) {
        let [gx, gy, _] = self.dims;
        let x = (((px as f32 + 0.5) / width as f32 * gx as f32) as u32).min(gx - 1);
        let y = (((py as f32 + 0.5) / height as f32 * gy as f32) as u32).min(gy - 1);
        (x, y)
    }

    /// Flat index of cluster `(x, y, z)`, as the shader computes it.
    pub fn index(&self, x: u32, y: u32, z: u32) -> usize {
        ((z * self.dims[1] + y) * self.dims[0] + x) as usize
    }

    /// The slice holding `depth`: the number of interior slice edges at or
    /// below it (no logarithm; used for candidate ranges, which are inflated
    /// anyway). By the table where there is one, else by binary search.
    #[inline(always)]
    fn slice_search(&self, depth: f32) -> u32 {
        match &self.slice_table {
            Some(t) => t.count_at_or_below(depth),
            None => self.slice_edges[1..self.dims[2] as usize].partition_point(|&e| e <= depth) as u32,
        }
    }

    /// The depth slice of a view depth (mirrors the shader's `cluster_index`).
    pub fn slice_of(&self, depth: f32) -> u32 {
        if self.orthographic {
            let k = ((depth - self.first_slice_depth) * self.slice_scale).floor();
            return (k.max(0.0) as u32).min(self.dims[2] - 1);
        }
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

    /// A depth range widened against rounding: relatively for a perspective
    /// view, by `depth_pad` for an orthographic one (whose near plane may be 0).
    fn pad_depths(&self, zn: f32, zf: f32) -> (f32, f32) {
        if self.orthographic {
            self.pad::<true>(zn, zf)
        } else {
            self.pad::<false>(zn, zf)
        }
    }

    fn pad<const ORTHO: bool>(&self, zn: f32, zf: f32) -> (f32, f32) {
        if ORTHO {
            (zn - self.depth_pad, zf + self.depth_pad)
        } else {
            (zn * (1.0 - INFLATE), zf * (1.0 + INFLATE))
        }
    }

    /// The half-width and half-height of the view at view depth `depth`.
    pub fn half_extent_at(&self, depth: f32) -> (f32, f32) {
        if self.orthographic {
            (self.tan_half_x, self.tan_half_y)
        } else {
            (self.tan_half_x * depth, self.tan_half_y * depth)
        }
    }

    /// Cluster `(x, y, z)`'s box, from its slice's column and row extents
    /// (`slab_cols`, `slab_rows`, which must be filled) and the padded slab:
    /// the same numbers the walk puts its boxes together from.
    fn compute_aabb(&self, x: u32, y: u32, z: u32) -> (Vec3, Vec3) {
        let (zn, zf) = self.slice_depths(z);
        let (zn, zf) = self.pad_depths(zn, zf);
        let [gx, gy, _] = self.dims;
        // Row 0 is the top of the screen.
        let [x0, x1] = self.slab_cols[(z * gx + x) as usize];
        let [y0, y1] = self.slab_rows[(z * gy + y) as usize];
        (Vec3::new(x0, y0, -zf), Vec3::new(x1, y1, -zn))
    }

    /// A cluster box's extent along one axis, from its column's (or row's)
    /// padded slopes `[s0, s1]` and its padded slab `[zn, zf]`: the box of
    /// the cell over the slab. Orthographic: the slopes are the extent at
    /// every depth. The per-slice tables (`slab_cols`, `slab_rows`) are made
    /// with it, and both the stored boxes and the walk's are read from them.
    #[inline(always)]
    fn slab_extent<const ORTHO: bool>([s0, s1]: [f32; 2], zn: f32, zf: f32) -> (f32, f32) {
        if ORTHO {
            return (s0, s1);
        }
        let lo = if s0 < 0.0 { s0 * zf } else { s0 * zn };
        let hi = if s1 > 0.0 { s1 * zf } else { s1 * zn };
        (lo, hi)
    }

    /// The view-space AABB of cluster `(x, y, z)`, inflated for rounding.
    pub fn cluster_aabb(&self, x: u32, y: u32, z: u32) -> (Vec3, Vec3) {
        self.aabbs[self.index(x, y, z)]
    }

    /// Whether a sphere lies entirely inside the view frustum (a box for an
    /// orthographic view), with a margin: a light whose bound is inside can
    /// reach no point outside the view. Conservative: `false` when unsure.
    pub fn sphere_inside(&self, center: Vec3, radius: f32) -> bool {
        // Padded well past f32 rounding here and in the shader's clip-space
        // test, so a light called inside reaches no vertex the shader calls outside.
        let r = radius + 1e-3 * (1.0 + radius + center.abs().max_element());
        let depth = -center.z;
        depth - r >= self.near
            && depth + r <= self.far
            && (0..4).all(|i| self.side_planes[i].dot(center) + self.side_offsets[i] <= -r)
    }

    /// Whether a sphere touches the view frustum (a box for an orthographic
    /// view). Conservative: exact for the near, far and side planes taken one at a time.
    #[inline(always)]
    pub fn sphere_visible(&self, center: Vec3, radius: f32) -> bool {
        self.frustum_test().sphere_visible(center, radius)
    }

    /// The view frustum's planes by value, for [`FrustumTest::sphere_visible`]
    /// in a loop over many lights (a copy the loop can keep in registers).
    #[inline(always)]
    pub fn frustum_test(&self) -> FrustumTest {
        let [p, _, q, _] = self.side_planes;
        FrustumTest {
            near: self.near,
            far: self.far,
            normals: [p.x, p.z, q.y, q.z],
            offsets: self.side_offsets,
        }
    }

    /// The referee for the assignment's tightness: the exact distance, in
    /// f64, from view-space point `p` to cluster `(x, y, z)` as the shader
    /// partitions the view (no padding): 0 inside; otherwise the nearest of
    /// the face projections that land on their face and the twelve edges.
    /// For tests and benchmarks (`assign_lights` uses an f32 test of the
    /// padded cell); a light whose sphere reaches the cluster has
    /// `cell_distance(..) <= radius`.
    pub fn cell_distance(&self, x: u32, y: u32, z: u32, p: glam::DVec3) -> f64 {
        use glam::DVec3;
        let [gx, gy, _] = self.dims;
        let (thx, thy) = (self.tan_half_x as f64, self.tan_half_y as f64);
        let sx = [
            (-1.0 + 2.0 * x as f64 / gx as f64) * thx,
            (-1.0 + 2.0 * (x + 1) as f64 / gx as f64) * thx,
        ];
        let sy = [
            (1.0 - 2.0 * (y + 1) as f64 / gy as f64) * thy,
            (1.0 - 2.0 * y as f64 / gy as f64) * thy,
        ];
        let (zn, zf) = self.slice_depths(z);
        let zr = [zn as f64, zf as f64];
        // Half-spaces a·q ≥ b with unit a.
        let planes: [(DVec3, f64); 6] = if self.orthographic {
            [
                (DVec3::X, sx[0]),
                (DVec3::NEG_X, -sx[1]),
                (DVec3::Y, sy[0]),
                (DVec3::NEG_Y, -sy[1]),
                (DVec3::NEG_Z, zr[0]),
                (DVec3::Z, -zr[1]),
            ]
        } else {
            [
                (DVec3::new(1.0, 0.0, sx[0]).normalize(), 0.0),
                (DVec3::new(-1.0, 0.0, -sx[1]).normalize(), 0.0),
                (DVec3::new(0.0, 1.0, sy[0]).normalize(), 0.0),
                (DVec3::new(0.0, -1.0, -sy[1]).normalize(), 0.0),
                (DVec3::NEG_Z, zr[0]),
                (DVec3::Z, -zr[1]),
            ]
        };
        let eps = 1e-12 * (1.0 + p.length());
        let inside = |q: DVec3, skip: usize| {
            planes
                .iter()
                .enumerate()
                .all(|(i, (a, b))| i == skip || a.dot(q) - b >= -eps)
        };
        if inside(p, usize::MAX) {
            return 0.0;
        }
        let mut best = f64::INFINITY;
        for (i, (a, b)) in planes.iter().enumerate() {
            let q = p - (a.dot(p) - b) * *a;
            if inside(q, i) {
                best = best.min((p - q).length());
            }
        }
        let corner = |ix: usize, iy: usize, id: usize| {
            let d = zr[id];
            let w = if self.orthographic { 1.0 } else { d };
            DVec3::new(sx[ix] * w, sy[iy] * w, -d)
        };
        let segment = |a: DVec3, b: DVec3| {
            let ab = b - a;
            let t = ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
            (p - (a + t * ab)).length()
        };
        for ix in 0..2 {
            for iy in 0..2 {
                for id in 0..2 {
                    let c = corner(ix, iy, id);
                    if ix == 0 {
                        best = best.min(segment(c, corner(1, iy, id)));
                    }
                    if iy == 0 {
                        best = best.min(segment(c, corner(ix, 1, id)));
                    }
                    if id == 0 {
                        best = best.min(segment(c, corner(ix, iy, 1)));
                    }
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cluster::{ClusterLists, LightBound, assign_lights};

    fn layout(grid: ClusterGrid) -> ClusterLayout {
        ClusterLayout::new(&grid, 1.0, 16.0 / 9.0, 0.1, 100.0)
    }

    #[test]
    fn the_slice_tables_hold_the_stored_boxes_extents() {
        let grid = ClusterGrid {
            x: 7,
            y: 5,
            z: 11,
            first_slice_depth: 2.0,
        };
        for l in [
            layout(ClusterGrid::default()),
            ClusterLayout::new(&grid, 1.2, 1.5, 0.05, 300.0),
            ClusterLayout::orthographic(&grid, 10.0, 1.5, 0.0, 200.0),
        ] {
            let [gx, gy, gz] = l.dims;
            assert_eq!(l.slab_cols.len(), (gx * gz) as usize);
            assert_eq!(l.slab_rows.len(), (gy * gz) as usize);
            for z in 0..gz {
                for y in 0..gy {
                    for x in 0..gx {
                        let (lo, hi) = l.cluster_aabb(x, y, z);
                        assert_eq!(l.slab_cols[(z * gx + x) as usize], [lo.x, hi.x], "({x}, {y}, {z})");
                        assert_eq!(l.slab_rows[(z * gy + y) as usize], [lo.y, hi.y], "({x}, {y}, {z})");
                    }
                }
            }
        }
    }

    /// The shader's per-vertex test, in f32: inside the view in clip space.
    fn shader_inside(proj: &glam::Mat4, p: Vec3) -> bool {
        let clip = *proj * p.extend(1.0);
        let ndc = clip.truncate() / clip.w;
        clip.w > 0.0 && ndc.x.abs() <= 1.0 && ndc.y.abs() <= 1.0 && ndc.z >= 0.0 && ndc.z <= 1.0
    }

    /// A perspective (even `case`) or orthographic view of random shape,
    /// for the frustum tests.
    fn random_view(f: &mut impl FnMut() -> f32, case: usize) -> ClusterLayout {
        use crate::transform::Camera;
        let aspect = 0.3 + 3.0 * f();
        let cam = if case.is_multiple_of(2) {
            Camera::perspective(0.05 + 3.0 * f(), 0.01 + f(), 20.0 + 500.0 * f())
        } else {
            Camera::orthographic(0.5 + 40.0 * f(), 0.1 * f(), 20.0 + 500.0 * f())
        };
        ClusterLayout::for_camera(&ClusterGrid::default(), &cam, aspect)
    }

    /// A sphere in and around `l`'s view, beyond its near and far planes
    /// too, whose radius is 0, the distance to the nearest side plane, just
    /// past it, or random: the cases near each plane the frustum tests need.
    fn sphere_near_planes(l: &ClusterLayout, f: &mut impl FnMut() -> f32) -> (Vec3, f32) {
        let depth = (l.far + 2.0) * (1.2 * f() - 0.1);
        let (w, h) = l.half_extent_at(depth.abs().max(1.0));
        let c = Vec3::new((2.4 * f() - 1.2) * w, (2.4 * f() - 1.2) * h, -depth);
        let nearest = (0..4)
            .map(|i| (l.side_planes[i].dot(c) + l.side_offsets[i]).abs())
            .fold(f32::MAX, f32::min);
        (
            c,
            [0.0, nearest, nearest * (1.0 + 1e-6), 10.0 * f()][(4.0 * f()) as usize % 4],
        )
    }

    /// The side planes have the shape `FrustumTest` reads them with, and its
    /// shared products decide every sphere as the four full dot products
    /// do, for perspective and orthographic views of many shapes, spheres
    /// near each plane included.
    #[test]
    fn the_frustum_test_decides_as_the_full_plane_dot_products() {
        let mut f = crate::cluster::xorshift_unit(0x2545_f491_4f6c_dd1du64);
        let (mut seen, mut hidden) = (0, 0);
        for case in 0..200 {
            let l = random_view(&mut f, case);
            let [p0, p1, p2, p3] = l.side_planes;
            assert_eq!(
                (p1, p3),
                (Vec3::new(-p0.x, 0.0, p0.z), Vec3::new(0.0, -p2.y, p2.z)),
                "case {case}"
            );
            assert_eq!((p0.y, p2.x), (0.0, 0.0), "case {case}");
            let test = l.frustum_test();
            for _ in 0..500 {
                let (c, r) = sphere_near_planes(&l, &mut f);
                let depth = -c.z;
                let full = !((depth + r < l.near) | (depth - r > l.far))
                    && (0..4).all(|i| l.side_planes[i].dot(c) + l.side_offsets[i] <= r);
                assert_eq!(test.sphere_visible(c, r), full, "case {case}: {c} {r}");
                if full {
                    seen += 1;
                } else {
                    hidden += 1;
                }
            }
        }
        assert!(seen > 10_000 && hidden > 10_000, "{seen} visible, {hidden} not");
    }

    /// `FrustumTest::spheres_visible`'s lanes give `sphere_visible`'s
    /// answers, for spheres near each plane and for non-finite centres and
    /// radii, in perspective and orthographic views.
    #[test]
    fn four_spheres_at_once_are_decided_as_one_at_a_time() {
        let mut f = crate::cluster::xorshift_unit(0x6a09_e667_f3bc_c908u64);
        let odd = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -0.0, f32::MAX, -f32::MAX];
        let (mut seen, mut hidden, mut odd_lanes) = (0, 0, 0);
        for case in 0..100 {
            let l = random_view(&mut f, case);
            let test = l.frustum_test();
            for _ in 0..500 {
                let spheres: [(Vec3, f32); 4] = std::array::from_fn(|_| {
                    let (mut c, mut r) = sphere_near_planes(&l, &mut f);
                    if f() < 0.05 {
                        let v = odd[(f() * odd.len() as f32) as usize % odd.len()];
                        match (4.0 * f()) as usize {
                            3 => r = v,
                            i => c[i] = v,
                        }
                    }
                    (c, r)
                });
                let lanes = |k: fn(&(Vec3, f32)) -> f32| Vec4::from_array(spheres.each_ref().map(k));
                let got = test.spheres_visible(lanes(|s| s.0.x), lanes(|s| s.0.y), lanes(|s| s.0.z), lanes(|s| s.1));
                for (j, (c, r)) in spheres.iter().enumerate() {
                    let want = test.sphere_visible(*c, *r);
                    assert_eq!((got.bitmask() >> j) & 1 == 1, want, "case {case}: {c} {r}");
                    seen += usize::from(want);
                    hidden += usize::from(!want);
                    odd_lanes += usize::from(!(c.is_finite() && r.is_finite()) || *r == f32::MAX);
                }
            }
        }
        assert!(
            seen > 10_000 && hidden > 10_000 && odd_lanes > 1_000,
            "{seen} visible, {hidden} not, {odd_lanes} odd"
        );
    }

    #[test]
    fn a_sphere_called_inside_reaches_no_point_the_shader_calls_outside() {
        use crate::transform::Camera;
        let mut f = crate::cluster::xorshift_unit(0x9e37_79b9_7f4a_7c15u64);
        let (mut inside, mut outside, mut samples) = (0, 0, 0);
        for case in 0..400 {
            let aspect = 0.5 + 2.0 * f();
            let cam = if case % 2 == 0 {
                Camera::perspective(0.2 + 2.6 * f(), 0.01 + f(), 20.0 + 200.0 * f())
            } else {
                Camera::orthographic(1.0 + 30.0 * f(), 0.1 * f(), 20.0 + 200.0 * f())
            };
            let l = ClusterLayout::for_camera(&ClusterGrid::default(), &cam, aspect);
            let proj = cam.projection(aspect);
            for _ in 0..50 {
                let depth = cam.near + (cam.far - cam.near) * f();
                let half_h = cam.ortho_half_height.unwrap_or(depth * (cam.fov_y * 0.5).tan());
                let c = Vec3::new((2.0 * f() - 1.0) * half_h * aspect, (2.0 * f() - 1.0) * half_h, -depth);
                let r = 0.01 + f() * half_h * 0.5;
                if !l.sphere_inside(c, r) {
                    outside += 1;
                    continue;
                }
                inside += 1;
                assert!(l.sphere_visible(c, r), "inside implies visible");
                for k in 0..64 {
                    // Points on the sphere's surface and within it.
                    let d = Vec3::new(2.0 * f() - 1.0, 2.0 * f() - 1.0, 2.0 * f() - 1.0).normalize_or(Vec3::X);
                    let p = c + d * r * if k % 2 == 0 { 1.0 } else { f() };
                    samples += 1;
                    assert!(
                        shader_inside(&proj, p),
                        "case {case}: sphere {c} r {r} reaches {p}, outside the view"
                    );
                }
            }
        }
        assert!(
            inside > 2000 && outside > 2000,
            "both kinds are tested: {inside} inside, {outside} not"
        );
        println!("{inside} spheres inside, {outside} not, {samples} points checked");
    }

    #[test]
    fn a_first_slice_past_the_far_plane_gives_finite_ascending_edges() {
        // The first slice depth clamps to `far`: slice 0 is the whole range, the others empty.
        let grid = ClusterGrid {
            x: 16,
            y: 9,
            z: 24,
            first_slice_depth: 5.0,
        };
        let l = ClusterLayout::new(&grid, 1.0, 16.0 / 9.0, 0.5, 0.6);
        assert!(l.slice_edges.iter().all(|e| e.is_finite()), "{:?}", l.slice_edges);
        assert!(l.slice_edges.windows(2).all(|w| w[0] <= w[1]), "{:?}", l.slice_edges);
        assert_eq!(l.slice_depths(0), (0.5, 0.6));
        for d in [0.5, 0.55, 0.599] {
            assert_eq!((l.slice_of(d), l.slice_search(d)), (0, 0), "depth {d}");
        }
    }

    #[test]
    fn the_slice_table_counts_like_the_binary_search() {
        let grid = |x, z, first| ClusterGrid {
            x,
            y: 9,
            z,
            first_slice_depth: first,
        };
        let layouts = [
            layout(grid(16, 24, 5.0)),
            ClusterLayout::new(&grid(16, 24, 5.0), 1.0, 1.0, 1e-3, 1e5),
            ClusterLayout::new(&grid(16, 64, 1.0), 1.2, 1.5, 0.05, 300.0),
            ClusterLayout::new(&grid(16, 256, 0.5), 1.2, 1.5, 0.1, 1000.0),
            ClusterLayout::new(&grid(16, 2, 5.0), 1.0, 1.0, 0.1, 100.0),
            ClusterLayout::new(&grid(16, 24, 5.0), 1.0, 16.0 / 9.0, 0.5, 0.6),
            ClusterLayout::orthographic(&grid(16, 24, 5.0), 10.0, 1.5, 0.0, 200.0),
            ClusterLayout::orthographic(&grid(16, 128, 5.0), 10.0, 1.5, 2.0, 50.0),
        ];
        let mut tables = 0;
        let mut f = crate::cluster::xorshift_unit(0x2545_f491_4f6c_dd1du64);
        for l in &layouts {
            let interior = &l.slice_edges[1..l.dims[2] as usize];
            tables += usize::from(l.slice_table.is_some());
            let search = |d: f32| interior.partition_point(|&e| e <= d) as u32;
            let mut depths = vec![0.0, -0.0, -1.0, f32::MIN_POSITIVE, 1e-30, f32::MAX, f32::INFINITY];
            for &e in &l.slice_edges {
                // Each edge, its neighbouring floats and nearby depths.
                depths.extend([
                    e,
                    f32::from_bits(e.to_bits().saturating_sub(1)),
                    f32::from_bits(e.to_bits() + 1),
                ]);
                depths.extend([e * 0.999, e * 1.001, e * 0.5, e * 2.0, -e]);
            }
            for _ in 0..20_000 {
                depths.push(l.near * 0.5 + f() * (l.far * 1.5));
            }
            for d in depths {
                assert_eq!(l.slice_search(d), search(d), "depth {d} in {:?}", l.slice_edges);
            }
        }
        assert!(tables >= 6, "most layouts get a table: {tables} of {}", layouts.len());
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
    fn orthographic_slices_are_linear_and_tiles_are_boxes() {
        let grid = ClusterGrid {
            x: 8,
            y: 4,
            z: 10,
            first_slice_depth: 5.0,
        };
        let l = ClusterLayout::orthographic(&grid, 5.0, 2.0, 0.0, 50.0);
        assert!(l.orthographic);
        assert_eq!((l.first_slice_depth, l.slice_scale), (0.0, 0.2));
        for k in 0..10 {
            let (a, b) = l.slice_depths(k);
            assert!(
                (a - 5.0 * k as f32).abs() < 1e-5 && (b - a - 5.0).abs() < 1e-4,
                "slice {k} [{a}, {b}]"
            );
            assert_eq!(l.slice_of(0.5 * (a + b)), k);
            assert_eq!(l.slice_search(0.5 * (a + b)), k);
        }
        assert_eq!((l.slice_of(0.0), l.slice_of(50.0), l.slice_of(-1.0)), (0, 9, 0));
        // Every cluster of a column has the same x extent at every depth: a box.
        let (lo0, hi0) = l.cluster_aabb(0, 0, 0);
        let (lo9, hi9) = l.cluster_aabb(0, 0, 9);
        assert_eq!((lo0.x, hi0.x, lo0.y, hi0.y), (lo9.x, hi9.x, lo9.y, hi9.y));
        assert!((lo0.x + 10.0).abs() < 1e-2 && (hi0.x + 7.5).abs() < 1e-2, "{lo0} {hi0}");
        assert!((hi0.y - 5.0).abs() < 1e-2 && (lo0.y - 2.5).abs() < 1e-2, "{lo0} {hi0}");
        // A light at depth 22 inside one tile reaches that tile of slice 4 only, and one
        // straddling two columns and two rows reaches those four.
        let mut lists = ClusterLists::default();
        assign_lights(
            &l,
            &[LightBound::point(Vec3::new(1.25, 1.25, -22.0), 1.0)],
            0,
            &mut lists,
        );
        let listed: Vec<usize> = (0..l.cluster_count())
            .filter(|&c| !lists.lights(c).is_empty())
            .collect();
        assert_eq!(listed, vec![l.index(4, 1, 4)]);
        assign_lights(&l, &[LightBound::point(Vec3::new(0.5, 0.5, -22.0), 1.0)], 0, &mut lists);
        let listed: Vec<usize> = (0..l.cluster_count())
            .filter(|&c| !lists.lights(c).is_empty())
            .collect();
        assert_eq!(
            listed,
            vec![l.index(3, 1, 4), l.index(4, 1, 4), l.index(3, 2, 4), l.index(4, 2, 4)]
        );
        // The box culls exactly: just outside the right side at any depth, and behind the camera.
        assert!(l.sphere_visible(Vec3::new(10.9, 0.0, -40.0), 1.0));
        assert!(!l.sphere_visible(Vec3::new(11.1, 0.0, -40.0), 1.0));
        assert!(!l.sphere_visible(Vec3::new(0.0, 0.0, 1.1), 1.0));
        assert!(l.sphere_visible(Vec3::new(0.0, 5.9, -0.5), 1.0));
        // The cache tells the projections apart.
        let cam = Camera::orthographic(5.0, 0.0, 50.0);
        assert!(l.fits_camera(&grid, &cam, 2.0));
        assert!(!l.fits_camera(&grid, &Camera::perspective(5.0, 0.1, 50.0), 2.0));
        assert!(!l.fits_camera(&grid, &Camera::orthographic(5.5, 0.0, 50.0), 2.0));
        assert!(!l.fits(&grid, 5.0, 2.0, 0.0, 50.0));
        assert_eq!(ClusterLayout::for_camera(&grid, &cam, 2.0), l);
    }
}
