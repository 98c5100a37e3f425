//! What Ctrl-C prints: a run stopped by SIGINT keeps every episode already recorded (each is
//! flushed as it ends), so the handler only removes the run's lock file, says how to continue,
//! then exits 130 as a shell expects. The workers are in the terminal's process group and get the signal themselves.

use std::path::Path;
use std::sync::atomic::{AtomicPtr, AtomicUsize, Ordering};

use crate::caller::{shell_word, Caller};

/// The message the handler writes, leaked once so the handler reads it without allocating.
static MESSAGE: AtomicPtr<u8> = AtomicPtr::new(std::ptr::null_mut());
static MESSAGE_LEN: AtomicUsize = AtomicUsize::new(0);

/// On SIGINT (and SIGTERM), print `message` on stderr and exit 130. Called again, the message
/// is replaced.
pub fn on_interrupt(message: String) {
    let bytes: &'static mut [u8] = Box::leak(format!("\n{message}\n").into_bytes().into_boxed_slice());
    MESSAGE_LEN.store(0, Ordering::SeqCst);
    MESSAGE.store(bytes.as_mut_ptr(), Ordering::SeqCst);
    MESSAGE_LEN.store(bytes.len(), Ordering::SeqCst);
    let handler = interrupted as extern "C" fn(libc::c_int);
    // SAFETY: the handler makes only async-signal-safe calls (write, _exit).
    unsafe {
        libc::signal(libc::SIGINT, handler as libc::sighandler_t);
        libc::signal(libc::SIGTERM, handler as libc::sighandler_t);
    }
}

extern "C" fn interrupted(_: libc::c_int) {
    // `_exit` runs no destructor: the run's lock file is removed here (the kernel drops the lock).
    flowbench::results::store::unlink_held_lock();
    let (ptr, len) = (MESSAGE.load(Ordering::SeqCst), MESSAGE_LEN.load(Ordering::SeqCst));
    // SAFETY: ptr and len describe the leaked message (len 0 while it is being replaced).
    unsafe {
        if !ptr.is_null() && len > 0 {
            libc::write(libc::STDERR_FILENO, ptr.cast(), len);
        }
        libc::_exit(130);
    }
}

/// How to continue the run in `dir`, in the words of whoever started it (`caller`): this
/// executable as it was typed, `run --resume DIR`, or the Python call.
pub fn resume_hint(dir: &Path, caller: Caller) -> String {
    format!(
        "interrupted: the episodes recorded so far are kept in {}; continue the run with\n  {}",
        dir.display(),
        caller.resume_command(&program(), dir)
    )
}

/// How to continue a sweep: the same command again (finished points are skipped, a point
/// stopped halfway resumes).
pub fn rerun_hint() -> String {
    let words: Vec<String> = std::env::args().map(|a| shell_word(&a)).collect();
    format!("interrupted: finished points and recorded episodes are kept; continue the sweep with the same command\n  {}", words.join(" "))
}

fn program() -> String {
    std::env::args().next().unwrap_or_else(|| "flowbench".into())
}
