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

/// SimplerEnv's MMRV: for each policy i, the largest real-rate gap |R_i − R_j| over the policies
/// j whose order in simulation disagrees with their order on the real robot
/// (1[S_i < S_j] ≠ 1[R_i < R_j]); averaged over the policies. 0 is a perfect ranking.
pub fn mmrv(sim: &[f64], real: &[f64]) -> Option<f64> {
    if sim.len() != real.len() || sim.is_empty() {
        return None;
    }
    let n = sim.len();
    let worst =
        |i: usize| (0..n).filter(|&j| (sim[i] < sim[j]) != (real[i] < real[j])).map(|j| (real[i] - real[j]).abs()).fold(0.0, f64::max);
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
    }
}
