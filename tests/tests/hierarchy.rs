//! Lantern on Bevy's transforms: `TransformPlugin` in any order (or none),
//! required `Transform`s, lights parented with `ChildOf` that follow their
//! parent in the same frame, the glTF node hierarchy, and the precision of a
//! light three levels deep at 1e5.

use bevy_app::{App, Update};
use bevy_ecs::prelude::*;
use bevy_transform::TransformPlugin;
use glam::{DAffine3, DQuat, DVec3, Quat, Vec3};
use lantern::PackedLights;
use lantern::gltf::{self, SpawnOptions};
use lantern::prelude::*;
use lantern::reference::RefLight;
use lantern_tests::*;
use std::path::Path;

#[derive(Clone, Copy, Debug)]
enum Order {
    TransformPluginFirst,
    TransformPluginAfter,
    NoTransformPlugin,
}

fn cpu_app(order: Order) -> App {
    let mut app = App::new();
    let lantern = LanternPlugin::headless(64, 64).without_renderer();
    match order {
        Order::TransformPluginFirst => app.add_plugins((TransformPlugin, lantern)),
        Order::TransformPluginAfter => app.add_plugins((lantern, TransformPlugin)),
        Order::NoTransformPlugin => app.add_plugins(lantern),
    };
    app.finish();
    app.cleanup();
    app
}

/// The parent's pose at frame `k`: translating and turning.
fn parent_pose(k: u32) -> Transform {
    let t = k as f32 * 0.25;
    Transform::from_xyz(t.sin() * 1.5, 1.2, -6.0 + t.cos()).with_rotation(Quat::from_rotation_y(0.7 * t))
}

/// Where a child at `local` of a parent at `parent` is, computed in f64 from the poses.
fn world_of(parent: &Transform, local: Vec3) -> DVec3 {
    let r = parent.rotation;
    let q = DQuat::from_xyzw(r.x as f64, r.y as f64, r.z as f64, r.w as f64);
    let a = DAffine3::from_scale_rotation_translation(parent.scale.as_dvec3(), q, parent.translation.as_dvec3());
    a.transform_point3(local.as_dvec3())
}

#[test]
fn transform_plugin_before_after_or_absent_all_propagate_once_per_frame() {
    let local = Vec3::new(0.0, 0.0, -2.0);
    for order in [
        Order::TransformPluginFirst,
        Order::TransformPluginAfter,
        Order::NoTransformPlugin,
    ] {
        let mut app = cpu_app(order);
        let world = app.world_mut();
        world.spawn(Camera::default());
        let parent = world.spawn(parent_pose(0)).id();
        let light = world
            .spawn((
                PointLight::new(Vec3::ONE).with_range(3.0),
                Transform::from_translation(local),
                ChildOf(parent),
            ))
            .id();
        for k in 0..4 {
            *app.world_mut().get_mut::<Transform>(parent).unwrap() = parent_pose(k);
            app.update();
            let got = app.world().get::<GlobalTransform>(light).unwrap().translation();
            let want = world_of(&parent_pose(k), local);
            assert!(
                (got.as_dvec3() - want).length() < 1e-5,
                "{order:?} frame {k}: child light at {got}, its parent puts it at {want}"
            );
            let stats = app.world().resource::<LightingStats>();
            assert_eq!((stats.lights_seen, stats.lights_kept), (1, 1), "{order:?} frame {k}");
            let packed = app.world().resource::<PackedLights>();
            let p = Vec3::from(packed.lights[0].position);
            assert!(
                (p.as_dvec3() - want).length() < 1e-5,
                "{order:?} frame {k}: packed (camera at the origin) {p}, want {want}"
            );
        }
    }
}

#[test]
fn lights_cameras_and_meshes_require_a_transform() {
    let mut app = cpu_app(Order::NoTransformPlugin);
    let world = app.world_mut();
    let camera = world.spawn(Camera::default()).id();
    // Spawned without a transform: it gets the identity, and is seen and kept.
    let light = world.spawn(PointLight::new(Vec3::ONE).with_range(5.0)).id();
    // bevy_transform's Transform is Lantern's.
    world.spawn((
        SpotLight::new(Vec3::ONE).with_range(5.0),
        bevy_transform::components::Transform::from_xyz(0.0, 0.0, -3.0),
    ));
    let mesh = world.resource_mut::<Meshes>().add(Mesh::cube(1.0));
    let drawable = world.spawn((mesh, PhongMaterial::default())).id();
    app.update();
    let w = app.world();
    for e in [camera, light, drawable] {
        assert_eq!(w.get::<Transform>(e), Some(&Transform::IDENTITY));
        assert!(w.get::<GlobalTransform>(e).is_some());
    }
    let stats = w.resource::<LightingStats>();
    assert_eq!((stats.lights_seen, stats.lights_kept, stats.lights_invalid), (2, 2, 0));
}

/// Follows the parent every frame: set in `Update`, read by Lantern in `PostUpdate`.
#[derive(Resource)]
struct Frame(u32);

#[derive(Component)]
struct Carrier;

fn move_carrier(mut frame: ResMut<Frame>, mut q: Query<&mut Transform, With<Carrier>>) {
    frame.0 += 1;
    for mut t in &mut q {
        *t = parent_pose(frame.0);
    }
}

#[test]
fn a_child_light_lights_where_its_parent_puts_it_in_the_same_frame() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, 160, 96);
    app.insert_resource(Frame(0)).add_systems(Update, move_carrier);
    app.insert_resource(AmbientLight {
        color: Vec3::splat(0.02),
    });
    spawn_mesh(
        &mut app,
        Mesh::plane(16.0, 32),
        Transform::IDENTITY,
        PhongMaterial::glossy(Vec3::splat(0.7), 0.3, 16.0),
    );
    set_camera(
        &mut app,
        Camera::default(),
        Transform::from_xyz(0.0, 6.0, 2.0).looking_at(Vec3::new(0.0, 0.0, -5.0), Vec3::Y),
    );
    let local = Vec3::new(1.2, -0.6, 0.0);
    let light = PointLight::new(Vec3::new(2.0, 1.5, 0.8)).with_range(2.5);
    let parent = app
        .world_mut()
        .spawn((Carrier, parent_pose(0)))
        .with_child((light, Transform::from_translation(local)))
        .id();
    let mut brightest = Vec::new();
    for _ in 0..5 {
        let image = render(&mut app);
        let k = app.world().resource::<Frame>().0;
        // Where the light must be this frame, from the pose set this frame.
        let want = world_of(&parent_pose(k), local);
        let origin = camera_origin(&mut app);
        let reference = [
            RefLight::point(&light, &GlobalTransform::from_translation(want.as_vec3()))
                .relative_to(origin)
                .rounded_to_f32(),
        ];
        let report = compare_with_lights(&app, &image, &reference);
        report.assert_within_target(&format!("carried light, frame {k}"));
        brightest.push(brightest_point(&image, origin));
    }
    // The pool really moves with the carrier.
    let travel = (brightest[0] - brightest[4]).length();
    assert!(travel > 0.5, "the brightest floor point moved only {travel}");
    // Despawning the parent takes its child light with it.
    app.world_mut().despawn(parent);
    let image = render(&mut app);
    assert_eq!(app.world().resource::<LightingStats>().lights_seen, 0);
    compare_with_lights(&app, &image, &[]).assert_within_target("parent despawned: ambient only");
}

fn camera_origin(app: &mut App) -> DVec3 {
    let world = app.world_mut();
    let mut q = world.query_filtered::<&GlobalTransform, With<Camera>>();
    q.single(world).unwrap().translation().as_dvec3()
}

/// The world position of the brightest covered pixel.
fn brightest_point(image: &lantern::FrameImage, origin: DVec3) -> DVec3 {
    let (mut best, mut at) = (-1.0f32, DVec3::ZERO);
    for (c, p) in image.color.iter().zip(&image.position) {
        let v = c[0] + c[1] + c[2];
        if p[3] > 0.5 && v > best {
            best = v;
            at = origin + DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        }
    }
    at
}

/// A light three levels deep, 1e5 from the origin: Bevy composes the chain
/// in f32. Its world position is checked against the chain composed in f64,
/// and the frame rendered from there against the reference.
#[test]
fn a_light_three_levels_deep_at_1e5_stays_within_a_few_ulps() {
    let far = Vec3::new(1.0e5, 0.0, -1.0e5);
    let chain = [
        Transform::from_translation(far).with_rotation(Quat::from_rotation_y(0.3)),
        Transform::from_xyz(3.7, 1.2, -2.1)
            .with_rotation(Quat::from_rotation_x(0.5))
            .with_scale(Vec3::splat(1.5)),
        Transform::from_xyz(0.4, -0.3, 1.1).with_rotation(Quat::from_rotation_z(-0.8)),
    ];
    let local = Vec3::new(0.25, 0.5, -0.75);
    let mut want = DAffine3::IDENTITY;
    for t in &chain {
        let r = t.rotation;
        let q = DQuat::from_xyzw(r.x as f64, r.y as f64, r.z as f64, r.w as f64);
        want *= DAffine3::from_scale_rotation_translation(t.scale.as_dvec3(), q, t.translation.as_dvec3());
    }
    let want = want.transform_point3(local.as_dvec3());

    let gpu = gpu();
    let mut app = match &gpu {
        Some(ctx) => app(ctx, 128, 96),
        None => cpu_app(Order::NoTransformPlugin),
    };
    let light = PointLight::new(Vec3::new(3.0, 2.0, 1.0)).with_range(8.0);
    let world = app.world_mut();
    let mut parent = world.spawn(chain[0]).id();
    for t in &chain[1..] {
        parent = world.spawn((*t, ChildOf(parent))).id();
    }
    let lamp = world
        .spawn((light, Transform::from_translation(local), ChildOf(parent)))
        .id();
    let floor_at = Transform::from_translation(want.as_vec3() - Vec3::new(0.0, 2.0, 0.0));
    spawn_mesh(
        &mut app,
        Mesh::plane(10.0, 20),
        floor_at,
        PhongMaterial::glossy(Vec3::splat(0.8), 0.4, 32.0),
    );
    let eye = want.as_vec3() + Vec3::new(0.0, 3.0, 5.0);
    set_camera(
        &mut app,
        Camera::default(),
        Transform::from_translation(eye).looking_at(floor_at.translation, Vec3::Y),
    );
    app.update();
    let got = app
        .world()
        .get::<GlobalTransform>(lamp)
        .unwrap()
        .translation()
        .as_dvec3();
    let ulp = (want.abs().max_element() as f32).to_bits();
    let ulp = (f32::from_bits(ulp + 1) - f32::from_bits(ulp)) as f64;
    let err = (got - want).abs().max_element();
    println!(
        "three levels deep at 1e5: f32 propagation error {err:.3e} ({:.2} ulp of {:.0}, ulp {ulp:.3e})",
        err / ulp,
        want.abs().max_element()
    );
    assert!(err <= 4.0 * ulp, "error {err} > 4 ulp ({ulp}) at 1e5");
    if gpu.is_some() {
        let image = render(&mut app);
        compare_with_reference(&mut app, &image).assert_within_target("three levels deep at 1e5");
    }
}

fn corpus(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus/gltf").join(name)
}

/// The spawned entities have the file's parent and child structure, and
/// moving a parent node moves its child light, in the world and on screen.
#[test]
fn gltf_nodes_spawn_as_a_hierarchy_and_animating_a_parent_moves_its_light() {
    let path = corpus("ok-hierarchy.gltf");
    let scene = gltf::load(&path).expect("ok-hierarchy.gltf");
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let gpu = gpu();
    let mut app = match &gpu {
        Some(ctx) => app(ctx, 128, 96),
        None => cpu_app(Order::NoTransformPlugin),
    };
    let spawned = gltf::spawn_scene(
        app.world_mut(),
        &scene,
        &SpawnOptions {
            ev100: None,
            camera: None,
            ..Default::default()
        },
    );
    // A floor and a camera that see the spot light before and after its node moves.
    spawn_mesh(
        &mut app,
        Mesh::plane(30.0, 30),
        Transform::IDENTITY,
        PhongMaterial::glossy(Vec3::splat(0.6), 0.3, 16.0),
    );
    set_camera(
        &mut app,
        Camera::default(),
        Transform::from_xyz(9.0, 6.0, 9.0).looking_at(Vec3::new(9.0, 0.0, 0.0), Vec3::Y),
    );
    app.update();
    // The file's structure, read from its JSON independently of the importer.
    let nodes = json["nodes"].as_array().unwrap();
    let entity_of = |i: usize| {
        let k = scene.nodes.iter().position(|n| n.node == i).expect("node spawned");
        spawned.nodes[k]
    };
    let w = app.world();
    for (i, n) in nodes.iter().enumerate() {
        for c in n["children"].as_array().into_iter().flatten() {
            let c = c.as_u64().unwrap() as usize;
            assert_eq!(
                w.get::<ChildOf>(entity_of(c)).map(|p| p.parent()),
                Some(entity_of(i)),
                "node {c} is a child of node {i}"
            );
        }
    }
    let roots: Vec<usize> = json["scenes"][0]["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap() as usize)
        .collect();
    for r in roots {
        assert!(w.get::<ChildOf>(entity_of(r)).is_none(), "node {r} is a root");
    }
    // What a node holds hangs below it.
    let light = spawned.lights[0];
    let light_node = scene.lights[0].node;
    assert_eq!(w.get::<ChildOf>(light).map(|p| p.parent()), Some(entity_of(light_node)));
    // The spawned hierarchy puts the light where the f64 flattening does.
    let flat = scene.lights[0].transform.translation;
    let got = w.get::<GlobalTransform>(light).unwrap().translation();
    assert!((got - flat).length() < 1e-5, "light at {got}, flattened {flat}");
    // Animate the top node: its grandchild light follows.
    let top = entity_of(0);
    let moved = Transform::from_xyz(10.0, 0.0, 0.0)
        .with_rotation(Quat::from_rotation_y(std::f32::consts::FRAC_PI_2) * Quat::from_rotation_x(-0.9))
        .with_scale(Vec3::splat(2.0));
    *app.world_mut().get_mut::<Transform>(top).unwrap() = moved;
    let before = app.world().resource::<PackedLights>().lights[0].position;
    app.update();
    // child-spot: T(0,1,0) under the top node.
    let want = world_of(&moved, Vec3::new(0.0, 1.0, 0.0));
    let got = app.world().get::<GlobalTransform>(light).unwrap().translation();
    assert!((got.as_dvec3() - want).length() < 1e-4, "light at {got}, want {want}");
    let after = app.world().resource::<PackedLights>().lights[0].position;
    assert_ne!(before, after, "the packed light moved with its node");
    if gpu.is_some() {
        let image = render(&mut app);
        compare_with_reference(&mut app, &image).assert_within_target("glTF hierarchy, parent animated");
    }
}
