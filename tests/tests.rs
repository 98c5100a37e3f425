//! End-to-end tests on the real engines, MuJoCo and SAPIEN (no mocks): one test binary,
//! ripgrep-style, with the modules in tests/e2e/. Run single-threaded (`--test-threads=1`): the
//! engines share one embedded interpreter and one GL context per scene.

#[path = "e2e/util.rs"]
#[macro_use]
mod util;

#[path = "e2e/baseline.rs"]
mod baseline;
#[path = "e2e/batching.rs"]
mod batching;
#[path = "e2e/cli.rs"]
mod cli;
#[path = "e2e/committed.rs"]
mod committed;
#[path = "e2e/compare.rs"]
mod compare;
#[path = "e2e/conformance.rs"]
mod conformance;
#[path = "e2e/controllers.rs"]
mod controllers;
#[path = "e2e/cross_engine.rs"]
mod cross_engine;
#[path = "e2e/dataset.rs"]
mod dataset;
#[path = "e2e/faults.rs"]
mod faults;
#[path = "e2e/fold.rs"]
mod fold;
#[path = "e2e/gate.rs"]
mod gate;
#[path = "e2e/grasp_phase.rs"]
mod grasp_phase;
#[path = "e2e/honesty.rs"]
mod honesty;
#[path = "e2e/install.rs"]
mod install;
#[path = "e2e/kinematics.rs"]
mod kinematics;
#[path = "e2e/leaderboard.rs"]
mod leaderboard;
#[path = "e2e/lift2d.rs"]
mod lift2d;
#[path = "e2e/memory.rs"]
mod memory;
#[path = "e2e/noisy.rs"]
mod noisy;
#[path = "e2e/observe.rs"]
mod observe;
#[path = "e2e/oracle.rs"]
mod oracle;
#[path = "e2e/osc.rs"]
mod osc;
#[path = "e2e/perception.rs"]
mod perception;
#[path = "e2e/perf.rs"]
mod perf;
#[path = "e2e/plugins.rs"]
mod plugins;
#[path = "e2e/putdown.rs"]
mod putdown;
#[path = "e2e/rank.rs"]
mod rank;
#[path = "e2e/ray.rs"]
mod ray;
#[path = "e2e/reachability.rs"]
mod reachability;
#[path = "e2e/readme.rs"]
mod readme;
#[path = "e2e/reproduce.rs"]
mod reproduce;
#[path = "e2e/runs.rs"]
mod runs;
#[path = "e2e/sapien_shader.rs"]
mod sapien_shader;
#[path = "e2e/scene_cache.rs"]
mod scene_cache;
#[path = "e2e/scene_compose.rs"]
mod scene_compose;
#[path = "e2e/score.rs"]
mod score;
#[path = "e2e/sealed.rs"]
mod sealed;
#[path = "e2e/sweep.rs"]
mod sweep;
#[path = "e2e/video.rs"]
mod video;
#[path = "e2e/wheels.rs"]
mod wheels;
