//! Spawning a level: its meshes and lights (from a [`Level`] or a glTF
//! file), the player with the lantern, the following camera, the moon and
//! the fireflies.

use crate::game::*;
use crate::kit::Kit;
use crate::level::gltf::GltfRigs;
use crate::level::{Hazard, Level, Spot, Tile, TorchKind, tile_center};
use crate::lights;
use bevy_ecs::prelude::*;
use glam::Vec3;
use lantern::gltf::{GltfScene, SpawnOptions};
use lantern::prelude::*;

/// The lantern's colour with a full tank, and where the player holds it.
pub const LANTERN_COLOR: Vec3 = Vec3::new(0.06, 0.045, 0.027);
/// Where the lantern hangs relative to the player's feet (low, in front).
pub const LANTERN_OFFSET: Vec3 = Vec3::new(0.0, 0.4, 0.2);
/// The lantern's range.
pub const LANTERN_RANGE: f32 = 1.4;

/// Where a level comes from.
#[derive(Clone, Debug)]
pub enum LevelSource {
    /// Generated from a seed.
    Generated(Level),
    /// Read from a glTF file.
    Gltf {
        /// The level read from the node names.
        level: Level,
        /// Which nodes move.
        rigs: GltfRigs,
        /// The imported scene.
        scene: Box<GltfScene>,
    },
}

impl LevelSource {
    /// The level.
    pub fn level(&self) -> &Level {
        match self {
            LevelSource::Generated(l) => l,
            LevelSource::Gltf { level, .. } => level,
        }
    }
}

/// What [`spawn_level`] put in the world.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct SpawnReport {
    /// Path lights (torches, shrine and exit lights, spots).
    pub path_lights: usize,
    /// Fireflies.
    pub fireflies: usize,
    /// Each firefly's intensity.
    pub firefly_intensity: f32,
}

/// The materials of a generated level.
pub mod palette {
    use super::*;
    /// Floor stone.
    pub fn stone() -> PhongMaterial {
        PhongMaterial::glossy(Vec3::new(0.42, 0.38, 0.33), 0.08, 12.0)
    }
    /// Shrine stone.
    pub fn shrine() -> PhongMaterial {
        PhongMaterial::glossy(Vec3::new(0.35, 0.45, 0.6), 0.15, 24.0)
    }
    /// Exit stone.
    pub fn exit() -> PhongMaterial {
        PhongMaterial::glossy(Vec3::new(0.35, 0.52, 0.38), 0.1, 16.0)
    }
    /// The bottom of a pit.
    pub fn pit() -> PhongMaterial {
        PhongMaterial::matte(Vec3::splat(0.015))
    }
    /// Dark water.
    pub fn water() -> PhongMaterial {
        PhongMaterial::glossy(Vec3::new(0.03, 0.07, 0.12), 0.5, 80.0)
    }
    /// Spikes.
    pub fn spikes() -> PhongMaterial {
        PhongMaterial::glossy(Vec3::new(0.4, 0.33, 0.3), 0.45, 40.0)
    }
    /// The bed the spikes stand in.
    pub fn spike_bed() -> PhongMaterial {
        PhongMaterial::matte(Vec3::new(0.12, 0.1, 0.09))
    }
    /// Wooden poles and beams.
    pub fn wood() -> PhongMaterial {
        PhongMaterial::matte(Vec3::new(0.3, 0.2, 0.12))
    }
    /// Torch bowls, lamp housings: pale, so the flame right above them glows.
    pub fn ember() -> PhongMaterial {
        PhongMaterial::matte(Vec3::new(1.0, 0.75, 0.45))
    }
    /// The guard's coat.
    pub fn guard() -> PhongMaterial {
        PhongMaterial::glossy(Vec3::new(0.2, 0.25, 0.45), 0.2, 20.0)
    }
    /// Iron.
    pub fn iron() -> PhongMaterial {
        PhongMaterial::glossy(Vec3::splat(0.3), 0.4, 30.0)
    }
    /// The player's cloak.
    pub fn cloak() -> PhongMaterial {
        PhongMaterial::glossy(Vec3::new(0.75, 0.16, 0.1), 0.15, 16.0)
    }
}

fn add_mesh(world: &mut World, kit: Kit, material: PhongMaterial, t: Transform) -> Option<Entity> {
    if kit.is_empty() {
        return None;
    }
    let h = world.resource_mut::<Meshes>().add(kit.0);
    // Every kit shape is closed or seen only from the front (the kit's
    // triangles wind counter-clockwise towards their normals; its tests check).
    Some(world.spawn((h, material, t, SingleSided)).id())
}

/// Spawns everything for `source` and inserts [`CurrentLevel`], [`GameState`] and [`SpawnReport`].
pub fn spawn_level(world: &mut World, source: &LevelSource, cfg: &GameConfig) -> SpawnReport {
    let level = source.level().clone();
    let mut report = match source {
        LevelSource::Generated(l) => spawn_generated(world, l, cfg),
        LevelSource::Gltf { rigs, scene, .. } => spawn_gltf(world, scene, rigs, cfg),
    };
    spawn_player(world, &level);
    world.spawn((
        Moon,
        lights::moon_light(level.params.moon.0),
        Transform::IDENTITY.looking_to(lights::MOON_DIRECTION, Vec3::Y),
    ));
    world.insert_resource(AmbientLight {
        color: Vec3::splat(level.params.ambient.0),
    });
    report.fireflies = cfg.fireflies;
    report.firefly_intensity = lights::spawn_fireflies(world, &level.grid, cfg.fireflies, cfg.seed);
    world.insert_resource(GameState::new(&level.params));
    world.insert_resource(CurrentLevel(level));
    world.insert_resource(report);
    report
}

fn spawn_player(world: &mut World, level: &Level) {
    let start = tile_center(level.start);
    let player = world
        .spawn((Player::at(level.start), Transform::from_translation(start)))
        .id();
    let mut body = Kit::default();
    body.cuboid(Vec3::new(-0.17, 0.0, -0.14), Vec3::new(0.17, 0.62, 0.14));
    body.cuboid(Vec3::new(-0.12, 0.64, -0.12), Vec3::new(0.12, 0.88, 0.12));
    if let Some(e) = add_mesh(world, body, palette::cloak(), Transform::IDENTITY) {
        world.entity_mut(e).insert(ChildOf(player));
    }
    let lantern = world
        .spawn((
            Lantern { color: LANTERN_COLOR },
            PointLight::new(LANTERN_COLOR).with_range(LANTERN_RANGE),
            Transform::from_translation(LANTERN_OFFSET),
            ChildOf(player),
        ))
        .id();
    let mut cup = Kit::default();
    cup.cuboid(Vec3::new(-0.05, -0.12, -0.05), Vec3::new(0.05, -0.06, 0.05));
    if let Some(e) = add_mesh(world, cup, palette::ember(), Transform::IDENTITY) {
        world.entity_mut(e).insert(ChildOf(lantern));
    }
    world.spawn((
        Camera::perspective(55f32.to_radians(), 0.1, 60.0),
        FollowCamera,
        crate::player::camera_pose(start),
    ));
}

/// The static geometry of the tiles, one mesh per material.
fn spawn_tiles(world: &mut World, level: &Level) {
    let (mut stone, mut shrine, mut exit) = (Kit::default(), Kit::default(), Kit::default());
    let (mut pit, mut water, mut spikes, mut bed) = (Kit::default(), Kit::default(), Kit::default(), Kit::default());
    for (t, tile) in level.grid.iter() {
        let c = tile_center(t);
        let slab = |k: &mut Kit| k.cuboid(c + Vec3::new(-0.48, -1.2, -0.48), c + Vec3::new(0.48, 0.0, 0.48));
        match tile {
            Tile::Floor => slab(&mut stone),
            Tile::Shrine => {
                slab(&mut stone);
                shrine.cuboid(c + Vec3::new(-0.16, 0.0, -0.16), c + Vec3::new(0.16, 0.45, 0.16));
            }
            Tile::Exit => {
                slab(&mut exit);
                for x in [-0.46, 0.36] {
                    stone.cuboid(c + Vec3::new(x, 0.0, -0.05), c + Vec3::new(x + 0.1, 1.7, 0.05));
                }
                stone.cuboid(c + Vec3::new(-0.56, 1.7, -0.07), c + Vec3::new(0.56, 1.86, 0.07));
            }
            Tile::Hazard(Hazard::Pit) => pit.top(c - Vec3::Y * 1.4, 0.5),
            Tile::Hazard(Hazard::Water) => water.top(c - Vec3::Y * 0.22, 0.5),
            Tile::Hazard(Hazard::Spikes) => {
                bed.top(c - Vec3::Y * 0.3, 0.5);
                for (dx, dz) in [(-0.24, -0.24), (0.24, -0.24), (0.24, 0.24), (-0.24, 0.24)] {
                    spikes.pyramid(c + Vec3::new(dx, -0.3, dz), 0.13, 0.5);
                }
            }
        }
    }
    for (kit, m) in [
        (stone, palette::stone()),
        (shrine, palette::shrine()),
        (exit, palette::exit()),
        (pit, palette::pit()),
        (water, palette::water()),
        (spikes, palette::spikes()),
        (bed, palette::spike_bed()),
    ] {
        add_mesh(world, kit, m, Transform::IDENTITY);
    }
}

fn spawn_generated(world: &mut World, level: &Level, cfg: &GameConfig) -> SpawnReport {
    spawn_tiles(world, level);
    let mut report = SpawnReport::default();
    let (mut wood, mut ember) = (Kit::default(), Kit::default());
    for torch in &level.torches {
        let p = torch.position;
        if torch.animated() {
            wood.cuboid(
                Vec3::new(p.x - 0.04, -0.4, p.z - 0.04),
                Vec3::new(p.x + 0.04, p.y - 0.16, p.z + 0.04),
            );
            ember.cuboid(p + Vec3::new(-0.08, -0.16, -0.08), p + Vec3::new(0.08, -0.1, 0.08));
        }
        if !cfg.path_lights {
            continue;
        }
        let light = PointLight::new(torch.color).with_range(torch.range);
        let mut e = world.spawn((light, Transform::from_translation(p), PathLight));
        if matches!(torch.kind, TorchKind::Torch | TorchKind::Post) {
            e.insert((
                Flicker {
                    color: torch.color,
                    key: torch.key,
                },
                Sway {
                    rest: p,
                    key: torch.key,
                },
            ));
        }
        report.path_lights += 1;
    }
    for spot in &level.spots {
        spawn_rig(world, spot, &mut wood, cfg.path_lights);
        report.path_lights += cfg.path_lights as usize;
    }
    add_mesh(world, wood, palette::wood(), Transform::IDENTITY);
    add_mesh(world, ember, palette::ember(), Transform::IDENTITY);
    report
}

/// A rig entity (animated by [`Rig`]) with its meshes and, when lit, its spot light.
fn spawn_rig(world: &mut World, spot: &Spot, statics: &mut Kit, lit: bool) {
    let rig = world.spawn((Rig(*spot), spot.rig(0.0))).id();
    let mut moving = Kit::default();
    let mut rig_material = palette::stone();
    match spot {
        Spot::Lighthouse(l) => {
            let b = l.base;
            statics.cuboid(
                b + Vec3::new(-0.32, -0.5, -0.32),
                b + Vec3::new(0.32, l.height - 0.3, 0.32),
            );
            moving.cuboid(Vec3::splat(-0.26), Vec3::splat(0.26));
        }
        Spot::Guard(g) => {
            let (lo, hi) = (g.from.min(g.to), g.from.max(g.to));
            statics.cuboid(lo + Vec3::new(-0.22, -1.2, -0.3), hi + Vec3::new(0.22, 0.02, 0.3));
            moving.cuboid(Vec3::new(-0.2, 0.02, -0.15), Vec3::new(0.2, 0.95, 0.15));
            moving.cuboid(Vec3::new(-0.13, 0.97, -0.13), Vec3::new(0.13, 1.22, 0.13));
            rig_material = palette::guard();
        }
        Spot::Chain(c) => {
            let a = c.anchor;
            for x in [-1.3, 1.3] {
                statics.cuboid(
                    a + Vec3::new(x - 0.06, -a.y - 0.5, -0.06),
                    a + Vec3::new(x + 0.06, 0.1, 0.06),
                );
            }
            statics.cuboid(a + Vec3::new(-1.36, 0.1, -0.07), a + Vec3::new(1.36, 0.24, 0.07));
            moving.cuboid(Vec3::new(-0.025, -c.length, -0.025), Vec3::new(0.025, 0.0, 0.025));
            rig_material = palette::iron();
        }
    }
    if let Some(e) = add_mesh(world, moving, rig_material, Transform::IDENTITY) {
        world.entity_mut(e).insert(ChildOf(rig));
    }
    let look = spot.look();
    let mut lamp = world.spawn((spot.lamp_local(), ChildOf(rig)));
    if lit {
        lamp.insert((
            SpotLight::new(look.color)
                .with_angles(look.inner, look.outer)
                .with_range(look.range),
            PathLight,
        ));
    }
    let lamp = lamp.id();
    if !matches!(spot, Spot::Lighthouse(_)) {
        let mut housing = Kit::default();
        housing.cuboid(Vec3::new(-0.08, -0.08, 0.03), Vec3::new(0.08, 0.08, 0.18));
        if let Some(e) = add_mesh(world, housing, palette::ember(), Transform::IDENTITY) {
            world.entity_mut(e).insert(ChildOf(lamp));
        }
    }
}

fn spawn_gltf(world: &mut World, scene: &GltfScene, rigs: &GltfRigs, cfg: &GameConfig) -> SpawnReport {
    let options = SpawnOptions {
        ev100: None,
        camera: None,
        ..SpawnOptions::default()
    };
    let spawned = lantern::gltf::spawn_scene(world, scene, &options);
    let mut report = SpawnReport::default();
    for (i, light) in scene.lights.iter().enumerate() {
        let e = spawned.lights[i];
        if !cfg.path_lights {
            world.entity_mut(e).despawn();
            continue;
        }
        world.entity_mut(e).insert(PathLight);
        report.path_lights += 1;
        let torch = rigs.torches.iter().find(|(n, _)| scene.nodes[*n].node == light.node);
        if let (Some(&(_, key)), lantern::gltf::LightKind::Point(p)) = (torch, light.kind) {
            world.entity_mut(e).insert(Flicker { color: p.diffuse, key });
        }
    }
    for &(n, key) in &rigs.torches {
        let rest = scene.nodes[n].local.translation;
        world.entity_mut(spawned.nodes[n]).insert(Sway { rest, key });
    }
    for &(n, spot) in &rigs.spots {
        world.entity_mut(spawned.nodes[n]).insert(Rig(spot));
    }
    report
}
