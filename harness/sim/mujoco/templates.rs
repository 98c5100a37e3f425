//! The process's cache of compiled scene templates (template_cache.rs), as the worker's kept
//! models use it (envs/mujoco_models.py): its folder, the software stack it is keyed by, and the
//! Python object through which a kept-model miss finds, stores or refuses a template.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::OnceLock;

use numpy::PyReadonlyArray1;
use pyo3::prelude::*;
use thiserror::Error;
use xxhash_rust::xxh3::Xxh3;

use super::template_cache::{Stack, TemplateCache};
use crate::sim::python::describe;

/// The environment variable that sets the cache's folder, or `off`.
pub const CACHE_VAR: &str = "FLOWBENCH_SCENE_CACHE";

#[derive(Debug, Error)]
enum StackError {
    #[error("python: {0}")]
    Python(String),
    #[error("reading {}: {source}", path.display())]
    Read { path: PathBuf, source: std::io::Error },
    #[error(transparent)]
    Robot(#[from] crate::sim::SimError),
}

/// The templates of one folder, as Python sees them.
#[pyclass(frozen, name = "TemplateCache")]
pub struct PyTemplateCache(TemplateCache);

/// Whether a failed write has been reported: a cache folder that cannot be written fails every
/// time, and one line says so.
static WRITE_FAILED: AtomicBool = AtomicBool::new(false);

#[pymethods]
impl PyTemplateCache {
    /// The checked model file of `scene`'s template, or None: there is none, or the one there
    /// was refused (said on stderr), and the caller compiles the scene and stores it again.
    fn find(&self, scene: &str) -> Option<String> {
        match self.0.find(scene) {
            Ok(found) => found.map(|p| p.to_string_lossy().into_owned()),
            Err(e) => {
                eprintln!("warning: scene template refused, compiling the scene afresh: {e}");
                None
            }
        }
    }

    /// Stores a freshly compiled template (MuJoCo's binary model). A cache that cannot be
    /// written costs its speed only.
    fn store(&self, scene: &str, mjb: PyReadonlyArray1<'_, u8>) -> PyResult<()> {
        if let Err(e) = self.0.store(scene, mjb.as_slice()?) {
            if !WRITE_FAILED.swap(true, Ordering::Relaxed) {
                eprintln!("warning: scene templates are not cached ({e}); later failures are not reported");
            }
        }
        Ok(())
    }

    /// Reports a checked template that MuJoCo could not load, or that is not the scene's.
    fn reject(&self, scene: &str, reason: &str) {
        eprintln!("warning: scene template refused, compiling the scene afresh: {reason}: {}", self.0.entry(scene).0.display());
    }
}

/// The name of the entry `cache` (this module's Python object) keeps `scene` under.
pub(super) fn entry_name(cache: &Bound<'_, PyAny>, scene: &str) -> PyResult<String> {
    Ok(cache.cast::<PyTemplateCache>()?.get().0.entry_name(scene))
}

/// The cache's folder from `FLOWBENCH_SCENE_CACHE` (`off`: no cache), else the user's cache
/// folder (`XDG_CACHE_HOME`, else `~/.cache`): `flowbench/scene-templates` there.
pub(super) fn cache_dir_from(setting: Option<OsString>, xdg_cache: Option<OsString>, home: Option<OsString>) -> Option<PathBuf> {
    match setting {
        Some(v) if v == "off" => None,
        Some(v) if !v.is_empty() => Some(PathBuf::from(v)),
        _ => {
            let xdg = xdg_cache.map(PathBuf::from).filter(|p| p.is_absolute());
            let user = xdg.or_else(|| home.filter(|h| !h.is_empty()).map(|h| PathBuf::from(h).join(".cache")))?;
            Some(user.join("flowbench").join("scene-templates"))
        }
    }
}

/// The cache's folder for this process, if it has one.
pub fn cache_dir() -> Option<PathBuf> {
    cache_dir_from(std::env::var_os(CACHE_VAR), std::env::var_os("XDG_CACHE_HOME"), std::env::var_os("HOME"))
}

/// The files an MJCF names in its `file` attributes (the robot's meshes), in its order.
fn referenced_files(mjcf: &str) -> Vec<&str> {
    mjcf.split(" file=\"").skip(1).filter_map(|rest| rest.split('"').next()).collect()
}

fn digest_files<'a>(paths: impl IntoIterator<Item = &'a Path>) -> Result<String, StackError> {
    let mut h = Xxh3::new();
    for path in paths {
        let bytes = std::fs::read(path).map_err(|source| StackError::Read { path: path.to_path_buf(), source })?;
        h.update(&(bytes.len() as u64).to_le_bytes());
        h.update(&bytes);
    }
    Ok(format!("{:016x}", h.digest()))
}

/// This process's stack: the versions, the robot as the scenes compose it, and the Python
/// modules that compose a scene and edit a template, as they were loaded.
fn stack(py: Python<'_>) -> Result<Stack, StackError> {
    // The robot first: composing it imports robosuite, whose version is read next.
    let robot = super::robot_mjcf()?;
    let attr = |module: &str, name: &str| -> Result<String, StackError> {
        let read = || -> PyResult<String> { py.import(module)?.getattr(name)?.extract() };
        read().map_err(|e| StackError::Python(describe(py, &e)))
    };
    let code = [attr("envs.mujoco_scene", "__file__")?, attr("envs.mujoco_models", "__file__")?];
    Ok(Stack {
        mujoco: attr("mujoco", "__version__")?,
        robosuite: attr("robosuite", "__version__")?,
        robot_mjcf: format!("{:016x}", xxhash_rust::xxh3::xxh3_64(robot.as_bytes())),
        robot_assets: digest_files(referenced_files(robot).into_iter().map(Path::new))?,
        compose_code: digest_files(code.iter().map(Path::new))?,
    })
}

/// A cache in `dir` keyed by this process's stack, as the Python object the kept models take.
pub fn template_cache_at<'py>(py: Python<'py>, dir: &Path) -> PyResult<Bound<'py, PyAny>> {
    let stack = stack(py).map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    Ok(Bound::new(py, PyTemplateCache(TemplateCache::new(dir.to_path_buf(), stack)))?.into_any())
}

/// The process's cache (`cache_dir`), made at its first scene; None when there is none or the
/// stack cannot be read (said once on stderr: scenes are then compiled, as without a cache).
pub(super) fn process_cache(py: Python<'_>) -> Option<Bound<'_, PyAny>> {
    static CACHE: OnceLock<Option<Py<PyAny>>> = OnceLock::new();
    let cache = CACHE.get_or_init(|| {
        let dir = cache_dir()?;
        match template_cache_at(py, &dir) {
            Ok(cache) => Some(cache.unbind()),
            Err(e) => {
                eprintln!("warning: no scene template cache in {} ({e}); scenes are compiled", dir.display());
                None
            }
        }
    });
    cache.as_ref().map(|c| c.bind(py).clone())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_folder_is_the_setting_else_the_users_cache() {
        let os = |s: &str| Some(OsString::from(s));
        assert_eq!(cache_dir_from(os("off"), os("/x"), os("/home/u")), None);
        assert_eq!(cache_dir_from(os("/tmp/c"), os("/x"), os("/home/u")), Some(PathBuf::from("/tmp/c")));
        assert_eq!(cache_dir_from(None, os("/x"), os("/home/u")), Some(PathBuf::from("/x/flowbench/scene-templates")));
        // An empty or relative XDG_CACHE_HOME is ignored, as the XDG specification says.
        assert_eq!(cache_dir_from(os(""), os("rel"), os("/home/u")), Some(PathBuf::from("/home/u/.cache/flowbench/scene-templates")));
        assert_eq!(cache_dir_from(None, None, None), None);
    }

    #[test]
    fn the_robots_files_are_read_from_its_mjcf() {
        let mjcf = r#"<mujoco><compiler meshdir="meshes/"/><asset><mesh name="a" file="/m/a.stl" />
            <texture name="t" fileright="/m/r.png"/><mesh name="b" file="/m/b.stl"/></asset></mujoco>"#;
        assert_eq!(referenced_files(mjcf), ["/m/a.stl", "/m/b.stl"]);
    }

    #[test]
    fn the_assets_digest_follows_their_contents() {
        let dir = std::env::temp_dir().join(format!("flowbench-template-assets-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (a, b) = (dir.join("a.stl"), dir.join("b.stl"));
        std::fs::write(&a, b"ab").unwrap();
        std::fs::write(&b, b"c").unwrap();
        let first = digest_files([a.as_path(), b.as_path()]).unwrap();
        assert_eq!(first, digest_files([a.as_path(), b.as_path()]).unwrap());
        std::fs::write(&a, b"a").unwrap();
        std::fs::write(&b, b"bc").unwrap();
        assert_ne!(first, digest_files([a.as_path(), b.as_path()]).unwrap(), "the same bytes split otherwise");
        std::fs::remove_file(&b).unwrap();
        let err = digest_files([a.as_path(), b.as_path()]).unwrap_err().to_string();
        assert!(err.starts_with("reading ") && err.contains("b.stl"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
