//! spec layer.
pub mod seed;
