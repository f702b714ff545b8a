//! How often the kept cluster runs (`lantern::cluster::ReuseCache`) walk a
//! light: `peer-bevy`'s scenes 2 and 3 (10,000 lights of range 1, 1,000 of
//! range 10, at depths 1 to 100 in its 16x9x24 grid), through
//! `AssignBuffers::add_block_reusing` itself, in chunks of 128 lights as
//! `Assign` takes them. The lights wobble as in `peer-bevy` (about 0.0015
//! units a frame, around a fixed point) or move in straight lines at a
//! given speed. Prints, per light and frame, the runs reused, the
//! certifications (two walks each), the certifications that failed (two
//! more) and the plain walks, over 180 frames after 20 of warm-up.
//!
//! `cargo run --release -p lantern-benches --bin reuse_walks`

use glam::Vec3;
use lantern::cluster::{AssignBuffers, ClusterLayout, LightBound, ReuseCache, ReuseCounts};
use lantern::settings::ClusterGrid;

/// The light's offset from its rest point at time `t` (seconds, 60 frames a second).
#[derive(Clone, Copy)]
enum Motion {
    /// `peer-bevy`'s wobble: 0.05 units around the rest point.
    Wobble,
    /// A straight line, this many units a frame.
    Straight(f32),
}

impl Motion {
    fn offset(self, phase: f32, t: f32) -> Vec3 {
        match self {
            Motion::Wobble => {
                let a = phase + t;
                Vec3::new(a.sin(), (a * 1.3).cos(), (a * 0.7).sin()) * 0.05
            }
            Motion::Straight(speed) => {
                let dir = Vec3::new(phase.sin(), (phase * 2.3).cos(), (phase * 1.7).sin()).normalize();
                dir * speed * t * 60.0
            }
        }
    }
}

struct Lcg(u64);

impl Lcg {
    fn f(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32) / (1u64 << 24) as f32
    }
}

/// A point in the view, depth 1 to 100 evenly by volume.
fn in_view(rng: &mut Lcg, tan_y: f32, aspect: f32) -> Vec3 {
    let depth = (1.0 + rng.f() * (100f32.powi(3) - 1.0)).cbrt();
    let x = (rng.f() * 2.0 - 1.0) * depth * tan_y * aspect;
    let y = (rng.f() * 2.0 - 1.0) * depth * tan_y;
    Vec3::new(x, y, -depth)
}

fn simulate(layout: &ClusterLayout, lights: usize, radius: f32, motion: Motion) -> (ReuseCounts, f64) {
    const CHUNK: usize = 128;
    const FRAMES: u32 = 200;
    const WARMUP: u32 = 20;
    let (fov, aspect) = (std::f32::consts::FRAC_PI_4, 1920.0 / 1080.0);
    let mut rng = Lcg(7);
    let rest: Vec<Vec3> = (0..lights)
        .map(|_| in_view(&mut rng, (fov * 0.5).tan(), aspect))
        .collect();
    let mut caches: Vec<ReuseCache> = (0..lights.div_ceil(CHUNK)).map(|_| ReuseCache::default()).collect();
    let mut buffers = AssignBuffers::default();
    let mut total = ReuseCounts::default();
    for frame in 0..FRAMES {
        let t = frame as f32 / 60.0;
        let bounds: Vec<LightBound> = (0..lights)
            .map(|i| LightBound::point(rest[i] + motion.offset(i as f32 * 0.618, t), radius))
            .collect();
        let mut own = buffers.begin(layout.cluster_count());
        for (k, chunk) in bounds.chunks(CHUNK).enumerate() {
            let first = (k * CHUNK) as u32;
            let counts =
                own.add_block_reusing::<true>(layout, false, k, chunk.iter(), first, false, &mut caches[k], (1, frame));
            if frame >= WARMUP {
                total.add(counts);
            }
        }
        buffers = own;
    }
    (total, lights as f64 * f64::from(FRAMES - WARMUP))
}

fn main() {
    let grid = ClusterGrid {
        x: 16,
        y: 9,
        z: 24,
        first_slice_depth: 5.0,
    };
    let layout = ClusterLayout::new(&grid, std::f32::consts::FRAC_PI_4, 1920.0 / 1080.0, 0.1, 1000.0);
    println!(
        "# per light and frame; walks = 2 certified + 2 failed + walked (a failed certification is also walked once)"
    );
    println!("scene                   motion            reused  certified  failed  walked   walks");
    for (name, lights, radius) in [
        ("2: 10,000 of range 1", 10_000, 1.0),
        ("3: 1,000 of range 10", 1_000, 10.0),
    ] {
        for (label, motion) in [
            ("wobble", Motion::Wobble),
            ("straight 0.0015", Motion::Straight(0.0015)),
            ("straight 0.01", Motion::Straight(0.01)),
            ("straight 0.05", Motion::Straight(0.05)),
        ] {
            let (c, n) = simulate(&layout, lights, radius, motion);
            let per = |x: u32| f64::from(x) / n;
            let walks = per(2 * c.certified + 2 * c.failed + c.walked);
            println!(
                "{name:<23} {label:<16} {:>7.3} {:>10.3} {:>7.3} {:>7.3} {:>7.3}",
                per(c.reused),
                per(c.certified),
                per(c.failed),
                per(c.walked),
                walks
            );
        }
    }
}
