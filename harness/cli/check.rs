//! `flowbench check`: validate a tasks file, and the config with it.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use flowbench::spec::load::load_tasks;
use flowbench::spec::words::count;

use crate::flags::ConfigArgs;
use crate::overrides::Overrides;

#[derive(Args)]
pub struct CheckArgs {
    /// The tasks file to validate.
    file: PathBuf,
    #[command(flatten)]
    config: ConfigArgs,
}

pub fn check_command(args: CheckArgs) -> Result<()> {
    let tasks = load_tasks(&args.file)?;
    args.config.load(Overrides::new())?;
    let f = &tasks.file;
    let n = |v: usize, noun| count(v as u64, noun);
    println!(
        "ok: {}, {}, {} in {}",
        n(f.tasks.len(), "task"),
        n(f.scenes.len(), "scene"),
        n(f.objects.len(), "object"),
        args.file.display()
    );
    Ok(())
}
