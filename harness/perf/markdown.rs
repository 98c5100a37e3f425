//! perf.md, the benchmark's page: the rows as a table, the verdicts (`targets.rs`) and the engine
//! floor's episodes.

use std::fmt::Write as _;

use super::bare_engine::{BareEngineSample, BareEngineSummary};
use super::row::Row;
use super::targets::target_lines;

/// perf.md: `header`, the rows as a table, a met / missed line for each target, and, with the
/// floor, its episodes one by one.
pub fn markdown(rows: &[Row], header: &str, floor: Option<(&[BareEngineSample], &BareEngineSummary)>) -> String {
    let mut md = format!("{header}\n\n| metric | jobs | value | unit | target | met |\n|---|---|---|---|---|---|\n");
    for r in rows {
        let target = r.target.map(|(c, b)| format!("{c} {b}")).unwrap_or_default();
        let met = match r.met() {
            Some(true) => "yes",
            Some(false) => "**no**",
            None => "",
        };
        let jobs = r.jobs.map(|j| j.to_string()).unwrap_or_default();
        let _ = writeln!(md, "| {} | {jobs} | {:.3} | {} | {target} | {met} |", r.metric, r.value, r.unit);
    }
    let lines = target_lines(rows, floor.map(|(_, f)| f));
    if !lines.is_empty() {
        md += "\nTargets:\n";
        md += &(lines.join("\n") + "\n");
    }
    if let Some((samples, _)) = floor {
        md += &bare_engine_table(samples);
    }
    md
}

/// One line per floor task (its trials together), for perf.md.
fn bare_engine_table(samples: &[BareEngineSample]) -> String {
    let mut md = "\nThe engine floor, per task (its trials in a worker's order, in the perf process; physics µs per step in the episodes / inside their engine calls / on the bare engine replaying their chunks / on the bare engine from their last states, solver iterations per step in the episodes / on the bare engine, render ms per frame in the episodes / on the bare engine; the last column is trial 0's episode / floor alone):\n\n| task | trials | physics steps | renders | physics | solver iterations | render | episode s | floor s | episode / floor | trial 0 |\n|---|---|---|---|---|---|---|---|---|---|---|\n".to_string();
    let mut tasks: Vec<&str> = samples.iter().map(|s| s.task.as_str()).collect();
    tasks.dedup();
    for task in tasks {
        let of: Vec<&BareEngineSample> = samples.iter().filter(|s| s.task == task).collect();
        let sum = |f: &dyn Fn(&BareEngineSample) -> f64| of.iter().map(|s| f(s)).sum::<f64>();
        let (steps, frames) = (sum(&|s| s.harness.physics_steps as f64), sum(&|s| s.harness.renders as f64));
        let floor_s = |s: &BareEngineSample| s.bare.physics_s + s.bare.render_s;
        let first = of.iter().find(|s| s.trial == 0).map(|s| format!("{:.2}", s.episode_s / floor_s(s).max(1e-12))).unwrap_or_default();
        let _ = writeln!(
            md,
            "| {task} | {} | {steps} | {frames} | {:.1} / {:.1} / {:.1} / {:.1} | {:.1} / {:.1} | {:.1} / {:.1} | {:.3} | {:.3} | {:.2} | {first} |",
            of.len(),
            1e6 * sum(&|s| s.harness.physics_s) / steps.max(1.0),
            1e6 * sum(&|s| s.harness.physics_in_engine_s) / steps.max(1.0),
            1e6 * sum(&|s| s.bare.physics_s) / steps.max(1.0),
            1e6 * sum(&|s| s.last_state_physics_s) / steps.max(1.0),
            sum(&|s| s.harness.solver_iterations as f64) / steps.max(1.0),
            sum(&|s| s.bare.solver_iterations as f64) / steps.max(1.0),
            1e3 * sum(&|s| s.harness.render_s) / frames.max(1.0),
            1e3 * sum(&|s| s.bare.render_s) / frames.max(1.0),
            sum(&|s| s.episode_s),
            sum(&floor_s),
            sum(&|s| s.episode_s) / sum(&floor_s).max(1e-12),
        );
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_target_gets_its_met_or_missed_line() {
        let rows = vec![Row::new("wall_s", Some(2), 80.0, "s").target("<=", 90.0), Row::new("speedup", None, 1.5, "x").target(">=", 1.8)];
        assert!(markdown(&rows, "# t", None).contains("- **missed** `speedup`: 1.500 x against >= 1.8"));
        assert!(markdown(&rows, "# t", None).contains("- met `wall_s` (jobs 2): 80.000 s against <= 90"));
    }
}
