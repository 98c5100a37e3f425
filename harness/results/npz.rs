//! npz archives as `numpy.savez` writes them: npy arrays (strings as `<U`) in a stored zip with a
//! fixed timestamp, so equal arrays give equal bytes. The dataset's shards (`dataset::shard`) and
//! `flowbench observe`'s first model call are written with it.

use std::fs::File;
use std::io::{self, BufWriter, Seek, Write};
use std::path::Path;

use npyz::{AutoSerialize, DType, Serialize, TypeStr, WriterBuilder};
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

/// The archive an npz is written into.
pub type Npz = ZipWriter<Latched<BufWriter<File>>>;

/// How every entry is stored: uncompressed, with a fixed time, so equal arrays give equal bytes.
pub fn entry_options() -> SimpleFileOptions {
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

pub fn plain<T: AutoSerialize>(
    zip: &mut ZipWriter<impl Write + Seek>,
    name: &str,
    shape: &[usize],
    values: impl IntoIterator<Item = T>,
) -> io::Result<()> {
    put(zip, name, T::default_dtype(), shape, values)
}

/// A 1-d array of strings as numpy's `<U{n}`, n the longest.
pub fn strings(zip: &mut ZipWriter<impl Write + Seek>, name: &str, values: &[&str]) -> io::Result<()> {
    text(zip, name, values, &[values.len() as u64])
}

/// One string as a 0-d `<U{n}` array (`str(npz[name])` in numpy).
pub fn string(zip: &mut ZipWriter<impl Write + Seek>, name: &str, value: &str) -> io::Result<()> {
    text(zip, name, &[value], &[])
}

fn text(zip: &mut ZipWriter<impl Write + Seek>, name: &str, values: &[&str], shape: &[u64]) -> io::Result<()> {
    let n = values.iter().map(|s| s.chars().count()).max().unwrap_or(0).max(1);
    let dtype = DType::new_scalar(format!("<U{n}").parse::<TypeStr>().map_err(io::Error::other)?);
    zip.start_file(format!("{name}.npy"), entry_options())?;
    let mut w = npyz::WriteOptions::<str>::new().dtype(dtype).shape(shape).writer(&mut *zip).begin_nd()?;
    for s in values {
        w.push(*s)?;
    }
    w.finish()
}

/// A writer that, after its first error, takes and drops everything it is given, keeping the
/// positions a file would have: a `ZipWriter` dropped after a failed write would otherwise try to
/// finish its archive once more and print that second failure to stderr itself. The first error
/// is the one returned.
pub struct Latched<W> {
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

/// Writes the archive `arrays` fills to `path` through a temporary file (`path` with `.part`
/// after its extension) renamed into place, so a killed writer never leaves a partial archive
/// under the final name; a write that fails (a full disk) removes the temporary file and returns
/// the first error only.
pub fn write_npz(path: &Path, arrays: impl FnOnce(&mut Npz) -> io::Result<()>) -> io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".part");
    let tmp = std::path::PathBuf::from(tmp);
    let write = || -> io::Result<()> {
        let file = File::create(&tmp)?;
        let mut zip = ZipWriter::new(Latched::new(BufWriter::new(file)));
        arrays(&mut zip)?;
        let mut inner = zip.finish().map_err(io::Error::other)?;
        inner.flush()?;
        inner.inner.into_inner().map_err(|e| e.into_error())?.sync_data()
    };
    if let Err(e) = write() {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    std::fs::rename(&tmp, path)
}
