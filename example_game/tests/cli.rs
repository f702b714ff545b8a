//! The binary: exit status 0 on a win, 1 on a loss, 2 on a bad level or
//! argument; headless frames and the strip are written where it says.

use std::process::Command;

fn game(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_example_game"))
        .args(["--headless", "--width", "160", "--height", "90"])
        .args(args)
        .output()
        .expect("run example_game");
    let text = String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    (out.status.code().unwrap_or(-1), text)
}

#[test]
fn a_win_exits_0_and_writes_frames_and_a_strip() {
    let dir = std::env::temp_dir().join(format!("example_game_cli_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (code, out) = game(&["--level", "1", "--every", "240", "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("outcome: won"), "{out}");
    assert!(out.contains("frame "), "the timing table: {out}");
    if out.contains("adapter: none") {
        eprintln!("SKIPPED the frame check: no GPU adapter");
        return;
    }
    let pngs: Vec<_> = std::fs::read_dir(&dir).expect("out dir").flatten().collect();
    assert!(pngs.len() >= 4, "every 240th frame, the last, and the strip: {pngs:?}");
    let strip = image::open(dir.join("strip.png")).expect("strip.png");
    assert!(strip.width() >= 320 * 4, "a strip of several frames");
    assert!(
        out.contains(&format!("strip: {}", dir.join("strip.png").display())),
        "{out}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_loss_exits_1() {
    let (code, out) = game(&["--level", "1", "--no-frames", "--no-path-lights"]);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("lost: swallowed by the dark"), "{out}");
}

#[test]
fn bad_levels_and_arguments_exit_2() {
    for args in [
        &["--level", "9"][..],
        &["--level", "/nonexistent/level.gltf"],
        &["--lights", "lots"],
    ] {
        let (code, out) = game(args);
        assert_eq!(code, 2, "{args:?}: {out}");
        assert!(out.contains("error"), "{args:?}: {out}");
    }
}
