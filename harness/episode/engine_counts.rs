//! A study's view of each episode's engine work, outside the results: with
//! `FLOWBENCH_ENGINE_COUNTS=FILE`, each episode appends one JSON line to FILE with its physics
//! steps, their seconds (all of the step loop, inside the engine's calls, and the stepping
//! thread's CPU seconds), the constraint solver's iterations and the worker's CPU seconds over the
//! episode. The episode record has
//! only wall times; comparing engine options on the same trials needs the rest, and a line per
//! episode lets workers of one run share the file (each line one `write` in append mode).

use std::io::Write;

use serde::Serialize;

use crate::results::record::EpisodeRecord;
use crate::sim::EngineTime;

/// The variable naming the file.
pub const VAR: &str = "FLOWBENCH_ENGINE_COUNTS";

#[derive(Serialize)]
struct Line<'a> {
    task: &'a str,
    trial: u32,
    success: bool,
    wall_s: f64,
    cpu_s: f64,
    physics_steps: u64,
    physics_s: f64,
    physics_in_engine_s: f64,
    physics_cpu_s: f64,
    solver_iterations: u64,
}

/// Appends `record`'s line when the variable is set; a file that cannot be written is said on
/// stderr, never an episode's failure.
pub fn append(record: &EpisodeRecord, busy: &EngineTime, cpu_s: f64) {
    let Some(path) = std::env::var_os(VAR) else { return };
    let line = Line {
        task: &record.task,
        trial: record.trial,
        success: record.success,
        wall_s: record.wall_time_s,
        cpu_s,
        physics_steps: busy.physics_steps,
        physics_s: busy.physics_s,
        physics_in_engine_s: busy.physics_in_engine_s,
        physics_cpu_s: busy.physics_cpu_s,
        solver_iterations: busy.solver_iterations,
    };
    let mut text = serde_json::to_string(&line).expect("a counts line serializes");
    text.push('\n');
    let written = std::fs::OpenOptions::new().create(true).append(true).open(&path).and_then(|mut f| f.write_all(text.as_bytes()));
    if let Err(e) = written {
        eprintln!("{VAR}: cannot append to {}: {e}", std::path::Path::new(&path).display());
    }
}
