//! The GL context and the `MjrContext` a worker's thread renders with, each made once and shared
//! by every scene rendered on the thread: making either anew costs a first frame of a second or
//! the Panda's meshes uploaded again.

use numpy::{PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyModule;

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
pub(super) fn render_context<'py>(py: Python<'py>, mj: &Bound<'py, PyModule>, m: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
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
