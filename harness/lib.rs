//! flowbench: a benchmark harness for robot-manipulation policies driven by predicted 3D flow.
//!
//! Layers, from the bottom up, each importing only layers below it (`layers.rs` holds the table
//! and tests it): `child` (the processes the harness starts) → `spec` → `scene`/`sim`/`observe` →
//! `flow`/`policy`/`control`/`judge`/`video` → `grasp` → `config` → `results` → `episode` (one
//! episode) → `run` (the driver)/`report` → `perf` (the benchmark) → `dataset`.
//! docs/architecture.md has the pipeline, docs/conventions.md the binding conventions.

pub mod child;
pub mod config;
pub mod control;
pub mod dataset;
#[cfg(test)]
mod doc_paths;
pub mod episode;
pub mod flow;
pub mod grasp;
pub mod judge;
#[cfg(test)]
mod layers;
pub mod observe;
pub mod perf;
pub mod policy;
pub mod report;
pub mod results;
pub mod run;
pub mod scene;
pub mod sim;
pub mod spec;
pub mod video;
