//! What the property tests of the parsers share (docs/testing.md, "Generated bad input"): the
//! case count, the check every refusal passes, and the edits that turn a valid document (YAML
//! text, or the bytes of a reply or a shard) into a broken one. Tests only.

use proptest::prelude::*;
use proptest::test_runner::Config;

/// The cases a property runs: `default` (what `make test` runs) times `FLOWBENCH_FUZZ_SCALE`
/// (`make fuzz` sets 20), or exactly `PROPTEST_CASES` when that is set. No failure file is
/// written: a case the generation finds is pinned by a unit test of its own, beside the fix.
pub fn config(default: u32) -> Config {
    let env = |name: &str| std::env::var(name).ok().and_then(|s| s.parse::<u32>().ok());
    let cases = env("PROPTEST_CASES").unwrap_or_else(|| default.saturating_mul(env("FLOWBENCH_FUZZ_SCALE").unwrap_or(1)));
    Config { cases, failure_persistence: None, max_shrink_iters: 4096, ..Config::default() }
}

/// A refusal as the project gives them: one line, not empty, naming one of `names` (the file,
/// the flag, the key).
pub fn one_line_naming(message: &str, names: &[&str]) -> Result<(), TestCaseError> {
    prop_assert!(!message.trim().is_empty(), "an empty message");
    prop_assert!(!message.contains('\n') && !message.contains('\r'), "more than one line: {message:?}");
    prop_assert!(names.iter().any(|n| message.contains(n)), "names none of {names:?}: {message}");
    Ok(())
}

/// A value that breaks a YAML document where a value stood: wrong types, numbers out of any
/// range, NaN and infinities, nesting deep enough to hurt a recursive parser, aliases, tags.
pub fn bad_yaml_value() -> impl Strategy<Value = String> {
    let fixed = prop::sample::select(vec![
        "~",
        "null",
        "true",
        "no",
        "''",
        "\"\"",
        "[]",
        "{}",
        "[1, 2]",
        "{a: 1}",
        ".nan",
        ".NaN",
        ".inf",
        "-.inf",
        "-1",
        "0",
        "-0.0",
        "1e400",
        "-1e400",
        "1e-400",
        "4.9e-324",
        "1.7976931348623157e308",
        "9223372036854775807",
        "9223372036854775808",
        "18446744073709551616",
        "-9223372036854775809",
        "0x7fffffffffffffff",
        "0o777",
        "1_000",
        "!!binary aGVsbG8=",
        "!!str 1",
        "!custom x",
        "&a [*a]",
        "*nowhere",
        "|\n  block",
        ">-\n  folded",
        "\"\\u0000\"",
        "\"\\ud800\"",
        "'it''s'",
        "\"a\\nb\"",
        "\"tab\\there\"",
        "'two\n\n  lines'",
        "- a\n- b",
        "a: b: c",
        "[",
        "]",
        "{",
        "}",
        ":",
        "? x",
        "%YAML 1.2",
        "---",
        "...",
        "#",
        "@",
        "`",
        "\t",
        "é",
        "🚀",
    ])
    .prop_map(String::from);
    prop_oneof![
        6 => fixed,
        2 => any::<f64>().prop_map(|x| format!("{x:e}")),
        2 => any::<i64>().prop_map(|x| x.to_string()),
        1 => any::<u64>().prop_map(|x| x.to_string()),
        2 => "\\PC{0,16}",
        1 => (1usize..3000).prop_map(|n| format!("{}1{}", "[".repeat(n), "]".repeat(n))),
        1 => (1usize..3000).prop_map(|n| format!("{}1{}", "{a: ".repeat(n), "}".repeat(n))),
        1 => (1usize..12).prop_map(billion_laughs),
    ]
}

/// `n` levels of aliases, each ten of the level below: 10^n nodes from a few bytes.
fn billion_laughs(n: usize) -> String {
    let mut levels = vec!["&l0 [x, x, x, x, x, x, x, x, x, x]".to_string()];
    for i in 1..n {
        levels.push(format!("&l{i} [{}]", vec![format!("*l{}", i - 1); 10].join(", ")));
    }
    format!("[{}]", levels.join(", "))
}

/// One edit of a text document's lines (a line index or a byte offset, taken modulo the text).
#[derive(Debug, Clone)]
pub enum Edit {
    /// The value after the line's `key:` (or `- `) replaced, or the whole line when it has neither.
    Value(usize, String),
    /// The `j`-th number of the line (inside a flow map or list too) replaced.
    Number(usize, usize, String),
    /// The line removed.
    Remove(usize),
    /// The line written twice (a duplicate key, or an item more).
    Duplicate(usize),
    /// A key the schema lacks, beside the line, at its indentation.
    Unknown(usize, String),
    /// The line moved in or out by `n` spaces.
    Indent(usize, i8),
    /// The text cut at the byte offset.
    Truncate(usize),
    /// Text put in at the byte offset.
    Insert(usize, String),
}

pub fn edit() -> impl Strategy<Value = Edit> {
    let line = any::<usize>();
    prop_oneof![
        8 => (line, bad_yaml_value()).prop_map(|(i, v)| Edit::Value(i, v)),
        6 => (line, any::<usize>(), bad_number()).prop_map(|(i, j, v)| Edit::Number(i, j, v)),
        3 => line.prop_map(Edit::Remove),
        2 => line.prop_map(Edit::Duplicate),
        2 => (line, "[a-z_]{1,12}").prop_map(|(i, k)| Edit::Unknown(i, k)),
        1 => (line, -4i8..=4).prop_map(|(i, n)| Edit::Indent(i, n)),
        1 => any::<usize>().prop_map(Edit::Truncate),
        2 => (any::<usize>(), prop_oneof!["\\PC{0,8}", bad_yaml_value(), Just("\n".to_string())]).prop_map(|(at, s)| Edit::Insert(at, s)),
    ]
}

/// A few edits, applied in turn.
pub fn edits() -> impl Strategy<Value = Vec<Edit>> {
    prop::collection::vec(edit(), 1..4)
}

/// `text` with `edits` applied in turn.
pub fn apply(text: &str, edits: &[Edit]) -> String {
    edits.iter().fold(text.to_string(), |t, e| apply_one(&t, e))
}

fn apply_one(text: &str, edit: &Edit) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    if lines.is_empty() {
        lines.push(String::new());
    }
    let n = lines.len();
    let indent = |l: &str| l.len() - l.trim_start_matches(' ').len();
    match edit {
        Edit::Value(i, v) => {
            let l = &lines[i % n];
            let cut = l.find(": ").map(|c| c + 2).or_else(|| l.find("- ").map(|c| c + 2)).unwrap_or(0);
            lines[i % n] = format!("{}{v}", &l[..cut]);
        }
        Edit::Number(i, j, v) => {
            let l = &lines[i % n];
            let numbers = number_spans(l);
            if let Some(&(a, b)) = numbers.get(j % numbers.len().max(1)) {
                lines[i % n] = format!("{}{v}{}", &l[..a], &l[b..]);
            }
        }
        Edit::Remove(i) => {
            lines.remove(i % n);
        }
        Edit::Duplicate(i) => lines.insert(i % n, lines[i % n].clone()),
        Edit::Unknown(i, key) => {
            let pad = " ".repeat(indent(&lines[i % n]));
            lines.insert(i % n + 1, format!("{pad}{key}: 1"));
        }
        Edit::Indent(i, by) => {
            let l = &lines[i % n];
            let keep = indent(l) as i64 + i64::from(*by);
            lines[i % n] = format!("{}{}", " ".repeat(keep.max(0) as usize), l.trim_start_matches(' '));
        }
        Edit::Truncate(at) => return text[..floor_char(text, at % (text.len() + 1))].to_string(),
        Edit::Insert(at, s) => {
            let at = floor_char(text, at % (text.len() + 1));
            return format!("{}{s}{}", &text[..at], &text[at..]);
        }
    }
    lines.join("\n") + "\n"
}

/// The byte spans of the numbers in `line`: runs of digits with their sign, point and exponent.
fn number_spans(line: &str) -> Vec<(usize, usize)> {
    let b = line.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() && (i == 0 || !b[i - 1].is_ascii_alphanumeric() && b[i - 1] != b'_') {
            let start = if i > 0 && b[i - 1] == b'-' { i - 1 } else { i };
            let mut end = i;
            while end < b.len() && (b[end].is_ascii_digit() || b".eE-+".contains(&b[end])) {
                end += 1;
            }
            out.push((start, end));
            i = end;
        } else {
            i += 1;
        }
    }
    out
}

/// A number that breaks a rule: out of any sensible range, not finite, or not a number at all.
pub fn bad_number() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec![
            ".nan",
            ".inf",
            "-.inf",
            "0",
            "-0",
            "-1",
            "1e308",
            "-1e308",
            "1e400",
            "1e-320",
            "1.5",
            "255",
            "256",
            "65536",
            "4294967296",
            "18446744073709551616",
            "-9223372036854775809",
            "x",
            "~",
            "[]"
        ])
        .prop_map(String::from),
        any::<f64>().prop_map(|x| format!("{x:e}")),
        (-1e4f64..1e4).prop_map(|x| format!("{x}")),
        any::<i64>().prop_map(|x| x.to_string()),
    ]
}

/// The largest char boundary of `text` at or below `at`.
fn floor_char(text: &str, at: usize) -> usize {
    (0..=at.min(text.len())).rev().find(|&i| text.is_char_boundary(i)).unwrap_or(0)
}

/// One edit of a byte string (an offset taken modulo its length).
#[derive(Debug, Clone)]
pub enum ByteEdit {
    /// One bit flipped.
    Flip(usize, u8),
    /// One byte set.
    Set(usize, u8),
    /// Cut at the offset.
    Truncate(usize),
    /// Bytes put in at the offset.
    Insert(usize, Vec<u8>),
    /// A run of bytes removed.
    Remove(usize, usize),
}

pub fn byte_edit() -> impl Strategy<Value = ByteEdit> {
    prop_oneof![
        4 => (any::<usize>(), 0u8..8).prop_map(|(at, bit)| ByteEdit::Flip(at, bit)),
        3 => (any::<usize>(), prop_oneof![Just(0u8), Just(0xff), Just(b'9'), Just(b'\n'), any::<u8>()]).prop_map(|(at, b)| ByteEdit::Set(at, b)),
        1 => any::<usize>().prop_map(ByteEdit::Truncate),
        1 => (any::<usize>(), prop::collection::vec(any::<u8>(), 1..16)).prop_map(|(at, b)| ByteEdit::Insert(at, b)),
        1 => (any::<usize>(), 1usize..64).prop_map(|(at, n)| ByteEdit::Remove(at, n)),
    ]
}

/// `bytes` with each edit applied in turn, every offset mapped into `within(len)` first (the
/// whole string, or the parts of it worth breaking).
pub fn apply_bytes(bytes: &[u8], edits: &[ByteEdit], within: impl Fn(usize, usize) -> usize) -> Vec<u8> {
    let mut b = bytes.to_vec();
    for e in edits {
        let len = b.len();
        let at = |i: usize| if len == 0 { 0 } else { within(i, len).min(len - 1) };
        match e {
            ByteEdit::Flip(i, bit) if len > 0 => b[at(*i)] ^= 1u8 << *bit,
            ByteEdit::Set(i, v) if len > 0 => b[at(*i)] = *v,
            ByteEdit::Truncate(i) => b.truncate(at(*i)),
            ByteEdit::Insert(i, v) => {
                let p = at(*i);
                b.splice(p..p, v.iter().copied());
            }
            ByteEdit::Remove(i, n) if len > 0 => {
                let p = at(*i);
                b.drain(p..(p + n).min(len));
            }
            _ => {}
        }
    }
    b
}

/// Any offset of a string of `len` bytes.
pub fn anywhere(i: usize, len: usize) -> usize {
    i % len.max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edits_do_what_they_say() {
        let text = "a: 1\nb:\n  c: 2\n";
        assert_eq!(apply(text, &[Edit::Value(2, ".nan".into())]), "a: 1\nb:\n  c: .nan\n");
        assert_eq!(apply(text, &[Edit::Remove(0)]), "b:\n  c: 2\n");
        assert_eq!(apply("p: {x_m: [0.66, -0.7]}", &[Edit::Number(0, 1, "9".into())]), "p: {x_m: [0.66, 9]}\n");
        assert_eq!(apply(text, &[Edit::Unknown(2, "zz".into())]), "a: 1\nb:\n  c: 2\n  zz: 1\n");
        assert_eq!(apply(text, &[Edit::Truncate(3)]), "a: ");
        assert_eq!(apply_bytes(b"abc", &[ByteEdit::Flip(4, 0), ByteEdit::Remove(0, 9)], anywhere), b"");
        assert_eq!(apply_bytes(b"abc", &[ByteEdit::Insert(1, vec![b'x'])], anywhere), b"axbc");
        // Ten levels of ten aliases: YAML that a naive expansion makes 10^10 nodes of.
        assert!(billion_laughs(3).contains("&l2 [*l1"), "{}", billion_laughs(3));
    }
}
