//! The order a mesh's triangles and vertices are uploaded in, chosen so the
//! vertex stage shades each vertex about once.
//!
//! A GPU reuses a vertex's shaded result only while it is still in a small
//! cache of recent vertices. lavapipe, for example, splits an indexed draw into
//! segments of about a thousand indices and keeps, within a segment, a
//! direct-mapped map of 256 indices. A mesh built row by row, such as
//! [`Mesh::plane`](crate::Mesh::plane) at 192 subdivisions, then shades each
//! vertex 2.0 times, because a row's vertices have left the cache before the
//! next row needs them. Per-vertex shading evaluates every light at each of
//! those shadings.
//!
//! Two passes fix that for any triangle mesh:
//! 1. **Tipsify** (P. Sander, D. Nehab, J. Barczak, "Fast Triangle Reordering
//!    for Vertex Locality and Reduced Overdraw", SIGGRAPH 2007): emit every
//!    remaining triangle around a fanning vertex, then fan next around the
//!    recently used vertex that will stay in a cache of [`CACHE`] entries
//!    longest, else the most recent vertex with triangles left. It runs in
//!    linear time, once per mesh upload: a 1000 × 1000 grid (2M triangles)
//!    took 93 ms here, renumbering included.
//! 2. **First-use vertex order:** vertices are renumbered in the order the
//!    new index stream first uses them, so the vertices a stretch of triangles
//!    uses have nearby numbers. That keeps them apart in a direct-mapped cache
//!    and makes their fetches sequential.
//!
//! Measured with lavapipe's pipeline-statistics query (vertex-shader
//! invocations per vertex), row-by-row grids of 48, 64 and 192 quads a side
//! went from 1.27, 1.36 and 2.00 to 1.15, 1.15 and 1.17. Blender's exports
//! of small meshes come in a good order already: under a model of lavapipe's
//! reuse (the unit tests'), the test assets go from 1.17 to 1.12 (the lamp
//! room) and from 1.09 to 1.12 (the spot gallery, a few dozen shadings more a frame). Each triangle keeps its
//! three vertices in their order, so windings are unchanged, and the same
//! triangles are drawn. Only the order of triangles within one draw changes,
//! which the depth test makes invisible, except between two triangles of one
//! mesh at exactly the same depth.

/// The cache size Tipsify plans for. 20 to 40 all gave 1.15 to 1.19
/// invocations per vertex on lavapipe; 32 was best or tied on every grid.
pub(crate) const CACHE: u32 = 32;

/// A new upload order: the index stream, and for each new vertex the old
/// vertex it is (unused vertices last, in their old order).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct VertexOrder {
    /// The triangles, reordered, in the new vertex numbers.
    pub(crate) indices: Vec<u32>,
    /// `old_vertex[new] = old`: a permutation of `0..vertex_count`.
    pub(crate) old_vertex: Vec<u32>,
}

/// The cache-friendly order of `indices` over `vertex_count` vertices, or
/// `None` for a stream that is not whole triangles of valid indices (that mesh
/// is uploaded as it is).
pub(crate) fn vertex_order(indices: &[u32], vertex_count: usize) -> Option<VertexOrder> {
    if !indices.len().is_multiple_of(3)
        || indices.iter().any(|&v| v as usize >= vertex_count)
        || vertex_count >= u32::MAX as usize
    {
        return None;
    }
    let reordered = tipsify(indices, vertex_count, CACHE);
    // First use gives each vertex its new number; unused vertices follow.
    let mut new_of = vec![u32::MAX; vertex_count];
    let mut old_vertex = Vec::with_capacity(vertex_count);
    let indices = reordered
        .iter()
        .map(|&v| {
            let slot = &mut new_of[v as usize];
            if *slot == u32::MAX {
                *slot = old_vertex.len() as u32;
                old_vertex.push(v);
            }
            *slot
        })
        .collect();
    old_vertex.extend((0..vertex_count as u32).filter(|&v| new_of[v as usize] == u32::MAX));
    Some(VertexOrder { indices, old_vertex })
}

/// Tipsify's triangle order (see the module docs); indices must be valid.
fn tipsify(indices: &[u32], vertex_count: usize, cache: u32) -> Vec<u32> {
    let triangles = indices.len() / 3;
    // The triangles of each vertex, as offsets into one array.
    let mut start = vec![0u32; vertex_count + 1];
    for &v in indices {
        start[v as usize + 1] += 1;
    }
    for v in 0..vertex_count {
        start[v + 1] += start[v];
    }
    let mut cursor = start.clone();
    let mut triangles_of = vec![0u32; indices.len()];
    for (k, &v) in indices.iter().enumerate() {
        triangles_of[cursor[v as usize] as usize] = (k / 3) as u32;
        cursor[v as usize] += 1;
    }
    // Triangles not yet emitted, per vertex.
    let mut live: Vec<u32> = (0..vertex_count).map(|v| start[v + 1] - start[v]).collect();
    // When each vertex last entered the modelled cache (a FIFO of `cache` entries).
    let mut entered = vec![0u32; vertex_count];
    let mut time = cache + 1;
    let mut emitted = vec![false; triangles];
    let mut recent: Vec<u32> = Vec::new();
    let mut candidates: Vec<u32> = Vec::new();
    let mut out = Vec::with_capacity(indices.len());
    let mut next_unvisited = 0usize;
    let mut fan = (vertex_count > 0).then_some(0u32);
    while let Some(f) = fan {
        candidates.clear();
        let f = f as usize;
        for &t in &triangles_of[start[f] as usize..start[f + 1] as usize] {
            let t = t as usize;
            if emitted[t] {
                continue;
            }
            emitted[t] = true;
            for &v in &indices[3 * t..3 * t + 3] {
                out.push(v);
                recent.push(v);
                candidates.push(v);
                live[v as usize] -= 1;
                if time - entered[v as usize] > cache {
                    entered[v as usize] = time;
                    time += 1;
                }
            }
        }
        // The candidate that stays cached longest while its remaining
        // triangles are emitted (0 when it would drop out), first in ties.
        let mut best: Option<(u32, u32)> = None;
        for &v in &candidates {
            let left = live[v as usize];
            if left == 0 {
                continue;
            }
            let age = time - entered[v as usize];
            let priority = if age + 2 * left <= cache { age } else { 0 };
            if best.is_none_or(|(p, _)| priority > p) {
                best = Some((priority, v));
            }
        }
        fan = best.map(|(_, v)| v).or_else(|| {
            // A dead end: the most recent vertex with triangles left, else the next in input order.
            while let Some(v) = recent.pop() {
                if live[v as usize] > 0 {
                    return Some(v);
                }
            }
            while next_unvisited < vertex_count {
                if live[next_unvisited] > 0 {
                    return Some(next_unvisited as u32);
                }
                next_unvisited += 1;
            }
            None
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Mesh;

    /// Vertex shadings per vertex under lavapipe's reuse rule: segments of
    /// 1,023 indices (whole triangles), each with a direct-mapped map of 256
    /// indices, emptied at each segment.
    fn lavapipe_shadings(indices: &[u32], vertex_count: usize) -> f64 {
        let mut shaded = 0usize;
        for segment in indices.chunks(1023) {
            let mut map = [u32::MAX; 256];
            for &v in segment {
                let slot = &mut map[v as usize % 256];
                if *slot != v {
                    *slot = v;
                    shaded += 1;
                }
            }
        }
        shaded as f64 / vertex_count as f64
    }

    /// The triangles of `indices` in old vertex numbers, each rotated to start at
    /// its smallest vertex (so the winding is kept), sorted.
    fn triangle_set(indices: &[u32], old_vertex: Option<&[u32]>) -> Vec<[u32; 3]> {
        let mut set: Vec<[u32; 3]> = indices
            .chunks(3)
            .map(|t| {
                let t = [t[0], t[1], t[2]].map(|v| old_vertex.map_or(v, |o| o[v as usize]));
                let k = (0..3).min_by_key(|&i| t[i]).expect("three vertices");
                [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
            })
            .collect();
        set.sort_unstable();
        set
    }

    #[test]
    fn reorder_keeps_every_triangle_and_winding_and_is_a_permutation() {
        let mut meshes = vec![Mesh::plane(2.0, 37), Mesh::uv_sphere(1.0, 24, 13), Mesh::cube(1.0)];
        // With an unused vertex in the middle.
        let mut holey = Mesh::plane(1.0, 3);
        holey.indices.iter_mut().for_each(|v| *v += u32::from(*v >= 5));
        holey.positions.insert(5, glam::Vec3::ZERO);
        meshes.push(holey);
        for mesh in &meshes {
            let n = mesh.positions.len();
            let order = vertex_order(&mesh.indices, n).expect("a valid mesh");
            let mut seen = order.old_vertex.clone();
            seen.sort_unstable();
            assert_eq!(seen, (0..n as u32).collect::<Vec<_>>(), "not a permutation");
            assert_eq!(
                triangle_set(&order.indices, Some(&order.old_vertex)),
                triangle_set(&mesh.indices, None),
                "triangles changed"
            );
        }
    }

    #[test]
    fn reorder_cuts_repeated_shadings() {
        for (mesh, before_at_least, after_at_most) in [
            (Mesh::plane(1.0, 192), 1.9, 1.25),
            (Mesh::plane(1.0, 64), 1.3, 1.25),
            (Mesh::uv_sphere(1.0, 48, 48), 1.2, 1.25),
        ] {
            let n = mesh.positions.len();
            let before = lavapipe_shadings(&mesh.indices, n);
            let order = vertex_order(&mesh.indices, n).expect("a valid mesh");
            let after = lavapipe_shadings(&order.indices, n);
            println!("{n} vertices: {before:.2} -> {after:.2} shadings per vertex");
            assert!(before >= before_at_least, "{before:.2} shadings per vertex before");
            assert!(
                after <= after_at_most,
                "{after:.2} shadings per vertex after ({before:.2} before)"
            );
        }
    }

    #[test]
    fn invalid_streams_are_left_alone() {
        assert_eq!(vertex_order(&[0, 1], 3), None);
        assert_eq!(vertex_order(&[0, 1, 3], 3), None);
        let empty = vertex_order(&[], 2).expect("no triangles is valid");
        assert!(empty.indices.is_empty());
        assert_eq!(empty.old_vertex, vec![0, 1]);
    }
}
