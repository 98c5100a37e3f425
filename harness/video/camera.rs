//! The viewer camera as a pinhole: its OpenCV optical frame (x right, y down, z forward) in the
//! world, its intrinsics, and the projection of world points and segments into its image.

use nalgebra::{Isometry3, Matrix3, Point2, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::sim::LookAtCamera;

/// Points nearer the camera plane than this (metres) are behind it for drawing purposes: a
/// segment is cut there rather than projected through the camera centre.
pub const NEAR_M: f64 = 0.01;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewerCamera {
    /// Optical frame → world.
    pub pose_optical: Isometry3<f64>,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: usize,
    pub height: usize,
}

impl ViewerCamera {
    /// The camera the engines render for `view`: square pixels, the vertical field of view over
    /// the image height, the principal point at the image centre (pixel i spans [i, i + 1)).
    /// `view` must not look straight up or down (the config's validation).
    pub fn new(view: &LookAtCamera) -> Self {
        let z = (view.look_at - view.position).normalize();
        let x = z.cross(&Vector3::z()).normalize();
        let y = z.cross(&x);
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z])));
        let f = 0.5 * view.height as f64 / (0.5 * view.fovy_deg.to_radians()).tan();
        Self {
            pose_optical: Isometry3::from_parts(Translation3::from(view.position.coords), rotation),
            fx: f,
            fy: f,
            cx: 0.5 * view.width as f64,
            cy: 0.5 * view.height as f64,
            width: view.width,
            height: view.height,
        }
    }

    fn in_optical(&self, p: &Point3<f64>) -> Point3<f64> {
        self.pose_optical.inverse_transform_point(p)
    }

    fn pixel(&self, c: &Point3<f64>) -> Point2<f64> {
        Point2::new(self.fx * c.x / c.z + self.cx, self.fy * c.y / c.z + self.cy)
    }

    /// A world point's pixel coordinates, or `None` behind (or at) the near plane. Points outside
    /// the image still project: the rasteriser clips them.
    pub fn project(&self, p: &Point3<f64>) -> Option<Point2<f64>> {
        let c = self.in_optical(p);
        (c.z >= NEAR_M).then(|| self.pixel(&c))
    }

    /// A world segment in pixels, cut at the near plane; `None` when it lies wholly behind it.
    pub fn project_segment(&self, a: &Point3<f64>, b: &Point3<f64>) -> Option<(Point2<f64>, Point2<f64>)> {
        let (mut ca, mut cb) = (self.in_optical(a), self.in_optical(b));
        match (ca.z >= NEAR_M, cb.z >= NEAR_M) {
            (false, false) => return None,
            (true, false) => cb = ca + (cb - ca) * ((ca.z - NEAR_M) / (ca.z - cb.z)),
            (false, true) => ca = cb + (ca - cb) * ((cb.z - NEAR_M) / (cb.z - ca.z)),
            (true, true) => {}
        }
        Some((self.pixel(&ca), self.pixel(&cb)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view() -> LookAtCamera {
        LookAtCamera { position: Point3::new(1.5, -1.0, 0.9), look_at: Point3::new(0.5, 0.0, 0.2), fovy_deg: 45.0, width: 160, height: 120 }
    }

    #[test]
    fn a_point_on_the_optical_axis_lands_at_the_principal_point() {
        let v = view();
        let cam = ViewerCamera::new(&v);
        for t in [0.3, 1.0, 4.0] {
            let p = v.position + (v.look_at - v.position) * t;
            let px = cam.project(&p).expect("in front");
            assert!((px.x - 80.0).abs() < 1e-9 && (px.y - 60.0).abs() < 1e-9, "{px:?}");
        }
    }

    #[test]
    fn up_is_up_and_right_is_right_in_the_image() {
        let v = view();
        let cam = ViewerCamera::new(&v);
        let above = cam.project(&(v.look_at + Vector3::new(0.0, 0.0, 0.1))).unwrap();
        assert!(above.y < 60.0 && (above.x - 80.0).abs() < 1e-6, "{above:?}");
        // Looking from (+x, −y) towards the origin, +x +y (the camera's right) ends on the right.
        let right = cam.project(&(v.look_at + Vector3::new(0.1, 0.1, 0.0))).unwrap();
        assert!(right.x > 80.0, "{right:?}");
    }

    #[test]
    fn the_focal_length_spans_the_vertical_field_of_view() {
        let v = view();
        let cam = ViewerCamera::new(&v);
        // A point at half the field of view above the axis lands on the top edge.
        let half = (0.5 * v.fovy_deg).to_radians();
        let p = cam.pose_optical * Point3::new(0.0, -half.tan(), 1.0);
        assert!(cam.project(&p).unwrap().y.abs() < 1e-9);
    }

    #[test]
    fn behind_camera_points_are_clipped() {
        let v = view();
        let cam = ViewerCamera::new(&v);
        let behind = v.position - (v.look_at - v.position);
        assert_eq!(cam.project(&behind), None);
        assert_eq!(cam.project(&v.position), None);
        assert_eq!(cam.project_segment(&behind, &(v.position - (v.look_at - v.position) * 0.5)), None);
        // A segment crossing the camera plane keeps its visible part, cut at the near plane:
        // from 1 m behind to 1 m ahead, 0.2 m to the side, it ends where the near plane cuts it.
        let side = cam.pose_optical * Point3::new(0.2, 0.0, 1.0);
        let back = cam.pose_optical * Point3::new(0.2, 0.0, -1.0);
        let (a, b) = cam.project_segment(&back, &side).expect("half visible");
        assert!((b.x - (80.0 + cam.fx * 0.2)).abs() < 1e-9);
        assert!((a.x - (80.0 + cam.fx * 0.2 / NEAR_M)).abs() < 1e-6, "{a:?}");
    }
}
