//! The bounds on the sizes a caller chooses (scene points, random triples, grid cells, curve samples, RANSAC
//! iterations), checked before anything is allocated or looped over, so that no argument aborts the process on a
//! failed allocation or runs for hours. Each is generous for real use; docs/reliability.md lists them.

use crate::error::{Error, Result};

/// Points or rays of a simulated scene.
pub const MAX_SCENE_POINTS: usize = 1_000_000;
/// Random triples of the generalized initialization (each keeps up to 8 candidate poses).
pub const MAX_TRIPLES: usize = 100_000;
/// Random triples times points: the work of ranking every candidate over every point.
pub const MAX_TRIPLE_WORK: usize = 1_000_000_000;
/// Rows or columns of a ray map's calibration grid.
pub const MAX_GRID_SIDE: usize = 100_000;
/// Cells of a ray map's calibration grid (rows times columns).
pub const MAX_GRID_CELLS: usize = 1_000_000;
/// Samples along a stereo matching curve.
pub const MAX_CURVE_SAMPLES: usize = 10_000;
/// Iterations of a refinement or of RANSAC.
pub const MAX_ITERATIONS: usize = 1_000_000;

/// An [`Error::OutOfRange`] naming `parameter` unless `value <= max` (`requirement` says the bound in words).
pub fn check_at_most(
    parameter: &'static str,
    value: usize,
    max: usize,
    requirement: &'static str,
) -> Result<()> {
    if value <= max {
        Ok(())
    } else {
        Err(Error::OutOfRange {
            parameter,
            value: value as f64,
            requirement,
        })
    }
}

/// [`check_at_most`] on the `max_iterations` of a refinement or of RANSAC ([`MAX_ITERATIONS`]).
pub fn check_iterations(max_iterations: usize) -> Result<()> {
    check_at_most(
        "max_iterations",
        max_iterations,
        MAX_ITERATIONS,
        "<= 1000000",
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bound_itself_passes_and_one_more_names_the_parameter() {
        assert!(check_at_most("triples", MAX_TRIPLES, MAX_TRIPLES, "<= 100000").is_ok());
        let e = check_at_most("triples", MAX_TRIPLES + 1, MAX_TRIPLES, "<= 100000").unwrap_err();
        assert!(
            matches!(
                e,
                Error::OutOfRange {
                    parameter: "triples",
                    ..
                }
            ),
            "{e}"
        );
    }
}
