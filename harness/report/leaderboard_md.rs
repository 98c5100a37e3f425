//! `leaderboard.md`: per group, the ranked table with every task's rate and the paper's row, the
//! notes on its marks, the video links and the provenance; then a line for each folder left off.

use std::fmt::Write;

use crate::report::leaderboard::{Board, Entry, Group};
use crate::report::leaderboard_page::{
    group_notes, group_title, latency_text, opt, paper_cell, paper_success, rank_text, task_rate, tasks_sha, video_text, INTRO,
};
use crate::report::markdown::{md_code, md_text};
use crate::report::marks::marked;
use crate::report::model_notes::{is_web_link, params_text};
use crate::report::table::pct;
use crate::spec::words::count;

/// Text from results in a Markdown cell or line: nothing in it is markup (`report::markdown`).
pub fn md_cell(s: &str) -> String {
    md_text(s)
}

/// The model cell: the shown name (a link when the notes give a web address) and the run's
/// marks, which are the board's own text.
pub(crate) fn model_md(e: &Entry) -> String {
    let name = marked(&md_cell(e.display_name()), &e.marks);
    match e.notes.link.as_deref().filter(|l| is_web_link(l)) {
        Some(link) => format!("[{name}](<{link}>)"),
        None => name,
    }
}

/// leaderboard.md.
pub fn leaderboard_markdown(board: &Board) -> String {
    let mut out = String::from("# flowbench leaderboard\n\n");
    out.push_str(INTRO);
    out.push('\n');
    for g in &board.groups {
        let _ = writeln!(out, "\n## {}\n", md_cell(&group_title(g)));
        group_table_md(&mut out, g);
        let notes = group_notes(g);
        if !notes.is_empty() {
            out.push('\n');
            for n in notes {
                let _ = writeln!(out, "{n}  ");
            }
        }
        videos_md(&mut out, g);
        provenance_md(&mut out, g);
    }
    if !board.skipped.is_empty() {
        out.push_str("\n## Skipped folders\n\n");
        for s in &board.skipped {
            let _ = writeln!(out, "- {}: {}", md_code(&s.dir.display().to_string()), md_cell(&s.why));
        }
    }
    out
}

/// A group's ranked table in Markdown: one row per run, then the paper's.
fn group_table_md(out: &mut String, g: &Group) {
    let tasks = g.tasks();
    let heads: Vec<String> = tasks.iter().map(|t| md_cell(&g.task_head(t))).collect();
    let _ = writeln!(
        out,
        "| rank | model | success | 95% CI | mean over tasks | model errors | ADE / FDE (cm) | latency median / p95 (ms) | params | {} |",
        heads.join(" | ")
    );
    let _ = writeln!(out, "|{}", "---|".repeat(9 + tasks.len()));
    for e in &g.entries {
        let o = &e.summary.overall;
        let cells: Vec<String> = tasks.iter().map(|t| task_rate(e, t).map(pct).unwrap_or_else(|| "—".into())).collect();
        let _ = writeln!(
            out,
            "| {} | {} | {}/{} ({}) | [{}, {}] | {} | {} | {} / {} | {} | {} | {} |",
            rank_text(e),
            model_md(e),
            o.successes,
            o.trials,
            pct(o.rate),
            pct(o.ci_low),
            pct(o.ci_high),
            pct(e.summary.mean_task_rate),
            e.summary.model_errors,
            opt(o.ade_cm, 2),
            opt(o.fde_cm, 2),
            latency_text(e),
            params_text(e.notes.params),
            cells.join(" | ")
        );
    }
    let cells: Vec<String> = tasks.iter().map(|t| paper_cell(t)).collect();
    let _ = writeln!(out, "| — | *{}* | {} | — | — | — | — | — | — | {} |", md_cell(&g.paper_label()), paper_success(g), cells.join(" | "));
}

/// The links to a group's rollout videos, per run that has any.
fn videos_md(out: &mut String, g: &Group) {
    let filmed: Vec<&Entry> = g.entries.iter().filter(|e| !e.videos.is_empty()).collect();
    if filmed.is_empty() {
        return;
    }
    out.push_str("\nRollout videos:\n\n");
    for e in filmed {
        let links: Vec<String> = e.videos.iter().map(|v| format!("[{}](<{}>)", md_cell(&video_text(v)), v.href)).collect();
        let _ = writeln!(out, "- {}: {}", md_cell(e.display_name()), links.join(", "));
    }
}

/// Where and how each run of a group was made, one line per run.
pub(crate) fn provenance_md(out: &mut String, g: &Group) {
    out.push_str("\nProvenance:\n\n");
    for e in &g.entries {
        let p = &e.provenance;
        let pkgs: Vec<String> = p.packages.iter().map(|(k, v)| format!("{k} {v}")).collect();
        let _ = writeln!(
            out,
            "- {}: model {}; {}; flowbench {} (git {}{}); {}; config {}; tasks sha256 {}; base seed {}, {} per task; started {}",
            marked(&md_cell(e.display_name()), &e.marks),
            md_code(&e.model),
            md_code(&e.dir.display().to_string()),
            md_cell(&p.flowbench_version),
            md_cell(&p.git_sha),
            if p.git_dirty { ", dirty" } else { "" },
            md_cell(&pkgs.join(", ")),
            md_cell(&p.config_hash),
            md_cell(&tasks_sha(p)),
            p.base_seed,
            count(p.trials, "trial"),
            md_cell(&p.started_at)
        );
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::judge::failure::FailureLabel::ModelError;
    use crate::report::leaderboard::tests::{entry, group};
    use crate::report::leaderboard::Board;
    use crate::report::run_folders::Skipped;
    use crate::results::record::tests::rec;

    /// A board of one safe-open group: two plugins tied at 8/10, one at 5/10, one that only
    /// raised, and the oracle; and one skipped folder.
    pub(crate) fn board() -> Board {
        let mut broken = entry("python:broken.py:B", 0, false);
        broken.summary =
            crate::report::summary::summarize(&(0..10).map(|i| rec("safe-open", i, Some(ModelError))).collect::<Vec<_>>(), &[]);
        let mut named = entry("python:a.py:A", 8, false);
        named.notes = crate::report::model_notes::ModelNotes {
            name: Some("Model A".into()),
            link: Some("https://example.org/a".into()),
            params: Some(1_500_000),
        };
        let mut entries =
            vec![entry("python:c.py:C", 5, false), broken, entry("oracle", 10, true), named, entry("python:b.py:B", 8, false)];
        crate::report::leaderboard::tests::rank_them(&mut entries);
        let skipped =
            vec![Skipped { dir: "runs/half".into(), why: "no summary.json: a run that did not finish (3 episodes recorded)".into() }];
        Board { groups: vec![group(&["safe-open"], entries)], skipped }
    }

    #[test]
    fn a_cell_cannot_end_early() {
        assert_eq!(md_cell("a|b\nc"), "a\\|b c");
    }

    #[test]
    fn ties_share_a_rank_model_errors_have_a_column_and_skipped_folders_a_line() {
        let md = leaderboard_markdown(&board());
        let rows: Vec<&str> = md.lines().filter(|l| l.starts_with("| ") && !l.starts_with("| rank")).collect();
        let cells = |row: &str| row.split(" | ").map(|c| c.trim_matches(|ch| ch == '|' || ch == ' ').to_string()).collect::<Vec<_>>();
        let got: Vec<(String, String, String)> =
            rows.iter().map(|r| cells(r)).map(|c| (c[0].clone(), c[1].clone(), c[5].clone())).collect();
        let want = [
            ("1", "[Model A](<https://example.org/a>)", "0"),
            ("1", "python:b.py:B", "0"),
            ("3", "python:c.py:C", "0"),
            ("—", "oracle [privileged]", "0"),
            ("—", "python:broken.py:B", "10"),
            ("—", "*paper (real robot), the same task*", "—"),
        ];
        let want: Vec<(String, String, String)> = want.iter().map(|(a, b, c)| (a.to_string(), b.to_string(), c.to_string())).collect();
        assert_eq!(got, want, "{md}");
        assert!(md.contains("| model errors |") && md.contains("| 1.5M |"), "{md}");
        assert!(md.contains("all model errors: every episode of the run ended in model_error"), "{md}");
        // The paper's row is its safe-open alone (9/10), not the pooled 146/180.
        assert!(md.contains("| 9/10 (90%) |") && !md.contains("146/180"), "{md}");
        assert!(
            md.contains("\n## Skipped folders\n\n- `runs/half`: no summary.json: a run that did not finish (3 episodes recorded)\n"),
            "{md}"
        );
        // The provenance keeps the model string beside the shown name.
        assert!(md.contains("- Model A: model `python:a.py:A`;"), "{md}");
    }
}
