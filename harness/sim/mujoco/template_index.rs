//! The pre-pass's index (`prepass.rs`): which template entry each scene the driver has seen
//! resolved to, so that a run whose scenes all have their templates starts no Python at all.
//!
//! The driver imports no Python, so it can neither compile a scene's objects (whose structure
//! keys a template) nor read the stack the entries are keyed by (`Stack`: the MuJoCo and
//! robosuite the venv holds, the robot they compose). The index is keyed instead by what Rust can
//! read: each scene by the xxh3 of its fragment, and the whole index by a stamp of the stack's
//! sources (`stack_stamp`). It is only a hint: a worker checks every template it loads in full,
//! and compiles the scene itself when one is missing or refused.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use xxhash_rust::xxh3::{xxh3_128, Xxh3};

use super::template_cache::{entry_looks_whole, write_whole};
use crate::sim::python::{project_root, site_packages, venv_dir};

/// The index's file in the cache folder (not an entry's name: those are 32 hex digits).
pub const INDEX_FILE: &str = "prepass-index.json";
/// The index's format; another one is an empty index.
const FORMAT: u32 = 1;
/// Beyond this many scenes, an index keeps only the scenes of the run that writes it: runs of
/// other seeds add scenes that a later run may never ask for again.
const MAX_SCENES: usize = 20_000;

/// What the index knows of one folder, for one stack stamp.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TemplateIndex {
    format: u32,
    stamp: String,
    /// Scene key (`scene_key`) → its template entry's name, or None: a scene whose model is
    /// not kept, which has no template (a worker compiles it whatever the cache holds).
    scenes: BTreeMap<String, Option<String>>,
}

/// A scene's key in the index: its fragment, and whether the edit covers it (whose template
/// is keyed otherwise, envs/mujoco_models.py).
pub fn scene_key(fragment: &str, editable: bool) -> String {
    let mut h = Xxh3::new();
    h.update(if editable { b"editable\n" } else { b"whole\n" });
    h.update(fragment.as_bytes());
    format!("{:032x}", h.digest128())
}

impl TemplateIndex {
    /// The index in `dir` if it was written for `stamp`; else (none, unreadable, another
    /// format or stamp) an empty one, which the run's pre-pass fills and writes anew.
    pub fn load(dir: &Path, stamp: &str) -> Self {
        let read = fs::read_to_string(dir.join(INDEX_FILE)).ok().and_then(|t| serde_json::from_str::<Self>(&t).ok());
        match read {
            Some(index) if index.format == FORMAT && index.stamp == stamp => index,
            _ => Self { format: FORMAT, stamp: stamp.to_string(), scenes: BTreeMap::new() },
        }
    }

    /// Whether `key`'s scene needs nothing of the pre-pass: its template entry, as recorded,
    /// looks whole in `dir`, or it has none to make.
    pub fn ready(&self, dir: &Path, key: &str) -> bool {
        match self.scenes.get(key) {
            Some(Some(entry)) => entry_looks_whole(dir, entry),
            Some(None) => true,
            None => false,
        }
    }

    pub fn record(&mut self, key: String, entry: Option<String>) {
        self.scenes.insert(key, entry);
    }

    /// Writes the index into `dir`; over `MAX_SCENES`, only the scenes in `keep` stay.
    pub fn save(&mut self, dir: &Path, keep: &[String]) -> Result<(), super::template_cache::TemplateError> {
        if self.scenes.len() > MAX_SCENES {
            self.scenes.retain(|k, _| keep.contains(k));
        }
        let text = serde_json::to_string(self).expect("the index serialises");
        write_whole(&dir.join(INDEX_FILE), text.as_bytes())
    }
}

/// A stamp of what decides the cache's stack, read without Python: the venv's site-packages,
/// the MuJoCo and robosuite installed there (their `.dist-info` folders' names, and the size and
/// time of each's RECORD, which a reinstall rewrites), and the bytes of the code that composes a
/// scene and edits a template. A change the stamp misses (a robot file edited in place) costs
/// only memory: the workers then miss the templates the index names and compile the scenes.
pub fn stack_stamp() -> String {
    let mut h = Xxh3::new();
    let site = site_packages(&venv_dir()).unwrap_or_default();
    h.update(site.to_string_lossy().as_bytes());
    let mut installed: Vec<PathBuf> = fs::read_dir(&site)
        .map(|d| d.flatten().map(|e| e.path()).filter(|p| is_dist_info(p, "mujoco") || is_dist_info(p, "robosuite")).collect())
        .unwrap_or_default();
    installed.sort();
    for dist in installed {
        h.update(dist.to_string_lossy().as_bytes());
        if let Ok(m) = fs::metadata(dist.join("RECORD")) {
            h.update(&m.len().to_le_bytes());
            let t = m.modified().ok().and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok()).unwrap_or_default();
            h.update(&t.as_nanos().to_le_bytes());
        }
    }
    for code in ["envs/mujoco_scene.py", "envs/mujoco_models.py"] {
        let bytes = fs::read(project_root().join(code)).unwrap_or_default();
        h.update(&(bytes.len() as u64).to_le_bytes());
        h.update(&bytes);
    }
    format!("{:032x}", xxh3_128(&h.digest128().to_le_bytes()))
}

/// `mujoco-3.3.0.dist-info` for `mujoco`, and not `mujoco_mjx-…`.
fn is_dist_info(path: &Path, package: &str) -> bool {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    name.ends_with(".dist-info") && name.strip_prefix(package).is_some_and(|rest| rest.starts_with('-'))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::mujoco::template_cache::{Stack, TemplateCache};

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("flowbench-template-index-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn cache(dir: &Path) -> TemplateCache {
        let s = |v: &str| v.to_string();
        TemplateCache::new(
            dir.to_path_buf(),
            Stack { mujoco: s("3.9"), robosuite: s("1.5"), robot_mjcf: s("a"), robot_assets: s("b"), compose_code: s("c") },
        )
    }

    /// An index in `dir` that maps scene "a" to the stored template of structure "s1", and the
    /// cloth's scene "b" to none.
    fn written(dir: &Path, stamp: &str) -> (String, String) {
        let c = cache(dir);
        c.store("s1", b"model one").unwrap();
        let (a, b) = (scene_key("<a/>", true), scene_key("<b/>", false));
        let mut index = TemplateIndex::load(dir, stamp);
        index.record(a.clone(), Some(c.entry_name("s1")));
        index.record(b.clone(), None);
        index.save(dir, &[]).unwrap();
        (a, b)
    }

    #[test]
    fn a_recorded_scene_whose_entry_is_there_is_ready() {
        let dir = scratch("hit");
        let (a, b) = written(&dir, "stack 1");
        let index = TemplateIndex::load(&dir, "stack 1");
        assert!(index.ready(&dir, &a), "its template is there");
        assert!(index.ready(&dir, &b), "a scene without a template has nothing to make");
        assert!(!index.ready(&dir, &scene_key("<c/>", true)), "a scene never seen");
        assert!(!index.ready(&dir, &scene_key("<a/>", false)), "the same fragment as a whole scene is another scene");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_scene_whose_entry_is_gone_or_cut_short_is_made_again() {
        let dir = scratch("gone");
        let (a, _) = written(&dir, "stack 1");
        let (model, check) = cache(&dir).entry("s1");
        fs::write(&model, b"model").unwrap();
        assert!(!TemplateIndex::load(&dir, "stack 1").ready(&dir, &a), "cut short");
        fs::remove_file(&model).unwrap();
        assert!(!TemplateIndex::load(&dir, "stack 1").ready(&dir, &a), "evicted");
        cache(&dir).store("s1", b"model one").unwrap();
        fs::remove_file(&check).unwrap();
        assert!(!TemplateIndex::load(&dir, "stack 1").ready(&dir, &a), "its check gone");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_corrupt_index_is_ignored_and_written_anew() {
        let dir = scratch("corrupt");
        let (a, _) = written(&dir, "stack 1");
        fs::write(dir.join(INDEX_FILE), "{\"format\": 1, \"stamp\": \"stack 1\", \"scenes\": {").unwrap();
        let mut index = TemplateIndex::load(&dir, "stack 1");
        assert!(!index.ready(&dir, &a), "an unreadable index knows nothing");
        index.record(a.clone(), Some(cache(&dir).entry_name("s1")));
        index.save(&dir, &[]).unwrap();
        assert!(TemplateIndex::load(&dir, "stack 1").ready(&dir, &a), "rebuilt");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn another_stack_misses_every_scene() {
        let dir = scratch("stack");
        let (a, b) = written(&dir, "stack 1");
        let other = TemplateIndex::load(&dir, "stack 2");
        assert!(!other.ready(&dir, &a) && !other.ready(&dir, &b));
        assert!(TemplateIndex::load(&dir, "stack 1").ready(&dir, &a), "the file is still the first stack's until rewritten");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_index_over_its_size_keeps_the_run_s_scenes() {
        let dir = scratch("size");
        let mut index = TemplateIndex::load(&dir, "s");
        for i in 0..=MAX_SCENES {
            index.record(format!("{i}"), None);
        }
        index.save(&dir, &["7".to_string()]).unwrap();
        let back = TemplateIndex::load(&dir, "s");
        assert!(back.ready(&dir, "7") && !back.ready(&dir, "8"));
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_stamp_is_stable_and_names_only_the_packages_own_dist_info() {
        assert_eq!(stack_stamp(), stack_stamp());
        assert!(is_dist_info(Path::new("/sp/mujoco-3.3.0.dist-info"), "mujoco"));
        assert!(!is_dist_info(Path::new("/sp/mujoco_mjx-3.3.0.dist-info"), "mujoco"));
        assert!(!is_dist_info(Path::new("/sp/mujoco"), "mujoco"));
    }
}
