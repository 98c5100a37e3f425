//! The comparison of two runs, task by task and pooled: both success rates, the difference B − A,
//! and its test (exact McNemar when the runs share seeds; otherwise Newcombe's interval with
//! Fisher's exact test), Holm-corrected across tasks.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use crate::report::fisher::{fisher_one_sided_lower, fisher_two_sided};
use crate::report::holm::holm_adjust;
use crate::report::mcnemar::{mcnemar_one_sided_worse, mcnemar_two_sided};
use crate::report::newcombe::newcombe_interval;
use crate::report::run_summary::RunDir;
use crate::report::stats::{wilson_interval, Z95};
use crate::report::summary::{counted_records, task_order};
use crate::results::provenance::Provenance;
use crate::results::record::EpisodeRecord;

/// The significance level of every flag and of the gate.
pub const ALPHA: f64 = 0.05;

#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error("no task has counted episodes in both runs: {a} and {b}")]
    NoCommonTasks { a: PathBuf, b: PathBuf },
}

/// A success rate with its 95% Wilson interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rate {
    pub successes: u64,
    pub trials: u64,
    /// 0 with no trials.
    pub rate: f64,
    pub ci_low: f64,
    pub ci_high: f64,
}

impl Rate {
    pub fn new(successes: u64, trials: u64) -> Self {
        let (ci_low, ci_high) = wilson_interval(successes, trials, Z95);
        let rate = if trials == 0 { 0.0 } else { successes as f64 / trials as f64 };
        Self { successes, trials, rate, ci_low, ci_high }
    }
}

/// How the two runs' episodes relate, which decides the test.
#[derive(Debug, Clone, PartialEq)]
pub enum Design {
    /// Every common task has the same trials with the same seeds in both runs: episodes pair up by
    /// (task, trial, seed), the same scene in both (docs/conventions.md, "Seeds and determinism").
    Paired,
    /// Some common task's trials or seeds differ; `reason` names the first.
    Unpaired { reason: String },
}

/// B − A and its test, for one task or pooled.
#[derive(Debug, Clone, PartialEq)]
pub struct Difference {
    /// B's rate minus A's, as a proportion.
    pub diff: f64,
    /// Paired: (A succeeded and B failed, A failed and B succeeded).
    pub discordant: Option<(u64, u64)>,
    /// Unpaired: Newcombe's 95% interval for B − A.
    pub interval: Option<(f64, f64)>,
    /// Two-sided p: exact McNemar when paired, Fisher's exact test otherwise.
    pub p: f64,
    /// One-sided p for "B is worse than A", by the same test.
    pub p_worse: f64,
}

/// A task's [`Difference`] with its Holm-corrected p-values (the family: every common task).
#[derive(Debug, Clone, PartialEq)]
pub struct TaskTest {
    pub difference: Difference,
    pub p_holm: f64,
    pub p_worse_holm: f64,
}

/// One task. A side is `None` when the task is n/a there: unsupported on that backend, or not
/// run at all. Such a task has no test and is never counted.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskRow {
    pub task: String,
    pub a: Option<Rate>,
    pub b: Option<Rate>,
    pub test: Option<TaskTest>,
}

/// The common tasks pooled, and its test (no Holm: it is a single test).
#[derive(Debug, Clone, PartialEq)]
pub struct OverallRow {
    pub a: Rate,
    pub b: Rate,
    pub difference: Difference,
}

/// One run as the comparison names it.
#[derive(Debug, Clone, PartialEq)]
pub struct Side {
    pub dir: PathBuf,
    pub provenance: Provenance,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub a: Side,
    pub b: Side,
    pub design: Design,
    /// Every task of either run, in the paper's order, then the rest by id.
    pub tasks: Vec<TaskRow>,
    pub overall: OverallRow,
}

impl Comparison {
    /// The tasks counted in both runs: the Holm family and the pool of the overall row.
    pub fn common(&self) -> impl Iterator<Item = (&TaskRow, &TaskTest)> {
        self.tasks.iter().filter_map(|t| t.test.as_ref().map(|test| (t, test)))
    }

    /// Tasks n/a in at least one run.
    pub fn na_tasks(&self) -> Vec<&str> {
        self.tasks.iter().filter(|t| t.test.is_none()).map(|t| t.task.as_str()).collect()
    }
}

/// Significant at [`ALPHA`] after Holm, and which way.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Better,
    Worse,
    NoDetectableDifference,
}

impl Verdict {
    /// From a difference and its (two-sided, adjusted where it applies) p-value.
    pub fn of(diff: f64, p: f64) -> Self {
        if p > ALPHA || diff == 0.0 {
            Verdict::NoDetectableDifference
        } else if diff > 0.0 {
            Verdict::Better
        } else {
            Verdict::Worse
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Better => "better",
            Verdict::Worse => "worse",
            Verdict::NoDetectableDifference => "no detectable difference",
        }
    }
}

/// A run's counted episodes by task, then trial.
type ByTask<'a> = BTreeMap<&'a str, BTreeMap<u32, &'a EpisodeRecord>>;

fn by_task(run: &RunDir) -> ByTask<'_> {
    let mut out: ByTask = BTreeMap::new();
    for ((task, trial), r) in counted_records(&run.episodes, &run.summary.summary.na_tasks) {
        out.entry(task).or_default().insert(trial, r);
    }
    out
}

fn successes(eps: &BTreeMap<u32, &EpisodeRecord>) -> u64 {
    eps.values().filter(|r| r.success).count() as u64
}

/// Why the common tasks do not pair, naming the first trial whose seed differs; `None` when
/// every common task has the same trials with the same seeds.
fn unpaired_reason(common: &[&str], a: &ByTask, b: &ByTask) -> Option<String> {
    let seed = |run: &ByTask, task: &str, trial: u32| run[task].get(&trial).map(|r| r.seed);
    for task in common {
        let trials: BTreeSet<u32> = a[task].keys().chain(b[task].keys()).copied().collect();
        for trial in trials {
            let (sa, sb) = (seed(a, task, trial), seed(b, task, trial));
            if sa != sb {
                let show = |s: Option<u64>| s.map_or("none".to_string(), |s| s.to_string());
                return Some(format!("{task} trial {trial}: seed {} in A, {} in B", show(sa), show(sb)));
            }
        }
    }
    None
}

/// B − A and its exact McNemar test, from both rates and the discordant pairs (A only, B only).
pub(crate) fn paired_difference(a: &Rate, b: &Rate, discordant: (u64, u64)) -> Difference {
    let (only_a, only_b) = discordant;
    Difference {
        diff: b.rate - a.rate,
        discordant: Some(discordant),
        interval: None,
        p: mcnemar_two_sided(only_a, only_b),
        p_worse: mcnemar_one_sided_worse(only_a, only_b),
    }
}

fn unpaired_difference(a: &Rate, b: &Rate) -> Difference {
    let (sa, na, sb, nb) = (a.successes, a.trials, b.successes, b.trials);
    Difference {
        diff: b.rate - a.rate,
        discordant: None,
        interval: Some(newcombe_interval(sb, nb, sa, na, Z95)),
        p: fisher_two_sided(sb, nb, sa, na),
        p_worse: fisher_one_sided_lower(sb, nb, sa, na),
    }
}

/// (A succeeded and B failed, A failed and B succeeded) over the trials of a paired task.
fn discordant(a: &BTreeMap<u32, &EpisodeRecord>, b: &BTreeMap<u32, &EpisodeRecord>) -> (u64, u64) {
    let mut out = (0, 0);
    for (trial, ra) in a {
        match (ra.success, b[trial].success) {
            (true, false) => out.0 += 1,
            (false, true) => out.1 += 1,
            _ => {}
        }
    }
    out
}

/// Compares run B with run A. Tasks n/a in either run (listed in its `na_tasks`, or with no
/// episode) are shown but never counted; the overall row pools the common tasks only.
pub fn compare(a: &RunDir, b: &RunDir) -> Result<Comparison, CompareError> {
    let (ea, eb) = (by_task(a), by_task(b));
    let mut all: Vec<&str> = ea.keys().chain(eb.keys()).copied().collect();
    all.extend(a.summary.summary.na_tasks.iter().chain(&b.summary.summary.na_tasks).map(String::as_str));
    all.sort_by(|x, y| task_order(x, y));
    all.dedup();
    let common: Vec<&str> = all.iter().copied().filter(|t| ea.contains_key(t) && eb.contains_key(t)).collect();
    if common.is_empty() {
        return Err(CompareError::NoCommonTasks { a: a.dir.clone(), b: b.dir.clone() });
    }
    let design = match unpaired_reason(&common, &ea, &eb) {
        None => Design::Paired,
        Some(reason) => Design::Unpaired { reason },
    };

    let rate = |run: &ByTask, task: &str| run.get(task).map(|eps| Rate::new(successes(eps), eps.len() as u64));
    let difference = |task: &str, ra: &Rate, rb: &Rate| match design {
        Design::Paired => paired_difference(ra, rb, discordant(&ea[task], &eb[task])),
        Design::Unpaired { .. } => unpaired_difference(ra, rb),
    };
    let differences: Vec<Difference> =
        common.iter().map(|t| difference(t, &rate(&ea, t).expect("common"), &rate(&eb, t).expect("common"))).collect();
    let p_holm = holm_adjust(&differences.iter().map(|d| d.p).collect::<Vec<_>>());
    let p_worse_holm = holm_adjust(&differences.iter().map(|d| d.p_worse).collect::<Vec<_>>());
    let mut tests: BTreeMap<&str, TaskTest> = common
        .iter()
        .zip(differences)
        .enumerate()
        .map(|(i, (&t, difference))| (t, TaskTest { difference, p_holm: p_holm[i], p_worse_holm: p_worse_holm[i] }))
        .collect();

    let pooled = |run: &ByTask| {
        let eps = common.iter().flat_map(|t| run[t].values());
        Rate::new(eps.clone().filter(|r| r.success).count() as u64, eps.count() as u64)
    };
    let (oa, ob) = (pooled(&ea), pooled(&eb));
    let overall_difference = match design {
        Design::Paired => {
            let pairs = common.iter().map(|t| discordant(&ea[t], &eb[t]));
            paired_difference(&oa, &ob, pairs.fold((0, 0), |acc, d| (acc.0 + d.0, acc.1 + d.1)))
        }
        Design::Unpaired { .. } => unpaired_difference(&oa, &ob),
    };

    let tasks = all.iter().map(|t| TaskRow { task: t.to_string(), a: rate(&ea, t), b: rate(&eb, t), test: tests.remove(t) }).collect();
    let side = |run: &RunDir| Side { dir: run.dir.clone(), provenance: run.summary.provenance.clone() };
    Ok(Comparison { a: side(a), b: side(b), design, tasks, overall: OverallRow { a: oa, b: ob, difference: overall_difference } })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::judge::failure::FailureLabel;
    use crate::report::run_summary::RunSummary;
    use crate::report::summary::summarize;
    use crate::results::record::tests::rec;

    pub(crate) fn provenance(model: &str) -> Provenance {
        Provenance {
            flowbench_version: "0.1.0".to_string(),
            git_sha: "abc".to_string(),
            git_dirty: false,
            backend: "mujoco".to_string(),
            model: model.to_string(),
            privileged: false,
            model_in_process: false,
            base_seed: 0,
            trials: 10,
            config_hash: "0123".to_string(),
            tasks_sha256: String::new(),
            packages: Default::default(),
            host: "h".to_string(),
            started_at: "t".to_string(),
            cpu: "c".to_string(),
        }
    }

    pub(crate) fn run(model: &str, episodes: Vec<EpisodeRecord>, na: &[&str]) -> RunDir {
        let na: Vec<String> = na.iter().map(|t| t.to_string()).collect();
        let summary = RunSummary { provenance: provenance(model), summary: summarize(&episodes, &na) };
        RunDir { dir: PathBuf::from(format!("runs/{model}")), summary, episodes }
    }

    /// `n` trials of `task`, the first `successes` of them succeeding.
    pub(crate) fn task_eps(task: &str, n: u32, successes: u32) -> Vec<EpisodeRecord> {
        (0..n).map(|i| rec(task, i, (i >= successes).then_some(FailureLabel::Timeout))).collect()
    }

    #[test]
    fn paired_runs_use_mcnemar_with_holm() {
        let a = run("a", [task_eps("mug-pickup", 10, 10), task_eps("safe-open", 10, 9)].concat(), &[]);
        let b = run("b", [task_eps("mug-pickup", 10, 2), task_eps("safe-open", 10, 9)].concat(), &[]);
        let c = compare(&a, &b).unwrap();
        assert_eq!(c.design, Design::Paired);
        let mug = c.tasks[0].test.as_ref().unwrap();
        assert_eq!(mug.difference.discordant, Some((8, 0)));
        assert!((mug.difference.diff + 0.8).abs() < 1e-12);
        assert!((mug.difference.p - 2.0 / 256.0).abs() < 1e-12);
        assert!((mug.difference.p_worse - 1.0 / 256.0).abs() < 1e-12);
        // Holm over two tasks: the smaller p doubles.
        assert!((mug.p_holm - 4.0 / 256.0).abs() < 1e-12);
        assert_eq!(Verdict::of(mug.difference.diff, mug.p_holm), Verdict::Worse);
        let safe = c.tasks[1].test.as_ref().unwrap();
        assert_eq!((safe.difference.discordant, safe.difference.p, safe.p_holm), (Some((0, 0)), 1.0, 1.0));
        // Pooled: 19/20 vs 11/20, the same 8 discordant pairs.
        assert_eq!((c.overall.a.successes, c.overall.a.trials, c.overall.b.successes), (19, 20, 11));
        assert_eq!(c.overall.difference.discordant, Some((8, 0)));
    }

    #[test]
    fn discordant_pairs_go_both_ways() {
        // A succeeds on trials 0–4, B on 3–9: 3 only in A, 5 only in B.
        let a: Vec<_> = (0..10).map(|i| rec("box-open", i, (i >= 5).then_some(FailureLabel::Timeout))).collect();
        let b: Vec<_> = (0..10).map(|i| rec("box-open", i, (i < 3).then_some(FailureLabel::Timeout))).collect();
        let c = compare(&run("a", a, &[]), &run("b", b, &[])).unwrap();
        let d = &c.tasks[0].test.as_ref().unwrap().difference;
        assert_eq!(d.discordant, Some((3, 5)));
        assert!((d.diff - 0.2).abs() < 1e-12);
        assert_eq!(d.p, mcnemar_two_sided(3, 5));
        assert_eq!(Verdict::of(d.diff, d.p), Verdict::NoDetectableDifference);
    }

    #[test]
    fn other_seeds_use_newcombe_and_fisher() {
        let a = run("a", task_eps("mug-pickup", 10, 10), &[]);
        let mut eb = task_eps("mug-pickup", 10, 2);
        eb[4].seed = 99;
        let c = compare(&a, &run("b", eb, &[])).unwrap();
        assert_eq!(c.design, Design::Unpaired { reason: "mug-pickup trial 4: seed 4 in A, 99 in B".to_string() });
        let d = &c.tasks[0].test.as_ref().unwrap().difference;
        assert_eq!(d.discordant, None);
        assert_eq!(d.interval, Some(newcombe_interval(2, 10, 10, 10, Z95)));
        assert!(d.interval.unwrap().1 < 0.0 && d.p < 0.05 && d.p_worse < d.p);
        assert_eq!((d.p, d.p_worse), (fisher_two_sided(2, 10, 10, 10), fisher_one_sided_lower(2, 10, 10, 10)));
        // Different trial counts do not pair either.
        let c = compare(&run("a", task_eps("mug-pickup", 10, 10), &[]), &run("b", task_eps("mug-pickup", 12, 10), &[])).unwrap();
        assert_eq!(c.design, Design::Unpaired { reason: "mug-pickup trial 10: seed none in A, 10 in B".to_string() });
    }

    #[test]
    fn na_tasks_are_shown_and_never_counted() {
        // clothes-fold is n/a on B's backend (listed, with a stray record that must be ignored);
        // safe-open ran in A only; laptop-open in B only.
        let a = run("a", [task_eps("clothes-fold", 10, 10), task_eps("safe-open", 10, 0), task_eps("mug-pickup", 10, 5)].concat(), &[]);
        let b = run(
            "b",
            [task_eps("clothes-fold", 1, 0), task_eps("laptop-open", 10, 0), task_eps("mug-pickup", 10, 5)].concat(),
            &["clothes-fold"],
        );
        let c = compare(&a, &b).unwrap();
        let ids: Vec<_> = c.tasks.iter().map(|t| t.task.as_str()).collect();
        assert_eq!(ids, ["mug-pickup", "clothes-fold", "safe-open", "laptop-open"]);
        assert_eq!(c.na_tasks(), ["clothes-fold", "safe-open", "laptop-open"]);
        assert_eq!(c.common().count(), 1);
        assert_eq!((c.tasks[1].a.map(|r| r.successes), c.tasks[1].b), (Some(10), None));
        assert_eq!((c.overall.a.trials, c.overall.b.trials), (10, 10));
        assert_eq!(c.overall.difference.p, 1.0);
    }

    #[test]
    fn no_common_task_is_an_error_naming_both_runs() {
        let e = compare(&run("a", task_eps("mug-pickup", 3, 3), &[]), &run("b", task_eps("safe-open", 3, 3), &[])).unwrap_err();
        assert_eq!(e.to_string(), "no task has counted episodes in both runs: runs/a and runs/b");
    }

    #[test]
    fn verdicts() {
        assert_eq!(Verdict::of(-0.5, 0.01), Verdict::Worse);
        assert_eq!(Verdict::of(0.5, 0.05), Verdict::Better);
        assert_eq!(Verdict::of(0.5, 0.0501), Verdict::NoDetectableDifference);
        assert_eq!(Verdict::of(0.0, 0.0), Verdict::NoDetectableDifference);
    }
}
