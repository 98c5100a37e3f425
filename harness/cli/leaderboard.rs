//! `flowbench leaderboard`: leaderboard.md and leaderboard.html from finished runs.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use flowbench::report::leaderboard;
use flowbench::report::leaderboard_md::leaderboard_markdown;
use flowbench::report::leaderboard_page::leaderboard_html;
use flowbench::report::run_folders::find_runs;

use crate::output::write_report;

#[derive(Args)]
pub struct LeaderboardArgs {
    /// Run directories, or folders holding run directories (searched one level down). A run's
    /// notes.yaml and its folder's models.yaml name, link and size its model (docs/results.md).
    #[arg(required = true)]
    runs: Vec<PathBuf>,
    /// Where leaderboard.md and leaderboard.html go.
    #[arg(long, default_value = "results")]
    out: PathBuf,
}

pub fn leaderboard_command(args: LeaderboardArgs) -> Result<()> {
    let found = find_runs(&args.runs);
    if found.runs.is_empty() {
        for s in &found.skipped {
            eprintln!("skipped {}: {}", s.dir.display(), s.why);
        }
        let names: Vec<String> = args.runs.iter().map(|p| p.display().to_string()).collect();
        return Err(leaderboard::LeaderboardError::NoRuns(names.join(", ")).into());
    }
    let board = leaderboard::build(&found, &args.out)?;
    let md = leaderboard_markdown(&board);
    write_report(&args.out, &md, [("leaderboard.md", md.clone()), ("leaderboard.html", leaderboard_html(&board))])
}
