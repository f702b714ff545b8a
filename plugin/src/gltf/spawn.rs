//! Turning a [`GltfScene`] into Lantern entities.

use super::{BLENDER_EV100, GltfScene, LightKind};
use crate::material::{BaseColorTexture, TextureHandle, Textures};
use crate::mesh::{MeshHandle, Meshes};
use crate::settings::{LightingSettings, exposure_from_ev100};
use crate::transform::{Camera, Transform};
use bevy_ecs::prelude::*;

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
    /// Drawables, parallel to [`GltfScene::objects`].
    pub objects: Vec<Entity>,
    /// Lights, parallel to [`GltfScene::lights`].
    pub lights: Vec<Entity>,
    /// The camera, if one was spawned.
    pub camera: Option<Entity>,
    /// Whether the camera frames the bounds because the file has none (or not camera `i`).
    pub framing_camera: bool,
}

/// Spawns a scene: meshes go into [`Meshes`], textures into [`Textures`]
/// (both created if missing), and each drawable becomes an entity with
/// [`MeshHandle`], [`Transform`], [`PhongMaterial`](crate::PhongMaterial) and, when
/// textured, [`BaseColorTexture`]. Lights get their component, a `Transform`,
/// [`GltfNode`] and [`GltfLight`]; the camera a [`Camera`] and `Transform`.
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
    for o in &scene.objects {
        let material = scene.materials[o.material].phong;
        let mut e = world.spawn((meshes[o.mesh], o.transform, material, GltfNode(o.node)));
        if let Some(t) = o.texture {
            e.insert(BaseColorTexture(textures[t]));
        }
        out.objects.push(e.id());
    }
    for l in &scene.lights {
        let base = (l.transform, GltfNode(l.node), GltfLight(l.light));
        let id = match l.kind {
            LightKind::Directional(c) => world.spawn((c, base)).id(),
            LightKind::Point(c) => world.spawn((c, base)).id(),
            LightKind::Spot(c) => world.spawn((c, base)).id(),
        };
        out.lights.push(id);
    }
    if let Some(i) = options.camera {
        let (camera, transform, node): (Camera, Transform, Option<usize>) = match scene.cameras.get(i) {
            Some(c) => (c.camera, c.transform, Some(c.node)),
            None => {
                out.framing_camera = true;
                let (c, t) = scene.framing_camera(options.aspect);
                (c, t, None)
            }
        };
        let mut e = world.spawn((camera, transform));
        if let Some(n) = node {
            e.insert(GltfNode(n));
        }
        out.camera = Some(e.id());
    }
    out
}
