//! Which flow model a run uses: the `run.model` knob, written as a string (`oracle`,
//! `noisy:sigma=2,bias_deg=10`, `python:PATH_OR_MODULE:Class`, `server:http://127.0.0.1:PORT`) or
//! as a map for nested models (`{kind: noisy, sigma: 2, base: {kind: python, path: …, class: …}}`).

use std::collections::BTreeMap;
use std::fmt;

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use serde_json::{Map, Value};

pub use super::noise::{NoiseParam, NoiseParams, NOISE_KEYS, NOISE_PARAMS};

/// One built-in model kind: the parser takes its fields and its string form from here, and
/// `flowbench models` prints this table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModelKind {
    pub kind: &'static str,
    /// The string form (`--model`), `None` for a kind written only as a map.
    pub string_form: Option<&'static str>,
    /// The fields of the map form besides `kind`.
    pub fields: &'static [&'static str],
    /// Whether it reads simulator state ([`ModelSpec::privileged`]).
    pub privileged: bool,
    pub about: &'static str,
}

/// Every model kind, in documentation order (docs/models.md).
pub const MODEL_KINDS: [ModelKind; 7] = [
    ModelKind {
        kind: "oracle",
        string_form: Some("oracle"),
        fields: &[],
        privileged: true,
        about: "the ground-truth motion of the task's part: the reference ceiling",
    },
    ModelKind { kind: "null", string_form: Some("null"), fields: &[], privileged: false, about: "every point stays put: the floor" },
    ModelKind {
        kind: "reversed",
        string_form: Some("reversed"),
        fields: &[],
        privileged: true,
        about: "the oracle's motion backwards: a model that gets the direction wrong",
    },
    ModelKind {
        kind: "noisy",
        string_form: Some("noisy:KEY=VALUE,…"),
        fields: &["sigma", "bias_deg", "scale", "leak_deg", "outlier_frac", "outlier_cm", "drop_frac", "base"],
        privileged: true,
        about: "the flow error model around `base` (the oracle unless given; privileged as its base is)",
    },
    ModelKind {
        kind: "baseline",
        string_form: Some("baseline or baseline:WEIGHTS.npz"),
        fields: &["weights"],
        privileged: false,
        about: "the ScaleFlow-style learned baseline (models/scaleflow/), a sealed plugin; the committed full weights unless given",
    },
    ModelKind {
        kind: "python",
        string_form: Some("python:PATH.py:Class or python:package.module:Class"),
        fields: &["path", "module", "class", "kwargs"],
        privileged: false,
        about: "a plugin class, sealed in its own process (flow.isolation), in flowbench's venv or flow.sealed_python",
    },
    ModelKind {
        kind: "server",
        string_form: Some("server:http://HOST:PORT"),
        fields: &["url"],
        privileged: false,
        about: "a model server speaking flowbench's HTTP protocol, named as its handshake declares",
    },
];

/// The string forms, for messages.
fn string_forms() -> String {
    MODEL_KINDS.iter().filter_map(|k| k.string_form).collect::<Vec<_>>().join(", ")
}

/// The kind names, for messages.
fn kind_names() -> String {
    MODEL_KINDS.iter().map(|k| k.kind).collect::<Vec<_>>().join(", ")
}

/// The kind `kind` of the table.
pub fn model_kind(kind: &str) -> Option<&'static ModelKind> {
    MODEL_KINDS.iter().find(|k| k.kind == kind)
}

/// Why a `run.model` value names no model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelSpecError {
    #[error("unknown model `{0}` (models: {forms}; `flowbench models` lists them)", forms = string_forms())]
    UnknownModel(String),
    #[error("unknown model kind `{0}` ({kinds}; `flowbench models` lists them)", kinds = kind_names())]
    UnknownKind(String),
    #[error("model `{kind}` takes no arguments, got `{text}`")]
    TakesNoArguments { kind: String, text: String },
    #[error("a model is a string (e.g. `oracle`, `noisy:sigma=2`) or a map with `kind`")]
    NotAModel,
    #[error("a model map needs `kind` ({kinds})", kinds = kind_names())]
    NoKind,
    #[error("model kind `{kind}` has no field `{field}` (fields: {allowed})")]
    UnknownField { kind: String, field: String, allowed: String },
    #[error("model kind `{kind}` needs `{key}` (a string)")]
    NeedsString { kind: String, key: &'static str },
    #[error("unknown noisy parameter `{0}` (known: {known})", known = NOISE_KEYS.join(", "))]
    UnknownNoiseParameter(String),
    #[error("noisy parameter `{0}` is not key=value")]
    NotKeyValue(String),
    #[error("noisy parameter `{key}` is not a number: `{value}`")]
    NotANumber { key: String, value: String },
    #[error("noisy parameter `{0}` must be a number")]
    NoiseNotNumber(&'static str),
    #[error("noisy parameter `{key}` must be finite, got {value}")]
    NoiseNotFinite { key: &'static str, value: f64 },
    #[error("noisy parameters `sigma` and `outlier_cm` must be >= 0")]
    NoiseNegative,
    #[error("noisy parameter `{key}` must be in [0, 1], got {value}")]
    NoiseNotFraction { key: &'static str, value: f64 },
    #[error("base: {0}")]
    Base(Box<ModelSpecError>),
    #[error("`{0}` must be python:PATH_OR_MODULE:Class (e.g. python:my_model.py:MyModel)")]
    PythonForm(String),
    #[error("a python model needs both a file or module and a class name")]
    PythonIncomplete,
    #[error("model kind `python` needs exactly one of `path` (a .py file) or `module`")]
    PythonTarget,
    #[error("`{0}` is not a Python class name")]
    NotAClassName(String),
    #[error("`kwargs` must be a map of keyword arguments")]
    Kwargs,
    #[error("`baseline:` needs a weights file after the colon (e.g. baseline:models/scaleflow/weights/no-hma/weights.npz)")]
    BaselineWeights,
    #[error("a model server is named by an http:// URL, got `{0}`")]
    ServerUrl(String),
}

/// A flow model, as the config names it.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelSpec {
    Oracle,
    Null,
    Reversed,
    /// The flow error model around `base` (the oracle unless given).
    Noisy {
        params: NoiseParams,
        base: Box<ModelSpec>,
    },
    /// A Python plugin class: `target` is a `.py` file path or a dotted module name.
    Python {
        target: String,
        class: String,
        kwargs: BTreeMap<String, Value>,
    },
    /// A model server speaking flowbench's HTTP protocol.
    Server {
        url: String,
    },
    /// The learned baseline (`models/scaleflow/`): a Python plugin the harness ships, with the
    /// committed full weights unless `weights` names others.
    Baseline {
        weights: Option<String>,
    },
}

/// The learned baseline's plugin file, relative to the project root, and its class.
pub const BASELINE_PLUGIN: &str = "models/scaleflow/plugin.py";
pub const BASELINE_CLASS: &str = "ScaleFlow";

impl ModelSpec {
    /// Parses the string form.
    pub fn parse(text: &str) -> Result<Self, ModelSpecError> {
        let text = text.trim();
        let (kind, rest) = text.split_once(':').unwrap_or((text, ""));
        match kind {
            "oracle" | "null" | "reversed" if !rest.is_empty() => {
                Err(ModelSpecError::TakesNoArguments { kind: kind.to_string(), text: text.to_string() })
            }
            "oracle" => Ok(Self::Oracle),
            "null" => Ok(Self::Null),
            "reversed" => Ok(Self::Reversed),
            "noisy" => {
                let mut params = NoiseParams::default();
                for kv in rest.split(',').map(str::trim).filter(|s| !s.is_empty()) {
                    let (k, v) = kv.split_once('=').ok_or_else(|| ModelSpecError::NotKeyValue(kv.to_string()))?;
                    let v: f64 = v
                        .trim()
                        .parse()
                        .map_err(|_| ModelSpecError::NotANumber { key: k.trim().to_string(), value: v.trim().to_string() })?;
                    params.set(k.trim(), v)?;
                }
                params.validate()?;
                Ok(Self::Noisy { params, base: Box::new(Self::Oracle) })
            }
            "python" => {
                let (target, class) = rest.rsplit_once(':').ok_or_else(|| ModelSpecError::PythonForm(text.to_string()))?;
                Self::python(target, class, BTreeMap::new())
            }
            "server" => Self::server(rest),
            "baseline" if text == "baseline" => Ok(Self::Baseline { weights: None }),
            "baseline" => Self::baseline(rest),
            _ => Err(ModelSpecError::UnknownModel(text.to_string())),
        }
    }

    fn python(target: &str, class: &str, kwargs: BTreeMap<String, Value>) -> Result<Self, ModelSpecError> {
        let (target, class) = (target.trim(), class.trim());
        if target.is_empty() || class.is_empty() {
            return Err(ModelSpecError::PythonIncomplete);
        }
        if !class.chars().all(|c| c.is_alphanumeric() || c == '_') {
            return Err(ModelSpecError::NotAClassName(class.to_string()));
        }
        Ok(Self::Python { target: target.to_string(), class: class.to_string(), kwargs })
    }

    fn baseline(weights: &str) -> Result<Self, ModelSpecError> {
        match weights.trim() {
            "" => Err(ModelSpecError::BaselineWeights),
            w => Ok(Self::Baseline { weights: Some(w.to_string()) }),
        }
    }

    /// The Python plugin that runs: a `python` model's own, or the baseline's.
    pub fn plugin(&self) -> Option<(String, String, BTreeMap<String, Value>)> {
        match self {
            Self::Python { target, class, kwargs } => Some((target.clone(), class.clone(), kwargs.clone())),
            Self::Baseline { weights } => {
                let kwargs = weights.iter().map(|w| ("weights".to_string(), Value::String(w.clone()))).collect();
                Some((BASELINE_PLUGIN.to_string(), BASELINE_CLASS.to_string(), kwargs))
            }
            _ => None,
        }
    }

    fn server(url: &str) -> Result<Self, ModelSpecError> {
        let url = url.trim().trim_end_matches('/');
        if !url.starts_with("http://") {
            return Err(ModelSpecError::ServerUrl(url.to_string()));
        }
        Ok(Self::Server { url: url.to_string() })
    }

    /// Parses the map form: `kind` plus that kind's fields.
    pub fn from_map(map: &Map<String, Value>) -> Result<Self, ModelSpecError> {
        let kind = map.get("kind").and_then(Value::as_str).ok_or(ModelSpecError::NoKind)?;
        let fields = |allowed: &[&str]| -> Result<(), ModelSpecError> {
            match map.keys().find(|k| *k != "kind" && !allowed.contains(&k.as_str())) {
                Some(k) => Err(ModelSpecError::UnknownField { kind: kind.to_string(), field: k.clone(), allowed: allowed.join(", ") }),
                None => Ok(()),
            }
        };
        let text = |key: &'static str| -> Result<&str, ModelSpecError> {
            map.get(key).and_then(Value::as_str).ok_or(ModelSpecError::NeedsString { kind: kind.to_string(), key })
        };
        let Some(table) = model_kind(kind) else { return Err(ModelSpecError::UnknownKind(kind.to_string())) };
        fields(table.fields)?;
        match kind {
            "oracle" | "null" | "reversed" => Self::parse(kind),
            "noisy" => Self::noisy_from_map(map),
            "python" => {
                let target = match (map.get("path"), map.get("module")) {
                    (Some(_), None) => text("path")?,
                    (None, Some(_)) => text("module")?,
                    _ => return Err(ModelSpecError::PythonTarget),
                };
                let kwargs = match map.get("kwargs") {
                    None | Some(Value::Null) => BTreeMap::new(),
                    Some(Value::Object(m)) => m.iter().map(|(k, v)| (k.clone(), v.clone())).collect(),
                    Some(_) => return Err(ModelSpecError::Kwargs),
                };
                Self::python(target, text("class")?, kwargs)
            }
            "server" => Self::server(text("url")?),
            "baseline" => match map.get("weights") {
                None | Some(Value::Null) => Ok(Self::Baseline { weights: None }),
                Some(_) => Self::baseline(text("weights")?),
            },
            other => Err(ModelSpecError::UnknownKind(other.to_string())),
        }
    }

    /// The noisy wrapper's map: its parameters and its `base` (the oracle unless given).
    fn noisy_from_map(map: &Map<String, Value>) -> Result<Self, ModelSpecError> {
        let mut params = NoiseParams::default();
        for k in NOISE_KEYS {
            if let Some(v) = map.get(k) {
                params.set(k, v.as_f64().ok_or(ModelSpecError::NoiseNotNumber(k))?)?;
            }
        }
        params.validate()?;
        let base = match map.get("base") {
            None => Self::Oracle,
            Some(b) => Self::from_value(b).map_err(|e| ModelSpecError::Base(Box::new(e)))?,
        };
        Ok(Self::Noisy { params, base: Box::new(base) })
    }

    pub fn from_value(v: &Value) -> Result<Self, ModelSpecError> {
        match v {
            Value::String(s) => Self::parse(s),
            Value::Object(m) => Self::from_map(m),
            _ => Err(ModelSpecError::NotAModel),
        }
    }

    /// Whether a Python plugin runs, itself or as a nested model's base.
    pub fn has_python(&self) -> bool {
        match self {
            Self::Python { .. } | Self::Baseline { .. } => true,
            Self::Noisy { base, .. } => base.has_python(),
            _ => false,
        }
    }

    /// The string form, when there is one (no keyword arguments, no base other than the oracle).
    pub fn as_string(&self) -> Option<String> {
        match self {
            Self::Oracle => Some("oracle".into()),
            Self::Null => Some("null".into()),
            Self::Reversed => Some("reversed".into()),
            Self::Noisy { params, base } if **base == Self::Oracle => Some(format!("noisy:{}", params.to_args())),
            Self::Noisy { .. } => None,
            Self::Python { target, class, kwargs } if kwargs.is_empty() => Some(format!("python:{target}:{class}")),
            Self::Python { .. } => None,
            Self::Server { url } => Some(format!("server:{url}")),
            Self::Baseline { weights: None } => Some("baseline".into()),
            Self::Baseline { weights: Some(w) } => Some(format!("baseline:{w}")),
        }
    }

    /// The map form, which every model has.
    pub fn to_value(&self) -> Value {
        let mut m = Map::new();
        let kind = match self {
            Self::Oracle => "oracle",
            Self::Null => "null",
            Self::Reversed => "reversed",
            Self::Noisy { params, base } => {
                if let Value::Object(p) = serde_json::to_value(params).expect("parameters serialise") {
                    m.extend(p);
                }
                m.insert("base".into(), base.to_value());
                "noisy"
            }
            Self::Python { target, class, kwargs } => {
                let key = if target.ends_with(".py") || target.contains('/') { "path" } else { "module" };
                m.insert(key.into(), Value::String(target.clone()));
                m.insert("class".into(), Value::String(class.clone()));
                if !kwargs.is_empty() {
                    m.insert("kwargs".into(), Value::Object(kwargs.clone().into_iter().collect()));
                }
                "python"
            }
            Self::Server { url } => {
                m.insert("url".into(), Value::String(url.clone()));
                "server"
            }
            Self::Baseline { weights } => {
                if let Some(w) = weights {
                    m.insert("weights".into(), Value::String(w.clone()));
                }
                "baseline"
            }
        };
        m.insert("kind".into(), Value::String(kind.into()));
        Value::Object(m)
    }

    /// The model reads simulator state (the ground-truth motion of the task's part), so its
    /// score is a reference, not a model's: the oracle, the reversed oracle, and the noisy
    /// wrapper around either. A plugin, a server and the null model see only the observation.
    pub fn privileged(&self) -> bool {
        match self {
            Self::Oracle | Self::Reversed => true,
            Self::Noisy { base, .. } => base.privileged(),
            Self::Null | Self::Python { .. } | Self::Server { .. } | Self::Baseline { .. } => false,
        }
    }

    /// The name results are reported under: the string form, or the map form as compact JSON.
    pub fn label(&self) -> String {
        self.as_string().unwrap_or_else(|| match self {
            Self::Noisy { params, base } => format!("noisy:{}[{}]", params.to_args(), base.label()),
            _ => self.to_value().to_string(),
        })
    }
}

impl fmt::Display for ModelSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.label())
    }
}

impl Serialize for ModelSpec {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self.as_string() {
            Some(text) => s.serialize_str(&text),
            None => self.to_value().serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for ModelSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = Value::deserialize(d)?;
        Self::from_value(&v).map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kinds_table_is_what_the_parser_takes() {
        // Every kind of the table parses as a map, and nothing else does.
        for k in MODEL_KINDS {
            let mut m = Map::new();
            m.insert("kind".into(), Value::String(k.kind.into()));
            let needs = |f: &str| ["class", "url"].contains(&f);
            for f in k.fields.iter().filter(|f| needs(f)) {
                m.insert((*f).into(), Value::String(if *f == "url" { "http://h:1".into() } else { "M".into() }));
            }
            if k.kind == "python" {
                m.insert("path".into(), Value::String("m.py".into()));
            }
            let spec = ModelSpec::from_map(&m).unwrap_or_else(|e| panic!("{}: {e}", k.kind));
            assert_eq!(spec.privileged(), k.privileged, "{}", k.kind);
            m.insert("no_such_field".into(), Value::Null);
            assert!(matches!(ModelSpec::from_map(&m), Err(ModelSpecError::UnknownField { .. })), "{}", k.kind);
        }
        // The noisy fields are its parameters and `base`; the defaults are the table's.
        assert_eq!(model_kind("noisy").unwrap().fields, [NOISE_KEYS.as_slice(), &["base"]].concat());
        assert_eq!(NoiseParams::default().values(), NOISE_PARAMS.map(|p| p.default));
        assert_eq!(NoiseParams::default().outlier_cm, 5.0);
    }

    #[test]
    fn string_forms_parse_and_print_back() {
        for s in [
            "oracle",
            "null",
            "reversed",
            "noisy:sigma=2,bias_deg=10",
            "python:policies/examples/x.py:MyModel",
            "python:pkg.mod:Cls",
            "server:http://127.0.0.1:8765",
            "baseline",
            "baseline:models/scaleflow/weights/no-hma/weights.npz",
        ] {
            let m = ModelSpec::parse(s).unwrap();
            assert_eq!(m.as_string().unwrap(), s);
            assert_eq!(ModelSpec::from_value(&m.to_value()).unwrap(), m);
        }
        assert_eq!(ModelSpec::parse("noisy:").unwrap().as_string().unwrap(), "noisy:");
        let n = ModelSpec::parse("noisy:scale=1.5, sigma=1").unwrap();
        assert_eq!(n.label(), "noisy:sigma=1,scale=1.5");
    }

    #[test]
    fn nested_maps_parse() {
        let v: Value = serde_json::json!({"kind": "noisy", "sigma": 2, "base": {"kind": "python", "path": "m.py", "class": "M", "kwargs": {"gain": 3}}});
        let m = ModelSpec::from_value(&v).unwrap();
        assert!(m.as_string().is_none());
        assert_eq!(m.label(), "noisy:sigma=2[{\"class\":\"M\",\"kind\":\"python\",\"kwargs\":{\"gain\":3},\"path\":\"m.py\"}]");
        assert_eq!(ModelSpec::from_value(&m.to_value()).unwrap(), m);
        // The provenance's `model_in_process` looks through the wrapper.
        assert!(m.has_python() && ModelSpec::parse("python:m.py:M").unwrap().has_python());
        assert!(!ModelSpec::parse("noisy:sigma=2").unwrap().has_python() && !ModelSpec::parse("server:http://h:1").unwrap().has_python());
    }

    #[test]
    fn the_baseline_is_its_plugin_with_the_weights_given() {
        let (target, class, kwargs) = ModelSpec::parse("baseline").unwrap().plugin().unwrap();
        assert_eq!((target.as_str(), class.as_str(), kwargs.len()), (BASELINE_PLUGIN, BASELINE_CLASS, 0));
        let (_, _, kwargs) = ModelSpec::parse("baseline:w.npz").unwrap().plugin().unwrap();
        assert_eq!(kwargs["weights"], Value::String("w.npz".into()));
        let map = ModelSpec::from_value(&serde_json::json!({"kind": "baseline", "weights": "w.npz"})).unwrap();
        assert_eq!(map, ModelSpec::parse("baseline:w.npz").unwrap());
        assert!(ModelSpec::parse("oracle").unwrap().plugin().is_none());
    }

    #[test]
    fn models_that_read_simulator_state_are_privileged() {
        for (s, privileged) in [
            ("oracle", true),
            ("reversed", true),
            ("noisy:sigma=2", true),
            ("null", false),
            ("python:pkg.mod:Cls", false),
            ("server:http://127.0.0.1:8765", false),
            ("baseline", false),
        ] {
            assert_eq!(ModelSpec::parse(s).unwrap().privileged(), privileged, "{s}");
        }
        // The noisy wrapper is as privileged as what it wraps.
        let plugin = serde_json::json!({"kind": "noisy", "sigma": 2, "base": {"kind": "python", "path": "m.py", "class": "M"}});
        assert!(!ModelSpec::from_value(&plugin).unwrap().privileged());
        let reversed = serde_json::json!({"kind": "noisy", "sigma": 2, "base": {"kind": "noisy", "base": {"kind": "reversed"}}});
        assert!(ModelSpec::from_value(&reversed).unwrap().privileged());
    }

    #[test]
    fn bad_models_say_what_is_wrong() {
        let cases = [
            ("nope", "unknown model `nope`"),
            ("oracle:x", "takes no arguments"),
            ("noisy:sgma=2", "unknown noisy parameter `sgma`"),
            ("noisy:sigma=two", "not a number"),
            ("noisy:sigma", "not key=value"),
            ("noisy:sigma=-1", ">= 0"),
            ("noisy:drop_frac=2", "[0, 1]"),
            ("python:model.py", "python:PATH_OR_MODULE:Class"),
            ("python:model.py:My-Model", "not a Python class name"),
            ("server:127.0.0.1:80", "http:// URL"),
            ("baseline:", "needs a weights file"),
        ];
        for (s, want) in cases {
            let e = ModelSpec::parse(s).unwrap_err().to_string();
            assert!(e.contains(want), "{s}: {e}");
        }
        let e = ModelSpec::from_value(&serde_json::json!({"kind": "python", "path": "a.py"})).unwrap_err();
        assert_eq!(e, ModelSpecError::NeedsString { kind: "python".into(), key: "class" });
        let e = ModelSpec::from_value(&serde_json::json!({"kind": "noisy", "sigmaa": 1})).unwrap_err().to_string();
        assert!(e.contains("no field `sigmaa`"), "{e}");
        let e = ModelSpec::from_value(&serde_json::json!({"kind": "noisy", "base": {"kind": "nope"}})).unwrap_err();
        assert_eq!(
            e.to_string(),
            "base: unknown model kind `nope` (oracle, null, reversed, noisy, baseline, python, server; `flowbench models` lists them)"
        );
    }
}
