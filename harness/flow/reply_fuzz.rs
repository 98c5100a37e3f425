//! Generated model replies (docs/testing.md, "Generated bad input"): what a model server answers
//! a prediction with (`wire.rs`: JSON with a base64 ARRAY) and what a sealed plugin's process
//! answers (`pipe_message.rs`: a length, a JSON header, raw bytes), each made by the code's own encoder
//! and then broken (bits flipped, bytes set, cut, put in, taken out) or made up from a random
//! dtype, shape and data. Every one gives flows that the validation then judges, or a refusal in
//! one line; an unbroken reply gives back, bit for bit, the flow it was made from.

use base64::engine::general_purpose::STANDARD as B64;
use base64::Engine as _;
use nalgebra::{Isometry3, Point3};
use proptest::prelude::*;
use serde_json::json;

use super::pipe_message::{f64_bytes, read_message, write_message, ArrayHead, Dtype};
use super::sealed::predicted;
use super::server::reply_flows;
use super::wire::{parse_reply, WireArray};
use super::{validate_flow, Flow, FlowError, FlowInput, StepCamera};
use crate::observe::{Cloud, Intrinsics};
use crate::spec::fuzz::{anywhere, apply_bytes, byte_edit, config, one_line_naming, ByteEdit};

/// The query points every case asks about: four, in front of the camera.
fn query() -> Vec<Point3<f64>> {
    vec![Point3::new(0.0, 0.0, 0.8), Point3::new(0.05, 0.0, 0.8), Point3::new(0.0, 0.05, 0.85), Point3::new(-0.04, 0.03, 0.9)]
}

/// Runs `f` on a prediction request for [`query`] with horizon `t`, with a camera (so pixel
/// answers are lifted).
fn with_input<R>(t: usize, f: impl FnOnce(&FlowInput<'_>) -> R) -> R {
    let scene = Cloud { points: query(), colors: vec![[0.5; 3]; 4], labels: vec![0; 4] };
    let q = query();
    let camera = StepCamera { intrinsics: Intrinsics::from_fovy(64, 48, 45.0), pose: Isometry3::identity(), depth: Some(&[]), rgb: None };
    let input =
        FlowInput { scene: &scene, query: &q, instruction: "open Safe", horizon: t, seed: 1, privileged: None, camera: Some(&camera) };
    f(&input)
}

/// What every reply must come to: flows the validation judges without panicking, or a refusal
/// in one line that says what it refuses.
fn judged(result: Result<Vec<Flow>, FlowError>, input: &FlowInput<'_>) -> Result<(), TestCaseError> {
    match result {
        Ok(flows) => flows.iter().for_each(|f| {
            let _ = validate_flow(f, input.query, input.horizon);
        }),
        Err(e) => one_line_naming(&e.to_string(), &["model", "prediction", "flow"])?,
    }
    Ok(())
}

/// M samples of a flow for [`query`] over `t` steps, or of their pixels (`width` 2), flattened.
fn answer(m: usize, t: usize, width: usize) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(prop_oneof![8 => -2.0f64..2.0, 1 => any::<f64>()], m * 4 * (t + 1) * width)
}

/// A reply's shape, dtype and data: (M, N_q, T+1, 2 or 3) with values, or anything at all.
fn wire_array() -> impl Strategy<Value = serde_json::Value> {
    let dtype = prop_oneof![
        prop::sample::select(vec!["float32", "float64", "<f4", "<f8", ">f8", "int8", "uint8", "|u1", "", "float"]).prop_map(String::from),
        "\\PC{0,8}",
    ];
    let dim = prop_oneof![4 => 0usize..6, 1 => Just(usize::MAX), 1 => Just(1usize << 62), 1 => any::<usize>()];
    let shape = prop::collection::vec(dim, 0..6);
    let data = prop_oneof![prop::collection::vec(any::<u8>(), 0..400).prop_map(|b| B64.encode(b)), "[A-Za-z0-9+/=]{0,64}", "\\PC{0,32}",];
    (dtype, shape, data).prop_map(|(dtype, shape, data)| json!({"dtype": dtype, "shape": shape, "data": data}))
}

/// A sealed reply's header: a `type`, an `error` text, and `arrays` heads, each of any kind.
fn sealed_header() -> impl Strategy<Value = serde_json::Value> {
    let kind = prop::sample::select(vec!["flow", "error", "info", "", "FLOW"]);
    let head = (
        prop::sample::select(vec!["flow", "scene", ""]),
        prop::sample::select(vec!["float64", "<f4", "|u1", "int8"]),
        prop::collection::vec(0usize..6, 0..5),
    )
        .prop_map(|(name, dtype, shape)| json!({"name": name, "dtype": dtype, "shape": shape}));
    (kind, any::<String>(), prop::collection::vec(head, 0..3), any::<bool>()).prop_map(|(kind, error, arrays, info)| {
        let mut h = json!({"type": kind, "error": error, "arrays": arrays});
        if info {
            h["protocol"] = json!("flowbench-flow");
            h["version"] = json!(2);
            h["needs_rgb"] = json!(false);
        }
        h
    })
}

/// A sealed message with a flow array of `shape`, its bytes `values` (as float64).
fn sealed_message(kind: &str, shape: &[usize], values: &[f64]) -> Vec<u8> {
    let mut wire = Vec::new();
    let head = ArrayHead { name: "flow".into(), dtype: Dtype::Float64, shape: shape.to_vec() };
    write_message(&mut wire, &json!({"type": kind}), &[(head, &f64_bytes(values.iter().copied())[..])]).expect("a message writes");
    wire
}

fn broken() -> impl Strategy<Value = Vec<ByteEdit>> {
    prop::collection::vec(byte_edit(), 1..5)
}

proptest! {
    #![proptest_config(config(2000))]

    #[test]
    fn a_broken_server_reply_gives_flows_or_one_line(
        (m, t, width, values) in (1usize..3, 1usize..4, 2usize..4).prop_flat_map(|(m, t, w)| (Just(m), Just(t), Just(w), answer(m, t, w))),
        f32_data in any::<bool>(),
        edits in broken(),
    ) {
        let shape = if m == 1 { vec![4, t + 1, width] } else { vec![m, 4, t + 1, width] };
        let values = &values[..];
        let array = if f32_data {
            WireArray::f32(shape, &values.iter().map(|&x| x as f32).collect::<Vec<_>>())
        } else {
            WireArray::f64(shape, values)
        };
        let body = apply_bytes(&serde_json::to_vec(&json!({"flow": array})).unwrap(), &edits, anywhere);
        with_input(t, |input| judged(reply_flows(&body[..], "http://fuzz", input), input))?;
    }

    #[test]
    fn a_made_up_server_reply_gives_flows_or_one_line(t in 0usize..4, array in wire_array()) {
        let body = serde_json::to_vec(&json!({"flow": array})).unwrap();
        with_input(t, |input| judged(reply_flows(&body[..], "http://fuzz", input), input))?;
    }

    #[test]
    fn a_broken_sealed_reply_gives_flows_or_one_line(
        t in 1usize..4,
        width in 2usize..4,
        kind in prop::sample::select(vec!["flow", "error", "info", "other"]),
        edits in broken(),
    ) {
        let values: Vec<f64> = (0..4 * (t + 1) * width).map(|i| 0.8 + i as f64 * 1e-3).collect();
        let wire = apply_bytes(&sealed_message(kind, &[4, t + 1, width], &values), &edits, anywhere);
        with_input(t, |input| -> Result<(), TestCaseError> {
            match read_message(&mut &wire[..]) {
                Err(e) => one_line_naming(&e.to_string(), &["message", "header", "array", "fill", "buffer", "EOF", "eof"]),
                Ok((header, arrays)) => match parse_reply(header) {
                    Err(e) => one_line_naming(&e.to_string(), &["reply"]),
                    Ok(reply) => judged(predicted(reply, &arrays, input), input),
                },
            }
        })?;
    }

    #[test]
    fn a_made_up_sealed_reply_gives_flows_or_one_line(t in 0usize..4, header in sealed_header(), tail in prop::collection::vec(any::<u8>(), 0..200)) {
        let text = serde_json::to_vec(&header).unwrap();
        let mut wire = (text.len() as u32).to_le_bytes().to_vec();
        wire.extend_from_slice(&text);
        wire.extend_from_slice(&tail);
        with_input(t, |input| -> Result<(), TestCaseError> {
            match read_message(&mut &wire[..]) {
                Err(e) => one_line_naming(&e.to_string(), &["message", "header", "array", "fill", "buffer"]),
                Ok((header, arrays)) => match parse_reply(header) {
                    Err(e) => one_line_naming(&e.to_string(), &["reply"]),
                    Ok(reply) => judged(predicted(reply, &arrays, input), input),
                },
            }
        })?;
    }

    #[test]
    fn a_made_up_sealed_header_is_read_or_refused_in_one_line(header in "\\PC{0,200}", tail in prop::collection::vec(any::<u8>(), 0..64)) {
        let mut wire = (header.len() as u32).to_le_bytes().to_vec();
        wire.extend_from_slice(header.as_bytes());
        wire.extend_from_slice(&tail);
        if let Err(e) = read_message(&mut &wire[..]) {
            one_line_naming(&e.to_string(), &["message", "header", "array", "fill", "buffer"])?;
        }
    }

    #[test]
    fn an_unbroken_reply_gives_back_its_flow_bit_for_bit(
        (m, t, values) in (1usize..4, 1usize..5).prop_flat_map(|(m, t)| (Just(m), Just(t), answer(m, t, 3))),
    ) {
        let values = &values[..];
        let shape = vec![m, 4, t + 1, 3];
        let expect: Vec<Flow> = values
            .chunks(4 * (t + 1) * 3)
            .map(|s| Flow { tracks: s.chunks((t + 1) * 3).map(|tr| tr.chunks(3).map(|p| Point3::new(p[0], p[1], p[2])).collect()).collect() })
            .collect();
        let body = serde_json::to_vec(&json!({"flow": WireArray::f64(shape.clone(), values)})).unwrap();
        let served = with_input(t, |input| reply_flows(&body[..], "http://fuzz", input)).unwrap_or_else(|e| panic!("{e}"));
        let bits = |f: &[Flow]| f.iter().flat_map(|s| s.tracks.iter().flatten().flat_map(|p| p.coords.iter().map(|x| x.to_bits()).collect::<Vec<_>>())).collect::<Vec<u64>>();
        prop_assert_eq!(bits(&served[..]), bits(&expect[..]));
        let wire = sealed_message("flow", &shape, values);
        let (header, arrays) = read_message(&mut &wire[..]).unwrap();
        let sealed = with_input(t, |input| predicted(parse_reply(header).unwrap(), &arrays, input)).unwrap_or_else(|e| panic!("{e}"));
        prop_assert_eq!(bits(&sealed[..]), bits(&expect[..]));
    }
}
