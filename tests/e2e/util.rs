//! Shared set-up for the end-to-end tests: the project's real config and tasks, one kinematics
//! model, a one-episode runner, and `on_each_backend!`, which runs a test on every engine.

use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;

use flowbench::config::load_config;
use flowbench::config::Config;
use flowbench::control::config::ControllerKind;
use flowbench::control::kinematics::Kinematics;
use flowbench::episode::{run_episode, EpisodeSpec};
use flowbench::flow::{build_model, FlowPredictor};
use flowbench::results::record::EpisodeRecord;
use flowbench::spec::model::ModelSpec;
use flowbench::spec::seed::trial_seed;
use flowbench::spec::task::Action;
use flowbench::spec::{load_tasks, Tasks};

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs the flowbench binary in the project root; returns its exit code, and stderr then stdout.
pub fn flowbench(args: &[&str]) -> (i32, String) {
    flowbench_in(&root(), args)
}

pub fn config() -> Config {
    load_config(&root().join("flowbench.yaml"), None, &[]).expect("flowbench.yaml loads").0
}

/// The project's config with `control.controller` set.
pub fn config_under(controller: ControllerKind) -> Config {
    let mut cfg = config();
    cfg.control.controller = controller;
    cfg
}

/// The project's config with `run.backend` set.
pub fn config_on(backend: &str) -> Config {
    load_config(&root().join("flowbench.yaml"), None, &[format!("run.backend={backend}")]).expect("flowbench.yaml loads").0
}

/// Where an end-to-end check runs: an engine and a controller. The setups are MuJoCo with the
/// joint controller and with the native OSC, and SAPIEN with the joint controller; the OSC on
/// SAPIEN and robosuite's OSC have their own tests (`osc.rs`, `controllers.rs`).
#[derive(Debug, Clone, Copy)]
pub struct Setup {
    pub backend: &'static str,
    pub controller: ControllerKind,
}

impl Setup {
    pub const MUJOCO: Setup = Setup { backend: "mujoco", controller: ControllerKind::Joint };
    pub const MUJOCO_OSC: Setup = Setup { backend: "mujoco", controller: ControllerKind::Osc };
    pub const SAPIEN: Setup = Setup { backend: "sapien", controller: ControllerKind::Joint };

    pub fn config(&self) -> Config {
        let mut cfg = config_on(self.backend);
        cfg.control.controller = self.controller;
        cfg
    }

    /// `mujoco/osc`, for failure messages.
    pub fn name(&self) -> String {
        format!("{}/{}", self.backend, self.controller.as_str())
    }
}

/// Expands to one `#[test]` per backend (`mujoco`, `sapien`) in a module named after the test,
/// each calling `$body(backend)`: the same test on each engine, not a copy.
macro_rules! on_each_backend {
    ($name:ident, $body:path) => {
        mod $name {
            #[test]
            fn mujoco() {
                $body("mujoco")
            }
            #[test]
            fn sapien() {
                $body("sapien")
            }
        }
    };
}

/// Expands to one `#[test]` per [`Setup`] (MuJoCo with the joint controller and the native OSC,
/// SAPIEN) in a module named after the test: the conformance and honesty checks run everywhere,
/// by name (`cargo test mujoco_osc` runs the OSC ones).
macro_rules! on_each_setup {
    ($name:ident, $body:path) => {
        mod $name {
            use crate::util::Setup;
            #[test]
            fn mujoco() {
                $body(Setup::MUJOCO)
            }
            #[test]
            fn mujoco_osc() {
                $body(Setup::MUJOCO_OSC)
            }
            #[test]
            fn sapien() {
                $body(Setup::SAPIEN)
            }
        }
    };
}

pub fn tasks() -> &'static Tasks {
    static T: OnceLock<Tasks> = OnceLock::new();
    T.get_or_init(|| load_tasks(&root().join("tasks.yaml")).expect("tasks.yaml loads"))
}

/// One Pinocchio model for every test, built from the engine's robot MJCF.
pub fn kinematics() -> &'static Kinematics {
    static K: OnceLock<Kinematics> = OnceLock::new();
    K.get_or_init(|| {
        let xml = flowbench::sim::robot_mjcf().expect("robosuite's Panda MJCF");
        Kinematics::from_mjcf(xml).expect("Pinocchio builds the Panda")
    })
}

pub fn episode_with(task_id: &str, trial: u32, model: &mut dyn FlowPredictor) -> EpisodeRecord {
    episode_in(&config(), task_id, trial, model)
}

/// One episode with `cfg` (the project's config, or one with another backend or controller).
pub fn episode_in(cfg: &Config, task_id: &str, trial: u32, model: &mut dyn FlowPredictor) -> EpisodeRecord {
    let tasks = tasks();
    let task = tasks.task(task_id).unwrap_or_else(|| panic!("no task {task_id}"));
    let spec = EpisodeSpec {
        cfg,
        task,
        object: tasks.object(&task.object).unwrap(),
        scene: tasks.scene(&task.scene).unwrap(),
        trial,
        seed: trial_seed(cfg.run.seed, task_id, trial),
    };
    run_episode(&spec, kinematics(), model).record
}

pub fn episode(task_id: &str, trial: u32, model: &str) -> EpisodeRecord {
    episode_under_config(&config(), task_id, trial, model)
}

/// One episode of a model (by its config string) on a backend.
pub fn model_episode(backend: &str, task_id: &str, trial: u32, model: &str) -> EpisodeRecord {
    episode_under_config(&config_on(backend), task_id, trial, model)
}

/// One episode of a model (by its config string) in a setup.
pub fn setup_episode(setup: Setup, task_id: &str, trial: u32, model: &str) -> EpisodeRecord {
    episode_under_config(&setup.config(), task_id, trial, model)
}

/// One episode of a model (by its config string) under `cfg`.
pub fn episode_under_config(cfg: &Config, task_id: &str, trial: u32, model: &str) -> EpisodeRecord {
    let mut m = build_model(&ModelSpec::parse(model).unwrap(), &cfg.model_settings()).unwrap();
    episode_in(cfg, task_id, trial, m.as_mut())
}

pub fn all_task_ids() -> Vec<String> {
    tasks().ids().into_iter().map(String::from).collect()
}

/// The tasks a backend can model (the others are `n/a` there).
pub fn task_ids_on(backend: &str) -> Vec<String> {
    let cfg = config_on(backend);
    let ids = all_task_ids();
    let na: Vec<String> = flowbench::episode::unsupported::unsupported_tasks(tasks(), &ids, &cfg).into_iter().map(|(t, _)| t).collect();
    ids.into_iter().filter(|id| !na.contains(id)).collect()
}

pub fn is_open_or_close(task_id: &str) -> bool {
    matches!(tasks().task(task_id).unwrap().action, Action::Open | Action::Close)
}

/// The record without the fields allowed to differ between reruns (docs/conventions.md: timings).
pub fn without_timings(r: &EpisodeRecord) -> EpisodeRecord {
    EpisodeRecord { wall_time_s: 0.0, model_latency_ms: Vec::new(), stage_wall_ms: Default::default(), ..r.clone() }
}

/// The deterministic part of a record, and without the model's name: for comparing two ways of
/// running the same predictions.
pub fn outcome(r: &EpisodeRecord) -> EpisodeRecord {
    EpisodeRecord { model: String::new(), ..without_timings(r) }
}

/// Runs the flowbench binary in `dir`; returns its exit code, and stderr then stdout.
pub fn flowbench_in(dir: &std::path::Path, args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_flowbench")).args(args).current_dir(dir).output().expect("the binary runs");
    let text = String::from_utf8_lossy(&out.stderr).to_string() + &String::from_utf8_lossy(&out.stdout);
    (out.status.code().expect("the binary exits, not killed by a signal"), text)
}

/// The episodes a run wrote, sorted by (task, trial).
pub fn run_episodes(dir: &std::path::Path) -> Vec<EpisodeRecord> {
    let mut v = flowbench::results::store::read_episodes(&dir.join("episodes.jsonl")).expect("episodes.jsonl reads");
    v.sort_by(|a, b| (&a.task, a.trial).cmp(&(&b.task, b.trial)));
    v
}

/// A fresh, empty scratch directory under the system temp dir.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flowbench-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// The TCP sockets process `pid` listens on, from /proc: `IP:PORT` for IPv4 (`127.0.0.1:8765`),
/// `[HEX]:PORT` for IPv6 (the kernel's 32 hex digits; `::1` is
/// `00000000000000000000000001000000`).
pub fn listening_sockets(pid: u32) -> Vec<String> {
    let inodes: Vec<String> = std::fs::read_dir(format!("/proc/{pid}/fd"))
        .expect("the process's descriptors")
        .filter_map(|e| std::fs::read_link(e.ok()?.path()).ok())
        .filter_map(|t| Some(t.to_str()?.strip_prefix("socket:[")?.strip_suffix(']')?.to_string()))
        .collect();
    let mut out = Vec::new();
    for table in ["tcp", "tcp6"] {
        let text = std::fs::read_to_string(format!("/proc/{pid}/net/{table}")).unwrap_or_default();
        for line in text.lines().skip(1) {
            let cols: Vec<&str> = line.split_whitespace().collect();
            // local_address is column 1, st column 3 (0A: LISTEN), inode column 9.
            if cols.len() > 9 && cols[3] == "0A" && inodes.iter().any(|i| i == cols[9]) {
                let (addr, port) = cols[1].split_once(':').expect("ADDR:PORT");
                let port = u16::from_str_radix(port, 16).expect("a hex port");
                out.push(match table {
                    "tcp" => {
                        let b = u32::from_str_radix(addr, 16).expect("a hex address").to_le_bytes();
                        format!("{}.{}.{}.{}:{port}", b[0], b[1], b[2], b[3])
                    }
                    _ => format!("[{addr}]:{port}"),
                });
            }
        }
    }
    out
}

/// The venv's Python, which has numpy for plugins and the model server.
pub fn venv_python() -> PathBuf {
    flowbench::sim::python::venv_dir().join("bin/python")
}

/// The venv's Python to run the script `script` in `dir` with the checkout's Python API
/// (`python/src`) importable and this build's binary as its `FLOWBENCH_BIN`.
pub fn api_script(dir: &std::path::Path, script: &str) -> Command {
    let mut command = Command::new(venv_python());
    command.arg(script).current_dir(dir);
    command.env("PYTHONPATH", root().join("python/src")).env("FLOWBENCH_BIN", env!("CARGO_BIN_EXE_flowbench"));
    command
}

/// One `#[test]` per controller for a check that takes the controller (on MuJoCo, which has all
/// three), by name (`cargo test osc` runs the OSC ones).
macro_rules! per_controller {
    ($check:ident => $joint:ident, $osc:ident, $osc_robosuite:ident) => {
        #[test]
        fn $joint() {
            $check(flowbench::control::config::ControllerKind::Joint);
        }

        #[test]
        fn $osc() {
            $check(flowbench::control::config::ControllerKind::Osc);
        }

        #[test]
        fn $osc_robosuite() {
            $check(flowbench::control::config::ControllerKind::OscRobosuite);
        }
    };
}
