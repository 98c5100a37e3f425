//! Cloud downsampling: voxel-grid averaging, then seeded farthest-point sampling to a cap.

use std::collections::BTreeMap;

use nalgebra::{Point3, Vector3};

use super::Cloud;
use crate::spec::seed::SeedRng;

#[derive(Default)]
struct Voxel {
    sum: Vector3<f64>,
    color: [f64; 3],
    count: usize,
    labels: BTreeMap<i32, usize>,
}

/// One point per occupied voxel of edge `voxel` metres (keys `floor(p / voxel)`): the mean
/// position and colour of its points, and the most frequent label (ties → the smallest id).
///
/// The output is sorted by voxel key (x, then y, then z), so it does not depend on hashing.
/// Points with a non-finite coordinate are dropped. A non-positive or non-finite `voxel`
/// disables the step and returns the cloud unchanged.
pub fn voxel_downsample(cloud: &Cloud, voxel: f64) -> Cloud {
    if !(voxel.is_finite() && voxel > 0.0) {
        return cloud.clone();
    }
    let mut grid: BTreeMap<(i64, i64, i64), Voxel> = BTreeMap::new();
    for ((p, c), &l) in cloud.points.iter().zip(&cloud.colors).zip(&cloud.labels) {
        if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            continue;
        }
        let key = ((p.x / voxel).floor() as i64, (p.y / voxel).floor() as i64, (p.z / voxel).floor() as i64);
        let v = grid.entry(key).or_default();
        v.sum += p.coords;
        for k in 0..3 {
            v.color[k] += f64::from(c[k]);
        }
        v.count += 1;
        *v.labels.entry(l).or_insert(0) += 1;
    }

    let mut out =
        Cloud { points: Vec::with_capacity(grid.len()), colors: Vec::with_capacity(grid.len()), labels: Vec::with_capacity(grid.len()) };
    for v in grid.into_values() {
        let n = v.count as f64;
        out.points.push(Point3::from(v.sum / n));
        out.colors.push([(v.color[0] / n) as f32, (v.color[1] / n) as f32, (v.color[2] / n) as f32]);
        // Ascending ids; a strictly larger count is needed to replace, so ties keep the smallest.
        let mut best = (i32::MIN, 0usize);
        for (&label, &count) in &v.labels {
            if count > best.1 {
                best = (label, count);
            }
        }
        out.labels.push(best.0);
    }
    out
}

/// Seeded farthest-point sampling down to `cap` points, in selection order.
///
/// A cloud of at most `cap` points comes back unchanged. Otherwise the first point is
/// `rng.index(len)`, and each next one is the point farthest (squared Euclidean distance) from
/// all chosen so far, ties going to the smallest index; no index is chosen twice. O(len · cap).
pub fn farthest_point_sample(cloud: &Cloud, cap: usize, rng: &mut SeedRng) -> Cloud {
    let n = cloud.len();
    if n <= cap {
        return cloud.clone();
    }
    if cap == 0 {
        return Cloud::default();
    }
    let mut chosen = Vec::with_capacity(cap);
    let mut dist = vec![f64::INFINITY; n];
    let mut current = rng.index(n);
    loop {
        chosen.push(current);
        // Never picked again, even among duplicate points.
        dist[current] = f64::NEG_INFINITY;
        if chosen.len() == cap {
            break;
        }
        let c = cloud.points[current];
        let mut next = 0;
        let mut far = f64::NEG_INFINITY;
        for (i, (d, p)) in dist.iter_mut().zip(&cloud.points).enumerate() {
            let d2 = (p - c).norm_squared();
            if d2 < *d {
                *d = d2;
            }
            if *d > far {
                far = *d;
                next = i;
            }
        }
        current = next;
    }
    cloud.select(&chosen)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud_of(points: &[[f64; 3]], labels: &[i32]) -> Cloud {
        Cloud {
            points: points.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect(),
            colors: (0..points.len()).map(|i| [i as f32 / 10.0; 3]).collect(),
            labels: labels.to_vec(),
        }
    }

    fn random_cloud(n: usize, seed: u64) -> Cloud {
        let mut rng = SeedRng::new(seed);
        let pts: Vec<[f64; 3]> = (0..n).map(|_| [rng.uniform(), rng.uniform(), rng.uniform()]).collect();
        cloud_of(&pts, &vec![0; n])
    }

    #[test]
    fn points_in_one_voxel_merge_into_their_mean() {
        let c = cloud_of(&[[0.001, 0.002, 0.003], [0.009, 0.004, 0.005]], &[1, 1]);
        let out = voxel_downsample(&c, 0.01);
        assert_eq!(out.len(), 1);
        assert!((out.points[0] - Point3::new(0.005, 0.003, 0.004)).norm() < 1e-12);
        assert!((out.colors[0][0] - 0.05).abs() < 1e-6);
        assert_eq!(out.labels, vec![1]);
    }

    #[test]
    fn separate_voxels_stay_separate_and_sorted_by_key() {
        // Across 0 too: floor keys put -0.001 and 0.001 in different voxels.
        let c = cloud_of(&[[0.015, 0.0, 0.0], [0.001, 0.0, 0.0], [-0.001, 0.0, 0.0]], &[0, 1, 2]);
        let out = voxel_downsample(&c, 0.01);
        assert_eq!(out.len(), 3);
        let xs: Vec<f64> = out.points.iter().map(|p| p.x).collect();
        assert_eq!(xs, vec![-0.001, 0.001, 0.015]);
        assert_eq!(out.labels, vec![2, 1, 0]);
    }

    #[test]
    fn voxel_label_is_the_majority_with_ties_to_the_smallest_id() {
        let p = [0.001, 0.001, 0.001];
        let c = cloud_of(&[p, p, p, p], &[7, 3, 7, 5]);
        assert_eq!(voxel_downsample(&c, 0.01).labels, vec![7]);
        let c = cloud_of(&[p, p, p, p], &[7, 3, 7, 3]);
        assert_eq!(voxel_downsample(&c, 0.01).labels, vec![3]);
    }

    #[test]
    fn voxel_output_does_not_depend_on_input_order() {
        let c = random_cloud(500, 3);
        let mut rev = c.clone();
        rev.points.reverse();
        rev.colors.reverse();
        rev.labels.reverse();
        let (a, b) = (voxel_downsample(&c, 0.2), voxel_downsample(&rev, 0.2));
        assert_eq!(a.len(), b.len());
        for (p, q) in a.points.iter().zip(&b.points) {
            assert!((p - q).norm() < 1e-12);
        }
    }

    #[test]
    fn fps_returns_cap_distinct_points_reproducibly() {
        let c = random_cloud(500, 1);
        let a = farthest_point_sample(&c, 64, &mut SeedRng::new(5));
        let b = farthest_point_sample(&c, 64, &mut SeedRng::new(5));
        assert_eq!(a.len(), 64);
        assert_eq!(a, b);
        let mut xs: Vec<u64> = a.points.iter().map(|p| p.x.to_bits()).collect();
        xs.sort();
        xs.dedup();
        assert_eq!(xs.len(), 64);
    }

    #[test]
    fn fps_differs_for_other_seeds() {
        let c = random_cloud(500, 1);
        let a = farthest_point_sample(&c, 64, &mut SeedRng::new(5));
        let b = farthest_point_sample(&c, 64, &mut SeedRng::new(6));
        assert_ne!(a, b);
    }

    #[test]
    fn fps_spreads_over_far_clusters() {
        // 100 points near the origin, 3 points 10 m away: any start reaches the far cluster.
        let mut rng = SeedRng::new(9);
        let mut pts: Vec<[f64; 3]> = (0..100).map(|_| [rng.range(0.0, 0.1), rng.range(0.0, 0.1), 0.0]).collect();
        pts.extend([[10.0, 0.0, 0.0], [10.05, 0.0, 0.0], [10.0, 0.05, 0.0]]);
        let mut labels = vec![0; 100];
        labels.extend([1, 1, 1]);
        let c = cloud_of(&pts, &labels);
        for seed in 0..10 {
            let out = farthest_point_sample(&c, 2, &mut SeedRng::new(seed));
            let mut l = out.labels.clone();
            l.sort();
            assert_eq!(l, vec![0, 1], "seed {seed}");
        }
    }

    #[test]
    fn fps_is_identity_when_the_cloud_fits() {
        let c = random_cloud(20, 2);
        assert_eq!(farthest_point_sample(&c, 20, &mut SeedRng::new(0)), c);
        assert_eq!(farthest_point_sample(&c, 100, &mut SeedRng::new(0)), c);
        assert!(farthest_point_sample(&c, 0, &mut SeedRng::new(0)).is_empty());
    }
}
