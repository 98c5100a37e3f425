//! `flowbench export` on the real engine: the labels follow the oracle's rule, the bytes do not
//! depend on `--jobs` and survive a kill, a resumed export refuses another request, and the
//! docs' numpy example loads a shard.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use nalgebra::{Matrix4, Point3, Vector4};

use flowbench::dataset::schema::{Clip, PointClass};
use flowbench::dataset::shard::read_shard;
use flowbench::spec::task::Motion;

use crate::util::{flowbench, root, scratch, tasks, venv_python};

fn export(out: &Path, tasks: &str, extra: &[&str]) -> (i32, String) {
    let out = out.to_str().unwrap();
    let mut args = vec!["export", "--tasks", tasks, "--clips-per-task", "2", "--val", "0", "--test", "1", "--out", out];
    args.extend_from_slice(extra);
    flowbench(&args)
}

/// Every shard file of a dataset, by path relative to it, with its bytes.
fn shard_bytes(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for split in ["train", "val", "test"] {
        let Ok(entries) = std::fs::read_dir(dir.join(split)) else { continue };
        let mut files: Vec<PathBuf> = entries.map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|x| x == "npz")).collect();
        files.sort();
        out.extend(
            files.into_iter().map(|p| (format!("{split}/{}", p.file_name().unwrap().to_string_lossy()), std::fs::read(&p).unwrap())),
        );
    }
    out
}

fn clips(dir: &Path) -> Vec<Clip> {
    shard_bytes(dir).iter().flat_map(|(f, _)| read_shard(&dir.join(f)).unwrap()).collect()
}

fn matrix(m: &[[f64; 4]; 4]) -> Matrix4<f64> {
    Matrix4::from_fn(|r, c| m[r][c])
}

/// Where the oracle's rule puts `q` after `t` steps: the increments, seen from the camera.
fn expected(clip: &Clip, q: [f32; 3], moving: bool, t: usize) -> Point3<f64> {
    let cam = Matrix4::from_fn(|r, c| f64::from(clip.camera_pose[r][c]));
    let inv = cam.try_inverse().unwrap();
    let mut x = Vector4::new(f64::from(q[0]), f64::from(q[1]), f64::from(q[2]), 1.0);
    if moving {
        for inc in &clip.increments[..t] {
            x = inv * matrix(inc) * cam * x;
        }
    }
    Point3::new(x.x, x.y, x.z)
}

#[test]
fn exported_labels_follow_the_oracles_rule() {
    let dir = scratch("export-labels");
    let (code, text) = export(&dir, "toycar-push,mug-pickup,safe-open,clothes-fold", &["--jobs", "1", "--clips-per-scene", "2"]);
    assert_eq!(code, 0, "{text}");
    let all = clips(&dir);
    assert_eq!(all.len(), 12, "4 tasks × (2 train + 1 test)");
    for clip in &all {
        let hand = clip.scene_label.iter().filter(|&&l| l == PointClass::Embodiment.code()).count();
        assert!(hand > 0, "{}: the hand proxy is in view", clip.task);
        assert!(!clip.query.is_empty() && clip.query.len() <= 512);
        for (i, q) in clip.query.iter().enumerate() {
            let label = clip.query_label[i];
            assert!(label == 1 || label == 2, "{}: a candidate of class {label}", clip.task);
            // Each candidate is a scene point of its own class: none is on the embodiment.
            let row = clip.scene.iter().position(|p| p[..3] == q[..]).expect("a candidate is a scene point");
            assert_eq!(clip.scene_label[row], label);
            for t in 0..=clip.horizon() {
                let got = clip.flow[i][t];
                let want = expected(clip, *q, label == 1, t);
                let err = (Point3::new(f64::from(got[0]), f64::from(got[1]), f64::from(got[2])) - want).norm();
                assert!(err < 2e-5, "{} point {i} step {t}: {err} m from the oracle's rule", clip.task);
            }
        }
    }
    // Translations move every moving point by the step, static points not at all.
    for clip in all.iter().filter(|c| c.task == "toycar-push" || c.task == "mug-pickup") {
        let step = match tasks().task(&clip.task).unwrap().motion {
            Motion::Push { step_m } | Motion::Lift { step_m } => step_m,
            ref m => panic!("unexpected motion {m:?}"),
        };
        for (i, track) in clip.flow.iter().enumerate() {
            for w in track.windows(2) {
                let d = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2) + (w[1][2] - w[0][2]).powi(2)).sqrt();
                let want = if clip.query_label[i] == 1 { step } else { 0.0 };
                // A push past the goal still pushes: the ideal motion has no end there.
                assert!((f64::from(d) - want).abs() < 1e-5, "{}: a step of {d} m, want {want}", clip.task);
            }
        }
    }
}

#[test]
fn exports_are_the_same_bytes_at_any_jobs_and_after_a_kill() {
    let (a, b, c) = (scratch("export-j1"), scratch("export-j2"), scratch("export-killed"));
    let tasks = "drawer-close,mug-putdown,laptop-open";
    let shard = ["--clips-per-shard", "2", "--clips-per-scene", "1"];
    let (code, text) = export(&a, tasks, &[&shard[..], &["--jobs", "1"]].concat());
    assert_eq!(code, 0, "{text}");
    let (code, text) = export(&b, tasks, &[&shard[..], &["--jobs", "2"]].concat());
    assert_eq!(code, 0, "{text}");
    let reference = shard_bytes(&a);
    assert_eq!(reference.len(), 5, "9 clips, 2 to a shard: train 3, test 2");
    assert!(reference == shard_bytes(&b), "--jobs 2 wrote other bytes than --jobs 1");
    assert_eq!(std::fs::read(a.join("manifest.json")).unwrap(), std::fs::read(b.join("manifest.json")).unwrap());

    // Kill an export once its first shard is in place, then resume it.
    let args =
        ["export", "--tasks", tasks, "--clips-per-task", "2", "--val", "0", "--test", "1", "--out", c.to_str().unwrap(), "--jobs", "1"];
    let mut child = Command::new(env!("CARGO_BIN_EXE_flowbench"))
        .args(args)
        .args(shard)
        .current_dir(root())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    while !c.join("train/shard-00000.npz").exists() {
        assert!(child.try_wait().unwrap().is_none(), "the export ended before it could be killed");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(shard_bytes(&c).len() < reference.len(), "the kill came after the export finished");
    let (code, text) = export(&c, tasks, &[&shard[..], &["--jobs", "1"]].concat());
    assert_eq!(code, 0, "{text}");
    assert!(reference == shard_bytes(&c), "the resumed export wrote other bytes");

    let (code, text) = export(&c, tasks, &[&shard[..], &["--seed", "1"]].concat());
    assert_ne!(code, 0);
    assert!(text.contains("another request"), "{text}");

    // A worker is handed shards by index on its stdin: one the plan lacks is refused by name.
    for (line, says) in [("99", "there is no shard 99"), ("two", "\"two\" is not a shard index")] {
        let out = Command::new(env!("CARGO_BIN_EXE_flowbench"))
            .args(["export-worker", a.to_str().unwrap()])
            .current_dir(root())
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .and_then(|mut w| {
                use std::io::Write;
                writeln!(w.stdin.take().unwrap(), "{line}")?;
                w.wait_with_output()
            })
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(says), "handed {line:?}: {err}");
    }
}

/// What `git ARGS` prints in `dir`.
fn git(dir: &Path, args: &[&str]) -> String {
    let out = Command::new("git")
        .args(["-c", "user.name=t", "-c", "user.email=t@t", "-c", "commit.gpgsign=false"])
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "git {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).trim().to_string()
}

/// Regression: `export` read the commit of the current folder, not of the project, so run
/// outside the checkout it recorded `"git_sha": "unknown"`, and inside another repository that
/// repository's commit.
#[test]
fn an_export_records_the_projects_commit_from_any_folder() {
    let dir = scratch("export-sha");
    git(&dir, &["init", "-q"]);
    std::fs::write(dir.join("notes.txt"), "another repository").unwrap();
    git(&dir, &["add", "notes.txt"]);
    git(&dir, &["commit", "-q", "-m", "other"]);
    let other = git(&dir, &["rev-parse", "--short=12", "HEAD"]);
    let args = ["export", "--tasks", "safe-close", "--clips-per-task", "1", "--val", "0", "--test", "0", "--jobs", "1", "--out", "d"];
    let (code, text) = crate::util::flowbench_in(&dir, &args);
    assert_eq!(code, 0, "{text}");
    let manifest: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("d/manifest.json")).unwrap()).unwrap();
    let project = git(&root(), &["rev-parse", "--short=12", "HEAD"]);
    assert_ne!(project, other);
    assert_eq!(manifest["git_sha"], project.as_str(), "the project's commit, not the current folder's ({other})");
}

#[test]
fn the_docs_loading_example_loads_an_exported_shard() {
    let dir = scratch("export-docs");
    let (code, text) = export(&dir, "safe-close", &["--jobs", "1"]);
    assert_eq!(code, 0, "{text}");
    let docs = std::fs::read_to_string(root().join("docs/dataset.md")).unwrap();
    let after = docs.split("### Loading a clip").nth(1).expect("the docs have the example");
    let code = after.split("```python").nth(1).unwrap().split("```").next().unwrap();
    let code = code.replace("data/mine", dir.to_str().unwrap());
    let out = Command::new(venv_python()).arg("-c").arg(&code).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}{stdout}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("safe-close close Safe (2048, 6)"), "{stdout}");

    // Scored on the real export: the oracle gets its own labels back, null gets the labels'
    // mean displacement (computed here from the shard itself).
    let data = dir.to_str().unwrap();
    let (code, text) = flowbench(&["score", "--model", "oracle", "--data", data, "--split", "train"]);
    assert_eq!(code, 0, "{text}");
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("scores/oracle-train/score.json")).unwrap()).unwrap();
    assert_eq!(r["overall"]["clips"], 2);
    assert!(r["overall"]["ade_cm"]["mean"].as_f64().unwrap() < 1e-3, "{}", r["overall"]);
    assert!(r["overall"]["fde_cm"]["mean"].as_f64().unwrap() < 1e-3, "{}", r["overall"]);
    let (code, text) = flowbench(&["score", "--model", "null", "--data", data, "--split", "train", "--queries", "512"]);
    assert_eq!(code, 0, "{text}");
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("scores/null-train/score.json")).unwrap()).unwrap();
    let clips = clips(&dir).into_iter().filter(|c| c.view < 2).take(2).collect::<Vec<_>>();
    let mean_disp = |c: &Clip| {
        let steps = c.horizon() as f64;
        let total: f64 = c
            .flow
            .iter()
            .map(|t| {
                t[1..]
                    .iter()
                    .map(|p| f64::from(((p[0] - t[0][0]).powi(2) + (p[1] - t[0][1]).powi(2) + (p[2] - t[0][2]).powi(2)).sqrt()))
                    .sum::<f64>()
                    / steps
            })
            .sum();
        100.0 * total / c.flow.len() as f64
    };
    let want = clips.iter().map(mean_disp).sum::<f64>() / clips.len() as f64;
    let got = r["overall"]["ade_cm"]["mean"].as_f64().unwrap();
    assert!((got - want).abs() < 1e-3, "null's ADE {got} cm, the labels' mean displacement {want} cm");
}

#[test]
fn the_committed_reference_shard_is_remade_byte_for_byte() {
    use flowbench::dataset::export::{make_shard, plan};
    use flowbench::dataset::manifest::Manifest;
    let committed = root().join("results/datasets/reference");
    let manifest = Manifest::read(&committed).unwrap();
    let cfg: flowbench::config::Config = serde_json::from_value(manifest.config.clone()).unwrap();
    let tasks = flowbench::config::load::tasks_of(&cfg).unwrap();
    assert_eq!(
        manifest.tasks_sha256,
        flowbench::dataset::score_check::dataset_tasks_sha256(&tasks),
        "tasks.yaml changed since the reference dataset was made: remake it with `make dataset`"
    );
    let shard = plan(&manifest.request).into_iter().find(|s| s.file() == "test/shard-00000.npz").unwrap();
    let dir = scratch("export-reference");
    std::fs::create_dir_all(dir.join("test")).unwrap();
    make_shard(&dir, &cfg, &tasks, &manifest, &shard, None, &mut |_, _| {}).unwrap();
    let remade = std::fs::read(dir.join(shard.file())).unwrap();
    assert!(remade == std::fs::read(committed.join("test-shard-00000.npz")).unwrap(), "the remade shard differs from the committed one");
}

#[test]
fn the_robot_holds_the_grasp_point_or_nothing_does() {
    let count = |dir: &Path| -> usize {
        clips(dir).iter().map(|c| c.scene_label.iter().filter(|&&l| l == PointClass::Embodiment.code()).count()).sum()
    };
    let robot = scratch("export-robot");
    let (code, text) = export(&robot, "safe-open", &["--jobs", "1", "--embodiment", "robot"]);
    assert_eq!(code, 0, "{text}");
    // The Panda, base to fingers, is far bigger in view than the hand proxy.
    assert!(count(&robot) > 3 * 200, "{} robot points in 3 clips", count(&robot));
    let none = scratch("export-none");
    let (code, text) = export(&none, "safe-open", &["--jobs", "1", "--embodiment", "none"]);
    assert_eq!(code, 0, "{text}");
    assert_eq!(count(&none), 0);
    // The part stands where it would with the hand: the same scenes, the same progress.
    let (r, n) = (clips(&robot), clips(&none));
    assert!(r.iter().zip(&n).all(|(a, b)| a.seed == b.seed && a.progress == b.progress && a.increments == b.increments));
}

/// The closed loop's recipe (`--embodiment robot-masked --candidates-from near-gripper`): the
/// Panda holds the grasp point and is cut out of the cloud as evaluation cuts it, and the
/// candidates are every scene point within the query radius of the grasp point, whatever it
/// belongs to, the static ones with the oracle's zero flow.
#[test]
fn the_closed_loop_recipe_sees_what_the_closed_loop_sees() {
    let dir = scratch("export-closed-loop");
    let (code, text) =
        export(&dir, "safe-open,mug-pickup", &["--jobs", "1", "--embodiment", "robot-masked", "--candidates-from", "near-gripper"]);
    assert_eq!(code, 0, "{text}");
    let made = clips(&dir);
    assert_eq!(made.len(), 6, "2 training clips and 1 test clip of each task");
    let dist = |a: [f32; 3], b: [f32; 3]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
    let mut object_beyond = 0;
    for c in &made {
        assert!(c.scene_label.iter().all(|&l| l != PointClass::Embodiment.code()), "the robot is masked out of the cloud");
        assert!(!c.query.is_empty());
        for (i, q) in c.query.iter().enumerate() {
            assert!(dist(*q, c.grasp_point) <= 0.1 + 1e-5, "candidate {i} is {:.3} m from the grasp point", dist(*q, c.grasp_point));
            if c.query_label[i] != PointClass::ActiveMoving.code() {
                assert!(c.flow[i].iter().all(|p| dist(*p, *q) < 1e-6), "a static candidate moves");
            }
        }
        let object = [PointClass::ActiveMoving.code(), PointClass::ActiveStatic.code()];
        let xyz = |p: &[f32; 6]| [p[0], p[1], p[2]];
        object_beyond +=
            c.scene.iter().zip(&c.scene_label).filter(|(p, l)| object.contains(l) && dist(xyz(p), c.grasp_point) > 0.1).count();
    }
    // The object reaches beyond the ball, so the object rule would have asked about other points.
    assert!(object_beyond > 0, "every object point is within 10 cm of the grasp point: the test shows nothing");
}
