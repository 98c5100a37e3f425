//! `flowbench perf`'s verdicts: one met / missed line for each row that carries a target
//! (docs/perf.md has the targets), with the reason for a miss taken from the same run's figures.

use super::bare_engine::BareEngineSummary;
use super::cloth_cost::cloth_gap;
use super::row::Row;

/// One line per targeted row, in the rows' order: `- met `metric` (jobs 2): 41.0 s against <= 45`,
/// or `- **missed** …; <why>`.
pub fn target_lines(rows: &[Row], floor: Option<&BareEngineSummary>) -> Vec<String> {
    rows.iter()
        .filter_map(|r| {
            let met = r.met()?;
            let (cmp, bound) = r.target?;
            let jobs = r.jobs.map(|j| format!(" (jobs {j})")).unwrap_or_default();
            let verdict = if met { "met" } else { "**missed**" };
            let why = if met { String::new() } else { miss_reason(r, rows, floor) };
            Some(format!("- {verdict} `{}`{jobs}: {:.3} {} against {cmp} {bound}{why}", r.metric, r.value, r.unit))
        })
        .collect()
}

/// Why `r` missed its target, from the run's other figures (`; …`, or empty).
fn miss_reason(r: &Row, rows: &[Row], floor: Option<&BareEngineSummary>) -> String {
    if r.metric.starts_with("peak_rss") {
        return "; memory is not a stage: it is the worker's embedded interpreter with mujoco, robosuite and Pinocchio, the compiled scene in use and the two it keeps (the Panda's 330k-vertex visual meshes in each) and their GPU copy, and, where a scene was compiled rather than loaded from its template (a cold cache), the compiler's copies of the meshes and MuJoCo's asset cache (docs/perf.md)".into();
    }
    if r.metric == "episode_over_floor" {
        return floor.map(bare_engine_gap).unwrap_or_default();
    }
    if r.metric == "export_clips_per_s" {
        return export_gap(r, rows);
    }
    if r.metric == "osc_over_joint_episode_s" {
        return osc_gap(rows);
    }
    if r.metric == "first_scene_s.warm" {
        return first_scene_gap(rows);
    }
    if r.metric == "cloth_episode_s" {
        return cloth_gap(rows);
    }
    if r.metric.starts_with("plugin_call_ms") {
        return "; the figure is the whole call of a plugin that does almost nothing: the arrays' trip to the plugin's process and back"
            .into();
    }
    let value = |metric: &str, jobs: Option<u32>| rows.iter().find(|x| x.metric == metric && x.jobs == jobs).map(|x| x.value);
    // The run the note speaks of: the metric's own, or for the speed-up the larger one.
    let j = r.jobs.or_else(|| rows.iter().filter_map(|x| x.jobs).max());
    let stage = j
        .and_then(|j| dominant(rows, j))
        .map(|(s, p)| format!("; the dominant stage is `{s}` ({p:.0}% of episode time)"))
        .unwrap_or_default();
    let cores = match (value("cores_used", j), value("cores", None)) {
        (Some(u), Some(c)) => format!("; the workers got {u:.2} of the machine's {c:.0} cores (CPU time / wall time)"),
        _ => String::new(),
    };
    stage + &cores
}

/// The two stages that take most of the gap between the episodes and their floor.
fn bare_engine_gap(f: &BareEngineSummary) -> String {
    let total: f64 = f.gap_ms.iter().map(|(_, v)| v.max(0.0)).sum();
    let named = |stage: &str| match stage {
        "physics_glue" => "physics glue (the step loop's own work around the engine's calls: the state read, the control law)".to_string(),
        "physics_engine" => {
            "the engine's steps in the episode over the bare loop's (the same chunks from their own states, controls held)".to_string()
        }
        "render" => "render glue (depth and labels from the pixels over the bare render)".to_string(),
        "scene" => "`scene` (composing and compiling the scene, which the floor does not count)".to_string(),
        s => format!("`{s}`"),
    };
    let top: Vec<String> = f
        .gap_ms
        .iter()
        .take(2)
        .filter(|(_, v)| *v > 0.0)
        .map(|(s, v)| format!("{} {:.0} ms ({:.0}%)", named(s), v, 100.0 * v / total.max(1e-9)))
        .collect();
    format!("; per episode, the gap to the floor is mostly {}", top.join(" and "))
}

/// Where an export's clips spend their time: the two largest stages per clip, against the worker
/// time per clip the target allows.
fn export_gap(r: &Row, rows: &[Row]) -> String {
    let mut stages: Vec<(&str, f64)> = rows
        .iter()
        .filter(|x| x.jobs == r.jobs && x.metric.starts_with("export_ms_per_clip."))
        .map(|x| (x.metric.trim_start_matches("export_ms_per_clip."), x.value))
        .collect();
    stages.sort_by(|a, b| b.1.total_cmp(&a.1));
    let named = |stage: &str| match stage {
        "scene" => "`scene` (building and compiling a scene, shared by its clips)".to_string(),
        "scan" => "`scan` (the render and the cloud)".to_string(),
        "pose" => "`pose` (posing the part and the embodiment)".to_string(),
        "labels" => "`labels` (candidates and their flow)".to_string(),
        s => format!("`{s}`"),
    };
    let top: Vec<String> = stages.iter().take(2).map(|(s, ms)| format!("{} {ms:.0} ms", named(s))).collect();
    let budget = match (r.jobs, r.target) {
        (Some(j), Some((_, rate))) => {
            format!("; {rate} clips/s at {j} workers leaves {:.0} ms of worker time per clip", 1e3 * f64::from(j) / rate)
        }
        _ => String::new(),
    };
    format!("; per clip the workers spend most in {}{budget}", top.join(" and "))
}

/// What the OSC's physics step costs against the joint controller's: the task state it reads and
/// the inverses it solves at every step are the difference.
fn osc_gap(rows: &[Row]) -> String {
    let us = |c: &str| rows.iter().find(|x| x.metric == format!("controller_physics_us_per_step.{c}")).map(|x| x.value);
    match (us("osc"), us("joint")) {
        (Some(osc), Some(joint)) => format!(
            "; a physics step costs {osc:.1} µs under the OSC against {joint:.1} µs under the joint controller (the task state it reads and the inverses it solves at every step)"
        ),
        _ => String::new(),
    }
}

/// What a warm first scene is, against the cold one, on how loaded a machine.
fn first_scene_gap(rows: &[Row]) -> String {
    let value = |metric: &str| rows.iter().find(|x| x.metric == metric).map(|x| x.value).unwrap_or(f64::NAN);
    format!(
        "; it is the template's load (MuJoCo reading its 38 MB model into fresh memory) and edit, against {:.2} s to compile the scene in a fresh worker; the machine's 1-minute load was {:.1} on {:.0} cores",
        value("first_scene_s.cold"),
        value("load_avg_1m_before"),
        value("cores")
    )
}

/// The stage that takes the largest share of the run's episode time.
pub fn dominant(rows: &[Row], jobs: u32) -> Option<(String, f64)> {
    rows.iter()
        .filter(|r| r.jobs == Some(jobs) && r.metric.starts_with("stage_share."))
        .max_by(|a, b| a.value.total_cmp(&b.value))
        .map(|r| (r.metric.trim_start_matches("stage_share.").to_string(), r.value))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_targeted_row_gets_a_line_and_a_miss_its_reason() {
        let rows = vec![
            Row::new("episodes", Some(2), 180.0, "episodes"),
            Row::new("full_run_wall_s", Some(2), 52.0, "s").target("<=", 45.0),
            Row::new("stage_share.physics", Some(2), 56.0, "%"),
            Row::new("stage_share.scene", Some(2), 16.0, "%"),
            Row::new("cores_used", Some(2), 1.9, "cores"),
            Row::new("peak_rss_per_worker_mb", Some(2), 580.0, "MB").target("<=", 600.0),
            Row::new("episode_over_floor", None, 2.4, "ratio").target("<=", 1.5),
            Row::new("plugin_call_ms.sealed", None, 0.9, "ms").target("<=", 2.0),
            Row::new("cores", None, 2.0, "cores"),
        ];
        let floor = BareEngineSummary {
            episodes: 2,
            physics_us_harness: 120.0,
            physics_us_in_engine: 110.0,
            physics_us_bare: 80.0,
            physics_us_bare_last_state: 70.0,
            render_ms_harness: 40.0,
            render_ms_bare: 30.0,
            episode_over_floor: 2.4,
            first_trial_over_floor: 2.4,
            episode_over_last_state_floor: 1.6,
            gap_ms: vec![("scene".into(), 300.0), ("physics_glue".into(), 100.0), ("cloud".into(), 100.0)],
        };
        let lines = target_lines(&rows, Some(&floor));
        assert_eq!(lines.len(), 4, "{lines:?}");
        assert_eq!(
            lines[0],
            "- **missed** `full_run_wall_s` (jobs 2): 52.000 s against <= 45; the dominant stage is `physics` (56% of episode time); the workers got 1.90 of the machine's 2 cores (CPU time / wall time)"
        );
        assert_eq!(lines[1], "- met `peak_rss_per_worker_mb` (jobs 2): 580.000 MB against <= 600");
        assert!(
            lines[2].starts_with("- **missed** `episode_over_floor`: 2.400 ratio against <= 1.5; per episode, the gap"),
            "{}",
            lines[2]
        );
        assert!(
            lines[2].contains("`scene` (composing") && lines[2].contains("300 ms (60%)") && lines[2].contains("physics glue"),
            "{}",
            lines[2]
        );
        assert!(!lines[2].contains("cloud"), "only the two largest: {}", lines[2]);
        assert_eq!(lines[3], "- met `plugin_call_ms.sealed`: 0.900 ms against <= 2");
    }

    #[test]
    fn a_slow_warm_first_scene_is_set_against_the_cold_one_and_the_load() {
        let rows = vec![
            Row::new("first_scene_s.cold", None, 2.0, "s"),
            Row::new("first_scene_s.warm", None, 0.25, "s").target("<=", 0.15),
            Row::new("load_avg_1m_before", None, 9.5, "load"),
            Row::new("cores", None, 2.0, "cores"),
        ];
        let lines = target_lines(&rows, None);
        assert_eq!(lines.len(), 1);
        assert!(
            lines[0].starts_with("- **missed** `first_scene_s.warm`: 0.250 s against <= 0.15; it is the template's load"),
            "{}",
            lines[0]
        );
        assert!(lines[0].contains("against 2.00 s to compile") && lines[0].ends_with("load was 9.5 on 2 cores"), "{}", lines[0]);
    }

    #[test]
    fn an_export_miss_names_its_two_largest_stages_and_the_budget() {
        let rows = vec![
            Row::new("export_clips_per_s", Some(2), 6.0, "1/s").target(">=", 20.0),
            Row::new("export_ms_per_clip.scene", Some(2), 120.0, "ms"),
            Row::new("export_ms_per_clip.pose", Some(2), 2.0, "ms"),
            Row::new("export_ms_per_clip.scan", Some(2), 180.0, "ms"),
            Row::new("export_ms_per_clip.labels", Some(2), 1.0, "ms"),
        ];
        let lines = target_lines(&rows, None);
        assert_eq!(
            lines,
            ["- **missed** `export_clips_per_s` (jobs 2): 6.000 1/s against >= 20; per clip the workers spend most in `scan` (the render and the cloud) 180 ms and `scene` (building and compiling a scene, shared by its clips) 120 ms; 20 clips/s at 2 workers leaves 100 ms of worker time per clip"]
        );
    }
}
