//! A real window under X11: open it, render frames, resize it, inject a 0×0
//! size, a minimize and every surface outcome through the seam, check the
//! input path, copy frames back and compare them with the headless render,
//! then close it (exit code 0). Zero wgpu validation errors throughout.
//!
//! An event loop can be created once per process, so this binary has one
//! test. Without `DISPLAY`, it starts its own `Xvfb` and runs itself again
//! inside it; without Xvfb it skips with a message, unless `CI` or
//! `LANTERN_REQUIRE_GPU=1` is set, which makes it fail.

use bevy_app::{App, AppExit, Update};
use bevy_ecs::prelude::*;
use glam::Vec3;
use lantern::GpuContext;
use lantern::prelude::*;
use lantern::window::{
    CapturedFrame, Input, Key, KeyInput, LanternWindowPlugin, SurfaceOutcome, WindowControl, WindowInfo, WindowInput,
    WindowSettings, WindowUnavailable,
};
use lantern_tests::{render, set_camera, showcase};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

const TEST_NAME: &str = "window_end_to_end";
const SIZE: (u32, u32) = (320, 180);
const RESIZED: (u32, u32) = (400, 240);
/// Updates after which the script gives up (a stuck step fails the test; this is a count, not a time).
const MAX_UPDATES: u32 = 3000;

#[test]
fn window_end_to_end() {
    lantern_tests::xvfb::in_a_display(TEST_NAME, "the window test", run_in_window);
}

/// What the script saw, handed out of the app (which `run` consumes).
#[derive(Default)]
struct Seen {
    captures: Vec<CapturedFrame>,
    camera: Option<Transform>,
    step: usize,
    failure: Option<String>,
    format: Option<wgpu::TextureFormat>,
    ctx: Option<GpuContext>,
    key_messages: usize,
}

#[derive(Resource, Clone)]
struct Shared(Arc<Mutex<Seen>>);

/// Script state: the step, the update it started on, the surface counters
/// then, and the counters just before the surface outcomes were injected.
#[derive(Resource, Default)]
struct Script {
    step: usize,
    updates: u32,
    since: u32,
    fresh: bool,
    mark: lantern::SurfaceStats,
    outcome_mark: lantern::SurfaceStats,
}

fn fail(seen: &mut Seen, exit: &mut MessageWriter<AppExit>, msg: String) {
    seen.failure.get_or_insert(msg);
    exit.write(AppExit::error());
}

fn place_scene(app: &mut App) {
    showcase(app, Vec3::ZERO);
    set_camera(
        app,
        Camera::default(),
        Transform::from_xyz(0.0, 3.0, 8.0).looking_at(Vec3::new(0.0, 0.5, 0.0), Vec3::Y),
    );
}

fn run_in_window() {
    if lantern_tests::gpu().is_none() {
        return;
    }
    let mut app = App::new();
    let settings = WindowSettings {
        title: "lantern window test".into(),
        width: SIZE.0,
        height: SIZE.1,
        any_thread: true,
        capture: true,
        ..Default::default()
    };
    app.add_plugins(LanternWindowPlugin::new("", SIZE.0, SIZE.1).with_settings(settings));
    if let Some(WindowUnavailable(e)) = app.world().get_resource::<WindowUnavailable>() {
        panic!("DISPLAY is set but no window could be opened: {e}");
    }
    let ctx = app.world().resource::<GpuContext>().clone();
    let errors = Arc::new(AtomicUsize::new(0));
    let counter = errors.clone();
    ctx.device.on_uncaptured_error(Arc::new(move |e| {
        eprintln!("wgpu error: {e}");
        counter.fetch_add(1, Ordering::SeqCst);
    }));
    place_scene(&mut app);
    let seen = Arc::new(Mutex::new(Seen {
        ctx: Some(ctx.clone()),
        ..Default::default()
    }));
    app.insert_resource(Shared(seen.clone()));
    app.init_resource::<Script>();
    app.add_systems(Update, script);
    let exit = app.run();
    let seen = seen.lock().unwrap();
    if let Some(f) = &seen.failure {
        panic!("window script failed at step {}: {f}", seen.step);
    }
    assert_eq!(exit, AppExit::Success, "closing the window ends the app with success");
    assert_eq!(seen.step, STEPS, "every step of the script ran");
    assert_eq!(errors.load(Ordering::SeqCst), 0, "wgpu validation errors");
    assert!(seen.key_messages >= 2, "key messages reached the game");
    compare_with_headless(&seen);
}

/// The last step: the close was requested.
const STEPS: usize = 11;

/// The scripted session, one step at a time; each step waits for its condition.
#[allow(clippy::too_many_arguments, clippy::collapsible_match)]
fn script(
    mut s: ResMut<Script>,
    mut control: ResMut<WindowControl>,
    info: Res<WindowInfo>,
    stats: Res<LightingStats>,
    size: Res<ViewportSize>,
    input: Res<Input>,
    mut keys: MessageReader<KeyInput>,
    shared: Res<Shared>,
    mut exit: MessageWriter<AppExit>,
    camera: Query<&Transform, With<Camera>>,
) {
    s.updates += 1;
    let mut seen = shared.0.lock().unwrap();
    seen.key_messages += keys.read().count();
    let st = stats.surface;
    if s.updates == 1 || s.fresh {
        (s.fresh, s.since, s.mark) = (false, s.updates, st);
    }
    let waited = s.updates - s.since;
    if s.updates > MAX_UPDATES {
        return fail(
            &mut seen,
            &mut exit,
            format!("stuck after {MAX_UPDATES} updates; {st:?}, {info:?}"),
        );
    }
    let mut next = false;
    match s.step {
        // Real frames are presented at the initial size.
        0 => {
            if st.presented >= 3 && info.size == SIZE {
                seen.format = info.format;
                seen.camera = camera.iter().next().copied();
                control.capture_next = true;
                next = true;
            }
        }
        1 => {
            if let Some(c) = control.captured.take() {
                seen.captures.push(c);
                control.request_size = Some(RESIZED);
                next = true;
            }
        }
        // A real resize: the surface and Lantern's targets follow.
        2 => {
            if info.size == RESIZED
                && *size
                    == (ViewportSize {
                        width: RESIZED.0,
                        height: RESIZED.1,
                    })
            {
                if st.presented >= s.mark.presented + 2 {
                    control.capture_next = true;
                    next = true;
                }
            } else if waited > 600 {
                return fail(
                    &mut seen,
                    &mut exit,
                    format!("resize to {RESIZED:?} never arrived: {info:?}"),
                );
            }
        }
        3 => {
            if let Some(c) = control.captured.take() {
                seen.captures.push(c);
                control.inject.push(WindowInput::Resized { width: 0, height: 0 });
                next = true;
            }
        }
        // 0×0: the systems keep running, nothing is presented, the viewport keeps its size.
        4 | 6 => {
            if waited >= 8 {
                if st.presented != s.mark.presented || st.skipped < s.mark.skipped + 7 {
                    return fail(&mut seen, &mut exit, format!("frames presented while hidden: {st:?}"));
                }
                if !info.minimized || size.width != RESIZED.0 || stats.lights_kept == 0 {
                    return fail(&mut seen, &mut exit, format!("hidden state wrong: {info:?} {size:?}"));
                }
                control.inject.push(if s.step == 4 {
                    WindowInput::Resized {
                        width: RESIZED.0,
                        height: RESIZED.1,
                    }
                } else {
                    WindowInput::Minimized(false)
                });
                next = true;
            }
        }
        5 => {
            if st.presented >= s.mark.presented + 2 && !info.minimized {
                control.inject.push(WindowInput::Minimized(true));
                next = true;
            }
        }
        // Every surface outcome, one per frame, then frames present again.
        7 => {
            if st.presented >= s.mark.presented + 2 {
                control.inject_surface.extend([
                    SurfaceOutcome::Suboptimal,
                    SurfaceOutcome::Timeout,
                    SurfaceOutcome::Occluded,
                    SurfaceOutcome::Outdated,
                    SurfaceOutcome::Lost,
                    SurfaceOutcome::Validation,
                    SurfaceOutcome::Success,
                ]);
                s.outcome_mark = st;
                next = true;
            }
        }
        8 => {
            if control.inject_surface.is_empty() && st.presented >= s.outcome_mark.presented + 4 {
                let m = s.outcome_mark;
                let checks = [
                    ("suboptimal", st.suboptimal, m.suboptimal + 1),
                    ("timeout", st.timeout, m.timeout + 1),
                    ("occluded", st.occluded, m.occluded + 1),
                    ("outdated", st.outdated, m.outdated + 1),
                    ("lost", st.lost, m.lost + 1),
                    ("validation", st.validation, m.validation + 1),
                    // Suboptimal and Outdated reconfigure, Lost recreates and configures.
                    ("configured", st.configured.min(m.configured + 3), m.configured + 3),
                    ("created", st.created, m.created + 1),
                    // Timeout, Occluded, Outdated, Lost and Validation skip their frame.
                    ("skipped", st.skipped, m.skipped + 5),
                ];
                for (name, got, want) in checks {
                    if got != want {
                        return fail(&mut seen, &mut exit, format!("{name}: {got}, want {want}; {st:?}"));
                    }
                }
                if info.last_error != Some(lantern::window::WindowError::SurfaceValidation) {
                    return fail(&mut seen, &mut exit, format!("validation not reported: {info:?}"));
                }
                control.inject.push(WindowInput::Key {
                    key: Key::W,
                    pressed: true,
                });
                next = true;
            }
        }
        // Input reaches the game as a resource and as messages.
        9 => {
            if !(input.is_pressed(Key::W) && input.just_pressed(Key::W)) {
                return fail(&mut seen, &mut exit, format!("W not pressed: {input:?}"));
            }
            control.inject.push(WindowInput::Key {
                key: Key::W,
                pressed: false,
            });
            next = true;
        }
        10 => {
            if input.is_pressed(Key::W) || !input.just_released.contains(&Key::W) {
                return fail(&mut seen, &mut exit, format!("W not released: {input:?}"));
            }
            control.inject.push(WindowInput::CloseRequested);
            next = true;
        }
        // CloseRequested ends the loop after this update; nothing more should run.
        11 => {
            return fail(&mut seen, &mut exit, "the app kept running after CloseRequested".into());
        }
        _ => {}
    }
    if next {
        s.step += 1;
        s.fresh = true;
        seen.step = s.step;
    }
}

/// Each captured frame equals the headless render of the same scene and camera
/// at the same size within one 8-bit step (uncovered pixels: the clear colour, black).
fn compare_with_headless(seen: &Seen) {
    let ctx = seen.ctx.clone().unwrap();
    let camera = seen.camera.expect("camera");
    assert_eq!(seen.captures.len(), 2);
    println!("surface format {:?}", seen.format);
    for (capture, (w, h)) in seen.captures.iter().zip([SIZE, RESIZED]) {
        let img = &capture.image.image;
        assert_eq!(img.dimensions(), (w, h), "captured size");
        let mut app = lantern_tests::app(&ctx, w, h);
        place_scene(&mut app);
        set_camera(&mut app, Camera::default(), camera);
        let reference = render(&mut app);
        let want = reference.to_srgb8();
        let (mut covered, mut worst) = (0, 0u8);
        for (i, px) in img.pixels().enumerate() {
            let (x, y) = (i as u32 % w, i as u32 / w);
            let r = want.get_pixel(x, y).0;
            worst = worst.max((0..3).map(|k| px[k].abs_diff(r[k])).max().unwrap());
            covered += (reference.color[i][3] > 0.0) as usize;
        }
        let path = lantern_tests::image_dir().join(format!("window-{w}x{h}.png"));
        capture.image.save_png(&path).unwrap();
        println!(
            "{w}x{h}: copied from the {}, {covered} covered px, worst difference {worst} steps; wrote {}",
            if capture.from_surface {
                "surface texture"
            } else {
                "offscreen output"
            },
            path.display()
        );
        assert!(covered > (w * h / 4) as usize);
        assert!(
            worst <= 1,
            "{w}x{h}: the window frame is {worst} steps from the headless render"
        );
    }
}
