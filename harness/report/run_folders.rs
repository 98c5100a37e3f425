//! Finding finished runs among the paths a report is given, and saying why each other folder met
//! on the way was passed over, so that nothing is left off a board without a word.

use std::path::{Path, PathBuf};

/// A folder that is not on the board, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Skipped {
    pub dir: PathBuf,
    pub why: String,
}

/// The finished runs among the paths, sorted, and the folders passed over.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Found {
    pub runs: Vec<PathBuf>,
    pub skipped: Vec<Skipped>,
}

fn is_run(dir: &Path) -> bool {
    dir.join("summary.json").is_file()
}

/// The episodes a run's `episodes.jsonl` holds (its lines that are not blank).
fn episode_lines(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("episodes.jsonl")).map(|t| t.lines().filter(|l| !l.trim().is_empty()).count()).unwrap_or(0)
}

/// Why the folder `dir`, which has no summary.json, is not a run on the board.
pub fn why_skipped(dir: &Path) -> String {
    let runs_inside = std::fs::read_dir(dir).map(|rd| rd.flatten().filter(|e| is_run(&e.path())).count()).unwrap_or(0);
    if runs_inside > 0 {
        return format!(
            "no summary.json: a folder of {runs_inside} run{} two levels down (only one level is searched); name it on the command line to include them",
            if runs_inside == 1 { "" } else { "s" }
        );
    }
    if dir.join("episodes.jsonl").is_file() || dir.join("config.json").is_file() {
        let n = episode_lines(dir);
        return format!(
            "no summary.json: a run that did not finish ({n} episode{} recorded); `flowbench run --resume {}` finishes it",
            if n == 1 { "" } else { "s" },
            dir.display()
        );
    }
    "no summary.json: not a run directory".to_string()
}

/// Each path is a run (it has summary.json) or a folder searched one level down; every folder
/// met one level down that is not a run is `skipped`, with why. Hidden folders (`.name`) are
/// passed over without a word. Sorted, so a board does not depend on the file system's order.
pub fn find_runs(paths: &[PathBuf]) -> Found {
    let mut found = Found::default();
    for p in paths {
        if is_run(p) {
            found.runs.push(p.clone());
            continue;
        }
        let Ok(rd) = std::fs::read_dir(p) else { continue };
        let hidden = |d: &Path| d.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.'));
        for d in rd.flatten().map(|e| e.path()).filter(|d| d.is_dir() && !hidden(d)) {
            if is_run(&d) {
                found.runs.push(d);
            } else {
                found.skipped.push(Skipped { why: why_skipped(&d), dir: d });
            }
        }
    }
    found.runs.sort();
    found.runs.dedup();
    found.skipped.sort_by(|a, b| a.dir.cmp(&b.dir));
    found.skipped.dedup();
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_folder_without_a_summary_gets_a_line_saying_why() {
        let d = std::env::temp_dir().join(format!("flowbench-run-folders-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        let mk = |rel: &str, files: &[(&str, &str)]| {
            std::fs::create_dir_all(d.join(rel)).unwrap();
            for (name, text) in files {
                std::fs::write(d.join(rel).join(name), text).unwrap();
            }
        };
        mk("a-done", &[("summary.json", "{}")]);
        mk("b-unfinished", &[("config.json", "{}"), ("episodes.jsonl", "{}\n{}\n\n")]);
        mk("c-sweep/p1", &[("summary.json", "{}")]);
        mk("c-sweep/p2", &[("summary.json", "{}")]);
        mk("d-empty", &[]);
        mk(".git", &[]);
        std::fs::write(d.join("plot.svg"), "<svg/>").unwrap();
        let found = find_runs(&[d.clone(), d.join("a-done")]);
        assert_eq!(found.runs, [d.join("a-done")]);
        let lines: Vec<(String, &str)> =
            found.skipped.iter().map(|s| (s.dir.file_name().unwrap().to_string_lossy().into_owned(), s.why.as_str())).collect();
        let b = d.join("b-unfinished").display().to_string();
        assert_eq!(
            lines,
            [
                ("b-unfinished".to_string(), format!("no summary.json: a run that did not finish (2 episodes recorded); `flowbench run --resume {b}` finishes it").as_str()),
                ("c-sweep".to_string(), "no summary.json: a folder of 2 runs two levels down (only one level is searched); name it on the command line to include them"),
                ("d-empty".to_string(), "no summary.json: not a run directory"),
            ]
        );
        std::fs::remove_dir_all(&d).unwrap();
    }
}
