//! The Python exception hierarchy: ResectError and its three subclasses, with the attributes that say what was
//! wrong (set on an instance by `convert::to_py_err` from the core error's fields, None on the class).

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

create_exception!(
    _resect,
    ResectError,
    PyValueError,
    "Base class of every error resect raises.\n\
     \n\
     Besides its message, an error says what was wrong in attributes, each None where the error does not know it:\n\
     \n\
     - reason: the cause, a stable snake_case name: length_mismatch, not_finite, not_a_direction, out_of_range,\n\
       unknown_name, too_few_points, wrong_count, behind_image_plane, too_few_features, zero_length_line\n\
       (InputError), degenerate_configuration,\n\
       too_few_distinct_points, wrong_scene_kind (DegenerateError), no_pose_found (NoSolutionError), and\n\
       invalid_input, degenerate, no_solution for the errors known by their message only. None for the checks\n\
       made before conversion (types, dtypes, shapes), which set argument only.\n\
     - argument: the argument at fault (the parameter of out_of_range, object_points for too_few_distinct_points).\n\
     - index (int), value (the row's values, list of floats; the value given, a float, for out_of_range): where\n\
       an array argument is wrong.\n\
     - actual, expected (int) and reference (str): the length of argument and of the argument it must match.\n\
     - parameter, requirement (str): the parameter out of range and what it must be.\n\
     - what, name (str), choices (list of str): an unknown name and the names that exist.\n\
     - method (str), required, actual (int), hint (str): a method given too few points or the wrong count.\n\
     - distinct, total (int): the distinct object point positions and the rows given (too_few_distinct_points).\n\
     - points, lines (int): the points and lines given (too_few_features).\n\
     - coplanar (bool): whether the points given are coplanar (wrong_scene_kind).\n\
     - required, in_front (int), behind (list of int): the bearings with z > 0 a method needs and has.\n\
     - configuration (str): coincident_points, collinear_points, collinear_generalized, parallel_rays, central_rays, parallel_lines or concurrent_lines.\n\
     - method, count (int), what (str): the method that found no pose, on how many correspondences."
);
create_exception!(
    _resect,
    InputError,
    ResectError,
    "Wrong shapes, non-finite values, mismatched counts, too few points or bad parameters.\n\
     \n\
     reason and its attributes: length_mismatch (argument, actual, reference, expected), not_finite (argument,\n\
     index, value), not_a_direction (argument, index, value), out_of_range (parameter, argument, value,\n\
     requirement), unknown_name (what, name, choices), too_few_points (method, required, actual), wrong_count\n\
     (method, required, actual, hint), behind_image_plane (method, required, in_front, behind), too_few_features\n\
     (method, required, points, lines), zero_length_line (argument, index), invalid_input (none); None with\n\
     argument for a wrong type, dtype or shape. See ResectError."
);
create_exception!(
    _resect,
    DegenerateError,
    ResectError,
    "The geometry does not determine a pose (collinear points, parallel rays, ...).\n\
     \n\
     reason and its attributes: degenerate_configuration (configuration), too_few_distinct_points (method,\n\
     required, distinct, total, argument), wrong_scene_kind (method, coplanar), degenerate (none). See ResectError."
);
create_exception!(
    _resect,
    NoSolutionError,
    ResectError,
    "The method ran but found no acceptable pose.\n\
     \n\
     reason and its attributes: no_pose_found (method, count, what), no_solution (none). See ResectError."
);

/// The attributes an error may carry (see ResectError's docstring), None on the class.
pub const ATTRIBUTES: [&str; 24] = [
    "reason",
    "argument",
    "index",
    "value",
    "actual",
    "expected",
    "reference",
    "parameter",
    "requirement",
    "what",
    "name",
    "choices",
    "method",
    "required",
    "hint",
    "distinct",
    "total",
    "coplanar",
    "in_front",
    "behind",
    "configuration",
    "count",
    "points",
    "lines",
];

/// Add the four classes to the module, [`ATTRIBUTES`] None on ResectError.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let base = py.get_type::<ResectError>();
    for name in ATTRIBUTES {
        base.setattr(name, py.None())?;
    }
    m.add("ResectError", base)?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("DegenerateError", py.get_type::<DegenerateError>())?;
    m.add("NoSolutionError", py.get_type::<NoSolutionError>())?;
    Ok(())
}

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
