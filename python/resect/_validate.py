"""Turn user input into the contiguous float64 arrays the core expects, with messages that name the argument."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._resect import InputError


def as_array(value: Any, name: str, *, columns: int | None = None,
             shape: tuple[int, ...] | None = None) -> NDArray[np.float64]:
    """``value`` as a C-contiguous float64 array; ``columns`` asks for shape (N, columns), ``shape`` for an exact shape.

    Integer and Fortran-ordered input is accepted and converted; anything that is not numeric, or has the wrong
    shape, or holds NaN or inf, raises :class:`InputError`.
    """
    try:
        array = np.asarray(value)
    except Exception as exc:  # ragged lists and the like
        raise InputError(f"{name} could not be read as an array: {exc}") from None
    if array.dtype == object or not (np.issubdtype(array.dtype, np.number) or array.dtype == bool):
        raise InputError(f"{name} has dtype {array.dtype}; expected numbers")
    if np.issubdtype(array.dtype, np.complexfloating):
        raise InputError(f"{name} is complex; expected real numbers")
    array = np.ascontiguousarray(array, dtype=np.float64)
    if columns is not None:
        if array.ndim == 1 and array.size == columns:
            array = array.reshape(1, columns)
        if array.ndim != 2 or array.shape[1] != columns:
            raise InputError(f"{name} has shape {array.shape}; expected (N, {columns})")
    if shape is not None and array.shape != shape:
        raise InputError(f"{name} has shape {array.shape}; expected {shape}")
    if not np.all(np.isfinite(array)):
        bad = np.argwhere(~np.isfinite(array))[0]
        raise InputError(f"{name} holds a non-finite value (NaN or inf) at index {tuple(int(i) for i in bad)}")
    return array


def as_points(value: Any, name: str, columns: int) -> NDArray[np.float64]:
    """An (N, columns) array for the core: a C-contiguous float64 array of that shape passes through untouched (the
    core checks its values and names the argument and index of a NaN or inf); anything else goes through
    :func:`as_array`."""
    if (type(value) is np.ndarray and value.dtype == np.float64 and value.ndim == 2 and value.shape[1] == columns
            and value.flags.c_contiguous):
        return value
    return as_array(value, name, columns=columns)


def as_finite_float(value: Any, name: str) -> float:
    """A finite scalar."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(x):
        raise InputError(f"{name} must be finite, got {x}")
    return x


def as_seed(value: Any, name: str = "seed") -> int:
    """A seed in [0, 2^64); ``None`` draws one from the operating system's entropy."""
    if value is None:
        return int(np.random.SeedSequence().generate_state(1, dtype=np.uint64)[0])
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise InputError(f"{name} must be an integer in [0, 2^64) or None, got {value!r}")
    s = int(value)
    if not 0 <= s < 2**64:
        raise InputError(f"{name} must be an integer in [0, 2^64), got {value!r}")
    return s
