//! What a run leaves behind, below both `run` (which writes it) and `report` (which reads it):
//! the episode record, the run directory and its store, and the provenance of a run.

pub mod memory;
pub mod npz;
pub mod provenance;
pub mod record;
pub mod store;
