//! Bring-your-own models: Python plugins, sealed in their own process (the default), in process
//! and behind the model server, give the same episodes as the built-in path, and every kind of
//! bad model output becomes `model_error` with a helpful message while the run goes on.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};

use flowbench::judge::failure::FailureLabel;
use flowbench::results::record::EpisodeRecord;

use crate::util::{flowbench_in, listening_sockets, outcome, root, run_episodes, scratch, venv_python};

/// `policies/serve.py` on a free port, stopped when dropped; without `--host`, so every test
/// that starts one checks that the server listens on loopback only.
pub(crate) struct Server {
    child: Child,
    pub(crate) url: String,
}

impl Server {
    pub(crate) fn start(plugin: &str, kwargs: &str) -> Server {
        Server::start_on(plugin, kwargs, 0)
    }

    /// On `port` (0: a free one).
    pub(crate) fn start_on(plugin: &str, kwargs: &str, port: u16) -> Server {
        Server::start_with(plugin, kwargs, port, &[])
    }

    /// On `port`, with more of `serve.py`'s flags.
    pub(crate) fn start_with(plugin: &str, kwargs: &str, port: u16, flags: &[&str]) -> Server {
        let mut child = Command::new(venv_python())
            .args(["policies/serve.py", "--plugin", plugin, "--kwargs", kwargs, "--port", &port.to_string()])
            .args(flags)
            .current_dir(root())
            // A test plugin may build on an example (batched.py on surface_normal.py), imported
            // from the examples' folder as a user's plugin imports its own libraries.
            .env("PYTHONPATH", root().join("policies/examples"))
            .stdout(Stdio::piped())
            .spawn()
            .expect("the reference server starts");
        // The plugin may print while it loads; the server's own line names the address.
        let mut reader = BufReader::new(child.stdout.take().unwrap());
        let mut line = String::new();
        while !line.starts_with("serving ") {
            line.clear();
            assert!(reader.read_line(&mut line).expect("the server's stdout") > 0, "the server exited before serving");
        }
        let url = line.split_whitespace().last().expect("an address").to_string();
        assert!(url.starts_with("http://127.0.0.1:"), "the server binds to loopback: {line}");
        let port = url.rsplit(':').next().unwrap().trim_end_matches('/');
        let sockets = listening_sockets(child.id());
        assert_eq!(sockets, [format!("127.0.0.1:{port}")], "the server listens on loopback only, nowhere else");
        Server { child, url }
    }

    /// The server's exit status, once it has ended (waiting up to `within`).
    pub(crate) fn ended(&mut self, within: std::time::Duration) -> Option<std::process::ExitStatus> {
        let until = std::time::Instant::now() + within;
        loop {
            match self.child.try_wait().expect("the server's status") {
                Some(s) => return Some(s),
                None if std::time::Instant::now() < until => std::thread::sleep(std::time::Duration::from_millis(20)),
                None => return None,
            }
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[test]
fn the_model_server_listens_on_loopback_only_by_default() {
    // Server::start checks the process's listening sockets (/proc) against 127.0.0.1:PORT.
    let server = Server::start("policies/examples/toward_camera.py:TowardCamera", "{}");
    assert!(server.url.starts_with("http://127.0.0.1:"), "{}", server.url);
}

/// Runs flowbench from the project root into `out`, asserting it exits 0.
fn run(out: &Path, args: &[&str]) -> Vec<EpisodeRecord> {
    let mut all = vec!["run", "--trials", "1", "--out", out.to_str().unwrap()];
    all.extend_from_slice(args);
    let (code, text) = flowbench_in(&root(), &all);
    assert!(code == 0, "flowbench {all:?} failed:\n{text}");
    run_episodes(out)
}

fn write_model_config(dir: &Path, model_yaml: &str) -> String {
    let p = dir.join("model.yaml");
    std::fs::write(&p, format!("run:\n  model: {model_yaml}\n")).unwrap();
    p.to_string_lossy().to_string()
}

#[test]
fn a_plugin_replaying_the_oracles_flow_reproduces_the_oracle_exactly() {
    let dir = scratch("replay");
    let tasks = "safe-open,drawer-close,mug-pickup";
    let oracle = run(&dir.join("oracle"), &["--model", "oracle", "--tasks", tasks, "--set", "run.record_flows=true"]);
    let flows = dir.join("oracle/flows.jsonl");
    let cfg = write_model_config(
        &dir,
        &format!("{{kind: python, path: tests/plugins/replay.py, class: Replay, kwargs: {{flows: {}}}}}", flows.display()),
    );
    let replay = run(&dir.join("replay"), &["--config", &cfg, "--tasks", tasks]);
    assert_eq!(oracle.len(), 3);
    assert!(oracle.iter().all(|r| r.success && r.ade_cm == Some(0.0)), "{oracle:?}");
    assert!(replay[0].model.starts_with("{\"class\":\"Replay\""), "{}", replay[0].model);
    for (a, b) in oracle.iter().zip(&replay) {
        assert_eq!(outcome(a), outcome(b), "{}: the plugin path changed the episode", a.task);
    }
}

#[test]
fn the_sealed_the_in_process_and_the_server_paths_give_the_same_episodes() {
    let dir = scratch("server");
    let plugin = "policies/examples/surface_normal.py:SurfaceNormal";
    let tasks = "drawer-close,box-open";
    let model = format!("python:{plugin}");
    let sealed = run(&dir.join("sealed"), &["--model", &model, "--tasks", tasks]);
    let inside = run(&dir.join("inside"), &["--model", &model, "--tasks", tasks, "--set", "flow.isolation=in_process"]);
    let server = Server::start(plugin, "{}");
    let remote = run(&dir.join("remote"), &["--model", &format!("server:{}", server.url), "--tasks", tasks]);
    // Named by its handshake (serve.py's FILE.py:Class), not by the URL of its port.
    assert_eq!(remote[0].model, "surface_normal.py:SurfaceNormal");
    assert_eq!((sealed.len(), inside.len(), remote.len()), (2, 2, 2));
    for ((a, b), c) in sealed.iter().zip(&inside).zip(&remote) {
        assert!(a.predictions > 0 && a.ade_cm.is_some(), "{a:?}");
        assert_eq!(a.model, b.model, "where a plugin runs does not rename it");
        assert_eq!(outcome(a), outcome(b), "{}: the in-process path changed the episode", a.task);
        assert_eq!(outcome(a), outcome(c), "{}: the server path changed the episode", a.task);
    }
}

pub(crate) fn assert_model_error(r: &EpisodeRecord, needle: &str) {
    assert_eq!(r.failure, Some(FailureLabel::ModelError), "{}: {:?}", r.task, r.message);
    let msg = r.message.as_deref().unwrap_or_default();
    assert!(msg.contains(needle), "{}: the message should mention `{needle}`: {msg}", r.task);
}

#[test]
fn each_bad_output_is_a_model_error_and_the_other_episodes_complete() {
    let dir = scratch("faulty");
    let faults = r#"{"open Safe": "nan", "close Safe": "shape", "open Laptop": "raise", "close Laptop": "jump"}"#;
    let cfg =
        write_model_config(&dir, &format!("{{kind: python, path: tests/plugins/faulty.py, class: Faulty, kwargs: {{faults: {faults}}}}}"));
    let out = dir.join("run");
    let tasks = "safe-open,safe-close,laptop-open,laptop-close,mug-pickup";
    let (code, text) = flowbench_in(&root(), &["run", "--config", &cfg, "--tasks", tasks, "--trials", "1", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{text}");
    let rs = run_episodes(&out);
    let by = |t: &str| rs.iter().find(|r| r.task == t).unwrap_or_else(|| panic!("{t} missing"));
    assert_model_error(by("safe-open"), "not finite");
    assert_model_error(by("safe-close"), "T+1");
    assert_model_error(by("laptop-open"), "RuntimeError: the model's weights are missing (at faulty.py:");
    assert_model_error(by("laptop-close"), "more than 1 m");
    // The healthy episode ran its course: a still flow does not pick the mug up.
    let mug = by("mug-pickup");
    assert!(mug.failure != Some(FailureLabel::ModelError) && mug.steps > 1, "{mug:?}");
    let summary = std::fs::read_to_string(dir.join("run/summary.json")).unwrap();
    assert!(summary.contains("\"model_errors\": 4"), "{summary}");
    // Regression: the terminal said only "model_error in 4 episode(s): check the model plugin";
    // the reasons were in episodes.jsonl alone. The first three distinct ones are printed.
    assert!(text.contains("model_error in 4 of 5 episodes; the reasons, first seen first:"), "{text}");
    let reasons: Vec<&str> = text.lines().filter(|l| l.starts_with("  1× ")).collect();
    assert_eq!(reasons.len(), 3, "{text}");
    assert!(reasons.iter().all(|l| l.contains("(first: ") && l.contains(" #0)")), "{text}");
    assert!(text.contains(&format!("and 1 more reason; every one is in {}", out.join("episodes.jsonl").display())), "{text}");
}

#[test]
fn a_run_whose_every_episode_is_a_model_error_exits_non_zero_with_the_reason() {
    let dir = scratch("all-model-errors");
    let cfg = write_model_config(
        &dir,
        r#"{kind: python, path: tests/plugins/faulty.py, class: Faulty, kwargs: {faults: {"open Safe": "raise"}}}"#,
    );
    let out = dir.join("run");
    let (code, text) =
        flowbench_in(&root(), &["run", "--config", &cfg, "--tasks", "safe-open", "--trials", "1", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 2, "{text}");
    let last = text.lines().find(|l| l.starts_with("error: ")).unwrap_or_default();
    assert!(last.contains("every episode (1) ended as model_error") && last.contains("the model's weights are missing"), "{text}");
    assert!(out.join("summary.json").is_file(), "the run's files are written all the same");
}

#[test]
fn a_slow_or_dead_server_is_a_model_error_and_a_missing_one_stops_the_run() {
    let dir = scratch("server-faults");
    // One worker: the reference server answers one request at a time, so a second worker's
    // request would queue behind the sleeping one and time out too.
    let slow = Server::start("tests/plugins/faulty.py:Faulty", r#"{"faults": {"open Safe": "sleep"}, "seconds": 3}"#);
    let rs = run(
        &dir.join("slow"),
        &[
            "--model",
            &format!("server:{}", slow.url),
            "--tasks",
            "mug-pickup,safe-open",
            "--set",
            "flow.server_timeout_s=0.5",
            "--jobs",
            "1",
        ],
    );
    assert!(rs[0].task == "mug-pickup" && rs[0].failure != Some(FailureLabel::ModelError), "{:?}", rs[0]);
    assert_model_error(&rs[1], "did not answer within 0.5 s");
    drop(slow);

    let dying = Server::start("tests/plugins/faulty.py:Faulty", r#"{"faults": {"open Safe": "exit"}}"#);
    // One worker, in this order: the server dies in safe-open, and mug-pickup finds it gone. With
    // every episode a model_error, the run exits 2 with the first one's message.
    let out = dir.join("dying");
    let model = format!("server:{}", dying.url);
    let args =
        ["run", "--trials", "1", "--jobs", "1", "--model", &model, "--tasks", "safe-open,mug-pickup", "--out", out.to_str().unwrap()];
    let (code, text) = flowbench_in(&root(), &args);
    assert!(code == 2 && text.contains("every episode (2) ended as model_error"), "{text}");
    let rs = run_episodes(&out);
    assert_model_error(&rs[1], "down or unreachable");
    assert_model_error(&rs[0], "model server");

    let url = dying.url.clone();
    drop(dying);
    let (code, text) =
        flowbench_in(&root(), &["run", "--model", &format!("server:{url}"), "--trials", "1", "--out", dir.join("none").to_str().unwrap()]);
    assert!(code == 2 && text.contains("cannot reach the model server") && text.lines().count() <= 2, "{text}");
}

#[test]
fn samples_are_chosen_by_the_configured_rule_and_min_ade_is_recorded() {
    let dir = scratch("samples");
    let model = ["--model", "python:tests/plugins/faulty.py:Samples", "--tasks", "drawer-close"];
    let longest = run(&dir.join("longest"), &model);
    let mean = run(&dir.join("mean"), &[&model[..], &["--set", "flow.sample_select=mean"]].concat());
    let (l, m) = (&longest[0], &mean[0]);
    // Three of the four samples are still and one jitters: `longest` acts on the jittering one,
    // `mean` on a quarter of its motion, so their ADE differ; minADE is the best sample's.
    assert!(l.min_ade_cm.is_some() && m.min_ade_cm.is_some(), "{l:?}");
    assert!(l.ade_cm > m.ade_cm, "longest {:?} vs mean {:?}", l.ade_cm, m.ade_cm);
    assert!(l.min_ade_cm <= l.ade_cm);
}
