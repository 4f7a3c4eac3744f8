//! The smoke run of the fuzz targets (fuzz/bodies.rs) in the test suite: every input a fuzzer found a crash with
//! (fuzz/regressions/), the corpus of `make fuzz` (fuzz/corpus/, both checked in; at most `CORPUS_INPUTS` of it per
//! target, so that the run stays fast however the corpus grows), and a fixed number of seeded random inputs per
//! target, so that `make test` exercises what `make fuzz` does at length.

#[path = "../../../fuzz/bodies.rs"]
mod bodies;

use resect_core::rng::Rng;
use std::path::Path;

const RANDOM_INPUTS: usize = 20_000;
/// The most corpus inputs per target (a minimized corpus has a few hundred to a few thousand).
const CORPUS_INPUTS: usize = 4_000;

/// The first `limit` files of fuzz/`folder`/`target` in the order of their names (libFuzzer names them by their
/// hash), each with its path.
fn saved_inputs(folder: &str, target: &str, limit: usize) -> Vec<(String, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz")
        .join(folder)
        .join(target);
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut paths: Vec<_> = entries
        .filter_map(|e| Some(e.ok()?.path()))
        .filter(|p| p.is_file())
        .collect();
    paths.sort();
    paths.truncate(limit);
    paths
        .iter()
        .map(|p| {
            let bytes = std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            (
                format!(
                    "fuzz/{folder}/{target}/{}",
                    p.file_name().unwrap().to_string_lossy()
                ),
                bytes,
            )
        })
        .collect()
}

fn random_inputs(seed: u64) -> impl Iterator<Item = (String, Vec<u8>)> {
    let mut rng = Rng::new(seed);
    (0..RANDOM_INPUTS).map(move |k| {
        let len = rng.below(600);
        let bytes = (0..len).map(|_| rng.below(256) as u8).collect();
        (format!("random input {k} of seed {seed}"), bytes)
    })
}

/// Every input of `target` through `body`; a failure names the input it failed on.
fn smoke(target: &str, body: fn(&[u8]), seed: u64) {
    let regressions = saved_inputs("regressions", target, usize::MAX);
    let corpus = saved_inputs("corpus", target, CORPUS_INPUTS);
    for (name, input) in regressions
        .into_iter()
        .chain(corpus)
        .chain(random_inputs(seed))
    {
        if let Err(panic) = std::panic::catch_unwind(|| body(&input)) {
            let what = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            panic!("{target} failed on {name}: {what}");
        }
    }
}

#[test]
fn pnp() {
    smoke("pnp", bodies::pnp, 1);
}

#[test]
fn gpnp() {
    smoke("gpnp", bodies::gpnp, 2);
}

#[test]
fn ransac() {
    smoke("ransac", bodies::ransac, 3);
}

#[test]
fn camera_models() {
    smoke("camera_models", bodies::camera_models, 4);
}
