//! Query-point selection around the gripper, as in the official General Flow code: the ≤ cap
//! nearest candidate points within a radius of the TCP, padded to cap by seeded resampling.

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use super::{Cloud, ObserveError};
use crate::spec::seed::SeedRng;

/// How query points are chosen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QueryConfig {
    /// Candidates lie within this distance of the TCP, metres (inclusive).
    pub radius_m: f64,
    /// Number of query points: the nearest `cap` candidates, padded up to `cap`.
    pub cap: usize,
}

impl Default for QueryConfig {
    fn default() -> Self {
        Self { radius_m: 0.10, cap: 128 }
    }
}

impl QueryConfig {
    /// Rejects a non-positive (or non-finite) radius and a zero cap, naming the field.
    pub fn validate(&self) -> Result<(), ObserveError> {
        if !(self.radius_m.is_finite() && self.radius_m > 0.0) {
            return Err(ObserveError::InvalidOption {
                field: "radius_m",
                reason: format!("must be a positive number of metres, got {}", self.radius_m),
            });
        }
        if self.cap == 0 {
            return Err(ObserveError::InvalidOption { field: "cap", reason: "must be at least 1".into() });
        }
        Ok(())
    }
}

/// The chosen query points.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Query {
    /// Indices into the cloud: the distinct selected points nearest first, then the padding.
    /// Length `cap`, or 0 when no point qualified.
    pub indices: Vec<usize>,
    /// Number of distinct points before padding.
    pub unique: usize,
}

impl Query {
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }
}

/// Selects query points around `tcp` (in the cloud's frame).
///
/// Candidates are the points whose label passes `candidate` and whose distance to `tcp` is at
/// most `cfg.radius_m`; non-finite points never qualify. The ≤ `cfg.cap` nearest are kept,
/// nearest first, ties broken by index. When 0 < count < cap, the list is padded up to cap with
/// indices drawn uniformly with replacement (from `rng`) among the kept ones. With no candidate
/// the query is empty (the `no_query_points` event); `rng` is then not drawn from.
pub fn select_query(cloud: &Cloud, tcp: &Point3<f64>, candidate: impl Fn(i32) -> bool, cfg: &QueryConfig, rng: &mut SeedRng) -> Query {
    let r2 = cfg.radius_m * cfg.radius_m;
    let mut near: Vec<(f64, usize)> = cloud
        .points
        .iter()
        .zip(&cloud.labels)
        .enumerate()
        .filter(|(_, (_, &l))| candidate(l))
        .map(|(i, (p, _))| ((p - tcp).norm_squared(), i))
        .filter(|(d2, _)| *d2 <= r2) // false for NaN
        .collect();
    near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    near.truncate(cfg.cap);

    let mut indices: Vec<usize> = near.into_iter().map(|(_, i)| i).collect();
    let unique = indices.len();
    if unique > 0 {
        while indices.len() < cfg.cap {
            indices.push(indices[rng.index(unique)]);
        }
    }
    Query { indices, unique }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points along +x at 1 cm spacing from the TCP at the origin: point i is i cm away.
    fn line(n: usize, label: impl Fn(usize) -> i32) -> Cloud {
        Cloud {
            points: (0..n).map(|i| Point3::new(i as f64 * 0.01, 0.0, 0.0)).collect(),
            colors: vec![[0.5; 3]; n],
            labels: (0..n).map(label).collect(),
        }
    }

    fn cfg(radius_m: f64, cap: usize) -> QueryConfig {
        QueryConfig { radius_m, cap }
    }

    fn origin() -> Point3<f64> {
        Point3::origin()
    }

    #[test]
    fn radius_is_respected() {
        let c = line(30, |_| 0);
        let q = select_query(&c, &origin(), |_| true, &cfg(0.095, 10), &mut SeedRng::new(0));
        assert_eq!(q.unique, 10); // 0..=9 cm
        assert_eq!(q.indices, (0..10).collect::<Vec<_>>());
        let q = select_query(&c, &origin(), |_| true, &cfg(0.055, 64), &mut SeedRng::new(0));
        assert_eq!(q.unique, 6);
        assert!(q.indices.iter().all(|&i| (c.points[i] - origin()).norm() <= 0.055));
    }

    #[test]
    fn the_nearest_are_kept_when_more_than_cap() {
        // Shuffle the order so that "nearest" is not "first".
        let mut c = line(40, |_| 0);
        c.points.reverse();
        let q = select_query(&c, &origin(), |_| true, &cfg(1.0, 5), &mut SeedRng::new(0));
        assert_eq!(q.unique, 5);
        assert_eq!(q.indices, vec![39, 38, 37, 36, 35]);
    }

    #[test]
    fn ties_are_broken_by_index() {
        let c = Cloud {
            points: vec![Point3::new(0.0, 0.02, 0.0), Point3::new(0.02, 0.0, 0.0), Point3::new(0.0, 0.0, 0.02)],
            colors: vec![[0.5; 3]; 3],
            labels: vec![0; 3],
        };
        let q = select_query(&c, &origin(), |_| true, &cfg(0.1, 2), &mut SeedRng::new(0));
        assert_eq!(q.indices, vec![0, 1]);
    }

    #[test]
    fn padding_fills_cap_with_selected_indices_only() {
        let c = line(30, |_| 0);
        let q = select_query(&c, &origin(), |_| true, &cfg(0.035, 128), &mut SeedRng::new(4));
        assert_eq!(q.unique, 4);
        assert_eq!(q.indices.len(), 128);
        assert_eq!(&q.indices[..4], &[0, 1, 2, 3]);
        assert!(q.indices.iter().all(|&i| i < 4));
        // The padding draws from all of them, not just one.
        for i in 0..4 {
            assert!(q.indices[4..].contains(&i));
        }
    }

    #[test]
    fn empty_when_nothing_qualifies() {
        let c = line(30, |_| 0);
        let far = Point3::new(5.0, 5.0, 5.0);
        let q = select_query(&c, &far, |_| true, &QueryConfig::default(), &mut SeedRng::new(0));
        assert!(q.is_empty() && q.unique == 0);
        let q = select_query(&Cloud::default(), &origin(), |_| true, &QueryConfig::default(), &mut SeedRng::new(0));
        assert!(q.is_empty());
    }

    #[test]
    fn label_filter_is_applied() {
        // Even indices are the robot (label 9), odd ones the object (label 2).
        let c = line(30, |i| if i % 2 == 0 { 9 } else { 2 });
        let q = select_query(&c, &origin(), |l| l != 9, &cfg(0.1, 3), &mut SeedRng::new(0));
        assert_eq!(q.indices, vec![1, 3, 5]);
        let q = select_query(&c, &origin(), |l| l == 7, &cfg(0.1, 3), &mut SeedRng::new(0));
        assert!(q.is_empty());
    }

    #[test]
    fn selection_is_reproducible_per_seed() {
        let c = line(30, |_| 0);
        let run = |seed| select_query(&c, &origin(), |_| true, &cfg(0.045, 64), &mut SeedRng::new(seed));
        assert_eq!(run(11), run(11));
        assert_ne!(run(11).indices, run(12).indices);
    }

    #[test]
    fn config_defaults_validation_and_serde() {
        let d = QueryConfig::default();
        assert_eq!(d, cfg(0.10, 128));
        assert!(d.validate().is_ok());
        let e = cfg(0.0, 128).validate().unwrap_err();
        assert!(e.to_string().contains("radius_m"));
        assert!(cfg(f64::NAN, 128).validate().is_err());
        let e = cfg(0.1, 0).validate().unwrap_err();
        assert!(e.to_string().contains("cap"));

        let parsed: QueryConfig = serde_json::from_str(r#"{"radius_m": 0.08}"#).unwrap();
        assert_eq!(parsed, cfg(0.08, 128));
        let err = serde_json::from_str::<QueryConfig>(r#"{"radius": 0.08}"#).unwrap_err();
        assert!(err.to_string().contains("radius"));
        let back: QueryConfig = serde_json::from_str(&serde_json::to_string(&d).unwrap()).unwrap();
        assert_eq!(back, d);
    }
}
