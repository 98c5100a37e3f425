//! The native `osc` controller's law: Khatib's operational-space control, built as Deoxys's
//! OSC_POSE builds it (the paper's real robot: its gains, damping, residual mass and orientation
//! error), with robosuite's nullspace posture and the reference's velocity fed forward. Pure
//! arithmetic on the engine's task state, so its properties are tested without an engine
//! (docs/controllers.md):
//!
//! ```text
//! τ = Jᵀ Λ [Kp_p e_p + Kd_p (v_ref − v); Kp_o e_o + Kd_o (ω_ref − ω)] + N M (kp_n (q₀ − q) − kd_n q̇) + bias
//! ```
//!
//! M is the engine's mass matrix with the residual mass added to its diagonal, Λ = (J M⁻¹ Jᵀ)⁻¹
//! the TCP's task-space inertia, N = I − Jᵀ J̄ᵀ with J̄ = M⁻¹ Jᵀ Λ, so the posture term moves no
//! part of the task; (v, ω) = J q̇; e_o is Deoxys's orientation error. Deoxys and robosuite
//! decouple the two parts (`decoupled`: Λ_p = (J_p M⁻¹ J_pᵀ)⁻¹ on the force, Λ_o on the moment),
//! which on robosuite's Panda, whose armature is most of the wrist's inertia, lets each part's
//! command push the other: a 10 cm, 30° move then trails by 12 mm and rings at about 1 Hz for a
//! second after the reference stops, against at most 3.6 mm and settled half a second after it
//! with the whole Λ, which is the default.

use nalgebra::{Isometry3, Matrix3, Matrix6, SMatrix, SVector, UnitQuaternion, Vector3, Vector6};

use crate::control::config::OscConfig;
use crate::sim::{ArmState, TaskState};

type Matrix7 = SMatrix<f64, 7, 7>;
type Vector7 = SVector<f64, 7>;
type Jacobian = SMatrix<f64, 6, 7>;

/// Singular values below this are dropped when a task-space inertia is inverted: near a
/// singularity the law then pushes along no lost direction rather than without bound.
const PINV_EPS: f64 = 1e-9;

/// The law's gains: stiffness kp (1/s²) and damping kd (1/s) of each part, already divided by
/// the task-space inertia that Λ multiplies back in.
#[derive(Debug, Clone, PartialEq)]
pub struct OscGains {
    pub kp_pos: f64,
    pub kd_pos: f64,
    pub kp_rot: f64,
    pub kd_rot: f64,
    pub posture_kp: f64,
    pub posture_kd: f64,
    /// Added to the mass matrix's diagonal (Deoxys's `residual_mass_vec`).
    pub residual_mass: [f64; 7],
    /// Position and orientation each through its own inertia (Deoxys's and robosuite's
    /// structure) rather than through the whole Λ.
    pub decoupled: bool,
}

impl OscGains {
    /// The configured stiffnesses with Deoxys's damping, kd = 2√kp: critical for the unit-mass
    /// dynamics Λ leaves each task direction with (a damping ratio of √2 for the rotation, whose
    /// half-angle error halves its stiffness), and robosuite's for the posture.
    pub fn from_config(c: &OscConfig) -> Self {
        let kd = |kp: f64| 2.0 * kp.sqrt();
        Self {
            kp_pos: c.kp_translation,
            kd_pos: kd(c.kp_translation),
            kp_rot: c.kp_rotation,
            kd_rot: kd(c.kp_rotation),
            posture_kp: c.posture_kp,
            posture_kd: kd(c.posture_kp),
            residual_mass: c.residual_mass,
            decoupled: c.decoupled,
        }
    }
}

/// What the law tracks: a TCP pose (base frame) and its velocity, linear and angular (world axes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseRef {
    pub pose: Isometry3<f64>,
    pub linear: Vector3<f64>,
    pub angular: Vector3<f64>,
}

impl PoseRef {
    pub fn at_rest(pose: Isometry3<f64>) -> Self {
        Self { pose, linear: Vector3::zeros(), angular: Vector3::zeros() }
    }
}

/// Deoxys's orientation error: the vector part of the quaternion that turns `have` into `want`
/// (R_want · R_haveᵀ), taken with w ≥ 0 so it turns the short way: the rotation's axis times
/// sin(θ/2). About half the axis-angle for small errors, so Deoxys's rotational stiffness is
/// about half its number per radian; bounded by 1 for large ones.
pub fn orientation_error(want: &UnitQuaternion<f64>, have: &UnitQuaternion<f64>) -> Vector3<f64> {
    let d = (want * have.inverse()).into_inner();
    if d.w < 0.0 {
        -d.imag()
    } else {
        d.imag()
    }
}

/// The operational-space matrices at one instant of the arm.
#[derive(Debug, Clone, PartialEq)]
pub struct OpSpace {
    pub m_inv: Matrix7,
    /// Λ = (J M⁻¹ Jᵀ)⁻¹, the TCP's task-space inertia.
    pub lambda: Matrix6<f64>,
    /// N = I − Jᵀ J̄ᵀ: joint torques it passes exert no force on the TCP (J̄ᵀ N = 0).
    pub nullspace: Matrix7,
    /// J̄ᵀ = Λ J M⁻¹: the task-space force a joint torque exerts.
    pub jbar_t: SMatrix<f64, 6, 7>,
}

impl OpSpace {
    pub fn of(mass: &Matrix7, j: &Jacobian) -> Self {
        let m_inv = inverse7(mass);
        let lambda = inverse6(&(j * m_inv * j.transpose()));
        let jbar_t = lambda * j * m_inv;
        let nullspace = Matrix7::identity() - j.transpose() * jbar_t;
        Self { m_inv, lambda, nullspace, jbar_t }
    }

    /// Deoxys's and robosuite's inertias of the position alone and of the orientation alone.
    pub fn decoupled(&self, j: &Jacobian) -> (Matrix3<f64>, Matrix3<f64>) {
        let (jp, jo) = (j.fixed_rows::<3>(0), j.fixed_rows::<3>(3));
        (inverse3(&(jp * self.m_inv * jp.transpose())), inverse3(&(jo * self.m_inv * jo.transpose())))
    }
}

/// The inverse of a symmetric positive semi-definite matrix: by Cholesky (a physics step's
/// usual case, several times cheaper than an SVD), else, at a singularity of the arm, the
/// pseudo-inverse. One function per size: nalgebra's SVD does not take a generic size.
macro_rules! spd_inverse {
    ($name:ident, $n:literal) => {
        fn $name(a: &SMatrix<f64, $n, $n>) -> SMatrix<f64, $n, $n> {
            match a.cholesky() {
                Some(c) => c.inverse(),
                None => a.pseudo_inverse(PINV_EPS).unwrap_or_else(|_| SMatrix::zeros()),
            }
        }
    };
}
spd_inverse!(inverse3, 3);
spd_inverse!(inverse6, 6);
spd_inverse!(inverse7, 7);

/// The mass matrix the law computes with: the engine's plus the residual mass on its diagonal.
pub fn controller_mass(task: &TaskState, g: &OscGains) -> Matrix7 {
    task.mass + Matrix7::from_diagonal(&Vector7::from(g.residual_mass))
}

/// The joint torques that drive the TCP towards `r`, the redundant joint towards `posture`, with
/// the engine's bias forces fed forward.
pub fn osc_torques(s: &ArmState, task: &TaskState, r: &PoseRef, posture: &[f64; 7], g: &OscGains) -> [f64; 7] {
    let mass = controller_mass(task, g);
    let ops = OpSpace::of(&mass, &task.jacobian);
    let qd = Vector7::from(s.qd);
    let twist = task.jacobian * qd;
    let (v, w) = (twist.fixed_rows::<3>(0), twist.fixed_rows::<3>(3));
    let e_pos = r.pose.translation.vector - task.tcp.translation.vector;
    let e_rot = orientation_error(&r.pose.rotation, &task.tcp.rotation);
    // The accelerations the spring-dampers ask of the TCP, then the wrench that gives them.
    let a_pos = g.kp_pos * e_pos + g.kd_pos * (r.linear - v);
    let a_rot = g.kp_rot * e_rot + g.kd_rot * (r.angular - w);
    let wrench = if g.decoupled {
        let (lambda_pos, lambda_ori) = ops.decoupled(&task.jacobian);
        let (force, moment) = (lambda_pos * a_pos, lambda_ori * a_rot);
        Vector6::new(force.x, force.y, force.z, moment.x, moment.y, moment.z)
    } else {
        ops.lambda * Vector6::new(a_pos.x, a_pos.y, a_pos.z, a_rot.x, a_rot.y, a_rot.z)
    };
    let pull = mass * (g.posture_kp * (Vector7::from(*posture) - Vector7::from(s.q)) - g.posture_kd * qd);
    let tau = task.jacobian.transpose() * wrench + ops.nullspace * pull + Vector7::from(s.bias);
    tau.into()
}

#[cfg(test)]
mod tests {
    use nalgebra::{Translation3, Unit};

    use super::*;

    fn gains() -> OscGains {
        OscGains::from_config(&OscConfig::default())
    }

    /// A well-conditioned symmetric positive definite matrix and a full-rank Jacobian, from a
    /// fixed pseudo-random sequence: no particular arm, any arm's algebra.
    fn arm_like() -> (Matrix7, Jacobian) {
        let mut x = 0.3_f64;
        let mut next = move || {
            x = (x * 9301.0 + 0.49297).fract();
            x - 0.5
        };
        let a = Matrix7::from_fn(|_, _| next());
        let mass = a * a.transpose() + Matrix7::from_diagonal_element(0.5);
        (mass, Jacobian::from_fn(|_, _| next()))
    }

    fn state(q: [f64; 7], qd: [f64; 7]) -> ArmState {
        ArmState { q, qd, bias: [0.5, -1.0, 2.0, 0.25, -0.125, 3.0, -2.0] }
    }

    #[test]
    fn gains_are_deoxys_stiffnesses_critically_damped() {
        let g = gains();
        assert_eq!((g.kp_pos, g.kp_rot, g.posture_kp), (150.0, 250.0, 10.0));
        assert_eq!((g.kd_pos, g.kd_rot, g.posture_kd), (2.0 * 150f64.sqrt(), 2.0 * 250f64.sqrt(), 2.0 * 10f64.sqrt()));
        assert_eq!(g.residual_mass, [0.0, 0.0, 0.0, 0.0, 0.1, 0.5, 0.5]);
        assert!(!g.decoupled);
    }

    #[test]
    fn a_known_jacobian_and_mass_give_the_known_torques() {
        // Joints 1-6 move the TCP along and about the world axes one each, with 2 kg (kg·m²) of
        // inertia apiece; joint 7 moves nothing, so it is the whole nullspace.
        let g = OscGains { residual_mass: [0.0; 7], ..gains() };
        let jacobian = Jacobian::from_fn(|r, c| if r == c { 1.0 } else { 0.0 });
        let task = TaskState { tcp: Isometry3::identity(), jacobian, mass: Matrix7::from_diagonal_element(2.0) };
        let want = Isometry3::from_parts(Translation3::new(0.01, 0.0, -0.02), UnitQuaternion::from_euler_angles(0.0, 0.0, 0.1));
        let (q, posture) = ([0.0; 7], [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.3]);
        let s = state(q, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1]);
        let tau = osc_torques(&s, &task, &PoseRef::at_rest(want), &posture, &g);
        let expected = [
            2.0 * 150.0 * 0.01,
            0.0,
            2.0 * 150.0 * -0.02,
            0.0,
            0.0,
            2.0 * 250.0 * (0.05f64).sin(),
            2.0 * (10.0 * 0.3 - g.posture_kd * 0.1),
        ];
        for i in 0..7 {
            assert!((tau[i] - s.bias[i] - expected[i]).abs() < 1e-12, "joint {i}: {} against {}", tau[i] - s.bias[i], expected[i]);
        }
    }

    #[test]
    fn the_nullspace_term_moves_no_part_of_the_task() {
        let (mass, jacobian) = arm_like();
        let task = TaskState { tcp: Isometry3::identity(), jacobian, mass };
        let g = gains();
        let want = PoseRef {
            pose: Isometry3::from_parts(Translation3::new(0.02, -0.01, 0.03), UnitQuaternion::from_euler_angles(0.1, -0.2, 0.05)),
            linear: Vector3::new(0.1, 0.0, -0.05),
            angular: Vector3::new(0.0, 0.3, 0.0),
        };
        let qd = [0.1, -0.2, 0.05, 0.3, -0.1, 0.2, -0.4];
        let q = [0.2, -0.1, 0.4, -1.5, 0.3, 1.2, 0.7];
        let tau_at_posture = Vector7::from(osc_torques(&state(q, qd), &task, &want, &q, &g));
        let tau_pulled = Vector7::from(osc_torques(&state(q, qd), &task, &want, &[0.0; 7], &g));
        let pull = tau_pulled - tau_at_posture;
        assert!(pull.norm() > 1.0, "the posture pulls: {pull}");
        // The difference accelerates the TCP by nothing and exerts no force on it.
        let mass = controller_mass(&task, &g);
        let ops = OpSpace::of(&mass, &jacobian);
        let accel = jacobian * ops.m_inv * pull;
        assert!(accel.norm() < 1e-9 * pull.norm() && (ops.jbar_t * pull).norm() < 1e-9 * pull.norm(), "{accel} {}", ops.jbar_t * pull);
        // The task-space force is the decoupled wrench, with or without the posture.
        let bias = Vector7::from(state(q, qd).bias);
        let wrench = ops.jbar_t * (tau_pulled - bias);
        assert!((wrench - ops.jbar_t * (tau_at_posture - bias)).norm() < 1e-9 * wrench.norm(), "{wrench}");
    }

    #[test]
    fn at_the_reference_and_the_posture_at_rest_the_torque_is_the_bias() {
        let (mass, jacobian) = arm_like();
        let pose = Isometry3::from_parts(Translation3::new(0.5, 0.1, 0.3), UnitQuaternion::from_euler_angles(3.0, 0.1, 0.2));
        let task = TaskState { tcp: pose, jacobian, mass };
        let s = state([0.2, -0.1, 0.4, -1.5, 0.3, 1.2, 0.7], [0.0; 7]);
        let tau = osc_torques(&s, &task, &PoseRef::at_rest(pose), &s.q, &gains());
        // To the rounding of the pose's own rotation error (R Rᵀ is I to 1e-16).
        assert!((Vector7::from(tau) - Vector7::from(s.bias)).norm() < 1e-12, "{tau:?} against {:?}", s.bias);
    }

    #[test]
    fn the_whole_inertia_gives_the_tcp_the_commanded_acceleration() {
        // At rest, J M⁻¹ (τ − bias) is the TCP's acceleration: with the whole Λ it is the
        // spring's command in each part alone; decoupled, each part's command leaks into the other.
        let (mass, jacobian) = arm_like();
        let task = TaskState { tcp: Isometry3::identity(), jacobian, mass };
        let want = Isometry3::translation(0.01, -0.02, 0.005);
        let s = state([0.1; 7], [0.0; 7]);
        let commanded = Vector6::new(150.0 * 0.01, 150.0 * -0.02, 150.0 * 0.005, 0.0, 0.0, 0.0);
        let accel = |g: &OscGains| {
            let tau = Vector7::from(osc_torques(&s, &task, &PoseRef::at_rest(want), &s.q, g)) - Vector7::from(s.bias);
            jacobian * OpSpace::of(&controller_mass(&task, g), &jacobian).m_inv * tau
        };
        let whole = accel(&gains());
        assert!((whole - commanded).norm() < 1e-9 * commanded.norm(), "{whole}");
        let split = accel(&OscGains { decoupled: true, ..gains() });
        assert!((split.fixed_rows::<3>(0) - commanded.fixed_rows::<3>(0)).norm() < 1e-9, "{split}");
        assert!(split.fixed_rows::<3>(3).norm() > 1e-3, "the force leaks into the rotation: {split}");
    }

    #[test]
    fn moving_with_the_reference_exerts_no_task_force() {
        // The reference's velocity is fed forward: a TCP on the reference, moving with it, is left
        // alone (only the nullspace damping acts).
        let (mass, jacobian) = arm_like();
        let pose = Isometry3::translation(0.4, 0.0, 0.2);
        let task = TaskState { tcp: pose, jacobian, mass };
        let qd = Vector7::from([0.1, -0.2, 0.05, 0.3, -0.1, 0.2, -0.4]);
        let twist = jacobian * qd;
        let r = PoseRef { pose, linear: twist.fixed_rows::<3>(0).into_owned(), angular: twist.fixed_rows::<3>(3).into_owned() };
        let s = state([0.1; 7], qd.into());
        let g = gains();
        let tau = Vector7::from(osc_torques(&s, &task, &r, &s.q, &g)) - Vector7::from(s.bias);
        let ops = OpSpace::of(&controller_mass(&task, &g), &jacobian);
        assert!((ops.jbar_t * tau).norm() < 1e-9 * tau.norm().max(1.0), "{}", ops.jbar_t * tau);
    }

    #[test]
    fn at_a_singularity_the_torques_stay_finite() {
        // A Jacobian that has lost a direction (the arm stretched out): Λ⁻¹ is singular, and the
        // pseudo-inverse drops the lost direction instead of dividing by zero.
        let (mass, mut jacobian) = arm_like();
        jacobian.set_row(2, &(jacobian.row(0) * 2.0));
        let task = TaskState { tcp: Isometry3::identity(), jacobian, mass };
        let s = state([0.1; 7], [0.05; 7]);
        let tau = osc_torques(&s, &task, &PoseRef::at_rest(Isometry3::translation(0.01, 0.01, 0.01)), &[0.0; 7], &gains());
        assert!(tau.iter().all(|t| t.is_finite() && t.abs() < 1e3), "{tau:?}");
    }

    #[test]
    fn the_orientation_error_is_the_axis_times_the_half_angle_sine() {
        let have = UnitQuaternion::from_euler_angles(0.3, -1.0, 2.0);
        let axis = Unit::new_normalize(Vector3::new(1.0, 2.0, -0.5));
        for angle in [0.0, 0.01, 0.3, 2.0, 3.1] {
            let want = UnitQuaternion::from_axis_angle(&axis, angle) * have;
            let e = orientation_error(&want, &have);
            assert!((e - axis.into_inner() * (angle / 2.0).sin()).norm() < 1e-12, "{angle}: {e}");
        }
        // Past a half turn the short way is the other way round, and either quaternion of a
        // rotation gives the same error.
        let want = UnitQuaternion::from_axis_angle(&axis, 4.0) * have;
        let e = orientation_error(&want, &have);
        assert!((e + axis.into_inner() * ((2.0 * std::f64::consts::PI - 4.0) / 2.0).sin()).norm() < 1e-12, "{e}");
        let flipped = UnitQuaternion::new_unchecked(-want.into_inner());
        assert!((orientation_error(&flipped, &have) - e).norm() < 1e-15);
    }
}
