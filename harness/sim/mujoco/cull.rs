//! Which of the scene's meshes the observation camera cannot see. A render's time goes mostly on
//! meshes (the Panda's 330k vertices, transformed again in each of a frame's passes by the CPU's
//! GL) and a mesh outside the view draws no pixel, so the render leaves out every mesh whose
//! bounding sphere lies wholly outside the camera's view: the images are the same to the bit.
//! In an exported clip the arm is parked beside the view and about half its meshes are out of it.

use pyo3::prelude::*;

use super::model::{f64s, id_of, ints};

/// MuJoCo's `mjGEOM_MESH`.
const MESH: i64 = 7;
/// Room beyond the bounding sphere (m), and beyond the view's half-angles (as a factor on their
/// tangents), so that a mesh at the edge of the view is always drawn: far above any rounding in
/// the camera's projection.
const MARGIN_M: f64 = 0.01;
const ANGLE_SLACK: f64 = 1.05;

/// The camera's view volume, from its model: a fixed camera's vertical field of view, the image's
/// aspect for the horizontal one, and the near clipping plane.
#[derive(Debug, Clone)]
pub(super) struct Frustum {
    camera: usize,
    tan_half_v: f64,
    tan_half_h: f64,
    near: f64,
    /// The model's mesh geoms and the radius of each one's bounding sphere about its frame.
    meshes: Vec<(usize, f64)>,
}

impl Frustum {
    pub(super) fn of(m: &Bound<'_, PyAny>, camera: &str, width: usize, height: usize) -> PyResult<Self> {
        let camera = id_of(m, "camera", camera)?;
        let fovy = f64s(m, "cam_fovy")?[camera];
        let tan_half_v = (fovy.to_radians() / 2.0).tan();
        let extent: f64 = m.getattr("stat")?.getattr("extent")?.extract()?;
        let znear: f64 = m.getattr("vis")?.getattr("map")?.getattr("znear")?.extract()?;
        let types = ints(m, "geom_type")?;
        let rbound = f64s(m, "geom_rbound")?;
        let meshes = (0..types.len()).filter(|&g| types[g] == MESH).map(|g| (g, rbound[g])).collect();
        Ok(Frustum { camera, tan_half_v, tan_half_h: tan_half_v * width as f64 / height as f64, near: znear * extent, meshes })
    }

    /// The mesh geoms wholly outside the view at the data's current state.
    pub(super) fn unseen(&self, d: &Bound<'_, PyAny>) -> PyResult<Vec<usize>> {
        let (cam_pos, cam_mat) = (f64s(d, "cam_xpos")?, f64s(d, "cam_xmat")?);
        let c = self.camera;
        let pose = Pose { pos: cam_pos[3 * c..3 * c + 3].try_into().expect("3"), mat: cam_mat[9 * c..9 * c + 9].try_into().expect("9") };
        let xpos = f64s(d, "geom_xpos")?;
        Ok(self
            .meshes
            .iter()
            .filter(|&&(g, r)| self.outside(&pose, xpos[3 * g..3 * g + 3].try_into().expect("3"), r))
            .map(|&(g, _)| g)
            .collect())
    }

    /// Whether the sphere of radius `r` about `p` (world) lies wholly beyond one of the view's
    /// planes: behind the near plane, or beyond a side, with the margins above.
    fn outside(&self, cam: &Pose, p: [f64; 3], r: f64) -> bool {
        let [x, y, depth] = cam.to_camera(p);
        let r = r + MARGIN_M;
        let beyond = |across: f64, tan: f64| {
            let tan = tan * ANGLE_SLACK;
            (across.abs() - depth * tan) / (1.0 + tan * tan).sqrt() > r
        };
        depth + r < self.near || beyond(x, self.tan_half_h) || beyond(y, self.tan_half_v)
    }
}

/// A MuJoCo camera's pose: its position and its frame (`cam_xmat`, row-major, the camera looking
/// along its −z with y up).
struct Pose {
    pos: [f64; 3],
    mat: [f64; 9],
}

impl Pose {
    /// A world point as (right, up, depth along the view) from the camera.
    fn to_camera(&self, p: [f64; 3]) -> [f64; 3] {
        let v = [p[0] - self.pos[0], p[1] - self.pos[1], p[2] - self.pos[2]];
        let along = |k: usize| v[0] * self.mat[k] + v[1] * self.mat[3 + k] + v[2] * self.mat[6 + k];
        [along(0), along(1), -along(2)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera at the origin looking along world +x, with z up: its x (right) is world −y.
    fn looking_along_x() -> (Frustum, Pose) {
        let view = Frustum { camera: 0, tan_half_v: 0.5, tan_half_h: 1.0, near: 0.05, meshes: vec![] };
        let pose = Pose { pos: [0.0; 3], mat: [0.0, 0.0, -1.0, -1.0, 0.0, 0.0, 0.0, 1.0, 0.0] };
        (view, pose)
    }

    #[test]
    fn a_sphere_is_unseen_only_when_wholly_beyond_a_plane_of_the_view() {
        let (view, cam) = looking_along_x();
        assert_eq!(cam.to_camera([2.0, -1.0, 0.5]), [1.0, 0.5, 2.0]);
        // In front, and in view however small.
        assert!(!view.outside(&cam, [1.0, 0.0, 0.0], 0.0));
        // Behind the camera: out, unless it reaches in front of the near plane.
        assert!(view.outside(&cam, [-1.0, 0.0, 0.0], 0.5));
        assert!(!view.outside(&cam, [-1.0, 0.0, 0.0], 1.2));
        // Beside the view (the horizontal half-angle is 45°): out only past the plane by more
        // than the radius and the margin.
        let beside = [1.0, -3.0, 0.0];
        let gap = 2.0 / 2f64.sqrt();
        assert!(view.outside(&cam, beside, 0.5 * gap));
        assert!(!view.outside(&cam, beside, gap));
        // Above: the vertical half-angle is narrower (tan 0.5), so the same offset upwards is
        // farther out.
        assert!(view.outside(&cam, [1.0, 0.0, 3.0], gap));
        // On the edge of the view: always drawn.
        assert!(!view.outside(&cam, [1.0, -1.0, 0.0], 0.0));
    }
}
