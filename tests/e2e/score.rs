//! `flowbench score` through the binary on a synthetic dataset directory (shards written with the
//! library's `write_shard`, no engine): the figures in score.json, the default output folder, and
//! the one-line refusals with exit 2.

use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use flowbench::dataset::schema::{Clip, PointClass, SCHEMA_VERSION};
use flowbench::dataset::score_check::dataset_tasks_sha256;
use flowbench::dataset::shard::{write_shard, ShardShape};
use flowbench::spec::seed::SeedRng;

use crate::util::{flowbench, scratch, tasks};

/// A clip of `task` seen by a camera at the world's origin (camera frame = world frame), the
/// moving half of its candidates sliding 1.5 cm along x per step, plus two embodiment points.
fn clip(task: &str, seed: u64, candidates: usize) -> Clip {
    let mut rng = SeedRng::new(seed);
    let query: Vec<[f32; 3]> = (0..candidates).map(|_| [rng.range(-0.2, 0.2) as f32, rng.range(-0.2, 0.2) as f32, 1.0]).collect();
    let query_label: Vec<u8> = (0..candidates).map(|i| if i % 2 == 0 { 1 } else { 2 }).collect();
    let flow = query
        .iter()
        .zip(&query_label)
        .map(|(q, &l)| (0..=3).map(|k| [q[0] + if l == 1 { 0.015 * k as f32 } else { 0.0 }, q[1], q[2]]).collect())
        .collect();
    let mut scene: Vec<[f32; 6]> = query.iter().map(|q| [q[0], q[1], q[2], 0.5, 0.5, 0.5]).collect();
    scene.extend([[0.0, 0.3, 0.9, 1.0, 0.8, 0.7]; 2]);
    let mut scene_label = query_label.clone();
    scene_label.extend([PointClass::Embodiment.code(); 2]);
    let eye = |r: usize, c: usize| if r == c { 1.0 } else { 0.0 };
    Clip {
        task: task.into(),
        instruction: "open Safe".into(),
        seed,
        view: 0,
        progress: 0.3,
        scene,
        scene_label,
        query,
        query_label,
        flow,
        camera_k: [[500.0, 0.0, 320.0], [0.0, 500.0, 180.0], [0.0, 0.0, 1.0]],
        camera_pose: std::array::from_fn(|r| std::array::from_fn(|c| eye(r, c) as f32)),
        grasp_point: [0.0, 0.0, 1.0],
        increments: vec![std::array::from_fn(|r| std::array::from_fn(|c| if (r, c) == (0, 3) { 0.015 } else { eye(r, c) })); 3],
    }
}

const TASKS: [&str; 2] = ["drawer-close", "safe-open"];

/// A dataset of two tasks × three test clips (two shards), its manifest edited by `edit`.
fn dataset(name: &str, edit: impl FnOnce(&mut Value)) -> (PathBuf, Vec<Clip>) {
    let dir = scratch(&format!("score-{name}"));
    std::fs::create_dir_all(dir.join("test")).unwrap();
    let clips: Vec<Clip> =
        TASKS.iter().enumerate().flat_map(|(t, id)| (0..3).map(move |i| clip(id, 100 * t as u64 + i, 60 + 40 * i as usize))).collect();
    let shape = ShardShape { scene_rows: 200, query_rows: 140, horizon: 3 };
    write_shard(&dir.join("test/shard-00000.npz"), &clips[..4], shape).unwrap();
    write_shard(&dir.join("test/shard-00001.npz"), &clips[4..], shape).unwrap();
    let ids: Vec<String> = TASKS.iter().map(|s| s.to_string()).collect();
    let mut m = json!({
        "schema_version": SCHEMA_VERSION,
        "tasks_sha256": dataset_tasks_sha256(tasks()),
        "request": {"tasks": ids},
        "splits": {"test": {"clips": clips.len(), "shards": ["test/shard-00000.npz", "test/shard-00001.npz"]}},
    });
    edit(&mut m);
    std::fs::write(dir.join("manifest.json"), serde_json::to_string_pretty(&m).unwrap()).unwrap();
    (dir, clips)
}

fn score(dir: &Path, extra: &[&str]) -> (i32, String) {
    let mut args = vec!["score", "--data", dir.to_str().unwrap()];
    args.extend_from_slice(extra);
    flowbench(&args)
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

#[test]
fn the_oracle_scores_zero_and_null_the_labels_mean_displacement() {
    let (dir, clips) = dataset("figures", |_| {});
    let (code, text) = score(&dir, &["--model", "oracle"]);
    assert_eq!(code, 0, "{text}");
    let out = dir.join("scores/oracle-test");
    let r = read_json(&out.join("score.json"));
    assert_eq!((r["model"].as_str(), r["split"].as_str(), r["schema_version"].as_u64()), (Some("oracle"), Some("test"), Some(1)));
    assert_eq!(r["overall"]["clips"], 6);
    assert_eq!(r["overall"]["model_errors"], 0);
    for key in ["ade_cm", "fde_cm", "min_ade_cm", "min_fde_cm"] {
        assert!(r["overall"][key]["mean"].as_f64().unwrap() < 1e-4, "{key}: {}", r["overall"][key]);
    }
    assert_eq!(r["tasks"].as_array().unwrap().iter().map(|t| t["task"].as_str().unwrap()).collect::<Vec<_>>(), TASKS);
    // At most 128 of the 60, 100 and 140 candidates are queried.
    let queried: Vec<u64> = r["per_clip"].as_array().unwrap().iter().map(|c| c["queries"].as_u64().unwrap()).collect();
    assert_eq!(queried, [60, 100, 128, 60, 100, 128]);
    let md = std::fs::read_to_string(out.join("score.md")).unwrap();
    assert!(md.contains("| **all** | 6 | 0 | 0.00 [0.00, 0.00] | 0.00 [0.00, 0.00] |"), "{md}");
    assert!(text.contains("| **all** |"), "the table is printed: {text}");

    // Null: moving points move 1.5 cm a step, static ones none, half and half (60 and 100
    // candidates: every one queried; 140: a subset, hence a margin). ADE = (1.5 + 3 + 4.5) / 3 / 2.
    let out = dir.join("null");
    let (code, text) = score(&dir, &["--model", "null", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{text}");
    let r = read_json(&out.join("score.json"));
    let per_clip: Vec<f64> = r["per_clip"].as_array().unwrap().iter().map(|c| c["accuracy"]["ade_cm"].as_f64().unwrap()).collect();
    for (c, got) in clips.iter().zip(&per_clip).filter(|(c, _)| c.query.len() <= 128) {
        assert!((got - 1.5).abs() < 1e-4, "clip {}: {got}", c.seed);
    }
    assert!((r["overall"]["ade_cm"]["mean"].as_f64().unwrap() - 1.5).abs() < 0.3, "{}", r["overall"]);
    assert!((r["overall"]["fde_cm"]["mean"].as_f64().unwrap() - 2.25).abs() < 0.45, "{}", r["overall"]);
    // A rerun writes the same report.
    let again = dir.join("null-again");
    assert_eq!(score(&dir, &["--model", "null", "--out", again.to_str().unwrap()]).0, 0);
    assert_eq!(read_json(&again.join("score.json"))["overall"], r["overall"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Exit 2 with one line naming `needle`.
fn refused(dir: &Path, extra: &[&str], needle: &str) {
    let (code, text) = score(dir, extra);
    assert_eq!(code, 2, "{extra:?} should fail:\n{text}");
    assert_eq!(text.lines().count(), 1, "{extra:?}: one line, not:\n{text}");
    assert!(text.starts_with("error: ") && text.contains(needle), "{extra:?}: should name `{needle}`: {text}");
}

#[test]
fn a_dataset_it_does_not_know_is_refused_with_one_line() {
    let (version, _) = dataset("version", |m| m["schema_version"] = json!(SCHEMA_VERSION + 1));
    refused(&version, &["--model", "oracle"], "manifest.json: schema_version is 2");
    let (hash, _) = dataset("hash", |m| m["tasks_sha256"] = json!("f".repeat(64)));
    refused(&hash, &["--model", "oracle"], "manifest.json: tasks_sha256 ffff");
    let (dir, _) = dataset("refusals", |_| {});
    refused(&dir, &["--model", "oracle", "--split", "val"], "no split `val`");
    refused(&dir, &["--model", "orakel"], "orakel");
    refused(&dir, &["--model", "oracle", "--samples", "0"], "--samples");
    let none = dir.join("nowhere");
    refused(&none, &["--model", "oracle"], "nowhere/manifest.json");
    for d in [version, hash, dir] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

/// Regressions: a model whose every clip was a `model_error` printed "scored 6/6 clips" and
/// exited 0, and a model that declares `wants` was handed no camera, though the shards carry
/// `camera_K` and `camera_pose`. Now the first exits 2 with its reason; the 2D example plugin
/// (camera and query pixels, pixel answers) is scored; a model that wants the images, which a
/// dataset does not keep, is refused in one line.
#[test]
fn a_model_that_always_fails_exits_2_and_one_that_wants_the_camera_gets_it() {
    let (dir, _) = dataset("wants", |_| {});
    let raising = dir.join("raising.yaml");
    let faulty = crate::util::root().join("tests/plugins/faulty.py");
    let kwargs = r#"{faults: {"open Safe": raise}}"#;
    std::fs::write(&raising, format!("run:\n  model: {{kind: python, path: {}, class: Faulty, kwargs: {kwargs}}}\n", faulty.display()))
        .unwrap();
    let (code, text) = score(&dir, &["--config", raising.to_str().unwrap()]);
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("model_error in 6 of 6 clips; the reasons, first seen first:"), "{text}");
    assert!(text.contains("6× the model failed: RuntimeError: the model's weights are missing"), "{text}");
    let last = text.lines().find(|l| l.starts_with("error: ")).unwrap_or_else(|| panic!("{text}"));
    assert!(last.contains("every clip (6) was a model_error") && last.contains("weights are missing"), "{last}");
    assert!(dir.join("scores").read_dir().unwrap().next().is_some(), "the report is still written");

    let lift = crate::util::root().join("policies/examples/lift_in_image.py");
    let (code, text) =
        score(&dir, &["--model", &format!("python:{}:LiftInImage", lift.display()), "--out", dir.join("lift").to_str().unwrap()]);
    assert_eq!(code, 0, "{text}");
    let r = read_json(&dir.join("lift/score.json"));
    assert_eq!((r["overall"]["clips"].as_u64(), r["overall"]["model_errors"].as_u64()), (Some(6), Some(0)), "{text}");

    let images = dir.join("images.yaml");
    let inputs = crate::util::root().join("tests/plugins/inputs.py");
    std::fs::write(
        &images,
        format!("run:\n  model: {{kind: python, path: {}, class: Inputs, kwargs: {{expect: {{}}}}}}\n", inputs.display()),
    )
    .unwrap();
    refused(&dir, &["--config", images.to_str().unwrap()], "wants `rgbd`");
    std::fs::remove_dir_all(&dir).unwrap();
}
