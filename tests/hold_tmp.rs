use flowbench::control::kinematics::Kinematics;
use flowbench::control::tracking::hold;
use flowbench::scene::build_trial;
use flowbench::sim::{open, Engine};
use flowbench::spec::load::{load_config, load_tasks};
use std::path::Path;

#[test]
fn hold_drift() {
    let (cfg, _) = load_config(Path::new("flowbench.yaml"), None, &[]).unwrap();
    let tasks = load_tasks(Path::new("tasks.yaml")).unwrap();
    let t = tasks.task(&std::env::var("TASK").unwrap_or("safe-open".into())).unwrap();
    let trial = build_trial(t, tasks.object(&t.object).unwrap(), tasks.scene(&t.scene).unwrap(), &cfg.camera, 5);
    let mut e = open("mujoco", &trial.desc).unwrap();
    let kin = Kinematics::from_mjcf(e.robot_mjcf()).unwrap();
    let q = kin.home;
    e.set_arm(&q).unwrap();
    let x0 = e.tcp_pose().unwrap();
    println!("fk {:?} engine {:?}", kin.fk(&q).unwrap().translation.vector, x0.translation.vector);
    let t0 = std::time::Instant::now(); hold(e.as_mut(), &q, 0.2, &cfg.control).unwrap(); println!("100 steps {:?}", t0.elapsed());
    for k in 0..10 {
        hold(e.as_mut(), &q, 0.1, &cfg.control).unwrap();
        let s = e.arm_state().unwrap();
        println!("{k} tcp {:?} q-err {:?} bias {:?}", e.tcp_pose().unwrap().translation.vector, (0..7).map(|i| ((s.q[i]-q[i])*1000.0).round()/1000.0).collect::<Vec<_>>(), s.bias.map(|b| b.round()));
    }
}
