//! Running episodes: the episode loop, the driver over tasks × trials with its worker processes
//! and their supervisors (on this machine, or as tasks on a Ray cluster), resumable results,
//! progress, per-stage timings, rollout videos, and an episode's first model call (`first_call.rs`).

pub mod cloth_cost;
pub mod controller_cost;
pub mod engine_counts;
pub mod episode;
pub mod first_call;
pub mod first_scene;
pub mod floor;
pub mod malloc;
pub mod perf;
pub mod plan;
pub mod progress;
pub mod protocol;
pub mod ray;
pub mod rollout_video;
pub mod runner;
pub mod slot;
pub mod stages;
pub mod supervisor;
pub mod sweep;
pub mod targets;
pub mod usage;
pub mod worker;
