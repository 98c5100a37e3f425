//! Observation: depth + segmentation → camera-frame XYZRGB cloud, robot removed, voxel/FPS
//! downsampling, and the query-point selection around the gripper; with the perception errors
//! of a real camera and segmenter as knobs (depth noise, robot-mask errors).

pub mod cloud;
pub mod config;
pub mod depth_noise;
pub mod downsample;
pub mod query;
pub mod robot_mask;
pub mod scan;
pub mod shortfall;

use nalgebra::{Point2, Point3};

/// Errors of the observation stage: inconsistent render buffers or an invalid option.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ObserveError {
    /// A render buffer does not have the size the intrinsics imply.
    #[error("{buffer} buffer has {actual} elements, expected {expected}")]
    BufferSize { buffer: &'static str, expected: usize, actual: usize },
    /// An option or config value is out of its valid range.
    #[error("invalid {field}: {reason}")]
    InvalidOption { field: &'static str, reason: String },
}

/// A labelled point cloud in the camera's OpenCV optical frame (x right, y down, z forward),
/// metres. `labels[i]` is the engine's segmentation id of the body point `i` was seen on, or -1.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Cloud {
    pub points: Vec<Point3<f64>>,
    pub colors: Vec<[f32; 3]>,
    pub labels: Vec<i32>,
}

impl Cloud {
    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The sub-cloud at `indices`, in that order.
    pub fn select(&self, indices: &[usize]) -> Cloud {
        Cloud {
            points: indices.iter().map(|&i| self.points[i]).collect(),
            colors: indices.iter().map(|&i| self.colors[i]).collect(),
            labels: indices.iter().map(|&i| self.labels[i]).collect(),
        }
    }
}

/// Pinhole intrinsics of a `width`×`height` image. Pixel (row r, column c) has its centre at
/// u = c + 0.5, v = r + 0.5; row 0 is the top of the image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    pub width: usize,
    pub height: usize,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Intrinsics {
    /// Intrinsics of an ideal camera with vertical field of view `fovy_deg`, principal point at
    /// the image centre and square pixels (how MuJoCo and SAPIEN cameras render).
    pub fn from_fovy(width: usize, height: usize, fovy_deg: f64) -> Self {
        let f = height as f64 / 2.0 / (fovy_deg.to_radians() / 2.0).tan();
        Self { width, height, fx: f, fy: f, cx: width as f64 / 2.0, cy: height as f64 / 2.0 }
    }

    /// The pixel (u, v) of a camera-frame point; pixel (row r, column c) has its centre at
    /// (c + 0.5, r + 0.5), as the cloud's back-projection has it.
    pub fn pixel(&self, p: &Point3<f64>) -> Point2<f64> {
        Point2::new(self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy)
    }

    /// The point on pixel `px`'s ray at depth `z`.
    pub fn on_ray(&self, px: &Point2<f64>, z: f64) -> Point3<f64> {
        Point3::new((px.x - self.cx) / self.fx * z, (px.y - self.cy) / self.fy * z, z)
    }
}
