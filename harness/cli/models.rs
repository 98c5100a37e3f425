//! `flowbench models`: the built-in model kinds, their string and map forms, and the `noisy`
//! wrapper's parameters, printed from the table the model parser itself reads
//! (`spec::model::MODEL_KINDS`, `NOISE_PARAMS`).

use std::fmt::Write as _;

use anyhow::Result;
use clap::Args;

use flowbench::spec::model::{MODEL_KINDS, NOISE_PARAMS};

use crate::output::print_out;

#[derive(Args)]
pub struct ModelsArgs {}

pub fn models_command(_: ModelsArgs) -> Result<()> {
    print_out(&models_text())
}

/// The table, as printed.
pub fn models_text() -> String {
    let mut text = String::from("Models (--model STRING, or run.model as a map with `kind` and its fields; docs/models.md):\n\n");
    for k in MODEL_KINDS {
        let privileged = if k.privileged { " [privileged: reads simulator state]" } else { "" };
        let _ = writeln!(text, "{:<9} {}{privileged}", k.kind, k.about);
        let _ = writeln!(text, "{:<9} string: {}", "", k.string_form.unwrap_or("(map form only)"));
        let fields = if k.fields.is_empty() { "(none)".to_string() } else { k.fields.join(", ") };
        let _ = writeln!(text, "{:<9} map fields: {fields}", "");
    }
    text += "\nnoisy parameters (noisy:sigma=2,scale=0.8 or map fields), with their defaults:\n\n";
    for p in NOISE_PARAMS {
        let _ = writeln!(text, "  {:<13} {:<4} {}", p.key, p.default, p.about);
    }
    text
}
