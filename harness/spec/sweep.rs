//! A sweep file (`flowbench sweep`): a name, an optional `base` override tree, and a `grid` of
//! dotted config keys and/or a list of `variants`, expanded into labelled points. Each point is
//! resolved into an ordinary run config, and every one is checked before any episode runs.

use std::fmt;
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

use serde::de::{Deserialize, Deserializer, MapAccess, Visitor};
use serde_json::Value;

use super::load::{read, SpecError};
use super::words::{count, one_line};
use super::yaml::describe_yaml_error;

/// A YAML mapping with its order kept: the grid's first key varies slowest and labels read in
/// the file's order (serde_json's map would sort the keys).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Ordered<V>(pub Vec<(String, V)>);

impl<'de, V: Deserialize<'de>> Deserialize<'de> for Ordered<V> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Entries<V>(PhantomData<V>);
        impl<'de, V: Deserialize<'de>> Visitor<'de> for Entries<V> {
            type Value = Ordered<V>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a mapping of dotted config keys")
            }
            fn visit_map<M: MapAccess<'de>>(self, mut m: M) -> Result<Ordered<V>, M::Error> {
                let mut out = Vec::new();
                while let Some((k, v)) = m.next_entry::<String, V>()? {
                    out.push((k, v));
                }
                Ok(Ordered(out))
            }
            fn visit_unit<E>(self) -> Result<Ordered<V>, E> {
                Ok(Ordered(Vec::new()))
            }
        }
        d.deserialize_map(Entries(PhantomData))
    }
}

#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Names the default output directory, `results/sweeps/<name>/`.
    pub name: String,
    /// A config override tree applied to every point (like `--config`).
    #[serde(default)]
    pub base: Option<Value>,
    /// Dotted key → values; the points are their cartesian product.
    #[serde(default)]
    pub grid: Option<Ordered<Vec<Value>>>,
    /// Named points; crossed with the grid when both are given.
    #[serde(default)]
    pub variants: Option<Vec<Variant>>,
}

#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variant {
    pub label: String,
    /// Dotted key → value.
    #[serde(default)]
    pub set: Ordered<Value>,
}

/// One point of a sweep, before its config is resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Its directory name under the sweep's output: the variant's label and/or `key=value` of
    /// each grid key, joined by commas.
    pub label: String,
    pub variant: Option<String>,
    /// The grid's value of each grid key, in the file's order.
    pub grid: Vec<(String, Value)>,
    /// Every key the point sets (the variant's, then the grid's), as `key=JSON`.
    pub sets: Vec<String>,
}

/// A loaded, expanded sweep file.
#[derive(Debug, Clone)]
pub struct Sweep {
    pub file: SweepFile,
    pub path: PathBuf,
    pub points: Vec<Point>,
}

impl Sweep {
    /// The grid's keys, in the file's order.
    pub fn grid_keys(&self) -> Vec<String> {
        self.file.grid.as_ref().map(|g| g.0.iter().map(|(k, _)| k.clone()).collect()).unwrap_or_default()
    }

    pub fn has_variants(&self) -> bool {
        self.file.variants.is_some()
    }
}

/// Reads, parses and expands a sweep file; its points' configs are checked by `config::sweep::resolve_points`.
pub fn load_sweep(path: &Path) -> Result<Sweep, SpecError> {
    let text = read(path)?;
    parse_sweep(&text, path)
}

/// Parses and expands sweep-file text; `path` names it in errors.
pub fn parse_sweep(text: &str, path: &Path) -> Result<Sweep, SpecError> {
    let file: SweepFile = serde_saphyr::from_str(text)
        .map_err(|e| SpecError::Parse { path: path.to_path_buf(), message: describe_yaml_error::<SweepFile>(&e, text) })?;
    let points = expand(&file).map_err(|(field, reason)| SpecError::Invalid { path: path.to_path_buf(), field, reason })?;
    Ok(Sweep { file, path: path.to_path_buf(), points })
}

/// A label or name that is safe as one directory name.
fn is_safe_name(s: &str) -> bool {
    !s.is_empty() && s != "." && s != ".." && s.chars().all(|c| c.is_ascii_alphanumeric() || "-_.=+".contains(c))
}

/// A value as a label shows it: strings bare, anything else as compact JSON.
pub fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// A value made safe for a directory name: characters other than letters, digits and `-_.=+`
/// become `_`.
fn label_value(v: &Value) -> String {
    value_text(v).chars().map(|c| if c.is_ascii_alphanumeric() || "-_.=+".contains(c) { c } else { '_' }).collect()
}

/// The shortest name of each grid key in labels: its last segment, or the whole key when two
/// keys end the same way.
pub fn short_keys(keys: &[&str]) -> Vec<String> {
    let last = |k: &str| k.rsplit('.').next().unwrap_or(k).to_string();
    keys.iter().map(|k| if keys.iter().filter(|o| last(o) == last(k)).count() > 1 { k.to_string() } else { last(k) }).collect()
}

/// Whether two dotted keys name the same knob or one contains the other.
pub fn keys_overlap(a: &str, b: &str) -> bool {
    let (a, b) = (format!("{a}."), format!("{b}."));
    a.starts_with(&b) || b.starts_with(&a)
}

/// One point's setting as the config loader's `--set` takes it.
pub fn set_text(key: &str, v: &Value) -> String {
    format!("{key}={v}")
}

/// The most points a sweep may have: a grid's product grows fast (ten keys of ten values are
/// 10^10 points), and one past any run's reach is refused before it is expanded.
pub const MAX_POINTS: usize = 10_000;

/// The points, as (dotted field, reason) on a rule broken: variants in order, each crossed with
/// the grid's cartesian product (its first key slowest).
fn expand(file: &SweepFile) -> Result<Vec<Point>, (String, String)> {
    if !is_safe_name(&file.name) {
        return Err(("name".into(), format!("`{}` must be a directory name (letters, digits, `-_.=+`)", one_line(&file.name))));
    }
    let grid = file.grid.clone().unwrap_or_default().0;
    if file.grid.is_none() && file.variants.is_none() {
        return Err(("grid".into(), "a sweep needs a `grid`, `variants`, or both".into()));
    }
    for (i, (key, values)) in grid.iter().enumerate() {
        if values.is_empty() {
            return Err((format!("grid.{}", one_line(key)), "needs at least one value".into()));
        }
        if let Some((other, _)) = grid[..i].iter().find(|(o, _)| keys_overlap(o, key)) {
            return Err((format!("grid.{}", one_line(key)), format!("overlaps the grid key `{}`", one_line(other))));
        }
    }
    let variant_count = file.variants.as_ref().map_or(1, Vec::len);
    let total = grid.iter().try_fold(variant_count, |n, (_, values)| n.checked_mul(values.len())).filter(|&n| n <= MAX_POINTS);
    if total.is_none() {
        let sizes: Vec<String> = grid.iter().map(|(_, v)| v.len().to_string()).collect();
        return Err((
            "grid".into(),
            format!("{} × {} values make more than {MAX_POINTS} points", count(variant_count as u64, "variant"), sizes.join(" × ")),
        ));
    }
    let keys: Vec<&str> = grid.iter().map(|(k, _)| k.as_str()).collect();
    let short = short_keys(&keys);
    // The cartesian product, odometer-style: the last key turns fastest.
    let mut combos: Vec<Vec<(String, Value)>> = vec![Vec::new()];
    for (key, values) in &grid {
        combos =
            combos.into_iter().flat_map(|c| values.iter().map(move |v| [c.clone(), vec![(key.clone(), v.clone())]].concat())).collect();
    }
    let variants: Vec<Option<&Variant>> = match &file.variants {
        None => vec![None],
        Some(vs) if vs.is_empty() => return Err(("variants".into(), "needs at least one variant".into())),
        Some(vs) => vs.iter().map(Some).collect(),
    };
    let mut points = Vec::new();
    for (vi, variant) in variants.iter().enumerate() {
        if let Some(v) = variant {
            if !is_safe_name(&v.label) {
                return Err((
                    format!("variants[{vi}].label"),
                    format!("`{}` must be a directory name (letters, digits, `-_.=+`)", one_line(&v.label)),
                ));
            }
            for (key, _) in &v.set.0 {
                if let Some(g) = keys.iter().find(|g| keys_overlap(g, key)) {
                    return Err((format!("variants[{vi}].set.{}", one_line(key)), format!("overlaps the grid key `{}`", one_line(g))));
                }
            }
        }
        for combo in &combos {
            let mut parts: Vec<String> = variant.map(|v| v.label.clone()).into_iter().collect();
            parts.extend(combo.iter().zip(&short).map(|((_, v), k)| format!("{k}={}", label_value(v))));
            let mut sets: Vec<String> = variant.map(|v| v.set.0.iter().map(|(k, x)| set_text(k, x)).collect()).unwrap_or_default();
            sets.extend(combo.iter().map(|(k, v)| set_text(k, v)));
            points.push(Point { label: parts.join(","), variant: variant.map(|v| v.label.clone()), grid: combo.clone(), sets });
        }
    }
    let mut seen = std::collections::BTreeSet::new();
    for p in &points {
        if !seen.insert(p.label.as_str()) {
            return Err(("variants".into(), format!("two points share the label `{}`; labels must be unique", one_line(&p.label))));
        }
    }
    Ok(points)
}

/// Every sweep file the project ships (`sweeps/*.yaml`), sorted, for the tests that check them
/// all: a new sweep is checked without being named anywhere.
#[cfg(test)]
pub(crate) fn shipped_sweep_files() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("sweeps");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("a readable sweeps/ entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "yaml"))
        .collect();
    files.sort();
    files
}

#[cfg(test)]
mod tests {
    use super::*;

    fn root() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
    }

    fn parse(text: &str) -> Result<Sweep, SpecError> {
        parse_sweep(text, Path::new("sweeps/t.yaml"))
    }

    fn labels(s: &Sweep) -> Vec<&str> {
        s.points.iter().map(|p| p.label.as_str()).collect()
    }

    #[test]
    fn grid_is_the_cartesian_product_in_file_order() {
        let s = parse("name: t\ngrid:\n  policy.plan_step: [3, 1]\n  policy.beta: [0.1, 1]\n  run.model: [oracle]\n").unwrap();
        assert_eq!(
            labels(&s),
            [
                "plan_step=3,beta=0.1,model=oracle",
                "plan_step=3,beta=1,model=oracle",
                "plan_step=1,beta=0.1,model=oracle",
                "plan_step=1,beta=1,model=oracle"
            ]
        );
        assert_eq!(s.points[1].sets, ["policy.plan_step=3", "policy.beta=1", "run.model=\"oracle\""]);
        assert_eq!(s.grid_keys(), ["policy.plan_step", "policy.beta", "run.model"]);
    }

    #[test]
    fn variants_cross_the_grid_and_labels_are_directory_names() {
        let s = parse(
            "name: t\nvariants:\n  - {label: full}\n  - {label: no-hma, set: {observe.remove_robot: false}}\n\
             grid:\n  run.model: ['noisy:sigma=2', oracle]\n",
        )
        .unwrap();
        assert_eq!(labels(&s), ["full,model=noisy_sigma=2", "full,model=oracle", "no-hma,model=noisy_sigma=2", "no-hma,model=oracle"]);
        assert_eq!(s.points[2].sets, ["observe.remove_robot=false", "run.model=\"noisy:sigma=2\""]);
        assert_eq!(s.points[2].variant.as_deref(), Some("no-hma"));
        // Keys that end the same way keep their whole name.
        let s = parse("name: t\ngrid:\n  a.x: [1]\n  b.x: [2]\n  c.y: [3]\n").unwrap();
        assert_eq!(labels(&s), ["a.x=1,b.x=2,y=3"]);
    }

    fn big_grid(keys: usize, values: usize) -> String {
        let list = format!("[{}]", (0..values).map(|v| v.to_string()).collect::<Vec<_>>().join(", "));
        format!("name: t\ngrid:\n{}", (0..keys).map(|k| format!("  k{k}.x: {list}\n")).collect::<String>())
    }

    #[test]
    fn bad_files_name_the_field() {
        for (text, expect) in [
            ("name: t\n", "grid: a sweep needs a `grid`, `variants`, or both"),
            ("name: t\ngrid: {policy.beta: []}\n", "grid.policy.beta: needs at least one value"),
            ("name: t\ngrid: {policy: [1], policy.beta: [2]}\n", "grid.policy.beta: overlaps the grid key `policy`"),
            ("name: t\nvariants: [{label: a}, {label: a}]\n", "two points share the label `a`"),
            ("name: t\nvariants: [{label: 'a/b'}]\n", "variants[0].label: `a/b` must be a directory name"),
            ("name: t\nvariants: [{label: a, set: {policy.beta: 1}}]\ngrid: {policy.beta: [2]}\n", "variants[0].set.policy.beta: overlaps"),
            ("name: ../t\ngrid: {policy.beta: [2]}\n", "name: `../t` must be a directory name"),
            ("name: t\ngird: {policy.beta: [2]}\n", "unknown field `gird`"),
            // Found writing the generated grids (sweep_fuzz.rs): twenty keys of ten values would
            // have been expanded to their 10^20 points, until the machine's memory ran out.
            (big_grid(20, 10).as_str(), "grid: 1 variant × 10 × 10"),
        ] {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.contains(expect), "{text:?}: {e}");
            assert!(e.ends_with("sweeps/t.yaml"), "{e}");
        }
    }

    #[test]
    fn shipped_sweeps_parse() {
        let files = shipped_sweep_files();
        assert!(files.len() >= 6, "{files:?}");
        for path in files {
            let s = load_sweep(&path).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(s.file.name, path.file_stem().unwrap().to_string_lossy(), "{}", path.display());
        }
        assert_eq!(load_sweep(&root().join("sweeps/noise-curve.yaml")).unwrap().points.len(), 6);
    }
}
