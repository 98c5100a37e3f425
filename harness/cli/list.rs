//! `flowbench list`: the tasks of a tasks file, one line each; with `--long` their descriptions;
//! with `--markdown` the page docs/tasks.md (a test keeps the two equal).

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use flowbench::episode::unsupported::unsupported_tasks;
use flowbench::spec::load::{load_tasks, Tasks};
use flowbench::spec::task::{Criterion, TaskSpec};

use crate::flags::ConfigArgs;
use crate::output::print_out;
use crate::overrides::Overrides;

#[derive(Args)]
pub struct ListArgs {
    /// The tasks file (default: the config's run.tasks_file, the project's tasks.yaml).
    #[arg(long)]
    tasks_file: Option<PathBuf>,
    /// Physics backend whose unsupported tasks are marked n/a.
    #[arg(long)]
    backend: Option<String>,
    /// Each task's description below its line: what is randomised, what success means, what the
    /// grasp phase does.
    #[arg(long)]
    long: bool,
    /// The descriptions as the Markdown page docs/tasks.md (`make docs` writes it).
    #[arg(long, requires = "long", conflicts_with = "backend")]
    markdown: bool,
    #[command(flatten)]
    config: ConfigArgs,
}

pub fn list_command(args: ListArgs) -> Result<()> {
    // The config names the backend (and rejects an unknown one) and the default tasks file.
    let (cfg, _) = args.config.load(Overrides::new().set("run.backend", args.backend.as_ref()))?;
    let tasks = load_tasks(&args.tasks_file.clone().unwrap_or_else(|| cfg.run.tasks_path()))?;
    if args.markdown {
        return print_out(&tasks_markdown(&tasks));
    }
    let ids: Vec<String> = tasks.ids().into_iter().map(String::from).collect();
    let na = unsupported_tasks(&tasks, &ids, &cfg);
    let mut text = format!("{:<18} {:<26} {:<16} {:<14} success\n", "task", "instruction", "scene", "grasp");
    for t in &tasks.file.tasks {
        match na.iter().find(|(id, _)| *id == t.id) {
            Some((_, what)) => {
                let _ = writeln!(text, "{:<18} n/a on {}: it cannot model {what} (not run, never counted)", t.id, cfg.run.backend);
            }
            None => text += &(list_line(t) + "\n"),
        }
        if args.long {
            text += &format!("{}\n\n", wrapped(description(t), "    ", 100));
        }
    }
    print_out(&text)
}

/// The success criterion in words, with its thresholds.
fn criterion_text(c: &Criterion) -> String {
    match c {
        Criterion::RevoluteOpen { min_deg } => format!("angle ≥ {min_deg}°"),
        Criterion::RevoluteClose { max_deg } => format!("angle ≤ {max_deg}°"),
        Criterion::PrismaticOpen { within_m } => format!("within {} cm of fully open", within_m * 100.0),
        Criterion::PrismaticClose { within_m } => format!("within {} cm of closed", within_m * 100.0),
        Criterion::Lifted { min_m } => format!("lifted ≥ {} cm", min_m * 100.0),
        Criterion::Pushed { min_m } => format!("pushed ≥ {} cm forward", min_m * 100.0),
        Criterion::Placed { upright_deg, .. } => format!("released, resting on the table, upright within {upright_deg}°"),
        Criterion::Folded { within_m, height_within_m, .. } => {
            format!("released, grasped edge within {} cm (and {} cm in height) of the far edge", within_m * 100.0, height_within_m * 100.0)
        }
    }
}

fn grasp_name(t: &TaskSpec) -> String {
    serde_json::to_value(t.grasp).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default()
}

fn description(t: &TaskSpec) -> &str {
    t.description.as_deref().unwrap_or("(no description in the tasks file)")
}

/// `text` in lines of at most `width` characters (a longer word has a line of its own), each
/// starting with `indent`.
fn wrapped(text: &str, indent: &str, width: usize) -> String {
    let mut lines: Vec<String> = Vec::new();
    for word in text.split_whitespace() {
        match lines.last_mut() {
            Some(line) if line.chars().count() + 1 + word.chars().count() <= width => {
                line.push(' ');
                line.push_str(word);
            }
            _ => lines.push(format!("{indent}{word}")),
        }
    }
    lines.join("\n")
}

fn list_line(t: &TaskSpec) -> String {
    let assisted = if t.assisted_grasp { " [assisted_grasp]" } else { "" };
    let instruction = format!("\"{}\"", t.instruction);
    format!("{:<18} {instruction:<26} {:<16} {:<14} {}{assisted}", t.id, t.scene, grasp_name(t), criterion_text(&t.success))
}

/// docs/tasks.md: an overview table, then a section per task with its description.
pub fn tasks_markdown(tasks: &Tasks) -> String {
    let mut md = String::from("# The tasks\n\n");
    md += "The tasks of `tasks.yaml`, with what each trial randomises, what success means and what the \
           grasp phase does. Generated from the `description` keys of `tasks.yaml` by `make docs` \
           (`flowbench list --long --markdown > docs/tasks.md`); a test checks that this page is what \
           the command prints.\n\n";
    md += "In every task the grasp phase stands in for the paper's manual placement of the arm: the \
           harness searches for an arm configuration at the grasp pose from which the task's ideal \
           motion stays reachable, places the arm there and sets the fingers, then lets everything \
           settle. Each policy step executes `policy.plan_step` (3) flow steps of the motion's \
           size. Poses are in the robot's base frame (x forward, z up from the table top); the \
           conventions (frames, units, seeds, judging, failure labels) are in \
           [conventions.md](conventions.md).\n\n";
    md += "| task | instruction | scene | grasp | success |\n|---|---|---|---|---|\n";
    for t in &tasks.file.tasks {
        let _ = writeln!(
            md,
            "| [`{0}`](#{0}) | {1} | {2} | `{3}` | {4} |",
            t.id,
            t.instruction,
            t.scene,
            grasp_name(t),
            criterion_text(&t.success)
        );
    }
    for t in &tasks.file.tasks {
        let assisted = if t.assisted_grasp { " · assisted grasp" } else { "" };
        let _ = write!(
            md,
            "\n## {}\n\n*{}* · object `{}` · scene `{}` · grasp `{}`{assisted} · budget {} policy steps, {} s simulated\n\n{}\n",
            t.id,
            t.instruction,
            t.object,
            t.scene,
            grasp_name(t),
            t.budget.steps,
            t.budget.sim_time_s,
            description(t)
        );
    }
    md
}
