//! Budget abuse: 1,000,000 point lights against the default budget of 1,024.
//! The frame keeps working, the dropped count is exactly what the scene was
//! built to drop, and memory stays bounded: Lantern's own memory grows by at
//! most `BYTES_PER_LIGHT` per light on top of the ECS data while `Cull` takes
//! its fused pass, and by at most `INDEXED_BYTES_PER_LIGHT` once the lights
//! stand still long enough for the indexed path (its `LightStore` and index
//! keep a record per light), and the GPU buffers by what the budget needs, not
//! the light count. One test in its own binary, so the resident set it
//! measures is its own.

use glam::Vec3;
use lantern::prelude::*;
use lantern_tests::rss_bytes as rss;

const LIGHTS: usize = 1_000_000;
/// Lights placed well inside the view frustum; the rest sit behind the camera.
const IN_VIEW: usize = 200_000;
/// Lantern's memory per light, on top of the ECS's own, on the fused path (the stated bound).
const BYTES_PER_LIGHT: u64 = 64;
/// The same on the indexed path, store and index included (the stated bound).
const INDEXED_BYTES_PER_LIGHT: u64 = 192;
/// The GPU buffers may grow to this, whatever the light count (the budget bounds them).
const GPU_BUFFER_BOUND: u64 = 8 << 20;

#[test]
fn a_million_lights_over_a_budget_of_1024_keep_working_in_bounded_memory() {
    let ctx = lantern_tests::require_gpu!();
    let mut app = lantern_tests::app(&ctx, 160, 90);
    lantern_tests::spawn_mesh(
        &mut app,
        Mesh::plane(40.0, 8),
        Transform::IDENTITY,
        PhongMaterial::matte(Vec3::splat(0.6)),
    );
    lantern_tests::set_camera(
        &mut app,
        Camera::perspective(1.0, 0.1, 100.0),
        Transform::from_xyz(0.0, 5.0, 10.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
    let budget = app.world().resource::<LightingSettings>().max_lights;
    assert_eq!(budget, 1024, "the default budget");
    app.update();
    let before_spawn = rss();

    // In view: an 8 m × 6 m patch just above the floor, range 0.3, far inside
    // the frustum. Behind: the same, 30 m behind the camera (far outside).
    let side = (IN_VIEW as f32).sqrt().ceil() as usize;
    let world = app.world_mut();
    let batch: Vec<_> = (0..LIGHTS)
        .map(|i| {
            let k = i % IN_VIEW;
            let (x, z) = ((k % side) as f32 / side as f32, (k / side) as f32 / side as f32);
            let p = Vec3::new(x * 8.0 - 4.0, 0.2, z * 6.0 - 3.0);
            let p = if i < IN_VIEW { p } else { p + Vec3::new(0.0, 0.0, 40.0) };
            let c = Vec3::new(0.2 + x, 0.3, 1.2 - x) * (0.5 + (i % 7) as f32 * 0.1);
            (PointLight::new(c).with_range(0.3), Transform::from_translation(p))
        })
        .collect();
    world.spawn_batch(batch);
    let after_spawn = rss();

    let (mut peak, mut fused_peak, mut fused_frames) = (after_spawn, after_spawn, 0);
    // Nothing moves: after a few frames (the fused pass counts changes on one
    // frame in `COUNT_EVERY` until few change) `Cull` takes the indexed path.
    let frames = lantern::systems::cull::COUNT_EVERY as usize + 3;
    for frame in 0..frames {
        let image = lantern_tests::render(&mut app);
        let stats = app.world().resource::<LightingStats>();
        peak = peak.max(rss());
        if !stats.indexed {
            fused_peak = peak;
            fused_frames += 1;
        }
        assert_eq!(stats.lights_seen, LIGHTS);
        assert_eq!(stats.lights_valid, LIGHTS);
        assert_eq!(
            stats.lights_visible, IN_VIEW,
            "frame {frame}: every light in view, none behind"
        );
        assert_eq!(stats.lights_kept, budget);
        assert_eq!(stats.lights_dropped, IN_VIEW - budget);
        assert_eq!(image.non_finite_count(), 0);
        assert!(
            image.color.iter().any(|c| c[3] > 0.0 && c[0] + c[1] + c[2] > 0.1),
            "the floor is lit"
        );
    }
    assert!(fused_frames >= 3, "the first frames take the fused pass");
    assert!(
        app.world().resource::<LightingStats>().indexed,
        "still lights end on the indexed path"
    );
    let gpu = app.world().resource::<LanternRenderer>().renderer.memory();
    let ecs = after_spawn.saturating_sub(before_spawn);
    let (fused, indexed) = (fused_peak.saturating_sub(after_spawn), peak.saturating_sub(after_spawn));
    let store = app.world().resource::<lantern::LightStore>().heap_bytes();
    println!(
        "{LIGHTS} lights: ECS data {:.1} MiB ({} B/light); Lantern on top {:.1} MiB ({:.1} B/light) on the fused path, \
         {:.1} MiB ({:.1} B/light) on the indexed path (light store {:.1} B/light); GPU buffers {} B",
        ecs as f64 / 1048576.0,
        ecs / LIGHTS as u64,
        fused as f64 / 1048576.0,
        fused as f64 / LIGHTS as f64,
        indexed as f64 / 1048576.0,
        indexed as f64 / LIGHTS as f64,
        store as f64 / LIGHTS as f64,
        gpu.buffers
    );
    assert!(
        fused <= BYTES_PER_LIGHT * LIGHTS as u64,
        "Lantern added {fused} bytes on the fused path, over {BYTES_PER_LIGHT} per light"
    );
    assert!(
        indexed <= INDEXED_BYTES_PER_LIGHT * LIGHTS as u64,
        "Lantern added {indexed} bytes on the indexed path, over {INDEXED_BYTES_PER_LIGHT} per light"
    );
    assert!(gpu.buffers <= GPU_BUFFER_BOUND, "GPU buffers {} B", gpu.buffers);
}
