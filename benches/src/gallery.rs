//! The hard-case gallery: every scene of [`lantern_tests::hard_cases`]
//! rendered on the GPU with AOVs, compared pixel by pixel with the exact
//! image ([`crate::exact`]), and written as the image, a false-colour map of
//! the error, and one row of `docs/hard-cases.md`.
//!
//! # The error map
//! Each covered pixel shows `|err| / max(1, |ref|)` (its worst channel) on a
//! log scale from [`MAP_LOW`] (black) to the case's tolerance (pale yellow),
//! in FLIP's magma colours; the bar under the map runs over that range with
//! a tick at every decade. Over the tolerance is cyan, a NaN/Inf pixel
//! green, background grey. A pixel on a specular terminator (where the gate
//! `spec = 0 if N·L ≤ 0` may flip between f32 and f64) is held to the size
//! of that jump instead, and drawn in blue, brighter the closer it comes to
//! that bound.

use crate::exact::{self, Errors, PixelError};
use lantern::{FrameImage, GpuContext};
use lantern_tests::hard_cases::{CASES, HardCase};
use std::fmt::Write as _;
use std::path::Path;

/// The contract's target (`docs/LIGHTING.md`): max abs error ≤ 1e-3 · max(1, |ref|).
pub const TOLERANCE: f64 = 1e-3;
/// The bottom of the error maps' scale.
pub const MAP_LOW: f64 = 1e-8;

/// One case's outcome.
#[derive(Clone, Debug)]
pub struct CaseResult {
    /// The case.
    pub case: HardCase,
    /// Its error against the exact image.
    pub errors: Errors,
    /// NaN/Inf pixels anywhere in the frame, background included.
    pub non_finite_frame: usize,
    /// The tolerance it was held to.
    pub tolerance: f64,
}

impl CaseResult {
    /// Within tolerance, something drawn, no NaN/Inf, no terminator pixel over its bound.
    pub fn passed(&self) -> bool {
        let e = &self.errors;
        e.pixels + e.terminator_pixels > 0
            && e.non_finite == 0
            && self.non_finite_frame == 0
            && e.terminator_violations == 0
            && e.max_rel <= self.tolerance
    }
}

/// Renders one case at `width × height` and compares it; with `dir`, writes
/// `dir/<name>.png` and `dir/<name>-error.png`.
pub fn run_case(
    ctx: &GpuContext,
    case: &HardCase,
    (width, height): (u32, u32),
    tolerance: f64,
    dir: Option<&Path>,
) -> Result<CaseResult, String> {
    let mut app = lantern_tests::app(ctx, width, height);
    (case.build)(&mut app);
    app.update();
    let renderer = crate::frame_renderer(&app).map_err(|e| format!("{}: {e}", case.name))?;
    let image = renderer.read_back().map_err(|e| e.to_string())?;
    let lights: Vec<_> = exact::world_lights(&mut app).into_iter().map(|(_, l)| l).collect();
    let exact = exact::exact_image(&app, &image, &lights);
    let errors = exact::errors(&image, &exact);
    if let Some(dir) = dir {
        std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
        image
            .save_png(dir.join(format!("{}.png", case.name)))
            .map_err(|e| e.to_string())?;
        error_map(&image, &exact::pixel_errors(&image, &exact), tolerance)
            .save(dir.join(format!("{}-error.png", case.name)))
            .map_err(|e| e.to_string())?;
    }
    Ok(CaseResult {
        case: *case,
        errors,
        non_finite_frame: image.non_finite_count(),
        tolerance,
    })
}

/// Every case of [`CASES`] (or only those named in `only`).
pub fn run_all(
    ctx: &GpuContext,
    size: (u32, u32),
    tolerance: f64,
    dir: Option<&Path>,
    only: &[String],
) -> Result<Vec<CaseResult>, String> {
    CASES
        .iter()
        .filter(|c| only.is_empty() || only.iter().any(|o| o == c.name))
        .map(|c| run_case(ctx, c, size, tolerance, dir))
        .collect()
}

fn magma() -> Vec<[u8; 3]> {
    nv_flip::magma_lut()
        .to_vec()
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect()
}

/// Position of `rel` on the map's scale, 0 at [`MAP_LOW`] (or below), 1 at `tolerance`.
fn scale(rel: f64, tolerance: f64) -> f64 {
    if rel <= MAP_LOW {
        return 0.0;
    }
    ((rel / MAP_LOW).log10() / (tolerance / MAP_LOW).log10()).clamp(0.0, 1.0)
}

/// The false-colour map (module docs), with its scale bar below.
pub fn error_map(image: &FrameImage, errors: &[Option<PixelError>], tolerance: f64) -> image::RgbImage {
    let lut = magma();
    let (w, h) = (image.width, image.height);
    let bar = (h / 12).max(6);
    let mut out = image::RgbImage::new(w, h + bar);
    let tolerance = tolerance.max(MAP_LOW * 10.0);
    let pick = |t: f64| lut[((t * (lut.len() - 1) as f64).round() as usize).min(lut.len() - 1)];
    for (i, e) in errors.iter().enumerate() {
        let rgb = match *e {
            None => [48, 48, 48],
            Some(PixelError::NonFinite) => [0, 255, 0],
            Some(PixelError::Terminator(v)) => {
                let t = v.min(1.0);
                [
                    (30.0 + 90.0 * t) as u8,
                    (60.0 + 120.0 * t) as u8,
                    (150.0 + 105.0 * t) as u8,
                ]
            }
            Some(PixelError::Relative(v)) if v > tolerance => [0, 255, 255],
            Some(PixelError::Relative(v)) => pick(scale(v, tolerance)),
        };
        out.put_pixel(i as u32 % w, i as u32 / w, image::Rgb(rgb));
    }
    let decades = (tolerance / MAP_LOW).log10();
    for x in 0..w {
        let t = x as f64 / (w - 1).max(1) as f64;
        let tick = (0..=decades.round() as i32).any(|k| ((k as f64 / decades) * (w - 1) as f64).round() as u32 == x);
        for y in h..h + bar {
            let rgb = if tick && y >= h + bar / 2 {
                [255, 255, 255]
            } else {
                pick(t)
            };
            out.put_pixel(x, y, image::Rgb(rgb));
        }
    }
    out
}

/// `docs/hard-cases.md`: how to read the maps, then one row per case.
pub fn markdown(results: &[CaseResult], command: &str, adapter: &str, size: (u32, u32)) -> String {
    let mut out = String::new();
    out.push_str("# Hard cases\n\n");
    let _ = writeln!(
        out,
        "Generated by `{command}` on {} UTC, adapter {adapter}, {}×{} pixels. One scene per hard case of \
         [LIGHTING.md](LIGHTING.md), the same scenes the GPU tests assert on (`lantern_tests::hard_cases`, used \
         by `tests/tests/gpu_reference.rs`). Every covered pixel is compared with the f64 reference \
         (`lantern::reference`) at the position and normal the GPU shaded, with every light. The binary exits \
         non-zero if any case is over its tolerance or has a NaN/Inf pixel; \
         `cargo test -p lantern-benches --test hard_cases` runs it on small images.\n",
        crate::report::utc_now(),
        size.0,
        size.1
    );
    let _ = writeln!(
        out,
        "**Error maps.** Each pixel shows its relative error `|err| / max(1, |ref|)` (worst channel) on a log \
         scale from {MAP_LOW:.0e} (black) through purple and orange to the tolerance (pale yellow); the bar under \
         each map spans that range with a white tick at every decade ({MAP_LOW:.0e}, 1e-7, …, tolerance). Cyan: \
         over the tolerance. Green: NaN/Inf. Blue: a pixel on a specular terminator (|N·L| < 1e-5), where the \
         gate `spec = 0 if N·L ≤ 0` may flip between f32 and f64; it is held to the size of that jump instead of \
         the tolerance (brighter blue is closer to that bound) and counted apart, with the worst pixel's error as a \
         fraction of its bound (over 1 fails). Grey: background. The images are the HDR colour clamped to [0, 1] and sRGB-encoded, \
         so the floor under the 1e6 light is white. The max rel error and the other px are over the \
         pixels off the terminator.\n"
    );
    out.push_str(
        "| case | what | image | error map | max rel error | tolerance | NaN/Inf | terminator px: count, worst / \
         bound | other px | result |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in results {
        let e = &r.errors;
        let _ = writeln!(
            out,
            "| `{n}` | {what} | ![{n}](hard-cases/{n}.png) | ![{n} error](hard-cases/{n}-error.png) | {:.2e} | \
             {:.0e} | {} | {}, {:.1e} | {} | {} |",
            e.max_rel,
            r.tolerance,
            e.non_finite.max(r.non_finite_frame),
            e.terminator_pixels,
            e.terminator_worst,
            e.pixels,
            if r.passed() { "pass" } else { "**FAIL**" },
            n = r.case.name,
            what = r.case.what,
        );
    }
    out
}
