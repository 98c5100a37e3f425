//! SAPIEN's observation camera draws with the project's own shader (position and segmentation in
//! one pass, `envs/sapien_observation_shader/`), and a frame with colour comes from a second
//! camera with SAPIEN's default shaders. Either way the observation must be what the default
//! shaders draw, to the bit: the depth and labels of every task's first trial, and its RGB
//! (`sapien_shader_check.py` compares them).

use flowbench::scene::build_trial;
use flowbench::sim::sapien::builder_input::scene_spec;

use crate::util::{config, root, scratch, task_ids_on, tasks, venv_python};

#[test]
fn sapien_s_observation_shader_draws_the_default_shaders_depth_labels_and_colours() {
    let cfg = config();
    let dir = scratch("sapien-shader");
    let mut specs = Vec::new();
    for id in task_ids_on("sapien") {
        let t = tasks().task(&id).unwrap();
        let trial = build_trial(t, tasks().object(&t.object).unwrap(), tasks().scene(&t.scene).unwrap(), &cfg.camera, 0);
        let path = dir.join(format!("{id}.json"));
        std::fs::write(&path, scene_spec(&trial.desc).to_string()).unwrap();
        specs.push(path);
    }
    assert!(!specs.is_empty(), "no task runs on SAPIEN");
    let out = std::process::Command::new(venv_python())
        .arg(root().join("tests/e2e/sapien_shader_check.py"))
        .args(&specs)
        .env("PYTHONPATH", root())
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .output()
        .unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{text}");
    assert_eq!(text.lines().filter(|l| l.contains("depth true, labels true, rgb true")).count(), specs.len(), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}
