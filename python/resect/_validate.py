"""Turn user input into the contiguous float64 arrays the core expects, with messages that name the argument."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._resect import InputError


def input_error(message: str, **attributes: object) -> InputError:
    """An :class:`InputError` with ``message`` and ``attributes`` (``argument``, ``index``, ...; see
    :class:`ResectError`) set on it, for the checks made here before the core sees the value."""
    error = InputError(message)
    for name, value in attributes.items():
        setattr(error, name, value)
    return error


def as_array(value: Any, name: str, *, columns: int | None = None,
             shape: tuple[int, ...] | None = None, finite: bool = True) -> NDArray[np.float64]:
    """``value`` as a C-contiguous float64 array; ``columns`` asks for shape (N, columns), ``shape`` for an exact shape.

    OpenCV's array habits are accepted: rows given as (N, 1, columns) or (1, N, columns) (what ``cv2.projectPoints``
    and the detectors return) become (N, columns), one row (columns,) becomes (1, columns), and a vector asked for
    as ``shape=(n,)`` may come as (n, 1) or (1, n) (``cv2.solvePnP``'s rvec and tvec). Integer, float32 and
    Fortran-ordered input is accepted and converted; anything that is not numeric, or has the wrong shape (the
    message lists the accepted ones), or holds NaN or inf (unless ``finite`` is false: for the arguments whose
    values the core checks), raises :class:`InputError`.
    """
    try:
        array = np.asarray(value)
    except Exception as exc:  # ragged lists and the like
        raise input_error(f"{name} could not be read as an array: {exc}", argument=name) from None
    if array.dtype == object or not (np.issubdtype(array.dtype, np.number) or array.dtype == bool):
        raise input_error(f"{name} has dtype {array.dtype}; expected numbers", argument=name)
    if np.issubdtype(array.dtype, np.complexfloating):
        raise input_error(f"{name} is complex; expected real numbers", argument=name)
    array = np.ascontiguousarray(array, dtype=np.float64)
    if columns is not None:
        array = _rows(array, name, columns)
    if shape is not None:
        array = _shaped(array, name, shape)
    if finite and not np.all(np.isfinite(array)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(array))[0])
        row = array[bad[0]] if array.ndim > 0 else array
        raise input_error(f"{name} holds a non-finite value (NaN or inf) at index {bad}", reason="not_finite",
                          argument=name, index=bad[0] if bad else 0, value=[float(v) for v in np.ravel(row)])
    return array


def _rows(array: NDArray[np.float64], name: str, columns: int) -> NDArray[np.float64]:
    """``array`` as (N, columns): (N, columns) as it is; (columns,), (N, 1, columns) and (1, N, columns)
    reshaped (a (1, 1, columns) array is one row)."""
    if array.ndim == 1 and array.size == columns:
        return array.reshape(1, columns)
    if array.ndim == 3 and array.shape[2] == columns and 1 in array.shape[:2]:
        return array.reshape(-1, columns)
    if array.ndim != 2 or array.shape[1] != columns:
        raise input_error(f"{name} has shape {array.shape}; expected (N, {columns}), (N, 1, {columns}) or "
                          f"(1, N, {columns})", argument=name)
    return array


def _shaped(array: NDArray[np.float64], name: str, shape: tuple[int, ...]) -> NDArray[np.float64]:
    """``array`` of exactly ``shape``; a vector (n,) may also come as a column (n, 1) or a row (1, n)."""
    if array.shape == shape:
        return array
    if len(shape) == 1 and array.shape in ((shape[0], 1), (1, shape[0])):
        return array.reshape(shape)
    expected = f"({shape[0]},), ({shape[0]}, 1) or (1, {shape[0]})" if len(shape) == 1 else str(shape)
    raise input_error(f"{name} has shape {array.shape}; expected {expected}", argument=name)


def as_coefficients(value: Any, name: str) -> NDArray[np.float64]:
    """A flat float64 vector of coefficients (a camera's distortion): ``None`` and empty input (``[]``, shape (0,),
    (1, 0), ...) give an empty vector; a list, (n,), (1, n) or (n, 1) (as ``cv2.calibrateCamera`` returns them) give
    (n,)."""
    if value is None:
        return np.zeros(0)
    array = as_array(value, name)
    if array.size == 0:
        return np.zeros(0)
    if array.ndim > 2 or (array.ndim == 2 and 1 not in array.shape):
        raise input_error(f"{name} has shape {array.shape}; expected None, an empty array, a list, (n,), (1, n) "
                          f"or (n, 1)", argument=name)
    return array.reshape(-1)


def as_points(value: Any, name: str, columns: int) -> NDArray[np.float64]:
    """An (N, columns) array for the core: a C-contiguous float64 array of that shape passes through untouched (the
    core checks its values and names the argument and index of a NaN or inf); anything else goes through
    :func:`as_array`."""
    if (type(value) is np.ndarray and value.dtype == np.float64 and value.ndim == 2 and value.shape[1] == columns
            and value.flags.c_contiguous):
        return value
    return as_array(value, name, columns=columns)


def as_float(value: Any, name: str) -> float:
    """A scalar as a float (any value: for the parameters whose range the core checks)."""
    try:
        return float(value)
    except (TypeError, ValueError):
        raise input_error(f"{name} must be a number, got {value!r}", argument=name) from None


def as_finite_float(value: Any, name: str) -> float:
    """A finite scalar."""
    x = as_float(value, name)
    if not np.isfinite(x):
        raise input_error(f"{name} must be finite, got {x}", argument=name)
    return x


def as_seed(value: Any, name: str = "seed") -> int:
    """A seed in [0, 2^64). Every seed of resect defaults to 0 (the same answer on every call); ``None``, given
    explicitly, draws one from the operating system's entropy."""
    if value is None:
        return int(np.random.SeedSequence().generate_state(1, dtype=np.uint64)[0])
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise input_error(f"{name} must be an integer in [0, 2^64) or None, got {value!r}", argument=name)
    s = int(value)
    if not 0 <= s < 2**64:
        raise input_error(f"{name} must be an integer in [0, 2^64), got {value!r}", argument=name)
    return s
