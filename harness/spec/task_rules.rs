//! That each task's action, object, grasp, motion, criterion and start state fit together (docs/conventions.md).

use serde::Serialize;

use super::load::SpecError;
use super::task::{Action, Builder, Criterion, GraspMode, HingedDoorSpec, HingedLidSpec, Motion, Range, TaskFile, TaskSpec};
use super::validate::{Ctx, EPS};

/// Open tasks start at most this open, close tasks at least (docs/conventions.md).
const OPEN_START_MAX_DEG: f64 = 10.0;
const OPEN_START_MAX_FRAC: f64 = 0.10;
const CLOSE_START_MIN_DEG: f64 = 60.0;
const CLOSE_START_MIN_FRAC: f64 = 0.70;

/// What kind of object a builder makes, as far as the task rules care.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// A hinged door or lid.
    Revolute,
    /// A drawer.
    Prismatic,
    /// A mug or a toy car.
    FreeBody,
    Cloth,
}

fn kind_of(b: &Builder) -> Kind {
    match b {
        Builder::HingedDoor(_) | Builder::HingedLid(_) => Kind::Revolute,
        Builder::Drawer(_) => Kind::Prismatic,
        Builder::Mug(_) | Builder::ToyCar(_) => Kind::FreeBody,
        Builder::Cloth(_) => Kind::Cloth,
    }
}

/// The serde `kind` tag of an internally tagged enum value (`hinged_door`, `revolute_open`): the
/// name tasks.yaml spells, without a second list of the names to keep in step.
fn kind_tag<T: Serialize>(x: &T) -> String {
    let v = serde_json::to_value(x).ok();
    v.as_ref().and_then(|v| v["kind"].as_str()).unwrap_or("?").to_string()
}

fn action_name(a: Action) -> &'static str {
    match a {
        Action::Open => "open",
        Action::Close => "close",
        Action::Pickup => "pickup",
        Action::Putdown => "putdown",
        Action::Push => "push",
        Action::Fold => "fold",
    }
}

fn grasp_name(g: GraspMode) -> &'static str {
    match g {
        GraspMode::HandleClosed => "handle_closed",
        GraspMode::HandleHook => "handle_hook",
        GraspMode::BodyClosed => "body_closed",
        GraspMode::InHand => "in_hand",
        GraspMode::Behind => "behind",
        GraspMode::ClothEdge => "cloth_edge",
    }
}

/// (kind name, step field, step value).
fn motion_parts(m: &Motion) -> (&'static str, &'static str, f64) {
    match *m {
        Motion::Rotate { step_deg } => ("rotate", "step_deg", step_deg),
        Motion::Slide { step_m } => ("slide", "step_m", step_m),
        Motion::Lift { step_m } => ("lift", "step_m", step_m),
        Motion::Lower { step_m } => ("lower", "step_m", step_m),
        Motion::Push { step_m } => ("push", "step_m", step_m),
        Motion::Fold { step_deg } => ("fold", "step_deg", step_deg),
    }
}

fn sorted_ids<'a>(ids: impl Iterator<Item = &'a str>) -> String {
    let mut v: Vec<&str> = ids.collect();
    v.sort_unstable();
    v.join(", ")
}

pub(super) fn check_task(c: &Ctx, file: &TaskFile, t: &TaskSpec) -> Result<(), SpecError> {
    let p = format!("tasks.{}", t.id);
    let f = |name: &str| format!("{p}.{name}");
    let action = action_name(t.action);

    if t.instruction.split_whitespace().next() != Some(action) {
        return Err(
            c.err(f("instruction"), format!("must start with the action `{action}` (the paper's wording), got `{}`", t.instruction))
        );
    }
    let Some(object) = file.objects.iter().find(|o| o.id == t.object) else {
        return Err(c.err(
            f("object"),
            format!("no object `{}`; the objects are: {}", t.object, sorted_ids(file.objects.iter().map(|o| o.id.as_str()))),
        ));
    };
    if !file.scenes.iter().any(|s| s.id == t.scene) {
        return Err(c.err(
            f("scene"),
            format!("no scene `{}`; the scenes are: {}", t.scene, sorted_ids(file.scenes.iter().map(|s| s.id.as_str()))),
        ));
    }

    let kind = kind_of(&object.builder);
    let bname = kind_tag(&object.builder);
    let fits = match t.action {
        Action::Open | Action::Close => matches!(kind, Kind::Revolute | Kind::Prismatic),
        Action::Pickup | Action::Putdown | Action::Push => kind == Kind::FreeBody,
        Action::Fold => kind == Kind::Cloth,
    };
    if !fits {
        let needs = match t.action {
            Action::Open | Action::Close => "an articulated object (hinged_door, hinged_lid, drawer)",
            Action::Pickup | Action::Putdown | Action::Push => "a free body (mug, toy_car)",
            Action::Fold => "a cloth",
        };
        return Err(c.err(f("action"), format!("{action} needs {needs}, but object `{}` is a {bname}", object.id)));
    }

    // The grasp (docs/conventions.md: assisted_grasp is the cloth's documented weld, nothing else's).
    if t.assisted_grasp && kind != Kind::Cloth {
        return Err(c.err(
            f("assisted_grasp"),
            format!(
                "only a cloth may be held by the assisted grasp, but object \
                 `{}` is a {bname}",
                object.id
            ),
        ));
    }
    let grasps: &[GraspMode] = match t.action {
        Action::Open | Action::Close => &[GraspMode::HandleClosed, GraspMode::HandleHook],
        Action::Pickup => &[GraspMode::BodyClosed],
        Action::Putdown => &[GraspMode::InHand],
        Action::Push => &[GraspMode::Behind],
        Action::Fold => &[GraspMode::ClothEdge],
    };
    if !grasps.contains(&t.grasp) {
        let allowed: Vec<&str> = grasps.iter().map(|g| grasp_name(*g)).collect();
        return Err(c.err(f("grasp"), format!("{action} on a {bname} needs grasp {}, got {}", allowed.join(" or "), grasp_name(t.grasp))));
    }
    if t.grasp == GraspMode::ClothEdge && !t.assisted_grasp {
        return Err(c.err(f("assisted_grasp"), "grasp cloth_edge holds the cloth with the documented weld: set assisted_grasp: true"));
    }

    // The motion.
    let want_motion = match (t.action, kind) {
        (Action::Open | Action::Close, Kind::Revolute) => "rotate",
        (Action::Open | Action::Close, _) => "slide",
        (Action::Pickup, _) => "lift",
        (Action::Putdown, _) => "lower",
        (Action::Push, _) => "push",
        (Action::Fold, _) => "fold",
    };
    let (motion, step_field, step) = motion_parts(&t.motion);
    if motion != want_motion {
        return Err(c.err(f("motion.kind"), format!("{action} on a {bname} moves by `{want_motion}`, got `{motion}`")));
    }
    c.positive(&f(&format!("motion.{step_field}")), step)?;

    // The criterion's kind.
    let want_criterion = match (t.action, kind) {
        (Action::Open, Kind::Revolute) => "revolute_open",
        (Action::Close, Kind::Revolute) => "revolute_close",
        (Action::Open, _) => "prismatic_open",
        (Action::Close, _) => "prismatic_close",
        (Action::Pickup, _) => "lifted",
        (Action::Putdown, _) => "placed",
        (Action::Push, _) => "pushed",
        (Action::Fold, _) => "folded",
    };
    let criterion = kind_tag(&t.success);
    if criterion != want_criterion {
        return Err(c.err(f("success.kind"), format!("{action} on a {bname} is judged by `{want_criterion}`, got `{criterion}`")));
    }

    // The start state, and the thresholds against it.
    let init = &t.initial;
    let not_used = |name: &str, set: bool| -> Result<(), SpecError> {
        if set {
            Err(c.err(f(&format!("initial.{name}")), format!("is not used by {action} on a {bname}; remove it")))
        } else {
            Ok(())
        }
    };
    match kind {
        Kind::Revolute => {
            not_used("joint_frac", init.joint_frac.is_some())?;
            not_used("held_height_m", init.held_height_m.is_some())?;
            let field = f("initial.joint_deg");
            let Some(r) = init.joint_deg else {
                return Err(c.err(field, format!("is required for {action} on a {bname}")));
            };
            c.range(&field, &r)?;
            let limit = match &object.builder {
                Builder::HingedDoor(HingedDoorSpec { limit_deg, .. }) | Builder::HingedLid(HingedLidSpec { limit_deg, .. }) => *limit_deg,
                _ => unreachable!("revolute builders carry limit_deg"),
            };
            if r[0] < limit[0] - EPS || r[1] > limit[1] + EPS {
                return Err(c.err(field, format!("[{}, {}] leaves the joint's limits [{}, {}]", r[0], r[1], limit[0], limit[1])));
            }
            start_rule(c, &field, t.action, r, OPEN_START_MAX_DEG, CLOSE_START_MIN_DEG, "°")?;
            match t.success {
                Criterion::RevoluteOpen { min_deg } => {
                    if !(min_deg.is_finite() && min_deg > r[1] && min_deg <= limit[1] + EPS) {
                        return Err(c.err(
                            f("success.min_deg"),
                            format!(
                                "must lie above the start ({}°) and within the limit ({}°), \
                                 got {min_deg}",
                                r[1], limit[1]
                            ),
                        ));
                    }
                }
                Criterion::RevoluteClose { max_deg } => {
                    if !(max_deg.is_finite() && max_deg < r[0] && max_deg >= limit[0] - EPS) {
                        return Err(c.err(
                            f("success.max_deg"),
                            format!(
                                "must lie below the start ({}°) and within the limit ({}°), \
                                 got {max_deg}",
                                r[0], limit[0]
                            ),
                        ));
                    }
                }
                _ => unreachable!("checked above"),
            }
        }
        Kind::Prismatic => {
            not_used("joint_deg", init.joint_deg.is_some())?;
            not_used("held_height_m", init.held_height_m.is_some())?;
            let field = f("initial.joint_frac");
            let Some(r) = init.joint_frac else {
                return Err(c.err(field, format!("is required for {action} on a {bname}")));
            };
            c.range(&field, &r)?;
            if r[0] < 0.0 || r[1] > 1.0 {
                return Err(c.err(field, format!("is a fraction of the travel, in [0, 1], got [{}, {}]", r[0], r[1])));
            }
            let travel = match &object.builder {
                Builder::Drawer(d) => d.travel_m,
                _ => unreachable!("prismatic builders carry travel_m"),
            };
            start_rule(c, &field, t.action, r, OPEN_START_MAX_FRAC, CLOSE_START_MIN_FRAC, "")?;
            match t.success {
                Criterion::PrismaticOpen { within_m } => {
                    if !(within_m.is_finite() && within_m > 0.0 && travel - within_m > r[1] * travel) {
                        return Err(c.err(
                            f("success.within_m"),
                            format!(
                                "must be > 0 and short of the travel ({travel} m) minus the \
                                 start ({} m), got {within_m}",
                                r[1] * travel
                            ),
                        ));
                    }
                }
                Criterion::PrismaticClose { within_m } => {
                    if !(within_m.is_finite() && within_m > 0.0 && within_m < r[0] * travel) {
                        return Err(
                            c.err(f("success.within_m"), format!("must be > 0 and below the start ({} m), got {within_m}", r[0] * travel))
                        );
                    }
                }
                _ => unreachable!("checked above"),
            }
        }
        Kind::FreeBody | Kind::Cloth => {
            not_used("joint_deg", init.joint_deg.is_some())?;
            not_used("joint_frac", init.joint_frac.is_some())?;
            if t.action == Action::Putdown {
                let field = f("initial.held_height_m");
                let Some(r) = init.held_height_m else {
                    return Err(c.err(field, "is required for putdown"));
                };
                c.range(&field, &r)?;
                if r[0] <= 0.0 {
                    return Err(c.err(field, format!("the held object starts above the table (> 0), got {}", r[0])));
                }
            } else {
                not_used("held_height_m", init.held_height_m.is_some())?;
            }
            match t.success {
                Criterion::Lifted { min_m } => c.positive(&f("success.min_m"), min_m)?,
                Criterion::Pushed { min_m } => c.positive(&f("success.min_m"), min_m)?,
                Criterion::Folded { within_m, height_within_m, release_height_m, settle_speed_mps, settle_s } => {
                    c.positive(&f("success.within_m"), within_m)?;
                    c.positive(&f("success.height_within_m"), height_within_m)?;
                    c.positive(&f("success.release_height_m"), release_height_m)?;
                    c.positive(&f("success.settle_speed_mps"), settle_speed_mps)?;
                    c.positive(&f("success.settle_s"), settle_s)?;
                }
                Criterion::Placed { max_height_m, upright_deg, settle_speed_mps, settle_s } => {
                    c.non_negative(&f("success.max_height_m"), max_height_m)?;
                    if !(upright_deg > 0.0 && upright_deg <= 180.0) {
                        return Err(c.err(f("success.upright_deg"), format!("must be in (0, 180], got {upright_deg}")));
                    }
                    c.positive(&f("success.settle_speed_mps"), settle_speed_mps)?;
                    c.positive(&f("success.settle_s"), settle_s)?;
                }
                _ => unreachable!("checked above"),
            }
        }
    }

    c.range(&f("pose.x_m"), &t.pose.x_m)?;
    c.range(&f("pose.y_m"), &t.pose.y_m)?;
    c.range(&f("pose.yaw_deg"), &t.pose.yaw_deg)?;

    if t.budget.steps < 1 {
        return Err(c.err(f("budget.steps"), "must be at least 1"));
    }
    c.positive(&f("budget.sim_time_s"), t.budget.sim_time_s)?;
    Ok(())
}

/// Open tasks start nearly closed, close tasks well open (docs/conventions.md).
fn start_rule(c: &Ctx, field: &str, action: Action, r: Range, open_max: f64, close_min: f64, unit: &str) -> Result<(), SpecError> {
    let (scale, unit) = if unit.is_empty() { (100.0, "% of the travel") } else { (1.0, unit) };
    match action {
        Action::Open if r[1] > open_max + EPS => {
            Err(c.err(field, format!("an open task starts at most {}{unit} open, got up to {}{unit}", open_max * scale, r[1] * scale)))
        }
        Action::Close if r[0] < close_min - EPS => {
            Err(c.err(field, format!("a close task starts at least {}{unit} open, got from {}{unit}", close_min * scale, r[0] * scale)))
        }
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use std::path::{Path, PathBuf};

    use super::*;
    use crate::spec::load::parse_tasks;
    use crate::spec::task::{MugSpec, ToyCarSpec};

    fn root() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
    }

    #[test]
    fn kind_tags_are_the_serde_names() {
        let toy_car = Builder::ToyCar(ToyCarSpec {
            size_m: [0.1, 0.05, 0.04],
            wheel_radius_m: 0.01,
            mass_kg: 0.2,
            friction: 1.0,
            wheel_armature_kgm2: 1e-5,
            axle_frictionloss_nm: 1e-3,
        });
        assert_eq!(kind_tag(&toy_car), "toy_car");
        assert_eq!(kind_tag(&Builder::Mug(MugSpec { radius_m: 0.04, height_m: 0.1, mass_kg: 0.3, friction: 1.0 })), "mug");
        assert_eq!(kind_tag(&Criterion::PrismaticOpen { within_m: 0.05 }), "prismatic_open");
        // Every builder in the real file has a tag, and it is the one the file spells.
        let real = std::fs::read_to_string(root().join("tasks.yaml")).unwrap();
        let tasks = parse_tasks(&real, Path::new("tasks.yaml")).unwrap_or_else(|e| panic!("{e}"));
        for o in &tasks.file.objects {
            let tag = kind_tag(&o.builder);
            assert!(real.contains(&format!("kind: {tag}")), "{}: {tag}", o.id);
        }
    }

    #[test]
    fn task_rules_on_the_real_tasks_file() {
        let real = std::fs::read_to_string(root().join("tasks.yaml")).unwrap();
        for (from, to, expect) in [
            ("    assisted_grasp: true\n", "", "tasks.clothes-fold.assisted_grasp"),
            (
                "initial: {joint_frac: [0.7, 0.85]}",
                "initial: {joint_frac: [0.5, 0.85]}",
                "tasks.drawer-close.initial.joint_frac: a close task starts at least 70% of the travel",
            ),
            (
                "initial: {joint_frac: [0, 0.1]}",
                "initial: {joint_frac: [0, 0.2]}",
                "tasks.drawer-open-pull.initial.joint_frac: an open task starts at most 10% of the travel",
            ),
            ("initial: {joint_frac: [0, 0.1]}", "initial: {joint_deg: [0, 5]}", "tasks.drawer-open-pull.initial.joint_deg: is not used"),
            ("initial: {held_height_m: [0.10, 0.18]}", "initial: {}", "tasks.mug-putdown.initial.held_height_m: is required"),
            ("grasp: behind", "grasp: body_closed", "tasks.toycar-push.grasp"),
            ("success: {kind: pushed, min_m: 0.15}", "success: {kind: lifted, min_m: 0.15}", "tasks.toycar-push.success.kind"),
            ("motion: {kind: fold, step_deg: 20}", "motion: {kind: fold, step_deg: 0}", "tasks.clothes-fold.motion.step_deg"),
            ("instruction: pickup Mug", "instruction: grab Mug", "tasks.mug-pickup.instruction"),
            ("    object: clothes\n", "    object: mug\n", "tasks.clothes-fold.action"),
            (
                "success: {kind: revolute_open, min_deg: 80}",
                "success: {kind: revolute_open, min_deg: 120}",
                "tasks.safe-open.success.min_deg",
            ),
            ("budget: {steps: 10, sim_time_s: 60}", "budget: {steps: 10, sim_time_s: 0}", "tasks.mug-pickup.budget.sim_time_s"),
        ] {
            assert!(real.contains(from), "{from}");
            let text = real.replacen(from, to, 1);
            let e = parse_tasks(&text, Path::new("tasks.yaml")).unwrap_err().to_string();
            assert!(e.contains(expect), "{from:?} -> {to:?}: {e}");
        }
    }
}
