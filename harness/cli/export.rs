//! `flowbench export`: a flow-label dataset from the simulator (docs/dataset.md), resumable and
//! the same bytes at any `--jobs`; and `export-worker`, the worker process it starts.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use flowbench::config::hash::config_hash;
use flowbench::config::load::tasks_of;
use flowbench::config::Config;
use flowbench::dataset::clip::{CandidateRule, ClipTimes, Embodiment};
use flowbench::dataset::export::{create_dirs, pending, plan, run_workers, shape_of, summarize, Exporter, WorkerEvent};
use flowbench::dataset::manifest::{ExportRequest, Manifest};
use flowbench::dataset::schema::SCHEMA_VERSION;
use flowbench::dataset::score_check::dataset_tasks_sha256;
use flowbench::dataset::templates::export_prepass;
use flowbench::episode::unsupported::unsupported_tasks;
use flowbench::results::provenance::Checkout;
use flowbench::run::progress::ProgressMode;
use flowbench::sim::mujoco::TemplatePrepass;
use flowbench::spec::load::Tasks;

use crate::flags::{current_exe, progress_mode, ConfigArgs};
use crate::overrides::Overrides;

#[derive(Args)]
pub struct ExportArgs {
    /// Comma-separated task ids (default: every task the backend models).
    #[arg(long, value_delimiter = ',')]
    tasks: Option<Vec<String>>,
    /// Training clips per task; the val and test splits get a tenth as many (at least 1) unless
    /// --val / --test say otherwise.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    clips_per_task: u32,
    /// Validation clips per task.
    #[arg(long)]
    val: Option<u32>,
    /// Test clips per task.
    #[arg(long)]
    test: Option<u32>,
    /// The export's base seed (its own namespace: no clip is an evaluation trial).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The dataset directory; an existing export there is resumed.
    #[arg(long)]
    out: PathBuf,
    /// What holds the grasp point: a hand proxy (not the Panda), the robot, or nothing.
    #[arg(long, value_enum, default_value_t = Embodiment::Hand)]
    embodiment: Embodiment,
    /// Clips of each randomised scene (the part at different progress): the scene is built once
    /// for them.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..))]
    clips_per_scene: u32,
    /// At most this many candidate query points per clip.
    #[arg(long, default_value_t = 512, value_parser = clap::value_parser!(u64).range(1..))]
    candidates: u64,
    /// Where the candidate query points come from: the active object, or every scene point near
    /// the gripper (the closed loop's query ball).
    #[arg(long, value_enum, default_value_t = CandidateRule::Object)]
    candidates_from: CandidateRule,
    /// Clips per shard file.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u64).range(1..))]
    clips_per_shard: u64,
    /// Physics backend (run.backend).
    #[arg(long)]
    backend: Option<String>,
    /// Worker processes (default: the number of cores). The bytes do not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    jobs: Option<u32>,
    #[command(flatten)]
    config: ConfigArgs,
}

/// The export's task ids: the flag's (each one known and modelled by the backend), or every task
/// the backend models.
fn task_ids(args: &ExportArgs, tasks: &Tasks, cfg: &Config) -> Result<Vec<String>> {
    let all: Vec<String> = tasks.file.tasks.iter().map(|t| t.id.to_string()).collect();
    let Some(ids) = &args.tasks else {
        let skip: Vec<String> = unsupported_tasks(tasks, &all, cfg).into_iter().map(|(id, _)| id).collect();
        return Ok(all.into_iter().filter(|id| !skip.contains(id)).collect());
    };
    for id in ids {
        if tasks.task(id).is_none() {
            bail!("--tasks: unknown task {id:?} in {} (flowbench list shows the tasks)", tasks.path.display());
        }
        if ids.iter().filter(|x| *x == id).count() > 1 {
            bail!("--tasks: {id:?} is given twice");
        }
    }
    if let Some((id, what)) = unsupported_tasks(tasks, ids, cfg).into_iter().next() {
        bail!("--tasks: {id} needs {what}, which the {} backend does not model", cfg.run.backend.as_str());
    }
    Ok(ids.clone())
}

fn request(args: &ExportArgs, ids: Vec<String>) -> ExportRequest {
    let tenth = (args.clips_per_task / 10).max(1);
    let clips_per_task = BTreeMap::from([
        ("train".to_string(), args.clips_per_task),
        ("val".to_string(), args.val.unwrap_or(tenth)),
        ("test".to_string(), args.test.unwrap_or(tenth)),
    ]);
    ExportRequest {
        tasks: ids,
        seed: args.seed,
        clips_per_task,
        embodiment: args.embodiment,
        clips_per_scene: args.clips_per_scene,
        candidates: args.candidates as usize,
        candidate_rule: args.candidates_from,
        clips_per_shard: args.clips_per_shard as usize,
    }
}

/// The manifest an export of `req` starts with (no clips counted yet).
fn new_manifest(cfg: &Config, resolved: serde_json::Value, tasks: &Tasks, req: ExportRequest) -> Manifest {
    let checkout = Checkout::of_project();
    Manifest {
        schema_version: SCHEMA_VERSION,
        flowbench_version: env!("CARGO_PKG_VERSION").into(),
        git_sha: checkout.sha,
        git_dirty: checkout.dirty,
        shape: shape_of(cfg, req.candidates),
        request: req,
        backend: cfg.run.backend.as_str().into(),
        classes: Manifest::classes(),
        splits: BTreeMap::new(),
        complete: false,
        tasks_sha256: dataset_tasks_sha256(tasks),
        config_sha256: config_hash(&resolved),
        config: resolved,
    }
}

/// The manifest to export with: a new one, or the existing one when it asked for the same.
fn start(out: &Path, fresh: Manifest) -> Result<Manifest> {
    if !Manifest::path(out).exists() {
        create_dirs(out)?;
        fresh.write(out)?;
        return Ok(fresh);
    }
    let old = Manifest::read(out)?;
    if old.request != fresh.request {
        bail!(
            "{} holds an export of another request (tasks, clips, seed, embodiment or shard size differ); use another --out",
            out.display()
        );
    }
    if old.config_sha256 != fresh.config_sha256 || old.tasks_sha256 != fresh.tasks_sha256 {
        bail!("{} was exported with another config or tasks file (its manifest.json has them); use another --out", out.display());
    }
    Ok(old)
}

fn progress_bar(total: usize, done: usize) -> ProgressBar {
    let target = if progress_mode() == ProgressMode::Bar { ProgressDrawTarget::stderr() } else { ProgressDrawTarget::hidden() };
    let bar = ProgressBar::with_draw_target(Some(total as u64), target);
    bar.set_style(
        ProgressStyle::with_template("{bar:40.cyan/blue} {pos}/{len} clips · {elapsed_precise} elapsed · ETA {eta} · {per_sec}")
            .expect("a valid template")
            .progress_chars("##-"),
    );
    bar.set_position(done as u64);
    bar.reset_eta();
    bar.enable_steady_tick(Duration::from_millis(500));
    bar
}

/// What an export made and how long it took.
pub struct ExportReport {
    /// Clips in the dataset (every split, skipped clips not counted), and those skipped.
    pub clips: usize,
    pub skipped: usize,
    /// Clips per split, `train 72, val 8, …`.
    pub per_split: String,
    /// Clips this call made (not those an earlier call had), in `secs` of wall time.
    pub made: usize,
    pub secs: f64,
    pub jobs: usize,
    /// The workers' time per stage, summed over the clips made.
    pub times: ClipTimes,
    /// The scene-template pre-pass before the workers started, if there was one.
    pub prepass: Option<TemplatePrepass>,
}

pub fn export_command(args: ExportArgs) -> Result<()> {
    let r = export(&args)?;
    println!(
        "{}: {} clips ({}), {} skipped; {} made in {:.1} s ({:.1} clips/s at --jobs {})",
        args.out.display(),
        r.clips,
        r.per_split,
        r.skipped,
        r.made,
        r.secs,
        r.made as f64 / r.secs.max(1e-9),
        r.jobs
    );
    if r.made > 0 {
        let stages: Vec<String> = r.times.ms_per_clip(r.made).iter().map(|(s, ms)| format!("{s} {ms:.0} ms")).collect();
        println!("per clip: {} (worker time)", stages.join(", "));
    }
    if let Some(p) = &r.prepass {
        eprintln!("{}", p.line());
    }
    Ok(())
}

/// Makes (or resumes) the export `args` asks for, with a progress bar, and writes its manifest.
pub fn export(args: &ExportArgs) -> Result<ExportReport> {
    let (cfg, resolved) = args.config.load(Overrides::new().set("run.backend", args.backend.as_ref()))?;
    let tasks = tasks_of(&cfg)?;
    let ids = task_ids(args, &tasks, &cfg)?;
    let manifest = start(&args.out, new_manifest(&cfg, resolved, &tasks, request(args, ids)))?;
    let shards = plan(&manifest.request);
    let total: usize = shards.iter().map(|s| s.clips()).sum();
    let todo = pending(&args.out, &shards);
    let done = total - todo.iter().map(|&i| shards[i].clips()).sum::<usize>();
    let bar = progress_bar(total, done);
    let started = Instant::now();
    let shown = bar.clone();
    let prepass = export_prepass(&current_exe()?, &cfg, &tasks, &manifest, &shards, &todo, move |l| shown.println(l))?;
    let jobs = args.jobs.map_or_else(flowbench::run::runner::default_jobs, |j| j as usize);
    let times = Mutex::new(ClipTimes::default());
    let progressed = |clips: usize, t: &ClipTimes| {
        bar.inc(clips as u64);
        times.lock().expect("no worker thread panics").add(t);
    };
    if jobs == 1 && !todo.is_empty() {
        let exporter = Exporter::open(&args.out)?;
        for i in todo {
            exporter.make(i, &mut |c, t| progressed(c, t))?;
        }
    } else {
        run_workers(&current_exe()?, &args.out, jobs, todo, &progressed)?;
    }
    bar.finish_and_clear();
    let secs = started.elapsed().as_secs_f64();
    let (splits, complete) = summarize(&args.out, &manifest.request);
    let per_split = splits.iter().map(|(k, s)| format!("{k} {}", s.clips)).collect::<Vec<_>>().join(", ");
    let skipped: usize = splits.values().map(|s| s.skipped.len()).sum();
    Manifest { splits, complete, ..manifest }.write(&args.out)?;
    let times = times.into_inner().expect("no worker thread panics");
    Ok(ExportReport { clips: total - skipped, skipped, per_split, made: total - done, secs, jobs, times, prepass })
}

#[derive(Args)]
pub struct ExportWorkerArgs {
    dir: PathBuf,
}

/// One worker of an export: makes each shard whose index (in the plan) it reads on stdin, saying
/// on stdout what each scene gave and when the shard is written; ends when stdin closes.
pub fn export_worker_command(args: ExportWorkerArgs) -> Result<()> {
    use std::io::{BufRead, Write};
    let exporter = Exporter::open(&args.dir).with_context(|| format!("exporting into {}", args.dir.display()))?;
    let mut out = std::io::stdout();
    let mut say = |event: &WorkerEvent| {
        let line = serde_json::to_string(event).expect("an event serialises");
        let _ = writeln!(out, "{line}");
        let _ = out.flush();
    };
    for line in std::io::stdin().lock().lines() {
        let line = line.context("reading the next shard from stdin")?;
        let shard: usize = line.trim().parse().with_context(|| format!("stdin: {line:?} is not a shard index"))?;
        exporter
            .make(shard, &mut |clips, times| say(&WorkerEvent::Clips { clips, times: *times }))
            .with_context(|| format!("exporting into {}", args.dir.display()))?;
        say(&WorkerEvent::ShardDone { shard });
    }
    Ok(())
}
