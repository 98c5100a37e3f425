//! One scan of the scene as a model sees it: render, add depth noise, back-project, leave the
//! robot out (through the robot mask and its errors), keep the workspace, voxelise and cap with
//! FPS, in the camera's optical frame. The episode's observe step and the dataset export both scan
//! through here, so training data and evaluation see the same camera and the same knobs.

use nalgebra::{Isometry3, Point3};

use super::cloud::{backproject_where, BackprojectOptions};
use super::config::ObserveConfig;
use super::depth_noise::add_depth_noise;
use super::downsample::{farthest_point_sample, voxel_downsample};
use super::robot_mask::{removal_mask, robot_pixels};
use super::{Cloud, Intrinsics, ObserveError};
use crate::sim::{Frame, Render, SimError};
use crate::spec::seed::SeedRng;

#[derive(Debug, thiserror::Error)]
pub enum ScanError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Observe(#[from] ObserveError),
}

/// How one scan is taken.
pub struct ScanOptions<'a> {
    pub observe: &'a ObserveConfig,
    pub fovy_deg: f64,
    /// The camera's optical frame in the robot base frame.
    pub camera: &'a Isometry3<f64>,
    pub rgb: bool,
    /// Leave the robot's pixels out (`observe.remove_robot`; the export keeps a robot embodiment).
    pub remove_robot: bool,
    /// The frame's image goes on past the cloud (to a model that wants it), so all of it must be
    /// coloured; the export keeps only the cloud.
    pub whole_image: bool,
}

/// Whether a camera-frame point lies inside the workspace box (robot base frame, `[[x0, x1],
/// [y0, y1], [z0, z1]]`): the floor and the room beyond the table are not part of the scene the
/// model reasons about.
fn in_workspace(p: &Point3<f64>, camera: &Isometry3<f64>, ws: &[[f64; 2]; 3]) -> bool {
    let p = camera * p;
    (0..3).all(|a| p[a] >= ws[a][0] && p[a] <= ws[a][1])
}

/// Whether no colour of the robot's pixels can reach the scan's output: the image goes no further
/// than the cloud, and the cloud leaves out every robot pixel (the robot removed by a mask that
/// may grow but never shrinks: no erosion, no missed blobs). Then the colour pass may leave the
/// robot out (`Render::render_without_robot_colour`), and the cloud is the same to the bit.
fn robot_colour_unused(opts: &ScanOptions<'_>) -> bool {
    let mask = &opts.observe.robot_mask;
    !opts.whole_image && opts.remove_robot && mask.erode_px == 0 && mask.missed_blobs == 0
}

/// One scan: the cloud, the intrinsics of the rendered frame, which pixels the robot mask
/// removed (when it removed any), for saying why no query point was found, and the frame itself
/// (its depth noise added), for a model that wants the image.
pub struct Scan {
    pub cloud: Cloud,
    pub intrinsics: Intrinsics,
    pub removed: Option<Vec<bool>>,
    pub frame: Frame,
}

/// Scans the scene.
///
/// The perception knobs (`observe.depth_noise_m`, `observe.robot_mask`) each draw from their own
/// stream, forked from `rng` before anything draws, so turning one on leaves the other's draws
/// (and FPS's, which uses `rng` itself) as they were; at their defaults they draw nothing.
pub fn scan(engine: &mut dyn Render, opts: &ScanOptions<'_>, rng: &mut SeedRng) -> Result<Scan, ScanError> {
    let cfg = opts.observe;
    let (mut noise_rng, mut mask_rng) = (rng.fork("depth-noise"), rng.fork("robot-mask"));
    let mut frame = if opts.rgb && robot_colour_unused(opts) { engine.render_without_robot_colour()? } else { engine.render(opts.rgb)? };
    add_depth_noise(&mut frame.depth, cfg.depth_noise_m, &mut noise_rng);
    let k = Intrinsics::from_fovy(frame.width, frame.height, opts.fovy_deg);
    let bp = BackprojectOptions { min_depth: cfg.min_depth_m, max_depth: cfg.max_depth_m, stride: 1 };
    let removed = opts.remove_robot.then(|| {
        let robot = robot_pixels(&frame.labels, &engine.robot_labels());
        removal_mask(&robot, frame.width, frame.height, &cfg.robot_mask, &mut mask_rng)
    });
    let in_view = |p: &Point3<f64>| in_workspace(p, opts.camera, &cfg.workspace_m);
    let raw = backproject_where(&frame.depth, &frame.labels, frame.rgb.as_deref(), removed.as_deref(), &k, &bp, in_view)?;
    let cloud = farthest_point_sample(&voxel_downsample(&raw, cfg.voxel_m), cfg.max_points, rng);
    Ok(Scan { cloud, intrinsics: k, removed, frame })
}
