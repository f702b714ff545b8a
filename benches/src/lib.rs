//! Scenes for Lantern's benchmarks: headless apps with many moving lights,
//! and the speed-against-error report ([`report`]) with its scenes
//! ([`scenes`]), its exact images ([`exact`]) and its plot ([`plot`]); the
//! hard-case gallery ([`gallery`]) renders the scenes of
//! `lantern_tests::hard_cases` against the same exact images; the soak
//! ([`soak`]) runs a busy scene for thousands of frames.

pub mod exact;
pub mod gallery;
pub mod plot;
pub mod report;
pub mod scenes;
pub mod soak;

use bevy_app::{App, Update};
use bevy_ecs::prelude::*;
use glam::Vec3;
use lantern::GpuContext;
use lantern::prelude::*;

/// Where the lights are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// (a) Uniform by volume in the view frustum between depth 1 and 100, range 1.0.
    Frustum,
    /// (b) Bevy's many_lights stress layout: on a sphere of radius 50 around the camera, range 0.3.
    ManyLights,
}

/// A light's rest position and a phase, so every light moves every frame.
#[derive(Component)]
pub struct Wobble {
    rest: Vec3,
    phase: f32,
}

impl Wobble {
    /// A light resting at `rest` (its local translation), moving with phase `phase`.
    pub fn new(rest: Vec3, phase: f32) -> Self {
        Self { rest, phase }
    }
}

/// Frame counter driving the motion.
#[derive(Resource, Default)]
pub struct Tick(pub f32);

/// Moves every light a little every frame.
pub fn wobble(mut tick: ResMut<Tick>, mut q: Query<(&Wobble, &mut Transform)>) {
    tick.0 += 1.0 / 60.0;
    let t = tick.0;
    for (w, mut tr) in &mut q {
        let a = w.phase + t;
        tr.translation = w.rest + Vec3::new(a.sin(), (a * 1.3).cos(), (a * 0.7).sin()) * 0.05;
    }
}

/// A small deterministic generator for scene layouts.
pub(crate) struct Lcg(pub(crate) u64);
impl Lcg {
    /// Uniform in `[0, 1)`.
    pub(crate) fn f(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// A headless app (no renderer) at 1920×1080 with `count` moving point lights.
/// The budget is set to `count` so every visible light is kept.
pub fn app(layout: Layout, count: usize, grid: ClusterGrid) -> App {
    let mut app = App::new();
    app.add_plugins(LanternPlugin::headless(1920, 1080).without_renderer())
        .init_resource::<Tick>()
        .add_systems(Update, wobble);
    {
        let mut s = app.world_mut().resource_mut::<LightingSettings>();
        s.max_lights = count;
        s.grid = grid;
    }
    let cam = Camera::perspective(std::f32::consts::FRAC_PI_4, 0.1, 1000.0);
    app.world_mut().spawn((cam, Transform::IDENTITY));
    let mut rng = Lcg(42);
    let aspect = 1920.0 / 1080.0;
    let tan_y = (cam.fov_y * 0.5).tan();
    for i in 0..count {
        let (rest, range) = match layout {
            Layout::Frustum => {
                // Uniform by volume: depth ∝ cube root between 1 and 100.
                let u = rng.f();
                let depth = (1.0 + u * (100f32.powi(3) - 1.0)).cbrt();
                let x = (rng.f() * 2.0 - 1.0) * depth * tan_y * aspect;
                let y = (rng.f() * 2.0 - 1.0) * depth * tan_y;
                (Vec3::new(x, y, -depth), 1.0)
            }
            Layout::ManyLights => {
                // Golden-angle spiral on the sphere, as Bevy's many_lights example does.
                let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
                let y = 1.0 - 2.0 * (i as f32 + 0.5) / count as f32;
                let r = (1.0 - y * y).sqrt();
                let theta = golden * i as f32;
                (Vec3::new(r * theta.cos(), y, r * theta.sin()) * 50.0, 0.3)
            }
        };
        app.world_mut().spawn((
            PointLight::new(Vec3::splat(1.0)).with_range(range),
            Transform::from_translation(rest),
            Wobble {
                rest,
                phase: i as f32 * 0.618,
            },
        ));
    }
    app
}

/// A 60 × 60 floor with 25 spheres and `lights` point lights scattered just
/// above it, seen from above at `width × height`. Each light's range is 1.2×
/// the spacing between lights, or `range` when given (`Some(None)` = infinite).
pub fn floor_scene(
    ctx: &GpuContext,
    width: u32,
    height: u32,
    lights: usize,
    grid: ClusterGrid,
    aov: bool,
    range: Option<Option<f32>>,
) -> App {
    floor_scene_tessellated(ctx, width, height, lights, grid, aov, range, Tessellation::default())
}

/// How finely [`floor_scene_tessellated`] builds its meshes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tessellation {
    /// Quads along each side of the floor.
    pub floor: u32,
    /// Sectors around each sphere (stacks are half as many).
    pub sphere: u32,
}

impl Default for Tessellation {
    /// [`floor_scene`]'s own: a 64 × 64 floor and 32-sector spheres.
    fn default() -> Self {
        Self { floor: 64, sphere: 32 }
    }
}

/// [`floor_scene`] with its meshes tessellated as `tess` says (for the
/// per-vertex measurements, which depend on the vertex count).
#[allow(clippy::too_many_arguments)]
pub fn floor_scene_tessellated(
    ctx: &GpuContext,
    width: u32,
    height: u32,
    lights: usize,
    grid: ClusterGrid,
    aov: bool,
    range: Option<Option<f32>>,
    tess: Tessellation,
) -> App {
    let mut app = App::new();
    app.insert_resource(ctx.clone());
    let plugin = LanternPlugin::headless(width, height);
    app.add_plugins(if aov { plugin.with_aov() } else { plugin });
    {
        let mut s = app.world_mut().resource_mut::<LightingSettings>();
        s.grid = grid;
        s.max_lights = lights;
    }
    app.insert_resource(AmbientLight {
        color: Vec3::splat(0.02),
    });
    let world = app.world_mut();
    let floor = world.resource_mut::<Meshes>().add(Mesh::plane(60.0, tess.floor));
    let ball = world
        .resource_mut::<Meshes>()
        .add(Mesh::uv_sphere(1.0, tess.sphere, tess.sphere / 2));
    world.spawn((
        floor,
        Transform::IDENTITY,
        PhongMaterial::glossy(Vec3::splat(0.7), 0.2, 16.0),
    ));
    for i in 0..25 {
        let (x, z) = ((i % 5) as f32 * 10.0 - 20.0, (i / 5) as f32 * 10.0 - 20.0);
        world.spawn((
            ball,
            Transform::from_xyz(x, 1.0, z),
            PhongMaterial::glossy(Vec3::new(0.8, 0.5, 0.3), 0.5, 64.0),
        ));
    }
    // Lights scattered over the floor; range grows as they get sparser.
    let side = (lights as f32).sqrt().ceil() as usize;
    let spacing = 56.0 / side as f32;
    for i in 0..lights {
        let (gx, gz) = ((i % side) as f32, (i / side) as f32);
        let jitter = ((i * 2654435761) % 1000) as f32 / 1000.0 - 0.5;
        let p = Vec3::new(
            -28.0 + (gx + 0.5 + jitter * 0.5) * spacing,
            0.4 + jitter.abs(),
            -28.0 + (gz + 0.5) * spacing,
        );
        let c = Vec3::new(0.5 + (i % 3) as f32 * 0.5, 0.5 + (i % 5) as f32 * 0.25, 0.8);
        let light = PointLight {
            range: range.unwrap_or(Some(spacing * 1.2)),
            ..PointLight::new(c)
        };
        world.spawn((light, Transform::from_translation(p)));
    }
    world.spawn((
        Camera::perspective(1.0, 0.1, 200.0),
        Transform::from_xyz(0.0, 18.0, 34.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    app
}

/// Median wall time of `frames` frames (each `app.update()` plus waiting for
/// the GPU to finish), after one warm-up frame. Needs the app's renderer.
pub fn median_frame_time(app: &mut App, frames: usize) -> std::time::Duration {
    let wait = |app: &App| {
        let ctx = app.world().resource::<LanternRenderer>().renderer.context().clone();
        ctx.device
            .poll(wgpu::PollType::wait_indefinitely())
            .expect("device poll");
    };
    app.update();
    wait(app);
    let mut times: Vec<_> = (0..frames.max(1))
        .map(|_| {
            let start = std::time::Instant::now();
            app.update();
            wait(app);
            start.elapsed()
        })
        .collect();
    times.sort();
    times[times.len() / 2]
}
