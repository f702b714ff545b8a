//! Lantern's side: `LanternPlugin::headless(1920, 1080).without_renderer()`
//! with the scene's lights, every light moving every frame.

use crate::scenes::{self, LightKind, LightSpec, SceneId, Tick, Wobble};
use bevy_app::{App, Update};
use bevy_ecs::prelude::*;
use glam::Vec3;
use lantern::prelude::*;
use lantern::{PackedLights, StageTimings};
use std::collections::HashSet;

/// What Lantern produced on the last frame.
#[derive(Clone, Copy, Debug, Default)]
pub struct Produced {
    /// `LightingStats::lights_visible`.
    pub visible: usize,
    /// `LightingStats::lights_kept`.
    pub kept: usize,
    /// Distinct lights listed by at least one cluster.
    pub in_clusters: usize,
    /// `LightingStats::clusters`.
    pub clusters: usize,
    /// `LightingStats::cluster_light_pairs`.
    pub pairs: usize,
    /// `LightingStats::max_lights_per_cluster`.
    pub max_per_cluster: usize,
}

/// Moves every light of a scene built here (same expression as `lantern_benches::wobble`).
fn wobble(mut tick: ResMut<Tick>, mut q: Query<(&Wobble, &mut Transform)>) {
    tick.0 += 1.0 / 60.0;
    let t = tick.0;
    for (w, mut tr) in &mut q {
        tr.translation = w.rest + scenes::wobble_offset(w.phase, t);
    }
}

/// Builds Lantern's app for `scene` and returns it with the light set, in spawn order.
///
/// Scenes (1) and (2) are `lantern_benches::app(layout, count, grid)` unchanged
/// ([`build_bench`]).
pub fn build(scene: SceneId, grid: ClusterGrid, threads: Option<usize>) -> (App, Vec<LightSpec>) {
    let (mut app, lights) = match scene.bench_layout() {
        Some((layout, count)) => build_bench(layout, count, grid),
        None => {
            let lights = scenes::generated_lights(scene).expect("generated scene");
            (custom_app(&lights, grid), lights)
        }
    };
    if let Some(t) = threads {
        app.world_mut().resource_mut::<LightingSettings>().threads = t;
    }
    (app, lights)
}

/// `lantern_benches::app(layout, count, grid)` and its light set, read back
/// from its world (rest position = the spawn transform, phase = `i · 0.618`
/// as that function assigns them).
pub fn build_bench(layout: lantern_benches::Layout, count: usize, grid: ClusterGrid) -> (App, Vec<LightSpec>) {
    let mut app = lantern_benches::app(layout, count, grid);
    let world = app.world_mut();
    let mut q = world.query::<(Entity, &Transform, &PointLight)>();
    let mut found: Vec<(Entity, Vec3, f32)> = q
        .iter(world)
        .map(|(e, t, l)| (e, t.translation, l.range.expect("bench lights have a range")))
        .collect();
    found.sort_by_key(|(e, _, _)| e.index());
    assert_eq!(
        found.len(),
        count,
        "lantern_benches::app spawned an unexpected light count"
    );
    let lights = found
        .into_iter()
        .enumerate()
        .map(|(i, (_, rest, range))| LightSpec {
            rest,
            rotation: glam::Quat::IDENTITY,
            range,
            kind: LightKind::Point,
            phase: scenes::bench_phase(i),
            moves: true,
        })
        .collect();
    (app, lights)
}

/// `--churn`: every 97th point light's and spot light's component removed
/// and inserted again, which moves each such light to the end of its table
/// (the last light there taking its place), so the table order is no longer
/// the lights' entity order, as after despawns and spawns in a game: `Rank`
/// then reorders the visible lights every frame. The lights themselves are
/// unchanged. Returns how many were moved.
pub fn churn(app: &mut App) -> usize {
    fn again<C: Component<Mutability = bevy_ecs::component::Mutable>>(world: &mut World) -> usize {
        let every: Vec<Entity> = world.query_filtered::<Entity, With<C>>().iter(world).step_by(97).collect();
        for &e in &every {
            let c = world.entity_mut(e).take::<C>().expect("queried with it");
            world.entity_mut(e).insert(c);
        }
        every.len()
    }
    let world = app.world_mut();
    again::<PointLight>(world) + again::<SpotLight>(world)
}

/// Stops every light of a Lantern app built here or by `lantern_benches::app`.
pub fn hold_still(app: &mut App) {
    let world = app.world_mut();
    let movers: Vec<Entity> = world
        .query_filtered::<Entity, Or<(With<Wobble>, With<lantern_benches::Wobble>)>>()
        .iter(world)
        .collect();
    for e in movers {
        world.entity_mut(e).remove::<(Wobble, lantern_benches::Wobble)>();
    }
}

/// A Lantern app like `lantern_benches::app`, with point and spot lights from `lights`.
fn custom_app(lights: &[LightSpec], grid: ClusterGrid) -> App {
    let mut app = App::new();
    app.add_plugins(LanternPlugin::headless(scenes::WIDTH, scenes::HEIGHT).without_renderer())
        .init_resource::<Tick>()
        .add_systems(Update, wobble);
    {
        let mut s = app.world_mut().resource_mut::<LightingSettings>();
        s.max_lights = lights.len();
        s.grid = grid;
    }
    let cam = Camera::perspective(scenes::FOV_Y, scenes::NEAR, scenes::FAR);
    app.world_mut().spawn((cam, Transform::IDENTITY));
    for l in lights {
        let transform = Transform::from_translation(l.rest).with_rotation(l.rotation);
        let wobble = Wobble {
            rest: l.rest,
            phase: l.phase,
        };
        match l.kind {
            LightKind::Point => {
                app.world_mut()
                    .spawn((PointLight::new(Vec3::ONE).with_range(l.range), transform, wobble));
            }
            LightKind::Spot { inner, outer } => {
                app.world_mut().spawn((
                    SpotLight::new(Vec3::ONE).with_angles(inner, outer).with_range(l.range),
                    transform,
                    wobble,
                ));
            }
        }
    }
    app
}

/// The app to subtract for the time Lantern adds to a frame: the same lights
/// (Lantern's components), transforms and motion, with bevy's transform
/// propagation and no `LanternPlugin`.
pub fn bare_app(lights: &[LightSpec]) -> App {
    let mut app = App::new();
    app.add_plugins(bevy_transform::TransformPlugin)
        .init_resource::<Tick>()
        .add_systems(Update, wobble);
    for l in lights {
        let transform = Transform::from_translation(l.rest).with_rotation(l.rotation);
        let mut e = app.world_mut().spawn(transform);
        if l.moves {
            e.insert(Wobble {
                rest: l.rest,
                phase: l.phase,
            });
        }
        match l.kind {
            LightKind::Point => {
                e.insert(PointLight::new(Vec3::ONE).with_range(l.range));
            }
            LightKind::Spot { inner, outer } => {
                e.insert(SpotLight::new(Vec3::ONE).with_angles(inner, outer).with_range(l.range));
            }
        }
    }
    app
}

/// Lantern's per-stage timings of the last frame.
pub fn timings(app: &App) -> StageTimings {
    app.world().resource::<LightingStats>().timings
}

/// What Lantern produced on the last frame.
pub fn produced(app: &App) -> Produced {
    let s = *app.world().resource::<LightingStats>();
    let packed = app.world().resource::<PackedLights>();
    let distinct: HashSet<u32> = packed.lists.indices.iter().copied().collect();
    Produced {
        visible: s.lights_visible,
        kept: s.lights_kept,
        in_clusters: distinct.len(),
        clusters: s.clusters,
        pairs: s.cluster_light_pairs,
        max_per_cluster: s.max_lights_per_cluster,
    }
}

/// Current light positions, in spawn order (for the same-motion check).
pub fn positions(app: &mut App) -> Vec<Vec3> {
    let world = app.world_mut();
    let mut q = world.query_filtered::<(Entity, &Transform), Or<(With<PointLight>, With<SpotLight>)>>();
    let mut v: Vec<(Entity, Vec3)> = q.iter(world).map(|(e, t)| (e, t.translation)).collect();
    v.sort_by_key(|(e, _)| e.index());
    v.into_iter().map(|(_, p)| p).collect()
}

/// The assignment thread count in use.
pub fn threads(app: &App) -> usize {
    app.world().resource::<LightingSettings>().threads
}
