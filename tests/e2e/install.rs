//! The installed CLI and the Python API (docs/install.md, docs/python.md): the binary run from a
//! folder outside the checkout finds the project's files through its compiled-in project root
//! (as an installed copy does), a config's relative tasks_file resolves against the config's
//! folder, `doctor` passes here and fails clearly without a venv, a script using
//! `flowbench.evaluate` scores a model object it holds, under the model's own name whatever port
//! served it, and Ctrl-C there is answered with the Python call that resumes.

use std::path::Path;
use std::process::Command;

use crate::util::{flowbench_in, root, scratch, venv_python};

/// The binary's exit code and stderr then stdout, run in `dir` with FLOWBENCH_ROOT unset (the
/// project root is the one compiled in) and `env` set.
fn installed_in(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> (i32, String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_flowbench"));
    cmd.args(args).current_dir(dir).env_remove("FLOWBENCH_ROOT");
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = cmd.output().expect("the binary runs");
    let text = String::from_utf8_lossy(&out.stderr).to_string() + &String::from_utf8_lossy(&out.stdout);
    (out.status.code().expect("the binary exits"), text)
}

/// The task lines of `flowbench list` (the header aside).
fn listed_tasks(text: &str) -> Vec<String> {
    text.lines().skip_while(|l| !l.starts_with("task ")).skip(1).filter_map(|l| l.split_whitespace().next()).map(String::from).collect()
}

#[test]
fn list_and_a_short_run_work_from_a_folder_outside_the_checkout() {
    let dir = scratch("install-elsewhere");
    assert!(!dir.starts_with(root()), "the scratch folder is outside the checkout");
    let (code, text) = installed_in(&dir, &["list"], &[]);
    assert_eq!(code, 0, "{text}");
    assert_eq!(listed_tasks(&text).len(), 18, "the project's tasks.yaml: {text}");
    let (code, text) =
        installed_in(&dir, &["run", "--model", "oracle", "--tasks", "drawer-close", "--trials", "1", "--jobs", "1", "--out", "run"], &[]);
    assert_eq!(code, 0, "{text}");
    let episodes = crate::util::run_episodes(&dir.join("run"));
    assert_eq!(episodes.len(), 1, "--out is relative to the current folder");
    assert!(episodes[0].success, "the oracle closes the drawer: {:?}", episodes[0]);
    let config: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("run/config.json")).unwrap()).unwrap();
    assert_eq!(config["run"]["tasks_file"], "tasks.yaml", "recorded relative to the project root, as from the checkout");
}

#[test]
fn a_configs_relative_tasks_file_resolves_against_the_configs_folder() {
    let dir = scratch("install-config");
    let configs = dir.join("configs");
    std::fs::create_dir_all(&configs).unwrap();
    std::fs::copy(root().join("tests/cases/valid-minimal.yaml"), configs.join("mine.yaml")).unwrap();
    std::fs::write(configs.join("overlay.yaml"), "run:\n  tasks_file: mine.yaml\n").unwrap();
    let cwd = dir.join("work");
    std::fs::create_dir_all(&cwd).unwrap();
    // The overlay's file, from a folder where `mine.yaml` means nothing.
    let (code, text) = installed_in(&cwd, &["list", "--config", "../configs/overlay.yaml"], &[]);
    assert_eq!(code, 0, "{text}");
    assert_eq!(listed_tasks(&text), ["safe-open"], "configs/mine.yaml's one task: {text}");
    // A --set's path is the command line's: relative to the current folder.
    let (code, text) = installed_in(&cwd, &["list", "--set", "run.tasks_file=mine.yaml"], &[]);
    assert_eq!(code, 2, "{text}");
    assert!(text.contains(&cwd.join("mine.yaml").display().to_string()), "the error names the file it looked for: {text}");
    let (code, text) = installed_in(&cwd, &["list", "--set", "run.tasks_file=../configs/mine.yaml"], &[]);
    assert_eq!((code, listed_tasks(&text)), (0, vec!["safe-open".to_string()]), "{text}");
}

#[test]
fn doctor_passes_here_and_names_each_failed_check() {
    let dir = scratch("install-doctor");
    let (code, text) = installed_in(&dir, &["doctor"], &[]);
    assert_eq!(code, 0, "{text}");
    for check in ["project", "venv", "numpy", "mujoco", "gl", "sapien", "pinocchio", "sealed"] {
        assert!(text.lines().any(|l| l.starts_with("ok") && l.split_whitespace().nth(1) == Some(check)), "{check} passes: {text}");
    }
    assert!(text.contains("not blank") && text.contains("Mesa"), "the frame and the Mesa version: {text}");
    let (code, text) = installed_in(&dir, &["doctor"], &[("FLOWBENCH_VENV", "/nonexistent-venv")]);
    assert_eq!(code, 1, "{text}");
    let venv = text.lines().find(|l| l.starts_with("FAIL  venv")).unwrap_or_else(|| panic!("a venv line: {text}"));
    assert!(venv.contains("/nonexistent-venv") && venv.contains("FLOWBENCH_VENV"), "{venv}");
    let sealed = text.lines().find(|l| l.starts_with("FAIL  sealed")).unwrap_or_else(|| panic!("a sealed line: {text}"));
    assert!(sealed.contains("/nonexistent-venv/bin/python (flowbench's venv): cannot start it"), "{sealed}");
    assert!(text.contains("doctor: 7 of 8 checks failed"), "{text}");
    let (code, text) = flowbench_in(&dir, &["doctor", "--paths"]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains(&format!("root: {}", root().display())), "{text}");
}

const SCRIPT: &str = r#"
import os
import sys
import numpy as np
import flowbench

def listening():
    """IPv4 and IPv6 TCP sockets this process listens on, as /proc/net names them (hex ADDR:PORT)."""
    inodes = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            target = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[len("socket:["):-1])
    found = []
    for table in ("tcp", "tcp6"):
        with open(f"/proc/self/net/{table}") as f:
            for line in f.read().splitlines()[1:]:
                cols = line.split()
                if cols[3] == "0A" and cols[9] in inodes:
                    found.append(f"{table}:{cols[1]}")
    return found

class Still:
    """No motion: every query point stays put (the episode runs and fails)."""
    needs_rgb = False

    def __init__(self):
        self.calls = 0
        self.listening = []

    def predict(self, scene, query, instruction, horizon, rng):
        self.calls += 1
        if self.calls == 1:  # while evaluate's model server serves this call
            self.listening = listening()
        return np.repeat(query[:, None, :], horizon + 1, axis=1)

model = Still()
res = flowbench.evaluate(model, tasks=["drawer-close"], trials=1, backend="mujoco", jobs=1, out="run")
back = flowbench.load("run")
print("result", res.trials, len(res.episodes), res.success_rate, model.calls, back.episodes[0]["task"])
print("table", res.table_md.splitlines()[0])
print("listening", *model.listening)
"#;

/// `text` saved as `file` in `dir` and run there with the venv's Python, the checkout's Python
/// API and this build's binary (FLOWBENCH_ROOT unset: the binary finds its own root).
fn api_script(dir: &Path, file: &str, text: &str) -> std::process::Output {
    std::fs::write(dir.join(file), text).unwrap();
    Command::new(venv_python())
        .arg(file)
        .current_dir(dir)
        .env("PYTHONPATH", root().join("python/src"))
        .env("FLOWBENCH_BIN", env!("CARGO_BIN_EXE_flowbench"))
        .env_remove("FLOWBENCH_ROOT")
        .output()
        .expect("the script runs")
}

#[test]
fn a_script_scores_a_model_object_it_holds_through_the_python_api() {
    let dir = scratch("install-python-api");
    let out = api_script(&dir, "score.py", SCRIPT);
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{stderr}{stdout}");
    let result = stdout.lines().find(|l| l.starts_with("result ")).unwrap_or_else(|| panic!("{stdout}"));
    let words: Vec<&str> = result.split_whitespace().collect();
    assert_eq!(&words[1..4], ["1", "1", "0.0"], "one episode, which a still model fails: {result}");
    assert!(words[4].parse::<u32>().unwrap() > 0, "the model object in the script's process was called: {result}");
    assert_eq!(words[5], "drawer-close");
    assert!(stderr.contains("drawer-close #0: "), "progress shows: {stderr}");
    // The model's own name (its class's), not the URL of the port it was served on.
    assert!(stdout.contains("table ## flowbench: Still ") && !stdout.contains("server:"), "{stdout}");
    // The model server evaluate started listened on loopback only: one IPv4 socket on 127.0.0.1
    // (0100007F in /proc/net/tcp), at the port the run recorded, and nothing on any other address.
    let config: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("run/config.json")).unwrap()).unwrap();
    let url = config["run"]["model"].as_str().unwrap();
    let port: u16 = url.strip_prefix("server:http://127.0.0.1:").and_then(|p| p.parse().ok()).unwrap_or_else(|| panic!("{url}"));
    let listening = stdout.lines().find(|l| l.starts_with("listening")).unwrap_or_else(|| panic!("{stdout}"));
    assert_eq!(listening, format!("listening tcp:0100007F:{port:04X}"), "{stdout}");
}

const REFUSED: &str = r#"
import os
import numpy as np
import flowbench

class Still:
    def predict(self, scene, query, instruction, horizon, rng):
        return np.repeat(query[:, None, :], horizon + 1, axis=1)

try:
    flowbench.evaluate(Still(), tasks=["safe-opne"], trials=1, out="never", quiet=True)
except flowbench.RunError as e:
    print("refused", e.run_dir, os.path.exists("never"))
    print("message", e)
"#;

/// Regression: a run refused before it started raised a `RunError` naming a run folder that was
/// never made.
#[test]
fn a_run_refused_before_it_starts_names_no_folder() {
    let dir = scratch("install-python-refused");
    std::fs::write(dir.join("refused.py"), REFUSED).unwrap();
    let out = crate::util::api_script(&dir, "refused.py").output().expect("the script runs");
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{stderr}{stdout}");
    assert!(stdout.contains("refused None False"), "{stdout}");
    let message = stdout.lines().find(|l| l.starts_with("message ")).unwrap_or_else(|| panic!("{stdout}"));
    assert!(message.contains("safe-opne") && message.contains("nothing was recorded") && !message.contains("never"), "{message}");
}

const INTERRUPTIBLE: &str = r#"
import sys
import numpy as np
import flowbench

class Still:
    needs_rgb = False

    def predict(self, scene, query, instruction, horizon, rng):
        return np.repeat(query[:, None, :], horizon + 1, axis=1)

try:
    res = flowbench.evaluate(Still(), tasks=["drawer-close"], trials=3, backend="mujoco", jobs=1, out="run", resume=True)
    print("finished", len(res.episodes))
except KeyboardInterrupt:
    print("interrupted")
    sys.exit(130)
"#;

/// The script in `dir`, its stderr read as it comes; `on_line` sees each line and may signal.
fn script_in(dir: &Path, mut on_line: impl FnMut(u32, &str)) -> (i32, String, String) {
    use std::io::{BufRead, Read};
    use std::os::unix::process::CommandExt;
    let mut command = Command::new(venv_python());
    // Python turns SIGINT into KeyboardInterrupt only when it starts with SIGINT not ignored, and
    // a CI runner's background job inherits it ignored; a user at a terminal has the default.
    // SAFETY: between fork and exec this only resets one signal's disposition.
    unsafe {
        command.pre_exec(|| {
            libc::signal(libc::SIGINT, libc::SIG_DFL);
            Ok(())
        })
    };
    let mut child = command
        .arg("interruptible.py")
        .current_dir(dir)
        .env("PYTHONPATH", root().join("python/src"))
        .env("FLOWBENCH_BIN", env!("CARGO_BIN_EXE_flowbench"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the script starts");
    let pid = child.id();
    let mut stderr = String::new();
    for line in std::io::BufReader::new(child.stderr.take().unwrap()).lines() {
        let line = line.unwrap();
        on_line(pid, &line);
        stderr += &(line + "\n");
    }
    let mut stdout = String::new();
    child.stdout.take().unwrap().read_to_string(&mut stdout).unwrap();
    (child.wait().unwrap().code().unwrap_or(-1), stdout, stderr)
}

#[test]
fn ctrl_c_in_the_python_api_stops_the_run_and_the_same_call_resumes_it() {
    let dir = scratch("install-python-ctrl-c");
    std::fs::write(dir.join("interruptible.py"), INTERRUPTIBLE).unwrap();
    let mut sent = false;
    let (code, stdout, stderr) = script_in(&dir, |pid, line| {
        // After the first episode, as a user pressing Ctrl-C (or a notebook's interrupt).
        if !sent && line.contains("drawer-close #0: ") {
            // SAFETY: a signal to the child this test started.
            unsafe { libc::kill(pid as libc::pid_t, libc::SIGINT) };
            sent = true;
        }
    });
    assert!(sent, "an episode line came: {stderr}");
    // The script's own last line, after the binary's output it relays.
    assert_eq!((code, stdout.lines().last()), (130, Some("interrupted")), "{stderr}");
    // How to continue, once, from the binary: the Python call, never `flowbench run --resume`,
    // which would find no model server.
    assert!(stderr.contains("continue the run with\n  flowbench.evaluate(model, out='run', resume=True)\n"), "{stderr}");
    assert_eq!(stderr.matches("resume=True").count(), 1, "{stderr}");
    assert!(!stderr.contains("--resume"), "{stderr}");
    let kept = crate::util::run_episodes(&dir.join("run")).len();
    assert!(kept >= 1, "the first episode is kept");
    let (code, stdout, stderr) = script_in(&dir, |_, _| {});
    assert_eq!((code, stdout.lines().last()), (0, Some("finished 3")), "{stderr}");
    assert!(stderr.contains(&format!("({kept} already recorded")), "resumed, not rerun: {stderr}");
    let trials: Vec<u32> = crate::util::run_episodes(&dir.join("run")).iter().map(|r| r.trial).collect();
    assert_eq!(trials, [0, 1, 2]);
}

const TWICE: &str = r#"
import numpy as np
import flowbench

class Still:
    needs_rgb = False

    def predict(self, scene, query, instruction, horizon, rng):
        return np.repeat(query[:, None, :], horizon + 1, axis=1)

common = dict(tasks=["drawer-close"], trials=1, backend="mujoco", jobs=1, quiet=True)
# Each call serves the model on a port of its own.
flowbench.evaluate(Still(), out="runs/first", **common)
flowbench.evaluate(Still(), out="runs/second", name="Still", **common)
flowbench.evaluate(Still(), out="named/run", name="still-model", version="2", **common)
"#;

#[test]
fn two_evaluate_runs_of_one_model_are_one_model_on_the_leaderboard() {
    let dir = scratch("install-python-name");
    let out = api_script(&dir, "twice.py", TWICE);
    assert!(out.status.success(), "{}{}", String::from_utf8_lossy(&out.stderr), String::from_utf8_lossy(&out.stdout));
    let json = |p: &str| -> serde_json::Value { serde_json::from_str(&std::fs::read_to_string(dir.join(p)).unwrap()).unwrap() };
    for run in ["runs/first", "runs/second"] {
        assert_eq!(json(&format!("{run}/summary.json"))["provenance"]["model"], "Still", "{run}");
        // The URL stays in the run's config, its provenance.
        let url = json(&format!("{run}/config.json"))["run"]["model"].as_str().unwrap().to_string();
        assert!(url.starts_with("server:http://127.0.0.1:"), "{url}");
    }
    assert_eq!(json("named/run/summary.json")["provenance"]["model"], "still-model@2");
    // The folder's model notes name the model once, for both runs.
    std::fs::write(dir.join("runs/models.yaml"), "Still:\n  name: the still model\n  params: 0\n").unwrap();
    let (code, text) = flowbench_in(&dir, &["leaderboard", "runs", "--out", "board"]);
    assert_eq!(code, 0, "{text}");
    let board = std::fs::read_to_string(dir.join("board/leaderboard.md")).unwrap();
    let rows: Vec<&str> = board.lines().filter(|l| l.starts_with("| 1 | ")).collect();
    assert_eq!(rows.len(), 2, "{board}");
    // (A `[dirty tree]` mark may follow the name, from a checkout with changes.)
    assert!(rows.iter().all(|r| r.starts_with("| 1 | the still model ") && r.contains(" | 0/1 (0%) | ")), "{board}");
    assert_eq!(board.matches("model `Still`").count(), 2, "{board}");
    assert!(!board.contains("server:"), "{board}");
}

/// Every file under `dir` but Python's byte-code caches, relative to it, sorted.
fn files_under(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.file_name().is_some_and(|n| n == "__pycache__") {
                continue;
            }
            if path.is_dir() {
                stack.push(path.clone());
            }
            out.push(path.strip_prefix(dir).unwrap().display().to_string());
        }
    }
    out.sort();
    out
}

/// Regression: `pip install ./python` built with setuptools, which wrote `python/build/` and an
/// egg-info into the checkout. With flit_core (the venv's, from requirements.lock: no index is
/// asked) the package is installed and the checkout's `python/` is as it was.
#[test]
fn pip_install_of_the_python_api_writes_nothing_into_the_checkout() {
    let target = scratch("install-pip").join("site");
    let python = root().join("python");
    let before = files_under(&python);
    let out = Command::new(venv_python())
        .args(["-m", "pip", "install", "-q", "--disable-pip-version-check", "--no-deps", "--no-build-isolation", "--no-index", "--target"])
        .arg(&target)
        .arg(&python)
        .output()
        .expect("pip runs");
    let said = String::from_utf8_lossy(&out.stderr);
    let hint = if said.contains("flit_core") { "the venv lacks requirements.lock's flit-core: `make venv` installs it\n" } else { "" };
    assert!(out.status.success(), "{hint}{said}{}", String::from_utf8_lossy(&out.stdout));
    assert!(target.join("flowbench/_observe.py").is_file(), "the package is installed");
    assert_eq!(files_under(&python), before, "pip wrote into {}", python.display());
}
