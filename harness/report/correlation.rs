//! How well simulated success rates track real ones across models or tasks: Pearson's r with a
//! Fisher-z interval, and SimplerEnv's mean maximum rank violation (MMRV).

use crate::report::stats::Z95;

/// Pearson's correlation of `x` and `y`; `None` with fewer than 2 pairs or a constant side.
pub fn pearson(x: &[f64], y: &[f64]) -> Option<f64> {
    if x.len() != y.len() || x.len() < 2 {
        return None;
    }
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let syy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
    if sxx == 0.0 || syy == 0.0 {
        return None;
    }
    Some((sxy / (sxx * syy).sqrt()).clamp(-1.0, 1.0))
}

/// The 95 % interval of a correlation `r` over `n` pairs by Fisher's z (tanh(atanh r ± 1.96 /
/// √(n − 3))); `None` for n ≤ 3, where the transform has no variance to give.
pub fn fisher_interval(r: f64, n: usize) -> Option<(f64, f64)> {
    if n <= 3 {
        return None;
    }
    let z = r.clamp(-0.999_999, 0.999_999).atanh();
    let half = Z95 / ((n - 3) as f64).sqrt();
    Some(((z - half).tanh(), (z + half).tanh()))
}

/// SimplerEnv's MMRV (`mean_maximum_rank_violation` in its `simpler_env/utils/metrics.py`), with
/// its rule exactly: RV(i, j) = |R_i − R_j| · 1[(S_i > S_j) ≠ (R_i > R_j)] and MMRV = mean over i
/// of max over j of RV(i, j), with R the real rates and S the simulated. 0 is a perfect ranking.
///
/// The strict `>` matters on ties: a simulated tie S_i = S_j with R_i > R_j is a violation
/// charged to i (of the two, the one the real robot ranks higher), not to j, so the value can
/// differ from a `<` rule's when policies tie in simulation.
///
/// `None` when the lengths differ, when there is no policy, or when every simulated rate is the
/// same: the simulation then ranks nothing, and a number made from its ties alone would read as
/// a ranking. Equal rates must be equal floats to count as ties (rates made as successes / trials
/// from equal counts are).
pub fn mmrv(sim: &[f64], real: &[f64]) -> Option<f64> {
    if sim.len() != real.len() || sim.is_empty() {
        return None;
    }
    if sim.iter().all(|&s| s == sim[0]) {
        return None;
    }
    let n = sim.len();
    let violation = |i: usize, j: usize| {
        if (sim[i] > sim[j]) != (real[i] > real[j]) {
            (real[i] - real[j]).abs()
        } else {
            0.0
        }
    };
    let worst = |i: usize| (0..n).map(|j| violation(i, j)).fold(0.0, f64::max);
    Some((0..n).map(worst).sum::<f64>() / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pearson_of_hand_computed_cases() {
        assert!((pearson(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.0]).unwrap() - 1.0).abs() < 1e-12);
        assert!((pearson(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]).unwrap() + 1.0).abs() < 1e-12);
        // x = (0, 1, 2, 3), y = (0, 2, 1, 3): sxy = 4, sxx = syy = 5, r = 0.8.
        assert!((pearson(&[0.0, 1.0, 2.0, 3.0], &[0.0, 2.0, 1.0, 3.0]).unwrap() - 0.8).abs() < 1e-12);
        assert_eq!(pearson(&[1.0, 1.0], &[0.0, 1.0]), None);
        assert_eq!(pearson(&[1.0], &[1.0]), None);
    }

    #[test]
    fn fisher_interval_contains_r_and_narrows_with_n() {
        // r = 0.5, n = 28: atanh 0.5 = 0.549306, ± 1.96/5 = 0.391993 → tanh(0.157313) = 0.156,
        // tanh(0.941299) = 0.736.
        let (lo, hi) = fisher_interval(0.5, 28).unwrap();
        assert!((lo - 0.156_03).abs() < 1e-4 && (hi - 0.736_1).abs() < 1e-3, "{lo} {hi}");
        let (lo2, hi2) = fisher_interval(0.5, 103).unwrap();
        assert!(lo2 > lo && hi2 < hi);
        assert_eq!(fisher_interval(0.9, 3), None);
    }

    #[test]
    fn mmrv_of_hand_computed_cases() {
        // Same order: no violation.
        assert_eq!(mmrv(&[0.1, 0.5, 0.9], &[0.2, 0.4, 0.8]), Some(0.0));
        // Policies 0 and 1 swapped: each sees a violation of |0.2 − 0.4| = 0.2; policy 2 none.
        let m = mmrv(&[0.5, 0.1, 0.9], &[0.2, 0.4, 0.8]).unwrap();
        assert!((m - 0.4 / 3.0).abs() < 1e-12, "{m}");
        // Reversed: policy 0's worst is |0.2 − 0.8|, policy 1's |0.4 − 0.2| and |0.4 − 0.8|
        // → 0.4, policy 2's 0.6: (0.6 + 0.4 + 0.6) / 3.
        let m = mmrv(&[0.9, 0.5, 0.1], &[0.2, 0.4, 0.8]).unwrap();
        assert!((m - 1.6 / 3.0).abs() < 1e-12, "{m}");
        assert_eq!(mmrv(&[], &[]), None);
        assert_eq!(mmrv(&[0.1, 0.2], &[0.1]), None);
    }

    #[test]
    fn mmrv_follows_simplerenv_on_simulated_ties() {
        // S = (0.5, 0.5, 0.9), R = (0.2, 0.4, 0.8); a violation is (S_i > S_j) ≠ (R_i > R_j).
        //   i = 0: j = 1: S0 > S1 F, R0 > R1 F → none; j = 2: F, F → none.           max 0
        //   i = 1: j = 0: S1 > S0 F, R1 > R0 T → |0.4 − 0.2| = 0.2; j = 2: F, F.       max 0.2
        //   i = 2: j = 0: T, T; j = 1: T, T → none.                                     max 0
        // MMRV = 0.2 / 3. (A `<` rule charges the tie to policy 0 instead: the same mean here.)
        let m = mmrv(&[0.5, 0.5, 0.9], &[0.2, 0.4, 0.8]).unwrap();
        assert!((m - 0.2 / 3.0).abs() < 1e-12, "{m}");

        // Where the two rules part: S = (30, 26, 17, 26) / 30, R = (1.0, 0.8, 0.6, 0.4) (the
        // committed drawer-close ablation; S1 = S3 is a tie).
        //   i = 0: every j: S0 > Sj T, R0 > Rj T → none.                                max 0
        //   i = 1: j = 0: F, F; j = 2: T, T; j = 3: S1 > S3 F (tie), R1 > R3 T → 0.4.   max 0.4
        //   i = 2: j = 0: F, F; j = 1: F, F; j = 3: S2 > S3 F, R2 > R3 T → 0.2.         max 0.2
        //   i = 3: j = 0: F, F; j = 1: S3 > S1 F (tie), R3 > R1 F → none;
        //          j = 2: S3 > S2 T, R3 > R2 F → 0.2.                                   max 0.2
        // MMRV = (0 + 0.4 + 0.2 + 0.2) / 4 = 0.2. The `<` rule gave (0 + 0 + 0.2 + 0.4) / 4 = 0.15.
        let sim = [30.0 / 30.0, 26.0 / 30.0, 17.0 / 30.0, 26.0 / 30.0];
        let m = mmrv(&sim, &[1.0, 0.8, 0.6, 0.4]).unwrap();
        assert!((m - 0.2).abs() < 1e-12, "{m}");

        // Ties on the real side only: every gap |R_i − R_j| of a tie is 0, so no cost.
        assert_eq!(mmrv(&[0.2, 0.6], &[0.5, 0.5]), Some(0.0));
    }

    #[test]
    fn mmrv_is_none_when_the_simulation_ranks_nothing() {
        // The committed safe-open ablation: every variant 0/30 against 9, 7, 8, 5 of 10. Its ties
        // alone would make (0.4 + 0.2 + 0.3 + 0) / 4 = 0.225 by the `>` rule (0.175, the
        // committed 0.18, by the old `<` rule): a number that says nothing about a ranking.
        assert_eq!(mmrv(&[0.0; 4], &[0.9, 0.7, 0.8, 0.5]), None);
        assert_eq!(mmrv(&[0.5, 0.5, 0.5], &[0.2, 0.4, 0.8]), None);
        // One policy has nothing to be ranked against.
        assert_eq!(mmrv(&[0.3], &[0.7]), None);
    }
}
