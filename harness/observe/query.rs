//! Query-point selection around the gripper, as in the official General Flow code: the ≤ cap
//! nearest candidate points within a radius of the TCP, padded to cap by seeded resampling; or,
//! as the paper's query-point-sampling augmentation (QPS) draws them, the cap nearest a random
//! anchor near the TCP.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::{Cloud, ObserveError};
use crate::spec::seed::SeedRng;

/// Which points the query is nearest to.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QueryMode {
    /// The ≤ cap candidates nearest the TCP within `radius_m` (the official code).
    #[default]
    Radius,
    /// The cap candidates nearest an anchor drawn uniformly in the ball of `radius_m` around the
    /// TCP, wherever they lie (the paper's QPS).
    AnchorKnn,
}

/// Which cloud points may be query points.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QuerySource {
    /// Every point of the scene cloud (the robot is already removed), whatever it belongs to:
    /// the paper's `Q ← Radius(P_scene, g, 10 cm)`, with no segmentation of the object.
    #[default]
    Scene,
    /// Only the instructed object's points, from the engine's ground-truth segmentation: an
    /// easier, non-paper setting (a learned model is spared the table and the distractors).
    Object,
}

/// How query points are chosen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QueryConfig {
    /// Candidates lie within this distance of the TCP, metres (inclusive); in `anchor_knn`, the
    /// anchor does.
    pub radius_m: f64,
    /// Number of query points: the nearest `cap` candidates, padded up to `cap`.
    pub cap: usize,
    pub mode: QueryMode,
    pub source: QuerySource,
}

impl Default for QueryConfig {
    fn default() -> Self {
        Self { radius_m: 0.10, cap: 128, mode: QueryMode::Radius, source: QuerySource::Scene }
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

/// The `anchor_knn` anchor: uniform in the ball of `radius` around `tcp`, by rejection from the
/// enclosing cube (exactly uniform; the loop ends with probability 1, after 1.9 draws of three on
/// average).
pub fn draw_anchor(tcp: &Point3<f64>, radius: f64, rng: &mut SeedRng) -> Point3<f64> {
    loop {
        let v = Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
        if v.norm_squared() <= 1.0 {
            return tcp + v * radius;
        }
    }
}

/// Selects query points around `tcp` (in the cloud's frame).
///
/// Candidates are the points whose label passes `candidate`; non-finite points never qualify.
/// With no candidate within `cfg.radius_m` of `tcp` the query is empty (the `no_query_points`
/// event), in either mode, so the event keeps one meaning: the gripper is not near the object
/// in view; then nothing is drawn. Otherwise the ≤ `cfg.cap` candidates nearest the centre are
/// kept, nearest first, ties broken by index: in `radius` mode the centre is `tcp` and only
/// candidates within the radius count; in `anchor_knn` mode the centre is [`draw_anchor`] (from
/// `anchor_rng`) and every candidate counts. When fewer than cap are kept, the list is padded up
/// to cap with indices drawn uniformly with replacement (from `rng`) among the kept ones.
pub fn select_query(
    cloud: &Cloud,
    tcp: &Point3<f64>,
    candidate: impl Fn(i32) -> bool,
    cfg: &QueryConfig,
    rng: &mut SeedRng,
    anchor_rng: &mut SeedRng,
) -> Query {
    let r2 = cfg.radius_m * cfg.radius_m;
    let candidates: Vec<usize> = (0..cloud.len()).filter(|&i| candidate(cloud.labels[i])).collect();
    let centre = match cfg.mode {
        QueryMode::Radius => *tcp,
        QueryMode::AnchorKnn => {
            if !candidates.iter().any(|&i| (cloud.points[i] - tcp).norm_squared() <= r2) {
                return Query::default();
            }
            draw_anchor(tcp, cfg.radius_m, anchor_rng)
        }
    };
    let reach = if cfg.mode == QueryMode::Radius { r2 } else { f64::MAX };
    let mut near: Vec<(f64, usize)> = candidates
        .into_iter()
        .map(|i| ((cloud.points[i] - centre).norm_squared(), i))
        .filter(|(d2, _)| *d2 <= reach) // false for NaN and infinities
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

    /// Grey points, all with label 0.
    fn unlabelled(points: Vec<Point3<f64>>) -> Cloud {
        let n = points.len();
        Cloud { points, colors: vec![[0.5; 3]; n], labels: vec![0; n] }
    }

    fn cfg(radius_m: f64, cap: usize) -> QueryConfig {
        QueryConfig { radius_m, cap, mode: QueryMode::Radius, source: QuerySource::Scene }
    }

    fn origin() -> Point3<f64> {
        Point3::origin()
    }

    #[test]
    fn radius_is_respected() {
        let c = line(30, |_| 0);
        let q = select_query(&c, &origin(), |_| true, &cfg(0.095, 10), &mut SeedRng::new(0), &mut SeedRng::new(0));
        assert_eq!(q.unique, 10); // 0..=9 cm
        assert_eq!(q.indices, (0..10).collect::<Vec<_>>());
        let q = select_query(&c, &origin(), |_| true, &cfg(0.055, 64), &mut SeedRng::new(0), &mut SeedRng::new(0));
        assert_eq!(q.unique, 6);
        assert!(q.indices.iter().all(|&i| (c.points[i] - origin()).norm() <= 0.055));
    }

    #[test]
    fn the_nearest_are_kept_when_more_than_cap() {
        // Shuffle the order so that "nearest" is not "first".
        let mut c = line(40, |_| 0);
        c.points.reverse();
        let q = select_query(&c, &origin(), |_| true, &cfg(1.0, 5), &mut SeedRng::new(0), &mut SeedRng::new(0));
        assert_eq!(q.unique, 5);
        assert_eq!(q.indices, vec![39, 38, 37, 36, 35]);
    }

    #[test]
    fn ties_are_broken_by_index() {
        let c = unlabelled(vec![Point3::new(0.0, 0.02, 0.0), Point3::new(0.02, 0.0, 0.0), Point3::new(0.0, 0.0, 0.02)]);
        let q = select_query(&c, &origin(), |_| true, &cfg(0.1, 2), &mut SeedRng::new(0), &mut SeedRng::new(0));
        assert_eq!(q.indices, vec![0, 1]);
    }

    #[test]
    fn padding_fills_cap_with_selected_indices_only() {
        let c = line(30, |_| 0);
        let q = select_query(&c, &origin(), |_| true, &cfg(0.035, 128), &mut SeedRng::new(4), &mut SeedRng::new(0));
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
        let q = select_query(&c, &far, |_| true, &QueryConfig::default(), &mut SeedRng::new(0), &mut SeedRng::new(0));
        assert!(q.is_empty() && q.unique == 0);
        let q = select_query(&Cloud::default(), &origin(), |_| true, &QueryConfig::default(), &mut SeedRng::new(0), &mut SeedRng::new(0));
        assert!(q.is_empty());
    }

    #[test]
    fn label_filter_is_applied() {
        // Even indices are the robot (label 9), odd ones the object (label 2).
        let c = line(30, |i| if i % 2 == 0 { 9 } else { 2 });
        let q = select_query(&c, &origin(), |l| l != 9, &cfg(0.1, 3), &mut SeedRng::new(0), &mut SeedRng::new(0));
        assert_eq!(q.indices, vec![1, 3, 5]);
        let q = select_query(&c, &origin(), |l| l == 7, &cfg(0.1, 3), &mut SeedRng::new(0), &mut SeedRng::new(0));
        assert!(q.is_empty());
    }

    #[test]
    fn selection_is_reproducible_per_seed() {
        let c = line(30, |_| 0);
        let run = |seed| select_query(&c, &origin(), |_| true, &cfg(0.045, 64), &mut SeedRng::new(seed), &mut SeedRng::new(0));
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

    fn anchor_cfg(radius_m: f64, cap: usize) -> QueryConfig {
        QueryConfig { radius_m, cap, mode: QueryMode::AnchorKnn, source: QuerySource::Scene }
    }

    /// A 21×21 grid at 1 cm spacing in the z = 0 plane, centred on the origin.
    fn grid() -> Cloud {
        unlabelled((-10..=10).flat_map(|i| (-10..=10).map(move |j| Point3::new(f64::from(i) * 0.01, f64::from(j) * 0.01, 0.0))).collect())
    }

    #[test]
    fn anchors_are_uniform_in_the_ball() {
        let tcp = Point3::new(0.3, -0.2, 0.9);
        let mut rng = SeedRng::new(5);
        let d: Vec<f64> = (0..20_000).map(|_| (draw_anchor(&tcp, 0.1, &mut rng) - tcp).norm()).collect();
        assert!(d.iter().all(|&x| x <= 0.1));
        // Uniform in a ball: P(|v| ≤ r/2) = 1/8, and the mean distance is 3/4 of the radius.
        let inner = d.iter().filter(|&&x| x <= 0.05).count() as f64 / d.len() as f64;
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        assert!((inner - 0.125).abs() < 0.01, "{inner}");
        assert!((mean - 0.075).abs() < 0.001, "{mean}");
    }

    #[test]
    fn anchor_knn_picks_the_nearest_to_the_anchor() {
        let c = grid();
        let tcp = origin();
        let qc = anchor_cfg(0.05, 20);
        for seed in 0..5 {
            let anchor = draw_anchor(&tcp, qc.radius_m, &mut SeedRng::new(seed));
            let q = select_query(&c, &tcp, |_| true, &qc, &mut SeedRng::new(0), &mut SeedRng::new(seed));
            assert_eq!((q.unique, q.indices.len()), (20, 20));
            let worst = q.indices.iter().map(|&i| (c.points[i] - anchor).norm()).fold(0.0, f64::max);
            let others = (0..c.len()).filter(|i| !q.indices.contains(i)).map(|i| (c.points[i] - anchor).norm()).fold(f64::MAX, f64::min);
            assert!(worst <= others, "seed {seed}: a chosen point is {worst} from the anchor, an unchosen one {others}");
            let d: Vec<f64> = q.indices.iter().map(|&i| (c.points[i] - anchor).norm()).collect();
            assert!(d.windows(2).all(|w| w[0] <= w[1]), "nearest first");
        }
        // Different anchors give different queries; the radius mode's query is the TCP's.
        let a = select_query(&c, &tcp, |_| true, &qc, &mut SeedRng::new(0), &mut SeedRng::new(1));
        let b = select_query(&c, &tcp, |_| true, &qc, &mut SeedRng::new(0), &mut SeedRng::new(2));
        assert_ne!(a.indices, b.indices);
        let r = select_query(&c, &tcp, |_| true, &cfg(0.05, 20), &mut SeedRng::new(0), &mut SeedRng::new(1));
        assert!(r.indices.iter().all(|&i| (c.points[i] - tcp).norm() <= 0.05));
        assert_ne!(a.indices, r.indices);
    }

    #[test]
    fn anchor_knn_reaches_beyond_the_radius_and_pads_like_radius() {
        // Only 3 points, one 8 cm out: all three are kept (the anchor's neighbours need not lie
        // within the radius), then padded to the cap from the kept ones.
        let c = unlabelled(vec![Point3::new(0.01, 0.0, 0.0), Point3::new(0.0, 0.02, 0.0), Point3::new(0.08, 0.0, 0.0)]);
        let q = select_query(&c, &origin(), |_| true, &anchor_cfg(0.03, 16), &mut SeedRng::new(2), &mut SeedRng::new(3));
        assert_eq!((q.unique, q.indices.len()), (3, 16));
        assert!(q.indices.iter().all(|&i| i < 3));
    }

    #[test]
    fn anchor_knn_is_empty_when_nothing_is_near_the_tcp() {
        // The same emptiness rule as radius mode, and no anchor is drawn.
        let c = grid();
        let far = Point3::new(0.0, 0.0, 0.5);
        let mut anchor_rng = SeedRng::new(8);
        let q = select_query(&c, &far, |_| true, &anchor_cfg(0.1, 16), &mut SeedRng::new(0), &mut anchor_rng);
        assert!(q.is_empty());
        assert_eq!(anchor_rng.next_u64(), SeedRng::new(8).next_u64());
        // Non-candidates near the TCP do not count.
        let q = select_query(&c, &origin(), |l| l == 1, &anchor_cfg(0.1, 16), &mut SeedRng::new(0), &mut SeedRng::new(0));
        assert!(q.is_empty());
    }

    #[test]
    fn radius_mode_never_draws_an_anchor() {
        let c = grid();
        let mut anchor_rng = SeedRng::new(8);
        let q = select_query(&c, &origin(), |_| true, &cfg(0.05, 200), &mut SeedRng::new(0), &mut anchor_rng);
        assert!(q.unique > 0);
        assert_eq!(anchor_rng.next_u64(), SeedRng::new(8).next_u64());
        let parsed: QueryConfig = serde_json::from_str(r#"{"mode": "anchor_knn"}"#).unwrap();
        assert_eq!(parsed, anchor_cfg(0.10, 128));
        assert!(serde_json::from_str::<QueryConfig>(r#"{"mode": "knn"}"#).is_err());
    }
}
