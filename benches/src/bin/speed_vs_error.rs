//! The speed-against-error report (see `lantern_benches::report`): sweeps
//! every approximation on four scenes, times each point and compares it with
//! the exact image, and writes `docs/speed-vs-error.{md,csv,svg,png}`.
//!
//! `cargo run --release -p lantern-benches --bin speed_vs_error -- [--size 640x360] [--frames 5]
//! [--scenes many-small,few-large,spot-heavy,lamp-room] [--quick] [--out docs]`
//!
//! `--quick` runs the tiny sweep (a few points per knob, one frame each) for a
//! look while developing; `--out` writes the four files elsewhere.

use indicatif::{ProgressBar, ProgressStyle};
use lantern::GpuContext;
use lantern_benches::report::{self, Progress, RunInfo, Sweep};
use lantern_benches::scenes::ReportScene;
use std::path::PathBuf;
use std::time::Instant;

struct Args {
    size: (u32, u32),
    frames: Option<usize>,
    scenes: Vec<ReportScene>,
    quick: bool,
    out: PathBuf,
    raw: Vec<String>,
}

fn parse_size(v: &str) -> Option<(u32, u32)> {
    let (w, h) = v.split_once('x')?;
    Some((w.parse().ok()?, h.parse().ok()?)).filter(|&(w, h)| w > 0 && h > 0)
}

fn parse() -> Result<Args, String> {
    let raw: Vec<String> = std::env::args().skip(1).collect();
    let mut a = Args {
        size: (640, 360),
        frames: None,
        scenes: ReportScene::ALL.to_vec(),
        quick: false,
        out: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../docs"),
        raw: raw.clone(),
    };
    let mut it = raw.into_iter();
    while let Some(arg) = it.next() {
        let mut value = || it.next().ok_or(format!("{arg} needs a value"));
        match arg.as_str() {
            "--size" => a.size = parse_size(&value()?).ok_or("--size WxH")?,
            "--frames" => a.frames = Some(value()?.parse().map_err(|_| "--frames N")?),
            "--out" => a.out = PathBuf::from(value()?),
            "--quick" => a.quick = true,
            "--scenes" => {
                let v = value()?;
                a.scenes = v
                    .split(',')
                    .map(|n| {
                        ReportScene::ALL
                            .into_iter()
                            .find(|s| s.name() == n)
                            .ok_or(format!("unknown scene {n}"))
                    })
                    .collect::<Result<_, _>>()?;
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    Ok(a)
}

fn main() {
    // First, before any thread starts: a private XDG_RUNTIME_DIR when none is set.
    if let Err(e) = lantern::runtime_dir::ensure_private_runtime_dir() {
        eprintln!("warning: {e}");
    }
    let args = parse().unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let ctx = GpuContext::new_headless().unwrap_or_else(|e| {
        eprintln!("no GPU adapter: {e}");
        std::process::exit(2)
    });
    let mut sweep = if args.quick { Sweep::tiny() } else { Sweep::full() };
    if let Some(f) = args.frames {
        sweep.frames = f;
    }
    println!(
        "adapter {}; {}x{}; median of {} frames",
        ctx.describe(),
        args.size.0,
        args.size.1,
        sweep.frames
    );
    let start = Instant::now();
    let load_start = report::load_average();
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} {msg}")
            .expect("template")
            .progress_chars("=> "),
    );
    let mut points = Vec::new();
    for &scene in &args.scenes {
        let result = report::run_scene(&ctx, scene, args.size, &sweep, |p| match p {
            Progress::Planned(n) => bar.inc_length(n as u64),
            Progress::Point(name) => {
                if bar.length() != Some(0) {
                    bar.inc(1);
                }
                bar.set_message(format!("{}: {name}", scene.name()));
            }
        });
        match result {
            Ok(p) => points.extend(p),
            Err(e) => {
                bar.abandon();
                eprintln!("{}: {e}", scene.name());
                std::process::exit(1)
            }
        }
    }
    bar.finish_with_message("done");
    let wall = start.elapsed().as_secs_f64();
    let command = std::iter::once("cargo run --release -p lantern-benches --bin speed_vs_error".to_string())
        .chain((!args.raw.is_empty()).then(|| format!("-- {}", args.raw.join(" "))))
        .collect::<Vec<_>>()
        .join(" ");
    let info = RunInfo {
        command,
        machine: "2 vCPU, 24 GiB".into(),
        adapter: ctx.describe(),
        size: args.size,
        frames: sweep.frames,
        rounds: sweep.rounds,
        wall_s: wall,
        load: (load_start, report::load_average()),
    };
    if let Err(e) = std::fs::create_dir_all(&args.out) {
        eprintln!("{}: {e}", args.out.display());
        std::process::exit(1)
    }
    let path = |ext: &str| args.out.join(format!("speed-vs-error.{ext}"));
    let mut failed = false;
    for (what, r) in [
        ("csv", report::write_csv(&points, &path("csv"))),
        ("md", report::write_markdown(&points, &info, &path("md"))),
    ] {
        if let Err(e) = r {
            eprintln!("writing the {what}: {e}");
            failed = true;
        }
    }
    if let Err(e) = lantern_benches::plot::write(&points, &path("svg"), &path("png")) {
        eprintln!("plotting: {e}");
        failed = true;
    }
    let nan: usize = points.iter().map(|p| p.m.errors.non_finite).sum();
    println!(
        "{} points in {wall:.0} s; wrote {}",
        points.len(),
        path("{md,csv,svg,png}").display()
    );
    if nan > 0 {
        eprintln!("{nan} NaN/Inf pixels");
        failed = true;
    }
    std::process::exit(failed as i32)
}
