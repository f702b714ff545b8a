//! Runs the `hard_cases` gallery binary on small images: every case passes
//! (exit 0) and each has its image, its error map and its row; and the
//! binary fails (exit 1) when a case is over its tolerance.

use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lantern-hard-cases-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn gallery(out: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hard_cases"))
        .args(["--size", "96x54", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .expect("the hard_cases binary runs")
}

#[test]
fn every_hard_case_passes_and_is_written() {
    if lantern_tests::gpu().is_none() {
        return;
    }
    let out = scratch("all");
    let run = gallery(&out, &[]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    println!("{stdout}{}", String::from_utf8_lossy(&run.stderr));
    assert!(run.status.success(), "a hard case failed: {:?}", run.status);
    let md = std::fs::read_to_string(out.join("hard-cases.md")).expect("hard-cases.md");
    for case in lantern_tests::hard_cases::CASES {
        let row = md
            .lines()
            .find(|l| l.starts_with(&format!("| `{}` |", case.name)))
            .unwrap_or_else(|| panic!("no row for {}", case.name));
        assert!(row.ends_with("| pass |"), "{row}");
        for file in [format!("{}.png", case.name), format!("{}-error.png", case.name)] {
            let img = image::open(out.join("hard-cases").join(&file)).expect(&file);
            assert_eq!(img.width(), 96, "{file}");
            assert!(img.height() >= 54, "{file}");
        }
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_case_over_its_tolerance_fails_the_binary() {
    if lantern_tests::gpu().is_none() {
        return;
    }
    // No f32 render matches f64 to 1e-12: the case must fail, and say so.
    let out = scratch("strict");
    let run = gallery(&out, &["--tolerance", "1e-12", "--only", "intensity-1e6"]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert_eq!(run.status.code(), Some(1), "{stdout}");
    assert!(stdout.contains("intensity-1e6") && stdout.contains("FAIL"), "{stdout}");
    let md = std::fs::read_to_string(out.join("hard-cases.md")).unwrap();
    assert!(md.contains("**FAIL**"), "{md}");
    let _ = std::fs::remove_dir_all(&out);
}
