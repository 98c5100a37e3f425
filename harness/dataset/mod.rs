//! Flow-label datasets made in the simulator (`flowbench export`) and the offline flow score on
//! them (`flowbench score`): clips of every task's scene with exact future positions of points on
//! the active object, in numpy's npz format (docs/dataset.md).

pub mod bootstrap;
pub mod clip;
pub mod export;
pub mod manifest;
pub mod schema;
pub mod score;
pub mod score_check;
pub mod score_report;
pub mod shard;
#[cfg(test)]
mod shard_fuzz;
pub mod templates;

use std::path::PathBuf;

/// What can go wrong reading or writing a dataset.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    // `error`, not `source`: the message says it already, so an error chain must not repeat it.
    #[error("{}: {error}", path.display())]
    Io { path: PathBuf, error: std::io::Error },
    #[error("{}: {reason}", path.display())]
    Manifest { path: PathBuf, reason: String },
    /// A shard whose arrays break the schema (docs/dataset.md).
    #[error("{}: {error}", path.display())]
    Shard { path: PathBuf, error: shard::ArrayError },
    #[error("unknown task {0:?} (flowbench list shows the tasks)")]
    UnknownTask(String),
    /// The interpreter, the robot's model or the tasks could not be set up.
    #[error("cannot set up {0}")]
    Setup(String),
    #[error("the export has {shards} shards: there is no shard {index}")]
    NoShard { index: usize, shards: usize },
    #[error("export worker {worker}: {message}")]
    Worker { worker: usize, message: String },
}
