//! The flag groups several subcommands share: the config files and `--set`s, and how episodes
//! are carried out (`--jobs`, `--executor`, `--ray-address`).

use std::io::IsTerminal;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use serde_json::Value;

use flowbench::config::run::RunConfig;
use flowbench::config::{load_config_flagged, Config};
use flowbench::run::progress::ProgressMode;
use flowbench::run::runner::{default_jobs, Executor, RunOptions};
use flowbench::sim::python::project_root;

use crate::overrides::Overrides;

#[derive(Args)]
pub struct ConfigArgs {
    /// A YAML file merged over flowbench.yaml.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override one config key, e.g. `--set policy.beta=1` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// The base config (default: the project's flowbench.yaml, docs/install.md).
    #[arg(long)]
    base_config: Option<PathBuf>,
}

impl ConfigArgs {
    /// The overrides of the command's flags, then the `--set`s: the `--set` list to load with.
    pub fn sets(&self, flags: Overrides) -> Vec<String> {
        flags.then(&self.sets)
    }

    /// The config the files, the command's `flags` and the `--set`s make, with its resolved tree.
    /// A bad value of one of the command's flags is reported as that flag.
    pub fn load(&self, flags: Overrides) -> Result<(Config, Value)> {
        self.load_over(&self.base_config(), flags)
    }

    /// `--base-config`, else the project's flowbench.yaml.
    pub fn base_config(&self) -> PathBuf {
        self.base_config.clone().unwrap_or_else(project_config)
    }

    /// [`Self::load`] over another base config (a run's saved config.json).
    pub fn load_over(&self, base: &std::path::Path, flags: Overrides) -> Result<(Config, Value)> {
        let (sets, flagged) = flags.then_flagged(&self.sets);
        Ok(load_config_flagged(base, self.config.as_deref(), &sets, &flagged)?)
    }
}

/// How episodes are carried out, for `run` and `sweep` alike (none of it changes the results).
#[derive(Args)]
pub struct RunnerArgs {
    /// Worker processes (default: the number of cores). Results do not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub jobs: Option<u32>,
    /// Where the episodes run: local (--jobs worker processes) or ray (one task per episode on a
    /// Ray cluster). Default: run.executor. Results do not depend on it.
    #[arg(long, value_parser = ["local", "ray"])]
    pub executor: Option<String>,
    /// The Ray cluster, HOST:PORT. Default: run.ray_address, else RAY_ADDRESS, else the cluster
    /// started on this machine.
    #[arg(long, value_name = "ADDR")]
    pub ray_address: Option<String>,
}

impl RunnerArgs {
    /// The options, with the executor of the flags, else of the config's `run` keys (`run`).
    pub fn options(&self, run: Option<&RunConfig>) -> Result<RunOptions> {
        let configured = run.map(Executor::of).unwrap_or(Executor::Local);
        let executor = match (self.executor.as_deref(), configured) {
            (Some("ray"), _) | (None, Executor::Ray { .. }) => {
                Executor::Ray { address: self.ray_address.clone().or_else(|| run.and_then(|r| r.ray_address.clone())) }
            }
            _ => Executor::Local,
        };
        // An address with the local executor is almost surely a forgotten `--executor ray`.
        if self.ray_address.is_some() && matches!(executor, Executor::Local) {
            bail!("--ray-address needs --executor ray (or run.executor: ray); the local executor uses no cluster");
        }
        Ok(RunOptions {
            jobs: self.jobs.map_or_else(default_jobs, |j| j as usize),
            exe: current_exe()?,
            progress: progress_mode(),
            executor,
            worker_env: Vec::new(),
            template_prepass: true,
        })
    }
}

/// The project's own flowbench.yaml, at the project root (docs/install.md, "Which paths are whose"), wherever the
/// command runs.
pub fn project_config() -> PathBuf {
    project_root().join("flowbench.yaml")
}

/// This executable, which the workers run as `flowbench worker`.
pub fn current_exe() -> Result<PathBuf> {
    std::env::current_exe().context("locating the flowbench executable for the workers")
}

/// The bar on a terminal, plain lines in CI (stdout or stderr redirected).
pub fn progress_mode() -> ProgressMode {
    if std::io::stdout().is_terminal() && std::io::stderr().is_terminal() {
        ProgressMode::Bar
    } else {
        ProgressMode::Lines
    }
}
