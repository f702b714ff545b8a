//! The soak: a long run of a busy scene that checks, every frame, that
//! nothing leaks, nothing drifts and nothing turns NaN.
//!
//! The scene is a floor with spheres under `lights` moving point lights (far
//! more than the budget, so the budget is exceeded every frame). Every frame
//! `churn` lights are despawned and as many spawned. Every `period` frames the
//! target is resized (two sizes in turn), a mesh, a texture and a material
//! are added on a new drawable, and a glTF scene is loaded from disk and
//! spawned; half a period later all of it is removed again
//! ([`Meshes`]/[`Textures`] removal and [`gltf::despawn_scene`]).
//!
//! Checked every frame: [`LightingStats`] against the ECS (lights seen =
//! light entities = valid + invalid; kept + dropped = visible; kept ≤ budget
//! plus directional lights) and no render error. Every `readback_every`
//! frames: no NaN or Inf pixel, and something lit. Recorded: the resident
//! set size (RSS) and the renderer's [`GpuMemory`] at the frame
//! [`SoakConfig::warmup`] and at the last frame, which are in the same phase
//! of the cycle, and the largest GPU memory after the warm-up.
//!
//! `cargo run --release -p lantern-benches --bin soak -- [--frames 20000]`;
//! `benches/tests/soak.rs` runs the short form (2,000 frames) in CI.

use crate::Lcg;
use bevy_app::{App, Update};
use bevy_ecs::prelude::*;
use glam::Vec3;
use lantern::gltf::{self, SpawnOptions, Spawned};
use lantern::prelude::*;
use lantern::{BaseColorTexture, GpuContext, GpuMemory, Texture, TextureHandle, TextureSampler, Textures};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// What the soak runs.
#[derive(Clone, Debug)]
pub struct SoakConfig {
    /// Frames to run.
    pub frames: u32,
    /// Target size; every other period it is 3/2 of this.
    pub width: u32,
    /// Target height.
    pub height: u32,
    /// Moving point lights alive at any time.
    pub lights: usize,
    /// Lights despawned and spawned every frame.
    pub churn: usize,
    /// Frames between resizes and scene loads (a load is removed half a period later).
    pub period: u32,
    /// The frame at which the RSS and GPU memory baseline is taken (a multiple of
    /// `2 × period`, so the last frame, if also one, is in the same phase).
    pub warmup: u32,
    /// Frames between read-backs checked for NaN pixels.
    pub readback_every: u32,
    /// The glTF scene loaded and unloaded every period.
    pub gltf: PathBuf,
    /// Where to save the last frame read back, as PNG (none by default).
    pub last_frame_png: Option<PathBuf>,
}

impl SoakConfig {
    /// The short form CI runs: 2,000 frames at 160×90.
    pub fn short() -> Self {
        Self {
            frames: 2_000,
            width: 160,
            height: 90,
            lights: 10_000,
            churn: 100,
            period: 250,
            warmup: 1_000,
            readback_every: 50,
            gltf: PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../tests/assets/spot-gallery.gltf"
            )),
            last_frame_png: None,
        }
    }

    /// The long form: 20,000 frames.
    pub fn long() -> Self {
        Self {
            frames: 20_000,
            ..Self::short()
        }
    }
}

/// What the soak measured.
#[derive(Clone, Debug, Default)]
pub struct SoakReport {
    /// Frames run.
    pub frames: u32,
    /// Wall time of the whole run.
    pub wall: Duration,
    /// Median wall time of one `App::update()`.
    pub median_update: Duration,
    /// RSS after the warm-up frame, bytes.
    pub rss_warm: u64,
    /// RSS after the last frame, bytes.
    pub rss_last: u64,
    /// Largest RSS seen at a sampled frame after the warm-up, bytes.
    pub rss_max_after_warmup: u64,
    /// The renderer's GPU memory after the warm-up frame.
    pub gpu_warm: GpuMemory,
    /// The renderer's GPU memory after the last frame.
    pub gpu_last: GpuMemory,
    /// The most GPU memory (total) held at any frame after the warm-up.
    pub gpu_max_after_warmup: u64,
    /// The most GPU memory (total) held at any frame up to the warm-up.
    pub gpu_max_warmup: u64,
    /// Lights spawned and despawned over the run (besides the first `lights`).
    pub lights_churned: u64,
    /// Frames on which the budget was exceeded (lights dropped).
    pub frames_over_budget: u32,
    /// Target resizes.
    pub resizes: u32,
    /// glTF scenes loaded and unloaded.
    pub gltf_loads: u32,
    /// Meshes and textures added and removed (each).
    pub assets_churned: u32,
    /// Frames read back and checked.
    pub readbacks: u32,
    /// NaN or Inf pixels over all read-backs.
    pub non_finite_pixels: usize,
    /// Read-backs with nothing lit.
    pub dark_readbacks: u32,
    /// Frames whose statistics disagreed with the ECS, and the first disagreement.
    pub inconsistent_frames: u32,
    /// The first disagreement or error, if any.
    pub first_problem: Option<String>,
}

impl SoakReport {
    /// RSS growth from the warm-up frame to the last, bytes (negative: it shrank).
    pub fn rss_growth(&self) -> i64 {
        self.rss_last as i64 - self.rss_warm as i64
    }

    /// Prints the figures as a table.
    pub fn print(&self, cfg: &SoakConfig) {
        let mib = |b: u64| b as f64 / (1024.0 * 1024.0);
        println!(
            "soak: {} frames at {}x{}, {} moving lights (budget {}), {} spawned and despawned per frame",
            self.frames,
            cfg.width,
            cfg.height,
            cfg.lights,
            LightingSettings::default().max_lights,
            cfg.churn
        );
        println!("| figure | value |");
        println!("|---|---|");
        println!("| wall time | {:.1} s |", self.wall.as_secs_f64());
        println!("| median update | {:.2} ms |", self.median_update.as_secs_f64() * 1e3);
        println!(
            "| RSS at frame {} / last frame | {:.1} / {:.1} MiB ({:+.2} MiB) |",
            cfg.warmup,
            mib(self.rss_warm),
            mib(self.rss_last),
            self.rss_growth() as f64 / (1024.0 * 1024.0)
        );
        println!("| RSS max after warm-up | {:.1} MiB |", mib(self.rss_max_after_warmup));
        let g = |m: &GpuMemory| {
            format!(
                "{} (meshes {}, textures {}, buffers {}, targets {})",
                m.total(),
                m.meshes,
                m.textures,
                m.buffers,
                m.targets
            )
        };
        println!("| GPU bytes at frame {} | {} |", cfg.warmup, g(&self.gpu_warm));
        println!("| GPU bytes at last frame | {} |", g(&self.gpu_last));
        println!(
            "| GPU bytes max, warm-up / after | {} / {} |",
            self.gpu_max_warmup, self.gpu_max_after_warmup
        );
        println!("| lights churned | {} |", self.lights_churned);
        println!(
            "| frames over budget | {} of {} |",
            self.frames_over_budget, self.frames
        );
        println!(
            "| resizes / glTF loads / mesh+texture churn | {} / {} / {} |",
            self.resizes, self.gltf_loads, self.assets_churned
        );
        println!(
            "| read-backs / NaN-Inf pixels / dark | {} / {} / {} |",
            self.readbacks, self.non_finite_pixels, self.dark_readbacks
        );
        println!("| inconsistent frames | {} |", self.inconsistent_frames);
        if let Some(p) = &self.first_problem {
            println!("first problem: {p}");
        }
    }
}

/// Marks the soak's moving lights.
#[derive(Component)]
struct Drift {
    rest: Vec3,
    phase: f32,
}

#[derive(Resource, Default)]
struct Clock(f32);

fn drift(mut clock: ResMut<Clock>, mut q: Query<(&Drift, &mut Transform)>) {
    clock.0 += 1.0 / 60.0;
    for (d, mut t) in &mut q {
        let a = d.phase + clock.0;
        t.translation = d.rest + Vec3::new(a.sin(), 0.3 * (a * 1.7).cos(), (a * 0.8).cos()) * 0.4;
    }
}

/// The extra things alive during the first half of a period.
struct Loaded {
    drawable: Entity,
    mesh: MeshHandle,
    texture: TextureHandle,
    scene: Spawned,
}

fn spawn_light(world: &mut World, rng: &mut Lcg) -> Entity {
    let rest = Vec3::new(rng.f() * 56.0 - 28.0, 0.3 + rng.f() * 2.0, rng.f() * 56.0 - 28.0);
    let c = Vec3::new(0.3 + rng.f(), 0.3 + rng.f(), 0.3 + rng.f()) * 0.5;
    world
        .spawn((
            PointLight::new(c).with_range(1.0 + rng.f() * 2.0),
            Transform::from_translation(rest),
            Drift {
                rest,
                phase: rng.f() * std::f32::consts::TAU,
            },
        ))
        .id()
}

fn build(ctx: &GpuContext, cfg: &SoakConfig, rng: &mut Lcg) -> (App, Vec<Entity>) {
    let mut app = App::new();
    app.insert_resource(ctx.clone())
        .add_plugins(LanternPlugin::headless(cfg.width, cfg.height))
        .init_resource::<Clock>()
        .init_resource::<Textures>()
        .add_systems(Update, drift)
        .insert_resource(AmbientLight {
            color: Vec3::splat(0.03),
        });
    let world = app.world_mut();
    let floor = world.resource_mut::<Meshes>().add(Mesh::plane(60.0, 32));
    let ball = world.resource_mut::<Meshes>().add(Mesh::uv_sphere(1.0, 16, 8));
    world.spawn((
        floor,
        Transform::IDENTITY,
        PhongMaterial::glossy(Vec3::splat(0.7), 0.2, 16.0),
    ));
    for i in 0..16 {
        let (x, z) = ((i % 4) as f32 * 12.0 - 18.0, (i / 4) as f32 * 12.0 - 18.0);
        world.spawn((
            ball,
            Transform::from_xyz(x, 1.0, z),
            PhongMaterial::glossy(Vec3::new(0.8, 0.5, 0.3), 0.5, 32.0),
        ));
    }
    world.spawn((
        DirectionalLight::new(Vec3::splat(0.05)),
        Transform::IDENTITY.looking_to(Vec3::new(-0.3, -1.0, -0.2), Vec3::Y),
    ));
    world.spawn((
        Camera::perspective(1.0, 0.1, 200.0),
        Transform::from_xyz(0.0, 18.0, 34.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    let lights = (0..cfg.lights).map(|_| spawn_light(world, rng)).collect();
    (app, lights)
}

fn load(world: &mut World, cfg: &SoakConfig, rng: &mut Lcg) -> Result<Loaded, String> {
    // Two tessellations in turn, in step with the two target sizes, so equal
    // phases of the cycle hold equal GPU memory.
    let fine = world.resource::<ViewportSize>().width != cfg.width;
    let mesh = world.resource_mut::<Meshes>().add(if fine {
        Mesh::uv_sphere(0.8, 32, 16)
    } else {
        Mesh::uv_sphere(0.8, 12, 8)
    });
    let texels: Vec<u8> = (0..32 * 32 * 4).map(|_| (rng.f() * 255.0) as u8).collect();
    let texture = Texture::new(32, 32, texels, TextureSampler::default()).map_err(|e| e.to_string())?;
    let texture = world.resource_mut::<Textures>().add(texture);
    let material = PhongMaterial::glossy(Vec3::new(rng.f(), rng.f(), rng.f()), 0.3, 8.0 + rng.f() * 64.0);
    let drawable = world
        .spawn((
            mesh,
            material,
            BaseColorTexture(texture),
            Transform::from_xyz(0.0, 3.0, 0.0),
        ))
        .id();
    let scene = gltf::load(&cfg.gltf).map_err(|e| format!("{}: {e}", cfg.gltf.display()))?;
    let options = SpawnOptions {
        ev100: None,
        camera: None,
        ..SpawnOptions::default()
    };
    let scene = gltf::spawn_scene(world, &scene, &options);
    Ok(Loaded {
        drawable,
        mesh,
        texture,
        scene,
    })
}

fn unload(world: &mut World, loaded: Loaded) {
    world.despawn(loaded.drawable);
    world.resource_mut::<Meshes>().remove(loaded.mesh);
    world.resource_mut::<Textures>().remove(loaded.texture);
    gltf::despawn_scene(world, &loaded.scene);
}

/// What the statistics must satisfy against the ECS; `Err` says what did not.
fn check_stats(world: &mut World) -> Result<(), String> {
    let entities = world.query::<&PointLight>().iter(world).count()
        + world.query::<&SpotLight>().iter(world).count()
        + world.query::<&DirectionalLight>().iter(world).count();
    let directional = world.query::<&DirectionalLight>().iter(world).count();
    let budget = world.resource::<LightingSettings>().max_lights;
    let s = world.resource::<LightingStats>();
    let mut problems = Vec::new();
    if s.lights_seen != entities {
        problems.push(format!("lights_seen {} but {entities} light entities", s.lights_seen));
    }
    if s.lights_valid + s.lights_invalid != s.lights_seen {
        problems.push(format!(
            "valid {} + invalid {} != seen {}",
            s.lights_valid, s.lights_invalid, s.lights_seen
        ));
    }
    if s.lights_kept + s.lights_dropped != s.lights_visible {
        problems.push(format!(
            "kept {} + dropped {} != visible {}",
            s.lights_kept, s.lights_dropped, s.lights_visible
        ));
    }
    if s.lights_kept > budget + directional {
        problems.push(format!("kept {} over the budget {budget}", s.lights_kept));
    }
    if let Some(e) = &world.resource::<LanternRenderer>().last_error {
        problems.push(format!("render error: {e}"));
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(problems.join("; "))
    }
}

/// Runs the soak on `ctx`. `progress` is called after every frame with its number.
pub fn run(ctx: &GpuContext, cfg: &SoakConfig, mut progress: impl FnMut(u32)) -> Result<SoakReport, String> {
    let mut rng = Lcg(0x50a6);
    let (mut app, mut lights) = build(ctx, cfg, &mut rng);
    let mut report = SoakReport::default();
    let mut loaded: Option<Loaded> = None;
    let mut updates = Vec::with_capacity(cfg.frames as usize);
    let run_start = Instant::now();
    for frame in 1..=cfg.frames {
        let world = app.world_mut();
        for _ in 0..cfg.churn.min(lights.len()) {
            let i = (rng.f() * lights.len() as f32) as usize % lights.len();
            world.despawn(lights.swap_remove(i));
            lights.push(spawn_light(world, &mut rng));
            report.lights_churned += 1;
        }
        if frame % cfg.period == 0 {
            let big = (frame / cfg.period) % 2 == 1;
            let (w, h) = if big {
                (cfg.width * 3 / 2, cfg.height * 3 / 2)
            } else {
                (cfg.width, cfg.height)
            };
            *world.resource_mut::<ViewportSize>() = ViewportSize { width: w, height: h };
            report.resizes += 1;
            loaded = Some(load(world, cfg, &mut rng)?);
            report.gltf_loads += 1;
            report.assets_churned += 1;
        } else if frame % cfg.period == cfg.period / 2
            && let Some(l) = loaded.take()
        {
            unload(world, l);
        }
        let start = Instant::now();
        app.update();
        updates.push(start.elapsed());

        let world = app.world_mut();
        if let Err(p) = check_stats(world) {
            report.inconsistent_frames += 1;
            report.first_problem.get_or_insert(format!("frame {frame}: {p}"));
        }
        if world.resource::<LightingStats>().lights_dropped > 0 {
            report.frames_over_budget += 1;
        }
        let renderer = &world.resource::<LanternRenderer>().renderer;
        if frame % cfg.readback_every == 0 {
            let image = renderer
                .read_back()
                .map_err(|e| format!("frame {frame}: read-back: {e}"))?;
            report.readbacks += 1;
            report.non_finite_pixels += image.non_finite_count();
            if !image.color.iter().any(|c| c[3] > 0.0 && c[0] + c[1] + c[2] > 0.0) {
                report.dark_readbacks += 1;
            }
            if let Some(path) = cfg
                .last_frame_png
                .as_ref()
                .filter(|_| frame + cfg.readback_every > cfg.frames)
            {
                image.save_png(path).map_err(|e| format!("{}: {e}", path.display()))?;
            }
        }
        let gpu = renderer.memory();
        if frame <= cfg.warmup {
            report.gpu_max_warmup = report.gpu_max_warmup.max(gpu.total());
        } else {
            report.gpu_max_after_warmup = report.gpu_max_after_warmup.max(gpu.total());
        }
        if frame == cfg.warmup {
            report.rss_warm = lantern_tests::rss_bytes();
            report.gpu_warm = gpu;
        }
        if frame > cfg.warmup && frame % cfg.readback_every == 0 {
            report.rss_max_after_warmup = report.rss_max_after_warmup.max(lantern_tests::rss_bytes());
        }
        if frame == cfg.frames {
            report.rss_last = lantern_tests::rss_bytes();
            report.gpu_last = gpu;
        }
        progress(frame);
    }
    report.frames = cfg.frames;
    report.wall = run_start.elapsed();
    updates.sort();
    report.median_update = updates.get(updates.len() / 2).copied().unwrap_or_default();
    Ok(report)
}
