//! `LanternSystems::Render`: hand the frame to the GPU. Uploads what
//! changed (meshes, textures, the packed lights and lists, the draw list),
//! draws into the HDR target ([`crate::render::Renderer`]) and then, in the
//! same set, writes the frame into the game's output view
//! ([`crate::output::write_output`]). Input: [`PackedLights`] and [`DrawList`].

use super::{DrawList, PackedLights, ViewportSize};
use crate::mesh::Meshes;
use crate::output::OutputTarget;
use crate::render::{FrameData, LanternRenderer};
use crate::settings::{LightingSettings, LightingStats};
use crate::texture::Textures;
use bevy_ecs::prelude::*;
use std::time::Instant;

/// `Render`: upload what changed and draw the frame. Without a renderer, or
/// while the game's output asks for no render this frame, nothing happens; a
/// render-stage error (a lost device, an over-limit array, a zero size) is
/// kept in [`LanternRenderer::last_error`] and logged once.
#[allow(clippy::too_many_arguments)]
pub fn render_frame(
    renderer: Option<ResMut<LanternRenderer>>,
    meshes: Res<Meshes>,
    textures: Option<Res<Textures>>,
    settings: Res<LightingSettings>,
    size: Res<ViewportSize>,
    packed: Res<PackedLights>,
    draws: Res<DrawList>,
    mut stats: ResMut<LightingStats>,
    output: Option<Res<OutputTarget>>,
) {
    let start = Instant::now();
    let Some(mut r) = renderer else { return };
    if packed.view.is_none() || output.is_some_and(|o| o.skip_render) {
        return;
    }
    // A lost device draws nothing more; every frame says why.
    if let Err(e) = r.renderer.context().check_device() {
        r.report(e);
        return;
    }
    if let Err(e) = r.renderer.resize(size.width, size.height) {
        r.report(e);
        return;
    }
    stats.bytes_uploaded += r.renderer.sync_meshes(&meshes);
    if let Some(textures) = &textures {
        stats.bytes_uploaded += r.renderer.sync_textures(textures);
    }
    let result = r.renderer.render(&FrameData {
        frame: packed.frame,
        lights: &packed.lights,
        bounds: &packed.bounds,
        light_lists: settings.light_lists,
        clusters: &packed.lists.ranges,
        indices: &packed.lists.indices,
        objects: &draws.objects,
        meshes: &draws.meshes,
        textures: &draws.textures,
        faces: &draws.faces,
        kinds: packed.kinds,
        mode: settings.shading,
    });
    match result {
        Ok(report) => {
            r.last_error = None;
            stats.bytes_uploaded += report.bytes_uploaded;
            stats.draws = report.draws;
        }
        Err(e) => {
            if matches!(e, crate::render::RenderError::BufferLimit { .. }) {
                stats.over_buffer_limit = true;
            }
            r.report(e);
        }
    }
    stats.timings.render = start.elapsed();
}
