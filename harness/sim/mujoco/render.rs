//! The MuJoCo backend's observation rendering (`Render`): depth plus labels from one
//! segmentation pass, the colour pass when asked, and the meshes out of the camera's view left
//! out of both (`cull.rs`). The model's rendering state is `render_state.rs`, the GL and MjrContext
//! it shares with the worker's other scenes `gl.rs`, the rollout videos' camera `viewer.rs`.

use numpy::{PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;

use super::gl::gl_context;
use super::render_state::{check_scene_room, RenderState};
use super::{py_err, MujocoEngine, SimError};
use crate::sim::{Frame, Render};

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

impl Render for MujocoEngine {
    fn render(&mut self, rgb: bool) -> Result<Frame, SimError> {
        self.timed_render(if rgb { Colour::Full } else { Colour::None })
    }

    fn render_without_robot_colour(&mut self) -> Result<Frame, SimError> {
        self.timed_render(Colour::WithoutRobot)
    }

    fn render_view(&mut self, view: &crate::sim::LookAtCamera) -> Result<Vec<u8>, SimError> {
        self.render_viewer(view)
    }
}

impl MujocoEngine {
    /// A frame, its wall time and its count added to the engine's busy time.
    fn timed_render(&mut self, colour: Colour) -> Result<Frame, SimError> {
        let started = std::time::Instant::now();
        let frame = self.render_frame(colour);
        self.busy.render_s += started.elapsed().as_secs_f64();
        self.busy.renders += 1;
        frame
    }

    fn render_frame(&mut self, colour: Colour) -> Result<Frame, SimError> {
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
    fn update_scene(&self, py: Python<'_>, v: &RenderState, hidden: &[usize]) -> PyResult<()> {
        let mj = self.mj.bind(py);
        let (m, d, scn) = (self.m.bind(py), self.d.bind(py), v.scn.bind(py));
        let cat_all = mj.getattr("mjtCatBit")?.getattr("mjCAT_ALL")?.getattr("value")?;
        with_hidden(m, hidden, || mj.getattr("mjv_updateScene")?.call1((m, d, v.opt.bind(py), py.None(), v.cam.bind(py), cat_all, scn)))?;
        check_scene_room(scn)
    }

    /// One segmentation pass gives both images: its depth buffer is the depth (mujoco's
    /// Renderer draws its depth pass with these same flags), its colours the segment ids.
    fn segmentation_pass(&self, py: Python<'_>, v: &RenderState) -> PyResult<(Vec<f32>, Vec<i32>)> {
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
    fn colour_pass(&self, py: Python<'_>, v: &RenderState) -> PyResult<Vec<u8>> {
        let mj = self.mj.bind(py);
        let (con, scn, rect) = (v.con.bind(py), v.scn.bind(py), v.rect.bind(py));
        mj.getattr("mjr_render")?.call1((rect, scn, con))?;
        mj.getattr("mjr_readPixels")?.call1((v.rgb.bind(py), py.None(), rect, con))?;
        let raw = v.rgb.bind(py).cast::<PyArrayDyn<u8>>()?.readonly();
        Ok(flip_rows(raw.as_slice()?, self.width, 3))
    }
}

/// Runs `f` (a pass's scene update) with the geoms `hidden` in `HIDDEN_GROUP`, and puts their
/// groups back after, whatever `f` returned.
pub(super) fn with_hidden<R>(m: &Bound<'_, PyAny>, hidden: &[usize], f: impl FnOnce() -> PyResult<R>) -> PyResult<R> {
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
pub(super) fn flip_rows<T: Copy>(pixels: &[T], width: usize, channels: usize) -> Vec<T> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Stage;

    /// Leaving out the meshes out of view, and the robot from a colour pass whose robot colours
    /// are not wanted, changes no pixel: each frame is the one drawn with every geom, bit for bit
    /// (bar the robot's colours, blacked out), with the arm where the export parks it beside the
    /// view (`dataset/clip/pose.rs`; about half its meshes are out of the view) and at robosuite's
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
}
