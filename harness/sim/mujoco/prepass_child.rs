//! The template pre-pass's child (`flowbench prepare-templates`, started by the driver,
//! `prepass.rs`): reads the scenes on stdin, makes sure of each one's template through the kept
//! models' code (envs/mujoco_models.py `prepare`, what a worker's miss does), answers with each
//! scene's entry on stdout, and ends, taking the compiler's memory with it.

use std::io::{Read, Write};

use pyo3::prelude::*;

use super::prepass::{PrepassAnswer, PrepassError, PrepassScene};
use super::templates::{entry_name, process_cache};
use crate::sim::python::describe;

/// Serves one pre-pass: the scenes from `input` (one JSON list), the answer to `out`.
pub fn serve_prepass(mut input: impl Read, out: &mut impl Write) -> Result<(), PrepassError> {
    let mut text = String::new();
    input.read_to_string(&mut text).map_err(PrepassError::Read)?;
    let scenes: Vec<PrepassScene> = serde_json::from_str(&text).map_err(PrepassError::Garbled)?;
    // Sets the interpreter up, and builds the robot the stack is keyed by.
    super::robot_mjcf().map_err(|e| PrepassError::Python(e.to_string()))?;
    let answer = Python::attach(|py| -> Result<PrepassAnswer, PrepassError> {
        let cache = process_cache(py).ok_or(PrepassError::NoCache)?;
        let python = |e: PyErr| PrepassError::Python(describe(py, &e));
        let asked: Vec<(&str, bool)> = scenes.iter().map(|s| (s.fragment.as_str(), s.editable)).collect();
        let prepare = py.import("envs.mujoco_models").and_then(|m| m.getattr("prepare")).map_err(python)?;
        let (keys, compiled): (Vec<Option<String>>, usize) = prepare.call1((asked, &cache)).and_then(|r| r.extract()).map_err(python)?;
        let entries =
            keys.iter().map(|k| k.as_deref().map(|k| entry_name(&cache, k)).transpose()).collect::<PyResult<_>>().map_err(python)?;
        Ok(PrepassAnswer { entries, compiled })
    })?;
    let line = serde_json::to_string(&answer).expect("the answer serialises") + "\n";
    out.write_all(line.as_bytes()).and_then(|_| out.flush()).map_err(PrepassError::Write)
}
