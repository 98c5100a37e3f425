//! Simulation engines behind one trait. No engine type leaks above this layer.

pub mod python;

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("no Python venv with site-packages at {0}; run `make setup` (or set FLOWBENCH_VENV)")]
    NoVenv(PathBuf),
    #[error("python: {0}")]
    Python(String),
}
