//! The embedded Python interpreter: finds the project venv, puts its site-packages and `envs/`
//! on `sys.path`, and sets the GL backend before any engine is imported.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use pyo3::prelude::*;
use pyo3::types::PyList;

use super::SimError;

/// The project root: `FLOWBENCH_ROOT`, else the source tree this binary was built from.
pub fn project_root() -> PathBuf {
    std::env::var_os("FLOWBENCH_ROOT").map(PathBuf::from).unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")))
}

/// The venv: `FLOWBENCH_VENV`, else `.venv` at the project root (docs/cli.md, "Environment").
pub fn venv_dir() -> PathBuf {
    std::env::var_os("FLOWBENCH_VENV").map(PathBuf::from).unwrap_or_else(|| project_root().join(".venv"))
}

pub(super) fn site_packages(venv: &Path) -> Result<PathBuf, SimError> {
    let lib = venv.join("lib");
    let entries = std::fs::read_dir(&lib).map_err(|_| SimError::NoVenv(venv.to_path_buf()))?;
    for e in entries.flatten() {
        let sp = e.path().join("site-packages");
        if e.file_name().to_string_lossy().starts_with("python") && sp.is_dir() {
            return Ok(sp);
        }
    }
    Err(SimError::NoVenv(venv.to_path_buf()))
}

// The outcome is kept as text: a PyErr is neither Clone nor Sync, and every later call must
// report the same first failure (as SimError::Python).
static INIT: OnceLock<Result<(), String>> = OnceLock::new();

/// Prepares the interpreter once per process. Safe to call from anywhere, any number of times.
pub fn init() -> Result<(), SimError> {
    let r = INIT.get_or_init(|| {
        super::allocator::keep_freed_buffers();
        // The engines read MUJOCO_GL at import; EGL renders on the CPU through Mesa (docs/backends.md).
        if std::env::var_os("MUJOCO_GL").is_none() {
            std::env::set_var("MUJOCO_GL", "egl");
        }
        if std::env::var_os("PYOPENGL_PLATFORM").is_none() {
            let gl = std::env::var("MUJOCO_GL").unwrap_or_default();
            std::env::set_var("PYOPENGL_PLATFORM", gl);
        }
        // robosuite's OSC compiles its helpers with numba, whose cache would otherwise be written
        // into the venv's site-packages (shared, possibly read-only).
        if std::env::var_os("NUMBA_CACHE_DIR").is_none() {
            std::env::set_var("NUMBA_CACHE_DIR", std::env::temp_dir().join("flowbench-numba-cache"));
        }
        let venv = venv_dir();
        let sp = site_packages(&venv).map_err(|e| e.to_string())?;
        let root = project_root();
        Python::attach(|py| -> PyResult<()> {
            // addsitedir also runs the venv's .pth files (cmeel puts Pinocchio on the path that way).
            py.import("site")?.call_method1("addsitedir", (sp.to_string_lossy().as_ref(),))?;
            // os.environ is a snapshot from the interpreter's start, which may predate the lines
            // above (a plugin can be the first to start Python); the engines read it at import.
            let environ = py.import("os")?.getattr("environ")?;
            for key in ["MUJOCO_GL", "PYOPENGL_PLATFORM"] {
                if let Ok(v) = std::env::var(key) {
                    environ.set_item(key, v)?;
                }
            }
            let path = py.import("sys")?.getattr("path")?.cast_into::<PyList>()?;
            path.insert(0, root.to_string_lossy().as_ref())?;
            Ok(())
        })
        .map_err(|e| format!("setting up the embedded Python: {e}"))
    });
    r.clone().map_err(SimError::Python)
}

/// Formats a Python exception with its traceback's last line, for error messages.
pub fn describe(py: Python<'_>, err: &PyErr) -> String {
    let tb = err
        .traceback(py)
        .and_then(|t| t.format().ok())
        .map(|s| s.lines().rev().take(3).collect::<Vec<_>>().join(" | "))
        .unwrap_or_default();
    if tb.is_empty() {
        err.to_string()
    } else {
        format!("{err} ({tb})")
    }
}
