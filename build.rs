//! Embeds the pyenv/system CPython: pyo3 finds libpython through PYO3_PYTHON (or `python3`), and
//! the rpath lets the binary and the test executables load it without LD_LIBRARY_PATH.
use std::process::Command;

fn main() {
    println!("cargo:rerun-if-env-changed=PYO3_PYTHON");
    let python = std::env::var("PYO3_PYTHON").unwrap_or_else(|_| "python3".to_string());
    let out = Command::new(&python).args(["-c", "import sysconfig; print(sysconfig.get_config_var('LIBDIR'))"]).output();
    if let Ok(out) = out {
        let libdir = String::from_utf8_lossy(&out.stdout).trim().to_string();
        if !libdir.is_empty() {
            println!("cargo:rustc-link-arg=-Wl,-rpath,{libdir}");
        }
    }
}
