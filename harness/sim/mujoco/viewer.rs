//! The MuJoCo backend's viewer camera, for rollout videos (`Render::render_view`): the
//! observation's scene and context seen from a free camera, the robot's collision meshes hidden.

use numpy::{PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;

use super::gl::gl_context;
use super::render::{flip_rows, with_hidden};
use super::{py_err, MujocoEngine, SimError};
use crate::sim::LookAtCamera;

impl MujocoEngine {
    /// A rollout video's frame: the observation's scene and context, seen from a free camera
    /// placed at the viewer's pose. The free camera takes its field of view from the model's
    /// `vis.global.fovy`, which is set for this pass and put back (only free cameras read it).
    pub(super) fn render_viewer(&mut self, viewer: &LookAtCamera) -> Result<Vec<u8>, SimError> {
        let (w, h) = (viewer.width, viewer.height);
        let (offw, offh) = (self.width.max(640), self.height.max(480));
        if w > offw || h > offh {
            return Err(SimError::FrameTooLarge { width: w, height: h, buffer_width: offw, buffer_height: offh });
        }
        Python::attach(|py| -> PyResult<Vec<u8>> {
            self.ensure_view(py)?;
            let mj = self.mj.bind(py);
            if self.viewer.as_ref().is_none_or(|v| v.size != (w, h)) {
                let np = py.import("numpy")?;
                let groups = self.m.bind(py).getattr("geom_group")?.cast_into::<PyArrayDyn<i32>>()?;
                let groups = groups.readonly();
                let groups = groups.as_slice()?;
                let robot_collision =
                    (0..groups.len()).filter(|&g| groups[g] == 0 && self.robot_labels.contains(&self.geom_body[g])).collect();
                self.viewer = Some(ViewerState {
                    robot_collision,
                    size: (w, h),
                    cam: mj.getattr("MjvCamera")?.call0()?.unbind(),
                    rect: mj.getattr("MjrRect")?.call1((0, 0, w, h))?.unbind(),
                    rgb: np.call_method1("zeros", ((h, w, 3), "uint8"))?.unbind(),
                });
            }
            let (v, s) = (self.view.as_ref().expect("made above"), self.viewer.as_ref().expect("made above"));
            let (m, d) = (self.m.bind(py), self.d.bind(py));
            let cam = s.cam.bind(py);
            // MuJoCo's free camera looks along (cos e cos a, cos e sin a, sin e) from
            // lookat − distance · forward, with z up: the same camera as `LookAtCamera` describes.
            let f = viewer.look_at - viewer.position;
            cam.setattr("type", mj.getattr("mjtCamera")?.getattr("mjCAMERA_FREE")?.getattr("value")?)?;
            cam.setattr("lookat", numpy::PyArray1::from_slice(py, &[viewer.look_at.x, viewer.look_at.y, viewer.look_at.z]))?;
            cam.setattr("distance", f.norm())?;
            cam.setattr("azimuth", f.y.atan2(f.x).to_degrees())?;
            cam.setattr("elevation", (f.z / f.norm()).asin().to_degrees())?;
            let global = m.getattr("vis")?.getattr("global_")?;
            let fovy = global.getattr("fovy")?;
            gl_context(py, self.width, self.height)?.call_method0("make_current")?;
            global.setattr("fovy", viewer.fovy_deg)?;
            let (scn, con) = (v.scn.bind(py), v.con.bind(py));
            let cat_all = mj.getattr("mjtCatBit")?.getattr("mjCAT_ALL")?.getattr("value")?;
            // robosuite's robot collision meshes are green and in group 0 with the scene's own
            // geoms: this pass hides them.
            let drawn = with_hidden(m, &s.robot_collision, || {
                mj.getattr("mjv_updateScene")?
                    .call1((m, d, v.opt.bind(py), py.None(), cam, cat_all, scn))
                    .and_then(|_| mj.getattr("mjr_render")?.call1((s.rect.bind(py), scn, con)))
                    .and_then(|_| mj.getattr("mjr_readPixels")?.call1((s.rgb.bind(py), py.None(), s.rect.bind(py), con)))
            });
            global.setattr("fovy", fovy)?;
            drawn?;
            let raw = s.rgb.bind(py).cast::<PyArrayDyn<u8>>()?.readonly();
            Ok(flip_rows(raw.as_slice()?, w, 3))
        })
        .map_err(py_err)
    }
}

/// The viewer camera's state (see `MujocoEngine::render_viewer`), for one image size.
pub(super) struct ViewerState {
    /// The robot's collision geoms, hidden from the viewer.
    robot_collision: Vec<usize>,
    size: (usize, usize),
    cam: Py<PyAny>,
    rect: Py<PyAny>,
    rgb: Py<PyAny>,
}
