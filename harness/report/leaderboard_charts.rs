//! The leaderboard page's figures, one group at a time: the success chart (pooled success with
//! its 95% Wilson whiskers, `report::stats`), success against ADE, and the per-task heatmap.
//! The charts are SVG written here rather than through plotters, because every mark carries a
//! tooltip (`<title>`) and a class that the page's style colours and its browser test finds;
//! the heatmap is an HTML table, so it can be read, copied and searched like the table above it.

use std::fmt::Write;

use crate::report::html::html_escape;
use crate::report::leaderboard::{Entry, Group, Unranked};
use crate::report::paper::paper_row;
use crate::report::stats::{wilson_interval, Z95};
use crate::report::table::pct;

/// What a row of a figure is, which sets its colour (the page's style: `.k-ranked` …).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Ranked,
    Privileged,
    AllModelErrors,
    Paper,
}

impl Kind {
    fn of(e: &Entry) -> Kind {
        match e.unranked() {
            None => Kind::Ranked,
            Some(Unranked::Privileged) => Kind::Privileged,
            Some(Unranked::AllModelErrors) => Kind::AllModelErrors,
        }
    }

    fn class(self) -> &'static str {
        match self {
            Kind::Ranked => "k-ranked",
            Kind::Privileged => "k-privileged",
            Kind::AllModelErrors => "k-errors",
            Kind::Paper => "k-paper",
        }
    }
}

/// One row of the success chart.
struct Bar {
    label: String,
    kind: Kind,
    successes: u32,
    trials: u32,
    rate: f64,
    ci: (f64, f64),
}

/// A label broken into lines of at most `max` characters at spaces, never inside a word (a word
/// longer than `max`, a plugin path, has a line of its own): a label is never cut short, so two
/// runs that differ only at the end of a long name stay told apart.
fn wrap(s: &str, max: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for word in s.split(' ') {
        match lines.last_mut() {
            Some(line) if line.chars().count() + 1 + word.chars().count() <= max => {
                line.push(' ');
                line.push_str(word);
            }
            _ => lines.push(word.to_string()),
        }
    }
    lines
}

/// Vertical distance between a label's lines.
const LINE_H: f64 = 14.0;

/// An SVG `<text>` of `lines` (escaped), its first baseline at `y`, each next one a line below.
fn text_lines(class: &str, x: f64, y: f64, anchor: &str, lines: &[String]) -> String {
    let mut out = format!("<text class=\"{class}\" x=\"{x:.1}\" y=\"{y:.1}\" text-anchor=\"{anchor}\">");
    for (i, line) in lines.iter().enumerate() {
        let dy = if i == 0 { 0.0 } else { LINE_H };
        let _ = write!(out, "<tspan x=\"{x:.1}\" dy=\"{dy}\">{}</tspan>", html_escape(line));
    }
    out.push_str("</text>");
    out
}

/// A row's label: `rank. name`, or `— name` for an unranked one.
fn row_label(e: &Entry) -> String {
    match e.rank {
        Some(r) => format!("{r}. {}", e.display_name()),
        None => format!("— {}", e.display_name()),
    }
}

fn bars(g: &Group) -> Vec<Bar> {
    let mut out: Vec<Bar> = g
        .entries
        .iter()
        .map(|e| {
            let o = &e.summary.overall;
            Bar {
                label: row_label(e),
                kind: Kind::of(e),
                successes: o.successes,
                trials: o.trials,
                rate: o.rate,
                ci: (o.ci_low, o.ci_high),
            }
        })
        .collect();
    if let Some((s, n)) = g.paper_pooled() {
        let ci = wilson_interval(u64::from(s), u64::from(n), Z95);
        out.push(Bar { label: g.paper_label(), kind: Kind::Paper, successes: s, trials: n, rate: f64::from(s) / f64::from(n), ci });
    }
    out
}

const CHART_W: f64 = 780.0;
const LABEL_W: f64 = 300.0;
const COUNT_W: f64 = 80.0;
const ROW_H: f64 = 26.0;
const AXIS_H: f64 = 40.0;

/// Characters of a success-chart label's line, about what its column holds.
const LABEL_CHARS: usize = 42;

/// The success chart: one row per run (then the paper's pooled row when it covers the group's
/// tasks), a bar to the pooled rate and the 95% Wilson interval as whiskers. A long label takes
/// more lines and its row grows to hold them.
pub fn success_chart_svg(g: &Group) -> String {
    let rows = bars(g);
    let labels: Vec<Vec<String>> = rows.iter().map(|b| wrap(&b.label, LABEL_CHARS)).collect();
    let row_h: Vec<f64> = labels.iter().map(|l| ROW_H + LINE_H * (l.len() - 1) as f64).collect();
    let bottom = 20.0 + row_h.iter().sum::<f64>();
    let height = bottom + AXIS_H;
    let x = |p: f64| LABEL_W + p * (CHART_W - LABEL_W - COUNT_W);
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg class=\"chart success-chart\" xmlns=\"http://www.w3.org/2000/svg\" width=\"{CHART_W}\" height=\"{height}\" viewBox=\"0 0 {CHART_W} {height}\" role=\"img\" aria-label=\"success with 95% Wilson intervals\">"
    );
    for tick in (0..=100).step_by(20) {
        let tx = x(f64::from(tick) / 100.0);
        let _ = write!(s, "<line class=\"grid\" x1=\"{tx:.1}\" y1=\"10\" x2=\"{tx:.1}\" y2=\"{bottom:.1}\"/><text class=\"tick\" x=\"{tx:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{tick}%</text>", bottom + 16.0);
    }
    let _ = write!(s, "<text class=\"axis-title\" x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">success, pooled over the group's tasks (95% Wilson interval)</text>", x(0.5), bottom + 34.0);
    let mut top = 20.0;
    for ((b, label), h) in rows.iter().zip(&labels).zip(&row_h) {
        let y = top + h / 2.0;
        top += h;
        let tip = format!("{}: {}/{} ({}), 95% CI [{}, {}]", b.label, b.successes, b.trials, pct(b.rate), pct(b.ci.0), pct(b.ci.1));
        let _ =
            write!(s, "<g class=\"bar {}\" data-label=\"{}\"><title>{}</title>", b.kind.class(), html_escape(&b.label), html_escape(&tip));
        // The lines centred on the bar.
        let first = y + 4.0 - LINE_H * (label.len() - 1) as f64 / 2.0;
        s.push_str(&text_lines("label", LABEL_W - 8.0, first, "end", label));
        let _ = write!(s, "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"12\"/>", x(0.0), y - 6.0, x(b.rate) - x(0.0));
        let (lo, hi) = (x(b.ci.0), x(b.ci.1));
        let _ = write!(
            s,
            "<path class=\"whisker\" d=\"M{lo:.1} {y:.1}H{hi:.1}M{lo:.1} {:.1}V{:.1}M{hi:.1} {:.1}V{:.1}\"/>",
            y - 5.0,
            y + 5.0,
            y - 5.0,
            y + 5.0
        );
        let _ = write!(s, "<circle cx=\"{:.1}\" cy=\"{y:.1}\" r=\"4\"/>", x(b.rate));
        let _ = write!(
            s,
            "<text class=\"count\" x=\"{:.1}\" y=\"{:.1}\">{}/{}</text></g>",
            CHART_W - COUNT_W + 8.0,
            y + 4.0,
            b.successes,
            b.trials
        );
    }
    s.push_str("</svg>");
    s
}

/// A round axis end and tick step for values up to `max`: 1, 2 or 5 times a power of ten, about
/// five ticks.
fn nice_axis(max: f64) -> (f64, f64) {
    let max = if max > 0.0 && max.is_finite() { max } else { 1.0 };
    let raw = max / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * mag).find(|s| *s >= raw).unwrap_or(10.0 * mag);
    ((max / step).ceil() * step, step)
}

const SCATTER_H: f64 = 400.0;
const PAD: (f64, f64, f64, f64) = (60.0, 24.0, 16.0, 50.0); // left, right, top, bottom

/// Success against ADE: one point per run that has an ADE, with its 95% Wilson whiskers, filled
/// for a ranked run and hollow for an unranked one. Runs without an ADE are named under it by the
/// page (`without_ade`).
pub fn ade_scatter_svg(g: &Group) -> String {
    let points: Vec<(&Entry, f64)> = g.entries.iter().filter_map(|e| e.summary.overall.ade_cm.map(|a| (e, a))).collect();
    let (x_max, step) = nice_axis(points.iter().map(|(_, a)| *a).fold(0.0, f64::max));
    let (l, r, t, b) = PAD;
    let x = |a: f64| l + a / x_max * (CHART_W - l - r);
    let y = |p: f64| t + (1.0 - p) * (SCATTER_H - t - b);
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg class=\"chart ade-scatter\" xmlns=\"http://www.w3.org/2000/svg\" width=\"{CHART_W}\" height=\"{SCATTER_H}\" viewBox=\"0 0 {CHART_W} {SCATTER_H}\" role=\"img\" aria-label=\"success against ADE\">"
    );
    for tick in (0..=100).step_by(20) {
        let ty = y(f64::from(tick) / 100.0);
        let _ = write!(s, "<line class=\"grid\" x1=\"{l}\" y1=\"{ty:.1}\" x2=\"{:.1}\" y2=\"{ty:.1}\"/><text class=\"tick\" x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{tick}%</text>", CHART_W - r, l - 6.0, ty + 4.0);
    }
    let ticks = (x_max / step).round() as usize;
    for i in 0..=ticks {
        let a = step * i as f64;
        let tx = x(a);
        let _ = write!(s, "<line class=\"grid\" x1=\"{tx:.1}\" y1=\"{t}\" x2=\"{tx:.1}\" y2=\"{:.1}\"/><text class=\"tick\" x=\"{tx:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>", y(0.0), y(0.0) + 16.0, trim_number(a));
    }
    let _ = write!(s, "<text class=\"axis-title\" x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">ADE against the oracle's flow (cm); lower is better</text>", x(x_max / 2.0), SCATTER_H - 8.0);
    let _ = write!(s, "<text class=\"axis-title\" transform=\"translate(14 {:.1}) rotate(-90)\" text-anchor=\"middle\">success (95% Wilson interval)</text>", y(0.5));
    for (e, ade) in &points {
        let o = &e.summary.overall;
        let (px, py) = (x(*ade), y(o.rate));
        let tip = format!(
            "{}: ADE {ade:.2} cm, success {}/{} ({}), 95% CI [{}, {}]",
            row_label(e),
            o.successes,
            o.trials,
            pct(o.rate),
            pct(o.ci_low),
            pct(o.ci_high)
        );
        let _ = write!(
            s,
            "<g class=\"point {}\" data-label=\"{}\"><title>{}</title>",
            Kind::of(e).class(),
            html_escape(&row_label(e)),
            html_escape(&tip)
        );
        let _ = write!(
            s,
            "<path class=\"whisker\" d=\"M{px:.1} {:.1}V{:.1}M{:.1} {:.1}H{:.1}M{:.1} {:.1}H{:.1}\"/>",
            y(o.ci_low),
            y(o.ci_high),
            px - 4.0,
            y(o.ci_low),
            px + 4.0,
            px - 4.0,
            y(o.ci_high),
            px + 4.0
        );
        let _ = write!(s, "<circle cx=\"{px:.1}\" cy=\"{py:.1}\" r=\"5\"/>");
        let label = wrap(&row_label(e), SCATTER_CHARS);
        let (lx, ly, anchor) = scatter_label_at(px, py, &label);
        s.push_str(&text_lines("label", lx, ly, anchor, &label));
        s.push_str("</g>");
    }
    s.push_str("</svg>");
    s
}

/// Characters of a scatter label's line.
const SCATTER_CHARS: usize = 28;
/// About the width of a character of the charts' 12 px sans-serif, to keep a label inside.
const CHAR_W: f64 = 6.5;

/// Where a point's label goes, as (x, first baseline, anchor): right of the point, or left of it
/// when it would run past the chart's right edge; above it, or below when its lines would rise
/// past the chart's top (the oracle's point, at 0 cm and 100 %, sits in the top-left corner).
fn scatter_label_at(px: f64, py: f64, lines: &[String]) -> (f64, f64, &'static str) {
    let width = lines.iter().map(|l| l.chars().count()).max().unwrap_or(0) as f64 * CHAR_W;
    let (lx, anchor) = if px + 8.0 + width > CHART_W { (px - 8.0, "end") } else { (px + 8.0, "start") };
    let above = py - 6.0 - LINE_H * (lines.len() - 1) as f64;
    // A baseline 12 px down leaves the glyphs above it inside the chart.
    let ly = if above < 12.0 { py + 18.0 } else { above };
    (lx, ly, anchor)
}

/// `2`, `0.5`, `2.5`: a tick's number without trailing zeros.
fn trim_number(v: f64) -> String {
    let text = format!("{v:.2}");
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// The runs the scatter leaves out, having no ADE (no valid prediction was scored).
pub fn without_ade(g: &Group) -> Vec<String> {
    g.entries.iter().filter(|e| e.summary.overall.ade_cm.is_none()).map(row_label).collect()
}

/// The heatmap's colour at `rate`: ColorBrewer's sequential Blues, light at 0 and dark at 1,
/// which reads the same to colour-blind eyes; with the text colour that stays legible on it.
pub fn heat_colour(rate: f64) -> (String, &'static str) {
    const STOPS: [(u8, u8, u8); 5] = [(247, 251, 255), (198, 219, 239), (107, 174, 214), (33, 113, 181), (8, 48, 107)];
    let t = rate.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + (f64::from(b) - f64::from(a)) * f).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let text = if rate > 0.55 { "#fff" } else { "#111" };
    (format!("#{:02x}{:02x}{:02x}", mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2)), text)
}

/// One heatmap cell: `successes/trials` of a task, coloured by its rate.
fn heat_cell(task: &str, k: u32, n: u32) -> String {
    let rate = if n == 0 { 0.0 } else { f64::from(k) / f64::from(n) };
    let (lo, hi) = wilson_interval(u64::from(k), u64::from(n), Z95);
    let (bg, fg) = heat_colour(rate);
    let tip = format!("{task}: {k}/{n} ({}), 95% CI [{}, {}]", pct(rate), pct(lo), pct(hi));
    format!("<td class=\"heat\" style=\"background:{bg};color:{fg}\" title=\"{}\">{}</td>", html_escape(&tip), pct(rate))
}

/// The per-task heatmap: a row per run in the board's order, then the paper's real-robot row
/// (every task it has, whether or not its pooled figure covers the group).
pub fn heatmap_html(g: &Group) -> String {
    let tasks = g.tasks();
    let mut s = String::from("<table class=\"heatmap\"><thead><tr><th class=\"model\">model</th>");
    for t in &tasks {
        let _ = write!(s, "<th><span>{}</span></th>", html_escape(&g.task_head(t)));
    }
    s.push_str("</tr></thead><tbody>\n");
    for e in &g.entries {
        let _ = write!(s, "<tr class=\"{}\"><td class=\"model\">{}</td>", Kind::of(e).class(), html_escape(&row_label(e)));
        for t in &tasks {
            match e.summary.tasks.iter().find(|x| x.task == *t) {
                Some(x) => s.push_str(&heat_cell(t, x.successes, x.trials)),
                None => s.push_str("<td class=\"heat none\">—</td>"),
            }
        }
        s.push_str("</tr>\n");
    }
    let _ = write!(s, "<tr class=\"k-paper\"><td class=\"model\">{}</td>", html_escape(&g.paper_label()));
    for t in &tasks {
        match paper_row(t) {
            Some(p) => s.push_str(&heat_cell(t, p.successes, p.trials)),
            None => s.push_str("<td class=\"heat none\">—</td>"),
        }
    }
    s.push_str("</tr>\n</tbody></table>");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_end_on_round_numbers() {
        assert_eq!(nice_axis(5.89), (6.0, 2.0));
        assert_eq!(nice_axis(0.0), (1.0, 0.2));
        assert_eq!(nice_axis(13.0), (15.0, 5.0));
        assert_eq!(trim_number(0.2), "0.2");
        assert_eq!(trim_number(6.0), "6");
    }

    #[test]
    fn the_heat_scale_runs_light_to_dark_with_legible_text() {
        assert_eq!(heat_colour(0.0), ("#f7fbff".to_string(), "#111"));
        assert_eq!(heat_colour(1.0), ("#08306b".to_string(), "#fff"));
        assert_eq!(heat_colour(0.5).0, "#6baed6");
    }

    /// Regression: labels were cut with "…" (two runs differing at the end of a long name looked
    /// alike), and the oracle's label, at the scatter's top-left corner, rose past the chart.
    #[test]
    fn labels_wrap_whole_and_stay_inside_the_chart() {
        let name = "1. ScaleFlow-style baseline (full weights, trained in simulation)";
        let lines = wrap(name, LABEL_CHARS);
        assert_eq!(lines, ["1. ScaleFlow-style baseline (full weights,", "trained in simulation)"]);
        assert_eq!(lines.join(" "), name);
        assert_eq!(wrap("python:/a/very/long/path/to/a/plugin.py:Model x", 10), ["python:/a/very/long/path/to/a/plugin.py:Model", "x"]);
        // The corner point (ADE 0, success 100 %): the label goes below the point, not off the top.
        let (l, _, t, _) = PAD;
        let oracle = wrap("— oracle (simulator ground truth)", SCATTER_CHARS);
        let (lx, ly, anchor) = scatter_label_at(l, t, &oracle);
        assert!(ly - 12.0 >= 0.0 && anchor == "start" && lx > l, "{lx} {ly} {anchor}");
        // At the right edge it is drawn leftwards, at mid-height above the point.
        let (lx, ly, anchor) = scatter_label_at(CHART_W - 30.0, 200.0, &oracle);
        assert!(anchor == "end" && lx < CHART_W - 30.0 && ly < 200.0, "{lx} {ly} {anchor}");
    }

    #[test]
    fn the_success_chart_holds_each_label_whole() {
        use crate::report::leaderboard::tests::{entry, group};
        let long = "a model whose name is long enough to take two lines of the chart labels";
        let g = group(&["safe-open"], vec![entry(long, 5, false), entry("short", 6, false)]);
        let svg = success_chart_svg(&g);
        assert!(!svg.contains('…'), "{svg}");
        let shown: Vec<String> = svg
            .split("<text class=\"label\"")
            .skip(1)
            .map(|t| {
                let lines = t.split("</text>").next().unwrap().split("</tspan>").filter_map(|p| p.rsplit("\">").next());
                lines.filter(|l| !l.is_empty()).collect::<Vec<_>>().join(" ")
            })
            .collect();
        assert!(shown.iter().any(|l| l.ends_with(long)), "{shown:?}");
    }
}
