//! Rollout videos on MuJoCo: `flowbench render` writes a GIF of the very episode `run` records,
//! with the overlay drawn in, and `run --videos failures` films the failed episodes only.

use flowbench::episode::{run_episode, run_episode_recorded, EpisodeSpec};
use flowbench::spec::model::ModelSpec;
use flowbench::spec::seed::trial_seed;
use flowbench::video::draw::{Canvas, HORIZON, QUERY};
use flowbench::video::gif::decode;
use flowbench::video::Film;

use crate::util::{config, flowbench, kinematics, run_episodes, scratch, tasks, without_timings};

const TASK: &str = "drawer-close";
const SMALL: [&str; 4] = ["--set", "video.width=160", "--set", "video.height=120"];

/// Pixels in the flow's and the query points' colours (exact palette entries, so the GIF keeps them).
fn flow_pixels(frames: &[Canvas]) -> usize {
    frames.iter().flat_map(|f| f.rgb.chunks_exact(3)).filter(|p| HORIZON.iter().chain(&[QUERY]).any(|c| c == p)).count()
}

#[test]
fn render_writes_the_run_episode_with_its_overlay() {
    let dir = scratch("render");
    let gif = dir.join("dc.gif");
    let mut args = vec!["render", "--task", TASK, "--trial", "0", "--model", "oracle", "--out", gif.to_str().unwrap()];
    args.extend_from_slice(&SMALL);
    let (code, text) = flowbench(&args);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("frames"), "{text}");
    let (w, h, drawn) = decode(&std::fs::read(&gif).unwrap()).unwrap();
    assert_eq!((w, h), (160, 120));
    assert!(drawn.len() > 1, "{} frames", drawn.len());

    // The same episode filmed in this process with the overlay off, and once more not filmed.
    let mut cfg = config();
    (cfg.video.width, cfg.video.height, cfg.video.overlay) = (160, 120, false);
    let t = tasks();
    let task = t.task(TASK).unwrap();
    let spec = EpisodeSpec {
        cfg: &cfg,
        task,
        object: t.object(&task.object).unwrap(),
        scene: t.scene(&task.scene).unwrap(),
        trial: 0,
        seed: trial_seed(cfg.run.seed, TASK, 0),
    };
    let model = || flowbench::flow::build_model(&ModelSpec::parse("oracle").unwrap(), &cfg.model_settings()).unwrap();
    let mut bare = Film::new(&cfg.video);
    let filmed = run_episode_recorded(&spec, kinematics(), model().as_mut(), &mut bare);
    let plain = run_episode(&spec, kinematics(), model().as_mut());
    assert_eq!(without_timings(&filmed.record), without_timings(&plain.record), "filming changed the episode");
    assert!(plain.record.success, "{:?}", plain.record);

    // The same frames, but only the CLI's carry the flow's colours.
    assert_eq!(bare.frames().len(), drawn.len());
    let (with, without) = (flow_pixels(&drawn), flow_pixels(bare.frames()));
    assert!(with > without + 20 * drawn.len() / 2, "overlay pixels: {with} drawn vs {without} with the overlay off");
}

#[test]
fn run_videos_failures_films_failed_episodes_only() {
    let dir = scratch("run-videos");
    for model in ["reversed", "oracle"] {
        let out = dir.join(model);
        let mut args = vec!["run", "--tasks", TASK, "--trials", "1", "--model", model, "--videos", "failures", "--jobs", "1"];
        args.extend_from_slice(&["--out", out.to_str().unwrap()]);
        args.extend_from_slice(&SMALL);
        let (code, text) = flowbench(&args);
        assert_eq!(code, 0, "{text}");
        let records = run_episodes(&out);
        assert_eq!(records.len(), 1);
        let r = &records[0];
        let videos: Vec<_> = std::fs::read_dir(out.join("videos")).map(|d| d.flatten().map(|e| e.path()).collect()).unwrap_or_default();
        if r.success {
            assert_eq!(model, "oracle");
            assert_eq!(r.video, None);
            assert!(videos.is_empty(), "{videos:?}");
        } else {
            assert_eq!(model, "reversed");
            assert_eq!(r.video.as_deref(), Some("videos/drawer-close-t0.gif"));
            assert_eq!(videos, vec![out.join("videos/drawer-close-t0.gif")]);
            let (_, _, frames) = decode(&std::fs::read(&videos[0]).unwrap()).unwrap();
            assert!(frames.len() > 1);
        }
    }
    // The leaderboard links the failure's video, relative to its own folder.
    let board = dir.join("board");
    let (code, text) = flowbench(&["leaderboard", dir.to_str().unwrap(), "--out", board.to_str().unwrap()]);
    assert_eq!(code, 0, "{text}");
    let html = std::fs::read_to_string(board.join("leaderboard.html")).unwrap();
    assert!(html.contains("<a href=\"../reversed/videos/drawer-close-t0.gif\">drawer-close #0 ("), "{html}");
    assert_eq!(html.matches("videos/").count(), 1, "only the failure has a video");
    let md = std::fs::read_to_string(board.join("leaderboard.md")).unwrap();
    assert!(md.contains("](<../reversed/videos/drawer-close-t0.gif>)"), "{md}");
}

#[test]
fn bad_render_and_video_input_is_one_clear_line() {
    for (args, says) in [
        (vec!["render", "--task", "no-such-task", "--trial", "0"], "unknown task `no-such-task`"),
        (vec!["render", "--task", TASK], "--trial"),
        (vec!["render", "--task", TASK, "--trial", "0", "--backend", "sapien"], "not supported on sapien"),
        (vec!["render", "--task", TASK, "--trial", "0", "--set", "video.width=2000"], "video.width"),
        (vec!["run", "--tasks", TASK, "--videos", "sometimes"], "run.videos"),
        (vec!["run", "--tasks", TASK, "--videos", "failures", "--backend", "sapien"], "run.videos"),
    ] {
        let (code, text) = flowbench(&args);
        assert_eq!(code, 2, "{args:?}: {text}");
        assert!(text.contains(says), "{args:?} should say {says}: {text}");
    }
}
