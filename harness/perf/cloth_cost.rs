//! The fold's physics step beside its bare-engine floor (`flowbench perf`, docs/perf.md). A
//! clothes-fold episode is nearly all physics, and its physics step is nearly all the constraint
//! solve over the cloth, so perf reports the fold's ms per physics step and its solver's
//! iterations per step, in the episode and on the bare engine, and judges the episode's wall time
//! against its target.

use super::bare_engine::BareEngineSample;
use super::row::Row;

/// The task whose step perf measures apart.
pub const CLOTH_TASK: &str = "clothes-fold";
/// A fold episode's wall time, at most.
pub const CLOTH_EPISODE_TARGET_S: f64 = 2.0;

/// The floor's tasks, with the fold after them when the plan has it and they do not.
pub fn with_cloth(bare_engine_tasks: &[String], planned: &[String]) -> Vec<String> {
    let mut ids = bare_engine_tasks.to_vec();
    if planned.iter().any(|t| t == CLOTH_TASK) && !ids.iter().any(|t| t == CLOTH_TASK) {
        ids.push(CLOTH_TASK.to_string());
    }
    ids
}

/// The fold's rows from its floor sample: ms and solver iterations per physics step in the
/// episode (all of it, and the part inside the engine's calls) and on the bare engine, their
/// ratio, the steps, and the episode's wall time against its target.
pub fn cloth_rows(s: &BareEngineSample) -> Vec<Row> {
    let (h, f) = (&s.harness, &s.bare);
    let steps = h.physics_steps.max(1) as f64;
    let ms = |secs: f64| 1e3 * secs / steps;
    let per_step = |iterations: u64| iterations as f64 / steps;
    vec![
        Row::new("cloth_physics_steps", None, h.physics_steps as f64, "steps"),
        Row::new("cloth_physics_ms_per_step.episode", None, ms(h.physics_s), "ms"),
        Row::new("cloth_physics_ms_per_step.in_engine", None, ms(h.physics_in_engine_s), "ms"),
        Row::new("cloth_physics_ms_per_step.floor", None, ms(f.physics_s), "ms"),
        Row::new("cloth_physics_ms_per_step.floor.last_state", None, ms(s.last_state_physics_s), "ms"),
        Row::new("cloth_physics_over_floor", None, h.physics_s / f.physics_s.max(1e-12), "ratio"),
        Row::new("cloth_solver_iterations_per_step.episode", None, per_step(h.solver_iterations), "iterations"),
        Row::new("cloth_solver_iterations_per_step.floor", None, per_step(f.solver_iterations), "iterations"),
        Row::new("cloth_episode_s", None, s.episode_s, "s").target("<=", CLOTH_EPISODE_TARGET_S),
    ]
}

/// Why the fold missed its target: what its physics steps cost, in the episode and on the bare
/// engine (`; …`, or empty without the rows).
pub fn cloth_gap(rows: &[Row]) -> String {
    let value = |m: &str| rows.iter().find(|r| r.metric == m).map(|r| r.value);
    let (Some(steps), Some(ms), Some(floor_ms), Some(iterations), Some(floor_iterations)) = (
        value("cloth_physics_steps"),
        value("cloth_physics_ms_per_step.episode"),
        value("cloth_physics_ms_per_step.floor"),
        value("cloth_solver_iterations_per_step.episode"),
        value("cloth_solver_iterations_per_step.floor"),
    ) else {
        return String::new();
    };
    format!(
        "; its {steps:.0} physics steps took {:.2} s at {ms:.2} ms each ({iterations:.1} solver iterations a step), against {floor_ms:.2} ms ({floor_iterations:.1} iterations) on the bare engine from the states its chunks started in",
        steps * ms / 1e3
    )
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;
    use crate::sim::EngineTime;

    fn fold(episode_s: f64) -> BareEngineSample {
        // 3000 steps: 3.0 s of physics, 2.7 s of it in the engine's calls, 40 iterations a step;
        // the bare engine 2.4 s and 30 iterations a step.
        let harness =
            EngineTime { physics_s: 3.0, physics_in_engine_s: 2.7, physics_steps: 3000, solver_iterations: 120_000, ..Default::default() };
        let floor =
            EngineTime { physics_s: 2.4, physics_in_engine_s: 2.4, physics_steps: 3000, solver_iterations: 90_000, ..Default::default() };
        BareEngineSample {
            task: CLOTH_TASK.into(),
            trial: 0,
            episode_s,
            stage_ms: BTreeMap::new(),
            harness,
            bare: floor,
            last_state_physics_s: 2.1,
        }
    }

    #[test]
    fn the_fold_rows_carry_its_step_its_iterations_and_one_target() {
        let rows = cloth_rows(&fold(3.4));
        let get = |m: &str| rows.iter().find(|r| r.metric == m).unwrap_or_else(|| panic!("no {m}"));
        assert!((get("cloth_physics_ms_per_step.episode").value - 1.0).abs() < 1e-12);
        assert!((get("cloth_physics_ms_per_step.in_engine").value - 0.9).abs() < 1e-12);
        assert!((get("cloth_physics_ms_per_step.floor").value - 0.8).abs() < 1e-12);
        assert!((get("cloth_physics_over_floor").value - 1.25).abs() < 1e-12);
        assert!((get("cloth_physics_ms_per_step.floor.last_state").value - 0.7).abs() < 1e-12);
        assert_eq!(get("cloth_solver_iterations_per_step.episode").value, 40.0);
        assert_eq!(get("cloth_solver_iterations_per_step.floor").value, 30.0);
        assert_eq!(get("cloth_episode_s").met(), Some(false));
        assert_eq!(cloth_rows(&fold(1.9)).iter().find(|r| r.metric == "cloth_episode_s").unwrap().met(), Some(true));
        assert_eq!(rows.iter().filter(|r| r.target.is_some()).count(), 1);
        assert_eq!(
            cloth_gap(&rows),
            "; its 3000 physics steps took 3.00 s at 1.00 ms each (40.0 solver iterations a step), against 0.80 ms (30.0 iterations) on the bare engine from the states its chunks started in"
        );
        assert_eq!(cloth_gap(&[]), "");
    }

    #[test]
    fn the_fold_joins_the_floor_tasks_only_when_planned() {
        let ids = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let floor = ids(&["safe-open", "drawer-close"]);
        assert_eq!(
            with_cloth(&floor, &ids(&["safe-open", "drawer-close", "clothes-fold"])),
            ids(&["safe-open", "drawer-close", "clothes-fold"])
        );
        assert_eq!(with_cloth(&floor, &ids(&["safe-open", "drawer-close"])), floor);
        // A plan of the fold alone has it as its floor task already: it runs once.
        assert_eq!(with_cloth(&ids(&["clothes-fold"]), &ids(&["clothes-fold"])), ids(&["clothes-fold"]));
    }
}
