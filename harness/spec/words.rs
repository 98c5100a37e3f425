//! Counts in words: "1 trial", "2 trials", for every message and table that counts something.

/// `n` and `noun`, the noun plural unless `n` is 1 (every noun counted here takes an `s`).
pub fn count(n: impl Into<u64>, noun: &str) -> String {
    let n = n.into();
    format!("{n} {noun}{}", if n == 1 { "" } else { "s" })
}

/// `text` as one line of a message: its newlines, tabs and other control characters written as
/// escapes (`\n`, `\t`, `\u{7f}`), the rest as it is. For text a message quotes from elsewhere
/// (a `--set` as typed, a key or id from a file, a plugin's exception), so that every message
/// stays one line whatever it quotes.
pub fn one_line(text: &str) -> std::borrow::Cow<'_, str> {
    if !text.chars().any(char::is_control) {
        return std::borrow::Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        match c {
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if c.is_control() => out.push_str(&format!("\\u{{{:x}}}", u32::from(c))),
            c => out.push(c),
        }
    }
    std::borrow::Cow::Owned(out)
}

#[cfg(test)]
mod tests {
    use super::{count, one_line};

    #[test]
    fn quoted_text_stays_on_one_line() {
        assert_eq!(one_line("policy.beta=1"), "policy.beta=1");
        assert_eq!(one_line("a\nb\tc\u{7f}é"), "a\\nb\\tc\\u{7f}é");
    }

    #[test]
    fn one_is_singular_and_every_other_count_plural() {
        assert_eq!(count(1u32, "trial"), "1 trial");
        assert_eq!(count(0u32, "task"), "0 tasks");
        assert_eq!(count(18usize as u64, "task"), "18 tasks");
    }
}
