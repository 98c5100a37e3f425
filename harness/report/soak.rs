//! `flowbench soak`'s report: a worker's memory after each episode of a long run (the CLI runs
//! the oracle on every task in turn, trial after trial, so each scene kind recurs all through the
//! run). A worker that keeps what its episodes leave behind grows from one cycle of the tasks to
//! the next; one that gives it back stays flat. `rss.csv`, `rss.svg` and `soak.md` in
//! `results/soak/<YYYY-MM-DD>-<machine>/<backend>/`, beside the run itself in `run/`.

use std::fmt::Write as _;
use std::path::Path;

use plotters::prelude::*;

use crate::report::plot::{draw_legend, PlotError};
use crate::results::memory::MemorySample;
use crate::results::store::write_whole;

/// Episodes of a worker's warm-up: more than one cycle of the tasks (18), so the window has met
/// every scene kind once.
pub const WARM_UP_EPISODES: usize = 20;
/// At most this growth after the warm-up (docs/perf.md).
pub const GROWTH_TARGET: f64 = 0.10;

#[derive(Debug, thiserror::Error)]
pub enum SoakError {
    #[error(transparent)]
    Plot(#[from] PlotError),
    #[error("cannot write {}: {error}", path.display())]
    Write { path: std::path::PathBuf, error: std::io::Error },
}

/// Writes `rss.csv`, `rss.svg` and `soak.md` into `dir` from a run's samples; `context` is the
/// lines above the table. Returns the traces.
pub fn write_soak(dir: &Path, backend: &str, samples: &[MemorySample], context: &[String]) -> Result<Vec<WorkerTrace>, SoakError> {
    let traces = traces(samples);
    // Through a temporary file, as every run file: a full disk leaves the old file, not a torn one.
    let write =
        |name: &str, text: &str| write_whole(&dir.join(name), text).map_err(|error| SoakError::Write { path: dir.join(name), error });
    write("rss.csv", &soak_csv(&traces))?;
    write("rss.svg", &soak_svg(backend, &traces)?)?;
    write("soak.md", &soak_markdown(backend, &traces, context))?;
    Ok(traces)
}

/// One worker slot's episodes, in the order they ended.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkerTrace {
    pub slot: usize,
    pub episodes: Vec<(String, u32)>,
    pub rss_mb: Vec<f64>,
    pub peak_rss_mb: Vec<f64>,
}

/// The traces of each slot, from a run's samples (completion order).
pub fn traces(samples: &[MemorySample]) -> Vec<WorkerTrace> {
    let mut out: Vec<WorkerTrace> = Vec::new();
    for s in samples {
        let i = match out.iter().position(|t| t.slot == s.slot) {
            Some(i) => i,
            None => {
                out.push(WorkerTrace { slot: s.slot, episodes: Vec::new(), rss_mb: Vec::new(), peak_rss_mb: Vec::new() });
                out.len() - 1
            }
        };
        let t = &mut out[i];
        t.episodes.push((s.task.clone(), s.trial));
        t.rss_mb.push(s.memory.rss_kb as f64 / 1024.0);
        t.peak_rss_mb.push(s.memory.peak_rss_kb as f64 / 1024.0);
    }
    out.sort_by_key(|t| t.slot);
    out
}

/// How much a worker grew after its warm-up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Growth {
    /// The largest RSS over the warm-up episodes, MB.
    pub warm_mb: f64,
    /// The largest RSS over the last `WARM_UP_EPISODES` episodes, MB.
    pub last_mb: f64,
    /// `last_mb / warm_mb − 1`: windows of the same length, each over more than a cycle of the
    /// tasks, so one scene's size is in both and only what stays behind makes a difference.
    pub growth: f64,
    /// The least-squares slope of RSS after the warm-up, MB per 100 episodes.
    pub slope_mb_per_100: f64,
}

impl Growth {
    /// Whether the growth is within [`GROWTH_TARGET`]: the one rule the report and the exit code share.
    pub fn met(&self) -> bool {
        self.growth <= GROWTH_TARGET
    }
}

impl WorkerTrace {
    /// This worker's growth after its warm-up ([`growth`]).
    pub fn growth(&self) -> Option<Growth> {
        growth(&self.rss_mb)
    }
}

/// `None` for a trace too short to have a warm-up and a last window apart.
pub fn growth(rss_mb: &[f64]) -> Option<Growth> {
    let n = rss_mb.len();
    if n < 2 * WARM_UP_EPISODES {
        return None;
    }
    let max = |xs: &[f64]| xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let warm_mb = max(&rss_mb[..WARM_UP_EPISODES]);
    let last_mb = max(&rss_mb[n - WARM_UP_EPISODES..]);
    let after = &rss_mb[WARM_UP_EPISODES..];
    let xs: Vec<f64> = (0..after.len()).map(|i| i as f64).collect();
    let (mx, my) = (xs.iter().sum::<f64>() / xs.len() as f64, after.iter().sum::<f64>() / after.len() as f64);
    let sxy: f64 = xs.iter().zip(after).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    Some(Growth { warm_mb, last_mb, growth: last_mb / warm_mb - 1.0, slope_mb_per_100: 100.0 * sxy / sxx })
}

/// `rss.csv`: one row per episode (slot, its index on that worker from 1, task, trial, RSS and
/// peak RSS after it, MB).
pub fn soak_csv(traces: &[WorkerTrace]) -> String {
    let mut s = String::from("slot,episode,task,trial,rss_mb,peak_rss_mb\n");
    for t in traces {
        for (i, ((task, trial), (rss, peak))) in t.episodes.iter().zip(t.rss_mb.iter().zip(&t.peak_rss_mb)).enumerate() {
            let _ = writeln!(s, "{},{},{task},{trial},{rss:.1},{peak:.1}", t.slot, i + 1);
        }
    }
    s
}

/// `rss.svg`: each worker's RSS after each episode (solid) and its peak so far (dashed), the
/// warm-up shaded.
pub fn soak_svg(backend: &str, traces: &[WorkerTrace]) -> Result<String, PlotError> {
    let err = |e: &dyn std::fmt::Display| PlotError::Draw { key: "rss".into(), message: e.to_string() };
    let n = traces.iter().map(|t| t.rss_mb.len()).max().unwrap_or(1).max(1) as f64;
    let top = traces.iter().flat_map(|t| t.peak_rss_mb.iter().chain(&t.rss_mb)).copied().fold(100.0, f64::max) * 1.1;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("{backend}: worker memory after each episode"), ("sans-serif", 22))
            .margin(20)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(0f64..n + 1.0, 0f64..top)
            .map_err(|e| err(&e))?;
        chart.configure_mesh().x_desc("episode on the worker").y_desc("resident memory (MB)").draw().map_err(|e| err(&e))?;
        let warm = WARM_UP_EPISODES as f64 + 0.5;
        chart.draw_series(std::iter::once(Rectangle::new([(0.0, 0.0), (warm, top)], BLACK.mix(0.06).filled()))).map_err(|e| err(&e))?;
        for (i, t) in traces.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            let at = |v: &[f64]| v.iter().enumerate().map(|(k, y)| ((k + 1) as f64, *y)).collect::<Vec<_>>();
            chart
                .draw_series(LineSeries::new(at(&t.rss_mb), colour.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(format!("worker {} RSS", t.slot))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
            chart.draw_series(DashedLineSeries::new(at(&t.peak_rss_mb), 6, 4, colour.stroke_width(1))).map_err(|e| err(&e))?;
        }
        draw_legend(&mut chart, SeriesLabelPosition::LowerRight).map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    Ok(svg)
}

/// `soak.md`: per worker, its episodes, the warm-up and last windows, the growth against the
/// target and the slope; `context` is the lines above the table (what ran, where, when).
pub fn soak_markdown(backend: &str, traces: &[WorkerTrace], context: &[String]) -> String {
    let mut s = format!("# Soak: {backend}\n\n");
    for line in context {
        let _ = writeln!(s, "{line}  ");
    }
    s += "\n| worker | episodes | max RSS, episodes 1–20 (MB) | max RSS, last 20 (MB) | growth | target | slope after warm-up (MB / 100 episodes) | peak RSS (MB) |\n";
    s += "|---|---|---|---|---|---|---|---|\n";
    for t in traces {
        let peak = t.peak_rss_mb.last().copied().unwrap_or(0.0);
        match t.growth() {
            Some(g) => {
                let met = if g.met() { "met" } else { "missed" };
                let _ = writeln!(
                    s,
                    "| {} | {} | {:.0} | {:.0} | {:+.1} % | ≤ {:.0} %: {met} | {:+.1} | {peak:.0} |",
                    t.slot,
                    t.rss_mb.len(),
                    g.warm_mb,
                    g.last_mb,
                    100.0 * g.growth,
                    100.0 * GROWTH_TARGET,
                    g.slope_mb_per_100
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "| {} | {} | | | too few episodes (at least {}) | | | {peak:.0} |",
                    t.slot,
                    t.rss_mb.len(),
                    2 * WARM_UP_EPISODES
                );
            }
        }
    }
    s += "\nRSS is the worker's resident memory after each episode (its scene freed); the peak is its \
          high-water mark so far. Growth compares the largest RSS of the last 20 episodes with that of \
          the first 20: both windows hold more than one cycle of the tasks, so a large scene is in \
          both and only memory an episode leaves behind shows. `rss.svg` plots every episode.\n";
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::results::memory::Memory;

    fn sample(slot: usize, task: &str, trial: u32, rss_mb: u64) -> MemorySample {
        MemorySample { slot, task: task.into(), trial, memory: Memory { rss_kb: rss_mb * 1024, peak_rss_kb: (rss_mb + 50) * 1024 } }
    }

    #[test]
    fn a_flat_worker_does_not_grow_and_a_leaking_one_does() {
        // Two scene kinds alternating, 400 and 500 MB: flat.
        let flat: Vec<f64> = (0..100).map(|i| if i % 2 == 0 { 400.0 } else { 500.0 }).collect();
        let g = growth(&flat).unwrap();
        assert_eq!((g.warm_mb, g.last_mb, g.growth), (500.0, 500.0, 0.0));
        // (An even count of alternating sizes tilts the fit by half a step over the run.)
        assert!(g.slope_mb_per_100.abs() < 5.0, "{g:?}");
        // The same, 2 MB more after every episode: 200 MB over 100 episodes.
        let leaking: Vec<f64> = flat.iter().enumerate().map(|(i, v)| v + 2.0 * i as f64).collect();
        let g = growth(&leaking).unwrap();
        assert!(g.growth > GROWTH_TARGET, "{g:?}");
        assert!((g.slope_mb_per_100 - 200.0).abs() < 5.0, "{g:?}");
        assert_eq!(growth(&flat[..39]), None);
    }

    #[test]
    fn samples_split_into_one_trace_per_worker_in_order() {
        let samples = [sample(1, "a", 0, 300), sample(0, "b", 0, 310), sample(1, "b", 1, 320)];
        let t = traces(&samples);
        assert_eq!(t.len(), 2);
        assert_eq!((t[0].slot, t[0].rss_mb.clone()), (0, vec![310.0]));
        assert_eq!((t[1].slot, t[1].episodes.clone()), (1, vec![("a".to_string(), 0), ("b".to_string(), 1)]));
        let csv = soak_csv(&t);
        assert_eq!(csv.lines().nth(2), Some("1,1,a,0,300.0,350.0"), "{csv}");
        assert_eq!(csv.lines().count(), 4);
    }

    #[test]
    fn the_report_says_whether_the_target_was_met() {
        let samples: Vec<MemorySample> = (0..60).map(|i| sample(0, "a", i, 400 + u64::from(i % 3))).collect();
        let t = traces(&samples);
        let md = soak_markdown("mujoco", &t, &["the oracle".into()]);
        assert!(md.contains("| 0 | 60 | 402 | 402 | +0.0 % | ≤ 10 %: met |"), "{md}");
        let svg = soak_svg("mujoco", &t).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("worker 0 RSS"), "{svg}");
    }
}
