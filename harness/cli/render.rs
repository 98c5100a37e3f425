//! `flowbench render`: one episode's animated GIF from the viewer camera.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Args;

use flowbench::config::tasks_of;
use flowbench::spec::seed::trial_seed;
use flowbench::spec::words::count;

use crate::flags::ConfigArgs;
use crate::overrides::Overrides;

#[derive(Args)]
pub struct RenderArgs {
    /// The task id.
    #[arg(long)]
    task: String,
    /// The trial, whose seed derives from run.seed as in `run` (this or --seed).
    #[arg(long, conflicts_with = "seed")]
    trial: Option<u32>,
    /// The episode's own seed, as episodes.jsonl records it (this or --trial).
    #[arg(long)]
    seed: Option<u64>,
    /// Flow model (run.model).
    #[arg(long)]
    model: Option<String>,
    /// Physics backend (run.backend); videos need mujoco.
    #[arg(long)]
    backend: Option<String>,
    /// joint, osc or osc-robosuite (control.controller).
    #[arg(long)]
    controller: Option<String>,
    /// The GIF to write (default: <task>-t<trial>.gif, or <task>-s<seed>.gif).
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    config: ConfigArgs,
}

pub fn render_command(args: RenderArgs) -> Result<()> {
    let flags = Overrides::new()
        .set("run.model", args.model.as_ref())
        .set("run.backend", args.backend.as_ref())
        .set("control.controller", args.controller.as_ref());
    let (cfg, _) = args.config.load(flags)?;
    // A recorded run's config.json as the config renders its episodes with its own task definitions.
    let tasks = tasks_of(&cfg)?;
    let (trial, seed, default_name) = match (args.trial, args.seed) {
        (_, Some(s)) => (0, s, format!("{}-s{s}.gif", args.task)),
        (Some(t), None) => (t, trial_seed(cfg.run.seed, &args.task, t), format!("{}-t{t}.gif", args.task)),
        (None, None) => bail!(
            "render: which episode? give --trial K (its seed derived from run.seed, as `run` does) or --seed S (an episode's own seed, as episodes.jsonl records it)"
        ),
    };
    let out = args.out.unwrap_or_else(|| PathBuf::from(default_name));
    let filmed = flowbench::episode::rollout_video::render(&cfg, &tasks, &args.task, trial, seed, &out)?;
    let r = &filmed.episode.record;
    eprintln!(
        "{} seed {seed}: {} after {} (measure {:.3} {}); {}, {} kB, {:.1} s",
        r.task,
        r.outcome_word(),
        count(r.steps as u64, "step"),
        r.measure.unwrap_or(f64::NAN),
        r.measure_unit,
        count(filmed.frames as u64, "frame"),
        filmed.gif.len().div_ceil(1024),
        r.wall_time_s
    );
    println!("{}", out.display());
    Ok(())
}
