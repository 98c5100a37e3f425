//! That each task's action, object, grasp, motion, criterion and start state fit together
//! (docs/conventions.md). Which combinations fit is one table of data, [`FITS`]; the functions
//! below check a task against its row.

use super::load::SpecError;
use super::task::{Action, Builder, Criterion, GraspMode, HingedDoorSpec, HingedLidSpec, ObjectSpec, Range, TaskFile, TaskSpec};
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

impl Kind {
    fn of(b: &Builder) -> Kind {
        match b {
            Builder::HingedDoor(_) | Builder::HingedLid(_) => Kind::Revolute,
            Builder::Drawer(_) => Kind::Prismatic,
            Builder::Mug(_) | Builder::ToyCar(_) => Kind::FreeBody,
            Builder::Cloth(_) => Kind::Cloth,
        }
    }
}

/// The start-state fields of `initial`, in the file's order.
const START_FIELDS: [&str; 3] = ["joint_deg", "joint_frac", "held_height_m"];

/// One action on one kind of object that fits: what the action needs (for the message when the
/// object does not fit), the grasps that may start it, the motion it moves by, the criterion
/// that judges it, and the start-state field it draws from (`initial.*`, if any).
struct Fit {
    action: Action,
    kind: Kind,
    needs: &'static str,
    grasps: &'static [GraspMode],
    motion: &'static str,
    criterion: &'static str,
    start: Option<&'static str>,
}

const ARTICULATED: &str = "an articulated object (hinged_door, hinged_lid, drawer)";
const HANDLE: &[GraspMode] = &[GraspMode::HandleClosed, GraspMode::HandleHook];
const FREE_BODY: &str = "a free body (mug, toy_car)";

/// Every (action, object kind) pair that fits; a pair without a row does not.
#[rustfmt::skip]
const FITS: [Fit; 8] = [
    Fit { action: Action::Open, kind: Kind::Revolute, needs: ARTICULATED, grasps: HANDLE, motion: "rotate", criterion: "revolute_open", start: Some("joint_deg") },
    Fit { action: Action::Close, kind: Kind::Revolute, needs: ARTICULATED, grasps: HANDLE, motion: "rotate", criterion: "revolute_close", start: Some("joint_deg") },
    Fit { action: Action::Open, kind: Kind::Prismatic, needs: ARTICULATED, grasps: HANDLE, motion: "slide", criterion: "prismatic_open", start: Some("joint_frac") },
    Fit { action: Action::Close, kind: Kind::Prismatic, needs: ARTICULATED, grasps: HANDLE, motion: "slide", criterion: "prismatic_close", start: Some("joint_frac") },
    Fit { action: Action::Pickup, kind: Kind::FreeBody, needs: FREE_BODY, grasps: &[GraspMode::BodyClosed], motion: "lift", criterion: "lifted", start: None },
    Fit { action: Action::Putdown, kind: Kind::FreeBody, needs: FREE_BODY, grasps: &[GraspMode::InHand], motion: "lower", criterion: "placed", start: Some("held_height_m") },
    Fit { action: Action::Push, kind: Kind::FreeBody, needs: FREE_BODY, grasps: &[GraspMode::Behind], motion: "push", criterion: "pushed", start: None },
    Fit { action: Action::Fold, kind: Kind::Cloth, needs: "a cloth", grasps: &[GraspMode::ClothEdge], motion: "fold", criterion: "folded", start: None },
];

/// One task being checked, with the object it acts on; errors name `tasks.<id>.<field>`.
struct TaskCheck<'a> {
    c: &'a Ctx<'a>,
    t: &'a TaskSpec,
    object: &'a ObjectSpec,
}

impl TaskCheck<'_> {
    fn field(&self, name: &str) -> String {
        format!("tasks.{}.{name}", self.t.id)
    }

    fn err(&self, name: &str, reason: impl Into<String>) -> SpecError {
        self.c.err(self.field(name), reason)
    }

    /// `open on a hinged_door`, as the messages say it.
    fn doing(&self) -> String {
        format!("{} on a {}", self.t.action.as_str(), self.object.builder.kind())
    }

    fn positive(&self, name: &str, v: f64) -> Result<(), SpecError> {
        self.c.positive(&self.field(name), v)
    }
}

fn sorted_ids<'a>(ids: impl Iterator<Item = &'a str>) -> String {
    let mut v: Vec<&str> = ids.collect();
    v.sort_unstable();
    v.join(", ")
}

pub(super) fn check_task(c: &Ctx, file: &TaskFile, t: &TaskSpec) -> Result<(), SpecError> {
    let f = |name: &str| format!("tasks.{}.{name}", t.id);
    let action = t.action.as_str();
    if t.instruction.split_whitespace().next() != Some(action) {
        let reason = format!("must start with the action `{action}` (the paper's wording), got `{}`", t.instruction);
        return Err(c.err(f("instruction"), reason));
    }
    let Some(object) = file.objects.iter().find(|o| o.id == t.object) else {
        let known = sorted_ids(file.objects.iter().map(|o| o.id.as_str()));
        return Err(c.err(f("object"), format!("no object `{}`; the objects are: {known}", t.object)));
    };
    if !file.scenes.iter().any(|s| s.id == t.scene) {
        let known = sorted_ids(file.scenes.iter().map(|s| s.id.as_str()));
        return Err(c.err(f("scene"), format!("no scene `{}`; the scenes are: {known}", t.scene)));
    }
    let task = TaskCheck { c, t, object };
    let fit = fit_of(&task)?;
    check_grasp(&task, fit)?;
    check_motion_and_criterion_kind(&task, fit)?;
    let start = check_start(&task, fit)?;
    check_criterion(&task, start)?;
    c.range(&f("pose.x_m"), &t.pose.x_m)?;
    c.range(&f("pose.y_m"), &t.pose.y_m)?;
    c.range(&f("pose.yaw_deg"), &t.pose.yaw_deg)?;
    if t.budget.steps < 1 {
        return Err(c.err(f("budget.steps"), "must be at least 1"));
    }
    c.positive(&f("budget.sim_time_s"), t.budget.sim_time_s)
}

/// The task's row of [`FITS`], or why its action does not fit its object.
fn fit_of(task: &TaskCheck) -> Result<&'static Fit, SpecError> {
    let (action, kind) = (task.t.action, Kind::of(&task.object.builder));
    FITS.iter().find(|fit| fit.action == action && fit.kind == kind).ok_or_else(|| {
        let needs = FITS.iter().find(|fit| fit.action == action).map_or("?", |fit| fit.needs);
        let reason = format!("{} needs {needs}, but object `{}` is a {}", action.as_str(), task.object.id, task.object.builder.kind());
        task.err("action", reason)
    })
}

/// The grasp (docs/conventions.md: assisted_grasp is the cloth's documented weld, nothing else's).
fn check_grasp(task: &TaskCheck, fit: &Fit) -> Result<(), SpecError> {
    let t = task.t;
    if t.assisted_grasp && fit.kind != Kind::Cloth {
        let reason =
            format!("only a cloth may be held by the assisted grasp, but object `{}` is a {}", task.object.id, task.object.builder.kind());
        return Err(task.err("assisted_grasp", reason));
    }
    if !fit.grasps.contains(&t.grasp) {
        let allowed: Vec<&str> = fit.grasps.iter().map(|g| g.as_str()).collect();
        return Err(task.err("grasp", format!("{} needs grasp {}, got {}", task.doing(), allowed.join(" or "), t.grasp.as_str())));
    }
    if t.grasp == GraspMode::ClothEdge && !t.assisted_grasp {
        return Err(task.err("assisted_grasp", "grasp cloth_edge holds the cloth with the documented weld: set assisted_grasp: true"));
    }
    Ok(())
}

/// The longest motion step a task may give, in metres: a flow step over 1 m is refused
/// (`flow::validate::MAX_STEP_M`), so no model could follow a longer one.
const MAX_STEP_M: f64 = 1.0;
/// The largest rotation step, in degrees: a half turn.
const MAX_STEP_DEG: f64 = 180.0;

fn check_motion_and_criterion_kind(task: &TaskCheck, fit: &Fit) -> Result<(), SpecError> {
    let (motion, step_field, step) = task.t.motion.step();
    if motion != fit.motion {
        return Err(task.err("motion.kind", format!("{} moves by `{}`, got `{motion}`", task.doing(), fit.motion)));
    }
    task.positive(&format!("motion.{step_field}"), step)?;
    // Seen in the generated tasks files' first run (load_fuzz.rs): `step_m: 1e308` loaded, a motion whose
    // every flow the validation refuses (a step over 1 m), so the oracle could never act.
    let (max, unit) = if step_field.ends_with("_deg") { (MAX_STEP_DEG, "°") } else { (MAX_STEP_M, " m") };
    if step > max {
        return Err(task.err(&format!("motion.{step_field}"), format!("must be at most {max}{unit} a step, got {step}")));
    }
    let criterion = task.t.success.kind();
    if criterion != fit.criterion {
        return Err(task.err("success.kind", format!("{} is judged by `{}`, got `{criterion}`", task.doing(), fit.criterion)));
    }
    Ok(())
}

/// The start state: the row's field required and valid, the others absent. Returns its range.
fn check_start(task: &TaskCheck, fit: &Fit) -> Result<Option<Range>, SpecError> {
    let init = &task.t.initial;
    let values = [init.joint_deg, init.joint_frac, init.held_height_m];
    for (name, value) in START_FIELDS.iter().zip(values) {
        if value.is_some() && fit.start != Some(*name) {
            return Err(task.err(&format!("initial.{name}"), format!("is not used by {}; remove it", task.doing())));
        }
    }
    let Some(name) = fit.start else {
        return Ok(None);
    };
    let field = format!("initial.{name}");
    let Some(r) = START_FIELDS.iter().zip(values).find(|(n, _)| **n == name).and_then(|(_, v)| v) else {
        return Err(task.err(&field, format!("is required for {}", task.doing())));
    };
    task.c.range(&task.field(&field), &r)?;
    match fit.kind {
        Kind::Revolute => check_revolute_start(task, &field, r)?,
        Kind::Prismatic => check_prismatic_start(task, &field, r)?,
        Kind::FreeBody | Kind::Cloth if r[0] <= 0.0 => {
            return Err(task.err(&field, format!("the held object starts above the table (> 0), got {}", r[0])));
        }
        Kind::FreeBody | Kind::Cloth => {}
    }
    Ok(Some(r))
}

/// A hinge's limits, degrees.
fn revolute_limit(b: &Builder) -> Range {
    match b {
        Builder::HingedDoor(HingedDoorSpec { limit_deg, .. }) | Builder::HingedLid(HingedLidSpec { limit_deg, .. }) => *limit_deg,
        _ => unreachable!("revolute builders carry limit_deg"),
    }
}

/// A drawer's travel, metres.
fn drawer_travel(b: &Builder) -> f64 {
    match b {
        Builder::Drawer(d) => d.travel_m,
        _ => unreachable!("prismatic builders carry travel_m"),
    }
}

fn check_revolute_start(task: &TaskCheck, field: &str, r: Range) -> Result<(), SpecError> {
    let limit = revolute_limit(&task.object.builder);
    if r[0] < limit[0] - EPS || r[1] > limit[1] + EPS {
        return Err(task.err(field, format!("[{}, {}] leaves the joint's limits [{}, {}]", r[0], r[1], limit[0], limit[1])));
    }
    start_rule(task, field, r, OPEN_START_MAX_DEG, CLOSE_START_MIN_DEG, "°")
}

fn check_prismatic_start(task: &TaskCheck, field: &str, r: Range) -> Result<(), SpecError> {
    if r[0] < 0.0 || r[1] > 1.0 {
        return Err(task.err(field, format!("is a fraction of the travel, in [0, 1], got [{}, {}]", r[0], r[1])));
    }
    start_rule(task, field, r, OPEN_START_MAX_FRAC, CLOSE_START_MIN_FRAC, "")
}

/// Open tasks start nearly closed, close tasks well open (docs/conventions.md).
fn start_rule(task: &TaskCheck, field: &str, r: Range, open_max: f64, close_min: f64, unit: &str) -> Result<(), SpecError> {
    let (scale, unit) = if unit.is_empty() { (100.0, "% of the travel") } else { (1.0, unit) };
    match task.t.action {
        Action::Open if r[1] > open_max + EPS => {
            Err(task.err(field, format!("an open task starts at most {}{unit} open, got up to {}{unit}", open_max * scale, r[1] * scale)))
        }
        Action::Close if r[0] < close_min - EPS => {
            Err(task.err(field, format!("a close task starts at least {}{unit} open, got from {}{unit}", close_min * scale, r[0] * scale)))
        }
        _ => Ok(()),
    }
}

/// The criterion's thresholds, against the start (`start`: the open/close tasks' range).
fn check_criterion(task: &TaskCheck, start: Option<Range>) -> Result<(), SpecError> {
    let start = || start.expect("the open and close rows of FITS draw a start");
    let b = &task.object.builder;
    match task.t.success {
        Criterion::RevoluteOpen { min_deg } => {
            let (r, limit) = (start(), revolute_limit(b));
            if !(min_deg.is_finite() && min_deg > r[1] && min_deg <= limit[1] + EPS) {
                let reason = format!("must lie above the start ({}°) and within the limit ({}°), got {min_deg}", r[1], limit[1]);
                return Err(task.err("success.min_deg", reason));
            }
        }
        Criterion::RevoluteClose { max_deg } => {
            let (r, limit) = (start(), revolute_limit(b));
            if !(max_deg.is_finite() && max_deg < r[0] && max_deg >= limit[0] - EPS) {
                let reason = format!("must lie below the start ({}°) and within the limit ({}°), got {max_deg}", r[0], limit[0]);
                return Err(task.err("success.max_deg", reason));
            }
        }
        Criterion::PrismaticOpen { within_m } => {
            let (r, travel) = (start(), drawer_travel(b));
            if !(within_m.is_finite() && within_m > 0.0 && travel - within_m > r[1] * travel) {
                let reason =
                    format!("must be > 0 and short of the travel ({travel} m) minus the start ({} m), got {within_m}", r[1] * travel);
                return Err(task.err("success.within_m", reason));
            }
        }
        Criterion::PrismaticClose { within_m } => {
            let (r, travel) = (start(), drawer_travel(b));
            if !(within_m.is_finite() && within_m > 0.0 && within_m < r[0] * travel) {
                return Err(task.err("success.within_m", format!("must be > 0 and below the start ({} m), got {within_m}", r[0] * travel)));
            }
        }
        Criterion::Lifted { min_m } | Criterion::Pushed { min_m } => task.positive("success.min_m", min_m)?,
        Criterion::Folded { within_m, height_within_m, release_height_m, settle_speed_mps, settle_s } => {
            for (name, v) in [
                ("within_m", within_m),
                ("height_within_m", height_within_m),
                ("release_height_m", release_height_m),
                ("settle_speed_mps", settle_speed_mps),
                ("settle_s", settle_s),
            ] {
                task.positive(&format!("success.{name}"), v)?;
            }
        }
        Criterion::Placed { max_height_m, upright_deg, settle_speed_mps, settle_s } => {
            task.c.non_negative(&task.field("success.max_height_m"), max_height_m)?;
            if !(upright_deg > 0.0 && upright_deg <= 180.0) {
                return Err(task.err("success.upright_deg", format!("must be in (0, 180], got {upright_deg}")));
            }
            task.positive("success.settle_speed_mps", settle_speed_mps)?;
            task.positive("success.settle_s", settle_s)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::path::{Path, PathBuf};

    use super::*;
    use crate::spec::load::parse_tasks;

    fn root() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
    }

    #[test]
    fn every_row_of_the_table_is_met_by_tasks_yaml() {
        // The table's names are the tasks.yaml names, and each row has a task: a misspelt
        // motion or criterion in FITS would leave its row unmatched.
        let tasks = parse_tasks(&std::fs::read_to_string(root().join("tasks.yaml")).unwrap(), Path::new("tasks.yaml")).unwrap();
        for fit in &FITS {
            let met = tasks.file.tasks.iter().any(|t| {
                let kind = Kind::of(&tasks.object(&t.object).unwrap().builder);
                t.action == fit.action && kind == fit.kind && t.motion.kind() == fit.motion && t.success.kind() == fit.criterion
            });
            assert!(met, "no task is {} on {:?}", fit.action.as_str(), fit.kind);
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
            (
                "motion: {kind: lift, step_m: 0.04}",
                "motion: {kind: lift, step_m: 1e308}",
                "tasks.mug-pickup.motion.step_m: must be at most 1 m",
            ),
            (
                "motion: {kind: fold, step_deg: 20}",
                "motion: {kind: fold, step_deg: 181}",
                "tasks.clothes-fold.motion.step_deg: must be at most 180°",
            ),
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
