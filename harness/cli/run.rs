//! `flowbench run`: tasks × trials into a run directory, resumable.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use serde_json::Value;

use flowbench::config::{config_diff, load_config, recorded_before_native_osc, Config, RENAMED_OSC};
use flowbench::judge::failure::FailureLabel;
use flowbench::report::model_errors::{distinct_reasons, reason_lines, Reason};
use flowbench::results::provenance::utc_timestamp;
use flowbench::results::store::read_episodes;
use flowbench::run::jobs::RunPlan;
use flowbench::run::runner::run;
use flowbench::spec::load_tasks;

use crate::caller::Caller;
use crate::flags::{ConfigArgs, RunnerArgs};
use crate::interrupt::{on_interrupt, resume_hint};
use crate::output::{outcome_line, summarize, templates_line};
use crate::overrides::Overrides;

#[derive(Args)]
pub struct RunArgs {
    /// Physics backend (run.backend).
    #[arg(long)]
    backend: Option<String>,
    /// Flow model (run.model): oracle, null, reversed, noisy:sigma=2,…, python:PATH.py:Class,
    /// python:package.module:Class, or server:http://127.0.0.1:PORT.
    #[arg(long)]
    model: Option<String>,
    /// Trials per task (run.trials).
    #[arg(long)]
    trials: Option<u32>,
    /// Comma-separated task ids (default: all).
    #[arg(long, value_delimiter = ',')]
    tasks: Option<Vec<String>>,
    /// Base seed (run.seed).
    #[arg(long)]
    seed: Option<u64>,
    /// How the arm executes a plan: joint, osc or osc-robosuite (control.controller).
    #[arg(long)]
    controller: Option<String>,
    /// Output directory (default: results/runs/<time>-<backend>-<model>).
    #[arg(long, conflicts_with = "resume")]
    out: Option<PathBuf>,
    /// Continue the run in DIR: skip its recorded episodes. Other flags may only repeat its
    /// config, but for --trials, which may top the run up to more trials.
    #[arg(long, value_name = "DIR")]
    resume: Option<PathBuf>,
    /// With --resume: run again the episodes recorded with this failure label (model_error,
    /// sim_crash, timeout_wall, ...), replacing their records.
    #[arg(long, value_name = "LABEL", requires = "resume")]
    rerun: Option<FailureLabel>,
    /// Rollout videos in DIR/videos/: none, failures (failed episodes re-run filmed) or all (run.videos).
    #[arg(long, value_name = "none|failures|all")]
    videos: Option<String>,
    /// The Python a sealed plugin runs in (flow.sealed_python): your own environment's, with
    /// numpy in it (default: flowbench's venv). Not recorded: give it again to --resume.
    #[arg(long, value_name = "PATH")]
    sealed_python: Option<PathBuf>,
    /// Who starts the run, for the advice it prints (how to resume): cli, or python
    /// (flowbench.evaluate, which passes it).
    #[arg(long, value_enum, default_value_t = Caller::Cli)]
    caller: Caller,
    #[command(flatten)]
    runner: RunnerArgs,
    #[command(flatten)]
    config: ConfigArgs,
}

impl RunArgs {
    /// The config keys the run's own flags stand for.
    fn overrides(&self) -> Overrides {
        Overrides::new()
            .set("run.backend", self.backend.as_ref())
            .set("run.model", self.model.as_ref())
            .set("run.trials", self.trials)
            .set("run.seed", self.seed)
            .set("control.controller", self.controller.as_ref())
            .set("run.videos", self.videos.as_ref())
            .path("flow.sealed_python", self.sealed_python.as_deref())
            .tasks(self.tasks.as_deref())
    }
}

pub fn run_command(args: RunArgs) -> Result<()> {
    let (cfg, resolved, out, top_up) = match &args.resume {
        Some(dir) => resumed_config(&args, dir)?,
        None => {
            let (cfg, resolved) = args.config.load(args.overrides())?;
            let out = args.out.clone().unwrap_or_else(|| default_out(&cfg));
            (cfg, resolved, out, false)
        }
    };
    let tasks = load_tasks(&cfg.run.tasks_path())?;
    let mut plan = RunPlan::new(cfg, resolved, tasks, out.clone(), args.resume.is_some())?;
    plan.top_up = top_up;
    plan.rerun = args.rerun;
    let opts = args.runner.options(Some(&plan.cfg.run))?;
    on_interrupt(resume_hint(&out, args.caller));
    let outcome = run(&plan, &opts).with_context(|| format!("running into {}", out.display()))?;
    let (rs, table) = summarize(&plan, &outcome).with_context(|| format!("running into {}", out.display()))?;
    println!("{table}");
    eprintln!("{}", outcome_line(&outcome, &opts.executor));
    if let Some(line) = templates_line(&outcome) {
        eprintln!("{line}");
    }
    eprintln!("results: {}", out.display());
    let overall = &rs.summary.overall;
    let reasons = model_error_reasons(&out);
    if !reasons.is_empty() {
        let all_in = out.join("episodes.jsonl").display().to_string();
        reason_lines(&reasons, overall.trials as usize, "episode", &all_in).iter().for_each(|l| eprintln!("{l}"));
    }
    if overall.trials > 0 && rs.summary.model_errors == overall.trials {
        let first = reasons.first().map(|r| format!("the first said: {}", r.message));
        let first = first.unwrap_or_else(|| format!("see {}", out.join("episodes.jsonl").display()));
        bail!("every episode ({}) ended as model_error: the model never gave a usable flow; {first}", overall.trials);
    }
    Ok(())
}

/// The distinct messages of the run's model errors, so that the terminal shows why the model
/// failed (the table only counts them).
fn model_error_reasons(dir: &std::path::Path) -> Vec<Reason> {
    let episodes = read_episodes(&dir.join("episodes.jsonl")).unwrap_or_default();
    let errors = episodes.iter().filter(|r| r.failure == Some(FailureLabel::ModelError));
    distinct_reasons(errors.filter_map(|r| Some((format!("{} #{}", r.task, r.trial), r.message.as_deref()?))))
}

/// The config of the run in `dir`: its saved config.json, which the flags may only repeat, or
/// top up to more trials (`--trials N`, N above the recorded count: returned `true`).
fn resumed_config(args: &RunArgs, dir: &std::path::Path) -> Result<(Config, Value, PathBuf, bool)> {
    let resume = args.caller.resume();
    let saved = dir.join("config.json");
    if !saved.is_file() {
        bail!("{resume}: no run to resume (no config.json) in {}", dir.display());
    }
    let raw: Value = serde_json::from_str(&std::fs::read_to_string(&saved).with_context(|| format!("cannot read {}", saved.display()))?)
        .with_context(|| format!("{} is not JSON", saved.display()))?;
    if recorded_before_native_osc(&raw) {
        bail!("{resume}: {RENAMED_OSC} into a new folder, {}", dir.display());
    }
    let (old_cfg, old) = load_config(&saved, None, &[])?;
    let (cfg, new) = args.config.load_over(&saved, args.overrides())?;
    let (was, now) = (old_cfg.run.trials, cfg.run.trials);
    if now < was {
        let trials = args.caller.trials(now);
        bail!("{resume}: {trials} is fewer than the run's {was}; a run can be topped up, not cut down, {}", dir.display());
    }
    // Everything but the trial count must be the run's own.
    let mut same_trials = new.clone();
    same_trials["run"]["trials"] = old["run"]["trials"].clone();
    let diff = config_diff(&old, &same_trials);
    if !diff.is_empty() {
        bail!(
            "{resume}: {} change the run's config ({}); resume without them, or start a new run, {}",
            args.caller.flags(),
            diff.join(", "),
            dir.display()
        );
    }
    // The saved tree as it is, unless the trial count grows (then config.json is rewritten).
    let top_up = now > was;
    Ok((cfg, if top_up { new } else { old }, dir.to_path_buf(), top_up))
}

/// results/runs/<UTC time>-<backend>-<model label, made path-safe>.
fn default_out(cfg: &Config) -> PathBuf {
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    let stamp = utc_timestamp(now).replace([':', '-'], "");
    let model: String = cfg.run.model.label().chars().map(|c| if c.is_alphanumeric() || "=.-".contains(c) { c } else { '_' }).collect();
    PathBuf::from("results/runs").join(format!("{stamp}-{}-{}", cfg.run.backend, model.chars().take(60).collect::<String>()))
}
