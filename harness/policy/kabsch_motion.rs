//! From a predicted flow to gripper motions: chained weighted Kabsch fits and the paper's 5 cm rule.
//!
//! Follows the official General Flow executor (`aff_exec.py`): weights wᵢ = 1/(dᵢ + β) from each
//! query point's distance to the TCP at t = 0, one Kabsch fit per consecutive pair of flow steps,
//! the first `plan_step` of them chained. The short-trajectory rule is the paper's (it is not in
//! the code).

use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3};
use thiserror::Error;

use super::config::PolicyConfig;
use super::kabsch::{weighted_kabsch, KabschError};
use crate::flow::Flow;
use crate::spec::field::FieldError;

/// Plans whose TCP translation is below this (m) are rounding noise of a still flow.
pub const NUMERICAL_ZERO_M: f64 = 1e-9;

/// Gripper motions in the camera frame: the pose follows X_{k+1} = steps[k] · X_k.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub steps: Vec<Isometry3<f64>>,
    /// ‖C·tcp − tcp‖ for the composition C of `steps` (0 when `no_motion`).
    pub tcp_translation_m: f64,
    /// The screw scale factor applied by the short-trajectory rule, if it applied.
    pub scaled_by: Option<f64>,
    /// The short-trajectory rule judged the motion too small: `steps` is empty, the gripper stays.
    pub no_motion: bool,
}

#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlanError {
    #[error("policy config: {0}")]
    InvalidConfig(#[from] FieldError),
    #[error("flow has no query points")]
    EmptyFlow,
    #[error("flow horizon is {horizon}; planning needs at least one future step")]
    HorizonTooShort { horizon: usize },
    #[error("flow track {index} has {len} positions, expected {expected} like track 0")]
    RaggedTracks { index: usize, len: usize, expected: usize },
    #[error("TCP position is not finite")]
    NonFiniteTcp,
    #[error("fitting flow step {step} -> {}: {source}", step + 1)]
    Kabsch {
        step: usize,
        #[source]
        source: KabschError,
    },
}

/// Turn a predicted flow into a plan for the gripper whose TCP is at `tcp` (camera frame, t = 0).
///
/// The 5 cm rule (when `cfg.short_rule`): with C the composed plan and L = ‖C·tcp − tcp‖,
/// L < `short_rule_min_m` (or below [`NUMERICAL_ZERO_M`]) gives "no motion"; L < `short_rule_target_m` replaces the
/// steps by the single screw motion exp(s·log C), s = target / L, which scales the translation
/// along the screw axis and the angle alike. For a pure translation the TCP then moves exactly
/// `target`; with rotation it moves along the scaled arc, so its chord is somewhat shorter,
/// and `tcp_translation_m` reports what the returned plan really does. L measures translation
/// only, so a pure rotation about the TCP counts as "no motion", as in the paper.
///
/// With `short_rule` off the chained steps are returned untouched, even when L is 0.
pub fn plan_from_flow(flow: &Flow, tcp: &Point3<f64>, cfg: &PolicyConfig) -> Result<Plan, PlanError> {
    cfg.validate()?;
    if flow.is_empty() {
        return Err(PlanError::EmptyFlow);
    }
    let expected = flow.tracks[0].len();
    if let Some((index, t)) = flow.tracks.iter().enumerate().find(|(_, t)| t.len() != expected) {
        return Err(PlanError::RaggedTracks { index, len: t.len(), expected });
    }
    let horizon = flow.horizon();
    if horizon < 1 {
        return Err(PlanError::HorizonTooShort { horizon });
    }
    if !tcp.coords.iter().all(|c| c.is_finite()) {
        return Err(PlanError::NonFiniteTcp);
    }

    // Distances at t = 0 only, as in aff_exec.py: the same weights serve every step, so a point
    // that drifts away in the prediction keeps the trust it earned by starting near the gripper.
    let weights: Vec<f64> = flow.tracks.iter().map(|t| 1.0 / ((t[0] - tcp).norm() + cfg.beta)).collect();

    let n = cfg.plan_step.min(horizon);
    let mut steps = Vec::with_capacity(n);
    for k in 0..n {
        let fit = weighted_kabsch(&flow.step(k), &flow.step(k + 1), &weights).map_err(|source| PlanError::Kabsch { step: k, source })?;
        steps.push(fit);
    }

    let composed = compose(&steps);
    let length = (composed * tcp - tcp).norm();

    if !cfg.short_rule {
        return Ok(Plan { steps, tcp_translation_m: length, scaled_by: None, no_motion: false });
    }
    // The floor matters when short_rule_min_m is 0: a still flow fits to L ~ 1e-17, not 0, and
    // scaling that by target/L would blow rounding noise up into a 5 cm move.
    if length < cfg.short_rule_min_m || length < NUMERICAL_ZERO_M {
        return Ok(Plan { steps: Vec::new(), tcp_translation_m: 0.0, scaled_by: None, no_motion: true });
    }
    if length < cfg.short_rule_target_m {
        let s = cfg.short_rule_target_m / length;
        let merged = scale_screw(&composed, s);
        return Ok(Plan { tcp_translation_m: (merged * tcp - tcp).norm(), steps: vec![merged], scaled_by: Some(s), no_motion: false });
    }
    Ok(Plan { steps, tcp_translation_m: length, scaled_by: None, no_motion: false })
}

/// C = T_{n-1} ··· T_0: the later step acts on the result of the earlier one.
fn compose(steps: &[Isometry3<f64>]) -> Isometry3<f64> {
    steps.iter().fold(Isometry3::identity(), |acc, step| step * acc)
}

// Below this angle the closed forms of V and V⁻¹ lose digits to cancellation, so their Taylor
// series (truncated well below f64 precision at this angle) take over.
const SMALL_ANGLE: f64 = 0.1;

/// (1 − cos θ)/θ², stable for every θ via 1 − cos θ = 2 sin²(θ/2).
fn coeff_b(theta: f64) -> f64 {
    if theta < 1e-8 {
        return 0.5;
    }
    let h = (0.5 * theta).sin();
    2.0 * h * h / (theta * theta)
}

/// (θ − sin θ)/θ³.
fn coeff_c(theta: f64) -> f64 {
    let t2 = theta * theta;
    if theta < SMALL_ANGLE {
        1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0 - t2 * t2 * t2 / 362_880.0
    } else {
        (theta - theta.sin()) / (t2 * theta)
    }
}

/// (1 − (θ/2)·cot(θ/2))/θ², the [ω]²-coefficient of V⁻¹.
fn coeff_vinv(theta: f64) -> f64 {
    let t2 = theta * theta;
    if theta < SMALL_ANGLE {
        1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30_240.0 + t2 * t2 * t2 / 1_209_600.0
    } else {
        let h = 0.5 * theta;
        (1.0 - h * h.cos() / h.sin()) / t2
    }
}

/// The SO(3) left Jacobian V(ω) = I + B·[ω]× + C·[ω]×².
fn left_jacobian(omega: &Vector3<f64>) -> Matrix3<f64> {
    let theta = omega.norm();
    let w = omega.cross_matrix();
    Matrix3::identity() + w * coeff_b(theta) + w * w * coeff_c(theta)
}

/// V(ω)⁻¹ = I − ½[ω]× + D·[ω]×² (valid for θ < 2π; `scaled_axis` gives θ ≤ π).
fn left_jacobian_inv(omega: &Vector3<f64>) -> Matrix3<f64> {
    let theta = omega.norm();
    let w = omega.cross_matrix();
    Matrix3::identity() - w * 0.5 + w * w * coeff_vinv(theta)
}

/// The SE(3) logarithm as (ω, ρ): rotation vector (angle ≤ π) and the translational part, so
/// that `se3_exp(ω, ρ)` gives back `x`.
pub fn se3_log(x: &Isometry3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let omega = x.rotation.scaled_axis();
    let rho = left_jacobian_inv(&omega) * x.translation.vector;
    (omega, rho)
}

/// The SE(3) exponential of the twist (ω, ρ).
pub fn se3_exp(omega: &Vector3<f64>, rho: &Vector3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::from(left_jacobian(omega) * rho), UnitQuaternion::from_scaled_axis(*omega))
}

/// exp(s·log x): the same screw axis, with angle and translation along the axis both times s.
pub fn scale_screw(x: &Isometry3<f64>, s: f64) -> Isometry3<f64> {
    let (omega, rho) = se3_log(x);
    se3_exp(&(omega * s), &(rho * s))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::seed::SeedRng;
    use nalgebra::Unit;

    fn tcp() -> Point3<f64> {
        Point3::new(0.05, 0.1, 0.6)
    }

    /// Query points in a cube of half-size `half` around the TCP.
    fn cloud(rng: &mut SeedRng, n: usize, half: f64) -> Vec<Point3<f64>> {
        let c = tcp();
        (0..n).map(|_| c + Vector3::new(rng.range(-half, half), rng.range(-half, half), rng.range(-half, half))).collect()
    }

    /// A flow whose points all follow `motions[k]` from step k to k + 1.
    fn rigid_flow(start: &[Point3<f64>], motions: &[Isometry3<f64>]) -> Flow {
        let tracks = start
            .iter()
            .map(|p| {
                let mut track = vec![*p];
                for m in motions {
                    let last = *track.last().unwrap();
                    track.push(m * last);
                }
                track
            })
            .collect();
        Flow { tracks }
    }

    fn shift(x: f64, y: f64, z: f64) -> Isometry3<f64> {
        Isometry3::translation(x, y, z)
    }

    /// A rotation by `angle` about the axis through `at` along `dir`.
    fn hinge(at: Point3<f64>, dir: Vector3<f64>, angle: f64) -> Isometry3<f64> {
        let r = UnitQuaternion::from_axis_angle(&Unit::new_normalize(dir), angle);
        Isometry3::from_parts(Translation3::from(at.coords - r * at.coords), r)
    }

    fn close(a: &Isometry3<f64>, b: &Isometry3<f64>, tol: f64) -> bool {
        a.rotation.angle_to(&b.rotation) < tol && (a.translation.vector - b.translation.vector).norm() < tol
    }

    fn random_isometry(rng: &mut SeedRng, max_angle: f64) -> Isometry3<f64> {
        let axis = Vector3::new(rng.normal(), rng.normal(), rng.normal()).normalize();
        let t = Vector3::new(rng.range(-0.2, 0.2), rng.range(-0.2, 0.2), rng.range(-0.2, 0.2));
        Isometry3::from_parts(Translation3::from(t), UnitQuaternion::from_scaled_axis(axis * rng.range(0.0, max_angle)))
    }

    #[test]
    fn three_two_centimetre_steps_are_chained_unscaled() {
        let mut rng = SeedRng::new(10);
        let flow = rigid_flow(&cloud(&mut rng, 40, 0.08), &[shift(0.02, 0.0, 0.0); 3]);
        let plan = plan_from_flow(&flow, &tcp(), &PolicyConfig::default()).unwrap();
        assert_eq!(plan.steps.len(), 3);
        assert!(!plan.no_motion);
        assert_eq!(plan.scaled_by, None);
        assert!((plan.tcp_translation_m - 0.06).abs() < 1e-12);
        for step in &plan.steps {
            assert!(close(step, &shift(0.02, 0.0, 0.0), 1e-12));
        }
    }

    #[test]
    fn three_one_centimetre_steps_merge_into_one_five_centimetre_move() {
        let mut rng = SeedRng::new(11);
        let flow = rigid_flow(&cloud(&mut rng, 40, 0.08), &[shift(0.0, -0.01, 0.0); 3]);
        let plan = plan_from_flow(&flow, &tcp(), &PolicyConfig::default()).unwrap();
        assert_eq!(plan.steps.len(), 1);
        let s = plan.scaled_by.expect("the short rule should scale");
        assert!((s - 5.0 / 3.0).abs() < 1e-9);
        assert!((plan.tcp_translation_m - 0.05).abs() < 1e-9);
        let moved = plan.steps[0] * tcp() - tcp();
        assert!((moved - Vector3::new(0.0, -0.05, 0.0)).norm() < 1e-9);
    }

    #[test]
    fn a_millimetre_in_total_is_no_motion() {
        let mut rng = SeedRng::new(12);
        let third = 0.001 / 3.0;
        let flow = rigid_flow(&cloud(&mut rng, 40, 0.08), &[shift(third, 0.0, 0.0); 3]);
        let plan = plan_from_flow(&flow, &tcp(), &PolicyConfig::default()).unwrap();
        assert!(plan.no_motion);
        assert!(plan.steps.is_empty());
        assert_eq!(plan.tcp_translation_m, 0.0);
        assert_eq!(plan.scaled_by, None);
    }

    #[test]
    fn a_door_hinge_composes_to_the_full_rotation() {
        let mut rng = SeedRng::new(13);
        let axis_at = tcp() + Vector3::new(0.3, 0.0, 0.0);
        let vertical = Vector3::new(0.0, 1.0, 0.0); // optical frame: y points down
        let per_step = hinge(axis_at, vertical, 8f64.to_radians());
        let flow = rigid_flow(&cloud(&mut rng, 60, 0.08), &[per_step; 3]);
        let plan = plan_from_flow(&flow, &tcp(), &PolicyConfig::default()).unwrap();
        assert_eq!(plan.steps.len(), 3);
        assert_eq!(plan.scaled_by, None);
        let expected = hinge(axis_at, vertical, 24f64.to_radians());
        assert!(close(&compose(&plan.steps), &expected, 1e-9));
        let chord = 2.0 * 0.3 * 12f64.to_radians().sin();
        assert!((plan.tcp_translation_m - chord).abs() < 1e-9);
    }

    #[test]
    fn a_short_hinge_motion_is_scaled_about_the_same_axis() {
        let mut rng = SeedRng::new(14);
        let axis_at = tcp() + Vector3::new(0.3, 0.0, 0.0);
        let vertical = Vector3::new(0.0, 1.0, 0.0);
        let per_step = hinge(axis_at, vertical, 1f64.to_radians());
        let flow = rigid_flow(&cloud(&mut rng, 60, 0.08), &[per_step; 3]);
        let plan = plan_from_flow(&flow, &tcp(), &PolicyConfig::default()).unwrap();
        let s = plan.scaled_by.expect("a 1.6 cm chord is short");
        let chord = 2.0 * 0.3 * 1.5f64.to_radians().sin();
        assert!((s - 0.05 / chord).abs() < 1e-9);
        let merged = plan.steps[0];
        assert!((merged.rotation.angle() - s * 3f64.to_radians()).abs() < 1e-9);
        // The hinge line stays fixed: the scaled motion is still a rotation about it.
        for h in [-0.2, 0.0, 0.3] {
            let on_axis = axis_at + vertical * h;
            assert!((merged * on_axis - on_axis).norm() < 1e-9);
        }
        // The arc is scaled, so the chord falls a little short of 5 cm.
        let moved = (merged * tcp() - tcp()).norm();
        assert!((plan.tcp_translation_m - moved).abs() < 1e-15);
        assert!(moved < 0.05 && moved > 0.049);
    }

    #[test]
    fn screw_scaling_keeps_the_axis_and_scales_the_angle() {
        let mut rng = SeedRng::new(15);
        for _ in 0..20 {
            let c = random_isometry(&mut rng, 1.5);
            assert!(close(&scale_screw(&c, 1.0), &c, 1e-12));
            let half = scale_screw(&c, 0.5);
            assert!(close(&(half * half), &c, 1e-12));
            assert!(close(&scale_screw(&c, 2.0), &(c * c), 1e-12));
            let s = 1.7;
            let scaled = scale_screw(&c, s);
            assert!((scaled.rotation.angle() - s * c.rotation.angle()).abs() < 1e-12);
            let (a, b) = (c.rotation.axis().unwrap(), scaled.rotation.axis().unwrap());
            assert!((a.into_inner() - b.into_inner()).norm() < 1e-12);
            assert!(close(&scale_screw(&c, 0.0), &Isometry3::identity(), 1e-15));
        }
    }

    #[test]
    fn log_and_exp_are_inverse_across_small_and_large_angles() {
        let mut rng = SeedRng::new(16);
        let axis = Vector3::new(0.3, -0.8, 0.5).normalize();
        let rho = Vector3::new(0.02, 0.05, -0.03);
        for angle in [0.0, 1e-12, 1e-6, 0.01, 0.0999, 0.1, 0.1001, 1.0, 3.0, 3.1] {
            let x = se3_exp(&(axis * angle), &rho);
            let (w, r) = se3_log(&x);
            assert!((w - axis * angle).norm() < 1e-12, "omega at {angle}");
            assert!((r - rho).norm() < 1e-12, "rho at {angle}");
            assert!(close(&se3_exp(&w, &r), &x, 1e-12));
        }
        for _ in 0..50 {
            let x = random_isometry(&mut rng, 3.1);
            let (w, r) = se3_log(&x);
            assert!(close(&se3_exp(&w, &r), &x, 1e-12));
        }
        // A pure translation's twist is the translation itself.
        let (w, r) = se3_log(&shift(0.1, -0.2, 0.3));
        assert_eq!(w, Vector3::zeros());
        assert!((r - Vector3::new(0.1, -0.2, 0.3)).norm() < 1e-15);
    }

    #[test]
    fn the_taylor_branches_meet_the_closed_forms() {
        let below = SMALL_ANGLE * (1.0 - 1e-12);
        let above = SMALL_ANGLE * (1.0 + 1e-12);
        assert!((coeff_c(below) - coeff_c(above)).abs() < 1e-12);
        assert!((coeff_vinv(below) - coeff_vinv(above)).abs() < 1e-12);
        assert!((coeff_b(1e-9) - coeff_b(1e-7)).abs() < 1e-12);
    }

    #[test]
    fn short_rule_off_keeps_the_chained_steps() {
        let mut rng = SeedRng::new(17);
        let cfg = PolicyConfig { short_rule: false, ..PolicyConfig::default() };
        let pts = cloud(&mut rng, 40, 0.08);
        let plan = plan_from_flow(&rigid_flow(&pts, &[shift(0.01, 0.0, 0.0); 3]), &tcp(), &cfg).unwrap();
        assert_eq!(plan.steps.len(), 3);
        assert_eq!(plan.scaled_by, None);
        assert!((plan.tcp_translation_m - 0.03).abs() < 1e-12);
        let still = plan_from_flow(&rigid_flow(&pts, &[Isometry3::identity(); 3]), &tcp(), &cfg).unwrap();
        assert!(!still.no_motion);
        assert_eq!(still.steps.len(), 3);
        assert!(still.tcp_translation_m < 1e-12);
    }

    #[test]
    fn plan_step_limits_the_chain() {
        let mut rng = SeedRng::new(18);
        let first = shift(0.06, 0.0, 0.0);
        let later = hinge(tcp() + Vector3::new(0.0, 0.0, 0.2), Vector3::x(), 0.3);
        let flow = rigid_flow(&cloud(&mut rng, 40, 0.08), &[first, shift(0.0, 0.03, 0.0), later]);
        let one = PolicyConfig { plan_step: 1, ..PolicyConfig::default() };
        let plan = plan_from_flow(&flow, &tcp(), &one).unwrap();
        assert_eq!(plan.steps.len(), 1);
        assert!(close(&plan.steps[0], &first, 1e-12));
        assert!((plan.tcp_translation_m - 0.06).abs() < 1e-12);

        let many = PolicyConfig { plan_step: 10, ..PolicyConfig::default() };
        assert_eq!(plan_from_flow(&flow, &tcp(), &many).unwrap().steps.len(), 3);
    }

    #[test]
    fn small_beta_trusts_the_points_near_the_gripper() {
        let mut rng = SeedRng::new(19);
        let mut tracks: Vec<Vec<Point3<f64>>> =
            cloud(&mut rng, 8, 0.02).into_iter().map(|p| (0..4).map(|k| p + Vector3::x() * (0.02 * k as f64)).collect()).collect();
        // One track a metre away that moves sideways instead.
        let far = tcp() + Vector3::new(0.0, 0.0, 1.0);
        tracks.push((0..4).map(|k| far + Vector3::y() * (0.1 * k as f64)).collect());
        let flow = Flow { tracks };
        let tcp_error = |beta: f64| {
            let cfg = PolicyConfig { beta, ..PolicyConfig::default() };
            let plan = plan_from_flow(&flow, &tcp(), &cfg).unwrap();
            let moved = compose(&plan.steps) * tcp() - tcp();
            (moved - Vector3::new(0.06, 0.0, 0.0)).norm()
        };
        let (sharp, flat) = (tcp_error(0.001), tcp_error(100.0));
        assert!(flat > 0.003, "uniform weights should let the far track pull, got {flat}");
        assert!(sharp < 0.25 * flat, "small beta: {sharp}, large beta: {flat}");
    }

    #[test]
    fn malformed_flows_are_refused() {
        let cfg = PolicyConfig::default();
        let p = tcp();
        assert_eq!(plan_from_flow(&Flow { tracks: vec![] }, &p, &cfg), Err(PlanError::EmptyFlow));
        let static_flow = Flow { tracks: vec![vec![p]; 5] };
        assert_eq!(plan_from_flow(&static_flow, &p, &cfg), Err(PlanError::HorizonTooShort { horizon: 0 }));
        assert_eq!(plan_from_flow(&Flow { tracks: vec![vec![]] }, &p, &cfg), Err(PlanError::HorizonTooShort { horizon: 0 }));
        let ragged = Flow { tracks: vec![vec![p; 4], vec![p; 4], vec![p; 3]] };
        assert_eq!(plan_from_flow(&ragged, &p, &cfg), Err(PlanError::RaggedTracks { index: 2, len: 3, expected: 4 }));
        let good = Flow { tracks: vec![vec![p; 4]; 3] };
        assert_eq!(plan_from_flow(&good, &Point3::new(f64::NAN, 0.0, 0.0), &cfg), Err(PlanError::NonFiniteTcp));
        let mut bad = good.clone();
        bad.tracks[1][2] = Point3::new(0.0, f64::INFINITY, 0.0);
        let err = plan_from_flow(&bad, &p, &cfg).unwrap_err();
        assert!(matches!(err, PlanError::Kabsch { step: 1, .. }), "{err:?}");
        assert!(err.to_string().contains("step 1 -> 2"));
        let broken = PolicyConfig { plan_step: 0, ..cfg };
        assert!(matches!(plan_from_flow(&good, &p, &broken), Err(PlanError::InvalidConfig(_))));
    }

    #[test]
    fn zero_minimum_still_treats_a_still_flow_as_no_motion() {
        let mut rng = SeedRng::new(20);
        let cfg = PolicyConfig { short_rule_min_m: 0.0, ..PolicyConfig::default() };
        let flow = rigid_flow(&cloud(&mut rng, 20, 0.08), &[Isometry3::identity(); 3]);
        let plan = plan_from_flow(&flow, &tcp(), &cfg).unwrap();
        assert!(plan.no_motion && plan.steps.is_empty());
    }
}
