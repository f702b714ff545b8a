//! Running a window test under a display: the test's own `DISPLAY` when it
//! has one, else an `Xvfb :N` it starts (and stops) itself, re-running the
//! test binary inside it. Without either it skips with a message, and fails
//! when `CI` or `LANTERN_REQUIRE_GPU=1` is set.

use crate::gpu_required;
use std::path::Path;
use std::process::{Child, Command};
use std::time::Duration;

/// Runs `run` in a display: directly when `DISPLAY` is set; otherwise the
/// test binary runs the test named `test_name` again (exactly, one thread)
/// under an Xvfb of its own and this asserts it succeeded. `what` names the
/// test in the failure message.
pub fn in_a_display(test_name: &str, what: &str, run: impl FnOnce()) {
    if std::env::var_os("DISPLAY").is_some_and(|d| !d.is_empty()) {
        run();
        return;
    }
    let Some(xvfb) = find_in_path("Xvfb") else {
        let msg = "no DISPLAY and no Xvfb (Debian package xvfb)";
        assert!(!gpu_required(), "{msg}, and CI or LANTERN_REQUIRE_GPU=1 is set");
        eprintln!("SKIPPED: {msg}");
        return;
    };
    let (server, display) = start_xvfb(&xvfb);
    let status = Command::new(std::env::current_exe().expect("the test binary"))
        .args([test_name, "--exact", "--nocapture", "--test-threads=1"])
        .env("DISPLAY", &display)
        .status();
    stop_xvfb(server, &display);
    let status = status.expect("run the test again under Xvfb");
    assert!(status.success(), "{what} failed under Xvfb {display}: {status}");
}

fn find_in_path(name: &str) -> Option<std::path::PathBuf> {
    std::env::split_paths(&std::env::var_os("PATH")?)
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

/// Starts `Xvfb :N` on the first free display number and waits for its socket.
fn start_xvfb(xvfb: &Path) -> (Child, String) {
    for n in 90..300 {
        let lock = format!("/tmp/.X{n}-lock");
        let socket = format!("/tmp/.X11-unix/X{n}");
        if Path::new(&lock).exists() || Path::new(&socket).exists() {
            continue;
        }
        let mut child = Command::new(xvfb)
            .args([
                format!(":{n}"),
                "-screen".into(),
                "0".into(),
                "1024x768x24".into(),
                "-nolisten".into(),
                "tcp".into(),
            ])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("start Xvfb");
        for _ in 0..200 {
            if Path::new(&socket).exists() {
                return (child, format!(":{n}"));
            }
            if let Ok(Some(_)) = child.try_wait() {
                break; // lost a race for this number: try the next
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let _ = child.kill();
        let _ = child.wait();
    }
    panic!("could not start Xvfb on displays :90 to :299");
}

/// Stops our Xvfb with SIGTERM, so it removes its lock file and socket.
fn stop_xvfb(mut server: Child, display: &str) {
    let terminated = Command::new("kill")
        .arg(server.id().to_string())
        .status()
        .is_ok_and(|s| s.success());
    if !terminated {
        let _ = server.kill();
    }
    let _ = server.wait();
    let n = &display[1..];
    let _ = std::fs::remove_file(format!("/tmp/.X{n}-lock"));
    let _ = std::fs::remove_file(format!("/tmp/.X11-unix/X{n}"));
}
