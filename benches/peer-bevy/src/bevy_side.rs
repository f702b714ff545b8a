//! Bevy's side: a headless app that runs Bevy 0.20's real CPU light
//! clustering (`bevy_light`'s `assign_objects_to_clusters`) without
//! `bevy_render` or `bevy_pbr`.
//!
//! Plugins: `TaskPoolPlugin`, `TransformPlugin`, `AssetPlugin`, `ImagePlugin`,
//! `MeshPlugin`, `bevy_camera::CameraPlugin`, `bevy_light::LightPlugin`.
//! Supplied by hand, because bevy_pbr / bevy_render normally provide them:
//!
//! - the [`GlobalClusterSettings`] resource, with the values bevy_pbr's
//!   `make_global_cluster_settings` picks on a device with storage buffers but
//!   no GPU clustering (the CPU path): see [`cpu_cluster_settings`];
//! - [`camera_system`], a port of bevy_render 0.20's `camera_system` for a
//!   fixed `RenderTarget::None { size: 1920×1080 }` target, registered in the
//!   same schedules, set and order as bevy_render registers it.

use crate::scenes::{self, LightKind, LightSpec, Tick, Wobble};
use bevy_app::{App, PostStartup, PostUpdate, TaskPoolPlugin, Update};
use bevy_asset::{AssetEventSystems, AssetPlugin};
use bevy_camera::visibility::{ViewVisibility, VisibilitySystems, update_frusta};
use bevy_camera::{
    Camera, Camera3d, CameraPlugin, CameraUpdateSystems, PerspectiveProjection, Projection, RenderTarget,
    RenderTargetInfo,
};
use bevy_ecs::prelude::*;
use bevy_image::ImagePlugin;
use bevy_light::cluster::{
    ClusterConfig, ClusterFarZMode, ClusterZConfig, ClusterableObjects, Clusters, GlobalClusterSettings,
};
use bevy_light::{LightPlugin, PointLight, SimulationLightSystems, SpotLight};
use bevy_math::{UVec2, UVec3, Vec3};
use bevy_mesh::MeshPlugin;
use bevy_transform::TransformPlugin;
use bevy_transform::TransformSystems;
use bevy_transform::components::{GlobalTransform, Transform};
use std::collections::HashSet;
use std::time::{Duration, Instant};

/// How Bevy's cluster grid is configured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BevyConfig {
    /// The same grid as Lantern: `ClusterConfig::XYZ` with Lantern's dimensions
    /// and first slice depth, far plane fixed at the camera's far, no dynamic
    /// resizing.
    Matched,
    /// `ClusterConfig::default()`: `FixedZ { total: 4096, z_slices: 24 }`,
    /// far = farthest light of the previous frame, dynamic resizing on.
    Default,
}

impl BevyConfig {
    /// The `ClusterConfig` component for the camera.
    pub fn cluster_config(self, dims: UVec3, first_slice_depth: f32, far: f32) -> ClusterConfig {
        match self {
            BevyConfig::Matched => ClusterConfig::XYZ {
                dimensions: dims,
                z_config: ClusterZConfig {
                    first_slice_depth,
                    far_z_mode: ClusterFarZMode::Constant(far),
                },
                dynamic_resizing: false,
            },
            BevyConfig::Default => ClusterConfig::default(),
        }
    }
}

/// The [`GlobalClusterSettings`] bevy_pbr 0.20 builds on a device that has
/// storage buffers but no GPU clustering: the CPU clustering path.
/// `max_uniform_buffer_clusterable_objects` and
/// `view_cluster_bindings_max_indices` are bevy_pbr's
/// `MAX_UNIFORM_BUFFER_CLUSTERABLE_OBJECTS` (204) and
/// `ViewClusterBindings::MAX_INDICES` (16384); with storage buffers neither
/// limits anything. No decals are spawned, so `clustered_decals_are_usable`
/// does not matter; it is off.
pub fn cpu_cluster_settings() -> GlobalClusterSettings {
    GlobalClusterSettings {
        supports_storage_buffers: true,
        clustered_decals_are_usable: false,
        gpu_clustering: None,
        max_uniform_buffer_clusterable_objects: 204,
        view_cluster_bindings_max_indices: 16384,
    }
}

/// Port of bevy_render 0.20.1's `camera_system` (`bevy_render/src/camera.rs`)
/// for cameras whose target is `RenderTarget::None { size }`; there are no
/// windows, images or manual texture views here.
///
/// In the original, `RenderTarget::None` normalizes to
/// `NormalizedRenderTarget::None`, whose `is_changed` is always `true`, and
/// whose `RenderTargetInfo` is `{ physical_size: size, scale_factor: 1.0 }`;
/// the scale-factor branch only applies to windows. Everything else is kept
/// as written there: viewport clamping, `Projection::update(w, h)` with the
/// logical viewport size, `clip_from_view` (sub-view aware), and the
/// `old_viewport_size` / `old_sub_camera_view` bookkeeping. Cameras with other
/// targets are left alone (the original would resolve them; none exist here).
pub fn camera_system(mut cameras: Query<(&mut Camera, &RenderTarget, &mut Projection)>) {
    for (mut camera, render_target, mut camera_projection) in &mut cameras {
        let viewport_size = camera.viewport.as_ref().map(|viewport| viewport.physical_size);

        // `normalize` + `is_changed`: a `None` target always counts as changed.
        if let RenderTarget::None { size } = render_target {
            let new_computed_target_info = RenderTargetInfo {
                physical_size: *size,
                scale_factor: 1.0,
            };
            if let Some(viewport) = &mut camera.viewport {
                viewport.clamp_to_size(new_computed_target_info.physical_size);
            }
            camera.computed.target_info = Some(new_computed_target_info);
            if let Some(size) = camera.logical_viewport_size()
                && size.x != 0.0
                && size.y != 0.0
            {
                camera_projection.update(size.x, size.y);
                camera.computed.clip_from_view = match &camera.sub_camera_view {
                    Some(sub_view) => camera_projection.get_clip_from_view_for_sub(sub_view),
                    None => camera_projection.get_clip_from_view(),
                }
            }
        }

        if camera.computed.old_viewport_size != viewport_size {
            camera.computed.old_viewport_size = viewport_size;
        }

        if camera.computed.old_sub_camera_view != camera.sub_camera_view {
            camera.computed.old_sub_camera_view = camera.sub_camera_view;
        }
    }
}

/// Which timed window a [`SetTimers`] slot measures.
pub mod window {
    /// `SimulationLightSystems::AssignLightsToClusters`: its one system, `assign_objects_to_clusters`.
    pub const ASSIGN: usize = 0;
    /// `VisibilitySystems::CheckVisibility`: `check_visibility_cpu_culling` (and the GPU-culling variant).
    pub const CHECK_VISIBILITY: usize = 1;
    /// `SimulationLightSystems::UpdateBounds`: the light bounding-sphere systems.
    /// Their `Sphere` inserts are commands; in the executable order the
    /// auto-inserted `apply_deferred` that applies them (and `calculate_bounds`,
    /// for meshes: none here) land inside this window too; the binary prints
    /// the window's systems.
    pub const UPDATE_BOUNDS: usize = 2;
    /// Number of windows.
    pub const COUNT: usize = 3;
    /// Names for printing.
    pub const NAMES: [&str; COUNT] = ["AssignLightsToClusters", "CheckVisibility", "UpdateBounds"];
}

/// Wall time of a few of Bevy's system sets on the last frame, each measured
/// by a [`timer_start`] system ordered right before the set and a
/// [`timer_end`] system right after it.
#[derive(Resource, Default, Debug)]
pub struct SetTimers {
    start: [Option<Instant>; window::COUNT],
    /// The last frame's time of each window (see [`window`]).
    pub last: [Duration; window::COUNT],
}

/// Opens timed window `N`.
pub fn timer_start<const N: usize>(mut timers: ResMut<SetTimers>) {
    timers.start[N] = Some(Instant::now());
}

/// Closes timed window `N`.
pub fn timer_end<const N: usize>(mut timers: ResMut<SetTimers>) {
    if let Some(start) = timers.start[N].take() {
        timers.last[N] = start.elapsed();
    }
}

/// Moves every light, the same motion as Lantern's side.
fn wobble(mut tick: ResMut<Tick>, mut q: Query<(&Wobble, &mut Transform)>) {
    tick.0 += 1.0 / 60.0;
    let t = tick.0;
    for (w, mut tr) in &mut q {
        tr.translation = w.rest + scenes::wobble_offset(w.phase, t);
    }
}

/// Bevy's camera: where it starts, its projection, and its walk along −Z.
#[derive(Clone, Copy, Debug)]
pub struct CameraSpec {
    /// Start position (looking along −Z).
    pub translation: Vec3,
    /// Vertical field of view, radians.
    pub fov: f32,
    /// Near plane.
    pub near: f32,
    /// Far plane.
    pub far: f32,
    /// Metres per second along −Z, 60 frames a second (`lantern_benches::walk`).
    pub speed: f32,
}

impl CameraSpec {
    /// The scenes' camera: at the origin, still.
    pub fn scenes() -> Self {
        Self {
            translation: Vec3::ZERO,
            fov: scenes::FOV_Y,
            near: scenes::NEAR,
            far: scenes::FAR,
            speed: 0.0,
        }
    }
}

/// Moves the camera as `lantern_benches::walk` moves Lantern's.
#[derive(Component)]
struct Walker(f32);

fn walk(mut q: Query<(&Walker, &mut Transform)>) {
    for (w, mut t) in &mut q {
        t.translation.z -= w.0 / 60.0;
    }
}

/// Builds Bevy's app with `lights` and the scenes' camera configured by `config`.
pub fn build(lights: &[LightSpec], config: ClusterConfig) -> App {
    build_with(lights, config, CameraSpec::scenes(), true)
}

/// Builds Bevy's app with `lights` (each moving by its [`Wobble`]) and
/// `camera`. Without `with_lights` the lights' entities get only their
/// transform and motion, no light component: the app to subtract, for the
/// time Bevy's lighting adds to a frame.
pub fn build_with(lights: &[LightSpec], config: ClusterConfig, camera: CameraSpec, with_lights: bool) -> App {
    let mut app = App::new();
    app.add_plugins((
        TaskPoolPlugin::default(),
        TransformPlugin,
        AssetPlugin::default(),
        ImagePlugin::default(),
        MeshPlugin,
        CameraPlugin,
        LightPlugin,
    ))
    .insert_resource(cpu_cluster_settings())
    .init_resource::<Tick>()
    .init_resource::<SetTimers>()
    .add_systems(Update, (wobble, walk))
    // As bevy_render's CameraPlugin registers its camera_system.
    .add_systems(PostStartup, camera_system.in_set(CameraUpdateSystems))
    .add_systems(
        PostUpdate,
        camera_system
            .in_set(CameraUpdateSystems)
            .before(AssetEventSystems)
            .before(update_frusta),
    )
    // Each timer pair brackets its set with the same dependencies as the set's systems.
    .add_systems(
        PostUpdate,
        (
            timer_start::<{ window::ASSIGN }>
                .before(SimulationLightSystems::AssignLightsToClusters)
                .after(TransformSystems::Propagate)
                .after(VisibilitySystems::CheckVisibility)
                .after(CameraUpdateSystems)
                .after(timer_end::<{ window::CHECK_VISIBILITY }>),
            timer_end::<{ window::ASSIGN }>
                .after(SimulationLightSystems::AssignLightsToClusters)
                .before(SimulationLightSystems::UpdateLightFrusta),
            timer_start::<{ window::CHECK_VISIBILITY }>
                .before(VisibilitySystems::CheckVisibility)
                .after(VisibilitySystems::UpdateFrusta)
                .after(VisibilitySystems::VisibilityPropagate)
                .after(VisibilitySystems::CalculateBounds),
            timer_end::<{ window::CHECK_VISIBILITY }>
                .after(VisibilitySystems::CheckVisibility)
                .before(VisibilitySystems::MarkNewlyHiddenEntitiesInvisible)
                .before(SimulationLightSystems::CheckLightVisibility),
            timer_start::<{ window::UPDATE_BOUNDS }>
                .before(SimulationLightSystems::UpdateBounds)
                .after(TransformSystems::Propagate),
            timer_end::<{ window::UPDATE_BOUNDS }>
                .after(SimulationLightSystems::UpdateBounds)
                .before(VisibilitySystems::UpdateFrusta),
        ),
    );

    let world = app.world_mut();
    world.spawn((
        Camera3d::default(),
        Projection::Perspective(PerspectiveProjection {
            fov: camera.fov,
            near: camera.near,
            far: camera.far,
            aspect_ratio: scenes::WIDTH as f32 / scenes::HEIGHT as f32,
            ..Default::default()
        }),
        RenderTarget::None {
            size: UVec2::new(scenes::WIDTH, scenes::HEIGHT),
        },
        config,
        Transform::from_translation(camera.translation),
        Walker(camera.speed),
    ));
    for l in lights {
        let transform = Transform::from_translation(l.rest).with_rotation(l.rotation);
        let wobble = Wobble {
            rest: l.rest,
            phase: l.phase,
        };
        let mut e = world.spawn(transform);
        if l.moves {
            e.insert(wobble);
        }
        if !with_lights {
            continue;
        }
        match l.kind {
            LightKind::Point => {
                e.insert(PointLight {
                    range: l.range,
                    ..Default::default()
                });
            }
            LightKind::Spot { inner, outer } => {
                e.insert(SpotLight {
                    range: l.range,
                    inner_angle: inner,
                    outer_angle: outer,
                    ..Default::default()
                });
            }
        }
    }
    app.finish();
    app.cleanup();
    app
}

/// What Bevy's clustering produced on the last frame.
#[derive(Clone, Copy, Debug, Default)]
pub struct Produced {
    /// Point and spot lights with `ViewVisibility` set (the lights Bevy gathers for clustering).
    pub visible: usize,
    /// Distinct lights listed by at least one cluster.
    pub in_clusters: usize,
    /// `Clusters::dimensions`.
    pub dims: UVec3,
    /// Sum over clusters of point + spot light counts.
    pub pairs: usize,
    /// `Clusters::last_frame_total_cluster_index_count` (the system's own tally).
    pub index_count: usize,
    /// Most lights listed by one cluster.
    pub max_per_cluster: usize,
    /// `Clusters::far`: the far plane of the last depth slice.
    pub far: f32,
}

/// Reads the camera's `Clusters` and the lights' `ViewVisibility`.
pub fn produced(app: &mut App) -> Produced {
    let world = app.world_mut();
    let mut lights = world.query_filtered::<&ViewVisibility, Or<(With<PointLight>, With<SpotLight>)>>();
    let visible = lights.iter(world).filter(|v| v.get()).count();
    let mut clusters = world.query::<&Clusters>();
    let c = clusters.single(world).expect("one camera");
    let mut out = Produced {
        visible,
        dims: c.dimensions,
        index_count: c.last_frame_total_cluster_index_count.unwrap_or(0),
        far: c.far,
        ..Default::default()
    };
    if let ClusterableObjects::Cpu(objects) = &c.clusterable_objects {
        let mut distinct = HashSet::new();
        for cluster in objects {
            let n = (cluster.counts.point_lights + cluster.counts.spot_lights) as usize;
            out.pairs += n;
            out.max_per_cluster = out.max_per_cluster.max(n);
            distinct.extend(cluster.iter().copied());
        }
        out.in_clusters = distinct.len();
    }
    out
}

/// Current light positions (`GlobalTransform`), in spawn order.
pub fn positions(app: &mut App) -> Vec<Vec3> {
    let world = app.world_mut();
    let mut q = world.query_filtered::<(Entity, &GlobalTransform), Or<(With<PointLight>, With<SpotLight>)>>();
    let mut v: Vec<(Entity, Vec3)> = q.iter(world).map(|(e, t)| (e, t.translation())).collect();
    v.sort_by_key(|(e, _)| e.index());
    v.into_iter().map(|(_, p)| p).collect()
}

/// For each timed window (see [`window`]), the systems PostUpdate runs
/// between its [`timer_start`] and [`timer_end`], in executable order (call
/// after the first update). With the single-threaded executor this is exactly
/// what the timer measures.
pub fn systems_in_timed_windows(app: &App) -> Vec<Vec<String>> {
    let schedules = app.world().resource::<Schedules>();
    let Some(schedule) = schedules.get(PostUpdate) else {
        return vec![vec!["<no PostUpdate schedule>".into()]];
    };
    let Ok(systems) = schedule.systems() else {
        return vec![vec!["<PostUpdate not initialized>".into()]];
    };
    let names: Vec<String> = systems.map(|(_, s)| s.name().to_string()).collect();
    (0..window::COUNT)
        .map(|n| {
            let start = names.iter().position(|s| s.ends_with(&format!("timer_start<{n}>")));
            let end = names.iter().position(|s| s.ends_with(&format!("timer_end<{n}>")));
            match (start, end) {
                (Some(s), Some(e)) if s < e => names[s + 1..e].to_vec(),
                _ => vec![format!("<timer systems not found in order: {start:?} {end:?}>")],
            }
        })
        .collect()
}

/// Stops every light (removes their [`Wobble`]): Bevy still re-clusters every
/// light every frame, as it has no change detection in its clusterer.
pub fn hold_still(app: &mut App) {
    let world = app.world_mut();
    let movers: Vec<Entity> = world.query_filtered::<Entity, With<Wobble>>().iter(world).collect();
    for e in movers {
        world.entity_mut(e).remove::<Wobble>();
    }
}
