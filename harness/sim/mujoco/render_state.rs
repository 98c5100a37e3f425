//! A MuJoCo model's rendering state: its scene, options, camera and read-back buffers on the
//! thread's GL context, made on the first render, with room for every geom the model has.

use numpy::{PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;

use super::cull::Frustum;
use super::gl::{gl_context, render_context};
use super::model::id_of;
use super::MujocoEngine;

impl MujocoEngine {
    /// This model's rendering state on the thread's GL context: its MjrContext (the meshes on
    /// the GPU, shared with earlier models of the same assets), a scene, the camera and the
    /// read-back buffers, made on the first render.
    pub(super) fn ensure_view(&mut self, py: Python<'_>) -> PyResult<()> {
        if self.view.is_some() {
            return Ok(());
        }
        let mj = self.mj.bind(py);
        let m = self.m.bind(py);
        gl_context(py, self.width, self.height)?.call_method0("make_current")?;
        let con = render_context(py, mj, m)?;
        let kwargs = pyo3::types::PyDict::new(py);
        kwargs.set_item("model", m)?;
        kwargs.set_item("maxgeom", scene_capacity(m)?)?;
        let scn = mj.getattr("MjvScene")?.call((), Some(&kwargs))?;
        // Shadows, reflections and the skybox cost ~6× on the CPU and add nothing to depth.
        let flags = scn.getattr("flags")?;
        let rnd = mj.getattr("mjtRndFlag")?;
        for f in ["mjRND_SHADOW", "mjRND_REFLECTION", "mjRND_SKYBOX"] {
            flags.set_item(rnd.getattr(f)?, false)?;
        }
        let np = py.import("numpy")?;
        // No sites (robosuite's grip-site cylinder is 10 m long).
        let opt = mj.getattr("MjvOption")?.call0()?;
        opt.setattr("sitegroup", np.call_method1("zeros", (6, "uint8"))?)?;
        let cam = mj.getattr("MjvCamera")?.call0()?;
        cam.setattr("type", mj.getattr("mjtCamera")?.getattr("mjCAMERA_FIXED")?.getattr("value")?)?;
        cam.setattr("fixedcamid", id_of(m, "camera", &self.camera)?)?;
        let rect = mj.getattr("MjrRect")?.call1((0, 0, self.width, self.height))?;
        let rgb = np.call_method1("zeros", ((self.height, self.width, 3), "uint8"))?;
        let depth = np.call_method1("zeros", ((self.height, self.width), "float32"))?;
        let frustum = Frustum::of(m, &self.camera, self.width, self.height)?;
        let robot_geoms = (0..self.geom_body.len()).filter(|&g| self.robot_labels.contains(&self.geom_body[g])).collect();
        self.view = Some(RenderState {
            con: con.unbind(),
            scn: scn.unbind(),
            opt: opt.unbind(),
            cam: cam.unbind(),
            rect: rect.unbind(),
            rgb: rgb.unbind(),
            depth: depth.unbind(),
            frustum,
            robot_geoms,
            opaque: opaque(m)?,
        });
        Ok(())
    }
}

impl RenderState {
    /// The handles a bare render loop needs, in the order `envs/mujoco_bare_engine.py` takes them.
    pub(super) fn handles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
        let all = [&self.con, &self.scn, &self.opt, &self.cam, &self.rect, &self.rgb, &self.depth];
        pyo3::types::PyTuple::new(py, all.map(|h| h.bind(py)))
    }
}

/// Whether every geom, material and flex of the model is drawn opaque (alpha 1).
fn opaque(m: &Bound<'_, PyAny>) -> PyResult<bool> {
    for field in ["geom_rgba", "mat_rgba", "flex_rgba"] {
        let rgba = m.getattr(field)?.cast_into::<PyArrayDyn<f32>>()?;
        if rgba.readonly().as_slice()?.chunks_exact(4).any(|c| c[3] < 1.0) {
            return Ok(false);
        }
    }
    Ok(true)
}

/// Room in the observation's scene for every geom, flex, skin and tendon of the model, with some to
/// spare. MuJoCo's scene drops what does not fit (a warning, not an error), so
/// `check_scene_room` refuses a full scene. Making the scene costs about 3.5 µs per slot in the
/// bindings: the 10 000 of a default-sized scene were 35 ms of every episode.
fn scene_capacity(m: &Bound<'_, PyAny>) -> PyResult<usize> {
    let count = |field: &str| -> PyResult<usize> { m.getattr(field)?.extract() };
    Ok(count("ngeom")? + count("nflex")? + count("nskin")? + count("ntendon")? + count("nwrap")? + 64)
}

/// A scene with every slot taken may have lost geoms: an error rather than a wrong image.
pub(super) fn check_scene_room(scn: &Bound<'_, PyAny>) -> PyResult<()> {
    let (used, room): (usize, usize) = (scn.getattr("ngeom")?.extract()?, scn.getattr("maxgeom")?.extract()?);
    if used >= room {
        return Err(pyo3::exceptions::PyRuntimeError::new_err(format!(
            "the observation's scene is full ({used} of {room} geoms): some geoms would not be drawn"
        )));
    }
    Ok(())
}

/// A model's rendering state (see `MujocoEngine::ensure_view`).
pub(super) struct RenderState {
    pub(super) con: Py<PyAny>,
    pub(super) scn: Py<PyAny>,
    pub(super) opt: Py<PyAny>,
    pub(super) cam: Py<PyAny>,
    pub(super) rect: Py<PyAny>,
    pub(super) rgb: Py<PyAny>,
    pub(super) depth: Py<PyAny>,
    /// The camera's view, for leaving out the meshes it cannot see.
    pub(super) frustum: Frustum,
    /// The robot's geoms, which a colour pass without the robot leaves out.
    pub(super) robot_geoms: Vec<usize>,
    /// No geom, material or flex of the model is translucent.
    pub(super) opaque: bool,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// drawn without some of them.
    #[test]
    fn a_full_scene_is_an_error_and_a_sized_one_is_not() {
        crate::sim::python::init().unwrap();
        Python::attach(|py| -> PyResult<()> {
            let mj = py.import("mujoco")?;
            let xml = "<mujoco><worldbody><geom type='plane' size='1 1 .1'/>\
                       <body><freejoint/><geom size='.1'/><geom type='box' size='.1 .1 .1' pos='.3 0 0'/></body>\
                       </worldbody></mujoco>";
            let m = mj.getattr("MjModel")?.call_method1("from_xml_string", (xml,))?;
            let d = mj.getattr("MjData")?.call1((&m,))?;
            let update = |maxgeom: usize| -> PyResult<Bound<'_, PyAny>> {
                let kwargs = pyo3::types::PyDict::new(py);
                kwargs.set_item("model", &m)?;
                kwargs.set_item("maxgeom", maxgeom)?;
                let scn = mj.getattr("MjvScene")?.call((), Some(&kwargs))?;
                let (opt, cam) = (mj.getattr("MjvOption")?.call0()?, mj.getattr("MjvCamera")?.call0()?);
                let cat_all = mj.getattr("mjtCatBit")?.getattr("mjCAT_ALL")?.getattr("value")?;
                mj.getattr("mjv_updateScene")?.call1((&m, &d, opt, py.None(), cam, cat_all, &scn))?;
                Ok(scn)
            };
            let sized = update(scene_capacity(&m)?)?;
            assert_eq!(sized.getattr("ngeom")?.extract::<usize>()?, 3);
            assert!(check_scene_room(&sized).is_ok());
            // Exactly full, which cannot be told from overflowing (and does not make MuJoCo write
            // its warning to MUJOCO_LOG.TXT, as an overflow would).
            let err = check_scene_room(&update(3)?).unwrap_err();
            assert!(err.to_string().contains("scene is full (3 of 3 geoms)"), "{err}");
            Ok(())
        })
        .unwrap();
    }
}
