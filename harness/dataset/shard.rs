//! A shard: up to `clips_per_shard` clips as one `.npz` that `numpy.load` opens, each array with a
//! leading clip axis, padded to the dataset's fixed row counts (docs/dataset.md lists the arrays).
//! Stored (uncompressed) zip entries with a fixed timestamp (`results::npz`), so equal clips give
//! equal bytes.

use std::fs::File;
use std::io::{self, Read, Seek, Write};
use std::path::Path;

use npyz::{DType, Deserialize, NpyFile};
use zip::{ZipArchive, ZipWriter};

use super::schema::{Clip, PointClass, PADDING};
use super::DatasetError;
use crate::results::npz::{plain, strings, write_npz};

/// The fixed row counts every shard of a dataset pads to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ShardShape {
    /// Scene points per clip (`observe.max_points`).
    pub scene_rows: usize,
    /// Candidate query points per clip.
    pub query_rows: usize,
    /// T, future flow steps.
    pub horizon: usize,
}

/// Rows of `rows` padded with `pad` up to `n`, flattened.
fn padded<T: Copy, const K: usize>(rows: &[[T; K]], n: usize, pad: T) -> impl Iterator<Item = T> + '_ {
    (0..n).flat_map(move |i| rows.get(i).copied().unwrap_or([pad; K]))
}

/// Writes `clips` to `path` (`shard-NNNNN.npz`) through `shard-NNNNN.npz.part`, renamed when
/// complete (`results::npz::write_npz`).
pub fn write_shard(path: &Path, clips: &[Clip], shape: ShardShape) -> Result<(), DatasetError> {
    write_npz(path, |zip| write_arrays(zip, clips, shape)).map_err(|e| DatasetError::Io { path: path.to_path_buf(), error: e })
}

fn write_arrays<W: Write + Seek>(zip: &mut ZipWriter<W>, clips: &[Clip], s: ShardShape) -> io::Result<()> {
    let c = clips.len();
    let (n_s, n_q, t1) = (s.scene_rows, s.query_rows, s.horizon + 1);
    plain(zip, "scene", &[c, n_s, 6], clips.iter().flat_map(|k| padded(&k.scene, n_s, 0.0f32)))?;
    plain(zip, "scene_count", &[c], clips.iter().map(|k| k.scene.len() as i32))?;
    plain(zip, "scene_label", &[c, n_s], clips.iter().flat_map(|k| (0..n_s).map(|i| k.scene_label.get(i).copied().unwrap_or(PADDING))))?;
    plain(zip, "query", &[c, n_q, 3], clips.iter().flat_map(|k| padded(&k.query, n_q, 0.0f32)))?;
    plain(zip, "query_count", &[c], clips.iter().map(|k| k.query.len() as i32))?;
    plain(zip, "query_label", &[c, n_q], clips.iter().flat_map(|k| (0..n_q).map(|i| k.query_label.get(i).copied().unwrap_or(PADDING))))?;
    let track = |k: &Clip, i: usize| k.flow.get(i).map(|t| t.iter().flatten().copied().collect()).unwrap_or_else(|| vec![0.0f32; t1 * 3]);
    plain(zip, "flow", &[c, n_q, t1, 3], clips.iter().flat_map(|k| (0..n_q).flat_map(move |i| track(k, i))))?;
    strings(zip, "task", &clips.iter().map(|k| k.task.as_str()).collect::<Vec<_>>())?;
    strings(zip, "instruction", &clips.iter().map(|k| k.instruction.as_str()).collect::<Vec<_>>())?;
    plain(zip, "seed", &[c], clips.iter().map(|k| k.seed))?;
    plain(zip, "view", &[c], clips.iter().map(|k| k.view))?;
    plain(zip, "progress", &[c], clips.iter().map(|k| k.progress))?;
    plain(zip, "camera_K", &[c, 3, 3], clips.iter().flat_map(|k| k.camera_k.iter().flatten().copied().collect::<Vec<_>>()))?;
    plain(zip, "camera_pose", &[c, 4, 4], clips.iter().flat_map(|k| k.camera_pose.iter().flatten().copied().collect::<Vec<_>>()))?;
    plain(zip, "grasp_point", &[c, 3], clips.iter().flat_map(|k| k.grasp_point))?;
    plain(
        zip,
        "increments",
        &[c, s.horizon, 4, 4],
        clips.iter().flat_map(|k| k.increments.iter().flatten().flatten().copied().collect::<Vec<_>>()),
    )?;
    Ok(())
}

/// What is wrong with one array of a shard: its file in the archive and the reason.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{array}.npy: {reason}")]
pub struct ArrayError {
    pub array: String,
    pub reason: String,
}

impl ArrayError {
    /// The reason's first line: npyz's header parser draws the spot it stopped at below the
    /// message (pest's report), and the message says what and where on its first line.
    fn new(array: &str, reason: impl ToString) -> Self {
        let reason = reason.to_string();
        Self { array: array.to_string(), reason: reason.lines().next().unwrap_or_default().trim_end().to_string() }
    }
}

/// The longest string a shard's `<U` arrays may hold (a task id, an instruction).
const MAX_CHARS: usize = 1024;
/// The deepest nesting of brackets an npy header may have (the schema's have 2).
const MAX_HEADER_DEPTH: usize = 4;

/// The arrays of an open shard, by name.
struct Arrays<R: Read + Seek> {
    zip: ZipArchive<R>,
}

impl<R: Read + Seek> Arrays<R> {
    /// The array `name`, which must be of `dtype` (numpy's spelling; `<U` for strings of any
    /// length up to [`MAX_CHARS`]), with its shape; the values are as many as the shape says.
    fn get<T: Deserialize>(&mut self, name: &str, dtype: &str) -> Result<(Vec<usize>, Vec<T>), ArrayError> {
        let err = |e: &dyn std::fmt::Display| ArrayError::new(name, e);
        let mut entry = self.zip.by_name(&format!("{name}.npy")).map_err(|e| err(&e))?;
        // Stored entries: the bytes are at most the file's, so reading them whole is bounded.
        let mut bytes = Vec::new();
        entry.read_to_end(&mut bytes).map_err(|e| err(&e))?;
        check_preamble(name, &bytes)?;
        let npy = NpyFile::new(io::Cursor::new(bytes)).map_err(|e| err(&e))?;
        let found = match npy.dtype() {
            DType::Plain(t) => t.to_string(),
            other => other.descr(),
        };
        let chars = found.strip_prefix("<U").and_then(|n| n.parse::<usize>().ok());
        let matches = if dtype == "<U" { chars.is_some_and(|n| (1..=MAX_CHARS).contains(&n)) } else { found == dtype };
        if !matches {
            return Err(err(&format!("dtype {found}, expected {dtype}{}", if dtype == "<U" { "N (N at most 1024)" } else { "" })));
        }
        let shape: Vec<usize> = npy.shape().iter().map(|&n| usize::try_from(n).unwrap_or(usize::MAX)).collect();
        let count = shape.iter().try_fold(1usize, |p, &n| p.checked_mul(n)).ok_or_else(|| err(&format!("shape {shape:?} is too large")))?;
        let values = npy.into_vec::<T>().map_err(|e| err(&e))?;
        if values.len() != count {
            return Err(err(&format!("{} values for shape {shape:?}", values.len())));
        }
        Ok((shape, values))
    }
}

/// The npy preamble before numpy's parser sees it: the magic, a version, a header length within
/// the file, and a header nested no deeper than [`MAX_HEADER_DEPTH`] (the parser recurses).
fn check_preamble(name: &str, bytes: &[u8]) -> Result<(), ArrayError> {
    let (len, start) = match bytes.get(..8) {
        Some([0x93, b'N', b'U', b'M', b'P', b'Y', 1, _]) if bytes.len() >= 10 => {
            (usize::from(u16::from_le_bytes([bytes[8], bytes[9]])), 10)
        }
        Some([0x93, b'N', b'U', b'M', b'P', b'Y', 2 | 3, _]) if bytes.len() >= 12 => {
            (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12usize)
        }
        Some([0x93, b'N', b'U', b'M', b'P', b'Y', v, _]) => {
            return Err(ArrayError::new(name, format!("npy version {v}, or a preamble cut short")))
        }
        _ => return Err(ArrayError::new(name, "not an npy file (no magic)")),
    };
    let Some(header) = bytes.get(start..start.saturating_add(len)) else {
        return Err(ArrayError::new(name, format!("a header of {len} bytes in an array of {} bytes", bytes.len())));
    };
    let mut depth = 0usize;
    for &b in header {
        match b {
            b'(' | b'[' | b'{' => depth += 1,
            b')' | b']' | b'}' => depth = depth.saturating_sub(1),
            _ => {}
        }
        if depth > MAX_HEADER_DEPTH {
            return Err(ArrayError::new(name, format!("a header nested deeper than {MAX_HEADER_DEPTH} brackets")));
        }
    }
    Ok(())
}

/// Splits a flat C-order buffer into the clip axis's `count` slices (the length is a multiple
/// of `count`: [`Arrays::get`] checked it against the shape).
fn per_clip<T: Clone>(flat: Vec<T>, count: usize) -> Vec<Vec<T>> {
    let n = flat.len() / count.max(1);
    if n == 0 {
        // Rows of none (a shard of no scene or candidate rows): still one slice per clip.
        return vec![Vec::new(); count];
    }
    flat.chunks(n).map(<[T]>::to_vec).collect()
}

fn rows<const K: usize>(flat: &[f32], n: usize) -> Vec<[f32; K]> {
    flat.chunks(K).take(n).map(|r| std::array::from_fn(|j| r[j])).collect()
}

/// Reads every clip of the shard at `path`, dropping the padding.
pub fn read_shard(path: &Path) -> Result<Vec<Clip>, DatasetError> {
    let file = File::open(path).map_err(|e| DatasetError::Io { path: path.to_path_buf(), error: e })?;
    read_shard_from(io::BufReader::new(file), path)
}

/// Reads every clip of a shard from `reader`; `path` names it in errors. Every array is checked
/// against the schema before a clip is made of it: its dtype, its shape against the clip count
/// and the other arrays', the counts within the rows, the labels' codes, and finite numbers.
pub fn read_shard_from<R: Read + Seek>(reader: R, path: &Path) -> Result<Vec<Clip>, DatasetError> {
    let zip = ZipArchive::new(reader).map_err(|e| DatasetError::Io { path: path.to_path_buf(), error: io::Error::other(e) })?;
    read_arrays(&mut Arrays { zip }).map_err(|error| DatasetError::Shard { path: path.to_path_buf(), error })
}

/// `shape` is `expect`, or the error says what it is.
fn shaped(name: &str, shape: &[usize], expect: &[usize], what: &str) -> Result<(), ArrayError> {
    if shape == expect {
        Ok(())
    } else {
        Err(ArrayError::new(name, format!("shape {shape:?}, expected {expect:?} ({what})")))
    }
}

/// Every value finite, or the clip of the first that is not.
fn finite<T: Copy + Into<f64>>(name: &str, values: &[T], c: usize) -> Result<(), ArrayError> {
    match values.iter().position(|&v| !v.into().is_finite()) {
        None => Ok(()),
        Some(i) => Err(ArrayError::new(name, format!("clip {} holds a value that is not finite", i / (values.len() / c.max(1)).max(1)))),
    }
}

/// A per-clip count within 0..=`rows`, each.
fn counts(name: &str, values: &[i32], rows: usize) -> Result<Vec<usize>, ArrayError> {
    values
        .iter()
        .enumerate()
        .map(|(i, &n)| {
            usize::try_from(n)
                .ok()
                .filter(|&n| n <= rows)
                .ok_or_else(|| ArrayError::new(name, format!("clip {i} counts {n}, outside 0..={rows} (the rows of its array)")))
        })
        .collect()
}

/// Every label of the clips' first `counts[i]` rows one of `codes`.
fn labelled(name: &str, labels: &[Vec<u8>], counts: &[usize], codes: &[u8]) -> Result<(), ArrayError> {
    for (i, (clip, &n)) in labels.iter().zip(counts).enumerate() {
        if let Some(bad) = clip[..n].iter().find(|l| !codes.contains(l)) {
            return Err(ArrayError::new(name, format!("clip {i} has the label {bad}, not one of {codes:?}")));
        }
    }
    Ok(())
}

/// A point set of the clips, `name` (`scene`, `query`): its rows per clip, its values
/// (clips, rows, `width`), its `{name}_count` per clip within the rows, and its `{name}_label`
/// (clips, rows).
type PointSet = (usize, Vec<f32>, Vec<usize>, Vec<u8>);

fn point_set<R: Read + Seek>(a: &mut Arrays<R>, name: &str, width: usize, c: usize) -> Result<PointSet, ArrayError> {
    let (shape, values) = a.get::<f32>(name, "<f4")?;
    let rows = shape.get(1).copied().unwrap_or(0);
    shaped(name, &shape, &[c, rows, width], "clips, rows, values per row")?;
    let (count_name, label_name) = (format!("{name}_count"), format!("{name}_label"));
    let (shape, count) = a.get::<i32>(&count_name, "<i4")?;
    shaped(&count_name, &shape, &[c], "clips")?;
    let count = counts(&count_name, &count, rows)?;
    let (shape, labels) = a.get::<u8>(&label_name, "|u1")?;
    shaped(&label_name, &shape, &[c, rows], &format!("clips, the {name}'s rows"))?;
    Ok((rows, values, count, labels))
}

// long: one line per array of the schema, in its order, and the checks that relate them
fn read_arrays<R: Read + Seek>(a: &mut Arrays<R>) -> Result<Vec<Clip>, ArrayError> {
    let (shape, task) = a.get::<String>("task", "<U")?;
    let c = match shape[..] {
        [c] => c,
        _ => return Err(ArrayError::new("task", format!("shape {shape:?}, expected [clips]"))),
    };
    let (shape, instruction) = a.get::<String>("instruction", "<U")?;
    shaped("instruction", &shape, &[c], "clips")?;
    let (_, scene, scene_count, scene_label) = point_set(a, "scene", 6, c)?;
    let (n_q, query, query_count, query_label) = point_set(a, "query", 3, c)?;
    let (flow_shape, flow) = a.get::<f32>("flow", "<f4")?;
    let t1 = flow_shape.get(2).copied().unwrap_or(0).max(2);
    shaped("flow", &flow_shape, &[c, n_q, t1, 3], "clips, the query's rows, T+1 with T at least 1, XYZ")?;
    let (shape, seed) = a.get::<u64>("seed", "<u8")?;
    shaped("seed", &shape, &[c], "clips")?;
    let (shape, view) = a.get::<u32>("view", "<u4")?;
    shaped("view", &shape, &[c], "clips")?;
    let (shape, progress) = a.get::<f32>("progress", "<f4")?;
    shaped("progress", &shape, &[c], "clips")?;
    let (shape, k) = a.get::<f32>("camera_K", "<f4")?;
    shaped("camera_K", &shape, &[c, 3, 3], "clips, 3×3")?;
    let (shape, pose) = a.get::<f32>("camera_pose", "<f4")?;
    shaped("camera_pose", &shape, &[c, 4, 4], "clips, 4×4")?;
    let (shape, grasp) = a.get::<f32>("grasp_point", "<f4")?;
    shaped("grasp_point", &shape, &[c, 3], "clips, XYZ")?;
    let (shape, inc) = a.get::<f64>("increments", "<f8")?;
    shaped("increments", &shape, &[c, t1 - 1, 4, 4], "clips, T of the flow, 4×4")?;
    for (name, values) in [("scene", &scene), ("query", &query), ("flow", &flow), ("progress", &progress)] {
        finite(name, values, c)?;
    }
    for (name, values) in [("camera_K", &k), ("camera_pose", &pose), ("grasp_point", &grasp)] {
        finite(name, values, c)?;
    }
    finite("increments", &inc, c)?;
    let (scene_label, query_label) = (per_clip(scene_label, c), per_clip(query_label, c));
    let classes: Vec<u8> = PointClass::ALL.iter().map(|p| p.code()).collect();
    labelled("scene_label", &scene_label, &scene_count, &classes)?;
    // A candidate is never on the embodiment; `near-gripper` candidates may be of any other class.
    let candidates: Vec<u8> = PointClass::ALL.iter().filter(|p| **p != PointClass::Embodiment).map(|p| p.code()).collect();
    labelled("query_label", &query_label, &query_count, &candidates)?;
    let (scene, query, flow) = (per_clip(scene, c), per_clip(query, c), per_clip(flow, c));
    let (k, pose, grasp, inc) = (per_clip(k, c), per_clip(pose, c), per_clip(grasp, c), per_clip(inc, c));
    let mut out = Vec::with_capacity(c);
    for i in 0..c {
        let (ns, nq) = (scene_count[i], query_count[i]);
        out.push(Clip {
            task: task[i].clone(),
            instruction: instruction[i].clone(),
            seed: seed[i],
            view: view[i],
            progress: progress[i],
            scene: rows::<6>(&scene[i], ns),
            scene_label: scene_label[i][..ns].to_vec(),
            query: rows::<3>(&query[i], nq),
            query_label: query_label[i][..nq].to_vec(),
            flow: flow[i].chunks(t1 * 3).take(nq).map(|t| rows::<3>(t, t1)).collect(),
            camera_k: std::array::from_fn(|r| std::array::from_fn(|j| k[i][r * 3 + j])),
            camera_pose: std::array::from_fn(|r| std::array::from_fn(|j| pose[i][r * 4 + j])),
            grasp_point: [grasp[i][0], grasp[i][1], grasp[i][2]],
            increments: inc[i].chunks(16).map(|m| std::array::from_fn(|r| std::array::from_fn(|j| m[r * 4 + j]))).collect(),
        });
    }
    Ok(out)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::results::npz::entry_options;

    /// The bytes of a shard of `clips`, as `write_shard` writes them.
    pub(crate) fn shard_bytes(clips: &[Clip], shape: ShardShape) -> Vec<u8> {
        let mut zip = ZipWriter::new(io::Cursor::new(Vec::new()));
        write_arrays(&mut zip, clips, shape).unwrap();
        zip.finish().unwrap().into_inner()
    }

    /// The entries (name, bytes) of a shard's archive, in order.
    pub(crate) fn entries(bytes: &[u8]) -> Vec<(String, Vec<u8>)> {
        let mut zip = ZipArchive::new(io::Cursor::new(bytes)).unwrap();
        (0..zip.len())
            .map(|i| {
                let mut e = zip.by_index(i).unwrap();
                let mut b = Vec::new();
                e.read_to_end(&mut b).unwrap();
                (e.name().to_string(), b)
            })
            .collect()
    }

    /// An archive of `entries`, stored as a shard's are: a well-formed zip of whatever arrays.
    pub(crate) fn rezip(entries: &[(String, Vec<u8>)]) -> Vec<u8> {
        let mut zip = ZipWriter::new(io::Cursor::new(Vec::new()));
        for (name, bytes) in entries {
            zip.start_file(name.as_str(), entry_options()).unwrap();
            zip.write_all(bytes).unwrap();
        }
        zip.finish().unwrap().into_inner()
    }

    pub(crate) fn sample_clip(seed: u64, points: usize, queries: usize) -> Clip {
        let f = |i: usize| i as f32 * 0.01;
        Clip {
            task: "safe-open".into(),
            instruction: "open Safe".into(),
            seed,
            view: 1,
            progress: 0.25,
            scene: (0..points).map(|i| [f(i), -f(i), 1.0, 0.5, 0.25, 1.0]).collect(),
            scene_label: (0..points).map(|i| PointClass::ALL[i % 5].code()).collect(),
            query: (0..queries).map(|i| [f(i), 0.0, 1.0]).collect(),
            // Every candidate class: the object rule's 1 and 2, and near-gripper's 0 and 3 too.
            query_label: (0..queries).map(|i| [1, 2, 0, 3][i % 4]).collect(),
            flow: (0..queries).map(|i| (0..4).map(|t| [f(i), f(t), 1.0]).collect()).collect(),
            camera_k: [[500.0, 0.0, 320.0], [0.0, 500.0, 180.0], [0.0, 0.0, 1.0]],
            camera_pose: [[1.0, 0.0, 0.0, 0.1], [0.0, 1.0, 0.0, 0.2], [0.0, 0.0, 1.0, 0.3], [0.0, 0.0, 0.0, 1.0]],
            grasp_point: [0.1, 0.2, 0.9],
            increments: vec![[[1.0, 0.0, 0.0, 0.01], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]; 3],
        }
    }

    fn read(bytes: &[u8]) -> Result<Vec<Clip>, DatasetError> {
        read_shard_from(io::Cursor::new(bytes), Path::new("s.npz"))
    }

    /// A shard of no scene rows read as no clips at all and then indexed its first: a panic
    /// (found writing shard_fuzz.rs, whose generated clips have none).
    #[test]
    fn a_shard_of_no_scene_rows_reads_back() {
        let clips = vec![sample_clip(1, 0, 2), sample_clip(2, 0, 1)];
        assert_eq!(read(&shard_bytes(&clips, ShardShape { scene_rows: 0, query_rows: 2, horizon: 3 })).unwrap(), clips);
    }

    /// Arrays that break the schema panicked `score` (an index past a short array, a count past
    /// its rows) or were read as something else; each is refused on one line naming the array
    /// (the multi-line header error found by shard_fuzz.rs, the rest writing it).
    #[test]
    fn a_shard_whose_arrays_break_the_schema_is_refused_naming_the_array() {
        let good = shard_bytes(&[sample_clip(1, 12, 6), sample_clip(2, 7, 3)], ShardShape { scene_rows: 12, query_rows: 6, horizon: 3 });
        let arrays = entries(&good);
        let with = |name: &str, edit: &dyn Fn(&[u8]) -> Vec<u8>| {
            let edited: Vec<(String, Vec<u8>)> =
                arrays.iter().map(|(n, b)| (n.clone(), if n == name { edit(b) } else { b.clone() })).collect();
            read(&rezip(&edited)).unwrap_err().to_string()
        };
        // The npy header (version 1: its length in bytes 8 and 9) with `from` made `to`.
        let header = |from: &'static str, to: &'static str| {
            move |b: &[u8]| {
                let len = usize::from(u16::from_le_bytes([b[8], b[9]]));
                let text = std::str::from_utf8(&b[10..10 + len]).unwrap().replacen(from, to, 1);
                [&b[..8], &(text.len() as u16).to_le_bytes()[..], text.as_bytes(), &b[10 + len..]].concat()
            }
        };
        for (name, from, to, expect) in [
            // numpy's header parser reports on several lines; the first is kept.
            ("scene_count.npy", "'descr'", "'descr&", "s.npz: scene_count.npy: could not parse Python expression: syntax error:"),
            ("task.npy", "<U9", "|S9", "s.npz: task.npy: dtype |S9, expected <UN"),
            ("task.npy", "<U9", "<U99999999", "s.npz: task.npy: dtype <U99999999"),
            ("scene_count.npy", "(2, )", "(((((((2, )))))))", "s.npz: scene_count.npy: a header nested deeper than 4 brackets"),
            ("query_label.npy", "(2, 6, )", "(3, 4, )", "s.npz: query_label.npy: shape [3, 4], expected [2, 6]"),
        ] {
            let e = with(name, &header(from, to));
            assert!(e.starts_with(expect) && !e.contains('\n'), "{name} {to}: {e}");
        }
        // Counts past their rows, labels outside the codes, and NaN.
        let set = |at: usize, v: Vec<u8>| {
            move |b: &[u8]| {
                let mut b = b.to_vec();
                let start = b.len() - at;
                b[start..start + v.len()].copy_from_slice(&v);
                b
            }
        };
        let e = with("scene_count.npy", &set(8, 13i32.to_le_bytes().to_vec()));
        assert!(e.starts_with("s.npz: scene_count.npy: clip 0 counts 13, outside 0..=12"), "{e}");
        let e = with("query_label.npy", &set(12, vec![7]));
        assert!(e.starts_with("s.npz: query_label.npy: clip 0 has the label 7"), "{e}");
        let e = with("query_label.npy", &set(12, vec![PointClass::Embodiment.code()]));
        assert!(e.starts_with("s.npz: query_label.npy: clip 0 has the label 4, not one of [0, 1, 2, 3]"), "{e}");
        let e = with("flow.npy", &set(4, f32::NAN.to_le_bytes().to_vec()));
        assert!(e.starts_with("s.npz: flow.npy: clip 1 holds a value that is not finite"), "{e}");
    }

    #[test]
    fn a_shard_reads_back_as_written_and_rewrites_to_the_same_bytes() {
        let dir = std::env::temp_dir().join(format!("flowbench-shard-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let shape = ShardShape { scene_rows: 12, query_rows: 6, horizon: 3 };
        let clips = vec![sample_clip(1, 12, 6), sample_clip(2, 7, 3)];
        let (a, b) = (dir.join("a.npz"), dir.join("b.npz"));
        write_shard(&a, &clips, shape).unwrap();
        write_shard(&b, &clips, shape).unwrap();
        assert_eq!(read_shard(&a).unwrap(), clips);
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
        assert!(!a.with_extension("npz.part").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
