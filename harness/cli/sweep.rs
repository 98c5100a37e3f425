//! `flowbench sweep`: every point of a sweep file as a run directory, then the sweep's table and plots.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use flowbench::config::sweep::resolve_points;
use flowbench::report::run_summary::read_run;
use flowbench::report::sweep_table::{sweep_markdown, sweep_table, write_sweep_outputs, PointRun};
use flowbench::run::sweep::{plan_points, point_dir, run_point, PointStatus};
use flowbench::spec::sweep::load_sweep;

use crate::flags::{ConfigArgs, RunnerArgs};
use crate::interrupt::{on_interrupt, rerun_hint};
use crate::output::{outcome_line, summarize};
use crate::overrides::Overrides;

#[derive(Args)]
pub struct SweepArgs {
    /// The sweep file (sweeps/*.yaml).
    file: PathBuf,
    /// Output directory (default: results/sweeps/<name>); each point is a run directory in it.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Trials per task at every point (run.trials).
    #[arg(long)]
    trials: Option<u32>,
    /// Comma-separated task ids at every point (run.tasks).
    #[arg(long, value_delimiter = ',')]
    tasks: Option<Vec<String>>,
    #[command(flatten)]
    runner: RunnerArgs,
    #[command(flatten)]
    config: ConfigArgs,
}

pub fn sweep_command(args: SweepArgs) -> Result<()> {
    let sweep = load_sweep(&args.file)?;
    let sets = args.config.sets(Overrides::new().set("run.trials", args.trials).tasks(args.tasks.as_deref()));
    let points = resolve_points(&sweep, &args.config.base_config(), args.config.config.as_deref(), &sets)?;
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from("results/sweeps").join(&sweep.file.name));
    // One executor for the whole sweep: the flags', else the first point's `run` keys.
    let opts = args.runner.options(points.first().map(|p| &p.cfg.run))?;
    let n = points.len();
    on_interrupt(rerun_hint());
    for (index, (p, plan)) in points.iter().zip(&plan_points(&points, &out)?).enumerate() {
        let what = match run_point(p, plan, &opts)? {
            PointStatus::Finished => "already finished, skipped".to_string(),
            PointStatus::Ran(o) => {
                let (rs, _) = summarize(plan, &o).with_context(|| format!("point `{}`", p.point.label))?;
                let overall = &rs.summary.overall;
                format!("{}, success {}/{}", outcome_line(&o, &opts.executor), overall.successes, overall.trials)
            }
        };
        eprintln!("[point {}/{n}] {}: {what}", index + 1, p.point.label);
    }
    let runs = points
        .iter()
        .map(|p| {
            let run = read_run(&point_dir(&out, p))?;
            Ok(PointRun { label: p.point.label.clone(), variant: p.point.variant.clone(), grid: p.point.grid.clone(), run })
        })
        .collect::<Result<Vec<_>>>()?;
    let table = sweep_table(&sweep.file.name, &runs)?;
    let files = write_sweep_outputs(&out, &table)?;
    println!("{}", sweep_markdown(&table));
    let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
    eprintln!("written: {}", names.join(", "));
    Ok(())
}
