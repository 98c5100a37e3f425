//! What processes cost the machine in CPU time: a run's workers, for the run's outcome line and
//! `flowbench perf`, and a worker's own episode, for the engine-counts study
//! (`episode::engine_counts`); and what one child's peak memory was (the template pre-pass's,
//! `sim::mujoco::prepass`). None of it is a result: it is not recorded in the run's directory.

use std::os::unix::process::ExitStatusExt;
use std::process::{Child, ExitStatus};

/// CPU seconds (user + system) of this process's waited-for children so far.
pub fn children_cpu_s() -> f64 {
    cpu_s(libc::RUSAGE_CHILDREN)
}

/// CPU seconds (user + system) of this process, all its threads, so far.
pub fn own_cpu_s() -> f64 {
    cpu_s(libc::RUSAGE_SELF)
}

fn cpu_s(who: libc::c_int) -> f64 {
    // SAFETY: getrusage fills the struct it is given.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(who, &mut u) } != 0 {
        return 0.0;
    }
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    secs(u.ru_utime) + secs(u.ru_stime)
}

/// Waits for `child` to end: its exit status (None: it could not be waited for) and its peak
/// resident memory, kB (the kernel's `ru_maxrss` of that child alone, which `Child::wait` drops).
pub fn wait_with_peak_rss(child: &mut Child) -> (Option<ExitStatus>, u64) {
    let mut status: libc::c_int = 0;
    // SAFETY: wait4 fills the status and the struct it is given; the pid is this process's child.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut u) };
    if pid <= 0 {
        return (None, 0);
    }
    (Some(ExitStatus::from_raw(status)), u.ru_maxrss.max(0) as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_childs_peak_is_its_own() {
        // A shell that holds about 64 MB: its peak is at least that, and well below twice.
        let mut child = std::process::Command::new("sh")
            .args(["-c", "x=$(head -c 67108864 /dev/zero | tr '\\0' a); echo ${#x} >/dev/null"])
            .spawn()
            .unwrap();
        let (status, peak_kb) = wait_with_peak_rss(&mut child);
        assert!(status.unwrap().success());
        assert!(peak_kb > 60 * 1024, "{peak_kb} kB");
    }
}
