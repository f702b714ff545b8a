//! Per-frame CPU cost of Lantern's light pipeline (Cull + Rank + Assign +
//! Pack, no renderer) with every light moving every frame.
//!
//! `cargo bench -p lantern-benches --bench frame`
//!
//! Each case times one `app.update()`. The `motion-only` cases time the same
//! app with Lantern's systems present but no camera (they return at once), so
//! the difference is Lantern's own cost.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use lantern::prelude::*;
use lantern_benches::{Layout, app};
use std::time::Duration;

fn frame(c: &mut Criterion) {
    let mut group = c.benchmark_group("frame");
    group
        .sample_size(30)
        .measurement_time(Duration::from_secs(4))
        .warm_up_time(Duration::from_secs(1));
    for (layout, name) in [(Layout::Frustum, "a-frustum"), (Layout::ManyLights, "b-many_lights")] {
        for count in [1_000usize, 10_000, 100_000] {
            let mut a = app(layout, count, ClusterGrid::default());
            a.update();
            let s = *a.world().resource::<LightingStats>();
            eprintln!(
                "{name} {count}: visible {}, kept {}, clusters {}, pairs {}, max/cluster {}",
                s.lights_visible, s.lights_kept, s.clusters, s.cluster_light_pairs, s.max_lights_per_cluster
            );
            group.bench_with_input(BenchmarkId::new(name, count), &count, |b, _| b.iter(|| a.update()));
            // Same app without a camera: motion and schedule only.
            let mut idle = app(layout, count, ClusterGrid::default());
            let world = idle.world_mut();
            let cam = world
                .query_filtered::<bevy_ecs::entity::Entity, bevy_ecs::query::With<Camera>>()
                .single(world)
                .unwrap();
            world.despawn(cam);
            group.bench_with_input(
                BenchmarkId::new(format!("{name}-motion-only"), count),
                &count,
                |b, _| b.iter(|| idle.update()),
            );
        }
    }
    group.finish();
}

criterion_group!(benches, frame);
criterion_main!(benches);
