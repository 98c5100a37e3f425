//! The observe step: one observation as the model sees it. The scan (`observe::scan`: render,
//! depth noise, back-projection, robot removal, workspace crop, voxels, FPS), then the query
//! points around the TCP (`observe::query::select_query`; all in the camera's optical frame). A
//! step without query points holds the arm; too many in a row end the episode as
//! `no_query_points`.

use std::collections::HashSet;
use std::time::Instant;

use nalgebra::{Isometry3, Point3};

use crate::config::Config;
use crate::observe::query::{select_query, QuerySource};
use crate::observe::scan::{scan, ScanError, ScanOptions};
use crate::observe::shortfall::{diagnose, Shortfall};
use crate::observe::{Cloud, Intrinsics};
use crate::sim::{Engine, Frame};
use crate::spec::seed::SeedRng;

use super::ending::Ending;
use super::Episode;
use crate::judge::failure::FailureLabel;

pub struct Observation {
    pub cloud: Cloud,
    /// Indices into `cloud` (padded to the cap by resampling), empty when no point qualifies.
    pub query: Vec<usize>,
    pub tcp_cam: Point3<f64>,
    /// Why `query` is empty, when it is (only words for the `no_query_points` message).
    pub shortfall: Option<Shortfall>,
    /// The rendered frame and its intrinsics, for a model that wants the image or pixels.
    pub frame: Frame,
    pub intrinsics: Intrinsics,
}

/// Observes the scene (`observe::scan::scan`) and picks the query points around the TCP.
/// `object_labels` are the instructed object's segments, which query points are restricted to
/// under `observe.query.source: object`.
///
/// The `anchor_knn` query draws from its own stream, forked from `rng` before the scan draws, so
/// turning it on leaves the scan's draws as they were.
pub fn observe_scene(
    engine: &mut dyn Engine,
    cfg: &Config,
    camera: &Isometry3<f64>,
    object_labels: &HashSet<i32>,
    rgb: bool,
    rng: &mut SeedRng,
) -> Result<Observation, ScanError> {
    let mut anchor_rng = rng.fork("query-anchor");
    let opts = ScanOptions {
        observe: &cfg.observe,
        fovy_deg: cfg.camera.fovy_deg,
        camera,
        rgb,
        remove_robot: cfg.observe.remove_robot,
        whole_image: true,
    };
    let scanned = scan(engine, &opts, rng)?;
    let cloud = scanned.cloud;
    let tcp = engine.tcp_pose()?;
    let tcp_cam = camera.inverse_transform_point(&Point3::from(tcp.translation.vector));
    let on_object = |l: i32| match cfg.observe.query.source {
        QuerySource::Scene => true,
        QuerySource::Object => object_labels.contains(&l),
    };
    let q = select_query(&cloud, &tcp_cam, on_object, &cfg.observe.query, rng, &mut anchor_rng);
    let removed = scanned.removed.as_deref();
    let shortfall = q.is_empty().then(|| diagnose(&tcp_cam, &scanned.intrinsics, removed, &cloud, on_object, cfg.observe.query.radius_m));
    Ok(Observation { cloud, query: q.indices, tcp_cam, shortfall, frame: scanned.frame, intrinsics: scanned.intrinsics })
}

impl Episode<'_> {
    /// Observes the scene with the step's `observe` stream.
    pub(super) fn observe(&mut self, step_rng: &SeedRng) -> Result<Observation, Ending> {
        // The cloud's stage is the observation less its rendering (the engine's own stage).
        let (observing, rendered) = (Instant::now(), self.engine.busy().render_s);
        let rgb = self.model.info().needs_rgb;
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
