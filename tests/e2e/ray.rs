//! The Ray executor on a real local cluster (a head on 127.0.0.1 with 2 CPUs, its own temp dir
//! and ports, stopped when the test ends however it ends): a Ray run, and a sweep's points, give
//! the local `--jobs 2` run's episodes, a model that aborts its worker is the same `sim_crash`
//! there, and a Ray worker killed mid-episode only re-queues that episode: its job runs on another
//! worker, what was recorded before the kill stays as it was, and each episode is recorded once.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::net::TcpListener;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use flowbench::judge::failure::FailureLabel;
use flowbench::results::record::EpisodeRecord;

use crate::util::{flowbench_in, root, run_episodes, scratch, venv_python, without_timings};

const TASKS: &str = "safe-open,mug-pickup,drawer-close";
const TRIALS: &str = "2";

/// A Ray head started for one test. Dropping it kills every process of the cluster (its
/// process group and the workers under its raylet), never another cluster's: not `ray stop`.
struct Cluster {
    address: String,
    pgid: i32,
    temp: PathBuf,
}

/// Ports the OS says are free now.
fn free_ports(n: usize) -> Vec<u16> {
    let held: Vec<TcpListener> = (0..n).map(|_| TcpListener::bind("127.0.0.1:0").unwrap()).collect();
    held.iter().map(|l| l.local_addr().unwrap().port()).collect()
}

impl Cluster {
    fn start(tag: &str) -> Cluster {
        // Short: Ray's unix sockets live under it (108-byte limit).
        let temp = PathBuf::from(format!("/tmp/fbray-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&temp);
        let p = free_ports(8);
        let ray = venv_python().with_file_name("ray");
        let mut cmd = Command::new(&ray);
        cmd.args(["start", "--head", "--node-ip-address", "127.0.0.1", "--num-cpus", "2", "--include-dashboard=false"])
            .arg("--disable-usage-stats")
            .arg(format!("--temp-dir={}", temp.display()));
        // Every port the head would otherwise take at a fixed default. (The Ray client server's
        // 10001 needs `ray[client]`, which is not installed: no client server starts.)
        for (flag, port) in [
            "--port",
            "--node-manager-port",
            "--object-manager-port",
            "--dashboard-port",
            "--dashboard-agent-listen-port",
            "--dashboard-agent-grpc-port",
            "--metrics-export-port",
            "--runtime-env-agent-port",
        ]
        .iter()
        .zip(&p)
        {
            cmd.arg(format!("{flag}={port}"));
        }
        // Its own process group: the daemons `ray start` leaves behind stay in it.
        // Ray runs its workers, and so the episodes under them, at nice 15 by default: beside the
        // other end-to-end processes they got a thirtieth of a core, and this file's first test
        // took 910 s instead of 71. At nice 0 they get their share (docs/cluster.md).
        cmd.process_group(0)
            .env_remove("RAY_ADDRESS")
            .env("RAY_USAGE_STATS_ENABLED", "0")
            .env("RAY_worker_niceness", "0")
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        let child = cmd.spawn().unwrap_or_else(|e| panic!("{}: {e}", ray.display()));
        let pgid = child.id() as i32;
        let cluster = Cluster { address: format!("127.0.0.1:{}", p[0]), pgid, temp };
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success(), "ray start: {}", String::from_utf8_lossy(&out.stderr));
        cluster
    }

    /// The cluster's processes: its process group, and everything under them (Ray gives each
    /// worker a process group of its own).
    fn processes(&self) -> Vec<(i32, String)> {
        let mut all = Vec::new();
        for e in std::fs::read_dir("/proc").unwrap().flatten() {
            let Ok(pid) = e.file_name().to_string_lossy().parse::<i32>() else { continue };
            let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else { continue };
            // After the `(comm)` field: state, ppid, pgrp.
            let rest: Vec<&str> = stat.rsplit_once(')').map(|(_, r)| r.split_whitespace().collect()).unwrap_or_default();
            let (Some(ppid), Some(pgrp)) =
                (rest.get(1).and_then(|v| v.parse::<i32>().ok()), rest.get(2).and_then(|v| v.parse::<i32>().ok()))
            else {
                continue;
            };
            let cmd = std::fs::read_to_string(e.path().join("cmdline")).unwrap_or_default().replace('\0', " ");
            all.push((pid, ppid, pgrp, cmd));
        }
        let mut ours: Vec<i32> = all.iter().filter(|p| p.2 == self.pgid).map(|p| p.0).collect();
        loop {
            let more: Vec<i32> = all.iter().filter(|p| ours.contains(&p.1) && !ours.contains(&p.0)).map(|p| p.0).collect();
            if more.is_empty() {
                break;
            }
            ours.extend(more);
        }
        all.into_iter().filter(|p| ours.contains(&p.0)).map(|p| (p.0, p.3)).collect()
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        for (pid, _) in self.processes() {
            // SAFETY: a signal to a process of this test's own cluster.
            unsafe {
                libc::kill(pid, libc::SIGKILL);
            }
        }
        let _ = std::fs::remove_dir_all(&self.temp);
    }
}

fn run_into(out: &Path, extra: &[&str]) -> (bool, String) {
    let mut args = vec!["run", "--tasks", TASKS, "--trials", TRIALS, "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let (code, text) = flowbench_in(&root(), &args);
    (code == 0, text)
}

/// The plan on the local executor at --jobs 2, once.
fn local() -> &'static [EpisodeRecord] {
    static R: OnceLock<Vec<EpisodeRecord>> = OnceLock::new();
    R.get_or_init(|| {
        let out = scratch("ray-local").join("run");
        let (ok, text) = run_into(&out, &["--jobs", "2"]);
        assert!(ok, "{text}");
        run_episodes(&out)
    })
}

fn deterministic(rs: &[EpisodeRecord]) -> Vec<EpisodeRecord> {
    rs.iter().map(without_timings).collect()
}

#[test]
fn a_ray_run_and_a_ray_sweep_give_the_local_episodes() {
    let expected = deterministic(local());
    let cluster = Cluster::start("same");
    let out = scratch("ray-same").join("run");
    let (ok, text) = run_into(&out, &["--executor", "ray", "--ray-address", &cluster.address]);
    assert!(ok, "{text}");
    assert!(text.contains("6 episodes in") && text.contains(&format!("on the Ray cluster at {}", cluster.address)), "{text}");
    assert_eq!(deterministic(&run_episodes(&out)), expected, "the Ray run changed an episode");
    // A model that aborts its worker (in process: a sealed one would cost only its episode) is
    // the same `sim_crash` on Ray: the same supervisor.
    let dir = scratch("ray-crash");
    let cfg = dir.join("model.yaml");
    let model = r#"{kind: python, path: tests/plugins/faulty.py, class: Faulty, kwargs: {faults: {"open Safe": "abort"}}}"#;
    std::fs::write(&cfg, format!("run:\n  model: {model}\nflow: {{isolation: in_process}}\n")).unwrap();
    let crash = dir.join("run");
    let (code, text) = flowbench_in(
        &root(),
        &[
            "run",
            "--config",
            cfg.to_str().unwrap(),
            "--tasks",
            "safe-open,drawer-close",
            "--trials",
            "1",
            "--executor",
            "ray",
            "--ray-address",
            &cluster.address,
            "--out",
            crash.to_str().unwrap(),
        ],
    );
    assert_eq!(code, 0, "{text}");
    let rs = run_episodes(&crash);
    assert_eq!(rs.len(), 2, "{rs:?}");
    assert_eq!(rs[1].task, "safe-open");
    assert_eq!(rs[1].failure, Some(FailureLabel::SimCrash), "{:?}", rs[1]);
    assert!(rs[1].message.as_deref().unwrap().contains("killed by signal 6 (SIGABRT)"), "{:?}", rs[1]);
    assert!(!matches!(rs[0].failure, Some(FailureLabel::SimCrash | FailureLabel::ModelError)) && rs[0].steps > 1, "{:?}", rs[0]);

    // A sweep through the cluster: each point an ordinary run, its episodes the local ones.
    let file = dir.join("sweep.yaml");
    std::fs::write(&file, "name: ray\nbase: {run: {tasks: [safe-open], trials: 2}}\ngrid:\n  run.model: [oracle, reversed]\n").unwrap();
    let swept = dir.join("sweep");
    let (code, text) = flowbench_in(
        &root(),
        &["sweep", file.to_str().unwrap(), "--out", swept.to_str().unwrap(), "--executor", "ray", "--ray-address", &cluster.address],
    );
    assert_eq!(code, 0, "{text}");
    assert_eq!(text.matches(&format!("on the Ray cluster at {}", cluster.address)).count(), 2, "{text}");
    let safe: Vec<EpisodeRecord> = expected.iter().filter(|r| r.task == "safe-open").cloned().collect();
    assert_eq!(deterministic(&run_episodes(&swept.join("model=oracle"))), safe);
    assert_eq!(run_episodes(&swept.join("model=reversed")).len(), 2);
}

#[test]
fn a_ray_worker_killed_mid_episode_only_requeues_it() {
    let expected = deterministic(local());
    let cluster = Cluster::start("kill");
    let out = scratch("ray-kill").join("run");
    let mut child = Command::new(env!("CARGO_BIN_EXE_flowbench"))
        .args(["run", "--tasks", TASKS, "--trials", TRIALS, "--executor", "ray", "--ray-address", &cluster.address])
        .args(["--out", out.to_str().unwrap()])
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Once an episode is recorded, the slots have their models loaded: kill the Ray worker
    // process of a task that is running (its title is `ray::run_episode` only while it runs one).
    // The driver prints a line per recorded episode (`[  1/6] …`), which the test waits for.
    let mut log = BufReader::new(child.stderr.take().unwrap()).lines();
    let episodes = out.join("episodes.jsonl");
    let mut text = String::new();
    for line in log.by_ref().map_while(Result::ok) {
        let recorded = line.starts_with('[') && line.contains("/6]");
        text += &(line + "\n");
        if recorded {
            break;
        }
    }
    // A slot between two episodes has no such process for a moment: the process table has no
    // event to wait on, so it is looked at again until one runs.
    let until = Instant::now() + Duration::from_secs(60);
    let mut killed = cluster.processes().into_iter().find(|(_, cmd)| cmd.starts_with("ray::run_episode"));
    while killed.is_none() && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(20));
        killed = cluster.processes().into_iter().find(|(_, cmd)| cmd.starts_with("ray::run_episode"));
    }
    let (pid, _) = killed.unwrap_or_else(|| panic!("a Ray worker running an episode, once one episode was recorded:\n{text}"));
    // What was recorded before the kill, which must stay as it is.
    let before = std::fs::read_to_string(&episodes).unwrap();
    let before = &before[..before.rfind('\n').map_or(0, |i| i + 1)];
    // SAFETY: a signal to a worker of this test's own cluster.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGKILL) }, 0);
    for line in log.map_while(Result::ok) {
        text += &(line + "\n");
    }
    let run = child.wait_with_output().unwrap();
    text += &String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{text}");
    // Ray saw the worker die and reran its task (ray 2.60.1's words).
    assert!(text.contains("so the task will be retried"), "{text}");
    let after = std::fs::read_to_string(&episodes).unwrap();
    assert!(!before.is_empty() && after.starts_with(before), "an episode recorded before the kill was lost or changed");
    let mut seen = BTreeMap::new();
    for line in after.lines() {
        let r: EpisodeRecord = serde_json::from_str(line).unwrap();
        *seen.entry((r.task, r.trial)).or_insert(0) += 1;
    }
    assert_eq!(seen.len(), 6, "{seen:?}");
    assert!(seen.values().all(|&n| n == 1), "an episode recorded twice: {seen:?}");
    // The lost episode reran from scratch, to the same record: no `sim_crash`, nothing changed.
    assert_eq!(deterministic(&run_episodes(&out)), expected);
}
