//! putdown cannot be won by dropping: the harness releases only within 1.5 cm of the table, and
//! only an object the hand still holds.

use std::cell::Cell;
use std::rc::Rc;

use flowbench::episode::recorder::Recorder;
use flowbench::episode::release::RELEASE_HEIGHT_M;
use flowbench::episode::{run_episode_recorded, EpisodeSpec};
use flowbench::flow::{Flow, FlowError, FlowInput, FlowPredictor, ModelInfo};
use flowbench::judge::failure::FailureLabel;
use flowbench::results::record::EpisodeRecord;
use flowbench::scene::{build_trial, Fingers, Part};
use flowbench::sim::measure::bottom_z;
use flowbench::sim::Stage;
use nalgebra::{Point3, Vector3};

use crate::util::{config, episode, episode_with, kinematics, tasks};

/// Lowers everything 2 cm per flow step for one policy step, then predicts no motion: the mug
/// ends several centimetres above the table, where a release would be a drop.
struct LowerOnce {
    calls: u32,
    down_cam: Vector3<f64>,
}

impl FlowPredictor for LowerOnce {
    fn info(&self) -> ModelInfo {
        ModelInfo::named("lower-once")
    }

    fn predict(&mut self, input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError> {
        self.calls += 1;
        let step = if self.calls == 1 { self.down_cam * 0.02 } else { Vector3::zeros() };
        let tracks = input.query.iter().map(|q| (0..=input.horizon).map(|k| q + step * k as f64).collect()).collect();
        Ok(vec![Flow { tracks }])
    }
}

#[test]
fn a_release_above_the_table_is_refused_and_null_fails_putdown() {
    let cfg = config();
    let cam = flowbench::scene::layout::optical_pose(&cfg.camera);
    let down_cam = cam.inverse_transform_vector(&-Vector3::z());
    for id in ["mug-putdown", "toycar-putdown"] {
        let r = episode_with(id, 0, &mut LowerOnce { calls: 0, down_cam });
        assert!(!r.success, "{id}: won by lowering part way (measure {:?})", r.measure);
        let height = r.measure.expect("a measure");
        assert!(height > 0.015, "{id}: the object should still hang above the release height, at {height} m");
        let n = episode(id, 0, "null");
        assert!(!n.success, "{id}: null succeeded");
    }
}

/// The held object's bottom above the table, as it was before the last physics step.
type Height = Rc<Cell<f64>>;

/// Lowers the held object straight down in the first policy step (three equal flow steps) so
/// that its bottom ends `to_m` above the table, then predicts no motion.
struct LowerTo {
    to_m: f64,
    bottom: Height,
    down_cam: Vector3<f64>,
    calls: u32,
}

impl FlowPredictor for LowerTo {
    fn info(&self) -> ModelInfo {
        ModelInfo::named("lower-to")
    }

    fn predict(&mut self, input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError> {
        self.calls += 1;
        let drop = if self.calls == 1 { (self.bottom.get() - self.to_m) / input.horizon as f64 } else { 0.0 };
        let step = self.down_cam * drop;
        let tracks = input.query.iter().map(|q| (0..=input.horizon).map(|k| q + step * k as f64).collect()).collect();
        Ok(vec![Flow { tracks }])
    }
}

/// A fault on cue, as the episode's recorder: the hand opens as soon as the held object's bottom
/// comes down to `open_at_m` above the table (checked before every physics step, so the physics
/// runs one step at a time), the way a grip that fails lets an object go. It also keeps the
/// object's height for the model.
struct OpenHandAt {
    body: String,
    bbox: [Point3<f64>; 2],
    open_at_m: Option<f64>,
    bottom: Height,
}

impl Recorder for OpenHandAt {
    fn before_physics(&mut self, engine: &mut dyn Stage, _left: usize) -> usize {
        let height = bottom_z(&engine.body_pose(&self.body).expect("the held object's pose"), &self.bbox);
        self.bottom.set(height);
        if self.open_at_m.is_some_and(|at| height <= at) {
            engine.set_fingers(None, Fingers::Open).expect("opening the hand");
            self.open_at_m = None;
        }
        1
    }
}

/// Lowers the held object to `to_m` above the table, the hand opening on its own at `open_at_m`.
fn lowered(id: &str, to_m: f64, open_at_m: Option<f64>) -> EpisodeRecord {
    let cfg = config();
    let cam = flowbench::scene::layout::optical_pose(&cfg.camera);
    let bottom: Height = Rc::new(Cell::new(f64::NAN));
    let mut model = LowerTo { to_m, bottom: bottom.clone(), down_cam: cam.inverse_transform_vector(&-Vector3::z()), calls: 0 };
    let tasks = tasks();
    let spec = EpisodeSpec::of(&cfg, tasks, id, 0).unwrap();
    let trial = build_trial(spec.task, spec.object, spec.scene, &cfg.camera, spec.seed);
    let Part::Free { body, bbox, .. } = &trial.part else { panic!("{id}: putdown moves a free body") };
    let mut fault = OpenHandAt { body: body.clone(), bbox: *bbox, open_at_m, bottom };
    run_episode_recorded(&spec, kinematics(), &mut model, &mut fault).record
}

// Regression (issue #12): the hold was not checked at the release, so an object that left the
// hand in mid-air and landed upright counted as put down.
#[test]
fn a_putdown_object_dropped_from_3_cm_fails_and_one_set_down_succeeds() {
    for id in ["mug-putdown", "toycar-putdown"] {
        // Lowered to 1 cm, below the release height, still in the hand: the harness lets go.
        let set_down = lowered(id, 0.01, None);
        assert!(set_down.success, "{id}: a careful putdown failed: {:?} {:?}", set_down.failure, set_down.message);
        // Lowered towards 2.5 cm, but the hand opens at 3 cm: the object falls onto the table
        // (below the release height, within 5 cm of the hand) and was dropped all the same.
        let dropped = lowered(id, 0.025, Some(0.03));
        assert_eq!(dropped.failure, Some(FailureLabel::ObjectDropped), "{id}: {:?} (measure {:?})", dropped.message, dropped.measure);
        let height = dropped.measure.expect("a measure");
        assert!(height < RELEASE_HEIGHT_M, "{id}: the object should have landed on the table, at {height} m");
    }
}
