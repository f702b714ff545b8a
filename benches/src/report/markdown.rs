//! `docs/speed-vs-error.md`: the header (command, date, machine, adapter),
//! one table per scene with a reading written from its numbers, and the
//! defaults the numbers support. Every sentence with a number is generated,
//! so a rerun rewrites the whole page consistently.

use super::{Budget, Point};
use crate::scenes::ReportScene;
use lantern::LightingSettings;
use std::fmt::Write as _;

/// What the page says about the run itself.
#[derive(Clone, Debug)]
pub struct RunInfo {
    /// The command that produced it.
    pub command: String,
    /// The machine, in words.
    pub machine: String,
    /// `GpuContext::describe()`.
    pub adapter: String,
    /// Render size.
    pub size: (u32, u32),
    /// Timed frames per point.
    pub frames: usize,
    /// Timing rounds over all points.
    pub rounds: usize,
    /// Wall time of the whole run, seconds.
    pub wall_s: f64,
    /// The machine's load averages (1, 5, 15 min) at the start and at the end, as `/proc/loadavg` says.
    pub load: (String, String),
}

/// The first three fields of `/proc/loadavg`, or `"unknown"`.
pub fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|| "unknown".into())
}

/// One 8-bit step of a display: the error the defaults must stay under.
pub const LDR_STEP: f64 = 1.0 / 255.0;

fn ms(p: &Point) -> f64 {
    p.m.frame.as_secs_f64() * 1e3
}

fn sci(v: f64) -> String {
    if v == 0.0 { "0".into() } else { format!("{v:.1e}") }
}

/// The UTC date and time now, `YYYY-MM-DD HH:MM`.
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86400), secs.rem_euclid(86400));
    // Civil from days (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + (m <= 2) as i64;
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02}", rem / 3600, rem % 3600 / 60)
}

fn table(out: &mut String, points: &[&Point]) {
    out.push_str(
        "| knob | setting | kept / visible | lights/px | CPU lights µs | CPU render µs | frame ms | max abs | RMSE | \
         PSNR dB | FLIP mean | FLIP p99 | NaN | front |\n",
    );
    out.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for p in points {
        let (m, e) = (&p.m, &p.m.errors);
        let _ = writeln!(
            out,
            "| {} | {} | {} / {} | {:.1} | {:.0} | {:.0} | {:.1} | {} | {} | {:.1} | {} | {} | {} | {} |",
            p.knob,
            p.setting,
            m.kept,
            m.visible,
            m.lights_per_px,
            m.cpu_lights.as_secs_f64() * 1e6,
            m.cpu_render.as_secs_f64() * 1e6,
            ms(p),
            sci(e.max_abs),
            sci(e.rmse),
            e.psnr,
            sci(e.flip_mean),
            sci(e.flip_p99),
            e.non_finite,
            if p.pareto { "●" } else { "" },
        );
    }
}

fn find<'a>(points: &[&'a Point], knob: &str) -> Vec<&'a Point> {
    points.iter().copied().filter(|p| p.knob == knob).collect()
}

fn pct(a: f64, b: f64) -> String {
    format!("{:+.0}%", (a / b - 1.0) * 100.0)
}

/// The reading of one scene's table.
fn reading(out: &mut String, scene: ReportScene, points: &[&Point]) {
    let Some(exact) = points.iter().find(|p| p.knob == "exact") else {
        return;
    };
    let _ = writeln!(
        out,
        "- **Exact**: {:.1} ms a frame, {:.1} lights per pixel; f32 against f64 leaves max {} (relative to \
         max(1, |ref|): {}, the contract allows 1e-3) and RMSE {}.",
        ms(exact),
        exact.m.lights_per_px,
        sci(exact.m.errors.max_abs),
        sci(exact.m.errors.max_rel),
        sci(exact.m.errors.rmse)
    );
    if let Some(again) = points.iter().find(|p| p.knob == "repeat") {
        let _ = writeln!(
            out,
            "- **Timing noise**: the exact configuration timed again after every other point takes {:.1} ms \
             against {:.1} ms ({}): differences in this table smaller than that are not effects.",
            ms(again),
            ms(exact),
            pct(ms(again), ms(exact))
        );
    }
    reading_e_min_and_budget(out, scene, points, exact);
    reading_exact_knobs(out, points, exact);
    reading_rest(out, points, exact);
}

/// E_min and the budget against the oracle.
fn reading_e_min_and_budget(out: &mut String, scene: ReportScene, points: &[&Point], exact: &Point) {
    let e_mins = find(points, "E_min");
    if !scene.has_unranged_lights() {
        if let Some(p) = e_mins.first() {
            let _ = writeln!(
                out,
                "- **E_min** acts only on lights of infinite range, and this scene has none: at {} the RMSE is {} \
                 (exact {}) and the frame {:.1} ms.",
                p.setting,
                sci(p.m.errors.rmse),
                sci(exact.m.errors.rmse),
                ms(p)
            );
        }
    } else if let (Some(lo), Some(hi)) = (e_mins.first(), e_mins.last()) {
        let _ = writeln!(
            out,
            "- **E_min** from {} to {}: frame {:.1} → {:.1} ms ({} against exact), lights per pixel {:.1} → {:.1}, \
             max error {} → {}, mean FLIP {} → {}.",
            lo.setting,
            hi.setting,
            ms(lo),
            ms(hi),
            pct(ms(hi), ms(exact)),
            lo.m.lights_per_px,
            hi.m.lights_per_px,
            sci(lo.m.errors.max_abs),
            sci(hi.m.errors.max_abs),
            sci(lo.m.errors.flip_mean),
            sci(hi.m.errors.flip_mean)
        );
    }
    for (est, ora) in find(points, "budget N").iter().zip(find(points, "oracle N")) {
        let _ = writeln!(
            out,
            "- **Budget {}**: the estimator's choice gives RMSE {} (max {}), the oracle's {} (max {}); frame {:.1} \
             against {:.1} ms.",
            est.setting,
            sci(est.m.errors.rmse),
            sci(est.m.errors.max_abs),
            sci(ora.m.errors.rmse),
            sci(ora.m.errors.max_abs),
            ms(est),
            ms(ora)
        );
    }
}

/// The knobs that keep the image exact: grid and specialization; and per-vertex shading.
fn reading_exact_knobs(out: &mut String, points: &[&Point], exact: &Point) {
    let mut grids = find(points, "grid");
    grids.push(exact);
    if let Some(best) = grids.iter().min_by(|a, b| ms(a).total_cmp(&ms(b))) {
        let brute = grids.iter().find(|p| p.setting == "1x1x1");
        let _ = write!(
            out,
            "- **Grid**: fastest {} at {:.1} ms ({:.1} lights per pixel; the default 32x18x48 takes {:.1} ms)",
            if best.knob == "exact" {
                "32x18x48"
            } else {
                &best.setting
            },
            ms(best),
            best.m.lights_per_px,
            ms(exact)
        );
        match brute {
            Some(b) => {
                let _ = writeln!(
                    out,
                    "; brute force 1x1x1 {:.1} ms. Every grid is exact (RMSE ≤ {}).",
                    ms(b),
                    { sci(grids.iter().map(|p| p.m.errors.rmse).fold(0.0, f64::max)) }
                );
            }
            None => out.push_str(".\n"),
        }
    }
    let shading = find(points, "shading");
    let vertex: Vec<String> = shading
        .iter()
        .filter(|p| p.setting.starts_with("per-vertex"))
        .map(|p| format!("{} {:.1} ms, RMSE {}", p.setting, ms(p), sci(p.m.errors.rmse)))
        .collect();
    if !vertex.is_empty() {
        let _ = writeln!(
            out,
            "- **Per-vertex** (L = subdivision level, each ×4 triangles): {}; per-pixel L0 {:.1} ms.",
            vertex.join("; "),
            ms(exact)
        );
    }
    let pipes = find(points, "pipeline");
    if let Some(generic) = pipes.first() {
        let flags: Vec<String> = pipes[1..]
            .iter()
            .map(|p| {
                let name = p
                    .setting
                    .trim_start_matches("generic but ")
                    .trim_end_matches(" specialized");
                format!("{name} {}", pct(ms(p), ms(generic)))
            })
            .collect();
        let _ = writeln!(
            out,
            "- **Specialization**: the generic pipeline takes {:.1} ms, the specialized {:.1} ms ({}); each flag \
             specialized alone from the generic: {}. All at exact error (RMSE ≤ {}).",
            ms(generic),
            ms(exact),
            pct(ms(exact), ms(generic)),
            if flags.is_empty() {
                "none can be".into()
            } else {
                flags.join(", ")
            },
            sci(pipes
                .iter()
                .map(|p| p.m.errors.rmse)
                .fold(exact.m.errors.rmse, f64::max))
        );
    }
}

/// The pairs, the defaults and the Pareto front.
fn reading_rest(out: &mut String, points: &[&Point], exact: &Point) {
    let pairs: Vec<String> = find(points, "E_min × N")
        .iter()
        .map(|p| format!("{} {:.1} ms, RMSE {}", p.setting, ms(p), sci(p.m.errors.rmse)))
        .collect();
    if !pairs.is_empty() {
        let _ = writeln!(out, "- **E_min × N**: {}.", pairs.join("; "));
    }
    if let Some(d) = points.iter().find(|p| p.knob == "default") {
        let _ = writeln!(
            out,
            "- **Defaults** (`LightingSettings::default()`): {:.1} ms ({} against exact), {:.1} lights per pixel, \
             CPU light stages {:.2} ms (exact {:.2} ms), max error {}, RMSE {}, mean FLIP {}.",
            ms(d),
            pct(ms(d), ms(exact)),
            d.m.lights_per_px,
            d.m.cpu_lights.as_secs_f64() * 1e3,
            exact.m.cpu_lights.as_secs_f64() * 1e3,
            sci(d.m.errors.max_abs),
            sci(d.m.errors.rmse),
            sci(d.m.errors.flip_mean)
        );
    }
    let front: Vec<String> = points
        .iter()
        .filter(|p| p.pareto)
        .map(|p| format!("{} {}", p.knob, p.setting))
        .collect();
    let _ = writeln!(out, "- **Pareto front** (●): {}.", front.join("; "));
}

/// The defaults section: what each swept knob's numbers say about `LightingSettings::default()`.
fn defaults(out: &mut String, points: &[Point]) {
    out.push_str("## The defaults these numbers support\n\n");
    default_e_min(out, points);
    default_grid(out, points);
    default_others(out, points);
}

/// `min_irradiance`: the largest swept value that stays within one 8-bit step.
fn default_e_min(out: &mut String, points: &[Point]) {
    let d = LightingSettings::default();
    // E_min: the largest swept value whose max error stays under one 8-bit step on every scene it acts on.
    let e_scenes: Vec<ReportScene> = ReportScene::ALL
        .into_iter()
        .filter(|s| s.has_unranged_lights() && points.iter().any(|p| p.scene == *s && p.knob == "E_min"))
        .collect();
    let mut e_values: Vec<f32> = points
        .iter()
        .filter(|p| p.knob == "E_min")
        .map(|p| p.config.e_min)
        .collect();
    e_values.sort_by(f32::total_cmp);
    e_values.dedup();
    let worst = |e: f32| {
        points
            .iter()
            .filter(|p| p.knob == "E_min" && p.config.e_min == e && e_scenes.contains(&p.scene))
            .map(|p| p.m.errors.max_rel)
            .fold(0.0, f64::max)
    };
    let ok: Vec<f32> = e_values.iter().copied().filter(|&e| worst(e) <= LDR_STEP).collect();
    let savings = |e: f32| -> Vec<String> {
        e_scenes
            .iter()
            .filter_map(|&s| {
                let at = |v: f32| {
                    points
                        .iter()
                        .find(|p| p.scene == s && p.knob == "E_min" && p.config.e_min == v)
                };
                let (p, q) = (at(e)?, at(d.min_irradiance)?);
                Some(format!(
                    "{} frame {:.1} against {:.1} ms, CPU light stages {:.2} against {:.2} ms",
                    s.name(),
                    ms(p),
                    ms(q),
                    p.m.cpu_lights.as_secs_f64() * 1e3,
                    q.m.cpu_lights.as_secs_f64() * 1e3
                ))
            })
            .collect()
    };
    let per_value: Vec<String> = e_values
        .iter()
        .map(|&e| format!("{e:.0e}: {}", sci(worst(e))))
        .collect();
    let _ = writeln!(
        out,
        "- **`min_irradiance` (E_min), default {:.0e}.** Worst relative error `|err| / max(1, |ref|)` over the \
         scenes with lights of infinite range, by E_min: {}. The largest E_min that keeps every such scene within \
         one 8-bit step (1/255 = 3.9e-3; relative above 1, where the display clips) is {}.{}",
        d.min_irradiance,
        per_value.join(", "),
        ok.last().map_or("none of those swept".into(), |e| format!("{e:.0e}")),
        match ok.last() {
            Some(&e) if e > d.min_irradiance => format!(
                " That is larger than the default: these scenes support raising it to {e:.0e} ({}).",
                savings(e).join("; ")
            ),
            Some(&e) if e < d.min_irradiance => format!(
                " That is smaller than the default: the default exceeds one 8-bit step here; {e:.0e} would not."
            ),
            Some(_) => " That is the default.".into(),
            None => String::new(),
        }
    );
}

/// The largest gap between a scene's exact point and its repeat, as a fraction (at least 5%).
fn noise(points: &[Point]) -> f64 {
    ReportScene::ALL
        .into_iter()
        .filter_map(|s| {
            let exact = points.iter().find(|p| p.scene == s && p.knob == "exact")?;
            let again = points.iter().find(|p| p.scene == s && p.knob == "repeat")?;
            Some((ms(again) / ms(exact) - 1.0).abs())
        })
        .fold(0.05, f64::max)
}

/// `grid`: each swept grid's frame time relative to the default's.
fn default_grid(out: &mut String, points: &[Point]) {
    let d = LightingSettings::default();
    // Grid: geometric mean over scenes of each grid's frame time relative to the default grid's.
    let mut grids: Vec<String> = points
        .iter()
        .filter(|p| p.knob == "grid")
        .map(|p| p.setting.clone())
        .collect();
    grids.sort();
    grids.dedup();
    let ratio = |g: &str| {
        let r: Vec<f64> = ReportScene::ALL
            .into_iter()
            .filter_map(|s| {
                let exact = points.iter().find(|p| p.scene == s && p.knob == "exact")?;
                let p = points
                    .iter()
                    .find(|p| p.scene == s && p.knob == "grid" && p.setting == g)?;
                Some((ms(p) / ms(exact)).ln())
            })
            .collect();
        (r.iter().sum::<f64>() / r.len().max(1) as f64).exp()
    };
    let rel: Vec<String> = grids.iter().map(|g| format!("{g} {:.2}×", ratio(g))).collect();
    let noise = noise(points);
    let faster: Vec<&String> = grids.iter().filter(|g| ratio(g) < 1.0 - noise).collect();
    let _ = writeln!(
        out,
        "- **`grid`, default {}x{}x{}.** Frame time relative to the default (geometric mean over the scenes): {}. {}",
        d.grid.x,
        d.grid.y,
        d.grid.z,
        rel.join(", "),
        if faster.is_empty() {
            format!(
                "No swept grid is faster by more than the timing noise of this run ({:.0}%): the default stands.",
                noise * 100.0
            )
        } else {
            format!(
                "Faster by more than the timing noise of this run ({:.0}%): {}; worth a change only if `light_cost` \
                 agrees on the CPU side.",
                noise * 100.0,
                faster.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
            )
        }
    );
}

/// The budget, the shading mode and specialization.
fn default_others(out: &mut String, points: &[Point]) {
    let d = LightingSettings::default();
    let budgets: Vec<String> = points
        .iter()
        .filter(|p| matches!(p.config.budget, Budget::Estimator(n) if p.knob == "budget N" && n * 2 >= p.m.visible))
        .map(|p| {
            format!(
                "{} {}: max error {}",
                p.scene.name(),
                p.setting,
                sci(p.m.errors.max_abs)
            )
        })
        .collect();
    let ratios: Vec<String> = points
        .iter()
        .filter(|p| p.knob == "budget N")
        .filter_map(|est| {
            let ora = points
                .iter()
                .find(|q| q.scene == est.scene && q.knob == "oracle N" && q.setting == est.setting)?;
            Some(format!(
                "{} {}: {:.1}×",
                est.scene.name(),
                est.setting,
                est.m.errors.rmse / ora.m.errors.rmse.max(1e-12)
            ))
        })
        .collect();
    let _ = writeln!(
        out,
        "- **`max_lights` (N), default {}.** Dropping half the visible lights costs whole light pools ({}), so the \
         budget stays a safety net well above what these scenes need, not a speed knob. When it does bind, the \
         estimator's RMSE against the oracle's at the same N is {}: the estimator (peak irradiance `I / d_min²` \
         with `d_min` the distance from the camera to the light's bound) ranks by nearness to the camera, not by \
         what a light adds to the visible surfaces, and an unranged light whose `r_cull` sphere holds the camera \
         gets `d_min = near`, so those rank by intensity alone.",
        d.max_lights,
        budgets.join("; "),
        ratios.join(", ")
    );
    let vertex: Vec<String> = points
        .iter()
        .filter(|p| p.knob == "shading" && p.setting.starts_with("per-vertex"))
        .filter_map(|p| {
            let exact = points.iter().find(|q| q.scene == p.scene && q.knob == "exact")?;
            Some(format!("{} {} {}", p.scene.name(), p.setting, pct(ms(p), ms(exact))))
        })
        .collect();
    let _ = writeln!(
        out,
        "- **`shading`, default per-pixel.** Per-vertex frame time against per-pixel at the scene's own meshes and \
         finer: {}; its error is in each table. Per-pixel stays the default: it is the only exact mode.",
        vertex.join(", ")
    );
    let spec: Vec<String> = ReportScene::ALL
        .into_iter()
        .filter_map(|s| {
            let exact = points.iter().find(|p| p.scene == s && p.knob == "exact")?;
            let generic = points
                .iter()
                .find(|p| p.scene == s && p.knob == "pipeline" && p.setting.starts_with("generic (every"))?;
            Some(format!("{} {}", s.name(), pct(ms(exact), ms(generic))))
        })
        .collect();
    let _ = writeln!(
        out,
        "- **Pipeline specialization** (always on; not a setting). Specialized against generic: {} (timing noise \
         of this run: {:.0}%).",
        spec.join(", "),
        noise(points) * 100.0
    );
}

/// The whole page.
pub fn markdown(points: &[Point], info: &RunInfo) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "# Speed against error\n");
    let _ = writeln!(
        out,
        "Generated by `{}` on {} UTC, in {:.0} s. Machine: {}; adapter: {}. {}×{} pixels; each point's times are \
         medians of {} frames with every light moving, timed in {} rounds over all of a scene's points in turn \
         (each round after a warm-up frame; points slower than 3 s are timed once, over fewer frames). \
         Load average (1, 5, 15 min) {} at the start, {} at the end: lavapipe shares the two cores with whatever \
         else runs, so compare times within a table rather than across runs.\n",
        info.command,
        utc_now(),
        info.wall_s,
        info.machine,
        info.adapter,
        info.size.0,
        info.size.1,
        info.frames,
        info.rounds,
        info.load.0,
        info.load.1
    );
    out.push_str(
        "Each knob is moved alone from the **exact** configuration (every visible light kept, E_min = 1e-10, the \
         default 32x18x48 grid, per-pixel, the scene's own meshes, specialized pipelines), and E_min with N in \
         pairs; `default` is `LightingSettings::default()`; `repeat` is the exact configuration timed again after every \
         other point, so the gap between the two shows how much the timings wander. Error is against the exact image: the f64 reference \
         (`lantern::reference`) at the positions and normals the GPU shaded, with every light and no cutoff. \
         Columns: point and spot lights kept of those visible; mean lights evaluated per covered pixel; the CPU \
         time of Lantern's light stages (Cull, Rank, Assign, Pack) and of its Render stage (uploads, draw \
         encoding); the frame (`app.update()` plus waiting for lavapipe), timed without AOVs (the CSV also has the fastest \
         frame, `frame_min_ms`); max abs error and \
         RMSE over every channel of every covered pixel; PSNR with peak 1; FLIP (NVIDIA's, `nv-flip`) mean and \
         99th percentile over covered pixels of the tone-clamped sRGB images; NaN/Inf pixels (must be 0); ● marks \
         the Pareto front of frame time against RMSE, RMSEs under 1e-6 counting as equal (f32 noise). `budget N` \
         is Lantern's estimator choosing N lights; `oracle N` keeps the N lights with the largest exact summed \
         contribution instead. `L1`, `L2`: every mesh subdivided once, twice (4×, 16× the triangles). Lantern \
         adds no other approximation (no reduced-precision packing, no stochastic culling).\n\n",
    );
    out.push_str(
        "![frame time against RMSE per scene](speed-vs-error.png)\n\n[SVG](speed-vs-error.svg) · every point: \
         [speed-vs-error.csv](speed-vs-error.csv)\n\n",
    );
    for scene in ReportScene::ALL {
        let mine: Vec<&Point> = points.iter().filter(|p| p.scene == scene).collect();
        if mine.is_empty() {
            continue;
        }
        let _ = writeln!(out, "## {}\n\n{}.\n", scene.name(), scene.description());
        table(&mut out, &mine);
        out.push_str("\n**Reading.**\n\n");
        reading(&mut out, scene, &mine);
        out.push('\n');
    }
    defaults(&mut out, points);
    out
}

/// Writes [`markdown`] to `path`.
pub fn write_markdown(points: &[Point], info: &RunInfo, path: &std::path::Path) -> std::io::Result<()> {
    std::fs::write(path, markdown(points, info))
}
