//! The oracle solves every task on a fixed seed, its grasp phase does not do the task, the same
//! seed gives the same episode, bit for bit (timings aside), and the engine times its renders and
//! physics steps.
//!
//! How "the same" is checked depends on the engine. MuJoCo's episodes are the same on every
//! machine of a kind (docs/reproducibility.md), so each live episode must equal the committed
//! oracle baseline's record of that trial, field by field: a check across machines and commits,
//! at half the cost of running each episode twice. SAPIEN's are the same only on the machine that
//! ran them, so there the solving episode is run a second time in this process.

use flowbench::report::reproduce::{differing_fields, Tolerance};
use flowbench::report::run_summary::read_run;
use flowbench::results::record::EpisodeRecord;

use crate::util::{model_episode, root, task_ids_on, without_timings};

/// The fixed seeds (trials) tried in order until the oracle succeeds.
const TRIALS: [u32; 3] = [0, 1, 2];
/// MuJoCo's committed oracle run (seed 0, the project's config).
const MUJOCO_BASELINE: &str = "results/baselines/oracle-mujoco";

on_each_backend!(the_oracle_solves_each_task_and_reruns_identically, super::oracle_solves);

fn oracle_solves(backend: &str) {
    let committed = (backend == "mujoco").then(|| read_run(&root().join(MUJOCO_BASELINE)).unwrap_or_else(|e| panic!("{e}")).episodes);
    for id in task_ids_on(backend) {
        let mut solved = None;
        let mut tried = Vec::new();
        for trial in TRIALS {
            let r = model_episode(backend, &id, trial, "oracle");
            // The grasp phase stands in for manual placement: it must not do the task.
            let limit = if r.measure_unit == "deg" { 2.0 } else { 0.01 };
            assert!(
                r.grasp_phase_delta < limit,
                "{id} #{trial}: the grasp phase moved the measure by {} {}",
                r.grasp_phase_delta,
                r.measure_unit
            );
            if let Some(episodes) = &committed {
                same_as_committed(episodes, &r);
            }
            engine_stages_are_timed(&r);
            if r.success {
                solved = Some((trial, r));
                break;
            }
            tried.push(format!("#{trial}: {:?} {:?}", r.failure, r.message));
        }
        let (trial, first) = solved.unwrap_or_else(|| panic!("{id}: the oracle failed every fixed seed: {tried:?}"));
        if committed.is_none() {
            let again = model_episode(backend, &id, trial, "oracle");
            assert_eq!(without_timings(&first), without_timings(&again), "{id} #{trial}: a rerun differs");
        }
    }
}

/// Every engine times its renders and physics steps: an episode has both, so both stages are
/// above zero, and neither is left to `cloud` and `other`. Regression: SAPIEN timed neither, and
/// its renders were counted as the cloud's time.
fn engine_stages_are_timed(r: &EpisodeRecord) {
    for stage in ["render", "physics"] {
        let ms = r.stage_wall_ms.get(stage).copied().unwrap_or(0.0);
        assert!(ms > 0.0, "{} #{}: the `{stage}` stage is {ms} ms: {:?}", r.task, r.trial, r.stage_wall_ms);
    }
}

/// The live episode equals the committed baseline's record of its (task, trial), timings aside.
fn same_as_committed(committed: &[EpisodeRecord], live: &EpisodeRecord) {
    let (id, trial) = (&live.task, live.trial);
    let recorded =
        committed.iter().find(|e| &e.task == id && e.trial == trial).unwrap_or_else(|| panic!("{MUJOCO_BASELINE} has no {id} #{trial}"));
    let diffs = differing_fields(recorded, live, &Tolerance::default());
    assert!(
        diffs.is_empty(),
        "{id} #{trial} differs from {MUJOCO_BASELINE} (the harness or flowbench.yaml changed what the oracle does; \
         if that is intended, remake the baseline as docs/results.md's \"Committed results\" says): {diffs:?}"
    );
}
