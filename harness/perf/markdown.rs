//! perf.md, the benchmark's page: the rows as a table, the verdicts (`targets.rs`) and the engine
//! floor's episodes.

use std::fmt::Write as _;

use super::floor::{FloorSample, FloorSummary};
use super::row::Row;
use super::targets::target_lines;

/// perf.md: `header`, the rows as a table, a met / missed line for each target, and, with the
/// floor, its episodes one by one.
pub fn markdown(rows: &[Row], header: &str, floor: Option<(&[FloorSample], &FloorSummary)>) -> String {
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
        md += &floor_table(samples);
    }
    md
}

/// One line per floor episode, for perf.md.
fn floor_table(samples: &[FloorSample]) -> String {
    let mut md = "\nThe engine floor, per episode (trial 0, in the perf process; physics µs per step in the episode / inside its engine calls / on the bare engine, solver iterations per step in the episode / on the bare engine, render ms per frame in the episode / on the bare engine):\n\n| task | physics steps | renders | physics | solver iterations | render | episode s | floor s | episode / floor |\n|---|---|---|---|---|---|---|---|---|\n".to_string();
    for s in samples {
        let (h, f) = (&s.harness, &s.floor);
        let floor_s = f.physics_s + f.render_s;
        let (steps, frames) = (h.physics_steps.max(1) as f64, h.renders.max(1) as f64);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.1} / {:.1} / {:.1} | {:.1} / {:.1} | {:.1} / {:.1} | {:.3} | {:.3} | {:.2} |",
            s.task,
            h.physics_steps,
            h.renders,
            1e6 * h.physics_s / steps,
            1e6 * h.physics_in_engine_s / steps,
            1e6 * f.physics_s / steps,
            h.solver_iterations as f64 / steps,
            f.solver_iterations as f64 / steps,
            1e3 * h.render_s / frames,
            1e3 * f.render_s / frames,
            s.episode_s,
            floor_s,
            s.episode_s / floor_s.max(1e-12)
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
