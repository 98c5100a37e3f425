//! `--set key.path=value`: one override applied to the resolved tree, whose key must already
//! exist (a typo cannot pass silently).

use serde_json::Value;

use crate::spec::field::FieldError;
use crate::spec::words::one_line;

/// Applies one `key.path=value` to the tree (the value is YAML: `1`, `false`, `[1, 2]`,
/// `noisy:sigma=2`). The error's field is the key as written.
pub(super) fn apply_set(tree: &mut Value, arg: &str) -> Result<(), FieldError> {
    // As typed, but on one line: a newline in an argument would break the message in two.
    let shown = one_line(arg);
    let Some((key, raw)) = arg.split_once('=') else {
        return Err(FieldError::new(shown.clone(), format!("--set {shown}: expected key.path=value")));
    };
    let key = key.trim();
    let field = one_line(key);
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(FieldError::new(field, format!("--set {shown}: the key must be a dotted path such as policy.beta")));
    }
    let slot =
        slot_at(tree, key).map_err(|reason| FieldError::new(field.clone(), format!("--set {shown}: {}", one_line(&reason.to_string()))))?;
    let value: Value = serde_saphyr::from_str(raw).map_err(|e| {
        FieldError::new(field.clone(), format!("--set {shown}: the value is not YAML: {}", one_line(&e.without_snippet().to_string())))
    })?;
    // A string knob takes the text as written: `run.model=null` is the null model.
    *slot = match (&*slot, value) {
        (Value::String(_), Value::Null | Value::Bool(_) | Value::Number(_)) => Value::String(raw.trim().to_string()),
        (_, v) => v,
    };
    Ok(())
}

/// Why a dotted key names no value of the tree; `here` is the part of the key walked so far.
#[derive(Debug, thiserror::Error)]
enum MissingSlot {
    #[error("no key `{seg}` in {here} of the config tree (known: {known})")]
    NoKey { seg: String, here: String, known: String },
    #[error("{here} is a list of {len}; `{seg}` is not an index into it")]
    NotAnIndex { seg: String, here: String, len: usize },
    #[error("{here} is a value, it has no key `{seg}`")]
    NotATree { seg: String, here: String },
}

/// The value at the dotted `key` (list items by index), or why there is none.
fn slot_at<'v>(tree: &'v mut Value, key: &str) -> Result<&'v mut Value, MissingSlot> {
    let mut slot = tree;
    let mut walked: Vec<&str> = Vec::new();
    for seg in key.split('.') {
        let here = if walked.is_empty() { "the top level".to_string() } else { format!("`{}`", walked.join(".")) };
        slot = match slot {
            Value::Object(map) => {
                let mut known: Vec<&str> = map.keys().map(String::as_str).collect();
                known.sort_unstable();
                let known = known.join(", ");
                map.get_mut(seg).ok_or_else(|| MissingSlot::NoKey { seg: seg.into(), here, known })?
            }
            Value::Array(items) => {
                let len = items.len();
                seg.parse::<usize>().ok().and_then(|i| items.get_mut(i)).ok_or_else(|| MissingSlot::NotAnIndex {
                    seg: seg.into(),
                    here,
                    len,
                })?
            }
            _ => return Err(MissingSlot::NotATree { seg: seg.into(), here }),
        };
        walked.push(seg);
    }
    Ok(slot)
}
