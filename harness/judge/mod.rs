//! Judging: the paper's success criteria with their continuous measures, and the failure labels.

pub mod criteria;
pub mod failure;
