//! What a resolved config records: the knobs its run cannot read, and the `flow` keys of how a
//! run is carried out, are taken out of the tree (so every committed config keeps its hash), and
//! a recorded config from before the native OSC is recognised.

use serde_json::Value;

use crate::control::config::ControllerKind;
use crate::flow::config::FlowConfig;
use crate::sim::config::SimConfig;

/// Whether a recorded config (a run's `config.json`) ran robosuite's OSC under its old name:
/// `control.controller: osc` from before the native OSC, whose runs record its gains
/// (`control.osc`). Read now, it would run the native controller instead.
pub fn recorded_before_native_osc(recorded: &Value) -> bool {
    let control = &recorded["control"];
    control["controller"].as_str() == Some(ControllerKind::Osc.as_str()) && control.get("osc").is_none()
}

/// What to say of such a config, and what to do.
pub const RENAMED_OSC: &str = "it ran `control.controller: osc` before the native OSC existed, which was robosuite's \
     controller, now `osc-robosuite` (docs/controllers.md); rerun its config with --set control.controller=osc-robosuite";

/// Takes out of a tree the `flow` keys of how a run is carried out ([`FlowConfig::EXECUTION_KEYS`]).
pub fn without_flow_execution_keys(tree: &mut Value) {
    if let Some(flow) = tree.get_mut("flow").and_then(Value::as_object_mut) {
        for key in FlowConfig::EXECUTION_KEYS {
            flow.remove(key);
        }
    }
}

/// Takes out of a resolved tree the knobs its run cannot read: `control.osc` unless the native
/// OSC runs. Its gains change no other controller's episode, and every config recorded before the
/// knob existed (every committed result's) keeps its hash and still reproduces. So are the `flow`
/// knobs of how a faulty model is borne ([`FlowConfig::DEFAULT_KNOBS`]) and the engines' `sim`
/// knobs when at their default.
pub fn without_unused_knobs(tree: &mut Value) {
    let default_sim = serde_json::to_value(SimConfig::default()).expect("the sim knobs serialize");
    if let Some(top) = tree.as_object_mut() {
        if top.get("sim") == Some(&default_sim) {
            top.remove("sim");
        }
    }
    if let Some(flow) = tree.get_mut("flow").and_then(Value::as_object_mut) {
        for (key, default) in FlowConfig::DEFAULT_KNOBS {
            if flow.get(key).and_then(Value::as_f64) == Some(default) {
                flow.remove(key);
            }
        }
    }
    let Some(control) = tree.get_mut("control").and_then(Value::as_object_mut) else { return };
    if control.get("controller").and_then(Value::as_str) != Some(ControllerKind::Osc.as_str()) {
        control.remove("osc");
    }
}

#[cfg(test)]
mod tests {

    use super::*;
    use crate::config::{config_diff, config_hash, load_config};
    use crate::sim::config::Solver;
    use crate::spec::load::SpecError;

    use crate::config::test_files::{base, root, sets, temp_file};

    #[test]
    fn the_fault_knobs_are_recorded_only_away_from_their_defaults() {
        let (c, v) = load_config(&base(), None, &[]).unwrap();
        assert_eq!((c.flow.server_retry_s, c.flow.sealed_memory_mb), (10.0, 8192));
        assert!(v["flow"].get("server_retry_s").is_none() && v["flow"].get("sealed_memory_mb").is_none(), "{}", v["flow"]);
        // A config recorded without them reads as the defaults, and resolves to itself.
        let dir = std::env::temp_dir().join(format!("flowbench-knobs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let saved = dir.join("config.json");
        std::fs::write(&saved, v.to_string()).unwrap();
        let (again, w) = load_config(&saved, None, &[]).unwrap();
        assert_eq!((again.flow, &w["flow"]), (c.flow, &v["flow"]));
        let (c, w) = load_config(&base(), None, &sets(&["flow.server_retry_s=1", "flow.sealed_memory_mb=256"])).unwrap();
        assert_eq!((c.flow.server_retry_s, c.flow.sealed_memory_mb), (1.0, 256));
        assert_eq!((&w["flow"]["server_retry_s"], &w["flow"]["sealed_memory_mb"]), (&serde_json::json!(1.0), &serde_json::json!(256)));
        let e = load_config(&base(), None, &sets(&["flow.server_retry_s=-1"])).unwrap_err().to_string();
        assert!(e.contains("flow.server_retry_s"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_osc_gains_are_recorded_only_when_the_native_osc_runs() {
        let (_, joint) = load_config(&base(), None, &sets(&["control.controller=joint"])).unwrap();
        assert!(joint["control"].get("osc").is_none(), "a joint run records no OSC gains: {}", joint["control"]);
        let (_, default) = load_config(&base(), None, &[]).unwrap();
        assert!(default["control"].get("osc").is_some(), "the default, the OSC, records its gains");
        // A joint run's hash is the one every joint run recorded before the knob: the committed
        // joint oracle's.
        let committed_path = root().join("results/controllers/mujoco-joint/oracle/config.json");
        let (_, committed) = load_config(&committed_path, None, &[]).unwrap();
        let raw: Value = serde_json::from_str(&std::fs::read_to_string(&committed_path).unwrap()).unwrap();
        assert_eq!(config_diff(&raw, &committed), Vec::<String>::new());
        for controller in ["osc-robosuite", "joint"] {
            let (_, v) =
                load_config(&base(), None, &sets(&[&format!("control.controller={controller}"), "control.osc.kp_translation=99"])).unwrap();
            assert!(v["control"].get("osc").is_none(), "{controller}");
        }
        let (c, osc) = load_config(&base(), None, &sets(&["control.controller=osc", "control.osc.kp_translation=99"])).unwrap();
        assert_eq!((c.control.osc.kp_translation, &osc["control"]["osc"]["kp_translation"]), (99.0, &serde_json::json!(99.0)));
        assert!(!recorded_before_native_osc(&osc) && !recorded_before_native_osc(&joint));
        let mut renamed = osc.clone();
        renamed["control"].as_object_mut().unwrap().remove("osc");
        assert!(recorded_before_native_osc(&renamed), "an osc run recorded without the native gains is robosuite's");
        // A recorded osc run's config reads back with its gains as it wrote them.
        let (_, again) = load_config(&temp_file("osc-run", &osc.to_string()), None, &[]).unwrap();
        assert_eq!(config_diff(&osc["control"], &again["control"]), Vec::<String>::new());
    }

    #[test]
    fn the_cloth_step_is_recorded_only_away_from_its_default() {
        let (c, v) = load_config(&base(), None, &[]).unwrap();
        assert_eq!(c.sim, SimConfig::default(), "flowbench.yaml's cloth step is the default");
        assert!(v.get("sim").is_none(), "a run at the default records no sim knobs: {v}");
        // Every committed run recorded before the knob keeps its hash: the MuJoCo oracle's.
        let committed_path = root().join("results/baselines/oracle-mujoco/config.json");
        let raw: Value = serde_json::from_str(&std::fs::read_to_string(&committed_path).unwrap()).unwrap();
        let (recorded, committed) = load_config(&committed_path, None, &[]).unwrap();
        assert_eq!((config_diff(&raw, &committed), recorded.sim), (Vec::<String>::new(), SimConfig::default()));
        let (c, w) =
            load_config(&base(), None, &sets(&["sim.cloth.tolerance=1e-6", "sim.cloth.timestep_s=0.004", "sim.cloth.solver=newton"]))
                .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((c.sim.cloth.tolerance, c.sim.cloth.timestep_s, c.sim.cloth.solver), (1e-6, 0.004, Solver::Newton));
        assert_eq!(
            (&w["sim"]["cloth"]["tolerance"], &w["sim"]["cloth"]["solver"]),
            (&serde_json::json!(1e-6), &serde_json::json!("newton"))
        );
        assert_ne!(config_hash(&w), config_hash(&v));
        // The run's recorded config reads back as it was written.
        let (again, back) = load_config(&temp_file("cloth-run", &w.to_string()), None, &[]).unwrap();
        assert_eq!((again.sim, config_diff(&w["sim"], &back["sim"])), (c.sim, Vec::<String>::new()));
        for (arg, field) in [
            ("sim.cloth.solver=cholesky", "sim.cloth.solver"),
            ("sim.cloth.cone=round", "sim.cloth.cone"),
            ("sim.cloth.iterations=0", "sim.cloth.iterations"),
            ("sim.cloth.iterations=-5", "sim.cloth.iterations"),
            ("sim.cloth.tolerance=-1e-6", "sim.cloth.tolerance"),
            ("sim.cloth.impratio=0", "sim.cloth.impratio"),
            ("sim.cloth.warmstart=sometimes", "sim.cloth.warmstart"),
            ("sim.cloth.timestep_s=0", "sim.cloth.timestep_s"),
            ("sim.cloth.timestep_s=0.1", "sim.cloth.timestep_s"),
        ] {
            let e = load_config(&base(), None, &sets(&[arg])).unwrap_err();
            assert!(matches!(&e, SpecError::Invalid { field: f, .. } if f == field), "{arg}: {e}");
            assert!(e.to_string().contains(&format!("--set {arg}")), "{e}");
        }
        let e = load_config(&base(), None, &sets(&["sim.cloth.substeps=2"])).unwrap_err().to_string();
        assert!(e.contains("sim.cloth.substeps"), "an unknown knob is named: {e}");
    }
}
