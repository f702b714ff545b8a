//! # Lantern
//!
//! Exact, clustered direct lighting for games built on `bevy_ecs` /
//! `bevy_app`, rendered with wgpu.
//!
//! Lights ([`DirectionalLight`], [`PointLight`], [`SpotLight`]) and materials
//! ([`PhongMaterial`]) are ECS components; the scene's ambient term is the
//! [`AmbientLight`] resource. Each frame, in `PostUpdate`, the
//! [`LanternSystems`] sets run in order:
//!
//! 1. **Prepare**: find the camera; validate every light ([`LightingError`]
//!    for bad input), compute its view-space bound and test it against the
//!    view frustum in the same pass (fused on purpose: one pass over the
//!    lights), and build the GPU record of each visible one;
//! 2. **Cull**: when more than N lights are visible, rank them and keep the
//!    best N ([`LightingSettings::max_lights`]);
//! 3. **Assign**: build the per-cluster light lists ([`cluster`]);
//! 4. **Pack**: concatenate the directional and the kept lights into the
//!    [`gpu`] light array, and fill the per-frame constants;
//! 5. **Render**: validate the materials and build each draw's
//!    [`GpuObject`](gpu::GpuObject), upload what changed and draw ([`render`]), then write the
//!    frame into the game's [`OutputTarget`] view, if it set one ([`output`]).
//!
//! With the `window` feature (on by default), [`window::LanternWindowPlugin`]
//! opens a winit window and presents every frame through the same output pass.
//!
//! Gameplay code asks the same lights, on the CPU, how lit a point is and
//! which lights reach it ([`LightProbe`], [`probe`]).
//!
//! The shading follows `docs/LIGHTING.md`; [`reference`](mod@reference) is its f64 twin.
//! Scenes can come from glTF files ([`gltf`]); [`LightingStats`] reports what
//! each frame did, including the CPU time of every stage.
//!
//! ```
//! use bevy_app::App;
//! use glam::Vec3;
//! use lantern::prelude::*;
//!
//! let mut app = App::new();
//! // Headless: renders offscreen; without a GPU the lighting systems still run.
//! app.add_plugins(LanternPlugin::headless(320, 180));
//! app.insert_resource(AmbientLight { color: Vec3::splat(0.05) });
//!
//! let world = app.world_mut();
//! let sphere = world.resource_mut::<Meshes>().add(Mesh::uv_sphere(1.0, 48, 24));
//! world.spawn((sphere, Transform::IDENTITY, PhongMaterial::glossy(Vec3::new(0.8, 0.2, 0.2), 0.5, 64.0)));
//! world.spawn((Camera::default(), Transform::from_xyz(0.0, 1.0, 4.0).looking_at(Vec3::ZERO, Vec3::Y)));
//! world.spawn((PointLight::new(Vec3::splat(4.0)).with_range(10.0), Transform::from_xyz(2.0, 2.0, 2.0)));
//! world.spawn((
//!     SpotLight::new(Vec3::new(0.2, 0.4, 1.0)).with_angles(0.2, 0.35).with_range(20.0),
//!     Transform::from_xyz(0.0, 5.0, 0.0).looking_at(Vec3::ZERO, Vec3::Z),
//! ));
//!
//! app.update();
//! let stats = app.world().resource::<LightingStats>();
//! assert_eq!(stats.lights_kept, 2);
//! ```

pub mod cluster;
pub mod error;
pub mod gltf;
pub mod gpu;
pub mod light;
pub mod material;
pub mod mesh;
pub mod output;
pub mod probe;
pub mod reference;
pub mod render;
pub mod runtime_dir;
pub mod settings;
pub mod store;
pub mod systems;
pub mod transform;
#[cfg(feature = "window")]
pub mod window;

pub use error::{LightingError, LightingErrors};
pub use light::{AmbientLight, DirectionalLight, PointLight, SpotLight};
pub use material::{
    AddressMode, BaseColorTexture, FilterMode, PhongMaterial, Texture, TextureError, TextureHandle, TextureSampler,
    Textures,
};
pub use mesh::{Mesh, MeshHandle, Meshes};
pub use store::{Store, StoreHandle};
pub use output::{OutputStatus, OutputTarget};
pub use probe::{LightProbe, LightReach, Probe, ProbeError, ProbeLookup};
pub use render::{FrameImage, GpuContext, GpuMemory, RenderError, Renderer};
pub use render::{OutputLoad, OutputView};
pub use settings::{ClusterGrid, LightingSettings, LightingStats, ShadingMode, StageTimings, exposure_from_ev100};
pub use settings::{SurfaceStats, ToneMapping};
pub use systems::{DrawList, LanternRenderer, PackedLights, ViewportSize};
pub use transform::{Camera, GlobalTransform, Transform};

use bevy_app::{App, Plugin, PostStartup, PostUpdate};
use bevy_ecs::prelude::*;
use bevy_transform::{TransformPlugin, TransformSystems};

/// The README's Rust examples, compiled by `cargo test --doc`.
#[cfg(doctest)]
#[doc = include_str!("../../README.md")]
pub struct ReadmeDoctests;

/// The everyday imports.
pub mod prelude {
    pub use crate::GlobalTransform;
    pub use crate::{
        AmbientLight, Camera, ClusterGrid, DirectionalLight, LanternPlugin, LanternRenderer, LanternSystems,
        LightProbe, LightingError, LightingErrors, LightingSettings, LightingStats, Mesh, MeshHandle, Meshes,
        PhongMaterial, PointLight, ShadingMode, SpotLight, Transform, ViewportSize,
    };
    pub use crate::{OutputLoad, OutputTarget, OutputView, ToneMapping};
    pub use bevy_ecs::hierarchy::{ChildOf, Children};
}

/// Lantern's per-frame stages, chained in this order in `PostUpdate`.
/// Order a game's systems against them with `.before(..)` / `.after(..)`.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LanternSystems {
    /// Validate lights, compute their view-space bounds and frustum-test them (one pass).
    Prepare,
    /// Ranking under the budget N (the frustum test is in `Prepare`).
    Cull,
    /// Cluster assignment.
    Assign,
    /// The GPU light array (directional, then kept lights) and the per-frame constants.
    Pack,
    /// Material validation, per-object constants, upload and draw.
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
            .init_resource::<DrawList>()
            .init_resource::<OutputTarget>()
            .insert_resource(ViewportSize {
                width: self.width,
                height: self.height,
            })
            .configure_sets(
                PostUpdate,
                (
                    LanternSystems::Prepare,
                    LanternSystems::Cull,
                    LanternSystems::Assign,
                    LanternSystems::Pack,
                    LanternSystems::Render,
                )
                    .chain()
                    .after(TransformSystems::Propagate),
            )
            .add_systems(
                PostUpdate,
                (
                    systems::prepare_lights.in_set(LanternSystems::Prepare),
                    systems::cull_lights.in_set(LanternSystems::Cull),
                    systems::assign_clusters.in_set(LanternSystems::Assign),
                    systems::pack_lights.in_set(LanternSystems::Pack),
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
