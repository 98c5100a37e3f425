//! The driver: a run's plan over tasks × trials, its worker processes and their supervisors (on
//! this machine, or as tasks on a Ray cluster), the workers' allocator (`malloc.rs`), resumable
//! results, progress and sweeps; and the perf benchmark over it. Each worker runs one episode at
//! a time with the layer below (`episode`).

pub mod cloth_cost;
pub mod controller_cost;
pub mod first_scene;
pub mod floor;
pub mod malloc;
pub mod perf;
pub mod plan;
pub mod progress;
pub mod protocol;
pub mod ray;
pub mod runner;
pub mod slot;
pub mod supervisor;
pub mod sweep;
pub mod targets;
pub mod worker;
