//! The docs kept true to the tree: every project path the README and `docs/*.md` name in
//! backticks (`harness/episode/mod.rs`, `benches/*.py`) exists, and every relative link
//! leads to a file. A moved or renamed file then fails here, not in a newcomer's hands.

use std::fs;
use std::path::{Path, PathBuf};

/// The folders a named path starts with for it to count as the project's.
const PROJECT_FOLDERS: &[&str] =
    &["harness/", "envs/", "python/", "policies/", "models/", "cluster/", "tests/", "benches/", "setup/", "sweeps/", ".ci/"];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The spans between backticks, trailing punctuation left off.
fn backticked(text: &str) -> Vec<&str> {
    text.split('`').skip(1).step_by(2).map(|s| s.trim_end_matches(['.', ',', ';', ':'])).collect()
}

/// The targets of `[text](target)` links, anchors left off, web addresses left out.
fn link_targets(text: &str) -> Vec<&str> {
    text.split("](")
        .skip(1)
        .filter_map(|rest| rest.split([')', '#', ' ']).next())
        .filter(|t| !t.is_empty() && !t.contains("://") && !t.starts_with("mailto:"))
        .collect()
}

/// Whether one path segment stands for many: a glob (`*`), an ellipsis (`…`) or a placeholder
/// in capitals (`VARIANT`).
fn is_pattern(segment: &str) -> bool {
    segment.contains(['*', '…']) || (segment.len() > 1 && segment.chars().all(|c| c.is_ascii_uppercase() || c == '_'))
}

/// Whether `name` matches the pattern segment: its literal pieces, in order.
fn matches(pattern: &str, name: &str) -> bool {
    if !pattern.contains(['*', '…']) {
        return true;
    }
    let pieces: Vec<&str> = pattern.split(['*', '…']).collect();
    let (first, last) = (pieces[0], pieces[pieces.len() - 1]);
    if !name.starts_with(first) || !name[first.len()..].ends_with(last) {
        return false;
    }
    let mut rest = &name[first.len()..name.len() - last.len()];
    for piece in &pieces[1..pieces.len() - 1] {
        match rest.find(piece) {
            Some(at) => rest = &rest[at + piece.len()..],
            None => return false,
        }
    }
    true
}

/// Whether some file or folder under `base` fits `path`, pattern segments included.
fn exists(base: &Path, path: &str) -> bool {
    let mut segments = path.trim_end_matches('/').split('/');
    let Some(first) = segments.next() else { return base.exists() };
    let rest: Vec<&str> = segments.collect();
    let descend = |next: &Path| rest.is_empty() || exists(next, &rest.join("/"));
    if !is_pattern(first) {
        return base.join(first).exists() && descend(&base.join(first));
    }
    let Ok(entries) = fs::read_dir(base) else { return false };
    entries.flatten().any(|e| matches(first, &e.file_name().to_string_lossy()) && descend(&e.path()))
}

/// The named paths and links of one Markdown file that lead nowhere.
fn broken_in(doc: &Path) -> Vec<String> {
    let text = fs::read_to_string(doc).unwrap_or_else(|e| panic!("reading {}: {e}", doc.display()));
    let named = backticked(&text).into_iter().filter(|t| PROJECT_FOLDERS.iter().any(|f| t.starts_with(f)));
    let mut broken: Vec<String> = named.filter(|t| !exists(&root(), t)).map(|t| format!("`{t}`")).collect();
    let folder = doc.parent().expect("a doc is in a folder");
    broken.extend(link_targets(&text).into_iter().filter(|t| !folder.join(t).exists()).map(|t| format!("link to {t}")));
    broken
}

#[test]
fn every_path_and_link_the_docs_name_exists() {
    let mut docs = vec![root().join("README.md")];
    let mut pages: Vec<PathBuf> = fs::read_dir(root().join("docs")).unwrap().flatten().map(|e| e.path()).collect();
    pages.retain(|p| p.extension().is_some_and(|x| x == "md"));
    pages.sort();
    docs.extend(pages);
    let broken: Vec<String> = docs
        .iter()
        .flat_map(|d| broken_in(d).into_iter().map(move |b| format!("{}: {b}", d.strip_prefix(root()).unwrap().display())))
        .collect();
    assert!(broken.is_empty(), "paths the docs name that are not in the tree:\n{}", broken.join("\n"));
    assert!(docs.len() > 10, "the docs were found");
}

#[test]
fn a_planted_wrong_path_is_caught_and_patterns_match() {
    let dir = std::env::temp_dir().join(format!("flowbench-doc-paths-{}", std::process::id()));
    fs::create_dir_all(&dir).unwrap();
    let doc = dir.join("page.md");
    fs::write(
        &doc,
        "See `harness/lib.rs`, `harness/no_such.rs`, `benches/*.py`, `benches/*.rb`, \
         `models/scaleflow/weights/VARIANT/weights.npz`, `tests/cases/…`, [here](page.md) and [gone](gone.md#x) \
         and [web](https://example.org).",
    )
    .unwrap();
    let broken = broken_in(&doc);
    fs::remove_dir_all(&dir).unwrap();
    assert_eq!(broken, ["`harness/no_such.rs`", "`benches/*.rb`", "link to gone.md"]);
    assert!(matches("invalid-….yaml", "invalid-mass.yaml") && !matches("invalid-….yaml", "valid.yaml"));
}
