//! Sealed models: a Python plugin runs in a child process of its worker and cannot reach the
//! simulator, while the debugging switch `flow.isolation: in_process` lets the same plugin find
//! it and says so in the run's provenance; a child that dies or hangs costs only its episode; a
//! plugin that needs a package flowbench's venv lacks runs in the user's own Python.

use std::path::Path;

use flowbench::judge::failure::FailureLabel;
use flowbench::results::record::EpisodeRecord;

use crate::util::{flowbench_in, root, run_episodes, scratch};

/// Runs flowbench from the project root into `out`; returns the log, asserting it exits 0.
fn run(out: &Path, args: &[&str]) -> String {
    let (code, text) = run_code(out, args);
    assert!(code == 0, "flowbench {args:?} failed:\n{text}");
    text
}

/// Runs flowbench from the project root into `out`: its exit code and log.
fn run_code(out: &Path, args: &[&str]) -> (i32, String) {
    let mut all = vec!["run", "--trials", "1", "--jobs", "1", "--out", out.to_str().unwrap()];
    all.extend_from_slice(args);
    flowbench_in(&root(), &all)
}

/// A run whose every episode is a `model_error`: its files are written, and it exits 2 saying so.
fn run_of_model_errors(out: &Path, args: &[&str]) {
    let (code, text) = run_code(out, args);
    assert!(code == 2 && text.contains("ended as model_error"), "flowbench {args:?}:\n{text}");
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn message(r: &EpisodeRecord) -> &str {
    assert_eq!(r.failure, Some(FailureLabel::ModelError), "{r:?}");
    r.message.as_deref().unwrap_or_default()
}

#[test]
fn a_sealed_plugin_cannot_reach_the_simulator_and_an_in_process_one_can() {
    let dir = scratch("snoop");
    // Under robosuite's OSC its wrapper holds the engine's MjData where Python can reach it (under
    // the joint controller and the native OSC only Rust does; the render scene's MjvGeoms stay
    // reachable). The plugin snoops at its second prediction, once the controller exists.
    let model = ["--model", "python:tests/plugins/snoop.py:Snoop", "--tasks", "mug-pickup", "--controller", "osc-robosuite"];
    run_of_model_errors(&dir.join("sealed"), &model);
    run_of_model_errors(&dir.join("inside"), &[&model[..], &["--set", "flow.isolation=in_process"]].concat());
    let sealed = run_episodes(&dir.join("sealed"));
    let inside = run_episodes(&dir.join("inside"));
    // The plugin reports what it found by raising at its first prediction.
    let nothing = message(&sealed[0]);
    assert!(
        nothing.ends_with(": RuntimeError: snoop: 0 MjData, 0 engine objects, engine modules [] (at snoop.py:47 in predict)"),
        "{nothing}"
    );
    // The same search in the simulator's interpreter finds the engine and its state: the test
    // can fail.
    let found = message(&inside[0]);
    assert!(
        found.contains("engine modules ['mujoco']") && !found.contains("snoop: 0 MjData") && !found.contains(" 0 engine objects"),
        "{found}"
    );
    assert_eq!((sealed[0].predictions, inside[0].predictions), (1, 1), "the snoop raised at its second call");

    // The switch is recorded: in config.json (so in the config hash) and in the provenance.
    for (run, isolation, in_process) in [("sealed", "process", false), ("inside", "in_process", true)] {
        assert_eq!(json(&dir.join(run).join("config.json"))["flow"]["isolation"], isolation, "{run}");
        let provenance = &json(&dir.join(run).join("summary.json"))["provenance"];
        assert_eq!(provenance["model_in_process"], in_process, "{run}: {provenance}");
    }
    let hash = |run: &str| json(&dir.join(run).join("summary.json"))["provenance"]["config_hash"].clone();
    assert_ne!(hash("sealed"), hash("inside"));
    // A run without a plugin has none in process, whatever the switch says.
    run(&dir.join("oracle"), &["--model", "null", "--tasks", "mug-pickup", "--set", "flow.isolation=in_process"]);
    assert_eq!(json(&dir.join("oracle/summary.json"))["provenance"]["model_in_process"], false);
}

#[test]
fn a_plugin_process_that_dies_or_hangs_costs_its_episode_and_is_restarted() {
    let dir = scratch("sealed-faults");
    let pids = dir.join("pids");
    std::fs::create_dir_all(&pids).unwrap();
    let faults = r#"{"open Safe": "abort", "close Safe": "sleep"}"#;
    let cfg = dir.join("model.yaml");
    let model = format!(
        "{{kind: python, path: tests/plugins/faulty.py, class: Faulty, kwargs: {{faults: {faults}, seconds: 600, chatty: true, pid_dir: {}}}}}",
        pids.display()
    );
    std::fs::write(&cfg, format!("run:\n  model: {model}\n")).unwrap();
    let out = dir.join("run");
    // One worker, in this order: the child aborts in safe-open, hangs in safe-close, and a fresh
    // one serves mug-pickup.
    let text =
        run(&out, &["--config", cfg.to_str().unwrap(), "--tasks", "safe-open,safe-close,mug-pickup", "--set", "flow.server_timeout_s=2"]);
    let rs = run_episodes(&out);
    let by = |t: &str| rs.iter().find(|r| r.task == t).unwrap_or_else(|| panic!("{t} missing: {rs:?}"));
    let died = message(by("safe-open"));
    assert!(died.contains("the plugin's process was killed by signal 6 (SIGABRT); it restarts for the next episode"), "{died}");
    let hung = message(by("safe-close"));
    assert!(hung.contains("did not answer within 2 s (flow.server_timeout_s)"), "{hung}");
    let mug = by("mug-pickup");
    assert!(mug.failure != Some(FailureLabel::ModelError) && mug.steps > 1, "{mug:?}");
    // The worker itself never failed, and the plugin's print reached the log, not the protocol.
    assert!(text.contains(" 0 worker restarts"), "{text}");
    assert!(text.contains("Faulty: loaded with"), "{text}");
    // Three processes constructed the class (the first, and one after each fault); none
    // outlived the run.
    let started: Vec<String> = std::fs::read_dir(&pids).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(started.len(), 3, "{started:?}");
    for pid in &started {
        assert!(!Path::new("/proc").join(pid).exists(), "the plugin's process {pid} is still running");
    }

    // A plugin that cannot even be constructed stops the run before any episode, in one line.
    let none = dir.join("none");
    let (code, text) = flowbench_in(
        &root(),
        &["run", "--model", "python:tests/plugins/faulty.py:Faulty", "--trials", "1", "--out", none.to_str().unwrap()],
    );
    let venv = flowbench::sim::python::venv_dir().join("bin/python");
    let said = format!("loading the plugin Faulty from tests/plugins/faulty.py in {} (flowbench's venv): TypeError:", venv.display());
    assert!(code == 2 && text.contains(&said), "{text}");
    assert!(run_episodes_or_none(&none).is_empty(), "{text}");
}

/// The episodes of a run that may never have started.
fn run_episodes_or_none(dir: &Path) -> Vec<EpisodeRecord> {
    if dir.join("episodes.jsonl").exists() {
        run_episodes(dir)
    } else {
        Vec::new()
    }
}

/// The user's own environment (`make own-venv`: `.venv-own`, numpy and a package `.venv` lacks).
fn own_python() -> std::path::PathBuf {
    let python = root().join(".venv-own/bin/python");
    assert!(python.exists(), "no {}: run `make own-venv` (make test does)", python.display());
    python
}

/// The lock's pin of `package` (`package==VERSION`).
fn pin(lock: &str, package: &str) -> String {
    let text = std::fs::read_to_string(root().join(lock)).unwrap();
    text.lines().find(|l| l.starts_with(&format!("{package}=="))).unwrap_or_else(|| panic!("{lock} pins no {package}")).to_string()
}

#[test]
fn a_plugin_that_needs_a_package_the_venv_lacks_runs_sealed_in_its_own_python() {
    assert_eq!(pin("tests/plugins/requirements-own-venv.lock", "numpy"), pin("requirements.lock", "numpy"));
    let own = own_python();
    let dir = scratch("own-venv");
    let model = ["--model", "python:tests/plugins/own_env.py:OwnEnv", "--tasks", "drawer-close"];
    // In flowbench's venv the plugin cannot load, and the one line says in which Python and
    // what to do.
    let (code, text) = run_code(&dir.join("venv"), &model);
    let venv = flowbench::sim::python::venv_dir().join("bin/python");
    let said = text.lines().find(|l| l.contains("ModuleNotFoundError")).unwrap_or_else(|| panic!("{text}"));
    assert!(code == 2 && said.contains(&format!("in {} (flowbench's venv)", venv.display())), "{text}");
    assert!(said.contains("No module named 'tabulate'") && said.contains("--sealed-python PATH (flow.sealed_python)"), "{said}");
    // Named with the flag, relative to the folder the command runs in, it runs there.
    let out = dir.join("own");
    let text = run(&out, &[&model[..], &["--sealed-python", ".venv-own/bin/python"]].concat());
    assert!(text.contains(&format!("OwnEnv: tabulate 0.9.0 in {}", root().join(".venv-own").display())), "{text}");
    let rs = run_episodes(&out);
    assert!(rs.len() == 1 && rs[0].failure != Some(FailureLabel::ModelError) && rs[0].predictions > 0, "{rs:?}");
    // Where the model ran is not what it was evaluated on: not recorded, so the run resumes with
    // it given again (nothing left to run here) as with any other Python.
    assert!(json(&out.join("config.json"))["flow"].get("sealed_python").is_none());
    let (code, text) = flowbench_in(&root(), &["run", "--resume", out.to_str().unwrap(), "--sealed-python", own.to_str().unwrap()]);
    assert!(code == 0 && text.contains("1 of 1 episodes already recorded"), "{text}");
    // A Python that is not there stops the run naming the flag's key.
    let (code, text) = run_code(&dir.join("none"), &[&model[..], &["--sealed-python", "/nonexistent/bin/python"]].concat());
    assert!(
        code == 2 && text.contains("no Python at /nonexistent/bin/python for the plugin's process (flow.sealed_python, --sealed-python)"),
        "{text}"
    );
    // doctor checks it as a sealed plugin's Python.
    let (code, text) = flowbench_in(&dir, &["doctor", "--sealed-python", own.to_str().unwrap()]);
    let line = text.lines().find(|l| l.split_whitespace().nth(1) == Some("sealed")).unwrap_or_else(|| panic!("{text}"));
    let expect = format!("ok    sealed     {}: Python 3.", own.display());
    assert!(code == 0 && line.starts_with(&expect) && line.contains(&pin("requirements.lock", "numpy").replace("==", " ")), "{text}");
}
