//! flowbench: a benchmark harness for robot-manipulation policies driven by predicted 3D flow.
//!
//! Layers, from the bottom up (dependencies are meant to point downward only; docs/architecture.md
//! lists the imports that do not yet):
//! `spec` → `scene`/`sim`/`observe` → `flow`/`policy`/`control`/`judge`/`video` → `run`; `report`
//! reads results only. docs/architecture.md has the pipeline, docs/conventions.md the binding
//! conventions.

pub mod config;
pub mod control;
pub mod dataset;
pub mod flow;
pub mod judge;
#[cfg(test)]
mod layers;
pub mod observe;
pub mod policy;
pub mod report;
pub mod results;
pub mod run;
pub mod scene;
pub mod sim;
pub mod spec;
pub mod video;
