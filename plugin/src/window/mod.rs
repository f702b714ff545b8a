//! A winit window that shows Lantern's frames (feature `window`, on by default).
//!
//! [`LanternWindowPlugin`] opens the event loop when it is added, creates
//! the [`GpuContext`] (unless the app already has one) with the display's
//! handle, adds [`LanternPlugin`] if the app has none, and sets the app's
//! runner: `app.run()` opens the window, creates its wgpu surface from the
//! context's instance and adapter, and runs one `App::update()` per redraw,
//! presenting through the same output pass as every other view
//! ([`crate::output`]). It ends when the window is closed (exit code 0,
//! [`AppExit::Success`]) or when a system sends an [`AppExit`].
//!
//! - **Surface format**: an sRGB format when offered, else a linear unorm
//!   one with the output shader encoding sRGB ([`surface::choose_format`]);
//!   logged once. **Present mode**: [`WindowSettings::present_mode`]
//!   (`Fifo` by default; `AutoNoVsync` for measuring).
//! - **Resize** reconfigures the surface and sets [`ViewportSize`], which
//!   resizes Lantern's targets and the camera's aspect. **Minimized or 0×0**:
//!   the update keeps running (every [`runner::HIDDEN_FRAME_INTERVAL`]),
//!   the render is skipped ([`OutputTarget::skip_render`](crate::OutputTarget::skip_render)).
//! - **Surface outcomes**: each outcome of `get_current_texture` has its
//!   action and counter ([`surface`], [`LightingStats::surface`](crate::LightingStats::surface)).
//! - **Input**: keyboard and mouse arrive as the [`Input`] resource and
//!   [`KeyInput`] / [`MouseMotion`] messages ([`input`]).
//! - **Control and seam**: the [`WindowControl`] resource lets systems set
//!   the title, ask for a size, copy a presented frame back, and inject
//!   [`WindowInput`] events and [`SurfaceOutcome`]s, which go through the
//!   same handling as real ones. [`WindowInfo`] reports the window's state.
//!
//! ```no_run
//! use bevy_app::App;
//! use lantern::prelude::*;
//! use lantern::window::LanternWindowPlugin;
//!
//! let mut app = App::new();
//! app.add_plugins(LanternWindowPlugin::new("my game", 1280, 720)); // adds LanternPlugin too
//! // ... spawn a camera, lights, meshes; add systems reading `lantern::window::Input` ...
//! let exit = app.run(); // returns when the window is closed
//! ```
//!
//! Without a display, adding the plugin logs the reason, inserts
//! [`WindowUnavailable`] and leaves a runner that returns an error exit;
//! a game can check for the resource before `app.run()`.

pub mod input;
pub mod runner;
pub mod surface;

pub use input::{Input, Key, KeyInput, MouseButton, MouseMotion};
pub use surface::SurfaceOutcome;

use crate::plugin::LanternPlugin;
use crate::render::{GpuContext, OutputEncoding, OutputImage, RenderError};
use crate::systems::ViewportSize;
use bevy_app::{App, AppExit, Plugin};
use bevy_ecs::prelude::*;
use glam::Vec2;
use std::collections::VecDeque;
use winit::event_loop::EventLoop;

/// What can go wrong with the window.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum WindowError {
    /// No display to connect to (e.g. `DISPLAY` unset), or the event loop was created before in this process.
    #[error("cannot open a window: {0}")]
    EventLoop(String),
    /// No GPU device for the window.
    #[error("no GPU device for the window: {0}")]
    Device(RenderError),
    /// The app has neither a `GpuContext` nor a renderer.
    #[error("the app has no GPU context or renderer to draw the window with")]
    NoRenderer,
    /// The window could not be created.
    #[error("creating the window failed: {0}")]
    CreateWindow(String),
    /// The surface could not be created.
    #[error("creating the window surface failed: {0}")]
    CreateSurface(String),
    /// The adapter cannot present to this window.
    #[error("the adapter {0} cannot present to this window")]
    SurfaceUnsupported(String),
    /// `get_current_texture` raised a validation error (counted in `SurfaceStats::validation`); the frame was skipped.
    #[error("the surface reported a validation error while acquiring a frame")]
    SurfaceValidation,
}

/// The window's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct WindowSettings {
    /// Title.
    pub title: String,
    /// Initial inner width in physical pixels.
    pub width: u32,
    /// Initial inner height in physical pixels.
    pub height: u32,
    /// Present mode. Default `Fifo` (vsync); `AutoNoVsync` (or `Immediate`/`Mailbox`
    /// where offered) for measuring. One the surface does not offer falls back to `Fifo`.
    pub present_mode: wgpu::PresentMode,
    /// Colour of the pixels Lantern does not cover. Default black.
    pub clear_color: wgpu::Color,
    /// Whether the user can resize the window. Default true.
    pub resizable: bool,
    /// Allow the event loop on a thread other than the main one (tests). Default false.
    pub any_thread: bool,
    /// Configure the surface with `COPY_SRC` when it allows it, so
    /// [`WindowControl::capture_next`] copies the presented texture itself. Default false.
    pub capture: bool,
}

impl Default for WindowSettings {
    fn default() -> Self {
        Self {
            title: "Lantern".into(),
            width: 1280,
            height: 720,
            present_mode: wgpu::PresentMode::Fifo,
            clear_color: wgpu::Color::BLACK,
            resizable: true,
            any_thread: false,
            capture: false,
        }
    }
}

/// An event the runner handles: translated from winit, or injected through
/// [`WindowControl::inject`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WindowInput {
    /// The inner size changed (0×0 is allowed: the render is skipped until it grows).
    Resized {
        /// Width in physical pixels.
        width: u32,
        /// Height in physical pixels.
        height: u32,
    },
    /// Minimized or hidden (`true`), restored (`false`); winit's `Occluded`.
    Minimized(bool),
    /// The user asked to close the window: the app ends with [`AppExit::Success`].
    CloseRequested,
    /// Focus gained or lost (losing it releases every held key).
    Focused(bool),
    /// A key went down or up.
    Key {
        /// The key.
        key: Key,
        /// Down or up.
        pressed: bool,
    },
    /// Raw mouse motion.
    MouseMotion {
        /// Motion, x right, y down.
        delta: Vec2,
    },
    /// The cursor moved over the window (`None`: it left).
    CursorMoved {
        /// Position in window pixels from the top-left.
        position: Option<Vec2>,
    },
    /// A mouse button went down or up.
    MouseButton {
        /// The button.
        button: MouseButton,
        /// Down or up.
        pressed: bool,
    },
}

/// A frame copied back after it was drawn, before it was presented.
#[derive(Clone, Debug, PartialEq)]
pub struct CapturedFrame {
    /// The pixels.
    pub image: OutputImage,
    /// `true`: copied from the surface texture; `false`: the surface does not
    /// allow copies, and the same output pass drew into an offscreen texture of the surface's format.
    pub from_surface: bool,
}

/// Requests from the game to the window, applied after each update.
#[derive(Resource, Debug, Default)]
pub struct WindowControl {
    /// Set the title.
    pub title: Option<String>,
    /// Ask the windowing system for this inner size (it may refuse or adjust;
    /// the resulting resize arrives as a normal event).
    pub request_size: Option<(u32, u32)>,
    /// Events handled after this update exactly as if winit had sent them.
    pub inject: Vec<WindowInput>,
    /// Outcomes the next surface acquisitions produce instead of asking the surface (see [`SurfaceOutcome`]).
    pub inject_surface: VecDeque<SurfaceOutcome>,
    /// Copy the next presented frame back into [`WindowControl::captured`].
    pub capture_next: bool,
    /// The last frame copied back.
    pub captured: Option<CapturedFrame>,
}

/// The window's state, as the runner last saw it.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct WindowInfo {
    /// Inner size in physical pixels (may be 0×0).
    pub size: (u32, u32),
    /// Minimized, hidden or zero-sized: the render is skipped.
    pub minimized: bool,
    /// The surface format chosen.
    pub format: Option<wgpu::TextureFormat>,
    /// How the output pass encodes for it.
    pub encoding: Option<OutputEncoding>,
    /// The present mode in use.
    pub present_mode: Option<wgpu::PresentMode>,
    /// Whether presented frames can be copied back from the surface itself.
    pub surface_copyable: bool,
    /// The last window error (a skipped frame's `SurfaceValidation`, or what ended the app).
    pub last_error: Option<WindowError>,
}

/// What ended a windowed app, readable after `app.run()` (which consumes
/// the app's world): clone it out of the world before running.
///
/// ```no_run
/// # use bevy_app::App;
/// # use lantern::window::{LanternWindowPlugin, WindowOutcome};
/// let mut app = App::new();
/// app.add_plugins(LanternWindowPlugin::new("my game", 1280, 720));
/// let outcome = app.world().resource::<WindowOutcome>().clone();
/// let exit = app.run();
/// if let Some(e) = outcome.error() {
///     eprintln!("the game stopped: {e}");
/// }
/// # let _ = exit;
/// ```
#[derive(Resource, Clone, Debug, Default)]
pub struct WindowOutcome(std::sync::Arc<std::sync::Mutex<Option<WindowError>>>);

impl WindowOutcome {
    /// The error that ended the app, if one did (a lost device, a window that
    /// could not be created); `None` after a normal close.
    pub fn error(&self) -> Option<WindowError> {
        self.0
            .lock()
            .map(|e| e.clone())
            .unwrap_or_else(|p| p.into_inner().clone())
    }

    pub(crate) fn set(&self, e: WindowError) {
        match self.0.lock() {
            Ok(mut slot) => *slot = Some(e),
            Err(p) => *p.into_inner() = Some(e),
        }
    }
}

/// Inserted instead of a window when the event loop or the device could not
/// be created; `app.run()` then returns an error exit without running.
#[derive(Resource, Clone, Debug, PartialEq)]
pub struct WindowUnavailable(pub WindowError);

/// Opens a window that shows Lantern's frames. See the module docs.
#[derive(Clone, Debug, Default)]
pub struct LanternWindowPlugin {
    /// The window.
    pub window: WindowSettings,
    /// Added when the app has no [`LanternPlugin`] yet; its size is replaced by the window's.
    pub lantern: LanternPlugin,
}

impl LanternWindowPlugin {
    /// A `width × height` window titled `title`, with default settings.
    pub fn new(title: impl Into<String>, width: u32, height: u32) -> Self {
        Self {
            window: WindowSettings {
                title: title.into(),
                width,
                height,
                ..Default::default()
            },
            lantern: LanternPlugin::default(),
        }
    }

    /// With these window settings.
    pub fn with_settings(mut self, window: WindowSettings) -> Self {
        self.window = window;
        self
    }
}

fn event_loop(any_thread: bool) -> Result<EventLoop<()>, WindowError> {
    #[allow(unused_mut)]
    let mut builder = EventLoop::builder();
    #[cfg(any(
        target_os = "linux",
        target_os = "freebsd",
        target_os = "dragonfly",
        target_os = "netbsd",
        target_os = "openbsd"
    ))]
    winit::platform::x11::EventLoopBuilderExtX11::with_any_thread(&mut builder, any_thread);
    #[cfg(target_os = "windows")]
    winit::platform::windows::EventLoopBuilderExtWindows::with_any_thread(&mut builder, any_thread);
    let _ = any_thread;
    builder.build().map_err(|e| WindowError::EventLoop(e.to_string()))
}

impl Plugin for LanternWindowPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<Input>()
            .init_resource::<WindowControl>()
            .init_resource::<WindowInfo>()
            .init_resource::<WindowOutcome>()
            .add_message::<KeyInput>()
            .add_message::<MouseMotion>();
        let opened = event_loop(self.window.any_thread).and_then(|event_loop| {
            if app.world().get_resource::<GpuContext>().is_none() {
                let display = Box::new(event_loop.owned_display_handle());
                let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle_from_env(display));
                let ctx = GpuContext::from_instance(instance, None).map_err(WindowError::Device)?;
                app.insert_resource(ctx);
            }
            Ok(event_loop)
        });
        if !app.is_plugin_added::<LanternPlugin>() {
            let mut lantern = self.lantern.clone();
            (lantern.width, lantern.height) = (self.window.width.max(1), self.window.height.max(1));
            app.add_plugins(lantern);
        } else {
            let size = ViewportSize {
                width: self.window.width.max(1),
                height: self.window.height.max(1),
            };
            app.insert_resource(size);
        }
        match opened {
            Ok(event_loop) => {
                let settings = self.window.clone();
                app.set_runner(move |app| runner::run(app, event_loop, settings));
            }
            Err(e) => {
                log::error!("lantern: {e}");
                app.world().resource::<WindowOutcome>().set(e.clone());
                app.insert_resource(WindowUnavailable(e));
                app.set_runner(|_| AppExit::error());
            }
        }
    }
}
