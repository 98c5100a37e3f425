//! Per-stage wall-clock timings of one episode (the record's `stage_wall_ms`): where the time
//! goes, for `flowbench perf`. Timings only: nothing ever decides on them.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// The stages, in pipeline order. Together they add up to the episode's wall time: `other` is
/// what no named stage covers (the judge, the engine's state reads, the harness's own glue).
pub const STAGES: [&str; 10] = ["scene", "render", "cloud", "reference", "model", "kabsch", "ik", "ruckig", "physics", "other"];

/// The engine's own work; the rest of an episode is the model's and the harness's.
pub const ENGINE_STAGES: [&str; 3] = ["scene", "render", "physics"];

/// Accumulated seconds per stage.
#[derive(Debug, Default, Clone)]
pub struct Stages {
    seconds: BTreeMap<&'static str, f64>,
}

impl Stages {
    pub fn add(&mut self, stage: &'static str, seconds: f64) {
        debug_assert!(STAGES.contains(&stage), "unknown stage {stage}");
        *self.seconds.entry(stage).or_insert(0.0) += seconds.max(0.0);
    }

    /// Runs `f`, adding its wall time to `stage`.
    pub fn time<R>(&mut self, stage: &'static str, f: impl FnOnce() -> R) -> R {
        let started = Instant::now();
        let r = f();
        self.add(stage, started.elapsed().as_secs_f64());
        r
    }

    /// Every stage in ms (zeros included, so the keys are stable), with `other` the part of
    /// `total` that no named stage covers.
    pub fn into_ms(self, total: Duration) -> BTreeMap<String, f64> {
        let named: f64 = self.seconds.iter().filter(|(k, _)| **k != "other").map(|(_, v)| v).sum();
        let mut out: BTreeMap<String, f64> =
            STAGES.iter().map(|s| (s.to_string(), 1e3 * self.seconds.get(s).copied().unwrap_or(0.0))).collect();
        out.insert("other".into(), 1e3 * (total.as_secs_f64() - named).max(0.0));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stages_add_up_to_the_total() {
        let mut s = Stages::default();
        s.add("render", 0.25);
        s.add("render", 0.25);
        s.add("physics", 1.0);
        let ms = s.into_ms(Duration::from_secs(2));
        assert_eq!(ms.len(), STAGES.len());
        assert_eq!((ms["render"], ms["physics"], ms["other"], ms["model"]), (500.0, 1000.0, 500.0, 0.0));
    }
}
