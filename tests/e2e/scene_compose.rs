//! The MuJoCo scene's composition reuses one robosuite world per process (envs/mujoco_scene.py):
//! every task's trials compose to the same MJCF, text for text, as from a newly built world, in
//! an order where a world edited by an earlier merge would show.

use flowbench::scene::build_trial;
use flowbench::sim::{mjcf, python};
use pyo3::prelude::*;

use crate::util::{all_task_ids, config, tasks};

#[test]
fn the_cached_robot_world_composes_every_trial_as_a_fresh_one_does() {
    python::init().unwrap();
    let cfg = config();
    let mut fragments = Vec::new();
    for id in all_task_ids() {
        let t = tasks().task(&id).unwrap();
        for seed in 0..2 {
            let trial = build_trial(t, tasks().object(&t.object).unwrap(), tasks().scene(&t.scene).unwrap(), &cfg.camera, seed);
            fragments.push((format!("{id} #{seed}"), mjcf::scene_fragment(&trial.desc)));
        }
    }
    Python::attach(|py| {
        let scene = py.import("envs.mujoco_scene").unwrap();
        let compose = |f: &str, name: &str| -> String { scene.getattr(name).unwrap().call1((f,)).unwrap().extract().unwrap() };
        // Every fragment twice through the cache (the second after all the others have merged).
        let cached: Vec<String> = fragments.iter().map(|(_, f)| compose(f, "compose")).collect();
        for ((trial, f), first) in fragments.iter().zip(&cached) {
            let fresh = compose(f, "compose_fresh");
            assert!(*first == fresh, "{trial}: the cached world composes a different MJCF from a fresh one");
            assert!(compose(f, "compose") == fresh, "{trial}: composing again changed the MJCF");
        }
    });
}
