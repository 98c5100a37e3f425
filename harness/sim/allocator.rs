//! The allocator settings of a process that runs engines. Every policy step allocates and frees
//! buffers of 1–6 MB: the frame's depth and labels, the back-projected cloud, numpy's arrays.
//! With its default, adaptive thresholds glibc's malloc gives such memory back to the system
//! (unmapping a block, or trimming the heap's top), so each step page-faults and zeroes it again:
//! the kernel was about a tenth of a null episode's profile. Fixed thresholds keep freed buffers in
//! the heap for the next step. Three null MuJoCo episodes in one worker, before and after
//! alternately, three times: CPU 12.7 → 12.0 s (system time 1.6 → 1.0 s), medians; peak RSS 8 MB
//! higher.

/// Larger blocks are still mapped (glibc's ceiling for this threshold: 32 MB on 64-bit).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const MMAP_THRESHOLD: libc::c_int = 32 << 20;
/// Free memory at the heap's top beyond this goes back to the system.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const TRIM_THRESHOLD: libc::c_int = 128 << 20;

/// Sets the thresholds; a no-op where the C library is not glibc. Results never depend on it.
pub(crate) fn keep_freed_buffers() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes malloc's tuning parameters; it is safe to call at any time.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD);
        libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_THRESHOLD);
    }
}
