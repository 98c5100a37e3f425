//! report layer.

pub mod stats;
