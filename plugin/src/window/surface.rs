//! The window's wgpu surface: format and present-mode choice, configuration,
//! and the handling of every outcome of `get_current_texture`.
//!
//! `WindowSurface::acquire` asks the surface for a frame, or, when an
//! outcome was injected ([`WindowControl::inject_surface`](super::WindowControl::inject_surface)),
//! produces that outcome as wgpu's own [`wgpu::CurrentSurfaceTexture`] value;
//! either way the same `match` handles it:
//!
//! | outcome | action | counter |
//! | --- | --- | --- |
//! | `Success` | draw and present | `presented` |
//! | `Suboptimal` | draw, present, then reconfigure | `suboptimal` |
//! | `Timeout`, `Occluded` | skip the frame | `timeout`, `occluded` |
//! | `Outdated` | reconfigure, skip the frame | `outdated` |
//! | `Lost` | recreate the surface, skip the frame | `lost` |
//! | `Validation` | skip the frame, [`WindowError::SurfaceValidation`] | `validation` |
//!
//! The counters are [`SurfaceStats`] in [`LightingStats::surface`](crate::LightingStats::surface).

use super::{WindowError, WindowSettings};
use crate::render::{GpuContext, OutputEncoding};
use crate::settings::SurfaceStats;
use std::sync::Arc;
use wgpu::CurrentSurfaceTexture as Current;
use winit::window::Window;

/// An outcome of `get_current_texture`, without its texture: what a test
/// injects through [`WindowControl::inject_surface`](super::WindowControl::inject_surface).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SurfaceOutcome {
    /// Ask the real surface (whatever it answers is handled).
    Success,
    /// Ask the real surface; a `Success` it answers is handled as `Suboptimal`.
    Suboptimal,
    /// `Timeout`, without asking the surface.
    Timeout,
    /// `Occluded`, without asking the surface.
    Occluded,
    /// `Outdated`, without asking the surface.
    Outdated,
    /// `Lost`, without asking the surface.
    Lost,
    /// `Validation`, without asking the surface.
    Validation,
}

/// What the runner does with an acquired frame.
pub(crate) enum Acquired {
    /// Draw into it and present it; reconfigure afterwards when `suboptimal`.
    Frame {
        texture: wgpu::SurfaceTexture,
        suboptimal: bool,
    },
    /// No texture this time: run the update with the render skipped.
    Skip,
}

/// The first sRGB format offered; else the first linear unorm format (the
/// output pass then encodes sRGB in the shader, see
/// [`OutputEncoding::for_format`]); else the first format.
pub fn choose_format(formats: &[wgpu::TextureFormat]) -> Option<wgpu::TextureFormat> {
    let find = |e| formats.iter().copied().find(|&f| OutputEncoding::for_format(f) == e);
    find(OutputEncoding::Hardware)
        .or_else(|| find(OutputEncoding::Shader))
        .or(formats.first().copied())
}

/// The present mode asked for when the surface offers it (the `Auto*` modes
/// always resolve); else `Fifo`, which every surface supports.
pub fn choose_present_mode(wanted: wgpu::PresentMode, offered: &[wgpu::PresentMode]) -> wgpu::PresentMode {
    use wgpu::PresentMode as P;
    if matches!(wanted, P::AutoVsync | P::AutoNoVsync) || offered.contains(&wanted) {
        wanted
    } else {
        log::warn!("lantern: present mode {wanted:?} is not offered ({offered:?}); using Fifo");
        P::Fifo
    }
}

/// A window's surface and its configuration.
pub(crate) struct WindowSurface {
    surface: wgpu::Surface<'static>,
    window: Arc<Window>,
    pub(crate) config: wgpu::SurfaceConfiguration,
    /// Whether the surface textures can be copied back (`COPY_SRC` in the configuration).
    pub(crate) copyable: bool,
}

impl WindowSurface {
    /// Creates and configures the surface of `window` on `ctx`'s instance and adapter.
    pub(crate) fn new(
        ctx: &GpuContext,
        window: Arc<Window>,
        settings: &WindowSettings,
        stats: &mut SurfaceStats,
    ) -> Result<Self, WindowError> {
        let surface = create(ctx, &window, stats)?;
        let caps = surface.get_capabilities(&ctx.adapter);
        let format = choose_format(&caps.formats).ok_or_else(|| WindowError::SurfaceUnsupported(ctx.describe()))?;
        let present_mode = choose_present_mode(settings.present_mode, &caps.present_modes);
        let copyable = settings.capture && caps.usages.contains(wgpu::TextureUsages::COPY_SRC);
        let encoding = match OutputEncoding::for_format(format) {
            OutputEncoding::Hardware => "sRGB encoded by the hardware",
            OutputEncoding::Shader => "linear format, sRGB encoded by the output shader",
            OutputEncoding::Linear => "float format, linear output",
        };
        log::info!("lantern: window surface {format:?} ({encoding}), present mode {present_mode:?}");
        let size = window.inner_size();
        let config = wgpu::SurfaceConfiguration {
            usage: if copyable {
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC
            } else {
                wgpu::TextureUsages::RENDER_ATTACHMENT
            },
            format,
            color_space: wgpu::SurfaceColorSpace::Auto,
            width: size.width.max(1),
            height: size.height.max(1),
            desired_maximum_frame_latency: 2,
            present_mode,
            alpha_mode: caps
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
        };
        let mut s = Self {
            surface,
            window,
            config,
            copyable,
        };
        if size.width > 0 && size.height > 0 {
            s.configure(ctx, stats);
        }
        Ok(s)
    }

    /// Configures for `width × height` (both > 0; the caller skips zero sizes).
    pub(crate) fn resize(&mut self, ctx: &GpuContext, width: u32, height: u32, stats: &mut SurfaceStats) {
        self.config.width = width;
        self.config.height = height;
        self.configure(ctx, stats);
    }

    fn configure(&mut self, ctx: &GpuContext, stats: &mut SurfaceStats) {
        self.surface.configure(&ctx.device, &self.config);
        stats.configured += 1;
    }

    /// The next frame, or what to do instead (see the module docs).
    /// `injected` replaces the surface's answer, as [`SurfaceOutcome`] says.
    pub(crate) fn acquire(
        &mut self,
        ctx: &GpuContext,
        injected: Option<SurfaceOutcome>,
        stats: &mut SurfaceStats,
    ) -> Result<Acquired, WindowError> {
        let current = match injected {
            None | Some(SurfaceOutcome::Success) => self.surface.get_current_texture(),
            Some(SurfaceOutcome::Suboptimal) => match self.surface.get_current_texture() {
                Current::Success(t) => Current::Suboptimal(t),
                other => other,
            },
            Some(SurfaceOutcome::Timeout) => Current::Timeout,
            Some(SurfaceOutcome::Occluded) => Current::Occluded,
            Some(SurfaceOutcome::Outdated) => Current::Outdated,
            Some(SurfaceOutcome::Lost) => Current::Lost,
            Some(SurfaceOutcome::Validation) => Current::Validation,
        };
        Ok(match current {
            Current::Success(texture) => Acquired::Frame {
                texture,
                suboptimal: false,
            },
            Current::Suboptimal(texture) => {
                stats.suboptimal += 1;
                Acquired::Frame {
                    texture,
                    suboptimal: true,
                }
            }
            Current::Timeout => {
                stats.timeout += 1;
                Acquired::Skip
            }
            Current::Occluded => {
                stats.occluded += 1;
                Acquired::Skip
            }
            Current::Outdated => {
                stats.outdated += 1;
                self.reconfigure(ctx, stats);
                Acquired::Skip
            }
            Current::Lost => {
                stats.lost += 1;
                self.recreate(ctx, stats)?;
                Acquired::Skip
            }
            Current::Validation => {
                stats.validation += 1;
                return Err(WindowError::SurfaceValidation);
            }
        })
    }

    /// Configures again with the window's current size (after `Suboptimal` or `Outdated`).
    pub(crate) fn reconfigure(&mut self, ctx: &GpuContext, stats: &mut SurfaceStats) {
        let size = self.window.inner_size();
        if size.width > 0 && size.height > 0 {
            self.config.width = size.width;
            self.config.height = size.height;
        }
        self.configure(ctx, stats);
    }

    /// A new surface for the same window, configured as before (after `Lost`).
    fn recreate(&mut self, ctx: &GpuContext, stats: &mut SurfaceStats) -> Result<(), WindowError> {
        // Assigning drops the old surface (and its swapchain) before the new one is configured.
        self.surface = create(ctx, &self.window, stats)?;
        self.configure(ctx, stats);
        Ok(())
    }
}

fn create(
    ctx: &GpuContext,
    window: &Arc<Window>,
    stats: &mut SurfaceStats,
) -> Result<wgpu::Surface<'static>, WindowError> {
    let surface = ctx
        .instance
        .create_surface(window.clone())
        .map_err(|e| WindowError::CreateSurface(e.to_string()))?;
    if !ctx.adapter.is_surface_supported(&surface) {
        return Err(WindowError::SurfaceUnsupported(ctx.describe()));
    }
    stats.created += 1;
    Ok(surface)
}

#[cfg(test)]
mod tests {
    use super::*;
    use wgpu::TextureFormat as F;

    #[test]
    fn srgb_is_preferred_then_the_first_format() {
        assert_eq!(
            choose_format(&[F::Bgra8Unorm, F::Bgra8UnormSrgb, F::Rgba16Float]),
            Some(F::Bgra8UnormSrgb)
        );
        assert_eq!(choose_format(&[F::Rgba16Float, F::Bgra8Unorm]), Some(F::Bgra8Unorm));
        assert_eq!(choose_format(&[F::Rgba16Float]), Some(F::Rgba16Float));
        assert_eq!(choose_format(&[]), None);
    }

    #[test]
    fn present_mode_falls_back_to_fifo() {
        use wgpu::PresentMode as P;
        assert_eq!(
            choose_present_mode(P::Immediate, &[P::Fifo, P::Immediate]),
            P::Immediate
        );
        assert_eq!(choose_present_mode(P::Mailbox, &[P::Fifo]), P::Fifo);
        assert_eq!(choose_present_mode(P::AutoNoVsync, &[P::Fifo]), P::AutoNoVsync);
    }
}
