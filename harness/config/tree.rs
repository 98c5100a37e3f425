//! The config as a tree of values, before it is typed: read from YAML, merged file over file,
//! walked by dotted field, and the field a typed parse fails at found again.

use std::path::Path;

use serde_json::Value;

use super::Config;
use crate::spec::load::{read, SpecError};
use crate::spec::yaml::{describe_yaml_error, field_at};

pub(super) fn read_yaml_value(path: &Path) -> Result<Value, SpecError> {
    let text = read(path)?;
    serde_saphyr::from_str(&text)
        .map_err(|e| SpecError::Parse { path: path.to_path_buf(), message: describe_yaml_error::<Value>(&e, &text) })
}

/// Deep merge: maps merge key by key, anything else replaces.
pub(super) fn merge(base: &mut Value, over: Value) {
    match (base, over) {
        (Value::Object(b), Value::Object(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

/// `control.kp[3]` → [control, kp, 3].
pub(super) fn split_field(field: &str) -> Vec<String> {
    field.replace('[', ".").replace(']', "").split('.').filter(|s| !s.is_empty()).map(str::to_string).collect()
}

/// Whether `tree` sets the value at `segs` (or replaces one of its ancestors).
pub(super) fn touches(tree: &Value, segs: &[String]) -> bool {
    let mut v = tree;
    for seg in segs {
        v = match v {
            Value::Object(map) => match map.get(seg) {
                Some(x) => x,
                None => return false,
            },
            Value::Array(items) => match seg.parse::<usize>().ok().and_then(|i| items.get(i)) {
                Some(x) => x,
                None => return true,
            },
            _ => return true,
        };
    }
    true
}

/// Finds the dotted field a typed parse of `tree` fails at, by re-reading it as YAML (whose
/// errors carry a location). Returns (field, the parser's message without the location).
pub(super) fn locate_in_tree(tree: &Value) -> Option<(Option<String>, String)> {
    let yaml = serde_saphyr::to_string(tree).ok()?;
    let err = serde_saphyr::from_str::<Config>(&yaml).err()?;
    let loc = err.location()?;
    let msg = err.without_snippet().to_string();
    let msg = match msg.rfind(" at line ") {
        Some(at) => msg[..at].to_string(),
        None => msg,
    };
    let field = field_at::<Config>(&yaml, loc.line(), loc.column(), &msg);
    Some((field, msg))
}
