"""The tables of the batch format (docs/formats.md): observations and cameras in Parquet or CSV, read in chunks;
the first pass over ``problem_id``; the schema of the result table."""

from __future__ import annotations

import os
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _resect
from ..batch import RESULT_COLUMNS
from .._validate import input_error, type_error
from ..camera import Camera


#: A path of a table file.
PathLike = Union[str, "os.PathLike[str]"]
#: Columns of a table as numpy arrays.
Columns = dict[str, NDArray[Any]]

#: The columns of the observation table.
OBSERVATION_COLUMNS: tuple[str, ...] = ("problem_id", "camera_id", "X", "Y", "Z", "u", "v")
#: The columns of the camera table.
CAMERA_COLUMNS: tuple[str, ...] = ("camera_id", "model", "width", "height", "params")


def _arrow() -> Any:
    try:
        import pyarrow  # noqa: F401
    except ImportError:  # pragma: no cover - pyarrow is a declared extra
        raise _resect.InputError("batch files need pyarrow: pip install 'resect[batch]'") from None
    import pyarrow as pa
    import pyarrow.csv  # noqa: F401
    import pyarrow.parquet  # noqa: F401

    return pa


def file_format(path: PathLike) -> str:
    """``"parquet"`` or ``"csv"`` from the file's extension."""
    ext = Path(path).suffix.lower()
    if ext in (".parquet", ".pq"):
        return "parquet"
    if ext == ".csv":
        return "csv"
    raise _resect.InputError(f"{path}: unknown extension {ext!r}; use .parquet (or .pq) or .csv")


def _check_columns(names: Iterable[str], wanted: Iterable[str], path: PathLike) -> None:
    have = set(names)
    missing = [c for c in wanted if c not in have]
    if missing:
        raise _resect.InputError(f"{path} lacks the columns {', '.join(missing)}; it needs {', '.join(wanted)}")


def _params(value: str | Iterable[float], where: str, **attributes: object) -> list[float]:
    """A camera's parameters: a list of numbers, or (CSV) the numbers of one field separated by spaces. Anything
    else raises InputError naming the column ``params``, the entry at fault and ``attributes`` (``argument``,
    ``index``); a value that is no list at all (``None``, a number) raises InputTypeError."""
    try:
        entries: list[object] = list(value.split() if isinstance(value, (str, bytes)) else value)
    except TypeError:
        raise type_error(f"{where}: column params is not a list of numbers, got {type(value).__name__}",
                         column="params", **attributes) from None
    numbers: list[float] = []
    for i, v in enumerate(entries):
        try:
            numbers.append(float(v))  # type: ignore[arg-type]  # anything float() refuses is named below
        except (TypeError, ValueError):
            raise input_error(f"{where}: column params is not a list of numbers (entry {i + 1} is {v!r})",
                              column="params", **attributes) from None
    return numbers


@contextmanager
def reading(path: PathLike) -> Iterator[None]:
    """Errors of pyarrow reading ``path`` (a corrupt page, a file that is not Parquet, an I/O error) as an
    :class:`InputError` naming the file, in one line."""
    pa = _arrow()
    try:
        yield
    except (pa.ArrowException, OSError) as exc:
        text = str(exc).strip().splitlines()
        raise _resect.InputError(f"{path}: cannot be read: {text[0] if text else type(exc).__name__}") from None


def open_parquet(path: PathLike, **options: Any) -> Any:
    """A ``pyarrow.parquet.ParquetFile`` that verifies the page checksums (of files written with them)."""
    pa = _arrow()
    with reading(path):
        return pa.parquet.ParquetFile(path, page_checksum_verification=True, **options)


def read_parquet(path: PathLike, columns: Iterable[str] | None = None) -> Any:
    """A whole Parquet file as a table, its page checksums verified."""
    pa = _arrow()
    with reading(path):
        return pa.parquet.read_table(path, columns=None if columns is None else list(columns),
                                     page_checksum_verification=True)


def write_parquet(table: Any, path: PathLike) -> None:
    """Write a table as Parquet with a checksum on every page."""
    pa = _arrow()
    pa.parquet.write_table(table, path, write_page_checksum=True)


#: What the values of a column must be: ``integer`` (any integer type, within int64), ``number`` (integers or
#: floats; empty values read as NaN), ``id`` (integers or text).
COLUMN_KINDS: dict[str, str] = {"problem_id": "id", "camera_id": "id", "X": "number", "Y": "number",
                                "Z": "number", "u": "number", "v": "number", "width": "integer",
                                "height": "integer", "model": "text"}
_KIND_TEXT = {"integer": "integers", "number": "numbers", "id": "integers or text", "text": "text"}
_INT64_MAX = 2**63 - 1
#: CSV text that reads as a number or a bool: not a text id (a CSV id column is integers, or text that is neither).
_NUMBER_OR_BOOL = r"^\s*([+-]?(([0-9]+\.?[0-9]*|\.[0-9]+)(e[+-]?[0-9]+)?|nan|inf|infinity)|true|false)\s*$"


def _type_fits(kind: str, t: Any) -> bool:
    pa = _arrow()
    if kind == "integer":
        return bool(pa.types.is_integer(t))
    if kind == "number":
        return bool(pa.types.is_integer(t) or pa.types.is_floating(t))
    if kind == "id":
        return bool(pa.types.is_integer(t) or pa.types.is_string(t) or pa.types.is_large_string(t))
    return bool(pa.types.is_string(t) or pa.types.is_large_string(t))


def _first_failing(values: Any, to: Any) -> int:
    """The first position of an array of text whose value does not cast to ``to`` (the whole array does not)."""
    lo, hi = 0, len(values)
    while hi - lo > 1:  # the first failing value is in [lo, hi)
        mid = (lo + hi) // 2
        try:
            values.slice(lo, mid - lo).cast(to)
            lo = mid
        except _arrow().ArrowException:
            hi = mid
    return lo


def _parse_text(values: Any, to: Any, where: Callable[[int], str]) -> Any:
    """A column read as text (CSV), parsed as ``to``; the first value that is not one names its row."""
    pa = _arrow()
    try:
        return values.cast(to)
    except (pa.ArrowException, OverflowError):
        row = _first_failing(values, to)
        what = "an integer within the int64 range" if pa.types.is_integer(to) else "a number"
        raise _resect.InputError(f"{where(row)}: not {what}") from None


def check_column(values: Any, name: str, kind: str, where: Callable[[int], str], nulls: bool = False) -> Any:
    """``values`` (an Arrow array of column ``name``) checked against its kind: its type (a float problem id, a
    bool coordinate, text width are refused, never converted), no empty values unless ``nulls``, integers within
    int64. ``where(row)`` words the place of a row for the message. Integers are returned as int64."""
    pa = _arrow()
    import pyarrow.compute as pc

    if not _type_fits(kind, values.type):
        raise _resect.InputError(f"{where(0)}: a {values.type} value, expected {_KIND_TEXT[kind]} (the column's "
                                 "type is not converted)")
    if values.null_count and not nulls:
        row = int(np.argmax(np.asarray(values.is_null().to_numpy(zero_copy_only=False))))
        raise _resect.InputError(f"{where(row)}: empty; every row needs a value")
    if kind == "id" and not pa.types.is_integer(values.type) and len(values):
        blank = np.asarray(pc.equal(pc.utf8_trim_whitespace(values), "").fill_null(False)
                           .to_numpy(zero_copy_only=False))
        if blank.any():
            raise _resect.InputError(f"{where(int(np.argmax(blank)))}: empty; every row needs a value")
    if pa.types.is_integer(values.type) and values.type.bit_width == 64 and not pa.types.is_signed_integer(
            values.type):
        big = np.asarray(pc.greater(values, pa.scalar(_INT64_MAX, pa.uint64())).fill_null(False)
                         .to_numpy(zero_copy_only=False))
        if big.any():
            raise _resect.InputError(f"{where(int(np.argmax(big)))}: above the int64 range")
    if pa.types.is_integer(values.type) and values.type != pa.int64():
        values = values.cast(pa.int64())
    return values


def _is_integer(v: Any) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) and -2**63 <= int(v) <= _INT64_MAX


def _is_text(v: Any) -> bool:
    return isinstance(v, str) and v.strip() != ""


def check_problem_ids(values: ArrayLike, where: str = "problem_id") -> NDArray[Any]:
    """Problem ids given as an array (the Python API, a Dask partition): integers of any integer dtype, within
    int64 (returned as int64), or text, not empty (returned as an object array of str), one kind for every row.
    Floats (even 0.0), NaN, bools and mixed values are refused with the first bad row (1 = the first), never
    truncated."""
    a = np.asarray(values)
    if a.dtype.kind == "U":
        a = a.astype(object)
    if a.dtype == object:
        if not a.size:
            return a.astype(np.int64)
        test = _is_text if isinstance(a.flat[0], str) else _is_integer
        bad = [k for k, v in enumerate(a.ravel()) if not test(v)]
        if bad:
            kind = "non-empty text, as row 1" if test is _is_text else "an integer within the int64 range"
            raise _resect.InputError(f"{where}, row {bad[0] + 1}: not {kind}; problem ids are integers or text, "
                                     "one kind for every row")
        return a if test is _is_text else np.asarray(a.tolist(), dtype=np.int64).reshape(a.shape)
    if not np.issubdtype(a.dtype, np.integer):
        if a.size == 0:
            return a.astype(np.int64)
        raise _resect.InputError(f"{where}, row 1: a {a.dtype} value; problem ids are integers or text (not "
                                 "converted)")
    if a.dtype == np.uint64 and a.size and (a > _INT64_MAX).any():
        row = int(np.argmax(a > _INT64_MAX))
        raise _resect.InputError(f"{where}, row {row + 1}: above the int64 range")
    return a.astype(np.int64, copy=False)


def _no_numbers(values: Any, where: Callable[[int], str]) -> None:
    """CSV text ids hold no number or bool (a float id, even 0.0, is refused, not taken as text)."""
    import pyarrow.compute as pc

    hit = np.asarray(pc.match_substring_regex(values, _NUMBER_OR_BOOL, ignore_case=True).fill_null(False)
                     .to_numpy(zero_copy_only=False))
    if hit.any():
        raise _resect.InputError(f"{where(int(np.argmax(hit)))}: a number or a bool where the ids are text (not an "
                                 "integer: problem ids are integers or text, one kind for every row)")


def csv_id_type(first: str | None) -> Any:
    """The type of a CSV file's problem ids, from its first value: integers when it is one, else text."""
    pa = _arrow()
    try:
        pa.array([first], pa.string()).cast(pa.int64())
        return pa.int64()
    except pa.ArrowException:
        return pa.string()


def _row_place(path: PathLike, name: str, start: int) -> Callable[[int], str]:
    """The words of a place in a table: ``FILE: row K`` (K = 1 for the first data row) of column ``name``."""
    return lambda row: f"{path}: column {name}, row {start + row + 1}"


def checked_batch(batch: Any, path: PathLike, start: int, text_kinds: dict[str, Any] | None = None) -> Any:
    """A batch of a table with every column of :data:`COLUMN_KINDS` checked (``start``: its first row's
    position in the file). ``text_kinds`` (CSV, read as text): column -> the Arrow type to parse it as."""
    pa = _arrow()
    arrays = []
    for name, column in zip(batch.schema.names, batch.columns):
        kind = COLUMN_KINDS.get(name)
        where = _row_place(path, name, start)
        if kind is not None and text_kinds and name in text_kinds and text_kinds[name] != pa.string():
            column = _parse_text(column, text_kinds[name], where)
        elif name == "problem_id" and text_kinds and name in text_kinds:
            _no_numbers(column, where)
        if kind is not None:
            column = check_column(column, name, kind, where, nulls=kind == "number")
        arrays.append(column)
    return pa.RecordBatch.from_arrays(arrays, names=batch.schema.names)


@dataclass
class CameraTable:
    """The cameras of a batch: their ids (in table order), the models and the rows they came from."""

    ids: list[Any]
    cameras: list[Camera]
    records: list[dict[str, Any]] = field(default_factory=list)

    @classmethod
    def from_records(cls, records: Iterable[dict[str, Any]]) -> CameraTable:
        """Cameras from rows with the keys of :data:`CAMERA_COLUMNS` (COLMAP model names and parameters)."""
        ids: list[Any] = []
        cams: list[Camera] = []
        rows: list[dict[str, Any]] = []
        for k, r in enumerate(records):
            if not hasattr(r, "keys"):
                raise type_error(f"the camera table, row {k + 1}: expected a mapping with the keys "
                                 f"{', '.join(CAMERA_COLUMNS)}, got {type(r).__name__}", argument="cameras", index=k)
            missing = [c for c in CAMERA_COLUMNS if c not in r]
            if missing:
                raise input_error(f"the camera table, row {k + 1}: column {', '.join(missing)} is missing",
                                  argument="cameras", index=k)
            row = {c: r[c] for c in CAMERA_COLUMNS}
            row["params"] = _params(row["params"], f"the camera table, row {k + 1}", argument="cameras", index=k)
            for c in ("width", "height"):
                if isinstance(row[c], (bool, np.bool_)) or not isinstance(row[c], (int, np.integer)):
                    raise type_error(f"the camera table, row {k + 1}: column {c} is not an integer",
                                     argument="cameras", index=k)
            if row["camera_id"] in ids:
                raise input_error(f"camera_id {row['camera_id']!r} appears twice in the camera table",
                                  argument="cameras", index=k)
            try:
                cams.append(Camera.colmap(row["model"], row["params"], int(row["width"]), int(row["height"]),
                                          pixel_origin="corner"))
            except _resect.InputError as exc:
                raise input_error(f"camera {row['camera_id']!r}: {exc}", argument="cameras", index=k) from None
            ids.append(row["camera_id"])
            rows.append(row)
        if not cams:
            raise input_error("the camera table is empty", argument="cameras")
        return cls(ids, cams, rows)

    def index_of(self, camera_ids: ArrayLike) -> NDArray[np.int64]:
        """The position of each id in the table, -1 where the id is not in it."""
        pa = _arrow()
        import pyarrow.compute as pc

        values = pa.array(np.asarray(camera_ids).tolist() if self.id_type == pa.string() else camera_ids)
        found = pc.index_in(values, value_set=pa.array(self.ids, type=self.id_type))
        return np.asarray(found.fill_null(-1).to_numpy(zero_copy_only=False), dtype=np.int64)

    @property
    def id_type(self) -> Any:
        """The Arrow type of the ids (int64 or string)."""
        pa = _arrow()
        return pa.string() if isinstance(self.ids[0], str) else pa.int64()


def read_cameras(path: PathLike) -> CameraTable:
    """The camera table of docs/formats.md from Parquet (``params`` a list of numbers) or CSV (``params`` a
    whitespace-separated string). ``camera_id`` is integers or text, ``width`` and ``height`` integers (640.5 and,
    in Parquet, text are refused), ``params`` numbers; a message names the column and the row at fault."""
    pa = _arrow()
    if file_format(path) == "parquet":
        table = read_parquet(path)
        _check_columns(table.column_names, CAMERA_COLUMNS, path)
        table = table.select(list(CAMERA_COLUMNS)).combine_chunks()
        params = table.schema.field("params").type
        if not (pa.types.is_list(params) or pa.types.is_large_list(params)) or not _type_fits(
                "number", params.value_type):
            raise _resect.InputError(f"{path}: column params holds {params} values; expected lists of numbers")
        text: dict[str, Any] | None = None
    else:
        with reading(path):
            table = pa.csv.read_csv(path, convert_options=pa.csv.ConvertOptions(
                column_types={c: pa.string() for c in CAMERA_COLUMNS}, strings_can_be_null=True,
                null_values=[""]))
        _check_columns(table.column_names, CAMERA_COLUMNS, path)
        table = table.select(list(CAMERA_COLUMNS)).combine_chunks()
        ids = table.column("camera_id")
        try:  # text ids that are all integers are integer ids
            ids.cast(pa.int64())
            id_type = pa.int64()
        except pa.ArrowException:
            id_type = pa.string()
        text = {"camera_id": id_type, "width": pa.int64(), "height": pa.int64(), "model": pa.string()}
    batches = table.to_batches()
    batch = checked_batch(batches[0] if batches else pa.RecordBatch.from_pylist([], schema=table.schema), path, 0,
                          text)
    if batch.column(batch.schema.names.index("params")).null_count:
        raise _resect.InputError(f"{path}: column params is empty in a row; every camera needs its parameters")
    return CameraTable.from_records(batch.to_pylist())


def _observation_types(id_type: Any) -> dict[str, Any]:
    pa = _arrow()
    types = {c: pa.float64() for c in ("X", "Y", "Z", "u", "v")}
    types.update(problem_id=pa.int64(), camera_id=id_type)
    return types


def iter_chunks(path: PathLike, chunk_rows: int, columns: Iterable[str] = OBSERVATION_COLUMNS,
                id_type: Any = None) -> Iterator[Any]:
    """Record batches of about ``chunk_rows`` rows of the chosen columns, each column of :data:`COLUMN_KINDS`
    checked (:func:`checked_batch`); Parquet pages are verified against their checksums."""
    pa = _arrow()
    names = list(columns)
    start = 0
    if file_format(path) == "parquet":
        # no pre-buffering: it keeps every column chunk read so far, and memory would grow with the file
        f = open_parquet(path, pre_buffer=False, buffer_size=1 << 22)
        _check_columns(f.schema_arrow.names, names, path)
        with reading(path):
            for batch in f.iter_batches(batch_size=chunk_rows, columns=names):
                yield checked_batch(batch, path, start)
                start += batch.num_rows
        return
    types = _observation_types(id_type or pa.int64())
    text = {c: types[c] for c in names if c in types}
    with reading(path):
        header = pa.csv.open_csv(path, read_options=pa.csv.ReadOptions(block_size=1 << 16)).schema.names
        _check_columns(header, names, path)
        reader = pa.csv.open_csv(
            path, read_options=pa.csv.ReadOptions(block_size=max(1 << 16, 48 * chunk_rows)),
            convert_options=pa.csv.ConvertOptions(include_columns=names, strings_can_be_null=True,
                                                  null_values=[""],
                                                  column_types={c: pa.string() for c in text}))
        for batch in reader:
            if "problem_id" in text and start == 0 and batch.num_rows:
                text["problem_id"] = csv_id_type(batch.column(names.index("problem_id"))[0].as_py())
            yield checked_batch(batch, path, start, text)
            start += batch.num_rows


def _ids(batch: Any) -> NDArray[Any]:
    """The problem ids of a checked batch (its first column): int64, or an object array of str."""
    pa = _arrow()
    col = batch.column(0)
    if pa.types.is_integer(col.type):
        return np.asarray(col.to_numpy(zero_copy_only=False), dtype=np.int64)
    return np.asarray(col.to_numpy(zero_copy_only=False), dtype=object)


@dataclass
class Layout:
    """What the first pass found: row and problem counts, and whether each problem's rows are contiguous."""

    rows: int
    problems: int
    contiguous: bool
    ids: NDArray[Any]


def scan(path: PathLike, chunk_rows: int) -> Layout:
    """One pass over ``problem_id`` only (8 bytes of memory per problem with integer ids)."""
    runs: list[NDArray[Any]] = []
    rows = 0
    last: np.int64 | None = None
    for batch in iter_chunks(path, chunk_rows, columns=("problem_id",)):
        ids = _ids(batch)
        if not len(ids):
            continue
        rows += len(ids)
        starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
        heads = ids[starts]
        if last is not None and heads[0] == last:
            heads = heads[1:]
        runs.append(heads)
        last = ids[-1]
    all_runs = np.concatenate(runs) if runs else np.zeros(0, dtype=np.int64)
    ids = np.unique(all_runs)
    return Layout(rows=rows, problems=len(ids), contiguous=len(ids) == len(all_runs), ids=ids)


def _columns_of(batch: Any) -> Columns:  # a record batch or a table
    """The observation columns as numpy arrays (camera ids int64, or object for text ids)."""
    out: Columns = {"problem_id": _ids(batch.select(["problem_id"]))}
    cam = batch.column("camera_id")
    out["camera_id"] = cam.to_numpy(zero_copy_only=False)
    for c in ("X", "Y", "Z", "u", "v"):
        out[c] = np.asarray(batch.column(c).to_numpy(zero_copy_only=False), dtype=np.float64)
    return out


def result_schema(id_type: Any = None) -> Any:
    """The Arrow schema of the result table (``problem_id`` int64, or ``id_type``: string for text ids)."""
    pa = _arrow()
    types = {"problem_id": id_type or pa.int64(), "num_points": pa.int64(), "num_inliers": pa.int64(),
             "converged": pa.bool_(), "ambiguous": pa.bool_(), "fit_ok": pa.bool_(), "trusted": pa.bool_(),
             "warnings": pa.string(), "error": pa.string()}
    return pa.schema([(k, types.get(k, pa.float64())) for k in RESULT_COLUMNS])


def _result_table(cols: Columns) -> Any:
    pa = _arrow()
    schema = result_schema(pa.string() if np.asarray(cols["problem_id"]).dtype == object else None)
    text = ("error", "warnings")
    arrays = [pa.array(list(cols[f.name]) if f.name in text else cols[f.name], type=f.type) for f in schema]
    return pa.Table.from_arrays(arrays, schema=schema)


def _nan_for_null(table: Any) -> Any:
    """Empty float cells (a CSV's "nan" reads back as null) as NaN."""
    pa = _arrow()
    import pyarrow.compute as pc

    for i, f in enumerate(table.schema):
        if pa.types.is_floating(f.type) and table.column(i).null_count:
            table = table.set_column(i, f, pc.fill_null(table.column(i), float("nan")))
    return table
