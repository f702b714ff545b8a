//! Triangle meshes and the [`Meshes`] store.

use bevy_ecs::prelude::*;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

use crate::store::Store;

/// An indexed triangle list with per-vertex normals and texture coordinates.
///
/// The renderer uploads the triangles and vertices reordered so that the
/// vertex stage shades each vertex about once (Tipsify, then first-use vertex
/// order). The same triangles are drawn with the same windings, and the `Mesh`
/// itself is not changed. A fine mesh built row by row, such as
/// [`Mesh::plane`] at 192 subdivisions, otherwise has each vertex shaded
/// twice on lavapipe. That matters most for per-vertex shading, which
/// evaluates every light at each shading.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions, object space.
    pub positions: Vec<Vec3>,
    /// Vertex normals, object space (need not be unit; the shader renormalizes).
    pub normals: Vec<Vec3>,
    /// Triangle indices, three per triangle, counter-clockwise front faces.
    pub indices: Vec<u32>,
    /// Base-colour texture coordinates, one per vertex (glTF convention: `(0, 0)`
    /// is the image's top-left corner, `v` grows downwards). May be empty: a
    /// missing coordinate is `(0, 0)`, which only matters for textured materials.
    pub uvs: Vec<Vec2>,
}

impl Mesh {
    /// A square in the XZ plane, centred at the origin, facing +Y,
    /// split into `subdivisions × subdivisions` quads.
    pub fn plane(size: f32, subdivisions: u32) -> Self {
        let n = subdivisions.max(1);
        let mut mesh = Mesh::default();
        for j in 0..=n {
            for i in 0..=n {
                let u = i as f32 / n as f32 - 0.5;
                let v = j as f32 / n as f32 - 0.5;
                mesh.positions.push(Vec3::new(u * size, 0.0, v * size));
                mesh.normals.push(Vec3::Y);
                mesh.uvs.push(Vec2::new(u + 0.5, v + 0.5));
            }
        }
        let row = n + 1;
        for j in 0..n {
            for i in 0..n {
                let a = j * row + i;
                let (b, c, d) = (a + 1, a + row, a + row + 1);
                mesh.indices.extend_from_slice(&[a, c, b, b, c, d]);
            }
        }
        mesh
    }

    /// An axis-aligned cube of edge `size` centred at the origin, with flat faces.
    pub fn cube(size: f32) -> Self {
        let h = size * 0.5;
        let mut mesh = Mesh::default();
        let faces = [
            (Vec3::X, Vec3::Y),
            (Vec3::NEG_X, Vec3::Y),
            (Vec3::Y, Vec3::Z),
            (Vec3::NEG_Y, Vec3::Z),
            (Vec3::Z, Vec3::Y),
            (Vec3::NEG_Z, Vec3::Y),
        ];
        for (normal, up) in faces {
            let right = up.cross(normal);
            let base = mesh.positions.len() as u32;
            for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                mesh.positions.push((normal + right * su + up * sv) * h);
                mesh.normals.push(normal);
                mesh.uvs.push(Vec2::new((su + 1.0) * 0.5, (1.0 - sv) * 0.5));
            }
            mesh.indices
                .extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
        }
        mesh
    }

    /// A UV sphere of `radius` with `sectors` segments around Y and `stacks`
    /// from pole to pole (the tessellation; both are clamped to at least 3 and 2).
    pub fn uv_sphere(radius: f32, sectors: u32, stacks: u32) -> Self {
        let (sectors, stacks) = (sectors.max(3), stacks.max(2));
        let mut mesh = Mesh::default();
        for j in 0..=stacks {
            let theta = PI * j as f32 / stacks as f32;
            for i in 0..=sectors {
                let phi = 2.0 * PI * i as f32 / sectors as f32;
                let n = Vec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin());
                mesh.positions.push(n * radius);
                mesh.normals.push(n);
                mesh.uvs
                    .push(Vec2::new(i as f32 / sectors as f32, j as f32 / stacks as f32));
            }
        }
        let row = sectors + 1;
        for j in 0..stacks {
            for i in 0..sectors {
                let a = j * row + i;
                let (b, c, d) = (a + 1, a + row, a + row + 1);
                if j != 0 {
                    mesh.indices.extend_from_slice(&[a, c, b]);
                }
                if j != stacks - 1 {
                    mesh.indices.extend_from_slice(&[b, c, d]);
                }
            }
        }
        mesh
    }

    /// World-independent bounds of the positions: `(min, max)`, or `None` when empty.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let first = *self.positions.first()?;
        Some(
            self.positions
                .iter()
                .fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p))),
        )
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
}

crate::store::store_handle!(
    /// Refers to a mesh stored in [`Meshes`]. Put it on an entity together with a
    /// [`PhongMaterial`](crate::PhongMaterial) to draw it; it requires a
    /// [`Transform`](crate::Transform) (the identity when none is given) and is
    /// drawn at the entity's `GlobalTransform`. A handle whose mesh was removed
    /// draws nothing.
    #[derive(Component)]
    #[require(crate::transform::Transform)]
    MeshHandle
);

/// Every mesh the world can draw ([`Store::add`], [`Store::remove`], [`Store::get`]).
/// A mesh is uploaded to the GPU the first frame after it is added, and its GPU
/// buffers are freed the first frame after it is removed.
pub type Meshes = Store<Mesh, MeshHandle>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builders_are_consistent() {
        for mesh in [Mesh::plane(2.0, 4), Mesh::cube(1.0), Mesh::uv_sphere(1.0, 16, 8)] {
            assert_eq!(mesh.positions.len(), mesh.normals.len());
            assert_eq!(mesh.positions.len(), mesh.uvs.len());
            assert!(
                mesh.uvs
                    .iter()
                    .all(|uv| (0.0..=1.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y))
            );
            assert_eq!(mesh.indices.len() % 3, 0);
            assert!(mesh.indices.iter().all(|&i| (i as usize) < mesh.positions.len()));
            // Counter-clockwise triangles face along their vertex normals.
            for t in mesh.indices.chunks(3) {
                let [a, b, c] = [0, 1, 2].map(|k| mesh.positions[t[k] as usize]);
                let face = (b - a).cross(c - a);
                let n = mesh.normals[t[0] as usize] + mesh.normals[t[1] as usize] + mesh.normals[t[2] as usize];
                assert!(face.dot(n) > 0.0, "triangle {t:?} winds against its normals");
            }
        }
        assert_eq!(Mesh::plane(1.0, 3).triangle_count(), 18);
        assert_eq!(Mesh::cube(1.0).triangle_count(), 12);
    }
}
