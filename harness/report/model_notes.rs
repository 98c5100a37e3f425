//! A model's notes on the leaderboard (a display name, a link, a parameter count), from two
//! optional files the user writes (docs/results.md, "Model notes"): `notes.yaml` in a run
//! directory, for that run's model, and `models.yaml` in the folder holding run directories,
//! keyed by the model as runs name it (`run.model`). A run's own file wins, field by field.
//! The latency is not a note: it is measured, and read from the run's summary.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::spec::yaml::describe_yaml_error;
use crate::spec::SpecError;

/// A run directory's own notes file.
pub const RUN_NOTES_FILE: &str = "notes.yaml";
/// A runs folder's notes, by model.
pub const FOLDER_NOTES_FILE: &str = "models.yaml";

/// What a user says of a model; every field optional.
#[derive(Debug, Clone, Default, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelNotes {
    /// Shown instead of the model string (which stays in the provenance and the tooltip).
    pub name: Option<String>,
    /// Where to read about the model: an `http://` or `https://` address.
    pub link: Option<String>,
    /// The number of trained parameters (0 for a model with none, such as a geometric baseline).
    pub params: Option<u64>,
}

impl ModelNotes {
    /// These notes with every field `self` lacks taken from `fallback`.
    pub fn or(self, fallback: &ModelNotes) -> ModelNotes {
        ModelNotes {
            name: self.name.or_else(|| fallback.name.clone()),
            link: self.link.or_else(|| fallback.link.clone()),
            params: self.params.or(fallback.params),
        }
    }

    /// The model's shown name: the note's, or the model string.
    pub fn display_name<'a>(&'a self, model: &'a str) -> &'a str {
        self.name.as_deref().unwrap_or(model)
    }
}

/// A parameter count as people write it: `0`, `950`, `12.3K`, `7.0M`, `1.2B`; a dash when unknown.
pub fn params_text(params: Option<u64>) -> String {
    let Some(n) = params else { return "—".to_string() };
    let units = [(1e9, "B"), (1e6, "M"), (1e3, "K")];
    match units.iter().find(|(scale, _)| n as f64 >= *scale) {
        Some((scale, unit)) => format!("{:.1}{unit}", n as f64 / scale),
        None => n.to_string(),
    }
}

fn read(path: &Path) -> Result<Option<String>, SpecError> {
    match std::fs::read_to_string(path) {
        Ok(text) => Ok(Some(text)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(error) => Err(SpecError::Read { path: path.to_path_buf(), error }),
    }
}

/// Whether `link` may be shown as a link: an `http://` or `https://` address with none of the
/// characters that could end an attribute, a Markdown link or a table cell (whitespace, control
/// characters, `<`, `>`, quotes, a backtick, a backslash, `|`). No `javascript:`, no file path
/// that would break when the page is shared. The pages check it again before they make a link of it.
pub fn is_web_link(link: &str) -> bool {
    (link.starts_with("https://") || link.starts_with("http://"))
        && !link.chars().any(|c| c.is_whitespace() || c.is_control() || "<>\"'`\\|".contains(c))
}

/// A link is shown as `<a href>`, so only web addresses are taken ([`is_web_link`]).
fn check(notes: &ModelNotes, path: &Path, field: &str) -> Result<(), SpecError> {
    match &notes.link {
        Some(l) if !is_web_link(l) => Err(SpecError::Invalid {
            path: path.to_path_buf(),
            field: format!("{field}link"),
            reason: format!("`{l}` is not a web address (it must start with https:// or http://, without spaces, quotes, <>, \\ or |)"),
        }),
        _ => Ok(()),
    }
}

/// A run directory's `notes.yaml`; `None` when it has none.
pub fn read_run_notes(dir: &Path) -> Result<Option<ModelNotes>, SpecError> {
    let path = dir.join(RUN_NOTES_FILE);
    let Some(text) = read(&path)? else { return Ok(None) };
    let notes: ModelNotes = serde_saphyr::from_str(&text)
        .map_err(|e| SpecError::Parse { path: path.clone(), message: describe_yaml_error::<ModelNotes>(&e, &text) })?;
    check(&notes, &path, "")?;
    Ok(Some(notes))
}

/// A folder's `models.yaml` (model string → notes); empty when it has none.
pub fn read_folder_notes(folder: &Path) -> Result<BTreeMap<String, ModelNotes>, SpecError> {
    type File = BTreeMap<String, ModelNotes>;
    let path = folder.join(FOLDER_NOTES_FILE);
    let Some(text) = read(&path)? else { return Ok(BTreeMap::new()) };
    let file: File = serde_saphyr::from_str(&text)
        .map_err(|e| SpecError::Parse { path: path.clone(), message: describe_yaml_error::<File>(&e, &text) })?;
    for (model, notes) in &file {
        check(notes, &path, &format!("{model}."))?;
    }
    Ok(file)
}

/// The notes of the run in `dir` whose model is `model`: its own `notes.yaml`, then its folder's
/// `models.yaml` entry for `model`. Each folder's file is read once (`cache`).
pub fn notes_for(dir: &Path, model: &str, cache: &mut BTreeMap<PathBuf, BTreeMap<String, ModelNotes>>) -> Result<ModelNotes, SpecError> {
    let folder = dir.parent().map(Path::to_path_buf).unwrap_or_default();
    if !cache.contains_key(&folder) {
        cache.insert(folder.clone(), read_folder_notes(&folder)?);
    }
    let shared = cache[&folder].get(model).cloned().unwrap_or_default();
    Ok(read_run_notes(dir)?.unwrap_or_default().or(&shared))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("flowbench-notes-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(d.join("run")).unwrap();
        d
    }

    #[test]
    fn a_runs_own_notes_win_field_by_field_over_its_folders() {
        let d = scratch("merge");
        std::fs::write(
            d.join(FOLDER_NOTES_FILE),
            "\"python:m.py:M\":\n  name: My model\n  link: https://example.org/m\n  params: 1200000\noracle:\n  name: Oracle\n",
        )
        .unwrap();
        std::fs::write(d.join("run").join(RUN_NOTES_FILE), "name: My model v2\n").unwrap();
        let mut cache = BTreeMap::new();
        let n = notes_for(&d.join("run"), "python:m.py:M", &mut cache).unwrap();
        assert_eq!(n, ModelNotes { name: Some("My model v2".into()), link: Some("https://example.org/m".into()), params: Some(1_200_000) });
        assert_eq!(n.display_name("python:m.py:M"), "My model v2");
        // A model the folder's file does not name has only its run's notes.
        let other = notes_for(&d.join("run"), "noisy:sigma=2", &mut cache).unwrap();
        assert_eq!((other.name.as_deref(), other.params), (Some("My model v2"), None));
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn no_files_no_notes_and_bad_files_name_the_field() {
        let d = scratch("bad");
        let mut cache = BTreeMap::new();
        let none = notes_for(&d.join("run"), "oracle", &mut cache).unwrap();
        assert_eq!(none, ModelNotes::default());
        assert_eq!(none.display_name("oracle"), "oracle");
        std::fs::write(d.join("run").join(RUN_NOTES_FILE), "link: javascript:alert(1)\n").unwrap();
        let e = read_run_notes(&d.join("run")).unwrap_err().to_string();
        assert!(e.starts_with("link: `javascript:alert(1)` is not a web address") && e.ends_with("notes.yaml"), "{e}");
        std::fs::write(d.join("run").join(RUN_NOTES_FILE), "parameters: 12\n").unwrap();
        let e = read_run_notes(&d.join("run")).unwrap_err().to_string();
        assert!(e.contains("parameters") && e.ends_with("notes.yaml"), "{e}");
        std::fs::write(d.join(FOLDER_NOTES_FILE), "oracle:\n  params: many\n").unwrap();
        let e = read_folder_notes(&d).unwrap_err().to_string();
        assert!(e.contains("params") && e.ends_with("models.yaml"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn only_web_addresses_are_links() {
        assert!(is_web_link("https://example.org/m?a=1&b=2") && is_web_link("http://example.org"));
        for bad in [
            "javascript:alert(1)",
            "JAVASCRIPT:alert(1)",
            " https://example.org",
            "data:text/html,<script>alert(1)</script>",
            "file:///etc/passwd",
            "//example.org",
            "https://e.org/\"onmouseover=\"alert(1)",
            "https://e.org/a>b",
            "https://e.org/a\\",
            "https://e.org/a|b",
            "https://e.org/\u{0}",
            "https://e.org/a\nb",
        ] {
            assert!(!is_web_link(bad), "{bad}");
        }
    }

    #[test]
    fn parameter_counts_read_as_people_write_them() {
        assert_eq!(params_text(None), "—");
        assert_eq!(params_text(Some(0)), "0");
        assert_eq!(params_text(Some(950)), "950");
        assert_eq!(params_text(Some(12_345)), "12.3K");
        assert_eq!(params_text(Some(7_000_000)), "7.0M");
        assert_eq!(params_text(Some(1_234_000_000)), "1.2B");
    }
}
