//! The MuJoCo scene's composition reuses one robosuite world per process (envs/mujoco_scene.py):
//! every task's trials compose to the same MJCF, text for text, as from a newly built world, in
//! an order where a world edited by an earlier merge would show; and a model kept from an earlier
//! trial and edited to the next (envs/mujoco_models.py) equals that trial's fresh compile.

use flowbench::scene::build_trial;
use flowbench::sim::{mjcf, python};
use pyo3::prelude::*;

use crate::util::{all_task_ids, config, tasks};

/// Every task's first `trials` trials in plan order: (name, objects fragment, whether the scene
/// has no cloth).
pub fn trial_fragments(trials: u64) -> Vec<(String, String, bool)> {
    let cfg = config();
    let mut out = Vec::new();
    for id in all_task_ids() {
        let t = tasks().task(&id).unwrap();
        for seed in 0..trials {
            let trial = build_trial(t, tasks().object(&t.object).unwrap(), tasks().scene(&t.scene).unwrap(), &cfg.camera, seed);
            out.push((format!("{id} #{seed}"), mjcf::scene_fragment(&trial.desc), trial.desc.cloth.is_none()));
        }
    }
    out
}

#[test]
fn the_cached_robot_world_composes_every_trial_as_a_fresh_one_does() {
    python::init().unwrap();
    let fragments = trial_fragments(2);
    Python::attach(|py| {
        let scene = py.import("envs.mujoco_scene").unwrap();
        let compose = |f: &str, name: &str| -> String { scene.getattr(name).unwrap().call1((f,)).unwrap().extract().unwrap() };
        // Every fragment twice through the cache (the second after all the others have merged).
        let cached: Vec<String> = fragments.iter().map(|(_, f, _)| compose(f, "compose")).collect();
        for ((trial, f, _), first) in fragments.iter().zip(&cached) {
            let fresh = compose(f, "compose_fresh");
            assert!(*first == fresh, "{trial}: the cached world composes a different MJCF from a fresh one");
            assert!(compose(f, "compose") == fresh, "{trial}: composing again changed the MJCF");
        }
    });
}

/// The kept-model path (envs/mujoco_models.py) against a fresh compile: four trials of every task
/// in plan order through one worker's kept models, each model compared with the trial's own fresh
/// compile on every array. A copy that missed a field, or a structure key that let two different
/// structures share a model, shows as a differing field.
#[test]
fn a_kept_model_edited_for_each_trial_equals_a_fresh_compile() {
    python::init().unwrap();
    let trials = trial_fragments(4);
    Python::attach(|py| {
        let models = py.import("envs.mujoco_models").unwrap();
        let kept = models.getattr("KeptModels").unwrap().call0().unwrap();
        for (trial, fragment, editable) in &trials {
            let (m, handle): (Bound<'_, PyAny>, Bound<'_, PyAny>) =
                kept.call_method1("take", (fragment, *editable)).unwrap().extract().unwrap();
            let fresh = models.getattr("fresh").unwrap().call1((fragment,)).unwrap();
            let differ: Vec<String> = models.getattr("differences").unwrap().call1((&m, &fresh)).unwrap().extract().unwrap();
            assert!(differ.is_empty(), "{trial}: the kept model differs from a fresh compile in {differ:?}");
            kept.call_method1("give_back", (&m, &handle)).unwrap();
        }
        let (compiled, edited): (usize, usize) =
            (kept.getattr("compiled").unwrap().extract().unwrap(), kept.getattr("edited").unwrap().extract().unwrap());
        assert_eq!(compiled + edited, trials.len());
        // Not a test of nothing: most trials here were made by editing a kept model.
        assert!(edited > trials.len() / 3, "only {edited} of {} trials edited a kept model", trials.len());
    });
}
