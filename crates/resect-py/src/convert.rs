//! numpy <-> nalgebra conversions and the mapping of core errors onto Python exceptions.

use crate::errors::{DegenerateError, InputError, NoSolutionError};
use nalgebra::{Matrix3, Vector2, Vector3};
use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
    ToPyArray,
};
use pyo3::prelude::*;
use pyo3::IntoPyObjectExt;
use resect_core::{Error, ErrorKind, FieldValue};

/// A core error as the matching Python exception: its message, `reason` and fields as attributes (and
/// `argument` for the errors that blame one under another field's name: `parameter`, the
/// `object_points` of too few distinct points).
pub fn to_py_err(e: Error) -> PyErr {
    let mut fields = e.fields();
    if let Some(argument) = e.argument() {
        if fields.iter().all(|(name, _)| *name != "argument") {
            fields.push(("argument", FieldValue::Str(argument)));
        }
    }
    exception(e.kind(), e.to_string(), Some(e.reason()), &fields)
}

/// The exception of `kind` with `message`, and `reason` (when given) and `fields` set as attributes of the
/// instance (the class's are None).
pub fn exception(
    kind: ErrorKind,
    message: String,
    reason: Option<&str>,
    fields: &[(&str, FieldValue<'_>)],
) -> PyErr {
    let err = match kind {
        ErrorKind::Input => InputError::new_err(message),
        ErrorKind::Degenerate => DegenerateError::new_err(message),
        ErrorKind::NoSolution => NoSolutionError::new_err(message),
    };
    Python::attach(|py| {
        let value = err.value(py);
        let set = || -> PyResult<()> {
            if let Some(reason) = reason {
                value.setattr(pyo3::intern!(py, "reason"), reason)?;
            }
            for (name, field) in fields {
                value.setattr(*name, field_object(py, field)?)?;
            }
            Ok(())
        };
        set().err().unwrap_or(err)
    })
}

/// An InputError of the binding's own checks, with its attributes (see [`exception`]).
pub fn input_error(
    message: String,
    reason: Option<&str>,
    fields: &[(&str, FieldValue<'_>)],
) -> PyErr {
    exception(ErrorKind::Input, message, reason, fields)
}

/// The Python value of a field: str, int, float, bool or a list of them.
fn field_object<'py>(py: Python<'py>, field: &FieldValue<'_>) -> PyResult<Bound<'py, PyAny>> {
    match *field {
        FieldValue::Str(s) => s.into_bound_py_any(py),
        FieldValue::Int(i) => i.into_bound_py_any(py),
        FieldValue::Float(v) => v.into_bound_py_any(py),
        FieldValue::Bool(b) => b.into_bound_py_any(py),
        FieldValue::Floats(v) => v.into_bound_py_any(py),
        FieldValue::Ints(v) => v.into_bound_py_any(py),
        FieldValue::Strs(v) => v.into_bound_py_any(py),
    }
}

/// InputError for an array argument of another shape than `expected` (`(N, 3)`, `(3, 3)`, ...).
pub fn wrong_shape(name: &str, shape: &[usize], expected: &str) -> PyErr {
    input_error(
        format!("{name} has shape {shape:?}; expected {expected}"),
        None,
        &[("argument", FieldValue::Str(name))],
    )
}

/// InputError for a NaN or an infinity at `(row, column)` of the array argument `name`, whose row `values`
/// holds it: reason `not_finite`, the argument, the row as `index` and its values as `value` (the fields of
/// the core's `Error::NotFinite`).
pub fn non_finite(name: &str, row: usize, column: usize, values: &[f64]) -> PyErr {
    input_error(
        format!("{name} holds a non-finite value (NaN or inf) at index ({row}, {column})"),
        Some("not_finite"),
        &[
            ("argument", FieldValue::Str(name)),
            ("index", FieldValue::Int(row)),
            ("value", FieldValue::Floats(values)),
        ],
    )
}

/// InputError for `argument` having `actual` rows where `reference` has `expected` (the fields of the core's
/// `Error::LengthMismatch`), with `message`.
pub fn length_mismatch(
    message: String,
    argument: &str,
    actual: usize,
    reference: &str,
    expected: usize,
) -> PyErr {
    input_error(
        message,
        Some("length_mismatch"),
        &[
            ("argument", FieldValue::Str(argument)),
            ("actual", FieldValue::Int(actual)),
            ("reference", FieldValue::Str(reference)),
            ("expected", FieldValue::Int(expected)),
        ],
    )
}

/// InputError (reason `length_mismatch`) unless there are as many image points as object points.
pub fn check_rows(object_points: usize, image_points: usize) -> PyResult<()> {
    if object_points != image_points {
        return Err(length_mismatch(
            format!(
                "object_points has {object_points} rows but image_points has {image_points}; give one image \
                 point per object point"
            ),
            "image_points",
            image_points,
            "object_points",
            object_points,
        ));
    }
    Ok(())
}

fn expect_columns(shape: &[usize], cols: usize, name: &str) -> PyResult<()> {
    if shape.len() != 2 || shape[1] != cols {
        return Err(wrong_shape(name, shape, &format!("(N, {cols})")));
    }
    Ok(())
}

/// The rows of an (N, C) float64 array, each made into a point by `make`; InputError (naming the argument and the
/// index) for a wrong shape or a NaN or infinite value.
fn rows_of<const C: usize, T>(
    a: &PyReadonlyArray2<'_, f64>,
    name: &str,
    finite: bool,
    make: impl Fn([f64; C]) -> T,
) -> PyResult<Vec<T>> {
    expect_columns(a.shape(), C, name)?;
    // a C-contiguous array is read as one flat slice (several times faster than the strided row view); a
    // Fortran-ordered one is contiguous too, by columns, so the order is checked first
    if let Some(flat) = a.is_c_contiguous().then(|| a.as_slice().ok()).flatten() {
        // the check is a flag over the whole array (no branch per value), the culprit looked up after
        if finite && !flat.iter().fold(true, |ok, x| ok & x.is_finite()) {
            let at = flat.iter().position(|x| !x.is_finite()).unwrap_or(0);
            let row = at / C;
            return Err(non_finite(name, row, at % C, &flat[row * C..row * C + C]));
        }
        let out = flat
            .chunks_exact(C)
            .map(|r| make(std::array::from_fn(|k| r[k])))
            .collect();
        return Ok(out);
    }
    let view = a.as_array();
    let mut out = Vec::with_capacity(view.nrows());
    for (i, r) in view.rows().into_iter().enumerate() {
        let v: [f64; C] = std::array::from_fn(|k| r[k]);
        if let Some(k) = v.iter().position(|x| finite && !x.is_finite()) {
            return Err(non_finite(name, i, k, &v));
        }
        out.push(make(v));
    }
    Ok(out)
}

/// An (N, 3) float64 array of finite values as points.
pub fn points3(a: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<Vector3<f64>>> {
    rows_of::<3, _>(a, name, true, Vector3::from)
}

/// An (N, 2) float64 array of finite values as points.
pub fn points2(a: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<Vector2<f64>>> {
    rows_of::<2, _>(a, name, true, Vector2::from)
}

/// An (M, 6) float64 array of finite values as two 3D points per row (a line's two world points).
pub fn segments3(a: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<[Vector3<f64>; 2]>> {
    rows_of::<6, _>(a, name, true, |r| {
        [
            Vector3::new(r[0], r[1], r[2]),
            Vector3::new(r[3], r[4], r[5]),
        ]
    })
}

/// An (M, 4) float64 array of finite values as two 2D points per row (an image segment's two pixels).
pub fn segments2(a: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<[Vector2<f64>; 2]>> {
    rows_of::<4, _>(a, name, true, |r| {
        [Vector2::new(r[0], r[1]), Vector2::new(r[2], r[3])]
    })
}

/// InputError naming `name` and the index of the first non-finite coordinate of `points`, if any (the message of
/// [`points3`] and [`points2`], for points read unchecked).
pub fn check_finite<const C: usize>(
    points: &[nalgebra::SVector<f64, C>],
    name: &str,
) -> PyResult<()> {
    match points
        .iter()
        .flat_map(|p| p.iter())
        .position(|x| !x.is_finite())
    {
        None => Ok(()),
        Some(at) => Err(non_finite(name, at / C, at % C, points[at / C].as_slice())),
    }
}

/// An (N, 3) float64 array as points, non-finite values kept (for a batch, whose problems are checked one by
/// one by the solver).
pub fn points3_unchecked(a: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<Vector3<f64>>> {
    rows_of::<3, _>(a, name, false, Vector3::from)
}

/// An (N, 2) float64 array as points, non-finite values kept (see [`points3_unchecked`]).
pub fn points2_unchecked(a: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<Vector2<f64>>> {
    rows_of::<2, _>(a, name, false, Vector2::from)
}

/// A (3, 3) float64 array as a matrix.
pub fn matrix3(a: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Matrix3<f64>> {
    if a.shape() != [3, 3] {
        return Err(wrong_shape(name, a.shape(), "(3, 3)"));
    }
    let v = a.as_array();
    Ok(Matrix3::from_fn(|i, j| v[[i, j]]))
}

/// A float64 vector of a fixed length.
pub fn vector<const N: usize>(a: &PyReadonlyArray1<'_, f64>, name: &str) -> PyResult<[f64; N]> {
    let v = a.as_array();
    if v.len() != N {
        return Err(input_error(
            format!("{name} has shape ({},); expected ({N},)", v.len()),
            None,
            &[("argument", FieldValue::Str(name))],
        ));
    }
    Ok(std::array::from_fn(|i| v[i]))
}

/// Points as an (N, 3) array.
pub fn array_from_points3<'py>(py: Python<'py>, pts: &[Vector3<f64>]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = pts.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
    Array2::from_shape_vec((pts.len(), 3), flat)
        .expect("shape matches")
        .into_pyarray(py)
}

/// Points as an (N, 2) array.
pub fn array_from_points2<'py>(py: Python<'py>, pts: &[Vector2<f64>]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = pts.iter().flat_map(|p| [p.x, p.y]).collect();
    Array2::from_shape_vec((pts.len(), 2), flat)
        .expect("shape matches")
        .into_pyarray(py)
}

/// A matrix as a (3, 3) array.
pub fn array_from_matrix3<'py>(py: Python<'py>, m: &Matrix3<f64>) -> Bound<'py, PyArray2<f64>> {
    array_from_rows(py, m.transpose().as_slice(), 3)
}

/// `values` in row-major order as an array of `columns` columns, copied into numpy's own memory (cheaper than
/// handing numpy an owned buffer, which takes a container object too).
pub fn array_from_rows<'py>(
    py: Python<'py>,
    values: &[f64],
    columns: usize,
) -> Bound<'py, PyArray2<f64>> {
    numpy::ndarray::ArrayView2::from_shape((values.len() / columns, columns), values)
        .expect("whole rows")
        .to_pyarray(py)
}

/// A slice as a 1-D array.
pub fn array1<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A method's reported quantities as a dict.
pub fn stats_dict<'py>(
    py: Python<'py>,
    stats: &resect_core::report::Stats,
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    use resect_core::report::Stat;
    let d = pyo3::types::PyDict::new(py);
    let mut strings = STAT_STRINGS.lock().unwrap_or_else(|e| e.into_inner());
    for (key, value) in stats {
        let key = stat_string(py, &mut strings, key);
        match value {
            Stat::Count(c) => d.set_item(key, c)?,
            Stat::Value(v) => d.set_item(key, v)?,
            Stat::Text(t) => d.set_item(key, stat_string(py, &mut strings, t))?,
        }
    }
    Ok(d)
}

/// The Python strings of the stats' names and labels made so far (a few dozen: the names are fixed and the labels
/// few), so that a dict of stats neither builds nor hashes its keys anew. Only taken with the GIL held.
static STAT_STRINGS: std::sync::Mutex<Vec<(String, Py<pyo3::types::PyString>)>> =
    std::sync::Mutex::new(Vec::new());

/// The most strings [`STAT_STRINGS`] keeps; later ones are made on each use.
const STAT_STRINGS_KEPT: usize = 256;

fn stat_string<'py>(
    py: Python<'py>,
    strings: &mut Vec<(String, Py<pyo3::types::PyString>)>,
    s: &str,
) -> Bound<'py, pyo3::types::PyString> {
    if let Some((_, made)) = strings.iter().find(|(k, _)| k == s) {
        return made.bind(py).clone();
    }
    let made = pyo3::types::PyString::intern(py, s);
    if strings.len() < STAT_STRINGS_KEPT {
        strings.push((s.to_owned(), made.clone().unbind()));
    }
    made
}
