//! `flowbench sweep` on real runs: a 2-point grid (the oracle against flow run backwards) makes
//! two ordinary run directories and a sweep.csv that agrees with their summaries; a second
//! invocation skips the finished points, a partial one resumes, and an unknown key fails before
//! anything runs.

use std::path::Path;
use std::time::Instant;

use crate::util::{flowbench, run_episodes, scratch, without_timings};

const SWEEP: &str = "name: e2e\nbase: {run: {tasks: [safe-open], trials: 2}}\ngrid:\n  run.model: [oracle, reversed]\n";

fn sweep(file: &Path, out: &Path) -> (i32, String) {
    flowbench(&["sweep", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--jobs", "2"])
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn a_sweep_runs_its_points_as_runs_and_resumes() {
    let dir = scratch("sweep");
    let file = dir.join("two.yaml");
    std::fs::write(&file, SWEEP).unwrap();
    let out = dir.join("out");
    let (code, text) = sweep(&file, &out);
    assert_eq!(code, 0, "{text}");

    // One row per point, in file order, with each point's own summary counts.
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 3, "{csv}");
    let col = |name: &str| rows[0].iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}: {csv}"));
    for (row, label) in rows[1..].iter().zip(["model=oracle", "model=reversed"]) {
        assert_eq!(row[0], label);
        let s = summary(&out.join(label));
        assert_eq!(row[col("successes")], s["overall"]["successes"].to_string(), "{csv}");
        assert_eq!(row[col("trials")], "2");
        assert_eq!(row[col("safe-open_successes")], s["tasks"][0]["successes"].to_string(), "{csv}");
    }
    assert_eq!(rows[1][col("successes")], "2", "the oracle opens the safe: {csv}");
    assert_eq!(rows[2][col("test")], "mcnemar");
    // The oracle's successes are the pairs only the reference solved.
    assert_eq!(rows[2][col("ref_only")], (2 - summary(&out.join("model=reversed"))["overall"]["successes"].as_u64().unwrap()).to_string());
    let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    // `reversed` reads simulator state: marked (and, run from a checkout with changes, `dirty tree` too).
    assert!(
        md.contains("| `model=reversed` [privileged") && md.contains("| reversed |") && md.contains("Power (two-sided exact McNemar"),
        "{md}"
    );
    let svg = std::fs::read_to_string(out.join("plot-run.model.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("success vs run.model"), "{svg}");

    // Again: nothing reruns, and the episodes stay as they were.
    let before: Vec<_> = run_episodes(&out.join("model=reversed")).iter().map(without_timings).collect();
    let t = Instant::now();
    let (code, text) = sweep(&file, &out);
    assert_eq!(code, 0, "{text}");
    assert!(t.elapsed().as_secs_f64() < 5.0, "the rerun took {:?}: {text}", t.elapsed());
    assert_eq!(text.matches("already finished, skipped").count(), 2, "{text}");
    assert_eq!(run_episodes(&out.join("model=reversed")).iter().map(without_timings).collect::<Vec<_>>(), before);

    // A point cut short (its last episode and its summary lost) runs only what is missing.
    let episodes = out.join("model=oracle/episodes.jsonl");
    let text_before = std::fs::read_to_string(&episodes).unwrap();
    let first_line = text_before.lines().next().unwrap().to_string() + "\n";
    std::fs::write(&episodes, &first_line).unwrap();
    std::fs::remove_file(out.join("model=oracle/summary.json")).unwrap();
    // Saved before a knob existed: a key missing from config.json is its default, not a change.
    let saved = out.join("model=oracle/config.json");
    let mut config: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&saved).unwrap()).unwrap();
    assert!(config["observe"].as_object_mut().unwrap().remove("depth_noise_m").is_some());
    std::fs::write(&saved, serde_json::to_string_pretty(&config).unwrap()).unwrap();
    let (code, text) = sweep(&file, &out);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("1 episode in") && text.contains("(1 already recorded"), "{text}");
    assert_eq!(run_episodes(&out.join("model=oracle")).len(), 2);

    // A changed config at a point is refused, naming the point and the change.
    let (code, text) = flowbench(&["sweep", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--trials", "3"]);
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("point `model=oracle` was run with another config (run.trials: 2 → 3)"), "{text}");
}

#[test]
fn an_unknown_key_fails_before_anything_runs() {
    let dir = scratch("sweep-typo");
    let file = dir.join("typo.yaml");
    std::fs::write(&file, "name: typo\nvariants:\n  - {label: ok, set: {policy.beta: 1}}\n  - {label: bad, set: {policy.betta: 1}}\n")
        .unwrap();
    let out = dir.join("out");
    let (code, text) = sweep(&file, &out);
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("policy.betta: point `bad`") && text.contains("no key `betta`"), "{text}");
    assert!(text.trim_end().ends_with(file.to_str().unwrap()), "the message ends with the sweep file: {text}");
    assert!(!out.exists(), "nothing ran");
}
