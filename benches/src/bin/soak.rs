//! The soak (see `lantern_benches::soak`): thousands of frames of 10,000
//! moving lights over budget, with lights spawned and despawned every frame
//! and, every 250 frames, a resize and a mesh, texture and glTF scene loaded
//! and unloaded. Prints RSS and GPU memory at the warm-up frame and at the
//! last, and every consistency check that failed; exits 1 if any did.
//!
//! `cargo run --release -p lantern-benches --bin soak -- [--frames 20000] [--short] [--png last.png]`

use indicatif::{ProgressBar, ProgressStyle};
use lantern::GpuContext;
use lantern_benches::soak::{self, SoakConfig};

fn main() {
    // Before any thread starts: a private XDG_RUNTIME_DIR when none is set.
    if let Err(e) = lantern::runtime_dir::ensure_private_runtime_dir() {
        eprintln!("warning: {e}");
    }
    let mut cfg = SoakConfig::long();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--frames" => cfg.frames = args.next().and_then(|v| v.parse().ok()).expect("--frames N"),
            "--short" => cfg = SoakConfig::short(),
            "--png" => cfg.last_frame_png = Some(args.next().expect("--png FILE").into()),
            other => {
                eprintln!("unknown argument {other}; usage: soak [--frames N] [--short] [--png FILE]");
                std::process::exit(2);
            }
        }
    }
    let ctx = match GpuContext::new_headless() {
        Ok(ctx) => ctx,
        Err(e) => {
            eprintln!("soak: no GPU adapter ({e})");
            std::process::exit(1);
        }
    };
    eprintln!("soak on {}", ctx.describe());
    let bar = ProgressBar::new(cfg.frames as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} frames, {elapsed} elapsed, {eta} left")
            .expect("progress template"),
    );
    let report = soak::run(&ctx, &cfg, |f| {
        if f % 50 == 0 {
            bar.set_position(f as u64);
        }
    });
    bar.finish_and_clear();
    match report {
        Ok(report) => {
            report.print(&cfg);
            let failed = report.inconsistent_frames > 0 || report.non_finite_pixels > 0;
            std::process::exit(i32::from(failed));
        }
        Err(e) => {
            eprintln!("soak failed: {e}");
            std::process::exit(1);
        }
    }
}
