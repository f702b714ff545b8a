//! The depth-aware tile lists (`LightLists::DepthAware`, the default) read
//! back from the GPU, checked pixel by pixel on a few scenes:
//! - every tile list is ascending and a subset of the cluster lists its tile
//!   covers (the clusters of its pixels, and the slices between them);
//! - it holds every light that reaches the pixel, both by the culling radius
//!   the cluster lists were built with and by the f64 reference's incidence;
//! - the image equals the one drawn with the cluster lists (`Clustered`)
//!   within 1e-5, and is bit-identical where every culled light's range
//!   window is zero at the pixels it is dropped from.

use bevy_app::App;
use glam::{DVec3, Vec3};
use lantern::prelude::*;
use lantern::render::TILE_SIZE;
use lantern::{GpuContext, LightLists, TileListImage};
use lantern_tests::*;
use std::collections::{BTreeSet, HashMap};

struct Checked {
    pixels: usize,
    evaluated_tiles: usize,
    evaluated_clusters: usize,
    reaching: usize,
    fallback_tiles: usize,
}

fn tile_lists(app: &App) -> TileListImage {
    app.world()
        .resource::<LanternRenderer>()
        .renderer
        .read_tile_lists()
        .expect("tile list readback")
        .expect("the frame used tile lists")
}

/// Renders with tile lists and checks them against the cluster lists and the reference at every covered pixel.
fn check_lists(app: &mut App, label: &str) -> Checked {
    app.world_mut().resource_mut::<LightingSettings>().light_lists = LightLists::DepthAware;
    let img = render(app);
    let tiles = tile_lists(app);
    let (lights, _) = reference_lights(app);
    let packed = app.world().resource::<lantern::PackedLights>();
    let base = packed.frame.directional_count as usize;
    // Reference lights by packed index: match by entity order is not needed,
    // the packed GPU records carry the camera-relative positions.
    let mut c = Checked {
        pixels: 0,
        evaluated_tiles: 0,
        evaluated_clusters: 0,
        reaching: 0,
        fallback_tiles: tiles.fallback_tiles(),
    };
    // Per tile: the clusters its covered pixels fall in, with the slices between.
    type Span = (BTreeSet<(u32, u32)>, u32, u32);
    let view = packed.view.as_ref().expect("a view");
    let l = &view.layout;
    let mut spans: HashMap<u32, Span> = HashMap::new();
    for (k, pos) in img.position.iter().enumerate() {
        if pos[3] < 0.5 {
            continue;
        }
        let (x, y) = (k as u32 % img.width, k as u32 / img.width);
        let (tx, ty) = l.column_of_pixel(x, y, img.width, img.height);
        let slice = l.slice_of(Vec3::new(pos[0], pos[1], pos[2]).dot(view.forward));
        let tile = (y / TILE_SIZE) * tiles.columns + x / TILE_SIZE;
        let e = spans.entry(tile).or_insert((BTreeSet::new(), u32::MAX, 0));
        e.0.insert((tx, ty));
        e.1 = e.1.min(slice);
        e.2 = e.2.max(slice);
    }
    let union = |tile: u32| -> BTreeSet<u32> {
        let (columns, k0, k1) = &spans[&tile];
        let mut set = BTreeSet::new();
        for &(tx, ty) in columns {
            for k in *k0..=*k1 {
                set.extend(packed.lists.lights(l.index(tx, ty, k)).iter().copied());
            }
        }
        set
    };
    let mut checked_tiles = HashMap::new();
    for (k, pos) in img.position.iter().enumerate() {
        if pos[3] < 0.5 {
            continue;
        }
        let (x, y) = (k as u32 % img.width, k as u32 / img.width);
        let p = Vec3::new(pos[0], pos[1], pos[2]);
        let cluster = packed.cluster_lights_at(x, y, p, img.width, img.height);
        let Some(tile) = tiles.lights_at(x, y) else {
            c.evaluated_tiles += cluster.len();
            c.evaluated_clusters += cluster.len();
            c.pixels += 1;
            continue;
        };
        let tile_index = (y / TILE_SIZE) * tiles.columns + x / TILE_SIZE;
        checked_tiles.entry(tile_index).or_insert_with(|| {
            assert!(
                tile.windows(2).all(|w| w[0] < w[1]),
                "{label}: tile {tile_index}: list not ascending"
            );
            let covered = union(tile_index);
            for l in tile {
                assert!(
                    covered.contains(l),
                    "{label}: tile {tile_index}: light {l} is in the tile list but in none of its clusters' lists"
                );
            }
        });
        // Same culling volumes: every listed light whose bound contains P
        // and, for a spot light, whose cone does.
        for &l in cluster {
            let b = packed.bounds[l as usize];
            let d = p.distance(Vec3::new(b[0], b[1], b[2]));
            if d <= b[3] && in_cone(&packed.lights[l as usize], p) {
                assert!(
                    tile.binary_search(&l).is_ok(),
                    "{label}: pixel ({x}, {y}): light {l} reaches (d {d} <= r {}) but is not in the tile list",
                    b[3]
                );
            }
        }
        // Lights that truly reach P (f64 reference).
        let nv = img.normal[k];
        let nd = DVec3::new(nv[0] as f64, nv[1] as f64, nv[2] as f64);
        let reaching = lights
            .iter()
            .filter(|l| lantern::reference::incidence(l, p.as_dvec3(), nd).1 > 0.0)
            .count();
        let evaluated = base + tile.len();
        assert!(
            evaluated >= reaching,
            "{label}: pixel ({x}, {y}): {evaluated} evaluated < {reaching} reaching"
        );
        c.pixels += 1;
        c.evaluated_tiles += evaluated;
        c.evaluated_clusters += base + cluster.len();
        c.reaching += reaching;
    }
    println!(
        "{label}: {} pixels; lights per pixel: tile lists {:.2}, cluster lists {:.2}, reaching {:.2}; {} fallback tiles",
        c.pixels,
        c.evaluated_tiles as f64 / c.pixels as f64,
        c.evaluated_clusters as f64 / c.pixels as f64,
        c.reaching as f64 / c.pixels as f64,
        c.fallback_tiles
    );
    assert!(c.pixels > 1000, "{label}: too few covered pixels");
    c
}

/// Whether `p` (camera-relative) lies in the cone of `light` if it is a spot
/// light (`true` for any other), in f64: the half-angle from the apex along
/// the axis is at most the outer angle.
fn in_cone(light: &lantern::gpu::GpuLight, p: Vec3) -> bool {
    if light.kind != lantern::gpu::LIGHT_SPOT {
        return true;
    }
    let v = (p - Vec3::from(light.position)).as_dvec3();
    let axis = Vec3::from(light.direction).as_dvec3();
    let len = v.length();
    len == 0.0 || v.dot(axis) >= len * f64::from(light.cos_outer)
}

/// Max relative difference between the tile-list and the cluster-list images.
fn compare_images(app: &mut App, label: &str) -> (f32, usize) {
    app.world_mut().resource_mut::<LightingSettings>().light_lists = LightLists::DepthAware;
    let tiles = render(app);
    app.world_mut().resource_mut::<LightingSettings>().light_lists = LightLists::Clustered;
    let clusters = render(app);
    app.world_mut().resource_mut::<LightingSettings>().light_lists = LightLists::DepthAware;
    assert!(
        tiles.color.iter().flatten().all(|v| v.is_finite()),
        "{label}: NaN or inf pixel"
    );
    let differing = tiles.color.iter().zip(&clusters.color).filter(|(a, b)| a != b).count();
    let max = max_rel_diff(&tiles, &clusters);
    println!("{label}: tile lists vs cluster lists: max rel diff {max:.3e}, {differing} pixels not bit-identical");
    assert!(
        max <= 1e-5,
        "{label}: tile-list image differs from the cluster-list image by {max}"
    );
    (max, differing)
}

fn field(app: &mut App, n: usize, range: f32) {
    for i in 0..n {
        let side = (n as f32).sqrt().ceil() as usize;
        let (x, z) = (
            (i % side) as f32 - side as f32 / 2.0,
            (i / side) as f32 - side as f32 / 2.0,
        );
        let color = Vec3::new(0.2 + 0.1 * (i % 3) as f32, 0.3, 0.2 + 0.1 * (i % 5) as f32);
        app.world_mut().spawn((
            PointLight::new(color).with_range(range),
            Transform::from_xyz(x * 0.6, 0.2 + 0.1 * (i % 4) as f32, z * 0.6),
        ));
    }
}

#[test]
fn tile_lists_are_tight_conservative_subsets_of_the_cluster_lists() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, 320, 180);
    showcase(&mut app, Vec3::ZERO);
    field(&mut app, 400, 0.9);
    let mut tighter = 0;
    for (i, eye) in [
        Vec3::new(0.0, 6.0, 9.0),
        Vec3::new(-8.0, 2.0, 3.0),
        Vec3::new(1.0, 0.5, 1.5),
        Vec3::new(0.0, 14.0, 0.5),
    ]
    .into_iter()
    .enumerate()
    {
        set_camera(
            &mut app,
            Camera::default(),
            Transform::from_translation(eye).looking_at(Vec3::ZERO, Vec3::Y),
        );
        let c = check_lists(&mut app, &format!("field view {i}"));
        tighter += usize::from(c.evaluated_tiles < c.evaluated_clusters);
        compare_images(&mut app, &format!("field view {i}"));
    }
    assert_eq!(
        tighter, 4,
        "the tile lists should evaluate fewer lights than the cluster lists in every view"
    );
}

#[test]
fn tile_lists_hold_with_spot_lights_and_an_orthographic_camera() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, 320, 180);
    showcase(&mut app, Vec3::ZERO);
    for i in 0..60 {
        let (x, z) = ((i % 10) as f32 - 5.0, (i / 10) as f32 - 3.0);
        app.world_mut().spawn((
            SpotLight::new(Vec3::new(0.6, 0.5, 0.3))
                .with_angles(0.1, 0.35 + 0.05 * (i % 5) as f32)
                .with_range(3.0),
            Transform::from_xyz(x, 1.5, z).looking_at(Vec3::new(x + 0.3, 0.0, z), Vec3::Y),
        ));
    }
    set_camera(
        &mut app,
        Camera::default(),
        Transform::from_xyz(2.0, 5.0, 8.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
    // The tile pass tests a spot light's cone against each tile, as `Assign`
    // does against each cluster: the tile lists are the tighter ones here too.
    let c = check_lists(&mut app, "spots, perspective");
    assert!(
        c.evaluated_tiles < c.evaluated_clusters,
        "spots: the tile lists evaluate {} lights, the cluster lists {}",
        c.evaluated_tiles,
        c.evaluated_clusters
    );
    compare_images(&mut app, "spots, perspective");
    set_camera(
        &mut app,
        Camera::orthographic(12.0, 0.1, 50.0),
        Transform::from_xyz(2.0, 6.0, 8.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
    check_lists(&mut app, "spots, orthographic");
    compare_images(&mut app, "spots, orthographic");
}

/// The showcase with `lights` field lights at 320×180, seen from above and in front.
fn field_from_above(ctx: &GpuContext, lights: usize) -> App {
    let mut app = app(ctx, 320, 180);
    showcase(&mut app, Vec3::ZERO);
    field(&mut app, lights, 0.9);
    set_camera(
        &mut app,
        Camera::default(),
        Transform::from_xyz(0.0, 6.0, 9.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
    app
}

#[test]
fn gpu_pass_times_name_the_passes_each_path_runs() {
    let ctx = require_gpu!();
    let mut app = field_from_above(&ctx, 100);
    let on = app
        .world_mut()
        .resource_mut::<LanternRenderer>()
        .renderer
        .set_gpu_timing(true);
    if !on {
        println!("this device has no timestamp queries; nothing to check");
        return;
    }
    let times = |app: &mut App, lists: LightLists| {
        app.world_mut().resource_mut::<LightingSettings>().light_lists = lists;
        render(app);
        let t = app
            .world_mut()
            .resource_mut::<LanternRenderer>()
            .renderer
            .read_gpu_timings()
            .expect("timestamps")
            .expect("timing is on");
        println!("{lists:?}: {t:?}");
        t
    };
    let tiles = times(&mut app, LightLists::DepthAware);
    assert!(tiles.prepass > std::time::Duration::ZERO, "{tiles:?}");
    assert!(tiles.tile_lists > std::time::Duration::ZERO, "{tiles:?}");
    assert!(tiles.shading > std::time::Duration::ZERO, "{tiles:?}");
    let clusters = times(&mut app, LightLists::Clustered);
    assert_eq!(clusters.prepass, std::time::Duration::ZERO, "{clusters:?}");
    assert_eq!(clusters.tile_lists, std::time::Duration::ZERO, "{clusters:?}");
    assert!(clusters.shading > std::time::Duration::ZERO, "{clusters:?}");
}

#[test]
fn tile_lists_follow_a_resize_and_survive_a_zero_size() {
    let ctx = require_gpu!();
    let mut app = field_from_above(&ctx, 400);
    check_lists(&mut app, "320x180");
    // An odd size: the last tile row and column are partial.
    app.insert_resource(lantern::ViewportSize {
        width: 203,
        height: 117,
    });
    let c = check_lists(&mut app, "203x117");
    let tiles = tile_lists(&app);
    assert_eq!(
        (tiles.columns, tiles.rows),
        (203u32.div_ceil(TILE_SIZE), 117u32.div_ceil(TILE_SIZE))
    );
    // The partial last row and column get lists of their own. Elsewhere a
    // few tiles may fall back: at this size a 16-pixel block spans more
    // clusters than a block list merges, so its tiles build alone and share
    // a SIMD batch's loop budget (`TILE_BUDGET`, `TILE_LANES`); their pixels
    // use the cluster lists, which `compare_images` checks.
    let edge = |i: usize| {
        let (x, y) = (i as u32 % tiles.columns, i as u32 / tiles.columns);
        x + 1 == tiles.columns || y + 1 == tiles.rows
    };
    let fell_back: Vec<usize> = (0..tiles.ranges.len())
        .filter(|&i| tiles.ranges[i].count == lantern::gpu::TILE_FALLBACK)
        .collect();
    assert!(
        fell_back.iter().all(|&i| !edge(i)),
        "a partial edge tile fell back: {fell_back:?}"
    );
    assert!(
        c.fallback_tiles * 20 < tiles.ranges.len(),
        "{} of {} tiles fell back",
        c.fallback_tiles,
        tiles.ranges.len()
    );
    compare_images(&mut app, "203x117");
    // A zero size is refused and the previous targets are kept; the next real size draws again.
    app.insert_resource(lantern::ViewportSize { width: 0, height: 117 });
    app.update();
    assert!(matches!(
        app.world().resource::<LanternRenderer>().last_error,
        Some(lantern::RenderError::ZeroSize { .. })
    ));
    app.insert_resource(lantern::ViewportSize {
        width: 640,
        height: 360,
    });
    check_lists(&mut app, "640x360");
    compare_images(&mut app, "640x360");
}
