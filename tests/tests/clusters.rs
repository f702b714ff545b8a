//! Cluster assignment against an independent brute-force check, over
//! thousands of random scenes: random grids and cameras (near planes down to
//! 1e-3, far planes up to 1e5), lights behind the camera, straddling the near
//! plane, and spot cones from every direction.
//!
//! Conservative: points sampled inside each light's true influence volume and
//! inside the frustum are mapped to the cluster the fragment shader would look
//! up; that cluster must list the light. Tight: for each listed pair, points
//! sampled in the cluster's volume look for one inside the light's volume;
//! pairs where none is found count as false positives (an over-estimate, since
//! sampling can miss a thin overlap).

use glam::Vec3;
use lantern::ClusterGrid;
use lantern::cluster::{ClusterLayout, ClusterLists, LightBound, assign_lights, assign_lights_threaded};
use lantern_tests::rng::Rng;
use lantern_tests::test_light::TestLight as Light;

/// The cluster the fragment shader picks for a view-space point inside the frustum.
fn shader_cluster(l: &ClusterLayout, p: Vec3) -> Option<usize> {
    let depth = -p.z;
    if depth < l.near || depth > l.far {
        return None;
    }
    let (nx, ny) = (p.x / (depth * l.tan_half_x), p.y / (depth * l.tan_half_y));
    if nx.abs() > 1.0 || ny.abs() > 1.0 {
        return None;
    }
    let [gx, gy, _] = l.dims;
    let tx = (((nx + 1.0) * 0.5 * gx as f32) as u32).min(gx - 1);
    let ty = (((1.0 - ny) * 0.5 * gy as f32) as u32).min(gy - 1);
    Some(l.index(tx, ty, l.slice_of(depth)))
}

/// A random point inside cluster `(x, y, z)`'s frustum piece.
fn point_in_cluster(l: &ClusterLayout, x: u32, y: u32, z: u32, rng: &mut Rng) -> Vec3 {
    let (zn, zf) = l.slice_depths(z);
    let depth = zn * (zf / zn).powf(rng.f());
    let [gx, gy, _] = l.dims;
    let nx = -1.0 + 2.0 * (x as f32 + rng.f()) / gx as f32;
    let ny = 1.0 - 2.0 * (y as f32 + rng.f()) / gy as f32;
    Vec3::new(nx * depth * l.tan_half_x, ny * depth * l.tan_half_y, -depth)
}

fn random_scene(rng: &mut Rng) -> (ClusterLayout, Vec<Light>) {
    let near = [1e-3, 0.1, 1.0][(rng.f() * 3.0) as usize % 3];
    let far = [20.0, 100.0, 1e5][(rng.f() * 3.0) as usize % 3];
    let grid = ClusterGrid {
        x: 1 + (rng.f() * 8.0) as u32,
        y: 1 + (rng.f() * 6.0) as u32,
        z: 1 + (rng.f() * 12.0) as u32,
        first_slice_depth: rng.range(0.5, 8.0),
    };
    let layout = ClusterLayout::new(&grid, rng.range(0.3, 2.2), rng.range(0.5, 2.5), near, far);
    let scale = far.min(100.0);
    let lights = (0..12)
        .map(|_| {
            // From behind the camera to deep in the view, some straddling the near plane.
            let depth = rng.range(-0.2, 1.0) * scale;
            let lateral = depth.abs().max(1.0) * 1.5;
            let position = Vec3::new(rng.range(-lateral, lateral), rng.range(-lateral, lateral), -depth);
            let reach = scale * rng.range(0.002, 0.3);
            let spot = (rng.f() < 0.5).then(|| (rng.unit(), rng.range(0.0, std::f32::consts::FRAC_PI_2)));
            Light { position, reach, spot }
        })
        .collect();
    (layout, lights)
}

#[test]
fn assignment_is_conservative_and_reasonably_tight() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut checked = 0usize;
    let mut misses: Vec<String> = Vec::new();
    let (mut pairs, mut false_pos) = (0usize, 0usize);
    let mut lists = ClusterLists::default();
    let mut exact_lists = ClusterLists::default();
    for scene in 0..2000 {
        let (layout, lights) = random_scene(&mut rng);
        let bounds: Vec<LightBound> = lights.iter().map(Light::bound).collect();
        assign_lights(&layout, &bounds, 0, &mut lists);
        // The exact-cell lists too (LightingSettings::exact_cells), spots included.
        assign_lights_threaded(&layout, &bounds, 0, 1, true, &mut Vec::new(), &mut exact_lists);
        for (i, light) in lights.iter().enumerate() {
            for _ in 0..200 {
                // Uniform in the ball, biased towards the rim where misses hide.
                let r = light.reach * rng.f().powf(0.2);
                let p = light.position + rng.unit() * r;
                if !light.influences(p) {
                    continue;
                }
                let Some(c) = shader_cluster(&layout, p) else { continue };
                checked += 1;
                for (lists, how) in [(&lists, "box"), (&exact_lists, "exact")] {
                    if !lists.lights(c).contains(&(i as u32)) {
                        misses.push(format!(
                            "scene {scene} ({how}): light {i} ({light:?}) reaches {p:?} in cluster {c} but is not listed"
                        ));
                    }
                }
            }
        }
        if scene % 4 == 0 {
            let [gx, gy, gz] = layout.dims;
            for z in 0..gz {
                for y in 0..gy {
                    for x in 0..gx {
                        for &light in lists.lights(layout.index(x, y, z)) {
                            pairs += 1;
                            let hit = (0..300).any(|_| {
                                lights[light as usize].influences(point_in_cluster(&layout, x, y, z, &mut rng))
                            });
                            false_pos += usize::from(!hit);
                        }
                    }
                }
            }
        }
    }
    let rate = false_pos as f64 / pairs.max(1) as f64;
    println!(
        "conservative: {checked} influenced samples checked, {} missed",
        misses.len()
    );
    for miss in &misses {
        println!("  missed: {miss}");
    }
    println!(
        "tight: {pairs} pairs listed, {false_pos} with no sampled overlap ({:.1}%)",
        100.0 * rate
    );
    assert!(checked > 100_000, "too few samples landed in view: {checked}");
    assert!(
        misses.is_empty(),
        "{} influenced samples lie in clusters that do not list their light (each printed above); first: {}",
        misses.len(),
        misses[0]
    );
    assert!(rate < 0.5, "false-positive rate {rate}");
}

#[test]
fn brute_force_grid_lists_every_visible_light() {
    let layout = ClusterLayout::new(&ClusterGrid::BRUTE_FORCE, 1.0, 1.0, 0.1, 100.0);
    let bounds = [
        LightBound::point(Vec3::new(0.0, 0.0, -5.0), 1.0),
        LightBound::point(Vec3::new(0.0, 0.0, 5.0), 1.0),
    ];
    let mut lists = ClusterLists::default();
    assign_lights(&layout, &bounds, 2, &mut lists);
    assert_eq!(lists.lights(0), &[2], "the light behind the camera is not listed");
}

/// Point-light pairs against the exact referee (`ClusterLayout::cell_distance`,
/// f64, unpadded cells): with exact cells (`LightingSettings::exact_cells`),
/// every pair whose sphere truly reaches its cluster is listed, and the pairs
/// listed beyond those are fewer than 1% of them; with boxes (the default)
/// none is missed either, and more are listed. The
/// scenes are the random ones above (points only) plus the default 16×9×24
/// grid with 2,000 lights of range 0.3 to 3 in a 100 m view, as the benches use.
#[test]
fn point_light_pairs_are_within_one_percent_of_exact() {
    let mut rng = Rng(0x51F1_5EED_0BAD_CAFE);
    let (mut exact, mut listed, mut boxed, mut missed) = (0usize, 0usize, 0usize, Vec::new());
    let mut lists = ClusterLists::default();
    let mut box_lists = ClusterLists::default();
    let mut check = |layout: &ClusterLayout, lights: &[(Vec3, f32)], lists: &mut ClusterLists, tag: &str| {
        let bounds: Vec<LightBound> = lights.iter().map(|&(c, r)| LightBound::point(c, r)).collect();
        assign_lights_threaded(layout, &bounds, 0, 1, true, &mut Vec::new(), lists);
        assign_lights(layout, &bounds, 0, &mut box_lists);
        listed += lists.indices.len();
        boxed += box_lists.indices.len();
        let [gx, gy, gz] = layout.dims;
        for (i, &(c, r)) in lights.iter().enumerate() {
            let depth = -c.z;
            for z in 0..gz {
                let (zn, zf) = layout.slice_depths(z);
                if depth + r < zn || depth - r > zf {
                    continue;
                }
                for y in 0..gy {
                    for x in 0..gx {
                        if layout.cell_distance(x, y, z, c.as_dvec3()) > r as f64 {
                            continue;
                        }
                        exact += 1;
                        let k = layout.index(x, y, z);
                        for (lists, how) in [(&*lists, "exact"), (&box_lists, "box")] {
                            if !lists.lights(k).contains(&(i as u32)) {
                                missed.push(format!(
                                    "{tag} ({how}): light {i} at {c:?} r {r} reaches cluster ({x}, {y}, {z}) unlisted"
                                ));
                            }
                        }
                    }
                }
            }
        }
    };
    for scene in 0..400 {
        let (layout, lights) = random_scene(&mut rng);
        let points: Vec<(Vec3, f32)> = lights.iter().map(|l| (l.position, l.reach)).collect();
        check(&layout, &points, &mut lists, &format!("scene {scene}"));
    }
    let layout = ClusterLayout::new(
        &ClusterGrid::default(),
        std::f32::consts::FRAC_PI_4,
        16.0 / 9.0,
        0.1,
        100.0,
    );
    let points: Vec<(Vec3, f32)> = (0..2000)
        .map(|_| {
            let depth = rng.range(0.5, 100.0);
            let p = Vec3::new(
                rng.range(-1.0, 1.0) * depth * 0.75,
                rng.range(-1.0, 1.0) * depth * 0.42,
                -depth,
            );
            (p, rng.range(0.3, 3.0))
        })
        .collect();
    check(&layout, &points, &mut lists, "default grid");
    let extra = listed as f64 / exact as f64 - 1.0;
    println!(
        "{exact} exact pairs; listed: exact cells {listed} ({:+.3}%), boxes {boxed} ({:+.3}%); {} missed",
        100.0 * extra,
        100.0 * (boxed as f64 / exact as f64 - 1.0),
        missed.len()
    );
    assert!(exact > 50_000, "too few pairs to judge: {exact}");
    assert!(missed.is_empty(), "{} pairs missed; first: {}", missed.len(), missed[0]);
    assert!(extra < 0.01, "listed pairs {:.3}% over the exact count", 100.0 * extra);
}

/// The threaded assignment gives the same lists for every thread count, with
/// enough lights that the batches really run on several threads
/// (`MIN_LIGHTS_PER_THREAD` each), boxes and exact cells alike.
#[test]
fn threaded_assignment_is_identical_for_every_thread_count() {
    let mut rng = Rng(0xD1CE_F00D_1234_5678);
    let layout = ClusterLayout::new(&ClusterGrid::default(), 1.0, 16.0 / 9.0, 0.1, 100.0);
    let n = 5 * lantern::cluster::MIN_LIGHTS_PER_THREAD + 17;
    let bounds: Vec<LightBound> = (0..n)
        .map(|_| {
            let depth = rng.range(-5.0, 110.0);
            let p = Vec3::new(rng.range(-1.0, 1.0) * depth, rng.range(-1.0, 1.0) * depth * 0.6, -depth);
            LightBound::point(p, rng.range(0.1, 4.0))
        })
        .collect();
    // And a few large lights: the second frame's thread count comes from the
    // first frame's pairs (`MIN_PAIRS_PER_THREAD`), with fewer blocks
    // (`ASSIGN_BLOCK` lights each) than threads asked for.
    let large: Vec<LightBound> = (0..2 * lantern::cluster::ASSIGN_BLOCK + 5)
        .map(|i| LightBound::point(Vec3::new(i as f32 - 18.0, 2.0, -30.0), 25.0))
        .collect();
    for (bounds, exact) in [(&bounds, false), (&bounds, true), (&large, false), (&large, true)] {
        let n = bounds.len();
        let mut one = ClusterLists::default();
        assign_lights_threaded(&layout, bounds, 3, 1, exact, &mut Vec::new(), &mut one);
        assert!(
            one.pair_count() > n,
            "too few pairs to mean anything: {}",
            one.pair_count()
        );
        let mut scratch = Vec::new();
        for threads in [2, 3, 4, 7] {
            let mut many = ClusterLists::default();
            // Twice with the same scratch: reused buffers must not leak between frames.
            for _ in 0..2 {
                assign_lights_threaded(&layout, bounds, 3, threads, exact, &mut scratch, &mut many);
                assert_eq!(
                    many.ranges, one.ranges,
                    "exact {exact}, {threads} threads: ranges differ"
                );
                assert_eq!(
                    many.indices, one.indices,
                    "exact {exact}, {threads} threads: indices differ"
                );
            }
        }
    }
}
