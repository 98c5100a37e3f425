//! The leaderboard's content: runs grouped by what they were evaluated on (the resolved config
//! without the model, and the task set with its trial counts), ranked within a group only.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::config::config_hash;
use crate::config::Config;
use crate::config::TASK_DEFINITIONS_KEY;
use crate::report::html::url_path;
use crate::report::marks::{marks, Mark};
use crate::report::model_notes::{notes_for, ModelNotes};
use crate::report::paper::{paper_pooled, paper_row, paper_total};
use crate::report::run_folders::{Found, Skipped};
use crate::report::run_summary::read_run;
use crate::report::summary::Summary;
use crate::report::table::ASSISTED_MARK;
use crate::results::provenance::Provenance;
use crate::results::store::StoreError;
use crate::spec::model::ModelSpec;
use crate::spec::seed::trial_seed;
use crate::spec::SpecError;

/// One run on the board.
#[derive(Debug, Clone)]
pub struct Entry {
    pub dir: PathBuf,
    pub model: String,
    pub provenance: Provenance,
    /// The run's marks (`report::marks`). A run recorded before provenance said whether its
    /// model is privileged is judged by the model its config.json names.
    pub marks: Vec<Mark>,
    /// Its place among the group's ranked runs (equal k/n share one); `None` for a run that is
    /// not ranked (`Entry::unranked`), listed under them.
    pub rank: Option<usize>,
    /// What the user wrote of the model (`report::model_notes`).
    pub notes: ModelNotes,
    pub summary: Summary,
    /// Every trial seed of the run, by task, as `(task, seeds)`.
    pub seeds: Vec<(String, Vec<u64>)>,
    /// The run's rollout videos (`run --videos`), in (task, trial) order.
    pub videos: Vec<VideoLink>,
}

/// Why a run on the board has no rank.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Unranked {
    /// The model reads simulator state: a ceiling to measure against, as the paper's row is,
    /// not a competitor.
    Privileged,
    /// Every counted episode ended in `model_error`: the model never produced a usable answer,
    /// so the run measures the plugin's failure, not a policy's 0%.
    AllModelErrors,
}

impl Entry {
    pub fn unranked(&self) -> Option<Unranked> {
        let s = &self.summary;
        if self.provenance.privileged {
            Some(Unranked::Privileged)
        } else if s.overall.trials > 0 && s.model_errors == s.overall.trials {
            Some(Unranked::AllModelErrors)
        } else {
            None
        }
    }

    /// The model's name as the board shows it: its notes' name, or the model string.
    pub fn display_name(&self) -> &str {
        self.notes.display_name(&self.model)
    }
}

/// One episode's video, linked relative to the leaderboard's folder.
#[derive(Debug, Clone, PartialEq)]
pub struct VideoLink {
    pub task: String,
    pub trial: u32,
    /// `success`, or the failure label.
    pub outcome: String,
    /// The video's path relative to the leaderboard's folder, percent-encoded (`html::url_path`):
    /// a path from a run's files can never read as a `javascript:` address.
    pub href: String,
}

/// Runs that may be ranked together.
#[derive(Debug, Clone)]
pub struct Group {
    /// The hash of the resolved config with `run.model` left out.
    pub eval_hash: String,
    pub backend: String,
    /// `(task, trials)` of every counted task, in the paper's order.
    pub task_set: Vec<(String, u32)>,
    /// The ranked runs best first (overall k/n, then the mean over tasks, then the model
    /// string), then the unranked ones (privileged, then all model errors) in the same order.
    pub entries: Vec<Entry>,
}

impl Group {
    /// The paper's real-robot row over the group's own tasks: `(successes, trials)` pooled over
    /// them when the paper has every one of them (146/180 for all 18), else `None`, so that a
    /// pooled figure never stands beside a different task set.
    pub fn paper_pooled(&self) -> Option<(u32, u32)> {
        paper_pooled(self.task_set.iter().map(|(t, _)| t.as_str()))
    }

    /// The paper row's name: the real robot, and over which tasks when not all 18.
    pub fn paper_label(&self) -> String {
        match self.paper_pooled() {
            Some((_, n)) if n == paper_total().1 => "paper (real robot)".to_string(),
            Some(_) if self.task_set.len() == 1 => "paper (real robot), the same task".to_string(),
            Some(_) => format!("paper (real robot), the same {} tasks", self.task_set.len()),
            None => {
                let missing: Vec<&str> = self.task_set.iter().map(|(t, _)| t.as_str()).filter(|t| paper_row(t).is_none()).collect();
                format!("paper (real robot), per task (it has no {})", missing.join(", "))
            }
        }
    }

    /// A task's column heading, with † when the cloth's assisted grasp ran in any of the group's
    /// runs (as the results table marks it).
    pub fn task_head(&self, task: &str) -> String {
        let assisted = self.entries.iter().any(|e| e.summary.tasks.iter().any(|t| t.task == task && t.assisted_grasp));
        if assisted {
            format!("{task}{ASSISTED_MARK}")
        } else {
            task.to_string()
        }
    }

    /// The group's task ids, in order.
    pub fn tasks(&self) -> Vec<&str> {
        self.task_set.iter().map(|(t, _)| t.as_str()).collect()
    }
}

/// Everything a leaderboard shows: the groups, and the folders left off with why.
#[derive(Debug, Clone)]
pub struct Board {
    pub groups: Vec<Group>,
    pub skipped: Vec<Skipped>,
}

#[derive(Debug, thiserror::Error)]
pub enum LeaderboardError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error("cannot read the run's config: {message}, {path}")]
    Config { path: PathBuf, message: String },
    #[error("no finished runs (directories with summary.json) under {0}")]
    NoRuns(String),
    #[error(transparent)]
    Notes(#[from] SpecError),
}

/// Keys of `run` that say what was evaluated, or what was recorded, but not what it was evaluated
/// on: two models scored with different values of these are still ranked together. (How a run
/// was carried out, `config::run::EXECUTION_KEYS`, never reaches config.json.)
const NOT_EVALUATION: [&str; 3] = ["model", "record_flows", "videos"];

/// The hash of what a run was evaluated on ([`eval_tree`]).
pub fn eval_hash(config: &serde_json::Value) -> String {
    config_hash(&eval_tree(config))
}

/// What a run was evaluated on: its resolved config without the model and without the switches
/// that only record or distribute (`NOT_EVALUATION`, and the `video` block), since those leave
/// every episode as it was. Where the model ran (`flow.isolation`) is the model's side too: an
/// in-process run ranks beside sealed ones, marked by its provenance.
pub fn eval_tree(config: &serde_json::Value) -> serde_json::Value {
    // Through the typed config first, so a run saved before a knob existed (its config.json
    // lacks the key; the knob's default applies) ranks with runs that spell the default out.
    let mut c = match serde_json::from_value::<Config>(config.clone()) {
        Ok(typed) => serde_json::to_value(&typed).unwrap_or_else(|_| config.clone()),
        Err(_) => config.clone(),
    };
    // As config.json records it: no knobs the run's controller does not read.
    crate::config::recorded::without_unused_knobs(&mut c);
    if let Some(run) = c.get_mut("run").and_then(|r| r.as_object_mut()) {
        for key in NOT_EVALUATION {
            run.remove(key);
        }
    }
    if let Some(top) = c.as_object_mut() {
        top.remove("video");
        // With the task definitions recorded, where the tasks file lay says nothing more.
        if top.contains_key(TASK_DEFINITIONS_KEY) {
            if let Some(run) = top.get_mut("run").and_then(|r| r.as_object_mut()) {
                run.remove("tasks_file");
            }
        }
    }
    if let Some(flow) = c.get_mut("flow").and_then(|f| f.as_object_mut()) {
        flow.remove("isolation");
    }
    // Never in config.json; the typed round trip above writes it as null. (The `run` ones stay:
    // every run has them at their defaults there, and taking them out would change every group's
    // evaluation hash the committed boards show.)
    crate::config::recorded::without_flow_execution_keys(&mut c);
    c
}

/// Whether the model a run's config names reads simulator state; `false` when it names none
/// that parses.
fn config_model_privileged(config: &serde_json::Value) -> bool {
    config.get("run").and_then(|r| r.get("model")).and_then(|m| ModelSpec::from_value(m).ok()).is_some_and(|m| m.privileged())
}

/// `target` as a relative path from the folder `base`, both taken from the working directory
/// and normalised lexically (the leaderboard's folder need not exist yet).
pub fn relative_to(target: &Path, base: &Path) -> PathBuf {
    use std::path::Component;
    let normal = |p: &Path| -> Vec<std::ffi::OsString> {
        let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
        let mut out: Vec<std::ffi::OsString> = Vec::new();
        for c in abs.components() {
            match c {
                Component::ParentDir => {
                    out.pop();
                }
                Component::Normal(s) => out.push(s.to_os_string()),
                _ => {}
            }
        }
        out
    };
    let (t, b) = (normal(target), normal(base));
    let common = t.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let mut rel = PathBuf::new();
    for _ in common..b.len() {
        rel.push("..");
    }
    for part in &t[common..] {
        rel.push(part);
    }
    rel
}

impl Entry {
    /// A run on a board, unranked yet, without videos: its marks from its provenance, a run
    /// recorded before provenance said whether its model is privileged judged by the model its
    /// config names.
    pub(crate) fn new(dir: &Path, config: &serde_json::Value, p: &Provenance, notes: ModelNotes, summary: Summary) -> Entry {
        let mut provenance = p.clone();
        provenance.privileged |= config_model_privileged(config);
        let seeds =
            summary.tasks.iter().map(|t| (t.task.clone(), (0..t.trials).map(|i| trial_seed(p.base_seed, &t.task, i)).collect())).collect();
        Entry {
            dir: dir.to_path_buf(),
            model: p.model.clone(),
            marks: marks(&provenance),
            rank: None,
            notes,
            provenance,
            summary,
            seeds,
            videos: Vec::new(),
        }
    }
}

/// A run's `config.json`.
pub(crate) fn read_config(dir: &Path) -> Result<serde_json::Value, LeaderboardError> {
    let path = dir.join("config.json");
    let err = |message: String| LeaderboardError::Config { path: path.clone(), message };
    let text = std::fs::read_to_string(&path).map_err(|e| err(e.to_string()))?;
    serde_json::from_str(&text).map_err(|e| err(e.to_string()))
}

fn read_entry(dir: &Path, out: &Path, notes: &mut NotesCache) -> Result<(Entry, String), LeaderboardError> {
    let run = read_run(dir)?;
    let config = read_config(dir)?;
    let p = &run.summary.provenance;
    let mut videos: Vec<VideoLink> = run
        .episodes
        .iter()
        .filter_map(|r| {
            let video = r.video.as_ref()?;
            let outcome = if r.success { "success".to_string() } else { r.failure.map(|f| f.as_str().to_string()).unwrap_or_default() };
            let href = url_path(&relative_to(&dir.join(video), out).to_string_lossy());
            Some(VideoLink { task: r.task.clone(), trial: r.trial, outcome, href })
        })
        .collect();
    videos.sort_by(|a, b| (&a.task, a.trial).cmp(&(&b.task, b.trial)));
    let mut entry = Entry::new(dir, &config, p, notes_for(dir, &p.model, notes)?, run.summary.summary.clone());
    entry.videos = videos;
    Ok((entry, eval_hash(&config)))
}

/// The folders' `models.yaml`, each read once.
pub(crate) type NotesCache = BTreeMap<PathBuf, BTreeMap<String, ModelNotes>>;

/// `a`'s success rate against `b`'s, from the counts (k/n), so equal fractions compare equal
/// whatever their float rounding.
fn by_rate(a: &Entry, b: &Entry) -> std::cmp::Ordering {
    let (x, y) = (&a.summary.overall, &b.summary.overall);
    if x.trials == 0 || y.trials == 0 {
        return x.trials.min(1).cmp(&y.trials.min(1));
    }
    (u64::from(x.successes) * u64::from(y.trials)).cmp(&(u64::from(y.successes) * u64::from(x.trials)))
}

/// Orders a group's entries (the ranked ones best first, then the unranked ones: privileged,
/// then all model errors) and ranks the ranked ones by competition ranking: runs with equal k/n
/// share a rank, and the next rank skips as many (1, 1, 3). The mean over tasks and the model
/// string only order the rows within a tie.
pub(crate) fn rank(entries: &mut [Entry]) {
    entries.sort_by(|a, b| {
        a.unranked()
            .cmp(&b.unranked())
            .then(by_rate(b, a))
            .then(b.summary.mean_task_rate.total_cmp(&a.summary.mean_task_rate))
            .then(a.model.cmp(&b.model))
    });
    let mut previous: Option<(usize, usize)> = None;
    for i in 0..entries.len() {
        if entries[i].unranked().is_some() {
            entries[i].rank = None;
            continue;
        }
        let rank = match previous {
            Some((j, r)) if by_rate(&entries[j], &entries[i]).is_eq() => r,
            _ => i + 1,
        };
        entries[i].rank = Some(rank);
        previous = Some((i, rank));
    }
}

/// What runs ranked together share: the evaluation hash, the backend and `(task, trials)` of
/// every counted task.
type GroupKey = (String, String, Vec<(String, u32)>);

/// Reads every run found and groups them, with video links relative to `out` (where the
/// leaderboard goes). Groups are ordered by size (largest first), then hash.
pub fn build(found: &Found, out: &Path) -> Result<Board, LeaderboardError> {
    let mut groups: BTreeMap<GroupKey, Vec<Entry>> = BTreeMap::new();
    let mut notes = NotesCache::new();
    for d in &found.runs {
        let (e, hash) = read_entry(d, out, &mut notes)?;
        let task_set: Vec<(String, u32)> = e.summary.tasks.iter().map(|t| (t.task.clone(), t.trials)).collect();
        groups.entry((hash, e.provenance.backend.clone(), task_set)).or_default().push(e);
    }
    let mut out: Vec<Group> = groups
        .into_iter()
        .map(|((eval_hash, backend, task_set), mut entries)| {
            rank(&mut entries);
            Group { eval_hash, backend, task_set, entries }
        })
        .collect();
    out.sort_by(|a, b| b.entries.len().cmp(&a.entries.len()).then(a.eval_hash.cmp(&b.eval_hash)));
    Ok(Board { groups: out, skipped: found.skipped.clone() })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn video_links_are_relative_to_the_leaderboard() {
        let p = |s: &str| PathBuf::from(s);
        assert_eq!(relative_to(&p("results/runs/a/videos/x.gif"), &p("results")), p("runs/a/videos/x.gif"));
        assert_eq!(relative_to(&p("/tmp/r/videos/x.gif"), &p("/tmp/board")), p("../r/videos/x.gif"));
        assert_eq!(relative_to(&p("/tmp/r/./videos/../videos/x.gif"), &p("/tmp/r/")), p("videos/x.gif"));
    }

    #[test]
    fn the_model_does_not_change_the_evaluation_hash_but_anything_else_does() {
        let a = serde_json::json!({"run": {"model": "oracle", "trials": 10}, "policy": {"beta": 0.1}});
        let b = serde_json::json!({"run": {"model": "noisy:sigma=2", "trials": 10}, "policy": {"beta": 0.1}});
        let c = serde_json::json!({"run": {"model": "oracle", "trials": 10}, "policy": {"beta": 1.0}});
        assert_eq!(eval_hash(&a), eval_hash(&b));
        assert_ne!(eval_hash(&a), eval_hash(&c));
        let recorded = serde_json::json!({"run": {"model": "oracle", "trials": 10, "record_flows": true}, "policy": {"beta": 0.1}});
        assert_eq!(eval_hash(&a), eval_hash(&recorded));
        // Videos change no episode: a run with them ranks with runs from before they existed.
        let d = serde_json::json!({"run": {"model": "oracle", "trials": 10, "videos": "failures"}, "policy": {"beta": 0.1}, "video": {"fps": 10}});
        assert_eq!(eval_hash(&a), eval_hash(&d));
        // Nor does where a plugin ran.
        let e = serde_json::json!({"run": {"model": "oracle", "trials": 10}, "policy": {"beta": 0.1}, "flow": {"isolation": "in_process"}});
        let f = serde_json::json!({"run": {"model": "oracle", "trials": 10}, "policy": {"beta": 0.1}, "flow": {}});
        assert_eq!(eval_hash(&e), eval_hash(&f));
    }

    /// A run of `model` with `successes` of 10 safe-open trials.
    pub(crate) fn entry(model: &str, successes: u32, privileged: bool) -> Entry {
        use crate::results::record::tests::rec;
        let eps = (0..10).map(|i| rec("safe-open", i, (i >= successes).then_some(crate::judge::failure::FailureLabel::Timeout))).collect();
        let mut run = crate::report::compare::tests::run(model, eps, &[]);
        run.summary.provenance.privileged = privileged;
        Entry {
            dir: run.dir,
            model: model.into(),
            marks: marks(&run.summary.provenance),
            rank: None,
            notes: ModelNotes::default(),
            provenance: run.summary.provenance,
            summary: run.summary.summary,
            seeds: Vec::new(),
            videos: Vec::new(),
        }
    }

    #[test]
    fn privileged_models_are_not_ranked_and_ties_share_a_rank() {
        let mut es =
            vec![entry("c", 5, false), entry("oracle", 10, true), entry("b", 8, false), entry("a", 8, false), entry("noisy", 9, true)];
        rank(&mut es);
        let got: Vec<(&str, Option<usize>)> = es.iter().map(|e| (e.model.as_str(), e.rank)).collect();
        assert_eq!(got, [("a", Some(1)), ("b", Some(1)), ("c", Some(3)), ("oracle", None), ("noisy", None)]);
        assert_eq!(es[3].marks, [Mark::Privileged]);
    }

    #[test]
    fn equal_k_of_n_share_a_rank_whatever_the_mean_over_tasks() {
        use crate::judge::failure::FailureLabel::Timeout;
        use crate::results::record::tests::rec;
        // 4/6 both, spread differently over a 4-trial and a 2-trial task: the means over tasks
        // differ (0.625 vs 0.75), the pooled k/n does not, so they share rank 1 and order by mean.
        let run = |model: &str, fails: &[(&str, u32)]| {
            let mut eps = Vec::new();
            for (task, n) in [("safe-open", 4), ("drawer-close", 2)] {
                eps.extend((0..n).map(|i| rec(task, i, fails.contains(&(task, i)).then_some(Timeout))));
            }
            let mut e = entry(model, 0, false);
            e.summary = crate::report::summary::summarize(&eps, &[]);
            e
        };
        let spread = run("spread", &[("safe-open", 0), ("drawer-close", 0)]);
        let lumped = run("lumped", &[("safe-open", 0), ("safe-open", 1)]);
        assert_ne!(spread.summary.mean_task_rate, lumped.summary.mean_task_rate);
        let mut es = vec![lumped, entry("worse", 0, false), spread];
        es[1].summary = crate::report::summary::summarize(&[rec("safe-open", 0, Some(Timeout))], &[]);
        rank(&mut es);
        let got: Vec<(&str, Option<usize>)> = es.iter().map(|e| (e.model.as_str(), e.rank)).collect();
        assert_eq!(got, [("lumped", Some(1)), ("spread", Some(1)), ("worse", Some(3))]);
    }

    #[test]
    fn a_run_of_nothing_but_model_errors_is_listed_unranked_after_the_privileged() {
        use crate::judge::failure::FailureLabel::{ModelError, Timeout};
        use crate::results::record::tests::rec;
        let mut broken = entry("broken", 0, false);
        broken.summary =
            crate::report::summary::summarize(&(0..10).map(|i| rec("safe-open", i, Some(ModelError))).collect::<Vec<_>>(), &[]);
        // Some model errors among ordinary failures: ranked, the errors counted as failures.
        let mut flaky = entry("flaky", 0, false);
        let eps: Vec<_> = (0..10).map(|i| rec("safe-open", i, [Some(ModelError), Some(Timeout)][i as usize % 2])).collect();
        flaky.summary = crate::report::summary::summarize(&eps, &[]);
        let mut es = vec![broken, entry("oracle", 10, true), flaky, entry("ok", 3, false)];
        rank(&mut es);
        let got: Vec<(&str, Option<usize>, Option<Unranked>)> = es.iter().map(|e| (e.model.as_str(), e.rank, e.unranked())).collect();
        assert_eq!(
            got,
            [
                ("ok", Some(1), None),
                ("flaky", Some(2), None),
                ("oracle", None, Some(Unranked::Privileged)),
                ("broken", None, Some(Unranked::AllModelErrors))
            ]
        );
        assert_eq!(es[1].summary.model_errors, 5);
    }

    pub(crate) fn rank_them(entries: &mut [Entry]) {
        rank(entries)
    }

    pub(crate) fn group(tasks: &[&str], entries: Vec<Entry>) -> Group {
        Group { eval_hash: "h".into(), backend: "mujoco".into(), task_set: tasks.iter().map(|t| (t.to_string(), 10)).collect(), entries }
    }

    #[test]
    fn the_papers_pooled_row_covers_the_groups_own_tasks() {
        let all: Vec<&str> = crate::report::paper::PAPER.iter().map(|r| r.task).collect();
        let g = group(&all, Vec::new());
        assert_eq!((g.paper_label(), g.paper_pooled()), ("paper (real robot)".into(), Some((146, 180))));
        // SAPIEN's board lacks the fold (8/10 on the real robot).
        let no_fold: Vec<&str> = all.iter().copied().filter(|t| *t != "clothes-fold").collect();
        let g = group(&no_fold, Vec::new());
        assert_eq!((g.paper_label(), g.paper_pooled()), ("paper (real robot), the same 17 tasks".into(), Some((138, 170))));
        // A 4-task group sets the paper's 4 tasks beside it (33/40), never its 146/180.
        let g = group(&["mug-putdown", "safe-open", "drawer-close", "toycar-push"], Vec::new());
        assert_eq!((g.paper_label(), g.paper_pooled()), ("paper (real robot), the same 4 tasks".into(), Some((33, 40))));
        assert_eq!(group(&["safe-open"], Vec::new()).paper_label(), "paper (real robot), the same task");
        // A task the paper lacks: no pooled figure at all, and the label says which.
        let g = group(&["safe-open", "kettle-pour"], Vec::new());
        assert_eq!((g.paper_label(), g.paper_pooled()), ("paper (real robot), per task (it has no kettle-pour)".into(), None));
    }

    #[test]
    fn a_run_from_before_the_privileged_field_is_judged_by_its_configs_model() {
        assert!(config_model_privileged(&serde_json::json!({"run": {"model": "oracle"}})));
        assert!(config_model_privileged(&serde_json::json!({"run": {"model": "noisy:sigma=2"}})));
        assert!(!config_model_privileged(&serde_json::json!({"run": {"model": "python:m.py:M"}})));
        assert!(!config_model_privileged(&serde_json::json!({"run": {}})));
    }

    #[test]
    fn the_task_definitions_are_evaluated_but_not_where_their_file_lay() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let (_, mut a) = crate::config::load_config(&root.join("flowbench.yaml"), None, &[]).unwrap();
        let tasks = crate::spec::load_tasks(&root.join("tasks.yaml")).unwrap();
        let defs = tasks.definitions(&["safe-open".to_string()]);
        a[TASK_DEFINITIONS_KEY] = serde_json::to_value(&defs).unwrap();
        let mut moved = a.clone();
        moved["run"]["tasks_file"] = serde_json::json!("/tmp/elsewhere/tasks.yaml");
        assert_eq!(eval_hash(&a), eval_hash(&moved));
        let mut edited = a.clone();
        edited[TASK_DEFINITIONS_KEY]["tasks"][0]["success"]["min_deg"] = serde_json::json!(70.0);
        assert_ne!(eval_hash(&a), eval_hash(&edited));
        // Without recorded definitions the file's path is all there is to tell tasks apart.
        let (_, old) = crate::config::load_config(&root.join("flowbench.yaml"), None, &[]).unwrap();
        let mut old_moved = old.clone();
        old_moved["run"]["tasks_file"] = serde_json::json!("/tmp/elsewhere/tasks.yaml");
        assert_ne!(eval_hash(&old), eval_hash(&old_moved));
        assert_ne!(eval_hash(&old), eval_hash(&a));
    }

    #[test]
    fn a_config_saved_before_a_knob_existed_ranks_with_one_that_spells_its_default_out() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let (_, full) = crate::config::load_config(&root.join("flowbench.yaml"), None, &[]).unwrap();
        let mut old = full.clone();
        let observe = old["observe"].as_object_mut().unwrap();
        observe.remove("depth_noise_m");
        observe.remove("robot_mask");
        assert_eq!(eval_hash(&full), eval_hash(&old));
        let mut other = full.clone();
        other["observe"]["depth_noise_m"] = serde_json::json!(0.01);
        assert_ne!(eval_hash(&full), eval_hash(&other));
    }
}
