//! `rank.md` and `rank.csv`: a run ranked against board runs on its own episodes
//! (`report::subset_rank`), each row's test against it, the power note and the runs left off.

use std::fmt::Write;

use crate::report::compare::{Verdict, ALPHA};
use crate::report::compare_table::{fmt_p, points};
use crate::report::leaderboard::{Entry, Group};
use crate::report::leaderboard_md::{md_cell, model_md};
use crate::report::leaderboard_page::{group_notes, rank_text};
use crate::report::markdown::md_code;
use crate::report::marks::marked;
use crate::report::mcnemar::mcnemar_two_sided;
use crate::report::power::{min_detectable_drop_paired, Sides};
use crate::report::subset_rank::{trials_text, Paired, Row, SubsetRank};
use crate::report::table::{csv_field, pct};
use crate::spec::words::count;

/// The stable CSV header of `rank.csv`; docs/results.md documents it.
pub const RANK_CSV_HEADER: &str =
    "rank,model,run,ranked_run,marks,trials,successes,rate,ci_low,ci_high,diff,run_only,ranked_only,p,p_holm,verdict";

fn task_cell(e: &Entry, task: &str) -> String {
    e.summary.tasks.iter().find(|t| t.task == task).map_or_else(|| "—".to_string(), |t| format!("{}/{}", t.successes, t.trials))
}

/// The test's cells of a row: B − A in points, the discordant pairs, p, Holm's p, the verdict.
fn test_cells(p: &Paired) -> [String; 5] {
    let d = &p.difference;
    let (run_only, ranked_only) = d.discordant.unwrap_or_default();
    [points(d.diff), format!("{run_only} / {ranked_only}"), fmt_p(d.p), fmt_p(p.p_holm), Verdict::of(d.diff, p.p_holm).as_str().to_string()]
}

/// The power note: the fewest pairs, all one way, that would make a difference from one run
/// significant after Holm over the paired runs; when that is more than the episodes, says how
/// many episodes a rank would need.
pub fn power_note(r: &SubsetRank) -> String {
    let (n, k) = (r.episode_count() as u64, r.paired().count());
    let head = format!(
        "Power (two-sided exact McNemar at α = {ALPHA}, Holm over {}, best case: every changed pair one way)",
        count(k as u64, "run")
    );
    match min_detectable_drop_paired(n, ALPHA, k, Sides::Two) {
        Some(d) => format!(
            "{head}: a difference from a run is detectable with ≥ {d} of {n} pairs changed ({} points).",
            points(d as f64 / n as f64).trim_start_matches('+')
        ),
        None => {
            // 2 · 2^-d falls below any α/k by d = 64 for any k a board could have.
            let needed = min_detectable_drop_paired(64, ALPHA, k, Sides::Two).unwrap_or(64);
            format!(
                "{head}: no difference is detectable on {}: all {n} one way give p = {} before Holm. It takes ≥ {needed} pairs \
                 changed, all one way: rank on at least {} to tell this run from another.",
                count(n, "episode"),
                fmt_p(mcnemar_two_sided(n, 0)),
                count(needed, "episode")
            )
        }
    }
}

fn header(out: &mut String, r: &SubsetRank) {
    let me = r.ranked();
    let p = &me.provenance;
    let n = r.episode_count() as u64;
    let k = r.paired().count();
    let episodes: Vec<String> = r.episodes.iter().map(|(t, trials)| format!("{} {}", md_cell(t), trials_text(trials))).collect();
    let _ = writeln!(
        out,
        "## {} ranked on its own {} against {}\n",
        marked(&md_cell(me.display_name()), &me.marks),
        count(n, "episode"),
        count(k as u64, "run")
    );
    let _ = writeln!(
        out,
        "- **Ranked run**: model {} on {}, config {}, base seed {}, git {} ({})",
        md_code(&me.model),
        md_cell(&p.backend),
        md_cell(&p.config_hash),
        p.base_seed,
        md_cell(&p.git_sha),
        md_code(&r.dir.display().to_string())
    );
    let _ = writeln!(
        out,
        "- **Paired episodes** ({n}, by task, trial and seed): {}. Every row counts these only. Each run paired was \
         evaluated as the ranked run was: the same config, task definitions included, but for the model and which tasks and \
         trials ran.",
        episodes.join("; ")
    );
    let _ = writeln!(
        out,
        "- **Test**: two-sided exact McNemar of the ranked run against each run on the {n} pairs, Holm over {}, α = {ALPHA}; \
         *run only / ranked only*: the episodes only that row's run solved, and only the ranked run.\n",
        count(k as u64, "run")
    );
}

/// `rank.md`: the header (the ranked run, the paired episodes, the test), the table, the power
/// note and the notes on its marks, then every run left off, with why.
pub fn rank_markdown(r: &SubsetRank) -> String {
    let mut out = String::new();
    header(&mut out, r);
    let tasks: Vec<&str> = r.episodes.iter().map(|(t, _)| t.as_str()).collect();
    let heads: Vec<String> = tasks.iter().map(|t| md_cell(t)).collect();
    let _ = writeln!(
        out,
        "| rank | model | {} | success | 95% CI | ranked − run (points) | run only / ranked only | p | p (Holm) | the ranked run is |",
        heads.join(" | ")
    );
    let _ = writeln!(out, "|{}", "---|".repeat(9 + tasks.len()));
    for row in &r.rows {
        let e = row.entry();
        let o = &e.summary.overall;
        let cells: Vec<String> = tasks.iter().map(|t| task_cell(e, t)).collect();
        let success = format!("{}/{} ({})", o.successes, o.trials, pct(o.rate));
        let (model, success, rest) = match row {
            Row::Ranked(_) => (format!("**{}** (ranked run)", model_md(e)), format!("**{success}**"), ["—"; 5].map(String::from)),
            Row::Board(p) => (model_md(e), success, test_cells(p)),
        };
        let ci = format!("[{}, {}]", pct(o.ci_low), pct(o.ci_high));
        let _ = writeln!(out, "| {} | {model} | {} | {success} | {ci} | {} |", rank_text(e), cells.join(" | "), rest.join(" | "));
    }
    out.push('\n');
    let _ = writeln!(out, "{}  ", power_note(r));
    let entries: Vec<Entry> = r.rows.iter().map(|row| row.entry().clone()).collect();
    let task_set = r.episodes.iter().map(|(t, trials)| (t.clone(), trials.len() as u32)).collect();
    let group = Group { eval_hash: String::new(), backend: r.ranked().provenance.backend.clone(), task_set, entries };
    for note in group_notes(&group) {
        let _ = writeln!(out, "{note}  ");
    }
    if !r.left_off.is_empty() {
        out.push_str("\nNot paired:\n\n");
        for l in &r.left_off {
            let _ = writeln!(out, "- {}: {}", md_code(&l.dir.display().to_string()), md_cell(&l.why));
        }
    }
    out
}

/// One row per run under [`RANK_CSV_HEADER`], in rank order: rates as proportions, p-values with
/// six decimals; the ranked run's own row has `ranked_run` true and empty test columns.
pub fn rank_csv(r: &SubsetRank) -> String {
    let mut out = format!("{RANK_CSV_HEADER}\n");
    for row in &r.rows {
        let e = row.entry();
        let o = &e.summary.overall;
        let marks: Vec<&str> = e.marks.iter().map(|m| m.as_str()).collect();
        let test = match row {
            Row::Ranked(_) => ",,,,,".to_string(),
            Row::Board(p) => {
                let d = &p.difference;
                let (run_only, ranked_only) = d.discordant.unwrap_or_default();
                let verdict = Verdict::of(d.diff, p.p_holm).as_str();
                format!("{:.4},{run_only},{ranked_only},{:.6},{:.6},{verdict}", d.diff, d.p, p.p_holm)
            }
        };
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{:.4},{:.4},{:.4},{test}",
            e.rank.map(|r| r.to_string()).unwrap_or_default(),
            csv_field(&e.model),
            csv_field(&e.dir.display().to_string()),
            matches!(row, Row::Ranked(_)),
            csv_field(&marks.join(" ")),
            o.trials,
            o.successes,
            o.rate,
            o.ci_low,
            o.ci_high
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::subset_rank::rank_subset;
    use crate::report::subset_rank::tests::{board, ranked};

    #[test]
    fn the_table_shows_every_row_on_the_paired_episodes_and_the_power_it_lacks() {
        let r = rank_subset(&ranked(), &board()).unwrap();
        let md = rank_markdown(&r);
        assert!(md.starts_with("## python:mine.py:Mine ranked on its own 6 episodes against 3 runs\n"), "{md}");
        assert!(md.contains("- **Paired episodes** (6, by task, trial and seed): safe-open #0–#2; drawer-close #0–#2."), "{md}");
        assert!(md.contains("Holm over 3 runs, α = 0.05"), "{md}");
        let rows: Vec<&str> = md.lines().filter(|l| l.starts_with("| ") && !l.starts_with("| rank")).collect();
        assert_eq!(
            rows,
            [
                "| 1 | python:all.py:All | 3/3 | 3/3 | 6/6 (100%) | [61%, 100%] | -16.7 | 1 / 0 | 1.0000 | 1.0000 | no detectable difference |",
                "| 2 | **python:mine.py:Mine** (ranked run) | 3/3 | 2/3 | **5/6 (83%)** | [44%, 97%] | — | — | — | — | — |",
                "| 2 | python:same.py:Same | 3/3 | 2/3 | 5/6 (83%) | [44%, 97%] | 0.0 | 0 / 0 | 1.0000 | 1.0000 | no detectable difference |",
                "| 4 | python:late.py:Late | 0/3 | 0/3 | 0/6 (0%) | [0%, 39%] | +83.3 | 0 / 5 | 0.0625 | 0.1875 | no detectable difference |",
            ]
        );
        let head = md.lines().find(|l| l.starts_with("| rank")).unwrap();
        let rule = md.lines().find(|l| l.starts_with("|---")).unwrap();
        assert_eq!(head.matches(" | ").count() + 1, rule.matches("---").count(), "{head}\n{rule}");
        // 2 · 2^-7 ≤ 0.05/3 < 2 · 2^-6: seven pairs one way, one more than there are.
        assert!(
            md.contains("no difference is detectable on 6 episodes: all 6 one way give p = 0.0312 before Holm. It takes ≥ 7 pairs"),
            "{md}"
        );
        let csv = rank_csv(&r);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], RANK_CSV_HEADER);
        assert_eq!(lines[2], "2,python:mine.py:Mine,runs/python:mine.py:Mine,true,,6,5,0.8333,0.4365,0.9699,,,,,,");
        assert_eq!(
            lines[4],
            "4,python:late.py:Late,runs/python:late.py:Late,false,,6,0,0.0000,0.0000,0.3903,0.8333,0,5,0.062500,0.187500,no detectable difference"
        );
        assert_eq!(lines.len(), 5);
    }

    #[test]
    fn enough_pairs_give_a_detectable_size() {
        let mut r = rank_subset(&ranked(), &board()).unwrap();
        r.episodes = vec![("safe-open".to_string(), (0..10).collect()), ("drawer-close".to_string(), (0..10).collect())];
        // Holm over 3: 2 · 2^-7 = 0.0156 ≤ 0.0167.
        assert!(
            power_note(&r).ends_with("a difference from a run is detectable with ≥ 7 of 20 pairs changed (35.0 points)."),
            "{}",
            power_note(&r)
        );
    }
}
