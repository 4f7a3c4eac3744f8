//! Python bindings of resect-core: numpy in and out, core errors as Python exceptions, the GIL released around
//! the solvers. Shapes and dtypes are normalized by the Python layer (`python/resect`); this layer checks them
//! again and never panics across the boundary.

use pyo3::prelude::*;

mod batch;
mod camera;
mod convert;
mod devices;
mod errors;
mod gpnp;
mod intersect;
mod intrinsics;
mod lines;
mod minimal;
mod precision;
mod results;
mod robust;
mod rotation;
mod sim;
mod solve;
mod solvers;
mod track;

#[pymodule]
fn _resect(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("LIMITS", limits(m.py())?)?;
    errors::register(m)?;
    batch::register(m)?;
    camera::register(m)?;
    gpnp::register(m)?;
    intersect::register(m)?;
    intrinsics::register(m)?;
    lines::register(m)?;
    precision::register(m)?;
    minimal::register(m)?;
    devices::register(m)?;
    results::register(m)?;
    robust::register(m)?;
    rotation::register(m)?;
    sim::register(m)?;
    solve::register(m)?;
    solvers::register(m)?;
    track::register(m)?;
    #[cfg(feature = "test-panic")]
    m.add_function(pyo3::wrap_pyfunction!(errors::_panic_for_tests, m)?)?;
    Ok(())
}

/// The core's bounds on caller-chosen sizes (`resect_core::limits`), by name, for the Python checks to read.
fn limits(py: Python<'_>) -> PyResult<Bound<'_, pyo3::types::PyDict>> {
    use resect_core::limits as l;
    let d = pyo3::types::PyDict::new(py);
    for (name, value) in [
        ("max_iterations", l::MAX_ITERATIONS),
        ("max_scene_points", l::MAX_SCENE_POINTS),
        ("max_triples", l::MAX_TRIPLES),
        ("max_triple_work", l::MAX_TRIPLE_WORK),
        ("max_grid_side", l::MAX_GRID_SIDE),
        ("max_grid_cells", l::MAX_GRID_CELLS),
        ("max_curve_samples", l::MAX_CURVE_SAMPLES),
    ] {
        d.set_item(name, value)?;
    }
    Ok(d)
}
