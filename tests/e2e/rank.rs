//! `leaderboard --rank`: a real run of 2 tasks × 3 trials (the null model on MuJoCo) ranked
//! against the committed leaderboard runs on its 6 episodes, each committed run's row counted
//! from its own episodes.jsonl on those episodes only; the committed runs of another backend or
//! without those episodes left off with why; a copy of the run under another seed refused in one
//! line.

use std::path::Path;

use flowbench::results::store::read_episodes;

use crate::util::{flowbench, root, run_episodes, scratch};

const TASKS: [&str; 2] = ["safe-open", "drawer-close"];

/// `successes/3` per task of a committed run on trials 0–2, counted from its episodes.jsonl.
fn committed_cells(run: &str) -> Vec<String> {
    let eps = read_episodes(&root().join("results/leaderboard-runs").join(run).join("episodes.jsonl")).unwrap();
    let wins = |task: &str| eps.iter().filter(|r| r.task == task && r.trial < 3 && r.success).count();
    TASKS.iter().map(|t| format!("{}/3", wins(t))).collect()
}

fn row<'a>(md: &'a str, model: &str) -> &'a str {
    md.lines().find(|l| l.contains(&format!("| {model} |"))).unwrap_or_else(|| panic!("no row of {model} in\n{md}"))
}

/// The cells of a table row, trimmed.
fn cells(line: &str) -> Vec<&str> {
    line.trim_matches('|').split(" | ").map(str::trim).collect()
}

/// A copy of the run in `dir` with `edit` applied to its config.json and the summary's config
/// hash set to match, so that only the edit tells it apart.
fn edited_copy(run: &Path, dir: &Path, edit: impl Fn(&mut serde_json::Value)) {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::copy(run.join("episodes.jsonl"), dir.join("episodes.jsonl")).unwrap();
    let mut config: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(run.join("config.json")).unwrap()).unwrap();
    edit(&mut config);
    std::fs::write(dir.join("config.json"), serde_json::to_string_pretty(&config).unwrap()).unwrap();
    let mut summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    summary["provenance"]["config_hash"] = serde_json::json!(flowbench::config::config_hash(&config));
    std::fs::write(dir.join("summary.json"), serde_json::to_string_pretty(&summary).unwrap()).unwrap();
}

#[test]
fn a_two_task_three_trial_run_is_ranked_against_the_committed_runs_on_its_six_episodes() {
    let dir = scratch("rank");
    let run = dir.join("null");
    let tasks = TASKS.join(",");
    let args = ["run", "--model", "null", "--backend", "mujoco", "--tasks", &tasks, "--trials", "3", "--jobs", "1"];
    let (code, text) = flowbench(&[&args[..], &["--out", run.to_str().unwrap()]].concat());
    assert_eq!(code, 0, "{text}");
    assert_eq!(run_episodes(&run).len(), 6);

    let (code, text) = flowbench(&["leaderboard", "results/leaderboard-runs", "--rank", run.to_str().unwrap()]);
    assert_eq!(code, 0, "{text}");
    let md = std::fs::read_to_string(run.join("rank.md")).unwrap();
    assert!(text.contains(&md), "it prints what it writes");
    // (`[dirty tree]` after the name when the checkout has uncommitted changes.)
    let title = md.lines().next().unwrap();
    assert!(title.starts_with("## null ") && title.ends_with(" ranked on its own 6 episodes against 5 runs"), "{md}");
    assert!(md.contains("(6, by task, trial and seed): safe-open #0–#2; drawer-close #0–#2."), "{md}");
    assert!(!md.contains("Not paired"), "every committed run pairs: {md}");
    // Each committed run's cells are its own episodes on these 6, whatever it did on the other 174.
    for (run_dir, name) in [
        ("baseline", "ScaleFlow-style baseline (full weights, trained in simulation)"),
        ("closed-loop-recipe", "ScaleFlow-style, closed-loop data (not the paper's recipe)"),
        ("surface-normal", "surface normal (example plugin)"),
        ("oracle", "oracle (simulator ground truth) [privileged]"),
        ("noisy-sigma2", "noisy oracle, σ = 2 cm [privileged]"),
    ] {
        let c = cells(row(&md, name));
        assert_eq!(c[2..4], committed_cells(run_dir)[..], "{name}: {}", row(&md, name));
    }
    // The closed-loop recipe solved all 6, the baseline 4 and the plugin 3, the null model none: it
    // ranks fourth, the privileged runs unranked; against the baseline, 4 pairs went the
    // baseline's way only.
    let recipe = cells(row(&md, "ScaleFlow-style, closed-loop data (not the paper's recipe)"));
    assert_eq!((recipe[0], recipe[4], recipe[7]), ("1", "6/6 (100%)", "6 / 0"), "{md}");
    let baseline = cells(row(&md, "ScaleFlow-style baseline (full weights, trained in simulation)"));
    assert_eq!((baseline[0], baseline[4], baseline[7]), ("2", "4/6 (67%)", "4 / 0"), "{md}");
    assert_eq!(cells(row(&md, "surface normal (example plugin)"))[0], "3", "{md}");
    let null = cells(md.lines().find(|l| l.contains("| **null") && l.contains("** (ranked run) |")).unwrap());
    assert_eq!((null[0], null[2], null[3], null[4]), ("4", "0/3", "0/3", "**0/6 (0%)**"), "{md}");
    assert_eq!(cells(row(&md, "oracle (simulator ground truth) [privileged]"))[0], "—");
    assert!(md.contains("no difference is detectable on 6 episodes"), "{md}");
    let csv = std::fs::read_to_string(run.join("rank.csv")).unwrap();
    assert!(
        csv.lines().any(|l| l.starts_with("4,null,") && l.contains(",true,") && l.ends_with(",6,0,0.0000,0.0000,0.3903,,,,,,")),
        "{csv}"
    );

    // With the other committed baselines: SAPIEN's was evaluated otherwise, and the CI gate's
    // 4 tasks × 3 trials hold these 6 episodes, so it pairs.
    let out = dir.join("with-baselines");
    let (code, text) = flowbench(&[
        "leaderboard",
        "results/leaderboard-runs",
        "results/baselines",
        "--rank",
        run.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{text}");
    let md = std::fs::read_to_string(out.join("rank.md")).unwrap();
    assert!(md.contains("against 7 runs"), "{md}");
    assert!(
        md.contains("- `results/baselines/oracle-sapien`: its config differs from the ranked run's (run.backend: \"sapien\" → \"mujoco\")"),
        "{md}"
    );

    // A run under another base seed ran other scenes: refused in one line naming the key.
    let other = dir.join("other-seed");
    edited_copy(&run, &other, |c| c["run"]["seed"] = serde_json::json!(1));
    let (code, text) = flowbench(&["leaderboard", "results/leaderboard-runs", "--rank", other.to_str().unwrap()]);
    assert_eq!((code, text.trim().lines().count()), (2, 1), "{text}");
    assert!(
        text.contains("no run given pairs with it")
            && text.contains("and 3 more: its config differs from the ranked run's (run.seed: 0 → 1)"),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
