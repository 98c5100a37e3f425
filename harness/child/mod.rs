//! The processes the harness starts: a run's workers (`run::supervisor`), the Ray driver
//! (`run::ray`), a sealed plugin's Python (`flow::sealed_process`), export's workers
//! (`dataset::export`) and the template pre-pass (`sim::mujoco::prepass`). Each is tied to the
//! thread that starts it, so that no child outlives the harness; its stderr is relayed and its
//! last lines kept; its end is described in words; the CPU time it and the harness's own process
//! used, and one child's peak memory, are read (`usage.rs`). The bottom layer: it uses nothing of
//! the crate, so every layer that starts a process can use it.

mod exit;
mod stderr;
mod tie;
mod usage;

pub use exit::describe_exit;
pub use stderr::{relay_stderr, StderrTail, KEPT_LINES};
pub use tie::{die_with_parent, die_with_spawner};
pub use usage::{children_cpu_s, own_cpu_s, wait_with_peak_rss};
