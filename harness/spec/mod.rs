//! The spec layer: tasks.yaml types and validation, the config tree, and the seeds.

pub mod seed;
pub mod config;
pub mod task;
