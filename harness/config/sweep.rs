//! A sweep's points resolved into run configs: flowbench.yaml, the overlay, the sweep's `base`,
//! the command line's `--set`s, then each point's own keys, every one typed and validated before
//! any episode runs (the sweep file itself is `spec::sweep`).

use std::path::Path;

use serde_json::Value;

use super::load::load_config;
use super::Config;
use crate::spec::load::SpecError;
use crate::spec::sweep::{keys_overlap, set_text, Point, Sweep};

/// A point with its typed config and resolved tree (what `config.json` holds).
#[derive(Debug, Clone)]
pub struct ResolvedPoint {
    pub point: Point,
    pub cfg: Config,
    pub resolved: Value,
}

/// `base` as `key=JSON` sets: followed down while both it and the config tree are maps, so a
/// partial section overrides only the keys it names, and a whole value (a model map over the
/// string `oracle`) replaces the knob.
fn base_sets(base: &Value, defaults: &Value, prefix: &str, out: &mut Vec<String>) {
    match (base, defaults) {
        (Value::Object(b), Value::Object(d)) => {
            for (k, v) in b {
                let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                base_sets(v, d.get(k).unwrap_or(&Value::Null), &key, out);
            }
        }
        (v, _) => out.push(set_text(prefix, v)),
    }
}

/// The dotted keys a `--set` list names.
fn set_keys(sets: &[String]) -> Vec<&str> {
    sets.iter().map(|s| s.split_once('=').map_or(s.as_str(), |(k, _)| k).trim()).collect()
}

/// A point's config error, retold against the sweep file: the point and the key it names
/// (`--set` in the config loader's words is the sweep's own setting here).
fn point_error(sweep: &Path, label: &str, e: SpecError) -> SpecError {
    let (field, reason) = match e {
        SpecError::Invalid { field, reason, .. } => (field, reason.replace("--set ", "")),
        SpecError::Parse { message, .. } => ("config".to_string(), message),
        read @ SpecError::Read { .. } => return read,
        flag @ SpecError::Flag { .. } => return flag,
    };
    SpecError::Invalid { path: sweep.to_path_buf(), field, reason: format!("point `{label}`: {reason}") }
}

/// Every point's config: `base_config` (flowbench.yaml), the `overlay` file, the sweep's `base`,
/// `cli_sets`, then the point's own keys. Each is typed and validated, so an unknown key or a bad
/// value fails here, naming the sweep file, the point and the key, before anything runs. A
/// `cli_sets` key that is also swept is refused: it would make the points equal.
pub fn resolve_points(
    sweep: &Sweep,
    base_config: &Path,
    overlay: Option<&Path>,
    cli_sets: &[String],
) -> Result<Vec<ResolvedPoint>, SpecError> {
    let (_, defaults) = load_config(base_config, overlay, cli_sets)?;
    let mut common = Vec::new();
    match &sweep.file.base {
        None | Some(Value::Null) => {}
        Some(base @ Value::Object(_)) => base_sets(base, &defaults, "", &mut common),
        Some(_) => {
            return Err(SpecError::Invalid {
                path: sweep.path.clone(),
                field: "base".into(),
                reason: "must be a mapping of config sections".into(),
            })
        }
    }
    load_config(base_config, overlay, &[common.clone(), cli_sets.to_vec()].concat()).map_err(|e| point_error(&sweep.path, "base", e))?;
    common.extend(cli_sets.iter().cloned());
    let mut out = Vec::new();
    for point in &sweep.points {
        for key in set_keys(&point.sets) {
            if let Some(cli) = set_keys(cli_sets).into_iter().find(|c| keys_overlap(c, key)) {
                return Err(SpecError::Invalid {
                    path: sweep.path.clone(),
                    field: key.to_string(),
                    reason: format!("point `{}`: swept here, so it cannot also be set on the command line (`{cli}`)", point.label),
                });
            }
        }
        let sets = [common.clone(), point.sets.clone()].concat();
        let (cfg, resolved) = load_config(base_config, overlay, &sets).map_err(|e| point_error(&sweep.path, &point.label, e))?;
        out.push(ResolvedPoint { point: point.clone(), cfg, resolved });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    use crate::spec::sweep::{load_sweep, parse_sweep};

    fn root() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
    }

    fn parse(text: &str) -> Result<Sweep, SpecError> {
        parse_sweep(text, Path::new("sweeps/t.yaml"))
    }

    fn resolve(text: &str, cli: &[&str]) -> Result<Vec<ResolvedPoint>, SpecError> {
        let cli: Vec<String> = cli.iter().map(|s| s.to_string()).collect();
        resolve_points(&parse(text).unwrap(), &root().join("flowbench.yaml"), None, &cli)
    }

    #[test]
    fn points_resolve_base_then_command_line_then_their_own_keys() {
        let pts = resolve(
            "name: t\nbase:\n  run: {trials: 5, model: {kind: noisy, sigma: 1}}\n  policy: {beta: 0.5}\n\
             grid:\n  run.model.sigma: [0.5, 2]\n  policy.short_rule: [true, false]\n",
            &["run.trials=2"],
        )
        .unwrap();
        assert_eq!(pts.len(), 4);
        assert_eq!(pts[0].point.label, "sigma=0.5,short_rule=true");
        for p in &pts {
            // --trials beats the base; the base's beta stays; the other keys keep flowbench.yaml's.
            assert_eq!(p.cfg.run.trials, 2);
            assert_eq!(p.cfg.policy.beta, 0.5);
            assert_eq!(p.cfg.policy.plan_step, 3);
        }
        assert_eq!(pts[3].cfg.run.model.label(), "noisy:sigma=2");
        assert!(!pts[3].cfg.policy.short_rule);
        assert_eq!(pts[0].resolved["run"]["trials"], 2);
    }

    #[test]
    fn unknown_keys_and_bad_values_name_the_point_and_the_key() {
        let e = resolve("name: t\nvariants:\n  - {label: ok, set: {policy.beta: 1}}\n  - {label: typo, set: {policy.betta: 1}}\n", &[])
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("policy.betta: point `typo`: policy.betta=1: no key `betta`"), "{e}");
        assert!(e.ends_with("sweeps/t.yaml"), "{e}");
        let e = resolve("name: t\ngrid: {control.limit_scale: [0.5, 3]}\n", &[]).unwrap_err().to_string();
        assert!(e.contains("control.limit_scale: point `limit_scale=3`: must be in (0, 1]"), "{e}");
        let e = resolve("name: t\nbase: {policy: {bta: 1}}\ngrid: {policy.beta: [1]}\n", &[]).unwrap_err().to_string();
        assert!(e.contains("policy.bta: point `base`"), "{e}");
        let e = resolve("name: t\ngrid: {policy.beta: [1]}\n", &["policy.beta=2"]).unwrap_err().to_string();
        assert!(e.contains("cannot also be set on the command line (`policy.beta`)"), "{e}");
    }

    #[test]
    fn shipped_sweeps_resolve_every_point() {
        for path in crate::spec::sweep::shipped_sweep_files() {
            let s = load_sweep(&path).unwrap_or_else(|e| panic!("{e}"));
            resolve_points(&s, &root().join("flowbench.yaml"), None, &[]).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        }
    }
}
