//! `flowbench leaderboard`: leaderboard.md and leaderboard.html from finished runs; with `--rank
//! RUN`, that run ranked against them on its own episodes (rank.md, rank.csv).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use flowbench::report::leaderboard;
use flowbench::report::leaderboard_md::leaderboard_markdown;
use flowbench::report::leaderboard_page::leaderboard_html;
use flowbench::report::run_folders::find_runs;
use flowbench::report::subset_rank;
use flowbench::report::subset_rank_md::{rank_csv, rank_markdown};

use crate::output::write_report;

#[derive(Args)]
pub struct LeaderboardArgs {
    /// Run directories, or folders holding run directories (searched one level down). A run's
    /// notes.yaml and its folder's models.yaml name, link and size its model (docs/results.md).
    #[arg(required = true)]
    runs: Vec<PathBuf>,
    /// Rank this finished run (a few tasks and trials, say) against the runs given, on its own
    /// (task, trial) episodes only, each run tested against it paired (exact McNemar, Holm);
    /// runs evaluated otherwise are left off, with why. Writes rank.md and rank.csv instead of
    /// the board (docs/statistics.md).
    #[arg(long, value_name = "RUN")]
    rank: Option<PathBuf>,
    /// Where leaderboard.md and leaderboard.html go (default: results); with --rank, where
    /// rank.md and rank.csv go (default: the ranked run's directory).
    #[arg(long)]
    out: Option<PathBuf>,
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
    if let Some(dir) = &args.rank {
        let ranked = subset_rank::build(dir, &found)?;
        let md = rank_markdown(&ranked);
        let out = args.out.unwrap_or_else(|| dir.clone());
        return write_report(&out, &md, [("rank.md", md.clone()), ("rank.csv", rank_csv(&ranked))]);
    }
    let out = args.out.unwrap_or_else(|| PathBuf::from("results"));
    let board = leaderboard::build(&found, &out)?;
    let md = leaderboard_markdown(&board);
    write_report(&out, &md, [("leaderboard.md", md.clone()), ("leaderboard.html", leaderboard_html(&board))])
}
