//! The engines' knobs (`sim.*`): the MuJoCo options of a scene with a cloth, its constraint solver
//! and its physics step. The rigid scenes keep robosuite's options whatever this says.

use serde::{Deserialize, Serialize};

use crate::spec::field::{at_least_one, non_negative, positive, FieldError};

#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    #[serde(default)]
    pub cloth: ClothStep,
}

impl SimConfig {
    /// The rules serde cannot check; fields relative to `sim`.
    pub fn validate(&self) -> Result<(), FieldError> {
        self.cloth.validate().map_err(|e| e.within("cloth"))
    }
}

/// MuJoCo's options (`mjOption`) in a scene with a flex: every field is set on the model, so a
/// model loaded from a template or compiled afresh steps the same. The default is the step every
/// committed fold was run with: CG at MuJoCo's own iterations and tolerances, robosuite's cone,
/// impratio and 2 ms (docs/perf.md, "The cloth's physics step", measures the others).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ClothStep {
    pub solver: Solver,
    /// The main solver's iteration cap (`opt.iterations`).
    pub iterations: u32,
    /// The main solver stops when its cost improves by less than this (`opt.tolerance`).
    pub tolerance: f64,
    /// CG's and Newton's line search: its iteration cap and tolerance.
    pub ls_iterations: u32,
    pub ls_tolerance: f64,
    pub cone: Cone,
    /// Friction-to-normal impedance ratio of elliptic cones (robosuite's world sets 20).
    pub impratio: f64,
    /// Iterations of MuJoCo's post-solve noslip pass (0: none, MuJoCo's default).
    pub noslip_iterations: u32,
    /// Whether each step's solve starts from the last step's constraint forces.
    pub warmstart: bool,
    /// The physics step of a scene with a cloth, seconds; the controller runs at every step.
    pub timestep_s: f64,
}

impl Default for ClothStep {
    fn default() -> Self {
        Self {
            solver: Solver::Cg,
            iterations: 100,
            tolerance: 1e-8,
            ls_iterations: 50,
            ls_tolerance: 0.01,
            cone: Cone::Elliptic,
            impratio: 20.0,
            noslip_iterations: 0,
            warmstart: true,
            timestep_s: 0.002,
        }
    }
}

/// The longest physics step a cloth scene may take: 5 × robosuite's, and still 40 steps to a
/// settle of 0.2 s.
pub const MAX_TIMESTEP_S: f64 = 0.01;

impl ClothStep {
    fn validate(&self) -> Result<(), FieldError> {
        at_least_one("iterations", u64::from(self.iterations))?;
        non_negative("tolerance", self.tolerance)?;
        at_least_one("ls_iterations", u64::from(self.ls_iterations))?;
        non_negative("ls_tolerance", self.ls_tolerance)?;
        if !(self.impratio.is_finite() && self.impratio >= 1.0) {
            return Err(FieldError::new("impratio", format!("must be finite and >= 1, got {}", self.impratio)));
        }
        positive("timestep_s", self.timestep_s)?;
        if self.timestep_s > MAX_TIMESTEP_S {
            return Err(FieldError::new("timestep_s", format!("must be at most {MAX_TIMESTEP_S} s, got {}", self.timestep_s)));
        }
        Ok(())
    }
}

/// MuJoCo's constraint solvers (`mjtSolver`).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Solver {
    Pgs,
    Cg,
    Newton,
}

impl Solver {
    /// The `mjtSolver` member's name.
    pub fn mujoco_name(self) -> &'static str {
        match self {
            Solver::Pgs => "mjSOL_PGS",
            Solver::Cg => "mjSOL_CG",
            Solver::Newton => "mjSOL_NEWTON",
        }
    }
}

/// MuJoCo's friction cones (`mjtCone`).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Cone {
    Elliptic,
    Pyramidal,
}

impl Cone {
    /// The `mjtCone` member's name.
    pub fn mujoco_name(self) -> &'static str {
        match self {
            Cone::Elliptic => "mjCONE_ELLIPTIC",
            Cone::Pyramidal => "mjCONE_PYRAMIDAL",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A field's name and a change that spoils it.
    type Spoil = (&'static str, fn(&mut ClothStep));

    fn field_of(c: &ClothStep) -> String {
        SimConfig { cloth: c.clone() }.validate().unwrap_err().field
    }

    #[test]
    fn the_default_is_valid_and_bad_values_are_refused_naming_the_field() {
        let good = ClothStep::default();
        assert!(SimConfig { cloth: good.clone() }.validate().is_ok());
        let cases: [Spoil; 9] = [
            ("cloth.iterations", |c| c.iterations = 0),
            ("cloth.tolerance", |c| c.tolerance = -1e-6),
            ("cloth.tolerance", |c| c.tolerance = f64::NAN),
            ("cloth.ls_iterations", |c| c.ls_iterations = 0),
            ("cloth.ls_tolerance", |c| c.ls_tolerance = f64::INFINITY),
            ("cloth.impratio", |c| c.impratio = 0.5),
            ("cloth.timestep_s", |c| c.timestep_s = 0.0),
            ("cloth.timestep_s", |c| c.timestep_s = -0.004),
            ("cloth.timestep_s", |c| c.timestep_s = 0.02),
        ];
        for (field, spoil) in cases {
            let mut c = good.clone();
            spoil(&mut c);
            assert_eq!(field_of(&c), field, "{c:?}");
        }
        let mut edge = good.clone();
        (edge.tolerance, edge.noslip_iterations, edge.timestep_s) = (0.0, 0, MAX_TIMESTEP_S);
        assert!(SimConfig { cloth: edge }.validate().is_ok(), "a tolerance of 0 runs to the cap; 10 ms is allowed");
    }

    #[test]
    fn solvers_and_cones_read_as_their_config_words() {
        let c: ClothStep = serde_json::from_value(serde_json::json!({
            "solver": "newton", "iterations": 10, "tolerance": 1e-6, "ls_iterations": 5, "ls_tolerance": 0.01,
            "cone": "pyramidal", "impratio": 1.0, "noslip_iterations": 0, "warmstart": false, "timestep_s": 0.004
        }))
        .unwrap();
        assert_eq!((c.solver, c.cone), (Solver::Newton, Cone::Pyramidal));
        assert!(serde_json::from_value::<Solver>(serde_json::json!("CG")).is_err(), "the words are lower case");
        assert_eq!([Solver::Pgs, Solver::Cg, Solver::Newton].map(Solver::mujoco_name), ["mjSOL_PGS", "mjSOL_CG", "mjSOL_NEWTON"]);
    }
}
