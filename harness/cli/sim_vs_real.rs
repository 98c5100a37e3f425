//! `flowbench sim-vs-real`: simulated success against the paper's real-robot results, per task and
//! for its augmentation ablation; writes report.md and report.json (docs/baseline.md).

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Args;

use flowbench::report::paper::PAPER_ABLATION;
use flowbench::report::run_summary::read_run;
use flowbench::report::sim_vs_real::{ablation, ablation_md, task_agreement, task_agreement_md};

use crate::output::write_report;

#[derive(Args)]
pub struct SimVsRealArgs {
    /// Runs over the paper's tasks, each set against the paper's 18 per-task rates.
    #[arg(long = "tasks-run", value_name = "RUN")]
    tasks_runs: Vec<PathBuf>,
    /// A folder with one run per ablation variant, named full, no-rebalance, no-hma, no-qps
    /// (a sweep's output), on the same trial seeds.
    #[arg(long, value_name = "DIR")]
    ablation: Option<PathBuf>,
    /// Where report.md and report.json go.
    #[arg(long, default_value = "results/sim-vs-real")]
    out: PathBuf,
}

pub fn sim_vs_real_command(args: SimVsRealArgs) -> Result<()> {
    if args.tasks_runs.is_empty() && args.ablation.is_none() {
        bail!("nothing to report: give --tasks-run RUN and/or --ablation DIR");
    }
    let mut md = String::from("# Simulation against the real robot\n\n");
    let agreements = args.tasks_runs.iter().map(|d| Ok(task_agreement(&read_run(d)?))).collect::<Result<Vec<_>>>()?;
    if !agreements.is_empty() {
        md.push_str("## Per task: simulated success against the paper's real-robot rates\n\n");
        agreements.iter().for_each(|a| md.push_str(&task_agreement_md(a)));
    }
    let mut tasks = Vec::new();
    if let Some(dir) = &args.ablation {
        let mut runs = BTreeMap::new();
        for row in PAPER_ABLATION {
            let run_dir = dir.join(row.variant);
            if !run_dir.join("summary.json").is_file() {
                bail!("{}: no finished run of variant `{}` ({})", run_dir.display(), row.variant, row.what);
            }
            runs.insert(row.variant.to_string(), read_run(&run_dir)?);
        }
        tasks = ablation(&runs)?;
        md.push_str("## The paper's augmentation ablation\n\n");
        md.push_str(&ablation_md(&tasks));
    }
    let json = serde_json::json!({"tasks": agreements, "ablation": tasks});
    write_report(&args.out, &md, [("report.md", md.clone()), ("report.json", serde_json::to_string_pretty(&json)? + "\n")])
}
