//! `flowbench perf`: the speed and memory benchmark (docs/perf.md).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::{Args, Parser};

use flowbench::config::load_config;
use flowbench::perf::metrics::{ExportSpeed, EXPORT_JOBS};
use flowbench::perf::perf;
use flowbench::perf::request::PerfRequest;
use flowbench::spec::load_tasks;

use crate::export::{export, ExportArgs};
use crate::flags::{current_exe, progress_mode, project_config};
use crate::output::summarize;
use crate::overrides::Overrides;

#[derive(Args)]
pub struct PerfArgs {
    /// Trials per task (10: the full benchmark).
    #[arg(long, default_value_t = 10)]
    trials: u32,
    /// Comma-separated task ids (default: all).
    #[arg(long, value_delimiter = ',')]
    tasks: Option<Vec<String>>,
    /// The worker counts to measure, comma-separated; the speed-up compares the first two.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    jobs: Vec<u32>,
    /// The output folder (default: results/perf/<YYYY-MM-DD>-<machine>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// The base config (default: the project's flowbench.yaml).
    #[arg(long)]
    base_config: Option<PathBuf>,
}

pub fn perf_command(args: PerfArgs) -> Result<()> {
    // Always the oracle: perf measures the harness and the engine, not a model.
    let sets =
        Overrides::new().set("run.model", Some("oracle")).set("run.trials", Some(args.trials)).tasks(args.tasks.as_deref()).then(&[]);
    let (cfg, resolved) = load_config(&args.base_config.clone().unwrap_or_else(project_config), None, &sets)?;
    let tasks = load_tasks(&cfg.run.tasks_path())?;
    let plan = PerfRequest { cfg, resolved, tasks, jobs: args.jobs, out: args.out };
    let measure_export = |dir: &Path| export_speed(dir, args.tasks.as_deref(), args.base_config.as_deref());
    let dir = perf(&plan, &current_exe()?, progress_mode(), |run, o| summarize(run, o).map(|_| ()), measure_export)?;
    eprintln!("perf: {}", dir.display());
    Ok(())
}

/// `flowbench export`'s own arguments, parsed from a command line.
#[derive(Parser)]
struct ExportLine {
    #[command(flatten)]
    args: ExportArgs,
}

/// A small export shaped like `make dataset`'s: 16 training clips of each task, four scenes of
/// four clips, a shard of 16, at `EXPORT_JOBS` workers, into `dir` (replaced). A dataset's worker
/// opens each task's scene structure many times and pays its first open once, so one scene a task
/// measured mostly first opens and start-up (results/perf/2026-12-24-vm/export-shape/).
fn export_speed(dir: &Path, tasks: Option<&[String]>, base_config: Option<&Path>) -> Result<ExportSpeed> {
    let _ = std::fs::remove_dir_all(dir);
    let jobs = EXPORT_JOBS.to_string();
    let shape = ["--clips-per-task", "16", "--clips-per-scene", "4", "--clips-per-shard", "16", "--val", "0", "--test", "0"];
    let mut line: Vec<String> = std::iter::once("export").chain(shape).chain(["--jobs", &jobs]).map(String::from).collect();
    line.extend(["--out".into(), dir.display().to_string()]);
    if let Some(t) = tasks {
        line.extend(["--tasks".into(), t.join(",")]);
    }
    if let Some(c) = base_config {
        line.extend(["--base-config".into(), c.display().to_string()]);
    }
    let args = ExportLine::try_parse_from(&line).context("the perf export's arguments")?.args;
    let r = export(&args)?;
    Ok(ExportSpeed { jobs: EXPORT_JOBS, clips: r.made, wall_s: r.secs, ms_per_clip: r.times.ms_per_clip(r.made).to_vec() })
}
