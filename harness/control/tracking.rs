//! Joint tracking: joint impedance about the Ruckig reference plus the engine's own bias forces,
//! evaluated at every physics step (docs/conventions.md).

use super::controller::steps_for;
use super::trajectory::Segment;
use crate::control::config::ControlConfig;
use crate::sim::{ArmState, SimError, Step};

/// τ = Kp (q_ref − q) + Kd (q̇_ref − q̇) + bias.
pub fn impedance(s: &ArmState, q_ref: &[f64; 7], qd_ref: &[f64; 7], cfg: &ControlConfig) -> [f64; 7] {
    let mut tau = [0.0; 7];
    for i in 0..7 {
        tau[i] = cfg.kp[i] * (q_ref[i] - s.q[i]) + cfg.kd[i] * (qd_ref[i] - s.qd[i]) + s.bias[i];
    }
    tau
}

/// Tracks `seg` from its start to its end, sampling the reference at every physics step.
pub fn follow(engine: &mut dyn Step, seg: &Segment, cfg: &ControlConfig) -> Result<(), SimError> {
    let t0 = engine.time();
    let n = steps_for(engine, seg.duration_s).max(1);
    engine.run(n, &mut |t, s| {
        let (q, qd) = seg.at(t - t0);
        impedance(s, &q, &qd, cfg)
    })
}

/// Holds the arm at `q` for `seconds`.
pub fn hold(engine: &mut dyn Step, q: &[f64; 7], seconds: f64, cfg: &ControlConfig) -> Result<(), SimError> {
    let n = steps_for(engine, seconds);
    engine.run(n, &mut |_, s| impedance(s, q, &[0.0; 7], cfg))
}
