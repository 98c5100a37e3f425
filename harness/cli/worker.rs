//! `flowbench worker`, `flowbench slot` and `flowbench prepare-templates`: the processes the
//! driver and a Ray task start (hidden).

use anyhow::{Context, Result};
use clap::Args;

use crate::flags::current_exe;

/// No flags: the driver starts it tied to its own thread (`child::die_with_spawner`).
#[derive(Args)]
pub struct WorkerArgs {}

#[derive(Args)]
pub struct SlotArgs {
    /// The process that started it: the slot ends when it does.
    #[arg(long)]
    parent_pid: u32,
}

/// Episodes over a stdin/stdout protocol, until the driver closes stdin or ends.
pub fn worker_command(_args: WorkerArgs) -> Result<()> {
    // Before any thread starts: glibc fixes its arena cap when a thread first needs one.
    flowbench::run::malloc::limit_arenas(flowbench::run::malloc::WORKER_ARENAS);
    // Then: nothing a plugin prints may reach the protocol.
    let mut proto = flowbench::run::worker::protect_stdout().context("setting up the worker's protocol")?;
    flowbench::run::worker::serve(std::io::stdin().lock(), &mut proto)?;
    Ok(())
}

/// A worker's supervisor inside a Ray task: jobs on stdin, records on stdout.
pub fn slot_command(args: SlotArgs) -> Result<()> {
    flowbench::child::die_with_parent(args.parent_pid);
    let mut out = std::io::stdout().lock();
    flowbench::run::slot::serve_slot(std::io::BufReader::new(std::io::stdin()), &mut out, current_exe()?)?;
    Ok(())
}

/// No flags: the driver starts it tied to its own thread, the scenes on stdin.
#[derive(Args)]
pub struct PrepareTemplatesArgs {}

/// The scene-template pre-pass's child (`sim::mujoco::prepass`): one answer on stdout, then exit.
pub fn prepare_templates_command(_args: PrepareTemplatesArgs) -> Result<()> {
    // Nothing Python prints may reach the answer.
    let mut out = flowbench::run::worker::protect_stdout().context("setting up the pre-pass's answer")?;
    flowbench::sim::mujoco::serve_prepass(std::io::stdin().lock(), &mut out)?;
    Ok(())
}
