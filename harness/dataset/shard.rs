//! A shard: up to `clips_per_shard` clips as one `.npz` that `numpy.load` opens, each array with a
//! leading clip axis, padded to the dataset's fixed row counts (docs/dataset.md lists the arrays).
//! Stored (uncompressed) zip entries with a fixed timestamp, so equal clips give equal bytes.

use std::fs::File;
use std::io::{self, BufWriter, Read, Seek, Write};
use std::path::Path;

use npyz::{AutoSerialize, DType, Deserialize, NpyFile, Serialize, TypeStr, WriterBuilder};
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipArchive, ZipWriter};

use super::schema::{Clip, PADDING};
use super::DatasetError;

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

fn entry_options() -> SimpleFileOptions {
    SimpleFileOptions::default()
        .compression_method(CompressionMethod::Stored)
        .last_modified_time(DateTime::default())
        .unix_permissions(0o644)
}

/// One array: `name.npy` in the archive, C order.
fn put<T, W>(zip: &mut ZipWriter<W>, name: &str, dtype: DType, shape: &[usize], values: impl IntoIterator<Item = T>) -> io::Result<()>
where
    T: Serialize,
    W: Write + Seek,
{
    zip.start_file(format!("{name}.npy"), entry_options())?;
    let shape: Vec<u64> = shape.iter().map(|&n| n as u64).collect();
    let mut w = npyz::WriteOptions::<T>::new().dtype(dtype).shape(&shape).writer(&mut *zip).begin_nd()?;
    w.extend(values)?;
    w.finish()
}

fn plain<T: AutoSerialize>(
    zip: &mut ZipWriter<impl Write + Seek>,
    name: &str,
    shape: &[usize],
    values: impl IntoIterator<Item = T>,
) -> io::Result<()> {
    put(zip, name, T::default_dtype(), shape, values)
}

/// A 1-d array of strings as numpy's `<U{n}`, n the longest.
fn strings(zip: &mut ZipWriter<impl Write + Seek>, name: &str, values: &[&str]) -> io::Result<()> {
    let n = values.iter().map(|s| s.chars().count()).max().unwrap_or(0).max(1);
    let dtype = DType::new_scalar(format!("<U{n}").parse::<TypeStr>().map_err(io::Error::other)?);
    zip.start_file(format!("{name}.npy"), entry_options())?;
    let mut w = npyz::WriteOptions::<str>::new().dtype(dtype).shape(&[values.len() as u64]).writer(&mut *zip).begin_nd()?;
    for s in values {
        w.push(*s)?;
    }
    w.finish()
}

/// Rows of `rows` padded with `pad` up to `n`, flattened.
fn padded<T: Copy, const K: usize>(rows: &[[T; K]], n: usize, pad: T) -> impl Iterator<Item = T> + '_ {
    (0..n).flat_map(move |i| rows.get(i).copied().unwrap_or([pad; K]))
}

/// Writes `clips` to `path` through a temporary file renamed into place, so a killed export
/// never leaves a partial shard under the final name; a write that fails (a full disk) removes
/// the temporary file and reports the first error only.
pub fn write_shard(path: &Path, clips: &[Clip], shape: ShardShape) -> Result<(), DatasetError> {
    let tmp = path.with_extension("npz.part");
    let io_err = |e: io::Error| DatasetError::Io { path: path.to_path_buf(), error: e };
    let write = || -> io::Result<()> {
        let file = File::create(&tmp)?;
        let mut zip = ZipWriter::new(Latched::new(BufWriter::new(file)));
        write_arrays(&mut zip, clips, shape)?;
        let mut inner = zip.finish().map_err(io::Error::other)?;
        inner.flush()?;
        inner.inner.into_inner().map_err(|e| e.into_error())?.sync_data()
    };
    if let Err(e) = write() {
        let _ = std::fs::remove_file(&tmp);
        return Err(io_err(e));
    }
    std::fs::rename(&tmp, path).map_err(io_err)
}

/// A writer that, after its first error, takes and drops everything it is given, keeping the
/// positions a file would have: a `ZipWriter` dropped after a failed write would otherwise try to
/// finish its archive once more and print that second failure to stderr itself. The first error
/// is the one returned.
struct Latched<W> {
    inner: W,
    failed: bool,
    /// The position and the length the stream has, as this writer has seen them.
    pos: u64,
    len: u64,
}

impl<W> Latched<W> {
    fn new(inner: W) -> Self {
        Self { inner, failed: false, pos: 0, len: 0 }
    }

    fn moved(&mut self, pos: u64) -> u64 {
        self.pos = pos;
        self.len = self.len.max(pos);
        pos
    }
}

impl<W: Write> Write for Latched<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if self.failed {
            self.moved(self.pos + buf.len() as u64);
            return Ok(buf.len());
        }
        let n = self.inner.write(buf).inspect_err(|_| self.failed = true)?;
        self.moved(self.pos + n as u64);
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        if self.failed {
            return Ok(());
        }
        self.inner.flush().inspect_err(|_| self.failed = true)
    }
}

impl<W: Seek> Seek for Latched<W> {
    fn seek(&mut self, to: io::SeekFrom) -> io::Result<u64> {
        if self.failed {
            let at = |base: u64, d: i64| base.checked_add_signed(d).ok_or_else(|| io::Error::from(io::ErrorKind::InvalidInput));
            let pos = match to {
                io::SeekFrom::Start(p) => p,
                io::SeekFrom::Current(d) => at(self.pos, d)?,
                io::SeekFrom::End(d) => at(self.len, d)?,
            };
            return Ok(self.moved(pos));
        }
        let pos = self.inner.seek(to).inspect_err(|_| self.failed = true)?;
        Ok(self.moved(pos))
    }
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

/// The arrays of an open shard, by name.
struct Arrays<R: Read + Seek> {
    zip: ZipArchive<R>,
}

impl<R: Read + Seek> Arrays<R> {
    fn get<T: Deserialize>(&mut self, name: &str) -> io::Result<(Vec<u64>, Vec<T>)> {
        let entry = self.zip.by_name(&format!("{name}.npy")).map_err(|e| io::Error::other(format!("{name}: {e}")))?;
        let npy = NpyFile::new(entry)?;
        let shape = npy.shape().to_vec();
        Ok((shape, npy.into_vec::<T>()?))
    }
}

/// Splits a flat C-order buffer into the clip axis's `count` slices.
fn per_clip<T: Clone>(flat: Vec<T>, count: usize) -> Vec<Vec<T>> {
    let n = flat.len() / count.max(1);
    flat.chunks(n.max(1)).map(<[T]>::to_vec).collect()
}

fn rows<const K: usize>(flat: &[f32], n: usize) -> Vec<[f32; K]> {
    flat.chunks(K).take(n).map(|r| std::array::from_fn(|j| r[j])).collect()
}

/// Reads every clip of the shard at `path`, dropping the padding.
pub fn read_shard(path: &Path) -> Result<Vec<Clip>, DatasetError> {
    let io_err = |e: io::Error| DatasetError::Io { path: path.to_path_buf(), error: e };
    let file = File::open(path).map_err(io_err)?;
    let zip = ZipArchive::new(io::BufReader::new(file)).map_err(|e| io_err(io::Error::other(e)))?;
    read_arrays(&mut Arrays { zip }).map_err(io_err)
}

// long: one line per array of the schema, in its order
fn read_arrays<R: Read + Seek>(a: &mut Arrays<R>) -> io::Result<Vec<Clip>> {
    let (shape, task) = a.get::<String>("task")?;
    let c = shape[0] as usize;
    let (_, instruction) = a.get::<String>("instruction")?;
    let (_, scene_count) = a.get::<i32>("scene_count")?;
    let (_, query_count) = a.get::<i32>("query_count")?;
    let scene = per_clip(a.get::<f32>("scene")?.1, c);
    let scene_label = per_clip(a.get::<u8>("scene_label")?.1, c);
    let query = per_clip(a.get::<f32>("query")?.1, c);
    let query_label = per_clip(a.get::<u8>("query_label")?.1, c);
    let (flow_shape, flow_flat) = a.get::<f32>("flow")?;
    let flow = per_clip(flow_flat, c);
    let t1 = flow_shape.get(2).copied().unwrap_or(1) as usize;
    let (_, seed) = a.get::<u64>("seed")?;
    let (_, view) = a.get::<u32>("view")?;
    let (_, progress) = a.get::<f32>("progress")?;
    let k = per_clip(a.get::<f32>("camera_K")?.1, c);
    let pose = per_clip(a.get::<f32>("camera_pose")?.1, c);
    let grasp = per_clip(a.get::<f32>("grasp_point")?.1, c);
    let inc = per_clip(a.get::<f64>("increments")?.1, c);
    let mut out = Vec::with_capacity(c);
    for i in 0..c {
        let (ns, nq) = (scene_count[i] as usize, query_count[i] as usize);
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
mod tests {
    use super::*;
    use crate::dataset::schema::PointClass;

    pub fn sample_clip(seed: u64, points: usize, queries: usize) -> Clip {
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
            query_label: (0..queries).map(|i| if i % 2 == 0 { 1 } else { 2 }).collect(),
            flow: (0..queries).map(|i| (0..4).map(|t| [f(i), f(t), 1.0]).collect()).collect(),
            camera_k: [[500.0, 0.0, 320.0], [0.0, 500.0, 180.0], [0.0, 0.0, 1.0]],
            camera_pose: [[1.0, 0.0, 0.0, 0.1], [0.0, 1.0, 0.0, 0.2], [0.0, 0.0, 1.0, 0.3], [0.0, 0.0, 0.0, 1.0]],
            grasp_point: [0.1, 0.2, 0.9],
            increments: vec![[[1.0, 0.0, 0.0, 0.01], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]; 3],
        }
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
