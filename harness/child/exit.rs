//! A child process's end in words, for the records and messages that name it.

use std::os::unix::process::ExitStatusExt;
use std::process::ExitStatus;

/// "killed by signal 11 (SIGSEGV)", "exited with status 3": deterministic, for the record.
pub fn describe_exit(status: Option<ExitStatus>) -> String {
    let Some(status) = status else { return "vanished".into() };
    if let Some(sig) = status.signal() {
        let name = match sig {
            libc::SIGABRT => " (SIGABRT)",
            libc::SIGSEGV => " (SIGSEGV)",
            libc::SIGBUS => " (SIGBUS)",
            libc::SIGFPE => " (SIGFPE)",
            libc::SIGILL => " (SIGILL)",
            libc::SIGKILL => " (SIGKILL)",
            libc::SIGTERM => " (SIGTERM)",
            _ => "",
        };
        return format!("was killed by signal {sig}{name}");
    }
    match status.code() {
        Some(c) => format!("exited with status {c}"),
        None => "ended".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exits_and_signals_are_named() {
        assert_eq!(describe_exit(None), "vanished");
        // A wait status: the exit code in the second byte, a signal in the low seven bits.
        assert_eq!(describe_exit(Some(ExitStatus::from_raw(3 << 8))), "exited with status 3");
        assert_eq!(describe_exit(Some(ExitStatus::from_raw(libc::SIGSEGV))), "was killed by signal 11 (SIGSEGV)");
        assert_eq!(describe_exit(Some(ExitStatus::from_raw(libc::SIGUSR1))), "was killed by signal 10");
    }
}
