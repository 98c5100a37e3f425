//! Sealed Python plugins (`python:PATH_OR_MODULE:Class` under `flow.isolation: process`, the
//! default): the plugin runs in a child process of its worker, a Python (flowbench's venv's, or
//! the user's own, `flow.sealed_python`) running `policies/sealed.py`, which imports only the
//! plugin, numpy and the standard library. The simulator lives in the worker's interpreter, so
//! the plugin sees only its inputs.
//!
//! The child speaks the model server's messages (`wire.rs`) over its stdin and stdout, as the
//! messages of `pipe_message.rs`. One child per worker, started once with the class constructed
//! once; a child that dies or does not answer within `flow.server_timeout_s` costs its episode
//! (`model_error`), is killed, and is started afresh at the next prediction, so in the next
//! episode; so does one whose resident memory grows past `flow.sealed_memory_mb` while its worker
//! waits on it. It is killed when the model is dropped, and by the kernel when its worker dies
//! (`PR_SET_PDEATHSIG`): `sealed_process.rs`.

use std::collections::BTreeMap;
use std::io;
use std::time::{Duration, Instant};

use super::answer::answer_flows;
use super::config::FlowConfig;
use super::error::PluginStartError;
pub use super::interpreter::Interpreter;
use super::pipe_message::{f32_bytes, f64_bytes, ArrayHead, Dtype, PipeMessageError};
use super::sealed_process::Live;
use super::wire::{ChildLoad, ChildPredict, ChildReply, Extras, Prompt, PROTOCOL, VERSION};
use super::{Flow, FlowError, FlowInput, FlowPredictor, InvalidFlow, LoadError, ModelFailure, ModelInfo};
use crate::sim::python::project_root;
use crate::spec::words::one_line;

/// The child script, relative to the project root.
pub const CHILD_SCRIPT: &str = "policies/sealed.py";

/// What a plugin that imports a package flowbench's venv lacks is told.
const OWN_PYTHON_HINT: &str =
    "; flowbench's venv lacks it: run the plugin in your own environment's Python (numpy in it) with --sealed-python PATH (flow.sealed_python)";

/// How a sealed plugin's process runs: its Python and its limits.
#[derive(Debug, Clone)]
pub struct SealedOptions {
    pub python: Interpreter,
    /// Each prediction's limit (`flow.server_timeout_s`).
    pub timeout_s: f64,
    /// The limit for starting the child and constructing the class (`run.wall_timeout_s`).
    pub load_timeout_s: f64,
    /// The child's memory limit (`flow.sealed_memory_mb`).
    pub memory_mb: u64,
}

impl SealedOptions {
    /// The options `flow` sets, with `load_timeout_s` (`run.wall_timeout_s`) to load in.
    pub fn of(flow: &FlowConfig, load_timeout_s: f64) -> Self {
        Self {
            python: Interpreter::of(flow.sealed_python.as_deref()),
            timeout_s: flow.server_timeout_s,
            load_timeout_s,
            memory_mb: flow.sealed_memory_mb,
        }
    }
}

pub struct SealedModel {
    target: String,
    class: String,
    kwargs: BTreeMap<String, serde_json::Value>,
    info: ModelInfo,
    python: Interpreter,
    timeout: Duration,
    load_timeout: Duration,
    memory_mb: u64,
    /// `None` after the child died or was killed; started again at the next prediction.
    live: Option<Live>,
}

impl SealedModel {
    /// Starts the child and constructs `class(**kwargs)` there; a plugin that cannot load is an
    /// error here, before any episode runs.
    pub fn load(
        target: &str,
        class: &str,
        kwargs: &BTreeMap<String, serde_json::Value>,
        label: String,
        opts: SealedOptions,
    ) -> Result<Self, FlowError> {
        let mut m = Self {
            target: target.into(),
            class: class.into(),
            kwargs: kwargs.clone(),
            info: ModelInfo::named(label),
            python: opts.python,
            timeout: Duration::from_secs_f64(opts.timeout_s),
            load_timeout: Duration::from_secs_f64(opts.load_timeout_s),
            memory_mb: opts.memory_mb,
            live: None,
        };
        let (live, needs_rgb, wants) = m.start().map_err(LoadError::Sealed)?;
        m.live = Some(live);
        m.info = ModelInfo::declared(m.info.name.clone(), needs_rgb, &wants)?;
        Ok(m)
    }

    /// The Python on the child script.
    fn spawn(&self) -> Result<Live, PluginStartError> {
        let python = self.python.clone();
        if !python.path.exists() {
            return Err(if python.named { PluginStartError::NoNamedPython { python } } else { PluginStartError::NoPython { python } });
        }
        Live::spawn(&python.path, &project_root().join(CHILD_SCRIPT), self.memory_mb)
            .map_err(|error| PluginStartError::Spawn { python, error })
    }

    /// A child with the class constructed, and the plugin's `needs_rgb` and `wants`.
    fn start(&self) -> Result<(Live, bool, Vec<String>), PluginStartError> {
        let mut live = self.spawn()?;
        let plugin = format!("the plugin {} from {} in {}", self.class, self.target, self.python);
        let req = ChildLoad { kind: "load", version: VERSION, target: &self.target, class: &self.class, kwargs: &self.kwargs };
        match live.exchange(&req, &[], Instant::now() + self.load_timeout) {
            Ok((ChildReply::Info { protocol, version, needs_rgb, wants }, _)) if protocol == PROTOCOL && version == VERSION => {
                Ok((live, needs_rgb, wants))
            }
            Ok((ChildReply::Info { protocol, version, .. }, _)) => Err(PluginStartError::Protocol { plugin, protocol, version }),
            Ok((ChildReply::Error { error }, _)) => {
                let missing = error.starts_with("ModuleNotFoundError") && !self.python.named;
                let hint = if missing { OWN_PYTHON_HINT } else { "" };
                Err(PluginStartError::Refused { plugin, error: one_line(&error).into_owned(), hint })
            }
            Ok((ChildReply::Flow {}, _)) => Err(PluginStartError::AnsweredFlow { plugin }),
            Err(PipeMessageError::Io(e)) if e.kind() == io::ErrorKind::TimedOut => {
                Err(PluginStartError::LoadTimeout { plugin, timeout_s: self.load_timeout.as_secs_f64() })
            }
            Err(e) => Err(PluginStartError::Died { plugin, fate: live.bury(&e) }),
        }
    }
}

impl FlowPredictor for SealedModel {
    fn info(&self) -> ModelInfo {
        self.info.clone()
    }

    fn predict(&mut self, input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError> {
        if self.live.is_none() {
            let (live, ..) = self.start().map_err(ModelFailure::Restart)?;
            self.live = Some(live);
        }
        let live = self.live.as_mut().expect("started above");
        let cloud = input.scene;
        // Straight from the harness's buffers into the bytes that cross the pipe.
        let scene =
            f32_bytes(cloud.points.iter().zip(&cloud.colors).flat_map(|(p, c)| [p.x as f32, p.y as f32, p.z as f32, c[0], c[1], c[2]]));
        let query = f64_bytes(input.query.iter().flat_map(|p| [p.x, p.y, p.z]));
        let extras = Extras::of(self.info.wants, input);
        let (depth, rgb) = (extras.depth.map(f32_bytes), extras.rgb);
        let pixels = extras.query_pixels.map(f64_bytes);
        let (w, h) = (extras.width, extras.height);
        let mut arrays = vec![
            (ArrayHead { name: "scene".into(), dtype: Dtype::Float32, shape: vec![cloud.len(), 6] }, &scene[..]),
            (ArrayHead { name: "query".into(), dtype: Dtype::Float64, shape: vec![input.query.len(), 3] }, &query[..]),
        ];
        let wanted = [("depth", Dtype::Float32, vec![h, w], &depth), ("rgb", Dtype::Uint8, vec![h, w, 3], &rgb)];
        for (name, dtype, shape, bytes) in wanted {
            if let Some(b) = bytes {
                arrays.push((ArrayHead { name: name.into(), dtype, shape }, &b[..]));
            }
        }
        if let Some(p) = &pixels {
            arrays.push((ArrayHead { name: "query_pixels".into(), dtype: Dtype::Float64, shape: vec![input.query.len(), 2] }, &p[..]));
        }
        let req = ChildPredict { kind: "predict", version: VERSION, prompt: Prompt::of(input, VERSION) };
        let outcome = live.exchange(&req, &arrays, Instant::now() + self.timeout);
        let (reply, arrays) = match outcome {
            Ok(r) => r,
            Err(e) => {
                let timed_out = matches!(&e, PipeMessageError::Io(io) if io.kind() == io::ErrorKind::TimedOut);
                let fate = self.live.take().expect("live").bury(&e);
                let failure = match timed_out {
                    true => ModelFailure::ChildTimeout { after_s: self.timeout.as_secs_f64() },
                    false => ModelFailure::ChildDied { fate },
                };
                return Err(failure.into());
            }
        };
        predicted(reply, &arrays, input)
    }
}

/// The flows of the child's answer to a prediction.
pub(super) fn predicted(reply: ChildReply, arrays: &[super::pipe_message::Array], input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError> {
    match reply {
        ChildReply::Error { error } => Err(ModelFailure::Raised { error: one_line(&error).into_owned() }.into()),
        ChildReply::Flow {} => match arrays {
            [flow] if flow.head.name == "flow" => answer_flows(&flow.head.shape, &flow.to_f64(), input),
            _ => Err(InvalidFlow::NoFlowArray.into()),
        },
        ChildReply::Info { .. } => Err(InvalidFlow::InfoForPrediction.into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flow::Wants;
    use crate::observe::Cloud;
    use nalgebra::Point3;

    /// flowbench's venv, these limits.
    fn opts(timeout_s: f64, memory_mb: u64) -> SealedOptions {
        SealedOptions { python: Interpreter::of(None), timeout_s, load_timeout_s: 60.0, memory_mb }
    }

    fn faulty(kwargs: serde_json::Value, timeout_s: f64) -> Result<SealedModel, FlowError> {
        let kwargs = serde_json::from_value(kwargs).unwrap();
        SealedModel::load("tests/plugins/faulty.py", "Faulty", &kwargs, "faulty".into(), opts(timeout_s, 8192))
    }

    fn predict(m: &mut SealedModel, instruction: &str) -> Result<Vec<Flow>, FlowError> {
        let scene = Cloud { points: vec![Point3::new(0.1, 0.2, 1.0); 5], colors: vec![[0.5, 0.5, 0.5]; 5], labels: vec![0; 5] };
        let query = [Point3::new(0.0, 0.0, 0.8), Point3::new(0.01, 0.0, 0.8)];
        m.predict(&FlowInput { scene: &scene, query: &query, instruction, horizon: 3, seed: 7, privileged: None, camera: None })
    }

    fn alive(m: &SealedModel) -> Option<u32> {
        m.live.as_ref().map(Live::pid)
    }

    fn gone(pid: u32) -> bool {
        !std::path::Path::new(&format!("/proc/{pid}")).exists()
    }

    /// A plugin's exception with a newline in its message made a model_error of two lines (the
    /// sealed child quotes the message as raised); it is kept on one (found writing reply_fuzz.rs).
    #[test]
    fn a_plugin_error_of_many_lines_is_one_line() {
        let scene = Cloud { points: vec![], colors: vec![], labels: vec![] };
        let input = FlowInput { scene: &scene, query: &[], instruction: "x", horizon: 1, seed: 0, privileged: None, camera: None };
        let e = predicted(ChildReply::Error { error: "ValueError: bad\nshape (at m.py:3)".into() }, &[], &input).unwrap_err().to_string();
        assert_eq!(e, "the model failed: ValueError: bad\\nshape (at m.py:3)");
    }

    #[test]
    fn a_sealed_plugin_answers_and_its_errors_keep_it_alive() {
        let mut m = faulty(serde_json::json!({"faults": {"open Safe": "raise"}}), 30.0).unwrap_or_else(|e| panic!("{e}"));
        assert!(!m.info().needs_rgb, "Faulty says needs_rgb = False");
        let f = predict(&mut m, "close Safe").unwrap();
        assert_eq!((f.len(), f[0].len(), f[0].horizon()), (1, 2, 3));
        assert_eq!(f[0].tracks[1][3], Point3::new(0.01, 0.0, 0.8), "the still flow, bit for bit");
        let pid = alive(&m).unwrap();
        let e = predict(&mut m, "open Safe").unwrap_err().to_string();
        assert!(e.contains("RuntimeError: the model's weights are missing (at faulty.py:"), "{e}");
        assert_eq!(alive(&m), Some(pid), "an exception is the plugin's answer, not the process's end");
        drop(m);
        assert!(gone(pid), "the child outlived its model");
    }

    #[test]
    fn a_dead_or_hung_child_costs_one_prediction_and_is_restarted() {
        let mut m = faulty(serde_json::json!({"faults": {"open Safe": "abort", "close Safe": "sleep"}, "seconds": 60}), 0.5).unwrap();
        let first = alive(&m).unwrap();
        let e = predict(&mut m, "open Safe").unwrap_err().to_string();
        assert!(e.contains("killed by signal 6 (SIGABRT)") && e.contains("restarts"), "{e}");
        assert!(alive(&m).is_none() && gone(first));
        let started = Instant::now();
        let e = predict(&mut m, "close Safe").unwrap_err().to_string();
        assert!(e.contains("did not answer within 0.5 s (flow.server_timeout_s)"), "{e}");
        assert!(started.elapsed() < Duration::from_secs(20), "the hang was not cut short");
        assert!(predict(&mut m, "open Laptop").is_ok(), "a fresh child serves the next episode");
    }

    #[test]
    fn a_child_that_eats_memory_is_killed_at_its_limit_and_restarted() {
        let kwargs = serde_json::from_value(serde_json::json!({"faults": {"open Safe": "hog"}})).unwrap();
        let mut m = SealedModel::load("tests/plugins/faulty.py", "Faulty", &kwargs, "faulty".into(), opts(30.0, 256)).unwrap();
        let first = alive(&m).unwrap();
        let e = predict(&mut m, "open Safe").unwrap_err().to_string();
        assert!(e.contains("killed (it grew past 256 MB resident, flow.sealed_memory_mb)") && e.contains("restarts"), "{e}");
        assert!(alive(&m).is_none() && gone(first));
        assert!(predict(&mut m, "open Laptop").is_ok(), "a fresh child serves the next episode");
    }

    #[test]
    fn the_child_dies_with_the_thread_that_started_it() {
        // What a worker killed by its supervisor leaves: a child nobody drops. The kernel ends it
        // (PR_SET_PDEATHSIG); unreaped, it lingers only as a zombie.
        let pid = std::thread::spawn(|| {
            let m = faulty(serde_json::json!({"faults": {}}), 30.0).unwrap();
            let pid = alive(&m).unwrap();
            std::mem::forget(m);
            pid
        })
        .join()
        .unwrap();
        let ended = || {
            std::fs::read_to_string(format!("/proc/{pid}/stat")).map_or(true, |s| s.split(") ").nth(1).is_some_and(|r| r.starts_with('Z')))
        };
        let until = Instant::now() + Duration::from_secs(10);
        while !ended() && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(20));
        }
        assert!(ended(), "the plugin's process {pid} outlived the thread that started it");
    }

    /// A camera 1 m up, looking along the base's y: its optical y is the base's −z (down).
    fn level_camera() -> nalgebra::Isometry3<f64> {
        let r = nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0);
        let rot = nalgebra::UnitQuaternion::from_matrix(&r);
        nalgebra::Isometry3::from_parts(nalgebra::Translation3::new(0.0, 0.0, 1.0), rot)
    }

    fn patch() -> Vec<Point3<f64>> {
        (0..6).map(|i| Point3::new(0.02 * f64::from(i % 3), 0.03 * f64::from(i / 3), 0.8 + 0.01 * f64::from(i))).collect()
    }

    #[test]
    fn a_plugin_gets_the_inputs_it_wants_and_its_pixels_are_lifted() {
        let k = crate::observe::Intrinsics::from_fovy(64, 48, 45.0);
        let (mut depth, mut rgb) = (vec![0.5f32; 64 * 48], vec![0u8; 64 * 48 * 3]);
        depth[5 * 64 + 7] = 1.25;
        rgb[(5 * 64 + 7) * 3..][..3].copy_from_slice(&[10, 20, 30]);
        let camera = super::super::StepCamera { intrinsics: k, pose: level_camera(), depth: Some(&depth), rgb: Some(&rgb) };
        let pose: Vec<Vec<f64>> = (0..4).map(|r| (0..4).map(|c| level_camera().to_homogeneous()[(r, c)]).collect()).collect();
        let expect = serde_json::json!({"expect": {
            "keys": ["intrinsics", "image_size", "camera_pose", "gravity", "depth", "rgb", "query_pixels"],
            "image_size": [64, 48], "gravity": [0.0, 1.0, 0.0], "camera_pose": pose,
            "depth_at": [5, 7, 1.25], "rgb_at": [5, 7, [10, 20, 30]]}});
        let kwargs = serde_json::from_value(expect).unwrap();
        let mut m = SealedModel::load("tests/plugins/inputs.py", "Inputs", &kwargs, "inputs".into(), opts(30.0, 8192))
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(m.info().wants, Wants { camera: true, rgbd: true, pixels: true });
        let scene = Cloud { points: patch(), colors: vec![[0.5; 3]; 6], labels: vec![0; 6] };
        let query = patch();
        let input =
            FlowInput { scene: &scene, query: &query, instruction: "x", horizon: 3, seed: 1, privileged: None, camera: Some(&camera) };
        let f = m.predict(&input).unwrap_or_else(|e| panic!("{e}"));
        // Still pixels lift to no motion.
        let moved = f[0].tracks.iter().flatten().zip(query.iter().flat_map(|q| [q; 4])).map(|(p, q)| (p - q).norm()).fold(0.0, f64::max);
        assert!(moved < 1e-9, "{moved} m");
        // Without a camera (the offline score) the pixel answer cannot be lifted.
        let e = m.predict(&FlowInput { camera: None, ..input }).unwrap_err().to_string();
        assert!(e.contains("wants the camera"), "{e}");
    }

    #[test]
    fn the_example_2d_plugin_rises_once_lifted() {
        let k = crate::observe::Intrinsics::from_fovy(640, 480, 45.0);
        let camera = super::super::StepCamera { intrinsics: k, pose: level_camera(), depth: Some(&[]), rgb: None };
        let mut m =
            SealedModel::load("policies/examples/lift_in_image.py", "LiftInImage", &BTreeMap::new(), "lift".into(), opts(30.0, 8192))
                .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(m.info().wants, Wants { camera: true, rgbd: false, pixels: true });
        let scene = Cloud { points: patch(), colors: vec![[0.5; 3]; 6], labels: vec![0; 6] };
        let query = patch();
        let input =
            FlowInput { scene: &scene, query: &query, instruction: "x", horizon: 3, seed: 1, privileged: None, camera: Some(&camera) };
        let f = m.predict(&input).unwrap_or_else(|e| panic!("{e}")).remove(0);
        // 3 cm a step against gravity: the camera's −y here, 9 cm at the last step.
        for (t, q) in f.tracks.iter().zip(&query) {
            assert!((t[3] - q - nalgebra::Vector3::new(0.0, -0.09, 0.0)).norm() < 1e-6, "{:?}", t[3] - q);
        }
    }

    #[test]
    fn a_plugin_that_cannot_load_is_a_load_error() {
        // Faulty needs `faults`: its constructor raises in the child.
        let e = faulty(serde_json::json!({}), 1.0).err().expect("no faults").to_string();
        assert!(
            e.contains("loading the plugin Faulty from tests/plugins/faulty.py in ") && e.contains(": TypeError:") && e.contains("faults"),
            "{e}"
        );
        let e = SealedModel::load("no_such.py", "M", &BTreeMap::new(), "m".into(), opts(1.0, 8192)).err().expect("no file").to_string();
        assert!(e.contains("no plugin file") && e.contains("no_such.py"), "{e}");
    }

    /// Every load error names the Python it used; a package flowbench's venv lacks is answered
    /// with the way to name another, and a named Python that is not there is named with the key.
    #[test]
    fn a_load_error_names_its_python_and_a_missing_package_points_to_another() {
        let venv = Interpreter::of(None);
        let kwargs = serde_json::from_value(serde_json::json!({"module": "flowbench_no_such_package"})).unwrap();
        let e = SealedModel::load("tests/plugins/own_env.py", "OwnEnv", &kwargs, "own".into(), opts(30.0, 8192)).err().unwrap().to_string();
        let expect = format!(
            "loading the plugin OwnEnv from tests/plugins/own_env.py in {} (flowbench's venv): ModuleNotFoundError:",
            venv.path.display()
        );
        assert!(e.starts_with(&expect) && e.contains("flowbench_no_such_package"), "{e}");
        assert!(e.ends_with(OWN_PYTHON_HINT), "{e}");
        let python = Interpreter::of(Some(std::path::Path::new("/nonexistent/bin/python")));
        let e =
            SealedModel::load("tests/plugins/own_env.py", "OwnEnv", &kwargs, "own".into(), SealedOptions { python, ..opts(30.0, 8192) })
                .err()
                .unwrap()
                .to_string();
        assert_eq!(e, "no Python at /nonexistent/bin/python for the plugin's process (flow.sealed_python, --sealed-python)");
    }
}
