//! What processes cost the machine in CPU time: a run's workers, for the run's outcome line and
//! `flowbench perf`, and a worker's own episode, for the engine-counts study
//! (`episode::engine_counts`). Neither is a result: it is not recorded in the run's directory.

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
