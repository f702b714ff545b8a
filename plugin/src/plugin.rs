//! [`LanternPlugin`]: the resources and the [`LanternSystems`] sets it adds,
//! where the renderer comes from, and how transform propagation is arranged
//! with or without bevy's `TransformPlugin`.

use crate::error::LightingErrors;
use crate::light::AmbientLight;
use crate::mesh::Meshes;
use crate::output::{self, OutputTarget};
use crate::render::{GpuContext, LanternRenderer, Renderer};
use crate::settings::{LightingSettings, LightingStats};
use crate::systems::{self, DrawList, LightStore, PackedLights, ViewportSize, VisibleLights};
use bevy_app::{App, Plugin, PostStartup, PostUpdate};
use bevy_ecs::prelude::*;
use bevy_transform::{TransformPlugin, TransformSystems};

/// Lantern's per-frame stages, chained in this order in `PostUpdate`, one
/// file each under [`systems`]. Order a game's systems
/// against them with `.before(..)` / `.after(..)`.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LanternSystems {
    /// Find the camera; validate every light, bound it in view space and
    /// frustum-test it (one fused pass, or the change-driven indexed path
    /// while few lights change); the visible ones, with their GPU records.
    Cull,
    /// Keep the best N visible lights under the budget.
    Rank,
    /// Per-cluster light lists of the kept lights, and the GPU light array
    /// (directional, then kept lights), written while the assignment's
    /// helper threads work.
    Assign,
    /// The per-frame constants.
    Pack,
    /// Validate the drawables' materials and build their per-object constants.
    Objects,
    /// Upload what changed and draw, then write the game's output view.
    Render,
}

/// Adds Lantern's resources and systems.
///
/// A GPU device is taken from a [`GpuContext`] resource if the app already has
/// one, or created. Without an adapter, the lighting systems still run (and
/// [`LightingStats`] fills in); only drawing is skipped, with a warning.
#[derive(Clone, Debug)]
pub struct LanternPlugin {
    /// Offscreen target size in pixels.
    pub width: u32,
    /// Offscreen target height in pixels.
    pub height: u32,
    /// Also write position, normal and albedo AOVs (for checking against the reference).
    pub aov: bool,
    /// Create a renderer at all (`false`: CPU lighting systems only).
    pub render: bool,
}

impl Default for LanternPlugin {
    fn default() -> Self {
        Self::headless(1280, 720)
    }
}

impl LanternPlugin {
    /// Renders offscreen at `width × height`.
    pub fn headless(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            aov: false,
            render: true,
        }
    }

    /// Also writes position, normal and albedo AOVs.
    pub fn with_aov(mut self) -> Self {
        self.aov = true;
        self
    }

    /// Runs the lighting systems without a renderer.
    pub fn without_renderer(mut self) -> Self {
        self.render = false;
        self
    }
}

impl Plugin for LanternPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<AmbientLight>()
            .init_resource::<LightingSettings>()
            .init_resource::<LightingStats>()
            .init_resource::<LightingErrors>()
            .init_resource::<Meshes>()
            .init_resource::<PackedLights>()
            .init_resource::<VisibleLights>()
            .init_resource::<systems::AssignScratch>()
            .init_resource::<LightStore>()
            .init_resource::<DrawList>()
            .init_resource::<OutputTarget>()
            .insert_resource(ViewportSize {
                width: self.width,
                height: self.height,
            })
            .configure_sets(
                PostUpdate,
                (
                    LanternSystems::Cull,
                    LanternSystems::Rank,
                    LanternSystems::Assign,
                    LanternSystems::Pack,
                    LanternSystems::Objects,
                    LanternSystems::Render,
                )
                    .chain()
                    .after(TransformSystems::Propagate),
            )
            .add_systems(
                PostUpdate,
                (
                    systems::cull_lights.in_set(LanternSystems::Cull),
                    systems::rank_visible_lights.in_set(LanternSystems::Rank),
                    systems::assign_clusters.in_set(LanternSystems::Assign),
                    systems::pack_lights.in_set(LanternSystems::Pack),
                    systems::collect_draws.in_set(LanternSystems::Objects),
                    systems::render_frame.in_set(LanternSystems::Render),
                    output::write_output
                        .in_set(LanternSystems::Render)
                        .after(systems::render_frame),
                ),
            );
        if !app.is_plugin_added::<TransformPlugin>() {
            add_transform_propagation(app);
        }
        if !self.render {
            return;
        }
        let ctx = match app.world().get_resource::<GpuContext>() {
            Some(ctx) => Ok(ctx.clone()),
            None => GpuContext::new_headless(),
        };
        match ctx.and_then(|ctx| Renderer::new(ctx, self.width, self.height, self.aov)) {
            Ok(renderer) => {
                log::info!("lantern: rendering on {}", renderer.context().describe());
                app.insert_resource(LanternRenderer {
                    renderer,
                    last_error: None,
                });
            }
            Err(e) => log::warn!("lantern: {e}; lighting runs, drawing is skipped"),
        }
    }

    fn finish(&self, app: &mut App) {
        // The game added `TransformPlugin` after Lantern: its systems propagate, ours stand down.
        if app.is_plugin_added::<TransformPlugin>() {
            app.world_mut().remove_resource::<LanternPropagatesTransforms>();
        }
    }
}

/// Present while Lantern runs transform propagation itself (the app has no
/// `TransformPlugin`).
#[derive(Resource)]
struct LanternPropagatesTransforms;

/// The same propagation systems `TransformPlugin` adds, in the same set, run
/// only while [`LanternPropagatesTransforms`] exists. Adding `TransformPlugin`
/// itself here would make a game that adds it after Lantern panic with a
/// duplicate plugin; this way either order works, and without it at all
/// `Transform` and `ChildOf` still propagate.
fn add_transform_propagation(app: &mut App) {
    use bevy_transform::systems::{mark_dirty_trees, propagate_parent_transforms, sync_simple_transforms};
    let ours = resource_exists::<LanternPropagatesTransforms>;
    app.insert_resource(LanternPropagatesTransforms)
        .init_resource::<bevy_transform::StaticTransformOptimizations>();
    let systems = || {
        (mark_dirty_trees, propagate_parent_transforms, sync_simple_transforms)
            .chain()
            .in_set(TransformSystems::Propagate)
            .run_if(ours)
    };
    app.add_systems(PostStartup, systems())
        .add_systems(PostUpdate, systems());
}
