//! In-process Python plugins (`python:PATH_OR_MODULE:Class` under `flow.isolation: in_process`, a
//! debugging switch: the plugin shares the simulator's interpreter and could reach its state; the
//! default seals it in a child process, `sealed.rs`): the class is loaded once per worker through
//! `policies/flowbench_plugin.py`, and each policy step hands it numpy arrays built from the
//! harness's buffers, with no per-element Python objects.

use std::collections::BTreeMap;

use nalgebra::Point3;
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::lift::answer_flows;
use super::server::{Extras, WireCamera};
use super::{Flow, FlowError, FlowInput, FlowPredictor, Wants};
use crate::observe::Cloud;
use crate::spec::words::one_line;

pub struct PythonModel {
    glue: Py<PyModule>,
    model: Py<PyAny>,
    label: String,
    needs_rgb: bool,
    wants: Wants,
}

/// The plugin glue module, on the interpreter's path once `sim::python::init` has run.
pub(crate) fn glue(py: Python<'_>) -> Result<Bound<'_, PyModule>, FlowError> {
    py.import("policies.flowbench_plugin").map_err(|e| FlowError::Load(format!("importing policies/flowbench_plugin.py: {e}")))
}

/// One line for a Python exception raised by plugin code: type, message and where.
fn describe(glue: &Bound<'_, PyModule>, err: &PyErr) -> String {
    let py = glue.py();
    let text = glue
        .call_method1("describe", (err.value(py), err.traceback(py)))
        .and_then(|s| s.extract::<String>())
        .unwrap_or_else(|_| err.to_string());
    one_line(&text).into_owned()
}

impl PythonModel {
    /// Imports `target` (a `.py` path or a module) and constructs `class(**kwargs)`.
    pub fn load(target: &str, class: &str, kwargs: &BTreeMap<String, serde_json::Value>, label: String) -> Result<Self, FlowError> {
        crate::sim::python::init().map_err(|e| FlowError::Load(e.to_string()))?;
        Python::attach(|py| {
            let glue = glue(py)?;
            let json = serde_json::to_string(kwargs).expect("JSON values serialise");
            let kw = py
                .import("json")
                .and_then(|j| j.call_method1("loads", (json,)))
                .map_err(|e| FlowError::Load(format!("keyword arguments for {class}: {e}")))?;
            let model = glue
                .call_method1("load", (target, class, kw))
                .map_err(|e| FlowError::Load(format!("loading the plugin {class} from {target}: {}", describe(&glue, &e))))?;
            let needs_rgb = glue
                .call_method1("needs_rgb", (&model,))
                .and_then(|v| v.extract::<bool>())
                .map_err(|e| FlowError::Load(format!("{class}.needs_rgb: {}", describe(&glue, &e))))?;
            let wants = glue
                .call_method1("wants", (&model,))
                .and_then(|v| v.extract::<Vec<String>>())
                .map_err(|e| FlowError::Load(format!("{class}.wants: {}", describe(&glue, &e))))?;
            let wants = Wants::from_names(wants.iter().map(String::as_str))?;
            Ok(Self { glue: glue.unbind(), model: model.unbind(), label, needs_rgb, wants })
        })
    }
}

/// The scene as one (N, 6) float32 buffer, XYZ then RGB per point.
pub(crate) fn scene_buffer(cloud: &Cloud) -> Vec<f32> {
    let mut v = Vec::with_capacity(cloud.len() * 6);
    for (p, c) in cloud.points.iter().zip(&cloud.colors) {
        v.extend_from_slice(&[p.x as f32, p.y as f32, p.z as f32, c[0], c[1], c[2]]);
    }
    v
}

/// The query points as one (N, 3) float64 buffer.
pub(crate) fn query_buffer(query: &[Point3<f64>]) -> Vec<f64> {
    query.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
}

/// The (samples, tracks, steps) of an answer of shape (N_q, T+1, `width`) or
/// (M, N_q, T+1, `width`), checked against its number of values; `None` for any other shape.
pub(crate) fn answer_dims(shape: &[usize], values: usize, width: usize) -> Option<Result<(usize, usize, usize), FlowError>> {
    let (m, n, t1) = match *shape {
        [n, t1, w] if w == width => (1, n, t1),
        [m, n, t1, w] if w == width => (m, n, t1),
        _ => return None,
    };
    // Checked: a shape's product can pass usize, and wrap onto the number of values sent.
    let expected = [m, n, t1, width].iter().try_fold(1usize, |p, &d| p.checked_mul(d));
    Some(if m == 0 {
        Err(FlowError::Invalid("the model returned zero samples".into()))
    } else if n == 0 || t1 == 0 {
        Err(FlowError::Invalid(format!("the model returned shape {shape:?}, with no tracks or tracks of no positions")))
    } else if expected != Some(values) {
        Err(FlowError::Invalid(format!("the model returned {values} values for shape {shape:?}")))
    } else {
        Ok((m, n, t1))
    })
}

/// Splits a (N, T+1, 3) or (M, N, T+1, 3) array into flows.
pub(crate) fn flows_from_array(shape: &[usize], data: &[f64]) -> Result<Vec<Flow>, FlowError> {
    let Some(dims) = answer_dims(shape, data.len(), 3) else {
        return Err(FlowError::Invalid(format!(
            "the model returned shape {shape:?}; expected (N_q, T+1, 3) or (M, N_q, T+1, 3), or pixels (N_q, T+1, 2) or (M, N_q, T+1, 2)"
        )));
    };
    let (_, n, t1) = dims?;
    Ok(data
        .chunks(n * t1 * 3)
        .map(|sample| Flow {
            tracks: sample.chunks(t1 * 3).map(|tr| tr.chunks(3).map(|p| Point3::new(p[0], p[1], p[2])).collect()).collect(),
        })
        .collect())
}

impl FlowPredictor for PythonModel {
    fn name(&self) -> String {
        self.label.clone()
    }

    fn needs_rgb(&self) -> bool {
        self.needs_rgb
    }

    fn wants(&self) -> Wants {
        self.wants
    }

    fn predict(&mut self, input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError> {
        Python::attach(|py| {
            let glue = self.glue.bind(py);
            let to_model = |e: PyErr| FlowError::Model(describe(glue, &e));
            // from_vec hands the Vec's buffer to numpy; reshape makes a view, not a copy.
            let scene = PyArray1::from_vec(py, scene_buffer(input.scene)).reshape([input.scene.len(), 6]).map_err(to_model)?;
            let query = PyArray1::from_vec(py, query_buffer(input.query)).reshape([input.query.len(), 3]).map_err(to_model)?;
            // The camera only for a plugin that declared it: `context` reads it for no other.
            let camera = match input.view.filter(|_| self.wants.camera) {
                Some(v) => {
                    let json = serde_json::to_string(&WireCamera::of(v)).expect("JSON numbers serialise");
                    Some(py.import("json").and_then(|j| j.call_method1("loads", (json,))).map_err(to_model)?)
                }
                None => None,
            };
            let extras = Extras::of(self.wants, input);
            let (w, h) = (extras.width, extras.height);
            let arrays = PyDict::new(py);
            if let Some(d) = extras.depth {
                arrays.set_item("depth", PyArray1::from_vec(py, d).reshape([h, w]).map_err(to_model)?).map_err(to_model)?;
            }
            if let Some(c) = extras.rgb {
                arrays.set_item("rgb", PyArray1::from_vec(py, c).reshape([h, w, 3]).map_err(to_model)?).map_err(to_model)?;
            }
            if let Some(p) = extras.query_pixels {
                let p = PyArray1::from_vec(py, p).reshape([input.query.len(), 2]).map_err(to_model)?;
                arrays.set_item("query_pixels", p).map_err(to_model)?;
            }
            let args = (self.model.bind(py), scene, query, input.instruction, input.horizon, input.seed, camera, arrays);
            let out = glue.call_method1("predict", args).map_err(to_model)?;
            let arr = out
                .cast_into::<PyArrayDyn<f64>>()
                .map_err(|e| FlowError::Model(format!("the plugin glue returned no float64 array: {e}")))?;
            let ro = arr.readonly();
            let data = ro.as_slice().map_err(|e| FlowError::Model(format!("reading the model's array: {e}")))?;
            answer_flows(ro.shape(), data, input)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_split_into_samples_and_tracks() {
        let data: Vec<f64> = (0..2 * 3 * 4 * 3).map(f64::from).collect();
        let f = flows_from_array(&[2, 3, 4, 3], &data).unwrap();
        assert_eq!((f.len(), f[1].len(), f[1].horizon()), (2, 3, 3));
        assert_eq!(f[1].tracks[0][0], Point3::new(36.0, 37.0, 38.0));
        assert_eq!(flows_from_array(&[3, 4, 3], &data[..36]).unwrap().len(), 1);
        assert!(flows_from_array(&[3, 4, 2], &data[..24]).unwrap_err().to_string().contains("expected (N_q"));
        assert!(flows_from_array(&[0, 3, 4, 3], &[]).is_err());
    }

    #[test]
    fn answer_dims_match_the_width_and_count_the_values() {
        assert_eq!(answer_dims(&[5, 4, 2], 40, 2).unwrap().unwrap(), (1, 5, 4));
        assert_eq!(answer_dims(&[2, 5, 4, 3], 120, 3).unwrap().unwrap(), (2, 5, 4));
        assert!(answer_dims(&[5, 4, 3], 60, 2).is_none());
        assert!(answer_dims(&[5, 4], 20, 2).is_none());
        let zero = answer_dims(&[0, 5, 4, 2], 0, 2).unwrap().unwrap_err().to_string();
        assert!(zero.contains("zero samples"), "{zero}");
        let short = answer_dims(&[5, 4, 2], 39, 2).unwrap().unwrap_err().to_string();
        assert!(short.contains("39 values for shape [5, 4, 2]"), "{short}");
    }

    /// Found writing the generated replies (reply_fuzz.rs): an answer with an empty axis, (0, 4, 3)
    /// or (5, 0, 3), split the data into chunks of 0 values and panicked the worker; and a shape
    /// whose product passes usize wrapped onto the number of values sent.
    #[test]
    fn an_empty_axis_or_an_overflowing_shape_is_refused() {
        for shape in [[0, 4, 3], [5, 0, 3]] {
            let e = flows_from_array(&shape, &[]).unwrap_err().to_string();
            assert!(e.contains("no tracks or tracks of no positions"), "{e}");
        }
        let e = flows_from_array(&[0, 0, 4, 3], &[]).unwrap_err().to_string();
        assert!(e.contains("zero samples"), "{e}");
        let huge = 1usize << 63;
        let e = flows_from_array(&[huge, 2, 3], &[]).unwrap_err().to_string();
        assert!(e.contains("0 values for shape"), "{e}");
        let e = flows_from_array(&[3, huge, 2, 3], &[0.0; 6]).unwrap_err().to_string();
        assert!(e.contains("6 values for shape"), "{e}");
    }
}
