//! `flowbench doctor`'s check of a sealed plugin's Python (`--sealed-python`, else flowbench's
//! venv's): it starts, has numpy, and loads an example plugin through `policies/sealed.py`, as a
//! run's worker loads a plugin. The interface itself (`policies/`) is flowbench's; numpy is all
//! the environment must bring.

use std::collections::BTreeMap;
use std::process::Command;

use super::sealed::{Interpreter, SealedModel, SealedOptions};
use crate::sim::doctor::Check;
use crate::spec::words::one_line;

/// The plugin the check loads, relative to the project root, and its class.
const PROBE_PLUGIN: (&str, &str) = ("policies/examples/toward_camera.py", "TowardCamera");

/// What the interpreter says of itself: its version and numpy's, or that it has no numpy.
const VERSIONS: &str = "import sys\n\
try:\n    import numpy\nexcept ImportError as e:\n    sys.exit(f'Python {sys.version.split()[0]} has no numpy ({e}): pip install numpy there')\n\
print(f'Python {sys.version.split()[0]}, numpy {numpy.__version__}')";

/// The check, named `sealed`.
pub fn sealed_check(python: &Interpreter) -> Check {
    let (ok, detail) = match probe(python) {
        Ok(versions) => (true, format!("{python}: {versions}; it loads {}", PROBE_PLUGIN.0)),
        Err(why) => (false, why),
    };
    Check { name: "sealed", ok, detail }
}

/// The versions, once the interpreter has loaded the probe plugin sealed; else why not, in a line
/// that names the interpreter.
fn probe(python: &Interpreter) -> Result<String, String> {
    let out = Command::new(&python.path).args(["-c", VERSIONS]).output().map_err(|e| format!("{python}: cannot start it ({e})"))?;
    if !out.status.success() {
        let said = String::from_utf8_lossy(&out.stderr);
        let last = said.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("no output");
        return Err(format!("{python}: {}", one_line(last)));
    }
    let versions = String::from_utf8_lossy(&out.stdout).trim().to_string();
    let root = crate::sim::python::project_root();
    let target = root.join(PROBE_PLUGIN.0).to_string_lossy().into_owned();
    let opts = SealedOptions { python: python.clone(), timeout_s: 30.0, load_timeout_s: 60.0, memory_mb: 8192 };
    SealedModel::load(&target, PROBE_PLUGIN.1, &BTreeMap::new(), "probe".into(), opts).map_err(|e| e.to_string())?;
    Ok(versions)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn the_venvs_python_passes_and_one_without_numpy_or_at_all_fails_named() {
        let venv = Interpreter::of(None);
        let check = sealed_check(&venv);
        assert!(check.ok && check.detail.contains("(flowbench's venv): Python 3.") && check.detail.contains(", numpy "), "{check:?}");
        // A venv of nothing but the standard library (no pip, no system packages): no numpy.
        let bare = std::env::temp_dir().join(format!("flowbench-bare-venv-{}", std::process::id()));
        let made = Command::new(&venv.path).args(["-m", "venv", "--without-pip"]).arg(&bare).status().unwrap();
        assert!(made.success());
        let python = bare.join("bin/python");
        let check = sealed_check(&Interpreter::of(Some(&python)));
        // A run there is told the same in its one line (policies/sealed.py imports numpy late).
        let opts = SealedOptions { python: Interpreter::of(Some(&python)), timeout_s: 30.0, load_timeout_s: 60.0, memory_mb: 8192 };
        let load = SealedModel::load(PROBE_PLUGIN.0, PROBE_PLUGIN.1, &BTreeMap::new(), "probe".into(), opts).err().unwrap().to_string();
        std::fs::remove_dir_all(&bare).unwrap();
        assert!(load.contains(&format!("in {}: ", python.display())) && load.contains("it needs numpy in the plugin's Python"), "{load}");
        let expect = format!("{}: Python 3.", python.display());
        assert!(!check.ok && check.detail.starts_with(&expect) && check.detail.contains("has no numpy"), "{check:?}");
        let check = sealed_check(&Interpreter::of(Some(Path::new("/nonexistent/python"))));
        assert!(!check.ok && check.detail.starts_with("/nonexistent/python: cannot start it"), "{check:?}");
    }
}
