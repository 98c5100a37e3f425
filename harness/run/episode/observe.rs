//! The observe step: one observation as the model sees it. Render, add depth noise, back-project,
//! remove the robot (through the robot mask and its errors), crop to the workspace, voxelise, cap
//! with FPS, and pick the query points around the TCP (`observe::query::select_query`; all in the
//! camera's optical frame). A step without query points holds the arm; too many in a row end the
//! episode as `no_query_points`.

use std::collections::HashSet;
use std::time::Instant;

use nalgebra::{Isometry3, Point3};

use crate::config::Config;
use crate::observe::cloud::{backproject, BackprojectOptions};
use crate::observe::depth_noise::add_depth_noise;
use crate::observe::downsample::{farthest_point_sample, voxel_downsample};
use crate::observe::query::{select_query, QuerySource};
use crate::observe::robot_mask::{removal_mask, robot_pixels};
use crate::observe::shortfall::{diagnose, Shortfall};
use crate::observe::{Cloud, Intrinsics, ObserveError};
use crate::sim::{Engine, SimError};
use crate::spec::seed::SeedRng;

use super::ending::Ending;
use super::Episode;
use crate::judge::failure::FailureLabel;

#[derive(Debug, thiserror::Error)]
pub enum ObservationError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Observe(#[from] ObserveError),
}

/// Keeps the points inside the workspace box (robot base frame, `[[x0, x1], [y0, y1], [z0, z1]]`):
/// the floor and the room beyond the table are not part of the scene the model reasons about.
fn crop_to_workspace(cloud: &Cloud, camera: &Isometry3<f64>, ws: &[[f64; 2]; 3]) -> Cloud {
    let keep: Vec<usize> = (0..cloud.len())
        .filter(|&i| {
            let p = camera * cloud.points[i];
            (0..3).all(|a| p[a] >= ws[a][0] && p[a] <= ws[a][1])
        })
        .collect();
    cloud.select(&keep)
}

pub struct Observation {
    pub cloud: Cloud,
    /// Indices into `cloud` (padded to the cap by resampling), empty when no point qualifies.
    pub query: Vec<usize>,
    pub tcp_cam: Point3<f64>,
    /// Why `query` is empty, when it is (only words for the `no_query_points` message).
    pub shortfall: Option<Shortfall>,
}

/// Observes the scene. `object_labels` are the instructed object's segments, which query points
/// are restricted to under `observe.query.source: object`.
///
/// The perception knobs (`observe.depth_noise_m`, `observe.robot_mask`, the `anchor_knn` query)
/// each draw from their own stream, forked from `rng` before anything draws, so turning one on
/// leaves the others' draws (and FPS's and the padding's, which use `rng` itself) as they were;
/// at their defaults they draw nothing, and the observation is the one without them.
pub fn observe_scene(
    engine: &mut dyn Engine,
    cfg: &Config,
    camera: &Isometry3<f64>,
    object_labels: &HashSet<i32>,
    rgb: bool,
    rng: &mut SeedRng,
) -> Result<Observation, ObservationError> {
    let (mut noise_rng, mut mask_rng, mut anchor_rng) = (rng.fork("depth-noise"), rng.fork("robot-mask"), rng.fork("query-anchor"));
    let mut frame = engine.render(rgb)?;
    add_depth_noise(&mut frame.depth, cfg.observe.depth_noise_m, &mut noise_rng);
    let k = Intrinsics::from_fovy(frame.width, frame.height, cfg.camera.fovy_deg);
    let opts = BackprojectOptions { min_depth: cfg.observe.min_depth_m, max_depth: cfg.observe.max_depth_m, stride: 1 };
    let removed = cfg.observe.remove_robot.then(|| {
        let robot = robot_pixels(&frame.labels, &engine.robot_labels());
        removal_mask(&robot, frame.width, frame.height, &cfg.observe.robot_mask, &mut mask_rng)
    });
    let raw = backproject(&frame.depth, &frame.labels, frame.rgb.as_deref(), removed.as_deref(), &k, &opts)?;
    let raw = crop_to_workspace(&raw, camera, &cfg.observe.workspace_m);
    let cloud = farthest_point_sample(&voxel_downsample(&raw, cfg.observe.voxel_m), cfg.observe.max_points, rng);
    let tcp = engine.tcp_pose()?;
    let tcp_cam = camera.inverse_transform_point(&Point3::from(tcp.translation.vector));
    let on_object = |l: i32| match cfg.observe.query.source {
        QuerySource::Scene => true,
        QuerySource::Object => object_labels.contains(&l),
    };
    let q = select_query(&cloud, &tcp_cam, on_object, &cfg.observe.query, rng, &mut anchor_rng);
    let shortfall = q.is_empty().then(|| diagnose(&tcp_cam, &k, removed.as_deref(), &cloud, on_object, cfg.observe.query.radius_m));
    Ok(Observation { cloud, query: q.indices, tcp_cam, shortfall })
}

impl Episode<'_> {
    /// Observes the scene with the step's `observe` stream.
    pub(super) fn observe(&mut self, step_rng: &SeedRng) -> Result<Observation, Ending> {
        // The cloud's stage is the observation less its rendering (the engine's own stage).
        let (observing, rendered) = (Instant::now(), self.engine.busy().render_s);
        let rgb = self.model.needs_rgb();
        let obs = observe_scene(&mut self.engine, self.spec.cfg, &self.camera, &self.object_labels, rgb, &mut step_rng.fork("observe"))?;
        self.tally.stages.add("cloud", observing.elapsed().as_secs_f64() - (self.engine.busy().render_s - rendered));
        Ok(obs)
    }

    /// A step without query points: the arm holds for one control period, and after
    /// `observe.max_empty_queries` such steps in a row the episode ends, saying why the last
    /// step found none (`shortfall`).
    pub(super) fn hold_without_queries(&mut self, shortfall: Option<Shortfall>) -> Result<(), Ending> {
        self.empty_queries += 1;
        if self.empty_queries >= self.spec.cfg.observe.max_empty_queries {
            let why = shortfall.map(|s| format!(": {s}")).unwrap_or_default();
            let steps = crate::spec::words::count(self.empty_queries, "step");
            return Err(Ending::fail(FailureLabel::NoQueryPoints, format!("{steps} in a row without query points{why}")));
        }
        self.engine.recorder.step_planned(None);
        self.ctl.hold(&mut self.engine, 1.0 / self.spec.cfg.control.control_hz)?;
        Ok(())
    }
}
