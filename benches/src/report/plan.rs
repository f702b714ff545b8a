//! Which points a scene's sweep measures after its exact point.

use super::{Budget, Config, Sweep};
use crate::scenes::ReportScene;
use bevy_app::App;
use lantern::prelude::*;
use lantern::render::ForcedFeatures;
use lantern::{DrawList, PackedLights};

fn grid_name(g: &ClusterGrid) -> String {
    format!("{}x{}x{}", g.x, g.y, g.z)
}

/// Which `HAS_*` flags the exact frame could leave out somewhere: a light
/// kind it does not hold, the specular term if some draw has `k_s = 0`, the
/// texture if some draw is untextured. Specializing any other flag changes no pipeline.
pub(super) fn specializable(app: &App) -> Vec<(&'static str, ForcedFeatures)> {
    let world = app.world();
    let kinds = world.resource::<PackedLights>().kinds;
    let draws = world.resource::<DrawList>();
    let matte = draws.objects.iter().any(|o| o.k_s.iter().all(|&k| k <= 0.0));
    let untextured = draws
        .entities
        .iter()
        .any(|&e| world.get::<lantern::BaseColorTexture>(e).is_none());
    let all = ForcedFeatures::ALL;
    let mut out = Vec::new();
    let mut push = |needed_everywhere: bool, name, f| {
        if !needed_everywhere {
            out.push((name, f));
        }
    };
    push(
        kinds.directional,
        "HAS_DIRECTIONAL",
        ForcedFeatures {
            directional: false,
            ..all
        },
    );
    push(kinds.point, "HAS_POINT", ForcedFeatures { point: false, ..all });
    push(kinds.spot, "HAS_SPOT", ForcedFeatures { spot: false, ..all });
    push(!matte, "HAS_SPECULAR", ForcedFeatures { specular: false, ..all });
    push(!untextured, "HAS_TEXTURE", ForcedFeatures { texture: false, ..all });
    out
}

/// The points to measure on a scene after its exact point, given its
/// visible light count and which pipeline flags it can specialize.
pub fn plan(
    scene: ReportScene,
    visible: usize,
    flags: &[(&'static str, ForcedFeatures)],
    sweep: &Sweep,
) -> Vec<(&'static str, String, Config)> {
    let exact = Config::exact();
    let mut out = Vec::new();
    let e_mins: Vec<f32> = if scene.has_unranged_lights() {
        sweep.e_mins.clone()
    } else {
        sweep.e_mins.iter().copied().reduce(f32::max).into_iter().collect()
    };
    for &e_min in &e_mins {
        out.push(("E_min", format!("{e_min:.0e}"), Config { e_min, ..exact }));
    }
    let mut budgets: Vec<usize> = sweep.budget_divisors.iter().map(|d| (visible / d).max(1)).collect();
    budgets.dedup();
    budgets.retain(|&n| n < visible);
    for &n in &budgets {
        let setting = format!("N={n} of {visible}");
        let budget = Budget::Estimator(n);
        out.push(("budget N", setting.clone(), Config { budget, ..exact }));
        let budget = Budget::Oracle(n);
        out.push(("oracle N", setting, Config { budget, ..exact }));
    }
    for g in &sweep.grids {
        out.push(("grid", grid_name(g), Config { grid: *g, ..exact }));
    }
    for &t in &sweep.tessellations {
        if t > 0 {
            let c = Config {
                tessellation: t,
                ..exact
            };
            out.push(("shading", format!("per-pixel L{t}"), c));
        }
        let shading = ShadingMode::PerVertex;
        let c = Config {
            tessellation: t,
            shading,
            ..exact
        };
        out.push(("shading", format!("per-vertex L{t}"), c));
    }
    if sweep.specialization {
        let forced = ForcedFeatures::ALL;
        out.push((
            "pipeline",
            "generic (every HAS_* on)".into(),
            Config { forced, ..exact },
        ));
        for &(name, forced) in flags {
            out.push((
                "pipeline",
                format!("generic but {name} specialized"),
                Config { forced, ..exact },
            ));
        }
    }
    if scene.has_unranged_lights() {
        let mut pair_budgets: Vec<usize> = [2, 4].iter().map(|d| (visible / d).max(1)).collect();
        pair_budgets.dedup();
        for &e_min in &sweep.pair_e_mins {
            for &n in &pair_budgets {
                if n < visible {
                    let c = Config {
                        e_min,
                        budget: Budget::Estimator(n),
                        ..exact
                    };
                    out.push(("E_min × N", format!("{e_min:.0e} N={n}"), c));
                }
            }
        }
    }
    out.push(("default", "LightingSettings::default()".into(), Config::defaults()));
    // The exact configuration again, measured last: the gap to the first is the timing noise.
    out.push(("repeat", "exact, timed again last".into(), exact));
    out
}
