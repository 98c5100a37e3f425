//! The reasons behind a run's (or a score's) model errors, as the command prints them: each
//! distinct message once, with how often it came and where first, so a broken plugin's error is
//! on the terminal and not only in episodes.jsonl.

use crate::spec::words::count;

/// How many distinct reasons are printed; the rest are counted.
pub const MAX_REASONS: usize = 3;

/// One distinct model-error message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Reason {
    pub message: String,
    /// How many episodes (or clips) ended with it.
    pub times: usize,
    /// Where it came first (`safe-open #0`).
    pub first: String,
}

/// The distinct messages of `errors` (where, message), in the order they first come.
pub fn distinct_reasons<'a>(errors: impl IntoIterator<Item = (String, &'a str)>) -> Vec<Reason> {
    let mut out: Vec<Reason> = Vec::new();
    for (at, message) in errors {
        match out.iter_mut().find(|r| r.message == message) {
            Some(r) => r.times += 1,
            None => out.push(Reason { message: message.to_string(), times: 1, first: at }),
        }
    }
    out
}

/// The lines a command prints: a head line counting `what` (`episode`, `clip`) out of `total`,
/// then the first [`MAX_REASONS`] reasons, then how many more there are and where they are all.
pub fn reason_lines(reasons: &[Reason], total: usize, what: &str, all_in: &str) -> Vec<String> {
    let errors: usize = reasons.iter().map(|r| r.times).sum();
    let mut lines = vec![format!("model_error in {errors} of {}; the reasons, first seen first:", count(total as u64, what))];
    for r in reasons.iter().take(MAX_REASONS) {
        lines.push(format!("  {}× {} (first: {})", r.times, r.message, r.first));
    }
    if reasons.len() > MAX_REASONS {
        let more = reasons.len() - MAX_REASONS;
        lines.push(format!("  and {}; every one is in {all_in}", count(more as u64, "more reason")));
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_message_is_listed_once_in_the_order_it_first_came() {
        let errors = [("a #0", "boom"), ("a #1", "bang"), ("b #0", "boom"), ("b #1", "boom")];
        let reasons = distinct_reasons(errors.iter().map(|(at, m)| (at.to_string(), *m)));
        assert_eq!(
            reasons,
            [
                Reason { message: "boom".into(), times: 3, first: "a #0".into() },
                Reason { message: "bang".into(), times: 1, first: "a #1".into() }
            ]
        );
        let lines = reason_lines(&reasons, 10, "episode", "episodes.jsonl");
        assert_eq!(
            lines,
            ["model_error in 4 of 10 episodes; the reasons, first seen first:", "  3× boom (first: a #0)", "  1× bang (first: a #1)"]
        );
    }

    #[test]
    fn past_the_first_few_reasons_the_rest_are_counted() {
        let messages = ["m1", "m2", "m3", "m4", "m5"];
        let reasons = distinct_reasons(messages.iter().enumerate().map(|(i, m)| (format!("t #{i}"), *m)));
        let lines = reason_lines(&reasons, 5, "clip", "score.json");
        assert_eq!(lines.len(), 1 + MAX_REASONS + 1);
        assert_eq!(lines.last().unwrap(), "  and 2 more reasons; every one is in score.json");
    }
}
