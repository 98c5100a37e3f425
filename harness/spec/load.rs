//! Loading and validating the spec files: tasks.yaml, and the config tree (flowbench.yaml merged
//! with `--config FILE` and `--set key.path=value`), with errors that name the field and the file.

use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};

use serde::de::{Deserialize, DeserializeOwned, Deserializer, MapAccess, SeqAccess, Visitor};
use serde_json::Value;
use serde_saphyr::Spanned;
use sha2::{Digest, Sha256};

use super::config::Config;
use super::task::{Action, Builder, Criterion, GraspMode, HandleSpec, Motion, ObjectSpec, Range, SceneSpec, TaskFile, TaskSpec};
use crate::policy::PlanError;

/// An error in a spec file. The message names the field (a dotted path such as
/// `tasks.safe-open.pose.x_m`) and ends with the file's path.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    #[error("cannot read the file: {source}, {}", path.display())]
    Read { path: PathBuf, source: std::io::Error },
    /// Not valid YAML, or not the schema: `message` is the YAML parser's own (with its line and
    /// column), prefixed with the dotted field it points at when that can be found.
    #[error("{message}, in {}", path.display())]
    Parse { path: PathBuf, message: String },
    /// Parsed, but a value breaks a rule.
    #[error("{field}: {reason}, in {}", path.display())]
    Invalid { path: PathBuf, field: String, reason: String },
}

impl SpecError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            SpecError::Read { path, .. } | SpecError::Parse { path, .. } | SpecError::Invalid { path, .. } => path,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// tasks.yaml

/// A loaded, validated tasks file.
#[derive(Debug, Clone, PartialEq)]
pub struct Tasks {
    pub file: TaskFile,
    pub path: PathBuf,
}

impl Tasks {
    pub fn task(&self, id: &str) -> Option<&TaskSpec> {
        self.file.tasks.iter().find(|t| t.id == id)
    }

    pub fn object(&self, id: &str) -> Option<&ObjectSpec> {
        self.file.objects.iter().find(|o| o.id == id)
    }

    pub fn scene(&self, id: &str) -> Option<&SceneSpec> {
        self.file.scenes.iter().find(|s| s.id == id)
    }

    /// The task ids, in file order.
    pub fn ids(&self) -> Vec<&str> {
        self.file.tasks.iter().map(|t| t.id.as_str()).collect()
    }
}

/// Reads, parses and validates a tasks file.
pub fn load_tasks(path: &Path) -> Result<Tasks, SpecError> {
    let text = read(path)?;
    parse_tasks(&text, path)
}

/// Parses and validates tasks-file text; `path` names it in errors.
pub fn parse_tasks(text: &str, path: &Path) -> Result<Tasks, SpecError> {
    let file: TaskFile = serde_saphyr::from_str(text)
        .map_err(|e| SpecError::Parse { path: path.to_path_buf(), message: describe_yaml_error::<TaskFile>(&e, text) })?;
    validate_task_file(&file, path)?;
    Ok(Tasks { file, path: path.to_path_buf() })
}

/// Checks the rules serde cannot: ids, references, ranges, and that each task's action, object,
/// grasp, motion, criterion and start state fit together (DESIGN.md §1b).
pub fn validate_task_file(file: &TaskFile, path: &Path) -> Result<(), SpecError> {
    let c = Ctx { path };
    if file.version != 1 {
        return Err(c.err("version", format!("must be 1, got {}", file.version)));
    }
    check_ids(&c, "scenes", file.scenes.iter().map(|s| s.id.as_str()))?;
    check_ids(&c, "objects", file.objects.iter().map(|o| o.id.as_str()))?;
    check_ids(&c, "tasks", file.tasks.iter().map(|t| t.id.as_str()))?;
    for s in &file.scenes {
        check_scene(&c, s)?;
    }
    for o in &file.objects {
        check_object(&c, o)?;
    }
    for t in &file.tasks {
        check_task(&c, file, t)?;
    }
    Ok(())
}

struct Ctx<'a> {
    path: &'a Path,
}

impl Ctx<'_> {
    fn err(&self, field: impl Into<String>, reason: impl Into<String>) -> SpecError {
        SpecError::Invalid { path: self.path.to_path_buf(), field: field.into(), reason: reason.into() }
    }

    fn positive(&self, field: &str, v: f64) -> Result<(), SpecError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(self.err(field, format!("must be finite and > 0, got {v}")))
        }
    }

    fn non_negative(&self, field: &str, v: f64) -> Result<(), SpecError> {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(self.err(field, format!("must be finite and >= 0, got {v}")))
        }
    }

    fn positive_all(&self, field: &str, v: &[f64]) -> Result<(), SpecError> {
        if v.iter().all(|x| x.is_finite() && *x > 0.0) {
            Ok(())
        } else {
            Err(self.err(field, format!("every entry must be finite and > 0, got {v:?}")))
        }
    }

    fn range(&self, field: &str, r: &Range) -> Result<(), SpecError> {
        let [lo, hi] = *r;
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(self.err(field, format!("must be finite, got [{lo}, {hi}]")));
        }
        if lo > hi {
            return Err(self.err(field, format!("needs lo <= hi, got [{lo}, {hi}]")));
        }
        Ok(())
    }

    fn rgb(&self, field: &str, rgb: &[f64; 3]) -> Result<(), SpecError> {
        if rgb.iter().all(|x| (0.0..=1.0).contains(x)) {
            Ok(())
        } else {
            Err(self.err(field, format!("each component must be in [0, 1], got {rgb:?}")))
        }
    }
}

/// Ids are lowercase words of letters and digits joined by single dashes:
/// `^[a-z0-9]+(-[a-z0-9]+)*$`.
pub fn is_valid_id(id: &str) -> bool {
    id.split('-').all(|w| !w.is_empty() && w.bytes().all(|b| b.is_ascii_lowercase() || b.is_ascii_digit()))
}

fn check_ids<'a>(c: &Ctx, list: &str, ids: impl Iterator<Item = &'a str>) -> Result<(), SpecError> {
    let mut seen: HashMap<&str, usize> = HashMap::new();
    for (i, id) in ids.enumerate() {
        let field = format!("{list}[{i}].id");
        if !is_valid_id(id) {
            return Err(c.err(
                field,
                format!(
                    "`{id}` is not a valid id (lowercase letters and digits in dash-separated \
                     words, ^[a-z0-9]+(-[a-z0-9]+)*$)"
                ),
            ));
        }
        if let Some(j) = seen.insert(id, i) {
            return Err(c.err(field, format!("duplicate id `{id}`, already used by {list}[{j}]")));
        }
    }
    if seen.is_empty() {
        return Err(c.err(list, "must list at least one entry"));
    }
    Ok(())
}

fn check_scene(c: &Ctx, s: &SceneSpec) -> Result<(), SpecError> {
    let p = format!("scenes.{}", s.id);
    c.rgb(&format!("{p}.table_rgb"), &s.table_rgb)?;
    c.rgb(&format!("{p}.floor_rgb"), &s.floor_rgb)?;
    if !(0.0..=1.0).contains(&s.color_jitter) {
        return Err(c.err(format!("{p}.color_jitter"), format!("must be in [0, 1], got {}", s.color_jitter)));
    }
    let [lo, hi] = s.distractors;
    if lo > hi {
        return Err(c.err(format!("{p}.distractors"), format!("needs lo <= hi, got [{lo}, {hi}]")));
    }
    Ok(())
}

/// The widest the Panda gripper opens (DESIGN.md §1b).
const GRIPPER_OPEN_M: f64 = 0.08;
const MAX_FRICTION: f64 = 1.5;
const MUG_MASS_KG: Range = [0.2, 0.35];
const TOY_CAR_MASS_KG: Range = [0.15, 0.3];
const MIN_DRAWER_TRAVEL_M: f64 = 0.25;
/// Open tasks start at most this open, close tasks at least (DESIGN.md §1b).
const OPEN_START_MAX_DEG: f64 = 10.0;
const OPEN_START_MAX_FRAC: f64 = 0.10;
const CLOSE_START_MIN_DEG: f64 = 60.0;
const CLOSE_START_MIN_FRAC: f64 = 0.70;
const EPS: f64 = 1e-9;

fn check_object(c: &Ctx, o: &ObjectSpec) -> Result<(), SpecError> {
    let p = format!("objects.{}", o.id);
    if o.name.trim().is_empty() {
        return Err(c.err(format!("{p}.name"), "must not be empty"));
    }
    c.rgb(&format!("{p}.rgb"), &o.rgb)?;
    let b = format!("{p}.builder");
    let f = |name: &str| format!("{b}.{name}");
    match &o.builder {
        Builder::HingedDoor { size_m, wall_m, door_mass_kg, limit_deg, damping, frictionloss, handle, hinge_side: _ } => {
            c.positive_all(&f("size_m"), size_m)?;
            c.positive(&f("wall_m"), *wall_m)?;
            c.positive(&f("door_mass_kg"), *door_mass_kg)?;
            check_limit(c, &f("limit_deg"), limit_deg)?;
            c.non_negative(&f("damping"), *damping)?;
            c.non_negative(&f("frictionloss"), *frictionloss)?;
            check_handle(c, &f("handle"), handle)?;
        }
        Builder::HingedLid {
            size_m,
            wall_m,
            lid_thickness_m,
            lid_mass_kg,
            stand_m,
            limit_deg,
            damping,
            frictionloss,
            handle,
            hinge_side: _,
        } => {
            c.positive_all(&f("size_m"), size_m)?;
            c.positive(&f("wall_m"), *wall_m)?;
            c.positive(&f("lid_thickness_m"), *lid_thickness_m)?;
            c.positive(&f("lid_mass_kg"), *lid_mass_kg)?;
            c.non_negative(&f("stand_m"), *stand_m)?;
            check_limit(c, &f("limit_deg"), limit_deg)?;
            c.non_negative(&f("damping"), *damping)?;
            c.non_negative(&f("frictionloss"), *frictionloss)?;
            check_handle(c, &f("handle"), handle)?;
        }
        Builder::Drawer { size_m, wall_m, travel_m, drawer_mass_kg, damping, frictionloss, handle } => {
            c.positive_all(&f("size_m"), size_m)?;
            c.positive(&f("wall_m"), *wall_m)?;
            if !(travel_m.is_finite() && *travel_m >= MIN_DRAWER_TRAVEL_M) {
                return Err(c.err(
                    f("travel_m"),
                    format!(
                        "the drawer's travel must be at least {MIN_DRAWER_TRAVEL_M} m \
                         (DESIGN.md §1b), got {travel_m}"
                    ),
                ));
            }
            c.positive(&f("drawer_mass_kg"), *drawer_mass_kg)?;
            c.non_negative(&f("damping"), *damping)?;
            c.non_negative(&f("frictionloss"), *frictionloss)?;
            check_handle(c, &f("handle"), handle)?;
        }
        Builder::Mug { radius_m, height_m, mass_kg, friction } => {
            c.positive(&f("radius_m"), *radius_m)?;
            c.positive(&f("height_m"), *height_m)?;
            fits_gripper(c, &f("radius_m"), 2.0 * radius_m, "a mug of diameter")?;
            realistic_mass(c, &f("mass_kg"), *mass_kg, MUG_MASS_KG, "mug")?;
            check_friction(c, &f("friction"), *friction)?;
        }
        Builder::ToyCar { size_m, wheel_radius_m, mass_kg, friction } => {
            c.positive_all(&f("size_m"), size_m)?;
            c.positive(&f("wheel_radius_m"), *wheel_radius_m)?;
            fits_gripper(c, &f("size_m"), size_m[1], "a toy car of width")?;
            realistic_mass(c, &f("mass_kg"), *mass_kg, TOY_CAR_MASS_KG, "toy car")?;
            check_friction(c, &f("friction"), *friction)?;
        }
        Builder::Cloth { count, spacing_m, mass_kg, young, thickness_m } => {
            if *count < 2 {
                return Err(c.err(f("count"), format!("must be at least 2, got {count}")));
            }
            c.positive(&f("spacing_m"), *spacing_m)?;
            c.positive(&f("mass_kg"), *mass_kg)?;
            c.positive(&f("young"), *young)?;
            c.positive(&f("thickness_m"), *thickness_m)?;
        }
    }
    Ok(())
}

fn check_limit(c: &Ctx, field: &str, r: &Range) -> Result<(), SpecError> {
    c.range(field, r)?;
    let [lo, hi] = *r;
    if lo >= hi || lo < -180.0 || hi > 180.0 {
        return Err(c.err(field, format!("needs -180 <= lo < hi <= 180 degrees, got [{lo}, {hi}]")));
    }
    Ok(())
}

fn check_handle(c: &Ctx, p: &str, h: &HandleSpec) -> Result<(), SpecError> {
    c.positive(&format!("{p}.length_m"), h.length_m)?;
    c.positive(&format!("{p}.radius_m"), h.radius_m)?;
    fits_gripper(c, &format!("{p}.radius_m"), 2.0 * h.radius_m, "a handle bar of diameter")?;
    c.positive(&format!("{p}.standoff_m"), h.standoff_m)?;
    if h.standoff_m <= h.radius_m {
        return Err(c.err(
            format!("{p}.standoff_m"),
            format!("the bar must stand off its face by more than its radius ({}), got {}", h.radius_m, h.standoff_m),
        ));
    }
    c.non_negative(&format!("{p}.from_free_edge_m"), h.from_free_edge_m)?;
    c.non_negative(&format!("{p}.from_top_m"), h.from_top_m)?;
    Ok(())
}

fn fits_gripper(c: &Ctx, field: &str, width_m: f64, what: &str) -> Result<(), SpecError> {
    if width_m <= GRIPPER_OPEN_M + EPS {
        Ok(())
    } else {
        Err(c.err(
            field,
            format!(
                "{what} {width_m} m does not fit the gripper, which opens at most \
                 {GRIPPER_OPEN_M} m (DESIGN.md §1b)"
            ),
        ))
    }
}

fn realistic_mass(c: &Ctx, field: &str, m: f64, r: Range, what: &str) -> Result<(), SpecError> {
    if m.is_finite() && r[0] - EPS <= m && m <= r[1] + EPS {
        Ok(())
    } else {
        Err(c.err(field, format!("a realistic {what} weighs {}-{} kg (DESIGN.md §1b), got {m}", r[0], r[1])))
    }
}

fn check_friction(c: &Ctx, field: &str, mu: f64) -> Result<(), SpecError> {
    if mu.is_finite() && mu > 0.0 && mu <= MAX_FRICTION + EPS {
        Ok(())
    } else {
        Err(c.err(field, format!("must be in (0, {MAX_FRICTION}] (DESIGN.md §1b), got {mu}")))
    }
}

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
        Builder::HingedDoor { .. } | Builder::HingedLid { .. } => Kind::Revolute,
        Builder::Drawer { .. } => Kind::Prismatic,
        Builder::Mug { .. } | Builder::ToyCar { .. } => Kind::FreeBody,
        Builder::Cloth { .. } => Kind::Cloth,
    }
}

fn builder_name(b: &Builder) -> &'static str {
    match b {
        Builder::HingedDoor { .. } => "hinged_door",
        Builder::HingedLid { .. } => "hinged_lid",
        Builder::Drawer { .. } => "drawer",
        Builder::Mug { .. } => "mug",
        Builder::ToyCar { .. } => "toy_car",
        Builder::Cloth { .. } => "cloth",
    }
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

fn criterion_name(c: &Criterion) -> &'static str {
    match c {
        Criterion::RevoluteOpen { .. } => "revolute_open",
        Criterion::RevoluteClose { .. } => "revolute_close",
        Criterion::PrismaticOpen { .. } => "prismatic_open",
        Criterion::PrismaticClose { .. } => "prismatic_close",
        Criterion::Lifted { .. } => "lifted",
        Criterion::Pushed { .. } => "pushed",
        Criterion::Placed { .. } => "placed",
        Criterion::Folded { .. } => "folded",
    }
}

fn sorted_ids<'a>(ids: impl Iterator<Item = &'a str>) -> String {
    let mut v: Vec<&str> = ids.collect();
    v.sort_unstable();
    v.join(", ")
}

fn check_task(c: &Ctx, file: &TaskFile, t: &TaskSpec) -> Result<(), SpecError> {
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
    let bname = builder_name(&object.builder);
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

    // The grasp (DESIGN.md §1b: assisted_grasp is the cloth's documented weld, nothing else's).
    if t.assisted_grasp && kind != Kind::Cloth {
        return Err(c.err(
            f("assisted_grasp"),
            format!(
                "only a cloth may be held by the assisted grasp (DESIGN.md §1b), but object \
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
    let criterion = criterion_name(&t.success);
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
                Builder::HingedDoor { limit_deg, .. } | Builder::HingedLid { limit_deg, .. } => *limit_deg,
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
                Builder::Drawer { travel_m, .. } => *travel_m,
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
                Criterion::Folded { within_m } => c.positive(&f("success.within_m"), within_m)?,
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

/// Open tasks start nearly closed, close tasks well open (DESIGN.md §1b).
fn start_rule(c: &Ctx, field: &str, action: Action, r: Range, open_max: f64, close_min: f64, unit: &str) -> Result<(), SpecError> {
    let (scale, unit) = if unit.is_empty() { (100.0, "% of the travel") } else { (1.0, unit) };
    match action {
        Action::Open if r[1] > open_max + EPS => Err(c.err(
            field,
            format!("an open task starts at most {}{unit} open (DESIGN.md §1b), got up to {}{unit}", open_max * scale, r[1] * scale),
        )),
        Action::Close if r[0] < close_min - EPS => Err(c.err(
            field,
            format!("a close task starts at least {}{unit} open (DESIGN.md §1b), got from {}{unit}", close_min * scale, r[0] * scale),
        )),
        _ => Ok(()),
    }
}

// ---------------------------------------------------------------------------------------------
// The config tree

/// The known run backends.
pub const BACKENDS: [&str; 2] = ["mujoco", "sapien"];

/// Loads the global config: `base` (flowbench.yaml), with the `overlay` file deep-merged over it
/// (maps merge key by key, anything else replaces), then each `key.path=value` of `sets` (the
/// value is YAML: `1`, `false`, `[1, 2]`, `noisy:sigma=2`; the key must already exist).
///
/// Returns the typed, validated config and the resolved tree (the typed config serialized back,
/// so equal configs give equal trees) for `config.json` and [`config_hash`].
pub fn load_config(base: &Path, overlay: Option<&Path>, sets: &[String]) -> Result<(Config, Value), SpecError> {
    let mut tree = read_yaml_value(base)?;
    if !tree.is_object() {
        return Err(SpecError::Parse {
            path: base.to_path_buf(),
            message: "the config must be a mapping of sections (run, camera, ...)".into(),
        });
    }
    let overlay_tree = match overlay {
        Some(path) => {
            let o = read_yaml_value(path)?;
            match o {
                Value::Null => {}
                Value::Object(_) => merge(&mut tree, o.clone()),
                _ => {
                    return Err(SpecError::Parse {
                        path: path.to_path_buf(),
                        message: "a config overlay must be a mapping of sections".into(),
                    })
                }
            }
            Some((path, o))
        }
        None => None,
    };
    // Which file (or --set) an error in `field` comes from.
    let origin = |field: &str, sets: &[String]| -> (PathBuf, String) {
        let segs = split_field(field);
        for arg in sets.iter().rev() {
            let key = arg.split_once('=').map_or(arg.as_str(), |(k, _)| k);
            let kseg = split_field(key);
            let n = kseg.len().min(segs.len());
            if kseg[..n] == segs[..n] {
                return (base.to_path_buf(), format!(" (from --set {arg})"));
            }
        }
        if let Some((path, o)) = &overlay_tree {
            if touches(o, &segs) {
                return (path.to_path_buf(), String::new());
            }
        }
        (base.to_path_buf(), String::new())
    };
    let typed = |tree: &Value, sets: &[String]| -> Result<Config, SpecError> {
        serde_json::from_value(tree.clone()).map_err(|e| {
            let (field, reason) = locate_in_tree(tree).unwrap_or_else(|| (None, e.to_string()));
            match field {
                Some(field) => {
                    let (path, note) = origin(&field, sets);
                    SpecError::Invalid { path, field, reason: format!("{reason}{note}") }
                }
                None => SpecError::Parse { path: overlay.unwrap_or(base).to_path_buf(), message: reason },
            }
        })
    };
    let to_tree = |config: &Config| {
        serde_json::to_value(config)
            .map_err(|e| SpecError::Parse { path: base.to_path_buf(), message: format!("cannot serialize the resolved config: {e}") })
    };

    // The files first; their typed tree has every key (defaults filled in), so a --set may
    // name any knob, and a typo cannot pass silently.
    let mut config = typed(&tree, &[])?;
    if !sets.is_empty() {
        let mut tree = to_tree(&config)?;
        for arg in sets {
            apply_set(&mut tree, arg, base)?;
        }
        config = typed(&tree, sets)?;
    }
    if let Err((field, reason)) = validate_config(&config) {
        let (path, note) = origin(&field, sets);
        return Err(SpecError::Invalid { path, field, reason: format!("{reason}{note}") });
    }
    let resolved = to_tree(&config)?;
    Ok((config, resolved))
}

/// The config's hash: sha256 of its canonical JSON (keys sorted at every level, no whitespace),
/// in hex, first 16 characters.
pub fn config_hash(resolved: &Value) -> String {
    let mut text = String::new();
    canonical_json(resolved, &mut text);
    let digest = Sha256::digest(text.as_bytes());
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    hex[..16].to_string()
}

fn canonical_json(v: &Value, out: &mut String) {
    match v {
        Value::Object(map) => {
            let mut keys: Vec<&String> = map.keys().collect();
            keys.sort_unstable();
            out.push('{');
            for (i, k) in keys.into_iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&Value::String(k.clone()).to_string());
                out.push(':');
                canonical_json(&map[k.as_str()], out);
            }
            out.push('}');
        }
        Value::Array(items) => {
            out.push('[');
            for (i, item) in items.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                canonical_json(item, out);
            }
            out.push(']');
        }
        scalar => out.push_str(&scalar.to_string()),
    }
}

/// The rules serde cannot check, as (dotted field, reason).
fn validate_config(c: &Config) -> Result<(), (String, String)> {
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
    if run.model.trim().is_empty() {
        return err("run.model", "must name a model (oracle, null, noisy:..., python:...)");
    }
    if run.trials < 1 {
        return err("run.trials", "must be at least 1");
    }
    if run.tasks_file.as_os_str().is_empty() {
        return err("run.tasks_file", "must name a file");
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
    if let Err(e) = obs.query.validate() {
        return match e {
            crate::observe::ObserveError::InvalidOption { field, reason } => err(&format!("observe.query.{field}"), reason),
            other => err("observe.query", other.to_string()),
        };
    }
    if obs.max_empty_queries < 1 {
        return err("observe.max_empty_queries", "must be at least 1");
    }

    if c.flow.horizon < 1 {
        return err("flow.horizon", "must be at least 1");
    }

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
    Ok(())
}

fn read(path: &Path) -> Result<String, SpecError> {
    std::fs::read_to_string(path).map_err(|source| SpecError::Read { path: path.to_path_buf(), source })
}

fn read_yaml_value(path: &Path) -> Result<Value, SpecError> {
    let text = read(path)?;
    serde_saphyr::from_str(&text)
        .map_err(|e| SpecError::Parse { path: path.to_path_buf(), message: describe_yaml_error::<Value>(&e, &text) })
}

/// Deep merge: maps merge key by key, anything else replaces.
fn merge(base: &mut Value, over: Value) {
    match (base, over) {
        (Value::Object(b), Value::Object(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

/// Applies one `key.path=value` to the tree; the key must exist (no silent typos).
fn apply_set(tree: &mut Value, arg: &str, base: &Path) -> Result<(), SpecError> {
    let invalid = |field: &str, reason: String| SpecError::Invalid { path: base.to_path_buf(), field: field.to_string(), reason };
    let Some((key, raw)) = arg.split_once('=') else {
        return Err(invalid(arg, format!("--set {arg}: expected key.path=value")));
    };
    let key = key.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(invalid(key, format!("--set {arg}: the key must be a dotted path such as policy.beta")));
    }
    let mut slot = &mut *tree;
    let mut walked: Vec<&str> = Vec::new();
    for seg in key.split('.') {
        let here = if walked.is_empty() { "the top level".to_string() } else { format!("`{}`", walked.join(".")) };
        slot = match slot {
            Value::Object(map) => {
                let mut known: Vec<&String> = map.keys().collect();
                known.sort_unstable();
                let known = known.iter().map(|k| k.as_str()).collect::<Vec<_>>().join(", ");
                match map.get_mut(seg) {
                    Some(v) => v,
                    None => {
                        return Err(invalid(
                            key,
                            format!(
                                "--set {arg}: no key `{seg}` in {here} of the config tree \
                                 (known: {known})"
                            ),
                        ))
                    }
                }
            }
            Value::Array(items) => {
                let len = items.len();
                match seg.parse::<usize>().ok().and_then(|i| items.get_mut(i)) {
                    Some(v) => v,
                    None => {
                        return Err(invalid(
                            key,
                            format!(
                                "--set {arg}: {here} is a list of {len}; `{seg}` is not an \
                                 index into it"
                            ),
                        ))
                    }
                }
            }
            _ => return Err(invalid(key, format!("--set {arg}: {here} is a value, it has no key `{seg}`"))),
        };
        walked.push(seg);
    }
    let value: Value =
        serde_saphyr::from_str(raw).map_err(|e| invalid(key, format!("--set {arg}: the value is not YAML: {}", e.without_snippet())))?;
    // A string knob takes the text as written: `run.model=null` is the null model.
    *slot = match (&*slot, value) {
        (Value::String(_), Value::Null | Value::Bool(_) | Value::Number(_)) => Value::String(raw.trim().to_string()),
        (_, v) => v,
    };
    Ok(())
}

/// `control.kp[3]` → [control, kp, 3].
fn split_field(field: &str) -> Vec<String> {
    field.replace('[', ".").replace(']', "").split('.').filter(|s| !s.is_empty()).map(str::to_string).collect()
}

/// Whether `tree` sets the value at `segs` (or replaces one of its ancestors).
fn touches(tree: &Value, segs: &[String]) -> bool {
    let mut v = tree;
    for seg in segs {
        v = match v {
            Value::Object(map) => match map.get(seg) {
                Some(x) => x,
                None => return false,
            },
            Value::Array(items) => match seg.parse::<usize>().ok().and_then(|i| items.get(i)) {
                Some(x) => x,
                None => return true,
            },
            _ => return true,
        };
    }
    true
}

/// Finds the dotted field a typed parse of `tree` fails at, by re-reading it as YAML (whose
/// errors carry a location). Returns (field, the parser's message without the location).
fn locate_in_tree(tree: &Value) -> Option<(Option<String>, String)> {
    let yaml = serde_saphyr::to_string(tree).ok()?;
    let err = serde_saphyr::from_str::<Config>(&yaml).err()?;
    let loc = err.location()?;
    let msg = err.without_snippet().to_string();
    let msg = match msg.rfind(" at line ") {
        Some(at) => msg[..at].to_string(),
        None => msg,
    };
    let field = field_at::<Config>(&yaml, loc.line(), loc.column(), &msg);
    Some((field, msg))
}

// ---------------------------------------------------------------------------------------------
// Naming the field a YAML error points at

/// The parser's message (with its line and column), prefixed with the dotted field at that
/// location when it can be found.
fn describe_yaml_error<T: DeserializeOwned>(err: &serde_saphyr::Error, text: &str) -> String {
    let msg = err.without_snippet().to_string();
    let field = err.location().and_then(|loc| field_at::<T>(text, loc.line(), loc.column(), &msg));
    match field {
        Some(field) => format!("{field}: {msg}"),
        None => msg,
    }
}

/// A YAML document as a tree of located nodes, to map an error's location to a field path.
enum Node {
    Map(Vec<(Spanned<Key>, Spanned<Node>)>),
    Seq(Vec<Spanned<Node>>),
    Leaf,
}

struct Key(String);

impl<'de> Deserialize<'de> for Key {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Key;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a scalar key")
            }
            fn visit_str<E>(self, v: &str) -> Result<Key, E> {
                Ok(Key(v.to_string()))
            }
            fn visit_bool<E>(self, v: bool) -> Result<Key, E> {
                Ok(Key(v.to_string()))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Key, E> {
                Ok(Key(v.to_string()))
            }
            fn visit_u64<E>(self, v: u64) -> Result<Key, E> {
                Ok(Key(v.to_string()))
            }
            fn visit_f64<E>(self, v: f64) -> Result<Key, E> {
                Ok(Key(v.to_string()))
            }
            fn visit_unit<E>(self) -> Result<Key, E> {
                Ok(Key("~".into()))
            }
        }
        d.deserialize_any(V)
    }
}

impl<'de> Deserialize<'de> for Node {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Node;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("any YAML node")
            }
            fn visit_bool<E>(self, _: bool) -> Result<Node, E> {
                Ok(Node::Leaf)
            }
            fn visit_i64<E>(self, _: i64) -> Result<Node, E> {
                Ok(Node::Leaf)
            }
            fn visit_u64<E>(self, _: u64) -> Result<Node, E> {
                Ok(Node::Leaf)
            }
            fn visit_f64<E>(self, _: f64) -> Result<Node, E> {
                Ok(Node::Leaf)
            }
            fn visit_str<E>(self, _: &str) -> Result<Node, E> {
                Ok(Node::Leaf)
            }
            fn visit_unit<E>(self) -> Result<Node, E> {
                Ok(Node::Leaf)
            }
            fn visit_seq<S: SeqAccess<'de>>(self, mut s: S) -> Result<Node, S::Error> {
                let mut items = Vec::new();
                while let Some(n) = s.next_element()? {
                    items.push(n);
                }
                Ok(Node::Seq(items))
            }
            fn visit_map<M: MapAccess<'de>>(self, mut m: M) -> Result<Node, M::Error> {
                let mut entries = Vec::new();
                while let Some(k) = m.next_key()? {
                    let v = m.next_value()?;
                    entries.push((k, v));
                }
                Ok(Node::Map(entries))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Clone, PartialEq)]
enum Seg {
    Key(String),
    Index(usize),
}

fn format_segs(segs: &[Seg]) -> String {
    let mut out = String::new();
    for s in segs {
        match s {
            Seg::Key(k) => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(k);
            }
            Seg::Index(i) => out.push_str(&format!("[{i}]")),
        }
    }
    out
}

/// The text between `prefix` and the next backtick in `msg`.
fn quoted_after<'a>(msg: &'a str, prefix: &str) -> Option<&'a str> {
    let start = msg.find(prefix)? + prefix.len();
    let len = msg[start..].find('`')?;
    Some(&msg[start..start + len])
}

/// The dotted field at `line:column` of `text`, refined by the message: a missing field is
/// appended to the map that lacks it, and an unknown field is looked up below the location
/// (serde reports errors inside tagged enums at the enum's key).
fn field_at<T: DeserializeOwned>(text: &str, line: u64, column: u64, msg: &str) -> Option<String> {
    if line == 0 {
        return None;
    }
    let root: Spanned<Node> = serde_saphyr::from_str(text).ok()?;
    let missing = quoted_after(msg, "missing field `");
    let unknown = quoted_after(msg, "unknown field `");

    let at = |s: &serde_saphyr::Location| s.line() == line && s.column() == column;
    // Every key and node at the location: (is a key, path, the node at or below it).
    let mut found: Vec<(bool, Vec<Seg>, &Spanned<Node>)> = Vec::new();
    let mut stack: Vec<(&Spanned<Node>, Vec<Seg>)> = vec![(&root, Vec::new())];
    while let Some((node, path)) = stack.pop() {
        if at(&node.referenced) {
            found.push((false, path.clone(), node));
        }
        match &node.value {
            Node::Map(entries) => {
                for (k, v) in entries {
                    let mut p = path.clone();
                    p.push(Seg::Key(k.value.0.clone()));
                    if at(&k.referenced) {
                        found.push((true, p.clone(), v));
                    }
                    stack.push((v, p));
                }
            }
            Node::Seq(items) => {
                for (i, v) in items.iter().enumerate() {
                    let mut p = path.clone();
                    p.push(Seg::Index(i));
                    stack.push((v, p));
                }
            }
            Node::Leaf => {}
        }
    }
    let path = if let Some(name) = missing {
        // serde reports a missing field at the last key of the map that lacks it, or, inside a
        // tagged enum, at the enum's own key. Try the candidates deepest first: the one where
        // adding the field makes the error go away is the map that lacks it.
        let mut candidates: Vec<Vec<Seg>> = Vec::new();
        for (is_key, p, _) in &found {
            candidates.push(p.clone());
            if *is_key {
                candidates.push(p[..p.len() - 1].to_vec());
            }
        }
        candidates.sort_by_key(|p| std::cmp::Reverse(p.len()));
        candidates.dedup();
        let fallback =
            found.iter().map(|(is_key, p, _)| if *is_key { p[..p.len() - 1].to_vec() } else { p.clone() }).max_by_key(Vec::len)?;
        let tree: Option<Value> = serde_saphyr::from_str(text).ok();
        let needle = format!("missing field `{name}`");
        let fixes = |p: &[Seg]| -> bool {
            let Some(mut v) = tree.clone() else {
                return false;
            };
            let Some(Value::Object(map)) = value_at_mut(&mut v, p) else {
                return false;
            };
            map.insert(name.to_string(), Value::Null);
            match serde_json::from_value::<T>(v) {
                Ok(_) => true,
                Err(e) => {
                    let e = e.to_string();
                    !e.contains(&needle) && !e.contains(&format!("unknown field `{name}`"))
                }
            }
        };
        let mut p = candidates.into_iter().find(|p| fixes(p)).unwrap_or(fallback);
        p.push(Seg::Key(name.to_string()));
        p
    } else {
        // Anything else is reported preferably at a key (unknown fields), else at the value;
        // then the deepest wins.
        let (_, mut p, node) = found.into_iter().max_by_key(|(is_key, p, _)| (*is_key, p.len()))?;
        if let Some(name) = unknown {
            if p.last() != Some(&Seg::Key(name.to_string())) {
                if let Some(rel) = find_key(node, name) {
                    p.extend(rel);
                }
            }
        }
        p
    };
    if path.is_empty() {
        None
    } else {
        Some(format_segs(&path))
    }
}

fn value_at_mut<'v>(v: &'v mut Value, path: &[Seg]) -> Option<&'v mut Value> {
    let mut v = v;
    for seg in path {
        v = match (v, seg) {
            (Value::Object(map), Seg::Key(k)) => map.get_mut(k)?,
            (Value::Array(items), Seg::Index(i)) => items.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(v)
}

/// The shallowest path below `node` to a key named `name`.
fn find_key(node: &Spanned<Node>, name: &str) -> Option<Vec<Seg>> {
    let mut queue: std::collections::VecDeque<(&Spanned<Node>, Vec<Seg>)> = std::collections::VecDeque::from([(node, Vec::new())]);
    while let Some((n, path)) = queue.pop_front() {
        match &n.value {
            Node::Map(entries) => {
                for (k, v) in entries {
                    let mut p = path.clone();
                    p.push(Seg::Key(k.value.0.clone()));
                    if k.value.0 == name {
                        return Some(p);
                    }
                    queue.push_back((v, p));
                }
            }
            Node::Seq(items) => {
                for (i, v) in items.iter().enumerate() {
                    let mut p = path.clone();
                    p.push(Seg::Index(i));
                    queue.push_back((v, p));
                }
            }
            Node::Leaf => {}
        }
    }
    None
}

// ---------------------------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;

    fn root() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
    }

    fn cases() -> Vec<PathBuf> {
        let dir = root().join("tests/cases");
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "yaml"))
            .collect();
        files.sort();
        files
    }

    fn name(p: &Path) -> String {
        p.file_name().unwrap().to_string_lossy().into_owned()
    }

    #[test]
    fn valid_cases_load() {
        let valid: Vec<PathBuf> = cases().into_iter().filter(|p| name(p).starts_with("valid-")).collect();
        assert!(!valid.is_empty(), "no valid-*.yaml fixtures");
        for p in valid {
            if let Err(e) = load_tasks(&p) {
                panic!("{} should load: {e}", name(&p));
            }
        }
        let minimal = load_tasks(&root().join("tests/cases/valid-minimal.yaml")).unwrap();
        assert_eq!(minimal.ids(), vec!["safe-open"]);
        assert_eq!(minimal.file.scenes.len(), 1);
        assert_eq!(minimal.file.objects.len(), 1);
    }

    #[test]
    fn invalid_cases_name_the_field_and_the_file() {
        let invalid: Vec<PathBuf> = cases().into_iter().filter(|p| name(p).starts_with("invalid-")).collect();
        assert!(invalid.len() >= 8, "only {} invalid fixtures", invalid.len());
        for p in invalid {
            let text = std::fs::read_to_string(&p).unwrap();
            let expect = text
                .lines()
                .next()
                .and_then(|l| l.strip_prefix("# expect:"))
                .map(str::trim)
                .unwrap_or_else(|| panic!("{}: first line must be `# expect: ...`", name(&p)));
            assert!(!expect.is_empty(), "{}: empty expect", name(&p));
            let err = match load_tasks(&p) {
                Ok(_) => panic!("{} should fail with `{expect}`", name(&p)),
                Err(e) => e.to_string(),
            };
            assert!(err.contains(expect), "{}: error does not contain `{expect}`:\n{err}", name(&p));
            assert!(err.ends_with(&p.display().to_string()), "{}: error does not end with the file's path:\n{err}", name(&p));
        }
    }

    #[test]
    fn real_tasks_file_loads() {
        let tasks = load_tasks(&root().join("tasks.yaml")).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(tasks.file.tasks.len(), 18);
        assert_eq!(tasks.file.scenes.len(), 6);
        assert_eq!(tasks.file.objects.len(), 8);
        assert_eq!(tasks.ids()[0], "mug-pickup");
        let t = tasks.task("safe-open").unwrap();
        assert!(tasks.object(&t.object).is_some());
        assert!(tasks.scene(&t.scene).is_some());
        assert!(tasks.task("no-such-task").is_none());
    }

    #[test]
    fn read_error_names_the_file() {
        let p = root().join("tests/cases/does-not-exist.yaml");
        let e = load_tasks(&p).unwrap_err();
        assert!(matches!(e, SpecError::Read { .. }));
        assert!(e.to_string().ends_with(&p.display().to_string()), "{e}");
    }

    #[test]
    fn parse_errors_keep_the_parsers_message_and_location() {
        let text = std::fs::read_to_string(root().join("tests/cases/valid-minimal.yaml"))
            .unwrap()
            .replace("    rgb: [0.30", "    colour: red\n    rgb: [0.30");
        let e = parse_tasks(&text, Path::new("x.yaml")).unwrap_err().to_string();
        assert!(e.contains("objects[0].colour: unknown field `colour`"), "{e}");
        assert!(e.contains("at line "), "{e}");
        // Inside the builder (an internally tagged enum) the unknown key is still found.
        let text = std::fs::read_to_string(root().join("tests/cases/valid-minimal.yaml"))
            .unwrap()
            .replace("      wall_m: 0.015", "      wall_m: 0.015\n      colour: 1");
        let e = parse_tasks(&text, Path::new("x.yaml")).unwrap_err().to_string();
        assert!(e.contains("objects[0].builder.colour: unknown field"), "{e}");
    }

    #[test]
    fn missing_fields_are_placed_in_the_map_that_lacks_them() {
        let minimal = std::fs::read_to_string(root().join("tests/cases/valid-minimal.yaml")).unwrap();
        for (from, to, expect) in [
            // The builder (a tagged enum, the object's last key) lacks a field.
            ("      door_mass_kg: 1.0\n", "", "objects[0].builder.door_mass_kg: missing field"),
            // The object lacks a field; its last key is the builder.
            ("    rgb: [0.30, 0.32, 0.35]\n", "", "objects[0].rgb: missing field"),
            // A flow map lacks a field.
            ("{steps: 15, sim_time_s: 60}", "{steps: 15}", "tasks[0].budget.sim_time_s: missing field"),
            ("{kind: rotate, step_deg: 8}", "{kind: rotate}", "tasks[0].motion.step_deg: missing field"),
            ("version: 1\n", "", "version: missing field"),
            // A wrong type inside the builder is at least placed at the builder.
            ("wall_m: 0.015", "wall_m: thin", "objects[0].builder: invalid"),
        ] {
            assert!(minimal.contains(from), "{from}");
            let text = minimal.replacen(from, to, 1);
            let e = parse_tasks(&text, Path::new("x.yaml")).unwrap_err().to_string();
            assert!(e.contains(expect), "{from:?} -> {to:?}: {e}");
        }
    }

    #[test]
    fn rules_on_the_real_tasks_file() {
        let real = std::fs::read_to_string(root().join("tasks.yaml")).unwrap();
        for (from, to, expect) in [
            ("travel_m: 0.26", "travel_m: 0.2", "objects.drawer.builder.travel_m: the drawer's travel"),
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
            ("mass_kg: 0.2, friction: 1.0}", "mass_kg: 0.2, friction: 2.0}", "objects.toycar.builder.friction"),
            (
                "mass_kg: 0.2, friction: 1.0}",
                "mass_kg: 0.5, friction: 1.0}",
                "objects.toycar.builder.mass_kg: a realistic toy car weighs 0.15-0.3 kg",
            ),
            ("grasp: behind", "grasp: body_closed", "tasks.toycar-push.grasp"),
            ("success: {kind: pushed, min_m: 0.15}", "success: {kind: lifted, min_m: 0.15}", "tasks.toycar-push.success.kind"),
            ("motion: {kind: fold, step_deg: 20}", "motion: {kind: fold, step_deg: 0}", "tasks.clothes-fold.motion.step_deg"),
            ("limit_deg: [0, 110]", "limit_deg: [110, 110]", "objects.safe.builder.limit_deg"),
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

    #[test]
    fn ids() {
        for ok in ["safe", "safe-open", "drawer-open-pull", "a1-2b"] {
            assert!(is_valid_id(ok), "{ok}");
        }
        for bad in ["", "Safe", "safe_open", "-safe", "safe-", "safe--open", "safe open"] {
            assert!(!is_valid_id(bad), "{bad}");
        }
    }

    fn base() -> PathBuf {
        root().join("flowbench.yaml")
    }

    fn sets(s: &[&str]) -> Vec<String> {
        s.iter().map(|x| x.to_string()).collect()
    }

    fn temp_file(tag: &str, text: &str) -> PathBuf {
        let p = std::env::temp_dir().join(format!("flowbench-load-{}-{tag}.yaml", std::process::id()));
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn config_defaults_load() {
        let (c, v) = load_config(&base(), None, &[]).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.run.backend, "mujoco");
        assert_eq!(c.run.model, "oracle");
        assert_eq!(c.camera.width, 640);
        assert_eq!(v["policy"]["beta"], serde_json::json!(0.1));
        let h = config_hash(&v);
        assert_eq!(h.len(), 16);
        assert!(h.bytes().all(|b| b.is_ascii_hexdigit()));
        let (_, v2) = load_config(&base(), None, &[]).unwrap();
        assert_eq!(config_hash(&v2), h);
    }

    #[test]
    fn config_set_changes_values() {
        let (c0, v0) = load_config(&base(), None, &[]).unwrap();
        let (c, v) = load_config(
            &base(),
            None,
            &sets(&["policy.beta=1", "policy.short_rule=false", "run.model=noisy:sigma=2", "control.kp=[1,2,3,4,5,6,7]", "control.kd.6=3"]),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.policy.beta, 1.0);
        assert!(!c.policy.short_rule);
        assert_eq!(c.run.model, "noisy:sigma=2");
        assert_eq!(c.control.kp, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
        assert_eq!(c.control.kd[6], 3.0);
        assert_eq!(c.camera, c0.camera);
        assert_ne!(config_hash(&v), config_hash(&v0));
        // A string knob takes the text as written.
        let (c, _) = load_config(&base(), None, &sets(&["run.model=null"])).unwrap();
        assert_eq!(c.run.model, "null");
        // A later --set wins; a knob the file leaves to its default can be set too.
        let (c, _) = load_config(&base(), None, &sets(&["policy.beta=2", "policy.beta=3"])).unwrap();
        assert_eq!(c.policy.beta, 3.0);
        let o = temp_file("partial", "observe: {query: {radius_m: 0.2}}\n");
        let (c, _) = load_config(&base(), Some(&o), &sets(&["observe.query.cap=64"])).unwrap();
        std::fs::remove_file(&o).unwrap();
        assert_eq!((c.observe.query.radius_m, c.observe.query.cap), (0.2, 64));
        // 1 and 1.0 resolve to the same config, so to the same hash.
        let (_, a) = load_config(&base(), None, &sets(&["policy.beta=1"])).unwrap();
        let (_, b) = load_config(&base(), None, &sets(&["policy.beta=1.0"])).unwrap();
        assert_eq!(config_hash(&a), config_hash(&b));
    }

    #[test]
    fn config_set_rejects_unknown_keys() {
        for (arg, field) in [
            ("policy.betta=1", "policy.betta"),
            ("polcy.beta=1", "polcy.beta"),
            ("run.model.sigma=2", "run.model.sigma"),
            ("control.kp.7=1", "control.kp.7"),
        ] {
            let e = load_config(&base(), None, &sets(&[arg])).unwrap_err();
            let msg = e.to_string();
            assert!(matches!(&e, SpecError::Invalid { field: f, .. } if f == field), "{msg}");
            assert!(msg.contains(field) && msg.ends_with("flowbench.yaml"), "{msg}");
        }
        let msg = load_config(&base(), None, &sets(&["policy.beta"])).unwrap_err().to_string();
        assert!(msg.contains("key.path=value"), "{msg}");
    }

    #[test]
    fn config_bad_values_name_the_field() {
        for (arg, field) in [
            ("policy.beta=abc", "policy.beta"),
            ("control.kp=[1,2,3]", "control.kp"),
            ("camera.width=-3", "camera.width"),
            ("camera.fovy_deg=200", "camera.fovy_deg"),
            ("run.backend=gazebo", "run.backend"),
            ("policy.beta=0", "policy.beta"),
            ("observe.query.cap=0", "observe.query.cap"),
            ("control.kd.2=-1", "control.kd[2]"),
            ("control.limit_scale=1.5", "control.limit_scale"),
            ("policy.short_rule_min_m=1", "policy.short_rule_min_m"),
        ] {
            let e = load_config(&base(), None, &sets(&[arg])).unwrap_err();
            let msg = e.to_string();
            assert!(matches!(&e, SpecError::Invalid { field: f, .. } if f == field), "{arg}: {msg}");
            assert!(msg.contains(&format!("--set {arg}")), "{msg}");
        }
    }

    #[test]
    fn config_overlay_merges() {
        let o = temp_file("overlay", "policy: {beta: 0.5}\ncamera:\n  width: 320\n");
        let (c, _) = load_config(&base(), Some(&o), &[]).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.policy.beta, 0.5);
        assert_eq!(c.policy.plan_step, 3, "siblings are kept");
        assert_eq!(c.camera.width, 320);
        assert_eq!(c.camera.height, 360, "siblings are kept");
        // --set applies over the overlay.
        let (c, _) = load_config(&base(), Some(&o), &sets(&["policy.beta=2"])).unwrap();
        assert_eq!(c.policy.beta, 2.0);
        std::fs::remove_file(&o).unwrap();

        // An overlay's typo is caught and blamed on the overlay.
        let o = temp_file("typo", "policy: {betta: 0.5}\n");
        let e = load_config(&base(), Some(&o), &[]).unwrap_err();
        let msg = e.to_string();
        std::fs::remove_file(&o).unwrap();
        assert!(msg.contains("policy.betta"), "{msg}");
        assert_eq!(e.path(), o.as_path(), "{msg}");

        let o = temp_file("bad", "camera: {fovy_deg: 0}\n");
        let e = load_config(&base(), Some(&o), &[]).unwrap_err();
        std::fs::remove_file(&o).unwrap();
        assert!(e.to_string().contains("camera.fovy_deg"), "{e}");
        assert_eq!(e.path(), o.as_path(), "{e}");
    }

    #[test]
    fn config_hash_is_canonical() {
        let a = serde_json::json!({"b": 1, "a": {"y": [1, 2], "x": "s"}});
        let b = serde_json::json!({"a": {"x": "s", "y": [1, 2]}, "b": 1});
        assert_eq!(config_hash(&a), config_hash(&b));
        assert_ne!(config_hash(&a), config_hash(&serde_json::json!({"b": 2})));
    }
}
