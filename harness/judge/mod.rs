//! judge layer.
