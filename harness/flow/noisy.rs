//! The flow error model (`noisy:`): wraps any predictor and perturbs its flow with seeded,
//! composable errors, so ablations can map prediction error onto task success.
//!
//! The perturbations apply in this order, each to every sample, each skipped at its neutral value
//! (so `noisy:` with every parameter neutral returns the wrapped model's flow bit for bit):
//! 1. `drop_frac`: that fraction of the query points (rounded) lose their motion;
//! 2. `scale`: every displacement from the start is multiplied by it;
//! 3. `bias_deg`: every displacement is rotated by it about the axis perpendicular to the mean
//!    motion and the world's vertical (about the camera's x axis when the motion is vertical);
//! 4. `leak_deg`: step k is turned by k × it about the world's vertical through the query
//!    centroid, a rotation leaking into what may be a pure translation;
//! 5. `sigma`: Gaussian noise (σ in cm) on each point at each step after the start;
//! 6. `outlier_frac`: that fraction of the points (rounded) follow a random walk of `outlier_cm`
//!    steps instead.

use nalgebra::{Point3, Unit, UnitQuaternion, Vector3};

use super::{Flow, FlowError, FlowInput, FlowPredictor, ModelInfo};
use crate::spec::model::NoiseParams;
use crate::spec::seed::SeedRng;

pub struct NoisyModel {
    params: NoiseParams,
    base: Box<dyn FlowPredictor>,
    /// The world's vertical in the camera's optical frame.
    up_cam: Vector3<f64>,
    label: String,
}

impl NoisyModel {
    pub fn new(params: NoiseParams, base: Box<dyn FlowPredictor>, up_cam: Vector3<f64>, label: String) -> Self {
        Self { params, base, up_cam, label }
    }
}

impl FlowPredictor for NoisyModel {
    /// The wrapped model's, under the noisy model's own name.
    fn info(&self) -> ModelInfo {
        ModelInfo { name: self.label.clone(), ..self.base.info() }
    }

    fn predict(&mut self, input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError> {
        let mut rng = SeedRng::new(input.seed).fork("noisy");
        let samples = self.base.predict(input)?;
        Ok(samples.into_iter().map(|f| perturb(f, &self.params, &self.up_cam, &mut rng)).collect())
    }
}

/// `round(frac × n)` distinct indices of 0..n.
fn pick(n: usize, frac: f64, rng: &mut SeedRng) -> Vec<usize> {
    rng.distinct(n, (frac * n as f64).round() as usize)
}

fn random_unit(rng: &mut SeedRng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(rng.normal(), rng.normal(), rng.normal());
        if let Some(u) = v.try_normalize(1e-9) {
            return u;
        }
    }
}

/// The axis the direction bias turns about: perpendicular to the mean motion and the vertical.
fn bias_axis(flow: &Flow, up: &Vector3<f64>) -> Option<Unit<Vector3<f64>>> {
    let t = flow.horizon();
    let mean: Vector3<f64> = flow.tracks.iter().map(|tr| tr[t] - tr[0]).sum::<Vector3<f64>>() / flow.len().max(1) as f64;
    if mean.norm() < 1e-9 {
        return None;
    }
    Unit::try_new(mean.cross(up), 1e-6 * mean.norm()).or_else(|| Unit::try_new(mean.cross(&Vector3::x()), 1e-9))
}

pub fn perturb(mut flow: Flow, p: &NoiseParams, up: &Vector3<f64>, rng: &mut SeedRng) -> Flow {
    let n = flow.len();
    if p.drop_frac > 0.0 {
        for i in pick(n, p.drop_frac, rng) {
            let start = flow.tracks[i][0];
            flow.tracks[i].iter_mut().for_each(|x| *x = start);
        }
    }
    if p.scale != 1.0 {
        for tr in &mut flow.tracks {
            let s = tr[0];
            tr.iter_mut().skip(1).for_each(|x| *x = s + (*x - s) * p.scale);
        }
    }
    if p.bias_deg != 0.0 {
        if let Some(axis) = bias_axis(&flow, up) {
            let r = UnitQuaternion::from_axis_angle(&axis, p.bias_deg.to_radians());
            for tr in &mut flow.tracks {
                let s = tr[0];
                tr.iter_mut().skip(1).for_each(|x| *x = s + r * (*x - s));
            }
        }
    }
    if p.leak_deg != 0.0 && n > 0 {
        let c = Point3::from(flow.tracks.iter().map(|tr| tr[0].coords).sum::<Vector3<f64>>() / n as f64);
        let axis = Unit::new_normalize(*up);
        for tr in &mut flow.tracks {
            for (k, x) in tr.iter_mut().enumerate().skip(1) {
                *x = c + UnitQuaternion::from_axis_angle(&axis, (k as f64 * p.leak_deg).to_radians()) * (*x - c);
            }
        }
    }
    if p.sigma > 0.0 {
        let s = p.sigma / 100.0;
        for tr in &mut flow.tracks {
            for x in tr.iter_mut().skip(1) {
                *x += Vector3::new(rng.normal(), rng.normal(), rng.normal()) * s;
            }
        }
    }
    if p.outlier_frac > 0.0 {
        for i in pick(n, p.outlier_frac, rng) {
            let tr = &mut flow.tracks[i];
            for k in 1..tr.len() {
                tr[k] = tr[k - 1] + random_unit(rng) * (p.outlier_cm / 100.0);
            }
        }
    }
    flow
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flow::accuracy::{ade_fde_cm, Accuracy};

    /// Twenty points moving 3 cm per step along the camera's x axis.
    fn pull() -> Flow {
        let tracks = (0..20)
            .map(|i| {
                let s = Point3::new(0.01 * i as f64, 0.0, 1.0);
                (0..=3).map(|k| s + Vector3::x() * 0.03 * k as f64).collect()
            })
            .collect();
        Flow { tracks }
    }

    fn up() -> Vector3<f64> {
        -Vector3::y()
    }

    fn with(f: impl FnOnce(&mut NoiseParams)) -> NoiseParams {
        let mut p = NoiseParams::default();
        f(&mut p);
        p
    }

    #[test]
    fn neutral_parameters_change_nothing() {
        let f = pull();
        assert_eq!(perturb(f.clone(), &NoiseParams::default(), &up(), &mut SeedRng::new(1)), f);
    }

    #[test]
    fn each_perturbation_does_what_it_says() {
        let f = pull();
        let s = perturb(f.clone(), &with(|p| p.scale = 2.0), &up(), &mut SeedRng::new(1));
        assert!((s.tracks[3][3].x - f.tracks[3][0].x - 0.18).abs() < 1e-12);
        let b = perturb(f.clone(), &with(|p| p.bias_deg = 90.0), &up(), &mut SeedRng::new(1));
        // A 90° bias about (x × up) turns a pull along x into a motion along the vertical.
        let d = b.tracks[0][3] - b.tracks[0][0];
        assert!(d.x.abs() < 1e-9 && (d.norm() - 0.09).abs() < 1e-9 && d.dot(&up()).abs() > 0.089);
        let l = perturb(f.clone(), &with(|p| p.leak_deg = 10.0), &up(), &mut SeedRng::new(1));
        // A turn about the vertical keeps heights (y) and bends the tracks (z changes).
        assert!(l.tracks.iter().all(|t| t.iter().all(|x| x.y.abs() < 1e-12)));
        assert!(l.tracks[0][3].z != f.tracks[0][3].z);
        let d = perturb(f.clone(), &with(|p| p.drop_frac = 0.25), &up(), &mut SeedRng::new(1));
        assert_eq!(d.tracks.iter().filter(|t| t[3] == t[0]).count(), 5);
        let o = perturb(f.clone(), &with(|p| p.outlier_frac = 0.5), &up(), &mut SeedRng::new(1));
        assert_eq!(o.tracks.iter().zip(&f.tracks).filter(|(a, b)| a != b).count(), 10);
        assert!(o.tracks.iter().zip(&f.tracks).all(|(a, b)| a[0] == b[0]));
    }

    #[test]
    fn error_grows_with_sigma_and_is_seeded() {
        let f = pull();
        let err = |sigma: f64| -> Accuracy {
            let g = perturb(f.clone(), &with(|p| p.sigma = sigma), &up(), &mut SeedRng::new(7));
            ade_fde_cm(&g, &f)
        };
        let (a1, a4) = (err(1.0), err(4.0));
        assert!(a1.ade_cm > 0.5 && a1.ade_cm < 3.0, "{a1:?}");
        assert!(a4.ade_cm > 3.0 * a1.ade_cm, "{a1:?} {a4:?}");
        assert_eq!(err(2.0), err(2.0));
        // The start is never moved: index 0 stays the query point.
        let g = perturb(f.clone(), &with(|p| p.sigma = 8.0), &up(), &mut SeedRng::new(7));
        assert!(g.tracks.iter().zip(&f.tracks).all(|(a, b)| a[0] == b[0]));
    }
}
