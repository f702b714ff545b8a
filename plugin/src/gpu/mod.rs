//! `Gpu*` structs: the one source of truth for every buffer layout shared with WGSL.
//!
//! Each struct is `#[repr(C)]` and `Pod`, with a compile-time size assert.
//! [`SHARED_LAYOUTS`] lists every field offset; a test parses the WGSL with
//! naga and checks that each struct there has exactly these sizes and offsets.
//! All positions are **camera-relative** (the camera sits at the origin, axes
//! stay world axes), so scenes far from the world origin keep f32 precision.

use bytemuck::{Pod, Zeroable};
use std::mem::{offset_of, size_of};

/// `GpuLight::kind` of a directional light.
pub const LIGHT_DIRECTIONAL: u32 = 0;
/// `GpuLight::kind` of a point light.
pub const LIGHT_POINT: u32 = 1;
/// `GpuLight::kind` of a spot light.
pub const LIGHT_SPOT: u32 = 2;

/// Below this squared length a normal (or the view vector) is degenerate (docs/LIGHTING.md).
pub const DEGENERATE_SQ: f32 = 1e-12;
/// Floor of `d²` in the attenuation: a punctual light acts as a 1 cm ball.
pub const MIN_DIST_SQ: f32 = 1e-4;
/// Floor of `cos θ − cos φ` in the cone: `θ == φ` is a hard edge, not a NaN.
/// Applied on the CPU when [`GpuLight::inv_cone_span`] is packed.
pub const MIN_CONE_SPAN: f32 = 1e-4;
/// Below this distance a light has no direction from `P`; `L = N` is used.
pub const MIN_LIGHT_DIST: f32 = 1e-12;

/// Depth-aware tile lists: tile edge in pixels.
pub const TILE_SIZE: u32 = 4;
/// `count` of a tile whose pixels use their cluster lists instead of a tile list.
pub const TILE_FALLBACK: u32 = u32::MAX;
/// Invocations of one tile-list workgroup (one block of tiles each).
pub const TILE_THREADS: u32 = 64;
/// Tile-list blocks are `TILE_BLOCK` × `TILE_BLOCK` tiles: a block's list is
/// built once from its clusters, and its tiles keep from it what reaches
/// their own boxes.
pub const TILE_BLOCK: u32 = 4;
/// The most clusters one tile list is merged from; a tile spanning more falls back.
pub const TILE_MERGE: u32 = 16;
/// The most loop iterations one tile's list building may take; a tile that
/// needs more falls back. llvmpipe (lavapipe) ends a shader invocation's
/// loops after 65,535 iterations in all, which would cut a long list short.
pub const TILE_WORK: u32 = 32768;
/// The most loop iterations the lists of one SIMD batch of tile-list
/// invocations may take in all (below llvmpipe's 65,535, which counts a
/// batch's iterations); a tile past it falls back.
pub const TILE_BUDGET: u32 = 61440;
/// Invocations that share one [`TILE_BUDGET`]: llvmpipe's widest SIMD batch
/// (8 lanes of 32 bits at 256 bits; a narrower batch is a subset).
pub const TILE_LANES: u32 = 8;
/// The empty bound of the tile-box reduction.
pub const TILE_BIG: f32 = 3.0e38;

/// Every `const` of `shaders/phong.wgsl`, with the value Rust uses. A test
/// evaluates the shader's constants with naga and checks that the two sets
/// are equal, names and values.
pub const SHADER_CONSTANTS: &[(&str, f64)] = &[
    ("LIGHT_DIRECTIONAL", LIGHT_DIRECTIONAL as f64),
    ("LIGHT_POINT", LIGHT_POINT as f64),
    ("LIGHT_SPOT", LIGHT_SPOT as f64),
    ("DEGENERATE_SQ", DEGENERATE_SQ as f64),
    ("MIN_DIST_SQ", MIN_DIST_SQ as f64),
    ("MIN_LIGHT_DIST", MIN_LIGHT_DIST as f64),
    ("TILE_SIZE", TILE_SIZE as f64),
    ("TILE_FALLBACK", TILE_FALLBACK as f64),
    ("TILE_THREADS", TILE_THREADS as f64),
    ("TILE_MERGE", TILE_MERGE as f64),
    ("TILE_WORK", TILE_WORK as f64),
    ("TILE_BUDGET", TILE_BUDGET as f64),
    ("TILE_LANES", TILE_LANES as f64),
    ("TILE_BLOCK", TILE_BLOCK as f64),
    ("TILE_BIG", TILE_BIG as f64),
];

/// The pipeline-specialization `override` constants of `shaders/phong.wgsl`
/// (checked against the shader's overrides with naga).
pub mod overrides {
    /// The frame has directional lights.
    pub const HAS_DIRECTIONAL: &str = "HAS_DIRECTIONAL";
    /// The frame has point lights.
    pub const HAS_POINT: &str = "HAS_POINT";
    /// The frame has spot lights.
    pub const HAS_SPOT: &str = "HAS_SPOT";
    /// The material has a specular term (`k_s > 0`).
    pub const HAS_SPECULAR: &str = "HAS_SPECULAR";
    /// The draw samples a base-colour texture.
    pub const HAS_TEXTURE: &str = "HAS_TEXTURE";
    /// Per-pixel shading reads the depth-aware tile lists.
    pub const DEPTH_LISTS: &str = "DEPTH_LISTS";
    /// All of them.
    pub const ALL: [&str; 6] = [
        HAS_DIRECTIONAL,
        HAS_POINT,
        HAS_SPOT,
        HAS_SPECULAR,
        HAS_TEXTURE,
        DEPTH_LISTS,
    ];
}

/// One light, any kind. Directional lights come first in the light array.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuLight {
    /// Camera-relative position (unused for directional lights).
    pub position: [f32; 3],
    /// One of `LIGHT_DIRECTIONAL`, `LIGHT_POINT`, `LIGHT_SPOT`.
    pub kind: u32,
    /// Unit direction the light travels (spot axis; directional travel direction).
    pub direction: [f32; 3],
    /// `1 / range`, or 0 for infinite range (window = 1).
    pub inv_range: f32,
    /// Diffuse colour `i_d`.
    pub diffuse: [f32; 3],
    /// `cos φ` (outer angle) for spot lights.
    pub cos_outer: f32,
    /// Specular colour `i_s`.
    pub specular: [f32; 3],
    /// `1 / max(cos θ − cos φ, 1e-4)` for spot lights.
    pub inv_cone_span: f32,
}
const _: () = assert!(size_of::<GpuLight>() == 64);

impl GpuLight {
    /// The record from its four 16-byte lanes, in field order: `position`
    /// and `kind` (its bits), `direction` and `inv_range`, `diffuse` and
    /// `cos_outer`, `specular` and `inv_cone_span`.
    #[inline(always)]
    pub fn from_lanes(lanes: [glam::Vec4; 4]) -> Self {
        bytemuck::cast(lanes)
    }

    /// The same record at `position` with both colours scaled by `exposure`,
    /// built lane by lane (see [`Self::from_lanes`]): the same products as a
    /// record built from the light's colours scaled first
    /// (`PointLight::exposed`), so the two agree to the bit.
    #[inline(always)]
    pub fn at_exposed(self, position: glam::Vec3, exposure: f32) -> Self {
        let [_, direction, diffuse, specular]: [glam::Vec4; 4] = bytemuck::cast(self);
        let e = glam::Vec4::new(exposure, exposure, exposure, 1.0);
        Self::from_lanes([
            position.extend(f32::from_bits(self.kind)),
            direction,
            diffuse * e,
            specular * e,
        ])
    }

    /// Whether the light's reach follows the exposure: an infinite range, so
    /// its bound is `r_cull`, which grows with the exposed intensity.
    #[inline]
    pub fn reach_follows_exposure(&self) -> bool {
        self.inv_range == 0.0
    }
}

/// One cluster's slice of the index list.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct GpuCluster {
    /// First entry in the index list.
    pub offset: u32,
    /// Number of entries.
    pub count: u32,
}
const _: () = assert!(size_of::<GpuCluster>() == 8);

/// Per-frame constants.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuFrame {
    /// Camera-relative view-projection (reversed Z).
    pub view_proj: [[f32; 4]; 4],
    /// Unit camera forward (−Z) in world axes; view depth is `dot(P, forward)`.
    pub camera_forward: [f32; 3],
    /// Number of directional lights at the start of the light array.
    pub directional_count: u32,
    /// Ambient `i_a`.
    pub ambient: [f32; 3],
    /// Total lights in the light array (directional + clustered).
    pub light_count: u32,
    /// Cluster grid size across, down and in depth.
    pub grid: [u32; 3],
    /// View depth where slice 0 ends (perspective), or the near plane where the linear slices start (orthographic).
    pub first_slice_depth: f32,
    /// Render target size in pixels.
    pub viewport: [f32; 2],
    /// Perspective: `(z − 1) / ln(far / first_slice_depth)`, slice = 1 + floor(ln(depth / first) · scale).
    /// Orthographic: `z / (far − near)`, slice = floor((depth − first_slice_depth) · scale).
    pub slice_scale: f32,
    /// Number of clusters (`x · y · z`).
    pub cluster_count: u32,
    /// 1 for an orthographic camera (linear slices, `V = −camera_forward`), 0 for a perspective one.
    pub orthographic: u32,
    /// Where the outside grid's cell table starts in the light index array
    /// (`(offset, count)` per cell): the kept point and spot lights that can
    /// reach a point outside the view, bucketed by world-space cell, which is
    /// all a per-vertex vertex outside the view evaluates.
    pub outside_offset: u32,
    /// Distinct outside lights (0: an outside vertex evaluates none).
    pub outside_count: u32,
    /// Depth-aware tile lists: tiles across the viewport (`TILE_SIZE` pixels each).
    pub tile_columns: u32,
    /// The inverse of `view_proj` (computed in f64): the tile-list pass
    /// rebuilds camera-relative positions from the pre-pass depth with it.
    pub inv_view_proj: [[f32; 4]; 4],
    /// The outside grid's lowest corner (camera-relative world axes).
    pub outside_min: [f32; 3],
    /// Padding.
    pub _pad0: u32,
    /// The outside grid's cells per world unit along each axis.
    pub outside_inv_cell: [f32; 3],
    /// Padding.
    pub _pad1: u32,
    /// The outside grid's cells along each axis (all 0: no outside light).
    pub outside_dims: [u32; 3],
    /// Padding.
    pub _pad2: u32,
}
const _: () = assert!(size_of::<GpuFrame>() == 256);

/// Per-object constants, indexed by instance index.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuObject {
    /// Camera-relative model matrix.
    pub model: [[f32; 4]; 4],
    /// Inverse-transpose of the model's 3×3 part, columns padded to vec4 (WGSL `mat3x3<f32>`).
    pub normal_matrix: [[f32; 4]; 3],
    /// `k_a`.
    pub k_a: [f32; 3],
    /// Shininess `a`.
    pub shininess: f32,
    /// `k_d`.
    pub k_d: [f32; 3],
    /// Index of the object in this frame's draw list, written to the position AOV (`w = id + 1`).
    pub object_id: u32,
    /// `k_s`.
    pub k_s: [f32; 3],
    /// Unused; keeps the struct a multiple of 16 bytes (checked against WGSL).
    pub _pad: u32,
}
const _: () = assert!(size_of::<GpuObject>() == 160);

/// One vertex: object-space position, normal and base-colour texture
/// coordinate. A vertex buffer, not a WGSL struct: its attribute offsets come
/// from [`VERTEX_ATTRIBUTES`](crate::render::VERTEX_ATTRIBUTES) (checked against `VertexIn` in the WGSL by
/// `tests/tests/gltf_textures.rs`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuVertex {
    /// Position.
    pub position: [f32; 3],
    /// Normal.
    pub normal: [f32; 3],
    /// Texture coordinate (glTF convention: origin at the image's top-left).
    pub uv: [f32; 2],
}
const _: () = assert!(size_of::<GpuVertex>() == 32);

/// A struct layout as Rust lays it out: `(WGSL struct name, size, [(field, offset)])`.
pub type StructLayout = (&'static str, usize, &'static [(&'static str, usize)]);

/// Every struct shared with WGSL, with its size and field offsets.
pub const SHARED_LAYOUTS: &[StructLayout] = &[
    (
        "GpuLight",
        size_of::<GpuLight>(),
        &[
            ("position", offset_of!(GpuLight, position)),
            ("kind", offset_of!(GpuLight, kind)),
            ("direction", offset_of!(GpuLight, direction)),
            ("inv_range", offset_of!(GpuLight, inv_range)),
            ("diffuse", offset_of!(GpuLight, diffuse)),
            ("cos_outer", offset_of!(GpuLight, cos_outer)),
            ("specular", offset_of!(GpuLight, specular)),
            ("inv_cone_span", offset_of!(GpuLight, inv_cone_span)),
        ],
    ),
    (
        "GpuCluster",
        size_of::<GpuCluster>(),
        &[
            ("offset", offset_of!(GpuCluster, offset)),
            ("count", offset_of!(GpuCluster, count)),
        ],
    ),
    (
        "GpuFrame",
        size_of::<GpuFrame>(),
        &[
            ("view_proj", offset_of!(GpuFrame, view_proj)),
            ("camera_forward", offset_of!(GpuFrame, camera_forward)),
            ("directional_count", offset_of!(GpuFrame, directional_count)),
            ("ambient", offset_of!(GpuFrame, ambient)),
            ("light_count", offset_of!(GpuFrame, light_count)),
            ("grid", offset_of!(GpuFrame, grid)),
            ("first_slice_depth", offset_of!(GpuFrame, first_slice_depth)),
            ("viewport", offset_of!(GpuFrame, viewport)),
            ("slice_scale", offset_of!(GpuFrame, slice_scale)),
            ("cluster_count", offset_of!(GpuFrame, cluster_count)),
            ("orthographic", offset_of!(GpuFrame, orthographic)),
            ("outside_offset", offset_of!(GpuFrame, outside_offset)),
            ("outside_count", offset_of!(GpuFrame, outside_count)),
            ("tile_columns", offset_of!(GpuFrame, tile_columns)),
            ("inv_view_proj", offset_of!(GpuFrame, inv_view_proj)),
            ("outside_min", offset_of!(GpuFrame, outside_min)),
            ("_pad0", offset_of!(GpuFrame, _pad0)),
            ("outside_inv_cell", offset_of!(GpuFrame, outside_inv_cell)),
            ("_pad1", offset_of!(GpuFrame, _pad1)),
            ("outside_dims", offset_of!(GpuFrame, outside_dims)),
            ("_pad2", offset_of!(GpuFrame, _pad2)),
        ],
    ),
    (
        "GpuObject",
        size_of::<GpuObject>(),
        &[
            ("model", offset_of!(GpuObject, model)),
            ("normal_matrix", offset_of!(GpuObject, normal_matrix)),
            ("k_a", offset_of!(GpuObject, k_a)),
            ("shininess", offset_of!(GpuObject, shininess)),
            ("k_d", offset_of!(GpuObject, k_d)),
            ("object_id", offset_of!(GpuObject, object_id)),
            ("k_s", offset_of!(GpuObject, k_s)),
            ("_pad", offset_of!(GpuObject, _pad)),
        ],
    ),
];

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Vec3, Vec4};

    /// The lanes are the fields in order, and `at` moves only the position.
    #[test]
    fn a_record_from_lanes_has_its_fields_in_order() {
        let l = GpuLight::from_lanes([
            Vec4::new(1.0, 2.0, 3.0, f32::from_bits(LIGHT_SPOT)),
            Vec4::new(4.0, 5.0, 6.0, 7.0),
            Vec4::new(8.0, 9.0, 10.0, 11.0),
            Vec4::new(12.0, 13.0, 14.0, 15.0),
        ]);
        let want = GpuLight {
            position: [1.0, 2.0, 3.0],
            kind: LIGHT_SPOT,
            direction: [4.0, 5.0, 6.0],
            inv_range: 7.0,
            diffuse: [8.0, 9.0, 10.0],
            cos_outer: 11.0,
            specular: [12.0, 13.0, 14.0],
            inv_cone_span: 15.0,
        };
        assert_eq!(l, want);
        let moved = l.at_exposed(Vec3::new(-1.0, 0.5, 99.0), 1.0);
        assert_eq!(
            moved,
            GpuLight {
                position: [-1.0, 0.5, 99.0],
                ..want
            }
        );
        assert_eq!(
            l.at_exposed(Vec3::ZERO, 0.5),
            GpuLight {
                position: [0.0; 3],
                diffuse: [4.0, 4.5, 5.0],
                specular: [6.0, 6.5, 7.0],
                ..want
            },
            "the colours scaled, cos φ and the cone span not"
        );
    }
}
