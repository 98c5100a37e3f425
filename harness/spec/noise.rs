//! The `noisy` wrapper's parameters: their table (defaults, documentation), the parsed set and
//! its checks. `spec::model` parses the wrapper itself.

use serde::{Deserialize, Serialize};

use super::model::ModelSpecError;

/// One parameter of the `noisy` wrapper, with its default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseParam {
    pub key: &'static str,
    pub default: f64,
    pub about: &'static str,
}

/// The `noisy` wrapper's parameters, in documentation order: the parser's, the defaults', and
/// `flowbench models`' one list.
pub const NOISE_PARAMS: [NoiseParam; 7] = [
    NoiseParam { key: "sigma", default: 0.0, about: "Gaussian noise on every predicted position after the start, σ in cm" },
    NoiseParam {
        key: "bias_deg",
        default: 0.0,
        about: "every displacement rotated by this angle about the horizontal axis across the motion",
    },
    NoiseParam { key: "scale", default: 1.0, about: "displacements multiplied by this factor" },
    NoiseParam { key: "leak_deg", default: 0.0, about: "step k turns by k × this angle about the vertical through the points' centroid" },
    NoiseParam { key: "outlier_frac", default: 0.0, about: "fraction of points whose track is a random walk, in [0, 1]" },
    NoiseParam { key: "outlier_cm", default: 5.0, about: "length of each outlier step, cm" },
    NoiseParam { key: "drop_frac", default: 0.0, about: "fraction of points the model drops (they stay at the start), in [0, 1]" },
];

/// The flow error model's parameters (docs/models.md, the `noisy` wrapper). All zero (and
/// `scale` 1) is the wrapped model unchanged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseParams {
    /// Gaussian noise on every predicted position after the start, per point and step, σ in cm.
    pub sigma: f64,
    /// Direction bias: every displacement rotated by this angle (degrees) about the axis
    /// perpendicular to the mean motion and the world's vertical.
    pub bias_deg: f64,
    /// Scale error: displacements multiplied by this factor.
    pub scale: f64,
    /// Rotation leaking into the motion: step k adds k × this angle (degrees) about the world's
    /// vertical through the query points' centroid (the paper's drawer failure: a pull that turns).
    pub leak_deg: f64,
    /// Fraction of query points whose track is replaced by a random walk (outliers).
    pub outlier_frac: f64,
    /// Length of each outlier step, cm.
    pub outlier_cm: f64,
    /// Fraction of query points the model drops: their tracks stay at the start (no motion).
    pub drop_frac: f64,
}

impl Default for NoiseParams {
    /// [`NOISE_PARAMS`]' defaults.
    fn default() -> Self {
        let mut p = Self { sigma: 0.0, bias_deg: 0.0, scale: 0.0, leak_deg: 0.0, outlier_frac: 0.0, outlier_cm: 0.0, drop_frac: 0.0 };
        for param in NOISE_PARAMS {
            p.set(param.key, param.default).expect("the table's keys are the fields");
        }
        p
    }
}

/// The parameter names of `noisy:`, in documentation order ([`NOISE_PARAMS`]).
pub const NOISE_KEYS: [&str; 7] = {
    let mut keys = [""; 7];
    let mut i = 0;
    while i < keys.len() {
        keys[i] = NOISE_PARAMS[i].key;
        i += 1;
    }
    keys
};

impl NoiseParams {
    pub(super) fn set(&mut self, key: &str, v: f64) -> Result<(), ModelSpecError> {
        let slot = match key {
            "sigma" => &mut self.sigma,
            "bias_deg" => &mut self.bias_deg,
            "scale" => &mut self.scale,
            "leak_deg" => &mut self.leak_deg,
            "outlier_frac" => &mut self.outlier_frac,
            "outlier_cm" => &mut self.outlier_cm,
            "drop_frac" => &mut self.drop_frac,
            _ => return Err(ModelSpecError::UnknownNoiseParameter(key.to_string())),
        };
        *slot = v;
        Ok(())
    }

    pub(super) fn values(&self) -> [f64; 7] {
        [self.sigma, self.bias_deg, self.scale, self.leak_deg, self.outlier_frac, self.outlier_cm, self.drop_frac]
    }

    /// Checks the ranges: σ, outlier_cm ≥ 0, fractions in [0, 1], every value finite.
    pub fn validate(&self) -> Result<(), ModelSpecError> {
        for (key, value) in NOISE_KEYS.into_iter().zip(self.values()) {
            if !value.is_finite() {
                return Err(ModelSpecError::NoiseNotFinite { key, value });
            }
        }
        if self.sigma < 0.0 || self.outlier_cm < 0.0 {
            return Err(ModelSpecError::NoiseNegative);
        }
        for (key, value) in [("outlier_frac", self.outlier_frac), ("drop_frac", self.drop_frac)] {
            if !(0.0..=1.0).contains(&value) {
                return Err(ModelSpecError::NoiseNotFraction { key, value });
            }
        }
        Ok(())
    }

    /// `sigma=2,bias_deg=10`: the parameters that differ from the defaults, in key order.
    pub(crate) fn to_args(&self) -> String {
        let d = NoiseParams::default().values();
        NOISE_KEYS
            .iter()
            .zip(self.values())
            .zip(d)
            .filter(|((_, v), d)| v != d)
            .map(|((k, v), _)| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join(",")
    }
}
