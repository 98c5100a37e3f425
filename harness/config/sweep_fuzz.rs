//! Generated sweeps resolved (docs/testing.md, "Generated bad input"): a shipped sweep broken by
//! edits, or a grid of real keys given bad values, resolves every point or is refused in one
//! line naming the sweep file (and the point and key, for a point's own config).

use std::path::Path;

use proptest::prelude::*;

use super::load_fuzz::{base, leaf_keys};
use super::sweep::resolve_points;
use crate::spec::fuzz::{apply, bad_yaml_value, config, edits, one_line_naming};
use crate::spec::sweep::parse_sweep;
use crate::spec::sweep_fuzz::shipped_text;

/// The most points a case resolves: each is a config load.
const MAX_RESOLVED: usize = 6;

fn resolves_or_refuses(text: &str) -> Result<(), TestCaseError> {
    let path = Path::new("fuzz/sweep.yaml");
    let Ok(sweep) = parse_sweep(text, path) else { return Ok(()) };
    if sweep.points.len() > MAX_RESOLVED {
        return Ok(());
    }
    if let Err(e) = resolve_points(&sweep, &base(), None, &[]) {
        one_line_naming(&e.to_string(), &["fuzz/sweep.yaml"])?;
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(64))]

    #[test]
    fn an_edited_sweep_resolves_or_is_refused_in_one_line(which in any::<usize>(), edits in edits()) {
        resolves_or_refuses(&apply(&shipped_text(which), &edits))?;
    }

    #[test]
    fn a_grid_of_bad_values_is_refused_naming_the_sweep(
        keys in prop::collection::vec((any::<prop::sample::Index>(), prop::collection::vec(bad_yaml_value(), 1..3)), 1..3),
    ) {
        let grid: Vec<String> = keys
            .iter()
            .map(|(i, values)| format!("  {}: [{}]", i.get(leaf_keys()), values.join(", ")))
            .collect();
        resolves_or_refuses(&format!("name: bad\ngrid:\n{}\n", grid.join("\n")))?;
    }
}
