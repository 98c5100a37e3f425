//! The learned baseline (`--model baseline`, models/scaleflow/) through the harness: offline it
//! scores well under `null` on the committed sample shard, and in the closed loop it beats `null`
//! and the surface-normal heuristic on the same tasks and trials.

use serde_json::Value;

use crate::util::{episode, flowbench, root, scratch};

/// Clips in the committed sample shard (`make dataset`'s 64 clips to a shard).
const SAMPLE_CLIPS: usize = 64;

/// A dataset directory holding only the committed sample shard as its test split.
fn sample_dataset() -> std::path::PathBuf {
    let committed = root().join("results/datasets/reference");
    let dir = scratch("baseline-sample-dataset");
    std::fs::create_dir_all(dir.join("test")).unwrap();
    std::fs::copy(committed.join("test-shard-00000.npz"), dir.join("test/shard-00000.npz")).unwrap();
    let mut manifest: Value = serde_json::from_str(&std::fs::read_to_string(committed.join("manifest.json")).unwrap()).unwrap();
    manifest["splits"]["test"]["shards"] = serde_json::json!(["test/shard-00000.npz"]);
    manifest["splits"]["test"]["clips"] = serde_json::json!(SAMPLE_CLIPS);
    std::fs::write(dir.join("manifest.json"), serde_json::to_string_pretty(&manifest).unwrap()).unwrap();
    dir
}

fn overall_ade_cm(data: &std::path::Path, model: &str) -> f64 {
    let out = data.join(format!("score-{}", model.replace(':', "_")));
    let (code, text) = flowbench(&["score", "--model", model, "--data", data.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "score {model}: {text}");
    let score: Value = serde_json::from_str(&std::fs::read_to_string(out.join("score.json")).unwrap()).unwrap();
    score["overall"]["ade_cm"]["mean"].as_f64().unwrap_or_else(|| panic!("no overall ADE in {score}"))
}

#[test]
fn offline_the_baseline_scores_well_under_null_on_the_sample_shard() {
    let data = sample_dataset();
    let (baseline, null) = (overall_ade_cm(&data, "baseline"), overall_ade_cm(&data, "null"));
    assert!(baseline < 0.7 * null, "baseline ADE {baseline:.2} cm against null's {null:.2} cm");
}

/// Cases the committed runs separate (results/leaderboard-runs/): the surface-normal heuristic
/// fails the mug's pickup on these trials and passes drawer-close #0.
const CLOSED_LOOP_CASES: [(&str, u32); 4] = [("mug-pickup", 0), ("mug-pickup", 1), ("mug-pickup", 2), ("drawer-close", 0)];

#[test]
fn in_the_closed_loop_the_baseline_beats_null_and_the_surface_normal_heuristic() {
    let heuristic = "python:policies/examples/surface_normal.py:SurfaceNormal";
    let (mut mine, mut null, mut theirs) = (0, 0, 0);
    for (task, trial) in CLOSED_LOOP_CASES {
        mine += u32::from(episode(task, trial, "baseline").success);
        null += u32::from(episode(task, trial, "null").success);
        theirs += u32::from(episode(task, trial, heuristic).success);
    }
    assert_eq!(null, 0, "null must fail every case");
    assert!(mine > theirs, "baseline {mine} against the surface-normal heuristic's {theirs} of {}", CLOSED_LOOP_CASES.len());
}
