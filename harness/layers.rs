//! The layer rule, checked on the source tree: which layer may import which (`ALLOWED`), and the
//! length limit on functions. docs/architecture.md explains the layers; these tests keep the code
//! to what it says. Both read the files under harness/ as text, so they need no build of their own.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

/// Every layer of the library, bottom first, and the layers its code may name with `crate::`.
/// A layer only lists layers before it, so the table itself cannot hold a cycle (tested below).
/// `run` and `report` are peers: the CLI calls one, then the other; `dataset` sits above both.
pub const ALLOWED: &[(&str, &[&str])] = &[
    ("spec", &[]),
    ("scene", &["spec"]),
    ("sim", &["spec", "scene"]),
    ("observe", &["spec", "scene", "sim"]),
    ("flow", &["spec", "scene", "sim", "observe"]),
    ("policy", &["spec", "flow"]),
    ("control", &["spec", "scene", "sim"]),
    ("judge", &["spec", "scene", "sim"]),
    ("video", &["spec", "scene", "sim"]),
    ("config", &["spec", "scene", "sim", "observe", "flow", "policy", "control", "judge", "video"]),
    ("results", &["spec", "scene", "sim", "observe", "flow", "policy", "control", "judge", "video", "config"]),
    ("run", &["spec", "scene", "sim", "observe", "flow", "policy", "control", "judge", "video", "config", "results"]),
    ("report", &["spec", "judge", "config", "results"]),
    // Making and scoring datasets uses the episode's parts (scene, observe, the oracle's rule), the
    // run's workers and progress, and report's statistics.
    ("dataset", &["spec", "scene", "sim", "observe", "flow", "policy", "control", "judge", "video", "config", "results", "run", "report"]),
];

/// The longest a function may be without a `// long: <reason>` comment on the line above it.
pub const MAX_FN_LINES: usize = 80;

fn harness_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("harness")
}

/// The `.rs` files under `dir`, sorted, so that failures list in a stable order.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for entry in fs::read_dir(dir).unwrap_or_else(|e| panic!("reading {}: {e}", dir.display())) {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            out.extend(rust_files(&path));
        } else if path.extension().is_some_and(|x| x == "rs") {
            out.push(path);
        }
    }
    out.sort();
    out
}

/// A layer's files: its folder, or a single `<layer>.rs`.
fn layer_files(root: &Path, layer: &str) -> Vec<PathBuf> {
    let dir = root.join(layer);
    let file = root.join(format!("{layer}.rs"));
    match (dir.is_dir(), file.is_file()) {
        (true, _) => rust_files(&dir),
        (false, true) => vec![file],
        (false, false) => panic!("the layer `{layer}` of harness/layers.rs has neither harness/{layer}/ nor harness/{layer}.rs"),
    }
}

/// A line without its `//` comment and with string and char literals emptied, so that neither
/// a doc link nor a brace inside a string counts. Good enough for this code base's style.
fn code_of(line: &str) -> String {
    let mut out = String::with_capacity(line.len());
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '/' if chars.peek() == Some(&'/') => break,
            '"' => {
                out.push('"');
                while let Some(s) = chars.next() {
                    if s == '\\' {
                        chars.next();
                    } else if s == '"' {
                        break;
                    }
                }
                out.push('"');
            }
            // A char literal ('x', '\n', '{'), not a lifetime ('a): the quote closes within 3.
            '\'' => {
                let ahead: String = chars.clone().take(3).collect();
                match ahead.find('\'') {
                    Some(n) if n > 0 => {
                        chars.nth(n);
                        out.push_str("' '");
                    }
                    _ => out.push(c),
                }
            }
            _ => out.push(c),
        }
    }
    out
}

/// The lines before the file's `mod tests`: the unit tests may reach anywhere.
fn library_lines(text: &str) -> Vec<&str> {
    let lines: Vec<&str> = text.lines().collect();
    let end = lines.iter().position(|l| l.trim_start().starts_with("mod tests")).unwrap_or(lines.len());
    // The `#[cfg(test)]` above `mod tests` belongs to the tests too.
    let end = if end > 0 && end < lines.len() && lines[end - 1].trim() == "#[cfg(test)]" { end - 1 } else { end };
    lines[..end].to_vec()
}

/// The layers a file names as `crate::<layer>`.
fn layers_named(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for line in library_lines(text) {
        let code = code_of(line);
        for (at, _) in code.match_indices("crate::") {
            let rest = &code[at + "crate::".len()..];
            let name: String = rest.chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
            if !name.is_empty() {
                out.insert(name);
            }
        }
    }
    out
}

/// Every import that breaks `ALLOWED`, as "file imports layer".
fn wrong_way_imports(root: &Path) -> Vec<String> {
    let mut out = Vec::new();
    for (layer, allowed) in ALLOWED {
        for file in layer_files(root, layer) {
            let text = fs::read_to_string(&file).expect("a readable source file");
            for named in layers_named(&text) {
                let known = ALLOWED.iter().any(|(l, _)| *l == named);
                if known && named != *layer && !allowed.contains(&named.as_str()) {
                    out.push(format!("{} imports crate::{named}", file.strip_prefix(root).unwrap_or(&file).display()));
                }
            }
        }
    }
    out
}

/// Whether a trimmed line starts a function item (`fn`, `pub fn`, `pub(crate) const fn`, ...).
fn starts_fn(trimmed: &str) -> bool {
    let mut rest = trimmed;
    for prefix in ["pub(crate) ", "pub(super) ", "pub ", "const ", "async ", "unsafe ", "extern \"C\" "] {
        rest = rest.strip_prefix(prefix).unwrap_or(rest);
    }
    rest.starts_with("fn ")
}

/// Every library function longer than `MAX_FN_LINES` without a `// long:` reason above it, as
/// "file:line name (n lines)".
fn long_functions(root: &Path) -> Vec<String> {
    let mut out = Vec::new();
    for file in rust_files(root) {
        let text = fs::read_to_string(&file).expect("a readable source file");
        let lines = library_lines(&text);
        let mut i = 0;
        while i < lines.len() {
            if !starts_fn(lines[i].trim_start()) {
                i += 1;
                continue;
            }
            let end = function_end(&lines, i);
            let n = end - i + 1;
            let excused = (0..i)
                .rev()
                .take_while(|&k| lines[k].trim_start().starts_with("//") || lines[k].trim_start().starts_with("#["))
                .any(|k| lines[k].trim_start().starts_with("// long:"));
            if n > MAX_FN_LINES && !excused {
                let name: String =
                    lines[i].split("fn ").nth(1).unwrap_or("").chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
                out.push(format!("{}:{} {name} ({n} lines)", file.strip_prefix(root).unwrap_or(&file).display(), i + 1));
            }
            i = end + 1;
        }
    }
    out
}

/// The line that closes the function starting at `start` (its own line for a bodiless `fn ...;`).
fn function_end(lines: &[&str], start: usize) -> usize {
    let mut depth = 0i32;
    let mut opened = false;
    for (k, line) in lines.iter().enumerate().skip(start) {
        let code = code_of(line);
        for c in code.chars() {
            match c {
                '{' => {
                    depth += 1;
                    opened = true;
                }
                '}' => depth -= 1,
                _ => {}
            }
        }
        if (opened && depth <= 0) || (!opened && code.trim_end().ends_with(';')) {
            return k;
        }
    }
    lines.len() - 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_layer_imports_one_above_it() {
        let wrong = wrong_way_imports(&harness_dir());
        assert!(wrong.is_empty(), "imports against the layer rule (harness/layers.rs ALLOWED):\n{}", wrong.join("\n"));
    }

    #[test]
    fn every_folder_of_the_library_is_a_layer_of_the_table() {
        let lib = fs::read_to_string(harness_dir().join("lib.rs")).expect("harness/lib.rs");
        let declared: Vec<&str> = lib.lines().filter_map(|l| l.trim().strip_prefix("pub mod ")?.strip_suffix(';')).collect();
        let tabled: Vec<&str> = ALLOWED.iter().map(|(l, _)| *l).collect();
        for layer in &declared {
            assert!(tabled.contains(layer), "harness/lib.rs declares `{layer}`, which ALLOWED does not place");
        }
    }

    #[test]
    fn the_table_only_allows_layers_below() {
        for (k, (layer, allowed)) in ALLOWED.iter().enumerate() {
            for a in *allowed {
                let at = ALLOWED.iter().position(|(l, _)| l == a).unwrap_or_else(|| panic!("{layer} allows unknown {a}"));
                assert!(at < k, "{layer} allows {a}, which is not below it");
            }
        }
    }

    #[test]
    fn no_library_function_is_longer_than_the_limit_without_a_reason() {
        let long = long_functions(&harness_dir());
        assert!(
            long.is_empty(),
            "functions over {MAX_FN_LINES} lines (split them, or say why on a `// long:` line above):\n{}",
            long.join("\n")
        );
    }

    #[test]
    fn imports_are_found_in_code_and_not_in_comments_or_strings() {
        let text = "use crate::spec::x;\n/// see [`crate::run::y`]\nlet s = \"crate::report\"; f(crate::sim::z); // crate::video\n";
        let named: Vec<String> = layers_named(text).into_iter().collect();
        assert_eq!(named, ["sim", "spec"]);
        // The unit tests at the end of a file may reach anywhere.
        assert!(layers_named("fn a() {}\n#[cfg(test)]\nmod tests {\n use crate::run::x;\n}\n").is_empty());
    }

    #[test]
    fn a_function_ends_at_its_closing_brace_whatever_its_strings_hold() {
        let lines = ["fn a() {", "    let s = \"}\";", "    let c = '{';", "    if x { y }", "}", "fn b() {}"];
        assert_eq!(function_end(&lines, 0), 4);
        assert_eq!(function_end(&lines, 5), 5);
        assert_eq!(function_end(&["fn f(&self) -> u8;"], 0), 0);
        assert!(starts_fn("pub(crate) const fn x() {") && !starts_fn("// fn x"));
    }
}
