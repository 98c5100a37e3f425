//! A sealed plugin's child process (`sealed.rs`): started on a Python with its stdio piped, read
//! and written against one deadline at a time while its memory is watched, and ended with what
//! became of it.

use std::io::{self, Read, Write};
use std::os::fd::{AsRawFd, RawFd};
use std::path::Path;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::time::{Duration, Instant};

use serde::Serialize;

use super::error::Fate;
use super::pipe_message::{read_message, write_message, Array, ArrayHead, PipeMessageError};
use super::wire::{parse_reply, ChildReply};
use crate::child::die_with_spawner;

/// The thread-count variables a sealed plugin's process gets set to 1 (unless already set).
const SINGLE_THREAD_VARS: [&str; 3] = ["OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"];

/// How often a parent waiting on its child looks at the child's memory.
const MEMORY_CHECK: Duration = Duration::from_millis(50);

/// The child a parent waits on, and the most memory it may use.
#[derive(Clone, Copy)]
struct Watch {
    pid: u32,
    /// `flow.sealed_memory_mb`.
    limit_mb: u64,
}

impl Watch {
    /// `OutOfMemory` when the child's resident set has grown past the limit.
    fn check(self) -> io::Result<()> {
        match resident_kb(self.pid) {
            Some(kb) if kb > self.limit_mb * 1024 => Err(io::Error::new(
                io::ErrorKind::OutOfMemory,
                format!("it grew past {} MB resident, flow.sealed_memory_mb", self.limit_mb),
            )),
            _ => Ok(()),
        }
    }
}

/// The resident set of the process `pid` (`VmRSS`), kB; `None` when it is gone.
fn resident_kb(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Waits until `fd` is ready for `events` (or hung up), or the deadline passes (`TimedOut`), or
/// the watched child grows past its memory limit (`OutOfMemory`; looked at every
/// [`MEMORY_CHECK`]).
fn ready(fd: RawFd, events: libc::c_short, deadline: Instant, watch: Watch) -> io::Result<()> {
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(io::ErrorKind::TimedOut.into());
        }
        watch.check()?;
        let mut p = libc::pollfd { fd, events, revents: 0 };
        let ms = left.min(MEMORY_CHECK).as_millis().clamp(1, i32::MAX as u128) as i32;
        // SAFETY: one pollfd on the stack, on a descriptor this process owns.
        match unsafe { libc::poll(&mut p, 1, ms) } {
            n if n > 0 => return Ok(()),
            0 => {}
            _ => {
                let e = io::Error::last_os_error();
                if e.kind() != io::ErrorKind::Interrupted {
                    return Err(e);
                }
            }
        }
    }
}

/// The child's stdin and stdout, read and written against one deadline at a time.
struct Pipe {
    to: ChildStdin,
    from: ChildStdout,
    deadline: Instant,
    watch: Watch,
}

impl Read for Pipe {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        ready(self.from.as_raw_fd(), libc::POLLIN, self.deadline, self.watch)?;
        self.from.read(buf)
    }
}

impl Write for Pipe {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        loop {
            ready(self.to.as_raw_fd(), libc::POLLOUT, self.deadline, self.watch)?;
            // Non-blocking (set at spawn): a child that stops reading cannot stall the worker.
            match self.to.write(buf) {
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => continue,
                r => return r,
            }
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        self.to.flush()
    }
}

/// A running child with its pipe.
pub(super) struct Live {
    process: Child,
    pipe: Pipe,
}

impl Live {
    /// `python` on `script`, its stdio piped, its stderr the worker's, killed past `memory_mb`
    /// resident while its parent waits on it.
    pub(super) fn spawn(python: &Path, script: &Path, memory_mb: u64) -> io::Result<Self> {
        let mut cmd = Command::new(python);
        cmd.arg(script).stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::inherit());
        // One BLAS / OpenMP thread per plugin unless the user says otherwise: every worker has a
        // plugin of its own, so threads would only fight over the cores (on a loaded 2-core
        // machine a numpy model ran 10× slower with two), and a fixed count keeps the
        // arithmetic the same whatever `--jobs` is.
        for var in SINGLE_THREAD_VARS {
            if std::env::var_os(var).is_none() {
                cmd.env(var, "1");
            }
        }
        // Killed when the thread that spawned it ends: the worker's main thread, its whole life.
        die_with_spawner(&mut cmd);
        let mut process = cmd.spawn()?;
        let (to, from) = (process.stdin.take().expect("piped"), process.stdout.take().expect("piped"));
        // SAFETY: fcntl on the parent's end of a pipe this process owns.
        unsafe {
            let fd = to.as_raw_fd();
            libc::fcntl(fd, libc::F_SETFL, libc::fcntl(fd, libc::F_GETFL) | libc::O_NONBLOCK);
        }
        let watch = Watch { pid: process.id(), limit_mb: memory_mb };
        Ok(Live { process, pipe: Pipe { to, from, deadline: Instant::now(), watch } })
    }

    /// The child's process id.
    #[cfg(test)]
    pub(super) fn pid(&self) -> u32 {
        self.process.id()
    }

    /// Sends one message and reads the answer, both before `deadline`.
    pub(super) fn exchange(
        &mut self,
        header: &impl Serialize,
        arrays: &[(ArrayHead, &[u8])],
        deadline: Instant,
    ) -> Result<(ChildReply, Vec<Array>), PipeMessageError> {
        self.pipe.deadline = deadline;
        write_message(&mut self.pipe, header, arrays)?;
        let (header, arrays) = read_message(&mut self.pipe)?;
        Ok((parse_reply(header)?, arrays))
    }

    /// Ends the child after `e` and says what happened to it. A closed pipe means the child is
    /// going: its exit status is waited for briefly, then it is killed regardless.
    pub(super) fn bury(mut self, e: &PipeMessageError) -> Fate {
        let closed = matches!(e, PipeMessageError::Io(io) if matches!(io.kind(), io::ErrorKind::UnexpectedEof | io::ErrorKind::BrokenPipe));
        let until = Instant::now() + Duration::from_secs(if closed { 2 } else { 0 });
        let status = loop {
            match self.process.try_wait() {
                Ok(Some(s)) => break Some(s),
                Ok(None) if Instant::now() < until => std::thread::sleep(Duration::from_millis(10)),
                _ => {
                    let _ = self.process.kill();
                    break None;
                }
            }
        };
        let _ = self.process.wait();
        match status {
            Some(s) => Fate::Exited(s),
            None => Fate::Killed { why: e.to_string() },
        }
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        let _ = self.process.kill();
        let _ = self.process.wait();
    }
}
