//! One row of perf.csv, the target it is judged against, and the CSV itself.

use std::fmt::Write as _;

/// The CSV's columns, in order; never reordered, only appended to.
pub const CSV_COLUMNS: [&str; 6] = ["metric", "jobs", "value", "unit", "target", "met"];

/// One CSV row.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub metric: String,
    pub jobs: Option<u32>,
    pub value: f64,
    pub unit: &'static str,
    /// `(comparison, bound)`: `("<=", 90.0)`.
    pub target: Option<(&'static str, f64)>,
}

impl Row {
    pub fn new(metric: impl Into<String>, jobs: Option<u32>, value: f64, unit: &'static str) -> Self {
        Self { metric: metric.into(), jobs, value, unit, target: None }
    }

    pub fn target(mut self, cmp: &'static str, bound: f64) -> Self {
        self.target = Some((cmp, bound));
        self
    }

    pub fn met(&self) -> Option<bool> {
        self.target.map(|(cmp, b)| if cmp == "<=" { self.value <= b } else { self.value >= b })
    }
}

/// perf.csv: the columns, then one line per row (a row without a target leaves `target` and `met`
/// empty).
pub fn csv(rows: &[Row]) -> String {
    let mut out = CSV_COLUMNS.join(",") + "\n";
    for r in rows {
        let target = r.target.map(|(c, b)| format!("{c}{b}")).unwrap_or_default();
        let met = r.met().map(|m| m.to_string()).unwrap_or_default();
        let jobs = r.jobs.map(|j| j.to_string()).unwrap_or_default();
        let _ = writeln!(out, "{},{jobs},{:.4},{},{target},{met}", r.metric, r.value, r.unit);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_columns_are_stable_and_targets_judged() {
        let rows = vec![Row::new("wall_s", Some(2), 80.0, "s").target("<=", 90.0), Row::new("speedup", None, 1.5, "x").target(">=", 1.8)];
        let text = csv(&rows);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "metric,jobs,value,unit,target,met");
        assert_eq!(lines[1], "wall_s,2,80.0000,s,<=90,true");
        assert_eq!(lines[2], "speedup,,1.5000,x,>=1.8,false");
    }
}
