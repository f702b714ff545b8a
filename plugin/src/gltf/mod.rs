//! glTF 2.0 import (`.gltf` with external or embedded buffers, and `.glb`),
//! with `KHR_lights_punctual` and `KHR_materials_specular`, and one call to
//! turn a scene into Lantern entities ([`spawn_scene`]).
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
//! - **Nodes**: the scene's node trees are flattened into world
//!   [`Transform`]s (Lantern has no hierarchy). World matrices are composed in
//!   f64 and decomposed into translation, rotation and scale; a world matrix
//!   with shear (non-uniform scale under a rotated child) cannot be held by a
//!   `Transform` and is approximated, with a warning. The scene is
//!   `scene` (or scene 0, or every root node when there are no scenes).
//!   Cycles and nodes with two parents are errors.
//! - **Cameras**: perspective cameras (`yfov`, `znear`, `zfar`,
//!   `aspectRatio`). An infinite `zfar` becomes `znear · 1e6` (reversed-Z
//!   keeps that precise). Orthographic cameras are skipped with a warning.
//!   Node scale does not affect a camera.
//! - **Lights** (`KHR_lights_punctual`), exactly as the extension says: type,
//!   linear `color`, `intensity`, optional `range`, spot `innerConeAngle`
//!   (default 0) and `outerConeAngle` (default π/4). A light shines down its
//!   node's −Z; node scale affects neither range nor cone. Beyond what the
//!   `gltf` crate checks, the importer requires finite values, `color` in
//!   [0, 1], `intensity ≥ 0`, `range > 0` and `0 ≤ inner ≤ outer ≤ π/2`
//!   (`inner == outer` is accepted as a hard edge: Blender writes it); a
//!   violation is [`GltfError::InvalidLight`] naming the light index.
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
//! # Errors and memory
//! Every failure is a [`GltfError`] naming the element (buffer, view,
//! accessor, mesh/primitive, image, light, camera, node or JSON path). The
//! `gltf` crate's validation runs first; the importer then reads the JSON
//! itself, so none of that crate's internal `unwrap`s can be reached. Every
//! offset, stride and count is checked against the bytes that really exist
//! before anything is allocated, so memory follows the file's real size.
//! Images are decoded with the decoder's allocation capped at 512 MiB and
//! 16384 pixels a side.

mod data;
mod spawn;

pub use spawn::{GltfLight, GltfNode, SpawnOptions, Spawned, spawn_scene};

use crate::light::{DirectionalLight, PointLight, SpotLight};
use crate::material::{AddressMode, FilterMode, MAX_SHININESS, PhongMaterial, Texture, TextureSampler};
use crate::mesh::Mesh;
use crate::transform::{Camera, Transform};
use ::gltf::json;
use glam::{DMat4, DQuat, DVec3, Vec2, Vec3};
use json::accessor::{ComponentType, Type};
use json::validation::Checked;
use std::collections::HashMap;
use std::f32::consts::FRAC_PI_2;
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
/// renders of `shared/assets/` (640×360, per pixel, lavapipe): at 11 the lamp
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

/// A perspective camera placed by a node.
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
    /// `aspectRatio`, if the file gives one.
    pub aspect_ratio: Option<f32>,
    /// Position and orientation (no scale).
    pub transform: Transform,
}

/// A whole imported scene, before spawning.
#[derive(Clone, Debug, Default)]
pub struct GltfScene {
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
    /// Perspective cameras, in node order.
    pub cameras: Vec<SceneCamera>,
    /// What was skipped or approximated.
    pub warnings: Vec<String>,
}

/// Loads a `.gltf` or `.glb` file; external buffers and images are read
/// relative to its directory.
pub fn load(path: impl AsRef<Path>) -> Result<GltfScene, GltfError> {
    let path = path.as_ref();
    let bytes = data::read_file_bounded(path, data::MAX_EXTERNAL_FILE).map_err(|reason| GltfError::Io {
        path: path.display().to_string(),
        reason,
    })?;
    let base = path.parent().unwrap_or(Path::new("."));
    load_slice(&bytes, Some(base))
}

/// Loads glTF JSON or GLB bytes. External URIs are resolved under `base`;
/// with `None` only embedded data (GLB `BIN`, `data:` URIs) can be used.
pub fn load_slice(bytes: &[u8], base: Option<&Path>) -> Result<GltfScene, GltfError> {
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
    Importer {
        root: &root,
        buffers: &buffers,
        base,
        scene: GltfScene::default(),
        mesh_cache: HashMap::new(),
        texture_cache: HashMap::new(),
    }
    .run()
}

fn validation_error(e: ::gltf::Error) -> GltfError {
    match e {
        ::gltf::Error::Validation(errors) => {
            let Some((path, err)) = errors.into_iter().next() else {
                return GltfError::Invalid {
                    path: "/".into(),
                    reason: "validation failed".into(),
                };
            };
            match err {
                json::validation::Error::IndexOutOfBounds => GltfError::IndexOutOfRange { path: path.to_string() },
                json::validation::Error::Unsupported => GltfError::UnsupportedExtension(path.to_string()),
                other => GltfError::Invalid {
                    path: path.to_string(),
                    reason: other.to_string(),
                },
            }
        }
        other => GltfError::Json(other.to_string()),
    }
}

struct Importer<'a> {
    root: &'a json::Root,
    buffers: &'a [Vec<u8>],
    base: Option<&'a Path>,
    scene: GltfScene,
    /// glTF mesh → its drawable primitives: (primitive, index into meshes, material, texture).
    mesh_cache: HashMap<usize, Vec<(usize, usize, usize, Option<usize>)>>,
    /// glTF texture → index into scene.textures (None: failed to decode earlier).
    texture_cache: HashMap<usize, usize>,
}

fn finite3(v: [f32; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn local_matrix(node: &json::Node, index: usize) -> Result<DMat4, GltfError> {
    let bad = |reason: &str| GltfError::InvalidNode {
        node: index,
        reason: reason.into(),
    };
    if let Some(m) = node.matrix {
        if !m.iter().all(|x| x.is_finite()) {
            return Err(bad("matrix has a non-finite value"));
        }
        return Ok(DMat4::from_cols_array(&m.map(|x| x as f64)));
    }
    let t = node.translation.unwrap_or([0.0; 3]);
    let s = node.scale.unwrap_or([1.0; 3]);
    let r = node.rotation.as_ref().map_or([0.0, 0.0, 0.0, 1.0], |q| q.0);
    if !finite3(t) || !finite3(s) || !r.iter().all(|x| x.is_finite()) {
        return Err(bad("translation, rotation or scale has a non-finite value"));
    }
    let q = DQuat::from_xyzw(r[0] as f64, r[1] as f64, r[2] as f64, r[3] as f64);
    if q.length_squared() < 1e-12 {
        return Err(bad("rotation is a zero quaternion"));
    }
    Ok(DMat4::from_scale_rotation_translation(
        DVec3::new(s[0] as f64, s[1] as f64, s[2] as f64),
        q.normalize(),
        DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64),
    ))
}

impl Importer<'_> {
    fn run(mut self) -> Result<GltfScene, GltfError> {
        self.scene.materials = (0..self.root.materials.len())
            .map(|i| self.material(i))
            .collect::<Result<_, _>>()?;
        self.scene.materials.push(GltfMaterial {
            name: Some("glTF default".into()),
            phong: phong_from_pbr([1.0; 3], 1.0, 1.0, None),
            base_color_texture: None,
            tex_coord: 0,
        });
        self.validate_lights()?;
        let roots: Vec<usize> =
            match self
                .root
                .scene
                .map(|s| s.value())
                .or(if self.root.scenes.is_empty() { None } else { Some(0) })
            {
                Some(s) => self.root.scenes[s].nodes.iter().map(|n| n.value()).collect(),
                None => {
                    let mut is_child = vec![false; self.root.nodes.len()];
                    for n in &self.root.nodes {
                        for c in n.children.iter().flatten() {
                            is_child[c.value()] = true;
                        }
                    }
                    (0..self.root.nodes.len()).filter(|&i| !is_child[i]).collect()
                }
            };
        // Depth-first, iterative (no recursion to overflow), each node at most once.
        let mut visited = vec![false; self.root.nodes.len()];
        let mut stack: Vec<(usize, DMat4)> = roots.iter().rev().map(|&n| (n, DMat4::IDENTITY)).collect();
        while let Some((index, parent)) = stack.pop() {
            if std::mem::replace(&mut visited[index], true) {
                return Err(GltfError::InvalidNode {
                    node: index,
                    reason: "reached twice: the node hierarchy has a cycle or a node with two parents".into(),
                });
            }
            let node = &self.root.nodes[index];
            let world = parent * local_matrix(node, index)?;
            self.place(index, node, &world)?;
            for child in node.children.iter().flatten().rev() {
                stack.push((child.value(), world));
            }
        }
        Ok(self.scene)
    }

    fn warn(&mut self, w: String) {
        log::warn!("lantern gltf: {w}");
        self.scene.warnings.push(w);
    }

    /// The node's world transform for drawing, and its rotation-only version for lights and cameras.
    fn decompose(&mut self, index: usize, world: &DMat4) -> Result<(Transform, Transform), GltfError> {
        let (s, r, t) = world.to_scale_rotation_translation();
        let rebuilt = DMat4::from_scale_rotation_translation(s, r, t);
        let scale = world.abs().to_cols_array().iter().fold(1.0f64, |a, &b| a.max(b));
        if !rebuilt.abs_diff_eq(*world, 1e-5 * scale) {
            self.warn(format!(
                "node {index}: the world matrix has shear, which a Transform cannot hold; approximated"
            ));
        }
        if !(s.is_finite() && r.is_finite() && t.is_finite()) {
            return Err(GltfError::InvalidNode {
                node: index,
                reason: "the world transform is not finite".into(),
            });
        }
        let full = Transform {
            translation: t.as_vec3(),
            rotation: r.as_quat().normalize(),
            scale: s.as_vec3(),
        };
        // A light's or camera's −Z is the world matrix applied to −Z (normalized): scale never matters.
        let forward = world.transform_vector3(DVec3::NEG_Z).normalize_or_zero().as_vec3();
        let up = world.transform_vector3(DVec3::Y).normalize_or_zero().as_vec3();
        let mut rigid = Transform::from_translation(full.translation).with_rotation(full.rotation);
        if forward != Vec3::ZERO && (rigid.forward() - forward).length() > 1e-5 {
            rigid = rigid.looking_to(forward, up);
        }
        Ok((full, rigid))
    }

    fn place(&mut self, index: usize, node: &json::Node, world: &DMat4) -> Result<(), GltfError> {
        let has_light = node.extensions.as_ref().and_then(|e| e.khr_lights_punctual.as_ref());
        if node.mesh.is_none() && node.camera.is_none() && has_light.is_none() {
            return Ok(());
        }
        let (full, rigid) = self.decompose(index, world)?;
        if let Some(mesh) = node.mesh {
            let prims = self.mesh(mesh.value())?;
            for (primitive, mesh_index, material, texture) in prims {
                self.scene.objects.push(SceneObject {
                    node: index,
                    gltf_mesh: (mesh.value(), primitive),
                    mesh: mesh_index,
                    material,
                    texture,
                    transform: full,
                });
            }
        }
        if let Some(cam) = node.camera {
            self.camera(index, cam.value(), rigid)?;
        }
        if let Some(l) = has_light {
            let light = l.light.value();
            let kind = self.light(light)?;
            let name = self.lights_json().get(light).and_then(|l| l.name.clone());
            self.scene.lights.push(SceneLight {
                node: index,
                light,
                name,
                kind,
                transform: rigid,
            });
        }
        Ok(())
    }

    fn lights_json(&self) -> &[json::extensions::scene::khr_lights_punctual::Light] {
        self.root
            .extensions
            .as_ref()
            .and_then(|e| e.khr_lights_punctual.as_ref())
            .map_or(&[], |l| &l.lights)
    }

    /// Every light in the file is checked, referenced or not: a bad value is a bad file.
    fn validate_lights(&self) -> Result<(), GltfError> {
        for i in 0..self.lights_json().len() {
            self.light(i)?;
        }
        Ok(())
    }

    fn light(&self, index: usize) -> Result<LightKind, GltfError> {
        use json::extensions::scene::khr_lights_punctual::Type;
        let bad = |field: &'static str, reason: String| GltfError::InvalidLight {
            light: index,
            field,
            reason,
        };
        let l = self
            .lights_json()
            .get(index)
            .ok_or_else(|| GltfError::IndexOutOfRange {
                path: format!("extensions.KHR_lights_punctual.lights[{index}]"),
            })?;
        if !l.color.iter().all(|c| c.is_finite() && (0.0..=1.0).contains(c)) {
            return Err(bad("color", format!("{:?} is outside [0, 1]", l.color)));
        }
        if !(l.intensity.is_finite() && l.intensity >= 0.0) {
            return Err(bad("intensity", format!("{} is not a finite value >= 0", l.intensity)));
        }
        if let Some(r) = l.range
            && !(r.is_finite() && r > 0.0)
        {
            return Err(bad("range", format!("{r} is not a finite value > 0")));
        }
        let color = Vec3::from_array(l.color) * l.intensity;
        let ty = match &l.type_ {
            Checked::Valid(t) => *t,
            Checked::Invalid => return Err(bad("type", "is not directional, point or spot".into())),
        };
        Ok(match ty {
            Type::Directional => LightKind::Directional(DirectionalLight::new(color)),
            Type::Point => LightKind::Point(PointLight {
                range: l.range,
                ..PointLight::new(color)
            }),
            Type::Spot => {
                let spot = l
                    .spot
                    .as_ref()
                    .ok_or_else(|| bad("spot", "is missing for a spot light".into()))?;
                let (inner, outer) = (spot.inner_cone_angle, spot.outer_cone_angle);
                if !(inner.is_finite() && inner >= 0.0) {
                    return Err(bad(
                        "spot.innerConeAngle",
                        format!("{inner} is not in [0, outerConeAngle]"),
                    ));
                }
                if !(outer.is_finite() && outer <= FRAC_PI_2) {
                    return Err(bad(
                        "spot.outerConeAngle",
                        format!("{outer} is not in [innerConeAngle, π/2]"),
                    ));
                }
                if inner > outer {
                    return Err(bad(
                        "spot.innerConeAngle",
                        format!("{inner} is greater than outerConeAngle {outer}"),
                    ));
                }
                LightKind::Spot(SpotLight {
                    range: l.range,
                    ..SpotLight::new(color).with_angles(inner, outer)
                })
            }
        })
    }

    fn camera(&mut self, node: usize, index: usize, transform: Transform) -> Result<(), GltfError> {
        let c = &self.root.cameras[index];
        let bad = |reason: String| GltfError::InvalidCamera { camera: index, reason };
        match &c.type_ {
            Checked::Valid(json::camera::Type::Perspective) => {}
            Checked::Valid(json::camera::Type::Orthographic) => {
                self.warn(format!(
                    "camera {index} is orthographic, which Lantern does not draw; skipped"
                ));
                return Ok(());
            }
            Checked::Invalid => return Err(bad("invalid type".into())),
        }
        let p = c
            .perspective
            .as_ref()
            .ok_or_else(|| bad("type is perspective but there is no perspective object".into()))?;
        if !(p.yfov.is_finite() && p.yfov > 0.0 && p.yfov < std::f32::consts::PI) {
            return Err(bad(format!("yfov {} is not in (0, π)", p.yfov)));
        }
        if !(p.znear.is_finite() && p.znear > 0.0) {
            return Err(bad(format!("znear {} is not > 0", p.znear)));
        }
        if let Some(f) = p.zfar
            && !(f.is_finite() && f > p.znear)
        {
            return Err(bad(format!("zfar {f} is not > znear {}", p.znear)));
        }
        if let Some(a) = p.aspect_ratio
            && !(a.is_finite() && a > 0.0)
        {
            return Err(bad(format!("aspectRatio {a} is not > 0")));
        }
        self.scene.cameras.push(SceneCamera {
            node,
            camera_index: index,
            name: c.name.clone(),
            camera: Camera {
                fov_y: p.yfov,
                near: p.znear,
                far: p.zfar.unwrap_or(p.znear * 1e6),
            },
            aspect_ratio: p.aspect_ratio,
            transform,
        });
        Ok(())
    }

    fn material(&mut self, index: usize) -> Result<GltfMaterial, GltfError> {
        let m = &self.root.materials[index];
        let pbr = &m.pbr_metallic_roughness;
        let bad = |reason: String| GltfError::InvalidMaterial {
            material: index,
            reason,
        };
        let base = pbr.base_color_factor.0;
        if !base.iter().all(|c| c.is_finite() && (0.0..=1.0).contains(c)) {
            return Err(bad(format!("baseColorFactor {base:?} is outside [0, 1]")));
        }
        let (metallic, roughness) = (pbr.metallic_factor.0, pbr.roughness_factor.0);
        for (name, v) in [("metallicFactor", metallic), ("roughnessFactor", roughness)] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(bad(format!("{name} {v} is outside [0, 1]")));
            }
        }
        let specular = match m.extensions.as_ref().and_then(|e| e.specular.as_ref()) {
            Some(s) => {
                let (f, c) = (s.specular_factor.0, s.specular_color_factor.0);
                if !(f.is_finite() && (0.0..=1.0).contains(&f)) || !c.iter().all(|x| x.is_finite() && *x >= 0.0) {
                    return Err(bad(format!(
                        "KHR_materials_specular factor {f} / colour {c:?} is out of range"
                    )));
                }
                Some(Vec3::from_array(c).map(|x| (0.04 * x).min(1.0)) * f)
            }
            None => None,
        };
        let mut texture = None;
        let mut tex_coord = 0;
        if let Some(info) = &pbr.base_color_texture {
            tex_coord = info.tex_coord;
            texture = self.texture(info.index.value())?;
        }
        Ok(GltfMaterial {
            name: m.name.clone(),
            phong: phong_from_pbr([base[0], base[1], base[2]], metallic, roughness, specular),
            base_color_texture: texture,
            tex_coord,
        })
    }

    fn texture(&mut self, index: usize) -> Result<Option<usize>, GltfError> {
        if let Some(&t) = self.texture_cache.get(&index) {
            return Ok(Some(t));
        }
        let tex = &self.root.textures[index];
        let image_index = tex.source.value();
        let image = &self.root.images[image_index];
        let img_err = |reason: String| GltfError::Image {
            image: image_index,
            reason,
        };
        let mut mime = image.mime_type.as_ref().map(|m| m.0.clone());
        let owned;
        let bytes: &[u8] = match (&image.uri, image.buffer_view) {
            (Some(uri), _) => match data::resolve_uri(uri, self.base).map_err(img_err)? {
                data::UriSource::Data(d, media) => {
                    if mime.is_none() && media.starts_with("image/") {
                        mime = Some(media);
                    }
                    owned = d;
                    &owned
                }
                data::UriSource::File(path) => {
                    owned = data::read_file_bounded(&path, data::MAX_EXTERNAL_FILE).map_err(img_err)?;
                    &owned
                }
            },
            (None, Some(view)) => {
                if mime.is_none() {
                    return Err(img_err("a bufferView image needs a mimeType".into()));
                }
                data::view_bytes(self.root, self.buffers, view.value())?
            }
            (None, None) => return Err(img_err("neither uri nor bufferView".into())),
        };
        let (w, h, rgba) = data::decode_image(bytes, mime.as_deref()).map_err(img_err)?;
        let sampler = match tex.sampler {
            Some(s) => sampler(&self.root.samplers[s.value()]),
            None => TextureSampler::default(),
        };
        let texture = Texture::new(w, h, rgba, sampler).map_err(|e| img_err(e.to_string()))?;
        self.scene.textures.push(texture);
        let t = self.scene.textures.len() - 1;
        self.texture_cache.insert(index, t);
        Ok(Some(t))
    }

    fn mesh(&mut self, index: usize) -> Result<Vec<(usize, usize, usize, Option<usize>)>, GltfError> {
        if let Some(p) = self.mesh_cache.get(&index) {
            return Ok(p.clone());
        }
        let mut out = Vec::new();
        for (pi, prim) in self.root.meshes[index].primitives.iter().enumerate() {
            let material = prim.material.map_or(self.scene.materials.len() - 1, |m| m.value());
            let mat = &self.scene.materials[material];
            let (tex, set) = (mat.base_color_texture, mat.tex_coord);
            let Some(mesh) = self.primitive(index, pi, prim, tex.map(|_| set))? else {
                continue;
            };
            let textured = tex.filter(|_| !mesh.uvs.is_empty());
            if tex.is_some() && textured.is_none() {
                self.warn(format!(
                    "mesh {index} primitive {pi}: material {material} is textured but TEXCOORD_{set} is missing; drawn untextured"
                ));
            }
            self.scene.meshes.push(mesh);
            out.push((pi, self.scene.meshes.len() - 1, material, textured));
        }
        self.mesh_cache.insert(index, out.clone());
        Ok(out)
    }

    fn primitive(
        &mut self,
        mesh: usize,
        pi: usize,
        prim: &json::mesh::Primitive,
        uv_set: Option<u32>,
    ) -> Result<Option<Mesh>, GltfError> {
        use json::mesh::{Mode, Semantic};
        let bad = |reason: String| GltfError::BadPrimitive {
            mesh,
            primitive: pi,
            reason,
        };
        let mode = match &prim.mode {
            Checked::Valid(m) => *m,
            Checked::Invalid => return Err(bad("invalid mode".into())),
        };
        if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
            self.warn(format!(
                "mesh {mesh} primitive {pi}: mode {mode:?} is not triangles; skipped"
            ));
            return Ok(None);
        }
        let attr = |s: Semantic| prim.attributes.get(&Checked::Valid(s)).map(|a| a.value());
        let float3 = |c: ComponentType, t: Type, _n: bool| c == ComponentType::F32 && t == Type::Vec3;
        let pos_index = attr(Semantic::Positions).ok_or_else(|| bad("no POSITION attribute".into()))?;
        let positions: Vec<Vec3> = data::accessor(self.root, self.buffers, pos_index, "POSITION", &float3)?
            .floats::<3>()
            .into_iter()
            .map(Vec3::from_array)
            .collect();
        let n = positions.len();
        let normals: Option<Vec<Vec3>> = match attr(Semantic::Normals) {
            Some(a) => Some(
                data::accessor(self.root, self.buffers, a, "NORMAL", &float3)?
                    .floats::<3>()
                    .into_iter()
                    .map(Vec3::from_array)
                    .collect(),
            ),
            None => None,
        };
        let uv_ok = |c: ComponentType, t: Type, norm: bool| {
            t == Type::Vec2
                && (c == ComponentType::F32 || (norm && matches!(c, ComponentType::U8 | ComponentType::U16)))
        };
        let uvs: Vec<Vec2> = match uv_set.and_then(|s| attr(Semantic::TexCoords(s))) {
            Some(a) => data::accessor(self.root, self.buffers, a, "TEXCOORD", &uv_ok)?
                .floats::<2>()
                .into_iter()
                .map(Vec2::from_array)
                .collect(),
            None => Vec::new(),
        };
        for (what, len) in [
            ("NORMAL", normals.as_ref().map_or(n, Vec::len)),
            ("TEXCOORD", if uvs.is_empty() { n } else { uvs.len() }),
        ] {
            if len != n {
                return Err(bad(format!("{what} has {len} elements, POSITION has {n}")));
            }
        }
        if !positions.iter().all(|p| p.is_finite()) {
            return Err(bad("POSITION has a non-finite value".into()));
        }
        let indices: Vec<u32> = match prim.indices {
            Some(a) => {
                let idx_ok = |c: ComponentType, t: Type, _n: bool| {
                    t == Type::Scalar && matches!(c, ComponentType::U8 | ComponentType::U16 | ComponentType::U32)
                };
                let idx = data::accessor(self.root, self.buffers, a.value(), "indices", &idx_ok)?.indices();
                if let Some(&bad_index) = idx.iter().find(|&&i| i as usize >= n) {
                    return Err(GltfError::VertexIndexOutOfRange {
                        mesh,
                        primitive: pi,
                        index: bad_index,
                        vertex_count: n,
                    });
                }
                idx
            }
            None => (0..n as u32).collect(),
        };
        let indices = match mode {
            Mode::TriangleStrip => (2..indices.len())
                .flat_map(|i| {
                    if i % 2 == 0 {
                        [indices[i - 2], indices[i - 1], indices[i]]
                    } else {
                        [indices[i - 1], indices[i - 2], indices[i]]
                    }
                })
                .collect(),
            Mode::TriangleFan => (2..indices.len())
                .flat_map(|i| [indices[i - 1], indices[i], indices[0]])
                .collect(),
            _ => {
                if indices.len() % 3 != 0 {
                    return Err(bad(format!("{} indices is not a multiple of 3", indices.len())));
                }
                indices
            }
        };
        let mesh = match normals {
            Some(normals) => Mesh {
                positions,
                normals,
                indices,
                uvs,
            },
            None => flat_shaded(&positions, &uvs, &indices),
        };
        Ok(Some(mesh))
    }
}

/// Un-indexes a triangle list and gives each triangle its face normal (zero for a degenerate one).
fn flat_shaded(positions: &[Vec3], uvs: &[Vec2], indices: &[u32]) -> Mesh {
    let mut mesh = Mesh::default();
    for tri in indices.chunks_exact(3) {
        let [a, b, c] = [0, 1, 2].map(|k| positions[tri[k] as usize]);
        let normal = (b - a).cross(c - a).normalize_or_zero();
        for &i in tri {
            mesh.indices.push(mesh.positions.len() as u32);
            mesh.positions.push(positions[i as usize]);
            mesh.normals.push(normal);
            if !uvs.is_empty() {
                mesh.uvs.push(uvs[i as usize]);
            }
        }
    }
    mesh
}

/// The metallic-roughness → Phong mapping of the module docs. `specular_f0`
/// is the dielectric F0 from `KHR_materials_specular` (`None`: 0.04).
pub fn phong_from_pbr(base_color: [f32; 3], metallic: f32, roughness: f32, specular_f0: Option<Vec3>) -> PhongMaterial {
    let base = Vec3::from_array(base_color);
    let shininess = shininess_from_roughness(roughness);
    let f0 = specular_f0.unwrap_or(Vec3::splat(0.04)).lerp(base, metallic);
    PhongMaterial {
        k_a: base,
        k_d: base,
        k_s: f0 * (shininess + 2.0) / 2.0,
        shininess,
    }
}

/// `a = 2/α² − 2` with `α = roughness²`, clamped to [0, 2048].
pub fn shininess_from_roughness(roughness: f32) -> f32 {
    let alpha = (roughness * roughness).max(1e-4);
    (2.0 / (alpha * alpha) - 2.0).clamp(0.0, MAX_SHININESS)
}

fn sampler(s: &json::texture::Sampler) -> TextureSampler {
    use json::texture::{MagFilter, MinFilter, WrappingMode};
    let mut out = TextureSampler::default();
    if let Some(Checked::Valid(m)) = s.mag_filter {
        out.mag_filter = match m {
            MagFilter::Nearest => FilterMode::Nearest,
            MagFilter::Linear => FilterMode::Linear,
        };
    }
    if let Some(Checked::Valid(m)) = s.min_filter {
        let (min, mip) = match m {
            MinFilter::Nearest => (FilterMode::Nearest, None),
            MinFilter::Linear => (FilterMode::Linear, None),
            MinFilter::NearestMipmapNearest => (FilterMode::Nearest, Some(FilterMode::Nearest)),
            MinFilter::LinearMipmapNearest => (FilterMode::Linear, Some(FilterMode::Nearest)),
            MinFilter::NearestMipmapLinear => (FilterMode::Nearest, Some(FilterMode::Linear)),
            MinFilter::LinearMipmapLinear => (FilterMode::Linear, Some(FilterMode::Linear)),
        };
        out.min_filter = min;
        out.mipmap_filter = mip;
    }
    let wrap = |w: &Checked<WrappingMode>| match w {
        Checked::Valid(WrappingMode::ClampToEdge) => AddressMode::ClampToEdge,
        Checked::Valid(WrappingMode::MirroredRepeat) => AddressMode::MirroredRepeat,
        _ => AddressMode::Repeat,
    };
    out.wrap_u = wrap(&s.wrap_s);
    out.wrap_v = wrap(&s.wrap_t);
    out
}

impl GltfScene {
    /// World-space bounds of every drawable (vertices through their transforms), or `None`.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut out: Option<(Vec3, Vec3)> = None;
        for o in &self.objects {
            let m = o.transform.to_matrix();
            for &p in &self.meshes[o.mesh].positions {
                let w = m.transform_point3(p);
                out = Some(out.map_or((w, w), |(lo, hi)| (lo.min(w), hi.max(w))));
            }
        }
        out
    }

    /// A camera framing the bounds (used when a file has no camera): 45° down-right
    /// of the centre, far enough that the bounding sphere fits a 50° vertical field of view.
    pub fn framing_camera(&self, aspect: f32) -> (Camera, Transform) {
        let (lo, hi) = self.bounds().unwrap_or((Vec3::splat(-1.0), Vec3::splat(1.0)));
        let center = (lo + hi) * 0.5;
        let radius = ((hi - lo).length() * 0.5).max(1e-3);
        let fov_y = 50f32.to_radians();
        let horizontal = ((fov_y * 0.5).tan() * aspect.clamp(0.1, 10.0)).atan();
        let half = (fov_y * 0.5).min(horizontal);
        let distance = radius / half.sin() * 1.05;
        let dir = Vec3::new(0.5, 0.45, 1.0).normalize();
        let eye = center + dir * distance;
        let camera = Camera {
            fov_y,
            near: (distance - radius).max(distance * 1e-3),
            far: distance + radius * 2.0,
        };
        (camera, Transform::from_translation(eye).looking_at(center, Vec3::Y))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roughness_maps_to_clamped_shininess() {
        assert_eq!(shininess_from_roughness(1.0), 0.0);
        assert_eq!(shininess_from_roughness(0.0), MAX_SHININESS);
        let a = shininess_from_roughness(0.5);
        assert!((a - (2.0 / 0.0625 - 2.0)).abs() < 1e-3, "{a}");
        let m = phong_from_pbr([0.5, 0.25, 1.0], 0.0, 0.5, None);
        assert_eq!(m.k_d, Vec3::new(0.5, 0.25, 1.0));
        assert_eq!(m.k_a, m.k_d);
        assert!((m.k_s.x - 0.04 * (30.0 + 2.0) / 2.0).abs() < 1e-5);
        // Metallic tints the highlight with the base colour.
        let metal = phong_from_pbr([1.0, 0.5, 0.0], 1.0, 1.0, None);
        assert_eq!(metal.k_s, Vec3::new(1.0, 0.5, 0.0));
    }

    #[test]
    fn strips_and_fans_and_flat_normals() {
        let positions = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)];
        let m = flat_shaded(&positions, &[], &[0, 1, 2, 1, 3, 2]);
        assert_eq!(m.positions.len(), 6);
        assert!(m.normals.iter().all(|&n| n == Vec3::Z));
    }
}
