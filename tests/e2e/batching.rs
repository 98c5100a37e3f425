//! Batched prediction (`policies/batching.py`): a served plugin with `predict_batch` gets the
//! workers' concurrent requests in one call, each with its own answer; batched and one-at-a-time
//! serving give the same episodes; a `predict_batch` that raises or answers with the wrong count
//! is a `model_error` of each request in its call, with the reason, and the run goes on.

use std::path::Path;
use std::sync::{Arc, Barrier};

use nalgebra::Point3;

use flowbench::flow::server::ServerModel;
use flowbench::flow::{FlowInput, FlowPredictor};
use flowbench::judge::failure::FailureLabel;
use flowbench::observe::Cloud;
use flowbench::results::record::EpisodeRecord;

use crate::plugins::{assert_model_error, Server};
use crate::util::{flowbench_in, outcome, root, run_episodes, scratch};

const PLUGIN: &str = "tests/plugins/batched.py:Jittered";

fn kwargs(log: &Path, faults: &str) -> String {
    format!(r#"{{"log": "{}", "faults": {faults}}}"#, log.display())
}

/// The calls the plugin logged, in order: (method, the instructions of its requests).
fn calls(log: &Path) -> Vec<(String, Vec<String>)> {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let strings = |v: &serde_json::Value| v.as_array().unwrap().iter().map(|i| i.as_str().unwrap().to_string()).collect();
    text.lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .map(|v| (v["method"].as_str().unwrap().to_string(), strings(&v["instructions"])))
        .collect()
}

/// A flat patch of scene points around the query, 0.8 m in front of the camera.
fn patch() -> Cloud {
    let points: Vec<Point3<f64>> =
        (0..25).map(|i| Point3::new(0.01 * f64::from(i % 5) - 0.02, 0.01 * f64::from(i / 5) - 0.02, 0.8)).collect();
    Cloud { colors: vec![[0.5; 3]; points.len()], labels: vec![0; points.len()], points }
}

/// One request per instruction, sent at once from a thread each, on a connection each (as the
/// workers do): what each got, `Ok` when its answer starts at its own query points.
fn concurrent(url: &str, instructions: &[&str]) -> Vec<Result<(), String>> {
    let ready = Arc::new(Barrier::new(instructions.len()));
    let threads: Vec<_> = instructions
        .iter()
        .enumerate()
        .map(|(i, &instruction)| {
            let (url, ready, instruction) = (url.to_string(), Arc::clone(&ready), instruction.to_string());
            std::thread::spawn(move || {
                let mut model = ServerModel::connect(&url, 30.0, 0.0).unwrap_or_else(|e| panic!("{e}"));
                let scene = patch();
                // Each thread's own query points, so an answer handed to the wrong request shows.
                let x = 0.003 * i as f64;
                let query = [Point3::new(x, 0.0, 0.8), Point3::new(x + 0.01, 0.0, 0.8)];
                let input = FlowInput {
                    scene: &scene,
                    query: &query,
                    instruction: &instruction,
                    horizon: 3,
                    seed: i as u64,
                    privileged: None,
                    camera: None,
                };
                ready.wait();
                let flows = model.predict(&input).map_err(|e| e.to_string())?;
                let starts: Vec<Point3<f64>> = flows[0].tracks.iter().map(|t| t[0]).collect();
                if starts == query {
                    Ok(())
                } else {
                    Err(format!("request {i} was answered from {starts:?}, not its query {query:?}"))
                }
            })
        })
        .collect();
    threads.into_iter().map(|t| t.join().expect("a client thread")).collect()
}

fn assert_all_failed(got: &[Result<(), String>], needle: &str) {
    for r in got {
        let e = r.as_ref().expect_err("every request of the failed call fails");
        assert!(e.contains(needle), "the error should say `{needle}`: {e}");
    }
}

#[test]
fn concurrent_requests_arrive_in_one_predict_batch_call_and_share_its_failure() {
    let dir = scratch("batch-calls");
    let log = dir.join("calls.jsonl");
    let faults = r#"{"open B": "shape", "open R": "raise", "open C": "count"}"#;
    // A window far longer than the three requests take to arrive, and three to a call: the call
    // goes when the third is in, so all three are in it.
    let server = Server::start_with(PLUGIN, &kwargs(&log, faults), 0, &["--batch-window-ms", "10000", "--max-batch", "3"]);
    let healthy = concurrent(&server.url, &["open A", "open D", "open E"]);
    assert!(healthy.iter().all(Result::is_ok), "{healthy:?}");
    let shaped = concurrent(&server.url, &["open A", "open B", "open E"]);
    assert_eq!(shaped.iter().filter(|r| r.is_ok()).count(), 2, "a bad answer fails only its own request: {shaped:?}");
    assert_all_failed(&shaped[1..2], "of 3) returned an array of shape (2, 4, 1)");
    let raised = concurrent(&server.url, &["open A", "open R", "open E"]);
    assert_all_failed(&raised, "predict_batch raised RuntimeError: out of GPU memory for this batch (at batched.py:");
    assert_all_failed(&raised, "the 3 requests of that call failed with it");
    let counted = concurrent(&server.url, &["open A", "open C", "open E"]);
    assert_all_failed(&counted, "predict_batch returned 2 answers for 3 requests; it must return one per request, in order");
    let logged = calls(&log);
    assert_eq!(logged.len(), 4, "one predict_batch call per round: {logged:?}");
    for ((method, mut instructions), round) in logged.into_iter().zip(["D", "B", "R", "C"]) {
        let mut sent = vec!["open A".to_string(), format!("open {round}"), "open E".into()];
        instructions.sort();
        sent.sort();
        assert_eq!((method.as_str(), instructions), ("predict_batch", sent));
    }
    // Without batching, the same three requests are three calls of predict.
    let one_log = dir.join("one.jsonl");
    let serial = Server::start_with(PLUGIN, &kwargs(&one_log, "{}"), 0, &["--no-batch"]);
    assert!(concurrent(&serial.url, &["open A", "open D", "open E"]).iter().all(Result::is_ok));
    let logged = calls(&one_log);
    assert_eq!(logged.len(), 3, "{logged:?}");
    assert!(logged.iter().all(|(method, i)| method == "predict" && i.len() == 1), "{logged:?}");
}

/// `flowbench run` of the served model at `url`, on MuJoCo, asserting it exits 0.
fn served_run(out: &Path, url: &str, tasks: &str, trials: &str, jobs: &str) -> Vec<EpisodeRecord> {
    let model = format!("server:{url}");
    let args = ["run", "--model", &model, "--backend", "mujoco", "--tasks", tasks, "--trials", trials, "--jobs", jobs];
    let (code, text) = flowbench_in(&root(), &[&args[..], &["--out", out.to_str().unwrap()]].concat());
    assert_eq!(code, 0, "{text}");
    run_episodes(out)
}

#[test]
fn batched_and_one_at_a_time_serving_give_the_same_episodes() {
    let dir = scratch("batch-same");
    let (one_log, batch_log) = (dir.join("one.jsonl"), dir.join("batch.jsonl"));
    let tasks = "drawer-close,box-open";
    let serial = Server::start_with(PLUGIN, &kwargs(&one_log, "{}"), 0, &["--no-batch"]);
    let one = served_run(&dir.join("one"), &serial.url, tasks, "2", "2");
    // Two workers, two requests to a call, and a window of a second: a request waits for the
    // other worker's unless that one is building its scene, so most calls hold both.
    let batcher = Server::start_with(PLUGIN, &kwargs(&batch_log, "{}"), 0, &["--batch-window-ms", "1000", "--max-batch", "2"]);
    let batched = served_run(&dir.join("batched"), &batcher.url, tasks, "2", "2");
    assert_eq!((one.len(), batched.len()), (4, 4));
    for (a, b) in one.iter().zip(&batched) {
        assert!(a.predictions > 0 && a.failure != Some(FailureLabel::ModelError), "{a:?}");
        assert_eq!(a.model, b.model, "batching does not rename the model");
        assert_eq!(outcome(a), outcome(b), "{} #{}: batching changed the episode", a.task, a.trial);
    }
    let (one_calls, batch_calls) = (calls(&one_log), calls(&batch_log));
    assert!(one_calls.iter().all(|(m, i)| m == "predict" && i.len() == 1), "{one_calls:?}");
    assert!(batch_calls.iter().all(|(m, _)| m == "predict_batch"), "{batch_calls:?}");
    assert!(batch_calls.iter().any(|(_, i)| i.len() == 2), "some call held both workers' requests: {batch_calls:?}");
    let requests: usize = batch_calls.iter().map(|(_, i)| i.len()).sum();
    assert_eq!(requests, one_calls.len(), "the same requests, batched or not");
}

#[test]
fn a_failing_predict_batch_is_a_model_error_of_its_episode_and_the_run_goes_on() {
    let dir = scratch("batch-faults");
    let faults = r#"{"open Safe": "raise", "close Safe": "count", "open Laptop": "shape"}"#;
    let server = Server::start_with(PLUGIN, &kwargs(&dir.join("calls.jsonl"), faults), 0, &[]);
    // One worker, so each call holds one episode's request and each fault ends only its episode.
    let rs = served_run(&dir.join("run"), &server.url, "safe-open,safe-close,laptop-open,mug-pickup", "1", "1");
    let by = |t: &str| rs.iter().find(|r| r.task == t).unwrap_or_else(|| panic!("{t} missing"));
    assert_model_error(by("safe-open"), "predict_batch raised RuntimeError: out of GPU memory for this batch (at batched.py:");
    assert_model_error(by("safe-close"), "predict_batch returned 0 answers for 1 request; it must return one per request");
    assert_model_error(by("laptop-open"), "predict_batch (its answer 1 of 1) returned an array of shape");
    let mug = by("mug-pickup");
    assert!(mug.failure != Some(FailureLabel::ModelError) && mug.steps > 1, "the healthy episode ran its course: {mug:?}");
}

const EVALUATE: &str = r#"
import numpy as np
import flowbench

class Jittered:
    """Still but for noise from each request's rng; predict_batch keeps the sizes of its calls."""
    needs_rgb = False

    def __init__(self):
        self.sizes = []

    def one(self, query, horizon, rng):
        flow = np.repeat(query[:, None, :], horizon + 1, axis=1)
        flow[:, 1:, :] += rng.normal(0.0, 0.002, size=(horizon, 3)).cumsum(axis=0)[None]
        return flow

    def predict(self, scene, query, instruction, horizon, rng):
        self.sizes.append(0)
        return self.one(query, horizon, rng)

    def predict_batch(self, requests):
        self.sizes.append(len(requests))
        return [self.one(r.query, r.horizon, r.rng) for r in requests]

common = dict(tasks=["drawer-close"], trials=2, backend="mujoco", jobs=2, quiet=True)
try:
    flowbench.evaluate(Jittered(), out="never", batch_window_ms=-1, **common)
except ValueError as e:
    print("refused", e)
one, batched = Jittered(), Jittered()
a = flowbench.evaluate(one, out="one", batch=False, **common)
# Two workers, each waiting up to 5 s for the other's request: one call holds both unless a
# worker falls 5 s behind the other (the lone requests at the run's end cost the wait).
b = flowbench.evaluate(batched, out="batched", batch_window_ms=5000, max_batch=2, **common)
# Two workers record episodes in the order they end, which timing decides: compare by trial.
key = lambda run: sorted((x["task"], x["trial"], x["ade_cm"], x["steps"]) for x in run.episodes)
same = key(a) == key(b)
print("same", same, len(a.episodes))
print("one", sorted(set(one.sizes)), len(one.sizes))
print("batched", max(batched.sizes), min(batched.sizes) > 0, sum(batched.sizes))
"#;

#[test]
fn evaluate_batches_a_model_with_predict_batch_and_refuses_a_bad_window() {
    let dir = scratch("batch-evaluate");
    std::fs::write(dir.join("evaluate.py"), EVALUATE).unwrap();
    let out = crate::util::api_script(&dir, "evaluate.py").output().expect("the script runs");
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{stderr}{stdout}");
    assert!(stdout.contains("refused batch_window_ms must be a number of milliseconds >= 0, not -1"), "{stdout}");
    assert!(!dir.join("never").exists(), "a bad window stops evaluate before the run");
    assert!(stdout.contains("same True 2"), "{stdout}");
    let one = stdout.lines().find(|l| l.starts_with("one ")).unwrap_or_else(|| panic!("{stdout}"));
    let requests: usize = one.split_whitespace().last().unwrap().parse().unwrap();
    assert!(one.starts_with("one [0] "), "batch=False calls predict only: {one}");
    assert_eq!(stdout.lines().find(|l| l.starts_with("batched ")), Some(format!("batched 2 True {requests}").as_str()), "{stdout}");
}
