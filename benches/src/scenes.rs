//! The speed-against-error report's scenes, and re-tessellation of any
//! scene's meshes.
//!
//! Three scenes share a 60 × 60 floor with 25 spheres (glossy and matte in
//! turn, so both specular pipeline variants are drawn) seen from above; the
//! fourth is `tests/assets/lamp-room.glb` through the glTF importer. Every
//! light carries a [`Wobble`], so lights move every frame while the CPU
//! stages are timed; [`pose`] puts them back at one fixed pose for the frame
//! that is compared with the reference.
//!
//! [`set_tessellation`] swaps every drawable's mesh for one subdivided
//! `level` times (each level splits every triangle into four at its edge
//! midpoints), so per-vertex shading can be measured at several densities on
//! any scene, the imported one included.

use crate::{Tick, Wobble, wobble};
use bevy_app::{App, Update};
use bevy_ecs::prelude::*;
use glam::Vec3;
use lantern::prelude::*;
use lantern::{GpuContext, Mesh};
use std::collections::HashMap;

/// The frame time at which the compared frame is rendered (see [`pose`]).
pub const POSE_TIME: f32 = 1.0;

/// One of the report's scenes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ReportScene {
    /// 1,024 small point lights (range 1.2× their spacing) just above the floor.
    ManySmall,
    /// 8 bright point lights of infinite range, 4–7 above the floor.
    FewLarge,
    /// 192 spot lights of infinite range pointing down at the floor, and 4 small point lights.
    SpotHeavy,
    /// `tests/assets/lamp-room.glb`: a point, a spot and a directional light, a textured floor.
    LampRoom,
}

impl ReportScene {
    /// Every scene, in report order.
    pub const ALL: [Self; 4] = [Self::ManySmall, Self::FewLarge, Self::SpotHeavy, Self::LampRoom];

    /// Short name (CSV and file names).
    pub fn name(self) -> &'static str {
        match self {
            Self::ManySmall => "many-small",
            Self::FewLarge => "few-large",
            Self::SpotHeavy => "spot-heavy",
            Self::LampRoom => "lamp-room",
        }
    }

    /// One line saying what is in it.
    pub fn description(self) -> &'static str {
        match self {
            Self::ManySmall => {
                "1,024 moving point lights of range 2.1 (1.2× their spacing) 0.4–0.9 above a 60 × 60 floor with 25 \
                 spheres"
            }
            Self::FewLarge => "8 moving point lights of infinite range and intensity 12, 4–7 above the same floor",
            Self::SpotHeavy => {
                "192 moving spot lights of infinite range (outer 0.25–0.55 rad, every fifth with inner == outer, \
                 intensity 6–30) 5–6 above the floor, and 4 point lights of range 6"
            }
            Self::LampRoom => {
                "`tests/assets/lamp-room.glb` through the importer (Blender export, photometric units, \
                 `BLENDER_EV100` exposure): a point light of infinite range, a spot light, a directional moon, a \
                 textured floor"
            }
        }
    }

    /// Whether any light has infinite range, so that `E_min` can change anything.
    pub fn has_unranged_lights(self) -> bool {
        !matches!(self, Self::ManySmall)
    }

    /// Builds the scene on `ctx`, rendering at `width × height` without AOVs.
    pub fn build(self, ctx: &GpuContext, width: u32, height: u32) -> App {
        let mut app = App::new();
        app.insert_resource(ctx.clone());
        app.add_plugins(LanternPlugin::headless(width, height))
            .init_resource::<Tick>()
            .add_systems(Update, wobble);
        match self {
            Self::ManySmall => floor(&mut app, |w| many_small(w, 1024)),
            Self::FewLarge => floor(&mut app, few_large),
            Self::SpotHeavy => floor(&mut app, spot_heavy),
            Self::LampRoom => lamp_room(&mut app, width as f32 / height as f32),
        }
        app
    }
}

/// Sets the motion clock so that the next `app.update()` puts every light at
/// its pose for time `t` (the motion system advances the clock first).
pub fn pose(app: &mut App, t: f32) {
    app.world_mut().resource_mut::<Tick>().0 = t - 1.0 / 60.0;
}

/// The floor, the spheres, the camera; then `lights` spawns the lights.
fn floor(app: &mut App, lights: impl FnOnce(&mut World)) {
    app.insert_resource(AmbientLight {
        color: Vec3::splat(0.02),
    });
    let world = app.world_mut();
    let plane = world.resource_mut::<Meshes>().add(Mesh::plane(60.0, 32));
    let ball = world.resource_mut::<Meshes>().add(Mesh::uv_sphere(1.0, 24, 12));
    world.spawn((
        plane,
        Transform::IDENTITY,
        PhongMaterial::glossy(Vec3::splat(0.7), 0.2, 16.0),
    ));
    for i in 0..25 {
        let (x, z) = ((i % 5) as f32 * 10.0 - 20.0, (i / 5) as f32 * 10.0 - 20.0);
        let material = if i % 2 == 0 {
            PhongMaterial::glossy(Vec3::new(0.8, 0.5, 0.3), 0.5, 64.0)
        } else {
            PhongMaterial::matte(Vec3::new(0.3, 0.6, 0.8))
        };
        world.spawn((ball, Transform::from_xyz(x, 1.0, z), material));
    }
    world.spawn((
        Camera::perspective(1.0, 0.1, 200.0),
        Transform::from_xyz(0.0, 18.0, 34.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    lights(world);
}

fn moving(rest: Vec3, i: usize) -> (Transform, Wobble) {
    (Transform::from_translation(rest), Wobble::new(rest, i as f32 * 0.618))
}

fn many_small(world: &mut World, count: usize) {
    let side = (count as f32).sqrt().ceil() as usize;
    let spacing = 56.0 / side as f32;
    for i in 0..count {
        let (gx, gz) = ((i % side) as f32, (i / side) as f32);
        let jitter = ((i * 2654435761) % 1000) as f32 / 1000.0 - 0.5;
        let p = Vec3::new(
            -28.0 + (gx + 0.5 + jitter * 0.5) * spacing,
            0.4 + jitter.abs(),
            -28.0 + (gz + 0.5) * spacing,
        );
        let c = Vec3::new(0.5 + (i % 3) as f32 * 0.5, 0.5 + (i % 5) as f32 * 0.25, 0.8);
        world.spawn((PointLight::new(c).with_range(spacing * 1.2), moving(p, i)));
    }
}

fn few_large(world: &mut World) {
    for i in 0..8 {
        let a = i as f32 * std::f32::consts::TAU / 8.0 + 0.3;
        let r = 8.0 + 5.0 * (i % 3) as f32;
        let p = Vec3::new(r * a.cos(), 4.0 + (i % 4) as f32, r * a.sin());
        let c = Vec3::new(1.0, 0.7 + 0.1 * (i % 3) as f32, 0.5 + 0.15 * (i % 4) as f32) * 12.0;
        world.spawn((PointLight::new(c), moving(p, i)));
    }
}

fn spot_heavy(world: &mut World) {
    let (nx, nz) = (16, 12);
    for i in 0..nx * nz {
        let (gx, gz) = ((i % nx) as f32, (i / nx) as f32);
        let h = ((i * 7919) % 100) as f32 / 100.0;
        let p = Vec3::new(-27.0 + gx * 3.6, 5.0 + h, -24.0 + gz * 4.2);
        let tilt = Vec3::new((h - 0.5) * 0.6, -1.0, ((i * 31 % 17) as f32 / 17.0 - 0.5) * 0.6);
        let outer = 0.25 + 0.3 * ((i * 13 % 11) as f32 / 10.0);
        let inner = if i % 5 == 0 { outer } else { outer * (0.3 + 0.6 * h) };
        let c = Vec3::new(0.4 + 0.6 * ((i % 3) as f32 / 2.0), 0.6, 1.0 - 0.5 * h) * (6.0 + 24.0 * h);
        let t = Transform::from_translation(p).looking_to(tilt, Vec3::Z);
        world.spawn((
            SpotLight::new(c).with_angles(inner, outer),
            t,
            Wobble::new(p, i as f32 * 0.618),
        ));
    }
    for i in 0..4 {
        let p = Vec3::new(-15.0 + 10.0 * i as f32, 1.5, 8.0);
        world.spawn((PointLight::new(Vec3::splat(1.5)).with_range(6.0), moving(p, i)));
    }
}

/// Where the report's glTF scene is.
pub fn lamp_room_path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/assets/lamp-room.glb")
}

fn lamp_room(app: &mut App, aspect: f32) {
    let scene = lantern::gltf::load(lamp_room_path()).expect("tests/assets/lamp-room.glb imports");
    let options = lantern::gltf::SpawnOptions {
        aspect,
        ..Default::default()
    };
    let spawned = lantern::gltf::spawn_scene(app.world_mut(), &scene, &options);
    for (i, &e) in spawned.lights.iter().enumerate() {
        // Each light hangs below its node at the identity: it wobbles around it.
        app.world_mut()
            .entity_mut(e)
            .insert(Wobble::new(Vec3::ZERO, i as f32 * 0.618));
    }
}

/// One subdivision level: every triangle split into four at its edge
/// midpoints (shared edges share their midpoint). Normals and texture
/// coordinates are averaged at the midpoints; positions stay on the flat
/// triangles, so only the vertex density changes.
pub fn subdivide(mesh: &Mesh) -> Mesh {
    let mut out = mesh.clone();
    out.indices.clear();
    let has_uv = mesh.uvs.len() == mesh.positions.len();
    let mut midpoints: HashMap<(u32, u32), u32> = HashMap::new();
    let mut mid = |out: &mut Mesh, a: u32, b: u32| -> u32 {
        *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
            let (a, b) = (a as usize, b as usize);
            out.positions.push((mesh.positions[a] + mesh.positions[b]) * 0.5);
            out.normals.push((mesh.normals[a] + mesh.normals[b]) * 0.5);
            if has_uv {
                out.uvs.push((mesh.uvs[a] + mesh.uvs[b]) * 0.5);
            }
            out.positions.len() as u32 - 1
        })
    };
    for t in mesh.indices.chunks_exact(3) {
        let (a, b, c) = (t[0], t[1], t[2]);
        let (ab, bc, ca) = (mid(&mut out, a, b), mid(&mut out, b, c), mid(&mut out, c, a));
        out.indices
            .extend_from_slice(&[a, ab, ca, ab, b, bc, ca, bc, c, ab, bc, ca]);
    }
    if !has_uv {
        out.uvs.clear();
    }
    out
}

/// What [`set_tessellation`] remembers: each drawable's original mesh and the
/// subdivided meshes made so far.
#[derive(Resource, Default)]
pub struct Tessellations {
    base: Vec<(Entity, MeshHandle)>,
    levels: HashMap<(MeshHandle, u32), MeshHandle>,
}

/// Draws every drawable with its original mesh subdivided `level` times
/// (0: the original). Subdivided meshes are made once and kept.
pub fn set_tessellation(app: &mut App, level: u32) {
    let world = app.world_mut();
    if !world.contains_resource::<Tessellations>() {
        let base: Vec<(Entity, MeshHandle)> = world
            .query::<(Entity, &MeshHandle)>()
            .iter(world)
            .map(|(e, h)| (e, *h))
            .collect();
        world.insert_resource(Tessellations {
            base,
            levels: HashMap::new(),
        });
    }
    world.resource_scope(|world, mut tess: Mut<Tessellations>| {
        let tess = &mut *tess;
        for &(entity, base) in &tess.base {
            let mut handle = base;
            for k in 1..=level {
                handle = match tess.levels.get(&(base, k)) {
                    Some(&h) => h,
                    None => {
                        let mut meshes = world.resource_mut::<Meshes>();
                        let finer = subdivide(meshes.get(handle).expect("mesh exists"));
                        let h = meshes.add(finer);
                        tess.levels.insert((base, k), h);
                        h
                    }
                };
            }
            world.entity_mut(entity).insert(handle);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subdividing_a_quad_gives_four_times_the_triangles_on_the_same_surface() {
        let quad = Mesh::plane(2.0, 1);
        let fine = subdivide(&subdivide(&quad));
        assert_eq!(fine.triangle_count(), quad.triangle_count() * 16);
        // A 2-level subdivided unit quad is the 4×4 grid: 25 distinct vertices.
        assert_eq!(fine.positions.len(), 25);
        assert_eq!(fine.bounds(), quad.bounds());
        assert!(fine.positions.iter().all(|p| p.y == 0.0));
        assert!(fine.normals.iter().all(|n| *n == Vec3::Y));
        assert_eq!(fine.uvs.len(), fine.positions.len());
        // Every triangle keeps the quad's winding (normal +Y).
        for t in fine.indices.chunks_exact(3) {
            let [a, b, c] = [0, 1, 2].map(|k| fine.positions[t[k] as usize]);
            assert!((b - a).cross(c - a).y > 0.0);
        }
    }
}
