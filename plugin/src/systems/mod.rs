//! The per-frame systems: one file per [`LanternSystems`](crate::LanternSystems)
//! set, in the order they run in `PostUpdate`, and the small resources they
//! hand each other. A frame, traced through them:
//!
//! 1. [`cull`] (`Cull`): the camera's [`ViewState`] goes into
//!    [`PackedLights::view`]; one pass over the lights validates each, bounds
//!    it in view space and frustum-tests the bound (fused on purpose: one
//!    pass), and every visible light lands in [`VisibleLights`] as a
//!    [`Candidate`], its GPU record in the light array of [`PackedLights`]
//!    in the order found. While few lights change,
//!    the indexed path ([`cull_indexed`]) finds the same candidates from a
//!    [`LightStore`] kept up to date with the changes and a world-space
//!    index, and reuses the whole frame when nothing changed;
//! 2. [`rank`] (`Rank`): over the budget N, [`VisibleLights::candidates`] is
//!    cut to the best N; the kept ones are put in an order both paths share;
//! 3. [`assign`] (`Assign`): the per-cluster lists of the kept lights, into
//!    [`PackedLights::lists`]; where `Rank` reordered or dropped lights, the
//!    light array is put in the kept order (`pack::finish_light_arrays`,
//!    while the assignment's helper threads take their first blocks). When last frame's kept lights were
//!    the fused `Cull`'s candidates as it found them, a helper starts on the
//!    lists during `Cull`, from chunks of bounds `Cull` sends it, and
//!    `Assign` finishes them (or drops that work, should `Rank` have
//!    reordered);
//! 4. [`pack`] (`Pack`): the frame constants, into the rest of [`PackedLights`];
//! 5. [`objects`] (`Objects`): each drawable's material is validated and its
//!    per-object constants built, into [`DrawList`];
//! 6. [`render`](mod@render) (`Render`): uploads and draws [`PackedLights`] and
//!    [`DrawList`], then the output pass writes the game's view.
//!
//! The maths (bounds, ranking, assignment) lives in [`crate::cluster`] and the
//! checks in [`crate::error`]; these systems move data between the ECS and them.

pub mod assign;
pub mod cull;
pub mod cull_indexed;
pub mod light_store;
pub mod objects;
pub mod pack;
mod prefetch;
pub mod rank;
pub mod render;

/// The renderer resource, defined with the renderer.
pub use crate::render::LanternRenderer;
pub use assign::{AssignScratch, assign_clusters};
pub use cull::cull_lights;
pub use light_store::LightStore;
pub use objects::{collect_draws, gpu_object};
pub use pack::pack_lights;
pub use rank::rank_visible_lights;
pub use render::render_frame;

use crate::cluster::{self, ClusterLayout, ClusterLists, LightBound};
use crate::gpu::{GpuFrame, GpuLight, GpuObject};
use crate::mesh::MeshHandle;
use crate::render::{FrameImage, LightKinds};
use crate::texture::TextureHandle;
use bevy_ecs::prelude::*;
use glam::{DVec3, Mat3, Mat4, Vec3};

/// Size of the render target in pixels; the renderer follows it.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct ViewportSize {
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
}

/// The camera as the lighting systems see it this frame.
#[derive(Clone, Debug)]
pub struct ViewState {
    /// Camera position (the origin of camera-relative space), f64.
    pub origin: DVec3,
    /// Camera-relative world to view space.
    pub view_rotation: Mat3,
    /// Unit forward (−Z) in world axes.
    pub forward: Vec3,
    /// Camera-relative view-projection, reversed Z.
    pub view_proj: Mat4,
    /// The cluster grid fitted to this view.
    pub layout: ClusterLayout,
}

/// A visible point or spot light: valid and inside the frustum. Its GPU
/// record is not here but in the light array `Cull` writes beside it
/// ([`PackedLights::lights`], at `directional count + order`), so the
/// candidate holds what `Rank` and `Assign` read (80 bytes).
#[derive(Clone, Copy, Debug)]
pub struct Candidate {
    /// Its ranking score, the estimated contribution (larger is kept first;
    /// [`cluster::contribution_estimate`], or the intensity for an
    /// orthographic view). `Rank` computes it, and only on a frame whose
    /// visible lights exceed the budget; `Cull` leaves it 0.
    pub score: f32,
    /// Its place among `Cull`'s candidates, which `Rank` may reorder: its
    /// record's place in the light array as `Cull` wrote it (after the
    /// directional lights), and the number the assignment started during
    /// `Cull` gives it.
    pub order: u32,
    /// Its entity: with the kind, its bits are the order key
    /// ([`Candidate::order_key`]; ascending tie-break over the budget,
    /// descending under it).
    pub entity: Entity,
    /// Its influence volume in view space (with a cone for a spot light).
    pub bound: LightBound,
    /// Largest channel of `i_d` and `i_s`.
    pub intensity: f32,
}

impl Candidate {
    /// [`cluster::Ranked::key`]: point lights above spot lights, then the
    /// entity's bits. Descending, that is the fused pass's walk order for
    /// lights spawned in order (the points, then the spots, each newest
    /// first), so under the budget `Rank` usually has nothing to reorder.
    #[inline]
    pub fn order_key(&self) -> (u32, u64) {
        (u32::from(self.bound.cone.is_none()), self.entity.to_bits())
    }
}

impl cluster::Ranked for Candidate {
    fn score(&self) -> f32 {
        self.score
    }
    fn key(&self) -> (u32, u64) {
        self.order_key()
    }
}

/// The lights in view this frame: written by `Cull`, ranked in place by
/// `Rank`, read by `Assign` and `Pack`.
#[derive(Resource, Default, Debug)]
pub struct VisibleLights {
    /// Valid directional lights (always in view).
    pub directional: Vec<GpuLight>,
    /// Entities of `directional`, in the same order.
    pub directional_entities: Vec<Entity>,
    /// Visible point and spot lights: in the order `Cull` found them, the
    /// kept ones in ranked order after `Rank`.
    pub candidates: Vec<Candidate>,
    /// Set by `Cull` when nothing it reads changed since last frame: these are
    /// last frame's kept lights, and `Rank`, `Assign` and `Pack` keep last
    /// frame's results.
    pub reused: bool,
    /// Set by `Cull` when `candidates` are known to be in descending key
    /// order, so `Rank` need not check (it checks when this is `false`).
    pub descending: bool,
}

impl VisibleLights {
    fn clear(&mut self) {
        self.directional.clear();
        self.directional_entities.clear();
        self.candidates.clear();
        self.reused = false;
        self.descending = false;
    }
}

/// The frame as the GPU gets it: the view and the light array (`Cull`, the
/// array in the order it found the lights, which `Assign` puts in the kept
/// order where `Rank` changed it), the per-cluster lists (`Assign`), the
/// frame constants (`Pack`). The render stage uploads it; the light probe
/// reads it; after `Assign`, every array is the kept lights'.
#[derive(Resource, Default, Debug)]
pub struct PackedLights {
    /// The view, if a valid camera exists.
    pub view: Option<ViewState>,
    /// Per-cluster lists; indices point into `lights`.
    pub lists: ClusterLists,
    /// Directional lights, then the kept clustered lights.
    pub lights: Vec<GpuLight>,
    /// The bounding sphere of each light in `lights` that the cluster lists
    /// were built with, in camera-relative world axes (`w`: radius); `-1`
    /// for directional lights. The depth-aware tile lists test these.
    pub bounds: Vec<[f32; 4]>,
    /// Entities of `lights`, in the same order (directional first, then the
    /// kept clustered lights): `entities[i]` is the light of `lights[i]`.
    pub entities: Vec<Entity>,
    /// Per-frame constants.
    pub frame: GpuFrame,
    /// Light kinds present in `lights`.
    pub kinds: LightKinds,
}

impl PackedLights {
    /// The cluster list the fragment shader looks up at pixel `(x, y)` (pixel
    /// centre) for a camera-relative surface point `p` (empty without a view).
    pub fn cluster_lights_at(&self, x: u32, y: u32, p: Vec3, width: u32, height: u32) -> &[u32] {
        let Some(view) = &self.view else { return &[] };
        let l = &view.layout;
        let (tx, ty) = l.column_of_pixel(x, y, width, height);
        self.lists.lights(l.index(tx, ty, l.slice_of(p.dot(view.forward))))
    }

    /// The number of lights the fragment shader evaluates at pixel `(x, y)`
    /// with the cluster lists: the directional lights plus
    /// [`cluster_lights_at`](Self::cluster_lights_at).
    pub fn lights_evaluated_at(&self, x: u32, y: u32, p: Vec3, width: u32, height: u32) -> usize {
        self.frame.directional_count as usize + self.cluster_lights_at(x, y, p, width, height).len()
    }

    /// As [`lights_evaluated_at`](Self::lights_evaluated_at) for a frame drawn
    /// with the depth-aware tile lists `tiles` (read back with
    /// [`Renderer::read_tile_lists`](crate::Renderer::read_tile_lists)): the
    /// pixel's tile list, or its cluster list where the tile fell back.
    pub fn lights_evaluated_with_tiles(
        &self,
        tiles: &crate::render::TileListImage,
        x: u32,
        y: u32,
        p: Vec3,
        width: u32,
        height: u32,
    ) -> usize {
        match tiles.lights_at(x, y) {
            Some(list) => self.frame.directional_count as usize + list.len(),
            None => self.lights_evaluated_at(x, y, p, width, height),
        }
    }

    /// Mean lights evaluated per covered pixel of a frame rendered with AOVs
    /// (the per-fragment light count); `None` without AOVs or coverage.
    pub fn mean_lights_per_fragment(&self, image: &FrameImage) -> Option<f64> {
        if image.position.is_empty() {
            return None;
        }
        let (mut sum, mut n) = (0usize, 0usize);
        for (i, pos) in image.position.iter().enumerate() {
            if pos[3] < 0.5 {
                continue;
            }
            let (x, y) = (i as u32 % image.width, i as u32 / image.width);
            sum += self.lights_evaluated_at(x, y, Vec3::new(pos[0], pos[1], pos[2]), image.width, image.height);
            n += 1;
        }
        (n > 0).then(|| sum as f64 / n as f64)
    }
}

/// The objects to draw this frame (`Objects`): `objects[i]` has
/// `object_id == i` (the position AOV stores `i + 1`), drawn with
/// `meshes[i]` and `textures[i]`; `entities[i]` is its entity.
#[derive(Resource, Default, Debug)]
pub struct DrawList {
    /// Per-object constants.
    pub objects: Vec<GpuObject>,
    /// Their meshes.
    pub meshes: Vec<MeshHandle>,
    /// Their entities.
    pub entities: Vec<Entity>,
    /// Their base-colour textures, if any.
    pub textures: Vec<Option<TextureHandle>>,
    /// The faces each draws ([`crate::material::SingleSided`]).
    pub faces: Vec<crate::render::Faces>,
}

impl DrawList {
    fn clear(&mut self) {
        self.objects.clear();
        self.meshes.clear();
        self.entities.clear();
        self.textures.clear();
        self.faces.clear();
    }
}
