//! # Lantern
//!
//! Exact, clustered direct lighting for games built on `bevy_ecs` /
//! `bevy_app`, rendered with wgpu.
//!
//! Lights ([`DirectionalLight`], [`PointLight`], [`SpotLight`]) and materials
//! ([`PhongMaterial`]) are ECS components; the scene's ambient term is the
//! [`AmbientLight`] resource. Each frame, in `PostUpdate`, the
//! [`LanternSystems`] sets run in order, each in its own file under
//! [`systems`]:
//!
//! 1. **Cull**: find the camera; validate every light ([`LightingError`]
//!    for bad input), compute its view-space bound and test it against the
//!    view frustum in the same pass (fused on purpose: one pass over the
//!    lights), and build the GPU record of each visible one; while few lights
//!    change, the same result comes from a change-driven [`LightStore`] and a
//!    world-space index instead ([`CullPath`]);
//! 2. **Rank**: when more than N lights are visible, keep the best N
//!    ([`LightingSettings::max_lights`]), in an order both paths share;
//! 3. **Assign**: build the per-cluster light lists ([`cluster`]);
//! 4. **Pack**: concatenate the directional and the kept lights into the
//!    [`gpu`] light array, and fill the per-frame constants;
//! 5. **Objects**: validate the materials and build each draw's
//!    [`GpuObject`](gpu::GpuObject) (drawables are double-sided unless
//!    marked [`SingleSided`]);
//! 6. **Render**: upload what changed and draw ([`render`]), then write the
//!    frame into the game's [`OutputTarget`] view, if it set one ([`output`]).
//!
//! `lib.rs` only re-exports; the plugin itself is in [`plugin`].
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
pub mod color;
pub mod error;
pub mod gltf;
pub mod gpu;
pub mod light;
pub mod material;
pub mod mesh;
pub mod output;
pub mod plugin;
pub mod probe;
pub mod reference;
pub mod render;
pub mod runtime_dir;
pub mod settings;
pub mod store;
pub mod systems;
pub mod texture;
pub mod transform;
#[cfg(feature = "window")]
pub mod window;

pub use error::{LightingError, LightingErrors};
pub use light::{AmbientLight, DirectionalLight, PointLight, SpotLight};
pub use material::{PhongMaterial, SingleSided};
pub use mesh::{Mesh, MeshHandle, Meshes};
pub use output::{OutputStatus, OutputTarget};
pub use plugin::{LanternPlugin, LanternSystems};
pub use probe::{LightProbe, LightReach, Probe, ProbeError, ProbeLookup};
pub use render::{DeviceLoss, FrameImage, GpuContext, GpuMemory, LanternRenderer, RenderError, Renderer};
pub use render::{OutputLoad, OutputView, TileListImage};
pub use settings::{AssignSplit, CullPath, LightLists, SurfaceStats, ToneMapping};
pub use settings::{ClusterGrid, LightingSettings, LightingStats, ShadingMode, StageTimings, exposure_from_ev100};
pub use store::{Store, StoreHandle};
pub use systems::{DrawList, LightStore, PackedLights, ViewportSize, VisibleLights};
pub use texture::{
    AddressMode, BaseColorTexture, FilterMode, Texture, TextureError, TextureHandle, TextureSampler, Textures,
};
pub use transform::{Camera, GlobalTransform, Transform};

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
        PhongMaterial, PointLight, ShadingMode, SingleSided, SpotLight, Transform, ViewportSize,
    };
    pub use crate::{OutputLoad, OutputTarget, OutputView, ToneMapping};
    pub use bevy_ecs::hierarchy::{ChildOf, Children};
}
