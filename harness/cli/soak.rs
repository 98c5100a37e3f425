//! `flowbench soak`: a worker's memory over several hundred episodes (docs/perf.md, "Soak").

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;

use flowbench::config::load_config;
use flowbench::episode::unsupported::unsupported_tasks;
use flowbench::perf::host::{load_1m, machine};
use flowbench::report::soak::write_soak;
use flowbench::results::provenance::{cpu_name, unix_now, utc_timestamp};
use flowbench::run::jobs::RunPlan;
use flowbench::run::runner::{run, Executor, RunOptions, RunOutcome};
use flowbench::spec::load_tasks;
use flowbench::spec::words::count;

use crate::flags::{current_exe, progress_mode, project_config};
use crate::output::summarize;
use crate::overrides::Overrides;

#[derive(Args)]
pub struct SoakArgs {
    /// Physics backend.
    #[arg(long, value_parser = ["mujoco", "sapien"])]
    backend: String,
    /// Episodes per worker (at least 40: a warm-up of 20 and a last window of 20).
    #[arg(long, default_value_t = 300, value_parser = clap::value_parser!(u32).range(40..))]
    episodes: u32,
    /// Worker processes.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    jobs: u32,
    /// The output folder (default: results/soak/<YYYY-MM-DD>-<machine>/<backend>); its run goes
    /// to a new `run/` inside it.
    #[arg(long)]
    out: Option<PathBuf>,
    /// The base config (default: the project's flowbench.yaml).
    #[arg(long)]
    base_config: Option<PathBuf>,
}

/// Exit 1 when a worker grew more than the target after its warm-up.
pub fn soak_command(args: SoakArgs) -> Result<std::process::ExitCode> {
    let base = args.base_config.clone().unwrap_or_else(project_config);
    let first = Overrides::new().set("run.model", Some("oracle")).set("run.backend", Some(&args.backend)).then(&[]);
    let (cfg, _) = load_config(&base, None, &first)?;
    let tasks = load_tasks(&cfg.run.tasks_path())?;
    let ids: Vec<String> = tasks.ids().into_iter().map(String::from).collect();
    let runnable = ids.len() - unsupported_tasks(&tasks, &ids, &cfg).len();
    // Enough trials of every task for `episodes` on each worker.
    let trials = (args.episodes * args.jobs).div_ceil(runnable as u32);
    let sets =
        Overrides::new().set("run.model", Some("oracle")).set("run.backend", Some(&args.backend)).set("run.trials", Some(trials)).then(&[]);
    let (cfg, resolved) = load_config(&base, None, &sets)?;
    let out = args.out.unwrap_or_else(|| default_soak_dir(&args.backend));
    let run_dir = out.join("run");
    if run_dir.exists() {
        bail!("{} exists: a soak measures a whole run from its first episode; remove it or pick another --out", run_dir.display());
    }
    std::fs::create_dir_all(&out).with_context(|| format!("cannot make {}", out.display()))?;
    let mut plan = RunPlan::new(cfg, resolved, tasks, run_dir, false)?;
    plan.interleaved = true;
    let started = unix_now();
    let load_before = load_1m();
    let opts = RunOptions {
        jobs: args.jobs as usize,
        exe: current_exe()?,
        progress: progress_mode(),
        executor: Executor::Local,
        worker_env: Vec::new(),
        template_prepass: true,
    };
    let outcome = run(&plan, &opts).with_context(|| format!("the soak run, {}", plan.out.display()))?;
    summarize(&plan, &outcome)?;
    let context = context_lines(&plan, runnable, &outcome, args.jobs, started, load_before);
    let traces = write_soak(&out, &args.backend, &outcome.memory, &context)?;
    eprintln!("soak: {}", out.join("soak.md").display());
    let grew = traces.iter().filter_map(|t| t.growth()).any(|g| !g.met());
    Ok(if grew { std::process::ExitCode::from(1) } else { std::process::ExitCode::SUCCESS })
}

/// results/soak/<YYYY-MM-DD>-<machine>/<backend>.
fn default_soak_dir(backend: &str) -> PathBuf {
    PathBuf::from("results/soak").join(format!("{}-{}", &utc_timestamp(unix_now())[..10], machine())).join(backend)
}

/// What ran, where and when: the lines above soak.md's table.
fn context_lines(plan: &RunPlan, runnable: usize, o: &RunOutcome, jobs: u32, started: u64, load_before: f64) -> Vec<String> {
    vec![
        format!(
            "The oracle, {runnable} tasks × {} trials in turn (trial after trial), on {} ({}), from {}.",
            plan.cfg.run.trials,
            count(u64::from(jobs), "worker"),
            cpu_name(),
            utc_timestamp(started)
        ),
        format!(
            "{} in {:.0} s of wall time, {:.2} cores used; 1-minute load {load_before:.1} before, {:.1} after.",
            count(o.ran as u64, "episode"),
            o.wall_s,
            o.worker_cpu_s / o.wall_s,
            load_1m()
        ),
        "Its episodes, summary and config are in `run/`.".to_string(),
    ]
}
