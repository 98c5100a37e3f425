//! The export's scene-template pre-pass (`sim::mujoco::prepass`): the scenes of the shards an
//! export is about to make, whose missing templates one short-lived child compiles before the
//! export's workers start, as a run's driver does for its trials.

use std::path::Path;

use super::clip::scene_trial;
use super::export::{scene_request, PlannedShard};
use super::manifest::Manifest;
use super::DatasetError;
use crate::config::Config;
use crate::sim::mujoco::{prepare_templates, TemplatePrepass};
use crate::sim::Backend;
use crate::spec::load::Tasks;

/// The pre-pass over the scenes of `shards[todo]`, for a MuJoCo export; None for another engine
/// or when the workers would use no templates. `show` hears the child's stderr and a warning.
pub fn export_prepass(
    exe: &Path,
    cfg: &Config,
    tasks: &Tasks,
    manifest: &Manifest,
    shards: &[PlannedShard],
    todo: &[usize],
    show: impl Fn(&str) + Send + Clone + 'static,
) -> Result<Option<TemplatePrepass>, DatasetError> {
    if cfg.run.backend != Backend::Mujoco || todo.is_empty() {
        return Ok(None);
    }
    let mut scenes = Vec::new();
    for sc in todo.iter().filter_map(|&i| shards.get(i)).flat_map(|s| &s.scenes) {
        scenes.push(scene_trial(&scene_request(cfg, tasks, &manifest.request, sc)?).desc);
    }
    Ok(prepare_templates(exe, &[], &scenes, show))
}
