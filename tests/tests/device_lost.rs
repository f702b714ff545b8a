//! A lost device (here `wgpu::Device::destroy`, the closest thing lavapipe
//! allows) gives `RenderError::DeviceLost` every frame after it: nothing
//! panics, the CPU lighting systems keep running, read-backs fail with the
//! typed error, and a windowed app exits with `WindowError::Device` instead
//! of hanging. One event loop per process: the window part is the one test
//! here that opens one.

use bevy_app::{App, AppExit, Update};
use bevy_ecs::prelude::*;
use glam::Vec3;
use lantern::prelude::*;
use lantern::window::{LanternWindowPlugin, WindowError, WindowOutcome, WindowSettings};
use lantern::{GpuContext, RenderError};
use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};

fn scene(app: &mut App) {
    lantern_tests::showcase(app, Vec3::ZERO);
    lantern_tests::set_camera(
        app,
        Camera::default(),
        Transform::from_xyz(0.0, 3.0, 8.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
}

fn own_device() -> Option<GpuContext> {
    // Its own device (destroying the binary's shared one would break the others).
    lantern_tests::gpu()?;
    Some(GpuContext::from_instance(lantern_tests::validation::instance(), None).expect("a second device"))
}

fn app_on(ctx: &GpuContext) -> App {
    let mut app = App::new();
    app.insert_resource(ctx.clone());
    app.add_plugins(LanternPlugin::headless(64, 64));
    scene(&mut app);
    app
}

fn last_error(app: &App) -> Option<RenderError> {
    app.world().resource::<LanternRenderer>().last_error.clone()
}

/// wgpu reports the loss once the work already queued has finished, at a
/// later poll: updates until the error shows, at most `MAX_UPDATES` of them.
fn update_until_lost(app: &mut App) -> (RenderError, u32) {
    for n in 1..=MAX_UPDATES {
        app.update();
        if let Some(e @ RenderError::DeviceLost { .. }) = last_error(app) {
            return (e, n);
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    panic!("no DeviceLost after {MAX_UPDATES} updates: {:?}", last_error(app));
}

/// A bound on the updates before the loss shows (a count, not a time).
const MAX_UPDATES: u32 = 200;

#[test]
fn a_destroyed_device_gives_a_typed_error_and_the_lighting_keeps_running() {
    let Some(ctx) = own_device() else { return };
    let mut app = app_on(&ctx);
    app.update();
    assert_eq!(last_error(&app), None);
    let before = app
        .world()
        .resource::<LanternRenderer>()
        .renderer
        .read_back()
        .expect("read back");
    assert!(before.color.iter().any(|c| c[3] > 0.0));

    ctx.device.destroy();
    let (_, n) = update_until_lost(&mut app);
    eprintln!("the loss showed {n} update(s) after the destroy");
    for _ in 0..3 {
        app.update();
        match last_error(&app) {
            Some(RenderError::DeviceLost { reason, .. }) => assert_eq!(reason, "Destroyed"),
            other => panic!("expected DeviceLost, got {other:?}"),
        }
        let stats = app.world().resource::<LightingStats>();
        assert_eq!(stats.lights_kept, 6, "the CPU stages still run");
        assert_eq!(stats.draws, 0, "nothing is drawn on a lost device");
    }
    let r = app.world().resource::<LanternRenderer>().renderer.read_back();
    assert!(matches!(r, Err(RenderError::DeviceLost { .. })), "{r:?}");
    let message = last_error(&app).unwrap().to_string();
    assert!(message.contains("device was lost"), "{message}");
}

#[test]
fn a_game_that_owns_its_device_reports_the_loss_from_its_own_callback() {
    let Some(own) = own_device() else { return };
    // The game's own context: `from_parts` installs no callback of Lantern's.
    let ctx = GpuContext::from_parts(own.instance, own.adapter, own.device, own.queue);
    let reporter = ctx.clone();
    ctx.device.set_device_lost_callback(move |reason, message| {
        reporter.report_device_lost(reason, format!("the game saw: {message}"));
    });
    let mut app = app_on(&ctx);
    app.update();
    ctx.device.destroy();
    match update_until_lost(&mut app).0 {
        RenderError::DeviceLost { reason, message } => {
            assert_eq!(reason, "Destroyed");
            assert!(message.starts_with("the game saw"), "{message}");
        }
        other => panic!("expected DeviceLost, got {other:?}"),
    }
}

#[test]
fn an_unreported_loss_makes_read_back_fail_instead_of_panicking() {
    let Some(own) = own_device() else { return };
    // Nobody watches this device: Lantern only sees the invalid calls.
    let ctx = GpuContext::from_parts(own.instance, own.adapter, own.device, own.queue);
    let mut app = app_on(&ctx);
    app.update();
    ctx.device.destroy();
    app.update();
    let r = app.world().resource::<LanternRenderer>().renderer.read_back();
    assert!(
        matches!(r, Err(RenderError::Readback(_) | RenderError::DeviceLost { .. })),
        "{r:?}"
    );
}

#[derive(Resource, Default)]
struct Updates(u32);

#[derive(Resource)]
struct Counter(Arc<AtomicU32>);

fn count_updates(n: Res<Updates>, counter: Res<Counter>) {
    counter.0.store(n.0, Ordering::SeqCst);
}

/// Destroys the device on the fifth update.
fn destroy_on_fifth(mut n: ResMut<Updates>, ctx: Res<GpuContext>) {
    n.0 += 1;
    if n.0 == 5 {
        ctx.device.destroy();
    }
}

#[test]
fn a_window_exits_with_the_typed_error_when_its_device_is_lost() {
    lantern_tests::xvfb::in_a_display(
        "a_window_exits_with_the_typed_error_when_its_device_is_lost",
        "the device-lost window test",
        || {
            if lantern_tests::gpu().is_none() {
                return;
            }
            let mut app = App::new();
            let settings = WindowSettings {
                title: "lantern device lost".into(),
                width: 160,
                height: 90,
                any_thread: true,
                ..Default::default()
            };
            app.add_plugins(LanternWindowPlugin::new("", 160, 90).with_settings(settings));
            scene(&mut app);
            app.init_resource::<Updates>()
                .add_systems(Update, (destroy_on_fifth, count_updates).chain());
            // `run` consumes the app's world: what it ended with comes out through these.
            let outcome = app.world().resource::<WindowOutcome>().clone();
            let updates = Arc::new(AtomicU32::new(0));
            app.insert_resource(Counter(updates.clone()));
            let start = std::time::Instant::now();
            let exit = app.run();
            assert_eq!(exit, AppExit::error(), "the app ends with an error code");
            match outcome.error() {
                Some(WindowError::Device(RenderError::DeviceLost { reason, .. })) => assert_eq!(reason, "Destroyed"),
                other => panic!("expected WindowError::Device(DeviceLost), got {other:?}"),
            }
            let updates = updates.load(Ordering::SeqCst);
            assert!(
                (5..5 + MAX_UPDATES).contains(&updates),
                "exited {updates} updates in (a hang would never return)"
            );
            eprintln!("exited after {updates} updates, {:?}", start.elapsed());
        },
    );
}
