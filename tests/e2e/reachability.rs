//! Before any physics: for every task and every corner of its randomisation, the grasp and the
//! whole ideal motion have IK solutions from the chosen start configuration.

use flowbench::episode::grasp_phase::plan_grasp;
use flowbench::scene::{build_trial_from, extreme_draws};
use flowbench::sim::config::SimConfig;
use flowbench::sim::{open, Backend};
use flowbench::spec::seed::SeedRng;

use crate::util::{all_task_ids, config, kinematics, tasks};

#[test]
fn every_task_is_reachable_at_its_randomisation_extremes() {
    let cfg = config();
    let mut failures = Vec::new();
    for id in all_task_ids() {
        let t = tasks().task(&id).unwrap();
        let (o, s) = (tasks().object(&t.object).unwrap(), tasks().scene(&t.scene).unwrap());
        for (k, draw) in extreme_draws(t).iter().enumerate() {
            let trial = build_trial_from(t, o, s, &cfg.camera, k as u64, draw);
            let mut engine = open(Backend::Mujoco, &trial.desc, &SimConfig::default()).unwrap();
            match plan_grasp(engine.as_mut(), &trial, t, kinematics(), &cfg, &SeedRng::new(k as u64)) {
                Ok((plan, _)) if plan.path_feasible => {}
                Ok((plan, _)) => failures.push(format!("{id} {draw:?}: the ideal path leaves IK's reach ({} waypoints)", plan.path_len)),
                Err(e) => failures.push(format!("{id} {draw:?}: {e}")),
            }
        }
    }
    assert!(failures.is_empty(), "{} unreachable layouts:\n{}", failures.len(), failures.join("\n"));
}
