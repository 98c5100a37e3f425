//! `flowbench doctor`'s checks of an install: the project files at the project root, the venv,
//! and in the embedded interpreter the engines (MuJoCo and SAPIEN import and step), Mesa's GL (a
//! rendered frame that is not blank) and Pinocchio. The engine checks are `envs/doctor.py`, so
//! they import exactly what the harness imports.

use pyo3::prelude::*;

use super::python::{describe, init, project_root, venv_dir};

/// One check's outcome: its name, whether it passed, and a line of detail (versions, or why not).
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    pub name: &'static str,
    pub ok: bool,
    pub detail: String,
}

/// The project files a command reads from the project root.
const PROJECT_FILES: [&str; 5] = ["flowbench.yaml", "tasks.yaml", "envs/doctor.py", "policies/flowbench_plugin.py", "policies/serve.py"];

/// The checks of `envs/doctor.py`, in order: (name, function).
const ENGINE_CHECKS: [(&str, &str); 5] = [
    ("numpy", "numpy_check"),
    ("mujoco", "mujoco_check"),
    ("gl", "egl_check"),
    ("sapien", "sapien_check"),
    ("pinocchio", "pinocchio_check"),
];

/// Every check, in order; those that need the interpreter fail as skipped when it cannot start.
pub fn checks() -> Vec<Check> {
    let mut out = vec![project_check()];
    let venv = match init() {
        Ok(()) => Check { name: "venv", ok: true, detail: format!("{} (Python {})", venv_dir().display(), python_version()) },
        Err(e) => Check { name: "venv", ok: false, detail: e.to_string() },
    };
    let started = venv.ok;
    out.push(venv);
    for (name, function) in ENGINE_CHECKS {
        out.push(match started {
            true => engine_check(name, function),
            false => Check { name, ok: false, detail: "not checked: the embedded Python has no venv".into() },
        });
    }
    out
}

fn project_check() -> Check {
    let root = project_root();
    let missing: Vec<&str> = PROJECT_FILES.into_iter().filter(|f| !root.join(f).is_file()).collect();
    match missing.is_empty() {
        true => Check { name: "project", ok: true, detail: root.display().to_string() },
        false => Check {
            name: "project",
            ok: false,
            detail: format!("{} lacks {}; set FLOWBENCH_ROOT to the checkout the binary belongs to", root.display(), missing.join(", ")),
        },
    }
}

fn python_version() -> String {
    Python::attach(|_| Python::version_str().split_whitespace().next().unwrap_or("?").to_string())
}

fn engine_check(name: &'static str, function: &str) -> Check {
    Python::attach(|py| {
        let outcome = py.import("envs.doctor").and_then(|m| m.getattr(function)?.call0()?.extract::<String>());
        match outcome {
            Ok(detail) => Check { name, ok: true, detail },
            Err(e) => Check { name, ok: false, detail: describe(py, &e) },
        }
    })
}
