//! `leaderboard --rank RUN`: a run of a few episodes (2 tasks × 3 trials, say) ranked against
//! finished runs on its own episodes only, and tested against each of them, paired.
//!
//! A trial's seed depends only on the base seed, the task and the trial number
//! (`spec::seed::trial_seed`), so a run of some tasks and trials under another run's config ran
//! the very scenes of that run's (task, trial) episodes. Each board run whose config is the ranked
//! run's but for the model and which tasks and trials ran (`config::selection`, on the evaluation
//! trees of `report::leaderboard`) is scored on those episodes alone and tested against the ranked
//! run by exact McNemar on the pairs, Holm-corrected over the board runs. Any other run is left
//! off with why: its config differs, it lacks some of the episodes, or a seed differs.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::config::config_hash;
use crate::config::selection::selection_diff;
use crate::config::TASK_DEFINITIONS_KEY;
use crate::report::compare::{paired_difference, Difference, Rate};
use crate::report::holm::holm_adjust;
use crate::report::leaderboard::{eval_tree, rank, read_config, Entry, LeaderboardError, NotesCache};
use crate::report::model_notes::{notes_for, ModelNotes};
use crate::report::reproduce::clip;
use crate::report::run_folders::Found;
use crate::report::run_summary::{read_run, RunDir};
use crate::report::summary::{counted_records, summarize, task_order};
use crate::results::record::EpisodeRecord;
use crate::results::store::StoreError;
use crate::spec::words::count;

#[derive(Debug, thiserror::Error)]
pub enum RankError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(transparent)]
    Leaderboard(#[from] LeaderboardError),
    #[error("--rank {}: the run has no counted episode to rank", .0.display())]
    NoEpisodes(PathBuf),
    #[error("--rank {}: config.json hashes to {hash}, its summary records {recorded}: the run's files do not belong together", dir.display())]
    Spliced { dir: PathBuf, hash: String, recorded: String },
    #[error("--rank {}: no run given pairs with it; {why}", dir.display())]
    NothingPaired { dir: PathBuf, why: String },
}

/// A finished run as read from its directory.
#[derive(Debug, Clone)]
pub struct Candidate {
    pub run: RunDir,
    /// Its `config.json`.
    pub config: Value,
    pub notes: ModelNotes,
}

/// A board run scored on the ranked run's episodes, and its test against it.
#[derive(Debug, Clone)]
pub struct Paired {
    /// Its summary counts the paired episodes only.
    pub entry: Entry,
    /// The ranked run's rate minus this run's; `discordant` = (this run succeeded and the ranked
    /// run failed, the reverse).
    pub difference: Difference,
    /// Holm-corrected over every paired run.
    pub p_holm: f64,
}

/// A run given that is not paired, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LeftOff {
    pub dir: PathBuf,
    pub why: String,
}

/// A row of the ranking: the ranked run itself, or a paired board run.
#[derive(Debug, Clone)]
pub enum Row {
    Ranked(Entry),
    Board(Paired),
}

impl Row {
    pub fn entry(&self) -> &Entry {
        match self {
            Row::Ranked(e) => e,
            Row::Board(p) => &p.entry,
        }
    }
}

#[derive(Debug, Clone)]
pub struct SubsetRank {
    /// The ranked run's directory.
    pub dir: PathBuf,
    /// The paired episodes: each task (in the paper's order) with its trials.
    pub episodes: Vec<(String, Vec<u32>)>,
    /// Best first by k/n on the paired episodes, the unranked (privileged, all model errors) last,
    /// as the leaderboard ranks (`report::leaderboard`).
    pub rows: Vec<Row>,
    /// Every run given that is not paired, and every folder that is not a finished run.
    pub left_off: Vec<LeftOff>,
}

impl SubsetRank {
    /// How many episodes every row is scored on.
    pub fn episode_count(&self) -> usize {
        self.episodes.iter().map(|(_, trials)| trials.len()).sum()
    }

    /// The paired board runs, in row order.
    pub fn paired(&self) -> impl Iterator<Item = &Paired> {
        self.rows.iter().filter_map(|r| match r {
            Row::Board(p) => Some(p),
            Row::Ranked(_) => None,
        })
    }

    pub fn ranked(&self) -> &Entry {
        self.rows.iter().find_map(|r| if let Row::Ranked(e) = r { Some(e) } else { None }).expect("the ranked run is a row")
    }
}

/// A run's counted episodes by (task, trial).
type Counted<'a> = BTreeMap<(&'a str, u32), &'a EpisodeRecord>;

fn counted(run: &RunDir) -> Counted<'_> {
    counted_records(&run.episodes, &run.summary.summary.na_tasks)
}

/// Reads the ranked run and every run `found` (the ranked run's own directory aside), with their
/// model notes, and ranks them ([`rank_subset`]).
pub fn build(dir: &Path, found: &Found) -> Result<SubsetRank, RankError> {
    let mut notes = NotesCache::new();
    let mut read = |d: &Path| -> Result<Candidate, RankError> {
        let run = read_run(d)?;
        let config = read_config(d)?;
        let notes = notes_for(d, &run.summary.provenance.model, &mut notes).map_err(LeaderboardError::from)?;
        Ok(Candidate { run, config, notes })
    };
    let ranked = read(dir)?;
    let same = |d: &Path| std::fs::canonicalize(d).ok() == std::fs::canonicalize(dir).ok();
    let board = found.runs.iter().filter(|d| !same(d)).map(|d| read(d)).collect::<Result<Vec<_>, _>>()?;
    let mut out = rank_subset(&ranked, &board)?;
    out.left_off.extend(found.skipped.iter().map(|s| LeftOff { dir: s.dir.clone(), why: s.why.clone() }));
    Ok(out)
}

/// Why a run's `config.json` is not the one its summary hashed, if it is not: checked only for a
/// config that records its task definitions, as every run since has hashed exactly its file.
fn spliced(c: &Candidate) -> Option<(String, String)> {
    let recorded = &c.run.summary.provenance.config_hash;
    let hash = config_hash(&c.config);
    (c.config.get(TASK_DEFINITIONS_KEY).is_some() && hash != *recorded).then(|| (hash, recorded.clone()))
}

/// Ranks `ranked` against the `board` runs on `ranked`'s counted episodes: each board run that
/// pairs with it ([`why_not_paired`]) is scored on those and tested against it; the others are
/// left off, with why. An error when none pairs.
pub fn rank_subset(ranked: &Candidate, board: &[Candidate]) -> Result<SubsetRank, RankError> {
    let dir = ranked.run.dir.clone();
    if let Some((hash, recorded)) = spliced(ranked) {
        return Err(RankError::Spliced { dir, hash, recorded });
    }
    let mine = counted(&ranked.run);
    if mine.is_empty() {
        return Err(RankError::NoEpisodes(dir));
    }
    let tree = eval_tree(&ranked.config);
    let (mut paired, mut left_off) = (Vec::new(), Vec::new());
    for c in board.iter().filter(|c| c.run.dir != dir) {
        match why_not_paired(c, &tree, &mine) {
            Some(why) => left_off.push(LeftOff { dir: c.run.dir.clone(), why }),
            None => paired.push(c),
        }
    }
    if paired.is_empty() {
        return Err(RankError::NothingPaired { dir, why: grouped(&left_off) });
    }
    let rows = ranked_rows(entry_on(ranked, &mine), &paired, &mine);
    Ok(SubsetRank { dir, episodes: by_task(mine.keys().copied()), rows, left_off })
}

/// Why the board run `c` cannot be scored on the episodes `mine`: its files do not belong
/// together, it lacks some of the episodes (whatever else differs: a run without a task has no
/// definition of it to compare either), it was evaluated otherwise than `tree` (the ranked run's
/// evaluation tree) in more than which tasks and trials ran, or a seed differs. `None`: it pairs.
fn why_not_paired(c: &Candidate, tree: &Value, mine: &Counted) -> Option<String> {
    if let Some((hash, recorded)) = spliced(c) {
        return Some(format!("config.json hashes to {hash}, its summary records {recorded}: the run's files do not belong together"));
    }
    let theirs = counted(&c.run);
    let lacking: Vec<(&str, u32)> = mine.keys().filter(|k| !theirs.contains_key(*k)).copied().collect();
    if !lacking.is_empty() {
        return Some(format!("lacks {} of the {}: {}", lacking.len(), count(mine.len() as u64, "episode"), episodes_text(&lacking)));
    }
    let diff = selection_diff(&eval_tree(&c.config), tree);
    if !diff.is_empty() {
        let mut shown: Vec<String> = diff.iter().take(SHOWN_KEYS).map(|d| clip(d, 100)).collect();
        if diff.len() > SHOWN_KEYS {
            shown.push(format!("{} more", diff.len() - SHOWN_KEYS));
        }
        return Some(format!("its config differs from the ranked run's ({})", shown.join(", ")));
    }
    let differs = mine.iter().find(|(k, r)| theirs[*k].seed != r.seed);
    differs.map(|((task, trial), r)| format!("{task} #{trial} has seed {}, the ranked run's {}", theirs[&(*task, *trial)].seed, r.seed))
}

/// How many differing keys a reason names; the rest are counted.
const SHOWN_KEYS: usize = 3;

/// The reasons runs were left off, each once with the runs it holds for (the first two named,
/// the rest counted), so that one line says why none pairs.
fn grouped(left_off: &[LeftOff]) -> String {
    if left_off.is_empty() {
        return "none besides itself".to_string();
    }
    let mut reasons: Vec<(&str, Vec<String>)> = Vec::new();
    for l in left_off {
        let dir = l.dir.display().to_string();
        match reasons.iter_mut().find(|(why, _)| *why == l.why) {
            Some((_, dirs)) => dirs.push(dir),
            None => reasons.push((&l.why, vec![dir])),
        }
    }
    let text = |(why, dirs): &(&str, Vec<String>)| {
        let more = if dirs.len() > 2 { format!(" and {} more", dirs.len() - 2) } else { String::new() };
        format!("{}{more}: {why}", dirs[..dirs.len().min(2)].join(", "))
    };
    reasons.iter().map(text).collect::<Vec<_>>().join("; ")
}

/// `c` as a board entry whose summary counts the episodes of `on` only.
fn entry_on(c: &Candidate, on: &Counted) -> Entry {
    let theirs = counted(&c.run);
    let records: Vec<EpisodeRecord> = on.keys().map(|k| theirs[k].clone()).collect();
    let p = &c.run.summary.provenance;
    Entry::new(&c.run.dir, &c.config, p, c.notes.clone(), summarize(&records, &[]))
}

/// (this run succeeded and the ranked run failed, the reverse) over the episodes `mine`.
fn discordant(board: &Counted, mine: &Counted) -> (u64, u64) {
    let mut out = (0, 0);
    for (k, r) in mine {
        match (board[k].success, r.success) {
            (true, false) => out.0 += 1,
            (false, true) => out.1 += 1,
            _ => {}
        }
    }
    out
}

/// Every paired run tested against the ranked one (Holm over them), and all of them, the ranked
/// one among them, ranked.
fn ranked_rows(own: Entry, paired: &[&Candidate], mine: &Counted) -> Vec<Row> {
    let rate = |e: &Entry| Rate::new(u64::from(e.summary.overall.successes), u64::from(e.summary.overall.trials));
    let mine_rate = rate(&own);
    let mut entries: Vec<Entry> = paired.iter().map(|c| entry_on(c, mine)).collect();
    let differences: Vec<Difference> =
        paired.iter().zip(&entries).map(|(c, e)| paired_difference(&rate(e), &mine_rate, discordant(&counted(&c.run), mine))).collect();
    let p_holm = holm_adjust(&differences.iter().map(|d| d.p).collect::<Vec<_>>());
    let mut tests: BTreeMap<PathBuf, (Difference, f64)> =
        entries.iter().map(|e| e.dir.clone()).zip(differences.into_iter().zip(p_holm)).collect();
    entries.push(own);
    rank(&mut entries);
    let row = |entry: Entry, tests: &mut BTreeMap<PathBuf, (Difference, f64)>| match tests.remove(&entry.dir) {
        Some((difference, p_holm)) => Row::Board(Paired { entry, difference, p_holm }),
        None => Row::Ranked(entry),
    };
    entries.into_iter().map(|e| row(e, &mut tests)).collect()
}

/// (task, trial) pairs as each task (in the paper's order) with its trials, sorted.
fn by_task<'a>(episodes: impl IntoIterator<Item = (&'a str, u32)>) -> Vec<(String, Vec<u32>)> {
    let mut out: BTreeMap<&str, Vec<u32>> = BTreeMap::new();
    for (task, trial) in episodes {
        out.entry(task).or_default().push(trial);
    }
    let mut out: Vec<(String, Vec<u32>)> = out
        .into_iter()
        .map(|(t, mut trials)| {
            trials.sort_unstable();
            (t.to_string(), trials)
        })
        .collect();
    out.sort_by(|a, b| task_order(&a.0, &b.0));
    out
}

/// Episodes as `task #0–#2, #5; other #1`, the tasks in the paper's order.
pub fn episodes_text(episodes: &[(&str, u32)]) -> String {
    let tasks = by_task(episodes.iter().copied());
    tasks.iter().map(|(task, trials)| format!("{task} {}", trials_text(trials))).collect::<Vec<_>>().join("; ")
}

/// Sorted trial numbers as `#0–#2, #5`: runs of consecutive trials as ranges.
pub fn trials_text(trials: &[u32]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < trials.len() {
        let mut j = i;
        while j + 1 < trials.len() && trials[j + 1] == trials[j] + 1 {
            j += 1;
        }
        parts.push(if j > i { format!("#{}–#{}", trials[i], trials[j]) } else { format!("#{}", trials[i]) });
        i = j + 1;
    }
    parts.join(", ")
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::judge::failure::FailureLabel::Timeout;
    use crate::report::compare::tests::run;
    use crate::results::record::tests::rec;

    fn config(model: &str, trials: u32, beta: f64) -> Value {
        serde_json::json!({"run": {"model": model, "trials": trials, "tasks": null, "seed": 0}, "policy": {"beta": beta}})
    }

    /// A run of `model` on `trials` trials of safe-open and drawer-close, succeeding where `wins`
    /// says, under the config `config(model, trials, beta)`.
    pub(crate) fn candidate(model: &str, trials: u32, beta: f64, wins: impl Fn(&str, u32) -> bool) -> Candidate {
        let eps = ["safe-open", "drawer-close"]
            .iter()
            .flat_map(|t| (0..trials).map(|i| rec(t, i, (!wins(t, i)).then_some(Timeout))).collect::<Vec<_>>())
            .collect();
        Candidate { run: run(model, eps, &[]), config: config(model, trials, beta), notes: ModelNotes::default() }
    }

    /// The ranked run: 2 tasks × 3 trials, all solved but drawer-close #1.
    pub(crate) fn ranked() -> Candidate {
        candidate("python:mine.py:Mine", 3, 0.1, |t, i| (t, i) != ("drawer-close", 1))
    }

    /// Three board runs of 10 trials: one that solves only trials 3 and up (none of the ranked
    /// run's), one that solves everything, one like the ranked run.
    pub(crate) fn board() -> Vec<Candidate> {
        vec![
            candidate("python:late.py:Late", 10, 0.1, |_, i| i >= 3),
            candidate("python:all.py:All", 10, 0.1, |_, _| true),
            candidate("python:same.py:Same", 10, 0.1, |t, i| (t, i) != ("drawer-close", 1)),
        ]
    }

    fn row<'a>(r: &'a SubsetRank, model: &str) -> &'a Row {
        r.rows.iter().find(|row| row.entry().model == model).unwrap_or_else(|| panic!("no row of {model}"))
    }

    #[test]
    fn a_few_episodes_are_ranked_against_each_run_on_those_alone() {
        let r = rank_subset(&ranked(), &board()).unwrap();
        assert_eq!(r.episodes, [("safe-open".to_string(), vec![0, 1, 2]), ("drawer-close".to_string(), vec![0, 1, 2])]);
        assert_eq!(r.episode_count(), 6);
        assert!(r.left_off.is_empty(), "{:?}", r.left_off);
        // Each row counts the 6 episodes only: Late solved 14 of its 20, none of these.
        let got: Vec<(&str, Option<usize>, u32, u32)> = r
            .rows
            .iter()
            .map(|row| {
                let e = row.entry();
                (e.model.as_str(), e.rank, e.summary.overall.successes, e.summary.overall.trials)
            })
            .collect();
        assert_eq!(
            got,
            [
                ("python:all.py:All", Some(1), 6, 6),
                ("python:mine.py:Mine", Some(2), 5, 6),
                ("python:same.py:Same", Some(2), 5, 6),
                ("python:late.py:Late", Some(4), 0, 6)
            ]
        );
        assert!(matches!(row(&r, "python:mine.py:Mine"), Row::Ranked(_)));
        assert_eq!(r.ranked().model, "python:mine.py:Mine");
        let test = |model: &str| match row(&r, model) {
            Row::Board(p) => (p.difference.discordant, p.difference.diff, p.difference.p, p.p_holm),
            Row::Ranked(_) => panic!("{model} is a board run"),
        };
        // Late: 5 pairs only the ranked run solved, 2·2^-5 = 1/16, × 3 by Holm.
        let (d, diff, p, holm) = test("python:late.py:Late");
        assert_eq!(d, Some((0, 5)));
        assert!((diff - 5.0 / 6.0).abs() < 1e-12 && (p - 1.0 / 16.0).abs() < 1e-12 && (holm - 3.0 / 16.0).abs() < 1e-12);
        let (d, diff, p, _) = test("python:all.py:All");
        assert_eq!(d, Some((1, 0)));
        assert!((diff + 1.0 / 6.0).abs() < 1e-12 && p == 1.0);
        assert_eq!(test("python:same.py:Same").0, Some((0, 0)));
    }

    #[test]
    fn runs_evaluated_otherwise_lacking_episodes_or_seeds_are_left_off_with_why() {
        let mut board = board();
        // Only the model, which tasks and trials ran, and what is only recorded may differ.
        let mut videos = candidate("python:videos.py:Videos", 10, 0.1, |_, _| false);
        videos.config["run"]["videos"] = serde_json::json!("all");
        videos.config["run"]["tasks"] = serde_json::json!(["safe-open", "drawer-close"]);
        board.push(videos);
        board.push(candidate("python:beta.py:Beta", 10, 1.0, |_, _| true));
        let mut short = candidate("python:short.py:Short", 10, 0.1, |_, _| true);
        short.run.episodes.retain(|e| (e.task.as_str(), e.trial) != ("drawer-close", 2));
        board.push(short);
        let mut seeded = candidate("python:seeded.py:Seeded", 10, 0.1, |_, _| true);
        seeded.run.episodes[1].seed = 99;
        board.push(seeded);
        let mut spliced = candidate("python:spliced.py:Spliced", 10, 0.1, |_, _| true);
        spliced.config[TASK_DEFINITIONS_KEY] = serde_json::json!({"tasks": []});
        board.push(spliced);
        let r = rank_subset(&ranked(), &board).unwrap();
        assert_eq!(r.paired().count(), 4, "the three and the one with videos");
        let why: Vec<(String, &str)> = r.left_off.iter().map(|l| (l.dir.display().to_string(), l.why.as_str())).collect();
        let spliced_hash = config_hash(&board[7].config);
        assert_eq!(
            why,
            [
                ("runs/python:beta.py:Beta".to_string(), "its config differs from the ranked run's (policy.beta: 1.0 → 0.1)"),
                ("runs/python:short.py:Short".to_string(), "lacks 1 of the 6 episodes: drawer-close #2"),
                ("runs/python:seeded.py:Seeded".to_string(), "safe-open #1 has seed 99, the ranked run's 1"),
                (
                    "runs/python:spliced.py:Spliced".to_string(),
                    format!("config.json hashes to {spliced_hash}, its summary records 0123: the run's files do not belong together")
                        .as_str()
                ),
            ]
        );
    }

    #[test]
    fn none_pairing_is_one_line_naming_each_reason_once() {
        let mut board: Vec<Candidate> = (0..4).map(|i| candidate(&format!("python:b{i}.py:B"), 10, 1.0, |_, _| true)).collect();
        board[3].config["run"]["seed"] = serde_json::json!(7);
        let e = rank_subset(&ranked(), &board).unwrap_err().to_string();
        assert_eq!(
            e,
            "--rank runs/python:mine.py:Mine: no run given pairs with it; runs/python:b0.py:B, runs/python:b1.py:B and 1 more: \
             its config differs from the ranked run's (policy.beta: 1.0 → 0.1); runs/python:b3.py:B: its config differs from the \
             ranked run's (policy.beta: 1.0 → 0.1, run.seed: 7 → 0)"
        );
        assert!(!e.contains('\n'));
        // The ranked run is never paired with itself.
        let e = rank_subset(&ranked(), &[ranked()]).unwrap_err().to_string();
        assert!(e.ends_with("no run given pairs with it; none besides itself"), "{e}");
    }

    #[test]
    fn trials_read_as_ranges() {
        assert_eq!(trials_text(&[0, 1, 2, 5, 7, 8]), "#0–#2, #5, #7–#8");
        assert_eq!(trials_text(&[3]), "#3");
        assert_eq!(episodes_text(&[("drawer-close", 2), ("safe-open", 0), ("safe-open", 1)]), "safe-open #0–#1; drawer-close #2");
    }
}
