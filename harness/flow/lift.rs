//! Lifting a 2D-track model's answer to 3D flow (docs/models.md, "2D-track models").
//!
//! A model may answer with the pixels of its query points, (N_q, T+1, 2), instead of their 3D
//! positions. Only the current depth image exists, and a moving part's future pixel shows, in it,
//! whatever is there now (the drawer front's future pixel holds the depth of the table behind it,
//! an opening door's that of the room), so the rule reads no depth at a future pixel:
//!
//! 1. Step 0 is the query point itself: the depth image at the query's pixel, which is where the
//!    query point came from. The model's pixel at step 0 must be the query's own
//!    (within [`START_TOL_PX`]).
//! 2. At each step k ≥ 1 the rigid motion T_k that best explains the known tracks is fitted
//!    (perspective-n-point: T_k minimises the squared pixel distance between the projection of
//!    T_k · q_i and the model's pixel, Levenberg–Marquardt from T_{k−1}). The planner aligns the
//!    flow by rigid transforms anyway, so the rigidity assumed here is the one it applies.
//!    The fit is trimmed: the tracks it leaves more than max(2 px, 3 × the median) away are
//!    left out and it is fitted again, so the part's motion is not dragged by tracks that move
//!    otherwise (the still frame around an opening door).
//! 3. Each known track's 3D point at step k lies on its own pixel's ray: at the depth (z) of
//!    T_k · q_i when the fit explains the track, at the track's previous depth when it does not.
//!    The lifted flow projects exactly onto the model's pixels; the fit supplies only the depth
//!    the image cannot.
//!
//! A NaN pixel means "unknown" (occluded, say): that point is left out of the step's fit and
//! follows the fitted motion, T_k · q_i. A pixel outside the image is still a ray and is lifted
//! like any other. A step with fewer than [`MIN_KNOWN`] known tracks, a non-finite value, a point
//! put at or behind the camera, or a step-0 pixel that is not the query's, is an error
//! (`model_error` for the episode).

use nalgebra::{Isometry3, Matrix2x3, Matrix6, Point2, Point3, Vector3, Vector6};

use super::Flow;
use crate::observe::Intrinsics;

/// How far a track's step-0 pixel may lie from its query point's projection.
pub const START_TOL_PX: f64 = 1.0;
/// The fewest known tracks a step's rigid fit takes (three points fix a rigid motion).
pub const MIN_KNOWN: usize = 3;
/// Points nearer the camera than this are refused: a ray's depth must be positive.
const MIN_DEPTH_M: f64 = 1e-3;
const MAX_ITERATIONS: usize = 100;
/// A track within this many pixels of the fitted motion's projection follows that motion.
pub const INLIER_PX: f64 = 2.0;
const TRIM_ROUNDS: usize = 5;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LiftError {
    #[error("{tracks} tracks for {query} query points")]
    Count { tracks: usize, query: usize },
    #[error("track {track} has {len} pixels, expected T+1 = {expected}")]
    Length { track: usize, len: usize, expected: usize },
    #[error("track {track} does not start at its query point's pixel ({px:.2} px away; the query pixels are in the request)")]
    Start { track: usize, px: f64 },
    #[error("track {track} step {step} is infinite (NaN means unknown; Inf is refused)")]
    Infinite { track: usize, step: usize },
    #[error("step {step}: {known} of {total} tracks are known (not NaN); lifting needs {MIN_KNOWN}")]
    TooFewKnown { step: usize, known: usize, total: usize },
    #[error("step {step}: the fitted motion puts track {track} at or behind the camera")]
    BehindCamera { step: usize, track: usize },
}

/// Lifts one sample of 2D tracks, `pixels[i][k]` the pixel of query point `i` at step `k`
/// (NaN: unknown), by the rule in this module's header.
pub fn lift_tracks(pixels: &[Vec<[f64; 2]>], query: &[Point3<f64>], k: &Intrinsics) -> Result<Flow, LiftError> {
    if pixels.len() != query.len() {
        return Err(LiftError::Count { tracks: pixels.len(), query: query.len() });
    }
    let steps = pixels.first().map_or(1, Vec::len);
    for (i, (track, q)) in pixels.iter().zip(query).enumerate() {
        if track.len() != steps || steps == 0 {
            return Err(LiftError::Length { track: i, len: track.len(), expected: steps.max(1) });
        }
        if let Some(step) = track.iter().position(|p| p.iter().any(|x| x.is_infinite())) {
            return Err(LiftError::Infinite { track: i, step });
        }
        let px = (Point2::from(track[0]) - k.pixel(q)).norm();
        if px.is_nan() || px > START_TOL_PX {
            return Err(LiftError::Start { track: i, px });
        }
    }
    let mut tracks: Vec<Vec<Point3<f64>>> = query.iter().map(|q| vec![*q]).collect();
    let mut motion = Isometry3::identity();
    for step in 1..steps {
        let known: Vec<usize> = (0..query.len()).filter(|&i| pixels[i][step].iter().all(|x| x.is_finite())).collect();
        if known.len() < MIN_KNOWN {
            return Err(LiftError::TooFewKnown { step, known: known.len(), total: query.len() });
        }
        let pairs: Vec<(Point3<f64>, Point2<f64>)> = known.iter().map(|&i| (query[i], Point2::from(pixels[i][step]))).collect();
        let (fitted, follows) = fit_robust(&pairs, k, motion);
        motion = fitted;
        let mut follows_fit = vec![true; query.len()];
        for (&i, &f) in known.iter().zip(&follows) {
            follows_fit[i] = f;
        }
        for (i, (track, q)) in pixels.iter().zip(query).enumerate() {
            let moved = motion * q;
            let px = Point2::from(track[step]);
            let known = px.coords.iter().all(|x| x.is_finite());
            // A known track the motion explains takes its depth; one it does not (another part,
            // the still surroundings) keeps its previous depth; an unknown one follows the motion.
            let point = match (known, follows_fit[i]) {
                (true, true) => k.on_ray(&px, moved.z),
                (true, false) => k.on_ray(&px, tracks[i][step - 1].z),
                (false, _) => moved,
            };
            if point.z < MIN_DEPTH_M {
                return Err(LiftError::BehindCamera { step, track: i });
            }
            tracks[i].push(point);
        }
    }
    Ok(Flow { tracks })
}

/// The rigid motion of the tracks that share one, and which tracks it explains: fitted to all,
/// then refitted to those within max([`INLIER_PX`], 3 × the median residual of the last fit's
/// set), until the set settles ([`TRIM_ROUNDS`] at most). A track that moves unlike the rest
/// cannot drag the fit: the depth of a small patch is weakly seen in pixels, and one rigid fit to
/// a door and the still frame around it would slide along the rays to split the difference.
fn fit_robust(pairs: &[(Point3<f64>, Point2<f64>)], k: &Intrinsics, start: Isometry3<f64>) -> (Isometry3<f64>, Vec<bool>) {
    let mut inside = vec![true; pairs.len()];
    let mut motion = fit_motion(pairs, k, start);
    for _ in 0..TRIM_ROUNDS {
        let residual: Vec<f64> = pairs.iter().map(|(q, px)| (k.pixel(&(motion * q)) - px).norm()).collect();
        let mut kept: Vec<f64> = residual.iter().zip(&inside).filter(|(_, &i)| i).map(|(r, _)| *r).collect();
        kept.sort_by(f64::total_cmp);
        let tau = INLIER_PX.max(3.0 * kept[kept.len() / 2]);
        let next: Vec<bool> = residual.iter().map(|&r| r <= tau).collect();
        if next == inside || next.iter().filter(|&&i| i).count() < MIN_KNOWN {
            break;
        }
        inside = next;
        let subset: Vec<(Point3<f64>, Point2<f64>)> = pairs.iter().zip(&inside).filter(|(_, &i)| i).map(|(p, _)| *p).collect();
        motion = fit_motion(&subset, k, start);
    }
    (motion, inside)
}

/// Sum of squared pixel residuals of `motion` over the correspondences (∞ if a point is behind the
/// camera, so the fit never steps there).
fn cost(known: &[(Point3<f64>, Point2<f64>)], k: &Intrinsics, motion: &Isometry3<f64>) -> f64 {
    known
        .iter()
        .map(|(q, px)| {
            let p = motion * q;
            if p.z < MIN_DEPTH_M {
                f64::INFINITY
            } else {
                (k.pixel(&p) - px).norm_squared()
            }
        })
        .sum()
}

/// The rigid motion T minimising Σ |π(T q) − px|², by Levenberg–Marquardt on a left
/// perturbation T ← exp(ξ) T, ξ = (translation, rotation vector), from `start`.
fn fit_motion(known: &[(Point3<f64>, Point2<f64>)], k: &Intrinsics, start: Isometry3<f64>) -> Isometry3<f64> {
    let (mut motion, mut current) = (start, cost(known, k, &start));
    let mut lambda = 1e-3;
    for _ in 0..MAX_ITERATIONS {
        let (mut h, mut g) = (Matrix6::<f64>::zeros(), Vector6::<f64>::zeros());
        for (q, px) in known {
            let p = motion * q;
            let r = k.pixel(&p) - px;
            // d(pixel)/d(point), then d(point)/dξ = [I | −[p]×].
            let dpi = Matrix2x3::new(k.fx / p.z, 0.0, -k.fx * p.x / (p.z * p.z), 0.0, k.fy / p.z, -k.fy * p.y / (p.z * p.z));
            let mut dp = nalgebra::Matrix3x6::<f64>::zeros();
            dp.fixed_view_mut::<3, 3>(0, 0).copy_from(&nalgebra::Matrix3::identity());
            dp.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-p.coords.cross_matrix()));
            let j = dpi * dp;
            h += j.transpose() * j;
            g += j.transpose() * r;
        }
        let mut improved = false;
        while lambda < 1e12 {
            let damped = h + Matrix6::from_diagonal(&(h.diagonal() * lambda).add_scalar(1e-12));
            let Some(step) = damped.cholesky().map(|c| c.solve(&-g)) else {
                lambda *= 10.0;
                continue;
            };
            let next = Isometry3::new(Vector3::new(step[0], step[1], step[2]), Vector3::new(step[3], step[4], step[5])) * motion;
            let c = cost(known, k, &next);
            if c < current {
                let done = current - c <= 1e-15 * current.max(1e-30) || step.norm() < 1e-14;
                (motion, current, lambda) = (next, c, (lambda / 10.0).max(1e-9));
                improved = !done;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    motion
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn k() -> Intrinsics {
        Intrinsics::from_fovy(640, 480, 45.0)
    }

    /// A 6 cm patch of points about 0.9 m in front of the camera.
    fn patch() -> Vec<Point3<f64>> {
        (0..40)
            .map(|i| {
                Point3::new(0.05 + 0.03 * ((i as f64) * 0.7).sin(), -0.02 + 0.03 * ((i as f64) * 1.3).cos(), 0.9 + 0.01 * (i % 5) as f64)
            })
            .collect()
    }

    /// Each step turns the patch about an axis through its centre and moves it (towards the
    /// camera too, which shows in pixels only as a change of scale).
    fn motion_per_step() -> Isometry3<f64> {
        let c = Vector3::new(0.05, -0.02, 0.92);
        let turn = UnitQuaternion::from_scaled_axis(Vector3::new(0.02, 0.08, -0.03));
        Translation3::from(c + Vector3::new(0.01, -0.005, -0.03)) * turn * Translation3::from(-c)
    }

    fn rigid_flow(query: &[Point3<f64>], steps: usize) -> Flow {
        let m = motion_per_step();
        Flow {
            tracks: query
                .iter()
                .map(|q| {
                    (0..=steps)
                        .scan(*q, |p, k| {
                            Some(if k == 0 {
                                *p
                            } else {
                                *p = m * *p;
                                *p
                            })
                        })
                        .collect()
                })
                .collect(),
        }
    }

    fn pixels_of(flow: &Flow) -> Vec<Vec<[f64; 2]>> {
        flow.tracks.iter().map(|t| t.iter().map(|p| k().pixel(p)).map(|px| [px.x, px.y]).collect()).collect()
    }

    fn max_error(a: &Flow, b: &Flow) -> f64 {
        a.tracks.iter().flatten().zip(b.tracks.iter().flatten()).map(|(p, q)| (p - q).norm()).fold(0.0, f64::max)
    }

    #[test]
    fn the_projection_of_a_rigid_flow_lifts_back_to_it() {
        let q = patch();
        let truth = rigid_flow(&q, 3);
        let lifted = lift_tracks(&pixels_of(&truth), &q, &k()).unwrap();
        assert!(max_error(&lifted, &truth) < 1e-7, "{} m", max_error(&lifted, &truth));
    }

    #[test]
    fn unknown_pixels_follow_the_fitted_motion_and_known_ones_keep_their_pixels() {
        let q = patch();
        let truth = rigid_flow(&q, 3);
        let mut px = pixels_of(&truth);
        px[3][2] = [f64::NAN, f64::NAN];
        // A non-rigid track: point 5 slides 4 px right at step 3; its lift stays on its pixel.
        px[5][3][0] += 4.0;
        let lifted = lift_tracks(&px, &q, &k()).unwrap();
        assert!((lifted.tracks[3][2] - truth.tracks[3][2]).norm() < 1e-4);
        let back = k().pixel(&lifted.tracks[5][3]);
        assert!((back - Point2::from(px[5][3])).norm() < 1e-9);
        // A track leaving the image is still a ray.
        px[7][3] = [-30.0, 100.0];
        let lifted = lift_tracks(&px, &q, &k()).unwrap();
        assert!((k().pixel(&lifted.tracks[7][3]) - Point2::new(-30.0, 100.0)).norm() < 1e-9);
    }

    #[test]
    fn a_moving_part_beside_still_points_lifts_both_exactly() {
        // A quarter of the points stay (the frame round a door); the fit follows the rest.
        let q = patch();
        let mut truth = rigid_flow(&q, 3);
        for t in truth.tracks.iter_mut().step_by(4) {
            let start = t[0];
            t.iter_mut().for_each(|p| *p = start);
        }
        let lifted = lift_tracks(&pixels_of(&truth), &q, &k()).unwrap();
        assert!(max_error(&lifted, &truth) < 1e-6, "{} m", max_error(&lifted, &truth));
    }

    #[test]
    fn a_still_answer_lifts_to_no_motion() {
        let q = patch();
        let px: Vec<Vec<[f64; 2]>> = q.iter().map(|p| vec![[k().pixel(p).x, k().pixel(p).y]; 4]).collect();
        let lifted = lift_tracks(&px, &q, &k()).unwrap();
        let still = Flow { tracks: q.iter().map(|p| vec![*p; 4]).collect() };
        assert!(max_error(&lifted, &still) < 1e-9);
    }

    #[test]
    fn bad_answers_are_refused_with_reasons() {
        let q = patch();
        let good = pixels_of(&rigid_flow(&q, 3));
        assert_eq!(lift_tracks(&good[..5], &q, &k()).unwrap_err(), LiftError::Count { tracks: 5, query: 40 });
        let mut short = good.clone();
        short[2].pop();
        assert!(matches!(lift_tracks(&short, &q, &k()), Err(LiftError::Length { track: 2, .. })));
        let mut off = good.clone();
        off[1][0][0] += 2.0;
        assert!(matches!(lift_tracks(&off, &q, &k()), Err(LiftError::Start { track: 1, .. })));
        let mut nan0 = good.clone();
        nan0[1][0] = [f64::NAN, 0.0];
        assert!(matches!(lift_tracks(&nan0, &q, &k()), Err(LiftError::Start { track: 1, .. })));
        let mut inf = good.clone();
        inf[4][2][1] = f64::INFINITY;
        assert_eq!(lift_tracks(&inf, &q, &k()).unwrap_err(), LiftError::Infinite { track: 4, step: 2 });
        let mut unknown = good.clone();
        for t in unknown.iter_mut().skip(2) {
            t[1] = [f64::NAN; 2];
        }
        let e = lift_tracks(&unknown, &q, &k()).unwrap_err();
        assert_eq!(e, LiftError::TooFewKnown { step: 1, known: 2, total: 40 });
        assert!(e.to_string().contains("lifting needs 3"), "{e}");
    }
}
