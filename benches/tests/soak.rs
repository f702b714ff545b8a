//! The soak's short form: 2,000 frames of 10,000 moving lights over budget
//! with lights, meshes, textures and a glTF scene spawned and removed as they
//! go (see `lantern_benches::soak`). One test in its own binary, so the RSS
//! it measures is its own.

use lantern_benches::soak::{self, SoakConfig};

#[test]
fn two_thousand_frames_leak_nothing_and_stay_consistent() {
    let ctx = lantern_tests::require_gpu!();
    let cfg = SoakConfig::short();
    let report = soak::run(&ctx, &cfg, |f| {
        if f % 500 == 0 {
            eprintln!("soak: frame {f}");
        }
    })
    .expect("soak runs");
    report.print(&cfg);
    assert_eq!(report.inconsistent_frames, 0, "{:?}", report.first_problem);
    assert_eq!(report.non_finite_pixels, 0);
    assert_eq!(report.dark_readbacks, 0);
    assert_eq!(
        report.frames_over_budget, cfg.frames,
        "the budget is exceeded every frame"
    );
    assert_eq!(report.lights_churned, cfg.frames as u64 * cfg.churn as u64);
    assert_eq!(report.gltf_loads, cfg.frames / cfg.period);
    // Same phase of the cycle (same size, the period's scene loaded): same GPU memory.
    assert_eq!(report.gpu_last, report.gpu_warm, "GPU memory drifted");
    assert!(
        report.gpu_max_after_warmup <= report.gpu_max_warmup,
        "GPU memory grew after the warm-up: {} > {}",
        report.gpu_max_after_warmup,
        report.gpu_max_warmup
    );
    let limit = 8 * 1024 * 1024;
    assert!(
        report.rss_growth() <= limit,
        "RSS grew {} bytes from frame {} to the last",
        report.rss_growth(),
        cfg.warmup
    );
    lantern_tests::validation::assert_no_errors();
}
