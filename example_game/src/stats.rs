//! Per-frame timings: each of Lantern's stages (from
//! [`LightingStats::timings`](lantern::LightingStats)) and the whole frame,
//! summarised as median and 99th percentile.

use lantern::StageTimings;
use std::time::Duration;

/// One frame's timings.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameSample {
    /// Lantern's stages.
    pub stages: StageTimings,
    /// The whole frame: `App::update()` plus waiting for the GPU to finish it.
    pub frame: Duration,
    /// Lights in view, kept, and cluster-light pairs this frame.
    pub lights: [usize; 3],
}

/// The timings of a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Timings {
    /// Every frame, in order.
    pub samples: Vec<FrameSample>,
}

/// A row of the summary: name, median and p99 in milliseconds.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// What was timed.
    pub name: &'static str,
    /// Median, ms.
    pub median_ms: f64,
    /// 99th percentile, ms.
    pub p99_ms: f64,
}

/// The `q`-quantile (0..=1) of `values` by the nearest-rank method; 0 for no values.
pub fn quantile(values: &mut [f64], q: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    let rank = (q.clamp(0.0, 1.0) * values.len() as f64).ceil() as usize;
    values[rank.clamp(1, values.len()) - 1]
}

impl Timings {
    /// Records a frame.
    pub fn push(&mut self, stages: StageTimings, frame: Duration, lights: [usize; 3]) {
        self.samples.push(FrameSample { stages, frame, lights });
    }

    /// Median over the frames of the lights in view, kept, and cluster-light pairs.
    pub fn median_lights(&self) -> [usize; 3] {
        [0, 1, 2].map(|k| {
            let mut v: Vec<f64> = self.samples.iter().map(|s| s.lights[k] as f64).collect();
            quantile(&mut v, 0.5) as usize
        })
    }

    /// Median and p99 of each stage, of the four light stages together, and of the frame.
    pub fn summary(&self) -> Vec<Row> {
        type Pick = (&'static str, fn(&FrameSample) -> Duration);
        let pick: [Pick; 8] = [
            ("cull", |s| s.stages.cull),
            ("rank", |s| s.stages.rank),
            ("assign", |s| s.stages.assign),
            ("pack", |s| s.stages.pack),
            ("objects", |s| s.stages.objects),
            ("render (CPU)", |s| s.stages.render),
            ("lights (4 stages)", |s| s.stages.lights()),
            ("frame", |s| s.frame),
        ];
        pick.iter()
            .map(|(name, f)| {
                let mut v: Vec<f64> = self.samples.iter().map(|s| f(s).as_secs_f64() * 1e3).collect();
                Row {
                    name,
                    median_ms: quantile(&mut v, 0.5),
                    p99_ms: quantile(&mut v, 0.99),
                }
            })
            .collect()
    }

    /// The summary as a table.
    pub fn table(&self) -> String {
        let mut s = format!("{:<20} {:>10} {:>10}\n", "stage", "median ms", "p99 ms");
        for r in self.summary() {
            s += &format!("{:<20} {:>10.3} {:>10.3}\n", r.name, r.median_ms, r.p99_ms);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_quantiles() {
        let mut v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(quantile(&mut v, 0.5), 50.0);
        assert_eq!(quantile(&mut v, 0.99), 99.0);
        assert_eq!(quantile(&mut v, 1.0), 100.0);
        assert_eq!(quantile(&mut [], 0.5), 0.0);
        let mut one = [7.0];
        assert_eq!(quantile(&mut one, 0.99), 7.0);
    }

    #[test]
    fn summary_has_every_stage() {
        let mut t = Timings::default();
        for ms in [1u64, 2, 3] {
            let d = Duration::from_millis(ms);
            let stages = StageTimings {
                cull: d,
                rank: d,
                assign: d,
                pack: d,
                objects: d,
                render: d,
                ..Default::default()
            };
            t.push(stages, d * 10, [ms as usize; 3]);
        }
        let rows = t.summary();
        assert_eq!(rows.len(), 8);
        assert_eq!(rows[7].median_ms, 20.0);
        assert_eq!(rows[6].p99_ms, 12.0);
        assert_eq!(t.median_lights(), [2, 2, 2]);
    }
}
