//! Flow-label datasets made in the simulator (`flowbench export`) and the offline flow score on
//! them (`flowbench score`): clips of every task's scene with exact future positions of points on
//! the active object, in numpy's npz format (docs/dataset.md).

pub mod bootstrap;
pub mod clip;
pub mod schema;
pub mod score;
pub mod score_check;
pub mod score_report;
pub mod shard;

use std::path::PathBuf;

/// What can go wrong reading or writing a dataset.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
}
