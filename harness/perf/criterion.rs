//! criterion's estimates (`cargo bench --bench pure --bench plugin`, which `make perf` runs
//! first), read from its folder when they have been run: the pure-Rust parts, and a plugin call,
//! sealed and in process, the sealed one judged against its target.

use std::path::Path;

use super::row::Row;

/// A sealed plugin call's overhead, at most.
pub const PLUGIN_CALL_TARGET_MS: f64 = 2.0;

/// criterion's estimates of the pure-Rust benchmarks (`cargo bench --bench pure`), when they
/// have been run: one CSV row per benchmark with the columns `bench, median_ns, median_low_ns,
/// median_high_ns, mean_ns` (95 % intervals, criterion's own numbers).
pub fn criterion_csv(root: &Path) -> Option<String> {
    let mut rows = Vec::new();
    for group in std::fs::read_dir(root).ok()?.flatten() {
        for bench in std::fs::read_dir(group.path()).ok()?.flatten() {
            let est = bench.path().join("new/estimates.json");
            let Some(v) = std::fs::read_to_string(&est).ok().and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok()) else {
                continue;
            };
            let num = |p: &str| v.pointer(p).and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
            rows.push(format!(
                "{}/{},{:.0},{:.0},{:.0},{:.0}",
                group.file_name().to_string_lossy(),
                bench.file_name().to_string_lossy(),
                num("/median/point_estimate"),
                num("/median/confidence_interval/lower_bound"),
                num("/median/confidence_interval/upper_bound"),
                num("/mean/point_estimate")
            ));
        }
    }
    rows.sort();
    (!rows.is_empty()).then(|| format!("bench,median_ns,median_low_ns,median_high_ns,mean_ns\n{}\n", rows.join("\n")))
}

/// The sealed plugin call's median from criterion's estimates (`criterion_csv`), as a row
/// against its target, when `cargo bench --bench plugin` has run.
pub fn plugin_row(criterion: &str) -> Option<Row> {
    let ns: f64 = criterion.lines().find_map(|l| l.strip_prefix("plugin/sealed,"))?.split(',').next()?.parse().ok()?;
    Some(Row::new("plugin_call_ms.sealed", None, ns / 1e6, "ms").target("<=", PLUGIN_CALL_TARGET_MS))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plugin_call_is_read_from_criterion_when_it_ran() {
        let text = "bench,median_ns,median_low_ns,median_high_ns,mean_ns\nobserve/fps_2048,14910890,1,2,3\nplugin/in_process,400000,1,2,3\nplugin/sealed,2500000,1,2,3\n";
        let row = plugin_row(text).unwrap();
        assert_eq!((row.metric.as_str(), row.value, row.met()), ("plugin_call_ms.sealed", 2.5, Some(false)));
        assert_eq!(plugin_row("bench,median_ns\nobserve/fps_2048,1,1,1,1\n"), None);
    }
}
