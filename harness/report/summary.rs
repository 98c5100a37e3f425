//! Per-task and overall success rates with Wilson intervals and failure counts, from episode records.

use std::collections::{BTreeMap, BTreeSet};

use serde::{Deserialize, Serialize};

use crate::judge::failure::FailureLabel;
use crate::report::paper::{paper_index, PAPER};
use crate::report::stats::{wilson_interval, Z95};
use crate::results::record::EpisodeRecord;

/// The label counted for a failed episode that carries none. The closed set has no such label:
/// it is a harness bug, and counting it keeps `failures` summing to `trials − successes` so the
/// bug shows in the table instead of vanishing.
pub const UNLABELLED: &str = "unlabelled";

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskSummary {
    pub task: String,
    pub trials: u32,
    pub successes: u32,
    pub rate: f64,
    /// 95% Wilson interval of `rate`.
    pub ci_low: f64,
    pub ci_high: f64,
    /// Failure label → episodes.
    pub failures: BTreeMap<String, u32>,
    /// Policy steps, median over all trials.
    pub median_steps: f64,
    /// Mean of the finite end-of-episode measures; `None` when no episode recorded one.
    pub mean_measure: Option<f64>,
    /// Any trial ran with the weld-assisted grasp.
    pub assisted_grasp: bool,
    /// Flow accuracy against the oracle, cm: the mean of the episodes' ADE, FDE and minADE
    /// (episodes without a valid prediction left out); `None` when no episode has one.
    pub ade_cm: Option<f64>,
    pub fde_cm: Option<f64>,
    pub min_ade_cm: Option<f64>,
    /// Tracking error (commanded vs reached TCP), median over every policy step of every trial;
    /// `None` when no step moved the arm.
    #[serde(default)]
    pub median_track_err_mm: Option<f64>,
    #[serde(default)]
    pub median_track_err_deg: Option<f64>,
}

/// All counted trials pooled.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Overall {
    pub trials: u32,
    pub successes: u32,
    /// 0 when there are no trials.
    pub rate: f64,
    pub ci_low: f64,
    pub ci_high: f64,
    /// The mean over all counted episodes that have one (not over tasks).
    pub ade_cm: Option<f64>,
    pub fde_cm: Option<f64>,
    pub min_ade_cm: Option<f64>,
}

/// Wall time of the model's calls over the whole run, ms.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Latency {
    pub calls: u32,
    pub median_ms: f64,
    pub p95_ms: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Counted tasks, in the paper's order, then any others sorted by id.
    pub tasks: Vec<TaskSummary>,
    pub overall: Overall,
    /// Mean of the per-task rates: the paper's overall figure is this, not the pooled rate
    /// (the two agree only when every task has the same number of trials). 0 with no tasks.
    pub mean_task_rate: f64,
    /// `model_error` episodes, kept apart because they point at the model plugin, not the policy.
    pub model_errors: u32,
    /// `grasp_disturbed` episodes, kept apart because they are the harness's fault: its scripted
    /// grasp phase moved the task measure. They count as failures in every rate (absent in
    /// summaries written before the label existed).
    #[serde(default)]
    pub grasp_disturbed: u32,
    /// Failure label → episodes over all counted tasks.
    pub failures: BTreeMap<String, u32>,
    /// Tasks unsupported on this backend: shown as n/a, never counted. Same order as `tasks`.
    pub na_tasks: Vec<String>,
    /// `None` when the model was never called.
    pub model_latency: Option<Latency>,
    /// Tracking error, median over every policy step of every counted episode.
    #[serde(default)]
    pub median_track_err_mm: Option<f64>,
    #[serde(default)]
    pub median_track_err_deg: Option<f64>,
}

/// Orders task ids the way every report does: the paper's table order, then the rest by id.
pub fn task_order(a: &str, b: &str) -> std::cmp::Ordering {
    let key = |t: &str| (paper_index(t).unwrap_or(PAPER.len()), t.to_string());
    key(a).cmp(&key(b))
}

fn median(mut xs: Vec<f64>) -> f64 {
    if xs.is_empty() {
        return 0.0;
    }
    xs.sort_by(f64::total_cmp);
    let n = xs.len();
    if n % 2 == 1 {
        xs[n / 2]
    } else {
        0.5 * (xs[n / 2 - 1] + xs[n / 2])
    }
}

/// The `q`-quantile (0..=1) by the nearest-rank rule: a value that occurred, never interpolated.
fn quantile(mut xs: Vec<f64>, q: f64) -> f64 {
    if xs.is_empty() {
        return 0.0;
    }
    xs.sort_by(f64::total_cmp);
    let rank = (q * xs.len() as f64).ceil() as usize;
    xs[rank.clamp(1, xs.len()) - 1]
}

/// The mean of `field` over the episodes that have it.
fn mean_of(eps: &[&EpisodeRecord], field: impl Fn(&EpisodeRecord) -> Option<f64>) -> Option<f64> {
    let xs: Vec<f64> = eps.iter().filter_map(|r| field(r)).filter(|x| x.is_finite()).collect();
    (!xs.is_empty()).then(|| xs.iter().sum::<f64>() / xs.len() as f64)
}

/// The median of every entry of `field` over `eps`; `None` when there is none.
fn pooled_median<'a>(eps: impl IntoIterator<Item = &'a EpisodeRecord>, field: fn(&EpisodeRecord) -> &[f64]) -> Option<f64> {
    let xs: Vec<f64> = eps.into_iter().flat_map(|r| field(r).iter().copied()).filter(|x| x.is_finite()).collect();
    (!xs.is_empty()).then(|| median(xs))
}

fn track_mm(r: &EpisodeRecord) -> &[f64] {
    &r.track_err_mm
}

fn track_deg(r: &EpisodeRecord) -> &[f64] {
    &r.track_err_deg
}

fn rate(successes: u32, trials: u32) -> f64 {
    if trials == 0 {
        0.0
    } else {
        successes as f64 / trials as f64
    }
}

fn failure_key(r: &EpisodeRecord) -> Option<String> {
    if r.success {
        return None;
    }
    Some(r.failure.map(|l| l.as_str().to_string()).unwrap_or_else(|| UNLABELLED.to_string()))
}

fn summarize_task(task: &str, eps: &[&EpisodeRecord]) -> TaskSummary {
    let trials = eps.len() as u32;
    let successes = eps.iter().filter(|r| r.success).count() as u32;
    let (ci_low, ci_high) = wilson_interval(successes as u64, trials as u64, Z95);
    let mut failures = BTreeMap::new();
    for key in eps.iter().filter_map(|r| failure_key(r)) {
        *failures.entry(key).or_insert(0) += 1;
    }
    let measures: Vec<f64> = eps.iter().filter_map(|r| r.measure).filter(|m| m.is_finite()).collect();
    let mean_measure = (!measures.is_empty()).then(|| measures.iter().sum::<f64>() / measures.len() as f64);
    TaskSummary {
        task: task.to_string(),
        trials,
        successes,
        rate: rate(successes, trials),
        ci_low,
        ci_high,
        failures,
        median_steps: median(eps.iter().map(|r| r.steps as f64).collect()),
        mean_measure,
        assisted_grasp: eps.iter().any(|r| r.assisted_grasp),
        ade_cm: mean_of(eps, |r| r.ade_cm),
        fde_cm: mean_of(eps, |r| r.fde_cm),
        min_ade_cm: mean_of(eps, |r| r.min_ade_cm),
        median_track_err_mm: pooled_median(eps.iter().copied(), track_mm),
        median_track_err_deg: pooled_median(eps.iter().copied(), track_deg),
    }
}

/// The records a run counts, by (task, trial): a (task, trial) recorded twice counts once, as its
/// last record, because a resumed run appends the rerun of an interrupted trial. Records of
/// `na_tasks` are left out.
pub fn counted_records<'a>(records: &'a [EpisodeRecord], na_tasks: &[String]) -> BTreeMap<(&'a str, u32), &'a EpisodeRecord> {
    let mut latest = BTreeMap::new();
    for r in records.iter().filter(|r| !na_tasks.contains(&r.task)) {
        latest.insert((r.task.as_str(), r.trial), r);
    }
    latest
}

/// Summarises a run's [`counted_records`].
pub fn summarize(records: &[EpisodeRecord], na_tasks: &[String]) -> Summary {
    let na: BTreeSet<&str> = na_tasks.iter().map(String::as_str).collect();
    let mut by_task: BTreeMap<&str, Vec<&EpisodeRecord>> = BTreeMap::new();
    let latest = counted_records(records, na_tasks);
    let median_track_err_mm = pooled_median(latest.values().copied(), track_mm);
    let median_track_err_deg = pooled_median(latest.values().copied(), track_deg);
    for ((task, _), r) in &latest {
        by_task.entry(task).or_default().push(r);
    }
    let counted: Vec<&EpisodeRecord> = latest.values().copied().collect();
    let calls: Vec<f64> = counted.iter().flat_map(|r| r.model_latency_ms.iter().copied()).collect();
    let model_latency =
        (!calls.is_empty()).then(|| Latency { calls: calls.len() as u32, median_ms: median(calls.clone()), p95_ms: quantile(calls, 0.95) });

    let mut tasks: Vec<TaskSummary> = by_task.iter().map(|(task, eps)| summarize_task(task, eps)).collect();
    tasks.sort_by(|a, b| task_order(&a.task, &b.task));

    let trials: u32 = tasks.iter().map(|t| t.trials).sum();
    let successes: u32 = tasks.iter().map(|t| t.successes).sum();
    let (ci_low, ci_high) = wilson_interval(successes as u64, trials as u64, Z95);
    let mut failures = BTreeMap::new();
    for t in &tasks {
        for (k, n) in &t.failures {
            *failures.entry(k.clone()).or_insert(0) += n;
        }
    }
    let model_errors = failures.get(FailureLabel::ModelError.as_str()).copied().unwrap_or(0);
    let grasp_disturbed = failures.get(FailureLabel::GraspDisturbed.as_str()).copied().unwrap_or(0);
    let mean_task_rate = if tasks.is_empty() { 0.0 } else { tasks.iter().map(|t| t.rate).sum::<f64>() / tasks.len() as f64 };
    let mut na_tasks: Vec<String> = na.iter().map(|t| t.to_string()).collect();
    na_tasks.sort_by(|a, b| task_order(a, b));

    Summary {
        tasks,
        overall: Overall {
            trials,
            successes,
            rate: rate(successes, trials),
            ci_low,
            ci_high,
            ade_cm: mean_of(&counted, |r| r.ade_cm),
            fde_cm: mean_of(&counted, |r| r.fde_cm),
            min_ade_cm: mean_of(&counted, |r| r.min_ade_cm),
        },
        mean_task_rate,
        model_errors,
        grasp_disturbed,
        failures,
        na_tasks,
        model_latency,
        median_track_err_mm,
        median_track_err_deg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::results::record::tests::rec;

    #[test]
    fn counts_rates_and_order() {
        use FailureLabel::*;
        // laptop-close: 3/4; safe-open: 1/2; two custom tasks 1/1.
        let rs = vec![
            rec("laptop-close", 0, None),
            rec("laptop-close", 1, Some(Timeout)),
            rec("laptop-close", 2, None),
            rec("laptop-close", 3, None),
            rec("safe-open", 0, Some(ModelError)),
            rec("safe-open", 1, None),
            rec("safe-open", 2, Some(GraspDisturbed)),
            rec("zz-custom", 0, None),
            rec("aa-custom", 0, None),
        ];
        let s = summarize(&rs, &[]);
        let ids: Vec<_> = s.tasks.iter().map(|t| t.task.as_str()).collect();
        assert_eq!(ids, ["safe-open", "laptop-close", "aa-custom", "zz-custom"]);
        let lc = &s.tasks[1];
        assert_eq!((lc.trials, lc.successes, lc.rate), (4, 3, 0.75));
        assert_eq!((lc.ci_low, lc.ci_high), wilson_interval(3, 4, Z95));
        assert_eq!(lc.failures.get("timeout"), Some(&1));
        assert_eq!(lc.median_steps, 3.5);
        assert_eq!(lc.mean_measure, Some(1.5));
        // A grasp_disturbed episode is a failure like any other in the rates.
        assert_eq!((s.tasks[0].trials, s.tasks[0].successes), (3, 1));
        assert_eq!((s.overall.trials, s.overall.successes), (9, 6));
        assert!((s.overall.rate - 6.0 / 9.0).abs() < 1e-12);
        assert!((s.mean_task_rate - (0.75 + 1.0 / 3.0 + 1.0 + 1.0) / 4.0).abs() < 1e-12);
        assert_eq!((s.model_errors, s.grasp_disturbed), (1, 1));
        assert_eq!(s.failures.len(), 3);
        // Tracking medians pool every step: laptop-close has 0, 1, 1, 1, 2, 1, 3, 1 mm.
        assert_eq!((lc.median_track_err_mm, lc.median_track_err_deg), (Some(1.0), Some(0.1)));
        assert_eq!(s.median_track_err_mm, Some(1.0));
    }

    #[test]
    fn every_label_counts_under_its_own_name_harness_error_too() {
        let rs: Vec<EpisodeRecord> = FailureLabel::ALL.iter().enumerate().map(|(i, &l)| rec("mug-pickup", i as u32, Some(l))).collect();
        let s = summarize(&rs, &[]);
        for l in FailureLabel::ALL {
            assert_eq!(s.failures.get(l.as_str()), Some(&1), "{}", l.as_str());
            assert_eq!(s.tasks[0].failures.get(l.as_str()), Some(&1), "{}", l.as_str());
        }
        assert_eq!(s.failures.values().sum::<u32>(), s.overall.trials - s.overall.successes);
        // The two counts kept apart take their own label only.
        assert_eq!((s.model_errors, s.grasp_disturbed), (1, 1));
        let harness = summarize(&[rec("mug-pickup", 0, Some(FailureLabel::HarnessError))], &[]);
        assert_eq!(harness.failures, BTreeMap::from([("harness_error".to_string(), 1)]));
        assert_eq!((harness.overall.trials, harness.overall.successes, harness.model_errors, harness.grasp_disturbed), (1, 0, 0, 0));
    }

    #[test]
    fn last_record_of_a_trial_wins() {
        let rs = vec![rec("mug-pickup", 0, Some(FailureLabel::SimCrash)), rec("mug-pickup", 1, None), rec("mug-pickup", 0, None)];
        let s = summarize(&rs, &[]);
        assert_eq!((s.tasks[0].trials, s.tasks[0].successes), (2, 2));
        assert!(s.failures.is_empty());
    }

    #[test]
    fn na_tasks_are_never_counted() {
        let rs = vec![rec("clothes-fold", 0, None), rec("mug-pickup", 0, None)];
        let na = vec!["clothes-fold".to_string(), "box-open".to_string()];
        let s = summarize(&rs, &na);
        assert_eq!(s.tasks.len(), 1);
        assert_eq!(s.overall.trials, 1);
        assert_eq!(s.na_tasks, ["clothes-fold", "box-open"]);
    }

    #[test]
    fn unlabelled_failures_and_empty_runs() {
        let mut r = rec("mug-pickup", 0, None);
        r.success = false;
        r.measure = Some(f64::NAN);
        let s = summarize(&[r], &[]);
        assert_eq!(s.failures.get(UNLABELLED), Some(&1));
        assert_eq!(s.tasks[0].mean_measure, None);

        assert_eq!(s.tasks[0].median_track_err_mm, Some(0.5));
        let mut still = rec("mug-pickup", 0, None);
        still.track_err_mm.clear();
        assert_eq!(summarize(&[still], &[]).median_track_err_mm, None);

        let e = summarize(&[], &[]);
        assert_eq!((e.overall.trials, e.overall.rate), (0, 0.0));
        assert_eq!((e.overall.ci_low, e.overall.ci_high), (0.0, 1.0));
        assert_eq!(e.mean_task_rate, 0.0);
    }

    #[test]
    fn round_trips_through_json() {
        let s = summarize(&[rec("mug-pickup", 0, Some(FailureLabel::IkFailure))], &[]);
        let back: Summary = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
        assert_eq!(back, s);
    }
}
