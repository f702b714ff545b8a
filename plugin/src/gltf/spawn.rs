//! Turning a [`GltfScene`] into Lantern entities.

use super::{BLENDER_EV100, GltfScene, LightKind};
use crate::material::SingleSided;
use crate::mesh::{MeshHandle, Meshes};
use crate::settings::{LightingSettings, exposure_from_ev100};
use crate::texture::{BaseColorTexture, TextureHandle, Textures};
use crate::transform::Transform;
use bevy_ecs::prelude::*;
use std::collections::HashMap;

/// The glTF node an entity was spawned from.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct GltfNode(pub usize);

/// The `KHR_lights_punctual` light index a light entity was spawned from.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct GltfLight(pub usize);

/// How [`spawn_scene`] spawns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpawnOptions {
    /// Sets [`LightingSettings::exposure`] to `exposure_from_ev100(ev100)`.
    /// Default `Some(BLENDER_EV100)`; `None` leaves the exposure alone.
    pub ev100: Option<f32>,
    /// Spawn a camera: `Some(i)` uses the scene's camera `i` (in node order,
    /// see [`GltfScene::cameras`]), falling back to a camera framing the
    /// scene's bounds when the file has none. `None`: no camera. Default `Some(0)`.
    pub camera: Option<usize>,
    /// Aspect ratio used for the framing camera. Default 16/9.
    pub aspect: f32,
}

impl Default for SpawnOptions {
    fn default() -> Self {
        Self {
            ev100: Some(BLENDER_EV100),
            camera: Some(0),
            aspect: 16.0 / 9.0,
        }
    }
}

/// What [`spawn_scene`] created.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Spawned {
    /// The node entities, parallel to [`GltfScene::nodes`].
    pub nodes: Vec<Entity>,
    /// Drawables, parallel to [`GltfScene::objects`].
    pub objects: Vec<Entity>,
    /// Lights, parallel to [`GltfScene::lights`].
    pub lights: Vec<Entity>,
    /// The camera, if one was spawned.
    pub camera: Option<Entity>,
    /// Whether the camera frames the bounds because the file has none (or not camera `i`).
    pub framing_camera: bool,
    /// The meshes added to [`Meshes`], parallel to [`GltfScene::meshes`].
    pub meshes: Vec<MeshHandle>,
    /// The textures added to [`Textures`], parallel to [`GltfScene::textures`].
    pub textures: Vec<TextureHandle>,
}

/// Spawns a scene: meshes go into [`Meshes`], textures into [`Textures`]
/// (both created if missing). Every node becomes an entity with its local
/// [`Transform`] and [`GltfNode`], a child (`ChildOf`) of its parent's entity.
/// What a node holds hangs below it as child entities at the identity: each
/// drawable primitive ([`MeshHandle`], [`PhongMaterial`](crate::PhongMaterial)
/// and, when textured, [`BaseColorTexture`]; for a material that is not
/// `doubleSided`, [`SingleSided`]), its light (the light component
/// and [`GltfLight`]) and its camera ([`Camera`](crate::Camera)); these carry the node's
/// [`GltfNode`] too. Moving a node's entity moves all of it, in the same
/// frame. A framing camera (when the file has none) is a root entity.
/// A game loads a level with this one call.
pub fn spawn_scene(world: &mut World, scene: &GltfScene, options: &SpawnOptions) -> Spawned {
    let mut out = Spawned::default();
    if let Some(ev) = options.ev100 {
        world.get_resource_or_insert_with(LightingSettings::default).exposure = exposure_from_ev100(ev);
    }
    let meshes: Vec<MeshHandle> = {
        let mut store = world.get_resource_or_insert_with(Meshes::default);
        scene.meshes.iter().map(|m| store.add(m.clone())).collect()
    };
    let textures: Vec<TextureHandle> = {
        let mut store = world.get_resource_or_insert_with(Textures::default);
        scene.textures.iter().map(|t| store.add(t.clone())).collect()
    };
    // Parents come before their children in `scene.nodes`.
    let mut by_node: HashMap<usize, Entity> = HashMap::with_capacity(scene.nodes.len());
    for n in &scene.nodes {
        let mut e = world.spawn((n.local, GltfNode(n.node)));
        if let Some(parent) = n.parent.and_then(|p| by_node.get(&p)) {
            e.insert(ChildOf(*parent));
        }
        by_node.insert(n.node, e.id());
        out.nodes.push(e.id());
    }
    let child_of = |node: usize| {
        let parent = by_node[&node];
        (Transform::IDENTITY, GltfNode(node), ChildOf(parent))
    };
    for o in &scene.objects {
        let material = &scene.materials[o.material];
        let mut e = world.spawn((meshes[o.mesh], material.phong, child_of(o.node)));
        if let Some(t) = o.texture {
            e.insert(BaseColorTexture(textures[t]));
        }
        if !material.double_sided {
            e.insert(SingleSided);
        }
        out.objects.push(e.id());
    }
    for l in &scene.lights {
        let base = (child_of(l.node), GltfLight(l.light));
        let id = match l.kind {
            LightKind::Directional(c) => world.spawn((c, base)).id(),
            LightKind::Point(c) => world.spawn((c, base)).id(),
            LightKind::Spot(c) => world.spawn((c, base)).id(),
        };
        out.lights.push(id);
    }
    if let Some(i) = options.camera {
        let id = match scene.cameras.get(i) {
            Some(c) => world.spawn((c.camera, child_of(c.node))).id(),
            None => {
                out.framing_camera = true;
                let (c, t) = scene.framing_camera(options.aspect);
                world.spawn((c, t)).id()
            }
        };
        out.camera = Some(id);
    }
    out.meshes = meshes;
    out.textures = textures;
    out
}

/// Unloads what [`spawn_scene`] created: despawns its entities (children
/// with their parents) and removes its meshes and textures from [`Meshes`]
/// and [`Textures`], so the renderer frees their GPU memory on its next
/// frame. Entities the game already despawned are skipped; nothing else in
/// the world is touched.
///
/// ```
/// use bevy_ecs::world::World;
/// use lantern::gltf::{self, GltfNode, SpawnOptions};
/// use lantern::{Meshes, PhongMaterial};
///
/// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/assets/spot-gallery.gltf");
/// let scene = gltf::load(path).unwrap();
/// let mut world = World::new();
/// let spawned = gltf::spawn_scene(&mut world, &scene, &SpawnOptions::default());
/// assert!(world.query::<&PhongMaterial>().iter(&world).count() > 0);
/// gltf::despawn_scene(&mut world, &spawned);
/// assert_eq!(world.query::<&GltfNode>().iter(&world).count(), 0);
/// assert!(world.resource::<Meshes>().is_empty());
/// ```
pub fn despawn_scene(world: &mut World, spawned: &Spawned) {
    let roots = spawned.nodes.iter().chain(&spawned.objects).chain(&spawned.lights);
    for &e in roots.chain(spawned.camera.iter()) {
        if let Ok(entity) = world.get_entity_mut(e) {
            entity.despawn();
        }
    }
    if let Some(mut meshes) = world.get_resource_mut::<Meshes>() {
        for &m in &spawned.meshes {
            meshes.remove(m);
        }
    }
    if let Some(mut textures) = world.get_resource_mut::<Textures>() {
        for &t in &spawned.textures {
            textures.remove(t);
        }
    }
}
