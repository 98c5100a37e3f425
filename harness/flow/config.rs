//! The flow model's knobs (`flow.*`): the horizon, how one of M samples is chosen, how long a
//! model may take, and where a Python plugin runs (which process, and which Python).

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::spec::field::{at_least_one, non_negative, positive, FieldError};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FlowConfig {
    pub horizon: usize,
    /// How one flow is chosen when a model returns M samples.
    pub sample_select: SampleSelect,
    /// A model server's reply, or a sealed plugin's, must arrive within this many seconds (else
    /// `model_error`).
    pub server_timeout_s: f64,
    /// How long a model server's request is retried while the server cannot be reached (refused,
    /// reset, closed mid-answer: killed or restarting), before the episode is a `model_error`; 0
    /// retries nothing. Defaulted, and left out of `config.json` at its default
    /// ([`FlowConfig::DEFAULT_KNOBS`]), so runs recorded before the knob keep their hash.
    #[serde(default = "default_server_retry_s")]
    pub server_retry_s: f64,
    /// The most memory (resident set, MB) a sealed plugin's process may use: past it the process
    /// is killed and the prediction is a `model_error`. Defaulted and left out at its default, as
    /// `server_retry_s`.
    #[serde(default = "default_sealed_memory_mb")]
    pub sealed_memory_mb: u64,
    /// Where a Python plugin runs. Defaulted, so a run's config.json from before the knob resumes.
    #[serde(default)]
    pub isolation: Isolation,
    /// The Python a sealed plugin's process runs (`--sealed-python`): the python of the user's
    /// own environment, which needs only numpy; `None`: flowbench's venv. Which interpreter runs
    /// the model is how the run is carried out, not what it evaluates: left out of `config.json`
    /// and its hash ([`FlowConfig::EXECUTION_KEYS`]), so a run resumes, and ranks, with the same
    /// plugin in another environment. The loader makes a relative path absolute.
    #[serde(default)]
    pub sealed_python: Option<PathBuf>,
}

/// `flow.server_retry_s`'s default, seconds.
pub const DEFAULT_SERVER_RETRY_S: f64 = 10.0;
/// `flow.sealed_memory_mb`'s default.
pub const DEFAULT_SEALED_MEMORY_MB: u64 = 8192;

fn default_server_retry_s() -> f64 {
    DEFAULT_SERVER_RETRY_S
}

fn default_sealed_memory_mb() -> u64 {
    DEFAULT_SEALED_MEMORY_MB
}

impl FlowConfig {
    /// The knobs a resolved tree records only when they are not at their default (with it), so
    /// that every config recorded before they existed keeps its hash and still reproduces.
    pub const DEFAULT_KNOBS: [(&'static str, f64); 2] =
        [("server_retry_s", DEFAULT_SERVER_RETRY_S), ("sealed_memory_mb", DEFAULT_SEALED_MEMORY_MB as f64)];

    /// The `flow` keys of how a run is carried out, never recorded (as `config::run::EXECUTION_KEYS`).
    pub const EXECUTION_KEYS: [&'static str; 1] = ["sealed_python"];

    /// The rules serde cannot check; fields relative to `flow`.
    pub fn validate(&self) -> Result<(), FieldError> {
        at_least_one("horizon", self.horizon as u64)?;
        positive("server_timeout_s", self.server_timeout_s)?;
        non_negative("server_retry_s", self.server_retry_s)?;
        at_least_one("sealed_memory_mb", self.sealed_memory_mb)?;
        match &self.sealed_python {
            Some(p) if p.as_os_str().is_empty() => {
                Err(FieldError::new("sealed_python", "must name a Python, or be null for flowbench's venv"))
            }
            // The plugin would run in the worker's interpreter, not the one named: say so rather
            // than let it fail there on a package only the named one has.
            Some(_) if self.isolation == Isolation::InProcess => Err(FieldError::new(
                "sealed_python",
                "names the sealed plugin's Python, but flow.isolation is in_process (the worker's own interpreter); drop one of the two",
            )),
            _ => Ok(()),
        }
    }
}

/// Where a Python plugin (`python:…`) runs: `process`, sealed in a child process of its worker
/// that sees only the model's inputs; or `in_process`, in the worker's own interpreter beside the
/// simulator, for debugging (the run's provenance says so: `model_in_process`).
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Isolation {
    #[default]
    Process,
    InProcess,
}

/// The rule that picks the flow the policy acts on from M samples.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SampleSelect {
    /// The sample with the largest mean path length (the official code's rule).
    Longest,
    /// The point-wise mean of the samples.
    Mean,
}
