//! The spec layer: tasks.yaml types and validation, the config tree, and the seeds.

pub mod config;
pub mod load;
pub mod seed;
pub mod task;

pub use load::{config_hash, load_config, load_tasks, parse_tasks, SpecError, Tasks};
