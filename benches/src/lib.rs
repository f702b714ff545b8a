//! Scenes for Lantern's benchmarks: headless apps with many moving lights,
//! the level scenes of `light_cost` ([`level_app`]: a large static level, a few moving lights),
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
use lantern::prelude::*;
use lantern::{FrameImage, GpuContext, Renderer};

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

    /// The rest position.
    pub fn rest(&self) -> Vec3 {
        self.rest
    }

    /// The phase.
    pub fn phase(&self) -> f32 {
        self.phase
    }
}

/// Frame counter driving the motion.
#[derive(Resource, Default)]
pub struct Tick(pub f32);

/// The report binaries' answer to an argument they do not take: with
/// `--help` (or `-h`), `usage` on stdout and exit 0; otherwise the unknown
/// argument and `usage` on stderr, exit 2.
pub fn usage_exit(usage: &str, arg: &str) -> ! {
    if arg == "--help" || arg == "-h" {
        println!("usage: {usage}");
        std::process::exit(0);
    }
    eprintln!("unknown argument {arg}\nusage: {usage}");
    std::process::exit(2);
}

/// Moves every light a little every frame.
pub fn wobble(mut tick: ResMut<Tick>, mut q: Query<(&Wobble, &mut Transform)>) {
    tick.0 += 1.0 / 60.0;
    let t = tick.0;
    for (w, mut tr) in &mut q {
        let a = w.phase + t;
        tr.translation = w.rest + Vec3::new(a.sin(), (a * 1.3).cos(), (a * 0.7).sin()) * 0.05;
    }
}

/// The deterministic generator of every bench scene (also the peer-bevy comparison's).
pub use lantern_tests::rng::Lcg;

/// A point uniform by volume in a view frustum looking down −Z, between depth
/// 1 and 100 (`tan_y`: tangent of half the vertical field of view; `lateral`
/// scales the sideways extent, 1 for the whole frustum). Draws three values of `rng`.
pub fn frustum_point(rng: &mut Lcg, tan_y: f32, aspect: f32, lateral: f32) -> Vec3 {
    // Uniform by volume: depth ∝ cube root between 1 and 100.
    let u = rng.f();
    let depth = (1.0 + u * (100f32.powi(3) - 1.0)).cbrt();
    let x = (rng.f() * 2.0 - 1.0) * lateral * depth * tan_y * aspect;
    let y = (rng.f() * 2.0 - 1.0) * lateral * depth * tan_y;
    Vec3::new(x, y, -depth)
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
            Layout::Frustum => (frustum_point(&mut rng, tan_y, aspect, 1.0), 1.0),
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

/// Marks every drawable of `app` [`SingleSided`](lantern::SingleSided): the
/// benches' floor is seen from above only and their spheres are closed, so
/// no back face is ever visible (`--single-sided` in the report binaries).
pub fn make_single_sided(app: &mut App) {
    lantern_tests::insert_on_drawables(app, lantern::SingleSided);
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

/// `app`'s renderer, or the error its last frame ended with. Needs the app's renderer.
pub fn frame_renderer(app: &App) -> Result<&Renderer, String> {
    let r = app.world().resource::<LanternRenderer>();
    match &r.last_error {
        Some(e) => Err(e.to_string()),
        None => Ok(&r.renderer),
    }
}

/// Blocks until the GPU has finished everything submitted on `renderer`'s device.
pub fn wait_for_gpu(renderer: &Renderer) -> Result<(), String> {
    renderer
        .context()
        .device
        .poll(wgpu::PollType::wait_indefinitely())
        .map(drop)
        .map_err(|e| e.to_string())
}

/// The frame `app` drew last, read back; the error its last frame ended with
/// instead, if any. Needs the app's renderer.
pub fn read_frame(app: &App) -> Result<FrameImage, String> {
    frame_renderer(app)?.read_back().map_err(|e| e.to_string())
}

/// Median wall time of `frames` frames (each `app.update()` plus waiting for
/// the GPU to finish), after one warm-up frame. Needs the app's renderer.
pub fn median_frame_time(app: &mut App, frames: usize) -> std::time::Duration {
    let wait = |app: &App| wait_for_gpu(&app.world().resource::<LanternRenderer>().renderer).expect("device poll");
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

/// GPU pass times (timestamp queries) of `frames` more frames: the medians
/// of the pre-pass, the tile-list pass and the shading pass. `None` when the
/// device has no timestamp queries.
pub fn pass_times(app: &mut App, frames: usize) -> Option<lantern::render::GpuTimings> {
    let on = app
        .world_mut()
        .resource_mut::<LanternRenderer>()
        .renderer
        .set_gpu_timing(true);
    if !on {
        return None;
    }
    let mut all: Vec<lantern::render::GpuTimings> = (0..frames.max(1))
        .map(|_| {
            app.update();
            let mut r = app.world_mut().resource_mut::<LanternRenderer>();
            r.renderer.read_gpu_timings().expect("timestamps").expect("timing on")
        })
        .collect();
    let median = |f: fn(&lantern::render::GpuTimings) -> std::time::Duration,
                  all: &mut Vec<lantern::render::GpuTimings>| {
        all.sort_by_key(f);
        f(&all[all.len() / 2])
    };
    Some(lantern::render::GpuTimings {
        prepass: median(|t| t.prepass, &mut all),
        tile_lists: median(|t| t.tile_lists, &mut all),
        shading: median(|t| t.shading, &mut all),
    })
}

/// The level scenes' parameters (`light_cost` scenes 5 to 7).
#[derive(Clone, Copy, Debug)]
pub struct Level {
    /// Static lights, range 0.3 to 3, spread over a square level.
    pub static_lights: usize,
    /// Moving lights: within 50 m of the camera's path (scene 5), or this many
    /// of the static positions set wobbling (`wobble_in_place`).
    pub moving_lights: usize,
    /// Side of the square level in metres.
    pub side: f32,
    /// Camera speed in m/s (60 frames a second); 0 keeps it still.
    pub camera_speed: f32,
    /// The moving lights wobble where they are, spread over the level, instead of near the camera.
    pub wobble_in_place: bool,
    /// Light budget N.
    pub budget: usize,
    /// Whether the lights move at all.
    pub lights_move: bool,
}

impl Level {
    /// Scene 5, a static level: 100,000 static lights over 1 km × 1 km, 1,000
    /// wobbling within 50 m of the camera's path, the camera walking at 5 m/s,
    /// budget 1,024.
    pub fn static_level() -> Self {
        Level {
            static_lights: 100_000,
            moving_lights: 1_000,
            side: 1000.0,
            camera_speed: 5.0,
            wobble_in_place: false,
            budget: 1024,
            lights_move: true,
        }
    }

    /// Scene 6: scene 5 with nothing moving, the camera included.
    pub fn nothing_moves() -> Self {
        Level {
            camera_speed: 0.0,
            lights_move: false,
            ..Self::static_level()
        }
    }

    /// Scene 7: a million lights, 1% of them wobbling where they are, budget 1,024.
    pub fn a_million() -> Self {
        Level {
            static_lights: 1_000_000,
            moving_lights: 10_000,
            wobble_in_place: true,
            ..Self::static_level()
        }
    }
}

/// The camera of a level scene, 2 m above the ground, walking along −Z.
#[derive(Component)]
pub struct Walker {
    speed: f32,
}

/// Moves the walker camera `speed / 60` m along −Z per frame.
pub fn walk(mut q: Query<(&Walker, &mut Transform)>) {
    for (w, mut t) in &mut q {
        t.translation.z -= w.speed / 60.0;
    }
}

/// A headless app (no renderer, 1920×1080) with a level scene: a perspective
/// camera 2 m above the ground (fov 1 rad, far 100 m) looking along −Z.
/// With `lights_move` the moving lights get [`Wobble`] motion (5 cm around
/// their rest positions, which for scene 5 lie within 50 m of the camera's path).
pub fn level_app(level: Level, with_lantern: bool) -> App {
    let mut app = App::new();
    if with_lantern {
        app.add_plugins(LanternPlugin::headless(1920, 1080).without_renderer());
        let mut s = app.world_mut().resource_mut::<LightingSettings>();
        s.max_lights = level.budget;
    } else {
        app.add_plugins(bevy_transform::TransformPlugin);
    }
    app.init_resource::<Tick>().add_systems(Update, (wobble, walk));
    app.world_mut().spawn((
        Camera::perspective(1.0, 0.1, 100.0),
        Transform::from_xyz(0.0, 2.0, 0.0),
        Walker {
            speed: level.camera_speed,
        },
    ));
    let mut rng = Lcg(7);
    let half = level.side * 0.5;
    let every = if level.wobble_in_place && level.moving_lights > 0 {
        level.static_lights / level.moving_lights
    } else {
        usize::MAX
    };
    let world = app.world_mut();
    for i in 0..level.static_lights {
        let rest = Vec3::new(
            (rng.f() - 0.5) * 2.0 * half,
            0.2 + rng.f() * 2.8,
            (rng.f() - 0.5) * 2.0 * half,
        );
        let light = PointLight::new(Vec3::splat(0.5 + rng.f())).with_range(0.3 + rng.f() * 2.7);
        let mut e = world.spawn((light, Transform::from_translation(rest)));
        if level.lights_move && i % every == 0 {
            e.insert(Wobble { rest, phase: i as f32 });
        }
    }
    if !level.wobble_in_place {
        // Within 50 m of the camera's start and along its walk (−Z, ahead and behind).
        for i in 0..level.moving_lights {
            let rest = Vec3::new((rng.f() - 0.5) * 100.0, 0.2 + rng.f() * 2.8, (rng.f() - 0.5) * 100.0);
            let light = PointLight::new(Vec3::splat(0.5 + rng.f())).with_range(0.3 + rng.f() * 2.7);
            let mut e = world.spawn((light, Transform::from_translation(rest)));
            if level.lights_move {
                e.insert(Wobble { rest, phase: i as f32 });
            }
        }
    }
    app
}
