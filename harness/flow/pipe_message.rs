//! The messages of the sealed plugin's pipe (`policies/sealed.py`): each message is a 4-byte
//! little-endian length, a JSON header of that many bytes, then the raw bytes of the arrays the
//! header lists under `"arrays"` (`[{"name", "dtype", "shape"}]`, little-endian, C order), back
//! to back. The arrays cross the pipe once, as bytes: no base64, no JSON numbers.

use std::io::{Read, Write};

use serde::{Deserialize, Serialize};
use serde_json::Value;

/// Limits that keep a garbled length from allocating the machine's memory.
const MAX_HEADER: usize = 1 << 20;
const MAX_ARRAY: usize = 1 << 30;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dtype {
    // numpy's own spellings (`arr.dtype.str`) of the same types, as on the server path.
    #[serde(alias = "<f4")]
    Float32,
    #[serde(alias = "<f8")]
    Float64,
    /// The colour image's bytes.
    #[serde(alias = "|u1")]
    Uint8,
}

impl Dtype {
    fn size(self) -> usize {
        match self {
            Dtype::Float32 => 4,
            Dtype::Float64 => 8,
            Dtype::Uint8 => 1,
        }
    }
}

/// One array's entry in a header.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ArrayHead {
    pub name: String,
    pub dtype: Dtype,
    pub shape: Vec<usize>,
}

impl ArrayHead {
    /// The byte count of the array's buffer, if it is within the limit.
    fn nbytes(&self) -> Option<usize> {
        self.shape.iter().try_fold(self.dtype.size(), |n, &e| n.checked_mul(e)).filter(|&n| n <= MAX_ARRAY)
    }
}

/// An array as it crossed the pipe.
#[derive(Debug, Clone, PartialEq)]
pub struct Array {
    pub head: ArrayHead,
    pub bytes: Vec<u8>,
}

impl Array {
    /// The values as f64 (float32 and uint8 widened exactly).
    pub fn to_f64(&self) -> Vec<f64> {
        match self.head.dtype {
            Dtype::Float64 => self.bytes.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes"))).collect(),
            Dtype::Float32 => self.bytes.chunks_exact(4).map(|c| f64::from(f32::from_le_bytes(c.try_into().expect("4 bytes")))).collect(),
            Dtype::Uint8 => self.bytes.iter().map(|&b| f64::from(b)).collect(),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum PipeMessageError {
    /// The pipe failed: closed (`UnexpectedEof`, `BrokenPipe`) or timed out (`TimedOut`).
    #[error("{0}")]
    Io(#[from] std::io::Error),
    #[error("a garbled message: {0}")]
    Garbled(String),
}

/// Float32 values as little-endian bytes.
pub fn f32_bytes(v: impl IntoIterator<Item = f32>) -> Vec<u8> {
    v.into_iter().flat_map(f32::to_le_bytes).collect()
}

/// Float64 values as little-endian bytes.
pub fn f64_bytes(v: impl IntoIterator<Item = f64>) -> Vec<u8> {
    v.into_iter().flat_map(f64::to_le_bytes).collect()
}

/// Writes one message: `header` (a JSON object) with the arrays' heads added, then their bytes.
pub fn write_message(w: &mut impl Write, header: &impl Serialize, arrays: &[(ArrayHead, &[u8])]) -> Result<(), PipeMessageError> {
    let mut head = serde_json::to_value(header).map_err(|e| PipeMessageError::Garbled(format!("the header does not serialise: {e}")))?;
    let Some(map) = head.as_object_mut() else { return Err(PipeMessageError::Garbled("the header is not a JSON object".into())) };
    for (a, bytes) in arrays {
        if a.nbytes() != Some(bytes.len()) {
            return Err(PipeMessageError::Garbled(format!("{} bytes for array `{}` of shape {:?}", bytes.len(), a.name, a.shape)));
        }
    }
    let heads: Vec<&ArrayHead> = arrays.iter().map(|(a, _)| a).collect();
    map.insert("arrays".into(), serde_json::to_value(heads).expect("array heads serialise"));
    let text = serde_json::to_vec(&head).expect("JSON values serialise");
    if text.len() > MAX_HEADER {
        return Err(PipeMessageError::Garbled(format!("a header of {} bytes (at most {MAX_HEADER})", text.len())));
    }
    let mut first = Vec::with_capacity(4 + text.len());
    first.extend_from_slice(&(text.len() as u32).to_le_bytes());
    first.extend_from_slice(&text);
    w.write_all(&first)?;
    for (_, bytes) in arrays {
        w.write_all(bytes)?;
    }
    w.flush()?;
    Ok(())
}

/// Reads one message: its header (a JSON object, `"arrays"` included) and its arrays, in order.
pub fn read_message(r: &mut impl Read) -> Result<(Value, Vec<Array>), PipeMessageError> {
    let mut len = [0u8; 4];
    r.read_exact(&mut len)?;
    let len = u32::from_le_bytes(len) as usize;
    if len > MAX_HEADER {
        return Err(PipeMessageError::Garbled(format!("a header of {len} bytes (at most {MAX_HEADER})")));
    }
    let mut text = vec![0u8; len];
    r.read_exact(&mut text)?;
    let header: Value = serde_json::from_slice(&text).map_err(|e| PipeMessageError::Garbled(format!("the header is not JSON: {e}")))?;
    if !header.is_object() {
        return Err(PipeMessageError::Garbled("the header is not a JSON object".into()));
    }
    let heads: Vec<ArrayHead> = match header.get("arrays") {
        None => Vec::new(),
        Some(v) => serde_json::from_value(v.clone()).map_err(|e| PipeMessageError::Garbled(format!("the header's arrays: {e}")))?,
    };
    let mut arrays = Vec::with_capacity(heads.len());
    for head in heads {
        let n = head
            .nbytes()
            .ok_or_else(|| PipeMessageError::Garbled(format!("array `{}` of shape {:?} is too large", head.name, head.shape)))?;
        let mut bytes = vec![0u8; n];
        r.read_exact(&mut bytes)?;
        arrays.push(Array { head, bytes });
    }
    Ok((header, arrays))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn head(name: &str, dtype: Dtype, shape: &[usize]) -> ArrayHead {
        ArrayHead { name: name.into(), dtype, shape: shape.to_vec() }
    }

    #[test]
    fn messages_round_trip_bit_for_bit() {
        let scene = f32_bytes([0.1f32, -2.5, 3.0, 0.25, 0.5, 1.0]);
        let query = f64_bytes([1.0 / 3.0, -2.5e-300, f64::MAX]);
        let mut wire = Vec::new();
        let arrays = [(head("scene", Dtype::Float32, &[1, 6]), &scene[..]), (head("query", Dtype::Float64, &[1, 3]), &query[..])];
        write_message(&mut wire, &json!({"type": "predict", "seed": u64::MAX}), &arrays).unwrap();
        // Length, header, then exactly the two buffers: no text encoding of the numbers.
        let len = u32::from_le_bytes(wire[..4].try_into().unwrap()) as usize;
        assert_eq!(wire.len(), 4 + len + 24 + 24);
        let (h, got) = read_message(&mut wire.as_slice()).unwrap();
        assert_eq!((h["type"].as_str(), h["seed"].as_u64()), (Some("predict"), Some(u64::MAX)));
        assert_eq!(got.len(), 2);
        assert_eq!(got[0].head, arrays[0].0);
        assert_eq!(got[0].to_f64(), vec![f64::from(0.1f32), -2.5, 3.0, 0.25, 0.5, 1.0]);
        assert_eq!(got[1].to_f64(), vec![1.0 / 3.0, -2.5e-300, f64::MAX]);
        // A message without arrays, and an empty array.
        let mut wire = Vec::new();
        write_message(&mut wire, &json!({"type": "info"}), &[(head("flow", Dtype::Float64, &[0, 4, 3]), &[])]).unwrap();
        let (h, got) = read_message(&mut wire.as_slice()).unwrap();
        assert_eq!((h["type"].as_str(), got[0].bytes.len()), (Some("info"), 0));
    }

    #[test]
    fn truncated_oversized_and_garbled_messages_are_refused() {
        let bytes = f64_bytes([1.0, 2.0, 3.0]);
        let mut wire = Vec::new();
        write_message(&mut wire, &json!({"type": "flow"}), &[(head("flow", Dtype::Float64, &[1, 1, 3]), &bytes[..])]).unwrap();
        for cut in [0, 3, 10, wire.len() - 1] {
            let e = read_message(&mut &wire[..cut]).unwrap_err();
            assert!(matches!(&e, PipeMessageError::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof), "cut at {cut}: {e}");
        }
        // A buffer that does not match its shape is never sent.
        let e = write_message(&mut Vec::new(), &json!({}), &[(head("flow", Dtype::Float64, &[2, 3]), &bytes[..])]).unwrap_err();
        assert!(e.to_string().contains("24 bytes for array `flow`"), "{e}");
        assert!(write_message(&mut Vec::new(), &json!([1, 2]), &[]).unwrap_err().to_string().contains("not a JSON object"));
        let with_length = |text: &[u8]| [&(text.len() as u32).to_le_bytes()[..], text].concat();
        let huge = u32::MAX.to_le_bytes();
        assert!(read_message(&mut &huge[..]).unwrap_err().to_string().contains("at most"));
        assert!(read_message(&mut &with_length(b"{nope")[..]).unwrap_err().to_string().contains("not JSON"));
        assert!(read_message(&mut &with_length(b"[1]")[..]).unwrap_err().to_string().contains("not a JSON object"));
        let numpy = with_length(br#"{"arrays": [{"name": "x", "dtype": "<f8", "shape": [0]}]}"#);
        assert_eq!(read_message(&mut &numpy[..]).unwrap().1[0].head.dtype, Dtype::Float64);
        let int8 = with_length(br#"{"arrays": [{"name": "x", "dtype": "int8", "shape": [1]}]}"#);
        assert!(read_message(&mut &int8[..]).unwrap_err().to_string().contains("arrays"));
        let big = with_length(br#"{"arrays": [{"name": "x", "dtype": "float64", "shape": [4294967296, 4294967296]}]}"#);
        assert!(read_message(&mut &big[..]).unwrap_err().to_string().contains("too large"));
    }
}
