//! glTF 2.0 import (`.gltf` with external or embedded buffers, and `.glb`),
//! with `KHR_lights_punctual` and `KHR_materials_specular`, and one call to
//! turn a scene into Lantern entities ([`spawn_scene`]) and back ([`despawn_scene`]).
//!
//! ```no_run
//! use bevy_app::App;
//! use lantern::prelude::*;
//!
//! let mut app = App::new();
//! app.add_plugins(LanternPlugin::headless(1280, 720));
//! let scene = lantern::gltf::load("level.glb").expect("a valid glTF");
//! lantern::gltf::spawn_scene(app.world_mut(), &scene, &lantern::gltf::SpawnOptions::default());
//! app.update();
//! ```
//!
//! # What is read
//! - **Meshes**: triangle primitives (`TRIANGLES`, and `TRIANGLE_STRIP` /
//!   `TRIANGLE_FAN`, converted to lists), with `u8`/`u16`/`u32` indices or
//!   none. `POSITION` (float `VEC3`) is required. A primitive without
//!   `NORMAL` gets **flat** normals, as the spec requires (its triangles are
//!   un-indexed so each has its own face normal). `TEXCOORD_n` (float, or
//!   normalized `u8`/`u16`) is read for the set the base-colour texture uses.
//!   Points and lines are skipped with a warning. Skins and morph targets are
//!   ignored (the bind pose / base mesh is drawn).
//! - **Nodes**: every node of the scene is kept with its parent and its
//!   local [`Transform`] ([`GltfScene::nodes`]), and [`spawn_scene`] spawns
//!   them as parent and child entities (`ChildOf`), so game code can animate
//!   a node and whatever hangs below it follows. Each drawable, light and
//!   camera also carries its world transform, composed in f64
//!   ([`SceneObject::transform`] and friends), for code that wants the
//!   flattened scene. A matrix with shear (non-uniform scale under a rotated
//!   child) cannot be held by a `Transform` and is approximated, with a
//!   warning. The scene is `scene` (or scene 0, or every root node when there
//!   are no scenes). Cycles and nodes with two parents are errors.
//! - **Cameras**: perspective cameras (`yfov`, `znear`, `zfar`,
//!   `aspectRatio`; an infinite `zfar` becomes `znear · 1e6`, which
//!   reversed-Z keeps precise) and orthographic ones (`ymag` is the
//!   half-height, [`Camera::orthographic`], `xmag / ymag` the aspect ratio,
//!   `znear ≥ 0`, `zfar > znear`; zero or negative magnifications are
//!   [`GltfError::InvalidCamera`]). Node scale does not affect a camera.
//! - **Lights** (`KHR_lights_punctual`), exactly as the extension says: type,
//!   linear `color`, `intensity`, optional `range`, spot `innerConeAngle`
//!   (default 0) and `outerConeAngle` (default π/4). A light shines down its
//!   node's −Z; node scale affects neither range nor cone. Beyond what the
//!   `gltf` crate checks, the importer requires finite values, `color ≥ 0`,
//!   `intensity ≥ 0`, `range > 0` and `0 ≤ inner ≤ outer ≤ π/2`
//!   (`inner == outer` is accepted as a hard edge: Blender writes it); a
//!   violation is [`GltfError::InvalidLight`] naming the light index. A
//!   `color` component above 1 (Blender writes one when a user sets it) is
//!   more intensity: accepted with [`GltfWarning::LightColorAboveOne`], an
//!   error in strict mode ([`LoadOptions`]).
//!
//! # Units and exposure
//! Lantern's colours are `color × intensity`, the same value in the diffuse
//! `i_d` and the specular `i_s`: **candela** for point and spot lights (so
//! `i / d²` is the illuminance in lux at distance `d`) and **lux** for
//! directional lights. Such values need an exposure:
//! [`LightingSettings::exposure`](crate::LightingSettings) scales every light
//! colour, and [`spawn_scene`] sets it to
//! [`exposure_from_ev100`](crate::exposure_from_ev100)`(`[`BLENDER_EV100`]`)`
//! unless [`SpawnOptions::ev100`] says otherwise.
//!
//! # Materials (metallic-roughness → Phong)
//! - `k_d = baseColorFactor.rgb` (× the sampled `baseColorTexture`, decoded
//!   from sRGB, when present, with its sampler's filters and wrap modes);
//!   `k_a = k_d` (the scene's ambient light is black unless the game sets one).
//!   Metallic does not darken `k_d`; it only tints the highlight (below).
//!   A colour channel above 1 is accepted as a brighter albedo with
//!   [`GltfWarning::BaseColorAboveOne`] (an error in strict mode).
//! - Shininess: `α = roughness²` and `a = 2/α² − 2` (the Blinn-Phong exponent
//!   matching a GGX lobe of that width), clamped to [0, 2048].
//! - `k_s = F0 · (a + 2) / 2`: `F0` is the normal-incidence reflectance,
//!   `(a + 2)/2` the normalization of a Phong lobe relative to Lantern's
//!   un-normalized diffuse term (Lantern's `k_d ⊙ i_d · N·L` is π× the
//!   physical diffuse radiance; the physical Phong lobe peaks at
//!   `F0 · (a + 2)/(2π)`), so a glossy surface's highlight is as much brighter
//!   than its diffuse as in the renderer that exported it. `F0` comes from
//!   `KHR_materials_specular` when present
//!   (`min(0.04 · specularColorFactor, 1) · specularFactor`), else it is the
//!   glTF dielectric default 0.04; in both cases it is mixed towards the base
//!   colour by `metallicFactor`. Textures other than base colour (normal,
//!   occlusion, metallic-roughness, emissive, specular) are ignored.
//! - A primitive without a material gets the glTF default material (white,
//!   metallic 1, roughness 1).
//!
//! # Errors, warnings and memory
//! Every failure is a [`GltfError`] naming the element (buffer, view,
//! accessor, mesh/primitive, image, light, camera, node or JSON path), and
//! everything skipped, approximated or bent is a [`GltfWarning`] in
//! [`GltfScene::warnings`]. [`load_with`] takes [`LoadOptions`]: `strict`
//! turns every schema violation Lantern could render into its error (the
//! rules and the limits are on [`LoadOptions`]). The
//! `gltf` crate's validation runs first; the importer then reads the JSON
//! itself, so none of that crate's internal `unwrap`s can be reached. Every
//! offset, stride and count is checked against the bytes that really exist
//! before anything is allocated, and what the importer builds is budgeted
//! ([`GltfError::TooLarge`], [`GltfError::TooDeep`]), so memory and time
//! follow the file's real size: see [`LoadOptions`] and the limits next to
//! it ([`MAX_GEOMETRY_PER_BYTE`] and friends). Images are decoded once each,
//! with the decoder's allocation capped at 512 MiB and 16384 pixels a side,
//! and all texels together at [`MAX_TEXEL_BYTES`].

mod data;
mod import;
mod materials;
mod options;
mod primitive;
mod spawn;

use import::{Importer, validation_error};
pub use materials::{phong_from_pbr, shininess_from_roughness};

pub use options::{
    DEFAULT_MAX_DEPTH, GltfWarning, LoadOptions, MAX_GEOMETRY_BASE, MAX_GEOMETRY_PER_BYTE, MAX_OBJECTS_BASE,
    MAX_TEXEL_BYTES,
};
pub use spawn::{GltfLight, GltfNode, SpawnOptions, Spawned, despawn_scene, spawn_scene};

use crate::light::{DirectionalLight, PointLight, SpotLight};
use crate::material::PhongMaterial;
use crate::mesh::Mesh;
use crate::texture::Texture;
use crate::transform::{Camera, Transform};
use ::gltf::json;
use glam::Vec3;
use json::validation::Checked;
use std::collections::HashMap;
use std::path::Path;

/// The EV100 that [`spawn_scene`] and the `render` example use unless told
/// otherwise: suited to Blender exports (thousands of candela for a bulb,
/// hundreds of lux for a dim sun).
///
/// Blender's exporter writes `W / 4π · 683 lm/W` candela for a point or spot
/// light of `W` watts and `683 lm/W` times the sun's strength as lux. Blender
/// itself shows a diffuse surface lit by `E` W/m² with albedo ρ as ρ·E/π at
/// exposure 0, and Lantern shows it as ρ · (683 · E) · exposure, so
/// exposure = 1/(683 π) = 4.66e-4 reproduces Blender's own image, which is
/// EV100 = log2(683 π / 1.2) = 10.8. Rounded to 11 after looking at the
/// renders of `tests/assets/` (640×360, per pixel, lavapipe): at 11 the lamp
/// room's bulb and spot pools read clearly with the textured floor visible,
/// 2.0% of its pixels clip (the specular highlights on the glossy ball and
/// Suzanne), and the spot gallery's brightest pool peaks at 0.88 with nothing
/// clipped; at 10 the lamp room clips 4%, at 12 (0.2% clipped) it is a stop
/// darker and the moon-lit floor is dim.
pub const BLENDER_EV100: f32 = 11.0;

/// What went wrong reading a glTF file. Each variant names the element.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GltfError {
    /// The file could not be read.
    #[error("cannot read {path}: {reason}")]
    Io {
        /// The path.
        path: String,
        /// Why.
        reason: String,
    },
    /// A malformed GLB container (header, chunk lengths, chunk order).
    #[error("malformed GLB: {0}")]
    Glb(String),
    /// Malformed JSON, or JSON that does not have glTF's shape.
    #[error("malformed glTF JSON: {0}")]
    Json(String),
    /// An index (into accessors, nodes, meshes, ...) that points past its array.
    #[error("index out of range at {path}")]
    IndexOutOfRange {
        /// The JSON path of the index.
        path: String,
    },
    /// Another validation failure reported by the `gltf` crate.
    #[error("invalid glTF at {path}: {reason}")]
    Invalid {
        /// The JSON path.
        path: String,
        /// What is wrong (missing, invalid value, ...).
        reason: String,
    },
    /// `extensionsRequired` names an extension Lantern does not implement.
    #[error("required extension {0} is not supported")]
    UnsupportedExtension(String),
    /// A buffer's data could not be found or read.
    #[error("buffer {buffer}: {reason}")]
    MissingBuffer {
        /// Buffer index.
        buffer: usize,
        /// Why.
        reason: String,
    },
    /// A buffer holds fewer bytes than its `byteLength`.
    #[error("buffer {buffer} declares {declared} bytes but holds {actual}")]
    BufferTooShort {
        /// Buffer index.
        buffer: usize,
        /// `byteLength`.
        declared: u64,
        /// Bytes present.
        actual: u64,
    },
    /// A buffer view reaches past the end of its buffer.
    #[error("bufferView {view} ({offset} + {length} bytes) overruns buffer {buffer} of {buffer_length} bytes")]
    BufferViewOverrun {
        /// View index.
        view: usize,
        /// Buffer index.
        buffer: usize,
        /// `byteOffset`.
        offset: u64,
        /// `byteLength`.
        length: u64,
        /// The buffer's length.
        buffer_length: u64,
    },
    /// An accessor's elements reach past the end of its buffer view.
    #[error("accessor {accessor} needs {needed} bytes of its bufferView, which has {available}")]
    AccessorOverrun {
        /// Accessor index.
        accessor: usize,
        /// Bytes its offset, stride and count need.
        needed: u64,
        /// Bytes in the view.
        available: u64,
    },
    /// An accessor declares more elements than its whole buffer could hold.
    #[error("accessor {accessor} declares {count} elements, more than its {buffer_bytes}-byte buffer can hold")]
    HugeCount {
        /// Accessor index.
        accessor: usize,
        /// The declared `count`.
        count: u64,
        /// The buffer's real size.
        buffer_bytes: u64,
    },
    /// An accessor of the wrong kind for its use, or a form Lantern does not read.
    #[error("accessor {accessor}: {reason}")]
    BadAccessor {
        /// Accessor index.
        accessor: usize,
        /// Why.
        reason: String,
    },
    /// A mesh primitive that cannot be drawn (no `POSITION`, mismatched attribute counts, ...).
    #[error("mesh {mesh} primitive {primitive}: {reason}")]
    BadPrimitive {
        /// Mesh index.
        mesh: usize,
        /// Primitive index.
        primitive: usize,
        /// Why.
        reason: String,
    },
    /// A vertex index at or past the primitive's vertex count.
    #[error("mesh {mesh} primitive {primitive}: vertex index {index} >= vertex count {vertex_count}")]
    VertexIndexOutOfRange {
        /// Mesh index.
        mesh: usize,
        /// Primitive index.
        primitive: usize,
        /// The offending index value.
        index: u32,
        /// Vertices in the primitive.
        vertex_count: usize,
    },
    /// An image could not be found, read or decoded.
    #[error("image {image}: {reason}")]
    Image {
        /// Image index.
        image: usize,
        /// Why.
        reason: String,
    },
    /// A `KHR_lights_punctual` light with values outside the spec.
    #[error("KHR_lights_punctual light {light}: {field} {reason}")]
    InvalidLight {
        /// Light index in the extension's `lights` array.
        light: usize,
        /// The field (`color`, `intensity`, `range`, `spot.innerConeAngle`, ...).
        field: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// A camera with values outside the spec.
    #[error("camera {camera}: {reason}")]
    InvalidCamera {
        /// Camera index.
        camera: usize,
        /// Why.
        reason: String,
    },
    /// A node with a bad transform, or a hierarchy that is not a set of trees.
    #[error("node {node}: {reason}")]
    InvalidNode {
        /// Node index.
        node: usize,
        /// Why.
        reason: String,
    },
    /// A material with values outside the spec.
    #[error("material {material}: {reason}")]
    InvalidMaterial {
        /// Material index.
        material: usize,
        /// Why.
        reason: String,
    },
    /// The file asks for more than the limits of [`LoadOptions`]' docs allow
    /// (geometry, drawables or decoded texels out of proportion to its size).
    #[error("{what} exceeds the importer's limit of {limit}")]
    TooLarge {
        /// What was being built, and how much it needed.
        what: String,
        /// The limit (bytes, or drawables).
        limit: u64,
    },
    /// The node hierarchy is deeper than [`LoadOptions::max_depth`].
    #[error("node {node} is deeper than the limit of {limit} levels")]
    TooDeep {
        /// The first node found past the limit.
        node: usize,
        /// [`LoadOptions::max_depth`].
        limit: usize,
    },
}

/// Extensions the importer implements (so they may appear in `extensionsRequired`).
pub const SUPPORTED_EXTENSIONS: &[&str] = &["KHR_lights_punctual", "KHR_materials_specular"];

/// A glTF material as Lantern draws it.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfMaterial {
    /// The glTF name.
    pub name: Option<String>,
    /// The Phong parameters (see the module docs for the mapping).
    pub phong: PhongMaterial,
    /// Index into [`GltfScene::textures`] of the base-colour texture.
    pub base_color_texture: Option<usize>,
    /// The `TEXCOORD_n` set the texture uses.
    pub tex_coord: u32,
    /// glTF `doubleSided`. A drawable of a material that is not (the glTF
    /// default) is spawned with [`SingleSided`](crate::material::SingleSided):
    /// its back faces are culled, as the glTF specification asks. Remove
    /// that component to draw both faces anyway.
    pub double_sided: bool,
}

/// One drawable: a primitive placed by a node.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneObject {
    /// The glTF node.
    pub node: usize,
    /// The glTF mesh and primitive.
    pub gltf_mesh: (usize, usize),
    /// Index into [`GltfScene::meshes`].
    pub mesh: usize,
    /// Index into [`GltfScene::materials`].
    pub material: usize,
    /// Index into [`GltfScene::textures`] when the draw is textured.
    pub texture: Option<usize>,
    /// World transform.
    pub transform: Transform,
}

/// A light, converted to a Lantern component (photometric colour: `color × intensity`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    /// `directional`: colour in lux.
    Directional(DirectionalLight),
    /// `point`: colour in candela.
    Point(PointLight),
    /// `spot`: colour in candela.
    Spot(SpotLight),
}

/// A light placed by a node.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneLight {
    /// The glTF node.
    pub node: usize,
    /// Index in `KHR_lights_punctual.lights`.
    pub light: usize,
    /// The light's name.
    pub name: Option<String>,
    /// The component.
    pub kind: LightKind,
    /// Position and orientation (scale is one: it never affects a light).
    pub transform: Transform,
}

/// A perspective or orthographic camera placed by a node.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneCamera {
    /// The glTF node.
    pub node: usize,
    /// The glTF camera index.
    pub camera_index: usize,
    /// The camera's name.
    pub name: Option<String>,
    /// Lantern's camera.
    pub camera: Camera,
    /// `aspectRatio` (perspective) or `xmag / ymag` (orthographic), if the file gives one.
    pub aspect_ratio: Option<f32>,
    /// Position and orientation (no scale).
    pub transform: Transform,
}

/// A node of the scene's hierarchy.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneNode {
    /// The glTF node index.
    pub node: usize,
    /// The node's name.
    pub name: Option<String>,
    /// The parent's glTF node index; `None` for a root of the scene.
    pub parent: Option<usize>,
    /// The transform relative to the parent.
    pub local: Transform,
}

/// A whole imported scene, before spawning.
#[derive(Clone, Debug, Default)]
pub struct GltfScene {
    /// The scene's nodes, parents before their children (depth-first order).
    pub nodes: Vec<SceneNode>,
    /// One Lantern mesh per drawable glTF primitive.
    pub meshes: Vec<Mesh>,
    /// Materials: the glTF ones by index, then the default material.
    pub materials: Vec<GltfMaterial>,
    /// Decoded base-colour textures.
    pub textures: Vec<Texture>,
    /// Drawables, in node order.
    pub objects: Vec<SceneObject>,
    /// Lights, in node order.
    pub lights: Vec<SceneLight>,
    /// Cameras, in node order.
    pub cameras: Vec<SceneCamera>,
    /// What was skipped, approximated or accepted against the schema, in the order found.
    pub warnings: Vec<GltfWarning>,
}

/// Loads a `.gltf` or `.glb` file with the default (lenient) [`LoadOptions`];
/// external buffers and images are read relative to its directory.
pub fn load(path: impl AsRef<Path>) -> Result<GltfScene, GltfError> {
    load_with(path, &LoadOptions::default())
}

/// Loads a `.gltf` or `.glb` file with `options` (strict mode, depth limit).
pub fn load_with(path: impl AsRef<Path>, options: &LoadOptions) -> Result<GltfScene, GltfError> {
    let path = path.as_ref();
    let bytes = data::read_file_bounded(path, data::MAX_EXTERNAL_FILE).map_err(|reason| GltfError::Io {
        path: path.display().to_string(),
        reason,
    })?;
    let base = path.parent().unwrap_or(Path::new("."));
    load_slice_with(&bytes, Some(base), options)
}

/// Loads glTF JSON or GLB bytes with the default [`LoadOptions`]. External
/// URIs are resolved under `base`; with `None` only embedded data (GLB `BIN`,
/// `data:` URIs) can be used.
pub fn load_slice(bytes: &[u8], base: Option<&Path>) -> Result<GltfScene, GltfError> {
    load_slice_with(bytes, base, &LoadOptions::default())
}

/// [`load_slice`] with `options`.
pub fn load_slice_with(bytes: &[u8], base: Option<&Path>, options: &LoadOptions) -> Result<GltfScene, GltfError> {
    let container = data::split_container(bytes)?;
    let root: json::Root = json::deserialize::from_slice(container.json).map_err(|e| GltfError::Json(e.to_string()))?;
    for ext in &root.extensions_required {
        if !SUPPORTED_EXTENSIONS.contains(&ext.as_str()) {
            return Err(GltfError::UnsupportedExtension(ext.clone()));
        }
    }
    // The crate's validation indexes `accessors` with a primitive's POSITION
    // index before checking it (a panic): check that one first.
    for (mi, mesh) in root.meshes.iter().enumerate() {
        for (pi, prim) in mesh.primitives.iter().enumerate() {
            let pos = prim.attributes.get(&Checked::Valid(json::mesh::Semantic::Positions));
            if pos.is_some_and(|a| a.value() >= root.accessors.len()) {
                return Err(GltfError::IndexOutOfRange {
                    path: format!("meshes[{mi}].primitives[{pi}].attributes[\"POSITION\"]"),
                });
            }
        }
    }
    // The crate's validation: indices in range, enums valid, required fields present.
    let document = ::gltf::Document::from_json(root).map_err(validation_error)?;
    let root = document.into_json();
    let buffers = data::load_buffers(&root, container.bin, base)?;
    let buffer_bytes = buffers.iter().map(|b| b.len() as u64).sum();
    Importer {
        root: &root,
        buffers: &buffers,
        base,
        options: *options,
        budget: options::Budget::new(container.json.len(), buffer_bytes),
        scene: GltfScene::default(),
        lights: Vec::new(),
        mesh_cache: HashMap::new(),
        texture_cache: HashMap::new(),
        image_cache: HashMap::new(),
    }
    .run()
}

impl GltfScene {
    /// World-space bounds of every drawable: each mesh's box (over its
    /// vertices) through the drawable's transform, or `None`. Exact for
    /// drawables that are not rotated, a little larger for rotated ones; the
    /// cost is one pass over each mesh plus eight corners per drawable, so a
    /// mesh instanced by many nodes is not walked once per node.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let boxes: Vec<Option<(Vec3, Vec3)>> = self
            .meshes
            .iter()
            .map(|m| {
                let first = *m.positions.first()?;
                Some(
                    m.positions
                        .iter()
                        .fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p))),
                )
            })
            .collect();
        let mut out: Option<(Vec3, Vec3)> = None;
        for o in &self.objects {
            let Some((lo, hi)) = boxes[o.mesh] else { continue };
            let m = o.transform.to_matrix();
            for k in 0..8 {
                let corner = Vec3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                );
                let w = m.transform_point3(corner);
                out = Some(out.map_or((w, w), |(a, b)| (a.min(w), b.max(w))));
            }
        }
        out
    }

    /// A camera framing the bounds (used when a file has no camera): 45° down-right
    /// of the centre, far enough that the bounding sphere fits a 50° vertical field of view.
    pub fn framing_camera(&self, aspect: f32) -> (Camera, Transform) {
        // Bounds too large for f32 maths (|hi − lo| overflows) frame the unit box instead.
        let (lo, hi) = self
            .bounds()
            .filter(|(lo, hi)| ((*hi - *lo) * 16.0).is_finite() && (*hi + *lo).is_finite())
            .unwrap_or((Vec3::splat(-1.0), Vec3::splat(1.0)));
        let center = (lo + hi) * 0.5;
        let radius = ((hi - lo).length() * 0.5).max(1e-3);
        let fov_y = 50f32.to_radians();
        let horizontal = ((fov_y * 0.5).tan() * aspect.clamp(0.1, 10.0)).atan();
        let half = (fov_y * 0.5).min(horizontal);
        let distance = radius / half.sin() * 1.05;
        let dir = Vec3::new(0.5, 0.45, 1.0).normalize();
        let eye = center + dir * distance;
        let camera = Camera::perspective(fov_y, (distance - radius).max(distance * 1e-3), distance + radius * 2.0);
        (camera, Transform::from_translation(eye).looking_at(center, Vec3::Y))
    }
}
