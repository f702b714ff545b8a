//! The report's CSV: every point, one row each, so the plot can be redone.

use super::{Budget, Point};
use lantern::render::ForcedFeatures;
use std::fmt::Write as _;

/// The CSV header, in column order.
pub const CSV_COLUMNS: &[&str] = &[
    "scene",
    "knob",
    "setting",
    "e_min",
    "budget",
    "grid",
    "shading",
    "tessellation",
    "forced",
    "visible",
    "kept",
    "cpu_lights_us",
    "cpu_render_us",
    "frame_ms",
    "frame_min_ms",
    "lights_per_px",
    "max_abs",
    "max_rel",
    "rmse",
    "psnr_db",
    "flip_mean",
    "flip_p99",
    "nan_inf",
    "terminator_px",
    "terminator_violations",
    "pareto",
    "default",
];

/// The budget as one CSV field: `all`, `estimator:N` or `oracle:N`.
pub fn budget_field(b: Budget) -> String {
    match b {
        Budget::All => "all".into(),
        Budget::Estimator(n) => format!("estimator:{n}"),
        Budget::Oracle(n) => format!("oracle:{n}"),
    }
}

/// The forced pipeline features as one CSV field: `none`, or the names joined by `+`.
pub fn forced_field(f: ForcedFeatures) -> String {
    let names: Vec<&str> = [
        (f.directional, "directional"),
        (f.point, "point"),
        (f.spot, "spot"),
        (f.specular, "specular"),
        (f.texture, "texture"),
    ]
    .into_iter()
    .filter_map(|(on, name)| on.then_some(name))
    .collect();
    if names.is_empty() {
        "none".into()
    } else {
        names.join("+")
    }
}

/// The CSV text for `points` (header first).
pub fn to_csv(points: &[Point]) -> String {
    let mut out = CSV_COLUMNS.join(",");
    out.push('\n');
    for p in points {
        let (c, m, e) = (&p.config, &p.m, &p.m.errors);
        let fields = [
            p.scene.name().to_string(),
            p.knob.to_string(),
            p.setting.replace(',', ";"),
            format!("{:e}", c.e_min),
            budget_field(c.budget),
            format!("{}x{}x{}", c.grid.x, c.grid.y, c.grid.z),
            format!("{:?}", c.shading),
            c.tessellation.to_string(),
            forced_field(c.forced),
            m.visible.to_string(),
            m.kept.to_string(),
            format!("{:.1}", m.cpu_lights.as_secs_f64() * 1e6),
            format!("{:.1}", m.cpu_render.as_secs_f64() * 1e6),
            format!("{:.3}", m.frame.as_secs_f64() * 1e3),
            format!("{:.3}", m.frame_min.as_secs_f64() * 1e3),
            format!("{:.3}", m.lights_per_px),
            format!("{:e}", e.max_abs),
            format!("{:e}", e.max_rel),
            format!("{:e}", e.rmse),
            format!("{:.2}", e.psnr),
            format!("{:e}", e.flip_mean),
            format!("{:e}", e.flip_p99),
            e.non_finite.to_string(),
            e.terminator_pixels.to_string(),
            e.terminator_violations.to_string(),
            (p.pareto as u8).to_string(),
            ((p.knob == "default") as u8).to_string(),
        ];
        debug_assert_eq!(fields.len(), CSV_COLUMNS.len());
        let _ = writeln!(out, "{}", fields.join(","));
    }
    out
}

/// Writes [`to_csv`] to `path`.
pub fn write_csv(points: &[Point], path: &std::path::Path) -> std::io::Result<()> {
    std::fs::write(path, to_csv(points))
}
