//! The offline score's report: per task and overall, the mean over clips of each clip's ADE and
//! FDE (selected sample) and minADE@K / minFDE@K, each with a 95% seeded bootstrap interval over
//! the clips; written as `score.json` (with every clip's score) and `score.md`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::bootstrap::{bootstrap_mean, Estimate, RESAMPLES};
use super::score::{ClipAccuracy, ClipScore, ScoreOptions};
use crate::spec::seed::{fnv1a, SeedRng};

/// One task's figures, or all tasks' (`task` = "all"). Estimates are `None` when no clip of the
/// group was scored (every call a model error).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupScore {
    pub task: String,
    pub clips: usize,
    pub model_errors: usize,
    /// The most samples the model returned on a clip of the group.
    pub samples_max: usize,
    pub ade_cm: Option<Estimate>,
    pub fde_cm: Option<Estimate>,
    pub min_ade_cm: Option<Estimate>,
    pub min_fde_cm: Option<Estimate>,
}

/// What was scored, and how.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoreSource {
    pub model: String,
    pub data: String,
    pub split: String,
    pub schema_version: u32,
    pub tasks_sha256: String,
    pub options: ScoreOptions,
    pub bootstrap_resamples: usize,
}

/// `score.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoreReport {
    #[serde(flatten)]
    pub source: ScoreSource,
    pub overall: GroupScore,
    pub tasks: Vec<GroupScore>,
    pub per_clip: Vec<ClipScore>,
}

/// The figures of `clips`; the bootstrap is seeded by the group's name, so a rerun is identical.
fn group(task: &str, clips: &[&ClipScore]) -> GroupScore {
    let scored: Vec<&ClipAccuracy> = clips.iter().filter_map(|c| c.accuracy.as_ref()).collect();
    let rng = SeedRng::new(fnv1a("score/bootstrap")).fork(task);
    let est = |purpose: &str, f: fn(&ClipAccuracy) -> f64| {
        let values: Vec<f64> = scored.iter().map(|a| f(a)).collect();
        bootstrap_mean(&values, RESAMPLES, &mut rng.fork(purpose))
    };
    GroupScore {
        task: task.to_string(),
        clips: clips.len(),
        model_errors: clips.iter().filter(|c| c.model_error.is_some()).count(),
        samples_max: clips.iter().map(|c| c.samples).max().unwrap_or(0),
        ade_cm: est("ade", |a| a.ade_cm),
        fde_cm: est("fde", |a| a.fde_cm),
        min_ade_cm: est("min_ade", |a| a.min_ade_cm),
        min_fde_cm: est("min_fde", |a| a.min_fde_cm),
    }
}

/// The report of `clips`, tasks in id order.
pub fn summarize(source: ScoreSource, clips: Vec<ClipScore>) -> ScoreReport {
    let mut by_task: BTreeMap<&str, Vec<&ClipScore>> = BTreeMap::new();
    for c in &clips {
        by_task.entry(c.task.as_str()).or_default().push(c);
    }
    let tasks = by_task.iter().map(|(t, cs)| group(t, cs)).collect();
    let overall = group("all", &clips.iter().collect::<Vec<_>>());
    ScoreReport { source, overall, tasks, per_clip: clips }
}

fn cell(e: &Option<Estimate>) -> String {
    e.map_or_else(|| "–".into(), |e| format!("{:.2} [{:.2}, {:.2}]", e.mean, e.ci_low, e.ci_high))
}

fn row(out: &mut String, g: &GroupScore) {
    let name = if g.task == "all" { "**all**".to_string() } else { g.task.clone() };
    let _ = writeln!(
        out,
        "| {name} | {} | {} | {} | {} | {} | {} |",
        g.clips,
        g.model_errors,
        cell(&g.ade_cm),
        cell(&g.fde_cm),
        cell(&g.min_ade_cm),
        cell(&g.min_fde_cm)
    );
}

/// `score.md`: one row per task and the overall row.
pub fn markdown(r: &ScoreReport) -> String {
    let s = &r.source;
    let k = s.options.samples.map_or_else(|| "all samples".to_string(), |k| format!("K = {k}"));
    let mut out = format!("# Offline flow score: {} on {} ({})\n\n", s.model, s.data, s.split);
    let _ = writeln!(
        out,
        "ADE and FDE in cm against the clips' labels, mean over clips with a 95% bootstrap interval \
         ({} resamples); {} query points per clip; selected sample by `{}`; minADE/minFDE over {k} \
         (the model returned at most {}).\n",
        s.bootstrap_resamples,
        s.options.queries,
        serde_json::to_value(s.options.sample_select).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default(),
        r.overall.samples_max,
    );
    out.push_str("| task | clips | model errors | ADE | FDE | minADE@K | minFDE@K |\n|---|---:|---:|---|---|---|---|\n");
    for g in &r.tasks {
        row(&mut out, g);
    }
    row(&mut out, &r.overall);
    out
}

/// Writes `score.json` and `score.md` into `dir` (created).
pub fn write_report(dir: &Path, r: &ScoreReport) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let json = serde_json::to_string_pretty(r).map_err(std::io::Error::other)?;
    std::fs::write(dir.join("score.json"), json + "\n")?;
    std::fs::write(dir.join("score.md"), markdown(r))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::flow::config::SampleSelect;

    pub(crate) fn source() -> ScoreSource {
        ScoreSource {
            model: "null".into(),
            data: "/tmp/data".into(),
            split: "test".into(),
            schema_version: 1,
            tasks_sha256: "ab".into(),
            options: ScoreOptions { queries: 128, samples: None, sample_select: SampleSelect::Longest },
            bootstrap_resamples: RESAMPLES,
        }
    }

    fn clip(task: &str, seed: u64, ade: Option<f64>) -> ClipScore {
        ClipScore {
            task: task.into(),
            seed,
            queries: 128,
            samples: usize::from(ade.is_some()),
            k: usize::from(ade.is_some()),
            accuracy: ade.map(|a| ClipAccuracy { ade_cm: a, fde_cm: 2.0 * a, min_ade_cm: a, min_fde_cm: 2.0 * a }),
            model_error: ade.is_none().then(|| "the model failed: boom".into()),
        }
    }

    #[test]
    fn tasks_and_the_overall_row_are_means_over_their_clips() {
        let clips = vec![clip("b", 1, Some(1.0)), clip("a", 2, Some(3.0)), clip("b", 3, Some(2.0)), clip("a", 4, None)];
        let r = summarize(source(), clips);
        assert_eq!(r.tasks.iter().map(|g| g.task.as_str()).collect::<Vec<_>>(), ["a", "b"]);
        let a = &r.tasks[0];
        assert_eq!((a.clips, a.model_errors), (2, 1));
        assert_eq!(a.ade_cm.unwrap(), Estimate { mean: 3.0, ci_low: 3.0, ci_high: 3.0 });
        assert!((r.tasks[1].fde_cm.unwrap().mean - 3.0).abs() < 1e-12);
        assert!((r.overall.ade_cm.unwrap().mean - 2.0).abs() < 1e-12);
        assert_eq!((r.overall.clips, r.overall.model_errors), (4, 1));
        let md = markdown(&r);
        assert!(md.contains("| a | 2 | 1 | 3.00 [3.00, 3.00] | 6.00 [6.00, 6.00] |"), "{md}");
        assert!(md.contains("| **all** | 4 | 1 | 2.00 ["), "{md}");
        let json = serde_json::to_value(&r).unwrap();
        assert_eq!(json["model"], "null");
        assert_eq!(json["options"]["queries"], 128);
        assert_eq!(json["overall"]["ade_cm"]["mean"], 2.0);
        assert_eq!(json["per_clip"][3]["model_error"], "the model failed: boom");
        let back: ScoreReport = serde_json::from_value(json).unwrap();
        assert_eq!(back, r);
    }

    #[test]
    fn a_group_with_no_scored_clip_has_no_estimate() {
        let r = summarize(source(), vec![clip("a", 1, None)]);
        assert_eq!(r.overall.ade_cm, None);
        assert!(markdown(&r).contains("| a | 1 | 1 | – | – | – | – |"));
    }
}
