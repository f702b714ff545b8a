//! Levels from glTF files, marked up by node names.
//!
//! A node's name is a role, optionally followed by `key=value` settings
//! separated by spaces (`chain_0 amplitude=0.4 period=3.5`). Tiles are nodes
//! whose translation is the tile centre (`(col, 0, −row)`):
//!
//! | name | meaning |
//! |---|---|
//! | `floor_*` | a floor tile |
//! | `start` | the floor tile the player starts on |
//! | `exit` | the exit tile |
//! | `shrine_*` | a shrine (refills the lantern) |
//! | `hazard_pit_*`, `hazard_water_*`, `hazard_spikes_*` | hazards |
//! | `torch_*` | a node whose point light flickers and sways |
//! | `lighthouse_* speed=W` | a head that turns about +Y at W rad/s; its child spot light is the beam |
//! | `guard_* speed=V` | a guard walking to the node `guard_*_end` and back at V units/s; his child spot is the lamp |
//! | `chain_* amplitude=A period=T phase=P` | a pivot swinging about +X; the lamp hangs below it, a child |
//! | `level difficulty=D` | optional: the difficulty knobs ([`Params::for_difficulty`]), default 3 |
//!
//! Every cell of the grid that no tile names is a pit. The file's lights are
//! spawned as they are (Lantern's importer, exposure left at 1: the file's
//! `color × intensity` is the light's unitless colour); the game adds the
//! moon, the ambient term and the player.

use super::*;
use lantern::gltf::GltfScene;
use std::collections::HashMap;

/// A node name split into its role and settings.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeName<'a> {
    /// The first word.
    pub role: &'a str,
    /// `key=value` settings that parse as numbers.
    pub settings: Vec<(&'a str, f32)>,
}

impl<'a> NodeName<'a> {
    /// Splits `name`; settings that are not `key=number` are ignored.
    pub fn parse(name: &'a str) -> Self {
        let mut words = name.split_whitespace();
        let role = words.next().unwrap_or("");
        let settings = words
            .filter_map(|w| {
                let (k, v) = w.split_once('=')?;
                Some((k, v.parse::<f32>().ok().filter(|v| v.is_finite())?))
            })
            .collect();
        Self { role, settings }
    }

    /// The setting `key`, or `default`.
    pub fn get(&self, key: &str, default: f32) -> f32 {
        self.settings
            .iter()
            .find(|(k, _)| *k == key)
            .map_or(default, |(_, v)| *v)
    }
}

/// The animated nodes of a glTF level: which node is which rig or torch.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GltfRigs {
    /// Index into `GltfScene::nodes` of each rig's node, with its motion.
    pub spots: Vec<(usize, Spot)>,
    /// Index into `GltfScene::nodes` of each torch node, with its noise key.
    pub torches: Vec<(usize, u64)>,
}

/// World transforms of every node, parents composed in.
fn world_transforms(scene: &GltfScene) -> Vec<Transform> {
    let mut by_node: HashMap<usize, Transform> = HashMap::new();
    let mut out = Vec::with_capacity(scene.nodes.len());
    for n in &scene.nodes {
        let parent = n.parent.and_then(|p| by_node.get(&p)).copied();
        let world = parent.map_or(n.local, |p| p.mul_transform(n.local));
        by_node.insert(n.node, world);
        out.push(world);
    }
    out
}

fn tile_role(role: &str) -> Option<Tile> {
    Some(match role {
        "start" => Tile::Floor,
        "exit" => Tile::Exit,
        r if r.starts_with("floor_") => Tile::Floor,
        r if r.starts_with("shrine_") => Tile::Shrine,
        r if r.starts_with("hazard_pit_") => Tile::Hazard(Hazard::Pit),
        r if r.starts_with("hazard_water_") => Tile::Hazard(Hazard::Water),
        r if r.starts_with("hazard_spikes_") => Tile::Hazard(Hazard::Spikes),
        _ => return None,
    })
}

/// Reads the level a glTF scene describes; `name` is for the HUD.
pub fn from_scene(scene: &GltfScene, name: &str) -> Result<(Level, GltfRigs), LevelError> {
    let world = world_transforms(scene);
    let names: Vec<NodeName> = scene
        .nodes
        .iter()
        .map(|n| NodeName::parse(n.name.as_deref().unwrap_or("")))
        .collect();
    let mut tiles = Vec::new();
    let (mut start, mut exit, mut difficulty) = (None, None, 3);
    for (i, n) in names.iter().enumerate() {
        if n.role == "level" {
            difficulty = n.get("difficulty", 3.0).clamp(1.0, 3.0) as u32;
        }
        let Some(tile) = tile_role(n.role) else { continue };
        let p = world[i].translation;
        let at = tile_of(p);
        if at.x < 0 || at.y < 0 || at.x > 4096 || at.y > 4096 {
            return Err(LevelError::Gltf(format!(
                "tile node {:?} at {p} is off the grid (tiles need col, row in 0..=4096)",
                n.role
            )));
        }
        match n.role {
            "start" => start = Some(at),
            "exit" => exit = Some(at),
            _ => {}
        }
        tiles.push((at, tile));
    }
    let start = start.ok_or_else(|| LevelError::Gltf("no node named `start`".into()))?;
    let exit = exit.ok_or_else(|| LevelError::Gltf("no node named `exit`".into()))?;
    let width = tiles.iter().map(|(t, _)| t.x).max().unwrap_or(0) + 1;
    let rows = tiles.iter().map(|(t, _)| t.y).max().unwrap_or(0) + 1;
    let mut grid = Grid::new(width, rows, Tile::Hazard(Hazard::Pit));
    for (t, tile) in tiles {
        grid.set(t, tile);
    }
    let rigs = rigs(&names, &world)?;
    let level = Level {
        name: name.to_string(),
        grid,
        start,
        exit,
        path: Vec::new(),
        spot_tiles: Vec::new(),
        torches: Vec::new(),
        spots: rigs.spots.iter().map(|(_, s)| *s).collect(),
        params: Params::for_difficulty(difficulty),
    };
    Ok((level, rigs))
}

fn rigs(names: &[NodeName], world: &[Transform]) -> Result<GltfRigs, LevelError> {
    let mut out = GltfRigs::default();
    for (i, n) in names.iter().enumerate() {
        let t = world[i];
        let spot = if n.role.starts_with("torch_") {
            out.torches.push((i, crate::rng::mix(i as u64 + 1)));
            continue;
        } else if n.role.starts_with("lighthouse_") {
            let (yaw, _, _) = t.rotation.to_euler(glam::EulerRot::YXZ);
            Spot::Lighthouse(Lighthouse {
                base: t.translation * Vec3::new(1.0, 0.0, 1.0),
                height: t.translation.y,
                reach: 0.0,
                speed: n.get("speed", 1.0),
                phase: yaw,
            })
        } else if n.role.starts_with("guard_") && !n.role.ends_with("_end") {
            let end = format!("{}_end", n.role);
            let to = names
                .iter()
                .position(|m| m.role == end)
                .ok_or_else(|| LevelError::Gltf(format!("guard node {:?} has no node {end:?}", n.role)))?;
            Spot::Guard(Guard {
                from: t.translation,
                to: world[to].translation,
                speed: n.get("speed", 1.2).max(0.05),
                aim: Vec3::ZERO,
            })
        } else if n.role.starts_with("chain_") {
            Spot::Chain(Chain {
                anchor: t.translation,
                length: 0.0,
                amplitude: n.get("amplitude", 0.4),
                period: n.get("period", 3.5).max(0.1),
                phase: n.get("phase", 0.0),
            })
        } else {
            continue;
        };
        out.spots.push((i, spot));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_split_into_role_and_settings() {
        let n = NodeName::parse("chain_0 amplitude=0.4 period=3.5 bogus=x junk");
        assert_eq!(n.role, "chain_0");
        assert_eq!(n.settings, vec![("amplitude", 0.4), ("period", 3.5)]);
        assert_eq!(n.get("phase", 1.0), 1.0);
        assert_eq!(NodeName::parse("").role, "");
    }
}
