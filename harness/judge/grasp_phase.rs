//! The grasp phase's limit: the scripted grasp stands in for the paper's manual positioning of
//! the arm, so it must neither do nor undo the task. An episode whose grasp phase moves the task
//! measure by the limit or more ends as `grasp_disturbed`, before any policy step.

use crate::judge::criteria::criterion_measure_unit;
use crate::spec::task::Criterion;

/// The limit on a measure in metres (openings, lifts, pushes, heights, fold gaps). A centimetre
/// is a tenth of the smallest success margin the tasks judge (the 15 cm of pickup and push, the
/// 5 cm of the prismatic and fold criteria), and well above the millimetres a firm grasp settles by.
pub const GRASP_LIMIT_M: f64 = 0.01;
/// The limit on a measure in degrees (revolute openings): 2° is a fortieth of the 80° an open task
/// needs, and below the 5° a close task may end at.
pub const GRASP_LIMIT_DEG: f64 = 2.0;

/// The limit on `criterion`'s measure, in its unit.
pub fn grasp_limit(criterion: &Criterion) -> f64 {
    match criterion_measure_unit(criterion) {
        "deg" => GRASP_LIMIT_DEG,
        // Every other measure is in metres (`criterion_measure_unit`).
        _ => GRASP_LIMIT_M,
    }
}

/// `Some(message)` when the grasp phase moved the measure by `delta` (absolute, in the
/// criterion's unit) to its limit or past it (a NaN delta counts as past); `None` when it stayed
/// below the limit.
pub fn grasp_disturbance(criterion: &Criterion, delta: f64) -> Option<String> {
    let limit = grasp_limit(criterion);
    if delta < limit {
        return None;
    }
    let unit = criterion_measure_unit(criterion);
    Some(format!("the grasp phase moved the task measure by {delta:.4} {unit} (the limit is {limit} {unit})"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_limit_is_one_centimetre_or_two_degrees_and_inclusive() {
        let lid = Criterion::RevoluteClose { max_deg: 5.0 };
        let lift = Criterion::Lifted { min_m: 0.15 };
        assert_eq!(grasp_disturbance(&lid, 1.99), None);
        assert_eq!(grasp_disturbance(&lift, 0.0099), None);
        assert_eq!(grasp_disturbance(&lift, 0.0), None);
        let m = grasp_disturbance(&lid, 2.0).expect("2° is past the limit");
        assert!(m.contains("2.0000 deg") && m.contains("limit is 2 deg"), "{m}");
        let m = grasp_disturbance(&lift, 0.01293).expect("1.3 cm is past the limit");
        assert!(m.contains("0.0129 m") && m.contains("limit is 0.01 m"), "{m}");
        // A degree limit is not a metre limit: 1.5° of a lid is fine, 1.5 cm of a car is not.
        assert_eq!(grasp_disturbance(&lid, 1.5), None);
        assert!(grasp_disturbance(&lift, 1.5).is_some());
        assert!(grasp_disturbance(&lift, f64::NAN).is_some(), "a NaN delta is never within the limit");
        let placed = Criterion::Placed { max_height_m: 0.01, upright_deg: 15.0, settle_speed_mps: 0.01, settle_s: 0.5 };
        assert_eq!(grasp_limit(&placed), GRASP_LIMIT_M);
        assert_eq!(grasp_limit(&Criterion::RevoluteOpen { min_deg: 80.0 }), GRASP_LIMIT_DEG);
    }
}
