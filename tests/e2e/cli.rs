//! Bad input to the command line gives one clear line and a non-zero exit.

use crate::util::{flowbench, root, scratch};

/// Exits non-zero with exactly one line, which names `needle`.
fn refused(args: &[&str], needle: &str) {
    let (code, text) = flowbench(args);
    // Errors exit 2: 1 is reserved for `gate`'s "regression found".
    assert_eq!(code, 2, "{args:?} should fail:\n{text}");
    assert_eq!(text.lines().count(), 1, "{args:?}: one line, not:\n{text}");
    assert!(text.starts_with("error: ") && text.contains(needle), "{args:?}: the line should name `{needle}`: {text}");
}

#[test]
fn bad_input_exits_non_zero_with_one_line_naming_the_problem() {
    let dir = scratch("cli");
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    // Unknown names.
    refused(&["run", "--tasks", "safe-opne", "--trials", "1", "--out", out], "safe-opne");
    refused(&["run", "--backend", "bullet", "--out", out], "bullet");
    refused(&["run", "--set", "policy.betta=1", "--out", out], "policy.betta");
    // Bad flags and values.
    refused(&["run", "--jbos", "2"], "--jbos");
    refused(&["run", "--jobs", "0"], "0");
    refused(&["run", "--trials", "many"], "many");
    // Regression: a negative number was read as a flag, "unexpected argument '-1'".
    refused(&["run", "--trials", "-1"], "invalid value '-1' for '--trials");
    refused(&["export", "--clips-per-task", "4", "--val", "-2", "--out", out], "invalid value '-2' for '--val");
    // A bad value of a flag is named as the flag typed, not as a --set in flowbench.yaml.
    let (_, text) = flowbench(&["run", "--trials", "0", "--out", out]);
    assert!(text.starts_with("error: --trials 0: ") && !text.contains("--set") && !text.contains("flowbench.yaml"), "{text}");
    refused(&["run", "--trials", "0", "--out", out], "at least 1");
    // A task named twice would show [1/2] and record one episode.
    refused(
        &["run", "--tasks", "safe-open,drawer-close,safe-open", "--out", out],
        "--tasks safe-open,drawer-close,safe-open: names safe-open more than once",
    );
    refused(&["frobnicate"], "frobnicate");
    refused(&["run", "--executor", "slurm"], "slurm");
    refused(&["run", "--ray-address", "127.0.0.1:1", "--trials", "1", "--out", out], "--executor ray");
    // Unreadable configs: missing, a directory, not YAML.
    refused(&["run", "--config", "/nonexistent/flowbench-extra.yaml", "--out", out], "/nonexistent/flowbench-extra.yaml");
    refused(&["run", "--config", dir.to_str().unwrap(), "--out", out], dir.to_str().unwrap());
    let garbled = dir.join("garbled.yaml");
    std::fs::write(&garbled, "run: [unclosed\n").unwrap();
    refused(&["run", "--config", garbled.to_str().unwrap(), "--out", out], "garbled.yaml");
    // An unwritable results directory: a path under a regular file.
    let file = dir.join("a-file");
    std::fs::write(&file, "").unwrap();
    let under = file.join("results");
    refused(&["run", "--trials", "1", "--tasks", "safe-open", "--out", under.to_str().unwrap()], under.to_str().unwrap());
    // Nothing to resume.
    refused(&["run", "--resume", dir.to_str().unwrap()], "no run to resume");
    refused(&["run", "--resume", dir.to_str().unwrap(), "--out", out], "--out");
    // Said to flowbench.evaluate's caller in its own words.
    refused(&["run", "--resume", dir.to_str().unwrap(), "--caller", "python"], "resume=True: no run to resume");
    refused(&["run", "--caller", "shell"], "shell");
    // A sealed plugin's Python: named, and not beside a plugin run in the worker's own.
    refused(&["run", "--sealed-python", "", "--out", out], "--sealed-python");
    refused(&["run", "--set", "flow.sealed_python=''", "--out", out], "must name a Python");
    refused(&["run", "--sealed-python", "/x/python", "--set", "flow.isolation=in_process", "--out", out], "flow.isolation is in_process");
    // Unknown or missing models.
    let (code, text) = flowbench(&["run", "--model", "orakel", "--out", out]);
    assert!(code == 2 && text.contains("unknown model `orakel`"), "{text}");
    let (code, text) = flowbench(&["run", "--model", "noisy:sigma=1,bias=3", "--out", out]);
    assert!(code == 2 && text.contains("unknown noisy parameter `bias`"), "{text}");
    let (code, text) = flowbench(&["run", "--model", "python:no_such_model.py:M", "--out", out]);
    assert!(code == 2 && text.contains("no plugin file") && text.contains("no_such_model.py"), "{text}");
    // A start that failed leaves no half-made run folder.
    assert!(!std::path::Path::new(out).exists(), "{out} left behind");
    // A plugin that does not load is located in the user's file, never in the harness's glue.
    let broken = dir.join("broken.py");
    std::fs::write(&broken, "import numpy\ndef oops(:\n").unwrap();
    let model = format!("python:{}:M", broken.display());
    let (code, text) = flowbench(&["run", "--model", &model, "--tasks", "safe-open", "--trials", "1", "--out", out]);
    assert!(code == 2 && text.contains("SyntaxError") && text.contains("(at broken.py:2)") && !text.contains("<frozen"), "{text}");
    let (code, text) =
        flowbench(&["run", "--model", "python:tests/plugins/faulty.py:NoSuch", "--tasks", "safe-open", "--trials", "1", "--out", out]);
    assert!(code == 2 && text.contains("has no class NoSuch") && !text.contains("flowbench_plugin.py"), "{text}");
    let bad = root().join("tests/cases/invalid-unknown-field.yaml");
    let (code, text) = flowbench(&["check", bad.to_str().unwrap()]);
    assert!(code == 2 && text.contains("invalid-unknown-field.yaml"), "{text}");
    let (code, text) = flowbench(&["check", "tasks.yaml"]);
    assert!(code == 0 && text.contains("18 tasks"), "{text}");
    let (code, text) = flowbench(&["list"]);
    assert!(code == 0 && text.lines().count() == 19 && text.contains("drawer-open-pull") && !text.contains("n/a"), "{text}");
    // The columns line up: every instruction starts where the header's does.
    assert!(text.lines().skip(1).all(|l| l.chars().nth(19) == Some('"')), "{text}");
    // `render` asks for an episode by trial or by seed.
    refused(&["render", "--task", "safe-open"], "--seed S");
    // SAPIEN has no cloth: the fold is listed as n/a, every other task as usual.
    let (code, text) = flowbench(&["list", "--backend", "sapien"]);
    assert!(code == 0 && text.lines().count() == 19, "{text}");
    let na: Vec<&str> = text.lines().filter(|l| l.contains("n/a")).collect();
    assert!(na.len() == 1 && na[0].starts_with("clothes-fold") && na[0].contains("cloth"), "{text}");
    let (code, text) = flowbench(&["list", "--backend", "bullet"]);
    assert!(code == 2 && text.contains("bullet"), "{text}");
}

#[test]
fn models_lists_every_kind_and_noisy_parameter_of_the_parser_s_table() {
    let text = stdout_of(&["models"]);
    for k in flowbench::spec::model::MODEL_KINDS {
        assert!(text.lines().any(|l| l.starts_with(&format!("{:<9} {}", k.kind, k.about))), "{}: {text}", k.kind);
        assert!(
            text.contains(&format!("map fields: {}", if k.fields.is_empty() { "(none)".into() } else { k.fields.join(", ") })),
            "{text}"
        );
    }
    for p in flowbench::spec::model::NOISE_PARAMS {
        assert!(text.contains(&format!("  {:<13} {:<4} {}", p.key, p.default, p.about)), "{}: {text}", p.key);
    }
}

#[test]
fn list_into_a_closed_pipe_is_no_panic() {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_flowbench"))
        .args(["list", "--long"])
        .current_dir(root())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // `| head` that has read its lines and gone
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && !err.contains("panicked"), "{:?}: {err}", out.status);
}

#[test]
fn a_sapien_run_reports_the_fold_as_na_and_never_runs_it() {
    let out = std::env::temp_dir().join(format!("flowbench-na-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let (code, text) =
        flowbench(&["run", "--backend", "sapien", "--tasks", "clothes-fold", "--trials", "2", "--out", out.to_str().unwrap()]);
    assert!(code == 0 && text.contains("[n/a] clothes-fold"), "{text}");
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(table.contains("| Clothes | fold | n/a | — |"), "{table}");
    assert!(table.contains("**0/0 (0%)**") && table.contains("n/a: unsupported on this backend"), "{table}");
    assert_eq!(std::fs::read_to_string(out.join("episodes.jsonl")).unwrap(), "", "an n/a task ran");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["na_tasks"], serde_json::json!(["clothes-fold"]));
    assert_eq!(summary["overall"]["trials"], 0);
    let _ = std::fs::remove_dir_all(&out);
}

/// What the binary prints on stdout alone, run in the project root.
fn stdout_of(args: &[&str]) -> String {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_flowbench")).args(args).current_dir(root()).output().unwrap();
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn list_long_prints_every_task_s_description() {
    let tasks = flowbench::spec::load::load_tasks(&root().join("tasks.yaml")).unwrap();
    let text = stdout_of(&["list", "--long"]);
    assert!(text.lines().all(|l| l.chars().count() <= 100 || !l.starts_with("    ")), "descriptions wrap at 100 columns:\n{text}");
    // The listing with its line breaks and indents as single spaces.
    let text = text.split_whitespace().collect::<Vec<_>>().join(" ");
    assert_eq!(tasks.file.tasks.len(), 18);
    for t in &tasks.file.tasks {
        let d = t.description.as_deref().unwrap_or_else(|| panic!("{} has no description in tasks.yaml", t.id));
        assert!(d.len() > 200 && d.contains("Success"), "{}: one paragraph saying what success means: {d}", t.id);
        assert!(text.contains(d), "{}'s description is not listed:\n{text}", t.id);
    }
    // Without --long, only the one-line table.
    assert_eq!(stdout_of(&["list"]).lines().count(), 19);
    let (code, text) = flowbench(&["list", "--markdown"]);
    assert!(code == 2 && text.contains("--long"), "{text}");
}

/// docs/tasks.md is generated (`make docs`); if this fails, regenerate it rather than edit it.
#[test]
fn docs_tasks_md_is_what_list_long_markdown_prints() {
    let page = std::fs::read_to_string(root().join("docs/tasks.md")).unwrap();
    let rendered = stdout_of(&["list", "--long", "--markdown"]);
    assert!(page == rendered, "docs/tasks.md differs from `flowbench list --long --markdown`: run `make docs`");
    assert!(rendered.contains("\n## clothes-fold\n") && rendered.contains("| [`safe-open`](#safe-open) | open Safe |"), "{rendered}");
}
