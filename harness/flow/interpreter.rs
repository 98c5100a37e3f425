//! The Python a sealed plugin runs in (`sealed.rs`): the user's own (`flow.sealed_python`), else
//! flowbench's venv's. Every error about the plugin's process names it.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::sim::python::venv_dir;

/// The Python a sealed plugin runs in, and whether the user named it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Interpreter {
    pub path: PathBuf,
    /// Named by `flow.sealed_python` (`--sealed-python`), not flowbench's venv's.
    pub named: bool,
}

impl Interpreter {
    /// `named` (`flow.sealed_python`), else the venv's Python (`FLOWBENCH_VENV`, else `.venv`).
    pub fn of(named: Option<&Path>) -> Self {
        match named {
            Some(p) => Self { path: p.to_path_buf(), named: true },
            None => Self { path: venv_dir().join("bin/python"), named: false },
        }
    }
}

/// The path, and for the default which environment it is: every error names the Python it used.
impl fmt::Display for Interpreter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.named {
            true => write!(f, "{}", self.path.display()),
            false => write!(f, "{} (flowbench's venv)", self.path.display()),
        }
    }
}
