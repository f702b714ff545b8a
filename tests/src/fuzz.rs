//! The bodies of the fuzz targets in `fuzz/fuzz_targets/`, shared with the
//! `fuzz_corpus` test that replays every checked-in corpus file
//! (`tests/corpus/fuzz/<target>/`) through the same code in CI.
//!
//! - [`gltf_import`]: any bytes (glTF JSON or GLB) are loaded leniently and
//!   strictly; each load is a scene or a `GltfError`, strict success implies
//!   lenient success, a loaded scene holds only finite data, and spawning it
//!   and running a frame through the CPU stages leaves only finite data in what
//!   the GPU would read.
//! - [`lights_frame`]: the bytes are read as f32 bit patterns for lights
//!   (colours, range, cone angles), materials, transforms, the camera and the
//!   settings; two frames run through the CPU stages (the second after
//!   changing some of the values, which exercises the change-detection path),
//!   and after each [`check_frame`] asserts that the GPU data is finite and
//!   consistent. With a [`GpuContext`] the frame is also rendered (small) and
//!   every pixel must be finite.
//!
//! Every failure is a panic, which is what libFuzzer and the test report.

use bevy_app::App;
use glam::{Quat, Vec3};
use lantern::gltf::{self, LoadOptions, SpawnOptions};
use lantern::gpu::{GpuFrame, GpuLight, GpuObject};
use lantern::prelude::*;
use lantern::{DrawList, GpuContext, PackedLights};
use std::path::Path;

/// Reads little-endian values from the front of the input; past its end every value is zero.
pub struct Input<'a> {
    data: &'a [u8],
}

impl<'a> Input<'a> {
    /// Reads from `data`.
    pub fn new(data: &'a [u8]) -> Self {
        Self { data }
    }

    /// The next byte.
    pub fn byte(&mut self) -> u8 {
        let (&b, rest) = self.data.split_first().unwrap_or((&0, &[]));
        self.data = rest;
        b
    }

    /// The next four bytes as an f32 bit pattern (any NaN, infinity or subnormal).
    pub fn f32(&mut self) -> f32 {
        f32::from_bits(u32::from_le_bytes([self.byte(), self.byte(), self.byte(), self.byte()]))
    }

    /// Three f32s.
    pub fn vec3(&mut self) -> Vec3 {
        Vec3::new(self.f32(), self.f32(), self.f32())
    }

    /// A transform: raw translation, rotation (not normalized) and scale when
    /// `raw`, else a translation only (so that valid scenes are common too).
    pub fn transform(&mut self, raw: bool) -> Transform {
        let translation = self.vec3();
        if !raw {
            return Transform::from_translation(translation);
        }
        let rotation = Quat::from_xyzw(self.f32(), self.f32(), self.f32(), self.f32());
        Transform {
            translation,
            rotation,
            scale: self.vec3(),
        }
    }

    /// Whether input is left.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }
}

/// Writes inputs in [`Input`]'s layout, for hand-made regression cases.
#[derive(Default)]
pub struct Encoder(pub Vec<u8>);

impl Encoder {
    /// Appends a byte.
    pub fn byte(&mut self, b: u8) -> &mut Self {
        self.0.push(b);
        self
    }

    /// Appends f32s.
    pub fn f32s(&mut self, values: &[f32]) -> &mut Self {
        for v in values {
            self.0.extend_from_slice(&v.to_le_bytes());
        }
        self
    }
}

fn finite(what: &str, values: &[f32]) {
    assert!(values.iter().all(|v| v.is_finite()), "{what} is not finite: {values:?}");
}

/// Asserts that a light record the GPU reads is finite.
pub fn check_light(l: &GpuLight) {
    finite("GpuLight.position", &l.position);
    finite("GpuLight.direction", &l.direction);
    finite("GpuLight.diffuse", &l.diffuse);
    finite("GpuLight.specular", &l.specular);
    finite("GpuLight scalars", &[l.inv_range, l.cos_outer, l.inv_cone_span]);
    assert!(l.diffuse.iter().chain(&l.specular).all(|&c| c >= 0.0), "{l:?}");
}

/// Asserts that an object record the GPU reads is finite.
pub fn check_object(o: &GpuObject) {
    finite("GpuObject.model", o.model.as_flattened());
    finite("GpuObject.normal_matrix", o.normal_matrix.as_flattened());
    finite("GpuObject.k_a", &o.k_a);
    finite("GpuObject.k_d", &o.k_d);
    finite("GpuObject.k_s", &o.k_s);
    finite("GpuObject.shininess", &[o.shininess]);
}

/// Asserts that the frame constants the GPU reads are finite.
pub fn check_constants(f: &GpuFrame) {
    finite("GpuFrame.view_proj", f.view_proj.as_flattened());
    finite("GpuFrame.camera_forward", &f.camera_forward);
    finite("GpuFrame.ambient", &f.ambient);
    finite("GpuFrame scalars", &[f.first_slice_depth, f.slice_scale]);
    finite("GpuFrame.viewport", &f.viewport);
}

/// After a frame: every record the GPU would read is finite, the cluster
/// lists point at real lights, and [`LightingStats`] adds up.
pub fn check_frame(app: &App) {
    let world = app.world();
    let packed = world.resource::<PackedLights>();
    let stats = world.resource::<LightingStats>();
    if packed.view.is_some() {
        // Without a view nothing is validated this frame.
        assert_eq!(
            stats.lights_valid + stats.lights_invalid,
            stats.lights_seen,
            "{stats:?}"
        );
        check_constants(&packed.frame);
        assert_eq!(packed.frame.light_count as usize, packed.lights.len());
        assert_eq!(stats.lights_kept, packed.lights.len());
    }
    packed.lights.iter().for_each(check_light);
    let n = packed.lights.len() as u32;
    assert!(
        packed.lists.indices.iter().all(|&i| i < n),
        "a cluster list points past the lights"
    );
    world.resource::<DrawList>().objects.iter().for_each(check_object);
}

/// Frames the GPU checks have read back with at least one draw in them.
pub static FRAMES_DRAWN: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// With a renderer: reads the frame back and asserts every pixel is finite.
fn check_pixels(app: &App) {
    let Some(r) = app.world().get_resource::<LanternRenderer>() else {
        return;
    };
    if r.last_error.is_some() || app.world().resource::<LightingStats>().draws == 0 {
        return;
    }
    FRAMES_DRAWN.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let image = r.renderer.read_back().expect("read back");
    for (i, c) in image.color.iter().enumerate() {
        assert!(c.iter().all(|v| v.is_finite()), "pixel {i} is {c:?}");
    }
}

/// A Lantern app at `width × height`: rendering on `ctx` when given, else the CPU stages only.
pub fn fuzz_app(ctx: Option<&GpuContext>, width: u32, height: u32) -> App {
    let mut app = App::new();
    match ctx {
        Some(ctx) => {
            app.insert_resource(ctx.clone());
            app.add_plugins(LanternPlugin::headless(width, height));
        }
        None => {
            app.add_plugins(LanternPlugin::headless(width, height).without_renderer());
        }
    }
    crate::test_overrides(&mut app);
    app
}

/// The `gltf_import` target: see the module docs. Relative URIs resolve
/// under `base`. Returns whether the input loaded (leniently).
pub fn gltf_import(data: &[u8], base: Option<&Path>, ctx: Option<&GpuContext>) -> bool {
    let lenient = gltf::load_slice(data, base);
    let strict = gltf::load_slice_with(data, base, &LoadOptions::strict());
    match (&lenient, &strict) {
        (Err(e), Ok(_)) => panic!("strict mode accepted what lenient mode rejects: {e}"),
        (Ok(l), Ok(s)) => assert_eq!(l.warnings, s.warnings, "strict accepts only when nothing is bent"),
        _ => {}
    }
    let Ok(scene) = lenient else { return false };
    check_scene(&scene);
    let mut app = fuzz_app(ctx, 32, 18);
    let spawned = gltf::spawn_scene(app.world_mut(), &scene, &SpawnOptions::default());
    assert_eq!(spawned.nodes.len(), scene.nodes.len());
    app.update();
    check_frame(&app);
    check_pixels(&app);
    true
}

/// A loaded scene holds only finite, in-range data.
pub fn check_scene(scene: &gltf::GltfScene) {
    for m in &scene.meshes {
        assert!(m.positions.iter().all(|p| p.is_finite()), "positions");
        assert!(m.normals.iter().all(|p| p.is_finite()), "normals");
        assert!(m.uvs.iter().all(|p| p.is_finite()), "uvs");
        assert_eq!(m.normals.len(), m.positions.len());
        assert!(m.indices.len().is_multiple_of(3));
        assert!(m.indices.iter().all(|&i| (i as usize) < m.positions.len()), "indices");
    }
    for l in &scene.lights {
        let (d, s) = match l.kind {
            gltf::LightKind::Directional(l) => (l.diffuse, l.specular),
            gltf::LightKind::Point(l) => (l.diffuse, l.specular),
            gltf::LightKind::Spot(l) => (l.diffuse, l.specular),
        };
        assert!(
            d.is_finite() && s.is_finite() && d.min_element() >= 0.0,
            "light {}: {d:?}",
            l.light
        );
        assert!(l.transform.translation.is_finite() && l.transform.rotation.is_finite());
    }
    for o in &scene.objects {
        assert!(o.transform.translation.is_finite() && o.transform.scale.is_finite());
        assert!(o.mesh < scene.meshes.len() && o.material < scene.materials.len());
    }
    for n in &scene.nodes {
        assert!(n.local.translation.is_finite() && n.local.rotation.is_finite() && n.local.scale.is_finite());
    }
}

fn spawn_light(app: &mut App, input: &mut Input<'_>, kind: u8) -> bevy_ecs::entity::Entity {
    let flags = input.byte();
    let (diffuse, specular) = (input.vec3(), input.vec3());
    let range = (flags & 2 != 0).then(|| input.f32());
    let (inner, outer) = (input.f32(), input.f32());
    let t = input.transform(flags & 1 != 0);
    let world = app.world_mut();
    match kind {
        0 => world.spawn((DirectionalLight { diffuse, specular }, t)).id(),
        1 => world
            .spawn((
                PointLight {
                    diffuse,
                    specular,
                    range,
                },
                t,
            ))
            .id(),
        _ => world
            .spawn((
                SpotLight {
                    diffuse,
                    specular,
                    range,
                    inner_angle: inner,
                    outer_angle: outer,
                },
                t,
            ))
            .id(),
    }
}

fn settings(input: &mut Input) -> LightingSettings {
    let (exposure, min_irradiance, budget) = (input.f32(), input.f32(), input.byte());
    let mut s = LightingSettings {
        exposure,
        min_irradiance,
        max_lights: budget as usize % 8,
        // The budget byte's top bit, so older corpus inputs decode as before.
        exact_cells: budget & 0x80 != 0,
        ..LightingSettings::default()
    };
    let dims = [input.byte(), input.byte(), input.byte()].map(|b| 1 + b as u32 % 8);
    s.grid = ClusterGrid {
        x: dims[0],
        y: dims[1],
        z: dims[2],
        first_slice_depth: input.f32(),
    };
    s
}

thread_local! {
    /// One app per thread and mode (CPU only, rendering), reused across inputs:
    /// building an app costs far more than a frame. Leaked, not dropped: an
    /// app's destructor reaches other thread-locals, which may already be
    /// gone when this thread exits.
    static APPS: std::cell::RefCell<[Option<&'static mut App>; 2]> = const { std::cell::RefCell::new([None, None]) };
}

/// The `lights_frame` target: see the module docs. Runs on this thread's
/// reused app ([`reset`] between inputs), with rendering when `ctx` is given.
pub fn lights_frame(data: &[u8], ctx: Option<&GpuContext>) {
    APPS.with_borrow_mut(|apps| {
        let app = apps[ctx.is_some() as usize].get_or_insert_with(|| Box::leak(Box::new(fuzz_app(ctx, 24, 16))));
        reset(app);
        lights_frame_on(app, data);
    });
}

/// [`lights_frame`] on a fresh app, returned after its last frame (for tests that look further).
pub fn run_lights_frame(data: &[u8], ctx: Option<&GpuContext>) -> App {
    let mut app = fuzz_app(ctx, 24, 16);
    lights_frame_on(&mut app, data);
    app
}

/// Makes a reused app as good as new for the next input: the entities an
/// input spawns are despawned, and the per-frame resources (errors, stats,
/// packed lights, draw list) replaced. What is left is the plugin's systems,
/// their local caches and log-once state, the meshes and the renderer.
pub fn reset(app: &mut App) {
    use bevy_ecs::query::{Or, With};
    let world = app.world_mut();
    let spawned: Vec<_> = world
        .query_filtered::<bevy_ecs::entity::Entity, Or<(
            With<Camera>,
            With<DirectionalLight>,
            With<PointLight>,
            With<SpotLight>,
            With<MeshHandle>,
        )>>()
        .iter(world)
        .collect();
    for e in spawned {
        world.despawn(e);
    }
    world.insert_resource(lantern::LightingErrors::default());
    world.insert_resource(LightingStats::default());
    world.insert_resource(PackedLights::default());
    world.insert_resource(DrawList::default());
}

fn lights_frame_on(app: &mut App, data: &[u8]) {
    let mut input = Input::new(data);
    let counts = input.byte();
    let (lights, objects) = (counts & 7, (counts >> 3) & 3);
    let change_after_first_frame = counts & 0x80 != 0;
    app.insert_resource(settings(&mut input));
    app.insert_resource(AmbientLight { color: input.vec3() });
    let camera = Camera {
        fov_y: input.f32(),
        near: input.f32(),
        far: input.f32(),
        ortho_half_height: None,
    };
    let raw = input.byte() & 1 != 0;
    let camera_transform = input.transform(raw);
    app.world_mut().spawn((camera, camera_transform));
    let mut light_entities = Vec::new();
    for _ in 0..lights {
        let kind = input.byte() % 3;
        light_entities.push(spawn_light(app, &mut input, kind));
    }
    let cube = cube(app);
    for _ in 0..objects {
        let raw = input.byte() & 1 != 0;
        let material = PhongMaterial {
            k_a: input.vec3(),
            k_d: input.vec3(),
            k_s: input.vec3(),
            shininess: input.f32(),
        };
        let t = input.transform(raw);
        app.world_mut().spawn((cube, material, t));
    }
    app.update();
    check_frame(app);
    check_pixels(app);
    if !change_after_first_frame || input.is_empty() {
        return;
    }
    // Move every light and recolour the point lights: a light valid last
    // frame whose component is unchanged only has its position re-checked.
    for e in light_entities {
        let translation = input.vec3();
        let colour = input.vec3();
        let mut entity = app.world_mut().entity_mut(e);
        if let Some(mut t) = entity.get_mut::<Transform>() {
            t.translation = translation;
        }
        if colour.x.to_bits() & 1 == 0
            && let Some(mut p) = entity.get_mut::<PointLight>()
        {
            p.diffuse = colour;
        }
    }
    app.update();
    check_frame(app);
    check_pixels(app);
}

/// The unit cube every drawable uses, added once per app.
fn cube(app: &mut App) -> MeshHandle {
    let mut meshes = app.world_mut().resource_mut::<Meshes>();
    let first = meshes.iter().next().map(|(handle, _)| handle);
    first.unwrap_or_else(|| meshes.add(Mesh::cube(1.0)))
}
