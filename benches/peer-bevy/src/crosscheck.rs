//! Pair-by-pair comparison of the two cluster assignments of the last frame,
//! when both sides use the same grid (same tiles, same depth slices).
//!
//! Every (light, cluster) pair is put in one of three bins: listed by both,
//! only by Bevy, only by Lantern. For point lights the pairs only one side
//! lists are judged against an exact referee (`ClusterLayout::cell_distance`):
//! the f64 distance from the light's centre to the cluster's exact volume (the convex piece of the
//! frustum between two tile planes in x, two in y and two depth planes), so
//! a one-sided pair is either a *miss* by the other side (the sphere really
//! reaches the cluster) or an *extra* (it does not). Misses are confirmed
//! with a sampled referee: 16³ points spread over the cluster, one of which
//! lies inside the sphere. One-sided spot-light pairs get the sampled referee
//! only (a sample inside both the range and the outer cone): a hit is a
//! definite "the light reaches the cluster"; no hit is "probably not".

use crate::scenes::{LightKind, LightSpec};
use bevy_app::App;
use bevy_ecs::prelude::*;
use bevy_light::cluster::{ClusterableObjects, Clusters};
use glam::{DVec3, Vec3};
use lantern::PackedLights;
use std::collections::{HashMap, HashSet};

/// The result of [`compare`].
#[derive(Clone, Debug, Default)]
pub struct Report {
    /// Pairs both sides list.
    pub both: usize,
    /// Pairs only Bevy lists.
    pub bevy_only: usize,
    /// Pairs only Lantern lists.
    pub lantern_only: usize,
    /// Point-light pairs only Bevy lists whose sphere does reach the cluster (Lantern misses them).
    pub lantern_misses: usize,
    /// Point-light pairs only Lantern lists whose sphere does reach the cluster (Bevy misses them).
    pub bevy_misses: usize,
    /// Deepest penetration `r − distance` among Lantern's misses, relative to `r`.
    pub lantern_worst_miss: f64,
    /// Deepest penetration `r − distance` among Bevy's misses, relative to `r`.
    pub bevy_worst_miss: f64,
    /// Point-light pairs (listed by either side) the referee says do not touch, per side.
    pub bevy_extra: usize,
    /// See `bevy_extra`.
    pub lantern_extra: usize,
    /// Of the misses, how many a sampled point of the cluster confirms (a
    /// sample inside the light's sphere), per missing side (Lantern, Bevy).
    pub misses_confirmed: (usize, usize),
    /// One-sided spot-light pairs, Bevy-only and Lantern-only.
    pub spot_one_sided: (usize, usize),
    /// Of those, how many have a sampled cluster point inside the light's cone
    /// and range (so the side that leaves the pair out misses light), Bevy-only and Lantern-only.
    pub spot_one_sided_touching: (usize, usize),
}

/// Points sampled per cluster axis by the sampled referee (inclusive of the faces).
const SAMPLES: usize = 16;

/// Whether any of `SAMPLES³` points spread over the cluster (boundaries
/// included) satisfies `inside`: a definite "the light reaches this cluster".
fn sampled_touch(sx: [f64; 2], sy: [f64; 2], zr: [f64; 2], inside: impl Fn(DVec3) -> bool) -> bool {
    let t = |i: usize| i as f64 / (SAMPLES - 1) as f64;
    for k in 0..SAMPLES {
        let d = zr[0] + (zr[1] - zr[0]) * t(k);
        for j in 0..SAMPLES {
            let y = sy[0] + (sy[1] - sy[0]) * t(j);
            for i in 0..SAMPLES {
                let x = sx[0] + (sx[1] - sx[0]) * t(i);
                if inside(DVec3::new(x * d, y * d, -d)) {
                    return true;
                }
            }
        }
    }
    false
}

/// A pair: the light's spawn index and the cluster's (x, y, z).
type Pair = (usize, [u32; 3]);

fn spawn_order<F: bevy_ecs::query::QueryFilter>(world: &mut World) -> HashMap<Entity, usize> {
    let mut q = world.query_filtered::<Entity, F>();
    let mut v: Vec<Entity> = q.iter(world).collect();
    v.sort_by_key(|e| e.index());
    v.into_iter().enumerate().map(|(i, e)| (e, i)).collect()
}

/// Compares the last frame's assignments. `positions` are the lights'
/// positions this frame (the camera is at the origin with no rotation, so
/// they are view-space positions too). `None` when the grids differ.
pub fn compare(bevy: &mut App, lantern: &mut App, lights: &[LightSpec], positions: &[Vec3]) -> Option<Report> {
    // Lantern's pairs.
    let lantern_index = spawn_order::<Or<(With<lantern::PointLight>, With<lantern::SpotLight>)>>(lantern.world_mut());
    let packed = lantern.world().resource::<PackedLights>();
    let layout = packed.view.as_ref()?.layout.clone();
    let [dx, dy, dz] = layout.dims;
    let mut lantern_pairs: HashSet<Pair> = HashSet::new();
    for z in 0..dz {
        for y in 0..dy {
            for x in 0..dx {
                for &li in packed.lists.lights(layout.index(x, y, z)) {
                    let entity = packed.entities[li as usize];
                    if let Some(&i) = lantern_index.get(&entity) {
                        lantern_pairs.insert((i, [x, y, z]));
                    }
                }
            }
        }
    }

    // Bevy's pairs.
    let bevy_index = spawn_order::<Or<(With<bevy_light::PointLight>, With<bevy_light::SpotLight>)>>(bevy.world_mut());
    let world = bevy.world_mut();
    let mut q = world.query::<&Clusters>();
    let clusters = q.single(world).ok()?;
    if clusters.dimensions.to_array() != layout.dims || (clusters.far - layout.far).abs() > 1e-3 * layout.far {
        return None;
    }
    let ClusterableObjects::Cpu(objects) = &clusters.clusterable_objects else {
        return None;
    };
    let mut bevy_pairs: HashSet<Pair> = HashSet::new();
    for (k, cluster) in objects.iter().enumerate() {
        let k = k as u32;
        let z = k % dz;
        let x = (k / dz) % dx;
        let y = k / (dz * dx);
        for e in cluster.iter() {
            if let Some(&i) = bevy_index.get(e) {
                bevy_pairs.insert((i, [x, y, z]));
            }
        }
    }

    let mut r = Report {
        both: bevy_pairs.intersection(&lantern_pairs).count(),
        ..Default::default()
    };
    let bounds = |pair: &Pair| {
        let [x, y, z] = pair.1;
        let (zn, zf) = layout.slice_depths(z);
        let sx0 = (-1.0 + 2.0 * x as f64 / dx as f64) * layout.tan_half_x as f64;
        let sx1 = (-1.0 + 2.0 * (x + 1) as f64 / dx as f64) * layout.tan_half_x as f64;
        let sy1 = (1.0 - 2.0 * y as f64 / dy as f64) * layout.tan_half_y as f64;
        let sy0 = (1.0 - 2.0 * (y + 1) as f64 / dy as f64) * layout.tan_half_y as f64;
        ([sx0, sx1], [sy0, sy1], [zn as f64, zf as f64])
    };
    let touches = |pair: &Pair| {
        let l = &lights[pair.0];
        let (sx, sy, zr) = bounds(pair);
        let apex = positions[pair.0].as_dvec3();
        let range = l.range as f64;
        match l.kind {
            LightKind::Point => sampled_touch(sx, sy, zr, |q| (q - apex).length() <= range),
            LightKind::Spot { outer, .. } => {
                let axis = (l.rotation * Vec3::NEG_Z).as_dvec3().normalize();
                let cos_outer = (outer as f64).cos();
                sampled_touch(sx, sy, zr, |q| {
                    let v = q - apex;
                    let len = v.length();
                    len <= range && (len == 0.0 || v.dot(axis) >= cos_outer * len)
                })
            }
        }
    };
    let referee = |pair: &Pair| -> Option<(f64, f64)> {
        let l = &lights[pair.0];
        if !matches!(l.kind, LightKind::Point) {
            return None;
        }
        // The camera sits at the origin looking down −Z: world space is view space.
        let [x, y, z] = pair.1;
        let d = layout.cell_distance(x, y, z, positions[pair.0].as_dvec3());
        Some((d, l.range as f64))
    };
    for pair in bevy_pairs.symmetric_difference(&lantern_pairs) {
        let by_bevy = bevy_pairs.contains(pair);
        if by_bevy {
            r.bevy_only += 1;
        } else {
            r.lantern_only += 1;
        }
        match referee(pair) {
            None => {
                let touching = touches(pair) as usize;
                if by_bevy {
                    r.spot_one_sided.0 += 1;
                    r.spot_one_sided_touching.0 += touching;
                } else {
                    r.spot_one_sided.1 += 1;
                    r.spot_one_sided_touching.1 += touching;
                }
            }
            Some((dist, range)) if dist <= range => {
                let depth = (range - dist) / range;
                let confirmed = touches(pair) as usize;
                if std::env::var_os("PEER_PRINT_MISSES").is_some() {
                    let p = positions[pair.0];
                    println!(
                        "  miss by {}: light {} at ({:.3}, {:.3}, {:.3}) r {} -> cluster {:?} (slice {:?}), distance {:.4}, sampled touch {}",
                        if by_bevy { "Lantern" } else { "Bevy" },
                        pair.0,
                        p.x,
                        p.y,
                        p.z,
                        range,
                        pair.1,
                        layout.slice_depths(pair.1[2]),
                        dist,
                        confirmed == 1
                    );
                }
                if by_bevy {
                    r.lantern_misses += 1;
                    r.lantern_worst_miss = r.lantern_worst_miss.max(depth);
                    r.misses_confirmed.0 += confirmed;
                } else {
                    r.bevy_misses += 1;
                    r.bevy_worst_miss = r.bevy_worst_miss.max(depth);
                    r.misses_confirmed.1 += confirmed;
                }
            }
            Some(_) => {
                if by_bevy {
                    r.bevy_extra += 1;
                } else {
                    r.lantern_extra += 1;
                }
            }
        }
    }
    // Extras among the pairs both list.
    for pair in bevy_pairs.intersection(&lantern_pairs) {
        if let Some((dist, range)) = referee(pair)
            && dist > range
        {
            r.bevy_extra += 1;
            r.lantern_extra += 1;
        }
    }
    Some(r)
}
