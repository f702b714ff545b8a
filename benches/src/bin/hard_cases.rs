//! The hard-case gallery (see `lantern_benches::gallery`): renders every hard
//! case of `docs/LIGHTING.md` on the GPU, compares it with the f64 reference,
//! and writes `docs/hard-cases.md` with `docs/hard-cases/<case>.png` and
//! `<case>-error.png`. Exits 1 if any case is over its tolerance or has a
//! NaN/Inf pixel, 2 on bad arguments or without an adapter.
//!
//! `cargo run --release -p lantern-benches --bin hard_cases -- [--size 384x216] [--out docs]
//! [--tolerance 1e-3] [--only name,name]`

use lantern::GpuContext;
use lantern_benches::gallery::{self, TOLERANCE};
use std::path::PathBuf;

fn fail(msg: &str) -> ! {
    eprintln!("{msg}");
    std::process::exit(2)
}

fn main() {
    if let Err(e) = lantern::runtime_dir::ensure_private_runtime_dir() {
        eprintln!("warning: {e}");
    }
    let raw: Vec<String> = std::env::args().skip(1).collect();
    let (mut size, mut tolerance, mut only) = ((384u32, 216u32), TOLERANCE, Vec::new());
    let mut out = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../docs");
    let mut it = raw.iter();
    while let Some(arg) = it.next() {
        let value = it.next().unwrap_or_else(|| fail(&format!("{arg} needs a value")));
        match arg.as_str() {
            "--size" => {
                size = value
                    .split_once('x')
                    .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)))
                    .filter(|&(w, h): &(u32, u32)| w > 0 && h > 0)
                    .unwrap_or_else(|| fail("--size WxH"))
            }
            "--tolerance" => tolerance = value.parse().unwrap_or_else(|_| fail("--tolerance X")),
            "--out" => out = PathBuf::from(value),
            "--only" => only = value.split(',').map(String::from).collect(),
            other => fail(&format!("unknown argument {other}")),
        }
    }
    let ctx = GpuContext::new_headless().unwrap_or_else(|e| fail(&format!("no GPU adapter: {e}")));
    let results = gallery::run_all(&ctx, size, tolerance, Some(&out.join("hard-cases")), &only).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });
    let mut command = "cargo run --release -p lantern-benches --bin hard_cases".to_string();
    if !raw.is_empty() {
        command += &format!(" -- {}", raw.join(" "));
    }
    let md = gallery::markdown(&results, &command, &ctx.describe(), size);
    if let Err(e) = std::fs::write(out.join("hard-cases.md"), md) {
        eprintln!("writing hard-cases.md: {e}");
        std::process::exit(1)
    }
    let mut failed = 0;
    for r in &results {
        let e = &r.errors;
        println!(
            "{:<24} max rel {:.2e} (tolerance {:.0e}), NaN/Inf {}, terminator px {} (worst {:.1e} of its bound), {} px: {}",
            r.case.name,
            e.max_rel,
            r.tolerance,
            e.non_finite.max(r.non_finite_frame),
            e.terminator_pixels,
            e.terminator_worst,
            e.pixels,
            if r.passed() { "pass" } else { "FAIL" }
        );
        failed += !r.passed() as usize;
    }
    if failed > 0 {
        eprintln!("{failed} of {} hard cases failed", results.len());
        std::process::exit(1)
    }
}
