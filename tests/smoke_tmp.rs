use flowbench::control::kinematics::Kinematics;
use flowbench::flow::model_from_name;
use flowbench::run::episode::{run_episode, EpisodeSpec};
use flowbench::spec::load::{load_config, load_tasks};
use flowbench::spec::seed::trial_seed;
use std::path::Path;

#[test]
fn smoke() {
    let (cfg, _) = load_config(Path::new("flowbench.yaml"), None, &[]).unwrap();
    let tasks = load_tasks(Path::new("tasks.yaml")).unwrap();
    let kin = Kinematics::from_mjcf(flowbench::sim::mujoco::robot_mjcf().unwrap()).unwrap();
    let which: Vec<String> = std::env::var("TASKS").unwrap_or("safe-open".into()).split(',').map(String::from).collect();
    let model_name = std::env::var("MODEL").unwrap_or("oracle".into());
    let trials: u32 = std::env::var("TRIALS").ok().and_then(|s| s.parse().ok()).unwrap_or(1);
    for id in &which {
        let t = tasks.task(id).unwrap();
        for trial in 0..trials {
            let mut model = model_from_name(&model_name).unwrap();
            let spec = EpisodeSpec { cfg: &cfg, task: t, object: tasks.object(&t.object).unwrap(), scene: tasks.scene(&t.scene).unwrap(), trial, seed: trial_seed(0, id, trial) };
            let r = run_episode(&spec, &kin, model.as_mut());
            println!("{}", serde_json::to_string(&r).unwrap());
        }
    }
}
