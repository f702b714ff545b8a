//! Showing a frame: the [`OutputTarget`] a game (or [`crate::window`]) sets
//! before `app.update()`, and the Render-stage system that fills it.
//!
//! Lantern always draws into its own linear HDR target first. When the game
//! has put an [`OutputView`] into [`OutputTarget::view`], the last system of
//! [`LanternSystems::Render`](crate::LanternSystems::Render) runs the output
//! pass ([`crate::render::output`]) into it, in the same update, on the
//! game's queue: tone mapping ([`LightingSettings::tone_mapping`]), sRGB
//! encoding as the format needs, and the view's load-or-clear choice. The
//! view is taken out of the resource, so nothing holds a surface texture
//! past the frame; [`OutputTarget::last`] says what happened.
//!
//! ```no_run
//! # use bevy_app::App;
//! # use lantern::prelude::*;
//! # use lantern::{OutputLoad, OutputTarget, OutputView};
//! # fn frame(app: &mut App, my_texture: &wgpu::Texture, queue: &wgpu::Queue, hud: wgpu::CommandBuffer) {
//! app.world_mut().resource_mut::<OutputTarget>().view = Some(OutputView::of_texture(my_texture, OutputLoad::Load));
//! app.update(); // Lantern draws the scene into `my_texture`, over what it held
//! queue.submit([hud]); // the game's HUD, recorded against the same texture, lands on top
//! # }
//! ```

use crate::render::LanternRenderer;
use crate::render::{OutputView, RenderError};
use crate::settings::LightingSettings;
use bevy_ecs::prelude::*;

/// Where the Render stage writes this frame, if anywhere. See the module docs.
#[derive(Resource, Default, Debug)]
pub struct OutputTarget {
    /// The view to write this update's frame into. Taken (left `None`) by the Render stage.
    pub view: Option<OutputView>,
    /// Skip the GPU work of the Render stage this update (the lighting
    /// systems still run, and [`LightingStats`](crate::LightingStats) fills in).
    /// The window sets it while minimized or zero-sized.
    pub skip_render: bool,
    /// What the last Render stage did with the view.
    pub last: OutputStatus,
}

/// What the Render stage did with [`OutputTarget::view`].
#[derive(Clone, Debug, Default, PartialEq)]
pub enum OutputStatus {
    /// No view was given.
    #[default]
    NoView,
    /// A view was given but there is no renderer (no GPU adapter): nothing was written.
    NoRenderer,
    /// The view was written. `scene` is `false` when no frame was drawn this
    /// update (no camera, or the draw failed): then only its load op ran.
    Written {
        /// Whether this update's frame was drawn into it.
        scene: bool,
    },
    /// [`OutputTarget::skip_render`] was set: nothing was drawn or written.
    Skipped,
    /// The view was refused ([`RenderError::OutputTarget`]); nothing was written.
    Failed(RenderError),
}

/// `Render`, after the draw: runs the output pass into [`OutputTarget::view`].
pub fn write_output(
    renderer: Option<ResMut<LanternRenderer>>,
    settings: Res<LightingSettings>,
    mut target: ResMut<OutputTarget>,
    mut frames_seen: Local<u64>,
) {
    let target = &mut *target;
    let view = target.view.take();
    let Some(mut r) = renderer else {
        target.last = if view.is_some() {
            OutputStatus::NoRenderer
        } else {
            OutputStatus::NoView
        };
        return;
    };
    // A frame was drawn this update iff the renderer's count moved since the last run.
    let drawn = r.renderer.frames_rendered();
    let scene = drawn != *frames_seen;
    *frames_seen = drawn;
    let Some(view) = view else {
        target.last = OutputStatus::NoView;
        return;
    };
    if target.skip_render {
        target.last = OutputStatus::Skipped;
        return;
    }
    target.last = match r.renderer.write_output(&view, settings.tone_mapping, scene) {
        Ok(()) => OutputStatus::Written { scene },
        Err(e) => {
            // Logged once while the same error repeats.
            if target.last != OutputStatus::Failed(e.clone()) {
                log::warn!("lantern: {e}");
            }
            OutputStatus::Failed(e)
        }
    };
}
