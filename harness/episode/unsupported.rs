//! The tasks a backend cannot run: a scene with something the engine does not model makes its
//! task `n/a` there, never run. A run's plan leaves them out, and the commands that name tasks
//! (`list`, `observe`, `export`, `soak`) mark or refuse them by the same rule.

use crate::config::Config;
use crate::scene::build_trial;
use crate::sim::unsupported;
use crate::spec::load::Tasks;
use crate::spec::seed::trial_seed;

/// The tasks whose scene the backend cannot model, with what it lacks: they are `n/a`. Every
/// trial of a task builds the same kinds of thing, so trial 0's scene decides.
pub fn unsupported_tasks(tasks: &Tasks, ids: &[String], cfg: &Config) -> Vec<(String, &'static str)> {
    let mut out = Vec::new();
    for id in ids {
        let Some(task) = tasks.task(id) else { continue };
        let (Some(object), Some(scene)) = (tasks.object(&task.object), tasks.scene(&task.scene)) else { continue };
        let trial = build_trial(task, object, scene, &cfg.camera, trial_seed(cfg.run.seed, id, 0));
        if let Some(what) = unsupported(cfg.run.backend, &trial.desc) {
            out.push((id.clone(), what));
        }
    }
    out
}
