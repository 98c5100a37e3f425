//! Building the predictor a config names (`run.model`), nested models included.

use super::noisy::NoisyModel;
use super::python::PythonModel;
use super::sealed::{SealedModel, SealedOptions};
use super::server::ServerModel;
use super::{FlowError, FlowPredictor, NullModel, Oracle};
use crate::flow::config::{FlowConfig, Isolation};
use crate::scene::config::CameraConfig;
use crate::scene::layout::optical_pose;
use crate::sim::python::project_root;
use crate::spec::model::ModelSpec;

/// What building a model takes from the config besides the model string (`Config::model_settings`).
pub struct ModelSettings<'a> {
    pub flow: &'a FlowConfig,
    /// The noisy model's vertical comes from the camera's pose.
    pub camera: &'a CameraConfig,
    /// A sealed plugin's process is given this long per episode.
    pub wall_timeout_s: f64,
}

/// The predictor for `spec`. Python plugins are imported and constructed here (in their own
/// process unless `flow.isolation` is `in_process`), and a model server is contacted for its
/// handshake, so a bad model fails before any episode runs.
pub fn build_model(spec: &ModelSpec, cfg: &ModelSettings<'_>) -> Result<Box<dyn FlowPredictor>, FlowError> {
    Ok(match spec {
        ModelSpec::Oracle => Box::new(Oracle::new()),
        ModelSpec::Reversed => Box::new(Oracle::reversed()),
        ModelSpec::Null => Box::new(NullModel),
        ModelSpec::Noisy { params, base } => {
            // The world's vertical in the camera frame, for the bias and leak axes.
            let up_cam = optical_pose(cfg.camera).inverse_transform_vector(&nalgebra::Vector3::z());
            let inner = build_model(base, cfg)?;
            // Named by what it wraps as that model is named: a model server by its handshake's
            // name, not its URL (`server::declared_name`); any other base as its model string.
            let label = match **base {
                ModelSpec::Oracle => spec.label(),
                _ => format!("noisy:{}[{}]", params.to_args(), inner.info().name),
            };
            Box::new(NoisyModel::new(params.clone(), inner, up_cam, label))
        }
        ModelSpec::Python { .. } | ModelSpec::Baseline { .. } => {
            let (mut target, class, kwargs) = spec.plugin().expect("a python model or the baseline");
            if matches!(spec, ModelSpec::Baseline { .. }) {
                // The harness's own plugin lives in the project, wherever the run starts.
                target = project_root().join(target).to_string_lossy().into_owned();
            }
            match cfg.flow.isolation {
                Isolation::Process => {
                    Box::new(SealedModel::load(&target, &class, &kwargs, spec.label(), SealedOptions::of(cfg.flow, cfg.wall_timeout_s))?)
                }
                Isolation::InProcess => Box::new(PythonModel::load(&target, &class, &kwargs, spec.label())?),
            }
        }
        ModelSpec::Server { url } => Box::new(ServerModel::connect(url, cfg.flow.server_timeout_s, cfg.flow.server_retry_s)?),
    })
}
