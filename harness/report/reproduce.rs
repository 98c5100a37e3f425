//! Whether a rerun reproduced a committed run: every episode record compared with the committed
//! one field by field, timings aside (`flowbench reproduce`, docs/results.md). Each field that
//! differs is classed: a float measure within the stated [`Tolerance`] (a CPU vendor's rounding,
//! docs/reproducibility.md), the failure's free-text message alone (its label is the contract),
//! or a real difference (an outcome, a label, a count, a measure beyond the tolerance).

use std::collections::BTreeMap;

use serde_json::Value;

use crate::results::record::EpisodeRecord;

/// A field that times the episode rather than says what it did: the only kind allowed to differ
/// between reruns (docs/conventions.md). Names containing `wall` or `latency`, or ending in `_ms`:
/// `wall_time_s`, `stage_wall_ms`, `model_latency_ms`.
pub fn is_timing(field: &str) -> bool {
    field.contains("wall") || field.contains("latency") || field.ends_with("_ms")
}

/// What a float field measures, which sets its absolute tolerance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    Length,
    Angle,
    Time,
}

impl Quantity {
    /// The magnitude the relative tolerance is also taken of, as an absolute floor, in the
    /// field's own unit: 1 m, 100°, 20 s (so 1e-4 gives 0.1 mm, 0.01° and 2 ms, one physics step).
    fn floor_scale(self, unit: &str) -> f64 {
        match (self, unit) {
            (Quantity::Length, "mm") => 1000.0,
            (Quantity::Length, "cm") => 100.0,
            (Quantity::Length, _) => 1.0,
            (Quantity::Angle, _) => 100.0,
            (Quantity::Time, _) => 20.0,
        }
    }
}

/// The float fields a tolerance applies to, with what each measures and its unit; `None` for
/// every other field (compared exactly). `measure` and `grasp_phase_delta` are in the episode's
/// `measure_unit` (`m` or `deg`); another unit leaves them exact.
pub fn float_field(field: &str, measure_unit: &str) -> Option<(Quantity, &'static str)> {
    match field {
        "measure" | "grasp_phase_delta" => match measure_unit {
            "m" => Some((Quantity::Length, "m")),
            "deg" => Some((Quantity::Angle, "deg")),
            _ => None,
        },
        "track_err_mm" => Some((Quantity::Length, "mm")),
        "ade_cm" | "fde_cm" | "min_ade_cm" => Some((Quantity::Length, "cm")),
        "track_err_deg" => Some((Quantity::Angle, "deg")),
        "sim_time_s" => Some((Quantity::Time, "s")),
        _ => None,
    }
}

/// How far two floats of one field may differ and still count as the same result: `|a − b| ≤
/// rel × (max(|a|, |b|) + S)`, with S the quantity's scale (`Quantity::floor_scale`). `rel = 0`
/// accepts bit-identical values only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    pub rel: f64,
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance { rel: Tolerance::DEFAULT_REL }
    }
}

impl Tolerance {
    /// `--tolerance`'s default: 0.01 % relative plus 0.1 mm, 0.01° or 2 ms; above the rounding
    /// seen between CPU vendors (the fifth decimal of a measure in metres), far below what any
    /// success criterion resolves (docs/reproducibility.md).
    pub const DEFAULT_REL: f64 = 1e-4;

    /// Whether `a` and `b` of a field measuring `q` in `unit` agree within the tolerance.
    pub fn allows(&self, q: Quantity, unit: &str, a: f64, b: f64) -> bool {
        a == b || (a - b).abs() <= self.rel * (a.abs().max(b.abs()) + q.floor_scale(unit))
    }

    /// The tolerance as the output states it.
    pub fn describe(&self) -> String {
        if self.rel == 0.0 {
            return "tolerance 0: floats must be bit-identical".to_string();
        }
        let r = self.rel;
        format!(
            "tolerance {r:e} relative, plus {} mm, {}° and {} ms absolute (lengths, angles, sim time)",
            trim(r * 1000.0),
            trim(r * 100.0),
            trim(r * 20.0 * 1000.0)
        )
    }
}

/// A number without float noise in its last digits: `0.1`, `2`, `0.01`.
fn trim(v: f64) -> String {
    let t = format!("{v:.6}");
    t.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// How one differing field is classed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldClass {
    /// A float measure (or every element of a list of them) within the tolerance.
    WithinTolerance,
    /// The failure's free-text message, the label being equal: wording, not a result.
    MessageOnly,
    /// A float measure beyond the tolerance: a real difference.
    BeyondTolerance,
    /// Anything else, a real difference: an outcome, a failure label, a step or prediction count,
    /// the episode's identity, a value present (or a list as long) on one side only.
    Real,
}

impl FieldClass {
    pub fn is_real(self) -> bool {
        matches!(self, FieldClass::BeyondTolerance | FieldClass::Real)
    }
}

/// One field that differs: its name, its value in each record (compact JSON) and its class.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldDiff {
    pub field: String,
    pub committed: String,
    pub rerun: String,
    pub class: FieldClass,
}

/// How one (task, trial) of the two runs compares.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Every deterministic field bit for bit.
    Identical,
    /// No real difference: only floats within the tolerance and/or the message's wording.
    Equivalent(Vec<FieldDiff>),
    /// At least one real difference (every differing field listed, each with its class).
    Different(Vec<FieldDiff>),
    /// Recorded in the committed run, missing from the rerun.
    NotRerun,
    /// In the rerun, absent from the committed run.
    NotCommitted,
}

/// The three outcomes `reproduce` reports and exits by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Reproduced {
    Identical,
    Equivalent,
    Different,
}

impl Reproduced {
    /// `reproduce`'s exit status: 0 bit for bit, 3 equal within the tolerance (or in wording
    /// only), 1 a real difference.
    pub fn exit_code(self) -> u8 {
        match self {
            Reproduced::Identical => 0,
            Reproduced::Equivalent => 3,
            Reproduced::Different => 1,
        }
    }
}

impl Verdict {
    pub fn class(&self) -> Reproduced {
        match self {
            Verdict::Identical => Reproduced::Identical,
            Verdict::Equivalent(_) => Reproduced::Equivalent,
            _ => Reproduced::Different,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeMatch {
    pub task: String,
    pub trial: u32,
    pub verdict: Verdict,
}

/// Whether `a` and `b` are equal floats (or lists of them, element by element) within `tol`:
/// `None` when they are not two numbers or two lists of numbers of one length.
fn within(tol: &Tolerance, q: Quantity, unit: &str, a: &Value, b: &Value) -> Option<bool> {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => Some(tol.allows(q, unit, x.as_f64()?, y.as_f64()?)),
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            x.iter().zip(y).try_fold(true, |all, (u, v)| Some(within(tol, q, unit, u, v)? && all))
        }
        _ => None,
    }
}

/// The fields of two records that differ, timings aside, in field order, each classed.
pub fn differing_fields(committed: &EpisodeRecord, rerun: &EpisodeRecord, tol: &Tolerance) -> Vec<FieldDiff> {
    let fields = |r: &EpisodeRecord| match serde_json::to_value(r).expect("records serialise") {
        Value::Object(map) => map,
        _ => unreachable!("a record serialises as an object"),
    };
    let (a, b) = (fields(committed), fields(rerun));
    let mut names: Vec<&String> = a.keys().chain(b.keys()).filter(|k| !is_timing(k)).collect();
    names.sort();
    names.dedup();
    let text = |v: Option<&Value>| v.map_or_else(|| "(absent)".to_string(), Value::to_string);
    let same_label = committed.success == rerun.success && committed.failure == rerun.failure;
    names
        .into_iter()
        .filter(|k| a.get(*k) != b.get(*k))
        .map(|k| {
            let class = match (k.as_str(), a.get(k), b.get(k)) {
                ("message", _, _) if same_label => FieldClass::MessageOnly,
                (name, Some(x), Some(y)) => match float_field(name, &committed.measure_unit) {
                    Some((q, unit)) if committed.measure_unit == rerun.measure_unit => match within(tol, q, unit, x, y) {
                        Some(true) => FieldClass::WithinTolerance,
                        Some(false) => FieldClass::BeyondTolerance,
                        None => FieldClass::Real,
                    },
                    _ => FieldClass::Real,
                },
                _ => FieldClass::Real,
            };
            FieldDiff { field: k.clone(), committed: text(a.get(k)), rerun: text(b.get(k)), class }
        })
        .collect()
}

/// A (task, trial)'s committed record and its rerun, where there is one.
type Pair<'a> = (Option<&'a EpisodeRecord>, Option<&'a EpisodeRecord>);

/// Every (task, trial) of either run, in (task, trial) order, with how it compares.
pub fn compare_episodes(committed: &[EpisodeRecord], rerun: &[EpisodeRecord], tol: &Tolerance) -> Vec<EpisodeMatch> {
    let key = |r: &EpisodeRecord| (r.task.clone(), r.trial);
    let mut pairs: BTreeMap<(String, u32), Pair> = BTreeMap::new();
    for r in committed {
        pairs.entry(key(r)).or_default().0 = Some(r);
    }
    for r in rerun {
        pairs.entry(key(r)).or_default().1 = Some(r);
    }
    pairs
        .into_iter()
        .map(|((task, trial), pair)| {
            let verdict = match pair {
                (Some(a), Some(b)) => match differing_fields(a, b, tol) {
                    d if d.is_empty() => Verdict::Identical,
                    d if d.iter().all(|f| !f.class.is_real()) => Verdict::Equivalent(d),
                    d => Verdict::Different(d),
                },
                (Some(_), None) => Verdict::NotRerun,
                (None, _) => Verdict::NotCommitted,
            };
            EpisodeMatch { task, trial, verdict }
        })
        .collect()
}

/// The worst of the episodes' outcomes (`Identical` for none).
pub fn overall(matches: &[EpisodeMatch]) -> Reproduced {
    matches.iter().map(|m| m.verdict.class()).max().unwrap_or(Reproduced::Identical)
}

/// `field committed → rerun`, the values cut to a readable length.
fn diff_text(d: &FieldDiff) -> String {
    format!("{} {} → {}", d.field, clip(&d.committed, SHOWN), clip(&d.rerun, SHOWN))
}

/// The diffs of one class, `; `-separated.
fn of_class(diffs: &[FieldDiff], class: FieldClass) -> Vec<String> {
    diffs.iter().filter(|d| d.class == class).map(diff_text).collect()
}

/// One line per episode: `identical`; `within tolerance: …` and/or `message only: …`; or
/// `DIFFERENT: …` with the real differences first and what else differed after them.
pub fn match_line(m: &EpisodeMatch) -> String {
    let tolerated = |diffs: &[FieldDiff]| {
        let mut parts = Vec::new();
        let within = of_class(diffs, FieldClass::WithinTolerance);
        if !within.is_empty() {
            parts.push(format!("within tolerance: {}", within.join("; ")));
        }
        let message: Vec<String> = diffs
            .iter()
            .filter(|d| d.class == FieldClass::MessageOnly)
            .map(|d| format!("{} → {}", clip(&d.committed, SHOWN), clip(&d.rerun, SHOWN)))
            .collect();
        if !message.is_empty() {
            parts.push(format!("message only: {}", message.join("; ")));
        }
        parts
    };
    let what = match &m.verdict {
        Verdict::Identical => "identical".to_string(),
        Verdict::NotRerun => "DIFFERENT: not in the rerun".to_string(),
        Verdict::NotCommitted => "DIFFERENT: not in the committed run".to_string(),
        Verdict::Equivalent(diffs) => tolerated(diffs).join("; "),
        Verdict::Different(diffs) => {
            let real: Vec<String> = diffs
                .iter()
                .filter(|d| d.class.is_real())
                .map(|d| match d.class {
                    FieldClass::BeyondTolerance => format!("{} (beyond tolerance)", diff_text(d)),
                    _ => diff_text(d),
                })
                .collect();
            let mut parts = vec![format!("DIFFERENT: {}", real.join("; "))];
            parts.extend(tolerated(diffs));
            parts.join("; also ")
        }
    };
    format!("{} #{}: {what}", m.task, m.trial)
}

/// The closing line's counts: `N/M episodes identical, K within tolerance, D different`.
pub fn counts_text(matches: &[EpisodeMatch]) -> String {
    let n = |c: Reproduced| matches.iter().filter(|m| m.verdict.class() == c).count();
    format!(
        "{}/{} episodes identical, {} equal within tolerance or in wording only, {} different",
        n(Reproduced::Identical),
        matches.len(),
        n(Reproduced::Equivalent),
        n(Reproduced::Different)
    )
}

/// How much of a value a line shows.
const SHOWN: usize = 80;

/// A long value (a per-step list) cut to `max` characters, with … when cut.
pub fn clip(text: &str, max: usize) -> String {
    match text.char_indices().nth(max) {
        Some((i, _)) => format!("{}…", &text[..i]),
        None => text.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::judge::failure::FailureLabel;

    fn record(task: &str, trial: u32) -> EpisodeRecord {
        let line = format!(
            r#"{{"task":"{task}","trial":{trial},"seed":7,"backend":"mujoco","model":"oracle","success":true,"measure":0.18,"measure_unit":"m","failure":null,"message":null,"steps":2,"sim_time_s":2.5,"grasp_phase_delta":1e-6,"assisted_grasp":false,"ade_cm":0.0,"fde_cm":0.0,"min_ade_cm":null,"predictions":2,"model_latency_ms":[0.05,0.04],"track_err_mm":[1.6,1.3],"track_err_deg":[0.2,0.2],"wall_time_s":4.6,"stage_wall_ms":{{"physics":850.0}}}}"#
        );
        serde_json::from_str(&line).unwrap()
    }

    /// A failed episode of `label` with `message`.
    fn failed(task: &str, label: FailureLabel, message: &str) -> EpisodeRecord {
        let mut r = record(task, 1);
        (r.success, r.failure, r.message, r.measure_unit, r.measure) = (false, Some(label), Some(message.into()), "deg".into(), Some(43.6));
        r
    }

    fn one(a: EpisodeRecord, b: EpisodeRecord) -> EpisodeMatch {
        compare_episodes(&[a], &[b], &Tolerance::default()).remove(0)
    }

    fn classes(v: &Verdict) -> Vec<(&str, FieldClass)> {
        match v {
            Verdict::Equivalent(d) | Verdict::Different(d) => d.iter().map(|d| (d.field.as_str(), d.class)).collect(),
            _ => Vec::new(),
        }
    }

    #[test]
    fn an_identical_pair_is_identical() {
        let a = vec![record("mug-pickup", 0), record("mug-pickup", 1)];
        let m = compare_episodes(&a, &a.clone(), &Tolerance::default());
        assert_eq!(m.len(), 2);
        assert!(m.iter().all(|m| m.verdict == Verdict::Identical), "{m:?}");
        assert_eq!(match_line(&m[1]), "mug-pickup #1: identical");
        assert_eq!((overall(&m), overall(&m).exit_code()), (Reproduced::Identical, 0));
        assert_eq!(counts_text(&m), "2/2 episodes identical, 0 equal within tolerance or in wording only, 0 different");
    }

    #[test]
    fn vendor_rounding_in_the_fifth_decimal_is_within_tolerance_and_exits_3() {
        let a = record("toycar-pickup", 0);
        let mut b = a.clone();
        b.measure = Some(0.18 + 3e-6); // 3 µm
        b.grasp_phase_delta = 1.2e-6;
        b.track_err_mm[1] = 1.30004;
        b.track_err_deg[0] = 0.20001;
        b.sim_time_s = 2.502; // one physics step
        let m = one(a, b);
        let want = [
            ("grasp_phase_delta", FieldClass::WithinTolerance),
            ("measure", FieldClass::WithinTolerance),
            ("sim_time_s", FieldClass::WithinTolerance),
            ("track_err_deg", FieldClass::WithinTolerance),
            ("track_err_mm", FieldClass::WithinTolerance),
        ];
        assert_eq!(classes(&m.verdict), want);
        assert_eq!(m.verdict.class(), Reproduced::Equivalent);
        assert!(
            match_line(&m).starts_with("toycar-pickup #0: within tolerance: grasp_phase_delta 1e-6 → 1.2e-6; measure"),
            "{}",
            match_line(&m)
        );
        assert_eq!(overall(&[m]).exit_code(), 3);
    }

    #[test]
    fn a_measure_beyond_tolerance_is_a_real_difference() {
        let a = record("safe-open", 3);
        let mut b = a.clone();
        b.measure = Some(0.1803); // 0.3 mm
        b.track_err_mm[1] = 1.30004; // within
        let m = one(a, b);
        assert_eq!(classes(&m.verdict), [("measure", FieldClass::BeyondTolerance), ("track_err_mm", FieldClass::WithinTolerance)]);
        assert_eq!(
            match_line(&m),
            "safe-open #3: DIFFERENT: measure 0.18 → 0.1803 (beyond tolerance); also within tolerance: track_err_mm [1.6,1.3] → [1.6,1.30004]"
        );
        assert_eq!(overall(&[m]).exit_code(), 1);
        // In degrees the floor is 0.01°: 0.02° is beyond it, 0.005° within.
        let a = failed("fridge-open-pull", FailureLabel::Timeout, "12 policy steps without success");
        let (mut b, mut c) = (a.clone(), a.clone());
        b.measure = Some(43.62);
        c.measure = Some(43.605);
        assert_eq!(classes(&one(a.clone(), b).verdict), [("measure", FieldClass::BeyondTolerance)]);
        assert_eq!(classes(&one(a, c).verdict), [("measure", FieldClass::WithinTolerance)]);
    }

    #[test]
    fn a_reworded_message_under_the_same_label_is_message_only() {
        let a = failed("fridge-open-pull", FailureLabel::NoQueryPoints, "3 steps in a row without query points");
        let mut b = a.clone();
        b.message = Some("no query point 3 policy steps in a row: the hand is away from the object".into());
        let m = one(a, b);
        assert_eq!(classes(&m.verdict), [("message", FieldClass::MessageOnly)]);
        assert!(
            match_line(&m).starts_with("fridge-open-pull #1: message only: \"3 steps in a row without query points\" → \"no query"),
            "{}",
            match_line(&m)
        );
        assert_eq!(overall(&[m]).exit_code(), 3);
    }

    #[test]
    fn a_flipped_outcome_or_a_changed_label_is_real_and_so_is_its_message() {
        let a = failed("fridge-open-pull", FailureLabel::NoQueryPoints, "3 steps in a row without query points");
        let mut success = record("fridge-open-pull", 1);
        success.measure_unit = "deg".into();
        success.measure = Some(43.6);
        let m = one(a.clone(), success);
        assert_eq!(classes(&m.verdict), [("failure", FieldClass::Real), ("message", FieldClass::Real), ("success", FieldClass::Real)]);
        assert!(
            match_line(&m).starts_with("fridge-open-pull #1: DIFFERENT: failure \"no_query_points\" → null; message"),
            "{}",
            match_line(&m)
        );
        let mut relabelled = a.clone();
        relabelled.failure = Some(FailureLabel::Timeout);
        let m = one(a, relabelled);
        assert_eq!(classes(&m.verdict), [("failure", FieldClass::Real)]);
        assert_eq!(overall(&[m]), Reproduced::Different);
    }

    #[test]
    fn counts_and_absent_values_are_real_and_timings_are_ignored() {
        let a = record("drawer-close", 0);
        let mut b = a.clone();
        b.steps = 3;
        b.predictions = 3;
        b.ade_cm = None;
        b.track_err_mm.push(0.1);
        let m = one(a.clone(), b);
        let want = [
            ("ade_cm", FieldClass::Real),
            ("predictions", FieldClass::Real),
            ("steps", FieldClass::Real),
            ("track_err_mm", FieldClass::Real),
        ];
        assert_eq!(classes(&m.verdict), want);
        let mut t = a.clone();
        t.wall_time_s = 9.9;
        t.model_latency_ms = vec![1.0, 2.0, 3.0];
        t.stage_wall_ms.insert("render".into(), 12.0);
        assert_eq!(differing_fields(&a, &t, &Tolerance::default()), vec![]);
        assert!(["wall_time_s", "stage_wall_ms", "model_latency_ms"].iter().all(|f| is_timing(f)));
        assert!(!is_timing("sim_time_s") && !is_timing("track_err_mm"));
    }

    #[test]
    fn tolerance_zero_accepts_only_bits_and_the_tolerance_is_stated() {
        let a = record("toycar-pickup", 0);
        let mut b = a.clone();
        b.measure = Some(0.18 + 3e-9);
        let exact = Tolerance { rel: 0.0 };
        assert_eq!(
            classes(&compare_episodes(std::slice::from_ref(&a), std::slice::from_ref(&b), &exact)[0].verdict),
            [("measure", FieldClass::BeyondTolerance)]
        );
        assert_eq!(classes(&one(a, b).verdict), [("measure", FieldClass::WithinTolerance)]);
        assert_eq!(
            Tolerance::default().describe(),
            "tolerance 1e-4 relative, plus 0.1 mm, 0.01° and 2 ms absolute (lengths, angles, sim time)"
        );
        assert_eq!(exact.describe(), "tolerance 0: floats must be bit-identical");
        // Symmetric, and the relative part grows with the value: 100.005° against 100°.
        let t = Tolerance::default();
        assert!(t.allows(Quantity::Angle, "deg", 100.0, 100.015) && t.allows(Quantity::Angle, "deg", 100.015, 100.0));
        assert!(!t.allows(Quantity::Angle, "deg", 100.0, 100.03));
    }

    #[test]
    fn an_episode_on_one_side_only_is_a_difference() {
        let m = compare_episodes(&[record("a", 0)], &[record("b", 0)], &Tolerance::default());
        assert_eq!(m.iter().map(|m| m.verdict.clone()).collect::<Vec<_>>(), [Verdict::NotRerun, Verdict::NotCommitted]);
        assert_eq!(overall(&m).exit_code(), 1);
    }
}
