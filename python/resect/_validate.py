"""Turn user input into the contiguous float64 arrays the core expects, with messages that name the argument."""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._resect import LIMITS as _LIMITS
from ._resect import InputError


class InputTypeError(InputError, TypeError):
    """An :class:`InputError` for a value of the wrong type (a text, ``None``, a list, a complex number or a bool
    where a number is expected; an object that is not a :class:`Pose`, a :class:`Camera`, ...): also a
    ``TypeError``, as every :class:`InputError` is a ``ValueError``."""


def input_error(message: str, **attributes: object) -> InputError:
    """An :class:`InputError` with ``message`` and ``attributes`` (``argument``, ``index``, ...; see
    :class:`ResectError`) set on it, for the checks made here before the core sees the value."""
    error = InputError(message)
    for name, value in attributes.items():
        setattr(error, name, value)
    return error


def type_error(message: str, **attributes: object) -> InputTypeError:
    """An :class:`InputTypeError` (an InputError that is also a TypeError) with ``message`` and ``attributes``."""
    error = InputTypeError(message)
    for name, value in attributes.items():
        setattr(error, name, value)
    return error


def range_error(name: str, value: object, requirement: str) -> InputError:
    """The InputError of a value out of its range (reason ``out_of_range``)."""
    return input_error(f"{name} must be {requirement}, got {value!r}", reason="out_of_range", argument=name,
                       parameter=name, value=value, requirement=requirement)


def instance_of(value: Any, cls: type, name: str, what: str) -> Any:
    """``value`` when it is a ``cls``, else an :class:`InputTypeError` naming ``name`` (``what``: the type as the
    message says it, ``resect.Camera``)."""
    if not isinstance(value, cls):
        raise type_error(f"{name} must be a {what}, got {type(value).__name__}", argument=name)
    return value


def read_array(value: Any, name: str, expected: str) -> NDArray[Any]:
    """``np.asarray(value)``, refusing a None, a text or a dict (:class:`InputTypeError`: ``name`` must be
    ``expected``) and what numpy cannot read (ragged lists and the like) with an :class:`InputError`."""
    if value is None or isinstance(value, (str, bytes, dict)):
        raise type_error(f"{name} must be {expected}, got {type(value).__name__}", argument=name)
    try:
        return np.asarray(value)
    except Exception as exc:  # ragged lists and the like
        raise input_error(f"{name} could not be read as an array: {exc}", argument=name) from None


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
    array = read_array(value, name, "an array of numbers")
    if array.dtype == object or not (np.issubdtype(array.dtype, np.number) or array.dtype == bool):
        raise type_error(f"{name} has dtype {array.dtype}; expected numbers", argument=name)
    if np.issubdtype(array.dtype, np.complexfloating):
        raise type_error(f"{name} is complex; expected real numbers", argument=name)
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


_NOT_A_NUMBER = (str, bytes, bool, np.bool_, complex, np.complexfloating, list, tuple, dict, set, np.ndarray)


def as_float(value: Any, name: str) -> float:
    """A real scalar as a float (any value, NaN and inf included: for the parameters whose range the core
    checks). Texts (also numeric ones), ``None``, bools, complex numbers, lists and arrays raise
    :class:`InputTypeError`; an integer too large for a float raises :class:`InputError`."""
    if value.__class__ is float:
        return value
    if value is None or isinstance(value, _NOT_A_NUMBER):
        raise type_error(f"{name} must be a real number, got {value!r}", argument=name)
    try:
        return float(value)
    except OverflowError:
        raise range_error(name, value, "a finite number") from None
    except (TypeError, ValueError):
        raise type_error(f"{name} must be a real number, got {value!r}", argument=name) from None


def as_finite_float(value: Any, name: str) -> float:
    """A finite scalar."""
    x = as_float(value, name)
    if not np.isfinite(x):
        raise input_error(f"{name} must be finite, got {x}", argument=name)
    return x


def as_positive_float(value: Any, name: str) -> float:
    """A finite scalar > 0 (a sigma, a tolerance)."""
    x = as_float(value, name)
    if not (np.isfinite(x) and x > 0):
        raise range_error(name, x, "finite and > 0")
    return x


def as_open_unit(value: Any, name: str) -> float:
    """A scalar in the open interval (0, 1) (a significance level, a confidence)."""
    x = as_float(value, name)
    if not 0 < x < 1:
        raise range_error(name, x, "in (0, 1)")
    return x


def as_count(value: Any, name: str, low: int, high: int) -> int:
    """An integer in [low, high] (a count, a size, an index: the limits of docs/reliability.md, checked before
    anything is allocated). Integers and numpy integers pass, and floats with an integral value (100.0); NaN, inf
    and fractions raise :class:`InputError`, texts, ``None``, bools, complex numbers and containers
    :class:`InputTypeError`."""
    if value.__class__ is int:
        if low <= value <= high:
            return value
        raise range_error(name, value, f"an integer in [{low}, {high}]")
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer, float, np.floating)):
        raise type_error(f"{name} must be an integer in [{low}, {high}], got {value!r}", argument=name)
    if isinstance(value, (float, np.floating)) and not (np.isfinite(value) and float(value).is_integer()):
        raise range_error(name, float(value), f"an integer in [{low}, {high}]")
    n = int(value)
    if not low <= n <= high:
        raise range_error(name, n, f"an integer in [{low}, {high}]")
    return n


def as_flag(value: Any, name: str) -> bool:
    """A bool (``True``, ``False`` or a numpy bool); anything else raises :class:`InputTypeError` (a text such as
    ``"no"`` would otherwise count as true)."""
    if value is True or value is False:
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    raise type_error(f"{name} must be True or False, got {value!r}", argument=name)


#: The limits of the counts and sizes of the API (docs/reliability.md, "Limits"): the core's (``resect_core::limits``),
#: checked here first so that the error names the Python argument.
MAX_ITERATIONS = int(_LIMITS["max_iterations"])
MAX_POINTS = int(_LIMITS["max_scene_points"])      # the points of a simulated scene
MAX_TRIPLES = int(_LIMITS["max_triples"])          # solve_gpnp's random triples (each gives up to 8 candidate poses)
MAX_TRIPLE_WORK = int(_LIMITS["max_triple_work"])  # triples x points: the point-to-ray errors of Algorithm 1
MAX_STARTS = int(_LIMITS["max_triples"])
MAX_GRID_MARKS = int(_LIMITS["max_grid_cells"])    # rows x cols of CatadioptricDevice.ray_map
MAX_GRID_SIDE = int(_LIMITS["max_grid_side"])
MAX_CURVE_SAMPLES = int(_LIMITS["max_curve_samples"])  # matching_curve: each sample is a search over the ray map
MAX_IMAGE_SIDE = 2**31 - 1  # a camera's width and height (pixels)


def max_threads() -> int:
    """The most threads a batch may ask for: 256, or the machine's cores when it has more."""
    return max(256, os.cpu_count() or 1)


def as_seed(value: Any, name: str = "seed") -> int:
    """A seed in [0, 2^64). Every seed of resect defaults to 0 (the same answer on every call); ``None``, given
    explicitly, draws one from the operating system's entropy."""
    if value is None:
        return int(np.random.SeedSequence().generate_state(1, dtype=np.uint64)[0])
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise type_error(f"{name} must be an integer in [0, 2^64) or None, got {value!r}", argument=name)
    s = int(value)
    if not 0 <= s < 2**64:
        raise input_error(f"{name} must be an integer in [0, 2^64), got {value!r}", argument=name)
    return s
