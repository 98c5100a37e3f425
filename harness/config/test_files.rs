//! The files the config tests load and write: the checkout, its default config, and scratch
//! configs in the temporary folder.

use std::path::PathBuf;

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The project's default config (`flowbench.yaml`).
pub fn base() -> PathBuf {
    root().join("flowbench.yaml")
}

/// `--set` arguments.
pub fn sets(s: &[&str]) -> Vec<String> {
    s.iter().map(|x| x.to_string()).collect()
}

/// A scratch config holding `text`, named by this process and `tag` (unique among the tests).
pub fn temp_file(tag: &str, text: &str) -> PathBuf {
    let p = std::env::temp_dir().join(format!("flowbench-config-{}-{tag}.yaml", std::process::id()));
    std::fs::write(&p, text).unwrap();
    p
}
