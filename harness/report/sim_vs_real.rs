//! Does the simulator rank what the real robot ranked? Per-task simulated success against the
//! paper's 18 real-robot rates (Pearson r with a Fisher-z interval), and the paper's augmentation
//! ablation reproduced: per task, the four variants' simulated rates against the paper's (Pearson
//! r and MMRV across the variants) and each variant's paired McNemar test against the full model.

use std::collections::BTreeMap;
use std::fmt::Write;

use serde::Serialize;

use super::correlation::{fisher_interval, mmrv, pearson};
use super::mcnemar::mcnemar_two_sided;
use super::paper::{paper_row, ABLATION_TASKS, PAPER, PAPER_ABLATION};
use super::run_summary::RunDir;

/// Successes and trials of a task in one run (every recorded episode counts; a model error is a
/// failure).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Count {
    pub successes: u32,
    pub trials: u32,
}

impl Count {
    pub fn rate(&self) -> f64 {
        if self.trials == 0 {
            0.0
        } else {
            f64::from(self.successes) / f64::from(self.trials)
        }
    }
}

/// Each task's count in a run.
pub fn task_counts(run: &RunDir) -> BTreeMap<String, Count> {
    let mut out: BTreeMap<String, Count> = BTreeMap::new();
    for e in &run.episodes {
        let c = out.entry(e.task.clone()).or_default();
        c.trials += 1;
        c.successes += u32::from(e.success);
    }
    out
}

/// One run's per-task rates against the paper's.
#[derive(Debug, Clone, Serialize)]
pub struct TaskAgreement {
    pub run: String,
    pub backend: String,
    pub tasks: Vec<(String, Count, u32)>,
    pub pearson_r: Option<f64>,
    pub interval95: Option<(f64, f64)>,
}

pub fn task_agreement(run: &RunDir) -> TaskAgreement {
    let counts = task_counts(run);
    let tasks: Vec<(String, Count, u32)> =
        PAPER.iter().filter_map(|p| counts.get(p.task).map(|c| (p.task.to_string(), *c, p.successes))).collect();
    let sim: Vec<f64> = tasks.iter().map(|(_, c, _)| c.rate()).collect();
    let real: Vec<f64> = tasks.iter().map(|(_, _, k)| f64::from(*k) / 10.0).collect();
    let r = pearson(&sim, &real);
    let backend = run.episodes.first().map(|e| e.backend.clone()).unwrap_or_default();
    TaskAgreement {
        run: run.dir.display().to_string(),
        backend,
        interval95: r.and_then(|r| fisher_interval(r, tasks.len())),
        pearson_r: r,
        tasks,
    }
}

/// One variant against the full model on one task: the discordant pairs over common trials.
#[derive(Debug, Clone, Serialize)]
pub struct Paired {
    pub variant: String,
    pub sim: Count,
    pub real_successes: u32,
    /// Trials where the full model succeeded and this variant failed, and the reverse.
    pub full_only: u32,
    pub variant_only: u32,
    pub mcnemar_p: f64,
}

/// The ablation on one task across the variants.
#[derive(Debug, Clone, Serialize)]
pub struct AblationTask {
    pub task: String,
    pub variants: Vec<Paired>,
    pub pearson_r: Option<f64>,
    pub mmrv: Option<f64>,
}

fn outcomes(run: &RunDir, task: &str) -> BTreeMap<u32, bool> {
    run.episodes.iter().filter(|e| e.task == task).map(|e| (e.trial, e.success)).collect()
}

/// The ablation from one run per variant (`runs[variant]`, the full model's among them).
pub fn ablation(runs: &BTreeMap<String, RunDir>) -> Vec<AblationTask> {
    let Some(full) = runs.get("full") else { return Vec::new() };
    ABLATION_TASKS.iter().map(|task| ablation_task(task, full, runs)).collect()
}

fn ablation_task(task: &str, full: &RunDir, runs: &BTreeMap<String, RunDir>) -> AblationTask {
    let base = outcomes(full, task);
    let mut variants = Vec::new();
    for row in PAPER_ABLATION.iter().filter(|r| runs.contains_key(r.variant)) {
        let mine = outcomes(&runs[row.variant], task);
        let common: Vec<(bool, bool)> = base.iter().filter_map(|(t, a)| mine.get(t).map(|b| (*a, *b))).collect();
        let full_only = common.iter().filter(|(a, b)| *a && !*b).count() as u32;
        let variant_only = common.iter().filter(|(a, b)| !*a && *b).count() as u32;
        let sim = Count { successes: mine.values().filter(|s| **s).count() as u32, trials: mine.len() as u32 };
        let p = mcnemar_two_sided(u64::from(full_only), u64::from(variant_only));
        let real_successes = row.successes(task).expect("an ablation task");
        variants.push(Paired { variant: row.variant.to_string(), sim, real_successes, full_only, variant_only, mcnemar_p: p });
    }
    let sim: Vec<f64> = variants.iter().map(|v| v.sim.rate()).collect();
    let real: Vec<f64> = variants.iter().map(|v| f64::from(v.real_successes) / 10.0).collect();
    AblationTask { task: task.to_string(), pearson_r: pearson(&sim, &real), mmrv: mmrv(&sim, &real), variants }
}

fn num(v: Option<f64>) -> String {
    v.map_or("n/a".to_string(), |x| format!("{x:.2}"))
}

/// The report's per-task section for one run.
pub fn task_agreement_md(a: &TaskAgreement) -> String {
    let mut s = format!("### {} ({})\n\n| task | sim | paper (real) |\n|---|---|---|\n", a.run, a.backend);
    for (task, c, real) in &a.tasks {
        let object = paper_row(task).map_or("", |p| p.object);
        let _ = writeln!(s, "| {task} ({object}) | {}/{} | {real}/10 |", c.successes, c.trials);
    }
    let interval = a.interval95.map_or("n/a".to_string(), |(lo, hi)| format!("[{lo:.2}, {hi:.2}]"));
    let _ = writeln!(s, "\nPearson r over {} tasks: {} (95 % Fisher-z interval {interval})\n", a.tasks.len(), num(a.pearson_r));
    s
}

/// The report's ablation section.
pub fn ablation_md(tasks: &[AblationTask]) -> String {
    let mut s = String::from(
        "| task | variant | sim | paper (real) | full only | variant only | McNemar p (vs full) |\n|---|---|---|---|---|---|---|\n",
    );
    for t in tasks {
        for v in &t.variants {
            let p = if v.variant == "full" { "—".to_string() } else { format!("{:.3}", v.mcnemar_p) };
            let _ = writeln!(
                s,
                "| {} | {} | {}/{} | {}/10 | {} | {} | {p} |",
                t.task, v.variant, v.sim.successes, v.sim.trials, v.real_successes, v.full_only, v.variant_only
            );
        }
    }
    s.push('\n');
    for t in tasks {
        let _ = writeln!(s, "- {}: Pearson r across the {} variants {}, MMRV {}", t.task, t.variants.len(), num(t.pearson_r), num(t.mmrv));
    }
    s
}
