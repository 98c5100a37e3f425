//! Weighted Kabsch: the least-squares rigid transform between two weighted point sets.

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use thiserror::Error;

/// Below this ratio σ₂/σ₁ of the source's weighted spread the point set counts as collinear.
///
/// With σ₂/σ₁ = 1e-3 a 10 cm line is only 0.1 mm thick: any rotation about it that the fit
/// reported would come from noise, not from the flow.
pub const DEGENERATE_REL_TOL: f64 = 1e-3;

/// Below this spread (metres, weighted RMS about the centroid) a direction counts as empty.
pub const DEGENERATE_ABS_TOL: f64 = 1e-9;

/// Why a weighted Kabsch fit was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum KabschError {
    #[error("weighted Kabsch: length mismatch: {src} source points, {dst} target points, {weights} weights")]
    LengthMismatch { src: usize, dst: usize, weights: usize },
    #[error("weighted Kabsch: no points to fit")]
    Empty,
    #[error("weighted Kabsch: non-finite value in {what} at index {index}")]
    NonFinite { what: &'static str, index: usize },
    #[error("weighted Kabsch: weight {index} is negative ({value})")]
    NegativeWeight { index: usize, value: f64 },
    #[error("weighted Kabsch: the weights sum to zero, so no point constrains the fit")]
    ZeroTotalWeight,
}

/// The rigid transform `T` minimising Σ wᵢ ‖dstᵢ − T·srcᵢ‖².
///
/// The rotation comes from the SVD of the weighted cross-covariance; when the best orthogonal
/// fit is a reflection (det < 0), the singular vector of the smallest singular value is flipped,
/// which gives the best *proper* rotation.
///
/// Degenerate source geometry (a single point, all points coincident, or collinear: the second
/// singular value of the weighted, centred source below [`DEGENERATE_REL_TOL`] × the first, or
/// below [`DEGENERATE_ABS_TOL`] m) yields the translation-only fit: identity rotation and the
/// weighted centroid difference. A rotation about the line through the points moves none of
/// them, so it is unobservable and the SVD would return an arbitrary one; the translation is
/// still exactly determined, and not rotating is the conservative motion for a gripper.
pub fn weighted_kabsch(src: &[Point3<f64>], dst: &[Point3<f64>], weights: &[f64]) -> Result<Isometry3<f64>, KabschError> {
    if src.len() != dst.len() || src.len() != weights.len() {
        return Err(KabschError::LengthMismatch { src: src.len(), dst: dst.len(), weights: weights.len() });
    }
    if src.is_empty() {
        return Err(KabschError::Empty);
    }
    check_points("source points", src)?;
    check_points("target points", dst)?;
    for (index, &w) in weights.iter().enumerate() {
        if !w.is_finite() {
            return Err(KabschError::NonFinite { what: "weights", index });
        }
        if w < 0.0 {
            return Err(KabschError::NegativeWeight { index, value: w });
        }
    }
    let total: f64 = weights.iter().sum();
    if total <= 0.0 {
        return Err(KabschError::ZeroTotalWeight);
    }

    // Normalised weights keep the spread in metres, so the absolute tolerance means something.
    let mut cs = Vector3::zeros();
    let mut cd = Vector3::zeros();
    for ((s, d), &w) in src.iter().zip(dst).zip(weights) {
        cs += s.coords * (w / total);
        cd += d.coords * (w / total);
    }

    let mut cross = Matrix3::zeros();
    let mut spread = Matrix3::zeros();
    for ((s, d), &w) in src.iter().zip(dst).zip(weights) {
        let a = s.coords - cs;
        let b = d.coords - cd;
        let wn = w / total;
        cross += a * b.transpose() * wn;
        spread += a * a.transpose() * wn;
    }

    // Eigenvalues of the PSD spread matrix are the squared singular values of the weighted,
    // centred source.
    let sv = spread.svd(false, false).singular_values;
    let sigma1 = sv[0].max(0.0).sqrt();
    let sigma2 = sv[1].max(0.0).sqrt();
    if sigma2 < DEGENERATE_ABS_TOL || sigma2 < DEGENERATE_REL_TOL * sigma1 {
        return Ok(Isometry3::from_parts(Translation3::from(cd - cs), UnitQuaternion::identity()));
    }

    // nalgebra sorts singular values in descending order, so column 2 is the smallest.
    let svd = cross.svd(true, true);
    let u = svd.u.expect("SVD computed with U");
    let v = svd.v_t.expect("SVD computed with Vᵀ").transpose();
    let mut d = Matrix3::identity();
    if (v * u.transpose()).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = v * d * u.transpose();
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let translation = cd - rotation * cs;
    Ok(Isometry3::from_parts(Translation3::from(translation), rotation))
}

fn check_points(what: &'static str, points: &[Point3<f64>]) -> Result<(), KabschError> {
    match points.iter().position(|p| !p.coords.iter().all(|c| c.is_finite())) {
        Some(index) => Err(KabschError::NonFinite { what, index }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::seed::SeedRng;

    fn random_rotation(rng: &mut SeedRng) -> UnitQuaternion<f64> {
        let q = nalgebra::Quaternion::new(rng.normal(), rng.normal(), rng.normal(), rng.normal());
        UnitQuaternion::from_quaternion(q)
    }

    fn random_cloud(rng: &mut SeedRng, n: usize) -> Vec<Point3<f64>> {
        (0..n).map(|_| Point3::new(rng.range(-0.1, 0.1), rng.range(-0.1, 0.1), rng.range(0.4, 0.6))).collect()
    }

    fn random_isometry(rng: &mut SeedRng) -> Isometry3<f64> {
        let t = Vector3::new(rng.range(-0.2, 0.2), rng.range(-0.2, 0.2), rng.range(-0.2, 0.2));
        Isometry3::from_parts(Translation3::from(t), random_rotation(rng))
    }

    fn rotation_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
        a.rotation.angle_to(&b.rotation)
    }

    fn translation_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
        (a.translation.vector - b.translation.vector).norm()
    }

    fn proper(t: &Isometry3<f64>) -> bool {
        let det = t.rotation.to_rotation_matrix().matrix().determinant();
        (det - 1.0).abs() < 1e-12
    }

    #[test]
    fn recovers_random_rigid_transforms_exactly() {
        let mut rng = SeedRng::new(1);
        for _ in 0..20 {
            let truth = random_isometry(&mut rng);
            let src = random_cloud(&mut rng, 30);
            let dst: Vec<_> = src.iter().map(|p| truth * p).collect();
            let w: Vec<f64> = (0..src.len()).map(|_| rng.range(0.1, 2.0)).collect();
            let fit = weighted_kabsch(&src, &dst, &w).unwrap();
            assert!(rotation_error(&fit, &truth) < 1e-9);
            assert!(translation_error(&fit, &truth) < 1e-9);
            assert!(proper(&fit));
        }
    }

    #[test]
    fn noisy_correspondences_give_a_small_error() {
        let mut rng = SeedRng::new(2);
        for _ in 0..5 {
            let truth = random_isometry(&mut rng);
            let src = random_cloud(&mut rng, 200);
            let dst: Vec<_> = src
                .iter()
                .map(|p| {
                    let noise = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.001;
                    truth * p + noise
                })
                .collect();
            let fit = weighted_kabsch(&src, &dst, &vec![1.0; src.len()]).unwrap();
            assert!(rotation_error(&fit, &truth) < 0.01, "rotation error too big");
            assert!(translation_error(&fit, &truth) < 0.005, "translation error too big");
        }
    }

    /// Inliers follow `truth`; the last `n_out` points jump by 0.3 m in a random direction.
    fn with_outliers(rng: &mut SeedRng, truth: &Isometry3<f64>, n_out: usize) -> [Vec<Point3<f64>>; 2] {
        let src = random_cloud(rng, 40);
        let n_in = src.len() - n_out;
        let dst = src
            .iter()
            .enumerate()
            .map(|(i, p)| {
                if i < n_in {
                    truth * p
                } else {
                    let jump = Vector3::new(rng.normal(), rng.normal(), rng.normal()).normalize();
                    truth * p + jump * 0.3
                }
            })
            .collect();
        [src, dst]
    }

    #[test]
    fn outliers_with_tiny_weights_do_not_disturb_the_fit() {
        let mut rng = SeedRng::new(3);
        let truth = random_isometry(&mut rng);
        let [src, dst] = with_outliers(&mut rng, &truth, 10);
        let w: Vec<f64> = (0..src.len()).map(|i| if i < 30 { 1.0 } else { 1e-12 }).collect();
        let fit = weighted_kabsch(&src, &dst, &w).unwrap();
        assert!(rotation_error(&fit, &truth) < 1e-9);
        assert!(translation_error(&fit, &truth) < 1e-9);
    }

    #[test]
    fn outliers_with_big_weights_do_shift_the_fit() {
        let mut rng = SeedRng::new(3);
        let truth = random_isometry(&mut rng);
        let [src, dst] = with_outliers(&mut rng, &truth, 10);
        let light: Vec<f64> = (0..src.len()).map(|i| if i < 30 { 1.0 } else { 1e-12 }).collect();
        let heavy: Vec<f64> = (0..src.len()).map(|i| if i < 30 { 1.0 } else { 10.0 }).collect();
        let fit_light = weighted_kabsch(&src, &dst, &light).unwrap();
        let fit_heavy = weighted_kabsch(&src, &dst, &heavy).unwrap();
        let err_light = translation_error(&fit_light, &truth) + rotation_error(&fit_light, &truth);
        let err_heavy = translation_error(&fit_heavy, &truth) + rotation_error(&fit_heavy, &truth);
        assert!(err_light < 1e-9);
        assert!(err_heavy > 0.05, "heavy outliers should move the fit, error {err_heavy}");
    }

    #[test]
    fn collinear_points_give_the_translation_only_fit() {
        let dir = Vector3::new(1.0, 2.0, -0.5).normalize();
        let src: Vec<_> = (0..10).map(|i| Point3::new(0.1, 0.0, 0.5) + dir * (i as f64 * 0.01)).collect();
        // The target is the line rotated about itself and shifted: only the shift is observable.
        let spin = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(dir), 0.7);
        let shift = Vector3::new(0.02, -0.01, 0.03);
        let dst: Vec<_> = src.iter().map(|p| src[0] + spin * (p - src[0]) + shift).collect();
        let w: Vec<f64> = (0..src.len()).map(|i| 1.0 + i as f64).collect();
        let fit = weighted_kabsch(&src, &dst, &w).unwrap();
        assert_eq!(fit.rotation, UnitQuaternion::identity());
        assert!((fit.translation.vector - shift).norm() < 1e-12);
    }

    #[test]
    fn a_single_point_gives_its_displacement() {
        let src = [Point3::new(0.1, 0.2, 0.3)];
        let dst = [Point3::new(0.15, 0.1, 0.35)];
        let fit = weighted_kabsch(&src, &dst, &[2.0]).unwrap();
        assert_eq!(fit.rotation, UnitQuaternion::identity());
        assert!((fit * src[0] - dst[0]).norm() < 1e-15);
    }

    #[test]
    fn coincident_points_give_the_centroid_shift() {
        let src = vec![Point3::new(0.1, 0.2, 0.3); 5];
        let dst: Vec<_> = (0..5).map(|i| Point3::new(0.1 + 0.01 * i as f64, 0.2, 0.3)).collect();
        let fit = weighted_kabsch(&src, &dst, &[1.0; 5]).unwrap();
        assert_eq!(fit.rotation, UnitQuaternion::identity());
        assert!((fit.translation.vector - Vector3::new(0.02, 0.0, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn a_mirrored_target_still_yields_a_proper_rotation() {
        let mut rng = SeedRng::new(4);
        let src = random_cloud(&mut rng, 25);
        let mirror = |p: &Point3<f64>| Point3::new(p.x, p.y, -p.z);
        let dst: Vec<_> = src.iter().map(mirror).collect();
        let fit = weighted_kabsch(&src, &dst, &[1.0; 25]).unwrap();
        assert!(proper(&fit));

        // A planar set mirrored through its own plane is matched exactly by the identity, which
        // is what the reflection guard must find instead of the mirror.
        let planar: Vec<_> = src.iter().map(|p| Point3::new(p.x, p.y, 0.0)).collect();
        let flipped: Vec<_> = planar.iter().map(mirror).collect();
        let fit = weighted_kabsch(&planar, &flipped, &[1.0; 25]).unwrap();
        assert!(proper(&fit));
        for (s, d) in planar.iter().zip(&flipped) {
            assert!((fit * s - d).norm() < 1e-12);
        }
    }

    #[test]
    fn bad_input_is_refused() {
        let p = [Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 0.0, 0.0)];
        let nan = [Point3::new(0.0, 0.0, 0.0), Point3::new(f64::NAN, 0.0, 0.0)];
        assert_eq!(weighted_kabsch(&p, &p[..1], &[1.0, 1.0]), Err(KabschError::LengthMismatch { src: 2, dst: 1, weights: 2 }));
        assert!(matches!(weighted_kabsch(&p, &p, &[1.0]), Err(KabschError::LengthMismatch { .. })));
        assert_eq!(weighted_kabsch(&[], &[], &[]), Err(KabschError::Empty));
        assert_eq!(weighted_kabsch(&nan, &p, &[1.0, 1.0]), Err(KabschError::NonFinite { what: "source points", index: 1 }));
        assert_eq!(weighted_kabsch(&p, &nan, &[1.0, 1.0]), Err(KabschError::NonFinite { what: "target points", index: 1 }));
        assert_eq!(weighted_kabsch(&p, &p, &[1.0, f64::INFINITY]), Err(KabschError::NonFinite { what: "weights", index: 1 }));
        assert_eq!(weighted_kabsch(&p, &p, &[1.0, -0.5]), Err(KabschError::NegativeWeight { index: 1, value: -0.5 }));
        assert_eq!(weighted_kabsch(&p, &p, &[0.0, 0.0]), Err(KabschError::ZeroTotalWeight));
        let msg = KabschError::ZeroTotalWeight.to_string();
        assert!(msg.contains("sum to zero"));
    }
}
