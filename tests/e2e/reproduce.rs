//! `flowbench reproduce` on a committed run: its episodes rerun identically (timings aside), and a
//! tasks file that no longer defines the run's tasks is refused before anything runs.

use crate::util::{flowbench, root, scratch};

const BASELINE: &str = "results/baselines/oracle-mujoco";

#[test]
fn two_tasks_of_the_mujoco_baseline_reproduce() {
    let out = scratch("reproduce").join("rerun");
    let (code, text) = flowbench(&[
        "reproduce",
        BASELINE,
        "--tasks",
        "mug-pickup,drawer-close",
        "--trials",
        "1",
        "--jobs",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("mug-pickup #0: identical") && text.contains("drawer-close #0: identical"), "{text}");
    assert!(text.contains("2/2 episodes identical"), "{text}");
    assert_eq!(flowbench::results::store::read_episodes(&out.join("episodes.jsonl")).unwrap().len(), 2);
}

#[test]
fn an_edited_tasks_file_or_too_many_trials_is_refused_in_one_line() {
    let dir = scratch("reproduce-edited");
    let tasks = std::fs::read_to_string(root().join("tasks.yaml")).unwrap();
    let edited = tasks.replacen("success: {kind: lifted, min_m: 0.15}", "success: {kind: lifted, min_m: 0.16}", 1);
    assert_ne!(edited, tasks);
    std::fs::write(dir.join("tasks.yaml"), edited).unwrap();
    let baseline = root().join(BASELINE);
    // The recorded `tasks.yaml` is the project root's (docs/install.md): here a root whose tasks
    // file was edited.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_flowbench"))
        .args(["reproduce", baseline.to_str().unwrap(), "--tasks", "safe-open", "--trials", "1"])
        .env("FLOWBENCH_ROOT", &dir)
        .output()
        .unwrap();
    let (code, text) =
        (out.status.code().unwrap(), String::from_utf8_lossy(&out.stderr).to_string() + &String::from_utf8_lossy(&out.stdout));
    assert_eq!((code, text.lines().count()), (2, 1), "{text}");
    assert!(text.contains("no longer defines the run's tasks") && text.contains("tasks.mug-pickup.success.min_m: 0.15 → 0.16"), "{text}");
    let (code, text) = flowbench(&["reproduce", BASELINE, "--trials", "11"]);
    assert!(code == 2 && text.contains("--trials 11") && text.contains("10 trials"), "{text}");
    // A config.json that is not the one the summary hashed: the run's files do not belong together.
    let copy = dir.join("run");
    std::fs::create_dir_all(&copy).unwrap();
    for name in ["summary.json", "episodes.jsonl"] {
        std::fs::copy(root().join(BASELINE).join(name), copy.join(name)).unwrap();
    }
    let config = std::fs::read_to_string(root().join(BASELINE).join("config.json")).unwrap();
    assert!(config.contains("\"seed\": 0,"), "the baseline runs seed 0");
    std::fs::write(copy.join("config.json"), config.replacen("\"seed\": 0,", "\"seed\": 1,", 1)).unwrap();
    let (code, text) = flowbench(&["reproduce", copy.to_str().unwrap(), "--trials", "1"]);
    assert_eq!((code, text.lines().count()), (2, 1), "{text}");
    assert!(text.contains("the summary records") && text.contains("do not belong together"), "{text}");
}
