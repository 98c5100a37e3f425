//! Where and how a run was made (`summary.json`'s `provenance`): the checkout, the machine, the
//! start date, and the facts that say how far its numbers can be compared with another run's.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::config::sha256_hex;
use crate::spec::task::TaskFile;

/// Where and how the run was made, for leaderboards and reruns. Fields added after the first
/// committed runs default when a summary lacks them, so those summaries still load.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Provenance {
    pub flowbench_version: String,
    pub git_sha: String,
    /// The checkout had uncommitted changes to tracked files outside `results/` when the run
    /// started (`Checkout::dirty`): `git_sha` is not all of the code that ran.
    #[serde(default)]
    pub git_dirty: bool,
    pub backend: String,
    pub model: String,
    /// The model reads simulator state (`ModelSpec::privileged`: the oracle and what is built
    /// on it): a reference, not a model scored from its observations.
    #[serde(default)]
    pub privileged: bool,
    /// The Python plugin ran inside the worker's interpreter, beside the simulator, instead of
    /// in a process of its own (a debugging switch): it could have reached simulator state.
    #[serde(default)]
    pub model_in_process: bool,
    pub base_seed: u64,
    pub trials: u32,
    pub config_hash: String,
    /// sha256 (64 hex digits) of the resolved task definitions the run ran (`config.json`'s
    /// `task_definitions`, canonical JSON); empty for runs recorded before they were.
    #[serde(default)]
    pub tasks_sha256: String,
    /// Python package versions of the engine stack (mujoco, robosuite, pinocchio, numpy).
    pub packages: std::collections::BTreeMap<String, String>,
    pub host: String,
    pub started_at: String,
    /// The CPU's vendor and model name (`/proc/cpuinfo`): SAPIEN's PhysX gives other bits on
    /// another CPU vendor (docs/reproducibility.md), so runs from two machines can be told apart.
    #[serde(default)]
    pub cpu: String,
}

/// The code a run started from: the commit and whether tracked files differed from it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Checkout {
    /// The commit, 12 hex digits; `unknown` outside a git checkout.
    pub sha: String,
    /// Tracked files had uncommitted changes: the code that ran is not the commit `sha` names.
    /// Neither untracked files nor `results/` count: a committed run being remade in place, or
    /// a new one beside it, is output, not code. `false` outside a checkout.
    pub dirty: bool,
}

impl Checkout {
    /// The project's checkout (`sim::python::project_root`, where its files are read from) as it
    /// is now, whatever the current folder: not another repository the command runs in.
    pub fn of_project() -> Self {
        Self::of(&crate::sim::python::project_root())
    }

    /// The checkout in `dir` as it is now.
    pub fn of(dir: &Path) -> Self {
        let sha = git(dir, &["rev-parse", "--short=12", "HEAD"]).unwrap_or_else(|| "unknown".into());
        let dirty =
            git(dir, &["status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)results"]).is_some_and(|s| !s.is_empty());
        Self { sha, dirty }
    }
}

/// What `git ARGS` prints in `dir`; `None` when git is missing or fails (not a checkout).
fn git(dir: &Path, args: &[&str]) -> Option<String> {
    std::process::Command::new("git")
        .args(args)
        .current_dir(dir)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

/// sha256 of the task definitions' canonical JSON: equal for equal definitions, whatever file
/// they came from.
pub fn tasks_sha256(definitions: &TaskFile) -> String {
    sha256_hex(&serde_json::to_value(definitions).expect("task definitions serialise"))
}

/// The machine's name (`/etc/hostname`, "unknown" where it cannot be read).
pub fn host_name() -> String {
    std::fs::read_to_string("/etc/hostname").map(|s| s.trim().to_string()).unwrap_or_else(|_| "unknown".into())
}

/// The CPU's vendor and model, from `/proc/cpuinfo` ("unknown" where it cannot be read).
pub fn cpu_name() -> String {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let field = |key: &str| info.lines().find(|l| l.starts_with(key)).and_then(|l| l.split_once(':')).map(|(_, v)| v.trim().to_string());
    match (field("vendor_id"), field("model name")) {
        (Some(v), Some(m)) => format!("{v} {m}"),
        (None, Some(m)) => m,
        _ => "unknown".to_string(),
    }
}

/// Seconds since the Unix epoch now (0 on a clock set before it).
pub fn unix_now() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0)
}

/// Seconds since the Unix epoch as an ISO-8601 UTC timestamp, `2026-06-12T08:00:00Z`; a time
/// past the year 9999 (no clock gives one) shows as the epoch.
pub fn utc_timestamp(secs: u64) -> String {
    let format = time::macros::format_description!("[year]-[month]-[day]T[hour]:[minute]:[second]Z");
    let at = i64::try_from(secs).ok().and_then(|s| time::OffsetDateTime::from_unix_timestamp(s).ok());
    at.unwrap_or(time::OffsetDateTime::UNIX_EPOCH).format(&format).expect("a date of years 0..=9999 formats")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tracked_change_makes_the_tree_dirty_and_an_untracked_file_or_a_result_does_not() {
        let dir = std::env::temp_dir().join(format!("flowbench-provenance-{}-git", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let run = |args: &[&str]| {
            let ok = std::process::Command::new("git")
                .args(["-c", "user.name=t", "-c", "user.email=t@t", "-c", "commit.gpgsign=false"])
                .args(args)
                .current_dir(&dir)
                .output()
                .unwrap()
                .status
                .success();
            assert!(ok, "git {args:?}");
        };
        assert_eq!(Checkout::of(&dir), Checkout { sha: "unknown".into(), dirty: false }, "not a checkout");
        run(&["init", "-q"]);
        std::fs::write(dir.join("a.txt"), "a").unwrap();
        run(&["add", "a.txt"]);
        run(&["commit", "-q", "-m", "a"]);
        let clean = Checkout::of(&dir);
        assert!(!clean.dirty);
        assert_eq!(clean.sha.len(), 12);
        std::fs::write(dir.join("results.json"), "{}").unwrap();
        assert!(!Checkout::of(&dir).dirty, "untracked files are not the code");
        std::fs::create_dir_all(dir.join("results/run")).unwrap();
        std::fs::write(dir.join("results/run/table.md"), "old").unwrap();
        run(&["add", "results"]);
        run(&["commit", "-q", "-m", "a run"]);
        std::fs::remove_file(dir.join("results/run/table.md")).unwrap();
        assert!(!Checkout::of(&dir).dirty, "a committed run remade in place is not the code");
        std::fs::write(dir.join("a.txt"), "b").unwrap();
        assert!(Checkout::of(&dir).dirty);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn timestamps_are_iso_utc() {
        assert_eq!(utc_timestamp(0), "1970-01-01T00:00:00Z");
        assert_eq!(utc_timestamp(1_781_251_200), "2026-06-12T08:00:00Z");
        // A leap day, the end of a leap year, and a date past 2100 (not a leap year).
        assert_eq!(utc_timestamp(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(utc_timestamp(1_735_689_599), "2024-12-31T23:59:59Z");
        assert_eq!(utc_timestamp(4_107_542_400), "2100-03-01T00:00:00Z");
    }
}
