//! The cluster assignment alone, on one thread: the walk of every kept
//! light's clusters and the join into the per-cluster lists
//! (`cluster::assign_lights_threaded` with one thread), on the kept lights
//! of a real frame.
//!
//! `cargo bench -p lantern-benches --bench assign`
//!
//! Each case runs a scene's app for a few frames, then assigns that frame's
//! kept lights again and again with its view's grid, the lists of the last
//! assignment deciding runs or pairs as in a frame:
//!
//! - `level`: `light_cost`'s scene 5 (1,024 of 101,000 lights kept, about
//!   29 clusters each, the default 32×18×48 grid; runs);
//! - `frustum-1k` and `frustum-10k`: `frame`'s `a-frustum` layout (range 1,
//!   uniform in the frustum; pairs);
//! - `large-1k`: the same 1,000 lights with range 10, as `peer-bevy`'s
//!   scene 3 (runs; on this finer grid about 189 pairs a light, five times
//!   that scene's);
//! - `spots-5k`: the first 5,000 of `frustum-10k`'s lights as spots of
//!   range 5 and outer half-angle π/6 pointing every way, as `peer-bevy`'s
//!   scene 4 (each cluster of a spot's rows tested against its cone).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use lantern::cluster::{self, ClusterLayout, ClusterLists, LightBound};
use lantern::prelude::*;
use lantern::systems::PackedLights;
use lantern_benches::{Layout, Level, app, level_app};
use std::time::Duration;

/// The frame's grid and its kept lights' view-space bounds (point lights only).
fn kept_bounds(app: &mut bevy_app::App, frames: usize) -> (ClusterLayout, Vec<LightBound>) {
    for _ in 0..frames {
        app.update();
    }
    let packed = app.world().resource::<PackedLights>();
    let view = packed.view.as_ref().expect("a view");
    let bounds = packed
        .bounds
        .iter()
        .filter(|b| b[3] >= 0.0)
        .map(|&[x, y, z, r]| LightBound::point(view.view_rotation * glam::Vec3::new(x, y, z), r))
        .collect();
    (view.layout.clone(), bounds)
}

fn assign(c: &mut Criterion) {
    let mut group = c.benchmark_group("assign");
    group
        .sample_size(50)
        .measurement_time(Duration::from_secs(4))
        .warm_up_time(Duration::from_secs(1));
    let frustum_1k = kept_bounds(&mut app(Layout::Frustum, 1_000, ClusterGrid::default()), 3);
    let large_1k = (
        frustum_1k.0.clone(),
        frustum_1k.1.iter().map(|b| LightBound::point(b.center, 10.0)).collect(),
    );
    let frustum_10k = kept_bounds(&mut app(Layout::Frustum, 10_000, ClusterGrid::default()), 3);
    // Directions spread over the sphere (a golden-angle spiral).
    let direction = |i: usize, n: usize| {
        let z = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
        let (s, c) = (i as f32 * 2.399_963).sin_cos();
        glam::Vec3::new((1.0 - z * z).sqrt() * c, (1.0 - z * z).sqrt() * s, z)
    };
    let spots_5k = (
        frustum_10k.0.clone(),
        (frustum_10k.1.iter().take(5_000).enumerate())
            .map(|(i, b)| LightBound::spot(b.center, direction(i, 5_000), 5.0, std::f32::consts::FRAC_PI_6))
            .collect(),
    );
    let cases = [
        ("level", kept_bounds(&mut level_app(Level::static_level(), true), 30)),
        ("frustum-1k", frustum_1k),
        ("frustum-10k", frustum_10k),
        ("large-1k", large_1k),
        ("spots-5k", spots_5k),
    ];
    for (name, (layout, bounds)) in &cases {
        let (mut scratch, mut out) = (Vec::new(), ClusterLists::default());
        cluster::assign_lights_threaded(layout, bounds, 0, 1, false, &mut scratch, &mut out);
        eprintln!(
            "{name}: {} lights, {} pairs, grid {:?}, runs {}",
            bounds.len(),
            out.pair_count(),
            layout.dims,
            cluster::assign_in_runs(bounds.len(), out.pair_count())
        );
        group.bench_with_input(BenchmarkId::new(*name, bounds.len()), bounds, |b, bounds| {
            b.iter(|| cluster::assign_lights_threaded(layout, bounds, 0, 1, false, &mut scratch, &mut out))
        });
    }
    group.finish();
}

criterion_group!(benches, assign);
criterion_main!(benches);
