//! The Vulkan validation layer in every GPU test.
//!
//! [`instance`] asks wgpu for `InstanceFlags::VALIDATION`, so on
//! Vulkan it loads `VK_LAYER_KHRONOS_validation` (Debian's
//! `vulkan-validationlayers`, which `.ci/run` installs) and routes the
//! layer's messages to the `log` crate. The layer's errors do not fail a
//! wgpu call (wgpu's own validation errors panic through the uncaptured-error
//! handler as usual); they are only logged, so [`install_counter`] installs a
//! logger that counts them, prints each one, and remembers whether wgpu
//! reported the layer missing. [`assert_no_errors`] fails the calling test
//! when any layer error has been logged in this process; `gpu()` and
//! `render()` call it, so a validation error fails the test that caused it
//! (or, if that test draws nothing more, the next GPU test of its binary).
//!
//! `WGPU_VALIDATION=0` turns the layer off (wgpu's own environment switch),
//! to measure what it costs.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

static ERRORS: AtomicUsize = AtomicUsize::new(0);
static MESSAGES: Mutex<Vec<String>> = Mutex::new(Vec::new());
static LAYER_MISSING: AtomicBool = AtomicBool::new(false);
static INSTALLED: AtomicBool = AtomicBool::new(false);

struct Counter;

impl log::Log for Counter {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= log::Level::Warn && m.target().starts_with("wgpu_hal")
    }

    fn log(&self, r: &log::Record) {
        if !self.enabled(r.metadata()) {
            return;
        }
        let text = r.args().to_string();
        // The layer's messages come through wgpu-hal's Vulkan debug callback
        // (other backends' start-up errors, such as EGL's, are not validation).
        if r.level() == log::Level::Error && r.target() == "wgpu_hal::vulkan::instance" {
            if known_layer_mismatch(&text) {
                return;
            }
            record_error(text);
        } else if text.contains("unable to find layer") {
            LAYER_MISSING.store(true, Ordering::SeqCst);
            eprintln!("{text}");
        }
    }

    fn flush(&self) {}
}

/// Whether a record belongs to the one message Debian's validation layer
/// (1.3.239, whose SPIRV-Tools predate SPIR-V's `SourceLanguage` 10, WGSL)
/// gives for every shader naga writes with debug info (instances created with
/// `InstanceFlags::DEBUG`, as the window and a game's own device are in debug
/// builds): `InconsistentSpirv ... Invalid source language operand: 10`. The
/// message comes as three records (header, text, objects); all three are
/// dropped, and nothing else.
///
/// The layer calls back on the thread that made the Vulkan call, so the
/// three records of one message arrive on one thread; tests running in
/// parallel interleave theirs. Which message a thread is in is therefore
/// kept per thread: with one flag for the process, two threads' messages
/// interleaved as header, header, objects, objects left the second
/// `objects:` record counted as an error (`own_device`'s two tests, each
/// creating its own debug device, failed that way about once in ten runs).
pub fn known_layer_mismatch(text: &str) -> bool {
    thread_local! {
        static IN_MISMATCH: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    }
    if text.contains("UNASSIGNED-CoreValidation-Shader-InconsistentSpirv") {
        let ours = !text.contains("Validation Error") || text.contains("Invalid source language operand: 10");
        IN_MISMATCH.set(ours);
        return ours;
    }
    if IN_MISMATCH.get() && text.trim_start().starts_with("objects:") {
        IN_MISMATCH.set(false);
        return true;
    }
    IN_MISMATCH.set(false);
    false
}

fn record_error(text: String) {
    ERRORS.fetch_add(1, Ordering::SeqCst);
    eprintln!("Vulkan validation error: {text}");
    MESSAGES.lock().unwrap_or_else(|e| e.into_inner()).push(text);
}

/// Installs the counting logger (once). Returns whether it is the process's
/// logger: `false` if another logger was installed first, and then nothing is counted.
pub fn install_counter() -> bool {
    if !INSTALLED.load(Ordering::SeqCst) && log::set_logger(&Counter).is_ok() {
        // Warn, so wgpu also subscribes to the layer's warnings (it sets the
        // messenger's severities from `log::max_level()`); only errors count.
        log::set_max_level(log::LevelFilter::Warn);
        INSTALLED.store(true, Ordering::SeqCst);
    }
    INSTALLED.load(Ordering::SeqCst)
}

/// The instance every GPU test uses: the environment's backends, with
/// validation on (unless `WGPU_VALIDATION=0`).
///
/// Not `InstanceFlags::DEBUG`: with it naga embeds the WGSL source in the
/// SPIR-V (`OpSource` with source language 10, WGSL), which the layer Debian 12
/// ships (1.3.239) does not know; it reports every shader module invalid
/// (`UNASSIGNED-CoreValidation-Shader-InconsistentSpirv`) and stops validating
/// it, which would hide real SPIR-V errors. `WGPU_DEBUG=1` adds it back.
pub fn instance() -> wgpu::Instance {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    desc.flags = wgpu::InstanceFlags::VALIDATION.with_env();
    wgpu::Instance::new(desc)
}

/// Whether validation is asked for (`WGPU_VALIDATION` is not `0`).
pub fn validation_requested() -> bool {
    wgpu::InstanceFlags::VALIDATION
        .with_env()
        .contains(wgpu::InstanceFlags::VALIDATION)
}

/// Whether wgpu said it could not find the validation layer.
pub fn layer_missing() -> bool {
    LAYER_MISSING.load(Ordering::SeqCst)
}

/// Layer errors logged so far in this process.
pub fn error_count() -> usize {
    ERRORS.load(Ordering::SeqCst)
}

/// The messages of the layer errors logged so far.
pub fn messages() -> Vec<String> {
    MESSAGES.lock().unwrap_or_else(|e| e.into_inner()).clone()
}

/// Panics, listing them, if any layer error has been logged in this process.
pub fn assert_no_errors() {
    let n = error_count();
    assert!(
        n == 0,
        "{n} Vulkan validation error(s) in this test binary:\n{}",
        messages().join("\n")
    );
}

/// Feeds one record through the counting logger as wgpu-hal logs a layer
/// error (for the test of the counter itself; it cannot be undone).
pub fn inject_for_test(text: &str) {
    log::logger().log(
        &log::Record::builder()
            .level(log::Level::Error)
            .target("wgpu_hal::vulkan::instance")
            .args(format_args!("{text}"))
            .build(),
    );
}
