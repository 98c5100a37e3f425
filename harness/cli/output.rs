//! What the commands print besides the reports themselves: a run's one-line account, and the
//! report files written with their Markdown on stdout.

use std::path::Path;

use anyhow::{Context, Result};

use flowbench::report::run_summary::{write_summary, RunSummary};
use flowbench::results::store::write_whole;
use flowbench::run::jobs::RunPlan;
use flowbench::run::runner::{Executor, RunOutcome};
use flowbench::sim::mujoco::SceneCounts;
use flowbench::spec::words::count;

/// How many episodes ran, where, and at what cost, in one line.
pub fn outcome_line(o: &RunOutcome, executor: &Executor) -> String {
    let restarts: usize = o.workers.iter().map(|w| w.restarts).sum();
    let replaced: usize = o.workers.iter().map(|w| w.memory_replacements).sum();
    let rss = o.workers.iter().map(|w| w.peak_rss_kb).max().unwrap_or(0) as f64 / 1024.0;
    // Ray restarts lost workers itself (its retries), out of this process's sight.
    let (on, restarts) = match executor {
        Executor::Local => {
            let mut said = format!("{}, ", count(restarts as u64, "worker restart"));
            if replaced > 0 {
                said += &format!("{replaced} replaced over run.max_worker_rss_mb, ");
            }
            (count(o.workers.len() as u64, "worker"), said)
        }
        Executor::Ray { address } => {
            (format!("the Ray cluster at {}", address.as_deref().unwrap_or("RAY_ADDRESS or this machine's")), String::new())
        }
    };
    let ran = count(o.ran as u64, "episode");
    format!("{ran} in {:.1} s on {on} ({} already recorded, {restarts}peak RSS per worker {rss:.0} MB)", o.wall_s, o.skipped)
}

/// How the run's MuJoCo scenes were made: the template pre-pass, and the workers' own counts
/// (compiled, loaded from a template, edited from a kept model); None for a run that made none.
pub fn templates_line(o: &RunOutcome) -> Option<String> {
    let mut scenes = SceneCounts::default();
    o.workers.iter().for_each(|w| scenes.add(w.scenes));
    let workers = format!("the workers compiled {}, loaded {}, edited {}", scenes.compiled, scenes.loaded, scenes.edited);
    match &o.prepass {
        Some(p) => Some(format!("{}; {workers}", p.line())),
        None if scenes != SceneCounts::default() => Some(format!("scene templates: no pre-pass; {workers}")),
        None => None,
    }
}

/// Writes the summary files of a run that has run (summary.json, table.md, table.csv); returns
/// the summary and table.md's text.
pub fn summarize(plan: &RunPlan, o: &RunOutcome) -> Result<(RunSummary, String)> {
    Ok(write_summary(&plan.out, o.provenance.clone(), &o.na_tasks, plan.cfg.control.controller.as_str())?)
}

/// Writes `text` to stdout; a reader that has gone (`flowbench list | head`) is no error: the
/// rest is not wanted. `print!` would panic on the broken pipe instead.
pub fn print_out(text: &str) -> Result<()> {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e).context("cannot write to stdout"),
        _ => Ok(()),
    }
}

/// Prints a report's Markdown and writes it, with its other forms, into `out`.
pub fn write_report(out: &Path, md: &str, files: [(&str, String); 2]) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    for (name, text) in &files {
        let path = out.join(name);
        write_whole(&path, text).with_context(|| format!("cannot write {}", path.display()))?;
    }
    println!("{md}");
    eprintln!("written: {}, {}", out.join(files[0].0).display(), out.join(files[1].0).display());
    Ok(())
}
