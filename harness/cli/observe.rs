//! `flowbench observe`: what a model is handed at one episode's first model call, and the
//! oracle's flow for it, as an npz (the Python API's `flowbench.observe` reads it).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use flowbench::config::tasks_of;
use flowbench::episode::first_call::{first_call, write_first_call};

use crate::flags::ConfigArgs;
use crate::overrides::Overrides;

#[derive(Args)]
pub struct ObserveArgs {
    /// The task id.
    #[arg(long)]
    task: String,
    /// The trial, whose seed derives from run.seed as in `run`.
    #[arg(long, default_value_t = 0)]
    trial: u32,
    /// Base seed (run.seed), as `run --seed`.
    #[arg(long)]
    seed: Option<u64>,
    /// Physics backend (run.backend).
    #[arg(long)]
    backend: Option<String>,
    /// joint, osc or osc-robosuite (control.controller).
    #[arg(long)]
    controller: Option<String>,
    /// Observe as for a model whose `needs_rgb` is False: no colour render, no `rgb` array.
    #[arg(long)]
    no_rgb: bool,
    /// The npz to write (default: <task>-t<trial>-observed.npz).
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    config: ConfigArgs,
}

pub fn observe_command(args: ObserveArgs) -> Result<()> {
    let flags = Overrides::new()
        .set("run.seed", args.seed)
        .set("run.backend", args.backend.as_ref())
        .set("control.controller", args.controller.as_ref());
    let (cfg, _) = args.config.load(flags)?;
    let tasks = tasks_of(&cfg)?;
    let call = first_call(&cfg, &tasks, &args.task, args.trial, !args.no_rgb)?;
    let out = args.out.unwrap_or_else(|| PathBuf::from(format!("{}-t{}-observed.npz", args.task, args.trial)));
    write_first_call(&out, &call)?;
    let i = &call.inputs;
    eprintln!(
        "{} #{} step {}: {} scene points, {} query points, \"{}\", horizon {}, {}×{} image",
        call.task,
        call.trial,
        call.step,
        i.scene.len() / 6,
        i.query.len() / 3,
        i.instruction,
        i.horizon,
        i.camera.width,
        i.camera.height
    );
    println!("{}", out.display());
    Ok(())
}
