"""The JSON file formats (``docs/formats.md``) as tables of fields, and the checks that read them: every error names
the field's path in the file (``camera.params: expected 5 numbers, got 4``, ``object_points[3][2]: expected a
finite number, got NaN``)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ._resect import InputError
from ._validate import input_error

#: What a field holds: a number; a positive integer (an image size); a string; a list of numbers (its allowed
#: lengths in ``counts``); rows of ``counts[0]`` numbers each; a 3 x 3 matrix; ids (strings or integers); an object
#: (a nested form, checked by its own table).
Kind = Literal["number", "size", "text", "numbers", "rows", "matrix", "ids", "object"]


@dataclass(frozen=True)
class Field:
    """One field of a JSON form: its name, what it holds, the list lengths allowed (``numbers``, ``rows``) and
    whether the form needs it."""

    name: str
    kind: Kind
    counts: tuple[int, ...] = ()
    required: bool = True


def describe(value: Any) -> str:
    """A wrong value as an error message shows it: JSON's spelling for scalars, the kind for containers."""
    if value is None or isinstance(value, bool):
        return json.dumps(value)
    if isinstance(value, float) and not math.isfinite(value):
        return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        text = json.dumps(value)
        return text if len(text) <= 40 else text[:37] + '..."'
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "an object"
    return type(value).__name__


def wrong(path: str, expected: str, value: Any) -> InputError:
    """``path: expected EXPECTED, got VALUE``."""
    return input_error(f"{path}: expected {expected}, got {describe(value)}", argument=path)


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def _counts(counts: tuple[int, ...], word: str) -> str:
    if len(counts) == 1:
        return _plural(counts[0], word)
    return f"{', '.join(str(c) for c in counts[:-1])} or {counts[-1]} {word}s"


def number(value: Any, path: str) -> float:
    """A finite JSON number (not a boolean, not a string)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise wrong(path, "a number", value)
    try:
        x = float(value)
    except OverflowError:
        x = math.inf
    if not math.isfinite(x):
        raise wrong(path, "a finite number", x)
    return x


def size(value: Any, path: str) -> int:
    """A positive integer (``640``; ``640.0`` too)."""
    x = number(value, path)
    if x != int(x) or x <= 0:
        raise wrong(path, "a positive integer", value)
    return int(x)


def text(value: Any, path: str) -> str:
    if not isinstance(value, str):
        raise wrong(path, "a string", value)
    return value


def numbers(value: Any, path: str, counts: tuple[int, ...]) -> list[float]:
    """A list of numbers whose length is one of ``counts``."""
    if not isinstance(value, list):
        raise wrong(path, f"a list of {_counts(counts, 'number')}", value)
    if len(value) not in counts:
        raise input_error(f"{path}: expected {_counts(counts, 'number')}, got {len(value)}", argument=path)
    return [number(v, f"{path}[{i}]") for i, v in enumerate(value)]


def rows(value: Any, path: str, columns: int, count: int | None = None) -> NDArray[np.float64]:
    """A non-empty list of rows of ``columns`` numbers each (``count`` of them when given), as an (N, columns)
    array. Well-formed rows take one pass over the types; anything else is read number by number, so that the
    error names the first wrong one."""
    if not isinstance(value, list) or not value:
        raise wrong(path, f"a list of rows of {_plural(columns, 'number')}", value)
    if count is not None and len(value) != count:
        raise input_error(f"{path}: expected {_plural(count, 'row')} (one per object point), got {len(value)}",
                          argument=path)
    if all(type(row) is list and len(row) == columns for row in value) and \
            {type(v) for row in value for v in row} <= {float, int}:
        try:
            array = np.array(value, dtype=np.float64)
        except OverflowError:  # an integer beyond float64: the slow path names it
            array = None
        if array is not None and np.isfinite(array).all():
            return array
    return np.array([numbers(row, f"{path}[{i}]", (columns,)) for i, row in enumerate(value)], dtype=np.float64)


def matrix(value: Any, path: str) -> NDArray[np.float64]:
    """A 3 x 3 matrix as a list of 3 rows."""
    if not isinstance(value, list) or len(value) != 3:
        raise wrong(path, "a 3 x 3 matrix (a list of 3 rows of 3 numbers)", value)
    return rows(value, path, 3)


def ids(value: Any, path: str, count: int) -> list[str]:
    """``count`` point ids, each a string or an integer."""
    if not isinstance(value, list):
        raise wrong(path, f"a list of {count} ids", value)
    if len(value) != count:
        raise input_error(f"{path}: expected {_plural(count, 'id')} (one per object point), got {len(value)}",
                          argument=path)
    for i, v in enumerate(value):
        if isinstance(v, bool) or not isinstance(v, (str, int)):
            raise wrong(f"{path}[{i}]", "a string or an integer", v)
    return [str(v) for v in value]


def obj(value: Any, path: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise wrong(path, "an object", value)
    return value


def read_fields(d: dict[str, Any], path: str, fields: tuple[Field, ...], form: str) -> dict[str, Any]:
    """The fields of the object ``d`` (at ``path``) that ``fields`` lists, checked; a missing required field, an
    unknown one and a wrong value raise InputError naming the path. ``null`` counts as absent for an optional field.
    ``rows`` fields are read with their ``count`` only by the callers that know it (they get the raw value)."""
    known = {f.name for f in fields}
    for key in d:
        if key not in known:
            raise input_error(f"{_join(path, key)}: not a field of {form}; its fields are "
                              f"{', '.join(f.name for f in fields)}", argument=_join(path, key))
    out: dict[str, Any] = {}
    for f in fields:
        where = _join(path, f.name)
        value = d.get(f.name)
        if value is None:
            if f.required:
                raise input_error(f"{where}: missing (required by {form})", argument=where)
            continue
        out[f.name] = _read(f, value, where)
    return out


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _read(f: Field, value: Any, where: str) -> Any:
    if f.kind == "number":
        return number(value, where)
    if f.kind == "size":
        return size(value, where)
    if f.kind == "text":
        return text(value, where)
    if f.kind == "numbers":
        return numbers(value, where, f.counts)
    if f.kind == "matrix":
        return matrix(value, where)
    if f.kind == "object":
        return obj(value, where)
    return value  # rows and ids: the caller checks them against the number of points
