//! `flowbench perf`: the speed and memory benchmark (docs/perf.md).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use flowbench::config::load_config;
use flowbench::run::perf::{perf, PerfPlan};
use flowbench::spec::load_tasks;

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
    let plan = PerfPlan { cfg, resolved, tasks, jobs: args.jobs, out: args.out };
    let dir = perf(&plan, &current_exe()?, progress_mode(), |run, o| summarize(run, o).map(|_| ()))?;
    eprintln!("perf: {}", dir.display());
    Ok(())
}
