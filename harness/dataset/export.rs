//! `flowbench export`: the plan (clips numbered split by split, clip index by clip index, task by
//! task, cut into shards of `clips_per_shard`), the shards made by worker processes (each worker
//! is handed the next shard not yet made when it finishes one; a shard depends only on its
//! scenes, so the bytes do not depend on which worker made it or how many there were), and
//! resuming (a shard whose `.npz` exists is done: it is renamed into place only once complete).

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{ChildStdin, Command, Stdio};
use std::sync::Mutex;

use serde::{Deserialize, Serialize};

use super::clip::{make_scene_clips, ClipError, ClipTimes, Embodiment, SceneRequest};
use super::manifest::{ExportRequest, Manifest, SkippedClip, SplitSummary, SPLITS};
use super::shard::{write_shard, ShardShape};
use super::DatasetError;
use crate::child::{describe_exit, die_with_spawner, relay_stderr};
use crate::config::Config;
use crate::control::kinematics::Kinematics;
use crate::spec::load::Tasks;
use crate::spec::seed::export_seed;

/// One scene of the plan and how many views (clips) it gives.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedScene {
    pub task: String,
    /// The scene's index among the task's scenes in its split.
    pub scene: u32,
    pub views: u32,
    pub seed: u64,
}

/// One shard of the plan: `DIR/{split}/shard-{index:05}.npz`, whole scenes only.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedShard {
    pub split: &'static str,
    pub index: usize,
    pub scenes: Vec<PlannedScene>,
}

impl PlannedShard {
    pub fn file(&self) -> String {
        format!("{}/shard-{:05}.npz", self.split, self.index)
    }

    /// What the shard's clips were, written beside it before the shard itself.
    fn sidecar(&self) -> String {
        format!("{}/shard-{:05}.json", self.split, self.index)
    }

    pub fn clips(&self) -> usize {
        self.scenes.iter().map(|s| s.views as usize).sum()
    }
}

/// What a finished shard holds, beside its `.npz`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ShardReport {
    pub clips: usize,
    pub skipped: Vec<SkippedClip>,
}

/// The scenes of one split: scene by scene, task by task; a task's last scene has the views
/// its clip count leaves.
fn split_scenes(req: &ExportRequest, split: &str) -> Vec<PlannedScene> {
    let n = req.clips_per_task.get(split).copied().unwrap_or(0);
    let k = req.clips_per_scene.max(1);
    (0..n.div_ceil(k))
        .flat_map(|scene| {
            let views = k.min(n - scene * k);
            req.tasks.iter().map(move |t| PlannedScene { task: t.clone(), scene, views, seed: export_seed(req.seed, split, t, scene) })
        })
        .collect()
}

/// Every shard of `req`, in order: each split's scenes, as many whole scenes to a shard as
/// `clips_per_shard` holds (at least one).
pub fn plan(req: &ExportRequest) -> Vec<PlannedShard> {
    let mut out = Vec::new();
    for split in SPLITS {
        let mut shard = PlannedShard { split, index: 0, scenes: Vec::new() };
        for scene in split_scenes(req, split) {
            if !shard.scenes.is_empty() && shard.clips() + scene.views as usize > req.clips_per_shard {
                let index = shard.index + 1;
                out.push(std::mem::replace(&mut shard, PlannedShard { split, index, scenes: Vec::new() }));
            }
            shard.scenes.push(scene);
        }
        if !shard.scenes.is_empty() {
            out.push(shard);
        }
    }
    out
}

/// What making one planned scene of the export needs.
pub fn scene_request<'a>(
    cfg: &'a Config,
    tasks: &'a Tasks,
    req: &ExportRequest,
    sc: &PlannedScene,
) -> Result<SceneRequest<'a>, DatasetError> {
    let task = tasks.task(&sc.task).ok_or_else(|| DatasetError::UnknownTask(sc.task.clone()))?;
    Ok(SceneRequest {
        cfg,
        task,
        object: tasks.object(&task.object).expect("validated: the task's object exists"),
        scene: tasks.scene(&task.scene).expect("validated: the task's scene exists"),
        seed: sc.seed,
        views: sc.views,
        embodiment: req.embodiment,
        candidates: req.candidates,
        candidate_rule: req.candidate_rule,
    })
}

/// Makes one shard: every scene's views (a clip that cannot be made is skipped, with its
/// reason), the sidecar, then the shard. `on_clip` hears of each scene's clips as they are done.
pub fn make_shard(
    dir: &Path,
    cfg: &Config,
    tasks: &Tasks,
    manifest: &Manifest,
    shard: &PlannedShard,
    kin: Option<&Kinematics>,
    on_clips: &mut dyn FnMut(usize, &ClipTimes),
) -> Result<ShardReport, DatasetError> {
    let mut clips = Vec::new();
    let mut report = ShardReport::default();
    for sc in &shard.scenes {
        let scene_req = scene_request(cfg, tasks, &manifest.request, sc)?;
        let mut times = ClipTimes::default();
        let skip =
            |view: u32, e: &ClipError| SkippedClip { task: sc.task.clone(), scene: sc.scene, view, seed: sc.seed, reason: e.to_string() };
        match make_scene_clips(&scene_req, kin, &mut times) {
            Ok(views) => {
                for (view, made) in (0u32..).zip(views) {
                    match made {
                        Ok(clip) => clips.push(clip),
                        Err(e) => report.skipped.push(skip(view, &e)),
                    }
                }
            }
            Err(e) => report.skipped.extend((0..sc.views).map(|v| skip(v, &e))),
        }
        on_clips(sc.views as usize, &times);
    }
    report.clips = clips.len();
    let sidecar = dir.join(shard.sidecar());
    let text = serde_json::to_string_pretty(&report).expect("a report serialises") + "\n";
    crate::results::store::write_whole(&sidecar, &text).map_err(|error| DatasetError::Io { path: sidecar, error })?;
    write_shard(&dir.join(shard.file()), &clips, manifest.shape)?;
    Ok(report)
}

/// A shard already made by an earlier (perhaps killed) export.
pub fn finished(dir: &Path, shard: &PlannedShard) -> Option<ShardReport> {
    if !dir.join(shard.file()).exists() {
        return None;
    }
    let text = std::fs::read_to_string(dir.join(shard.sidecar())).ok()?;
    serde_json::from_str(&text).ok()
}

/// The robot's kinematics, when the embodiment needs them.
pub fn kinematics_for(embodiment: Embodiment) -> Result<Option<Kinematics>, DatasetError> {
    if !embodiment.is_robot() {
        return Ok(None);
    }
    let xml = crate::sim::robot_mjcf().map_err(|e| DatasetError::Setup(format!("the robot's model: {e}")))?;
    Ok(Some(Kinematics::from_mjcf(xml).map_err(|e| DatasetError::Setup(format!("the kinematics: {e}")))?))
}

/// What making shards needs, read once per worker: the manifest, its config and tasks, the
/// robot's kinematics when the embodiment needs them, and the plan.
pub struct Exporter {
    dir: PathBuf,
    manifest: Manifest,
    cfg: Config,
    tasks: Tasks,
    kin: Option<Kinematics>,
    shards: Vec<PlannedShard>,
}

impl Exporter {
    pub fn open(dir: &Path) -> Result<Self, DatasetError> {
        let manifest = Manifest::read(dir)?;
        let cfg: Config = serde_json::from_value(manifest.config.clone())
            .map_err(|e| DatasetError::Manifest { path: Manifest::path(dir), reason: format!("config: {e}") })?;
        let tasks = crate::config::load::tasks_of(&cfg).map_err(|e| DatasetError::Setup(e.to_string()))?;
        let kin = kinematics_for(manifest.request.embodiment)?;
        let shards = plan(&manifest.request);
        Ok(Self { dir: dir.to_path_buf(), manifest, cfg, tasks, kin, shards })
    }

    /// Makes shard `index` of the plan; `on_clips` hears of each scene's clips as they are done.
    pub fn make(&self, index: usize, on_clips: &mut dyn FnMut(usize, &ClipTimes)) -> Result<ShardReport, DatasetError> {
        let shard = self.shards.get(index).ok_or(DatasetError::NoShard { index, shards: self.shards.len() })?;
        make_shard(&self.dir, &self.cfg, &self.tasks, &self.manifest, shard, self.kin.as_ref(), on_clips)
    }
}

/// The indices of `shards` whose files are not in `dir` yet, in order.
pub fn pending(dir: &Path, shards: &[PlannedShard]) -> Vec<usize> {
    (0..shards.len()).filter(|&i| finished(dir, &shards[i]).is_none()).collect()
}

/// What an export worker says on stdout: a scene's clips with their stage times, and that a
/// shard it was handed is written.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum WorkerEvent {
    Clips { clips: usize, times: ClipTimes },
    ShardDone { shard: usize },
}

/// Makes the shards `pending` (indices into the plan) with `jobs` worker processes (`exe
/// export-worker DIR`), each handed the next shard on its stdin when it has written the last, so a
/// worker that drew quick scenes takes more of them; `on_clips` hears of every scene any worker
/// finishes. Fails when a worker fails, with its last words; the other workers finish the queue.
pub fn run_workers(
    exe: &Path,
    dir: &Path,
    jobs: usize,
    pending: Vec<usize>,
    on_clips: &(dyn Fn(usize, &ClipTimes) + Sync),
) -> Result<(), DatasetError> {
    let workers = jobs.min(pending.len());
    let queue = Mutex::new(VecDeque::from(pending));
    std::thread::scope(|s| {
        let queue = &queue;
        let handles: Vec<_> = (0..workers).map(|k| s.spawn(move || one_worker(exe, dir, k, queue, on_clips))).collect();
        handles.into_iter().map(|h| h.join().expect("a worker thread does not panic")).collect::<Result<Vec<()>, _>>()
    })?;
    Ok(())
}

/// Hands `stdin`'s worker the next shard of `queue`, or closes its stdin (which ends it) when
/// there is none.
fn hand_next(stdin: &mut Option<ChildStdin>, queue: &Mutex<VecDeque<usize>>) {
    let next = queue.lock().expect("no worker thread panics").pop_front();
    match (next, stdin.as_mut()) {
        // A worker that cannot take it has died; its exit status tells why.
        (Some(i), Some(pipe)) => {
            let _ = writeln!(pipe, "{i}").and_then(|_| pipe.flush());
        }
        _ => *stdin = None,
    }
}

fn one_worker(
    exe: &Path,
    dir: &Path,
    k: usize,
    queue: &Mutex<VecDeque<usize>>,
    on_clips: &(dyn Fn(usize, &ClipTimes) + Sync),
) -> Result<(), DatasetError> {
    // Tied to this thread, which waits for it: an export killed leaves no worker writing.
    let mut child = die_with_spawner(Command::new(exe).args(["export-worker".as_ref(), dir.as_os_str()]))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| DatasetError::Worker { worker: k, message: format!("cannot start {}: {e}", exe.display()) })?;
    // Drained as it comes (a full stderr pipe would stall the worker); its tail names a failure.
    let tail = relay_stderr(child.stderr.take().expect("piped"), |_| {});
    let mut stdin = child.stdin.take();
    hand_next(&mut stdin, queue);
    let stdout = child.stdout.take().expect("piped");
    for line in BufReader::new(stdout).lines().map_while(Result::ok) {
        match serde_json::from_str::<WorkerEvent>(&line) {
            Ok(WorkerEvent::Clips { clips, times }) => on_clips(clips, &times),
            Ok(WorkerEvent::ShardDone { .. }) => hand_next(&mut stdin, queue),
            Err(_) => {}
        }
    }
    drop(stdin);
    let status = child.wait().map_err(|e| DatasetError::Worker { worker: k, message: e.to_string() })?;
    if status.success() {
        return Ok(());
    }
    Err(DatasetError::Worker { worker: k, message: format!("{} ({})", tail.text(), describe_exit(Some(status))) })
}

/// The manifest's splits once every shard is done: the clips written and skipped.
pub fn summarize(dir: &Path, req: &ExportRequest) -> (std::collections::BTreeMap<String, SplitSummary>, bool) {
    let mut splits: std::collections::BTreeMap<String, SplitSummary> =
        SPLITS.iter().map(|s| (s.to_string(), SplitSummary::default())).collect();
    let mut complete = true;
    for shard in plan(req) {
        let s = splits.get_mut(shard.split).expect("every split is listed");
        s.planned += shard.clips();
        match finished(dir, &shard) {
            Some(r) => {
                s.clips += r.clips;
                s.skipped.extend(r.skipped);
                s.shards.push(shard.file());
            }
            None => complete = false,
        }
    }
    (splits, complete)
}

/// The shard shape of a config: the scan's point cap, the candidates, the flow horizon.
pub fn shape_of(cfg: &Config, candidates: usize) -> ShardShape {
    ShardShape { scene_rows: cfg.observe.max_points, query_rows: candidates, horizon: cfg.flow.horizon }
}

/// The dataset directory's split folders.
pub fn create_dirs(dir: &Path) -> Result<(), DatasetError> {
    for split in SPLITS {
        let p: PathBuf = dir.join(split);
        std::fs::create_dir_all(&p).map_err(|error| DatasetError::Io { path: p, error })?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::clip::CandidateRule;
    use std::collections::BTreeMap;

    use nalgebra::Isometry3;

    use crate::config::load_config;
    use crate::episode::EpisodeSpec;
    use crate::scene::desc::Shape;
    use crate::scene::{build_trial, TrialScene};
    use crate::spec::load_tasks;

    fn request(train: u32, per_scene: u32, per_shard: usize) -> ExportRequest {
        ExportRequest {
            tasks: vec!["safe-open".into(), "mug-pickup".into()],
            seed: 0,
            clips_per_task: [("train".to_string(), train), ("val".to_string(), 0), ("test".to_string(), 1)].into(),
            embodiment: Embodiment::Hand,
            clips_per_scene: per_scene,
            candidates: 512,
            candidate_rule: CandidateRule::Object,
            clips_per_shard: per_shard,
        }
    }

    #[test]
    fn the_plan_cuts_whole_scenes_into_shards_and_counts_every_clip() {
        let shards = plan(&request(10, 4, 8));
        // train: scenes of 4, 4, 2 views for each of two tasks; test: one scene of 1 view each.
        let train: Vec<_> = shards.iter().filter(|s| s.split == "train").collect();
        assert_eq!(train.iter().map(|s| s.clips()).collect::<Vec<_>>(), vec![8, 8, 4]);
        assert_eq!(train[2].scenes.iter().map(|s| s.views).collect::<Vec<_>>(), vec![2, 2]);
        assert_eq!(shards.iter().filter(|s| s.split == "test").map(|s| s.clips()).sum::<usize>(), 2);
        assert!(shards.iter().all(|s| s.scenes.iter().all(|sc| sc.views >= 1)));
        // A scene bigger than a shard still gets a shard of its own.
        assert!(plan(&request(4, 4, 2)).iter().filter(|s| s.split == "train").all(|s| s.clips() == 4));
        assert_eq!(plan(&request(10, 4, 8)), shards);
    }

    #[test]
    fn splits_draw_different_scenes() {
        let shards = plan(&request(1, 1, 64));
        let seeds: Vec<u64> = shards.iter().flat_map(|s| s.scenes.iter().map(|sc| sc.seed)).collect();
        let unique: std::collections::HashSet<_> = seeds.iter().collect();
        assert_eq!(unique.len(), seeds.len());
    }

    /// A scene's initial state as numbers: the pose of every top-level body but the table (the
    /// task object's root and the distractors) and of the cloth, each distractor's size, the
    /// part's starting coordinate and the held height. Colours are left out on purpose: a scene
    /// that differs from an evaluation trial only in colour would still be that trial to learn
    /// from. A different number of distractors makes a vector of another length.
    fn initial_state(trial: &TrialScene) -> Vec<f64> {
        fn pose(p: &Isometry3<f64>, out: &mut Vec<f64>) {
            out.extend(p.translation.vector.iter());
            // The matrix, not the quaternion: q and −q are the same rotation.
            out.extend(p.rotation.to_rotation_matrix().matrix().iter());
        }
        let mut out = Vec::new();
        for b in trial.desc.bodies.iter().filter(|b| b.name != "table") {
            pose(&b.pose, &mut out);
            if b.name.starts_with("distractor") {
                for g in &b.geoms {
                    match g.shape {
                        Shape::Box { size } => out.extend(size.iter()),
                        Shape::Cylinder { radius, length } | Shape::Capsule { radius, length } => out.extend([radius, length]),
                        Shape::Sphere { radius } => out.push(radius),
                    }
                }
            }
        }
        if let Some(c) = &trial.desc.cloth {
            pose(&c.pose, &mut out);
        }
        out.extend(trial.initial.joint.as_ref().map(|(_, q)| *q));
        out.extend(trial.initial.held_height_m);
        out
    }

    /// The same initial state, to within a rounding error in every coordinate.
    fn same_state(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-9)
    }

    /// What matters for a held-out evaluation is that no trial's scene was trained on, not that
    /// the 64-bit seeds differ (`export_seeds_never_meet_evaluation_seeds`): two seeds could
    /// still draw the same scene if a task's draws used only part of the seed. So every task's
    /// evaluation trials (as `flowbench run` seeds them, at several base seeds) are built and
    /// compared with the scenes of every split of an export (as `flowbench export` plans them
    /// with its defaults), state by state. An export seeded like evaluation (`trial_seed`)
    /// fails this at its first scene.
    #[test]
    fn no_exported_scene_starts_as_an_evaluation_trial() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let cfg = load_config(&root.join("flowbench.yaml"), None, &[]).unwrap().0;
        let tasks = load_tasks(&root.join("tasks.yaml")).unwrap();
        let ids: Vec<String> = tasks.ids().iter().map(|id| id.to_string()).collect();
        const BASE_SEEDS: std::ops::Range<u64> = 0..4;
        const TRIALS: u32 = 64;
        // `flowbench export`'s defaults (harness/cli/export.rs): base seed 0, 4 clips a scene;
        // 2000 clips per task in every split are 500 scenes each. A scene's views share its
        // initial state, so one scene is one state to compare.
        let req = ExportRequest {
            tasks: ids.clone(),
            seed: 0,
            clips_per_task: SPLITS.iter().map(|s| (s.to_string(), 2000)).collect(),
            embodiment: Embodiment::Hand,
            clips_per_scene: 4,
            candidates: 512,
            candidate_rule: CandidateRule::Object,
            clips_per_shard: 64,
        };
        let build = |task_id: &str, seed: u64| {
            let t = tasks.task(task_id).unwrap();
            initial_state(&build_trial(t, tasks.object(&t.object).unwrap(), tasks.scene(&t.scene).unwrap(), &cfg.camera, seed))
        };
        let mut exported: BTreeMap<String, Vec<(String, Vec<f64>)>> = BTreeMap::new();
        for shard in plan(&req) {
            for sc in &shard.scenes {
                let label = format!("{} scene {} (seed {})", shard.split, sc.scene, sc.seed);
                exported.entry(sc.task.clone()).or_default().push((label, build(&sc.task, sc.seed)));
            }
        }
        for id in &ids {
            let clips = &exported[id];
            assert_eq!(clips.len(), 3 * 500, "{id}: the export's scenes");
            let mut eval = Vec::new();
            for base in BASE_SEEDS {
                let mut run_cfg = cfg.clone();
                run_cfg.run.seed = base;
                for trial in 0..TRIALS {
                    let spec = EpisodeSpec::of(&run_cfg, &tasks, id, trial).unwrap();
                    eval.push((base, trial, build(id, spec.seed)));
                }
            }
            // The comparison must be able to say yes: finite numbers, a state is its own match,
            // and the trials themselves are distinct scenes.
            let (_, _, first) = &eval[0];
            assert!(first.iter().all(|x| x.is_finite()) && same_state(first, first), "{id}: {first:?}");
            assert!(!same_state(first, &eval[1].2), "{id}: trials 0 and 1 at base 0 start alike");
            for (base, trial, e) in &eval {
                if let Some((label, _)) = clips.iter().find(|(_, x)| same_state(e, x)) {
                    panic!("{id}: evaluation trial {trial} at base seed {base} starts as the export's {label}");
                }
            }
        }
    }
}
