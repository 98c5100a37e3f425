//! One observation as the model sees it: render, back-project, remove the robot, voxelise, cap
//! with FPS, and pick the query points around the TCP (all in the camera's optical frame).

use std::collections::HashSet;

use nalgebra::{Isometry3, Point3};

use crate::observe::cloud::{backproject, BackprojectOptions};
use crate::observe::downsample::{farthest_point_sample, voxel_downsample};
use crate::observe::query::select_query;
use crate::observe::{Cloud, Intrinsics, ObserveError};
use crate::sim::{Engine, SimError};
use crate::spec::config::Config;
use crate::spec::seed::SeedRng;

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
}

/// Observes the scene. `object_labels` are the segments query points may come from.
pub fn observe(
    engine: &mut dyn Engine,
    cfg: &Config,
    camera: &Isometry3<f64>,
    object_labels: &HashSet<i32>,
    rgb: bool,
    rng: &mut SeedRng,
) -> Result<Observation, ObservationError> {
    let frame = engine.render(rgb)?;
    let k = Intrinsics::from_fovy(frame.width, frame.height, cfg.camera.fovy_deg);
    let opts = BackprojectOptions {
        min_depth: cfg.observe.min_depth_m,
        max_depth: cfg.observe.max_depth_m,
        exclude_labels: if cfg.observe.remove_robot { engine.robot_labels() } else { Vec::new() },
        stride: 1,
    };
    let raw = backproject(&frame.depth, &frame.labels, frame.rgb.as_deref(), &k, &opts)?;
    let raw = crop_to_workspace(&raw, camera, &cfg.observe.workspace_m);
    let cloud = farthest_point_sample(&voxel_downsample(&raw, cfg.observe.voxel_m), cfg.observe.max_points, rng);
    let tcp = engine.tcp_pose()?;
    let tcp_cam = camera.inverse_transform_point(&Point3::from(tcp.translation.vector));
    let q = select_query(&cloud, &tcp_cam, |l| object_labels.contains(&l), &cfg.observe.query, rng);
    Ok(Observation { cloud, query: q.indices, tcp_cam })
}
