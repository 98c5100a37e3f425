//! The offline flow score (`flowbench score`): a model's flow on each clip of a split against the
//! clip's exact labels, as ADE and FDE in centimetres (`flow::accuracy`, the same figures the
//! closed loop records), for the selected sample and the best of K (docs/dataset.md).
//!
//! Each clip is one model call, set up as evaluation sets up a policy step: the scene cloud
//! without the embodiment's points, the task's instruction, T from the clip, and a seeded random
//! subset of the clip's candidates as the query points (the paper's test rule, 128 per call).
//! Only a built-in reference model (`needs_privileged`) is handed the clip's true motion. A model
//! that `wants` the camera or the query pixels gets them from the clip's `camera_K` and
//! `camera_pose` (and its 2D tracks are lifted as in a run); one that wants the images cannot be
//! scored here, since a dataset keeps none.

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::schema::{Clip, PointClass};
use super::score_check::CheckedDataset;
use super::shard::read_shard;
use super::DatasetError;
use crate::flow::accuracy::{ade_fde_cm, Accuracy};
use crate::flow::config::SampleSelect;
use crate::flow::select::choose;
use crate::flow::{predict_checked, Flow, FlowInput, FlowPredictor, Privileged, StepCamera};
use crate::observe::{Cloud, Intrinsics};
use crate::spec::seed::SeedRng;

/// Query points per model call unless `--queries` says otherwise (the paper's test rule).
pub const DEFAULT_QUERIES: usize = 128;

/// How a split is scored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ScoreOptions {
    /// Query points per call (all candidates when a clip has fewer).
    pub queries: usize,
    /// K of minADE@K: the best of the first K samples of the model's reply; `None` for all of
    /// them. A model that returns fewer than K is scored on those it returns.
    pub samples: Option<usize>,
    /// How the selected sample is chosen (`flow.sample_select`).
    pub sample_select: SampleSelect,
}

/// The accuracy of one clip's prediction, centimetres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClipAccuracy {
    /// Of the selected sample.
    pub ade_cm: f64,
    pub fde_cm: f64,
    /// The best ADE, and separately the best FDE, of the first K samples.
    pub min_ade_cm: f64,
    pub min_fde_cm: f64,
}

/// One clip's score: its accuracy, or the model error that stood in its way.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClipScore {
    pub task: String,
    pub seed: u64,
    /// Query points handed to the model.
    pub queries: usize,
    /// Samples the model returned (0 on a model error).
    pub samples: usize,
    /// Samples minADE@K was taken over: min(K, samples).
    pub k: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accuracy: Option<ClipAccuracy>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model_error: Option<String>,
}

#[derive(Debug, thiserror::Error)]
pub enum ScoreError {
    #[error(transparent)]
    Shard(#[from] DatasetError),
    #[error("{shard}: clip {seed} of task {task} has no candidate query points")]
    NoCandidates { shard: String, seed: u64, task: String },
    #[error("the model wants `rgbd`, the depth and colour images, which a dataset does not keep; score it in a run (`flowbench run`)")]
    WantsImages,
}

/// The query points of a call on `clip`: `n` of its candidates drawn without replacement from
/// the clip's seed (all of them when it has no more than `n`), in candidate order.
pub fn query_subset(clip: &Clip, n: usize) -> Vec<usize> {
    if clip.query.len() <= n {
        return (0..clip.query.len()).collect();
    }
    let mut idx = SeedRng::new(clip.seed).fork("score/queries").distinct(clip.query.len(), n);
    idx.sort_unstable();
    idx
}

/// The scene as evaluation hands it to a model: every point but the embodiment's.
pub fn model_scene(clip: &Clip) -> Cloud {
    let keep = |i: &usize| clip.scene_label[*i] != PointClass::Embodiment.code();
    let rows: Vec<usize> = (0..clip.scene.len()).filter(keep).collect();
    Cloud {
        points: rows.iter().map(|&i| point(&clip.scene[i][..3])).collect(),
        colors: rows.iter().map(|&i| [clip.scene[i][3], clip.scene[i][4], clip.scene[i][5]]).collect(),
        labels: rows.iter().map(|&i| i32::from(clip.scene_label[i])).collect(),
    }
}

fn point(p: &[f32]) -> Point3<f64> {
    Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]))
}

/// A rigid transform from its 4×4 row-major matrix; the rotation is re-normalised, since a
/// stored f32 matrix is orthonormal only to float precision.
fn isometry(m: [[f64; 4]; 4]) -> Isometry3<f64> {
    let r = Matrix3::from_fn(|i, j| m[i][j]);
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Isometry3::from_parts(Translation3::from(Vector3::new(m[0][3], m[1][3], m[2][3])), UnitQuaternion::new_normalize(*q.quaternion()))
}

/// The clip's camera intrinsics, with the image size: the harness's cameras put the principal
/// point at the image centre (`Intrinsics::from_fovy`), so K gives the size as well.
pub fn intrinsics(clip: &Clip) -> Intrinsics {
    let k = clip.camera_k.map(|row| row.map(f64::from));
    let size = |c: f64| (2.0 * c).round().max(0.0) as usize;
    Intrinsics { width: size(k[0][2]), height: size(k[1][2]), fx: k[0][0], fy: k[1][1], cx: k[0][2], cy: k[1][2] }
}

/// The clip's truth for the queried points, as a reference model reads it.
pub fn privileged(clip: &Clip, subset: &[usize]) -> Privileged {
    Privileged {
        increments_world: clip.increments.iter().map(|m| isometry(*m)).collect(),
        camera_pose: isometry(clip.camera_pose.map(|row| row.map(f64::from))),
        on_part: subset.iter().map(|&i| clip.query_label[i] == PointClass::ActiveMoving.code()).collect(),
    }
}

/// Scores `model` on `clip` (which has at least one candidate).
pub fn score_clip(model: &mut dyn FlowPredictor, clip: &Clip, opts: &ScoreOptions) -> ClipScore {
    let subset = query_subset(clip, opts.queries);
    let scene = model_scene(clip);
    let query: Vec<Point3<f64>> = subset.iter().map(|&i| point(&clip.query[i])).collect();
    let reference = Flow { tracks: subset.iter().map(|&i| clip.flow[i].iter().map(|p| point(p)).collect()).collect() };
    let truth = privileged(clip, &subset);
    let camera = StepCamera { intrinsics: intrinsics(clip), pose: truth.camera_pose, depth: None, rgb: None };
    let input = FlowInput {
        scene: &scene,
        query: &query,
        instruction: &clip.instruction,
        horizon: clip.horizon(),
        seed: SeedRng::new(clip.seed).fork("score/model").next_u64(),
        privileged: model.info().needs_privileged.then_some(&truth),
        camera: Some(&camera),
    };
    let mut score =
        ClipScore { task: clip.task.clone(), seed: clip.seed, queries: query.len(), samples: 0, k: 0, accuracy: None, model_error: None };
    match predict_checked(model, &input) {
        Ok(samples) => {
            let k = opts.samples.unwrap_or(samples.len()).clamp(1, samples.len());
            let best: Vec<Accuracy> = samples[..k].iter().map(|s| ade_fde_cm(s, &reference)).collect();
            let chosen = ade_fde_cm(&choose(&samples, opts.sample_select), &reference);
            score.accuracy = Some(ClipAccuracy {
                ade_cm: chosen.ade_cm,
                fde_cm: chosen.fde_cm,
                min_ade_cm: best.iter().map(|a| a.ade_cm).fold(f64::INFINITY, f64::min),
                min_fde_cm: best.iter().map(|a| a.fde_cm).fold(f64::INFINITY, f64::min),
            });
            (score.samples, score.k) = (samples.len(), k);
        }
        Err(e) => score.model_error = Some(e.to_string()),
    }
    score
}

/// Scores `model` on every clip of the checked split, shard by shard; `progress` hears the
/// number of clips scored after each shard.
pub fn score_split(
    model: &mut dyn FlowPredictor,
    data: &CheckedDataset,
    opts: &ScoreOptions,
    progress: &mut dyn FnMut(usize),
) -> Result<Vec<ClipScore>, ScoreError> {
    if model.info().wants.rgbd {
        return Err(ScoreError::WantsImages);
    }
    let mut out = Vec::new();
    for shard in &data.shards {
        for clip in read_shard(shard)? {
            if clip.query.is_empty() {
                return Err(ScoreError::NoCandidates { shard: shard.display().to_string(), seed: clip.seed, task: clip.task });
            }
            out.push(score_clip(model, &clip, opts));
        }
        progress(out.len());
    }
    Ok(out)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::flow::noisy::NoisyModel;
    use crate::flow::FlowError;
    use crate::flow::{NullModel, Oracle};
    use crate::spec::model::NoiseParams;

    /// A clip whose labels follow the oracle's rule exactly: a camera looking down at the table,
    /// the part turning 4° about the world's vertical and sliding 2 cm along x per step; even
    /// candidates on the moving part, odd ones on the static part; a few embodiment points.
    pub(crate) fn synthetic_clip(seed: u64, task: &str, candidates: usize) -> Clip {
        let camera = Isometry3::from_parts(
            Translation3::new(0.4, 0.0, 1.2),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        );
        let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 4f64.to_radians());
        let pivot = Vector3::new(0.5, 0.1, 0.0);
        let step = Isometry3::from_parts(Translation3::from(pivot + Vector3::new(0.02, 0.0, 0.0) - turn * pivot), turn);
        let cam_step = camera.inverse() * step * camera;
        let mut rng = SeedRng::new(seed);
        let query: Vec<[f32; 3]> =
            (0..candidates).map(|_| [rng.range(-0.2, 0.2) as f32, rng.range(-0.2, 0.2) as f32, rng.range(1.0, 1.2) as f32]).collect();
        let query_label: Vec<u8> = (0..candidates).map(|i| if i % 2 == 0 { 1 } else { 2 }).collect();
        let flow = query
            .iter()
            .zip(&query_label)
            .map(|(q, &l)| {
                let mut x = point(q);
                let mut track = vec![*q];
                for _ in 0..3 {
                    if l == 1 {
                        x = cam_step * x;
                    }
                    track.push([x.x as f32, x.y as f32, x.z as f32]);
                }
                track
            })
            .collect();
        let mut scene: Vec<[f32; 6]> = query.iter().map(|q| [q[0], q[1], q[2], 0.5, 0.5, 0.5]).collect();
        let mut scene_label = query_label.clone();
        for i in 0..6 {
            scene.push([0.01 * i as f32, 0.3, 1.1, 0.9, 0.8, 0.7]);
            scene_label.push(if i < 3 { PointClass::Embodiment.code() } else { PointClass::Background.code() });
        }
        let m = camera.to_homogeneous();
        let s = step.to_homogeneous();
        Clip {
            task: task.into(),
            instruction: "open Safe".into(),
            seed,
            view: 0,
            progress: 0.5,
            scene,
            scene_label,
            query,
            query_label,
            flow,
            camera_k: [[500.0, 0.0, 320.0], [0.0, 500.0, 180.0], [0.0, 0.0, 1.0]],
            camera_pose: std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)] as f32)),
            grasp_point: [0.0, 0.0, 1.0],
            increments: vec![std::array::from_fn(|r| std::array::from_fn(|c| s[(r, c)])); 3],
        }
    }

    fn opts(queries: usize) -> ScoreOptions {
        ScoreOptions { queries, samples: None, sample_select: SampleSelect::Longest }
    }

    fn scored(model: &mut dyn FlowPredictor, clips: &[Clip], queries: usize) -> Vec<ClipAccuracy> {
        clips.iter().map(|c| score_clip(model, c, &opts(queries)).accuracy.expect("scored")).collect()
    }

    fn mean(v: impl Iterator<Item = f64>) -> f64 {
        let v: Vec<f64> = v.collect();
        v.iter().sum::<f64>() / v.len() as f64
    }

    #[test]
    fn the_oracle_scores_zero_from_the_stored_truth() {
        let clips: Vec<Clip> = (0..4).map(|s| synthetic_clip(s, "safe-open", 300)).collect();
        for a in scored(&mut Oracle::new(), &clips, DEFAULT_QUERIES) {
            // f32 storage of points and camera pose: well under a micrometre.
            assert!(a.ade_cm < 1e-4 && a.fde_cm < 1e-4 && a.min_ade_cm < 1e-4, "{a:?}");
        }
        // And the labels do move: the null model is far from them.
        assert!(scored(&mut NullModel, &clips, DEFAULT_QUERIES).iter().all(|a| a.ade_cm > 0.5));
    }

    #[test]
    fn null_scores_the_mean_displacement_of_the_labels() {
        // No more candidates than queries: every candidate is queried.
        let clips: Vec<Clip> = (0..5).map(|s| synthetic_clip(10 + s, "safe-open", 100)).collect();
        let disp = |t: &Vec<[f32; 3]>, k: usize| 100.0 * point(&t[k]).coords.metric_distance(&point(&t[0]).coords);
        let ade = mean(clips.iter().map(|c| mean(c.flow.iter().flat_map(|t| (1..t.len()).map(move |k| disp(t, k))))));
        let fde = mean(clips.iter().map(|c| mean(c.flow.iter().map(|t| disp(t, 3)))));
        let got = scored(&mut NullModel, &clips, DEFAULT_QUERIES);
        let (got_ade, got_fde) = (mean(got.iter().map(|a| a.ade_cm)), mean(got.iter().map(|a| a.fde_cm)));
        assert!((got_ade - ade).abs() < 1e-6 && (got_fde - fde).abs() < 1e-6, "{got_ade} vs {ade}, {got_fde} vs {fde}");
    }

    #[test]
    fn noisy_scores_the_mean_norm_of_its_noise() {
        // noisy adds N(0, σ²) per axis to each point at each step after the start: the error's
        // norm has the chi-3 law, mean σ·√(8/π) and variance σ²·(3 − 8/π).
        let sigma = 2.0;
        let clips: Vec<Clip> = (0..8).map(|s| synthetic_clip(20 + s, "safe-open", 300)).collect();
        let params = NoiseParams { sigma, ..NoiseParams::default() };
        let mut model = NoisyModel::new(params, Box::new(Oracle::new()), -Vector3::y(), "noisy:sigma=2".into());
        let got = scored(&mut model, &clips, DEFAULT_QUERIES);
        let (ade, fde) = (mean(got.iter().map(|a| a.ade_cm)), mean(got.iter().map(|a| a.fde_cm)));
        let expected = sigma * (8.0 / std::f64::consts::PI).sqrt();
        let sd = sigma * (3.0 - 8.0 / std::f64::consts::PI).sqrt();
        // Five standard errors over the 8 × 128 points (× 3 steps for ADE).
        let n = (clips.len() * DEFAULT_QUERIES) as f64;
        assert!((ade - expected).abs() < 5.0 * sd / (3.0 * n).sqrt(), "ADE {ade} vs {expected}");
        assert!((fde - expected).abs() < 5.0 * sd / n.sqrt(), "FDE {fde} vs {expected}");
        assert_eq!(got, scored(&mut model, &clips, DEFAULT_QUERIES), "a rerun scores the same");
    }

    #[test]
    fn the_query_subset_is_seeded_and_the_paper_size() {
        let clip = synthetic_clip(3, "safe-open", 300);
        let s = query_subset(&clip, 128);
        assert_eq!(s.len(), 128);
        assert!(s.windows(2).all(|w| w[0] < w[1]) && s.iter().all(|&i| i < 300));
        assert_eq!(s, query_subset(&clip, 128));
        assert_ne!(s, query_subset(&synthetic_clip(4, "safe-open", 300), 128));
        assert_eq!(query_subset(&synthetic_clip(3, "safe-open", 50), 128), (0..50).collect::<Vec<_>>());
    }

    /// Records what it is handed; returns `samples` (null first, then the oracle's when it may
    /// read the truth), or a flow of the wrong shape.
    struct Probe {
        privileged: bool,
        broken: bool,
        seen: Vec<(bool, usize)>,
    }

    impl FlowPredictor for Probe {
        fn info(&self) -> crate::flow::ModelInfo {
            crate::flow::ModelInfo { needs_privileged: self.privileged, ..crate::flow::ModelInfo::named("probe") }
        }
        fn predict(&mut self, input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError> {
            self.seen.push((input.privileged.is_some(), input.scene.len()));
            let mut out = NullModel.predict(input)?;
            if self.broken {
                out[0].tracks.pop();
            } else if self.privileged {
                out.extend(Oracle::new().predict(input)?);
            }
            Ok(out)
        }
    }

    #[test]
    fn only_a_reference_model_reads_the_truth_and_never_the_embodiment() {
        let clip = synthetic_clip(5, "safe-open", 40);
        let mut plugin = Probe { privileged: false, broken: false, seen: vec![] };
        score_clip(&mut plugin, &clip, &opts(128));
        // 40 candidates + 6 extra points, 3 of them the embodiment's.
        assert_eq!(plugin.seen, vec![(false, 43)]);
        let mut reference = Probe { privileged: true, broken: false, seen: vec![] };
        let s = score_clip(&mut reference, &clip, &opts(128));
        assert_eq!(reference.seen, vec![(true, 43)]);
        // Two samples, null then the oracle: `longest` selects the oracle; minADE@1 is null's.
        let a = s.accuracy.unwrap();
        assert_eq!((s.samples, s.k), (2, 2));
        assert!(a.ade_cm < 1e-4 && a.min_ade_cm < 1e-4, "{a:?}");
        let k1 = score_clip(&mut reference, &clip, &ScoreOptions { samples: Some(1), ..opts(128) });
        assert_eq!(k1.k, 1);
        assert!(k1.accuracy.unwrap().min_ade_cm > 0.5 && k1.accuracy.unwrap().ade_cm < 1e-4);
    }

    /// A model that wants the camera and the query pixels: checks what the clip hands it and
    /// answers with its query pixels held still, as a 2D-track model would.
    struct StillPixels {
        seen: Option<(usize, usize, Isometry3<f64>)>,
    }

    impl FlowPredictor for StillPixels {
        fn info(&self) -> crate::flow::ModelInfo {
            let wants = crate::flow::Wants { camera: true, rgbd: false, pixels: true };
            crate::flow::ModelInfo { wants, ..crate::flow::ModelInfo::named("still pixels") }
        }
        fn predict(&mut self, input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError> {
            let camera = input.camera.expect("the clip's camera");
            self.seen = Some((camera.intrinsics.width, camera.intrinsics.height, camera.pose));
            let pixels = camera.pixels(input.query);
            let t1 = input.horizon + 1;
            let data: Vec<f64> = pixels.iter().flat_map(|p| std::iter::repeat_n(*p, t1).flatten()).collect();
            crate::flow::answer::answer_flows(&[pixels.len(), t1, 2], &data, input)
        }
    }

    /// Regression: `score` handed no camera to a model that declares `wants`, though the shards
    /// carry `camera_K` and `camera_pose`; every clip was a model error.
    #[test]
    fn a_model_that_wants_the_camera_gets_the_clips_and_its_pixels_are_lifted() {
        let clip = synthetic_clip(7, "safe-open", 60);
        let mut model = StillPixels { seen: None };
        let s = score_clip(&mut model, &clip, &opts(128));
        let (w, h, pose) = model.seen.unwrap();
        assert_eq!((w, h), (640, 360), "the image size of K's principal point");
        assert_eq!(pose, privileged(&clip, &[]).camera_pose);
        // Still pixels lift to still points: null's score.
        let still = score_clip(&mut NullModel, &clip, &opts(128));
        let (a, b) = (s.accuracy.expect("scored, not a model error"), still.accuracy.unwrap());
        assert!((a.ade_cm - b.ade_cm).abs() < 1e-9 && (a.fde_cm - b.fde_cm).abs() < 1e-9, "{a:?} {b:?}");
    }

    #[test]
    fn an_invalid_flow_is_a_model_error_and_scoring_goes_on() {
        let clip = synthetic_clip(6, "safe-open", 40);
        let mut broken = Probe { privileged: false, broken: true, seen: vec![] };
        let s = score_clip(&mut broken, &clip, &opts(128));
        assert!(s.accuracy.is_none());
        assert!(s.model_error.as_deref().unwrap().contains("39 tracks for 40 query points"), "{s:?}");
        let report = crate::dataset::score_report::summarize(
            crate::dataset::score_report::tests::source(),
            vec![s, score_clip(&mut NullModel, &clip, &opts(128))],
        );
        assert_eq!((report.overall.clips, report.overall.model_errors), (2, 1));
        assert!(report.overall.ade_cm.unwrap().mean > 0.5);
    }
}
