//! Replays the fuzz corpora through the fuzz targets' own bodies
//! (`lantern_tests::fuzz`), so CI checks every input the fuzzers kept:
//! `tests/corpus/fuzz/gltf_import/` and the importer's seed corpus
//! `tests/corpus/gltf/` through `gltf_import`, `tests/corpus/fuzz/lights_frame/`
//! through `lights_frame` (CPU stages, then once more rendered on the GPU with
//! every pixel finite). Then hand-made `lights_frame` inputs pin the bugs the
//! fuzzer found: finite values whose GPU record overflows, and cameras that
//! panicked the cluster layout.

use lantern::prelude::*;
use lantern_tests::fuzz::{self, Encoder};
use lantern_tests::gpu;
use std::path::{Path, PathBuf};

fn files(dir: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let mut out: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file() && p.extension().is_none_or(|e| e != "py" && e != "md"))
        .collect();
    out.sort();
    out
}

#[test]
fn gltf_import_corpus_replays() {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus/gltf");
    let (mut n, mut loaded) = (0, 0);
    for dir in ["corpus/fuzz/gltf_import", "corpus/gltf"] {
        for path in files(dir) {
            let data = std::fs::read(&path).unwrap();
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                fuzz::gltf_import(&data, Some(&base), None)
            }));
            loaded += r.unwrap_or_else(|_| panic!("{} failed", path.display())) as usize;
            n += 1;
        }
    }
    println!("{n} glTF inputs replayed, {loaded} loaded (spawned and run for a frame)");
    assert!(n >= 100, "only {n} inputs");
}

#[test]
fn lights_frame_corpus_replays_on_the_cpu_and_the_gpu() {
    let corpus = files("corpus/fuzz/lights_frame");
    assert!(corpus.len() >= 20, "only {} inputs", corpus.len());
    for path in &corpus {
        let data = std::fs::read(path).unwrap();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| fuzz::lights_frame(&data, None)));
        assert!(r.is_ok(), "{} failed", path.display());
    }
    let Some(ctx) = gpu() else { return };
    let start = std::time::Instant::now();
    for path in &corpus {
        let data = std::fs::read(path).unwrap();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| fuzz::lights_frame(&data, Some(&ctx))));
        assert!(r.is_ok(), "{} failed on the GPU", path.display());
    }
    let drawn = fuzz::FRAMES_DRAWN.load(std::sync::atomic::Ordering::Relaxed);
    println!(
        "{} lights_frame inputs replayed on the CPU, then on the GPU in {:.1} s: {drawn} frames drew, every pixel finite",
        corpus.len(),
        start.elapsed().as_secs_f64()
    );
    assert!(drawn >= corpus.len() / 4, "only {drawn} frames drew something");
}

/// One light, no drawable: settings (exposure 1 unless given), a camera at
/// `camera_at` looking down −Z, the light at `light_at`.
struct Case {
    exposure: f32,
    ambient: [f32; 3],
    first_slice_depth: f32,
    camera: [f32; 3],
    camera_at: [f32; 3],
    light_kind: u8,
    diffuse: [f32; 3],
    range: Option<f32>,
    light_at: [f32; 3],
    object_scale: Option<f32>,
}

impl Default for Case {
    fn default() -> Self {
        Self {
            exposure: 1.0,
            ambient: [0.1; 3],
            first_slice_depth: 5.0,
            camera: [1.0, 0.1, 100.0],
            camera_at: [0.0, 0.0, 5.0],
            light_kind: 1,
            diffuse: [1.0; 3],
            range: None,
            light_at: [0.0, 0.0, 0.0],
            object_scale: None,
        }
    }
}

impl Case {
    fn encode(&self) -> Vec<u8> {
        let mut e = Encoder::default();
        let objects = self.object_scale.is_some() as u8;
        e.byte(1 | objects << 3);
        e.f32s(&[self.exposure, 1e-3]).byte(7);
        e.byte(3).byte(3).byte(3).f32s(&[self.first_slice_depth]);
        e.f32s(&self.ambient).f32s(&self.camera);
        e.byte(0).f32s(&self.camera_at);
        e.byte(self.light_kind).byte(if self.range.is_some() { 2 } else { 0 });
        e.f32s(&self.diffuse).f32s(&self.diffuse);
        if let Some(r) = self.range {
            e.f32s(&[r]);
        }
        e.f32s(&[0.1, 0.5]).f32s(&self.light_at);
        if let Some(s) = self.object_scale {
            // A raw transform: at the origin, identity rotation, uniform scale `s`.
            e.byte(1).f32s(&[0.5; 9]).f32s(&[1.0]);
            e.f32s(&[0.0, 0.0, 0.0]).f32s(&[0.0, 0.0, 0.0, 1.0]).f32s(&[s, s, s]);
        }
        e.0
    }

    /// Runs the case through the fuzz body (which checks the GPU data) and returns the app.
    fn run(&self) -> bevy_app::App {
        fuzz::run_lights_frame(&self.encode(), None)
    }
}

fn errors(app: &bevy_app::App) -> Vec<LightingError> {
    app.world().resource::<LightingErrors>().iter().cloned().collect()
}

fn packed(app: &bevy_app::App) -> &lantern::PackedLights {
    app.world().resource::<lantern::PackedLights>()
}

#[test]
fn the_plain_case_lights_its_light() {
    let app = Case::default().run();
    assert!(errors(&app).is_empty(), "{:?}", errors(&app));
    assert_eq!(packed(&app).lights.len(), 1);
}

#[test]
fn finite_values_whose_gpu_record_overflows_are_rejected() {
    let overflow = |case: Case, field: &str| {
        let app = case.run();
        let errs = errors(&app);
        assert!(
            matches!(errs.as_slice(), [LightingError::Overflow { field: f, .. }] if f.contains(field)),
            "{errs:?}"
        );
        assert!(packed(&app).lights.is_empty());
        assert_eq!(app.world().resource::<LightingStats>().lights_invalid, 1);
    };
    // A colour past MAX_COLOR, before the exposure, for every kind.
    let too_large = |case: Case, field: &str| {
        let app = case.run();
        let errs = errors(&app);
        assert!(
            matches!(errs.as_slice(), [LightingError::TooLarge { field: f, limit, .. }]
                if f.contains(field) && *limit == lantern::error::MAX_COLOR),
            "{field}: {errs:?}"
        );
        assert!(packed(&app).lights.is_empty());
        assert_eq!(app.world().resource::<LightingStats>().lights_invalid, 1);
    };
    for kind in [0, 1, 2] {
        // Exposure × colour: 1e11 × 100, past the limit only after the exposure.
        let bright = Case {
            exposure: 100.0,
            diffuse: [1e11; 3],
            light_kind: kind,
            ..Case::default()
        };
        too_large(bright, "exposure");
        let brighter = Case {
            diffuse: [3e38; 3],
            light_kind: kind,
            ..Case::default()
        };
        too_large(brighter, "diffuse");
        // Just under the limit, after the exposure, is accepted.
        let bright = Case {
            exposure: 10.0,
            diffuse: [0.99e11; 3],
            light_kind: kind,
            ..Case::default()
        };
        let app = bright.run();
        assert!(errors(&app).is_empty(), "kind {kind}: {:?}", errors(&app));
    }
    // 1 / range: the smallest subnormal range.
    let tiny = Case {
        range: Some(f32::from_bits(1)),
        ..Case::default()
    };
    overflow(tiny, "range");
    // Camera-relative position: +3e38 − (−3e38).
    let far = Case {
        camera_at: [-3e38, 0.0, 0.0],
        light_at: [3e38, 0.0, 0.0],
        range: Some(1e38),
        diffuse: [1e30; 3],
        ..Case::default()
    };
    let app = far.run();
    // Either not visible or rejected, never packed with an infinite position.
    assert!(
        packed(&app)
            .lights
            .iter()
            .all(|l| l.position.iter().all(|p| p.is_finite()))
    );
}

#[test]
fn cameras_that_cannot_give_a_view_are_reported_and_draw_nothing() {
    for camera in [
        [1.0, 2.0, 1.0],           // far < near: panicked in f32::clamp
        [f32::NAN, 0.1, 100.0],    // NaN field of view
        [1.0, 0.0, 100.0],         // near = 0
        [1.0, 0.1, f32::INFINITY], // infinite far plane
        [4.0, 0.1, 100.0],         // field of view ≥ π
    ] {
        let app = Case {
            camera,
            ..Case::default()
        }
        .run();
        let errs = errors(&app);
        assert!(
            matches!(errs.as_slice(), [LightingError::InvalidCamera { .. }]),
            "{camera:?}: {errs:?}"
        );
        assert!(packed(&app).view.is_none() && packed(&app).lights.is_empty());
    }
    // Extreme but valid: the smallest near plane with the largest far plane
    // (this overflowed an i32 in the cluster tile range). The frame is finite.
    let app = Case {
        camera: [1.0, f32::from_bits(1), 3e38],
        ..Case::default()
    }
    .run();
    assert!(errors(&app).is_empty(), "{:?}", errors(&app));
    assert_eq!(packed(&app).lights.len(), 1);
}

#[test]
fn a_bad_ambient_is_black_and_a_nan_split_depth_the_default() {
    let app = Case {
        ambient: [f32::NAN, 1.0, 1.0],
        first_slice_depth: f32::NAN,
        ..Case::default()
    }
    .run();
    let frame = packed(&app).frame;
    assert_eq!(frame.ambient, [0.0; 3]);
    assert_eq!(frame.first_slice_depth, 5.0);
    assert_eq!(packed(&app).lights.len(), 1);
}

#[test]
fn a_drawable_whose_model_matrix_overflows_is_left_out() {
    let ok = Case {
        object_scale: Some(2.0),
        ..Case::default()
    }
    .run();
    assert_eq!(ok.world().resource::<lantern::DrawList>().objects.len(), 1);
    let huge = Case {
        object_scale: Some(f32::INFINITY),
        ..Case::default()
    }
    .run();
    assert!(huge.world().resource::<lantern::DrawList>().objects.is_empty());
    assert_eq!(huge.world().resource::<LightingStats>().objects_invalid, 1);
    assert!(
        errors(&huge).iter().any(|e| matches!(
            e,
            LightingError::NonFinite {
                field: "GlobalTransform",
                ..
            }
        )),
        "{:?}",
        errors(&huge)
    );
}

/// This was a gap: every value here is finite, but a light of 1e30 on a
/// material of 1e30 overflowed f32 in the shader (1e60) and the pixel was
/// +Inf. The magnitude limits (`MAX_COLOR`, `MAX_DISTANCE`) now reject the
/// light and the material with `TooLarge`, and the frame has no Inf pixel.
#[test]
fn finite_products_that_would_overflow_a_pixel_are_rejected() {
    let Some(ctx) = gpu() else { return };
    let mut e = Encoder::default();
    e.byte(1 | 1 << 3);
    e.f32s(&[1.0, 1e-3]).byte(7).byte(3).byte(3).byte(3).f32s(&[5.0]);
    e.f32s(&[0.0; 3])
        .f32s(&[1.0, 0.1, 100.0])
        .byte(0)
        .f32s(&[0.0, 0.0, 5.0]);
    e.byte(1)
        .byte(0)
        .f32s(&[1e30; 6])
        .f32s(&[0.1, 0.5])
        .f32s(&[0.0, 0.0, 1.0]);
    e.byte(0).f32s(&[1e30; 9]).f32s(&[1.0]).f32s(&[0.0, 0.0, 0.0]);
    // The frame itself asserts no NaN or Inf pixel.
    let app = fuzz::run_lights_frame(&e.0, Some(&ctx));
    let errs = errors(&app);
    let too_large = errs
        .iter()
        .filter(|e| matches!(e, LightingError::TooLarge { .. }))
        .count();
    assert!(too_large >= 2, "the light and the material are rejected: {errs:?}");
}
