//! The winit event loop that drives the app: one `App::update()` per redraw.
//!
//! Every winit event the runner cares about is first translated into a
//! [`WindowInput`]; `Runner::apply` handles those, whether they came from
//! winit or from [`WindowControl::inject`] (the seam tests use for a 0×0
//! size or a minimize, which bare X11 cannot produce). A frame
//! (`Runner::frame`) acquires a surface texture (or an injected outcome),
//! hands its view to Lantern through [`OutputTarget`], runs the update,
//! copies the frame back if asked, and presents it. While the window is
//! minimized or zero-sized the update still runs, paced at
//! [`HIDDEN_FRAME_INTERVAL`], with the render skipped.

use super::input::{Input, KeyInput, MouseMotion, button_from_winit, key_from_winit};
use super::surface::{Acquired, WindowSurface};
use super::{CapturedFrame, WindowControl, WindowError, WindowInfo, WindowInput, WindowOutcome, WindowSettings};
use crate::output::{OutputStatus, OutputTarget};
use crate::render::{GpuContext, LanternRenderer, OutputLoad, OutputView, output};
use crate::settings::{LightingSettings, LightingStats, SurfaceStats};
use crate::systems::ViewportSize;
use bevy_app::{App, AppExit, PluginsState};
use glam::Vec2;
use std::sync::Arc;
use std::time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::event::{DeviceEvent, DeviceId, ElementState, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::PhysicalKey;
use winit::window::{Window, WindowId};

/// How often the update runs while nothing is drawn (minimized, zero size).
pub const HIDDEN_FRAME_INTERVAL: Duration = Duration::from_millis(16);

/// Runs `app` in `event_loop` until the window closes or the app sends [`AppExit`].
pub(crate) fn run(mut app: App, event_loop: EventLoop<()>, settings: WindowSettings) -> AppExit {
    while app.plugins_state() == PluginsState::Adding {
        std::thread::yield_now();
    }
    app.finish();
    app.cleanup();
    let world = app.world();
    let ctx = world.get_resource::<GpuContext>().cloned().or_else(|| {
        world
            .get_resource::<LanternRenderer>()
            .map(|r| r.renderer.context().clone())
    });
    let Some(ctx) = ctx else {
        log::error!("lantern: {}", WindowError::NoRenderer);
        if let Some(outcome) = world.get_resource::<WindowOutcome>() {
            outcome.set(WindowError::NoRenderer);
        }
        return AppExit::error();
    };
    let mut runner = Runner {
        app,
        ctx,
        settings,
        window: None,
        surface: None,
        minimized: false,
        zero_size: false,
        next_hidden_frame: Instant::now(),
        exit: None,
    };
    if let Err(e) = event_loop.run_app(&mut runner) {
        log::error!("lantern: the event loop failed: {e}");
        return AppExit::error();
    }
    runner.exit.unwrap_or(AppExit::Success)
}

pub(crate) struct Runner {
    app: App,
    ctx: GpuContext,
    settings: WindowSettings,
    window: Option<Arc<Window>>,
    surface: Option<WindowSurface>,
    /// Minimized or occluded (winit's `Occluded(true)`).
    minimized: bool,
    /// The window's inner size has a zero dimension.
    zero_size: bool,
    /// When the next update runs while nothing is drawn.
    next_hidden_frame: Instant,
    exit: Option<AppExit>,
}

impl Runner {
    fn surface_stats(&mut self) -> SurfaceStats {
        self.app.world().resource::<LightingStats>().surface
    }

    fn set_surface_stats(&mut self, stats: SurfaceStats) {
        self.app.world_mut().resource_mut::<LightingStats>().surface = stats;
    }

    fn info(&mut self) -> bevy_ecs::world::Mut<'_, WindowInfo> {
        self.app.world_mut().resource_mut::<WindowInfo>()
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, e: WindowError) {
        log::error!("lantern: {e}");
        if let Some(outcome) = self.app.world().get_resource::<WindowOutcome>() {
            outcome.set(e.clone());
        }
        self.info().last_error = Some(e);
        self.exit = Some(AppExit::error());
        event_loop.exit();
    }

    /// Opens the window and its surface (once).
    fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<(), WindowError> {
        let s = &self.settings;
        let attributes = Window::default_attributes()
            .with_title(s.title.clone())
            .with_inner_size(winit::dpi::PhysicalSize::new(s.width.max(1), s.height.max(1)))
            .with_resizable(s.resizable);
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .map_err(|e| WindowError::CreateWindow(e.to_string()))?,
        );
        let mut stats = self.surface_stats();
        let surface = WindowSurface::new(&self.ctx, window.clone(), &self.settings, &mut stats)?;
        self.set_surface_stats(stats);
        let size = window.inner_size();
        {
            let mut info = self.info();
            info.format = Some(surface.config.format);
            info.encoding = Some(output::OutputEncoding::for_format(surface.config.format));
            info.present_mode = Some(surface.config.present_mode);
            info.surface_copyable = surface.copyable;
        }
        self.surface = Some(surface);
        self.window = Some(window);
        self.apply(
            event_loop,
            WindowInput::Resized {
                width: size.width,
                height: size.height,
            },
        );
        Ok(())
    }

    /// Handles one event, from winit or injected.
    pub(crate) fn apply(&mut self, event_loop: &ActiveEventLoop, event: WindowInput) {
        let world = self.app.world_mut();
        match event {
            WindowInput::Resized { width, height } => {
                self.zero_size = width == 0 || height == 0;
                world.resource_mut::<WindowInfo>().size = (width, height);
                // A zero size keeps the viewport and surface as they were; the render is skipped.
                if !self.zero_size {
                    *world.resource_mut::<ViewportSize>() = ViewportSize { width, height };
                    if let Some(surface) = &mut self.surface {
                        let mut stats = world.resource::<LightingStats>().surface;
                        surface.resize(&self.ctx, width, height, &mut stats);
                        world.resource_mut::<LightingStats>().surface = stats;
                    }
                }
            }
            WindowInput::Minimized(minimized) => self.minimized = minimized,
            WindowInput::CloseRequested => {
                self.exit.get_or_insert(AppExit::Success);
                event_loop.exit();
            }
            WindowInput::Focused(focused) => {
                if !focused {
                    world.resource_mut::<Input>().release_all();
                }
            }
            WindowInput::Key { key, pressed } => {
                if world.resource_mut::<Input>().key(key, pressed) {
                    world.write_message(KeyInput { key, pressed });
                }
            }
            WindowInput::MouseMotion { delta } => {
                world.resource_mut::<Input>().mouse_delta += delta;
                world.write_message(MouseMotion { delta });
            }
            WindowInput::CursorMoved { position } => world.resource_mut::<Input>().cursor = position,
            WindowInput::MouseButton { button, pressed } => {
                let mut input = world.resource_mut::<Input>();
                if pressed {
                    input.buttons.insert(button);
                } else {
                    input.buttons.remove(&button);
                }
            }
        }
        world.resource_mut::<WindowInfo>().minimized = self.minimized || self.zero_size;
    }

    /// Whether frames are drawn now.
    fn visible(&self) -> bool {
        !self.minimized && !self.zero_size && self.surface.is_some()
    }

    /// One update, drawn into the next surface texture when the window is visible.
    fn frame(&mut self, event_loop: &ActiveEventLoop) {
        // A lost device cannot present again: exit with the typed error.
        if let Err(e) = self.ctx.check_device() {
            self.fail(event_loop, WindowError::Device(e));
            return;
        }
        let mut stats = self.surface_stats();
        let mut acquired = Acquired::Skip;
        if self.visible() {
            let injected = self
                .app
                .world_mut()
                .resource_mut::<WindowControl>()
                .inject_surface
                .pop_front();
            let surface = self.surface.as_mut().expect("visible implies a surface");
            match surface.acquire(&self.ctx, injected, &mut stats) {
                Ok(a) => acquired = a,
                Err(e) => {
                    log::warn!("lantern: {e}; frame skipped");
                    self.info().last_error = Some(e);
                }
            }
        }
        let format = self.surface.as_ref().map(|s| s.config.format);
        {
            let clear = self.settings.clear_color;
            let mut target = self.app.world_mut().resource_mut::<OutputTarget>();
            target.skip_render = matches!(acquired, Acquired::Skip);
            target.view = match (&acquired, format) {
                (Acquired::Frame { texture, .. }, Some(format)) => Some(OutputView::new(
                    texture.texture.create_view(&Default::default()),
                    format,
                    OutputLoad::Clear(clear),
                )),
                _ => None,
            };
        }
        self.set_surface_stats(stats);
        self.app.update();
        let mut stats = self.surface_stats();
        match acquired {
            Acquired::Frame { texture, suboptimal } => {
                self.capture(Some(&texture.texture));
                self.ctx.queue.present(texture);
                stats.presented += 1;
                if suboptimal && let Some(surface) = &mut self.surface {
                    surface.reconfigure(&self.ctx, &mut stats);
                }
            }
            Acquired::Skip => stats.skipped += 1,
        }
        self.set_surface_stats(stats);
        self.after_update(event_loop);
    }

    /// Copies the frame back when [`WindowControl::capture_next`] is set: from
    /// the surface texture when it allows copies, else through the output
    /// pass into an offscreen texture of the surface's format.
    fn capture(&mut self, surface_texture: Option<&wgpu::Texture>) {
        let world = self.app.world_mut();
        if !world.resource::<WindowControl>().capture_next {
            return;
        }
        if !matches!(world.resource::<OutputTarget>().last, OutputStatus::Written { .. }) {
            return;
        }
        let copyable = self.surface.as_ref().is_some_and(|s| s.copyable);
        let result = match surface_texture {
            Some(t) if copyable => output::read_back_rgba8(&self.ctx, t).map(|image| (image, true)),
            _ => {
                let tone = world.resource::<LightingSettings>().tone_mapping;
                let format = self.surface.as_ref().map(|s| s.config.format);
                let load = OutputLoad::Clear(self.settings.clear_color);
                match (world.get_resource_mut::<LanternRenderer>(), format) {
                    (Some(mut r), Some(format)) => r.renderer.read_back_output(format, load, tone).map(|i| (i, false)),
                    _ => return,
                }
            }
        };
        let mut control = world.resource_mut::<WindowControl>();
        control.capture_next = false;
        match result {
            Ok((image, from_surface)) => control.captured = Some(CapturedFrame { image, from_surface }),
            Err(e) => log::warn!("lantern: capturing the frame failed: {e}"),
        }
    }

    /// Per-update bookkeeping: input, the game's requests, injected events, exit.
    fn after_update(&mut self, event_loop: &ActiveEventLoop) {
        let world = self.app.world_mut();
        world.resource_mut::<Input>().end_update();
        let (title, size, injected) = {
            let mut control = world.resource_mut::<WindowControl>();
            (
                control.title.take(),
                control.request_size.take(),
                std::mem::take(&mut control.inject),
            )
        };
        if let Some(window) = self.window.clone() {
            if let Some(title) = title {
                window.set_title(&title);
            }
            if let Some((width, height)) = size
                && let Some(now) = window.request_inner_size(winit::dpi::PhysicalSize::new(width, height))
            {
                self.apply(
                    event_loop,
                    WindowInput::Resized {
                        width: now.width,
                        height: now.height,
                    },
                );
            }
        }
        for event in injected {
            self.apply(event_loop, event);
        }
        if let Some(exit) = self.app.should_exit() {
            self.exit.get_or_insert(exit);
            event_loop.exit();
        }
    }
}

/// The [`WindowInput`] for a winit window event, if the runner handles it.
fn translate(event: &WindowEvent) -> Option<WindowInput> {
    Some(match event {
        WindowEvent::Resized(size) => WindowInput::Resized {
            width: size.width,
            height: size.height,
        },
        WindowEvent::Occluded(hidden) => WindowInput::Minimized(*hidden),
        WindowEvent::CloseRequested => WindowInput::CloseRequested,
        WindowEvent::Focused(focused) => WindowInput::Focused(*focused),
        WindowEvent::KeyboardInput { event, .. } => {
            let PhysicalKey::Code(code) = event.physical_key else {
                return None;
            };
            WindowInput::Key {
                key: key_from_winit(code),
                pressed: event.state == ElementState::Pressed,
            }
        }
        WindowEvent::CursorMoved { position, .. } => WindowInput::CursorMoved {
            position: Some(Vec2::new(position.x as f32, position.y as f32)),
        },
        WindowEvent::CursorLeft { .. } => WindowInput::CursorMoved { position: None },
        WindowEvent::MouseInput { state, button, .. } => WindowInput::MouseButton {
            button: button_from_winit(*button),
            pressed: *state == ElementState::Pressed,
        },
        _ => return None,
    })
}

impl ApplicationHandler for Runner {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.window.is_none()
            && let Err(e) = self.open(event_loop)
        {
            self.fail(event_loop, e);
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        if self.exit.is_some() {
            return;
        }
        if matches!(event, WindowEvent::RedrawRequested) {
            if self.visible() {
                self.frame(event_loop);
            }
            return;
        }
        if let Some(input) = translate(&event) {
            self.apply(event_loop, input);
        }
    }

    fn device_event(&mut self, event_loop: &ActiveEventLoop, _id: DeviceId, event: DeviceEvent) {
        if self.exit.is_some() {
            return;
        }
        if let DeviceEvent::MouseMotion { delta } = event {
            let delta = Vec2::new(delta.0 as f32, delta.1 as f32);
            self.apply(event_loop, WindowInput::MouseMotion { delta });
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        if self.exit.is_some() || self.window.is_none() {
            return;
        }
        if self.visible() {
            event_loop.set_control_flow(ControlFlow::Wait);
            if let Some(w) = &self.window {
                w.request_redraw();
            }
        } else {
            // Nothing to draw: keep the game's systems running at a steady pace.
            let now = Instant::now();
            if now >= self.next_hidden_frame {
                self.next_hidden_frame = now + HIDDEN_FRAME_INTERVAL;
                self.frame(event_loop);
            }
            event_loop.set_control_flow(ControlFlow::WaitUntil(self.next_hidden_frame));
        }
    }

    fn exiting(&mut self, _event_loop: &ActiveEventLoop) {
        // The surface refers to the window: drop it first.
        self.surface = None;
        self.window = None;
    }
}
