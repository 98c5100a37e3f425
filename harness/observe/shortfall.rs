//! Why a step found no query points, from what the observation knows: the TCP is out of the
//! camera's view, the arm hides its neighbourhood (the robot's removed pixels cover it), or the
//! hand is away from the object (no candidate point within the query radius). Only words for
//! the `no_query_points` message: computed when the query is empty, it changes nothing else.

use nalgebra::Point3;

use super::{Cloud, Intrinsics};

/// The share of the TCP's neighbourhood in the image that, removed as robot, counts as hidden.
pub const HIDDEN_SHARE: f64 = 0.5;

#[derive(Debug, Clone, PartialEq)]
pub enum Shortfall {
    /// The TCP projects outside the image (or lies behind the camera).
    OutOfView,
    /// The robot's removed pixels cover `share` of the disc the query radius spans around the
    /// TCP's pixel.
    HiddenByArm { share: f64 },
    /// The nearest candidate point is `nearest_m` from the TCP (`None`: no candidate in view),
    /// beyond the query radius `radius_m`.
    AwayFromObject { nearest_m: Option<f64>, radius_m: f64 },
}

impl std::fmt::Display for Shortfall {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Shortfall::OutOfView => write!(f, "the gripper is out of the camera's view"),
            Shortfall::HiddenByArm { share } => {
                write!(f, "the arm hides what is around the gripper ({:.0}% of the image there is robot, removed)", 100.0 * share)
            }
            Shortfall::AwayFromObject { nearest_m: Some(d), radius_m } => write!(
                f,
                "the hand is away from the object: the nearest candidate point is {:.1} cm from the TCP, beyond the {:.1} cm query radius",
                100.0 * d,
                100.0 * radius_m
            ),
            Shortfall::AwayFromObject { nearest_m: None, .. } => write!(f, "no candidate point is in view at all"),
        }
    }
}

/// Diagnoses an empty query. `tcp` is in the camera's optical frame; `removed` is the image's
/// robot-removal mask (`None` when the robot is not removed); `candidate` is the query's label
/// filter, as `select_query` applies it to `cloud`.
pub fn diagnose(
    tcp: &Point3<f64>,
    k: &Intrinsics,
    removed: Option<&[bool]>,
    cloud: &Cloud,
    candidate: impl Fn(i32) -> bool,
    radius_m: f64,
) -> Shortfall {
    let px = k.pixel(tcp);
    let (u, v) = (px.x, px.y);
    if !(tcp.z > 0.0 && (0.0..k.width as f64).contains(&u) && (0.0..k.height as f64).contains(&v)) {
        return Shortfall::OutOfView;
    }
    if let Some(mask) = removed {
        let share = disc_share(mask, k, (u, v), (k.fx * radius_m / tcp.z).max(1.0));
        if share >= HIDDEN_SHARE {
            return Shortfall::HiddenByArm { share };
        }
    }
    let nearest_m = (0..cloud.len())
        .filter(|&i| candidate(cloud.labels[i]))
        .map(|i| (cloud.points[i] - tcp).norm())
        .filter(|d| d.is_finite())
        .min_by(f64::total_cmp);
    Shortfall::AwayFromObject { nearest_m, radius_m }
}

/// The share of the pixels within `r` pixels of `centre` (inside the image) that `mask` sets.
fn disc_share(mask: &[bool], k: &Intrinsics, centre: (f64, f64), r: f64) -> f64 {
    let (x0, x1) = ((centre.0 - r).floor().max(0.0) as usize, ((centre.0 + r).ceil() as usize).min(k.width));
    let (y0, y1) = ((centre.1 - r).floor().max(0.0) as usize, ((centre.1 + r).ceil() as usize).min(k.height));
    let (mut inside, mut set) = (0usize, 0usize);
    for y in y0..y1 {
        for x in x0..x1 {
            let (dx, dy) = (x as f64 + 0.5 - centre.0, y as f64 + 0.5 - centre.1);
            if dx * dx + dy * dy <= r * r {
                inside += 1;
                set += usize::from(mask[y * k.width + x]);
            }
        }
    }
    if inside == 0 {
        0.0
    } else {
        set as f64 / inside as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn k() -> Intrinsics {
        Intrinsics::from_fovy(64, 48, 60.0)
    }

    fn cloud(points: &[[f64; 3]]) -> Cloud {
        Cloud {
            points: points.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect(),
            colors: vec![[0.5; 3]; points.len()],
            labels: vec![7; points.len()],
        }
    }

    #[test]
    fn a_tcp_outside_the_image_or_behind_the_camera_is_out_of_view() {
        let c = cloud(&[[0.0, 0.0, 1.0]]);
        for tcp in [Point3::new(5.0, 0.0, 1.0), Point3::new(0.0, 0.0, -1.0), Point3::new(0.0, -3.0, 1.0)] {
            assert_eq!(diagnose(&tcp, &k(), None, &c, |_| true, 0.1), Shortfall::OutOfView, "{tcp}");
        }
    }

    #[test]
    fn robot_pixels_over_the_tcp_are_the_arm_hiding_it() {
        let (k, tcp) = (k(), Point3::new(0.0, 0.0, 1.0));
        let all = vec![true; k.width * k.height];
        let hidden = diagnose(&tcp, &k, Some(&all), &Cloud::default(), |_| true, 0.1);
        assert_eq!(hidden, Shortfall::HiddenByArm { share: 1.0 });
        assert!(hidden.to_string().contains("the arm hides"), "{hidden}");
        // The image's left, to just past the centre, is robot: the TCP at the centre is mostly
        // covered, a TCP well to the right is not.
        let left: Vec<bool> = (0..k.width * k.height).map(|i| i % k.width < k.width / 2 + 2).collect();
        assert!(matches!(diagnose(&tcp, &k, Some(&left), &Cloud::default(), |_| true, 0.1), Shortfall::HiddenByArm { .. }));
        let right = Point3::new(0.4, 0.0, 1.0);
        assert!(matches!(diagnose(&right, &k, Some(&left), &Cloud::default(), |_| true, 0.1), Shortfall::AwayFromObject { .. }));
    }

    #[test]
    fn otherwise_the_hand_is_away_from_the_object_by_the_nearest_candidate() {
        let (k, tcp) = (k(), Point3::new(0.0, 0.0, 1.0));
        let c = cloud(&[[0.0, 0.3, 1.0], [0.0, 0.0, 1.25]]);
        let away = diagnose(&tcp, &k, None, &c, |_| true, 0.1);
        assert_eq!(away, Shortfall::AwayFromObject { nearest_m: Some(0.25), radius_m: 0.1 });
        assert!(away.to_string().contains("25.0 cm from the TCP, beyond the 10.0 cm query radius"), "{away}");
        // Only candidates count: none of these is one.
        let none = diagnose(&tcp, &k, None, &c, |l| l != 7, 0.1);
        assert_eq!(none, Shortfall::AwayFromObject { nearest_m: None, radius_m: 0.1 });
    }
}
