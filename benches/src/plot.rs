//! The report's figure: frame time against RMSE, one panel per scene, each
//! knob in its own colour, the Pareto front as a line, the default and the
//! exact configuration marked. The same drawing goes to SVG and PNG.
//!
//! Text needs a font: plotters' `ab_glyph` backend reads one TrueType file,
//! found at run time ([`load_font`]: `LANTERN_PLOT_FONT`, or a few usual
//! system places for DejaVu Sans and Liberation Sans).

use crate::report::{Point, RMSE_FLOOR};
use crate::scenes::ReportScene;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::error::Error;
use std::sync::OnceLock;

/// The knobs in legend order, with their colours.
const KNOBS: &[(&str, RGBColor)] = &[
    ("exact", RGBColor(0, 0, 0)),
    ("E_min", RGBColor(214, 39, 40)),
    ("budget N", RGBColor(31, 119, 180)),
    ("oracle N", RGBColor(23, 190, 207)),
    ("grid", RGBColor(44, 160, 44)),
    ("shading", RGBColor(148, 103, 189)),
    ("pipeline", RGBColor(255, 127, 14)),
    ("E_min × N", RGBColor(140, 86, 75)),
    ("default", RGBColor(227, 119, 194)),
    ("repeat", RGBColor(127, 127, 127)),
];

const FONT_PLACES: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/Library/Fonts/Arial.ttf",
];

/// Registers a font as plotters' "sans-serif", once. Without one no text can be drawn.
pub fn load_font() -> Result<(), String> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        let from_env = std::env::var("LANTERN_PLOT_FONT").ok();
        let places = from_env.iter().map(String::as_str).chain(FONT_PLACES.iter().copied());
        for place in places {
            if let Ok(bytes) = std::fs::read(place) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return Ok(());
                }
            }
        }
        Err(format!(
            "no TrueType font found (set LANTERN_PLOT_FONT, or install one at {})",
            FONT_PLACES[0]
        ))
    })
    .clone()
}

fn ms(p: &Point) -> f64 {
    p.m.frame.as_secs_f64() * 1e3
}

fn rmse(p: &Point) -> f64 {
    p.m.errors.rmse.max(RMSE_FLOOR)
}

/// Draws one scene's panel.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scene: ReportScene,
    points: &[&Point],
) -> Result<(), Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    let (t_lo, t_hi) = points
        .iter()
        .map(|p| ms(p))
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), t| (lo.min(t), hi.max(t)));
    let e_hi = points.iter().map(|p| rmse(p)).fold(RMSE_FLOOR, f64::max);
    let mut chart = ChartBuilder::on(area)
        .caption(scene.name(), ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(42)
        .y_label_area_size(58)
        .build_cartesian_2d(
            (RMSE_FLOOR / 2.0..e_hi * 4.0).log_scale(),
            (t_lo / 1.4..t_hi * 1.4).log_scale(),
        )?;
    chart
        .configure_mesh()
        .x_desc("RMSE against the exact image (log; f32 noise floor 1e-6)")
        .y_desc("frame ms, update + GPU wait (log)")
        .light_line_style(TRANSPARENT)
        .x_label_formatter(&|x| format!("{x:.0e}"))
        .y_label_formatter(&|y| format!("{y:.0}"))
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .draw()?;
    let mut front: Vec<(f64, f64)> = points.iter().filter(|p| p.pareto).map(|p| (rmse(p), ms(p))).collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    chart.draw_series(LineSeries::new(front, ShapeStyle::from(&BLACK).stroke_width(2)))?;
    for &(knob, color) in KNOBS {
        let series: Vec<DynElement<DB, (f64, f64)>> = points
            .iter()
            .filter(|p| p.knob == knob)
            .map(|p| marker(knob, color, (rmse(p), ms(p))))
            .collect();
        chart.draw_series(series)?;
    }
    Ok(())
}

/// A knob's marker: a cross for the exact configuration, a triangle for the
/// default, a dot for the rest.
fn marker<DB: DrawingBackend, C: Clone + 'static>(knob: &str, color: RGBColor, at: C) -> DynElement<'static, DB, C> {
    match knob {
        "default" => TriangleMarker::new(at, 11, color.filled()).into_dyn(),
        "exact" => Cross::new(at, 9, color.stroke_width(3)).into_dyn(),
        _ => Circle::new(at, 5, color.filled()).into_dyn(),
    }
}

/// The legend, once, across the top of the figure.
fn legend<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, title: &str) -> Result<(), Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    area.draw(&Text::new(title.to_string(), (12, 8), ("sans-serif", 20)))?;
    let style = ("sans-serif", 15).into_font();
    let (mut x, y) = (14, 44);
    area.draw(&PathElement::new(vec![(x, y), (x + 22, y)], BLACK.stroke_width(2)))?;
    area.draw(&Text::new("Pareto front", (x + 28, y - 8), style.clone()))?;
    x += 140;
    for &(knob, color) in KNOBS {
        area.draw(&marker::<DB, (i32, i32)>(knob, color, (x + 6, y)))?;
        area.draw(&Text::new(knob.to_string(), (x + 20, y - 8), style.clone()))?;
        x += 30 + 9 * knob.chars().count() as i32;
    }
    Ok(())
}

/// Draws every scene of `points` on `root`, in a grid of two columns.
pub fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, points: &[Point]) -> Result<(), Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (top, root) = root.split_vertically(64);
    legend(
        &top,
        "Lantern: frame time against RMSE, one knob at a time from the exact configuration (lavapipe)",
    )?;
    let scenes: Vec<ReportScene> = ReportScene::ALL
        .into_iter()
        .filter(|s| points.iter().any(|p| p.scene == *s))
        .collect();
    let rows = scenes.len().div_ceil(2).max(1);
    let areas = root.split_evenly((rows, 2));
    for (scene, area) in scenes.iter().zip(&areas) {
        let mine: Vec<&Point> = points.iter().filter(|p| p.scene == *scene).collect();
        panel(area, *scene, &mine)?;
    }
    top.present()?;
    Ok(())
}

/// Writes the figure as SVG and PNG (`width × height` pixels each).
pub fn write(points: &[Point], svg: &std::path::Path, png: &std::path::Path) -> Result<(), Box<dyn Error>> {
    load_font()?;
    let rows = points
        .iter()
        .map(|p| p.scene)
        .collect::<std::collections::HashSet<_>>()
        .len()
        .div_ceil(2) as u32;
    let size = (1400, 64 + 500 * rows.max(1));
    draw(&SVGBackend::new(svg, size).into_drawing_area(), points)?;
    draw(&BitMapBackend::new(png, size).into_drawing_area(), points)?;
    Ok(())
}
