//! Running episodes: the episode loop, the runner over tasks × trials, and the results store.

pub mod record;
