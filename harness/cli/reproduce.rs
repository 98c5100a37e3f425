//! `flowbench reproduce`: rerun a committed run from its own config.json (or take a rerun made
//! elsewhere, `--rerun`) and compare every episode with the recorded one, timings aside
//! (docs/results.md). Exit 0 when every episode is bit-identical, 3 when the only differences are
//! floats within the tolerance or a failure message's wording, 1 on a real difference.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::Args;
use serde_json::Value;

use flowbench::config::selection::selection_diff;
use flowbench::config::{config_diff, config_hash, load_config, recorded_before_native_osc, Config, RENAMED_OSC};
use flowbench::report::reproduce::{clip, compare_episodes, counts_text, match_line, overall, Tolerance};
use flowbench::report::run_summary::{read_run, RunDir};
use flowbench::results::provenance::tasks_sha256;
use flowbench::results::record::EpisodeRecord;
use flowbench::results::store::read_episodes;
use flowbench::run::jobs::RunPlan;
use flowbench::run::runner::run;
use flowbench::spec::words::count;
use flowbench::spec::{load_tasks, Tasks};

use crate::flags::RunnerArgs;
use crate::output::outcome_line;
use crate::overrides::Overrides;

#[derive(Args)]
pub struct ReproduceArgs {
    /// The committed run's directory (config.json, summary.json, episodes.jsonl).
    run_dir: PathBuf,
    /// Comma-separated task ids to rerun (default: every task of the run).
    #[arg(long, value_delimiter = ',')]
    tasks: Option<Vec<String>>,
    /// Rerun the first N trials of each task (default: all the run's trials).
    #[arg(long)]
    trials: Option<u32>,
    /// Where the rerun goes (default: a new folder in the system's temporary directory).
    #[arg(long, conflicts_with = "rerun")]
    out: Option<PathBuf>,
    /// Compare with this finished run instead of rerunning (one made on another machine, or an
    /// earlier `reproduce --out`): its config must be the run's, its trials and tasks aside.
    #[arg(long, value_name = "DIR")]
    rerun: Option<PathBuf>,
    /// How far a float measure may differ and count as equal within tolerance: relative, with an
    /// absolute floor of the same fraction of 1 m, 100° and 20 s (docs/reproducibility.md). 0:
    /// bit for bit only.
    #[arg(long, value_name = "REL", default_value_t = Tolerance::DEFAULT_REL)]
    tolerance: f64,
    #[command(flatten)]
    runner: RunnerArgs,
}

pub fn reproduce_command(args: ReproduceArgs) -> Result<ExitCode> {
    if !(args.tolerance.is_finite() && (0.0..1.0).contains(&args.tolerance)) {
        bail!("--tolerance {}: must be at least 0 and below 1 (a relative tolerance, docs/reproducibility.md)", args.tolerance);
    }
    let tolerance = Tolerance { rel: args.tolerance };
    let committed = read_run(&args.run_dir)?;
    let saved = args.run_dir.join("config.json");
    let (recorded_cfg, recorded) = load_config(&saved, None, &[])?;
    check_config(&saved, &committed, &recorded)?;
    if let Some(n) = args.trials.filter(|n| *n > recorded_cfg.run.trials) {
        bail!("--trials {n}: the run has only {} per task, {}", count(recorded_cfg.run.trials, "trial"), args.run_dir.display());
    }
    let (rerun, out, tasks, trials) = match &args.rerun {
        Some(dir) => given_rerun(dir, &args, &saved)?,
        None => rerun_now(&args, &committed, &recorded_cfg, &saved)?,
    };
    let selected = |e: &EpisodeRecord| tasks.as_ref().is_none_or(|t| t.contains(&e.task)) && e.trial < trials;
    let committed: Vec<EpisodeRecord> = committed.episodes.into_iter().filter(|e| selected(e)).collect();
    let rerun: Vec<EpisodeRecord> = rerun.into_iter().filter(|e| selected(e)).collect();
    let matches = compare_episodes(&committed, &rerun, &tolerance);
    for m in &matches {
        println!("{}", match_line(m));
    }
    let verdict = overall(&matches);
    println!(
        "{} to {} (timings aside); {}; the rerun is in {}",
        counts_text(&matches),
        args.run_dir.display(),
        tolerance.describe(),
        out.display()
    );
    Ok(ExitCode::from(verdict.exit_code()))
}

/// What is compared: the rerun's episodes, its folder, the task ids (`None`: every task) and the
/// number of trials per task.
type Rerun = (Vec<EpisodeRecord>, PathBuf, Option<Vec<String>>, u32);

/// Reruns the committed run (its selected tasks and trials) into `--out`.
fn rerun_now(args: &ReproduceArgs, committed: &RunDir, recorded_cfg: &Config, saved: &Path) -> Result<Rerun> {
    let sets = Overrides::new().set("run.trials", args.trials).tasks(args.tasks.as_deref()).then(&[]);
    let (cfg, resolved) = load_config(saved, None, &sets)?;
    let tasks = load_tasks(&cfg.run.tasks_path())?;
    check_tasks(&args.run_dir, committed, recorded_cfg, &tasks)?;
    let out = args.out.clone().unwrap_or_else(|| std::env::temp_dir().join(format!("flowbench-reproduce-{}", std::process::id())));
    let plan = RunPlan::new(cfg, resolved, tasks, out.clone(), false)?;
    let opts = args.runner.options(Some(&plan.cfg.run))?;
    let outcome = run(&plan, &opts).with_context(|| format!("rerunning into {}", out.display()))?;
    eprintln!("{}", outcome_line(&outcome, &opts.executor));
    let rerun = read_episodes(&out.join("episodes.jsonl"))?;
    Ok((rerun, out, Some(plan.task_ids.clone()), plan.cfg.run.trials))
}

/// A finished rerun in `dir`: its config must be the committed run's but for its tasks and trials,
/// and the comparison covers what it ran (narrowed by `--tasks` and `--trials`).
fn given_rerun(dir: &Path, args: &ReproduceArgs, saved: &Path) -> Result<Rerun> {
    let read_json = |path: &Path| -> Result<Value> {
        let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
        serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))
    };
    let theirs = dir.join("config.json");
    let (committed_cfg, rerun_cfg) = (read_json(saved)?, read_json(&theirs)?);
    // A rerun of some tasks records only their definitions: each must be the committed one.
    let diff = selection_diff(&committed_cfg, &rerun_cfg);
    if !diff.is_empty() {
        let shown: Vec<String> = diff.iter().map(|d| clip(d, 120)).collect();
        bail!("--rerun {}: not a rerun of {}, its config differs ({})", dir.display(), saved.display(), shown.join(", "));
    }
    let ran_tasks: Option<Vec<String>> = serde_json::from_value(rerun_cfg["run"]["tasks"].clone()).unwrap_or(None);
    let ran_trials = rerun_cfg["run"]["trials"].as_u64().and_then(|n| u32::try_from(n).ok()).unwrap_or(u32::MAX);
    let tasks = match (args.tasks.clone(), ran_tasks) {
        (Some(mine), Some(ran)) => Some(mine.into_iter().filter(|t| ran.contains(t)).collect()),
        (mine, ran) => mine.or(ran),
    };
    let trials = args.trials.map_or(ran_trials, |n| n.min(ran_trials));
    let rerun = read_episodes(&dir.join("episodes.jsonl"))?;
    Ok((rerun, dir.to_path_buf(), tasks, trials))
}

/// The config as the current code reads it must be the config the run recorded, hash and all:
/// a key added since (with its default) or read differently is a change the rerun cannot undo.
fn check_config(saved: &Path, committed: &RunDir, recorded: &Value) -> Result<()> {
    let raw: Value = serde_json::from_str(&std::fs::read_to_string(saved).with_context(|| format!("cannot read {}", saved.display()))?)
        .with_context(|| format!("{} is not JSON", saved.display()))?;
    if recorded_before_native_osc(&raw) {
        bail!("{} cannot be reproduced as it is: {RENAMED_OSC}", saved.display());
    }
    let diff = config_diff(&raw, recorded);
    if !diff.is_empty() {
        bail!("the current code reads the run's config differently ({}); it cannot reproduce {}", diff.join(", "), saved.display());
    }
    let hash = config_hash(recorded);
    if hash != committed.summary.provenance.config_hash {
        bail!(
            "config.json hashes to {hash}, the summary records {}: the run's files do not belong together, {}",
            committed.summary.provenance.config_hash,
            saved.display()
        );
    }
    Ok(())
}

/// The current tasks file must define the run's tasks as the run recorded them (its tasks hash).
fn check_tasks(dir: &Path, committed: &RunDir, recorded_cfg: &Config, tasks: &Tasks) -> Result<()> {
    let Some(recorded) = &recorded_cfg.task_definitions else {
        bail!("the run's config.json records no task definitions, so its tasks cannot be checked; it predates them, {}", dir.display());
    };
    let ids: Vec<String> = recorded.tasks.iter().map(|t| t.id.to_string()).collect();
    let current = tasks.definitions(&ids);
    if tasks_sha256(&current) != committed.summary.provenance.tasks_sha256 {
        let mut diff = entry_diff("tasks", &recorded.tasks, &current.tasks, |t| t.id.as_str());
        diff.extend(entry_diff("objects", &recorded.objects, &current.objects, |o| o.id.as_str()));
        diff.extend(entry_diff("scenes", &recorded.scenes, &current.scenes, |s| s.id.as_str()));
        bail!(
            "{} no longer defines the run's tasks as it recorded them ({}); it cannot reproduce {}",
            tasks.path.display(),
            diff.join(", "),
            dir.display()
        );
    }
    Ok(())
}

/// The fields of the recorded entries that the current ones define differently, as
/// `section.id.field: old → new`, or `section.id: gone` for an entry the file no longer has.
fn entry_diff<T: serde::Serialize>(section: &str, recorded: &[T], current: &[T], id: impl Fn(&T) -> &str) -> Vec<String> {
    let as_json = |entry: &T| serde_json::to_value(entry).expect("task definitions serialise");
    let mut out = Vec::new();
    for r in recorded {
        match current.iter().find(|c| id(c) == id(r)) {
            None => out.push(format!("{section}.{}: gone", id(r))),
            Some(c) => out.extend(config_diff(&as_json(r), &as_json(c)).into_iter().map(|d| format!("{section}.{}.{d}", id(r)))),
        }
    }
    out
}
