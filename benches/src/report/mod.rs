//! The speed-against-error report: each of Lantern's approximations swept
//! from the exact configuration, one knob at a time and in pairs, on the
//! scenes of [`crate::scenes`], each point timed and compared with the exact
//! image.
//!
//! # One point
//! [`SceneBench::measure`] applies a [`Config`] to a scene's app, renders two
//! warm-up frames (pipelines compile), then times a few frames with every
//! light moving (fewer for points slower than [`SLOW_POINT`] in all): Lantern's CPU stages from [`LightingStats::timings`] and the
//! whole frame (`app.update()` plus waiting for the GPU), medians of each.
//! Then it puts the lights at one fixed pose ([`crate::scenes::pose`]),
//! swaps in a second renderer that writes AOVs, renders once, and compares
//! that frame with the exact image ([`crate::exact`]): the f64 reference at
//! the same positions and normals, with every light of the scene and no
//! cutoff. Timing is done without AOVs, so their extra targets cost nothing.
//!
//! # The exact configuration
//! [`Config::exact`]: every visible light kept, `E_min` = [`EXACT_E_MIN`]
//! (a light of infinite range reaches `sqrt(I / 1e-10)`, past everything in
//! these scenes, and what it misses there is below f32 resolution), the
//! default grid, per-pixel shading, the scene's own meshes, specialized
//! pipelines. The only error left is f32 against f64.
//!
//! # The budget oracle
//! The budget's estimator ranks lights by a bound on their peak irradiance.
//! To measure the estimator itself, each budget point is also rendered with
//! the oracle's choice: the N point and spot lights with the largest exact
//! contribution summed over the covered pixels of the exact frame (from
//! [`ExactImage::light_sums`](crate::exact::ExactImage)). Lantern is made to
//! keep exactly those by taking the other lights' components off their
//! entities for that point (restored after), with the budget at N so it
//! does not bind; the error is still against the image with every light.

mod csv;
mod markdown;
mod plan;

pub use csv::{CSV_COLUMNS, to_csv, write_csv};
pub use markdown::{RunInfo, load_average, markdown, utc_now, write_markdown};
pub use plan::plan;
use plan::specializable;

use crate::exact::{self, Errors, ExactCache};
use crate::scenes::{self, POSE_TIME, ReportScene};
use crate::{frame_renderer, read_frame, wait_for_gpu};
use bevy_app::App;
use bevy_ecs::prelude::*;
use lantern::prelude::*;
use lantern::reference::{RefLight, RefLightKind};
use lantern::render::ForcedFeatures;
use lantern::{FrameImage, GpuContext, PackedLights, Renderer};
use std::time::{Duration, Instant};

/// A point's timed frames are cut to fit about this much time (at least one frame).
pub const SLOW_POINT: Duration = Duration::from_secs(3);

/// `E_min` of the exact configuration (see the module docs).
pub const EXACT_E_MIN: f32 = 1e-10;

/// How many point and spot lights are kept.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Budget {
    /// Every visible light (the budget is the scene's light count).
    All,
    /// Lantern's estimator keeps the best `n`.
    Estimator(usize),
    /// The oracle's `n` (see the module docs).
    Oracle(usize),
}

/// One configuration of the knobs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config {
    /// `LightingSettings::min_irradiance`.
    pub e_min: f32,
    /// The light budget.
    pub budget: Budget,
    /// The cluster grid.
    pub grid: ClusterGrid,
    /// Per-pixel or per-vertex.
    pub shading: ShadingMode,
    /// Subdivision level of every mesh ([`scenes::set_tessellation`]).
    pub tessellation: u32,
    /// Pipeline features compiled in regardless of need.
    pub forced: ForcedFeatures,
}

impl Config {
    /// The exact configuration (module docs).
    pub fn exact() -> Self {
        Self {
            e_min: EXACT_E_MIN,
            budget: Budget::All,
            grid: ClusterGrid::default(),
            shading: ShadingMode::PerPixel,
            tessellation: 0,
            forced: ForcedFeatures::NONE,
        }
    }

    /// `LightingSettings::default()`, as a game gets it.
    pub fn defaults() -> Self {
        let s = LightingSettings::default();
        Self {
            e_min: s.min_irradiance,
            budget: Budget::Estimator(s.max_lights),
            grid: s.grid,
            shading: s.shading,
            ..Self::exact()
        }
    }
}

/// What one point measured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measurement {
    /// Visible point and spot lights.
    pub visible: usize,
    /// Point and spot lights kept.
    pub kept: usize,
    /// Median CPU time of Cull + Rank + Assign + Pack.
    pub cpu_lights: Duration,
    /// Median CPU time of the Render stage (uploads, draw encoding).
    pub cpu_render: Duration,
    /// Median frame: `app.update()` plus the GPU wait.
    pub frame: Duration,
    /// Fastest frame (the least disturbed by other work on the machine).
    pub frame_min: Duration,
    /// Mean lights evaluated per covered pixel (per fragment).
    pub lights_per_px: f64,
    /// Error against the exact image.
    pub errors: Errors,
}

/// One row of the report.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// The scene.
    pub scene: ReportScene,
    /// Which knob (or pair) moved: `exact`, `E_min`, `budget N`, `oracle N`,
    /// `grid`, `shading`, `pipeline`, `E_min × N`, `default`, or `repeat`
    /// (the exact configuration timed again last, which shows the timing noise).
    pub knob: &'static str,
    /// Its setting, human-readable, no commas.
    pub setting: String,
    /// The configuration.
    pub config: Config,
    /// The measurement.
    pub m: Measurement,
    /// On the scene's Pareto front of frame time against RMSE ([`mark_pareto`]).
    pub pareto: bool,
}

/// Which sweeps to run.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// `E_min` values (only on scenes with lights of infinite range; the
    /// others get the largest only, which shows it changes nothing).
    pub e_mins: Vec<f32>,
    /// Budget N = visible / d for each d.
    pub budget_divisors: Vec<usize>,
    /// Grids besides the default.
    pub grids: Vec<ClusterGrid>,
    /// Subdivision levels for per-pixel against per-vertex.
    pub tessellations: Vec<u32>,
    /// The generic pipeline and each `HAS_*` flag specialized alone.
    pub specialization: bool,
    /// `E_min` × N pairs: these `E_min`s with N = visible / 2 and / 4.
    pub pair_e_mins: Vec<f32>,
    /// Timed frames per point in all rounds together.
    pub frames: usize,
    /// Timing rounds over all points (see [`run_scene`]).
    pub rounds: usize,
}

fn grid(x: u32, y: u32, z: u32) -> ClusterGrid {
    ClusterGrid {
        x,
        y,
        z,
        ..ClusterGrid::default()
    }
}

impl Sweep {
    /// The committed report's sweep.
    pub fn full() -> Self {
        Self {
            e_mins: vec![1e-5, 1e-4, 1e-3, 1e-2, 1e-1],
            budget_divisors: vec![2, 4, 8],
            grids: vec![grid(1, 1, 1), grid(8, 4, 12), grid(16, 9, 24), grid(64, 36, 48)],
            tessellations: vec![0, 1, 2],
            specialization: true,
            pair_e_mins: vec![1e-2, 1e-1],
            frames: 9,
            rounds: 3,
        }
    }

    /// A few points of each kind, for tests and quick looks.
    pub fn tiny() -> Self {
        Self {
            e_mins: vec![1e-3, 1e-1],
            budget_divisors: vec![2],
            grids: vec![grid(1, 1, 1)],
            tessellations: vec![0],
            specialization: true,
            pair_e_mins: vec![],
            frames: 1,
            rounds: 1,
        }
    }
}

/// A light component taken off its entity for an oracle point.
enum Taken {
    Point(PointLight),
    Spot(SpotLight),
}

/// One scene's app, its AOV renderer and what is known about its exact image.
pub struct SceneBench {
    /// The scene.
    pub scene: ReportScene,
    /// Its app (renders without AOVs).
    pub app: App,
    /// The AOV renderer, swapped in for the compared frame.
    spare: Renderer,
    /// Every valid light at the pose, with its entity.
    lights: Vec<(Entity, RefLight)>,
    refs: Vec<RefLight>,
    cache: ExactCache,
    /// Point and spot lights by exact summed contribution, largest first.
    oracle: Vec<Entity>,
    frames: usize,
    /// The last compared frame.
    pub last_image: FrameImage,
}

impl SceneBench {
    /// Builds `scene` at `width × height` on `ctx`; `frames` timed frames per point.
    pub fn new(
        ctx: &GpuContext,
        scene: ReportScene,
        (width, height): (u32, u32),
        frames: usize,
    ) -> Result<Self, String> {
        let mut app = scene.build(ctx, width, height);
        if !app.world().contains_resource::<LanternRenderer>() {
            return Err("the app has no renderer".into());
        }
        let spare = Renderer::new(ctx.clone(), width, height, true).map_err(|e| e.to_string())?;
        scenes::pose(&mut app, POSE_TIME);
        app.update();
        let lights = sorted_lights(&mut app);
        let refs = lights.iter().map(|(_, l)| *l).collect();
        Ok(Self {
            scene,
            app,
            spare,
            lights,
            refs,
            cache: ExactCache::default(),
            oracle: Vec::new(),
            frames: frames.max(1),
            last_image: FrameImage::default(),
        })
    }

    fn directional_count(&self) -> usize {
        self.refs
            .iter()
            .filter(|l| matches!(l.kind, RefLightKind::Directional { .. }))
            .count()
    }

    /// The `HAS_*` flags this scene can specialize (valid after a measurement).
    pub fn specializable(&self) -> Vec<(&'static str, ForcedFeatures)> {
        specializable(&self.app)
    }

    fn swap_renderer(&mut self) {
        let mut r = self.app.world_mut().resource_mut::<LanternRenderer>();
        std::mem::swap(&mut r.renderer, &mut self.spare);
    }

    fn apply(&mut self, c: &Config) -> Vec<(Entity, Taken)> {
        let total = self.lights.len().max(1);
        {
            let mut s = self.app.world_mut().resource_mut::<LightingSettings>();
            s.min_irradiance = c.e_min;
            s.max_lights = match c.budget {
                Budget::All => total,
                Budget::Estimator(n) | Budget::Oracle(n) => n,
            };
            s.grid = c.grid;
            s.shading = c.shading;
        }
        scenes::set_tessellation(&mut self.app, c.tessellation);
        self.spare.set_forced_features(c.forced);
        let world = self.app.world_mut();
        world
            .resource_mut::<LanternRenderer>()
            .renderer
            .set_forced_features(c.forced);
        let mut taken = Vec::new();
        if let Budget::Oracle(n) = c.budget {
            for &e in self.oracle.iter().skip(n) {
                let mut entity = world.entity_mut(e);
                if let Some(l) = entity.take::<PointLight>() {
                    taken.push((e, Taken::Point(l)));
                } else if let Some(l) = entity.take::<SpotLight>() {
                    taken.push((e, Taken::Spot(l)));
                }
            }
        }
        taken
    }

    fn restore(&mut self, taken: Vec<(Entity, Taken)>) {
        let world = self.app.world_mut();
        for (e, l) in taken {
            match l {
                Taken::Point(l) => world.entity_mut(e).insert(l),
                Taken::Spot(l) => world.entity_mut(e).insert(l),
            };
        }
    }

    fn frame(&mut self) -> Result<Duration, String> {
        let start = Instant::now();
        self.app.update();
        wait_for_gpu(frame_renderer(&self.app)?)?;
        Ok(start.elapsed())
    }

    /// Measures one configuration (see the module docs).
    pub fn measure(&mut self, c: &Config) -> Result<Measurement, String> {
        self.measure_with_samples(c).map(|(m, _)| m)
    }

    /// As [`SceneBench::measure`], with the timing samples behind the medians.
    pub fn measure_with_samples(&mut self, c: &Config) -> Result<(Measurement, Timing), String> {
        if matches!(c.budget, Budget::Oracle(_)) && self.oracle.is_empty() {
            return Err("the oracle needs the exact point measured first".into());
        }
        let taken = self.apply(c);
        let result = self.measure_applied(c);
        self.restore(taken);
        result
    }

    /// Times `c` (applied): one warm-up frame (two with `settle`), then up
    /// to [`SceneBench::frames`] frames, fewer when a frame is slow.
    fn time_applied(&mut self, settle: bool) -> Result<Timing, String> {
        if settle {
            self.frame()?;
        }
        let warm = self.frame()?;
        let timed = (SLOW_POINT.as_secs_f64() / warm.as_secs_f64().max(1e-6)) as usize;
        let mut t = Timing::default();
        for _ in 0..self.frames.min(timed.max(1)) {
            t.frames.push(self.frame()?);
            let st = self.app.world().resource::<LightingStats>().timings;
            t.cpu_lights.push(st.lights());
            t.cpu_render.push(st.render);
        }
        Ok(t)
    }

    /// One more timing round of `c` (no comparison), for interleaving rounds.
    pub fn time(&mut self, c: &Config) -> Result<Timing, String> {
        let taken = self.apply(c);
        let result = self.time_applied(false);
        self.restore(taken);
        result
    }

    fn measure_applied(&mut self, c: &Config) -> Result<(Measurement, Timing), String> {
        // Two warm-up frames: pipelines compile in the first, the driver settles in the second.
        let timing = self.time_applied(true)?;
        scenes::pose(&mut self.app, POSE_TIME);
        self.swap_renderer();
        let compared = self.frame();
        let image = read_frame(&self.app);
        self.swap_renderer();
        compared?;
        let image = image?;
        if !matches!(c.budget, Budget::Oracle(_)) {
            let now = sorted_lights(&mut self.app);
            if now != self.lights {
                let diff = now.iter().zip(&self.lights).find(|(a, b)| a != b);
                return Err(format!(
                    "the lights are not at the pose of the exact image ({} against {}; first difference {diff:?})",
                    now.len(),
                    self.lights.len()
                ));
            }
        }
        let exact = self.cache.get(&self.app, &image, &self.refs);
        if self.oracle.is_empty() && *c == Config::exact() {
            self.oracle = self.oracle_order(&exact.light_sums);
        }
        let stats = *self.app.world().resource::<LightingStats>();
        let packed = self.app.world().resource::<PackedLights>();
        let dir = self.directional_count();
        let mut m = Measurement {
            visible: stats.lights_visible.saturating_sub(dir),
            kept: stats.lights_kept.saturating_sub(dir),
            lights_per_px: packed.mean_lights_per_fragment(&image).unwrap_or(0.0),
            errors: exact::errors(&image, &exact),
            ..Measurement::default()
        };
        timing.apply_to(&mut m);
        self.last_image = image;
        Ok((m, timing))
    }

    fn oracle_order(&self, sums: &[f64]) -> Vec<Entity> {
        let mut ranked: Vec<(f64, Entity)> = self
            .lights
            .iter()
            .zip(sums)
            .filter(|((_, l), _)| !matches!(l.kind, RefLightKind::Directional { .. }))
            .map(|((e, _), &s)| (s, *e))
            .collect();
        ranked.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.to_bits().cmp(&b.1.to_bits())));
        ranked.into_iter().map(|(_, e)| e).collect()
    }
}

/// The world's lights (as [`exact::world_lights`]) in entity order, which
/// unlike query order does not change when entities move between tables.
fn sorted_lights(app: &mut App) -> Vec<(Entity, RefLight)> {
    let mut lights = exact::world_lights(app);
    lights.sort_by_key(|(e, _)| e.to_bits());
    lights
}

fn median(v: &[Duration]) -> Duration {
    let mut v = v.to_vec();
    v.sort();
    v.get(v.len() / 2).copied().unwrap_or_default()
}

/// The timing samples of one point, every round together.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Timing {
    /// Whole frames: `app.update()` plus the GPU wait.
    pub frames: Vec<Duration>,
    /// Cull + Rank + Assign + Pack of each frame.
    pub cpu_lights: Vec<Duration>,
    /// The Render stage of each frame.
    pub cpu_render: Vec<Duration>,
}

impl Timing {
    /// Adds another round's samples.
    pub fn extend(&mut self, other: Timing) {
        self.frames.extend(other.frames);
        self.cpu_lights.extend(other.cpu_lights);
        self.cpu_render.extend(other.cpu_render);
    }

    /// Writes the medians into `m`.
    pub fn apply_to(&self, m: &mut Measurement) {
        m.frame = median(&self.frames);
        m.frame_min = self.frames.iter().min().copied().unwrap_or_default();
        m.cpu_lights = median(&self.cpu_lights);
        m.cpu_render = median(&self.cpu_render);
    }
}

/// Measures every point of `sweep` on `scene`: the exact point first, then
/// [`plan`]'s, each compared once and timed in [`Sweep::rounds`] rounds over
/// all points in turn (so a change in the machine's load spreads over every
/// point instead of landing on a few); a point's times are the medians of
/// every round's frames. Points slower than [`SLOW_POINT`] are timed in the
/// first round only. `progress` hears the number of steps, then each step's name.
pub fn run_scene(
    ctx: &GpuContext,
    scene: ReportScene,
    size: (u32, u32),
    sweep: &Sweep,
    mut progress: impl FnMut(Progress<'_>),
) -> Result<Vec<Point>, String> {
    let rounds = sweep.rounds.max(1);
    let mut bench = SceneBench::new(ctx, scene, size, sweep.frames.div_ceil(rounds))?;
    progress(Progress::Point("exact"));
    let exact = Config::exact();
    bench.apply(&exact);
    for _ in 0..4 {
        // Let the new scene's buffers and the driver settle before anything is timed.
        bench.frame()?;
    }
    let (m, timing) = bench.measure_with_samples(&exact)?;
    let mut planned = vec![("exact", "exact".to_string(), exact)];
    planned.extend(plan(scene, m.visible, &bench.specializable(), sweep));
    progress(Progress::Planned(planned.len() * rounds));
    let mut measured = vec![(m, timing)];
    for (knob, setting, config) in &planned[1..] {
        progress(Progress::Point(&format!("{knob} {setting}")));
        measured.push(bench.measure_with_samples(config)?);
    }
    for round in 1..rounds {
        for ((knob, setting, config), (_, timing)) in planned.iter().zip(&mut measured) {
            progress(Progress::Point(&format!(
                "timing round {} of {rounds}: {knob} {setting}",
                round + 1
            )));
            if timing.frames.iter().sum::<Duration>() < SLOW_POINT {
                timing.extend(bench.time(config)?);
            }
        }
    }
    let mut points: Vec<Point> = planned
        .into_iter()
        .zip(measured)
        .map(|((knob, setting, config), (mut m, timing))| {
            timing.apply_to(&mut m);
            Point {
                scene,
                knob,
                setting,
                config,
                m,
                pareto: false,
            }
        })
        .collect();
    mark_pareto(&mut points);
    Ok(points)
}

/// What [`run_scene`] reports while it runs.
#[derive(Clone, Copy, Debug)]
pub enum Progress<'a> {
    /// This many points in all (the exact one included).
    Planned(usize),
    /// About to measure this point.
    Point(&'a str),
}

/// Errors below this RMSE are f32 noise: they count as equal for the Pareto front and the plot.
pub const RMSE_FLOOR: f64 = 1e-6;

/// Marks the points no other point beats on both frame time and RMSE (RMSE
/// floored at [`RMSE_FLOOR`]).
pub fn mark_pareto(points: &mut [Point]) {
    let key = |p: &Point| (p.m.frame.as_secs_f64(), p.m.errors.rmse.max(RMSE_FLOOR));
    let keys: Vec<(f64, f64)> = points.iter().map(key).collect();
    for (i, p) in points.iter_mut().enumerate() {
        let (t, e) = keys[i];
        p.pareto = !keys.iter().any(|&(t2, e2)| t2 <= t && e2 <= e && (t2 < t || e2 < e));
    }
}
