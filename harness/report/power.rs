//! The power note: the smallest drop in success that a comparison of this size could detect.
//!
//! Computed for the best case, so it is a floor on what a gate can catch, not a promise: every
//! changed episode goes one way (B fails where A succeeded, never the reverse) and, unpaired, the
//! baseline stands at n/n. Any pair that goes the other way, or a baseline below 100%, needs a
//! larger drop. With a family of k tests corrected by Holm, a single task's drop is detectable
//! only if its own p-value is ≤ α/k, Holm's first threshold.

use crate::report::fisher::{fisher_one_sided_lower, fisher_two_sided};
use crate::report::mcnemar::{mcnemar_one_sided_worse, mcnemar_two_sided};

/// Which alternative a test takes: "B is worse" (the gate) or "B differs" (compare's flags).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sides {
    One,
    Two,
}

impl Sides {
    pub fn as_str(self) -> &'static str {
        match self {
            Sides::One => "one-sided",
            Sides::Two => "two-sided",
        }
    }
}

/// The smallest number of discordant pairs `d ≤ n`, all one way (b = d, c = 0), at which the exact
/// McNemar test on `n` paired trials gives `p ≤ alpha / tests`: one-sided `2^-d`, two-sided
/// `2 · 2^-d`. `None` when even `d = n` is not enough. The drop in points is `100 · d / n`.
///
/// At α = 0.05 that is 5 pairs one-sided and 6 two-sided for one test (docs/statistics.md), and 9 and
/// 10 with Holm over 18 tasks.
pub fn min_detectable_drop_paired(n: u64, alpha: f64, tests: usize, sides: Sides) -> Option<u64> {
    let level = alpha / tests.max(1) as f64;
    (1..=n).find(|&d| {
        let p = match sides {
            Sides::One => mcnemar_one_sided_worse(d, 0),
            Sides::Two => mcnemar_two_sided(d, 0),
        };
        p <= level
    })
}

/// The smallest number of B's failures `j ≤ n_b` at which Fisher's exact test ([`fisher_two_sided`],
/// or [`fisher_one_sided_lower`] for "B is lower") between A at `n_a/n_a` and B at
/// `(n_b − j)/n_b` gives `p ≤ alpha / tests`. `None` when even `j = n_b` is not enough. The drop
/// in points is `100 · j / n_b`.
pub fn min_detectable_drop_unpaired(n_a: u64, n_b: u64, alpha: f64, tests: usize, sides: Sides) -> Option<u64> {
    let level = alpha / tests.max(1) as f64;
    (1..=n_b).find(|&j| {
        let p = match sides {
            Sides::One => fisher_one_sided_lower(n_b - j, n_b, n_a, n_a),
            Sides::Two => fisher_two_sided(n_b - j, n_b, n_a, n_a),
        };
        p <= level
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paired_matches_the_design_figures() {
        // docs/statistics.md: with 10 trials McNemar needs ≥ 5 (one-sided) / 6 (two-sided) pairs one way.
        assert_eq!(min_detectable_drop_paired(10, 0.05, 1, Sides::One), Some(5));
        assert_eq!(min_detectable_drop_paired(10, 0.05, 1, Sides::Two), Some(6));
        // Holm over 18 tasks: 2^-9 · 18 = 0.035 ≤ 0.05 < 2^-8 · 18.
        assert_eq!(min_detectable_drop_paired(10, 0.05, 18, Sides::One), Some(9));
        assert_eq!(min_detectable_drop_paired(10, 0.05, 18, Sides::Two), Some(10));
        // Too few trials for anything.
        assert_eq!(min_detectable_drop_paired(4, 0.05, 1, Sides::One), None);
        assert_eq!(min_detectable_drop_paired(8, 0.05, 18, Sides::One), None);
        assert_eq!(min_detectable_drop_paired(0, 0.05, 1, Sides::One), None);
        // Pooled over 180 pairs the count does not grow with n, so the drop in points shrinks.
        assert_eq!(min_detectable_drop_paired(180, 0.05, 1, Sides::One), Some(5));
        // tests = 0 behaves as one test.
        assert_eq!(min_detectable_drop_paired(10, 0.05, 0, Sides::One), Some(5));
    }

    #[test]
    fn unpaired_is_the_first_drop_below_the_level() {
        // 10/10 vs 6/10: Fisher's p = C(16,6) / C(20,10) = 0.043; 7/10 gives 0.105. Paired, the same 4
        // pairs give only 2^-4: McNemar conditions on the discordant pairs alone.
        assert_eq!(min_detectable_drop_unpaired(10, 10, 0.05, 1, Sides::One), Some(4));
        assert!(fisher_one_sided_lower(6, 10, 10, 10) <= 0.05 && fisher_one_sided_lower(7, 10, 10, 10) > 0.05);
        // Two-sided doubles the tail: 10/10 vs 5/10 is 2 · C(15,5) / C(20,10) = 0.033.
        assert_eq!(min_detectable_drop_unpaired(10, 10, 0.05, 1, Sides::Two), Some(5));
        // Holm over 18: 0.05/18 = 0.0028; 3/10 gives C(13,3) / C(20,10) = 0.0015, 4/10 0.0054.
        assert_eq!(min_detectable_drop_unpaired(10, 10, 0.05, 18, Sides::One), Some(7));
        assert_eq!(min_detectable_drop_unpaired(2, 2, 0.05, 18, Sides::Two), None);
    }
}
