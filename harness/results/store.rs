//! The results directory of one run: `config.json`, `episodes.jsonl` (appended and flushed as each
//! episode ends), `flows.jsonl`, and the lock that keeps it to one writer. The summary files
//! (`summary.json`, `table.md`, `table.csv`) are `report`'s, written through [`write_run_file`].

use std::collections::BTreeSet;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicPtr, Ordering};

use serde::Deserialize;

use super::provenance::Provenance;
use super::record::{EpisodeRecord, StepFlow};
use crate::judge::failure::FailureLabel;
use crate::spec::words::count;

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    // `error`, not `source`: the message says it already, so an error chain must not repeat it.
    #[error("cannot write the results directory: {error}, {}", path.display())]
    Write { path: PathBuf, error: std::io::Error },
    #[error("cannot read {what}: {message}, {path}")]
    Read { what: &'static str, path: PathBuf, message: String },
    #[error("the directory already holds a run ({}); continue it with --resume, or write elsewhere with --out: {path}", count(*episodes as u64, "episode"))]
    NotEmpty { path: PathBuf, episodes: usize },
    #[error("no run to resume (no config.json): {path}")]
    NoRun { path: PathBuf },
    #[error("another flowbench is writing this run (its lock is held): {path}")]
    Busy { path: PathBuf },
}

/// A run's directory reopened by [`Store::resume`].
pub struct Resumed {
    pub store: Store,
    /// Every (task, trial) recorded.
    pub finished: BTreeSet<(String, u32)>,
    /// The episodes taken out to run again (`--rerun LABEL`).
    pub rerun: usize,
}

pub struct Store {
    pub dir: PathBuf,
    episodes: File,
    /// `flows.jsonl`, opened on the first recorded flow.
    flows: Option<File>,
    _lock: RunLock,
    /// What [`Store::create`] made that a previous run had not: what [`Store::discard`] may remove.
    made_dir: bool,
}

/// `run.lock`, flock-ed for the store's life: one writer per run directory. The kernel drops
/// the lock with its process, so a killed run never leaves it stale; a run that ends removes
/// the file as well, and so does one stopped by Ctrl-C ([`unlink_held_lock`]).
struct RunLock {
    path: PathBuf,
    _file: File,
    /// This lock's path in [`HELD`], as an address (a pointer would make the store `!Send`).
    held: usize,
}

/// The path of the lock this process holds, as a C string, for the interrupt handler, which
/// exits without running destructors; null when it holds none. Each path is leaked: the handler
/// may be reading one when its lock is dropped (a few bytes a run).
static HELD: AtomicPtr<libc::c_char> = AtomicPtr::new(std::ptr::null_mut());

/// Removes the run lock this process holds, if any. Async-signal-safe (an atomic load and
/// `unlink`): for a SIGINT handler that then `_exit`s, so Ctrl-C leaves no `run.lock` behind.
pub fn unlink_held_lock() {
    let path = HELD.load(Ordering::SeqCst);
    if !path.is_null() {
        // SAFETY: a NUL-terminated path leaked by `lock`, never freed.
        unsafe { libc::unlink(path) };
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        let _ = HELD.compare_exchange(self.held as *mut libc::c_char, std::ptr::null_mut(), Ordering::SeqCst, Ordering::SeqCst);
        // Unlinked while still held: a flowbench that opens the old file now fails to lock it
        // or, once it is closed, sees it is no longer the path's (`lock`), and tries again.
        let _ = std::fs::remove_file(&self.path);
    }
}

/// The lock on `path`, made known to [`unlink_held_lock`].
fn held(path: PathBuf, file: File) -> RunLock {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(path.as_os_str().as_bytes()).map(std::ffi::CString::into_raw).unwrap_or(std::ptr::null_mut());
    HELD.store(c, Ordering::SeqCst);
    RunLock { path, _file: file, held: c as usize }
}

fn lock(dir: &Path) -> Result<RunLock, StoreError> {
    use std::os::fd::AsRawFd;
    use std::os::unix::fs::MetadataExt;
    let path = dir.join("run.lock");
    loop {
        let f = OpenOptions::new().create(true).truncate(false).write(true).open(&path).map_err(write_err(&path))?;
        // SAFETY: flock on a descriptor this function owns.
        if unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
            return Err(StoreError::Busy { path: dir.to_path_buf() });
        }
        let meta = f.metadata().map_err(write_err(&path))?;
        // The file a finishing run removed between our open and our lock: lock the new one.
        match std::fs::metadata(&path) {
            Ok(now) if (now.dev(), now.ino()) == (meta.dev(), meta.ino()) => return Ok(held(path, f)),
            _ => continue,
        }
    }
}

fn write_err(path: &Path) -> impl FnOnce(std::io::Error) -> StoreError + '_ {
    move |error| StoreError::Write { path: path.to_path_buf(), error }
}

impl Store {
    /// Creates the directory and writes the resolved config. A directory that already has
    /// episodes is refused: its run is continued with [`Store::resume`], never appended to blindly.
    pub fn create(dir: &Path, resolved_config: &serde_json::Value) -> Result<Self, StoreError> {
        let made_dir = !dir.exists();
        std::fs::create_dir_all(dir).map_err(write_err(dir))?;
        let lock = match lock(dir) {
            Ok(lock) => lock,
            Err(e) => {
                if made_dir {
                    let _ = std::fs::remove_dir(dir);
                }
                return Err(e);
            }
        };
        let existing = dir.join("episodes.jsonl");
        if existing.is_file() {
            let episodes = read_episodes(&existing)?.len();
            if episodes > 0 {
                return Err(StoreError::NotEmpty { path: dir.to_path_buf(), episodes });
            }
        }
        let cfg_path = dir.join("config.json");
        let text = serde_json::to_string_pretty(resolved_config).expect("a JSON value serialises");
        std::fs::write(&cfg_path, text + "\n").map_err(write_err(&cfg_path))?;
        let ep_path = dir.join("episodes.jsonl");
        let episodes = OpenOptions::new().create(true).append(true).open(&ep_path).map_err(write_err(&ep_path))?;
        Ok(Self { dir: dir.to_path_buf(), episodes, flows: None, _lock: lock, made_dir })
    }

    /// Undoes a [`Store::create`] whose run recorded nothing (a worker that could not start):
    /// removes the config, the empty episodes file and the lock, and the directory if `create`
    /// made it and nothing else is in it. Never removes an episode, nor a file another run made.
    pub fn discard(self) {
        let ep_path = self.dir.join("episodes.jsonl");
        let empty = std::fs::metadata(&ep_path).is_ok_and(|m| m.len() == 0);
        if !empty || self.flows.is_some() {
            return;
        }
        let _ = std::fs::remove_file(&ep_path);
        let _ = std::fs::remove_file(self.dir.join("config.json"));
        let (dir, made_dir) = (self.dir.clone(), self.made_dir);
        drop(self); // the lock, and its file
        if made_dir {
            let _ = std::fs::remove_dir(&dir); // only when empty
        }
    }

    /// Writes the resolved config again: a run topped up to more trials records its new count.
    pub fn rewrite_config(&self, resolved_config: &serde_json::Value) -> Result<(), StoreError> {
        let cfg_path = self.dir.join("config.json");
        let text = serde_json::to_string_pretty(resolved_config).expect("a JSON value serialises");
        std::fs::write(&cfg_path, text + "\n").map_err(write_err(&cfg_path))
    }

    /// Reopens a run's directory to continue it: cuts a torn last line (a killed writer) off
    /// `episodes.jsonl`, takes out the episodes recorded with the failure label `rerun` (so they
    /// run again, each recorded once), keeps in `flows.jsonl` only the flows of recorded episodes,
    /// and returns the recorded (task, trial) pairs and how many episodes were taken out.
    /// `config.json` stays as it is.
    pub fn resume(dir: &Path, rerun: Option<FailureLabel>) -> Result<Resumed, StoreError> {
        if !dir.join("config.json").is_file() {
            return Err(StoreError::NoRun { path: dir.to_path_buf() });
        }
        let lock = lock(dir)?;
        let ep_path = dir.join("episodes.jsonl");
        let torn = OpenOptions::new().create(true).truncate(false).read(true).write(true).open(&ep_path).map_err(write_err(&ep_path))?;
        cut_torn_tail(&torn).map_err(write_err(&ep_path))?;
        drop(torn);
        let rerun = match rerun {
            Some(label) => take_out(&ep_path, label)?,
            None => 0,
        };
        // Opened after `take_out`, which replaces the file.
        let episodes = OpenOptions::new().append(true).open(&ep_path).map_err(write_err(&ep_path))?;
        let finished: BTreeSet<(String, u32)> = read_episodes(&ep_path)?.into_iter().map(|r| (r.task, r.trial)).collect();
        let flows_path = dir.join("flows.jsonl");
        if flows_path.is_file() {
            keep_flows_of(&flows_path, &finished)?;
        }
        let store = Self { dir: dir.to_path_buf(), episodes, flows: None, _lock: lock, made_dir: false };
        Ok(Resumed { store, finished, rerun })
    }

    /// Appends an episode's recorded flows to `flows.jsonl` (written before its episode line, so
    /// an episode that is in episodes.jsonl has all its flows).
    pub fn append_flows(&mut self, flows: &[StepFlow]) -> Result<(), StoreError> {
        if flows.is_empty() {
            return Ok(());
        }
        let path = self.dir.join("flows.jsonl");
        if self.flows.is_none() {
            self.flows = Some(OpenOptions::new().create(true).append(true).open(&path).map_err(write_err(&path))?);
        }
        let f = self.flows.as_mut().expect("opened above");
        let mut text = String::new();
        for s in flows {
            text += &(serde_json::to_string(s).expect("flows serialise") + "\n");
        }
        f.write_all(text.as_bytes()).map_err(write_err(&path))?;
        f.sync_data().map_err(write_err(&path))
    }

    /// Appends one episode and flushes it to disk, so a killed run loses nothing already done.
    pub fn append(&mut self, r: &EpisodeRecord) -> Result<(), StoreError> {
        let path = self.dir.join("episodes.jsonl");
        let line = serde_json::to_string(r).expect("records serialise") + "\n";
        self.episodes.write_all(line.as_bytes()).map_err(write_err(&path))?;
        self.episodes.sync_data().map_err(write_err(&path))
    }
}

/// Writes `text` as the file `name` of the run directory `dir` ([`write_whole`]).
pub fn write_run_file(dir: &Path, name: &str, text: &str) -> Result<(), StoreError> {
    let path = dir.join(name);
    write_whole(&path, text).map_err(write_err(&path))
}

/// Writes `text` as `path` through a temporary file (`path.tmp`, synced) renamed into place: a
/// kill or a full disk leaves the old file or the new one, never a torn one, and a write that
/// fails removes the temporary file.
pub fn write_whole(path: &Path, text: &str) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let written = File::create(&tmp).and_then(|mut f| f.write_all(text.as_bytes()).and_then(|_| f.sync_data()));
    let done = written.and_then(|_| std::fs::rename(&tmp, path));
    if done.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    done
}

/// The episodes the run's `summary.json` counts (its `overall.trials`): `None` when the file
/// does not parse as a summary. A run stopped before its summary has none, or an older one.
pub fn summarized_trials(dir: &Path) -> Result<Option<u32>, StoreError> {
    #[derive(Deserialize)]
    struct Counted {
        overall: Overall,
    }
    #[derive(Deserialize)]
    struct Overall {
        trials: u32,
    }
    let path = dir.join("summary.json");
    let text =
        std::fs::read_to_string(&path).map_err(|e| StoreError::Read { what: "summary", path: path.clone(), message: e.to_string() })?;
    Ok(serde_json::from_str::<Counted>(&text).ok().map(|c| c.overall.trials))
}

/// The provenance a run's `summary.json` recorded, if it has a readable one: what a resume that
/// starts no worker keeps (the model's name and the package versions only a worker can tell).
pub fn recorded_provenance(dir: &Path) -> Option<Provenance> {
    #[derive(Deserialize)]
    struct Recorded {
        provenance: Provenance,
    }
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    serde_json::from_str::<Recorded>(&text).ok().map(|r| r.provenance)
}

/// Rewrites the episodes file at `path` ([`write_whole`]) without the records labelled `label`,
/// every other line as it was, and removes their videos; returns how many it took out. A kill
/// after the rename loses nothing: the episodes taken out are not recorded, so any later resume
/// runs them.
fn take_out(path: &Path, label: FailureLabel) -> Result<usize, StoreError> {
    let text = std::fs::read_to_string(path).map_err(|e| StoreError::Read {
        what: "episodes",
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let (mut kept, mut out) = (String::new(), Vec::new());
    for line in text.split_inclusive('\n') {
        match serde_json::from_str::<EpisodeRecord>(line) {
            Ok(r) if r.failure == Some(label) => out.push(r),
            _ => kept += line,
        }
    }
    if !out.is_empty() {
        write_whole(path, &kept).map_err(write_err(path))?;
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    for video in out.iter().filter_map(|r| r.video.as_ref()) {
        let _ = std::fs::remove_file(dir.join(video));
    }
    Ok(out.len())
}

/// Cuts everything after the last newline: a line without one was never confirmed (the writer
/// died inside it), and its episode reruns.
fn cut_torn_tail(mut f: &File) -> std::io::Result<()> {
    let mut bytes = Vec::new();
    f.seek(SeekFrom::Start(0))?;
    f.read_to_end(&mut bytes)?;
    let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    if keep < bytes.len() {
        f.set_len(keep as u64)?;
        f.sync_data()?;
    }
    Ok(())
}

/// Rewrites `flows.jsonl` ([`write_whole`]) with only the complete lines
/// of `finished` episodes.
fn keep_flows_of(path: &Path, finished: &BTreeSet<(String, u32)>) -> Result<(), StoreError> {
    let text =
        std::fs::read_to_string(path).map_err(|e| StoreError::Read { what: "flows", path: path.to_path_buf(), message: e.to_string() })?;
    let mut kept = String::new();
    for line in text.split_inclusive('\n').filter(|l| l.ends_with('\n')) {
        if let Ok(f) = serde_json::from_str::<StepFlow>(line) {
            if finished.contains(&(f.task, f.trial)) {
                kept += line;
            }
        }
    }
    write_whole(path, &kept).map_err(write_err(path))
}

/// Every complete line of an episodes file; a torn last line (a killed writer) is skipped.
pub fn read_episodes(path: &Path) -> Result<Vec<EpisodeRecord>, StoreError> {
    let f = File::open(path).map_err(|e| StoreError::Read { what: "episodes", path: path.to_path_buf(), message: e.to_string() })?;
    let mut out = Vec::new();
    for (i, line) in BufReader::new(f).lines().enumerate() {
        let line = line.map_err(|e| StoreError::Read { what: "episodes", path: path.to_path_buf(), message: e.to_string() })?;
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str(&line) {
            Ok(r) => out.push(r),
            Err(e) if !line.ends_with('}') => {
                let _ = e; // a line cut short by a crash: the episode reruns on resume
            }
            Err(e) => {
                return Err(StoreError::Read { what: "episodes", path: path.to_path_buf(), message: format!("line {}: {e}", i + 1) });
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("flowbench-store-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn one_writer_per_run_directory() {
        let d = dir("lock");
        let store = Store::create(&d, &serde_json::json!({})).unwrap();
        assert!(matches!(Store::resume(&d, None), Err(StoreError::Busy { .. })));
        drop(store);
        assert!(!d.join("run.lock").exists(), "a finished run leaves no lock file");
        assert!(Store::resume(&d, None).is_ok(), "the lock goes with its store");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_discarded_start_removes_what_it_made_and_nothing_else() {
        let d = dir("discard");
        Store::create(&d, &serde_json::json!({})).unwrap().discard();
        assert!(!d.exists(), "a start that recorded nothing leaves no folder");
        // A folder that was there keeps itself and what else it holds.
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("notes.txt"), "mine").unwrap();
        Store::create(&d, &serde_json::json!({})).unwrap().discard();
        let left: Vec<_> = std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(left, ["notes.txt"]);
        // Recorded episodes are never discarded.
        let mut s = Store::create(&d, &serde_json::json!({})).unwrap();
        s.append(&crate::results::record::tests::rec("safe-open", 0, None)).unwrap();
        s.discard();
        assert!(d.join("episodes.jsonl").is_file() && d.join("config.json").is_file());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn resume_cuts_a_torn_tail_and_keeps_only_recorded_flows() {
        let d = dir("torn");
        drop(Store::create(&d, &serde_json::json!({})).unwrap());
        let mut r = crate::results::record::tests::rec("safe-open", 0, None);
        let line = serde_json::to_string(&r).unwrap();
        r.trial = 1;
        let flow = |trial: u32| {
            serde_json::to_string(&StepFlow {
                task: "safe-open".into(),
                trial,
                step: 1,
                instruction: "open Safe".into(),
                query: vec![],
                flow: vec![],
            })
            .unwrap()
        };
        std::fs::write(d.join("episodes.jsonl"), format!("{line}\n{}", &serde_json::to_string(&r).unwrap()[..40])).unwrap();
        std::fs::write(d.join("flows.jsonl"), format!("{}\n{}\n{{\"task\":", flow(0), flow(1))).unwrap();
        let Resumed { finished, rerun, .. } = Store::resume(&d, None).unwrap();
        assert_eq!(rerun, 0);
        assert_eq!(finished.into_iter().collect::<Vec<_>>(), vec![("safe-open".to_string(), 0)]);
        assert_eq!(std::fs::read_to_string(d.join("episodes.jsonl")).unwrap(), format!("{line}\n"));
        assert_eq!(std::fs::read_to_string(d.join("flows.jsonl")).unwrap(), format!("{}\n", flow(0)));
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_rerun_takes_out_exactly_the_labelled_episodes_and_their_flows() {
        let d = dir("rerun");
        drop(Store::create(&d, &serde_json::json!({})).unwrap());
        let rec = |trial: u32, failure: Option<FailureLabel>| {
            serde_json::to_string(&crate::results::record::tests::rec("safe-open", trial, failure)).unwrap()
        };
        let lines = [
            rec(0, Some(FailureLabel::ModelError)),
            rec(1, None),
            rec(2, Some(FailureLabel::Timeout)),
            rec(3, Some(FailureLabel::ModelError)),
        ];
        let flow = |trial: u32| {
            let f = StepFlow { task: "safe-open".into(), trial, step: 1, instruction: "open Safe".into(), query: vec![], flow: vec![] };
            serde_json::to_string(&f).unwrap() + "\n"
        };
        std::fs::write(d.join("episodes.jsonl"), lines.join("\n") + "\n" + &lines[1][..30]).unwrap();
        std::fs::write(d.join("flows.jsonl"), (0..4).map(flow).collect::<String>()).unwrap();
        let Resumed { mut store, finished, rerun } = Store::resume(&d, Some(FailureLabel::ModelError)).unwrap();
        assert_eq!(rerun, 2);
        assert_eq!(finished.into_iter().map(|(_, t)| t).collect::<Vec<_>>(), [1, 2]);
        // The other lines as they were, the torn one cut; the flows of the taken-out ones gone.
        assert_eq!(std::fs::read_to_string(d.join("episodes.jsonl")).unwrap(), format!("{}\n{}\n", lines[1], lines[2]));
        assert_eq!(std::fs::read_to_string(d.join("flows.jsonl")).unwrap(), flow(1) + &flow(2));
        // The store appends to the new file.
        store.append(&crate::results::record::tests::rec("safe-open", 0, None)).unwrap();
        drop(store);
        assert_eq!(read_episodes(&d.join("episodes.jsonl")).unwrap().len(), 3);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_summary_counts_its_trials_and_a_garbled_one_counts_none() {
        let d = dir("counted");
        std::fs::create_dir_all(&d).unwrap();
        assert!(matches!(summarized_trials(&d), Err(StoreError::Read { what: "summary", .. })), "no summary.json");
        write_run_file(&d, "summary.json", r#"{"provenance": {}, "overall": {"trials": 3, "successes": 2}}"#).unwrap();
        assert_eq!(summarized_trials(&d).unwrap(), Some(3));
        write_run_file(&d, "summary.json", "{\"overall\": ").unwrap();
        assert_eq!(summarized_trials(&d).unwrap(), None);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
