//! The committed results hold what the README says of them, read from the files (cheap: no
//! episode runs here).

use std::path::{Path, PathBuf};

use flowbench::judge::failure::FailureLabel;
use flowbench::run::store::read_run;
use flowbench::spec::config_hash;

use crate::util::root;

/// The oracle's reference runs, one per engine.
const BASELINES: [&str; 2] = ["results/baselines/oracle-mujoco", "results/baselines/oracle-sapien"];

/// Every committed run directory: the baselines, the gate's, the noise curve's and the
/// leaderboard's points.
fn committed_runs() -> Vec<PathBuf> {
    let mut dirs = vec![root().join("results/baselines/ci-gate")];
    dirs.extend(BASELINES.iter().map(|d| root().join(d)));
    for group in ["results/noise-curve", "results/leaderboard-runs"] {
        let mut points: Vec<PathBuf> = std::fs::read_dir(root().join(group))
            .unwrap_or_else(|e| panic!("{group}: {e}"))
            .map(|d| d.expect("a directory entry").path())
            .filter(|p| p.join("summary.json").is_file())
            .collect();
        points.sort();
        assert!(!points.is_empty(), "{group} holds no run");
        dirs.extend(points);
    }
    dirs
}

fn config_of(dir: &Path) -> serde_json::Value {
    let path = dir.join("config.json");
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Regression: a merge once spliced the MuJoCo baseline's config.json from another run, so its
/// hash no longer matched the summary's and the run ranked with the wrong group.
#[test]
fn every_committed_summary_carries_the_hash_of_its_own_config() {
    for dir in committed_runs() {
        let run = read_run(&dir).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(config_hash(&config_of(&dir)), run.summary.provenance.config_hash, "{}", dir.display());
    }
}

/// The grasp phase stands in for the paper's manual placement and must not do or undo the task:
/// in the committed baselines, every episode whose grasp phase moved the measure by the limit
/// (1 cm or 2°) or more ends as `grasp_disturbed`, and no other does.
#[test]
fn committed_grasp_phases_past_the_limit_are_grasp_disturbed_and_no_others() {
    for dir in BASELINES {
        let run = read_run(&root().join(dir)).unwrap_or_else(|e| panic!("{e}"));
        for e in &run.episodes {
            let limit = if e.measure_unit == "deg" { 2.0 } else { 0.01 };
            let disturbed = e.failure == Some(FailureLabel::GraspDisturbed);
            assert_eq!(
                disturbed,
                e.grasp_phase_delta >= limit,
                "{dir} {} #{}: delta {} {}",
                e.task,
                e.trial,
                e.grasp_phase_delta,
                e.measure_unit
            );
        }
    }
}

/// The oracle's ceiling on MuJoCo with the paper's scene query points: at least 95% over the 180
/// episodes, and at least 80% on every task.
#[test]
fn the_mujoco_oracle_baseline_reaches_the_ceiling_on_every_task() {
    let dir = BASELINES[0];
    let run = read_run(&root().join(dir)).unwrap_or_else(|e| panic!("{e}"));
    let s = &run.summary.summary;
    assert_eq!(s.tasks.len(), 18, "{dir}: every task counts on MuJoCo");
    for t in &s.tasks {
        assert!(t.trials >= 10, "{dir} {}: {} trials", t.task, t.trials);
        assert!(t.successes * 10 >= t.trials * 8, "{dir} {}: {}/{}", t.task, t.successes, t.trials);
    }
    assert!(s.overall.successes * 100 >= s.overall.trials * 95, "{dir}: {}/{}", s.overall.successes, s.overall.trials);
}
