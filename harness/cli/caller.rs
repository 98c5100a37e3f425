//! Who started a run (`run --caller`), and the advice the run prints worded for them: a run that
//! `flowbench.evaluate` started is resumed by calling it again with `resume=True`, never with
//! `flowbench run --resume`, which would find no model server (evaluate serves the model only
//! while its call lasts).

use std::path::Path;

use clap::ValueEnum;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ValueEnum)]
pub enum Caller {
    /// A shell: the advice is flowbench's own flags.
    #[default]
    Cli,
    /// `flowbench.evaluate` (docs/python.md): the advice is its arguments.
    Python,
}

impl Caller {
    /// How the caller asks to resume: `--resume` or `resume=True`.
    pub fn resume(self) -> &'static str {
        match self {
            Caller::Cli => "--resume",
            Caller::Python => "resume=True",
        }
    }

    /// How the caller gives `n` trials: `--trials N` or `trials=N`.
    pub fn trials(self, n: u32) -> String {
        match self {
            Caller::Cli => format!("--trials {n}"),
            Caller::Python => format!("trials={n}"),
        }
    }

    /// What the caller changes a run with: the flags or the arguments.
    pub fn flags(self) -> &'static str {
        match self {
            Caller::Cli => "the flags",
            Caller::Python => "the arguments",
        }
    }

    /// The command that continues the run in `dir`: `program run --resume DIR`, or the Python
    /// call with `resume=True` (the run's recorded config supplies everything else, and the
    /// model server comes back on the port it recorded).
    pub fn resume_command(self, program: &str, dir: &Path) -> String {
        let dir = dir.display().to_string();
        match self {
            Caller::Cli => format!("{} run --resume {}", shell_word(program), shell_word(&dir)),
            Caller::Python => format!("flowbench.evaluate(model, out={}, resume=True)", python_str(&dir)),
        }
    }
}

/// `word` as a shell reads it back: quoted when it holds anything but plain path characters.
pub fn shell_word(word: &str) -> String {
    let plain = !word.is_empty() && word.chars().all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c));
    if plain {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}

/// `text` as a Python string literal, as `repr` writes a plain one: single quotes, with
/// backslashes, quotes and control characters escaped.
fn python_str(text: &str) -> String {
    let mut out = String::from("'");
    for c in text.chars() {
        match c {
            '\\' => out.push_str(r"\\"),
            '\'' => out.push_str(r"\'"),
            '\n' => out.push_str(r"\n"),
            c if c.is_control() => out.push_str(&format!("\\x{:02x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('\'');
    out
}
