"""The tables of the batch format (docs/formats.md): observations and cameras in Parquet or CSV, read in chunks;
the first pass over ``problem_id``; the schema of the result table."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _resect
from ..batch import RESULT_COLUMNS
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


def _params(value: str | Iterable[float]) -> list[float]:
    if isinstance(value, str):  # CSV: whitespace-separated numbers
        return [float(v) for v in value.split()]
    return [float(v) for v in value]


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
        for r in records:
            row = {k: r[k] for k in CAMERA_COLUMNS}
            row["params"] = _params(row["params"])
            if row["camera_id"] in ids:
                raise _resect.InputError(f"camera_id {row['camera_id']!r} appears twice in the camera table")
            try:
                cams.append(Camera.colmap(row["model"], row["params"], int(row["width"]), int(row["height"]),
                                          pixel_origin="corner"))
            except _resect.InputError as exc:
                raise _resect.InputError(f"camera {row['camera_id']!r}: {exc}") from None
            ids.append(row["camera_id"])
            rows.append(row)
        if not cams:
            raise _resect.InputError("the camera table is empty")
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
    """The camera table of docs/formats.md from Parquet (``params`` a list of floats) or CSV (``params`` a
    whitespace-separated string)."""
    pa = _arrow()
    if file_format(path) == "parquet":
        table = pa.parquet.read_table(path)
    else:
        table = pa.csv.read_csv(path, convert_options=pa.csv.ConvertOptions(
            column_types={"params": pa.string(), "model": pa.string()}))
    _check_columns(table.column_names, CAMERA_COLUMNS, path)
    return CameraTable.from_records(table.select(list(CAMERA_COLUMNS)).to_pylist())


def _observation_types(id_type: Any) -> dict[str, Any]:
    pa = _arrow()
    types = {c: pa.float64() for c in ("X", "Y", "Z", "u", "v")}
    types.update(problem_id=pa.int64(), camera_id=id_type)
    return types


def iter_chunks(path: PathLike, chunk_rows: int, columns: Iterable[str] = OBSERVATION_COLUMNS,
                id_type: Any = None) -> Iterator[Any]:
    """Record batches of about ``chunk_rows`` rows of the chosen columns."""
    pa = _arrow()
    names = list(columns)
    if file_format(path) == "parquet":
        # no pre-buffering: it keeps every column chunk read so far, and memory would grow with the file
        f = pa.parquet.ParquetFile(path, pre_buffer=False, buffer_size=1 << 22)
        _check_columns(f.schema_arrow.names, names, path)
        yield from f.iter_batches(batch_size=chunk_rows, columns=names)
        return
    types = _observation_types(id_type or pa.int64())
    header = pa.csv.open_csv(path, read_options=pa.csv.ReadOptions(block_size=1 << 16)).schema.names
    _check_columns(header, names, path)
    reader = pa.csv.open_csv(
        path, read_options=pa.csv.ReadOptions(block_size=max(1 << 16, 48 * chunk_rows)),
        convert_options=pa.csv.ConvertOptions(include_columns=names,
                                              column_types={c: types[c] for c in names if c in types}))
    yield from reader


def _ids(batch: Any) -> NDArray[np.int64]:
    col = batch.column(0)
    if col.null_count:
        raise _resect.InputError("problem_id has empty values; every row needs its problem's id")
    return np.asarray(col.to_numpy(zero_copy_only=False), dtype=np.int64)


@dataclass
class Layout:
    """What the first pass found: row and problem counts, and whether each problem's rows are contiguous."""

    rows: int
    problems: int
    contiguous: bool
    ids: NDArray[np.int64]


def scan(path: PathLike, chunk_rows: int) -> Layout:
    """One pass over ``problem_id`` only (8 bytes of memory per problem)."""
    runs: list[NDArray[np.int64]] = []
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
    if cam.null_count:
        raise _resect.InputError("camera_id has empty values; every row needs its camera's id")
    out["camera_id"] = cam.to_numpy(zero_copy_only=False)
    for c in ("X", "Y", "Z", "u", "v"):
        out[c] = np.asarray(batch.column(c).to_numpy(zero_copy_only=False), dtype=np.float64)
    return out


def result_schema() -> Any:
    """The Arrow schema of the result table."""
    pa = _arrow()
    types = {"problem_id": pa.int64(), "num_points": pa.int64(), "num_inliers": pa.int64(),
             "converged": pa.bool_(), "ambiguous": pa.bool_(), "fit_ok": pa.bool_(), "trusted": pa.bool_(),
             "warnings": pa.string(), "error": pa.string()}
    return pa.schema([(k, types.get(k, pa.float64())) for k in RESULT_COLUMNS])


def _result_table(cols: Columns) -> Any:
    pa = _arrow()
    schema = result_schema()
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
