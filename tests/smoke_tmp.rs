use flowbench::scene::build_trial;
use flowbench::sim::{mujoco::MujocoEngine, Engine};
use flowbench::spec::config::CameraConfig;
use flowbench::spec::task::TaskFile;

#[test]
fn smoke() {
    let text = std::fs::read_to_string("tasks.yaml").unwrap();
    let f: TaskFile = serde_saphyr::from_str(&text).unwrap();
    let cam = CameraConfig { position_m: [-0.265, 0.260, 1.095], quat_wxyz: [0.911, -0.015, 0.410, -0.032], width: 640, height: 360, fovy_deg: 56.2 };
    for t in &f.tasks {
        let o = f.objects.iter().find(|o| o.id == t.object).unwrap();
        let s = f.scenes.iter().find(|s| s.id == t.scene).unwrap();
        let trial = build_trial(t, o, s, &cam, 1);
        let t0 = std::time::Instant::now();
        let mut e = MujocoEngine::new(&trial.desc).unwrap();
        let t1 = t0.elapsed();
        let fr = e.render(true).unwrap();
        let t2 = t0.elapsed();
        let fr2 = e.render(false).unwrap();
        let t3 = t0.elapsed();
        let n_obj = fr.labels.iter().filter(|l| trial.object_bodies.iter().any(|b| e.label(b) == Some(**l))).count();
        println!("{} build {:?} render1 {:?} render2 {:?} obj px {} tcp {:?}", t.id, t1, t2 - t1, t3 - t2, n_obj, e.tcp_pose().unwrap().translation.vector);
        let _ = fr2;
        if t.id == "safe-open" || t.id == "clothes-fold" {
            let img = fr.rgb.unwrap();
            std::fs::write(format!("/tmp/{}.ppm", t.id), [format!("P6 {} {} 255\n", fr.width, fr.height).into_bytes(), img].concat()).unwrap();
        }
    }
}
