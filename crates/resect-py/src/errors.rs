//! The Python exception hierarchy: ResectError and its three subclasses.

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;

create_exception!(
    _resect,
    ResectError,
    PyValueError,
    "Base class of every error resect raises."
);
create_exception!(
    _resect,
    InputError,
    ResectError,
    "Wrong shapes, non-finite values, mismatched counts, too few points or bad parameters."
);
create_exception!(
    _resect,
    DegenerateError,
    ResectError,
    "The geometry does not determine a pose (collinear points, parallel rays, ...)."
);
create_exception!(
    _resect,
    NoSolutionError,
    ResectError,
    "The method ran but found no acceptable pose."
);

/// Runs a binding's body and turns a panic inside it into `ResectError` (an internal error, with what the
/// panic said), so that no Rust panic reaches Python as a `PanicException`.
pub fn guard<T>(body: impl FnOnce() -> pyo3::PyResult<T>) -> pyo3::PyResult<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(body)).unwrap_or_else(|payload| {
        let what = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "no message".into());
        Err(ResectError::new_err(format!(
            "internal error in resect ({what}); please report it with the input that caused it"
        )))
    })
}

/// A deliberate internal panic, for the test that proves `guard` works (built with the `test-panic` feature).
#[cfg(feature = "test-panic")]
#[pyo3::pyfunction]
pub fn _panic_for_tests() -> pyo3::PyResult<()> {
    guard(|| panic!("deliberate panic for the tests"))
}
