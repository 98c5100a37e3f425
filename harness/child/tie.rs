//! A child that cannot outlive its parent: the kernel sends it SIGKILL when the thread that
//! started it ends (`PR_SET_PDEATHSIG`), so a `kill -9` of the harness leaves nothing running.

use std::os::unix::process::CommandExt;
use std::process::Command;

/// Sets `cmd` up so that its process is killed when the calling thread ends, and ends at once if
/// its parent is already gone when it starts (the parent died between fork and exec). The
/// calling thread must live as long as the child is wanted: the kernel watches the thread, not
/// the process.
pub fn die_with_spawner(cmd: &mut Command) -> &mut Command {
    let parent = std::process::id();
    // SAFETY: die_with_parent makes only async-signal-safe calls (prctl, getppid, _exit), as
    // the code between fork and exec must.
    unsafe {
        cmd.pre_exec(move || {
            die_with_parent(parent);
            Ok(())
        });
    }
    cmd
}

/// The same from inside the child, first thing, for a process whose parent cannot set it up
/// (`flowbench slot`, started by a Ray task's Python): `parent` is the pid it was given.
pub fn die_with_parent(parent: u32) {
    // SAFETY: prctl and getppid have no memory effects.
    unsafe {
        libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
        if libc::getppid() as u32 != parent {
            libc::_exit(1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    fn gone(pid: u32) -> bool {
        // A killed, unreaped child is a zombie: its state letter is Z.
        match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
            Ok(stat) => stat.rsplit(')').next().is_some_and(|rest| rest.trim_start().starts_with('Z')),
            Err(_) => true,
        }
    }

    #[test]
    fn a_tied_child_dies_with_the_thread_that_started_it() {
        let pid = std::thread::spawn(|| die_with_spawner(Command::new("sleep").arg("60")).spawn().expect("sleep starts").id())
            .join()
            .expect("the spawning thread ends");
        let until = Instant::now() + Duration::from_secs(10);
        while !gone(pid) && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(20));
        }
        assert!(gone(pid), "the child {pid} outlived the thread that started it");
    }

    #[test]
    fn an_untied_child_outlives_it() {
        // The control: without the tie, the same child runs on.
        let mut child = std::thread::spawn(|| Command::new("sleep").arg("60").spawn().expect("sleep starts")).join().unwrap();
        std::thread::sleep(Duration::from_millis(300));
        assert!(!gone(child.id()));
        let _ = child.kill();
        let _ = child.wait();
    }
}
