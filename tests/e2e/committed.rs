//! The committed results hold what the README says of them, read from the files (cheap: no
//! episode runs here).

use std::path::{Path, PathBuf};

use flowbench::config::config_hash;
use flowbench::judge::failure::FailureLabel;
use flowbench::report::run_summary::read_run;

use crate::util::root;

/// The oracle's reference runs, one per engine.
const BASELINES: [&str; 2] = ["results/baselines/oracle-mujoco", "results/baselines/oracle-sapien"];

/// The controller study's folders (`make controllers`), each a run per policy: ENGINE-CONTROLLER
/// for the 18 tasks, ablation-CONTROLLER for the paper's ablation.
const STUDY: [&str; 6] = ["mujoco-joint", "mujoco-osc", "sapien-joint", "sapien-osc", "ablation-joint", "ablation-osc"];

/// The run directories one level down in `group`, sorted.
fn runs_in(group: &str) -> Vec<PathBuf> {
    let mut points: Vec<PathBuf> = std::fs::read_dir(root().join(group))
        .unwrap_or_else(|e| panic!("{group}: {e}"))
        .map(|d| d.expect("a directory entry").path())
        .filter(|p| p.join("summary.json").is_file())
        .collect();
    points.sort();
    assert!(!points.is_empty(), "{group} holds no run");
    points
}

/// Every committed run directory: the baselines, the gate's, the noise curve's, the
/// leaderboard's points and the controller study's.
fn committed_runs() -> Vec<PathBuf> {
    let mut dirs = vec![root().join("results/baselines/ci-gate")];
    dirs.extend(BASELINES.iter().map(|d| root().join(d)));
    let study = STUDY.map(|f| format!("results/controllers/{f}"));
    for group in ["results/noise-curve", "results/leaderboard-runs"].into_iter().chain(study.iter().map(String::as_str)) {
        dirs.extend(runs_in(group));
    }
    dirs
}

/// The controller study compares each policy with itself under two controllers, so each pair of
/// folders must hold the same policies on the same tasks, trials and seeds, each run under the
/// controller (and on the engine) its folder names, and nothing else in its config differing.
#[test]
fn the_controller_study_pairs_each_policy_with_itself() {
    for (joint, osc) in [("mujoco-joint", "mujoco-osc"), ("sapien-joint", "sapien-osc"), ("ablation-joint", "ablation-osc")] {
        let (a, b) = (runs_in(&format!("results/controllers/{joint}")), runs_in(&format!("results/controllers/{osc}")));
        let names = |v: &[PathBuf]| v.iter().map(|p| p.file_name().unwrap().to_owned()).collect::<Vec<_>>();
        assert_eq!(names(&a), names(&b), "{joint} and {osc} hold different policies");
        for (da, db) in a.iter().zip(&b) {
            let (mut ca, mut cb) = (config_of(da), config_of(db));
            assert_eq!(ca["control"]["controller"], "joint", "{}", da.display());
            assert_eq!(cb["control"]["controller"], "osc", "{}", db.display());
            let engine = if joint.starts_with("sapien") { "sapien" } else { "mujoco" };
            assert_eq!(ca["run"]["backend"], engine, "{}", da.display());
            for c in [&mut ca, &mut cb] {
                let control = c["control"].as_object_mut().expect("a control block");
                control.remove("controller");
                control.remove("osc");
            }
            assert_eq!(ca, cb, "{} and {} differ in more than the controller", da.display(), db.display());
            let seeds = |d: &Path| {
                let mut s: Vec<_> = read_run(d).unwrap().episodes.iter().map(|e| (e.task.clone(), e.trial, e.seed)).collect();
                s.sort();
                s
            };
            assert_eq!(seeds(da), seeds(db), "{} and {} ran different trials", da.display(), db.display());
        }
    }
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
/// no committed baseline episode ends as `grasp_disturbed`, and every one's grasp phase moved the
/// measure by less than 3 mm or 0.6°, far enough below the limit (1 cm or 2°) that another
/// machine's rounding cannot carry a rerun across it.
///
/// Regression (issue #12): 7 of 10 SAPIEN toycar-putdown trials moved the held car by 1.04–1.36 cm.
#[test]
fn no_committed_grasp_phase_comes_near_the_limit() {
    for dir in BASELINES {
        let run = read_run(&root().join(dir)).unwrap_or_else(|e| panic!("{e}"));
        for e in &run.episodes {
            let near = if e.measure_unit == "deg" { 0.6 } else { 0.003 };
            assert!(e.failure != Some(FailureLabel::GraspDisturbed), "{dir} {} #{}: {:?}", e.task, e.trial, e.message);
            assert!(e.grasp_phase_delta < near, "{dir} {} #{}: delta {} {}", e.task, e.trial, e.grasp_phase_delta, e.measure_unit);
        }
    }
}

/// The oracle's ceiling with the paper's scene query points: at least 80% on every task on both
/// engines (the fold is n/a on SAPIEN), and at least 95% over MuJoCo's 180 episodes.
#[test]
fn the_oracle_baselines_reach_the_ceiling_on_every_task() {
    for (dir, tasks) in BASELINES.into_iter().zip([18, 17]) {
        let (tasks_run, _) = at_the_ceiling_on_every_task(dir);
        assert_eq!(tasks_run, tasks, "{dir}: every task the engine supports counts");
    }
    let (successes, trials) = at_the_ceiling_on_every_task(BASELINES[0]).1;
    assert!(successes * 100 >= trials * 95, "{}: {successes}/{trials}", BASELINES[0]);
}

/// Asserts that every task of the run in `dir` has at least 10 trials and 80 % success; returns
/// the number of tasks and the overall (successes, trials).
fn at_the_ceiling_on_every_task(dir: &str) -> (usize, (u32, u32)) {
    let run = read_run(&root().join(dir)).unwrap_or_else(|e| panic!("{e}"));
    let s = &run.summary.summary;
    for t in &s.tasks {
        assert!(t.trials >= 10, "{dir} {}: {} trials", t.task, t.trials);
        assert!(t.successes * 10 >= t.trials * 8, "{dir} {}: {}/{}", t.task, t.successes, t.trials);
    }
    (s.tasks.len(), (s.overall.successes, s.overall.trials))
}

/// The oracle's ceiling holds under either controller on either engine: at least 80 % on every
/// task and 95 % overall in the controller study's 10-trial runs, so neither controller is the
/// reason a model fails.
#[test]
fn the_oracle_reaches_the_ceiling_under_both_controllers() {
    for folder in ["mujoco-joint", "mujoco-osc", "sapien-joint", "sapien-osc"] {
        let dir = format!("results/controllers/{folder}/oracle");
        let (successes, trials) = at_the_ceiling_on_every_task(&dir).1;
        assert!(successes * 100 >= trials * 95, "{dir}: {successes}/{trials}");
    }
}
