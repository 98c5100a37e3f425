//! The layer rule, checked on the source tree: which layer may import which (`ALLOWED`), and the
//! length limit on functions. docs/architecture.md explains the layers; these tests keep the code
//! to what it says. They read the library's own syntax trees (`syn`), so every form of path counts
//! (grouped and multi-line `use`, `super::` and `self::` paths, paths inside macros) and no
//! comment or string does; items under `#[cfg(test)]` may reach anywhere.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

use proc_macro2::{Spacing, TokenStream, TokenTree};
use syn::visit::{self, Visit};

/// Every layer of the library, bottom first, and the layers its code names. A layer only lists
/// layers before it, so the table itself cannot hold a cycle, and lists only what it uses, so a
/// new import across layers is a decision made here (both tested below).
/// `episode` is one episode in this process; `run`, the driver, runs many on its workers. `run`
/// and `report` are peers (the CLI calls one, then the other), `perf` runs through `run`, and
/// `dataset` takes the episode's parts, never the episode or the driver.
pub const ALLOWED: &[(&str, &[&str])] = &[
    ("child", &[]),
    ("spec", &[]),
    ("scene", &["spec"]),
    ("sim", &["child", "spec", "scene"]),
    ("observe", &["spec", "sim"]),
    ("flow", &["child", "spec", "scene", "sim", "observe"]),
    ("policy", &["spec", "flow"]),
    ("control", &["spec", "sim"]),
    ("judge", &["spec", "scene", "sim"]),
    ("video", &["spec", "sim"]),
    ("grasp", &["spec", "scene", "sim", "control"]),
    ("config", &["spec", "scene", "sim", "observe", "flow", "policy", "control", "video"]),
    ("results", &["spec", "sim", "judge", "config"]),
    ("episode", &["child", "spec", "scene", "sim", "observe", "flow", "policy", "control", "judge", "video", "grasp", "config", "results"]),
    ("run", &["child", "spec", "sim", "flow", "control", "judge", "config", "results", "episode"]),
    ("report", &["spec", "judge", "config", "results"]),
    ("perf", &["spec", "sim", "flow", "control", "config", "results", "episode", "run"]),
    // Making and scoring datasets uses the episode's parts (the scene, its observation, the
    // oracle's flow, the grasp) and starts its own workers, never the run's.
    ("dataset", &["child", "spec", "scene", "sim", "observe", "flow", "control", "grasp", "config", "results"]),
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

/// The module a library file is: `sim/mujoco/bare_engine.rs` is `sim::mujoco::floor`, a `mod.rs` its
/// folder's module, `lib.rs` the crate root.
fn module_of(root: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(root).unwrap_or(file).with_extension("");
    let mut module: Vec<String> = rel.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    if module.last().is_some_and(|m| m == "mod" || m == "lib") {
        module.pop();
    }
    module
}

/// The layer an absolute or relative (`super::`, `self::`) path from `module` lands in; `None` for
/// a path that starts with a local name, an extern crate or a primitive.
fn layer_of(module: &[String], segments: &[String]) -> Option<String> {
    let (first, rest) = segments.split_first()?;
    if first == "crate" {
        return rest.first().cloned();
    }
    if first != "super" && first != "self" {
        return None;
    }
    let mut at = module.to_vec();
    let mut rest = segments;
    while let Some((s, tail)) = rest.split_first() {
        match s.as_str() {
            "super" => {
                at.pop()?;
            }
            "self" => {}
            _ => break,
        }
        rest = tail;
    }
    at.extend(rest.iter().cloned());
    at.first().cloned()
}

/// `#[cfg(test)]` (and `#[test]`): code that only the unit tests compile.
fn test_only(attrs: &[syn::Attribute]) -> bool {
    attrs.iter().any(|a| {
        a.path().is_ident("test") || (a.path().is_ident("cfg") && a.meta.require_list().is_ok_and(|l| l.tokens.to_string() == "test"))
    })
}

fn item_attrs(item: &syn::Item) -> &[syn::Attribute] {
    use syn::Item::*;
    match item {
        Const(i) => &i.attrs,
        Enum(i) => &i.attrs,
        ExternCrate(i) => &i.attrs,
        Fn(i) => &i.attrs,
        ForeignMod(i) => &i.attrs,
        Impl(i) => &i.attrs,
        Macro(i) => &i.attrs,
        Mod(i) => &i.attrs,
        Static(i) => &i.attrs,
        Struct(i) => &i.attrs,
        Trait(i) => &i.attrs,
        TraitAlias(i) => &i.attrs,
        Type(i) => &i.attrs,
        Union(i) => &i.attrs,
        Use(i) => &i.attrs,
        _ => &[],
    }
}

/// The paths starting `crate`, `super` or `self` in a macro's tokens, which syn leaves unparsed.
fn paths_in_tokens(tokens: TokenStream, out: &mut Vec<Vec<String>>) {
    let tokens: Vec<TokenTree> = tokens.into_iter().collect();
    let mut i = 0;
    while i < tokens.len() {
        match &tokens[i] {
            TokenTree::Group(g) => paths_in_tokens(g.stream(), out),
            TokenTree::Ident(id) if ["crate", "super", "self"].contains(&id.to_string().as_str()) => {
                let mut path = vec![id.to_string()];
                while let [TokenTree::Punct(a), TokenTree::Punct(b), TokenTree::Ident(next), ..] = &tokens[i + 1..] {
                    if a.as_char() != ':' || a.spacing() != Spacing::Joint || b.as_char() != ':' {
                        break;
                    }
                    path.push(next.to_string());
                    i += 3;
                }
                out.push(path);
            }
            _ => {}
        }
        i += 1;
    }
}

/// A library function: its name and the lines of its `fn` and its closing brace (1-based).
struct FnLines {
    name: String,
    first: usize,
    last: usize,
}

/// What one file's library code names and defines.
#[derive(Default)]
struct FileReader {
    module: Vec<String>,
    layers: BTreeSet<String>,
    fns: Vec<FnLines>,
}

impl FileReader {
    fn read(root: &Path, file: &Path) -> FileReader {
        let text = fs::read_to_string(file).unwrap_or_else(|e| panic!("reading {}: {e}", file.display()));
        FileReader::of_source(module_of(root, file), &text).unwrap_or_else(|e| panic!("parsing {}: {e}", file.display()))
    }

    fn of_source(module: Vec<String>, text: &str) -> syn::Result<FileReader> {
        let tree = syn::parse_file(text)?;
        let mut reader = FileReader { module, ..FileReader::default() };
        reader.visit_file(&tree);
        Ok(reader)
    }

    fn name(&mut self, segments: &[String]) {
        if let Some(layer) = layer_of(&self.module, segments) {
            self.layers.insert(layer);
        }
    }

    fn use_tree(&mut self, prefix: &mut Vec<String>, tree: &syn::UseTree) {
        match tree {
            syn::UseTree::Path(p) => {
                prefix.push(p.ident.to_string());
                self.use_tree(prefix, &p.tree);
                prefix.pop();
            }
            syn::UseTree::Name(n) => self.name(&[prefix.clone(), vec![n.ident.to_string()]].concat()),
            syn::UseTree::Rename(r) => self.name(&[prefix.clone(), vec![r.ident.to_string()]].concat()),
            syn::UseTree::Glob(_) => self.name(prefix),
            syn::UseTree::Group(g) => g.items.iter().for_each(|t| self.use_tree(prefix, t)),
        }
    }

    fn function(&mut self, sig: &syn::Signature, body: &syn::Block) {
        let first = sig.fn_token.span.start().line;
        let last = body.brace_token.span.close().start().line;
        self.fns.push(FnLines { name: sig.ident.to_string(), first, last });
    }
}

impl<'ast> Visit<'ast> for FileReader {
    fn visit_item(&mut self, item: &'ast syn::Item) {
        if !test_only(item_attrs(item)) {
            visit::visit_item(self, item);
        }
    }

    fn visit_item_mod(&mut self, m: &'ast syn::ItemMod) {
        // An inline `mod x { ... }` is a module of its own; `mod x;` is its own file.
        if m.content.is_some() {
            self.module.push(m.ident.to_string());
            visit::visit_item_mod(self, m);
            self.module.pop();
        }
    }

    fn visit_item_use(&mut self, u: &'ast syn::ItemUse) {
        self.use_tree(&mut Vec::new(), &u.tree);
    }

    fn visit_path(&mut self, p: &'ast syn::Path) {
        let segments: Vec<String> = p.segments.iter().map(|s| s.ident.to_string()).collect();
        self.name(&segments);
        visit::visit_path(self, p);
    }

    fn visit_macro(&mut self, m: &'ast syn::Macro) {
        let mut paths = Vec::new();
        paths_in_tokens(m.tokens.clone(), &mut paths);
        paths.iter().for_each(|p| self.name(p));
        visit::visit_macro(self, m);
    }

    fn visit_item_fn(&mut self, f: &'ast syn::ItemFn) {
        self.function(&f.sig, &f.block);
        visit::visit_item_fn(self, f);
    }

    fn visit_impl_item_fn(&mut self, f: &'ast syn::ImplItemFn) {
        if !test_only(&f.attrs) {
            self.function(&f.sig, &f.block);
            visit::visit_impl_item_fn(self, f);
        }
    }

    fn visit_trait_item_fn(&mut self, f: &'ast syn::TraitItemFn) {
        if let Some(body) = &f.default {
            self.function(&f.sig, body);
        }
        visit::visit_trait_item_fn(self, f);
    }
}

/// The layers each layer's files name, by layer.
fn layers_used(root: &Path) -> BTreeMap<&'static str, BTreeSet<String>> {
    let known: BTreeSet<&str> = ALLOWED.iter().map(|(l, _)| *l).collect();
    ALLOWED
        .iter()
        .map(|(layer, _)| {
            let mut used = BTreeSet::new();
            for file in layer_files(root, layer) {
                used.extend(FileReader::read(root, &file).layers.into_iter().filter(|n| n != layer && known.contains(n.as_str())));
            }
            (*layer, used)
        })
        .collect()
}

/// Every import that breaks `ALLOWED`, as "file imports layer".
fn wrong_way_imports(root: &Path) -> Vec<String> {
    let mut out = Vec::new();
    for (layer, allowed) in ALLOWED {
        for file in layer_files(root, layer) {
            for named in FileReader::read(root, &file).layers {
                let known = ALLOWED.iter().any(|(l, _)| *l == named);
                if known && named != *layer && !allowed.contains(&named.as_str()) {
                    out.push(format!("{} imports crate::{named}", file.strip_prefix(root).unwrap_or(&file).display()));
                }
            }
        }
    }
    out
}

/// Every layer that `ALLOWED` lets a layer import and none of its files does, as "layer: other":
/// the table says what each layer uses, not what it might.
fn unused_allowances(root: &Path) -> Vec<String> {
    let used = layers_used(root);
    let mut out = Vec::new();
    for (layer, allowed) in ALLOWED {
        for a in *allowed {
            if !used[layer].contains(*a) {
                out.push(format!("{layer}: {a}"));
            }
        }
    }
    out
}

/// Every library function longer than `MAX_FN_LINES` without a `// long:` reason above it, as
/// "file:line name (n lines)".
fn long_functions(root: &Path) -> Vec<String> {
    let mut out = Vec::new();
    for file in rust_files(root) {
        let text = fs::read_to_string(&file).expect("a readable source file");
        let lines: Vec<&str> = text.lines().collect();
        for f in FileReader::read(root, &file).fns {
            let n = f.last - f.first + 1;
            let excused = (0..f.first - 1)
                .rev()
                .take_while(|&k| lines[k].trim_start().starts_with("//") || lines[k].trim_start().starts_with("#["))
                .any(|k| lines[k].trim_start().starts_with("// long:"));
            if n > MAX_FN_LINES && !excused {
                out.push(format!("{}:{} {} ({n} lines)", file.strip_prefix(root).unwrap_or(&file).display(), f.first, f.name));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layers_in(module: &str, text: &str) -> Vec<String> {
        let module = module.split("::").filter(|m| !m.is_empty()).map(String::from).collect();
        FileReader::of_source(module, text).expect("the planted source parses").layers.into_iter().collect()
    }

    #[test]
    fn no_layer_imports_one_above_it() {
        let wrong = wrong_way_imports(&harness_dir());
        assert!(wrong.is_empty(), "imports against the layer rule (harness/layers.rs ALLOWED):\n{}", wrong.join("\n"));
    }

    #[test]
    fn the_table_allows_only_what_each_layer_uses() {
        let unused = unused_allowances(&harness_dir());
        assert!(unused.is_empty(), "ALLOWED lets these layers import layers they never name (drop them):\n{}", unused.join("\n"));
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
    fn every_form_of_import_is_caught() {
        // Grouped and nested.
        assert_eq!(layers_in("flow::lift", "use crate::{run::a, sim::{b, c}};"), ["run", "sim"]);
        // Multi-line, with a glob and a rename.
        assert_eq!(layers_in("flow", "use crate::{\n    report::*,\n    video::Clip as C,\n};"), ["report", "video"]);
        // Up out of the layer with `super::super`, and staying inside it with one `super`.
        assert_eq!(layers_in("flow::wire::frame", "fn f() { super::super::super::judge::x(); }"), ["judge"]);
        assert_eq!(layers_in("flow::wire::frame", "use super::super::lift::Y;"), ["flow"]);
        // A path in an expression, a type and a macro's tokens.
        assert_eq!(
            layers_in("flow", "fn f(x: crate::spec::T) { crate::sim::g(); println!(\"{}\", crate::run::h()); }"),
            ["run", "sim", "spec"]
        );
        // An inline module is a module of its own for `super`.
        assert_eq!(layers_in("flow", "mod inner { use super::super::control::K; }"), ["control"]);
    }

    #[test]
    fn comments_strings_and_test_code_are_not_imports() {
        assert!(layers_in("flow", "/// see [`crate::run::y`]\nfn f() { let s = \"crate::report\"; } // crate::video").is_empty());
        // `#[cfg(test)]` on any item, whatever its visibility; `pub(crate) mod tests` without it is library code.
        assert!(layers_in("flow", "#[cfg(test)]\npub(crate) mod tests {\n    use crate::run::x;\n}").is_empty());
        assert!(layers_in("flow", "#[cfg(test)]\nfn helper() { crate::run::x(); }").is_empty());
        assert_eq!(layers_in("flow", "pub(crate) mod tests {\n    use crate::run::x;\n}"), ["run"]);
    }

    #[test]
    fn a_function_spans_its_fn_line_to_its_closing_brace_whatever_its_strings_hold() {
        let text = "fn a() {\n    let s = \"}\";\n    let c = '{';\n    if x { y }\n}\nfn b() {}\nstruct S;\nimpl S {\n    pub(crate) const fn m(&self)\n    {\n    }\n}\n";
        let fns = FileReader::of_source(vec![], text).expect("parses").fns;
        let spans: Vec<(&str, usize, usize)> = fns.iter().map(|f| (f.name.as_str(), f.first, f.last)).collect();
        assert_eq!(spans, [("a", 1, 5), ("b", 6, 6), ("m", 9, 11)]);
    }

    #[test]
    fn a_file_knows_its_module() {
        let root = Path::new("/h");
        assert_eq!(module_of(root, Path::new("/h/sim/mujoco/bare_engine.rs")), ["sim", "mujoco", "bare_engine"]);
        assert_eq!(module_of(root, Path::new("/h/run/mod.rs")), ["run"]);
        assert!(module_of(root, Path::new("/h/lib.rs")).is_empty());
        assert_eq!(layer_of(&["run".into()], &["super".into(), "super".into(), "x".into()]), None);
    }
}
