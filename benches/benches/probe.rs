//! Time per light-probe query (`lantern::probe`) with 1,000 kept point lights.
//!
//! `cargo bench -p lantern-benches --bench probe`
//!
//! The scene is the `frame` bench's layout (a): 1,000 point lights uniform by
//! volume in the view frustum between depth 1 and 100, all kept, at range 1
//! (`range-1`) and, for longer cluster lists, range 5 (`range-5`). Each
//! iteration asks one point of a fixed set of 1,024 (cycled), with a random
//! normal:
//! - `in-view`: points drawn like the lights, inside the view: the directional
//!   lights plus one cluster's list;
//! - `out-of-view`: the same points mirrored behind the camera: every kept light.
//!
//! `irradiance` is the white Lambertian query; `color` a glossy Phong material
//! (one `powf` per lit light); `reaching` counts the lights that reach the point.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use glam::Vec3;
use lantern::prelude::*;
use lantern::{PackedLights, Probe};
use lantern_benches::{Layout, Lcg, app, frustum_point};
use std::hint::black_box;
use std::time::Duration;

const POINTS: usize = 1024;

/// Points in the view frustum (as the lights are placed) and random unit normals.
fn points(fov_y: f32, aspect: f32) -> (Vec<Vec3>, Vec<Vec3>) {
    let mut rng = Lcg(99);
    let tan_y = (fov_y * 0.5).tan();
    let mut ps = Vec::with_capacity(POINTS);
    let mut ns = Vec::with_capacity(POINTS);
    while ps.len() < POINTS {
        let p = frustum_point(&mut rng, tan_y, aspect, 0.99);
        let n = Vec3::new(rng.f(), rng.f(), rng.f()) * 2.0 - 1.0;
        if n.length_squared() > 0.01 {
            ps.push(p);
            ns.push(n.normalize());
        }
    }
    (ps, ns)
}

fn bench_queries(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    case: &str,
    probe: Probe<'_>,
    ps: &[Vec3],
    ns: &[Vec3],
) {
    let glossy = PhongMaterial::glossy(Vec3::new(0.8, 0.6, 0.4), 0.5, 32.0);
    let mut i = 0usize;
    let mut next = move || {
        i = (i + 1) % POINTS;
        i
    };
    group.bench_function(BenchmarkId::new("irradiance", case), |b| {
        b.iter(|| {
            let k = next();
            black_box(probe.irradiance(black_box(ps[k]), ns[k]))
        })
    });
    group.bench_function(BenchmarkId::new("color", case), |b| {
        b.iter(|| {
            let k = next();
            black_box(probe.color(black_box(ps[k]), ns[k], &glossy))
        })
    });
    group.bench_function(BenchmarkId::new("reaching", case), |b| {
        b.iter(|| {
            let k = next();
            black_box(probe.reaching(black_box(ps[k]), ns[k]).map(|r| r.count()))
        })
    });
}

fn probe(c: &mut Criterion) {
    let mut group = c.benchmark_group("probe");
    group
        .sample_size(50)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1));
    for range in [1.0f32, 5.0] {
        let mut a = app(Layout::Frustum, 1_000, ClusterGrid::default());
        let world = a.world_mut();
        for mut l in world.query::<&mut PointLight>().iter_mut(world) {
            l.range = Some(range);
        }
        let cam = *world.query::<&Camera>().single(world).unwrap();
        a.update();
        let packed = a.world().resource::<PackedLights>();
        let probe = packed.probe();
        assert_eq!(packed.lights.len(), 1_000, "every light is kept");
        let (in_view, ns) = points(cam.fov_y, 1920.0 / 1080.0);
        let behind: Vec<Vec3> = in_view.iter().map(|p| Vec3::new(p.x, p.y, -p.z)).collect();
        let listed: usize = in_view
            .iter()
            .map(|&p| probe.light_indices(probe.lookup(p)).count())
            .sum();
        let reaching: usize = in_view
            .iter()
            .zip(&ns)
            .map(|(&p, &n)| probe.reaching(p, n).unwrap().count())
            .sum();
        eprintln!(
            "range {range}: 1000 kept, in view {:.1} lights listed and {:.2} reaching per point; out of view 1000 listed",
            listed as f64 / POINTS as f64,
            reaching as f64 / POINTS as f64
        );
        bench_queries(&mut group, &format!("range-{range}/in-view"), probe, &in_view, &ns);
        bench_queries(&mut group, &format!("range-{range}/out-of-view"), probe, &behind, &ns);
    }
    // Out of view the cost is linear in the kept lights: the same query with 4,000.
    let mut a = app(Layout::Frustum, 4_000, ClusterGrid::default());
    a.update();
    let packed = a.world().resource::<PackedLights>();
    assert_eq!(packed.lights.len(), 4_000, "every light is kept");
    let (in_view, ns) = points(std::f32::consts::FRAC_PI_4, 1920.0 / 1080.0);
    let behind: Vec<Vec3> = in_view.iter().map(|p| Vec3::new(p.x, p.y, -p.z)).collect();
    let probe = packed.probe();
    let mut k = 0usize;
    group.bench_function(BenchmarkId::new("irradiance", "4000-kept/range-1/out-of-view"), |b| {
        b.iter(|| {
            k = (k + 1) % POINTS;
            black_box(probe.irradiance(black_box(behind[k]), ns[k]))
        })
    });
    group.finish();
}

criterion_group!(benches, probe);
criterion_main!(benches);
