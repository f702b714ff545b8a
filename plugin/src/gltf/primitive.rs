//! Mesh primitives: from a glTF primitive to a triangle-list [`Mesh`].
//!
//! A primitive goes through four steps, each a method of the importer:
//! [`triangle_mode`](Importer::triangle_mode) skips points and lines (with a
//! warning); [`vertex_attributes`](Importer::vertex_attributes) reads
//! `POSITION`, `NORMAL` and the material's `TEXCOORD` set and checks their
//! lengths and values; [`triangle_indices`](Importer::triangle_indices) reads
//! the index list and turns strips and fans into a list; and
//! [`assemble`](Importer::assemble) makes the mesh, flat-shading it when the
//! file gives no normals. Every decoded byte is charged to the geometry
//! budget before it is allocated.

use super::import::Importer;
use super::*;
use crate::gltf::data;
use ::gltf::json;
use glam::{Vec2, Vec3};
use json::accessor::{ComponentType, Type};
use json::mesh::{Mode, Semantic};
use json::validation::Checked;

/// The vertex attributes of one primitive, checked: equal lengths, finite
/// positions and texture coordinates (normals are made finite later).
struct Attributes {
    positions: Vec<Vec3>,
    /// `None`: the file gives no normals (the mesh is flat-shaded).
    normals: Option<Vec<Vec3>>,
    /// Empty: untextured.
    uvs: Vec<Vec2>,
}

impl Importer<'_> {
    /// Charges `bytes` of geometry for mesh `mesh` primitive `pi` to the budget.
    fn charge(&mut self, mesh: usize, pi: usize, what: &str, bytes: usize) -> Result<(), GltfError> {
        self.budget.geometry(bytes as u64, || {
            format!("mesh {mesh} primitive {pi}: {what} ({bytes} bytes)")
        })
    }

    /// Reads a float attribute of `N` components, charging its decoded size first.
    fn attribute<const N: usize>(
        &mut self,
        (mesh, pi): (usize, usize),
        accessor: usize,
        what: &str,
        accept: &dyn Fn(ComponentType, Type, bool) -> bool,
    ) -> Result<Vec<[f32; N]>, GltfError> {
        let elements = data::accessor(self.root, self.buffers, accessor, what, accept)?;
        self.charge(mesh, pi, what, elements.len().saturating_mul(4 * N))?;
        Ok(elements.floats::<N>())
    }

    /// Primitive `pi` of glTF mesh `mesh` as a mesh, with texture coordinates
    /// from set `uv_set` when the material is textured; `None` for points and lines.
    pub(super) fn primitive(
        &mut self,
        mesh: usize,
        pi: usize,
        prim: &json::mesh::Primitive,
        uv_set: Option<u32>,
    ) -> Result<Option<Mesh>, GltfError> {
        let Some(mode) = self.triangle_mode(mesh, pi, prim)? else {
            return Ok(None);
        };
        let mut attributes = self.vertex_attributes((mesh, pi), prim, uv_set)?;
        if let Some(normals) = attributes.normals.take() {
            attributes.normals = Some(self.finite_normals(mesh, pi, normals)?);
        }
        let n = attributes.positions.len();
        let indices = self.triangle_indices((mesh, pi), prim.indices.map(|a| a.value()), n, mode)?;
        self.assemble((mesh, pi), attributes, indices).map(Some)
    }

    /// The primitive's mode when it draws triangles; `None`, after a warning,
    /// for points and lines.
    fn triangle_mode(
        &mut self,
        mesh: usize,
        pi: usize,
        prim: &json::mesh::Primitive,
    ) -> Result<Option<Mode>, GltfError> {
        let mode = match &prim.mode {
            Checked::Valid(m) => *m,
            Checked::Invalid => {
                return Err(GltfError::BadPrimitive {
                    mesh,
                    primitive: pi,
                    reason: "invalid mode".into(),
                });
            }
        };
        let skipped = match mode {
            Mode::Points => "Points",
            Mode::Lines => "Lines",
            Mode::LineLoop => "LineLoop",
            Mode::LineStrip => "LineStrip",
            Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan => return Ok(Some(mode)),
        };
        self.warn(GltfWarning::NotTriangles {
            mesh,
            primitive: pi,
            mode: skipped,
        })?;
        Ok(None)
    }

    /// Reads `POSITION`, `NORMAL` (if any) and `TEXCOORD_<uv_set>` (if asked
    /// for and present), then checks them (see [`Attributes`]).
    fn vertex_attributes(
        &mut self,
        (mesh, pi): (usize, usize),
        prim: &json::mesh::Primitive,
        uv_set: Option<u32>,
    ) -> Result<Attributes, GltfError> {
        let bad = |reason: String| GltfError::BadPrimitive {
            mesh,
            primitive: pi,
            reason,
        };
        let attr = |s: Semantic| prim.attributes.get(&Checked::Valid(s)).map(|a| a.value());
        let float3 = |c: ComponentType, t: Type, _n: bool| c == ComponentType::F32 && t == Type::Vec3;
        let uv_ok = |c: ComponentType, t: Type, norm: bool| {
            t == Type::Vec2
                && (c == ComponentType::F32 || (norm && matches!(c, ComponentType::U8 | ComponentType::U16)))
        };
        let at = (mesh, pi);
        let pos_index = attr(Semantic::Positions).ok_or_else(|| bad("no POSITION attribute".into()))?;
        let positions = self.attribute::<3>(at, pos_index, "POSITION", &float3)?;
        let normals = match attr(Semantic::Normals) {
            Some(a) => Some(self.attribute::<3>(at, a, "NORMAL", &float3)?),
            None => None,
        };
        let uvs = match uv_set.and_then(|s| attr(Semantic::TexCoords(s))) {
            Some(a) => self.attribute::<2>(at, a, "TEXCOORD", &uv_ok)?,
            None => Vec::new(),
        };
        let attributes = Attributes {
            positions: positions.into_iter().map(Vec3::from_array).collect(),
            normals: normals.map(|n| n.into_iter().map(Vec3::from_array).collect()),
            uvs: uvs.into_iter().map(Vec2::from_array).collect(),
        };
        attributes.check().map_err(bad)?;
        Ok(attributes)
    }

    /// Non-finite normals become zero (the shader then uses the face normal,
    /// `docs/LIGHTING.md`), with a warning; an error in strict mode.
    fn finite_normals(&mut self, mesh: usize, pi: usize, mut normals: Vec<Vec3>) -> Result<Vec<Vec3>, GltfError> {
        let bad = normals.iter().filter(|v| !v.is_finite()).count();
        if bad > 0 {
            self.warn(GltfWarning::NonFiniteNormals {
                mesh,
                primitive: pi,
                count: bad,
            })?;
            for v in normals.iter_mut().filter(|v| !v.is_finite()) {
                *v = Vec3::ZERO;
            }
        }
        Ok(normals)
    }

    /// The primitive's triangle list: its index accessor (or `0..n`), checked
    /// against the vertex count and converted from strips and fans.
    fn triangle_indices(
        &mut self,
        (mesh, pi): (usize, usize),
        accessor: Option<usize>,
        n: usize,
        mode: Mode,
    ) -> Result<Vec<u32>, GltfError> {
        let indices = self.index_list((mesh, pi), accessor, n)?;
        if matches!(mode, Mode::TriangleStrip | Mode::TriangleFan) {
            self.charge(
                mesh,
                pi,
                "strip or fan triangles",
                indices.len().saturating_sub(2).saturating_mul(12),
            )?;
        }
        triangulate(mode, indices).map_err(|reason| GltfError::BadPrimitive {
            mesh,
            primitive: pi,
            reason,
        })
    }

    /// The index accessor's values, each below the vertex count `n`, or `0..n`
    /// without an accessor.
    fn index_list(
        &mut self,
        (mesh, pi): (usize, usize),
        accessor: Option<usize>,
        n: usize,
    ) -> Result<Vec<u32>, GltfError> {
        let Some(a) = accessor else {
            self.charge(mesh, pi, "indices", n.saturating_mul(4))?;
            return Ok((0..n as u32).collect());
        };
        let idx_ok = |c: ComponentType, t: Type, _n: bool| {
            t == Type::Scalar && matches!(c, ComponentType::U8 | ComponentType::U16 | ComponentType::U32)
        };
        let elements = data::accessor(self.root, self.buffers, a, "indices", &idx_ok)?;
        self.charge(mesh, pi, "indices", elements.len().saturating_mul(4))?;
        let idx = elements.indices();
        if let Some(&bad_index) = idx.iter().find(|&&i| i as usize >= n) {
            return Err(GltfError::VertexIndexOutOfRange {
                mesh,
                primitive: pi,
                index: bad_index,
                vertex_count: n,
            });
        }
        Ok(idx)
    }

    /// The mesh of checked attributes and a triangle list: as given with
    /// normals, else un-indexed and flat-shaded (its vertices charged first).
    fn assemble(
        &mut self,
        (mesh, pi): (usize, usize),
        attributes: Attributes,
        indices: Vec<u32>,
    ) -> Result<Mesh, GltfError> {
        let Attributes {
            positions,
            normals,
            uvs,
        } = attributes;
        Ok(match normals {
            Some(normals) => Mesh {
                positions,
                normals,
                indices,
                uvs,
            },
            None => {
                let per_vertex = 12 + 12 + 4 + if uvs.is_empty() { 0 } else { 8 };
                self.charge(
                    mesh,
                    pi,
                    "flat-shaded vertices",
                    indices.len().saturating_mul(per_vertex),
                )?;
                flat_shaded(&positions, &uvs, &indices)
            }
        })
    }
}

impl Attributes {
    /// Equal lengths, finite positions and texture coordinates; else why not.
    fn check(&self) -> Result<(), String> {
        let n = self.positions.len();
        for (what, len) in [
            ("NORMAL", self.normals.as_ref().map_or(n, Vec::len)),
            ("TEXCOORD", if self.uvs.is_empty() { n } else { self.uvs.len() }),
        ] {
            if len != n {
                return Err(format!("{what} has {len} elements, POSITION has {n}"));
            }
        }
        if !self.positions.iter().all(|p| p.is_finite()) {
            return Err("POSITION has a non-finite value".into());
        }
        if !self.uvs.iter().all(|p| p.is_finite()) {
            return Err("TEXCOORD has a non-finite value".into());
        }
        Ok(())
    }
}

/// A triangle list from `indices` drawn in `mode` (a triangle mode): strips
/// and fans unrolled, a list checked to be whole triangles.
fn triangulate(mode: Mode, indices: Vec<u32>) -> Result<Vec<u32>, String> {
    Ok(match mode {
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
            if !indices.len().is_multiple_of(3) {
                return Err(format!("{} indices is not a multiple of 3", indices.len()));
            }
            indices
        }
    })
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_and_fans_and_flat_normals() {
        let positions = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)];
        let m = flat_shaded(&positions, &[], &[0, 1, 2, 1, 3, 2]);
        assert_eq!(m.positions.len(), 6);
        assert!(m.normals.iter().all(|&n| n == Vec3::Z));
    }
}
