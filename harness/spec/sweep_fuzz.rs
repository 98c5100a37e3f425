//! Generated sweep files (docs/testing.md, "Generated bad input"): the shipped sweeps broken by
//! edits are refused in one line ending with the file, and a grid of any size either expands to
//! its product or, past [`MAX_POINTS`], is refused naming `grid` before it is expanded.

use std::path::Path;

use proptest::prelude::*;

use super::fuzz::{apply, config, edits, one_line_naming};
use super::sweep::{parse_sweep, MAX_POINTS};

/// The text of one of the shipped sweep files (`sweeps/*.yaml`), by index, wrapping round.
pub(crate) fn shipped_text(i: usize) -> String {
    let files = super::sweep::shipped_sweep_files();
    let path = &files[i % files.len()];
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn an_edited_sweep_file_is_refused_in_one_line_naming_the_file(which in any::<usize>(), edits in edits()) {
        let path = Path::new("fuzz/sweep.yaml");
        if let Err(e) = parse_sweep(&apply(&shipped_text(which), &edits), path) {
            let msg = e.to_string();
            one_line_naming(&msg, &["fuzz/sweep.yaml"])?;
            prop_assert!(msg.ends_with("fuzz/sweep.yaml"), "{msg}");
        }
    }

    #[test]
    fn a_grid_expands_to_its_product_or_is_refused_past_the_limit(sizes in prop::collection::vec(1usize..12, 1..24)) {
        let keys: Vec<String> = sizes
            .iter()
            .enumerate()
            .map(|(i, &n)| format!("  k{i}.x: [{}]", (0..n).map(|v| v.to_string()).collect::<Vec<_>>().join(", ")))
            .collect();
        let text = format!("name: big\ngrid:\n{}\n", keys.join("\n"));
        let product = sizes.iter().try_fold(1usize, |p, &n| p.checked_mul(n));
        match parse_sweep(&text, Path::new("big.yaml")) {
            Ok(s) => prop_assert_eq!(Some(s.points.len()), product),
            Err(e) => {
                let msg = e.to_string();
                one_line_naming(&msg, &["grid"])?;
                prop_assert!(product.is_none_or(|p| p > MAX_POINTS), "{msg}");
            }
        }
    }
}
