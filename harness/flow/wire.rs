//! flowbench's flow protocol, version 2 (version 1 still spoken to an older server): the messages
//! a model server and a sealed plugin's process are sent and answer with, and how their arrays
//! are encoded. Both transports carry the same messages: the model server's over HTTP
//! (`server.rs`), the sealed child's over its pipe (`sealed.rs`), laid out by `pipe_message.rs`.
//!
//! - `GET /v2/info` → `{"protocol": "flowbench-flow", "version": 2, "model": NAME, "needs_rgb": BOOL,
//!   "wants": [NAME]}`, and optionally `"model_version": STR` ([`ServerInfo`]); the client checks
//!   both at start-up (the handshake). A 404 there is a version-1 server: the client asks
//!   `/v1/info` and speaks version 1 to it.
//! - `POST /v2/predict` with `{"version": 2, "scene": ARRAY, "query": ARRAY, "instruction": STR,
//!   "horizon": T, "seed": U64, "camera": CAMERA}`, plus `"depth"`, `"rgb"`, `"query_pixels"`
//!   ARRAYs as the model wants them ([`ServerRequest`]), → `{"flow": ARRAY}` ([`ServerReply`];
//!   positions, or pixels to lift: `answer.rs`), or a non-200 status with `{"error": STR}`.
//!   Version 1 (`/v1/…`) is the same without `"wants"`, `"camera"` and the extra arrays.
//! - An ARRAY is `{"dtype": "float32" | "float64", "shape": [..], "data": BASE64}`, the raw
//!   little-endian C-order buffer: exact, and ~40× smaller than JSON numbers. numpy's own
//!   spellings of the same types (`arr.dtype.str`: `"<f4"`, `"<f8"`) are accepted too
//!   ([`DTYPE_SPELLINGS`]); a big-endian or any other type is refused with the accepted list.
//! - The sealed child is sent `{"type": "load", …}` ([`ChildLoad`]) once and `{"type": "predict",
//!   …}` ([`ChildPredict`]) with the same arrays as raw bytes, and answers `{"type": "info", …}`,
//!   `{"type": "flow"}` with its `flow` array, or `{"type": "error", …}` ([`ChildReply`]).

use std::collections::BTreeMap;

use base64::engine::general_purpose::STANDARD as B64;
use base64::Engine as _;
use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use super::pipe_message::PipeMessageError;
use super::{FlowInput, StepCamera, Wants};
use crate::observe::Cloud;

pub const PROTOCOL: &str = "flowbench-flow";
/// Version 2 added the camera, the image, the query pixels and 2D answers (docs/models.md).
pub const VERSION: u32 = 2;
/// The versions this client speaks to a server.
pub const VERSIONS: [u32; 2] = [1, 2];
/// The accepted `dtype` spellings of an ARRAY, and the bytes per value of each.
pub const DTYPE_SPELLINGS: [(&str, usize); 4] = [("float32", 4), ("float64", 8), ("<f4", 4), ("<f8", 8)];
/// The accepted spellings in words, for the protocol's messages.
pub const DTYPE_WORDS: &str = r#""float32" or "float64" (numpy's "<f4" or "<f8" also)"#;

/// An ARRAY as JSON carries it.
#[derive(Debug, Serialize, Deserialize)]
pub struct WireArray {
    pub dtype: String,
    pub shape: Vec<usize>,
    pub data: String,
}

/// Why an ARRAY's data cannot be read as values.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ArrayError {
    #[error("flow dtype `{dtype}`: the protocol's dtype is {DTYPE_WORDS}, little-endian")]
    Dtype { dtype: String },
    #[error("flow data is not base64: {error}")]
    Base64 { error: String },
    #[error("flow dtype `{dtype}` with {bytes} bytes, not a whole number of values")]
    Partial { dtype: String, bytes: usize },
}

impl WireArray {
    pub(super) fn u8(shape: Vec<usize>, v: &[u8]) -> Self {
        Self { dtype: "uint8".into(), shape, data: B64.encode(v) }
    }

    pub(super) fn f32(shape: Vec<usize>, v: &[f32]) -> Self {
        Self { dtype: "float32".into(), shape, data: B64.encode(v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>()) }
    }

    pub(super) fn f64(shape: Vec<usize>, v: &[f64]) -> Self {
        Self { dtype: "float64".into(), shape, data: B64.encode(v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>()) }
    }

    /// The values, float32 widened exactly.
    pub(super) fn to_f64(&self) -> Result<Vec<f64>, ArrayError> {
        let Some(&(_, size)) = DTYPE_SPELLINGS.iter().find(|(name, _)| *name == self.dtype) else {
            return Err(ArrayError::Dtype { dtype: self.dtype.clone() });
        };
        let bytes = B64.decode(&self.data).map_err(|e| ArrayError::Base64 { error: e.to_string() })?;
        match size {
            8 if bytes.len() % 8 == 0 => Ok(bytes.chunks(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes"))).collect()),
            4 if bytes.len() % 4 == 0 => {
                Ok(bytes.chunks(4).map(|c| f64::from(f32::from_le_bytes(c.try_into().expect("4 bytes")))).collect())
            }
            _ => Err(ArrayError::Partial { dtype: self.dtype.clone(), bytes: bytes.len() }),
        }
    }
}

/// The camera as a version-2 request carries it, in JSON numbers (exact: shortest round trip).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WireCamera {
    /// K, row-major: u = fx x / z + cx, v = fy y / z + cy (pixel centres at c + 0.5).
    pub intrinsics: [[f64; 3]; 3],
    pub width: usize,
    pub height: usize,
    /// The camera's optical frame in the robot base frame, a 4×4 row-major matrix.
    pub pose: [[f64; 4]; 4],
    /// The direction of gravity, a unit vector in the camera's optical frame.
    pub gravity: [f64; 3],
}

impl WireCamera {
    pub fn of(camera: &StepCamera<'_>) -> Self {
        let k = &camera.intrinsics;
        let m = camera.pose.to_homogeneous();
        let g = camera.gravity();
        Self {
            intrinsics: [[k.fx, 0.0, k.cx], [0.0, k.fy, k.cy], [0.0, 0.0, 1.0]],
            width: k.width,
            height: k.height,
            pose: std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)])),
            gravity: [g.x, g.y, g.z],
        }
    }
}

/// The arrays a model that wants them gets besides the scene and the query, by protocol name:
/// `depth` (H, W) float32, `rgb` (H, W, 3) uint8, `query_pixels` (N_q, 2) float64.
pub struct Extras {
    pub depth: Option<Vec<f32>>,
    pub rgb: Option<Vec<u8>>,
    pub query_pixels: Option<Vec<f64>>,
    pub width: usize,
    pub height: usize,
}

impl Extras {
    /// What `wants` asks of `input` (no image without one: the offline score has only the camera).
    pub fn of(wants: Wants, input: &FlowInput<'_>) -> Self {
        let camera = input.camera;
        let (width, height) = camera.map_or((0, 0), |v| (v.intrinsics.width, v.intrinsics.height));
        let image = camera.filter(|_| wants.rgbd);
        Self {
            depth: image.and_then(|v| v.depth.map(<[f32]>::to_vec)),
            rgb: image.and_then(|v| v.rgb.map(<[u8]>::to_vec)),
            query_pixels: camera.filter(|_| wants.pixels).map(|v| v.pixels(input.query).into_iter().flatten().collect()),
            width,
            height,
        }
    }
}

/// The scene as one (N, 6) float32 buffer, XYZ then RGB per point.
pub fn scene_buffer(cloud: &Cloud) -> Vec<f32> {
    let mut v = Vec::with_capacity(cloud.len() * 6);
    for (p, c) in cloud.points.iter().zip(&cloud.colors) {
        v.extend_from_slice(&[p.x as f32, p.y as f32, p.z as f32, c[0], c[1], c[2]]);
    }
    v
}

/// The query points as one (N, 3) float64 buffer.
pub fn query_buffer(query: &[Point3<f64>]) -> Vec<f64> {
    query.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
}

/// A model server's handshake (`GET /v{1,2}/info`).
#[derive(Debug, Deserialize)]
pub(super) struct ServerInfo {
    pub protocol: String,
    pub version: u32,
    pub model: String,
    /// The model's own version, when the server gives one.
    #[serde(default)]
    pub model_version: Option<String>,
    // A version-1 server may leave it out: colour was always rendered then.
    #[serde(default = "yes")]
    pub needs_rgb: bool,
    #[serde(default)]
    pub wants: Vec<String>,
}

fn yes() -> bool {
    true
}

/// What every prediction request carries besides its arrays, on either transport.
#[derive(Serialize)]
pub(super) struct Prompt<'a> {
    pub instruction: &'a str,
    pub horizon: usize,
    pub seed: u64,
    /// Version 2's: absent from a version-1 request.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub camera: Option<WireCamera>,
}

impl<'a> Prompt<'a> {
    /// `input`'s, as protocol version `version` carries it.
    pub fn of(input: &FlowInput<'a>, version: u32) -> Self {
        let camera = input.camera.filter(|_| version >= 2).map(WireCamera::of);
        Self { instruction: input.instruction, horizon: input.horizon, seed: input.seed, camera }
    }
}

/// A prediction request to a model server (`POST /v{1,2}/predict`).
#[derive(Serialize)]
pub(super) struct ServerRequest<'a> {
    pub version: u32,
    pub scene: WireArray,
    pub query: WireArray,
    #[serde(flatten)]
    pub prompt: Prompt<'a>,
    // Version 2's: absent from a version-1 request.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub depth: Option<WireArray>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rgb: Option<WireArray>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub query_pixels: Option<WireArray>,
}

/// A model server's answer to a prediction.
#[derive(Deserialize)]
pub(super) struct ServerReply {
    pub flow: WireArray,
}

/// The sealed child's first message: which plugin to construct, and with what.
#[derive(Serialize)]
pub(super) struct ChildLoad<'a> {
    #[serde(rename = "type")]
    pub kind: &'static str,
    pub version: u32,
    pub target: &'a str,
    pub class: &'a str,
    pub kwargs: &'a BTreeMap<String, serde_json::Value>,
}

/// A prediction request to the sealed child; its arrays travel as raw bytes beside it.
#[derive(Serialize)]
pub(super) struct ChildPredict<'a> {
    #[serde(rename = "type")]
    pub kind: &'static str,
    pub version: u32,
    #[serde(flatten)]
    pub prompt: Prompt<'a>,
}

/// What the sealed child answers: its info (to `load`), a flow (its array beside it), or an error.
#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub(super) enum ChildReply {
    Info {
        protocol: String,
        version: u32,
        needs_rgb: bool,
        #[serde(default)]
        wants: Vec<String>,
    },
    Flow {},
    Error {
        error: String,
    },
}

/// A child's reply header as the reply it is.
pub(super) fn parse_reply(header: serde_json::Value) -> Result<ChildReply, PipeMessageError> {
    serde_json::from_value(header).map_err(|e| PipeMessageError::Garbled(format!("an unknown reply: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_round_trip_exactly() {
        let v = [0.1, -2.5e-7, 1.0 / 3.0, f64::MAX];
        let w = WireArray::f64(vec![4], &v);
        assert_eq!(w.to_f64().unwrap(), v);
        let f = WireArray::f32(vec![2], &[0.1f32, 3.0]);
        assert_eq!(f.to_f64().unwrap(), vec![f64::from(0.1f32), 3.0]);
        let bad = WireArray { dtype: "int8".into(), shape: vec![1], data: B64.encode([1u8]) };
        assert!(bad.to_f64().unwrap_err().to_string().contains("int8"));
    }

    #[test]
    fn numpy_spellings_are_the_same_types_and_others_say_what_is_accepted() {
        let v = [0.1, 1.0 / 3.0];
        let numpy = WireArray { dtype: "<f8".into(), ..WireArray::f64(vec![2], &v) };
        assert_eq!(numpy.to_f64().unwrap(), v);
        let numpy = WireArray { dtype: "<f4".into(), ..WireArray::f32(vec![1], &[0.5]) };
        assert_eq!(numpy.to_f64().unwrap(), vec![0.5]);
        let e = WireArray { dtype: ">f8".into(), ..WireArray::f64(vec![2], &v) }.to_f64().unwrap_err().to_string();
        assert!(e.contains(">f8") && e.contains(r#""float64""#) && e.contains(r#""<f8""#), "{e}");
    }
}
