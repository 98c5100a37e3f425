//! Compiled scene templates on disk: MuJoCo's binary model (`.mjb`) of a scene, under a key its
//! caller gives (envs/mujoco_models.py: a scene structure's, or one whole scene's), shared by
//! every worker and process that composes the same scenes on the same software stack.
//!
//! An entry is two files named after the digest of its key: `<name>.mjb`, MuJoCo's own format,
//! which MuJoCo loads from its path, and `<name>.json`, its check: the key it was written under,
//! the model file's length and its xxh3 digest. An entry is used only when its check holds this
//! key and the model file has that length and digest; anything else (no check, another key, a
//! truncated or altered model file) is a miss, and the caller compiles the scene and writes the
//! entry again. Each file is written under a name of its writer's own and renamed into place, so
//! a reader sees a whole file or none, whichever process wrote it.

use std::fs::{self, File};
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, SystemTime};

use serde::{Deserialize, Serialize};
use thiserror::Error;
use xxhash_rust::xxh3::{xxh3_128, Xxh3};

/// The entries' format; a new one makes every older entry a miss.
const FORMAT: u32 = 1;
/// The most the model files of one cache folder may hold: about 80 of the 38 MB scenes, the
/// benchmark's (its 16 structures and 10 cloth trials) three times over. Beyond it, the least
/// recently used entries go.
pub const CAPACITY_BYTES: u64 = 3 << 30;
/// A writer's temporary file older than this was left by a process that died writing it.
const STALE_TEMPORARY: Duration = Duration::from_secs(3600);

/// Everything but the scene's key that decides its compiled model: the engine, the robot
/// and the code that composes a scene and edits a template. One per process.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stack {
    pub mujoco: String,
    pub robosuite: String,
    /// xxh3 of the robot's MJCF: robosuite's Panda and gripper in its world (compiler settings,
    /// options, defaults), with its mesh files' paths, which the compiled model records.
    pub robot_mjcf: String,
    /// xxh3 of the files that MJCF references (the meshes), in the order it names them.
    pub robot_assets: String,
    /// xxh3 of the Python that composes a scene and edits a template (`envs/`).
    pub compose_code: String,
}

/// An entry's check file.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Check {
    format: u32,
    stack: Stack,
    scene: String,
    bytes: u64,
    xxh3: String,
}

#[derive(Debug, Error)]
pub enum TemplateError {
    #[error("reading {}: {source}", path.display())]
    Read { path: PathBuf, source: io::Error },
    #[error("not a template's check file ({source}): {}", path.display())]
    BadCheck { path: PathBuf, source: serde_json::Error },
    #[error("the template was written for another {field}: {}", path.display())]
    OtherKey { field: &'static str, path: PathBuf },
    #[error("the template has {found} bytes where its check says {expected}: {}", path.display())]
    Length { expected: u64, found: u64, path: PathBuf },
    #[error("the template's digest is not its check's: {}", path.display())]
    Digest { path: PathBuf },
    #[error("writing {}: {source}", path.display())]
    Write { path: PathBuf, source: io::Error },
}

/// One cache folder, seen from one software stack.
#[derive(Debug, Clone)]
pub struct TemplateCache {
    dir: PathBuf,
    stack: Stack,
}

impl TemplateCache {
    pub fn new(dir: PathBuf, stack: Stack) -> Self {
        Self { dir, stack }
    }

    /// The entry's model file and check file.
    pub fn entry(&self, scene: &str) -> (PathBuf, PathBuf) {
        let key = serde_json::to_vec(&(FORMAT, &self.stack, scene)).expect("strings serialise");
        let name = format!("{:032x}", xxh3_128(&key));
        (self.dir.join(format!("{name}.mjb")), self.dir.join(format!("{name}.json")))
    }

    /// The model file of `scene`'s entry, checked against its check file; `Ok(None)` when
    /// there is no entry, an error when the entry there is not this key's whole model.
    pub fn find(&self, scene: &str) -> Result<Option<PathBuf>, TemplateError> {
        let (model, check_path) = self.entry(scene);
        let text = match fs::read_to_string(&check_path) {
            Ok(text) => text,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
            Err(source) => return Err(TemplateError::Read { path: check_path, source }),
        };
        let check: Check = serde_json::from_str(&text).map_err(|source| TemplateError::BadCheck { path: check_path.clone(), source })?;
        if let Some(field) = self.key_difference(&check, scene) {
            return Err(TemplateError::OtherKey { field, path: check_path });
        }
        let (bytes, digest) = digest_of(&model).map_err(|source| TemplateError::Read { path: model.clone(), source })?;
        if bytes != check.bytes {
            return Err(TemplateError::Length { expected: check.bytes, found: bytes, path: model });
        }
        if digest != check.xxh3 {
            return Err(TemplateError::Digest { path: model });
        }
        // The entry's last use, which eviction goes by; a cache that cannot be touched still serves.
        let _ = File::options().append(true).open(&model).and_then(|f| f.set_modified(SystemTime::now()));
        Ok(Some(model))
    }

    /// The name of `scene`'s entry (its files' stem), as the pre-pass's index records it.
    pub fn entry_name(&self, scene: &str) -> String {
        let (model, _) = self.entry(scene);
        model.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
    }

    /// Which part of the key an entry's check has otherwise than this one.
    fn key_difference(&self, check: &Check, scene: &str) -> Option<&'static str> {
        let (s, t) = (&check.stack, &self.stack);
        [
            ("format", check.format == FORMAT),
            ("scene", check.scene == scene),
            ("MuJoCo", s.mujoco == t.mujoco),
            ("robosuite", s.robosuite == t.robosuite),
            ("robot MJCF", s.robot_mjcf == t.robot_mjcf),
            ("set of robot meshes", s.robot_assets == t.robot_assets),
            ("scene-composing code", s.compose_code == t.compose_code),
        ]
        .into_iter()
        .find_map(|(field, same)| (!same).then_some(field))
    }

    /// Writes `scene`'s entry (the model file, then its check), then makes room.
    pub fn store(&self, scene: &str, mjb: &[u8]) -> Result<(), TemplateError> {
        fs::create_dir_all(&self.dir).map_err(|source| TemplateError::Write { path: self.dir.clone(), source })?;
        let (model, check_path) = self.entry(scene);
        let check = Check {
            format: FORMAT,
            stack: self.stack.clone(),
            scene: scene.to_string(),
            bytes: mjb.len() as u64,
            xxh3: format!("{:016x}", xxhash_rust::xxh3::xxh3_64(mjb)),
        };
        write_whole(&model, mjb)?;
        write_whole(&check_path, serde_json::to_string_pretty(&check).expect("the check serialises").as_bytes())?;
        self.evict(CAPACITY_BYTES, &model).map_err(|source| TemplateError::Write { path: self.dir.clone(), source })
    }

    /// Removes the least recently used entries until the model files hold at most `capacity`
    /// bytes (never `keep`, just written), and temporary files their writers left.
    fn evict(&self, capacity: u64, keep: &Path) -> io::Result<()> {
        let now = SystemTime::now();
        let mut models = Vec::new();
        for e in fs::read_dir(&self.dir)?.flatten() {
            // Another process may have removed the file since the listing.
            let Ok(meta) = e.metadata() else { continue };
            let Ok(modified) = meta.modified() else { continue };
            let path = e.path();
            let name = e.file_name().to_string_lossy().into_owned();
            if name.ends_with(".tmp") && now.duration_since(modified).unwrap_or_default() > STALE_TEMPORARY {
                let _ = fs::remove_file(&path);
            } else if name.ends_with(".mjb") && path != keep {
                models.push((modified, meta.len(), path));
            }
        }
        let mut total: u64 = models.iter().map(|m| m.1).sum::<u64>() + fs::metadata(keep).map(|m| m.len()).unwrap_or(0);
        models.sort();
        for (_, len, path) in models {
            if total <= capacity {
                break;
            }
            let _ = fs::remove_file(path.with_extension("json"));
            let _ = fs::remove_file(&path);
            total -= len;
        }
        Ok(())
    }
}

/// Whether the entry `name` in `dir` looks whole: its check is there and its model file has the
/// length the check says. Cheaper than `find` (no digest, no stack), for the driver, which cannot
/// know the stack: a worker still checks the entry in full when it loads it.
pub fn entry_looks_whole(dir: &Path, name: &str) -> bool {
    #[derive(Deserialize)]
    struct Length {
        bytes: u64,
    }
    let model = dir.join(format!("{name}.mjb"));
    let check = fs::read_to_string(dir.join(format!("{name}.json"))).ok().and_then(|t| serde_json::from_str::<Length>(&t).ok());
    check.is_some_and(|c| fs::metadata(&model).is_ok_and(|m| m.len() == c.bytes))
}

/// A file's length and xxh3, read in pieces (a whole model read at once would add its size to
/// the worker's peak).
fn digest_of(path: &Path) -> io::Result<(u64, String)> {
    let mut f = File::open(path)?;
    let mut h = Xxh3::new();
    let mut buf = vec![0u8; 1 << 20];
    let mut bytes = 0u64;
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            return Ok((bytes, format!("{:016x}", h.digest())));
        }
        h.update(&buf[..n]);
        bytes += n as u64;
    }
}

/// Writes `path` through a temporary file of this writer's own (two processes may write the same
/// entry at once), renamed into place. Not synced: an entry a crash tore fails its check.
pub(super) fn write_whole(path: &Path, bytes: &[u8]) -> Result<(), TemplateError> {
    static WRITES: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.{}.{}.tmp", std::process::id(), WRITES.fetch_add(1, Ordering::Relaxed)));
    let done = File::create(&tmp).and_then(|mut f| f.write_all(bytes)).and_then(|_| fs::rename(&tmp, path));
    if done.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    done.map_err(|source| TemplateError::Write { path: path.to_path_buf(), source })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stack() -> Stack {
        Stack {
            mujoco: "3.9.0".into(),
            robosuite: "1.5.2".into(),
            robot_mjcf: "aa".into(),
            robot_assets: "bb".into(),
            compose_code: "cc".into(),
        }
    }

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("flowbench-template-cache-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn every_part_of_the_key_names_another_entry() {
        let dir = PathBuf::from("/cache");
        let base = TemplateCache::new(dir.clone(), stack());
        let name = |c: &TemplateCache, s: &str| c.entry(s).0;
        assert_eq!(name(&base, "s1"), name(&TemplateCache::new(dir.clone(), stack()), "s1"), "the same key, the same entry");
        assert_ne!(name(&base, "s1"), name(&base, "s2"));
        let edits: [fn(&mut Stack); 5] = [
            |s| s.mujoco = "3.8.0".into(),
            |s| s.robosuite = "1.5.1".into(),
            |s| s.robot_mjcf = "ab".into(),
            |s| s.robot_assets = "bc".into(),
            |s| s.compose_code = "cd".into(),
        ];
        for (i, edit) in edits.iter().enumerate() {
            let mut other = stack();
            edit(&mut other);
            assert_ne!(name(&base, "s1"), name(&TemplateCache::new(dir.clone(), other), "s1"), "part {i} of the stack");
        }
        let (model, check) = base.entry("s1");
        assert_eq!((model.extension().unwrap(), check.extension().unwrap()), ("mjb".as_ref(), "json".as_ref()));
        assert_eq!(model.with_extension("json"), check);
    }

    #[test]
    fn an_entry_reads_back_and_a_missing_one_is_a_miss() {
        let cache = TemplateCache::new(scratch("roundtrip"), stack());
        assert!(cache.find("s1").unwrap().is_none());
        cache.store("s1", b"model one").unwrap();
        let path = cache.find("s1").unwrap().unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"model one");
        assert!(cache.find("s2").unwrap().is_none());
        // No writer's temporary file is left.
        assert_eq!(fs::read_dir(&cache.dir).unwrap().count(), 2);
        fs::remove_dir_all(&cache.dir).unwrap();
    }

    #[test]
    fn a_truncated_altered_or_foreign_entry_is_refused() {
        let cache = TemplateCache::new(scratch("refused"), stack());
        cache.store("s1", b"model one").unwrap();
        cache.store("s2", b"model two").unwrap();
        let (model, check) = cache.entry("s1");
        fs::write(&model, b"model").unwrap();
        assert!(matches!(cache.find("s1"), Err(TemplateError::Length { expected: 9, found: 5, .. })), "{:?}", cache.find("s1"));
        fs::write(&model, b"model 1ne").unwrap();
        assert!(matches!(cache.find("s1"), Err(TemplateError::Digest { .. })));
        // Another scene's entry copied over this one's.
        let (other_model, other_check) = cache.entry("s2");
        fs::copy(&other_model, &model).unwrap();
        fs::copy(&other_check, &check).unwrap();
        let err = cache.find("s1").unwrap_err();
        assert!(matches!(err, TemplateError::OtherKey { field: "scene", .. }), "{err}");
        // Another MuJoCo's entry under this name.
        let text = fs::read_to_string(&check).unwrap().replace("\"3.9.0\"", "\"3.8.0\"").replace("\"s2\"", "\"s1\"");
        fs::write(&check, text).unwrap();
        assert!(matches!(cache.find("s1"), Err(TemplateError::OtherKey { field: "MuJoCo", .. })));
        fs::write(&check, "{\"format\": 1").unwrap();
        let err = cache.find("s1").unwrap_err();
        assert!(matches!(err, TemplateError::BadCheck { .. }) && err.to_string().ends_with(&check.display().to_string()), "{err}");
        fs::remove_file(&model).unwrap();
        cache.store("s1", b"model one").unwrap();
        assert_eq!(fs::read(cache.find("s1").unwrap().unwrap()).unwrap(), b"model one", "a refused entry is written again");
        fs::remove_dir_all(&cache.dir).unwrap();
    }

    #[test]
    fn writers_at_once_leave_whole_files_for_a_reader() {
        let cache = TemplateCache::new(scratch("writers"), stack());
        let payloads = [vec![b'a'; 3 << 20], vec![b'b'; 2 << 20]];
        let (model, _) = cache.entry("s1");
        std::thread::scope(|scope| {
            for p in &payloads {
                let cache = &cache;
                scope.spawn(move || (0..20).for_each(|_| cache.store("s1", p).unwrap()));
            }
            // As MuJoCo reads it: the model file at its path, whenever there is one, is a whole one.
            for _ in 0..400 {
                if let Ok(bytes) = fs::read(&model) {
                    assert!(payloads.contains(&bytes), "a torn model file of {} bytes", bytes.len());
                }
            }
        });
        assert!(cache.find("s1").unwrap().is_some());
        assert_eq!(fs::read_dir(&cache.dir).unwrap().count(), 2, "no writer's temporary file is left");
        fs::remove_dir_all(&cache.dir).unwrap();
    }

    #[test]
    fn an_entry_looks_whole_by_its_check_and_its_length() {
        let cache = TemplateCache::new(scratch("looks-whole"), stack());
        let name = cache.entry_name("s1");
        assert!(!entry_looks_whole(&cache.dir, &name), "no entry");
        cache.store("s1", b"model one").unwrap();
        assert!(entry_looks_whole(&cache.dir, &name));
        assert_eq!(cache.dir.join(format!("{name}.mjb")), cache.entry("s1").0);
        fs::write(cache.entry("s1").0, b"model").unwrap();
        assert!(!entry_looks_whole(&cache.dir, &name), "cut short");
        fs::remove_dir_all(&cache.dir).unwrap();
    }

    #[test]
    fn the_least_recently_used_entries_make_room() {
        let cache = TemplateCache::new(scratch("evict"), stack());
        for (i, s) in ["s1", "s2", "s3"].iter().enumerate() {
            cache.store(s, &[b'x'; 100]).unwrap();
            let at = SystemTime::now() - Duration::from_secs(100 - 10 * i as u64);
            File::options().append(true).open(cache.entry(s).0).unwrap().set_modified(at).unwrap();
        }
        // s1 used last, so s2 is the oldest; a stale temporary file goes too.
        cache.find("s1").unwrap().unwrap();
        let stale = cache.dir.join(".x.mjb.1.0.tmp");
        fs::write(&stale, b"torn").unwrap();
        File::options().append(true).open(&stale).unwrap().set_modified(SystemTime::now() - 2 * STALE_TEMPORARY).unwrap();
        cache.evict(250, &cache.entry("s3").0).unwrap();
        assert!(cache.find("s2").unwrap().is_none(), "the least recently used entry was removed, its check with it");
        assert!(cache.find("s1").unwrap().is_some() && cache.find("s3").unwrap().is_some());
        assert!(!stale.exists());
        cache.evict(0, &cache.entry("s3").0).unwrap();
        assert!(cache.find("s3").unwrap().is_some(), "the entry just written stays");
        fs::remove_dir_all(&cache.dir).unwrap();
    }
}
