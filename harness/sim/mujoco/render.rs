//! The MuJoCo backend's observation rendering: one GL context and one `MjrContext` per worker,
//! shared by every scene with the same render assets, depth plus labels from one segmentation
//! pass, and the meshes out of the camera's view left out of both passes (`cull.rs`).

use numpy::{PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyModule;

use super::cull::Frustum;
use super::model::id_of;
use super::{py_err, MujocoEngine, SimError};
use crate::sim::{Frame, View as Viewer};

/// A geom group that the observation's and the viewer's scene options hide (MjvOption shows
/// groups 0–2), where a pass puts the geoms it leaves out. Only the visualiser reads geom groups
/// after compiling.
const HIDDEN_GROUP: i32 = 3;

/// The colour a frame gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Colour {
    /// Depth and labels only.
    None,
    Full,
    /// Every pixel's but the robot's, which are black (`Render::render_without_robot_colour`).
    WithoutRobot,
}

impl MujocoEngine {
    pub(super) fn render_frame(&mut self, colour: Colour) -> Result<Frame, SimError> {
        self.render_passes(colour, true)
    }

    /// The frame's passes: the segmentation pass, which gives the depth too, then the colour
    /// pass if any, each with the meshes out of view left out unless `cull` is false (the
    /// reference the leaving out is tested against). The colour pass without the robot draws a
    /// scene of its own, with the robot's geoms left out as well; a model with any translucent
    /// geom draws the whole scene instead, since its colours could show the robot behind them.
    fn render_passes(&mut self, colour: Colour, cull: bool) -> Result<Frame, SimError> {
        let (w, h) = (self.width, self.height);
        Python::attach(|py| -> PyResult<Frame> {
            self.ensure_view(py)?;
            let this = &*self;
            let v = this.view.as_ref().expect("made above");
            gl_context(py, w, h)?.call_method0("make_current")?;
            let unseen = if cull { v.frustum.unseen(this.d.bind(py))? } else { Vec::new() };
            this.update_scene(py, v, &unseen)?;
            let (depth, labels) = this.segmentation_pass(py, v)?;
            let mut frame = Frame { width: w, height: h, depth, labels, rgb: None };
            if colour == Colour::WithoutRobot && v.opaque {
                let mut hidden = [unseen, v.robot_geoms.clone()].concat();
                hidden.sort_unstable();
                hidden.dedup();
                this.update_scene(py, v, &hidden)?;
            }
            if colour != Colour::None {
                frame.rgb = Some(this.colour_pass(py, v)?);
            }
            if colour == Colour::WithoutRobot {
                frame.blacken(&this.robot_labels);
            }
            Ok(frame)
        })
        .map_err(py_err)
    }

    /// Fills the view's scene from the data, with the geoms `hidden` left out.
    fn update_scene(&self, py: Python<'_>, v: &View, hidden: &[usize]) -> PyResult<()> {
        let mj = self.mj.bind(py);
        let (m, d, scn) = (self.m.bind(py), self.d.bind(py), v.scn.bind(py));
        let cat_all = mj.getattr("mjtCatBit")?.getattr("mjCAT_ALL")?.getattr("value")?;
        with_hidden(m, hidden, || mj.getattr("mjv_updateScene")?.call1((m, d, v.opt.bind(py), py.None(), v.cam.bind(py), cat_all, scn)))?;
        check_scene_room(scn)
    }

    /// One segmentation pass gives both images: its depth buffer is the depth (mujoco's
    /// Renderer draws its depth pass with these same flags), its colours the segment ids.
    fn segmentation_pass(&self, py: Python<'_>, v: &View) -> PyResult<(Vec<f32>, Vec<i32>)> {
        let w = self.width;
        let mj = self.mj.bind(py);
        let (con, scn, rect) = (v.con.bind(py), v.scn.bind(py), v.rect.bind(py));
        let rnd = mj.getattr("mjtRndFlag")?;
        let (segment, idcolor) = (rnd.getattr("mjRND_SEGMENT")?, rnd.getattr("mjRND_IDCOLOR")?);
        let flags = scn.getattr("flags")?;
        flags.set_item(&segment, true)?;
        flags.set_item(&idcolor, true)?;
        mj.getattr("mjr_render")?.call1((rect, scn, con))?;
        mj.getattr("mjr_readPixels")?.call1((v.rgb.bind(py), v.depth.bind(py), rect, con))?;
        flags.set_item(&segment, false)?;
        flags.set_item(&idcolor, false)?;
        let depth = {
            let raw = v.depth.bind(py).cast::<PyArrayDyn<f32>>()?.readonly();
            flip_rows(raw.as_slice()?, w, 1).into_iter().map(|z| self.depth_map.linear(z)).collect()
        };
        // Segment id s + 1 in a pixel's colour is the scene's geom s (0: nothing), as in
        // mujoco's Renderer; each becomes its body's label (or the flex's).
        let mjt = mj.getattr("mjtObj")?;
        let geom_t: i32 = mjt.getattr("mjOBJ_GEOM")?.extract()?;
        let flex_t: i32 = mjt.getattr("mjOBJ_FLEX")?.extract()?;
        let ngeom: usize = scn.getattr("ngeom")?.extract()?;
        let geoms = scn.getattr("geoms")?;
        let mut by_segid = vec![-1i32; ngeom + 1];
        for i in 0..ngeom {
            let g = geoms.get_item(i)?;
            let segid: i32 = g.getattr("segid")?.extract()?;
            if segid < 0 || segid as usize >= ngeom {
                continue;
            }
            let (id, t): (i32, i32) = (g.getattr("objid")?.extract()?, g.getattr("objtype")?.extract()?);
            by_segid[segid as usize + 1] = match (id, t) {
                (id, t) if t == geom_t && id >= 0 => self.geom_body[id as usize],
                (id, t) if t == flex_t && id >= 0 => (self.nbody + id as usize) as i32,
                _ => -1,
            };
        }
        let labels = {
            let raw = v.rgb.bind(py).cast::<PyArrayDyn<u8>>()?.readonly();
            flip_rows(raw.as_slice()?, w, 3)
                .chunks_exact(3)
                .map(|p| {
                    let s = usize::from(p[0]) + (usize::from(p[1]) << 8) + (usize::from(p[2]) << 16);
                    by_segid.get(s).copied().unwrap_or(-1)
                })
                .collect()
        };
        Ok((depth, labels))
    }

    /// The colour pass on the view's scene as last updated.
    fn colour_pass(&self, py: Python<'_>, v: &View) -> PyResult<Vec<u8>> {
        let mj = self.mj.bind(py);
        let (con, scn, rect) = (v.con.bind(py), v.scn.bind(py), v.rect.bind(py));
        mj.getattr("mjr_render")?.call1((rect, scn, con))?;
        mj.getattr("mjr_readPixels")?.call1((v.rgb.bind(py), py.None(), rect, con))?;
        let raw = v.rgb.bind(py).cast::<PyArrayDyn<u8>>()?.readonly();
        Ok(flip_rows(raw.as_slice()?, self.width, 3))
    }

    /// A rollout video's frame: the observation's scene and context, seen from a free camera
    /// placed at the viewer's pose. The free camera takes its field of view from the model's
    /// `vis.global.fovy`, which is set for this pass and put back (only free cameras read it).
    pub(super) fn render_viewer(&mut self, viewer: &Viewer) -> Result<Vec<u8>, SimError> {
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
            // lookat − distance · forward, with z up: the same camera as `View` describes.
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
        self.view = Some(View {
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

impl View {
    /// The handles a bare render loop needs, in the order `envs/mujoco_floor.py` takes them.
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

/// Runs `f` (a pass's scene update) with the geoms `hidden` in `HIDDEN_GROUP`, and puts their
/// groups back after, whatever `f` returned.
fn with_hidden<R>(m: &Bound<'_, PyAny>, hidden: &[usize], f: impl FnOnce() -> PyResult<R>) -> PyResult<R> {
    let groups = m.getattr("geom_group")?.cast_into::<PyArrayDyn<i32>>()?;
    // SAFETY: the model owns the buffer; nothing else touches it while the GIL is held, and no
    // slice of it is alive while `f` runs.
    let saved: Vec<i32> = {
        let all = unsafe { groups.as_slice_mut()? };
        hidden.iter().map(|&g| std::mem::replace(&mut all[g], HIDDEN_GROUP)).collect()
    };
    let r = f();
    let all = unsafe { groups.as_slice_mut()? };
    hidden.iter().zip(&saved).for_each(|(&g, &group)| all[g] = group);
    r
}

/// The image upside down: GL's rows start at the bottom, the harness's at the top.
fn flip_rows<T: Copy>(pixels: &[T], width: usize, channels: usize) -> Vec<T> {
    pixels.chunks_exact(width * channels).rev().flatten().copied().collect()
}

/// GL's depth buffer (reversed Z, `mjDEPTH_ZEROFAR`) to metres along the optical axis, with
/// mujoco's Renderer's own arithmetic (float32 coefficients, float64 division), so the depth is
/// the same to the bit.
#[derive(Debug, Clone, Copy)]
pub(super) struct DepthMap {
    c: f32,
    d: f32,
}

impl DepthMap {
    pub(super) fn new(extent: f64, znear: f64, zfar: f64) -> Self {
        let (near, far) = ((znear * extent) as f32, (zfar * extent) as f32);
        let c = -(far + near) / (far - near);
        let d = -(2.0f32 * far * near) / (far - near);
        Self { c: -0.5f32 * c - 0.5f32, d: -0.5f32 * d }
    }

    fn linear(&self, z: f32) -> f32 {
        (f64::from(self.d) / (f64::from(z) + f64::from(self.c))) as f32
    }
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
fn check_scene_room(scn: &Bound<'_, PyAny>) -> PyResult<()> {
    let (used, room): (usize, usize) = (scn.getattr("ngeom")?.extract()?, scn.getattr("maxgeom")?.extract()?);
    if used >= room {
        return Err(pyo3::exceptions::PyRuntimeError::new_err(format!(
            "the observation's scene is full ({used} of {room} geoms): some geoms would not be drawn"
        )));
    }
    Ok(())
}

/// One GL context per thread, shared by every model rendered on it (a context costs a first
/// frame of 0.3–1 s). EGL binds a context to one thread.
pub(super) fn gl_context(py: Python<'_>, width: usize, height: usize) -> PyResult<Bound<'_, PyAny>> {
    thread_local! {
        static GL: std::cell::RefCell<Option<Py<PyAny>>> = const { std::cell::RefCell::new(None) };
    }
    GL.with(|gl| {
        let mut gl = gl.borrow_mut();
        if gl.is_none() {
            let ctx = py.import("mujoco.gl_context")?.getattr("GLContext")?.call1((width.max(640), height.max(480)))?;
            *gl = Some(ctx.unbind());
        }
        Ok(gl.as_ref().expect("made above").bind(py).clone())
    })
}

/// The model's GPU assets: what `MjrContext` uploads (meshes, textures, height fields, skins)
/// and the offscreen buffer it sizes, hashed. Two models with the same assets can share one
/// context: every task's scene is the same Panda meshes plus primitives.
///
/// xxh3, not std's SipHash: the arrays are about 16 MB (the Panda's meshes), hashed once per
/// episode; on a loaded machine SipHash took 40–68 ms for them and xxh3 1.7 ms.
fn render_assets_key(py: Python<'_>, m: &Bound<'_, PyAny>) -> PyResult<u64> {
    use std::hash::{Hash, Hasher};
    let np = py.import("numpy")?;
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    for count in [
        "nmesh",
        "nmeshvert",
        "nmeshnormal",
        "nmeshtexcoord",
        "nmeshface",
        "ntex",
        "ntexdata",
        "nhfield",
        "nhfielddata",
        "nskin",
        "nskinvert",
    ] {
        m.getattr(count)?.extract::<i64>()?.hash(&mut h);
    }
    for array in [
        "mesh_vert",
        "mesh_normal",
        "mesh_texcoord",
        "mesh_face",
        "mesh_facenormal",
        "mesh_facetexcoord",
        "mesh_vertadr",
        "mesh_vertnum",
        "mesh_normaladr",
        "mesh_normalnum",
        "mesh_texcoordadr",
        "mesh_faceadr",
        "mesh_facenum",
        "tex_data",
        "tex_height",
        "tex_width",
        "hfield_data",
        "hfield_nrow",
        "hfield_ncol",
        "skin_vert",
        "skin_face",
    ] {
        let bytes = np.call_method1("ascontiguousarray", (m.getattr(array)?,))?.call_method1("view", ("uint8",))?;
        let bytes = bytes.call_method1("reshape", (-1,))?.cast_into::<PyArrayDyn<u8>>()?;
        array.hash(&mut h);
        bytes.readonly().as_slice()?.hash(&mut h);
    }
    let vis = m.getattr("vis")?;
    for (part, field) in [("global_", "offwidth"), ("global_", "offheight"), ("quality", "offsamples"), ("quality", "shadowsize")] {
        vis.getattr(part)?.getattr(field)?.extract::<i64>()?.hash(&mut h);
    }
    Ok(h.finish())
}

/// The `MjrContext` for `m`, shared by every model with the same GPU assets on this thread
/// (making one uploads the Panda's 330k mesh vertices: ~0.15 s and ~90 MB each time). The
/// few fields a context takes from the model's scale (fog, shadow clip, line width) are set
/// from `m`, as `mjr_makeContext` would.
fn render_context<'py>(py: Python<'py>, mj: &Bound<'py, PyModule>, m: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    thread_local! {
        static CONTEXT: std::cell::RefCell<Option<(u64, Py<PyAny>)>> = const { std::cell::RefCell::new(None) };
    }
    let key = render_assets_key(py, m)?;
    let con = CONTEXT.with(|c| -> PyResult<Bound<'py, PyAny>> {
        let mut c = c.borrow_mut();
        if let Some((k, con)) = c.as_ref() {
            if *k == key {
                return Ok(con.bind(py).clone());
            }
        }
        if let Some((_, old)) = c.take() {
            old.bind(py).call_method0("free")?;
        }
        let scale = mj.getattr("mjtFontScale")?.getattr("mjFONTSCALE_150")?.getattr("value")?;
        let con = mj.getattr("MjrContext")?.call1((m, scale))?;
        *c = Some((key, con.clone().unbind()));
        Ok(con)
    })?;
    let (stat, vis) = (m.getattr("stat")?, m.getattr("vis")?);
    let extent: f64 = stat.getattr("extent")?.extract()?;
    let map = vis.getattr("map")?;
    con.setattr("shadowClip", extent * map.getattr("shadowclip")?.extract::<f64>()?)?;
    con.setattr("shadowScale", map.getattr("shadowscale")?)?;
    con.setattr("fogStart", extent * map.getattr("fogstart")?.extract::<f64>()?)?;
    con.setattr("fogEnd", extent * map.getattr("fogend")?.extract::<f64>()?)?;
    con.setattr("fogRGBA", vis.getattr("rgba")?.getattr("fog")?)?;
    con.setattr("lineWidth", vis.getattr("global_")?.getattr("linewidth")?)?;
    let offscreen = mj.getattr("mjtFramebuffer")?.getattr("mjFB_OFFSCREEN")?.getattr("value")?;
    mj.getattr("mjr_setBuffer")?.call1((offscreen, &con))?;
    con.setattr("readDepthMap", mj.getattr("mjtDepthMap")?.getattr("mjDEPTH_ZEROFAR")?)?;
    Ok(con)
}

/// A model's rendering state (see `MujocoEngine::ensure_view`).
pub(super) struct View {
    con: Py<PyAny>,
    scn: Py<PyAny>,
    opt: Py<PyAny>,
    cam: Py<PyAny>,
    rect: Py<PyAny>,
    rgb: Py<PyAny>,
    depth: Py<PyAny>,
    /// The camera's view, for leaving out the meshes it cannot see.
    frustum: Frustum,
    /// The robot's geoms, which a colour pass without the robot leaves out.
    robot_geoms: Vec<usize>,
    /// No geom, material or flex of the model is translucent.
    opaque: bool,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Stage;

    /// Leaving out the meshes out of view, and the robot from a colour pass whose robot colours
    /// are not wanted, changes no pixel: each frame is the one drawn with every geom, bit for bit
    /// (bar the robot's colours, blacked out), with the arm where the export parks it beside the
    /// view (`dataset/clip.rs`; about half its meshes are out of the view) and at robosuite's
    /// home configuration, reaching into the view.
    #[test]
    fn frames_leaving_out_what_cannot_show_are_the_whole_renders_to_the_bit() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let cfg = crate::config::load_config(&root.join("flowbench.yaml"), None, &[]).unwrap().0;
        let tasks = crate::spec::load_tasks(&root.join("tasks.yaml")).unwrap();
        let t = tasks.task("safe-open").unwrap();
        let trial = crate::scene::build_trial(t, tasks.object(&t.object).unwrap(), tasks.scene(&t.scene).unwrap(), &cfg.camera, 3);
        let mut engine = MujocoEngine::new(&trial.desc, &Default::default()).unwrap();
        let pi = std::f64::consts::PI;
        let parked = [-2.6, -0.3, 0.0, -2.4, 0.0, 2.0, 0.8];
        let home = [0.0, pi / 16.0, 0.0, -pi / 2.0 - pi / 3.0, 0.0, pi - 0.2, pi / 4.0];
        for (q, out_of_view) in [(parked, true), (home, false)] {
            engine.set_arm(&q).unwrap();
            let whole = engine.render_passes(Colour::Full, false).unwrap();
            let robot = engine.robot_labels.clone();
            assert!(whole.labels.iter().any(|l| robot.contains(l)), "the arm shows at {q:?}");
            let unseen = Python::attach(|py| engine.view.as_ref().unwrap().frustum.unseen(engine.d.bind(py))).unwrap();
            assert!(!out_of_view || unseen.len() > 10, "{} meshes out of view at {q:?}", unseen.len());
            assert!(engine.render_passes(Colour::Full, true).unwrap() == whole, "leaving out the unseen meshes changed the frame");
            let mut blacked = whole.clone();
            blacked.blacken(&robot);
            assert!(engine.render_passes(Colour::WithoutRobot, true).unwrap() == blacked, "the colours without the robot differ");
            let bare = engine.render_passes(Colour::None, true).unwrap();
            assert!(bare.depth == whole.depth && bare.labels == whole.labels && bare.rgb.is_none());
        }
    }

    /// A scene sized by `scene_capacity` holds every geom; a full one is refused instead of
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
