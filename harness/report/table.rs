//! The results table in the paper's layout (Markdown) and as CSV with stable columns.

use std::collections::BTreeMap;
use std::fmt::Write;

use crate::judge::failure::FailureLabel;
use crate::report::marks::Mark;
use crate::report::paper::{paper_pooled, paper_row};
use crate::report::summary::{task_order, Summary, TaskSummary};

/// The stable CSV header; scripts index by these names.
pub const CSV_HEADER: &str = "task,object,action,trials,successes,rate,ci_low,ci_high,\
paper_successes,paper_trials,assisted_grasp,failures,ade_cm,fde_cm,min_ade_cm,model_errors,grasp_disturbed";

pub(crate) const ASSISTED_MARK: &str = "†";
pub(crate) const ASSISTED_NOTE: &str = "† assisted_grasp: the cloth is held by a weld constraint.";
const NA_NOTE: &str = "n/a: unsupported on this backend; never counted.";

/// Whole percent, rounding halves up (`{:.0}` would round them to even).
pub(crate) fn pct(x: f64) -> String {
    format!("{}%", (x * 100.0).round() as i64)
}

fn frac(successes: u32, trials: u32) -> String {
    let rate = if trials == 0 { 0.0 } else { successes as f64 / trials as f64 };
    format!("{successes}/{trials} ({})", pct(rate))
}

/// Object and action for a task: the paper's names, or for a task the paper lacks, the id split
/// at its first `-` (`kettle-pour` → `kettle`, `pour`).
fn object_action(task: &str) -> (String, String) {
    match paper_row(task) {
        Some(r) => (r.object.to_string(), r.action.to_string()),
        None => match task.split_once('-') {
            Some((o, a)) => (o.to_string(), a.to_string()),
            None => (task.to_string(), String::new()),
        },
    }
}

/// Failure counts in the closed set's precedence order (the most severe first), then any
/// label outside it by name.
fn ordered_failures(f: &BTreeMap<String, u32>) -> Vec<(&str, u32)> {
    let known: Vec<&str> = FailureLabel::ALL.iter().map(|l| l.as_str()).collect();
    let mut out: Vec<(&str, u32)> = known.iter().filter_map(|k| f.get(*k).map(|&n| (*k, n))).collect();
    out.extend(f.iter().filter(|(k, _)| !known.contains(&k.as_str())).map(|(k, &n)| (k.as_str(), n)));
    out
}

fn failures_md(f: &BTreeMap<String, u32>) -> String {
    let parts: Vec<String> = ordered_failures(f).into_iter().map(|(k, n)| format!("{k}×{n}")).collect();
    if parts.is_empty() {
        "—".to_string()
    } else {
        parts.join(", ")
    }
}

fn failures_csv(f: &BTreeMap<String, u32>) -> String {
    let parts: Vec<String> = ordered_failures(f).into_iter().map(|(k, n)| format!("{k}:{n}")).collect();
    parts.join(";")
}

/// A row is a counted task or an n/a one.
enum Row<'a> {
    Counted(&'a TaskSummary),
    Na(&'a str),
}

impl Row<'_> {
    fn task(&self) -> &str {
        match self {
            Row::Counted(t) => &t.task,
            Row::Na(t) => t,
        }
    }
}

fn rows(s: &Summary) -> Vec<Row<'_>> {
    let mut rows: Vec<Row> = s
        .tasks
        .iter()
        .filter(|t| !s.na_tasks.contains(&t.task))
        .map(Row::Counted)
        .chain(s.na_tasks.iter().map(|t| Row::Na(t.as_str())))
        .collect();
    rows.sort_by(|a, b| task_order(a.task(), b.task()));
    rows
}

fn paper_md(task: &str) -> String {
    paper_row(task).map(|r| frac(r.successes, r.trials)).unwrap_or_else(|| "—".to_string())
}

/// The paper's layout: one row per task grouped by object (the object named on its first row),
/// the paper's real-robot result alongside, and a pooled **Overall** row. The run's `marks`
/// (`report::marks`) are explained under the table; the title should carry them too.
pub fn table_markdown(s: &Summary, title: &str, marks: &[Mark]) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "## {title}\n");
    out.push_str("| object | action | success | 95% CI | paper (real robot) | ADE / FDE (cm) | failures |\n");
    out.push_str("|---|---|---|---|---|---|---|\n");
    let mut last_object: Option<String> = None;
    let mut any_assisted = false;
    let mut any_na = false;
    for row in rows(s) {
        let task = row.task();
        let (object, mut action) = object_action(task);
        let object_cell = if last_object.as_deref() == Some(object.as_str()) { String::new() } else { object.clone() };
        last_object = Some(object);
        let (success, ci, ade, failures) = match row {
            Row::Counted(t) => {
                if t.assisted_grasp {
                    action.push_str(ASSISTED_MARK);
                    any_assisted = true;
                }
                (
                    frac(t.successes, t.trials),
                    format!("[{}, {}]", pct(t.ci_low), pct(t.ci_high)),
                    ade_md(t.ade_cm, t.fde_cm),
                    failures_md(&t.failures),
                )
            }
            Row::Na(_) => {
                any_na = true;
                ("n/a".to_string(), "—".to_string(), "—".to_string(), "—".to_string())
            }
        };
        let _ = writeln!(out, "| {object_cell} | {action} | {success} | {ci} | {} | {ade} | {failures} |", paper_md(task));
    }
    let o = &s.overall;
    let paper = paper_overall(s).map(|(ps, pn)| frac(ps, pn)).unwrap_or_else(|| "—".to_string());
    let _ = writeln!(
        out,
        "| **Overall** | | **{}**, mean over tasks {} | [{}, {}] | {paper} | {} | {} |",
        frac(o.successes, o.trials),
        pct(s.mean_task_rate),
        pct(o.ci_low),
        pct(o.ci_high),
        ade_md(o.ade_cm, o.fde_cm),
        failures_md(&s.failures)
    );
    let mut notes: Vec<String> = crate::report::marks::notes([marks]).into_iter().map(String::from).collect();
    if let (Some(mm), Some(deg)) = (s.median_track_err_mm, s.median_track_err_deg) {
        notes.push(format!("Tracking error (commanded vs reached TCP after each policy step), median: {mm:.1} mm, {deg:.2}°."));
    }
    if any_assisted {
        notes.push(ASSISTED_NOTE.to_string());
    }
    if any_na {
        notes.push(NA_NOTE.to_string());
    }
    if s.model_errors > 0 {
        notes.push(format!("model_error in {} episode(s): check the model plugin.", s.model_errors));
    }
    if s.grasp_disturbed > 0 {
        notes.push(format!(
            "grasp_disturbed in {} episode(s): the harness's grasp phase moved the task measure (≥ 1 cm or ≥ 2°); \
             a harness fault, counted as failure.",
            s.grasp_disturbed
        ));
    }
    if let Some(l) = &s.model_latency {
        notes.push(format!("model latency: median {:.1} ms, p95 {:.1} ms over {} calls.", l.median_ms, l.p95_ms, l.calls));
    }
    if let Some(m) = s.overall.min_ade_cm {
        notes.push(format!("minADE over the samples: {m:.2} cm."));
    }
    if !notes.is_empty() {
        out.push('\n');
        for n in notes {
            let _ = writeln!(out, "{n}  ");
        }
    }
    out
}

/// The paper's pooled figure over the run's counted tasks (not its n/a ones), which the
/// **Overall** row is set beside; `None` when the paper lacks one of them.
fn paper_overall(s: &Summary) -> Option<(u32, u32)> {
    paper_pooled(s.tasks.iter().filter(|t| !s.na_tasks.contains(&t.task)).map(|t| t.task.as_str()))
}

/// ADE / FDE in cm, or — without predictions.
fn ade_md(ade: Option<f64>, fde: Option<f64>) -> String {
    match (ade, fde) {
        (Some(a), Some(f)) => format!("{a:.2} / {f:.2}"),
        _ => "—".to_string(),
    }
}

fn opt_csv(x: Option<f64>) -> String {
    x.map(|v| format!("{v:.4}")).unwrap_or_default()
}

fn count(f: &BTreeMap<String, u32>, label: FailureLabel) -> u32 {
    f.get(label.as_str()).copied().unwrap_or(0)
}

/// Quotes a CSV field only when it needs it, so ordinary rows stay plain.
pub(crate) fn csv_field(x: &str) -> String {
    if x.contains([',', '"', '\n']) {
        format!("\"{}\"", x.replace('"', "\"\""))
    } else {
        x.to_string()
    }
}

/// One row per task (n/a tasks with empty rates and `n/a` as their failures) and an `overall`
/// row, under [`CSV_HEADER`].
pub fn table_csv(s: &Summary) -> String {
    let mut out = String::new();
    out.push_str(CSV_HEADER);
    out.push('\n');
    for row in rows(s) {
        let task = row.task();
        let (object, action) = object_action(task);
        let (ps, pn) = paper_row(task).map(|r| (r.successes.to_string(), r.trials.to_string())).unwrap_or_default();
        let rest = match row {
            Row::Counted(t) => format!(
                "{},{},{:.4},{:.4},{:.4},{ps},{pn},{},{},{},{},{},{},{}",
                t.trials,
                t.successes,
                t.rate,
                t.ci_low,
                t.ci_high,
                t.assisted_grasp,
                failures_csv(&t.failures),
                opt_csv(t.ade_cm),
                opt_csv(t.fde_cm),
                opt_csv(t.min_ade_cm),
                count(&t.failures, FailureLabel::ModelError),
                count(&t.failures, FailureLabel::GraspDisturbed)
            ),
            Row::Na(_) => format!("0,0,,,,{ps},{pn},false,n/a,,,,0,0"),
        };
        let _ = writeln!(out, "{},{},{},{rest}", csv_field(task), csv_field(&object), csv_field(&action));
    }
    let o = &s.overall;
    let (ps, pn) = paper_overall(s).map(|(ps, pn)| (ps.to_string(), pn.to_string())).unwrap_or_default();
    let _ = writeln!(
        out,
        "overall,,,{},{},{:.4},{:.4},{:.4},{ps},{pn},{},{},{},{},{},{},{}",
        o.trials,
        o.successes,
        o.rate,
        o.ci_low,
        o.ci_high,
        s.tasks.iter().any(|t| t.assisted_grasp),
        failures_csv(&s.failures),
        opt_csv(o.ade_cm),
        opt_csv(o.fde_cm),
        opt_csv(o.min_ade_cm),
        s.model_errors,
        s.grasp_disturbed
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::judge::failure::FailureLabel::*;
    use crate::report::summary::summarize;
    use crate::results::record::tests::rec;

    fn synthetic() -> Summary {
        let mut rs = Vec::new();
        // mug-pickup 9/10: one timeout.
        for i in 0..10 {
            rs.push(rec("mug-pickup", i, (i == 3).then_some(Timeout)));
        }
        // mug-putdown 7/10: ik_failure ×2, timeout ×1.
        for i in 0..10 {
            let f = match i {
                0 | 1 => Some(IkFailure),
                2 => Some(Timeout),
                _ => None,
            };
            rs.push(rec("mug-putdown", i, f));
        }
        // clothes-fold 10/10, assisted.
        for i in 0..10 {
            rs.push(rec("clothes-fold", i, None));
        }
        summarize(&rs, &["safe-open".to_string()])
    }

    #[test]
    fn markdown_rows() {
        let s = synthetic();
        assert_eq!((s.overall.successes, s.overall.trials), (26, 30));
        let md = table_markdown(&s, "oracle on mujoco", &[]);
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines[0], "## oracle on mujoco");
        assert_eq!(lines[2], "| object | action | success | 95% CI | paper (real robot) | ADE / FDE (cm) | failures |");
        // 9/10 → Wilson [59.6%, 98.2%].
        assert_eq!(lines[4], "| Mug | pickup | 9/10 (90%) | [60%, 98%] | 10/10 (100%) | 0.45 / 0.90 | timeout×1 |");
        // Same object: blank object cell; failures in precedence order.
        assert_eq!(lines[5], "|  | putdown | 7/10 (70%) | [40%, 89%] | 9/10 (90%) | 0.45 / 0.90 | ik_failure×2, timeout×1 |");
        assert_eq!(lines[6], "| Clothes | fold† | 10/10 (100%) | [72%, 100%] | 8/10 (80%) | 0.45 / 0.90 | — |");
        assert_eq!(lines[7], "| Safe | open | n/a | — | 9/10 (90%) | — | — |");
        // 26/30 pooled; the mean over tasks is (0.9 + 0.7 + 1.0) / 3. Beside it the paper over the
        // same counted tasks, 27/30 (regression: the paper's 146/180 over all 18 stood there).
        let (lo, hi) = (s.overall.ci_low, s.overall.ci_high);
        assert_eq!(
            lines[8],
            format!(
                "| **Overall** | | **26/30 (87%)**, mean over tasks 87% | [{}, {}] | 27/30 (90%) | 0.45 / 0.90 | ik_failure×2, timeout×2 |",
                pct(lo),
                pct(hi)
            )
        );
        assert_eq!(pct(lo), "70%");
        assert_eq!(pct(hi), "95%");
        assert!(md.contains(ASSISTED_NOTE));
        assert!(md.contains(NA_NOTE));
        // Latency over every call: 1 ms and 2 + trial ms per episode (nearest-rank p95).
        assert!(md.contains("model latency: median 1.5 ms, p95 10.0 ms over 60 calls."), "{md}");
        assert!(md.contains("Tracking error (commanded vs reached TCP after each policy step), median: 1.0 mm, 0.10°."), "{md}");
        assert!(!md.contains("privileged"), "{md}");
        let md = table_markdown(&s, "oracle [privileged] on mujoco", &[Mark::Privileged]);
        assert!(md.contains(Mark::Privileged.note()), "{md}");
    }

    #[test]
    fn csv_rows() {
        let s = synthetic();
        let csv = table_csv(&s);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], CSV_HEADER);
        assert_eq!(
            lines[0].split(',').collect::<Vec<_>>(),
            [
                "task",
                "object",
                "action",
                "trials",
                "successes",
                "rate",
                "ci_low",
                "ci_high",
                "paper_successes",
                "paper_trials",
                "assisted_grasp",
                "failures",
                "ade_cm",
                "fde_cm",
                "min_ade_cm",
                "model_errors",
                "grasp_disturbed"
            ]
        );
        assert_eq!(lines[1], "mug-pickup,Mug,pickup,10,9,0.9000,0.5958,0.9821,10,10,false,timeout:1,0.4500,0.9000,,0,0");
        assert!(lines[2].starts_with("mug-putdown,Mug,putdown,10,7,0.7000,"));
        assert!(lines[2].ends_with(",9,10,false,ik_failure:2;timeout:1,0.4500,0.9000,,0,0"));
        assert!(lines[3].starts_with("clothes-fold,Clothes,fold,10,10,1.0000,"));
        assert!(lines[3].ends_with(",8,10,true,,0.4500,0.9000,,0,0"));
        assert_eq!(lines[4], "safe-open,Safe,open,0,0,,,,9,10,false,n/a,,,,0,0");
        assert!(lines[5].starts_with("overall,,,30,26,0.8667,"));
        // The paper over the same three counted tasks (the n/a safe-open left out): 27/30.
        assert!(lines[5].ends_with(",27,30,true,ik_failure:2;timeout:2,0.4500,0.9000,,0,0"));
        assert_eq!(lines.len(), 6);
        for l in &lines {
            assert_eq!(l.split(',').count(), 17, "{l}");
        }
    }

    #[test]
    fn unknown_tasks_and_quoting() {
        let s = summarize(&[rec("kettle-pour", 0, Some(ModelError))], &[]);
        let md = table_markdown(&s, "t", &[]);
        assert!(md.contains("| kettle | pour | 0/1 (0%) | [0%, 79%] | — | 0.00 / 0.00 | model_error×1 |"));
        assert!(md.contains("model_error in 1 episode(s)"));
        // The paper has no kettle-pour: no pooled figure beside the run's.
        assert!(md.lines().any(|l| l.starts_with("| **Overall** |") && l.contains("] | — |")), "{md}");
        assert!(!md.contains(ASSISTED_NOTE));
        let csv = table_csv(&s);
        assert!(csv.contains("kettle-pour,kettle,pour,1,0,0.0000,0.0000,0.7935,,,false,model_error:1,0.0000,0.0000,,1,0"));
        assert!(csv.contains("\noverall,,,1,0,0.0000,0.0000,0.7935,,,false,"), "{csv}");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        // grasp_disturbed is the harness's fault: a failure in the rates, a note and a column apart.
        let s = summarize(&[rec("toycar-putdown", 0, Some(GraspDisturbed)), rec("toycar-putdown", 1, None)], &[]);
        let md = table_markdown(&s, "t", &[]);
        assert!(md.contains("| 1/2 (50%) |") && md.contains("grasp_disturbed×1"), "{md}");
        assert!(md.contains("grasp_disturbed in 1 episode(s)"), "{md}");
        assert!(!md.contains("model_error in"), "{md}");
        let csv = table_csv(&s);
        assert!(csv.lines().nth(1).unwrap().ends_with(",grasp_disturbed:1,0.0500,0.1000,,0,1"), "{csv}");
        assert!(csv.lines().last().unwrap().ends_with(",0,1"), "{csv}");
        assert_eq!(pct(0.125), "13%");
    }
}
