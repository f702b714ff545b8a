//! The speed-against-error report's code on tiny sweeps (small images, one
//! timed frame): the CSV has every column and finite values, the exact
//! configuration is exact to f32, and the error behaves as theory says it
//! must: it never falls as `E_min` rises (budget not binding) or as the
//! budget N falls (`E_min` fixed). No timing is asserted.

use lantern_benches::report::{self, Budget, CSV_COLUMNS, Config, SceneBench, Sweep};
use lantern_benches::scenes::ReportScene;
use lantern_tests::require_gpu;

const SIZE: (u32, u32) = (96, 54);

/// The accuracy target of docs/LIGHTING.md: max abs error ≤ 1e-3 · max(1, |ref|).
const TARGET: f64 = 1e-3;

/// Lets `later` fall below `earlier` by no more than f32 noise.
fn not_below(later: f64, earlier: f64) -> bool {
    later >= earlier - (1e-6 + 1e-5 * earlier)
}

#[test]
fn tiny_sweep_writes_a_complete_csv_and_the_exact_point_is_exact() {
    let ctx = require_gpu!();
    let mut points = Vec::new();
    for scene in [ReportScene::FewLarge, ReportScene::LampRoom] {
        let p = report::run_scene(&ctx, scene, SIZE, &Sweep::tiny(), |_| {}).unwrap();
        let exact = p.iter().find(|p| p.knob == "exact").unwrap();
        let e = &exact.m.errors;
        println!("{}: exact {e:?}", scene.name());
        assert!(e.pixels > 500, "{}: nothing drawn", scene.name());
        assert!(e.max_rel <= TARGET, "{}: exact max rel {}", scene.name(), e.max_rel);
        if scene == ReportScene::FewLarge {
            // Colours of order 1 here: an absolute RMSE bound means something.
            // (The lamp room is HDR, photometric: its absolute RMSE scales with values of ~30.)
            assert!(e.rmse <= 1e-6, "exact RMSE {}", e.rmse);
        }
        assert!(p.iter().any(|p| p.pareto), "a Pareto front");
        for knob in [
            "E_min", "budget N", "oracle N", "grid", "shading", "pipeline", "default",
        ] {
            assert!(p.iter().any(|p| p.knob == knob), "{}: no {knob} point", scene.name());
        }
        // Every specialization point is exact too: forcing a feature on does not change the image.
        for q in p.iter().filter(|p| p.knob == "pipeline" || p.knob == "grid") {
            assert!(
                q.m.errors.max_rel <= TARGET,
                "{} {}: {:?}",
                q.knob,
                q.setting,
                q.m.errors
            );
        }
        points.extend(p);
    }
    let csv = report::to_csv(&points);
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header, CSV_COLUMNS);
    for required in [
        "scene",
        "knob",
        "cpu_lights_us",
        "frame_ms",
        "frame_min_ms",
        "lights_per_px",
        "max_abs",
        "rmse",
        "psnr_db",
    ] {
        assert!(header.contains(&required), "{required}");
    }
    for required in ["flip_mean", "flip_p99", "nan_inf"] {
        assert!(header.contains(&required), "{required}");
    }
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), points.len());
    let numeric = [
        "e_min",
        "visible",
        "kept",
        "cpu_lights_us",
        "cpu_render_us",
        "frame_ms",
        "frame_min_ms",
        "lights_per_px",
        "max_abs",
        "max_rel",
        "rmse",
        "psnr_db",
        "flip_mean",
        "flip_p99",
        "nan_inf",
    ];
    for row in &rows {
        assert_eq!(row.len(), header.len(), "{row:?}");
        for name in numeric {
            let v: f64 = row[header.iter().position(|h| *h == name).unwrap()]
                .parse()
                .unwrap_or_else(|_| panic!("{name} in {row:?}"));
            assert!(v.is_finite() && v >= 0.0, "{name} = {v} in {row:?}");
        }
        assert_eq!(
            row[header.iter().position(|h| *h == "nan_inf").unwrap()],
            "0",
            "{row:?}"
        );
    }
}

#[test]
fn error_never_falls_as_e_min_rises_or_the_budget_shrinks() {
    let ctx = require_gpu!();
    let mut bench = SceneBench::new(&ctx, ReportScene::FewLarge, SIZE, 1).unwrap();
    let exact = bench.measure(&Config::exact()).unwrap();
    let visible = exact.visible;
    assert_eq!(visible, 8);
    // E_min up, every light kept.
    let mut last = exact.errors;
    for e_min in [1e-5, 1e-4, 1e-3, 1e-2, 3e-2, 1e-1, 3e-1] {
        let m = bench
            .measure(&Config {
                e_min,
                ..Config::exact()
            })
            .unwrap();
        let e = m.errors;
        println!("E_min {e_min:.0e}: max {:.3e} rmse {:.3e}", e.max_abs, e.rmse);
        assert_eq!(m.kept, visible, "the budget must not bind");
        assert!(
            not_below(e.max_abs, last.max_abs),
            "E_min {e_min}: max {} < {}",
            e.max_abs,
            last.max_abs
        );
        assert!(
            not_below(e.rmse, last.rmse),
            "E_min {e_min}: rmse {} < {}",
            e.rmse,
            last.rmse
        );
        last = e;
    }
    assert!(last.max_abs > 1e-2, "the largest E_min must cut visibly: {last:?}");
    // N down at a fixed E_min, with the estimator's and with the oracle's choice.
    for oracle in [false, true] {
        let mut last = exact.errors;
        for n in (1..=visible).rev() {
            let budget = if oracle {
                Budget::Oracle(n)
            } else {
                Budget::Estimator(n)
            };
            let m = bench
                .measure(&Config {
                    budget,
                    e_min: 1e-3,
                    ..Config::exact()
                })
                .unwrap();
            let e = m.errors;
            println!("{budget:?}: max {:.3e} rmse {:.3e}", e.max_abs, e.rmse);
            assert_eq!(m.kept, n);
            assert!(
                not_below(e.max_abs, last.max_abs),
                "{budget:?}: max {} < {}",
                e.max_abs,
                last.max_abs
            );
            assert!(
                not_below(e.rmse, last.rmse),
                "{budget:?}: rmse {} < {}",
                e.rmse,
                last.rmse
            );
            last = e;
        }
    }
}

#[test]
fn the_oracle_is_never_worse_than_the_estimator_in_summed_error() {
    // The oracle keeps the lights with the largest exact summed contribution,
    // so what it drops sums to the least: its mean error (the dropped sum over
    // the pixels) is never above the estimator's at the same N.
    let ctx = require_gpu!();
    let mut bench = SceneBench::new(&ctx, ReportScene::FewLarge, SIZE, 1).unwrap();
    bench.measure(&Config::exact()).unwrap();
    for n in [1, 2, 4, 6] {
        let est = bench
            .measure(&Config {
                budget: Budget::Estimator(n),
                ..Config::exact()
            })
            .unwrap();
        let ora = bench
            .measure(&Config {
                budget: Budget::Oracle(n),
                ..Config::exact()
            })
            .unwrap();
        let mean = |m: &report::Measurement| m.errors.mean_abs;
        println!(
            "N={n}: mean abs error estimator {:.4e}, oracle {:.4e}",
            mean(&est),
            mean(&ora)
        );
        // (Terminator pixels are left out of both means; they are few and dim, hence the 0.1% slack.)
        assert!(mean(&ora) <= mean(&est) * (1.0 + 1e-3) + 1e-9, "N={n}");
    }
}
