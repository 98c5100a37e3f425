//! A fold must land: the harness lets the cloth go only once the grasped edge lies over the far
//! edge, and success is judged after that, with the edge laid down within 2 cm in height.
//!
//! Regression (issue #12): the fold was judged horizontally only and the cloth was never let go,
//! so holding the grasped edge 10 cm above the far edge counted as folded.

use flowbench::config::{load_config, Config};
use flowbench::flow::{Flow, FlowError, FlowInput, FlowPredictor, ModelInfo, Oracle};
use nalgebra::Vector3;

use crate::util::{episode_in, root};

/// How high above the oracle's fold arc the hovering model keeps the grasped edge.
const HOVER_M: f64 = 0.10;

/// The oracle's fold, carried `HOVER_M` higher: the edge ends up over the far edge, in the air.
struct Hover {
    oracle: Oracle,
}

impl FlowPredictor for Hover {
    fn info(&self) -> ModelInfo {
        ModelInfo { needs_privileged: true, ..ModelInfo::named("hover") }
    }

    fn predict(&mut self, input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError> {
        let camera = input.privileged.expect("a privileged model gets the camera pose").camera_pose;
        let up = camera.inverse_transform_vector(&(Vector3::z() * HOVER_M));
        let mut flow = self.oracle.predict(input)?.remove(0);
        // Each step ends HOVER_M above where the oracle's ends: the oracle pulls a raised edge
        // back onto its arc, and the offset lifts it again.
        let n = input.horizon as f64;
        for track in &mut flow.tracks {
            for (k, p) in track.iter_mut().enumerate() {
                *p += up * (k as f64 / n);
            }
        }
        Ok(vec![flow])
    }
}

/// The project's config, with the `--set`s of `FLOWBENCH_FOLD_SET` (space-separated, e.g.
/// `sim.cloth.timestep_s=0.005`): the rule checked under another cloth step before it is
/// considered (docs/perf.md, "The cloth's physics step"); unset, the step every run has.
fn fold_config() -> Config {
    let sets: Vec<String> =
        std::env::var("FLOWBENCH_FOLD_SET").map(|s| s.split_whitespace().map(String::from).collect()).unwrap_or_default();
    load_config(&root().join("flowbench.yaml"), None, &sets).unwrap_or_else(|e| panic!("FLOWBENCH_FOLD_SET: {e}")).0
}

#[test]
fn an_edge_held_over_the_far_edge_is_no_fold() {
    let hover = episode_in(&fold_config(), "clothes-fold", 0, &mut Hover { oracle: Oracle::new() });
    let gap = hover.measure.expect("a measure");
    // The edge did get over the far edge: the horizontal rule alone would have called it folded.
    assert!(gap < 0.05, "the hovering edge never reached the far edge (gap {gap:.3} m)");
    assert!(!hover.success, "an edge held {HOVER_M} m up over the far edge counted as a fold");
    // The other side, that the oracle's fold lands and that `null` folds nothing, is the cloth's
    // case of `oracle.rs` and `honesty.rs` (a cloth episode costs about 20 s: not run twice).
}
