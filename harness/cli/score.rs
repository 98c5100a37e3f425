//! `flowbench score`: a model's offline ADE/FDE on a split of an exported dataset, into
//! score.json and score.md (docs/dataset.md, "Scoring offline").

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;

use flowbench::config::load::tasks_of;
use flowbench::dataset::bootstrap::RESAMPLES;
use flowbench::dataset::score::{score_split, ScoreOptions, DEFAULT_QUERIES};
use flowbench::dataset::score_check::check_dataset;
use flowbench::dataset::score_report::{markdown, summarize, write_report, ScoreSource};
use flowbench::flow::build_model;
use flowbench::report::model_errors::{distinct_reasons, reason_lines};

use crate::flags::ConfigArgs;
use crate::overrides::Overrides;

#[derive(Args)]
pub struct ScoreArgs {
    /// Flow model (run.model), as for `run`: oracle, null, noisy:sigma=2, python:PATH.py:Class, …
    #[arg(long)]
    model: Option<String>,
    /// The dataset directory (its manifest.json and shards), as `flowbench export` writes it.
    #[arg(long, value_name = "DIR")]
    data: PathBuf,
    /// The split to score.
    #[arg(long, default_value = "test")]
    split: String,
    /// K of minADE@K: the best of the first K samples the model returns (default: all it returns).
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u32).range(1..))]
    samples: Option<u32>,
    /// Query points per model call, a seeded subset of each clip's candidates.
    #[arg(long, default_value_t = DEFAULT_QUERIES as u32, value_parser = clap::value_parser!(u32).range(1..))]
    queries: u32,
    /// Output directory (default: DIR/scores/<model>-<split>).
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    config: ConfigArgs,
}

pub fn score_command(args: ScoreArgs) -> Result<()> {
    let (cfg, _) = args.config.load(Overrides::new().set("run.model", args.model.as_ref()))?;
    let tasks = tasks_of(&cfg)?;
    let data = check_dataset(&args.data, &tasks, &args.split)?;
    let label = cfg.run.model.label();
    let mut model = build_model(&cfg.run.model, &cfg.model_settings()).with_context(|| format!("model {label}"))?;
    let opts =
        ScoreOptions { queries: args.queries as usize, samples: args.samples.map(|k| k as usize), sample_select: cfg.flow.sample_select };
    let total = data.manifest.splits[&args.split].clips;
    let mut progress = |done: usize| eprintln!("scored {done}/{total} clips");
    let clips = score_split(model.as_mut(), &data, &opts, &mut progress)?;
    let source = ScoreSource {
        model: label,
        data: args.data.display().to_string(),
        split: args.split.clone(),
        schema_version: data.manifest.schema_version,
        tasks_sha256: data.manifest.tasks_sha256.clone(),
        options: opts,
        bootstrap_resamples: RESAMPLES,
    };
    let report = summarize(source, clips);
    let out = args.out.clone().unwrap_or_else(|| default_out(&args.data, &report.source.model, &args.split));
    write_report(&out, &report).with_context(|| format!("cannot write the score into {}", out.display()))?;
    println!("{}", markdown(&report));
    let written = out.join("score.json").display().to_string();
    eprintln!("written: {written}, {}", out.join("score.md").display());
    let errors = report.per_clip.iter().filter_map(|c| Some((format!("{} seed {}", c.task, c.seed), c.model_error.as_deref()?)));
    let reasons = distinct_reasons(errors);
    if !reasons.is_empty() {
        reason_lines(&reasons, report.overall.clips, "clip", &written).iter().for_each(|l| eprintln!("{l}"));
    }
    let o = &report.overall;
    if o.clips > 0 && o.model_errors == o.clips {
        let first = reasons.first().map(|r| r.message.as_str()).unwrap_or_default();
        bail!("every clip ({}) was a model_error: the model never gave a usable flow; the first said: {first}", o.clips);
    }
    Ok(())
}

/// DIR/scores/<model label, made path-safe>-<split>.
fn default_out(data: &Path, model: &str, split: &str) -> PathBuf {
    let slug: String = model.chars().map(|c| if c.is_alphanumeric() || "=.-".contains(c) { c } else { '_' }).take(60).collect();
    data.join("scores").join(format!("{slug}-{split}"))
}
