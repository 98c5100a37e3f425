//! The grasp phase may neither do nor undo the task: one that moves the task measure ends the
//! episode as `grasp_disturbed` before any policy step, and the reports count it apart. The run
//! also records the task definitions it ran, so both hashes see the edited tasks file.

use flowbench::judge::failure::FailureLabel;
use flowbench::spec::config_load::{sha256_hex, TASK_DEFINITIONS_KEY};

use crate::util::{flowbench, root, run_episodes, scratch};

/// tasks.yaml with the laptop's lid twelve times heavier and swinging freely (no damping, no
/// friction), so that it falls shut while the hand takes its handle.
fn free_heavy_lid() -> String {
    let text = std::fs::read_to_string(root().join("tasks.yaml")).unwrap();
    let at = text.find("  - id: laptop\n").expect("tasks.yaml has the laptop");
    let (before, laptop) = text.split_at(at);
    let (mass, hinge) = ("lid_mass_kg: 0.25", "damping: 0.2\n      frictionloss: 0.5");
    assert!(laptop.contains(mass) && laptop.contains(hinge), "the laptop's entry in tasks.yaml changed: update this edit");
    let edited = laptop.replacen(mass, "lid_mass_kg: 3.0", 1).replacen(hinge, "damping: 0.0\n      frictionloss: 0.0", 1);
    format!("{before}{edited}")
}

#[test]
fn a_grasp_phase_that_moves_the_measure_ends_the_episode_as_grasp_disturbed() {
    let dir = scratch("grasp-disturbed");
    let tasks = dir.join("tasks.yaml");
    std::fs::write(&tasks, free_heavy_lid()).unwrap();
    let out = dir.join("run");
    let file = format!("run.tasks_file={}", tasks.display());
    let args = ["run", "--model", "null", "--tasks", "laptop-close", "--trials", "1", "--jobs", "1", "--set", &file];
    let (code, text) = flowbench(&[&args[..], &["--out", out.to_str().unwrap()]].concat());
    assert_eq!(code, 0, "{text}");

    let r = &run_episodes(&out)[0];
    assert_eq!(r.failure, Some(FailureLabel::GraspDisturbed), "{r:?}");
    assert!(!r.success && r.steps == 0 && r.predictions == 0, "no policy step may run: {r:?}");
    assert!(r.grasp_phase_delta >= 2.0, "{r:?}");
    let message = r.message.as_deref().unwrap();
    assert!(message.contains(&format!("{:.4} deg", r.grasp_phase_delta)) && message.contains("the limit is 2 deg"), "{message}");

    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!((summary["grasp_disturbed"].as_u64(), summary["model_errors"].as_u64()), (Some(1), Some(0)), "{summary}");
    assert_eq!((summary["overall"]["trials"].as_u64(), summary["overall"]["successes"].as_u64()), (Some(1), Some(0)));
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(table.contains("grasp_disturbed×1") && table.contains("grasp_disturbed in 1 episode(s)"), "{table}");
    let csv = std::fs::read_to_string(out.join("table.csv")).unwrap();
    assert!(
        csv.lines().next().unwrap().ends_with(",model_errors,grasp_disturbed") && csv.lines().last().unwrap().ends_with(",0,1"),
        "{csv}"
    );

    // config.json holds the edited definition of the task run (and no other), and the
    // provenance its hash.
    let config: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("config.json")).unwrap()).unwrap();
    let defs = &config[TASK_DEFINITIONS_KEY];
    assert_eq!(defs["tasks"].as_array().unwrap().len(), 1, "{defs}");
    assert_eq!(defs["tasks"][0]["id"], "laptop-close");
    assert_eq!(defs["objects"][0]["builder"]["lid_mass_kg"], 3.0);
    let p = &summary["provenance"];
    assert_eq!(p["tasks_sha256"].as_str().unwrap(), sha256_hex(defs));
    assert_eq!(p["config_hash"].as_str().unwrap(), flowbench::spec::config_hash(&config));
    assert_eq!((p["privileged"].as_bool(), p["model_in_process"].as_bool()), (Some(false), Some(false)), "{p}");
    assert!(p["git_dirty"].is_boolean(), "{p}");
}
