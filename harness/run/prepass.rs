//! Which runs have the scene-template pre-pass (`sim::mujoco::prepass`), on which scenes: a
//! MuJoCo run on this machine, over the trials it is about to run. A Ray run has none: its
//! workers may be on other machines, each with its own cache folder, which the driver cannot
//! see, so they compile what they miss as before.

use std::collections::VecDeque;

use super::jobs::RunPlan;
use super::progress::Progress;
use super::protocol::Job;
use super::runner::{Executor, RunOptions};
use crate::episode::EpisodeSpec;
use crate::sim::mujoco::{prepare_templates, TemplatePrepass};
use crate::sim::Backend;

/// The pre-pass over the `pending` jobs' scenes, when the run has one (see the module's account,
/// and `prepare_templates` for the cache settings that turn it off).
pub fn template_prepass(plan: &RunPlan, opts: &RunOptions, pending: &VecDeque<Job>, progress: &Progress) -> Option<TemplatePrepass> {
    let cfg = &plan.cfg;
    if cfg.run.backend != Backend::Mujoco || opts.executor != Executor::Local || !opts.template_prepass || pending.is_empty() {
        return None;
    }
    let scenes: Vec<_> =
        pending.iter().filter_map(|j| EpisodeSpec::of(cfg, &plan.tasks, &j.task, j.trial)).map(|spec| spec.trial_scene().desc).collect();
    let shown = progress.clone();
    prepare_templates(&opts.exe, &opts.worker_env, &scenes, move |l| shown.println(l))
}
