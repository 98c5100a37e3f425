//! A hand of its own shape for exported training clips: a palm, a thumb and an index finger, and
//! a forearm, in skin tones, holding the grasp point the way the Panda's fingers would. It is not
//! the Panda, so training data shows a different embodiment from evaluation, as human videos do.
//! A kinematic body: data generation poses it and never steps physics with it.

use nalgebra::{Isometry3, Point3, Vector3};

use super::desc::{along, at, Body, Geom, Shape};

/// The proxy's body name; every part of it is one body, so one segmentation label.
pub const HAND_PROXY_BODY: &str = "hand_proxy";

const SKIN: [f64; 4] = [0.87, 0.67, 0.55, 1.0];

fn geom(shape: Shape, pose: Isometry3<f64>) -> Geom {
    Geom { shape, pose, rgba: SKIN, friction: 0.8, mass_kg: 0.0 }
}

/// The hand, in the TCP frame's convention (z: approach, the palm behind the grasp point; y: the
/// direction the fingers close along), with its pads `opening_m` from the grasp point. Placed at
/// `tcp` in the world.
pub fn hand_proxy(tcp: &Isometry3<f64>, opening_m: f64) -> Body {
    let mut b = Body::new(HAND_PROXY_BODY, *tcp);
    b.kinematic = true;
    let reach = opening_m.max(0.0) + 0.008;
    // Thumb and index finger: capsules from the palm to just past the grasp point.
    for side in [-1.0, 1.0] {
        let root = Point3::new(0.0, side * (reach + 0.004), -0.05);
        let tip = Point3::new(0.0, side * reach, 0.012);
        let mid = Point3::from((root.coords + tip.coords) / 2.0);
        b.geoms.push(geom(Shape::Capsule { radius: 0.008, length: (tip - root).norm() }, along(mid, tip - root)));
    }
    b.geoms.push(geom(Shape::Box { size: Vector3::new(0.08, 0.09, 0.03) }, at(0.0, 0.0, -0.07)));
    b.geoms.push(geom(Shape::Capsule { radius: 0.03, length: 0.18 }, along(Point3::new(0.0, 0.0, -0.18), Vector3::z())));
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fingers_straddle_the_grasp_point_and_the_palm_stays_behind_it() {
        let hand = hand_proxy(&Isometry3::identity(), 0.02);
        let fingers: Vec<_> = hand.geoms.iter().filter(|g| matches!(g.shape, Shape::Capsule { radius, .. } if radius < 0.01)).collect();
        assert_eq!(fingers.len(), 2);
        let ys: Vec<f64> = fingers.iter().map(|g| g.pose.translation.vector.y).collect();
        assert!(ys[0] < -0.02 && ys[1] > 0.02, "{ys:?}");
        let palm = hand.geoms.iter().find(|g| matches!(g.shape, Shape::Box { .. })).unwrap();
        assert!(palm.pose.translation.vector.z < -0.05);
        assert!(hand.kinematic);
    }
}
