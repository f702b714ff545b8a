//! The light probe (`lantern::probe`) against the GPU and against itself.
//!
//! GPU tests: for every covered pixel of several scenes, the probe at world
//! `P = camera + AOV position`, with the AOV normal and that pixel's material,
//! gives the colour the GPU wrote, within 1e-3 · max(1, |value|); it looks up
//! exactly the lights the shader evaluated there; and lights the budget
//! dropped or validation rejected reach nothing. CPU tests (no renderer):
//! the in-view cluster lookup against every kept light, the view's edge,
//! which frame a system sees, no camera, and bad input.

use bevy_app::{App, PostUpdate, Update};
use bevy_ecs::prelude::*;
use glam::{DVec3, Vec2, Vec3};
use lantern::prelude::*;
use lantern::probe::light_terms;
use lantern::reference::RefMaterial;
use lantern::{BaseColorTexture, DrawList, PackedLights, ProbeError, ProbeLookup, Texture, TextureSampler, Textures};
use lantern_tests::rng::Lcg;
use lantern_tests::{app, reference_lights, render, require_gpu, set_camera, showcase, spawn_mesh, terminator_jump};

const W: u32 = 320;
const H: u32 = 180;

/// `k_a = k_d = 1, k_s = 0`: its colour is the irradiance.
const WHITE: PhongMaterial = PhongMaterial {
    k_a: Vec3::ONE,
    k_d: Vec3::ONE,
    k_s: Vec3::ZERO,
    shininess: 0.0,
};

/// Largest `|got − want| / max(1, |want|)` over the channels.
fn rel_err(got: Vec3, want: Vec3) -> f32 {
    ((got - want).abs() / want.abs().max(Vec3::ONE)).max_element()
}

/// What [`probe_against_gpu`] compared.
#[derive(Debug, Default)]
struct Agreement {
    pixels: usize,
    white_pixels: usize,
    terminator_pixels: usize,
    max_rel: f32,
}

/// Renders a frame and checks the probe at every covered pixel: same lights
/// as the shader, same colour, irradiance on white pixels, and no light of
/// `excluded` among those reaching the point.
fn probe_against_gpu(app: &mut App, name: &str, excluded: &[Entity]) -> Agreement {
    let image = render(app);
    let (ref_lights, _) = reference_lights(app);
    let world = app.world();
    let packed = world.resource::<PackedLights>();
    let probe = packed.probe();
    let origin = packed.view.as_ref().expect("a camera").origin;
    let draws = world.resource::<DrawList>();
    let materials: Vec<(PhongMaterial, bool)> = draws
        .entities
        .iter()
        .map(|&e| {
            (
                *world.get::<PhongMaterial>(e).unwrap(),
                world.get::<BaseColorTexture>(e).is_some(),
            )
        })
        .collect();
    let mut a = Agreement::default();
    for i in 0..image.len() {
        let pos = image.position[i];
        if pos[3] < 0.5 {
            continue;
        }
        let (x, y) = (i as u32 % W, i as u32 / W);
        let rel = Vec3::new(pos[0], pos[1], pos[2]);
        let point = origin + rel.as_dvec3();
        let n = Vec3::from_slice(&image.normal[i][..3]);
        let gpu = Vec3::from_slice(&image.color[i][..3]);
        let (mut m, textured) = materials[pos[3] as usize - 1];
        if textured {
            let albedo = Vec3::from_slice(&image.albedo[i][..3]);
            m.k_a *= albedo;
            m.k_d *= albedo;
        }
        // The very lights the shader evaluated at this pixel.
        let lookup = probe.lookup(point);
        assert!(
            matches!(lookup, ProbeLookup::Cluster(_)),
            "{name}: ({x}, {y}) is in view"
        );
        assert_eq!(
            probe.light_indices(lookup).count(),
            packed.lights_evaluated_at(x, y, rel, W, H),
            "{name}: ({x}, {y}) looks up another cluster than the shader"
        );
        let reaching: Vec<_> = probe.reaching(point, n).unwrap().collect();
        for r in &reaching {
            assert!(
                !excluded.contains(&r.entity),
                "{name}: excluded light {:?} reaches ({x}, {y})",
                r.entity
            );
            assert_eq!(packed.entities[r.index], r.entity);
        }
        let irradiance = probe.irradiance(point, n).unwrap();
        let parts = probe.ambient() + reaching.iter().map(|r| r.irradiance).sum::<Vec3>();
        assert!(
            rel_err(parts, irradiance) < 1e-5,
            "{name}: reaching lights sum to {parts}, not {irradiance}"
        );
        let nd = n.as_dvec3().normalize();
        if terminator_jump(&ref_lights, rel.as_dvec3(), nd, &RefMaterial::from(&m)) > 0.0 {
            // The specular gate at N·L ≈ 0 may flip between two f32 evaluations.
            a.terminator_pixels += 1;
            continue;
        }
        let got = probe.color(point, n, &m).unwrap();
        let err = rel_err(got, gpu);
        assert!(
            err <= 1e-3,
            "{name}: ({x}, {y}) probe {got} against GPU {gpu} (rel {err:.2e})"
        );
        a.max_rel = a.max_rel.max(err);
        a.pixels += 1;
        if m == WHITE {
            let err = rel_err(irradiance, gpu);
            assert!(
                err <= 1e-3,
                "{name}: ({x}, {y}) irradiance {irradiance} against white {gpu}"
            );
            a.white_pixels += 1;
        }
    }
    println!(
        "{name}: {} px agree (max rel {:.2e}), {} white px, {} terminator px skipped",
        a.pixels, a.max_rel, a.white_pixels, a.terminator_pixels
    );
    assert!(a.pixels > 2000, "{name}: too few pixels covered");
    assert!(
        a.terminator_pixels * 100 < a.pixels,
        "{name}: too many terminator pixels"
    );
    a
}

/// A floor, a glossy sphere, a white Lambertian cube, and the camera.
fn stage(app: &mut App) {
    app.insert_resource(AmbientLight {
        color: Vec3::splat(0.03),
    });
    spawn_mesh(
        app,
        Mesh::plane(14.0, 16),
        Transform::IDENTITY,
        PhongMaterial::glossy(Vec3::splat(0.7), 0.3, 16.0),
    );
    spawn_mesh(
        app,
        Mesh::uv_sphere(1.0, 48, 24),
        Transform::from_xyz(-0.5, 1.0, 0.0),
        PhongMaterial::glossy(Vec3::new(0.9, 0.3, 0.2), 0.6, 64.0),
    );
    spawn_mesh(app, Mesh::cube(1.2), Transform::from_xyz(2.2, 0.6, 1.0), WHITE);
    set_camera(
        app,
        Camera::default(),
        Transform::from_xyz(0.0, 4.0, 9.0).looking_at(Vec3::new(0.0, 0.5, 0.0), Vec3::Y),
    );
}

#[test]
fn point_lights_match_the_gpu() {
    let ctx = require_gpu!();
    let mut a = app(&ctx, W, H);
    stage(&mut a);
    let w = a.world_mut();
    w.spawn((
        PointLight::new(Vec3::new(3.0, 2.5, 2.0)).with_range(8.0),
        Transform::from_xyz(2.0, 2.5, 2.0),
    ));
    w.spawn((
        PointLight::new(Vec3::new(0.5, 0.8, 1.5)),
        Transform::from_xyz(-3.0, 1.5, -1.0),
    ));
    w.spawn((
        PointLight::new(Vec3::splat(1.0)).with_range(2.5),
        Transform::from_xyz(0.5, 0.3, 2.5),
    ));
    let r = probe_against_gpu(&mut a, "point", &[]);
    assert!(r.white_pixels > 200);
    // The probe reads the CPU cluster lists; pixels drawn with the depth-aware
    // tile lists (built on the GPU) must match it just the same.
    a.world_mut().resource_mut::<LightingSettings>().light_lists = lantern::LightLists::DepthAware;
    let r = probe_against_gpu(&mut a, "point, depth-aware tile lists", &[]);
    assert!(r.white_pixels > 200);
}

#[test]
fn spot_lights_match_the_gpu() {
    let ctx = require_gpu!();
    let mut a = app(&ctx, W, H);
    stage(&mut a);
    let w = a.world_mut();
    w.spawn((
        SpotLight::new(Vec3::new(4.0, 3.0, 2.0))
            .with_angles(0.3, 0.5)
            .with_range(12.0),
        Transform::from_xyz(1.0, 5.0, 2.0).looking_at(Vec3::new(0.5, 0.0, 0.5), Vec3::Y),
    ));
    w.spawn((
        SpotLight::new(Vec3::new(1.0, 2.0, 4.0)).with_angles(0.25, 0.25),
        Transform::from_xyz(-3.0, 3.0, 1.0).looking_at(Vec3::new(-1.0, 0.0, 0.0), Vec3::Y),
    ));
    probe_against_gpu(&mut a, "spot", &[]);
}

#[test]
fn directional_lights_match_the_gpu() {
    let ctx = require_gpu!();
    let mut a = app(&ctx, W, H);
    stage(&mut a);
    let w = a.world_mut();
    let sun = w
        .spawn((
            DirectionalLight::new(Vec3::new(0.8, 0.7, 0.6)).with_specular(Vec3::splat(0.5)),
            Transform::IDENTITY.looking_to(Vec3::new(-0.4, -1.0, -0.3), Vec3::Y),
        ))
        .id();
    w.spawn((
        DirectionalLight::new(Vec3::new(0.1, 0.15, 0.3)),
        Transform::IDENTITY.looking_to(Vec3::new(0.5, -0.3, 0.8), Vec3::Y),
    ));
    probe_against_gpu(&mut a, "directional", &[]);
    // Directional lights have their entities in `PackedLights::entities` too.
    let probe = a.world().resource::<PackedLights>().probe();
    let reaching: Vec<Entity> = probe.reaching(Vec3::ZERO, Vec3::Y).unwrap().map(|r| r.entity).collect();
    assert!(reaching.contains(&sun), "{reaching:?}");
}

#[test]
fn mixed_showcase_matches_the_gpu_near_and_far_from_the_origin() {
    let ctx = require_gpu!();
    for offset in [Vec3::ZERO, Vec3::new(1e5, 0.0, -1e5)] {
        let mut a = app(&ctx, W, H);
        showcase(&mut a, offset);
        let white_at = Transform::from_translation(Vec3::new(3.0, 0.5, 2.5) + offset);
        spawn_mesh(&mut a, Mesh::uv_sphere(0.5, 32, 16), white_at, WHITE);
        set_camera(
            &mut a,
            Camera::default(),
            Transform::from_translation(Vec3::new(5.0, 4.0, 8.0) + offset).looking_at(offset, Vec3::Y),
        );
        let r = probe_against_gpu(&mut a, &format!("mixed, offset {offset}"), &[]);
        assert!(r.white_pixels > 100);
    }
}

#[test]
fn textured_floor_matches_the_gpu() {
    let ctx = require_gpu!();
    let mut a = app(&ctx, W, H);
    stage(&mut a);
    let mut px = Vec::new();
    for y in 0..16u32 {
        for x in 0..16u32 {
            px.extend_from_slice(if (x / 4 + y / 4) % 2 == 0 {
                &[230, 180, 40, 255]
            } else {
                &[30, 60, 200, 255]
            });
        }
    }
    let tex = Texture::new(16, 16, px, TextureSampler::default()).unwrap();
    let tex = a.world_mut().get_resource_or_insert_with(Textures::default).add(tex);
    let floor = spawn_mesh(
        &mut a,
        Mesh::plane(6.0, 4),
        Transform::from_xyz(0.0, 0.01, 3.0),
        PhongMaterial::glossy(Vec3::ONE, 0.4, 32.0),
    );
    a.world_mut().entity_mut(floor).insert(BaseColorTexture(tex));
    a.world_mut().spawn((
        PointLight::new(Vec3::splat(5.0)).with_range(10.0),
        Transform::from_xyz(0.0, 2.0, 3.0),
    ));
    probe_against_gpu(&mut a, "textured", &[]);
}

#[test]
fn lights_dropped_by_the_budget_or_invalid_are_not_counted() {
    let ctx = require_gpu!();
    let mut a = app(&ctx, W, H);
    stage(&mut a);
    a.world_mut().resource_mut::<LightingSettings>().max_lights = 2;
    let w = a.world_mut();
    // Bounds of range 4 that do not hold the camera, so the budget ranks by intensity / distance².
    let kept = [
        w.spawn((
            PointLight::new(Vec3::splat(3.0)).with_range(4.0),
            Transform::from_xyz(-2.0, 1.5, 1.0),
        ))
        .id(),
        w.spawn((
            PointLight::new(Vec3::splat(3.0)).with_range(4.0),
            Transform::from_xyz(2.0, 1.5, 1.0),
        ))
        .id(),
    ];
    // The weakest: the budget drops it, although its range covers much of the floor.
    let dropped = w
        .spawn((
            PointLight::new(Vec3::splat(0.4)).with_range(4.0),
            Transform::from_xyz(0.0, 1.0, 2.0),
        ))
        .id();
    let invalid = w
        .spawn((
            PointLight::new(Vec3::new(f32::NAN, 1.0, 1.0)).with_range(4.0),
            Transform::from_xyz(0.0, 1.0, 1.5),
        ))
        .id();
    let r = probe_against_gpu(&mut a, "budget", &[dropped, invalid]);
    let world = a.world();
    let stats = world.resource::<LightingStats>();
    assert_eq!(
        (stats.lights_dropped, stats.lights_invalid, stats.lights_kept),
        (1, 1, 2)
    );
    assert!(world.resource::<LightingErrors>().get(invalid).is_some());
    let packed = world.resource::<PackedLights>();
    let sorted = |mut v: Vec<Entity>| {
        v.sort();
        v
    };
    assert_eq!(sorted(packed.entities.clone()), sorted(kept.to_vec()));
    // Right below the dropped light (d = 1, range 4), it would add 0.4 · (1 − 4⁻⁴) to the
    // irradiance: far above the tolerance, so the agreement above shows the GPU left it out too.
    let at = Vec3::new(0.0, 0.0, 2.0);
    let probe = packed.probe();
    let reaching: Vec<Entity> = probe.reaching(at, Vec3::Y).unwrap().map(|l| l.entity).collect();
    assert_eq!(sorted(reaching), sorted(kept.to_vec()));
    let without = probe.irradiance(at, Vec3::Y).unwrap();
    let its_share = 0.4 * (1.0 - 0.25f32.powi(4));
    assert!(
        its_share > 100.0 * 1e-3 * without.max_element().max(1.0),
        "the test would not notice it"
    );
    assert!(r.pixels > 2000);
}

// ---- CPU only ----

/// A random unit vector, by rejection from the cube.
fn unit(rng: &mut Lcg) -> Vec3 {
    loop {
        let v = Vec3::new(rng.f(), rng.f(), rng.f()) * 2.0 - 1.0;
        if (0.01..=1.0).contains(&v.length_squared()) {
            return v.normalize();
        }
    }
}

/// A camera at the origin looking down −Z, a sun, and 300 ranged point and
/// spot lights in front of it; no renderer.
fn cpu_app() -> (App, Camera) {
    let mut app = App::new();
    app.add_plugins(LanternPlugin::headless(W, H).without_renderer());
    app.insert_resource(AmbientLight {
        color: Vec3::splat(0.02),
    });
    let cam = Camera::perspective(1.0, 0.1, 100.0);
    let w = app.world_mut();
    w.spawn((cam, Transform::IDENTITY));
    w.spawn((
        DirectionalLight::new(Vec3::splat(0.3)),
        Transform::IDENTITY.looking_to(Vec3::new(0.2, -1.0, -0.4), Vec3::Y),
    ));
    let mut rng = Lcg(7);
    for i in 0..300 {
        let depth = 1.0 + rng.f() * 50.0;
        let p = Vec3::new((rng.f() - 0.5) * depth * 1.6, (rng.f() - 0.5) * depth, -depth);
        let c = Vec3::new(rng.f(), rng.f(), rng.f()) * 4.0;
        let range = 1.0 + rng.f() * 6.0;
        if i % 3 == 0 {
            w.spawn((
                SpotLight::new(c).with_angles(0.3, 0.7).with_range(range),
                Transform::from_translation(p).looking_to(unit(&mut rng), Vec3::Y),
            ));
        } else {
            w.spawn((PointLight::new(c).with_range(range), Transform::from_translation(p)));
        }
    }
    app.update();
    (app, cam)
}

#[test]
fn in_view_cluster_lookup_agrees_with_every_kept_light() {
    let (app, cam) = cpu_app();
    let packed = app.world().resource::<PackedLights>();
    let probe = packed.probe();
    let kept = packed.lights.len();
    assert!(kept > 200, "{kept} kept");
    let tan_y = (cam.fov_y * 0.5).tan();
    let tan_x = tan_y * W as f32 / H as f32;
    let m = PhongMaterial::glossy(Vec3::new(0.8, 0.6, 0.4), 0.5, 24.0);
    let mut rng = Lcg(11);
    let (mut listed, mut lit) = (0, 0);
    for _ in 0..3000 {
        let depth = 0.5 + rng.f() * 60.0;
        let s = Vec2::new(rng.f() - 0.5, rng.f() - 0.5) * 1.98;
        let p = Vec3::new(s.x * tan_x * depth, s.y * tan_y * depth, -depth);
        let n = unit(&mut rng);
        let lookup = probe.lookup(p);
        assert!(matches!(lookup, ProbeLookup::Cluster(_)), "{p} is in view");
        listed += probe.light_indices(lookup).count();
        let clustered = probe.color(p, n, &m).unwrap();
        let every = probe.color_with(p, n, &m, Some(ProbeLookup::AllKept)).unwrap();
        assert!(
            rel_err(clustered, every) < 1e-5,
            "{p}: cluster {clustered}, all kept {every}"
        );
        // The probe skips lights that add exactly 0: the sum is bit-identical to the shader's loop.
        let (v, unit_n) = (-p * (1.0 / p.dot(p).sqrt()), n.normalize());
        let mut naive = m.k_a * probe.ambient();
        for i in probe.light_indices(ProbeLookup::AllKept) {
            let t = light_terms(&packed.lights[i], p, unit_n, v, &m);
            naive += t.factor * (t.diffuse + t.specular);
        }
        assert_eq!(every, naive, "{p}");
        // Which lights reach it: the same set as a brute force over every kept light.
        let reaching: Vec<usize> = probe.reaching(p, n).unwrap().map(|r| r.index).collect();
        let brute: Vec<usize> = probe
            .light_indices(ProbeLookup::AllKept)
            .filter(|&i| {
                let t = light_terms(&packed.lights[i], p, unit_n, v, &WHITE);
                t.factor > 0.0 && t.diffuse.max_element() > 0.0
            })
            .collect();
        let mut sorted = reaching.clone();
        sorted.sort();
        assert_eq!(sorted, brute, "{p}");
        lit += reaching.len();
    }
    println!("in view: {listed} lights listed over 3000 points ({kept} kept), {lit} reaching");
    assert!(
        listed < 3000 * kept / 4,
        "the cluster lists should be much shorter than the kept list"
    );
    assert!(lit > 3000, "the scene should light the points");
}

#[test]
fn points_out_of_view_use_every_kept_light_and_the_view_edge_is_seamless() {
    let (app, cam) = cpu_app();
    let packed = app.world().resource::<PackedLights>();
    let probe = packed.probe();
    for p in [
        Vec3::new(0.0, 0.0, 5.0),    // behind the camera
        Vec3::new(0.0, 0.0, -150.0), // beyond the far plane
        Vec3::new(0.0, 0.0, -0.05),  // before the near plane
        Vec3::new(-40.0, 0.0, -5.0), // left of the view
    ] {
        assert_eq!(probe.lookup(p), ProbeLookup::AllKept, "{p}");
        let all = probe.light_indices(ProbeLookup::AllKept).count();
        assert_eq!(all, packed.lights.len());
    }
    // Across the right edge of the view: just inside (a cluster), just outside (every light).
    let tan_x = (cam.fov_y * 0.5).tan() * W as f32 / H as f32;
    let m = PhongMaterial::glossy(Vec3::splat(0.7), 0.3, 8.0);
    let mut rng = Lcg(3);
    for _ in 0..500 {
        let depth = 1.0 + rng.f() * 40.0;
        let y = (rng.f() - 0.5) * depth * 0.8;
        let at = |s: f32| Vec3::new(s * tan_x * depth, y, -depth);
        let (inside, outside) = (at(1.0 - 1e-5), at(1.0 + 1e-5));
        assert!(matches!(probe.lookup(inside), ProbeLookup::Cluster(_)));
        assert_eq!(probe.lookup(outside), ProbeLookup::AllKept);
        let n = unit(&mut rng);
        let (a, b) = (
            probe.color(inside, n, &m).unwrap(),
            probe.color(outside, n, &m).unwrap(),
        );
        assert!(rel_err(a, b) < 1e-3, "{inside}: {a} inside, {b} outside");
    }
}

#[derive(Resource, Default)]
struct Seen {
    before: Vec<usize>,
    after: Vec<usize>,
}

const P: Vec3 = Vec3::new(0.0, 0.0, -5.0);

fn seen_before(probe: LightProbe, mut seen: ResMut<Seen>) {
    seen.before.push(probe.reaching(P, Vec3::Z).unwrap().count());
}

fn seen_after(probe: LightProbe, mut seen: ResMut<Seen>) {
    seen.after.push(probe.reaching(P, Vec3::Z).unwrap().count());
}

#[test]
fn a_system_before_prepare_sees_last_frame_and_after_pack_this_frame() {
    let mut app = App::new();
    app.add_plugins(LanternPlugin::headless(W, H).without_renderer())
        .init_resource::<Seen>()
        .add_systems(Update, seen_before)
        .add_systems(PostUpdate, seen_after.after(LanternSystems::Pack));
    app.world_mut().spawn((Camera::default(), Transform::IDENTITY));
    app.update();
    let light = app
        .world_mut()
        .spawn((
            PointLight::new(Vec3::ONE).with_range(3.0),
            Transform::from_xyz(0.0, 0.0, -3.0),
        ))
        .id();
    app.update();
    app.update();
    app.world_mut().despawn(light);
    app.update();
    app.update();
    let seen = app.world().resource::<Seen>();
    assert_eq!(seen.after, [0, 1, 1, 0, 0], "after Pack: this frame");
    assert_eq!(seen.before, [0, 0, 1, 1, 0], "in Update: last frame");
}

#[test]
fn without_a_camera_nothing_is_lit() {
    let mut app = App::new();
    app.add_plugins(LanternPlugin::headless(W, H).without_renderer());
    app.insert_resource(AmbientLight { color: Vec3::ONE });
    let w = app.world_mut();
    w.spawn((DirectionalLight::new(Vec3::ONE), Transform::IDENTITY));
    w.spawn((PointLight::new(Vec3::ONE), Transform::from_xyz(0.0, 1.0, 0.0)));
    app.update();
    let probe = app.world().resource::<PackedLights>().probe();
    assert!(!probe.has_camera());
    assert_eq!(probe.lookup(Vec3::ZERO), ProbeLookup::NoCamera);
    assert_eq!(probe.irradiance(Vec3::ZERO, Vec3::Y), Ok(Vec3::ZERO));
    assert_eq!(probe.light_level(Vec3::ZERO, Vec3::Y), Ok(0.0));
    assert_eq!(probe.color(Vec3::ZERO, Vec3::Y, &WHITE), Ok(Vec3::ZERO));
    assert_eq!(probe.reaching(Vec3::ZERO, Vec3::Y).unwrap().count(), 0);
    assert_eq!(probe.ambient(), Vec3::ZERO);
}

#[test]
fn budget_and_validation_on_the_cpu() {
    let mut app = App::new();
    app.add_plugins(LanternPlugin::headless(W, H).without_renderer());
    app.world_mut().resource_mut::<LightingSettings>().max_lights = 1;
    let w = app.world_mut();
    w.spawn((Camera::default(), Transform::IDENTITY));
    let strong = w
        .spawn((
            PointLight::new(Vec3::splat(4.0)).with_range(5.0),
            Transform::from_xyz(0.5, 0.0, -4.0),
        ))
        .id();
    let weak = w
        .spawn((
            PointLight::new(Vec3::splat(1.0)).with_range(5.0),
            Transform::from_xyz(-0.5, 0.0, -4.0),
        ))
        .id();
    let bad = w
        .spawn((
            PointLight::new(Vec3::splat(1.0)).with_range(f32::NAN),
            Transform::from_xyz(0.0, 0.0, -4.0),
        ))
        .id();
    app.update();
    let packed = app.world().resource::<PackedLights>();
    assert_eq!(packed.entities, [strong]);
    let probe = packed.probe();
    let p = DVec3::new(0.0, 0.0, -5.0);
    let reaching: Vec<Entity> = probe.reaching(p, Vec3::Z).unwrap().map(|r| r.entity).collect();
    assert_eq!(reaching, [strong], "not {weak} nor {bad}");
    // Only the strong light: att = window(d) / d² with d² = 0.25 + 1.
    let d2 = 1.25f32;
    let window = (1.0 - (d2 / 25.0) * (d2 / 25.0)).clamp(0.0, 1.0);
    let want = 4.0 * window / d2 * (1.0 / d2.sqrt());
    let got = probe.irradiance(p, Vec3::Z).unwrap();
    assert!(rel_err(got, Vec3::splat(want)) < 1e-5, "{got} against {want}");
}

#[test]
fn bad_queries_are_typed_errors() {
    let (app, _) = cpu_app();
    let probe = app.world().resource::<PackedLights>().probe();
    let nan = Vec3::new(f32::NAN, 0.0, -1.0);
    assert!(matches!(
        probe.irradiance(nan, Vec3::Y),
        Err(ProbeError::NonFinitePoint(_))
    ));
    assert!(matches!(
        probe.irradiance(DVec3::new(0.0, f64::INFINITY, -1.0), Vec3::Y),
        Err(ProbeError::NonFinitePoint(_))
    ));
    let p = Vec3::new(0.0, 0.0, -3.0);
    for n in [Vec3::ZERO, Vec3::splat(1e-9), nan, Vec3::new(f32::INFINITY, 0.0, 0.0)] {
        assert!(
            matches!(probe.irradiance(p, n), Err(ProbeError::InvalidNormal(_))),
            "{n}"
        );
        assert!(probe.reaching(p, n).is_err());
    }
    let bad = [
        (
            PhongMaterial {
                k_d: Vec3::new(-0.1, 0.5, 0.5),
                ..WHITE
            },
            "k_d",
        ),
        (
            PhongMaterial {
                k_a: Vec3::splat(f32::NAN),
                ..WHITE
            },
            "k_a",
        ),
        (
            PhongMaterial {
                k_s: Vec3::splat(f32::INFINITY),
                ..WHITE
            },
            "k_s",
        ),
        (
            PhongMaterial {
                shininess: 4096.0,
                ..WHITE
            },
            "shininess",
        ),
        (
            PhongMaterial {
                shininess: f32::NAN,
                ..WHITE
            },
            "shininess",
        ),
    ];
    for (m, field) in bad {
        assert_eq!(probe.color(p, Vec3::Z, &m), Err(ProbeError::InvalidMaterial(field)));
    }
    // A valid query far out of view is fine and finite.
    let far = probe.color(DVec3::new(1e6, -1e6, 1e6), Vec3::Y, &WHITE).unwrap();
    assert!(far.is_finite());
}
