//! The rules of the config tree that serde's types cannot state: ranges, finite numbers, and
//! values that must agree with each other. Each broken rule is named by its dotted field.

use super::config::{Config, ControllerKind};
use super::config_load::BACKENDS;
use crate::policy::PlanError;

/// The rules serde cannot check, as (dotted field, reason).
pub(super) fn validate_config(c: &Config) -> Result<(), (String, String)> {
    fn err<T>(field: &str, reason: impl Into<String>) -> Result<T, (String, String)> {
        Err((field.to_string(), reason.into()))
    }
    fn positive(field: &str, v: f64) -> Result<(), (String, String)> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            err(field, format!("must be finite and > 0, got {v}"))
        }
    }
    fn non_negative(field: &str, v: f64) -> Result<(), (String, String)> {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            err(field, format!("must be finite and >= 0, got {v}"))
        }
    }

    let run = &c.run;
    if !BACKENDS.contains(&run.backend.as_str()) {
        return err("run.backend", format!("must be one of {}, got `{}`", BACKENDS.join(", "), run.backend));
    }
    if run.trials < 1 {
        return err("run.trials", "must be at least 1");
    }
    if run.tasks_file.as_os_str().is_empty() {
        return err("run.tasks_file", "must name a file");
    }
    if run.tasks.as_ref().is_some_and(|t| t.is_empty()) {
        return err("run.tasks", "must name at least one task (or be null for all)");
    }
    positive("run.wall_timeout_s", run.wall_timeout_s)?;

    let cam = &c.camera;
    if !cam.position_m.iter().all(|x| x.is_finite()) {
        return err("camera.position_m", "must be finite");
    }
    let norm = cam.quat_wxyz.iter().map(|x| x * x).sum::<f64>().sqrt();
    if !(norm.is_finite() && (norm - 1.0).abs() <= 0.01) {
        return err("camera.quat_wxyz", format!("must be a unit quaternion, got norm {norm}"));
    }
    if cam.width == 0 {
        return err("camera.width", "must be > 0");
    }
    if cam.height == 0 {
        return err("camera.height", "must be > 0");
    }
    if !(cam.fovy_deg > 0.0 && cam.fovy_deg < 180.0) {
        return err("camera.fovy_deg", format!("must be in (0, 180), got {}", cam.fovy_deg));
    }

    let obs = &c.observe;
    positive("observe.voxel_m", obs.voxel_m)?;
    if obs.max_points < 1 {
        return err("observe.max_points", "must be at least 1");
    }
    non_negative("observe.min_depth_m", obs.min_depth_m)?;
    if !(obs.max_depth_m.is_finite() && obs.max_depth_m > obs.min_depth_m) {
        return err("observe.max_depth_m", format!("must be finite and > min_depth_m ({}), got {}", obs.min_depth_m, obs.max_depth_m));
    }
    for (axis, r) in ["x", "y", "z"].iter().zip(&obs.workspace_m) {
        if !(r[0].is_finite() && r[1].is_finite() && r[0] < r[1]) {
            return err(&format!("observe.workspace_m.{axis}"), format!("must be a finite [lo, hi] with lo < hi, got {r:?}"));
        }
    }
    // The observe options name their own field; prefix it with the section.
    let within = |section: &str, checked: Result<(), crate::observe::ObserveError>| match checked {
        Ok(()) => Ok(()),
        Err(crate::observe::ObserveError::InvalidOption { field, reason }) => err(&format!("{section}.{field}"), reason),
        Err(other) => err(section, other.to_string()),
    };
    within("observe.query", obs.query.validate())?;
    within("observe.robot_mask", obs.robot_mask.validate())?;
    non_negative("observe.depth_noise_m", obs.depth_noise_m)?;
    if obs.max_empty_queries < 1 {
        return err("observe.max_empty_queries", "must be at least 1");
    }

    if c.flow.horizon < 1 {
        return err("flow.horizon", "must be at least 1");
    }
    positive("flow.server_timeout_s", c.flow.server_timeout_s)?;

    if let Err(e) = c.policy.validate() {
        let msg = match e {
            PlanError::InvalidConfig(m) => m,
            other => other.to_string(),
        };
        // The message names the field; point at the first one it names.
        let known = ["short_rule_min_m", "short_rule_target_m", "short_rule", "plan_step", "beta"];
        let field = known
            .iter()
            .filter_map(|k| msg.find(k).map(|at| (at, std::cmp::Reverse(k.len()), *k)))
            .min()
            .map_or("policy".to_string(), |(_, _, k)| format!("policy.{k}"));
        return err(&field, msg);
    }

    let ctl = &c.control;
    // robosuite's OSC drives a MuJoCo model; no other engine has it.
    if ctl.controller == ControllerKind::Osc && run.backend != "mujoco" {
        return err("control.controller", format!("`osc` (robosuite's controller) needs run.backend mujoco, got `{}`", run.backend));
    }
    positive("control.physics_dt_s", ctl.physics_dt_s)?;
    positive("control.control_hz", ctl.control_hz)?;
    non_negative("control.settle_s", ctl.settle_s)?;
    if !(ctl.limit_scale > 0.0 && ctl.limit_scale <= 1.0) {
        return err("control.limit_scale", format!("must be in (0, 1], got {}", ctl.limit_scale));
    }
    for (name, gains) in [("kp", &ctl.kp), ("kd", &ctl.kd)] {
        for (i, g) in gains.iter().enumerate() {
            non_negative(&format!("control.{name}[{i}]"), *g)?;
        }
    }
    positive("control.ik.tol_m", ctl.ik.tol_m)?;
    positive("control.ik.tol_deg", ctl.ik.tol_deg)?;
    if ctl.ik.max_iters < 1 {
        return err("control.ik.max_iters", "must be at least 1");
    }
    non_negative("control.ik.damping", ctl.ik.damping)?;
    if ctl.ik.max_failures < 1 {
        return err("control.ik.max_failures", "must be at least 1");
    }
    if ctl.grasp.seeds < 1 {
        return err("control.grasp.seeds", "must be at least 1");
    }
    if ctl.grasp.max_seeds < ctl.grasp.seeds {
        return err("control.grasp.max_seeds", format!("must be at least control.grasp.seeds ({})", ctl.grasp.seeds));
    }

    // Only MuJoCo renders a viewer camera (sim::renders_views).
    if run.videos != super::config::VideoSelect::None && run.backend != "mujoco" {
        return err("run.videos", format!("videos need run.backend mujoco (viewer-camera rendering), got `{}`", run.backend));
    }
    let v = &c.video;
    // MuJoCo renders offscreen into a buffer of at least 640×480 (sim/mujoco.rs).
    if !(16..=640).contains(&v.width) {
        return err("video.width", format!("must be in [16, 640], got {}", v.width));
    }
    if !(16..=480).contains(&v.height) {
        return err("video.height", format!("must be in [16, 480], got {}", v.height));
    }
    if !(v.fps > 0.0 && v.fps <= 50.0) {
        return err("video.fps", format!("must be in (0, 50] (a GIF's frame delay is at least 20 ms), got {}", v.fps));
    }
    let vc = &v.camera;
    if !vc.position_m.iter().chain(&vc.look_at_m).all(|x| x.is_finite()) {
        return err("video.camera.position_m", "must be finite, as must look_at_m");
    }
    let d: Vec<f64> = (0..3).map(|i| vc.look_at_m[i] - vc.position_m[i]).collect();
    let (dist, horizontal) = ((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt(), (d[0] * d[0] + d[1] * d[1]).sqrt());
    if dist < 1e-3 || horizontal < 1e-3 * dist {
        return err("video.camera.look_at_m", "must differ from position_m and not be straight above or below it (z is up)");
    }
    if !(vc.fovy_deg > 0.0 && vc.fovy_deg < 180.0) {
        return err("video.camera.fovy_deg", format!("must be in (0, 180), got {}", vc.fovy_deg));
    }
    Ok(())
}
