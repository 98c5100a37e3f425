//! Faults injected into real runs (issue #30): the results folder's disk fills under a run, an
//! export and the leaderboard; a model server is killed mid-run; a sealed plugin's process eats
//! memory. Each test checks that the injection happened, that nothing recorded is lost, and that
//! the run completes (on resume when it had to stop). A Ray worker killed mid-run is
//! `ray::a_ray_worker_killed_mid_episode_only_requeues_it`; a sealed plugin that never answers,
//! `sealed::a_plugin_process_that_dies_or_hangs_costs_its_episode_and_is_restarted`.
//!
//! The full disk is a small tmpfs mounted on the results folder, filled by a filler file
//! (ENOSPC: "No space left on device"). Where mounting is not allowed (no CAP_SYS_ADMIN; or
//! `FLOWBENCH_TEST_NO_MOUNT=1`), the writing process's RLIMIT_FSIZE is lowered instead (EFBIG:
//! "File too large", SIGXFSZ ignored). Either way the test asserts the write failed.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Write};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use flowbench::judge::failure::FailureLabel;
use flowbench::results::record::EpisodeRecord;

use crate::plugins::Server;
use crate::util::{flowbench_in, root, run_episodes, scratch};

/// How a test fills the disk under a folder.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Injection {
    /// A tmpfs on the folder, filled by a filler file: ENOSPC.
    Tmpfs,
    /// The writing process's RLIMIT_FSIZE: EFBIG past it.
    FileSize,
}

/// A folder whose disk the test can fill, and give space back to. Dropping it unmounts it.
struct SmallDisk {
    dir: PathBuf,
    how: Injection,
}

impl SmallDisk {
    fn new(tag: &str) -> SmallDisk {
        let dir = scratch(&format!("full-{tag}"));
        let allowed = std::env::var_os("FLOWBENCH_TEST_NO_MOUNT").is_none();
        let mounted = allowed
            && Command::new("mount")
                .args(["-t", "tmpfs", "-o", "size=8m,mode=0755", "tmpfs"])
                .arg(&dir)
                .stderr(Stdio::null())
                .status()
                .is_ok_and(|s| s.success());
        let how = if mounted { Injection::Tmpfs } else { Injection::FileSize };
        eprintln!("{tag}: the disk fills by {how:?}");
        SmallDisk { dir, how }
    }

    fn filler(&self) -> PathBuf {
        self.dir.join("filler")
    }

    /// The bytes free on the tmpfs.
    fn free(&self) -> u64 {
        let path = std::ffi::CString::new(self.dir.to_str().unwrap()).unwrap();
        // SAFETY: statvfs into a zeroed struct on the stack, on a NUL-terminated path.
        let mut s: libc::statvfs = unsafe { std::mem::zeroed() };
        assert_eq!(unsafe { libc::statvfs(path.as_ptr(), &mut s) }, 0);
        s.f_bavail as u64 * s.f_frsize as u64
    }

    /// Fills the tmpfs until `keep` bytes (whole pages) are left free.
    fn fill_leaving(&self, keep: u64) {
        assert_eq!(self.how, Injection::Tmpfs);
        let mut f = std::fs::OpenOptions::new().create(true).append(true).open(self.filler()).unwrap();
        let chunk = vec![0u8; 4096];
        while self.free() > keep {
            if f.write_all(&chunk).is_err() {
                break;
            }
        }
        f.sync_all().unwrap();
        assert_eq!(self.free(), keep, "the filler left {} bytes free, not {keep}", self.free());
    }

    /// Gives the space back.
    fn space_back(&self) {
        if self.how == Injection::Tmpfs {
            std::fs::remove_file(self.filler()).unwrap();
        }
    }

    /// The error a full disk gives.
    fn error(&self) -> &'static str {
        match self.how {
            Injection::Tmpfs => "No space left on device (os error 28)",
            Injection::FileSize => "File too large (os error 27)",
        }
    }

    /// flowbench from the project root, SIGXFSZ ignored (so a file-size limit is an error, not a
    /// kill) and, under [`Injection::FileSize`], `limit` bytes per file when given.
    fn flowbench(&self, args: &[&str], limit: Option<u64>) -> Command {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_flowbench"));
        cmd.args(args).current_dir(root());
        let limit = limit.filter(|_| self.how == Injection::FileSize);
        // SAFETY: only async-signal-safe calls between fork and exec.
        unsafe {
            cmd.pre_exec(move || {
                libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
                if let Some(bytes) = limit {
                    let r = libc::rlimit { rlim_cur: bytes, rlim_max: libc::RLIM_INFINITY };
                    if libc::setrlimit(libc::RLIMIT_FSIZE, &r) != 0 {
                        return Err(std::io::Error::last_os_error());
                    }
                }
                Ok(())
            });
        }
        cmd
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        if self.how == Injection::Tmpfs {
            let _ = Command::new("umount").arg("-l").arg(&self.dir).status();
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Lowers the running process `pid`'s file-size limit to `bytes`.
fn limit_file_size(pid: u32, bytes: u64) {
    let r = libc::rlimit { rlim_cur: bytes, rlim_max: libc::RLIM_INFINITY };
    // SAFETY: prlimit on a child of this test, with a limit on the stack.
    assert_eq!(unsafe { libc::prlimit(pid as i32, libc::RLIMIT_FSIZE, &r, std::ptr::null_mut()) }, 0, "prlimit");
}

/// The output of a finished command: its exit code and stderr then stdout.
fn finish(child: Child, before: String) -> (i32, String) {
    let out = child.wait_with_output().unwrap();
    let text = before + &String::from_utf8_lossy(&out.stderr) + &String::from_utf8_lossy(&out.stdout);
    (out.status.code().expect("flowbench exits, not killed by a signal"), text)
}

/// The one error line a failed command printed, which must name `path` and the disk's error.
fn one_error_line(text: &str, path: &str, disk: &SmallDisk) {
    let errors: Vec<&str> = text.lines().filter(|l| l.starts_with("error") || l.contains(disk.error())).collect();
    assert_eq!(errors.len(), 1, "one line about the error:\n{text}");
    assert!(errors[0].starts_with("error: ") && errors[0].contains(path) && errors[0].contains(disk.error()), "{text}");
}

/// Each line of an episodes file that ends with a newline parses; returns them, and whether a
/// torn line follows.
fn whole_lines(path: &Path) -> (Vec<String>, bool) {
    let text = std::fs::read_to_string(path).unwrap();
    let whole: Vec<String> = text.split_inclusive('\n').filter(|l| l.ends_with('\n')).map(String::from).collect();
    for l in &whole {
        serde_json::from_str::<EpisodeRecord>(l).unwrap_or_else(|e| panic!("a whole line that does not parse ({e}): {l}"));
    }
    (whole, !text.is_empty() && !text.ends_with('\n'))
}

/// Each (task, trial) of an episodes file, with how often it is there.
fn counts(path: &Path) -> BTreeMap<(String, u32), usize> {
    let mut seen = BTreeMap::new();
    for line in std::fs::read_to_string(path).unwrap().lines() {
        let r: EpisodeRecord = serde_json::from_str(line).unwrap();
        *seen.entry((r.task, r.trial)).or_insert(0) += 1;
    }
    seen
}

#[test]
fn a_full_disk_stops_a_run_in_one_line_and_resume_completes_it() {
    let disk = SmallDisk::new("run");
    let out = disk.dir.join("run");
    let episodes = out.join("episodes.jsonl");
    let args = ["run", "--model", "oracle", "--tasks", "drawer-close,mug-pickup", "--trials", "3", "--jobs", "1"];
    let mut child = disk.flowbench(&args, None).args(["--out", out.to_str().unwrap()]).stderr(Stdio::piped()).spawn().unwrap();
    // Once the first episode is recorded, the disk fills: the next lines fill what is left of
    // the file's last page (or up to the limit), then a line is torn or refused.
    let mut log = BufReader::new(child.stderr.take().unwrap());
    let mut text = String::new();
    while !text.contains("[  1/6]") {
        assert!(log.read_line(&mut text).unwrap() > 0, "the run ended before its first episode:\n{text}");
    }
    match disk.how {
        Injection::Tmpfs => disk.fill_leaving(0),
        Injection::FileSize => limit_file_size(child.id(), std::fs::metadata(&episodes).unwrap().len() + 300),
    }
    let mut rest = String::new();
    let _ = std::io::Read::read_to_string(&mut log, &mut rest);
    let (code, text) = finish(child, text + &rest);
    assert_eq!(code, 2, "{text}");
    one_error_line(&text, "episodes.jsonl", &disk);
    assert!(text.lines().last().unwrap().starts_with("error: "), "the error is the last line:\n{text}");
    let (before, torn) = whole_lines(&episodes);
    assert!((1..6).contains(&before.len()), "the disk filled mid-run: {} whole lines", before.len());
    eprintln!("{} whole lines before the disk filled; a torn line after them: {torn}", before.len());

    disk.space_back();
    let (code, text) = flowbench_in(&root(), &["run", "--resume", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains(&format!("{} of 6 episodes already recorded", before.len())), "{text}");
    let after = std::fs::read_to_string(&episodes).unwrap();
    assert!(after.starts_with(&before.concat()), "a recorded line changed");
    let seen = counts(&episodes);
    assert!(seen.len() == 6 && seen.values().all(|&n| n == 1), "each episode once: {seen:?}");
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"trials\": 6"), "{summary}");
}

#[test]
fn a_full_disk_stops_an_export_in_one_line_and_the_export_resumes() {
    let disk = SmallDisk::new("export");
    let out = disk.dir.join("data");
    let args = ["export", "--tasks", "drawer-close", "--clips-per-task", "2", "--val", "0", "--test", "1", "--jobs", "1"];
    // Room for the manifest and a sidecar, not for a shard.
    if disk.how == Injection::Tmpfs {
        disk.fill_leaving(3 * 4096);
    }
    let child = disk.flowbench(&args, Some(8192)).args(["--out", out.to_str().unwrap()]).stderr(Stdio::piped()).spawn().unwrap();
    let (code, text) = finish(child, String::new());
    assert_eq!(code, 2, "{text}");
    one_error_line(&text, &out.display().to_string(), &disk);
    assert!(!text.contains("ZipWriter"), "{text}");
    let shards = |ext: &str| -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = ["train", "test"]
            .iter()
            .filter_map(|s| std::fs::read_dir(out.join(s)).ok())
            .flatten()
            .map(|e| e.unwrap().path())
            .filter(|p| p.to_string_lossy().ends_with(ext))
            .collect();
        v.sort();
        v
    };
    assert!(shards(".npz").is_empty() && shards(".part").is_empty(), "no shard, nor a partial one: {:?}", shards(""));

    disk.space_back();
    let (code, text) = flowbench_in(&root(), &[&args[..], &["--out", out.to_str().unwrap()]].concat());
    assert_eq!(code, 0, "{text}");
    assert_eq!(shards(".npz").len(), 2, "{:?}", shards(""));
    for shard in shards(".npz") {
        assert!(!flowbench::dataset::shard::read_shard(&shard).unwrap().is_empty(), "{}", shard.display());
    }
}

#[test]
fn a_full_disk_leaves_the_leaderboard_as_it_was_and_a_rerun_writes_it() {
    let disk = SmallDisk::new("leaderboard");
    let out = disk.dir.join("board");
    let runs = root().join("results/leaderboard-runs");
    let args = ["leaderboard", runs.to_str().unwrap(), "--out", out.to_str().unwrap()];
    let written = |name: &str| std::fs::read(out.join(name)).unwrap();
    let (code, text) = flowbench_in(&root(), &args);
    assert_eq!(code, 0, "{text}");
    let (md, html) = (written("leaderboard.md"), written("leaderboard.html"));
    // A stale page, then no room for another.
    std::fs::write(out.join("leaderboard.md"), "stale\n").unwrap();
    if disk.how == Injection::Tmpfs {
        disk.fill_leaving(0);
    }
    let child = disk.flowbench(&args, Some(0)).stderr(Stdio::piped()).spawn().unwrap();
    let (code, text) = finish(child, String::new());
    assert_eq!(code, 2, "{text}");
    one_error_line(&text, "leaderboard.md", &disk);
    assert_eq!((written("leaderboard.md"), written("leaderboard.html")), (b"stale\n".to_vec(), html.clone()), "a file was torn");
    let left: Vec<String> = std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(left.iter().all(|f| !f.ends_with(".tmp")), "{left:?}");

    disk.space_back();
    let (code, text) = flowbench_in(&root(), &args);
    assert_eq!(code, 0, "{text}");
    assert_eq!((written("leaderboard.md"), written("leaderboard.html")), (md, html));
}

/// A free loopback port.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

const FAULTY: &str = "tests/plugins/faulty.py:Faulty";
/// The server dies (`os._exit(3)`) at safe-open's first request.
const DIES_IN_SAFE_OPEN: &str = r#"{"faults": {"open Safe": "exit"}}"#;
const HEALTHY: &str = r#"{"faults": {}}"#;

#[test]
fn a_killed_model_server_is_retried_then_a_model_error_that_rerun_replaces() {
    let dir = scratch("server-killed");
    // Back within the retry window: the request that met the dead server is answered by the
    // new one, and no episode is lost.
    let port = free_port();
    let mut first = Server::start_on(FAULTY, DIES_IN_SAFE_OPEN, port);
    let url = first.url.clone();
    let restarter = std::thread::spawn(move || {
        let status = first.ended(Duration::from_secs(120)).expect("the server died in safe-open");
        (status.code(), Server::start_on(FAULTY, HEALTHY, port))
    });
    let back = dir.join("back");
    let model = format!("server:{url}");
    let run = |out: &Path, retry: &str| {
        let sets = format!("flow.server_retry_s={retry}");
        let args = ["run", "--model", &model, "--tasks", "mug-pickup,safe-open,drawer-close", "--trials", "1", "--jobs", "1"];
        flowbench_in(&root(), &[&args[..], &["--set", &sets, "--out", out.to_str().unwrap()]].concat())
    };
    let (code, text) = run(&back, "30");
    let (status, second) = restarter.join().unwrap();
    assert_eq!(status, Some(3), "the first server was killed by its fault");
    assert_eq!(code, 0, "{text}");
    let rs = run_episodes(&back);
    assert_eq!(rs.len(), 3);
    assert!(rs.iter().all(|r| r.failure != Some(FailureLabel::ModelError) && r.steps > 1), "{rs:?}");
    drop(second);

    // Down for longer than the window: the episodes it meets are model errors saying so, the run
    // goes on, and once the server is back `--rerun model_error` reruns exactly those.
    let port = free_port();
    let mut first = Server::start_on(FAULTY, DIES_IN_SAFE_OPEN, port);
    let model_down = format!("server:{}", first.url);
    let down = dir.join("down");
    let model = model_down.clone();
    let (code, text) = {
        let sets = "flow.server_retry_s=1";
        let args = ["run", "--model", &model, "--tasks", "mug-pickup,safe-open,drawer-close", "--trials", "1", "--jobs", "1"];
        flowbench_in(&root(), &[&args[..], &["--set", sets, "--out", down.to_str().unwrap()]].concat())
    };
    assert_eq!(first.ended(Duration::from_secs(5)).and_then(|s| s.code()), Some(3), "the server was killed by its fault");
    assert_eq!(code, 0, "{text}");
    let rs = run_episodes(&down);
    let by = |rs: &[EpisodeRecord], t: &str| rs.iter().find(|r| r.task == t).unwrap_or_else(|| panic!("{t}: {rs:?}")).clone();
    for task in ["safe-open", "drawer-close"] {
        let r = by(&rs, task);
        let msg = r.message.clone().unwrap_or_default();
        assert_eq!(r.failure, Some(FailureLabel::ModelError), "{r:?}");
        assert!(msg.contains("down or unreachable") && msg.contains("flow.server_retry_s = 1 s"), "{task}: {msg}");
    }
    let mug = by(&rs, "mug-pickup");
    assert!(mug.failure != Some(FailureLabel::ModelError), "{mug:?}");
    let episodes = down.join("episodes.jsonl");
    let mug_line = std::fs::read_to_string(&episodes).unwrap().lines().find(|l| l.contains("\"mug-pickup\"")).unwrap().to_string();

    let _back = Server::start_on(FAULTY, HEALTHY, port);
    let (code, text) = flowbench_in(&root(), &["run", "--resume", down.to_str().unwrap(), "--rerun", "model_error"]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("rerunning 2 episodes recorded as model_error") && text.contains("1 of 3 episodes already recorded"), "{text}");
    let seen = counts(&episodes);
    assert!(seen.len() == 3 && seen.values().all(|&n| n == 1), "each episode once: {seen:?}");
    let text = std::fs::read_to_string(&episodes).unwrap();
    assert!(text.lines().any(|l| l == mug_line), "the episode that was not rerun is as it was");
    let rs = run_episodes(&down);
    assert!(rs.iter().all(|r| r.failure != Some(FailureLabel::ModelError)), "{rs:?}");
    let summary = std::fs::read_to_string(down.join("summary.json")).unwrap();
    assert!(summary.contains("\"model_errors\": 0") && summary.contains("\"trials\": 3"), "{summary}");

    // A label that is not one is refused, naming the labels.
    let (code, text) = flowbench_in(&root(), &["run", "--resume", down.to_str().unwrap(), "--rerun", "model_errors"]);
    assert!(code == 2 && text.contains("unknown failure label `model_errors`") && text.contains("timeout_wall"), "{text}");
}

#[test]
fn a_sealed_plugin_that_eats_memory_is_killed_at_its_limit_and_the_run_goes_on() {
    let dir = scratch("sealed-memory");
    let cfg = dir.join("model.yaml");
    let model = r#"{kind: python, path: tests/plugins/faulty.py, class: Faulty, kwargs: {faults: {"open Safe": "hog"}}}"#;
    std::fs::write(&cfg, format!("run:\n  model: {model}\nflow:\n  sealed_memory_mb: 256\n")).unwrap();
    let out = dir.join("run");
    let args = ["run", "--config", cfg.to_str().unwrap(), "--tasks", "safe-open,mug-pickup", "--trials", "1", "--jobs", "1"];
    let (code, text) = flowbench_in(&root(), &[&args[..], &["--out", out.to_str().unwrap()]].concat());
    assert_eq!(code, 0, "{text}");
    let rs = run_episodes(&out);
    let (mug, safe) = (&rs[0], &rs[1]);
    assert_eq!(safe.failure, Some(FailureLabel::ModelError), "the hog was not bounded: {safe:?}");
    let msg = safe.message.as_deref().unwrap_or_default();
    assert!(msg.contains("killed (it grew past 256 MB resident, flow.sealed_memory_mb); it restarts for the next episode"), "{msg}");
    assert!(mug.failure != Some(FailureLabel::ModelError) && mug.steps > 1, "{mug:?}");
    // The knob, away from its default, is recorded in the run's config.
    let saved = std::fs::read_to_string(out.join("config.json")).unwrap();
    assert!(saved.contains("\"sealed_memory_mb\": 256"), "{saved}");
}
