//! Playing in a window: [`LanternWindowPlugin`] opens it and drives one
//! `App::update()` per redraw; WASD or the arrows step, R restarts, Escape
//! quits; the HUD is drawn with wgpu over Lantern's frame in the same frame.
//!
//! # The HUD in the same frame
//! The window hands Lantern the surface texture's view through
//! [`OutputTarget`] before each update, and Lantern's output pass (tone
//! mapping, sRGB) writes the scene into it at the end of the Render stage,
//! taking the view out of the resource. Just before that, [`grab_view`]
//! keeps a clone of the view (wgpu views are reference-counted); just after
//! the Render stage, [`draw_hud`] records the HUD's quads against it and
//! submits them on the same queue, so they land on top of the scene before
//! the window presents the texture. When nothing was written (minimized,
//! 0×0, a lost surface) nothing is drawn.

use crate::game::{Controller, GameClock, GameConfig, MoveIntent, RestartRequest, controlled_by};
use crate::hud::{self, HudInfo};
use crate::hud_gpu::HudRenderer;
use crate::scene::LevelSource;
use bevy_app::{App, AppExit, Plugin, PostUpdate, Update};
use bevy_ecs::prelude::*;
use glam::IVec2;
use lantern::window::{Input, Key, LanternWindowPlugin, WindowControl, WindowError, WindowSettings, WindowUnavailable};
use lantern::{GpuContext, LanternSystems, OutputStatus, OutputTarget, OutputView, ViewportSize};
use std::path::PathBuf;
use std::time::Instant;

/// How the window is set up.
#[derive(Clone, Debug, PartialEq)]
pub struct WindowOptions {
    /// Initial inner size.
    pub size: (u32, u32),
    /// Wait for vertical sync (`Fifo`); `false` presents as fast as it can.
    pub vsync: bool,
    /// Allow the event loop off the main thread (tests).
    pub any_thread: bool,
    /// Save the frame shown after this many updates to this file, then quit.
    pub screenshot: Option<(u64, PathBuf)>,
    /// Quit after this many updates.
    pub max_frames: Option<u64>,
}

impl Default for WindowOptions {
    fn default() -> Self {
        Self {
            size: (1280, 720),
            vsync: true,
            any_thread: false,
            screenshot: None,
            max_frames: None,
        }
    }
}

/// A windowed app playing `source`, or why no window could be opened.
pub fn build(
    source: &LevelSource,
    cfg: GameConfig,
    budget: Option<usize>,
    opts: &WindowOptions,
) -> Result<App, WindowError> {
    let mut app = App::new();
    let title = format!("Lantern: the safe path ({})", source.level().name.to_lowercase());
    let settings = WindowSettings {
        title: title.clone(),
        width: opts.size.0,
        height: opts.size.1,
        present_mode: if opts.vsync {
            wgpu::PresentMode::Fifo
        } else {
            wgpu::PresentMode::AutoNoVsync
        },
        any_thread: opts.any_thread,
        capture: opts.screenshot.is_some(),
        ..WindowSettings::default()
    };
    app.add_plugins(LanternWindowPlugin::new(title, opts.size.0, opts.size.1).with_settings(settings));
    if let Some(WindowUnavailable(e)) = app.world().get_resource::<WindowUnavailable>() {
        return Err(e.clone());
    }
    crate::configure(&mut app, source, cfg, budget);
    app.add_plugins(WindowGamePlugin {
        screenshot: opts.screenshot.clone(),
        max_frames: opts.max_frames,
    });
    Ok(app)
}

/// The window's part of the game: keys, the HUD pass, screenshots.
#[derive(Clone, Debug, Default)]
pub struct WindowGamePlugin {
    /// Save the frame after this many updates, then quit.
    pub screenshot: Option<(u64, PathBuf)>,
    /// Quit after this many updates.
    pub max_frames: Option<u64>,
}

/// The view the window gave Lantern this update, kept for the HUD.
#[derive(Resource, Default)]
pub struct HudView(pub Option<OutputView>);

/// The HUD pipeline, made for the surface's format on first use.
#[derive(Resource, Default)]
pub struct HudGpu(pub Option<HudRenderer>);

/// Wall time between drawn frames, for the HUD.
#[derive(Resource, Default)]
pub struct FrameClock {
    last: Option<Instant>,
    /// The last frame's wall time in ms.
    pub ms: Option<f32>,
}

/// When to take the screenshot or quit.
#[derive(Resource, Clone, Debug, Default)]
struct Schedule {
    screenshot: Option<(u64, PathBuf)>,
    max_frames: Option<u64>,
    /// The capture was requested.
    asked: bool,
}

impl Plugin for WindowGamePlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<HudView>()
            .init_resource::<HudGpu>()
            .init_resource::<FrameClock>()
            .insert_resource(Schedule {
                screenshot: self.screenshot.clone(),
                max_frames: self.max_frames,
                asked: false,
            })
            .add_systems(
                Update,
                (controls, steer.run_if(controlled_by(Controller::Keyboard)), schedule)
                    .chain()
                    .before(crate::player::move_player)
                    .after(crate::lights::drift_fireflies),
            )
            .add_systems(
                PostUpdate,
                (
                    grab_view.after(LanternSystems::Pack).before(LanternSystems::Render),
                    draw_hud.after(LanternSystems::Render),
                ),
            );
    }
}

/// Escape quits, R restarts.
pub fn controls(input: Res<Input>, mut restart: ResMut<RestartRequest>, mut exit: MessageWriter<AppExit>) {
    if input.just_pressed(Key::Escape) {
        exit.write(AppExit::Success);
    }
    if input.just_pressed(Key::R) {
        restart.0 = true;
    }
}

/// The step the keys ask for: held keys walk, a tap during a step is kept for the next one.
pub fn steer(input: Res<Input>, mut intent: ResMut<MoveIntent>) {
    let down = |keys: [Key; 2]| keys.iter().any(|k| input.is_pressed(*k) || input.just_pressed(*k));
    let dir = if down([Key::W, Key::Up]) {
        Some(IVec2::new(0, 1))
    } else if down([Key::S, Key::Down]) {
        Some(IVec2::new(0, -1))
    } else if down([Key::A, Key::Left]) {
        Some(IVec2::new(-1, 0))
    } else if down([Key::D, Key::Right]) {
        Some(IVec2::new(1, 0))
    } else {
        None
    };
    if dir.is_some() {
        intent.0 = dir;
    }
}

/// Screenshot and frame limit.
fn schedule(
    clock: Res<GameClock>,
    mut plan: ResMut<Schedule>,
    mut control: ResMut<WindowControl>,
    mut exit: MessageWriter<AppExit>,
) {
    if let Some((at, path)) = plan.screenshot.clone() {
        if clock.frame >= at && !plan.asked {
            control.capture_next = true;
            plan.asked = true;
        } else if plan.asked
            && let Some(frame) = control.captured.take()
        {
            match frame.image.save_png(&path) {
                Ok(()) => println!(
                    "screenshot: {} (from the surface: {})",
                    path.display(),
                    frame.from_surface
                ),
                Err(e) => eprintln!("error: writing {}: {e}", path.display()),
            }
            exit.write(AppExit::Success);
        }
    }
    if plan.max_frames.is_some_and(|n| clock.frame >= n) {
        exit.write(AppExit::Success);
    }
}

/// Before the output pass takes it: keep the view the window gave Lantern.
pub fn grab_view(target: Res<OutputTarget>, mut hud: ResMut<HudView>) {
    hud.0 = target.view.clone();
}

/// After the output pass: the HUD over the scene, in the same texture, before it is presented.
pub fn draw_hud(world: &mut World) {
    let Some(view) = world.resource_mut::<HudView>().0.take() else {
        return;
    };
    if !matches!(world.resource::<OutputTarget>().last, OutputStatus::Written { .. }) {
        return;
    }
    let Some(ctx) = world.get_resource::<GpuContext>().cloned() else {
        return;
    };
    let ms = {
        let mut clock = world.resource_mut::<FrameClock>();
        let now = Instant::now();
        clock.ms = clock.last.map(|t| (now - t).as_secs_f32() * 1e3);
        clock.last = Some(now);
        clock.ms
    };
    let size = *world.resource::<ViewportSize>();
    let quads = hud::layout(&HudInfo::gather(world, ms), size.width, size.height);
    let mut gpu = world.resource_mut::<HudGpu>();
    if gpu.0.as_ref().is_none_or(|r| r.format() != view.format) {
        gpu.0 = Some(HudRenderer::new(&ctx.device, view.format));
    }
    let Some(renderer) = gpu.0.as_mut() else { return };
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    renderer.draw(
        &ctx.device,
        &ctx.queue,
        &mut encoder,
        &view.view,
        (size.width, size.height),
        &quads,
    );
    ctx.queue.submit([encoder.finish()]);
}
