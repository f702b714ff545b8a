//! A private `XDG_RUNTIME_DIR` for binaries started without one.
//!
//! When a Vulkan driver such as Mesa's lavapipe probes for a Wayland display,
//! `libwayland-client` prints
//! `error: XDG_RUNTIME_DIR is invalid or not set in the environment.` if the
//! variable is unset or not an absolute path (a container, a CI job, `ssh`
//! without a login session). Nothing is wrong with the run, but the message
//! reads like a failure. [`ensure_private_runtime_dir`] points the variable
//! at a directory only this user can enter (mode 0700, as the XDG base
//! directory spec requires) before the wgpu instance is created, so the probe
//! finds no display quietly.
//!
//! # Why only at the start of `main`
//! Changing the environment is not thread-safe: C code in another thread (the
//! driver's own `getenv`) may read it at the same moment, which is why
//! `std::env::set_var` is `unsafe` in edition 2024. The function therefore
//! checks, through `/proc/self/task`, that the calling thread is the only one
//! in the process; if it is not, it changes nothing and returns
//! [`RuntimeDirError::ThreadsRunning`]. Call it first thing in `main`, before
//! anything (a logger, a thread pool, wgpu) starts a thread:
//!
//! ```no_run
//! // The first statement of `main`, before anything can start a thread:
//! if let Err(e) = lantern::runtime_dir::ensure_private_runtime_dir() {
//!     eprintln!("warning: {e}");
//! }
//! // ... then build the App and add LanternPlugin.
//! ```
//!
//! Every binary in this workspace does so. Libraries and tests never call it:
//! test harnesses run many threads, and `.ci/run` sets the variable itself.
//!
//! On systems other than Linux the function does nothing.

use std::path::{Path, PathBuf};

/// The environment variable this module manages.
pub const VAR: &str = "XDG_RUNTIME_DIR";

/// Why the private runtime directory could not be set up. The environment is
/// left unchanged in every case.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeDirError {
    /// Other threads are running, so changing the environment would be unsound.
    #[error("{VAR} is not set, and {threads} threads are running, so it cannot be set safely; call this first in main")]
    ThreadsRunning {
        /// Threads counted in the process.
        threads: usize,
    },
    /// The thread count could not be read from `/proc/self/task`.
    #[error("{VAR} is not set, and the thread count cannot be read from /proc/self/task: {0}")]
    CannotCountThreads(#[source] std::io::Error),
    /// The directory could not be created or is not private.
    #[error("cannot prepare {}: {source}", path.display())]
    Directory {
        /// The directory.
        path: PathBuf,
        /// What failed.
        #[source]
        source: std::io::Error,
    },
}

/// Whether a value of `XDG_RUNTIME_DIR` is one `libwayland-client` accepts
/// without complaint: set and an absolute path.
pub fn is_usable(value: Option<&std::ffi::OsStr>) -> bool {
    value.is_some_and(|v| Path::new(v).is_absolute())
}

/// If `XDG_RUNTIME_DIR` is unset or not an absolute path, creates (or reuses)
/// a private directory `lantern-runtime-<uid>` in the system temporary
/// directory, with mode 0700 and owned by this user, and sets the variable to
/// it. Returns the directory it set, or `None` when the variable was already
/// usable (or on systems other than Linux).
///
/// Must be called at the start of `main`, before any thread starts; see the
/// [module docs](self). It refuses to touch the environment when other
/// threads are running.
pub fn ensure_private_runtime_dir() -> Result<Option<PathBuf>, RuntimeDirError> {
    if is_usable(std::env::var_os(VAR).as_deref()) || !cfg!(target_os = "linux") {
        return Ok(None);
    }
    let threads = thread_count().map_err(RuntimeDirError::CannotCountThreads)?;
    if threads != 1 {
        return Err(RuntimeDirError::ThreadsRunning { threads });
    }
    let dir = private_dir(&std::env::temp_dir())?;
    set_runtime_dir(&dir);
    Ok(Some(dir))
}

/// Sets the variable. Sound only while one thread runs, which the caller has
/// checked: no other thread can read the environment concurrently, and none
/// can be started by anyone but this thread.
#[allow(unsafe_code)]
fn set_runtime_dir(dir: &Path) {
    // SAFETY: `ensure_private_runtime_dir` has just counted exactly one thread
    // in this process (the caller), so nothing reads or writes the
    // environment concurrently with this call.
    unsafe { std::env::set_var(VAR, dir) };
}

/// Threads in this process, from `/proc/self/task`.
fn thread_count() -> std::io::Result<usize> {
    Ok(std::fs::read_dir("/proc/self/task")?.count())
}

/// This user's id: the owner of `/proc/self`.
#[cfg(unix)]
fn user_id() -> std::io::Result<u32> {
    use std::os::unix::fs::MetadataExt;
    Ok(std::fs::metadata("/proc/self")?.uid())
}

#[cfg(not(unix))]
fn user_id() -> std::io::Result<u32> {
    Err(std::io::Error::other("no user ids on this system"))
}

/// `<tmp>/lantern-runtime-<uid>`, created with mode 0700 if missing. An
/// existing one is used only if it is a real directory (not a link) owned by
/// this user with mode 0700; otherwise a fresh `<tmp>/lantern-runtime-<uid>-<pid>`
/// is created, which must not exist yet.
pub fn private_dir(tmp: &Path) -> Result<PathBuf, RuntimeDirError> {
    let fail = |path: &Path| {
        let path = path.to_path_buf();
        move |source| RuntimeDirError::Directory { path, source }
    };
    let uid = user_id().map_err(fail(tmp))?;
    let shared = tmp.join(format!("lantern-runtime-{uid}"));
    match create_private(&shared) {
        Ok(()) => return Ok(shared),
        Err(e) if e.kind() != std::io::ErrorKind::AlreadyExists => return Err(fail(&shared)(e)),
        Err(_) => {}
    }
    if is_private(&shared, uid) {
        return Ok(shared);
    }
    let own = tmp.join(format!("lantern-runtime-{uid}-{}", std::process::id()));
    if !(own.is_dir() && is_private(&own, uid)) {
        create_private(&own).map_err(fail(&own))?;
    }
    Ok(own)
}

#[cfg(unix)]
fn create_private(path: &Path) -> std::io::Result<()> {
    use std::os::unix::fs::DirBuilderExt;
    std::fs::DirBuilder::new().mode(0o700).create(path)?;
    // The umask may have removed bits; 0700 must be exact, not less either.
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o700))
}

#[cfg(not(unix))]
fn create_private(path: &Path) -> std::io::Result<()> {
    std::fs::create_dir(path)
}

/// A real directory (not a symbolic link), owned by `uid`, mode exactly 0700.
#[cfg(unix)]
fn is_private(path: &Path, uid: u32) -> bool {
    use std::os::unix::fs::MetadataExt;
    std::fs::symlink_metadata(path).is_ok_and(|m| m.is_dir() && m.uid() == uid && m.mode() & 0o777 == 0o700)
}

#[cfg(not(unix))]
fn is_private(path: &Path, _uid: u32) -> bool {
    path.is_dir()
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;
    use std::os::unix::fs::{MetadataExt, PermissionsExt};

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("lantern-runtime-test-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn usable_values() {
        assert!(!is_usable(None));
        assert!(!is_usable(Some("".as_ref())));
        assert!(!is_usable(Some("relative/dir".as_ref())));
        assert!(is_usable(Some("/run/user/1000".as_ref())));
    }

    #[test]
    fn creates_a_0700_directory_and_reuses_it() {
        let tmp = scratch("create");
        let dir = private_dir(&tmp).unwrap();
        let m = std::fs::symlink_metadata(&dir).unwrap();
        assert!(m.is_dir());
        assert_eq!(m.mode() & 0o777, 0o700);
        assert_eq!(m.uid(), user_id().unwrap());
        assert_eq!(private_dir(&tmp).unwrap(), dir, "the same directory is reused");
        std::fs::remove_dir_all(&tmp).unwrap();
    }

    #[test]
    fn a_directory_others_can_enter_is_not_used() {
        let tmp = scratch("open");
        let uid = user_id().unwrap();
        let shared = tmp.join(format!("lantern-runtime-{uid}"));
        std::fs::create_dir(&shared).unwrap();
        std::fs::set_permissions(&shared, std::fs::Permissions::from_mode(0o777)).unwrap();
        let dir = private_dir(&tmp).unwrap();
        assert_ne!(dir, shared);
        assert_eq!(std::fs::metadata(&dir).unwrap().mode() & 0o777, 0o700);
        std::fs::remove_dir_all(&tmp).unwrap();
    }

    #[test]
    fn a_link_is_not_followed() {
        let tmp = scratch("link");
        let uid = user_id().unwrap();
        let target = tmp.join("elsewhere");
        std::fs::create_dir(&target).unwrap();
        std::fs::set_permissions(&target, std::fs::Permissions::from_mode(0o700)).unwrap();
        std::os::unix::fs::symlink(&target, tmp.join(format!("lantern-runtime-{uid}"))).unwrap();
        let dir = private_dir(&tmp).unwrap();
        assert!(!std::fs::symlink_metadata(&dir).unwrap().file_type().is_symlink());
        std::fs::remove_dir_all(&tmp).unwrap();
    }

    #[test]
    fn refuses_while_other_threads_run() {
        // The test harness runs this on a worker thread, so at least two exist.
        // Only reachable when the variable is unusable; check the guard itself.
        assert!(thread_count().unwrap() >= 2);
        if !is_usable(std::env::var_os(VAR).as_deref()) {
            assert!(matches!(
                ensure_private_runtime_dir(),
                Err(RuntimeDirError::ThreadsRunning { .. })
            ));
        }
    }
}
