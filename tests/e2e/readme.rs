//! The README's "Plug in your model" walkthrough, followed literally: its files are saved under
//! the names their first comment line gives, and its shell blocks run in order, in a directory
//! that looks like the project root.

use std::path::Path;

use crate::util::{outcome, root, run_episodes, scratch};

/// The fenced code blocks of one README section: (language, text).
fn blocks(readme: &str, heading: &str) -> Vec<(String, String)> {
    let start = readme.find(heading).unwrap_or_else(|| panic!("README has no {heading}"));
    let rest = &readme[start + heading.len()..];
    let section = &rest[..rest.find("\n## ").unwrap_or(rest.len())];
    let mut out = Vec::new();
    let mut lines = section.lines();
    while let Some(line) = lines.next() {
        if let Some(lang) = line.trim().strip_prefix("```") {
            let body: Vec<&str> = lines.by_ref().take_while(|l| l.trim() != "```").collect();
            out.push((lang.to_string(), body.join("\n") + "\n"));
        }
    }
    out
}

fn link(dir: &Path, name: &str) {
    std::fs::create_dir_all(dir.join(name).parent().unwrap()).unwrap();
    std::os::unix::fs::symlink(root().join(name), dir.join(name)).unwrap();
}

#[test]
fn the_plug_in_your_model_steps_work_as_written() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let dir = scratch("readme");
    for name in ["target", "policies", "flowbench.yaml", "tasks.yaml", "results/leaderboard-runs"] {
        link(&dir, name);
    }
    // The venv the tests run with (FLOWBENCH_VENV, else the project's .venv), where the README's
    // `.venv/bin/python` finds it.
    std::os::unix::fs::symlink(flowbench::sim::python::venv_dir(), dir.join(".venv")).unwrap();
    let steps = blocks(&readme, "## Plug in your model");
    assert!(steps.iter().filter(|(l, _)| l == "sh").count() >= 3, "{steps:?}");
    for (lang, text) in &steps {
        match lang.as_str() {
            "python" | "yaml" => {
                let name = text.lines().next().and_then(|l| l.strip_prefix("# ")).expect("a file block starts with `# NAME`");
                std::fs::write(dir.join(name.trim()), text).unwrap();
            }
            "sh" => {
                let out = std::process::Command::new("bash").args(["-e", "-c", text]).current_dir(&dir).output().unwrap();
                let log = String::from_utf8_lossy(&out.stderr).to_string() + &String::from_utf8_lossy(&out.stdout);
                assert!(out.status.success(), "README step failed:\n{text}\n{log}");
            }
            other => panic!("a README block in an unexpected language: {other}"),
        }
    }
    let runs = dir.join("results/runs");
    let table = std::fs::read_to_string(runs.join("my-model/table.md")).unwrap();
    assert!(table.contains("| Drawer | open (pull) | ") && table.contains("python:my_model.py:MyModel"), "{table}");
    let rank = std::fs::read_to_string(runs.join("my-model/rank.md")).unwrap();
    assert!(
        rank.starts_with("## python:my\\_model.py:MyModel") && rank.contains(" ranked on its own 2 episodes against 5 runs\n"),
        "{rank}"
    );
    let (plain, bigger, served) =
        (run_episodes(&runs.join("my-model")), run_episodes(&runs.join("my-model-3cm")), run_episodes(&runs.join("my-model-server")));
    assert!(plain.len() == 2 && bigger.len() == 2 && served.len() == 2);
    // The served model is the same model: the same episodes.
    for (a, b) in plain.iter().zip(&served) {
        assert_eq!(outcome(a), outcome(b));
    }
    // The keyword argument reached the class: a bigger step is another flow.
    assert_ne!(plain[0].ade_cm, bigger[0].ade_cm);
}
