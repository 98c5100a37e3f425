//! run layer.
