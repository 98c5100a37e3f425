//! `flowbench reproduce` on a committed run: its episodes rerun identically (timings aside); the
//! rerun compared (`--rerun`) with copies of the run planted with rounding, a reworded message or
//! a changed step count exits 3, 3 and 1, each episode classed; and a tasks file that no longer
//! defines the run's tasks is refused before anything runs.

use std::path::{Path, PathBuf};

use flowbench::results::record::EpisodeRecord;
use flowbench::results::store::read_episodes;

use crate::util::{flowbench, root, scratch};

/// A copy of the baseline in `dir` whose episodes `plant` changed (its config and summary as
/// committed).
fn planted(dir: &Path, plant: impl Fn(&mut EpisodeRecord)) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    for name in ["config.json", "summary.json"] {
        std::fs::copy(root().join(BASELINE).join(name), dir.join(name)).unwrap();
    }
    let mut lines = String::new();
    for mut r in read_episodes(&root().join(BASELINE).join("episodes.jsonl")).unwrap() {
        plant(&mut r);
        lines += &(serde_json::to_string(&r).unwrap() + "\n");
    }
    std::fs::write(dir.join("episodes.jsonl"), lines).unwrap();
    dir.to_path_buf()
}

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
    assert!(text.contains("2/2 episodes identical, 0 equal within tolerance or in wording only, 0 different"), "{text}");
    assert_eq!(read_episodes(&out.join("episodes.jsonl")).unwrap().len(), 2);

    // The same rerun against planted copies of the baseline, without running anything again.
    let dir = out.parent().unwrap().to_path_buf();
    let rerun = out.to_str().unwrap();
    let compare = |committed: &Path, extra: &[&str]| {
        let mut args = vec!["reproduce", committed.to_str().unwrap(), "--rerun", rerun];
        args.extend_from_slice(extra);
        flowbench(&args)
    };
    let (code, text) = compare(&root().join(BASELINE), &[]);
    assert!(code == 0 && text.contains("2/2 episodes identical"), "{text}");
    // A CPU vendor's rounding (a relative 1e-7 on the measure) and a reworded message: exit 3.
    let rounded = planted(&dir.join("rounded"), |r| match (r.task.as_str(), r.trial) {
        ("mug-pickup", 0) => r.measure = r.measure.map(|m| m * (1.0 + 1e-7)),
        ("drawer-close", 0) => r.message = Some("worded by a later commit".into()),
        _ => {}
    });
    let (code, text) = compare(&rounded, &[]);
    assert_eq!(code, 3, "{text}");
    assert!(text.contains("mug-pickup #0: within tolerance: measure "), "{text}");
    assert!(text.contains("drawer-close #0: message only: \"worded by a later commit\" → null"), "{text}");
    assert!(text.contains("0/2 episodes identical, 2 equal within tolerance or in wording only, 0 different"), "{text}");
    assert!(text.contains("tolerance 1e-4 relative, plus 0.1 mm, 0.01° and 2 ms absolute"), "the tolerance is stated: {text}");
    // Bit for bit only: the rounding is a real difference.
    let (code, text) = compare(&rounded, &["--tolerance", "0"]);
    assert!(code == 1 && text.contains("mug-pickup #0: DIFFERENT: measure ") && text.contains("(beyond tolerance)"), "{text}");
    assert!(text.contains("tolerance 0: floats must be bit-identical"), "{text}");
    // A step count is no rounding: exit 1, named.
    let stepped = planted(&dir.join("stepped"), |r| {
        if (r.task.as_str(), r.trial) == ("drawer-close", 0) {
            r.steps += 1;
        }
    });
    let (code, text) = compare(&stepped, &[]);
    assert!(code == 1 && text.contains("drawer-close #0: DIFFERENT: steps ") && text.contains("1 different"), "{text}");
    // Usage errors: a tolerance out of range, a "rerun" of another config.
    let (code, text) = compare(&rounded, &["--tolerance=-1"]);
    assert!(code == 2 && text.contains("--tolerance -1"), "{text}");
    let other = dir.join("other-seed");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::copy(out.join("episodes.jsonl"), other.join("episodes.jsonl")).unwrap();
    let config = std::fs::read_to_string(out.join("config.json")).unwrap();
    std::fs::write(other.join("config.json"), config.replacen("\"seed\": 0,", "\"seed\": 1,", 1)).unwrap();
    let (code, text) = flowbench(&["reproduce", BASELINE, "--rerun", other.to_str().unwrap()]);
    assert!(code == 2 && text.contains("not a rerun") && text.contains("run.seed: 0 → 1"), "{text}");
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
