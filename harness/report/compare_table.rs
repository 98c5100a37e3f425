//! The text of a comparison: `compare.md`, `compare.csv` with stable columns, and the power note.

use std::collections::BTreeSet;
use std::fmt::Write;

use crate::report::compare::{Comparison, Design, Difference, Rate, Side, Verdict, ALPHA};
use crate::report::marks::{marked, marks};
use crate::report::power::{min_detectable_drop_paired, min_detectable_drop_unpaired, Sides};
use crate::report::table::{csv_field, pct};

/// The stable CSV header of `compare.csv`; scripts index by these names. docs/results.md documents them.
pub const COMPARE_CSV_HEADER: &str = "task,a_trials,a_successes,a_rate,a_ci_low,a_ci_high,\
b_trials,b_successes,b_rate,b_ci_low,b_ci_high,diff,test,a_only,b_only,diff_ci_low,diff_ci_high,\
p,p_holm,p_worse,p_worse_holm,verdict";

const NA_NOTE: &str = "n/a: the task is unsupported on that run's backend, or was not run; never counted.";

/// Provenance in one phrase: "oracle [privileged] on mujoco, config c1b4…" (with the run's
/// marks, `report::marks`).
pub fn run_label(s: &Side) -> String {
    let p = &s.provenance;
    format!("{} on {}, config {}", marked(&p.model, &marks(p)), p.backend, p.config_hash)
}

fn side_line(name: &str, s: &Side) -> String {
    let p = &s.provenance;
    format!("- **{name}**: {}, base seed {}, git {} (`{}`)", run_label(s), p.base_seed, p.git_sha, s.dir.display())
}

/// The test in words, for the header and the gate's lines.
pub fn method(c: &Comparison, sides: Sides) -> String {
    let k = c.common().count();
    let test = match c.design {
        Design::Paired => "exact McNemar",
        Design::Unpaired { .. } => "Fisher exact",
    };
    format!("{} {test}, Holm over {k} task{}, α = {ALPHA}", sides.as_str(), if k == 1 { "" } else { "s" })
}

fn design_line(c: &Comparison) -> String {
    let pairs = c.overall.a.trials;
    match &c.design {
        Design::Paired => format!(
            "- **Paired**: every common task has the same trials and seeds in both runs, so episodes pair up by (task, trial, \
             seed). Test: {}; the overall row is one test on all {pairs} pairs.",
            method(c, Sides::Two)
        ),
        Design::Unpaired { reason } => format!(
            "- **Unpaired** ({reason}): Newcombe's 95% interval for B − A. Test: {}; the overall row is one test on the pooled \
             counts.",
            method(c, Sides::Two)
        ),
    }
}

/// A difference in points, signed; 0 without a sign.
pub fn points(diff: f64) -> String {
    let v = diff * 100.0;
    if v.abs() < 0.05 {
        "0.0".to_string()
    } else {
        format!("{v:+.1}")
    }
}

/// A p-value for people: four decimals, or two significant digits when smaller.
pub fn fmt_p(p: f64) -> String {
    if p >= 1e-4 {
        format!("{p:.4}")
    } else {
        format!("{p:.1e}")
    }
}

fn frac(r: &Rate) -> String {
    format!("{}/{} ({})", r.successes, r.trials, pct(r.rate))
}

fn ci(r: &Rate) -> String {
    format!("[{}, {}]", pct(r.ci_low), pct(r.ci_high))
}

fn rate_cells(r: Option<&Rate>) -> (String, String) {
    r.map_or(("n/a".to_string(), "—".to_string()), |r| (frac(r), ci(r)))
}

/// The test's own cell: the discordant pairs, or Newcombe's interval in points.
fn detail(d: &Difference) -> String {
    match (d.discordant, d.interval) {
        (Some((only_a, only_b)), _) => format!("{only_a} / {only_b}"),
        (None, Some((lo, hi))) => format!("[{}, {}]", points(lo), points(hi)),
        (None, None) => "—".to_string(),
    }
}

/// `compare.md`: a header naming both runs and the test, one row per task (n/a ones included),
/// the pooled **Overall** row, then the power note.
pub fn compare_markdown(c: &Comparison) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "## Compare: A = {} vs B = {}\n", run_label(&c.a), run_label(&c.b));
    let _ = writeln!(out, "{}", side_line("A", &c.a));
    let _ = writeln!(out, "{}", side_line("B", &c.b));
    let _ = writeln!(out, "{}\n", design_line(c));
    let detail_header = match c.design {
        Design::Paired => "A only / B only",
        Design::Unpaired { .. } => "B − A 95% CI",
    };
    let _ = writeln!(out, "| task | A | A 95% CI | B | B 95% CI | B − A (points) | {detail_header} | p | p (Holm) | verdict |");
    out.push_str("|---|---|---|---|---|---|---|---|---|---|\n");
    for t in &c.tasks {
        let (a, a_ci) = rate_cells(t.a.as_ref());
        let (b, b_ci) = rate_cells(t.b.as_ref());
        let rest = match &t.test {
            Some(test) => {
                let d = &test.difference;
                let verdict = Verdict::of(d.diff, test.p_holm);
                format!("{} | {} | {} | {} | {}", points(d.diff), detail(d), fmt_p(d.p), fmt_p(test.p_holm), verdict.as_str())
            }
            None => "— | — | — | — | n/a".to_string(),
        };
        let _ = writeln!(out, "| {} | {a} | {a_ci} | {b} | {b_ci} | {rest} |", t.task);
    }
    let o = &c.overall;
    let d = &o.difference;
    let _ = writeln!(
        out,
        "| **Overall** ({} common tasks) | **{}** | {} | **{}** | {} | {} | {} | {} | — | **{}** |",
        c.common().count(),
        frac(&o.a),
        ci(&o.a),
        frac(&o.b),
        ci(&o.b),
        points(d.diff),
        detail(d),
        fmt_p(d.p),
        Verdict::of(d.diff, d.p).as_str()
    );
    out.push('\n');
    let _ = writeln!(out, "{}  ", power_note(c, Sides::Two));
    if !c.na_tasks().is_empty() {
        let _ = writeln!(out, "{NA_NOTE}  ");
    }
    let (ma, mb) = (marks(&c.a.provenance), marks(&c.b.provenance));
    for note in crate::report::marks::notes([&ma[..], &mb[..]]) {
        let _ = writeln!(out, "{note}  ");
    }
    out
}

fn drop_text(count: Option<u64>, n: u64, unit: &str) -> String {
    match count {
        Some(k) => format!("with ≥ {k} of {n} {unit} ({} points)", points(k as f64 / n as f64).trim_start_matches('+')),
        // Even every one of them changing would not reach α: say so rather than give a size.
        None => format!("at no size, since {} {} too few", crate::spec::words::count(n, "trial"), if n == 1 { "is" } else { "are" }),
    }
}

/// The power note: for the trial counts of this comparison, the smallest drop the test could
/// detect at [`ALPHA`], per task (with Holm over the common tasks) and overall, in the best case
/// (report/power.rs says what that is).
pub fn power_note(c: &Comparison, sides: Sides) -> String {
    let k = c.common().count();
    // Tasks with the same trial counts share one figure; sorted, so the note is stable.
    let sizes: BTreeSet<(u64, u64)> = c.common().filter_map(|(t, _)| Some((t.a?.trials, t.b?.trials))).collect();
    let (oa, ob) = (c.overall.a.trials, c.overall.b.trials);
    let change = match sides {
        Sides::One => "drop",
        Sides::Two => "change",
    };
    match c.design {
        Design::Paired => {
            let per_task: Vec<String> =
                sizes.iter().map(|&(n, _)| drop_text(min_detectable_drop_paired(n, ALPHA, k, sides), n, "pairs changed")).collect();
            format!(
                "Power ({} exact McNemar at α = {ALPHA}, best case: every changed pair one way): a task's {change} is detectable \
                 (Holm over {k}) {}; the overall one {}.",
                sides.as_str(),
                per_task.join("; "),
                drop_text(min_detectable_drop_paired(oa, ALPHA, 1, sides), oa, "pairs changed")
            )
        }
        Design::Unpaired { .. } => {
            let per_task: Vec<String> = sizes
                .iter()
                .map(|&(na, nb)| drop_text(min_detectable_drop_unpaired(na, nb, ALPHA, k, sides), nb, "B trials failing"))
                .collect();
            format!(
                "Power ({} Fisher exact test at α = {ALPHA}, best case: A at n/n): a task's {change} is detectable (Holm over {k}) \
                 {}; the overall one {}.",
                sides.as_str(),
                per_task.join("; "),
                drop_text(min_detectable_drop_unpaired(oa, ob, ALPHA, 1, sides), ob, "B trials failing")
            )
        }
    }
}

fn rate_csv(r: Option<&Rate>) -> String {
    r.map_or("0,0,,,".to_string(), |r| format!("{},{},{:.4},{:.4},{:.4}", r.trials, r.successes, r.rate, r.ci_low, r.ci_high))
}

/// `diff,test,a_only,b_only,diff_ci_low,diff_ci_high,p` of a difference.
fn difference_csv(c: &Comparison, d: &Difference) -> String {
    let test = match c.design {
        Design::Paired => "mcnemar",
        Design::Unpaired { .. } => "fisher",
    };
    let (only_a, only_b) = d.discordant.map_or((String::new(), String::new()), |(x, y)| (x.to_string(), y.to_string()));
    let (lo, hi) = d.interval.map_or((String::new(), String::new()), |(lo, hi)| (format!("{lo:.4}"), format!("{hi:.4}")));
    format!("{:.4},{test},{only_a},{only_b},{lo},{hi},{:.6}", d.diff, d.p)
}

/// One row per task under [`COMPARE_CSV_HEADER`], then an `overall` row (whose Holm columns are
/// empty: it is a single test). An n/a side has `0,0` trials and successes and empty rates; an
/// n/a task has test and verdict `n/a` and empty test columns.
pub fn compare_csv(c: &Comparison) -> String {
    let mut out = String::new();
    out.push_str(COMPARE_CSV_HEADER);
    out.push('\n');
    for t in &c.tasks {
        let rest = match &t.test {
            Some(test) => {
                let d = &test.difference;
                format!(
                    "{},{:.6},{:.6},{:.6},{}",
                    difference_csv(c, d),
                    test.p_holm,
                    d.p_worse,
                    test.p_worse_holm,
                    Verdict::of(d.diff, test.p_holm).as_str()
                )
            }
            None => ",n/a,,,,,,,,,n/a".to_string(),
        };
        let _ = writeln!(out, "{},{},{},{rest}", csv_field(&t.task), rate_csv(t.a.as_ref()), rate_csv(t.b.as_ref()));
    }
    let o = &c.overall;
    let d = &o.difference;
    let _ = writeln!(
        out,
        "overall,{},{},{},,{:.6},,{}",
        rate_csv(Some(&o.a)),
        rate_csv(Some(&o.b)),
        difference_csv(c, d),
        d.p_worse,
        Verdict::of(d.diff, d.p).as_str()
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::compare::compare;
    use crate::report::compare::tests::{run, task_eps};

    fn paired() -> Comparison {
        let a =
            run("oracle", [task_eps("mug-pickup", 10, 10), task_eps("safe-open", 10, 9), task_eps("clothes-fold", 10, 10)].concat(), &[]);
        let b = run("reversed", [task_eps("mug-pickup", 10, 0), task_eps("safe-open", 10, 9)].concat(), &["clothes-fold"]);
        compare(&a, &b).unwrap()
    }

    #[test]
    fn markdown_rows() {
        let md = compare_markdown(&paired());
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines[0], "## Compare: A = oracle on mujoco, config 0123 vs B = reversed on mujoco, config 0123");
        assert_eq!(lines[2], "- **A**: oracle on mujoco, config 0123, base seed 0, git abc (`runs/oracle`)");
        assert!(lines[4].starts_with("- **Paired**: ") && lines[4].contains("Test: two-sided exact McNemar, Holm over 2 tasks, α = 0.05;"));
        assert!(lines[4].contains("the overall row is one test on all 20 pairs."), "{}", lines[4]);
        assert_eq!(lines[6], "| task | A | A 95% CI | B | B 95% CI | B − A (points) | A only / B only | p | p (Holm) | verdict |");
        // 10 of 10 flipped: p = 2 · 2^-10, Holm × 2.
        assert_eq!(
            lines[8],
            "| mug-pickup | 10/10 (100%) | [72%, 100%] | 0/10 (0%) | [0%, 28%] | -100.0 | 10 / 0 | 0.0020 | 0.0039 | worse |"
        );
        assert_eq!(lines[9], "| clothes-fold | 10/10 (100%) | [72%, 100%] | n/a | — | — | — | — | — | n/a |");
        assert_eq!(
            lines[10],
            "| safe-open | 9/10 (90%) | [60%, 98%] | 9/10 (90%) | [60%, 98%] | 0.0 | 0 / 0 | 1.0000 | 1.0000 | no detectable difference |"
        );
        assert!(lines[11].starts_with("| **Overall** (2 common tasks) | **19/20 (95%)** | [76%, 99%] | **9/20 (45%)** |"), "{}", lines[11]);
        assert!(lines[11].ends_with("| -50.0 | 10 / 0 | 0.0020 | — | **worse** |"), "{}", lines[11]);
        assert!(lines[13].starts_with("Power (two-sided exact McNemar"), "{}", lines[13]);
        // Holm over 2 at 10 pairs: 2 · 2^-d ≤ 0.025 → d = 7; overall 20 pairs: d = 6.
        assert!(
            lines[13].contains("a task's change is detectable (Holm over 2) with ≥ 7 of 10 pairs changed (70.0 points)"),
            "{}",
            lines[13]
        );
        assert!(lines[13].contains("the overall one with ≥ 6 of 20 pairs changed (30.0 points)"), "{}", lines[13]);
        assert!(md.contains(NA_NOTE));
    }

    #[test]
    fn csv_rows() {
        let csv = compare_csv(&paired());
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], COMPARE_CSV_HEADER);
        let columns = lines[0].split(',').count();
        assert_eq!(columns, 22);
        for l in &lines {
            assert_eq!(l.split(',').count(), columns, "{l}");
        }
        assert_eq!(
            lines[1],
            "mug-pickup,10,10,1.0000,0.7225,1.0000,10,0,0.0000,0.0000,0.2775,-1.0000,mcnemar,10,0,,,0.001953,0.003906,0.000977,0.001953,worse"
        );
        assert_eq!(lines[2], "clothes-fold,10,10,1.0000,0.7225,1.0000,0,0,,,,,n/a,,,,,,,,,n/a");
        assert!(lines[3].starts_with("safe-open,10,9,0.9000,"));
        assert!(lines[3].ends_with(",0.0000,mcnemar,0,0,,,1.000000,1.000000,1.000000,1.000000,no detectable difference"));
        assert!(lines[4].starts_with("overall,20,19,0.9500,"));
        assert!(lines[4].ends_with(",-0.5000,mcnemar,10,0,,,0.001953,,0.000977,,worse"), "{}", lines[4]);
        assert_eq!(lines.len(), 5);
    }

    #[test]
    fn unpaired_shows_newcombe() {
        let a = run("a", task_eps("mug-pickup", 10, 10), &[]);
        let mut eb = task_eps("mug-pickup", 10, 3);
        for r in &mut eb {
            r.seed += 1000;
        }
        let c = compare(&a, &run("b", eb, &[])).unwrap();
        let md = compare_markdown(&c);
        assert!(md.contains("- **Unpaired** (mug-pickup trial 0: seed 0 in A, 1000 in B): Newcombe's 95% interval"), "{md}");
        assert!(md.contains("| B − A 95% CI |"));
        let (lo, hi) = c.tasks[0].test.as_ref().unwrap().difference.interval.unwrap();
        assert!(md.contains(&format!("| -70.0 | [{}, {}] |", points(lo), points(hi))), "{md}");
        assert!(md.contains("Power (two-sided Fisher exact test at α = 0.05, best case: A at n/n)"), "{md}");
        let csv = compare_csv(&c);
        let row = csv.lines().nth(1).unwrap();
        assert!(row.contains(",-0.7000,fisher,,,"), "{row}");
        assert!(row.ends_with(",worse"), "{row}");
    }

    #[test]
    fn a_privileged_or_dirty_side_is_marked() {
        let a = run("oracle", task_eps("mug-pickup", 10, 10), &[]);
        let b = run("mine", task_eps("mug-pickup", 10, 7), &[]);
        assert!(!compare_markdown(&compare(&a, &b).unwrap()).contains("privileged"));
        let mut a = a;
        a.summary.provenance.privileged = true;
        let mut b = b;
        b.summary.provenance.git_dirty = true;
        let md = compare_markdown(&compare(&a, &b).unwrap());
        assert!(md.starts_with("## Compare: A = oracle [privileged] on mujoco, config 0123 vs B = mine [dirty tree] on mujoco"), "{md}");
        assert!(
            md.contains(crate::report::marks::Mark::Privileged.note()) && md.contains(crate::report::marks::Mark::DirtyTree.note()),
            "{md}"
        );
    }

    #[test]
    fn number_formats() {
        assert_eq!(points(-0.8), "-80.0");
        assert_eq!(points(0.0), "0.0");
        assert_eq!(points(-1e-9), "0.0");
        assert_eq!(points(1.0 / 3.0), "+33.3");
        assert_eq!(fmt_p(0.03125), "0.0312");
        assert_eq!(fmt_p(1.0), "1.0000");
        assert_eq!(fmt_p(1.2e-20), "1.2e-20");
    }
}
