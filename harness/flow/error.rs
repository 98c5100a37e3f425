//! How a flow model fails, in three kinds that decide what becomes of the run: it cannot load
//! (the run stops before any episode, with one line), it does not answer, or its answer is not a
//! valid flow (either is the episode's `model_error`). Each failure carries what its message
//! names: which plugin, class or server, which field or track, the shape expected and got, the
//! step that was not finite, how long a model was waited for, how its process ended.

use std::process::ExitStatus;

use super::info::UnknownInput;
use super::interpreter::Interpreter;
use super::lift::LiftError;
use super::wire::{ArrayError, DTYPE_WORDS, PROTOCOL, VERSION};
use crate::child::describe_exit;
use crate::sim::SimError;

#[derive(Debug, thiserror::Error)]
pub enum FlowError {
    #[error("the model failed: {0}")]
    Model(#[from] ModelFailure),
    #[error("invalid prediction: {0}")]
    Invalid(#[from] InvalidFlow),
    #[error(transparent)]
    Load(#[from] LoadError),
}

impl FlowError {
    /// A model's failure in its own words (a model written in Rust, a test's stand-in).
    pub fn model(why: impl Into<String>) -> Self {
        FlowError::Model(ModelFailure::Other(why.into()))
    }
}

impl From<UnknownInput> for FlowError {
    fn from(e: UnknownInput) -> Self {
        FlowError::Load(LoadError::Wants(e))
    }
}

/// Why a model could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error(transparent)]
    Wants(#[from] UnknownInput),
    /// The embedded interpreter an in-process plugin runs in did not start.
    #[error(transparent)]
    Interpreter(#[from] SimError),
    #[error("importing policies/flowbench_plugin.py: {error}")]
    Glue { error: String },
    #[error("keyword arguments for {class}: {error}")]
    Kwargs { class: String, error: String },
    /// An in-process plugin's import or constructor raised (`error`: its exception, one line).
    #[error("loading the plugin {class} from {target}: {error}")]
    Plugin { class: String, target: String, error: String },
    /// Reading an in-process plugin's declaration (`needs_rgb`, `wants`) raised.
    #[error("{class}.{attribute}: {error}")]
    Attribute { class: String, attribute: &'static str, error: String },
    #[error(transparent)]
    Sealed(#[from] PluginStartError),
    #[error("cannot reach the model server: {0}")]
    Unreachable(ServerFault),
    #[error("the model server at {url} sent an unreadable info: {error}")]
    UnreadableInfo { url: String, error: String },
    #[error(
        "the model server at {url} speaks {protocol} version {version}; this flowbench speaks {PROTOCOL} version 1 or 2 \
         (docs/models.md, \"The model server\": arrays are {{\"dtype\", \"shape\", \"data\"}}, dtype {DTYPE_WORDS})"
    )]
    Protocol { url: String, protocol: String, version: u32 },
    /// A server's declared `model` or `model_version` that cannot name the model (`why`).
    #[error(
        "the model server at {url} declares {field} {value:?} in its info, {why}; name the model otherwise \
         (flowbench.evaluate(name=…), serve.py --name)"
    )]
    Name { url: String, field: &'static str, value: String, why: &'static str },
    #[error("the model server at {url}: {error}")]
    ServerWants { url: String, error: UnknownInput },
}

/// Why a sealed plugin's process could not be started with its class constructed.
#[derive(Debug, thiserror::Error)]
pub enum PluginStartError {
    #[error("no Python at {} for the plugin's process (flow.sealed_python, --sealed-python)", python.path.display())]
    NoNamedPython { python: Interpreter },
    #[error("no Python at {} for the plugin's process: run `make setup`, set FLOWBENCH_VENV, or name your own with --sealed-python (flow.sealed_python)", python.path.display())]
    NoPython { python: Interpreter },
    #[error("starting {python} for the plugin's process: {error}")]
    Spawn { python: Interpreter, error: std::io::Error },
    #[error("loading {plugin}: its process speaks {protocol} version {version}, not {PROTOCOL} version {VERSION}")]
    Protocol { plugin: String, protocol: String, version: u32 },
    /// The plugin's own error, as its process reported it; `hint`: what to do, or empty.
    #[error("loading {plugin}: {error}{hint}")]
    Refused { plugin: String, error: String, hint: &'static str },
    #[error("loading {plugin}: its process answered with a flow")]
    AnsweredFlow { plugin: String },
    #[error("{plugin} did not load within {timeout_s} s (run.wall_timeout_s)")]
    LoadTimeout { plugin: String, timeout_s: f64 },
    #[error("loading {plugin}: {fate} (its output is above)")]
    Died { plugin: String, fate: Fate },
}

/// How a sealed plugin's process ended once the pipe to it failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Fate {
    #[error("the plugin's process {}", exit_words(.0))]
    Exited(ExitStatus),
    /// It was still running, and was killed; `why`: what failed on the pipe (a limit passed).
    #[error("the plugin's process was killed ({why})")]
    Killed { why: String },
}

fn exit_words(status: &ExitStatus) -> String {
    describe_exit(Some(*status))
}

/// Why a model did not answer.
#[derive(Debug, thiserror::Error)]
pub enum ModelFailure {
    /// The plugin raised: its exception's type, message and where, on one line.
    #[error("{error}")]
    Raised { error: String },
    #[error("the plugin glue returned no float64 array: {error}")]
    NotFloat64 { error: String },
    #[error("reading the model's array: {error}")]
    UnreadableArray { error: String },
    #[error("the oracle needs privileged simulator state")]
    NoPrivileged,
    #[error(
        "privileged state does not match the request ({increments} increments for horizon {horizon}, \
         {on_part} part labels for {query} query points)"
    )]
    PrivilegedMismatch { increments: usize, horizon: usize, on_part: usize, query: usize },
    #[error("restarting the plugin's process: {0}")]
    Restart(PluginStartError),
    #[error(
        "the plugin did not answer within {after_s} s (flow.server_timeout_s); its process was killed; it restarts for the next episode"
    )]
    ChildTimeout { after_s: f64 },
    #[error("{fate}; it restarts for the next episode")]
    ChildDied { fate: Fate },
    #[error("{fault}{}", .retried.as_ref().map_or(String::new(), Retried::to_string))]
    Server { fault: ServerFault, retried: Option<Retried> },
    #[error("the model server at {url} sent an unreadable reply: {error}")]
    UnreadableReply { url: String, error: String },
    /// A model's failure in its own words ([`FlowError::model`]).
    #[error("{0}")]
    Other(String),
}

/// What went wrong with a request to the model server at `url`, in words that say what to do.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ServerFault {
    /// A non-200 status; `message`: the body's `error`, else the body, on one line.
    #[error("the model server at {url} answered {code}: {message}")]
    Answered { url: String, code: u16, message: String },
    #[error("the model server at {url} did not answer within {after_s} s (flow.server_timeout_s)")]
    Timeout { url: String, after_s: f64 },
    #[error("the model server at {url} is down or unreachable ({detail}); start one with `python policies/serve.py …`")]
    Unreachable { url: String, detail: String },
}

/// How long a request to a server that could not be reached was retried (`flow.server_retry_s`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(" (tried {tries} times over {over_s:.1} s, flow.server_retry_s = {retry_s} s)")]
pub struct Retried {
    pub tries: u32,
    pub over_s: f64,
    pub retry_s: f64,
}

/// Why a model's answer is not a valid flow.
#[derive(Debug, thiserror::Error)]
pub enum InvalidFlow {
    #[error("the model returned no flow")]
    NoFlow,
    #[error("the model returned zero samples")]
    NoSamples,
    #[error("the model returned shape {shape:?}, with no tracks or tracks of no positions")]
    EmptyAxis { shape: Vec<usize> },
    #[error("the model returned {values} values for shape {shape:?}")]
    ValueCount { shape: Vec<usize>, values: usize },
    #[error("the model returned shape {shape:?}; expected (N_q, T+1, 3) or (M, N_q, T+1, 3), or pixels (N_q, T+1, 2) or (M, N_q, T+1, 2)")]
    Shape { shape: Vec<usize> },
    #[error(transparent)]
    Array(#[from] ArrayError),
    #[error("the plugin's process answered without its one `flow` array")]
    NoFlowArray,
    #[error("the plugin's process answered a prediction with its info")]
    InfoForPrediction,
    #[error("the model answered with 2D tracks, which need the step's camera, and here there is none")]
    PixelsWithoutCamera,
    #[error("lifting the 2D tracks: {0}")]
    Lift(#[from] LiftError),
    #[error("{tracks} tracks for {query} query points")]
    TrackCount { tracks: usize, query: usize },
    #[error("track {track} has {len} positions, expected T+1 = {expected}")]
    TrackLength { track: usize, len: usize, expected: usize },
    #[error("track {track} step {step} is not finite (NaN/Inf)")]
    NotFinite { track: usize, step: usize },
    #[error("track {track} does not start at its query point ({away_m:.4} m away)")]
    Start { track: usize, away_m: f64 },
    #[error("track {track} moves {moved_m:.2} m in step {step} (more than {limit_m} m)")]
    Jump { track: usize, step: usize, moved_m: f64, limit_m: f64 },
    /// One of several samples is invalid.
    #[error("sample {sample}: {error}")]
    Sample { sample: usize, error: Box<InvalidFlow> },
}

impl InvalidFlow {
    /// `self` as sample `sample`'s failure, when the answer had `samples` of them (one needs no
    /// number).
    pub fn in_sample(self, sample: usize, samples: usize) -> Self {
        match samples {
            1 => self,
            _ => InvalidFlow::Sample { sample, error: Box::new(self) },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The words users read stay those of the plain strings these replaced: the run's one line,
    /// the episode's message.
    #[test]
    fn messages_name_what_failed_as_before() {
        let protocol = FlowError::from(LoadError::Protocol { url: "http://h:1".into(), protocol: "other".into(), version: 9 });
        assert_eq!(
            protocol.to_string(),
            "the model server at http://h:1 speaks other version 9; this flowbench speaks flowbench-flow version 1 or 2 \
             (docs/models.md, \"The model server\": arrays are {\"dtype\", \"shape\", \"data\"}, dtype \"float32\" or \"float64\" \
             (numpy's \"<f4\" or \"<f8\" also))"
        );
        let fault = ServerFault::Unreachable { url: "http://h:1".into(), detail: "refused".into() };
        let retried = Some(Retried { tries: 3, over_s: 1.23, retry_s: 1.0 });
        assert_eq!(
            FlowError::from(ModelFailure::Server { fault, retried }).to_string(),
            "the model failed: the model server at http://h:1 is down or unreachable (refused); start one with \
             `python policies/serve.py …` (tried 3 times over 1.2 s, flow.server_retry_s = 1 s)"
        );
        let nan = InvalidFlow::NotFinite { track: 0, step: 2 }.in_sample(1, 2);
        assert_eq!(FlowError::from(nan).to_string(), "invalid prediction: sample 1: track 0 step 2 is not finite (NaN/Inf)");
        assert_eq!(InvalidFlow::NoFlow.in_sample(0, 1).to_string(), "the model returned no flow");
        let timeout = FlowError::from(ModelFailure::ChildTimeout { after_s: 0.5 });
        assert_eq!(
            timeout.to_string(),
            "the model failed: the plugin did not answer within 0.5 s (flow.server_timeout_s); its process was killed; \
             it restarts for the next episode"
        );
        let killed = ModelFailure::ChildDied { fate: Fate::Killed { why: "it grew past 256 MB resident, flow.sealed_memory_mb".into() } };
        assert!(killed
            .to_string()
            .ends_with("killed (it grew past 256 MB resident, flow.sealed_memory_mb); it restarts for the next episode"));
    }
}
