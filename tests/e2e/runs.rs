//! Runs as a whole: any number of workers gives the same episodes, a run killed with SIGKILL
//! resumes to every episode exactly once, and a model that kills or hangs its worker costs only
//! its own episode.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use flowbench::judge::failure::FailureLabel;
use flowbench::results::record::EpisodeRecord;

use crate::util::{flowbench_in, root, run_episodes, scratch, without_timings};

/// A small plan with a free object, a hinge and a slide: 3 tasks × 2 trials.
const TASKS: &str = "safe-open,mug-pickup,drawer-close";
const TRIALS: &str = "2";

/// Runs the plan into `out`: (exited 0, stderr then stdout).
fn run_into(out: &Path, extra: &[&str]) -> (bool, String) {
    let mut args = vec!["run", "--tasks", TASKS, "--trials", TRIALS, "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    ran(&args)
}

fn ran(args: &[&str]) -> (bool, String) {
    let (code, text) = flowbench_in(&root(), args);
    (code == 0, text)
}

/// The plan at --jobs 1, once for every test here.
fn reference() -> &'static (PathBuf, Vec<EpisodeRecord>) {
    static R: OnceLock<(PathBuf, Vec<EpisodeRecord>)> = OnceLock::new();
    R.get_or_init(|| {
        let out = scratch("jobs1").join("run");
        let (ok, text) = run_into(&out, &["--jobs", "1"]);
        assert!(ok, "{text}");
        let eps = run_episodes(&out);
        (out, eps)
    })
}

fn deterministic(rs: &[EpisodeRecord]) -> Vec<EpisodeRecord> {
    rs.iter().map(without_timings).collect()
}

#[test]
fn the_same_run_on_one_or_two_workers_gives_identical_episodes() {
    let (one_dir, one) = reference();
    let two_dir = scratch("jobs2").join("run");
    let (ok, text) = run_into(&two_dir, &["--jobs", "2"]);
    assert!(ok, "{text}");
    assert!(text.contains("on 2 workers"), "{text}");
    let two = run_episodes(&two_dir);
    assert_eq!(one.len(), 6);
    assert_eq!(deterministic(one), deterministic(&two), "--jobs 2 changed an episode");
    // Every field outside the timing rule is the same, byte for byte, in the files themselves.
    let strip = |dir: &Path| -> Vec<String> {
        let mut lines: Vec<String> = run_episodes(dir).iter().map(|r| serde_json::to_string(&without_timings(r)).unwrap()).collect();
        lines.sort();
        lines
    };
    assert_eq!(strip(one_dir), strip(&two_dir));
    assert!(one.iter().all(|r| r.stage_wall_ms.len() == 10 && r.stage_wall_ms["render"] > 0.0), "{:?}", one[0].stage_wall_ms);
}

fn lines_of(path: &Path) -> usize {
    std::fs::read_to_string(path).map(|t| t.lines().count()).unwrap_or(0)
}

#[test]
fn a_run_killed_with_sigkill_resumes_to_every_episode_exactly_once() {
    let dir = scratch("resume").join("run");
    let exe = env!("CARGO_BIN_EXE_flowbench");
    let mut child = Command::new(exe)
        .args(["run", "--tasks", TASKS, "--trials", TRIALS, "--jobs", "2", "--out", dir.to_str().unwrap()])
        .current_dir(root())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The driver prints one line per episode once it is recorded (`[  2/6] …`): the second line
    // is the moment to kill it, with no polling of the file.
    let mut log = BufReader::new(child.stderr.take().unwrap()).lines();
    let recorded = |line: &str| line.strip_prefix('[').and_then(|l| l.split_once('/')).map(|(done, _)| done.trim() == "2");
    let second = log.by_ref().map_while(Result::ok).find(|l| recorded(l) == Some(true));
    assert!(second.is_some(), "the run ended before it recorded two episodes");
    child.kill().unwrap(); // SIGKILL: no chance to clean up
    child.wait().unwrap();
    drop(log);
    let episodes = dir.join("episodes.jsonl");
    let before = lines_of(&episodes);
    assert!((2..6).contains(&before), "kill the run midway: {before} episodes were recorded");
    assert!(!dir.join("summary.json").exists());
    // A writer killed inside a line leaves it torn; resume must cut it, not keep or duplicate it.
    let mut f = std::fs::OpenOptions::new().append(true).open(&episodes).unwrap();
    std::io::Write::write_all(&mut f, b"{\"task\":\"safe-open\",\"trial\":1,\"se").unwrap();
    drop(f);

    // Flags that change the config are refused, naming the keys (more trials is a top-up).
    let (ok, text) = ran(&["run", "--resume", dir.to_str().unwrap(), "--trials", "5", "--set", "policy.beta=1"]);
    assert!(!ok && !text.contains("run.trials") && text.contains("policy.beta: 0.1 → 1.0") && text.lines().count() == 1, "{text}");
    let (ok, text) = ran(&["run", "--resume", dir.to_str().unwrap(), "--trials", "1"]);
    assert!(!ok && text.contains("topped up, not cut down") && text.lines().count() == 1, "{text}");
    // Flags that repeat it are fine.
    let (ok, text) = ran(&["run", "--resume", dir.to_str().unwrap(), "--trials", TRIALS, "--jobs", "2"]);
    assert!(ok, "{text}");
    assert!(text.contains(&format!("{before} already recorded")), "{text}");

    let text = std::fs::read_to_string(&episodes).unwrap();
    assert!(text.ends_with('\n'));
    let mut seen = BTreeMap::new();
    for line in text.lines() {
        let r: EpisodeRecord = serde_json::from_str(line).unwrap_or_else(|e| panic!("a torn or bad line `{line}`: {e}"));
        *seen.entry((r.task, r.trial)).or_insert(0) += 1;
    }
    assert_eq!(seen.len(), 6, "{seen:?}");
    assert!(seen.values().all(|&n| n == 1), "an episode recorded twice: {seen:?}");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["overall"]["trials"], 6, "{summary}");
    // The resumed run is the uninterrupted run.
    assert_eq!(deterministic(&run_episodes(&dir)), deterministic(&reference().1));
    // A fresh run into a directory that has episodes is refused rather than appended to.
    let (ok, text) = run_into(&dir, &[]);
    assert!(!ok && text.contains("--resume") && text.lines().count() == 1, "{text}");
}

fn summary_of(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn a_run_topped_up_to_more_trials_is_the_run_with_that_many() {
    let dir = scratch("top-up").join("run");
    let (ok, text) = ran(&["run", "--tasks", TASKS, "--trials", "1", "--out", dir.to_str().unwrap()]);
    assert!(ok, "{text}");
    assert!(!dir.join("run.lock").exists(), "a finished run leaves no lock");
    let (ok, text) = ran(&["run", "--resume", dir.to_str().unwrap(), "--trials", TRIALS]);
    assert!(ok && text.contains("3 already recorded"), "{text}");
    assert_eq!(deterministic(&run_episodes(&dir)), deterministic(&reference().1), "the new trials are a fresh run's");
    let config: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("config.json")).unwrap()).unwrap();
    let fresh: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(reference().0.join("config.json")).unwrap()).unwrap();
    assert_eq!(config, fresh, "config.json records the new trial count and nothing else changed");
    let summary = summary_of(&dir);
    assert_eq!((summary["overall"]["trials"].as_u64(), summary["provenance"]["trials"].as_u64()), (Some(6), Some(2)), "{summary}");
    assert_eq!(summary["provenance"]["config_hash"], summary_of(&reference().0)["provenance"]["config_hash"]);
    // A resume with nothing left to run keeps what the run recorded about its workers.
    let packages = summary["provenance"]["packages"].clone();
    assert!(packages.as_object().is_some_and(|p| !p.is_empty()), "{summary}");
    let (ok, text) = ran(&["run", "--resume", dir.to_str().unwrap()]);
    assert!(ok && text.contains("0 episodes") && text.contains("6 already recorded"), "{text}");
    assert_eq!(summary_of(&dir)["provenance"]["packages"], packages);
    assert_eq!(summary_of(&dir)["provenance"]["model"], summary["provenance"]["model"]);
}

#[test]
fn ctrl_c_says_how_to_resume() {
    let dir = scratch("sigint").join("run");
    let exe = env!("CARGO_BIN_EXE_flowbench");
    let child = Command::new(exe)
        .args(["run", "--tasks", TASKS, "--trials", TRIALS, "--jobs", "1", "--out", dir.to_str().unwrap()])
        .current_dir(root())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let until = Instant::now() + Duration::from_secs(120);
    while !dir.join("config.json").exists() && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(dir.join("run.lock").exists(), "the run holds its lock");
    // SAFETY: a signal to the child this test started.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    let out = child.wait_with_output().unwrap();
    let text = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{text}");
    assert!(text.contains(&format!("run --resume {}", dir.display())), "{text}");
    // Regression: the handler exits without destructors, and run.lock outlived the run.
    assert!(!dir.join("run.lock").exists(), "Ctrl-C left run.lock behind");
}

#[test]
fn a_worker_that_aborts_or_hangs_costs_only_its_episode() {
    let dir = scratch("isolation");
    let faults = r#"{"open Safe": "abort", "close Safe": "sleep"}"#;
    let cfg = dir.join("model.yaml");
    // In process, so that the plugin's abort and hang are the worker's own (a sealed plugin's
    // cost only its episode: tests/e2e/sealed.rs).
    std::fs::write(
        &cfg,
        format!(
            "run:\n  model: {{kind: python, path: tests/plugins/faulty.py, class: Faulty, kwargs: {{faults: {faults}, seconds: 600, chatty: true}}}}\nflow: {{isolation: in_process}}\n"
        ),
    )
    .unwrap();
    let out = dir.join("run");
    // The limit binds the healthy episodes too: 20 s was too little on a loaded machine
    // (mug-pickup took 20.2 s, 10.7 s of it building the scene, at a load of 11 on 2 cores), and
    // `make test` runs two test processes side by side.
    let started = Instant::now();
    let (ok, text) = ran(&[
        "run",
        "--config",
        cfg.to_str().unwrap(),
        "--tasks",
        "safe-open,safe-close,mug-pickup,drawer-close",
        "--trials",
        "1",
        "--jobs",
        "2",
        "--set",
        "run.wall_timeout_s=45",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{text}");
    assert!(started.elapsed() < Duration::from_secs(240), "the hang was not cut short");
    let rs = run_episodes(&out);
    let by = |t: &str| rs.iter().find(|r| r.task == t).unwrap_or_else(|| panic!("{t} missing: {rs:?}"));
    let crash = by("safe-open");
    assert_eq!(crash.failure, Some(FailureLabel::SimCrash), "{crash:?}");
    assert!(crash.message.as_deref().unwrap().contains("killed by signal 6 (SIGABRT)"), "{crash:?}");
    let hung = by("safe-close");
    assert_eq!(hung.failure, Some(FailureLabel::TimeoutWall), "{hung:?}");
    assert!(hung.message.as_deref().unwrap().contains("the worker was killed"), "{hung:?}");
    for t in ["mug-pickup", "drawer-close"] {
        let r = by(t);
        assert!(
            !matches!(r.failure, Some(FailureLabel::SimCrash | FailureLabel::TimeoutWall | FailureLabel::ModelError)) && r.steps > 1,
            "{r:?}"
        );
    }
    assert!(text.contains("2 worker restarts"), "{text}");
    // The plugin's print went to the log, not into the protocol.
    assert!(text.contains("Faulty: loaded with"), "{text}");
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"sim_crash\": 1") && summary.contains("\"timeout_wall\": 1"), "{summary}");
}
