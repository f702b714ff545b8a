//! The same scene and frame give bit-identical images: across apps in one
//! process, across thread counts for the CPU stages, and across processes
//! (the test runs itself again as a child and compares a hash of every frame).

use bevy_app::{App, Update};
use bevy_ecs::prelude::*;
use glam::Vec3;
use lantern::prelude::*;
use std::hash::{Hash, Hasher};

const CHILD: &str = "LANTERN_DETERMINISM_CHILD";

#[derive(Component)]
struct Drift(Vec3, f32);

#[derive(Resource, Default)]
struct Frame(u32);

fn drift(mut frame: ResMut<Frame>, mut q: Query<(&Drift, &mut Transform)>) {
    frame.0 += 1;
    let t = frame.0 as f32 * 0.1;
    for (d, mut tr) in &mut q {
        tr.translation = d.0 + Vec3::new((d.1 + t).sin(), 0.2 * (d.1 * 2.0 + t).cos(), (d.1 + t).cos()) * 0.5;
    }
}

/// The showcase plus 3,000 moving point lights over a budget of 512 (so the
/// ranking matters), with AOVs on.
fn scene(ctx: &lantern::GpuContext, threads: usize) -> App {
    let mut app = lantern_tests::app(ctx, 160, 90);
    app.init_resource::<Frame>().add_systems(Update, drift);
    {
        let mut s = app.world_mut().resource_mut::<LightingSettings>();
        s.max_lights = 512;
        s.threads = threads;
    }
    lantern_tests::showcase(&mut app, Vec3::ZERO);
    lantern_tests::set_camera(
        &mut app,
        Camera::default(),
        Transform::from_xyz(0.0, 4.0, 9.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
    for i in 0..3000 {
        let f = i as f32;
        let rest = Vec3::new(
            (f * 0.37).sin() * 7.0,
            0.3 + (f * 0.11).cos().abs() * 2.0,
            (f * 0.23).cos() * 7.0,
        );
        let c = Vec3::new(0.2 + (f * 0.7).sin().abs(), 0.2 + (f * 0.3).cos().abs(), 0.4) * 0.3;
        app.world_mut().spawn((
            PointLight::new(c).with_range(1.5),
            Transform::from_translation(rest),
            Drift(rest, f * 0.618),
        ));
    }
    app
}

/// Every frame's colour and AOVs, as raw bits.
fn frames(app: &mut App, n: usize) -> Vec<Vec<u32>> {
    (0..n)
        .map(|_| {
            let image = lantern_tests::render(app);
            assert_eq!(image.non_finite_count(), 0);
            let stats = app.world().resource::<LightingStats>();
            assert!(stats.lights_dropped > 0, "the budget must be exceeded");
            [&image.color, &image.position, &image.normal, &image.albedo]
                .into_iter()
                .flat_map(|v| v.iter().flatten().map(|c| c.to_bits()))
                .collect()
        })
        .collect()
}

fn hash(frames: &[Vec<u32>]) -> u64 {
    let mut h = std::hash::DefaultHasher::new();
    frames.hash(&mut h);
    h.finish()
}

#[test]
fn images_are_bit_identical_across_apps_threads_and_processes() {
    let ctx = lantern_tests::require_gpu!();
    if std::env::var_os(CHILD).is_some() {
        // The child: one run, its hash on stdout for the parent.
        println!("frames-hash {:016x}", hash(&frames(&mut scene(&ctx, 1), 4)));
        return;
    }
    let reference = frames(&mut scene(&ctx, 1), 4);
    let lit = reference[0]
        .iter()
        .step_by(4)
        .filter(|&&b| f32::from_bits(b) > 0.0)
        .count();
    assert!(lit > 1000, "the frame is lit ({lit} channels)");
    for threads in [1, 2, 4] {
        let again = frames(&mut scene(&ctx, threads), 4);
        for (i, (a, b)) in reference.iter().zip(&again).enumerate() {
            let differ = a.iter().zip(b).filter(|(x, y)| x != y).count();
            assert_eq!(differ, 0, "frame {i}, {threads} threads: {differ} values differ");
        }
    }
    let exe = std::env::current_exe().expect("test binary");
    let out = std::process::Command::new(exe)
        .args([
            "--exact",
            "images_are_bit_identical_across_apps_threads_and_processes",
            "--nocapture",
        ])
        .env(CHILD, "1")
        .output()
        .expect("run the child");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "child failed: {stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let child = stdout
        .lines()
        .find_map(|l| l.strip_prefix("frames-hash "))
        .unwrap_or_else(|| panic!("no hash from the child: {stdout}"));
    assert_eq!(
        child,
        format!("{:016x}", hash(&reference)),
        "another process rendered other bits"
    );
}
