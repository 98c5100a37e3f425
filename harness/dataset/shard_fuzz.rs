//! Generated shards (docs/testing.md, "Generated bad input"): npz files as `flowbench score`
//! reads them, made by the code's own writer and then broken: the archive's bytes (bits flipped,
//! bytes set, cut, put in, taken out), one array's bytes inside a well-formed archive (its npy
//! header first of all: the dtype, the shape, the preamble), an array left out, and the committed
//! reference shard broken in its headers. Each is read into clips that score without a panic, or
//! refused in one line that starts with the file; generated clips read back as written.

use std::io::Cursor;
use std::path::Path;
use std::sync::OnceLock;

use proptest::prelude::*;

use super::schema::{Clip, PointClass};
use super::score::{score_clip, ScoreOptions};
use super::shard::tests::{entries, rezip, sample_clip, shard_bytes};
use super::shard::{read_shard_from, ShardShape};
use super::DatasetError;
use crate::flow::config::SampleSelect;
use crate::flow::{NullModel, Oracle};
use crate::spec::fuzz::{anywhere, apply_bytes, byte_edit, config, one_line_naming, ByteEdit};

const PATH: &str = "fuzz/shard-00000.npz";

/// A small shard of two clips (12 and 7 scene points, 6 and 3 candidates, T = 3).
fn small() -> &'static [u8] {
    static BYTES: OnceLock<Vec<u8>> = OnceLock::new();
    BYTES.get_or_init(|| {
        shard_bytes(&[sample_clip(1, 12, 6), sample_clip(2, 7, 3)], ShardShape { scene_rows: 12, query_rows: 6, horizon: 3 })
    })
}

/// The committed reference shard (64 clips of the real export).
fn committed() -> &'static [u8] {
    static BYTES: OnceLock<Vec<u8>> = OnceLock::new();
    BYTES.get_or_init(|| {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("results/datasets/reference/test-shard-00000.npz");
        std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    })
}

/// The byte ranges of the committed shard that are not array data: each entry's zip header and
/// npy header (its first 160 bytes from the local header on), and the central directory at the end.
fn committed_headers() -> &'static [(usize, usize)] {
    static RANGES: OnceLock<Vec<(usize, usize)>> = OnceLock::new();
    RANGES.get_or_init(|| {
        let bytes = committed();
        let mut zip = zip::ZipArchive::new(Cursor::new(bytes)).unwrap();
        let mut ranges: Vec<(usize, usize)> = (0..zip.len())
            .map(|i| {
                let start = zip.by_index(i).unwrap().header_start() as usize;
                (start, start + 160)
            })
            .collect();
        let last = ranges.iter().map(|r| r.1).max().unwrap_or(0);
        let data_end = zip.by_index(zip.len() - 1).map(|e| (e.data_start() + e.compressed_size()) as usize).unwrap_or(last);
        ranges.push((data_end, bytes.len()));
        ranges
    })
}

/// What every shard must come to: clips that score under the oracle and `null` without a
/// panic, or a refusal in one line that starts with the file.
fn scored_or_refused(result: Result<Vec<Clip>, DatasetError>) -> Result<(), TestCaseError> {
    match result {
        Err(e) => {
            let msg = e.to_string();
            one_line_naming(&msg, &[PATH])?;
            prop_assert!(msg.starts_with(PATH), "does not start with the file: {msg}");
        }
        Ok(clips) => {
            let opts = ScoreOptions { queries: 4, samples: None, sample_select: SampleSelect::Longest };
            for clip in clips.iter().filter(|c| !c.query.is_empty()).take(8) {
                let _ = score_clip(&mut Oracle::new(), clip, &opts);
                let _ = score_clip(&mut NullModel, clip, &opts);
            }
        }
    }
    Ok(())
}

fn read(bytes: &[u8]) -> Result<Vec<Clip>, DatasetError> {
    read_shard_from(Cursor::new(bytes), Path::new(PATH))
}

/// A shape for an npy header: the schema's rank give or take, dimensions small, zero or huge.
fn npy_shape() -> impl Strategy<Value = String> {
    let dim = prop_oneof![4 => 0u64..8, 1 => Just(u64::MAX), 1 => Just(1u64 << 32), 1 => any::<u64>(), 1 => Just(2048u64)];
    prop_oneof![
        prop::collection::vec(dim, 0..5).prop_map(|d| format!("({})", d.iter().map(|x| format!("{x}, ")).collect::<String>())),
        Just("(-1, )".to_string()),
        Just("[2, 3]".to_string()),
        (1usize..2000).prop_map(|n| format!("{}{}", "(".repeat(n), ")".repeat(n))),
        "\\PC{0,8}",
    ]
}

/// One way of breaking an array inside a well-formed archive.
#[derive(Debug, Clone)]
enum ArrayEdit {
    /// Its bytes broken, the edits within its first `window` bytes (its header when small).
    Bytes(Vec<ByteEdit>, usize),
    /// Its header's dtype replaced.
    Dtype(String),
    /// Its header's shape replaced.
    Shape(String),
    /// Left out of the archive.
    Drop,
    /// Replaced by another array of the shard.
    Swap(usize),
}

fn array_edit() -> impl Strategy<Value = ArrayEdit> {
    let dtype = prop_oneof![
        prop::sample::select(vec![
            "<f4",
            "<f8",
            ">f4",
            "<i4",
            "<i8",
            "|u1",
            "<u8",
            "<u4",
            "|b1",
            "<U5",
            "<U0",
            "<U99999999",
            "|S9",
            "|O",
            "<c8",
            "V8",
            "x"
        ])
        .prop_map(String::from),
        "\\PC{0,6}",
    ];
    prop_oneof![
        4 => (prop::collection::vec(byte_edit(), 1..4), prop_oneof![Just(128usize), Just(1 << 20)]).prop_map(|(e, w)| ArrayEdit::Bytes(e, w)),
        3 => dtype.prop_map(ArrayEdit::Dtype),
        3 => npy_shape().prop_map(ArrayEdit::Shape),
        1 => Just(ArrayEdit::Drop),
        1 => any::<usize>().prop_map(ArrayEdit::Swap),
    ]
}

/// `bytes` (an npy file) with the value of `key` in its header (up to the next `, `, or the
/// shape's closing `), `) replaced by `with`.
fn replace_in_header(bytes: &[u8], key: &str, with: &str) -> Vec<u8> {
    let find = |needle: &[u8], from: usize| bytes.get(from..)?.windows(needle.len()).position(|w| w == needle).map(|i| from + i);
    let Some(at) = find(format!("'{key}': ").as_bytes(), 0) else { return bytes.to_vec() };
    let start = at + key.len() + 4;
    let end = if key == "shape" { find(b"), ", start).map(|e| e + 1) } else { find(b", ", start) };
    let Some(end) = end else { return bytes.to_vec() };
    let value = if key == "descr" { format!("'{with}'") } else { with.to_string() };
    [&bytes[..start], value.as_bytes(), &bytes[end..]].concat()
}

proptest! {
    #![proptest_config(config(1000))]

    #[test]
    fn a_broken_shard_is_refused_in_one_line_naming_the_file(edits in prop::collection::vec(byte_edit(), 1..5)) {
        scored_or_refused(read(&apply_bytes(small(), &edits, anywhere)))?;
    }

    #[test]
    fn a_broken_array_in_a_sound_archive_is_refused_naming_the_array(
        which in any::<prop::sample::Index>(),
        edits in prop::collection::vec(array_edit(), 1..3),
    ) {
        let mut arrays = entries(small());
        let i = which.index(arrays.len());
        let name = arrays[i].0.clone();
        for edit in &edits {
            match edit {
                ArrayEdit::Bytes(e, window) => arrays[i].1 = apply_bytes(&arrays[i].1, e, |at, len| at % len.min(*window).max(1)),
                ArrayEdit::Dtype(d) => arrays[i].1 = replace_in_header(&arrays[i].1, "descr", d),
                ArrayEdit::Shape(s) => arrays[i].1 = replace_in_header(&arrays[i].1, "shape", s),
                ArrayEdit::Swap(j) => arrays[i].1 = arrays[j % arrays.len()].1.clone(),
                ArrayEdit::Drop => {}
            }
        }
        if edits.iter().any(|e| matches!(e, ArrayEdit::Drop)) {
            arrays.remove(i);
        }
        let result = read(&rezip(&arrays));
        if let Err(e) = &result {
            // An archive that is sound as a zip is refused for one of its arrays, named.
            let msg = e.to_string();
            prop_assert!(msg.contains(".npy: "), "names no array (edited {name}): {msg}");
        }
        scored_or_refused(result)?;
    }

    #[test]
    fn generated_clips_read_back_as_written((clips, shape) in clips()) {
        let back = read(&shard_bytes(&clips, shape)).unwrap_or_else(|e| panic!("{e}"));
        prop_assert_eq!(back, clips);
    }
}

proptest! {
    #![proptest_config(config(48))]

    #[test]
    fn the_committed_shard_broken_in_its_headers_is_refused_in_one_line(edits in prop::collection::vec(byte_edit(), 1..4)) {
        let ranges = committed_headers();
        let total: usize = ranges.iter().map(|(a, b)| b - a).sum();
        let within = |i: usize, _len: usize| {
            let mut at = i % total;
            for (a, b) in ranges {
                if at < b - a {
                    return a + at;
                }
                at -= b - a;
            }
            0
        };
        scored_or_refused(read(&apply_bytes(committed(), &edits, within)))?;
    }
}

#[test]
fn the_committed_shard_reads_whole() {
    let clips = read(committed()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(clips.len(), 64);
}

/// Clips as an export could write them: any counts within the shard's rows, any finite numbers,
/// any printable text, one horizon for the shard.
fn clips() -> impl Strategy<Value = (Vec<Clip>, ShardShape)> {
    (1usize..4, 0usize..6, 1usize..5).prop_flat_map(|(t, scene_rows, query_rows)| {
        let clip = (0..=scene_rows, 0..=query_rows, "\\PC{0,12}", "\\PC{0,20}", any::<u64>(), any::<u32>(), -1e6f32..1e6).prop_flat_map(
            move |(ns, nq, task, instruction, seed, view, x)| {
                let row6 = prop::array::uniform6(-10f32..10.0);
                let row3 = prop::array::uniform3(-10f32..10.0);
                let classes: Vec<u8> = PointClass::ALL.iter().map(|p| p.code()).collect();
                (
                    prop::collection::vec(row6, ns),
                    prop::collection::vec(prop::sample::select(classes), ns),
                    prop::collection::vec(row3, nq),
                    prop::collection::vec(prop::sample::select(vec![1u8, 2]), nq),
                    prop::collection::vec(prop::collection::vec(prop::array::uniform3(-10f32..10.0), t + 1), nq),
                    prop::collection::vec(prop::array::uniform4(prop::array::uniform4(-2f64..2.0)), t),
                )
                    .prop_map(move |(scene, scene_label, query, query_label, flow, increments)| Clip {
                        task: task.clone(),
                        instruction: instruction.clone(),
                        seed,
                        view,
                        progress: x,
                        scene,
                        scene_label,
                        query,
                        query_label,
                        flow,
                        camera_k: [[x, 0.0, 1.0], [0.0, x, 2.0], [0.0, 0.0, 1.0]],
                        camera_pose: [[1.0, 0.0, 0.0, x], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]],
                        grasp_point: [x, -x, 0.5],
                        increments,
                    })
            },
        );
        (prop::collection::vec(clip, 1..4), Just(ShardShape { scene_rows, query_rows, horizon: t }))
    })
}
