//! How a worker's MuJoCo scenes were made, as its kept models count them (envs/mujoco_models.py):
//! compiled afresh, loaded from a template on disk, or edited from a kept model. The driver adds
//! them up over its workers, to show that the template pre-pass (`prepass.rs`) left the workers
//! nothing to compile.

use pyo3::prelude::*;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneCounts {
    pub compiled: u64,
    pub loaded: u64,
    pub edited: u64,
}

impl SceneCounts {
    pub fn add(&mut self, other: SceneCounts) {
        self.compiled += other.compiled;
        self.loaded += other.loaded;
        self.edited += other.edited;
    }

    /// What was counted since `before` (an earlier reading of the same process).
    pub fn since(self, before: SceneCounts) -> SceneCounts {
        SceneCounts {
            compiled: self.compiled.saturating_sub(before.compiled),
            loaded: self.loaded.saturating_sub(before.loaded),
            edited: self.edited.saturating_sub(before.edited),
        }
    }
}

/// This process's counts so far; zeros before its first MuJoCo scene (the kept models' module is
/// then not imported, and is not imported for this).
pub fn scene_counts() -> SceneCounts {
    let read = |py: Python<'_>| -> PyResult<SceneCounts> {
        let modules = py.import("sys")?.getattr("modules")?;
        let Some(models) = modules.call_method1("get", ("envs.mujoco_models",))?.extract::<Option<Bound<'_, PyAny>>>()? else {
            return Ok(SceneCounts::default());
        };
        let kept = models.getattr("worker_models")?.call0()?;
        let count = |attr: &str| -> PyResult<u64> { kept.getattr(attr)?.extract() };
        Ok(SceneCounts { compiled: count("compiled")?, loaded: count("loaded")?, edited: count("edited")? })
    };
    Python::attach(|py| read(py).unwrap_or_default())
}
