//! Playing without a window: the bot plays, frames go to PNG files (every
//! Nth and the last, with the HUD composited on the CPU), a strip image
//! shows the run at a glance, and the timings of every frame are kept.

use crate::GameError;
use crate::game::{GameState, Outcome, PathLightReport};
use crate::hud::{self, HudInfo};
use crate::stats::Timings;
use bevy_app::App;
use lantern::{LanternRenderer, LightingStats};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How a headless run goes.
#[derive(Clone, Debug, PartialEq)]
pub struct HeadlessOptions {
    /// Where PNG frames go (`None`: none are written).
    pub out_dir: Option<PathBuf>,
    /// Write every Nth frame (and the last).
    pub every: u64,
    /// Give up after this many frames (a loss).
    pub max_frames: u64,
    /// Frames to keep playing after the outcome (so the last frame shows it).
    pub linger: u64,
    /// Write a strip of up to this many frames of the run (0: none).
    pub strip_frames: usize,
}

impl Default for HeadlessOptions {
    fn default() -> Self {
        Self {
            out_dir: None,
            every: 30,
            max_frames: 60 * 240,
            linger: 20,
            strip_frames: 8,
        }
    }
}

/// The most of each light count over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LightPeaks {
    /// Lights in the world.
    pub seen: usize,
    /// In view after frustum culling.
    pub visible: usize,
    /// Packed.
    pub kept: usize,
    /// Dropped by the budget.
    pub dropped: usize,
    /// Cluster-light pairs.
    pub pairs: usize,
}

/// What a headless run did.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// How it ended (`Playing` if it ran out of frames).
    pub outcome: Outcome,
    /// Frames played.
    pub frames: u64,
    /// The final game state.
    pub state: GameState,
    /// Frame timings.
    pub timings: Timings,
    /// Lantern's stats of the last frame.
    pub last_stats: LightingStats,
    /// Peaks over the run.
    pub peaks: LightPeaks,
    /// How the budget treated the path lights.
    pub path_lights: PathLightReport,
    /// PNG frames written.
    pub saved: Vec<PathBuf>,
    /// The strip image, if written.
    pub strip: Option<PathBuf>,
    /// The GPU, if one drew.
    pub adapter: Option<String>,
}

impl RunResult {
    /// Whether the bot won.
    pub fn won(&self) -> bool {
        self.outcome == Outcome::Won
    }
}

fn wait_for_gpu(app: &App) {
    if let Some(r) = app.world().get_resource::<LanternRenderer>() {
        let _ = r.renderer.context().device.poll(wgpu::PollType::wait_indefinitely());
    }
}

/// The last frame, read back, as an 8-bit sRGB image with the HUD over it.
pub fn snapshot(app: &App, frame_ms: Option<f32>) -> Result<Option<image::RgbImage>, GameError> {
    let Some(r) = app.world().get_resource::<LanternRenderer>() else {
        return Ok(None);
    };
    let frame = r.renderer.read_back()?;
    let mut img = frame.to_srgb8();
    let info = HudInfo::gather(app.world(), frame_ms);
    let quads = hud::layout(&info, img.width(), img.height());
    hud::composite(&mut img, &quads);
    Ok(Some(img))
}

fn save(img: &image::RgbImage, path: &Path) -> Result<(), GameError> {
    img.save(path)
        .map_err(|e| GameError::Io(format!("writing {}: {e}", path.display())))
}

/// Plays until the outcome is decided (plus `linger` frames) or `max_frames`.
pub fn run(app: &mut App, opts: &HeadlessOptions) -> Result<RunResult, GameError> {
    if let Some(dir) = &opts.out_dir {
        std::fs::create_dir_all(dir).map_err(|e| GameError::Io(format!("creating {}: {e}", dir.display())))?;
    }
    let adapter = app
        .world()
        .get_resource::<LanternRenderer>()
        .map(|r| r.renderer.context().describe());
    let mut timings = Timings::default();
    let mut peaks = LightPeaks::default();
    let mut saved = Vec::new();
    let mut thumbs: Vec<(u64, image::RgbImage)> = Vec::new();
    let mut frame = 0;
    loop {
        let t0 = Instant::now();
        app.update();
        wait_for_gpu(app);
        let elapsed = t0.elapsed();
        frame += 1;
        let stats = *app.world().resource::<LightingStats>();
        timings.push(stats.timings, elapsed);
        peaks = LightPeaks {
            seen: peaks.seen.max(stats.lights_seen),
            visible: peaks.visible.max(stats.lights_visible),
            kept: peaks.kept.max(stats.lights_kept),
            dropped: peaks.dropped.max(stats.lights_dropped),
            pairs: peaks.pairs.max(stats.cluster_light_pairs),
        };
        let state = *app.world().resource::<GameState>();
        let done = state.end_frame.is_some_and(|f| frame >= f + opts.linger) || frame >= opts.max_frames;
        if let Some(dir) = &opts.out_dir
            && (frame % opts.every.max(1) == 0 || done)
            && let Some(img) = snapshot(app, Some(elapsed.as_secs_f32() * 1e3))?
        {
            let path = dir.join(format!("frame-{frame:05}.png"));
            save(&img, &path)?;
            saved.push(path);
            if opts.strip_frames > 0 {
                thumbs.push((frame, thumbnail(&img)));
            }
        }
        if done {
            break;
        }
    }
    let strip = match (&opts.out_dir, thumbs.is_empty()) {
        (Some(dir), false) => {
            let path = dir.join("strip.png");
            save(&strip_image(&thumbs, opts.strip_frames), &path)?;
            Some(path)
        }
        _ => None,
    };
    let world = app.world();
    let state = *world.resource::<GameState>();
    Ok(RunResult {
        outcome: state.outcome,
        frames: frame,
        state,
        timings,
        last_stats: *world.resource::<LightingStats>(),
        peaks,
        path_lights: *world.resource::<PathLightReport>(),
        saved,
        strip,
        adapter,
    })
}

/// Width of a strip cell.
const THUMB_W: u32 = 320;

fn thumbnail(img: &image::RgbImage) -> image::RgbImage {
    let h = (img.height() * THUMB_W / img.width().max(1)).max(1);
    image::imageops::resize(img, THUMB_W, h, image::imageops::FilterType::Triangle)
}

/// Up to `count` frames of `thumbs`, evenly spaced and always with the last,
/// in rows of four with a thin dark gap.
pub fn strip_image(thumbs: &[(u64, image::RgbImage)], count: usize) -> image::RgbImage {
    let n = thumbs.len();
    let pick: Vec<usize> = if n <= count {
        (0..n).collect()
    } else {
        (0..count).map(|i| i * (n - 1) / (count - 1).max(1)).collect()
    };
    let (w, h) = (thumbs[0].1.width(), thumbs[0].1.height());
    let cols = pick.len().min(4) as u32;
    let rows = (pick.len() as u32).div_ceil(4);
    let gap = 4;
    let mut out = image::RgbImage::from_pixel(cols * (w + gap) - gap, rows * (h + gap) - gap, image::Rgb([24, 24, 28]));
    for (k, &i) in pick.iter().enumerate() {
        let (cx, cy) = (k as u32 % 4, k as u32 / 4);
        image::imageops::overlay(&mut out, &thumbs[i].1, (cx * (w + gap)) as i64, (cy * (h + gap)) as i64);
    }
    out
}
