//! `flowbench doctor`: whether this install can run episodes (harness/sim/doctor.rs's checks, then
//! a sealed plugin's Python, harness/flow/sealed_check.rs: `--sealed-python`'s, else the venv's),
//! one line per check with the versions, exit 1 when any fails; `--paths` prints only where the
//! install finds its files (the Python API reads them).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use flowbench::config::load_config;
use flowbench::flow::sealed::Interpreter;
use flowbench::flow::sealed_check::sealed_check;
use flowbench::sim::doctor::checks;
use flowbench::sim::python::{project_root, venv_dir};

use crate::flags::{current_exe, project_config};

#[derive(Args)]
pub struct DoctorArgs {
    /// Print only the paths: the binary, the project root, its config and tasks, the venv.
    #[arg(long)]
    paths: bool,
    /// The Python to check as a sealed plugin's (flow.sealed_python): it starts, has numpy, and
    /// loads an example plugin through flowbench's plugin interface. Default: the venv's.
    #[arg(long, value_name = "PATH")]
    sealed_python: Option<PathBuf>,
}

pub fn doctor_command(args: DoctorArgs) -> Result<ExitCode> {
    if args.paths {
        print!("{}", paths()?);
        return Ok(ExitCode::SUCCESS);
    }
    println!("flowbench {} ({})", env!("CARGO_PKG_VERSION"), current_exe()?.display());
    let named = args.sealed_python.map(|p| std::path::absolute(&p).unwrap_or(p));
    let mut all = checks();
    all.push(sealed_check(&Interpreter::of(named.as_deref())));
    for c in &all {
        println!("{:<5} {:<10} {}", if c.ok { "ok" } else { "FAIL" }, c.name, c.detail);
    }
    let failed = all.iter().filter(|c| !c.ok).count();
    if failed > 0 {
        eprintln!("doctor: {failed} of {} checks failed (docs/install.md)", all.len());
        return Ok(ExitCode::from(1));
    }
    println!("doctor: all {} checks passed", all.len());
    Ok(ExitCode::SUCCESS)
}

/// `name: path` lines, one per path.
fn paths() -> Result<String> {
    let venv = venv_dir();
    let (cfg, _) = load_config(&project_config(), None, &[])?;
    let lines = [
        ("binary", current_exe()?),
        ("root", project_root()),
        ("config", project_config()),
        ("tasks", cfg.run.tasks_path()),
        ("venv", venv.clone()),
        ("python", venv.join("bin/python")),
    ];
    Ok(lines.iter().map(|(k, p)| format!("{k}: {}\n", p.display())).collect())
}
