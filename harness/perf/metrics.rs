//! The rows each of perf's measurements gives (docs/perf.md): a run at one worker count, the
//! engine floor, the export and a fresh worker's first scene, with the targets they are judged
//! against. The fold's rows are `cloth_cost.rs`'s, the controllers' `controller_cost.rs`'s and the
//! plugin call's `criterion.rs`'s.

use std::collections::BTreeMap;

use super::bare_engine::BareEngineSummary;
use super::first_scene::FirstScene;
use super::row::Row;
use crate::episode::stages::{ENGINE_STAGES, STAGES};
use crate::results::record::EpisodeRecord;
use crate::run::runner::RunOutcome;

/// The targets (docs/perf.md): the full benchmark's wall time at `FULL_RUN_JOBS` workers, the
/// harness's own overhead, the speed-up of a second worker, a worker's peak memory, episodes over
/// their engine floor and a fresh worker's first scene from the template cache.
pub const FULL_RUN_TARGET_S: f64 = 45.0;
pub const FULL_RUN_JOBS: u32 = 2;
pub const OVERHEAD_TARGET: f64 = 0.15;
pub const SPEEDUP_TARGET: f64 = 1.8;
pub const RSS_TARGET_MB: f64 = 600.0;
pub const EPISODE_OVER_FLOOR_TARGET: f64 = 1.5;
pub const FIRST_SCENE_TARGET_S: f64 = 0.15;
/// The dataset export's throughput, at `EXPORT_JOBS` workers.
pub const EXPORT_TARGET_CLIPS_PER_S: f64 = 20.0;
pub const EXPORT_JOBS: u32 = 2;
/// The full benchmark: 18 tasks × 10 trials.
const FULL_EPISODES: usize = 180;

/// A dataset export's speed. perf does not import the dataset layer, so `perf`'s caller makes the
/// export (the CLI's `export`, the same code as `flowbench export`) and hands over what it measured.
pub struct ExportSpeed {
    pub jobs: u32,
    /// Clips made, in `wall_s` seconds.
    pub clips: usize,
    pub wall_s: f64,
    /// The workers' time per clip by stage (`scene`, `pose`, `scan`, `labels`), ms.
    pub ms_per_clip: Vec<(&'static str, f64)>,
}

/// Summed stage ms and policy steps over the records.
fn stage_totals(records: &[EpisodeRecord]) -> (BTreeMap<String, f64>, f64, f64) {
    let mut ms: BTreeMap<String, f64> = STAGES.iter().map(|s| (s.to_string(), 0.0)).collect();
    for r in records {
        for (k, v) in &r.stage_wall_ms {
            *ms.entry(k.clone()).or_insert(0.0) += v;
        }
    }
    let steps: f64 = records.iter().map(|r| f64::from(r.steps)).sum();
    let wall_ms: f64 = records.iter().map(|r| r.wall_time_s * 1e3).sum();
    (ms, steps, wall_ms)
}

/// The full benchmark's wall time, only for a run of the full benchmark; its target is for
/// `FULL_RUN_JOBS` workers, the row is there at every worker count.
pub fn full_run_row(jobs: u32, episodes: usize, wall_s: f64) -> Option<Row> {
    let row = Row::new("full_run_wall_s", Some(jobs), wall_s, "s");
    (episodes == FULL_EPISODES).then(|| if jobs == FULL_RUN_JOBS { row.target("<=", FULL_RUN_TARGET_S) } else { row })
}

/// The metrics of one run at `jobs` workers.
pub fn run_rows(jobs: u32, outcome: &RunOutcome, records: &[EpisodeRecord]) -> Vec<Row> {
    let j = Some(jobs);
    let n = records.len() as f64;
    let mut rows = vec![
        Row::new("episodes", j, n, "episodes"),
        Row::new("successes", j, records.iter().filter(|r| r.success).count() as f64, "episodes"),
        Row::new("wall_s", j, outcome.wall_s, "s"),
        Row::new("episodes_per_s", j, n / outcome.wall_s, "1/s"),
        Row::new("worker_cpu_s", j, outcome.worker_cpu_s, "s"),
        // Cores the workers actually got: on a shared machine, less than --jobs.
        Row::new("cores_used", j, outcome.worker_cpu_s / outcome.wall_s, "cores"),
        Row::new("worker_restarts", j, outcome.workers.iter().map(|w| w.restarts).sum::<usize>() as f64, "restarts"),
        Row::new("peak_rss_per_worker_mb", j, outcome.workers.iter().map(|w| w.peak_rss_kb).max().unwrap_or(0) as f64 / 1024.0, "MB")
            .target("<=", RSS_TARGET_MB),
    ];
    rows.extend(full_run_row(jobs, records.len(), outcome.wall_s));
    rows.extend(prepass_rows(jobs, outcome));
    let (ms, steps, wall_ms) = stage_totals(records);
    for s in STAGES {
        rows.push(Row::new(format!("stage_ms_per_step.{s}"), j, ms[s] / steps.max(1.0), "ms"));
    }
    for s in STAGES {
        rows.push(Row::new(format!("stage_share.{s}"), j, 100.0 * ms[s] / wall_ms.max(1e-9), "%"));
    }
    let engine: f64 = ENGINE_STAGES.iter().map(|s| ms[*s]).sum();
    rows.push(Row::new("policy_steps_per_episode", j, steps / n.max(1.0), "steps"));
    rows.push(Row::new("episode_wall_s_mean", j, wall_ms / 1e3 / n.max(1.0), "s"));
    rows.push(Row::new("overhead_over_engine", j, ms["other"] / engine.max(1e-9), "ratio").target("<=", OVERHEAD_TARGET));
    // Everything that is neither the engine nor the model: the harness's own pipeline.
    let harness: f64 = ["cloud", "reference", "kabsch", "ik", "ruckig", "other"].iter().map(|s| ms[*s]).sum();
    rows.push(Row::new("harness_over_engine", j, harness / engine.max(1e-9), "ratio"));
    // How much of the workers' time went into episodes (the rest: start-up, the protocol, idle
    // slots at the end of the run).
    let slots = outcome.workers.len().max(1) as f64;
    rows.push(Row::new("worker_busy_share", j, 100.0 * wall_ms / 1e3 / (outcome.wall_s * slots), "%"));
    rows
}

/// The scene-template pre-pass of a run (in its `wall_s`, not in the workers' peak), and the
/// scenes its workers still compiled: no targets, an account of where a cold cache's cost went.
fn prepass_rows(jobs: u32, outcome: &RunOutcome) -> Vec<Row> {
    let j = Some(jobs);
    let compiled: u64 = outcome.workers.iter().map(|w| w.scenes.compiled).sum();
    let mut rows = vec![Row::new("worker_scenes_compiled", j, compiled as f64, "scenes")];
    if let Some(p) = &outcome.prepass {
        rows.push(Row::new("template_prepass_s", j, p.wall_s, "s"));
        rows.push(Row::new("template_prepass_compiled", j, p.compiled as f64, "scenes"));
        rows.push(Row::new("template_prepass_peak_mb", j, p.peak_rss_kb as f64 / 1024.0, "MB"));
    }
    rows
}

/// The floor's rows (docs/perf.md): per-step and per-frame costs in the episodes and on the bare
/// engine, their ratios, and episode / floor against its target.
pub fn bare_engine_rows(f: &BareEngineSummary) -> Vec<Row> {
    vec![
        Row::new("floor_episodes", None, f.episodes as f64, "episodes"),
        Row::new("physics_us_per_step.episode", None, f.physics_us_harness, "us"),
        Row::new("physics_us_per_step.in_engine", None, f.physics_us_in_engine, "us"),
        Row::new("physics_us_per_step.floor", None, f.physics_us_bare, "us"),
        Row::new("physics_us_per_step.floor.last_state", None, f.physics_us_bare_last_state, "us"),
        Row::new("physics_over_floor", None, f.physics_over_floor(), "ratio"),
        Row::new("render_ms_per_frame.episode", None, f.render_ms_harness, "ms"),
        Row::new("render_ms_per_frame.floor", None, f.render_ms_bare, "ms"),
        Row::new("render_over_floor", None, f.render_over_floor(), "ratio"),
        Row::new("episode_over_floor", None, f.episode_over_floor, "ratio").target("<=", EPISODE_OVER_FLOOR_TARGET),
        Row::new("episode_over_floor.trial0", None, f.first_trial_over_floor, "ratio"),
        Row::new("episode_over_floor.last_state", None, f.episode_over_last_state_floor, "ratio"),
    ]
}

/// The export's rows: clips per second against its target at `EXPORT_JOBS` workers, and the
/// workers' time per clip by stage, which the miss line reads.
pub fn export_rows(e: &ExportSpeed) -> Vec<Row> {
    let rate = Row::new("export_clips_per_s", Some(e.jobs), e.clips as f64 / e.wall_s.max(1e-9), "1/s");
    let mut rows = vec![
        Row::new("export_clips", Some(e.jobs), e.clips as f64, "clips"),
        if e.jobs == EXPORT_JOBS { rate.target(">=", EXPORT_TARGET_CLIPS_PER_S) } else { rate },
    ];
    rows.extend(e.ms_per_clip.iter().map(|(stage, ms)| Row::new(format!("export_ms_per_clip.{stage}"), Some(e.jobs), *ms, "ms")));
    rows
}

/// A fresh worker's first scene with an empty template cache and with a filled one, the latter
/// against its target.
pub fn first_scene_rows(f: &FirstScene) -> Vec<Row> {
    vec![
        Row::new("first_scene_s.cold", None, f.cold_s, "s"),
        Row::new("first_scene_s.warm", None, f.warm_s, "s").target("<=", FIRST_SCENE_TARGET_S),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_full_run_is_judged_only_when_it_ran_at_two_workers() {
        assert_eq!(full_run_row(2, 179, 30.0), None, "not the full benchmark: no row");
        let two = full_run_row(2, 180, 50.0).unwrap();
        assert_eq!((two.target, two.met()), (Some(("<=", 45.0)), Some(false)));
        assert_eq!(full_run_row(2, 180, 44.0).unwrap().met(), Some(true));
        let one = full_run_row(1, 180, 40.0).unwrap();
        assert_eq!((one.value, one.met()), (40.0, None));
    }

    #[test]
    fn the_export_is_judged_at_two_workers_only() {
        let speed = |jobs| ExportSpeed { jobs, clips: 72, wall_s: 12.0, ms_per_clip: vec![("scene", 120.0), ("scan", 180.0)] };
        let rows = export_rows(&speed(2));
        let rate = rows.iter().find(|r| r.metric == "export_clips_per_s").unwrap();
        assert_eq!((rate.value, rate.met()), (6.0, Some(false)));
        assert_eq!(rows.iter().filter(|r| r.metric.starts_with("export_ms_per_clip.")).count(), 2);
        assert!(export_rows(&speed(1)).iter().all(|r| r.target.is_none()));
    }

    #[test]
    fn the_floor_rows_carry_the_ratios_and_one_target() {
        let f = BareEngineSummary {
            episodes: 3,
            physics_us_harness: 114.0,
            physics_us_in_engine: 100.0,
            physics_us_bare: 80.0,
            physics_us_bare_last_state: 70.0,
            render_ms_harness: 40.0,
            render_ms_bare: 32.0,
            episode_over_floor: 1.4,
            first_trial_over_floor: 1.9,
            episode_over_last_state_floor: 1.6,
            gap_ms: Vec::new(),
        };
        let rows = bare_engine_rows(&f);
        let get = |m: &str| rows.iter().find(|r| r.metric == m).unwrap();
        assert!((get("physics_over_floor").value - 1.425).abs() < 1e-12);
        assert_eq!(get("physics_us_per_step.in_engine").value, 100.0);
        assert!((get("render_over_floor").value - 1.25).abs() < 1e-12);
        assert_eq!(get("episode_over_floor").met(), Some(true));
        assert_eq!((get("episode_over_floor.trial0").value, get("episode_over_floor.trial0").met()), (1.9, None));
        assert_eq!((get("episode_over_floor.last_state").value, get("episode_over_floor.last_state").met()), (1.6, None));
        assert_eq!(rows.iter().filter(|r| r.target.is_some()).count(), 1);
    }
}
