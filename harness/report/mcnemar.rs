//! The exact McNemar test for two runs on the same seeds: a binomial test on the discordant pairs.
//!
//! Two runs A and B on the same trial seeds are paired episode by episode (docs/conventions.md,
//! "Seeds and determinism"). Only the discordant pairs carry information: `b` = A succeeded and B failed,
//! `c` = A failed and B succeeded. With no difference between the runs each discordant pair goes
//! either way with probability 1/2, so `b ~ Bin(b + c, 1/2)`. Exact rather than the χ²
//! approximation, because benchmark cells have 10 trials and a handful of discordant pairs.

/// `P[X ≤ k]` for `X ~ Bin(n, 1/2)`; 1 when `k ≥ n`.
///
/// Up to 120 trials in integers, so the dyadic values of small cells come out exact (6 pairs one
/// way: 1/64, not 1/64 plus rounding); beyond, summed in log space, because `2^-n` underflows f64
/// past n ≈ 1074 and pooled runs can be that large.
pub fn binomial_half_cdf(k: u64, n: u64) -> f64 {
    if k >= n {
        return 1.0;
    }
    if n <= 120 {
        // C(120, 60) · 60 < 2^128: no step overflows.
        let (mut choose, mut sum) = (1_u128, 0_u128);
        for i in 0..=k {
            sum += choose;
            choose = choose * u128::from(n - i) / u128::from(i + 1);
        }
        return sum as f64 / 2f64.powi(n as i32);
    }
    let ln_half_n = -(n as f64) * std::f64::consts::LN_2;
    // ln C(n, i), updated by C(n, i+1) = C(n, i) · (n − i) / (i + 1).
    let mut ln_choose = 0.0_f64;
    let mut sum = 0.0_f64;
    for i in 0..=k {
        sum += (ln_choose + ln_half_n).exp();
        ln_choose += ((n - i) as f64).ln() - ((i + 1) as f64).ln();
    }
    sum.min(1.0)
}

/// The two-sided exact McNemar p-value, `min(1, 2 · P[X ≤ min(b, c)])` with `X ~ Bin(b + c, 1/2)`.
/// `b`: pairs where A succeeded and B failed; `c`: A failed and B succeeded. 1 with no
/// discordant pair.
pub fn mcnemar_two_sided(b: u64, c: u64) -> f64 {
    (2.0 * binomial_half_cdf(b.min(c), b + c)).min(1.0)
}

/// The one-sided exact McNemar p-value for "B is worse than A", `P[X ≥ b] = P[X ≤ c]` with
/// `X ~ Bin(b + c, 1/2)`; `b` and `c` as in [`mcnemar_two_sided`]. 1 with no discordant pair.
pub fn mcnemar_one_sided_worse(b: u64, c: u64) -> f64 {
    binomial_half_cdf(c, b + c)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.max(1e-300) + 1e-15
    }

    #[test]
    fn binomial_tail_known_values() {
        assert!(close(binomial_half_cdf(0, 6), 1.0 / 64.0));
        assert!(close(binomial_half_cdf(2, 10), 56.0 / 1024.0));
        assert!(close(binomial_half_cdf(5, 10), 638.0 / 1024.0));
        assert_eq!(binomial_half_cdf(10, 10), 1.0);
        assert_eq!(binomial_half_cdf(0, 0), 1.0);
        // The two ways agree where they meet, and far past 2^-1074 the log-space sum still gives
        // the half of a symmetric tail.
        assert!(close(binomial_half_cdf(60, 120), 0.5 + 0.5 * binomial_half_cdf_pmf(120, 60)));
        assert!(close(binomial_half_cdf(3, 121), binomial_half_cdf(3, 120) / 2.0 + binomial_half_cdf(2, 120) / 2.0));
        assert!((binomial_half_cdf(1499, 3000) + 0.5 * binomial_pmf_3000_1500() - 0.5).abs() < 1e-10);
        assert!(binomial_half_cdf(0, 2000) == 0.0);
    }

    /// C(n, k) / 2^n from the cdf's own differences.
    fn binomial_half_cdf_pmf(n: u64, k: u64) -> f64 {
        binomial_half_cdf(k, n) - binomial_half_cdf(k - 1, n)
    }

    /// C(3000, 1500) / 2^3000, by Stirling with its first corrections (relative error ~1e-13).
    fn binomial_pmf_3000_1500() -> f64 {
        let n = 3000.0_f64;
        (2.0 / (std::f64::consts::PI * n)).sqrt() * (1.0 - 1.0 / (4.0 * n) + 1.0 / (32.0 * n * n))
    }

    #[test]
    fn two_sided_known_values() {
        // Six discordant pairs all one way: the smallest count below 0.05 (docs/statistics.md).
        assert!(close(mcnemar_two_sided(6, 0), 0.03125));
        assert!(close(mcnemar_two_sided(0, 6), 0.03125));
        assert!(close(mcnemar_two_sided(5, 0), 0.0625));
        assert!(close(mcnemar_two_sided(8, 2), 112.0 / 1024.0));
        assert_eq!(mcnemar_two_sided(3, 3), 1.0);
        assert_eq!(mcnemar_two_sided(0, 0), 1.0);
    }

    #[test]
    fn one_sided_known_values() {
        // Five all one way suffice one-sided.
        assert!(close(mcnemar_one_sided_worse(5, 0), 0.03125));
        assert!(close(mcnemar_one_sided_worse(8, 2), 56.0 / 1024.0));
        // B better than A: no evidence that it is worse.
        assert_eq!(mcnemar_one_sided_worse(0, 3), 1.0);
        assert!(close(mcnemar_one_sided_worse(1, 3), 15.0 / 16.0));
        assert_eq!(mcnemar_one_sided_worse(0, 0), 1.0);
        // The one-sided p is half the two-sided one when the two-sided one is below 1.
        assert!(close(2.0 * mcnemar_one_sided_worse(9, 1), mcnemar_two_sided(9, 1)));
    }
}
