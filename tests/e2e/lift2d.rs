//! 2D-track models: the oracle's flow projected to pixels through the intrinsics, then lifted back
//! by the harness's rule (`flow::lift`, through `flow::answer::answer_flows`, the same call a
//! plugin's pixels go through), solves what the oracle solves; and a 2D plugin's episode is the same sealed, in process and served.

use flowbench::flow::answer::answer_flows;
use flowbench::flow::{Flow, FlowError, FlowInput, FlowPredictor, ModelInfo, Oracle, Wants};
use flowbench::judge::failure::FailureLabel;
use flowbench::results::record::EpisodeRecord;

use crate::plugins::Server;
use crate::util::{episode, episode_with, flowbench_in, outcome, root, run_episodes, scratch};

/// The oracle as a 2D-track model would see it: its flow's pixels, nothing of its depth.
struct ProjectedOracle(Oracle);

impl FlowPredictor for ProjectedOracle {
    fn info(&self) -> ModelInfo {
        let wants = Wants { pixels: true, ..Wants::default() };
        ModelInfo { needs_rgb: false, needs_privileged: true, wants, ..ModelInfo::named("oracle-2d") }
    }

    fn predict(&mut self, input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError> {
        let flow = self.0.predict(input)?.remove(0);
        let camera = input.camera.expect("the closed loop gives every model the step's camera");
        let pixels: Vec<f64> = flow.tracks.iter().flat_map(|t| camera.pixels(t)).flatten().collect();
        answer_flows(&[flow.len(), flow.horizon() + 1, 2], &pixels, input)
    }
}

#[test]
fn the_oracle_projected_to_pixels_and_lifted_back_solves_what_the_oracle_solves() {
    for task in ["safe-open", "drawer-close", "mug-putdown"] {
        let oracle = episode(task, 0, "oracle");
        let lifted = episode_with(task, 0, &mut ProjectedOracle(Oracle::new()));
        let (ade, steps) = (lifted.ade_cm.unwrap_or(f64::NAN), lifted.steps);
        eprintln!(
            "{task} #0: oracle {} in {} steps; lifted {} in {steps} steps, ADE {ade:.3} cm",
            oracle.success, oracle.steps, lifted.success
        );
        assert!(oracle.success, "{task} #0: the oracle itself fails: {:?} {:?}", oracle.failure, oracle.message);
        assert!(lifted.success, "{task} #0: the lifted 2D oracle fails: {:?} {:?} (ADE {ade:.3} cm)", lifted.failure, lifted.message);
        // Exact pixels lift back to the oracle's flow (safe-open's still door frame included: the
        // trimmed fit leaves it out), so the episode is the oracle's but for rounding.
        assert!(ade < 0.01 && lifted.steps == oracle.steps, "{task} #0: ADE {ade} cm in {steps} steps");
    }
}

fn run(out: &std::path::Path, args: &[&str]) -> Vec<EpisodeRecord> {
    let mut all = vec!["run", "--trials", "1", "--jobs", "1", "--tasks", "mug-pickup", "--out", out.to_str().unwrap()];
    all.extend_from_slice(args);
    let (code, text) = flowbench_in(&root(), &all);
    assert!(code == 0, "flowbench {all:?} failed:\n{text}");
    run_episodes(out)
}

fn get(url: &str) -> serde_json::Value {
    ureq::get(url).call().unwrap_or_else(|e| panic!("{url}: {e}")).into_json().expect("JSON")
}

/// A version-1 request, as an older flowbench sends it: two query points, no camera.
fn v1_predict(url: &str) -> Result<serde_json::Value, String> {
    use base64::Engine as _;
    let b64 = |b: Vec<u8>| base64::engine::general_purpose::STANDARD.encode(b);
    let scene: Vec<u8> = [0.0f32, 0.0, 0.8, 0.5, 0.5, 0.5].iter().flat_map(|x| x.to_le_bytes()).collect();
    let query: Vec<u8> = [0.0f64, 0.0, 0.8, 0.01, 0.0, 0.8].iter().flat_map(|x| x.to_le_bytes()).collect();
    let body = serde_json::json!({"version": 1, "instruction": "open Drawer", "horizon": 3, "seed": 1,
        "scene": {"dtype": "float32", "shape": [1, 6], "data": b64(scene)},
        "query": {"dtype": "float64", "shape": [2, 3], "data": b64(query)}});
    match ureq::post(&format!("{url}/v1/predict")).send_json(body) {
        Ok(r) => Ok(r.into_json().expect("JSON")),
        Err(ureq::Error::Status(_, r)) => Err(r.into_string().unwrap_or_default()),
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn a_2d_plugin_gives_the_same_episode_sealed_in_process_and_served_and_old_clients_are_still_served() {
    let dir = scratch("lift2d-plugin");
    let plugin = "policies/examples/lift_in_image.py:LiftInImage";
    let sealed = run(&dir.join("sealed"), &["--model", &format!("python:{plugin}")]);
    assert!(sealed[0].failure != Some(FailureLabel::ModelError) && sealed[0].steps > 1, "{:?}", sealed[0]);
    let in_process = run(&dir.join("in-process"), &["--model", &format!("python:{plugin}"), "--set", "flow.isolation=in_process"]);
    assert_eq!(outcome(&sealed[0]), outcome(&in_process[0]), "in process, the episode changed");

    let server = Server::start(plugin, "{}");
    let v2 = get(&format!("{}/v2/info", server.url));
    assert_eq!((v2["version"].as_u64(), v2["wants"].clone()), (Some(2), serde_json::json!(["camera", "pixels"])), "{v2}");
    let served = run(&dir.join("served"), &["--model", &format!("server:{}", server.url)]);
    assert_eq!(outcome(&sealed[0]), outcome(&served[0]), "behind the server, the episode changed");
    // An older flowbench (version 1) finds its endpoints; a plugin that wants the camera cannot
    // be served to it, and says so.
    let v1 = get(&format!("{}/v1/info", server.url));
    assert!(v1["version"].as_u64() == Some(1) && v1.get("wants").is_none(), "{v1}");
    let e = v1_predict(&server.url).unwrap_err();
    assert!(e.contains("wants the camera"), "{e}");
    drop(server);
    let plain = Server::start("policies/examples/toward_camera.py:TowardCamera", "{}");
    let flow = v1_predict(&plain.url).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(flow["flow"]["shape"], serde_json::json!([2, 4, 3]), "{flow}");
}
