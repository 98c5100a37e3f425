//! A child's stderr, shown as it comes, with its last lines kept for the message when it dies.

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// How many of a child's last stderr lines a failure message quotes.
pub const KEPT_LINES: usize = 20;

/// The last [`KEPT_LINES`] lines of a relayed stderr, filled while the child runs.
#[derive(Clone, Default)]
pub struct StderrTail(Arc<Mutex<VecDeque<String>>>);

impl StderrTail {
    fn push(&self, line: String) {
        let mut t = self.0.lock().expect("the tail lock");
        t.push_back(line);
        if t.len() > KEPT_LINES {
            t.pop_front();
        }
    }

    /// The kept lines in one line, ` | ` between them.
    pub fn text(&self) -> String {
        // The reader may still be draining a dying process's last lines.
        std::thread::sleep(Duration::from_millis(50));
        self.0.lock().expect("the tail lock").iter().cloned().collect::<Vec<_>>().join(" | ")
    }
}

/// Reads `stderr` on a thread of its own until it closes (a full pipe would stall the child),
/// hands each line to `show`, and keeps the last ones.
pub fn relay_stderr(stderr: impl Read + Send + 'static, show: impl Fn(&str) + Send + 'static) -> StderrTail {
    let tail = StderrTail::default();
    let kept = tail.clone();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines() {
            let Ok(line) = line else { break };
            show(&line);
            kept.push(line);
        }
    });
    tail
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;
    use std::sync::mpsc::channel;

    #[test]
    fn every_line_is_shown_and_the_last_ones_are_kept() {
        let text: String = (0..KEPT_LINES + 5).map(|i| format!("line {i}\n")).collect();
        let (tx, rx) = channel();
        let tail = relay_stderr(Cursor::new(text.into_bytes()), move |l| tx.send(l.to_string()).unwrap());
        let shown: Vec<String> = rx.iter().collect();
        assert_eq!(shown.len(), KEPT_LINES + 5);
        let kept = tail.text();
        assert!(kept.starts_with("line 5 | line 6"), "{kept}");
        assert!(kept.ends_with(&format!("line {}", KEPT_LINES + 4)), "{kept}");
        assert_eq!(kept.matches(" | ").count(), KEPT_LINES - 1);
    }
}
