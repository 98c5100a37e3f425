//! The worker's use of glibc's allocator: few arenas, and free pages handed back after each
//! episode, so a worker's resident memory stays flat over hundreds of episodes.
//!
//! glibc gives each thread that allocates while another holds the lock an arena of its own, up to
//! 8 per core. A SAPIEN worker's threads (the renderer's llvmpipe threads, PhysX's and Mesa's)
//! each filled an arena of their own to about 47 MB and kept it: a staircase of about 20 MB steps
//! at random episodes, +16 % over a 300-episode soak with no object leaked. With two arenas the
//! same episodes (bit for bit) stay within 557–580 MB (results/soak/).

/// The most arenas a worker's allocator makes: the machine's two cores' worth of concurrency,
/// which the worker's few allocating threads do not contend past.
pub const WORKER_ARENAS: i32 = 2;

/// Caps the allocator's arenas. Call it first thing in a worker, before its threads start: glibc
/// fixes the cap the first time a thread needs a new arena.
pub fn limit_arenas(most: i32) {
    // SAFETY: mallopt only sets a parameter of the allocator.
    unsafe {
        libc::mallopt(libc::M_ARENA_MAX, most);
    }
}

/// Hands the allocator's free pages back to the system, in every arena. An episode's scene (for
/// MuJoCo, hundreds of MB of Panda meshes in the compiler's copies) is freed by now, and without
/// this the next compile raises the peak on top of a fragmented heap.
pub fn give_back_free_memory() {
    // SAFETY: malloc_trim only releases free memory.
    unsafe {
        libc::malloc_trim(0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::process::Command;
    use std::sync::{Arc, Barrier};

    const PROBE: &str = "run::malloc::tests::arena_probe";

    /// Run alone in a fresh process (the test below starts it): threads that allocate at the
    /// same time, then glibc's per-arena statistics on stderr.
    #[test]
    #[ignore = "started by arenas_are_capped_in_a_fresh_process"]
    fn arena_probe() {
        if let Some(most) = std::env::var("FLOWBENCH_ARENA_PROBE").ok().and_then(|v| v.parse().ok()) {
            limit_arenas(most);
        }
        let threads = 8;
        let barrier = Arc::new(Barrier::new(threads));
        let held: Vec<_> = (0..threads)
            .map(|_| {
                let barrier = barrier.clone();
                std::thread::spawn(move || {
                    barrier.wait();
                    let blocks: Vec<Vec<u8>> = (0..64).map(|i| vec![i as u8; 4096]).collect();
                    barrier.wait();
                    blocks.len()
                })
            })
            .collect();
        for h in held {
            h.join().unwrap();
        }
        // SAFETY: malloc_stats only prints the allocator's statistics.
        unsafe { libc::malloc_stats() };
    }

    fn arenas_in_a_fresh_process(cap: Option<i32>) -> usize {
        let mut cmd = Command::new(std::env::current_exe().unwrap());
        cmd.args(["--exact", PROBE, "--ignored", "--test-threads=1"]);
        match cap {
            Some(most) => cmd.env("FLOWBENCH_ARENA_PROBE", most.to_string()),
            None => cmd.env_remove("FLOWBENCH_ARENA_PROBE"),
        };
        let out = cmd.env_remove("MALLOC_ARENA_MAX").env_remove("GLIBC_TUNABLES").output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stderr).lines().filter(|l| l.starts_with("Arena ")).count()
    }

    #[test]
    fn arenas_are_capped_in_a_fresh_process() {
        let uncapped = arenas_in_a_fresh_process(None);
        assert!(uncapped > WORKER_ARENAS as usize, "8 threads allocating at once made only {uncapped} arenas");
        assert_eq!(arenas_in_a_fresh_process(Some(WORKER_ARENAS)), WORKER_ARENAS as usize);
    }
}
