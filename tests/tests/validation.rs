//! The validation every GPU test runs under (`lantern_tests::validation`):
//! the Vulkan validation layer is really loaded (the Vulkan loader says so
//! when asked), a deliberate misuse is caught (by an error scope, and by the
//! uncaptured-error handler), a layer error fails the test binary, and a real
//! frame of the showcase scene produces none.

use glam::Vec3;
use lantern::prelude::*;
use lantern_tests::{gpu, render, set_camera, showcase, validation};
use std::process::Command;

fn child(test: &str, env: &[(&str, &str)]) -> std::process::Output {
    let mut cmd = Command::new(std::env::current_exe().unwrap());
    cmd.args(["--exact", test, "--nocapture", "--test-threads=1"]);
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().unwrap()
}

/// Run as a child: opens the shared device (nothing else).
#[test]
fn open_device_child() {
    if std::env::var_os("LANTERN_VALIDATION_CHILD").is_none() {
        return;
    }
    let _ = gpu();
}

/// Run as a child: logs one layer error the way wgpu-hal does, then asserts none.
#[test]
fn counted_error_child() {
    if std::env::var_os("LANTERN_VALIDATION_CHILD").is_none() {
        return;
    }
    let _ = gpu();
    validation::inject_for_test("VALIDATION [VUID-test (0x0)] a deliberate message");
    assert_eq!(validation::error_count(), 1);
    validation::assert_no_errors();
}

#[test]
fn the_vulkan_validation_layer_is_loaded() {
    let Some(ctx) = gpu() else { return };
    if ctx.adapter_info.backend != wgpu::Backend::Vulkan || !validation::validation_requested() {
        println!(
            "SKIPPED: not Vulkan ({:?}), or WGPU_VALIDATION=0",
            ctx.adapter_info.backend
        );
        return;
    }
    assert!(
        !validation::layer_missing(),
        "wgpu could not find VK_LAYER_KHRONOS_validation"
    );
    // The loader's own log of the layers it inserts into the instance.
    let out = child(
        "open_device_child",
        &[("LANTERN_VALIDATION_CHILD", "1"), ("VK_LOADER_DEBUG", "layer")],
    );
    let log = String::from_utf8_lossy(&out.stderr) + String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{log}");
    let line = log
        .lines()
        .find(|l| l.contains("Insert instance layer") && l.contains("VK_LAYER_KHRONOS_validation"))
        .unwrap_or_else(|| panic!("the loader did not insert the validation layer:\n{log}"));
    println!("{}", line.trim());
    // And without the flag it is not inserted.
    let out = child(
        "open_device_child",
        &[
            ("LANTERN_VALIDATION_CHILD", "1"),
            ("VK_LOADER_DEBUG", "layer"),
            ("WGPU_VALIDATION", "0"),
        ],
    );
    let log = String::from_utf8_lossy(&out.stderr) + String::from_utf8_lossy(&out.stdout);
    assert!(
        !log.lines()
            .any(|l| l.contains("Insert instance layer") && l.contains("VK_LAYER_KHRONOS_validation")),
        "WGPU_VALIDATION=0 still loads the layer"
    );
}

fn out_of_bounds_copy(device: &wgpu::Device, queue: &wgpu::Queue) {
    let buffer = |size| {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("misuse"),
            size,
            usage: wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    };
    let (src, dst) = (buffer(16), buffer(16));
    let mut encoder = device.create_command_encoder(&Default::default());
    // 64 bytes out of a 16-byte buffer.
    encoder.copy_buffer_to_buffer(&src, 0, &dst, 0, 64);
    queue.submit([encoder.finish()]);
}

#[test]
fn a_deliberate_misuse_is_caught_by_an_error_scope_and_the_uncaptured_handler() {
    let Some(ctx) = gpu() else { return };
    let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
    out_of_bounds_copy(&ctx.device, &ctx.queue);
    let err = pollster::block_on(scope.pop()).expect("the out-of-bounds copy is an error");
    println!("error scope caught: {err}");
    assert!(matches!(err, wgpu::Error::Validation { .. }), "{err:?}");
    // Outside a scope, on a device of its own (the shared one keeps wgpu's panicking handler).
    let own = lantern::GpuContext::from_instance(validation::instance(), None).unwrap();
    let caught = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let sink = caught.clone();
    own.device
        .on_uncaptured_error(std::sync::Arc::new(move |e| sink.lock().unwrap().push(e.to_string())));
    out_of_bounds_copy(&own.device, &own.queue);
    let _ = own.device.poll(wgpu::PollType::wait_indefinitely());
    let caught = caught.lock().unwrap();
    // Reported when the encoder finishes, and again when the invalid command buffer is submitted.
    assert!(
        !caught.is_empty() && caught.iter().all(|e| e.contains("overrunning")),
        "{caught:?}"
    );
    println!(
        "uncaptured-error handler caught: {}",
        caught[0].lines().next().unwrap_or("")
    );
    // wgpu refused the command before Vulkan saw it: the layer logged nothing.
    validation::assert_no_errors();
}

#[test]
fn a_layer_error_fails_the_test_that_checks() {
    if gpu().is_none() {
        return;
    }
    let out = child("counted_error_child", &[("LANTERN_VALIDATION_CHILD", "1")]);
    let text = String::from_utf8_lossy(&out.stdout) + String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "the child passed:\n{text}");
    assert!(
        text.contains("1 Vulkan validation error(s)") && text.contains("VUID-test"),
        "{text}"
    );
}

#[test]
fn the_showcase_frame_is_clean_under_validation() {
    let Some(ctx) = gpu() else { return };
    let mut app = lantern_tests::app(&ctx, 160, 90);
    showcase(&mut app, Vec3::ZERO);
    set_camera(
        &mut app,
        Camera::default(),
        Transform::from_xyz(6.0, 5.0, 8.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
    for _ in 0..3 {
        let image = render(&mut app);
        assert!(image.color.iter().all(|c| c.iter().all(|v| v.is_finite())));
    }
    assert_eq!(validation::error_count(), 0, "{:?}", validation::messages());
}

/// Debian's layer reports every shader naga writes with debug info as one
/// message of three records (header, text, objects), which the counter drops.
/// Two threads' messages interleaved must all be dropped, and an `objects:`
/// record that follows no such header must still count.
#[test]
fn interleaved_known_mismatch_messages_from_two_threads_are_all_dropped() {
    const HEADER: &str = "VALIDATION [UNASSIGNED-CoreValidation-Shader-InconsistentSpirv (0x6bbb14)]\n\tValidation Error: [ UNASSIGNED-CoreValidation-Shader-InconsistentSpirv ] | MessageID = 0x6bbb14 | SPIR-V module not valid: Invalid source language operand: 10";
    const OBJECTS: &str = "\tobjects: (type: DEVICE, hndl: 0x7f942d5aaf00, name: ?)";
    let both_headers = std::sync::Barrier::new(2);
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| {
                assert!(validation::known_layer_mismatch(HEADER));
                // Both headers are in before either objects record.
                both_headers.wait();
                assert!(
                    validation::known_layer_mismatch(OBJECTS),
                    "an interleaved objects record was counted"
                );
            });
        }
    });
    std::thread::spawn(|| {
        assert!(
            !validation::known_layer_mismatch(OBJECTS),
            "a lone objects record is not the known message"
        );
        assert!(!validation::known_layer_mismatch(
            "VALIDATION [VUID-test (0x0)] a deliberate message"
        ));
    })
    .join()
    .unwrap();
}
