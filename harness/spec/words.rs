//! Counts in words: "1 trial", "2 trials", for every message and table that counts something.

/// `n` and `noun`, the noun plural unless `n` is 1 (every noun counted here takes an `s`).
pub fn count(n: impl Into<u64>, noun: &str) -> String {
    let n = n.into();
    format!("{n} {noun}{}", if n == 1 { "" } else { "s" })
}

#[cfg(test)]
mod tests {
    use super::count;

    #[test]
    fn one_is_singular_and_every_other_count_plural() {
        assert_eq!(count(1u32, "trial"), "1 trial");
        assert_eq!(count(0u32, "task"), "0 tasks");
        assert_eq!(count(18usize as u64, "task"), "18 tasks");
    }
}
