//! The driver: a run's plan over tasks × trials, its worker processes and their supervisors (on
//! this machine, or as tasks on a Ray cluster), the workers' allocator (`malloc.rs`), resumable
//! results, progress and sweeps. Each worker runs one episode at a time with the layer below
//! (`episode`); the perf benchmark (`perf`) sits above.

pub mod jobs;
pub mod malloc;
mod prepass;
pub mod progress;
pub mod protocol;
pub mod ray;
pub mod runner;
pub mod slot;
pub mod supervisor;
pub mod sweep;
pub mod worker;
