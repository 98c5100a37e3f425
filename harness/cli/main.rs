//! The flowbench command line: `run` the benchmark (resumable, on N worker processes), `list`
//! the tasks, `models` the model kinds, `doctor` the install, `check` a tasks file, `compare` two runs, `sweep` a grid or variants of config
//! keys, `gate` a run against a baseline, `leaderboard`, `observe` a model's first call, `render` one episode's video, `perf` the
//! speed benchmark, `reproduce` a committed run; `worker` and `slot` are the drivers' own. Exit
//! codes: 0 ok, 1 the gate found a regression or a rerun differs for real, 2 an error, 3 a rerun
//! equal only within tolerance (or in a failure message's wording).
//!
//! This file only parses and dispatches: each subcommand's flags and handler are in a file of
//! their own beside it (docs/cli.md).

mod caller;
mod check;
mod compare;
mod doctor;
mod export;
mod flags;
mod gate;
mod interrupt;
mod leaderboard;
mod list;
mod models;
mod observe;
mod output;
mod overrides;
mod perf;
mod render;
mod reproduce;
mod run;
mod score;
mod sim_vs_real;
mod soak;
mod sweep;
mod worker;

use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "flowbench", version, about = "Benchmark flow-driven manipulation policies on the General Flow tasks")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run tasks × trials and write episodes.jsonl, summary.json, table.md and table.csv.
    Run(run::RunArgs),
    /// Print the tasks of a tasks file; with --backend, mark the tasks it cannot model as n/a;
    /// with --long, each task's description.
    List(list::ListArgs),
    /// The built-in model kinds, their string and map forms, and the noisy wrapper's parameters.
    Models(models::ModelsArgs),
    /// Check this install: the project files, the venv, MuJoCo and SAPIEN (import and step),
    /// Mesa's GL (a rendered frame), Pinocchio, a sealed plugin's Python (--sealed-python); print
    /// the versions; exit 1 when a check fails.
    Doctor(doctor::DoctorArgs),
    /// Validate a tasks file (and the config, with --config/--set).
    Check(check::CheckArgs),
    /// Compare two runs task by task (McNemar on shared seeds, else Newcombe/Fisher); write compare.md and compare.csv.
    Compare(compare::CompareArgs),
    /// Run every point of a sweep file (a grid and/or variants of config keys) as a run
    /// directory under --out, resumably; write sweep.md, sweep.csv and plot-<key>.svg.
    Sweep(sweep::SweepArgs),
    /// Exit 1 when the run's success is significantly lower than the baseline's, overall or on any task (Holm), one-sided α = 0.05.
    Gate(gate::GateArgs),
    /// Write leaderboard.md and a sortable, self-contained leaderboard.html from finished runs;
    /// with --rank RUN, rank RUN against them on its own episodes, paired (rank.md, rank.csv).
    Leaderboard(leaderboard::LeaderboardArgs),
    /// What a model is handed at one episode's first model call (the cloud, the query points, the
    /// instruction, the camera and the images), and the oracle's flow for it, as an npz.
    Observe(observe::ObserveArgs),
    /// Write an animated GIF of one episode from the viewer camera (config `video`), with the query
    /// points, the predicted flow and the planned TCP path drawn in.
    Render(render::RenderArgs),
    /// The speed and memory benchmark: the oracle run at --jobs 1 and 2, per-stage timings,
    /// peak RSS; writes results/perf/<date>-<machine>/perf.csv and perf.md.
    Perf(perf::PerfArgs),
    /// Worker memory over a long run: the oracle on every task in turn, several hundred episodes
    /// per worker, each one's RSS; writes results/soak/<date>-<machine>/<backend>/. Exit 1 when a
    /// worker grew more than 10 % after its first 20 episodes.
    Soak(soak::SoakArgs),
    /// Rerun a committed run from its own config.json and compare every episode with the
    /// recorded one, timings aside; exit 0 bit-identical, 3 equal within tolerance, 1 different.
    Reproduce(reproduce::ReproduceArgs),
    /// A flow-label dataset from the simulator: clips of each task's scene with the true future
    /// positions of points on the active object, as npz shards and a manifest (docs/dataset.md).
    Export(export::ExportArgs),
    /// A worker process of `export` (not by hand): its share of the shards.
    #[command(hide = true)]
    ExportWorker(export::ExportWorkerArgs),
    /// A model's offline ADE/FDE (cm) on a split of an exported dataset; writes score.json and score.md.
    Score(score::ScoreArgs),
    /// Simulated success against the paper's real-robot results: per task (Pearson r) and its
    /// augmentation ablation (Pearson r, MMRV, McNemar against the full model).
    SimVsReal(sim_vs_real::SimVsRealArgs),
    /// A worker process, started by `run` (not by hand): episodes over a stdin/stdout protocol.
    #[command(hide = true)]
    Worker(worker::WorkerArgs),
    /// A worker slot, started by a Ray task (not by hand): a worker's supervisor, jobs on stdin.
    #[command(hide = true)]
    Slot(worker::SlotArgs),
    /// The scene-template pre-pass, started by `run` and `export` (not by hand): compiles the
    /// scenes on stdin whose templates the cache lacks.
    #[command(hide = true)]
    PrepareTemplates(worker::PrepareTemplatesArgs),
}

fn main() -> ExitCode {
    let cli = match parse() {
        Ok(c) => c,
        Err(e) => return clap_error(e),
    };
    match dispatch(cli.command) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn dispatch(command: Command) -> Result<ExitCode> {
    let done = |r: Result<()>| r.map(|()| ExitCode::SUCCESS);
    match command {
        Command::Run(args) => done(run::run_command(args)),
        Command::List(args) => done(list::list_command(args)),
        Command::Models(args) => done(models::models_command(args)),
        Command::Doctor(args) => doctor::doctor_command(args),
        Command::Check(args) => done(check::check_command(args)),
        Command::Compare(args) => done(compare::compare_command(args)),
        Command::Sweep(args) => done(sweep::sweep_command(args)),
        Command::Gate(args) => gate::gate_command(args),
        Command::Leaderboard(args) => done(leaderboard::leaderboard_command(args)),
        Command::Observe(args) => done(observe::observe_command(args)),
        Command::Render(args) => done(render::render_command(args)),
        Command::Perf(args) => done(perf::perf_command(args)),
        Command::Soak(args) => soak::soak_command(args),
        Command::Reproduce(args) => reproduce::reproduce_command(args),
        Command::Export(args) => done(export::export_command(args)),
        Command::ExportWorker(args) => done(export::export_worker_command(args)),
        Command::Score(args) => done(score::score_command(args)),
        Command::SimVsReal(args) => done(sim_vs_real::sim_vs_real_command(args)),
        Command::Worker(args) => done(worker::worker_command(args)),
        Command::Slot(args) => done(worker::slot_command(args)),
        Command::PrepareTemplates(args) => done(worker::prepare_templates_command(args)),
    }
}

/// The command line, a negative number taken as a flag's value: `--trials -1` is then refused as
/// an invalid value of `--trials`, not as an unexpected argument `-1`.
fn parse() -> Result<Cli, clap::Error> {
    use clap::{CommandFactory, FromArgMatches};
    let command = Cli::command().mut_subcommands(|c| c.allow_negative_numbers(true));
    Cli::from_arg_matches(&command.try_get_matches()?)
}

/// A bad flag in one line (clap's first line and its tip), exit status 2; help and version as clap prints them.
fn clap_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand) {
        e.exit();
    }
    let text = e.render().to_string();
    let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
    let mut first = lines.next().unwrap_or("bad arguments").trim_start_matches("error: ").to_string();
    // "the following required arguments were not provided:" names them on the next line.
    if first.ends_with(':') {
        if let Some(what) = lines.next() {
            first = format!("{first} {what}");
        }
    }
    let tip = lines.find_map(|l| l.strip_prefix("tip: ")).map(|t| format!("; {t}")).unwrap_or_default();
    eprintln!("error: {first}{tip} (flowbench --help lists the flags)");
    ExitCode::from(2)
}
