//! The spec layer, the bottom of the crate: the tasks.yaml types and their validation, the model
//! strings, sweep files, seeds, and the errors that name a field (`field::FieldError`) and a
//! file (`SpecError`). It imports no other layer.

pub mod field;
#[cfg(test)]
pub(crate) mod fuzz;
pub mod id;
pub mod load;
#[cfg(test)]
mod load_fuzz;
pub mod model;
pub mod noise;
pub mod seed;
pub mod sweep;
#[cfg(test)]
pub(crate) mod sweep_fuzz;
pub mod task;
mod task_rules;
pub mod validate;
pub mod words;
pub mod yaml;

pub use load::{load_tasks, parse_tasks, SpecError, Tasks};
