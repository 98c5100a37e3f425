//! The leaderboard as a self-contained `leaderboard.html` a researcher can share: per group, the
//! success chart, success against ADE, the sortable table with the model notes and the marks as
//! badges, the per-task heatmap with the paper's row, and the provenance; then the folders left
//! off. Inline CSS, SVG and script, no network; every text from results HTML-escaped. The helpers
//! the Markdown board (`report::leaderboard_md`) shares are here too.

use std::fmt::Write;

use crate::report::html::html_escape;
use crate::report::leaderboard::{Board, Entry, Group, Unranked, VideoLink};
use crate::report::leaderboard_charts::{ade_scatter_svg, heatmap_html, success_chart_svg, without_ade};
use crate::report::marks::{marked, Mark};
use crate::report::model_notes::{is_web_link, params_text};
use crate::report::paper::paper_row;
use crate::report::table::{pct, ASSISTED_NOTE};
use crate::spec::words::count;

/// What every board says first.
pub(crate) const INTRO: &str = "Runs are ranked only against runs evaluated the same way: the same resolved config (with the task \
     definitions) apart from the model, the same backend, the same tasks and trial counts. Success is pooled over the group's tasks, with its \
     95% Wilson interval; runs with equal k/n share a rank (1, 1, 3). ADE/FDE are against the oracle's flow (cm); latency is per model call, \
     as the run measured it; names, links and parameter counts are the model notes (docs/results.md).\n";

pub(crate) fn opt(x: Option<f64>, digits: usize) -> String {
    x.map(|v| format!("{v:.digits$}")).unwrap_or_else(|| "—".into())
}

pub(crate) fn task_rate(e: &Entry, task: &str) -> Option<f64> {
    e.summary.tasks.iter().find(|t| t.task == task).map(|t| t.rate)
}

/// The rank cell: the entry's rank, or — for an unranked run.
pub(crate) fn rank_text(e: &Entry) -> String {
    e.rank.map_or_else(|| "—".to_string(), |r| r.to_string())
}

/// `median / p95` of the model's calls in ms, or a dash when it was never called.
pub(crate) fn latency_text(e: &Entry) -> String {
    e.summary.model_latency.as_ref().map(|l| format!("{:.1} / {:.1}", l.median_ms, l.p95_ms)).unwrap_or_else(|| "—".into())
}

/// The notes under a group's table: the †, why some runs are unranked, the model errors, and
/// every mark its runs carry.
pub(crate) fn group_notes(g: &Group) -> Vec<String> {
    let mut notes: Vec<String> = Vec::new();
    if g.tasks().iter().any(|t| g.task_head(t) != *t) {
        notes.push(ASSISTED_NOTE.to_string());
    }
    let unranked: Vec<Unranked> = g.entries.iter().filter_map(Entry::unranked).collect();
    if unranked.contains(&Unranked::Privileged) {
        notes.push(
            "Privileged models are listed under the ranked ones, unranked: they read simulator state, so they \
                    are a ceiling to measure against, not competitors."
                .to_string(),
        );
    }
    if unranked.contains(&Unranked::AllModelErrors) {
        notes.push(
            "all model errors: every episode of the run ended in model_error (the model raised, timed out or broke the protocol), \
             so it measures the plugin's failure, not a policy; it is listed unranked, last. Fix the model and rerun."
                .to_string(),
        );
    }
    if g.entries.iter().any(|e| e.summary.model_errors > 0) {
        notes.push("model errors: episodes that ended in model_error; they count as failures in the success rate.".to_string());
    }
    notes.extend(crate::report::marks::notes(g.entries.iter().map(|e| &e.marks[..])).into_iter().map(String::from));
    notes
}

pub(crate) fn paper_success(g: &Group) -> String {
    g.paper_pooled().map_or_else(|| "—".to_string(), |(s, n)| format!("{s}/{n} ({})", pct(f64::from(s) / f64::from(n))))
}

/// The paper's success rate on `task`, or a dash where the paper has no row.
pub(crate) fn paper_cell(task: &str) -> String {
    paper_row(task).map(|r| pct(f64::from(r.successes) / f64::from(r.trials))).unwrap_or_else(|| "—".into())
}

/// A video link's text: the episode and how it ended.
pub(crate) fn video_text(v: &VideoLink) -> String {
    format!("{} #{} ({})", v.task, v.trial, v.outcome)
}

pub(crate) fn group_title(g: &Group) -> String {
    let trials: Vec<u32> = g.task_set.iter().map(|(_, n)| *n).collect();
    let per_task = if trials.iter().all(|n| Some(n) == trials.first()) {
        format!("{} per task", count(*trials.first().unwrap_or(&0), "trial"))
    } else {
        "mixed trials".into()
    };
    let tasks = count(g.task_set.len() as u64, "task");
    format!("Runs on {}, {tasks}, {per_task}, evaluation config {}", g.backend, g.eval_hash)
}

/// The tasks' sha256, or a dash for a run recorded before it was.
pub(crate) fn tasks_sha(p: &crate::results::provenance::Provenance) -> String {
    if p.tasks_sha256.is_empty() {
        "—".into()
    } else {
        p.tasks_sha256.clone()
    }
}

const STYLE: &str = "body{font-family:system-ui,sans-serif;margin:2em auto;max-width:1400px;padding:0 1.5em;color:#222;line-height:1.4}\
h1{margin-bottom:.2em}h2{margin-top:2em;border-bottom:2px solid #ddd;padding-bottom:.2em}\
table{border-collapse:collapse;margin:1em 0}th,td{border:1px solid #ddd;padding:3px 7px;text-align:right}\
td.model,th.model{text-align:left}table.board th{cursor:pointer;background:#f3f3f3}\
th.sorted-asc::after{content:' \\25B2'}th.sorted-desc::after{content:' \\25BC'}\
tbody.reference td{color:#555}tbody.reference tr.k-paper td{font-style:italic;border-top:2px solid #999}\
.spec{display:block;font-size:80%;color:#666}.mark{display:inline-block;font-size:75%;padding:0 .45em;margin-left:.35em;border-radius:.7em;color:#fff;vertical-align:1px}\
.m-privileged{background:#6a6a6a}.m-in-process{background:#b35806}.m-dirty-tree{background:#a50026}.m-all-model-errors{background:#D55E00}\
.figures{display:flex;flex-wrap:wrap;gap:1.5em}figure{margin:0}figcaption{font-weight:600;margin:.4em 0}\
.k-ranked{--c:#0072B2}.k-privileged{--c:#7a7a7a}.k-errors{--c:#D55E00}.k-paper{--c:#222}\
svg text{font:12px system-ui,sans-serif;fill:#222}svg .tick{fill:#666}svg .axis-title{fill:#444}svg .grid{stroke:#e8e8e8}\
svg .bar rect{fill:var(--c);opacity:.3}svg .k-paper rect{fill:none;stroke:var(--c);stroke-dasharray:3 2;opacity:1}\
svg .whisker{stroke:var(--c);stroke-width:2;fill:none}svg circle{fill:var(--c)}\
svg.ade-scatter .point:not(.k-ranked) circle{fill:#fff;stroke:var(--c);stroke-width:2}\
.legend span{display:inline-block;margin-right:1.2em}.legend i{display:inline-block;width:.9em;height:.9em;margin-right:.3em;background:var(--c);vertical-align:-1px}\
table.heatmap td.heat{width:2.9em;text-align:center;font-size:90%;border-color:#fff}table.heatmap td.none{background:#eee;color:#999}\
table.heatmap th{vertical-align:bottom;background:#fff;border:none}table.heatmap th span{writing-mode:vertical-rl;transform:rotate(180deg);font-weight:500}\
table.heatmap tr.k-paper td{font-style:italic;border-top:2px solid #222}table.heatmap tr.k-privileged td.model,table.heatmap tr.k-errors td.model{color:#666}\
p.note{margin:.2em 0;color:#444;font-size:92%}.skipped li{margin:.2em 0}details{margin:.3em 0}code{font-size:90%}";

/// Sorts a group's ranked rows when a header is clicked (numbers by value, text by name; the first
/// click sorts descending, the next reverses). On load, `#sort=KEY[:asc]` sorts and `#click=KEY`
/// clicks a header, so a headless browser can drive it; any script error is written into the page.
const SCRIPT: &str = r#"
window.addEventListener('error', e => document.body.setAttribute('data-script-error', String(e.message)));
function sortBy(table, key, asc) {
  const body = table.querySelector('tbody.ranked');
  const rows = Array.from(body.rows);
  const val = r => { const c = r.querySelector('td[data-key="' + key + '"]'); return c ? c.dataset.sort : ''; };
  const num = v => v !== '' && !isNaN(Number(v));
  rows.sort((a, b) => {
    const x = val(a), y = val(b);
    const d = num(x) && num(y) ? Number(x) - Number(y) : String(x).localeCompare(String(y));
    return asc ? d : -d;
  });
  rows.forEach(r => body.appendChild(r));
  table.querySelectorAll('th').forEach(th => th.classList.remove('sorted-asc', 'sorted-desc'));
  const th = table.querySelector('th[data-key="' + key + '"]');
  if (th) th.classList.add(asc ? 'sorted-asc' : 'sorted-desc');
}
document.querySelectorAll('table.board').forEach(table => {
  table.querySelectorAll('th[data-key]').forEach(th => {
    th.addEventListener('click', () => sortBy(table, th.dataset.key, th.classList.contains('sorted-desc')));
  });
});
const m = location.hash.match(/^#sort=([\w-]+)(:asc)?$/);
if (m) document.querySelectorAll('table.board').forEach(t => sortBy(t, m[1], !!m[2]));
const c = location.hash.match(/^#click=([\w-]+)$/);
if (c) document.querySelectorAll('table.board th[data-key="' + c[1] + '"]').forEach(th => th.click());
"#;

fn td(key: &str, sort: &str, html: &str, class: &str) -> String {
    let class = if class.is_empty() { String::new() } else { format!(" class=\"{class}\"") };
    format!("<td data-key=\"{}\" data-sort=\"{}\"{class}>{html}</td>", html_escape(key), html_escape(sort))
}

fn sort_num(x: Option<f64>) -> String {
    x.map(|v| format!("{v}")).unwrap_or_default()
}

/// A badge: its text, with what it means as its tooltip.
fn badge(class: &str, text: &str, meaning: &str) -> String {
    format!("<span class=\"mark {class}\" title=\"{}\">{}</span>", html_escape(meaning), html_escape(text))
}

/// A run's badges: its marks, and "all model errors" for a run that is nothing but.
fn badges(e: &Entry) -> String {
    let mut out: String =
        e.marks.iter().map(|m: &Mark| badge(&format!("m-{}", m.as_str().replace(' ', "-")), m.as_str(), m.note())).collect();
    if e.unranked() == Some(Unranked::AllModelErrors) {
        out.push_str(&badge("m-all-model-errors", "all model errors", "every episode ended in model_error: the run is listed unranked"));
    }
    out
}

/// The model cell: the shown name (a link when the notes give a web address), the badges, and
/// the model string under a name the notes gave.
fn model_html(e: &Entry) -> String {
    let name = html_escape(e.display_name());
    let mut out = match e.notes.link.as_deref().filter(|l| is_web_link(l)) {
        Some(link) => format!("<a href=\"{}\">{name}</a>", html_escape(link)),
        None => name,
    };
    out.push_str(&badges(e));
    if e.notes.name.is_some() {
        let _ = write!(out, "<code class=\"spec\">{}</code>", html_escape(&e.model));
    }
    out
}

/// The colour key of the figures.
const LEGEND: &str =
    "<p class=\"legend\"><span class=\"k-ranked\"><i></i>ranked</span><span class=\"k-privileged\"><i></i>privileged (unranked)</span>\
<span class=\"k-errors\"><i></i>all model errors (unranked)</span><span class=\"k-paper\"><i></i>paper (real robot)</span></p>";

/// leaderboard.html.
pub fn leaderboard_html(board: &Board) -> String {
    let mut out = String::new();
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><meta name=\"viewport\" content=\"width=device-width\"><title>flowbench leaderboard</title><style>{STYLE}</style></head><body>\n<h1>flowbench leaderboard</h1>\n<p>{} Click a column of a table to sort it; hover over a bar, a point or a cell for its numbers.</p>\n",
        html_escape(INTRO.trim_end())
    );
    for g in &board.groups {
        group_html(&mut out, g);
    }
    if !board.skipped.is_empty() {
        out.push_str("<section class=\"skipped\"><h2>Skipped folders</h2><ul>\n");
        for s in &board.skipped {
            let _ = writeln!(out, "<li><code>{}</code>: {}</li>", html_escape(&s.dir.display().to_string()), html_escape(&s.why));
        }
        out.push_str("</ul></section>\n");
    }
    let _ = write!(out, "<script>{SCRIPT}</script>\n</body></html>\n");
    out
}

/// One group's section: the figures, the table, the heatmap, the notes, videos and provenance.
fn group_html(out: &mut String, g: &Group) {
    let _ = writeln!(out, "<section class=\"group\"><h2>{}</h2>", html_escape(&group_title(g)));
    out.push_str(LEGEND);
    let _ = write!(out, "<div class=\"figures\"><figure><figcaption>Success</figcaption>{}</figure>", success_chart_svg(g));
    let _ = write!(out, "<figure><figcaption>Success against ADE</figcaption>{}", ade_scatter_svg(g));
    let missing = without_ade(g);
    if !missing.is_empty() {
        let _ =
            write!(out, "<p class=\"note\">Not shown, no ADE (no valid prediction was scored): {}.</p>", html_escape(&missing.join("; ")));
    }
    out.push_str("</figure></div>\n");
    group_table_html(out, g);
    let _ = writeln!(out, "<h3>Per task</h3>\n{}", heatmap_html(g));
    for n in group_notes(g) {
        let _ = writeln!(out, "<p class=\"note\">{}</p>", html_escape(&n));
    }
    for e in g.entries.iter().filter(|e| !e.videos.is_empty()) {
        let links: Vec<String> =
            e.videos.iter().map(|v| format!("<a href=\"{}\">{}</a>", html_escape(&v.href), html_escape(&video_text(v)))).collect();
        let _ = writeln!(out, "<p class=\"videos\">Rollout videos, {}: {}</p>", html_escape(e.display_name()), links.join(", "));
    }
    for e in &g.entries {
        provenance_html(out, g, e);
    }
    out.push_str("</section>\n");
}

/// The columns of a group's table: (sort key, heading).
const HEADS: [(&str, &str); 12] = [
    ("rank", "rank"),
    ("model", "model"),
    ("success", "success"),
    ("ci", "95% CI"),
    ("mean_task_rate", "mean over tasks"),
    ("model_errors", "model errors"),
    ("ade_cm", "ADE (cm)"),
    ("fde_cm", "FDE (cm)"),
    ("latency_ms", "latency median (ms)"),
    ("latency_p95_ms", "p95 (ms)"),
    ("params", "params"),
    ("failures", "failures"),
];

/// A group's sortable table: the ranked rows, then the unranked ones and the paper's row, which
/// stay below whatever the sort.
fn group_table_html(out: &mut String, g: &Group) {
    out.push_str("<table class=\"board\"><thead><tr>");
    for (k, h) in HEADS {
        let class = if k == "model" || k == "failures" { " class=\"model\"" } else { "" };
        let _ = write!(out, "<th data-key=\"{k}\"{class}>{h}</th>");
    }
    out.push_str("</tr></thead>\n<tbody class=\"ranked\">\n");
    let mut reference_rows = Vec::new();
    for e in &g.entries {
        let class = match e.unranked() {
            None => "k-ranked",
            Some(Unranked::Privileged) => "k-privileged",
            Some(Unranked::AllModelErrors) => "k-errors",
        };
        let line = format!("<tr class=\"{class}\">{}</tr>", entry_cells(e).join(""));
        if e.rank.is_some() {
            let _ = writeln!(out, "{line}");
        } else {
            reference_rows.push(line);
        }
    }
    out.push_str("</tbody>\n<tbody class=\"reference\">");
    for line in reference_rows {
        let _ = writeln!(out, "{line}");
    }
    let mut row =
        vec![td("rank", "", "—", ""), td("model", "", &html_escape(&g.paper_label()), "model"), td("success", "", &paper_success(g), "")];
    row.extend(HEADS[3..].iter().map(|(k, _)| td(k, "", "—", "")));
    let _ = writeln!(out, "<tr class=\"k-paper\">{}</tr></tbody></table>", row.join(""));
}

/// One run's cells, each with its sort value.
fn entry_cells(e: &Entry) -> Vec<String> {
    let o = &e.summary.overall;
    let lat = e.summary.model_latency.as_ref();
    let rank = e.rank.map(|r| r.to_string()).unwrap_or_default();
    let failures: Vec<String> = e.summary.failures.iter().map(|(k, n)| format!("{k} {n}")).collect();
    let params = e.notes.params.map(|p| p.to_string()).unwrap_or_default();
    vec![
        td("rank", &rank, &rank_text(e), ""),
        td("model", e.display_name(), &model_html(e), "model"),
        td("success", &o.rate.to_string(), &format!("{}/{} ({})", o.successes, o.trials, pct(o.rate)), ""),
        td("ci", &o.ci_low.to_string(), &format!("[{}, {}]", pct(o.ci_low), pct(o.ci_high)), ""),
        td("mean_task_rate", &e.summary.mean_task_rate.to_string(), &pct(e.summary.mean_task_rate), ""),
        td("model_errors", &e.summary.model_errors.to_string(), &e.summary.model_errors.to_string(), ""),
        td("ade_cm", &sort_num(o.ade_cm), &opt(o.ade_cm, 2), ""),
        td("fde_cm", &sort_num(o.fde_cm), &opt(o.fde_cm, 2), ""),
        td("latency_ms", &sort_num(lat.map(|l| l.median_ms)), &opt(lat.map(|l| l.median_ms), 1), ""),
        td("latency_p95_ms", &sort_num(lat.map(|l| l.p95_ms)), &opt(lat.map(|l| l.p95_ms), 1), ""),
        td("params", &params, &params_text(e.notes.params), ""),
        td("failures", &failures.join(", "), &html_escape(&failures.join(", ")), "model"),
    ]
}

/// One run's provenance, folded in a `<details>`.
fn provenance_html(out: &mut String, g: &Group, e: &Entry) {
    let p = &e.provenance;
    let _ = write!(out, "<details><summary>provenance: {}</summary><ul>", html_escape(&marked(e.display_name(), &e.marks)));
    let mut items = vec![
        format!("model <code>{}</code>", html_escape(&e.model)),
        format!("run directory: <code>{}</code>", html_escape(&e.dir.display().to_string())),
        format!(
            "flowbench {} (git {}{})",
            html_escape(&p.flowbench_version),
            html_escape(&p.git_sha),
            if p.git_dirty { ", with uncommitted changes" } else { "" }
        ),
        format!("tasks sha256 {}", html_escape(&tasks_sha(p))),
        format!("packages: {}", html_escape(&p.packages.iter().map(|(k, v)| format!("{k} {v}")).collect::<Vec<_>>().join(", "))),
        format!("config hash {}, evaluation hash {}", html_escape(&p.config_hash), html_escape(&g.eval_hash)),
        format!("base seed {}, {} per task, started {}", p.base_seed, count(p.trials, "trial"), html_escape(&p.started_at)),
        format!("CPU: {}", html_escape(if p.cpu.is_empty() { "—" } else { &p.cpu })),
    ];
    let seeds: Vec<String> = e
        .seeds
        .iter()
        .map(|(t, s)| format!("{}: {}", html_escape(t), s.iter().map(u64::to_string).collect::<Vec<_>>().join(", ")))
        .collect();
    items.push(format!("seeds: <details><summary>{} tasks</summary>{}</details>", e.seeds.len(), seeds.join("<br>")));
    for it in items {
        let _ = write!(out, "<li>{it}</li>");
    }
    out.push_str("</ul></details>\n");
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: a one-trial group's title said "1 trials per task".
    #[test]
    fn counts_in_the_title_and_the_provenance_agree_with_their_number() {
        let mut one = crate::report::leaderboard::tests::entry("m", 1, false);
        one.provenance.trials = 1;
        let mut g = crate::report::leaderboard::tests::group(&["safe-open"], vec![one]);
        g.task_set[0].1 = 1;
        assert!(group_title(&g).contains("on mujoco, 1 task, 1 trial per task,"), "{}", group_title(&g));
        let mut html = String::new();
        provenance_html(&mut html, &g, &g.entries[0]);
        assert!(html.contains("base seed 0, 1 trial per task,"), "{html}");
        let mut md = String::new();
        crate::report::leaderboard_md::provenance_md(&mut md, &g);
        assert!(md.contains("1 trial per task;") && !md.contains("trials per task"), "{md}");
    }

    #[test]
    fn the_page_has_the_figures_the_badges_and_the_skipped_folders() {
        let html = leaderboard_html(&crate::report::leaderboard_md::tests::board());
        // Five runs and the paper's row in the success chart, the same rows in the heatmap.
        assert_eq!(html.matches("<g class=\"bar ").count(), 6, "{html}");
        assert_eq!(html.matches("<tr class=\"k-").count(), 2 * 6, "the board's and the heatmap's rows");
        // Every run has an ADE, so every run is a point of the scatter and none is named under it.
        assert_eq!(html.matches("<g class=\"point ").count(), 5);
        assert!(!html.contains("Not shown, no ADE"), "{html}");
        assert!(html.contains("<a href=\"https://example.org/a\">Model A</a><code class=\"spec\">python:a.py:A</code>"), "{html}");
        assert!(html.contains("class=\"mark m-privileged\"") && html.contains("class=\"mark m-all-model-errors\""), "{html}");
        assert!(html.contains("<li><code>runs/half</code>: no summary.json"), "{html}");
        assert!(html.contains("<td data-key=\"model_errors\" data-sort=\"10\">10</td>"), "{html}");
    }
}
