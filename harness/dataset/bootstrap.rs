//! A seeded percentile bootstrap of a mean, for the offline flow scores: clip ADEs are skewed
//! and bounded below by zero (the oracle's are all zero), where a t interval would reach below
//! zero and a percentile interval does not.

use serde::{Deserialize, Serialize};

use crate::spec::seed::SeedRng;

/// Resamples per interval: enough for the 2.5% and 97.5% quantiles to settle to the second
/// decimal of a centimetre on benchmark-sized splits.
pub const RESAMPLES: usize = 2000;

/// A mean and its 95% percentile-bootstrap interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    pub mean: f64,
    pub ci_low: f64,
    pub ci_high: f64,
}

fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// The `p` quantile of sorted `v`, linear between order statistics.
fn quantile(v: &[f64], p: f64) -> f64 {
    let x = p * (v.len() - 1) as f64;
    let (i, f) = (x.floor() as usize, x - x.floor());
    if i + 1 < v.len() {
        v[i] + f * (v[i + 1] - v[i])
    } else {
        v[i]
    }
}

/// The mean of `values` with a 95% interval from `resamples` resamples drawn from `rng`; `None`
/// for no values.
pub fn bootstrap_mean(values: &[f64], resamples: usize, rng: &mut SeedRng) -> Option<Estimate> {
    if values.is_empty() {
        return None;
    }
    let n = values.len();
    let mut means: Vec<f64> = (0..resamples.max(1))
        .map(|_| {
            let mut sum = 0.0;
            for _ in 0..n {
                sum += values[rng.index(n)];
            }
            sum / n as f64
        })
        .collect();
    means.sort_by(f64::total_cmp);
    Some(Estimate { mean: mean(values), ci_low: quantile(&means, 0.025), ci_high: quantile(&means, 0.975) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_constant_has_a_point_interval_and_the_interval_holds_the_mean() {
        let e = bootstrap_mean(&[2.5; 30], RESAMPLES, &mut SeedRng::new(1)).unwrap();
        assert_eq!(e, Estimate { mean: 2.5, ci_low: 2.5, ci_high: 2.5 });
        let v: Vec<f64> = (0..200).map(|i| (i % 17) as f64).collect();
        let e = bootstrap_mean(&v, RESAMPLES, &mut SeedRng::new(1)).unwrap();
        assert!(e.ci_low < e.mean && e.mean < e.ci_high, "{e:?}");
        // The standard error of the mean is sd/√n ≈ 4.9/√200 ≈ 0.35: the 95% half-width is near 0.68.
        let half = (e.ci_high - e.ci_low) / 2.0;
        assert!((half - 0.68).abs() < 0.1, "{e:?}");
        assert_eq!(bootstrap_mean(&v, RESAMPLES, &mut SeedRng::new(1)), Some(e));
        assert_eq!(bootstrap_mean(&[], RESAMPLES, &mut SeedRng::new(1)), None);
    }
}
