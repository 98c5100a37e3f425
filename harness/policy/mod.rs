//! policy layer.
