//! Does the simulator rank what the real robot ranked? Per-task simulated success against the
//! paper's 18 real-robot rates (Pearson r with a Fisher-z interval), and the paper's augmentation
//! ablation reproduced: per task, the four variants' simulated rates against the paper's (Pearson
//! r and MMRV across the variants) and each variant's paired McNemar test against the full model.

use std::collections::BTreeMap;
use std::fmt::Write;

use serde::Serialize;

use super::compare::{compare, CompareError, Comparison, Design};
use super::correlation::{fisher_interval, mmrv, pearson};
use super::paper::{paper_row, AblationRow as PaperAblationRow, ABLATION_TASKS, PAPER, PAPER_ABLATION};
use super::run_summary::RunDir;
use super::summary::counted_records;

/// Successes and trials of a task in one run, over the run's counted episodes (a trial recorded
/// twice by a resume counts once; a model error is a failure).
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
    for ((task, _), e) in counted_records(&run.episodes, &run.summary.summary.na_tasks) {
        let c = out.entry(task.to_string()).or_default();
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
    TaskAgreement {
        run: run.dir.display().to_string(),
        backend: run.summary.provenance.backend.clone(),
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
    /// `None` (`n/a` in the report, `null` in the JSON) when every variant has the same
    /// simulated rate: the simulator ranks nothing there ([`mmrv`]).
    pub mmrv: Option<f64>,
}

/// The ablation from one run per variant (`runs[variant]` for every variant of the paper's
/// table, the full model's among them). Each variant is compared with the full model by
/// [`compare`], which pairs trials only when their seeds agree; an ablation run that does not
/// pair with the full model's is an error naming the first trial that differs.
pub fn ablation(runs: &BTreeMap<String, RunDir>) -> Result<Vec<AblationTask>, AblationError> {
    let full = &runs["full"];
    let mut by_variant = Vec::new();
    for row in PAPER_ABLATION {
        let c = compare(full, &runs[row.variant])?;
        if let Design::Unpaired { reason } = &c.design {
            return Err(AblationError::Unpaired { variant: row.variant.to_string(), reason: reason.clone() });
        }
        by_variant.push((row, c));
    }
    Ok(ABLATION_TASKS.iter().map(|task| ablation_task(task, &by_variant)).collect())
}

/// Why the ablation cannot be reported.
#[derive(Debug, thiserror::Error)]
pub enum AblationError {
    #[error(transparent)]
    Compare(#[from] CompareError),
    #[error("variant `{variant}` does not pair with the full model's run ({reason}): the ablation compares the same trials")]
    Unpaired { variant: String, reason: String },
}

fn ablation_task(task: &str, by_variant: &[(PaperAblationRow, Comparison)]) -> AblationTask {
    let mut variants = Vec::new();
    for (row, c) in by_variant {
        let Some((rates, test)) = c.common().find(|(r, _)| r.task == task) else { continue };
        let b = rates.b.expect("a common task has both sides");
        let (full_only, variant_only) = test.difference.discordant.expect("a paired comparison");
        variants.push(Paired {
            variant: row.variant.to_string(),
            sim: Count { successes: b.successes as u32, trials: b.trials as u32 },
            real_successes: row.successes(task).expect("an ablation task"),
            full_only: full_only as u32,
            variant_only: variant_only as u32,
            mcnemar_p: test.difference.p,
        });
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

#[cfg(test)]
mod tests {
    use super::*;

    fn task(name: &str, pearson_r: Option<f64>, mmrv: Option<f64>) -> AblationTask {
        AblationTask { task: name.to_string(), variants: Vec::new(), pearson_r, mmrv }
    }

    #[test]
    fn an_ablation_the_simulator_cannot_rank_prints_n_a() {
        let md = ablation_md(&[task("safe-open", None, None), task("drawer-close", Some(0.49), Some(0.2))]);
        assert!(md.contains("- safe-open: Pearson r across the 0 variants n/a, MMRV n/a\n"), "{md}");
        assert!(md.contains("- drawer-close: Pearson r across the 0 variants 0.49, MMRV 0.20\n"), "{md}");
        let json = serde_json::to_value(task("safe-open", None, None)).unwrap();
        assert!(json["mmrv"].is_null(), "{json}");
    }
}
