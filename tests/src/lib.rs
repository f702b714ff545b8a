//! Shared helpers for Lantern's integration tests: a real GPU device (or a
//! clear skip), headless apps, and comparison of read-back frames with the f64
//! reference.

use bevy_app::App;
use glam::DVec3;
use lantern::prelude::*;
use lantern::reference::{self, RefLight, RefMaterial, RefView};
use lantern::{DrawList, FrameImage, GpuContext};
use std::sync::OnceLock;

pub mod fuzz;
pub mod gltf_gen;
pub mod hard_cases;
pub mod rng;
pub mod test_light;
pub mod validation;
pub mod xvfb;

/// The resident set size of this process, bytes (0 where `/proc` is missing).
pub fn rss_bytes() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        .map_or(0, |kb| kb * 1024)
}

/// Whether a missing adapter must fail the test (`CI` or `LANTERN_REQUIRE_GPU=1`).
pub fn gpu_required() -> bool {
    std::env::var_os("CI").is_some_and(|v| !v.is_empty() && v != "0" && v != "false")
        || std::env::var("LANTERN_REQUIRE_GPU").is_ok_and(|v| v == "1")
}

/// The shared device for this test binary, on an instance with the Vulkan
/// validation layer ([`validation`]). Without an adapter: `None` after a
/// skip message, or a panic when a GPU is required. Panics if a validation
/// error has been logged in this binary so far.
pub fn gpu() -> Option<GpuContext> {
    static CTX: OnceLock<Result<GpuContext, String>> = OnceLock::new();
    let ctx = CTX.get_or_init(|| {
        let counting = validation::install_counter();
        let r = GpuContext::from_instance(validation::instance(), None).map_err(|e| e.to_string());
        if let Ok(ctx) = &r {
            let layer = match (
                validation::validation_requested(),
                counting,
                validation::layer_missing(),
            ) {
                (false, _, _) => "validation off: WGPU_VALIDATION=0",
                (true, false, _) => "validation errors not counted (another logger is installed)",
                (true, true, true) => "Vulkan validation layer NOT found",
                (true, true, false) => "validation on",
            };
            eprintln!("GPU tests run on: {} ({layer})", ctx.describe());
            let vulkan = ctx.adapter_info.backend == wgpu::Backend::Vulkan;
            if gpu_required() && vulkan && validation::layer_missing() && validation::validation_requested() {
                return Err("the Vulkan validation layer is required (install vulkan-validationlayers)".into());
            }
        }
        r
    });
    validation::assert_no_errors();
    match ctx {
        Ok(ctx) => Some(ctx.clone()),
        Err(e) if gpu_required() => panic!("a GPU adapter is required (CI or LANTERN_REQUIRE_GPU=1 is set): {e}"),
        Err(e) => {
            eprintln!("SKIPPED: no GPU adapter ({e}); install mesa-vulkan-drivers for lavapipe");
            None
        }
    }
}

/// Returns early from a test (after the skip message) when there is no GPU.
#[macro_export]
macro_rules! require_gpu {
    () => {
        match $crate::gpu() {
            Some(ctx) => ctx,
            None => return,
        }
    };
}

/// A headless app on `ctx`, with AOVs, at `width × height`, with
/// [`test_overrides`] applied.
pub fn app(ctx: &GpuContext, width: u32, height: u32) -> App {
    let mut app = App::new();
    app.insert_resource(ctx.clone());
    app.add_plugins(LanternPlugin::headless(width, height).with_aov());
    test_overrides(&mut app);
    app
}

/// Settings forced from the environment, so the whole suite can be run
/// through one path:
/// - `LANTERN_TEST_LIGHT_LISTS=depth-aware` (or `clustered`) forces the light
///   lists (the default, `Auto`, picks the cluster lists for the small scenes
///   most tests draw);
/// - `LANTERN_TEST_EXACT_CELLS=1` turns on `LightingSettings::exact_cells`.
pub fn test_overrides(app: &mut App) {
    let forced = match std::env::var("LANTERN_TEST_LIGHT_LISTS").as_deref() {
        Ok("depth-aware") => Some(lantern::LightLists::DepthAware),
        Ok("clustered") => Some(lantern::LightLists::Clustered),
        _ => None,
    };
    let mut s = app.world_mut().resource_mut::<LightingSettings>();
    if let Some(lists) = forced {
        s.light_lists = lists;
    }
    if std::env::var("LANTERN_TEST_EXACT_CELLS").as_deref() == Ok("1") {
        s.exact_cells = true;
    }
}

/// The largest relative difference `|a − b| / max(1, |b|)` over the colour
/// channels of two images of the same size.
pub fn max_rel_diff(a: &FrameImage, b: &FrameImage) -> f32 {
    a.color
        .iter()
        .zip(&b.color)
        .flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs() / b[k].abs().max(1.0)))
        .fold(0.0f32, f32::max)
}

/// Runs one frame and reads it back.
pub fn render(app: &mut App) -> FrameImage {
    app.update();
    let r = app.world().resource::<LanternRenderer>();
    assert!(r.last_error.is_none(), "render error: {:?}", r.last_error);
    let image = r.renderer.read_back().expect("readback");
    validation::assert_no_errors();
    image
}

/// Every valid light in the world, in f64, relative to the camera, with
/// positions rounded to f32 as any f32 pipeline receives them.
pub fn reference_lights(app: &mut App) -> (Vec<RefLight>, DVec3) {
    let (lights, origin) = reference_lights_by_entity(app);
    (lights.into_iter().map(|(_, l)| l).collect(), origin)
}

/// As [`reference_lights`], with each light's entity: directional lights,
/// then point lights, then spot lights.
pub fn reference_lights_by_entity(app: &mut App) -> (Vec<(bevy_ecs::entity::Entity, RefLight)>, DVec3) {
    let world = app.world_mut();
    let origin = world
        .query::<(&Camera, &GlobalTransform)>()
        .iter(world)
        .next()
        .expect("a camera")
        .1
        .translation()
        .as_dvec3();
    let exposure = world.resource::<LightingSettings>().exposure;
    let mut lights = Vec::new();
    let errors_has = |w: &bevy_ecs::world::World, e| w.resource::<LightingErrors>().get(e).is_some();
    let dirs: Vec<_> = world
        .query::<(bevy_ecs::entity::Entity, &DirectionalLight, &GlobalTransform)>()
        .iter(world)
        .map(|(e, l, t)| (e, RefLight::directional(&l.exposed(exposure), t)))
        .collect();
    let points: Vec<_> = world
        .query::<(bevy_ecs::entity::Entity, &PointLight, &GlobalTransform)>()
        .iter(world)
        .map(|(e, l, t)| (e, RefLight::point(&l.exposed(exposure), t)))
        .collect();
    let spots: Vec<_> = world
        .query::<(bevy_ecs::entity::Entity, &SpotLight, &GlobalTransform)>()
        .iter(world)
        .map(|(e, l, t)| (e, RefLight::spot(&l.exposed(exposure), t)))
        .collect();
    for (e, l) in dirs.into_iter().chain(points).chain(spots) {
        if !errors_has(world, e) {
            lights.push((e, l.relative_to(origin).rounded_to_f32()));
        }
    }
    (lights, origin)
}

/// Error of a frame against the f64 reference.
#[derive(Clone, Copy, Debug, Default)]
pub struct ErrorReport {
    /// Covered pixels compared.
    pub pixels: usize,
    /// Largest absolute error over all channels.
    pub max_abs: f64,
    /// Largest `|err| / max(1, |ref|)`.
    pub max_rel: f64,
    /// Root mean square error.
    pub rmse: f64,
    /// PSNR with peak 1.0.
    pub psnr: f64,
    /// Non-finite pixels (must be 0).
    pub non_finite: usize,
    /// Largest reference value seen.
    pub max_ref: f64,
    /// Pixels on a specular terminator (|N·L| < 1e-5 for a light that reaches
    /// them): the gate `spec = 0 if N·L ≤ 0` is discontinuous there, so f32 and
    /// f64 may land on different sides. They are checked against the size of
    /// the jump instead of the 1e-3 target, and counted here.
    pub terminator_pixels: usize,
}

impl ErrorReport {
    /// Prints the figures so the test log shows them.
    pub fn print(&self, name: &str) {
        println!(
            "{name}: {} px, max abs {:.3e}, max rel {:.3e}, rmse {:.3e}, psnr {:.1} dB, non-finite {}, max ref {:.3e}, terminator px {}",
            self.pixels,
            self.max_abs,
            self.max_rel,
            self.rmse,
            self.psnr,
            self.non_finite,
            self.max_ref,
            self.terminator_pixels
        );
    }

    /// Asserts the `docs/LIGHTING.md` target: max abs error ≤ 1e-3·max(1, |ref|), no NaN/Inf, some pixels covered.
    pub fn assert_within_target(&self, name: &str) {
        self.print(name);
        assert!(self.pixels > 0, "{name}: nothing was drawn");
        assert_eq!(self.non_finite, 0, "{name}: non-finite pixels");
        assert!(
            self.max_rel <= 1e-3,
            "{name}: max relative error {:.3e} > 1e-3",
            self.max_rel
        );
    }
}

/// Compares each covered pixel's colour with the reference evaluated at the
/// position and normal the GPU shaded with (from the AOVs). For a draw with a
/// [`BaseColorTexture`](lantern::BaseColorTexture), the material's `k_a` and
/// `k_d` are multiplied by the base colour the GPU sampled at that pixel (the
/// albedo AOV), as the shader does; untextured draws use the material as is.
pub fn compare_with_reference(app: &mut App, image: &FrameImage) -> ErrorReport {
    let (lights, _origin) = reference_lights(app);
    compare_with_lights(app, image, &lights)
}

/// The reference view of the app's (first) camera, for camera-relative points:
/// a perspective eye at the origin, or an orthographic camera's f64 view
/// direction, so `V` follows LIGHTING.md for either projection.
pub fn reference_view(app: &App) -> RefView {
    let world = app.world();
    let mut q = world
        .try_query::<(&Camera, &GlobalTransform)>()
        .expect("the Camera component is registered");
    let (cam, t) = q.iter(world).next().expect("a camera");
    RefView::from_camera(cam, t, t.translation().as_dvec3())
}

/// As [`compare_with_reference`], with the reference lights given (camera-relative),
/// for tests that compute where a light should be independently of the ECS.
pub fn compare_with_lights(app: &App, image: &FrameImage, lights: &[RefLight]) -> ErrorReport {
    let view = reference_view(app);
    let world = app.world();
    let ambient = world.resource::<AmbientLight>().color.as_dvec3();
    let draws = world.resource::<DrawList>();
    let materials: Vec<RefMaterial> = draws
        .entities
        .iter()
        .map(|&e| RefMaterial::from(world.get::<PhongMaterial>(e).expect("material")))
        .collect();
    let textured: Vec<bool> = draws
        .entities
        .iter()
        .map(|&e| {
            world.get::<lantern::BaseColorTexture>(e).is_some_and(|t| {
                world
                    .get_resource::<lantern::Textures>()
                    .is_some_and(|ts| ts.get(t.0).is_some())
            })
        })
        .collect();
    assert!(
        !textured.contains(&true) || image.albedo.len() == image.len(),
        "textured draws need the albedo AOV"
    );
    let mut r = ErrorReport::default();
    let mut sq = 0.0;
    for i in 0..image.len() {
        let pos = image.position[i];
        if pos[3] < 0.5 {
            continue;
        }
        let c = image.color[i];
        if !c.iter().all(|v| v.is_finite()) {
            r.non_finite += 1;
            continue;
        }
        let object = pos[3] as usize - 1;
        let mut textured_material;
        let mut m = &materials[object];
        if textured[object] {
            let a = image.albedo[i];
            let albedo = DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
            textured_material = *m;
            textured_material.k_a *= albedo;
            textured_material.k_d *= albedo;
            m = &textured_material;
        }
        let p = DVec3::new(pos[0] as f64, pos[1] as f64, pos[2] as f64);
        let nv = image.normal[i];
        let n = DVec3::new(nv[0] as f64, nv[1] as f64, nv[2] as f64).normalize();
        let v = view.view_vector(p, n);
        let want = reference::shade(p, n, v, m, ambient, lights);
        let jump = terminator_jump(lights, p, n, m);
        if jump > 0.0 {
            // Ill-conditioned: the specular gate may flip. Bound the error by the jump.
            r.terminator_pixels += 1;
            for k in 0..3 {
                let err = (c[k] as f64 - want[k]).abs();
                assert!(
                    err <= jump + 1e-3 * want[k].abs().max(1.0),
                    "terminator pixel {i}: error {err} > jump {jump}"
                );
            }
            continue;
        }
        for k in 0..3 {
            let err = (c[k] as f64 - want[k]).abs();
            r.max_abs = r.max_abs.max(err);
            r.max_rel = r.max_rel.max(err / want[k].abs().max(1.0));
            r.max_ref = r.max_ref.max(want[k].abs());
            sq += err * err;
        }
        r.pixels += 1;
    }
    r.rmse = (sq / (3 * r.pixels.max(1)) as f64).sqrt();
    r.psnr = if r.rmse > 0.0 {
        -20.0 * r.rmse.log10()
    } else {
        f64::INFINITY
    };
    r
}

/// The largest change the specular gate can cause at `p`: the sum over lights
/// with |N·L| < 1e-5 of `att · cone · max(k_s ⊙ i_s)`; 0 if no light is that close to grazing.
pub fn terminator_jump(lights: &[RefLight], p: DVec3, n: DVec3, m: &RefMaterial) -> f64 {
    let mut jump = 0.0;
    for light in lights {
        let (l, factor) = reference::incidence(light, p, n);
        if n.dot(l).abs() < 1e-5 && factor > 0.0 {
            jump += factor * (m.k_s * light.specular).max_element();
        }
    }
    jump
}

/// The colours of the pixels something was drawn on (position AOV `w > 0`).
pub fn covered_colors(image: &FrameImage) -> Vec<[f32; 4]> {
    image
        .color
        .iter()
        .zip(&image.position)
        .filter(|(_, p)| p[3] > 0.5)
        .map(|(c, _)| *c)
        .collect()
}

/// Where test images go: `target/test-images/` (created).
pub fn image_dir() -> std::path::PathBuf {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/test-images");
    std::fs::create_dir_all(&dir).expect("create image dir");
    dir
}

/// Adds a mesh and spawns it with a transform and material.
pub fn spawn_mesh(app: &mut App, mesh: Mesh, t: Transform, m: PhongMaterial) -> bevy_ecs::entity::Entity {
    let world = app.world_mut();
    let h = world.resource_mut::<Meshes>().add(mesh);
    world.spawn((h, t, m)).id()
}

/// The showcase scene, shifted by `offset`: a floor, spheres of shininess 0,
/// 1, 32 and 2048, a cube, and every light kind (a soft spot, a hard-edged
/// spot with θ == φ, a φ = π/2 spot, a ranged and an unranged point light,
/// a directional light).
pub fn showcase(app: &mut App, offset: glam::Vec3) {
    use glam::Vec3;
    let at = |x: f32, y: f32, z: f32| Transform::from_translation(Vec3::new(x, y, z) + offset);
    app.insert_resource(AmbientLight {
        color: Vec3::splat(0.05),
    });
    spawn_mesh(
        app,
        Mesh::plane(14.0, 24),
        at(0.0, 0.0, 0.0),
        PhongMaterial::glossy(Vec3::splat(0.7), 0.2, 8.0),
    );
    for (i, shininess) in [0.0f32, 1.0, 32.0, 2048.0].into_iter().enumerate() {
        let x = -3.0 + 2.0 * i as f32;
        let color = Vec3::new(0.9 - 0.2 * i as f32, 0.3 + 0.15 * i as f32, 0.4);
        spawn_mesh(
            app,
            Mesh::uv_sphere(0.7, 48, 24),
            at(x, 0.7, 0.0),
            PhongMaterial::glossy(color, 0.6, shininess),
        );
    }
    spawn_mesh(
        app,
        Mesh::cube(1.2),
        at(0.0, 0.6, -3.0),
        PhongMaterial::matte(Vec3::new(0.3, 0.6, 0.9)),
    );
    let w = app.world_mut();
    w.spawn((
        DirectionalLight::new(Vec3::new(0.25, 0.25, 0.3)).with_specular(Vec3::splat(0.1)),
        at(0.0, 5.0, 0.0).looking_to(Vec3::new(-0.4, -1.0, -0.3), Vec3::Y),
    ));
    w.spawn((
        PointLight::new(Vec3::new(3.0, 1.8, 0.8)).with_range(6.0),
        at(-2.0, 1.8, 2.0),
    ));
    w.spawn((PointLight::new(Vec3::new(0.4, 0.4, 1.2)), at(4.0, 2.5, -2.0)));
    w.spawn((
        SpotLight::new(Vec3::new(0.6, 2.4, 0.8))
            .with_angles(0.25, 0.45)
            .with_range(12.0),
        at(2.0, 4.0, 2.5).looking_at(Vec3::new(2.0, 0.0, 1.5) + offset, Vec3::Y),
    ));
    w.spawn((
        SpotLight::new(Vec3::new(2.5, 0.5, 0.5))
            .with_angles(0.3, 0.3)
            .with_range(10.0),
        at(-4.0, 4.0, -2.0).looking_at(Vec3::new(-4.0, 0.0, -2.5) + offset, Vec3::Y),
    ));
    w.spawn((
        SpotLight::new(Vec3::new(0.3, 0.3, 0.3))
            .with_angles(1.0, std::f32::consts::FRAC_PI_2)
            .with_range(5.0)
            .with_specular(Vec3::ZERO),
        at(0.0, 2.5, -5.5).looking_to(Vec3::Z, Vec3::Y),
    ));
}

/// Places the (single) camera, creating it if needed.
pub fn set_camera(app: &mut App, camera: Camera, t: Transform) {
    let world = app.world_mut();
    let existing = world
        .query_filtered::<bevy_ecs::entity::Entity, bevy_ecs::query::With<Camera>>()
        .iter(world)
        .next();
    match existing {
        Some(e) => {
            world.entity_mut(e).insert((camera, t));
        }
        None => {
            world.spawn((camera, t));
        }
    }
}

/// The entity drawn at each pixel of `image` (`None` for the background),
/// from the position AOV's object id and this frame's [`DrawList`].
pub fn drawn_entities(app: &App, image: &FrameImage) -> Vec<Option<bevy_ecs::entity::Entity>> {
    let draws = app.world().resource::<DrawList>();
    image
        .position
        .iter()
        .map(|p| (p[3] >= 0.5).then(|| draws.entities[p[3] as usize - 1]))
        .collect()
}

/// Calls `f` on every drawable (every entity with a [`MeshHandle`]).
pub fn for_each_drawable(app: &mut App, mut f: impl FnMut(&mut bevy_ecs::world::EntityWorldMut)) {
    let world = app.world_mut();
    let drawables: Vec<_> = world
        .query_filtered::<bevy_ecs::entity::Entity, bevy_ecs::query::With<MeshHandle>>()
        .iter(world)
        .collect();
    for e in drawables {
        f(&mut world.entity_mut(e));
    }
}

/// Inserts `component` on every drawable.
pub fn insert_on_drawables(app: &mut App, component: impl bevy_ecs::component::Component + Clone) {
    for_each_drawable(app, |e| {
        e.insert(component.clone());
    });
}
