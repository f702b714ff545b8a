//! `--sweep`: stage cost against light count, Lantern and Bevy, every light
//! moving and none moving, as a table and a log–log plot.
//!
//! Each point is one [`crate::run_apps`] run of scene 2's layout
//! (`lantern_benches::app(Layout::Frustum, n, grid)`: lights of range 1
//! spread through the frustum by volume, the camera still), so every point
//! has the same interleaving, medians and cross-checks as the scene table.
//! With no light moving, Bevy still re-clusters every light every frame;
//! Lantern's change-driven path reuses the last frame's result.

use crate::{Args, Row, run_apps};
use plotters::prelude::*;
use std::path::Path;

/// One measured point.
struct Point {
    lights: usize,
    still: bool,
    row: Row,
}

fn ms(d: std::time::Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// Runs the sweep, prints its table and writes the plot to `svg` (and a PNG beside it).
pub fn run(args: &Args, svg: &Path) {
    let mut points = Vec::new();
    for &n in &args.sweep_counts {
        for still in [false, true] {
            let (app, lights) = crate::lantern_side::build_bench(lantern_benches::Layout::Frustum, n, args.grid);
            let motion = if still { "still" } else { "moving" };
            let row = run_apps(format!("sweep {n} {motion}"), app, &lights, still, args);
            points.push(Point { lights: n, still, row });
        }
    }
    println!();
    println!("## sweep: median ms per frame (stage: Bevy assign_objects_to_clusters, Lantern Cull+Rank+Assign+Pack)");
    println!(
        "{:>8} {:>7} {:>11} {:>13} {:>8} {:>11} {:>13} {:>8} {:>11} {:>13} {:>8} {:>9} {:>9}",
        "lights",
        "motion",
        "bevy stage",
        "lantern stage",
        "ratio",
        "bevy upd",
        "lantern upd",
        "ratio",
        "bevy added",
        "lantern added",
        "ratio",
        "pairs B",
        "pairs L"
    );
    for p in &points {
        let r = &p.row;
        let (ba, la) = (ms(r.added(false)), ms(r.added(true)));
        println!(
            "{:>8} {:>7} {:>11.3} {:>13.3} {:>7.2}x {:>11.3} {:>13.3} {:>7.2}x {:>11.3} {:>13.3} {:>7.2}x {:>9} {:>9}",
            p.lights,
            if p.still { "still" } else { "moving" },
            ms(r.bevy_stage.median),
            ms(r.lantern_stage.median),
            ms(r.bevy_stage.median) / ms(r.lantern_stage.median).max(1e-9),
            ms(r.bevy_update.median),
            ms(r.lantern_update.median),
            ms(r.bevy_update.median) / ms(r.lantern_update.median).max(1e-9),
            ba,
            la,
            ba / la.max(1e-9),
            r.bevy.pairs,
            r.lantern.pairs
        );
    }
    let png = svg.with_extension("png");
    match write_plot(&points, svg, &png) {
        Ok(()) => println!("plot: {} and {}", svg.display(), png.display()),
        Err(e) => eprintln!("could not write the plot: {e}"),
    }
}

/// The series: (label, colour, still, Lantern's side).
const SERIES: [(&str, RGBColor, bool, bool); 4] = [
    ("Bevy, every light moving", RGBColor(214, 39, 40), false, false),
    ("Bevy, none moving", RGBColor(255, 152, 150), true, false),
    ("Lantern, every light moving", RGBColor(31, 119, 180), false, true),
    ("Lantern, none moving", RGBColor(120, 190, 240), true, true),
];

fn write_plot(points: &[Point], svg: &Path, png: &Path) -> Result<(), Box<dyn std::error::Error>> {
    lantern_benches::plot::load_font()?;
    let size = (1500, 640);
    draw(&SVGBackend::new(svg, size).into_drawing_area(), points)?;
    draw(&BitMapBackend::new(png, size).into_drawing_area(), points)?;
    Ok(())
}

/// Two panels: the light stages, and the whole `app.update()`.
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    points: &[Point],
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (top, rest) = root.split_vertically(40);
    top.draw(&Text::new(
        "Per-frame CPU cost against light count: scene 2's layout (range 1, all in view), 2-vCPU machine, medians",
        (20, 10),
        ("sans-serif", 20),
    ))?;
    let (left, right) = rest.split_horizontally(750);
    let stage = |p: &Point, lantern: bool| {
        if lantern {
            p.row.lantern_stage.median
        } else {
            p.row.bevy_stage.median
        }
    };
    let update = |p: &Point, lantern: bool| {
        if lantern {
            p.row.lantern_update.median
        } else {
            p.row.bevy_update.median
        }
    };
    panel(
        &left,
        points,
        "light stages (Bevy: assign_objects_to_clusters; Lantern: Cull+Rank+Assign+Pack)",
        &stage,
    )?;
    panel(&right, points, "whole app.update()", &update)?;
    root.present()?;
    Ok(())
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    points: &[Point],
    title: &str,
    value: &dyn Fn(&Point, bool) -> std::time::Duration,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let y = |p: &Point, lantern: bool| ms(value(p, lantern)).max(1e-4);
    let xs = points.iter().map(|p| p.lights as f64);
    let ys = points.iter().flat_map(|p| [y(p, false), y(p, true)]);
    let (x0, x1) = xs.fold((f64::MAX, 0.0f64), |(a, b), x| (a.min(x), b.max(x)));
    let (y0, y1) = ys.fold((f64::MAX, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 16))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(65)
        .build_cartesian_2d((x0 * 0.8..x1 * 1.25).log_scale(), (y0 * 0.5..y1 * 2.0).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("lights")
        .y_desc("ms per frame")
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_label_formatter(&|v| format!("{v}"))
        .label_style(("sans-serif", 14))
        .draw()?;
    for (label, colour, still, lantern) in SERIES {
        let line: Vec<(f64, f64)> = points
            .iter()
            .filter(|p| p.still == still)
            .map(|p| (p.lights as f64, y(p, lantern)))
            .collect();
        chart
            .draw_series(LineSeries::new(line.clone(), colour.stroke_width(3)))?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(3)));
        chart.draw_series(line.into_iter().map(|p| Circle::new(p, 5, colour.filled())))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    Ok(())
}
