"""The columnar batch format (docs/formats.md) and ``resect batch``: observations and cameras in Parquet or CSV
read in chunks, every problem solved by :func:`resect.solve_pnp_batch`, one result row per problem.

Bounded memory whatever the input size:

- A first pass reads only ``problem_id`` and finds whether the rows of each problem are contiguous (and how many
  problems and rows there are, for the progress bar). Memory: 8 bytes per problem.
- Contiguous input is streamed chunk by chunk; the last problem of a chunk is carried into the next.
- Otherwise the rows are spilled by a hash of ``problem_id`` into bucket files of about ``chunk_rows`` rows each
  (Arrow IPC, in the output's work folder); each bucket is then read whole, sorted by ``problem_id`` and solved.

Results go to part files in ``OUTPUT.parts/`` (each written whole, then renamed into place); when every problem
is done the parts are joined into OUTPUT and the folder is removed. A rerun on the same OUTPUT skips the problems
of the parts already written, so a stopped or killed run resumes where it stopped.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np

from . import _resect
from .batch import RESULT_COLUMNS, seeds_from_ids, solve_pnp_batch
from .camera import Camera

#: The columns of the observation table.
OBSERVATION_COLUMNS: tuple[str, ...] = ("problem_id", "camera_id", "X", "Y", "Z", "u", "v")
#: The columns of the camera table.
CAMERA_COLUMNS: tuple[str, ...] = ("camera_id", "model", "width", "height", "params")


def _arrow():
    try:
        import pyarrow  # noqa: F401
    except ImportError:  # pragma: no cover - pyarrow is a declared extra
        raise _resect.InputError("batch files need pyarrow: pip install 'resect[batch]'") from None
    import pyarrow as pa
    import pyarrow.csv  # noqa: F401
    import pyarrow.parquet  # noqa: F401

    return pa


def file_format(path) -> str:
    """``"parquet"`` or ``"csv"`` from the file's extension."""
    ext = Path(path).suffix.lower()
    if ext in (".parquet", ".pq"):
        return "parquet"
    if ext == ".csv":
        return "csv"
    raise _resect.InputError(f"{path}: unknown extension {ext!r}; use .parquet (or .pq) or .csv")


def _check_columns(names, wanted, path) -> None:
    missing = [c for c in wanted if c not in names]
    if missing:
        raise _resect.InputError(f"{path} lacks the columns {', '.join(missing)}; it needs {', '.join(wanted)}")


def _params(value) -> list[float]:
    if isinstance(value, str):  # CSV: whitespace-separated numbers
        return [float(v) for v in value.split()]
    return [float(v) for v in value]


@dataclass
class CameraTable:
    """The cameras of a batch: their ids (in table order), the models and the rows they came from."""

    ids: list
    cameras: list[Camera]
    records: list[dict] = field(default_factory=list)

    @classmethod
    def from_records(cls, records) -> "CameraTable":
        """Cameras from rows with the keys of :data:`CAMERA_COLUMNS` (COLMAP model names and parameters)."""
        ids, cams, rows = [], [], []
        for r in records:
            row = {k: r[k] for k in CAMERA_COLUMNS}
            row["params"] = _params(row["params"])
            if row["camera_id"] in ids:
                raise _resect.InputError(f"camera_id {row['camera_id']!r} appears twice in the camera table")
            try:
                cams.append(Camera.colmap(row["model"], row["params"], int(row["width"]), int(row["height"])))
            except _resect.InputError as exc:
                raise _resect.InputError(f"camera {row['camera_id']!r}: {exc}") from None
            ids.append(row["camera_id"])
            rows.append(row)
        if not cams:
            raise _resect.InputError("the camera table is empty")
        return cls(ids, cams, rows)

    def index_of(self, camera_ids) -> np.ndarray:
        """The position of each id in the table, -1 where the id is not in it."""
        pa = _arrow()
        import pyarrow.compute as pc

        values = pa.array(np.asarray(camera_ids).tolist() if self.id_type == pa.string() else camera_ids)
        found = pc.index_in(values, value_set=pa.array(self.ids, type=self.id_type))
        return np.asarray(found.fill_null(-1).to_numpy(zero_copy_only=False), dtype=np.int64)

    @property
    def id_type(self):
        """The Arrow type of the ids (int64 or string)."""
        pa = _arrow()
        return pa.string() if isinstance(self.ids[0], str) else pa.int64()


def read_cameras(path) -> CameraTable:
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


def _observation_types(id_type):
    pa = _arrow()
    types = {c: pa.float64() for c in ("X", "Y", "Z", "u", "v")}
    types.update(problem_id=pa.int64(), camera_id=id_type)
    return types


def iter_chunks(path, chunk_rows: int, columns=OBSERVATION_COLUMNS, id_type=None) -> Iterator:
    """Record batches of about ``chunk_rows`` rows of the chosen columns."""
    pa = _arrow()
    columns = list(columns)
    if file_format(path) == "parquet":
        # no pre-buffering: it keeps every column chunk read so far, and memory would grow with the file
        f = pa.parquet.ParquetFile(path, pre_buffer=False, buffer_size=1 << 22)
        _check_columns(f.schema_arrow.names, columns, path)
        yield from f.iter_batches(batch_size=chunk_rows, columns=columns)
        return
    types = _observation_types(id_type or pa.int64())
    header = pa.csv.open_csv(path, read_options=pa.csv.ReadOptions(block_size=1 << 16)).schema.names
    _check_columns(header, columns, path)
    reader = pa.csv.open_csv(
        path, read_options=pa.csv.ReadOptions(block_size=max(1 << 16, 48 * chunk_rows)),
        convert_options=pa.csv.ConvertOptions(include_columns=columns,
                                              column_types={c: types[c] for c in columns if c in types}))
    yield from reader


def _ids(batch) -> np.ndarray:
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
    ids: np.ndarray


def scan(path, chunk_rows: int) -> Layout:
    """One pass over ``problem_id`` only (8 bytes of memory per problem)."""
    runs, rows, last = [], 0, None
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


def _columns_of(batch) -> dict[str, np.ndarray]:  # a record batch or a table
    """The observation columns as numpy arrays (camera ids int64, or object for text ids)."""
    out = {"problem_id": _ids(batch.select(["problem_id"]))}
    cam = batch.column("camera_id")
    if cam.null_count:
        raise _resect.InputError("camera_id has empty values; every row needs its camera's id")
    out["camera_id"] = cam.to_numpy(zero_copy_only=False)
    for c in ("X", "Y", "Z", "u", "v"):
        out[c] = np.asarray(batch.column(c).to_numpy(zero_copy_only=False), dtype=np.float64)
    return out


def _complete_problems(batches) -> Iterator:
    """Contiguous input: tables holding whole problems only (the last problem of a batch waits for the next)."""
    pa = _arrow()
    carry = None
    for batch in batches:
        if batch.num_rows == 0:
            continue
        table = pa.Table.from_batches([batch]) if carry is None else pa.concat_tables(
            [carry, pa.Table.from_batches([batch])])
        ids = _ids(table.select(["problem_id"]))
        cut = len(ids) - int(np.argmax(ids[::-1] != ids[-1])) if np.any(ids != ids[-1]) else 0
        if cut:
            yield table.slice(0, cut)
        carry = table.slice(cut)
    if carry is not None and carry.num_rows:
        yield carry


def _bucket_of(ids: np.ndarray, buckets: int) -> np.ndarray:
    """A well-mixed bucket of each id (Fibonacci hashing)."""
    with np.errstate(over="ignore"):
        h = ids.view(np.uint64) * np.uint64(0x9E3779B97F4A7C15)
    return ((h >> np.uint64(32)) % np.uint64(buckets)).astype(np.int64)


def _spilled_problems(path, chunk_rows: int, layout: Layout, workdir: Path, id_type, done) -> Iterator:
    """Input whose problems are not contiguous: rows spilled into buckets by problem id, each bucket sorted."""
    pa = _arrow()
    buckets = int(min(512, max(1, -(-layout.rows // chunk_rows))))
    spill = Path(tempfile.mkdtemp(prefix="spill-", dir=workdir))
    writers: dict[int, object] = {}
    try:
        for batch in iter_chunks(path, chunk_rows, id_type=id_type):
            ids = _ids(batch.select(["problem_id"]))
            rows = np.flatnonzero(~np.isin(ids, done)) if len(done) else np.arange(len(ids))
            which = _bucket_of(ids[rows], buckets)
            order = np.argsort(which, kind="stable")  # rows grouped by bucket, in file order within one
            grouped = batch.take(pa.array(rows[order]))
            bounds = np.searchsorted(which[order], np.arange(buckets + 1))
            for b in np.flatnonzero(np.diff(bounds)):
                if b not in writers:
                    writers[b] = pa.ipc.new_file(str(spill / f"bucket-{b:04d}.arrow"), batch.schema)
                writers[b].write_batch(grouped.slice(bounds[b], bounds[b + 1] - bounds[b]))
        for w in writers.values():
            w.close()
        for b in sorted(writers):
            with pa.memory_map(str(spill / f"bucket-{b:04d}.arrow")) as source:
                table = pa.ipc.open_file(source).read_all()
            order = np.argsort(_ids(table.select(["problem_id"])), kind="stable")
            table = table.take(pa.array(order))
            del order
            yield from _complete_problems(table.to_batches(max_chunksize=chunk_rows))
            del table
            os.remove(spill / f"bucket-{b:04d}.arrow")
    finally:
        shutil.rmtree(spill, ignore_errors=True)


def solve_table(cols: dict, cameras: CameraTable, method: str = "auto", threads: int | None = None, seed: int = 0,
                **options) -> dict:
    """Solve the problems of a table sorted (or grouped) by problem id; returns the result columns."""
    pid = cols["problem_id"]
    starts = np.flatnonzero(np.r_[True, pid[1:] != pid[:-1]]) if len(pid) else np.zeros(0, dtype=np.int64)
    offsets = np.r_[starts, len(pid)].astype(np.int64)
    row_cam = cameras.index_of(cols["camera_id"])
    problem_ids = pid[starts]
    if len(starts):
        low = np.minimum.reduceat(row_cam, starts)
        high = np.maximum.reduceat(row_cam, starts)
    else:
        low = high = np.zeros(0, dtype=np.int64)
    cam_index = np.where(low == high, low, -1)
    obj = np.column_stack([cols["X"], cols["Y"], cols["Z"]])
    img = np.column_stack([cols["u"], cols["v"]])
    result = solve_pnp_batch(obj, img, offsets, cameras.cameras, cam_index, method, threads=threads,
                             seeds=seeds_from_ids(problem_ids, seed), **options)
    camera_ids = np.asarray(cols["camera_id"])
    for i in np.flatnonzero(cam_index < 0):
        if low[i] != high[i]:
            result.error[i] = f"InputError: the rows of problem {problem_ids[i]} name more than one camera_id"
        else:
            cam = camera_ids[starts[i]]
            cam = cam.item() if isinstance(cam, np.generic) else cam
            result.error[i] = f"InputError: camera_id {cam!r} of problem {problem_ids[i]} is not in the camera table"
    return result.columns(problem_ids)


def result_schema():
    """The Arrow schema of the result table."""
    pa = _arrow()
    types = {"problem_id": pa.int64(), "num_points": pa.int64(), "num_inliers": pa.int64(),
             "converged": pa.bool_(), "ambiguous": pa.bool_(), "error": pa.string()}
    return pa.schema([(k, types.get(k, pa.float64())) for k in RESULT_COLUMNS])


def _result_table(cols: dict):
    pa = _arrow()
    schema = result_schema()
    arrays = [pa.array(list(cols[f.name]) if f.name == "error" else cols[f.name], type=f.type) for f in schema]
    return pa.Table.from_arrays(arrays, schema=schema)


def _nan_for_null(table):
    """Empty float cells (a CSV's "nan" reads back as null) as NaN."""
    pa = _arrow()
    import pyarrow.compute as pc

    for i, f in enumerate(table.schema):
        if pa.types.is_floating(f.type) and table.column(i).null_count:
            table = table.set_column(i, f, pc.fill_null(table.column(i), float("nan")))
    return table


class ResultParts:
    """The work folder ``OUTPUT.parts`` of a run: one Parquet part per solved chunk, written atomically."""

    def __init__(self, out):
        self.out = Path(out)
        self.dir = Path(str(out) + ".parts")

    def parts(self) -> list[Path]:
        return sorted(self.dir.glob("part-*.parquet")) if self.dir.is_dir() else []

    def done_ids(self) -> np.ndarray:
        """The problem ids already solved, from the parts (or the finished output)."""
        sources = self.parts() or ([self.out] if self.out.exists() else [])
        ids = [_ids(b) for p in sources for b in iter_chunks(p, 1 << 20, columns=("problem_id",))]
        return np.unique(np.concatenate(ids)) if ids else np.zeros(0, dtype=np.int64)

    def start(self) -> None:
        """Make the work folder; a finished output becomes its first part, so new problems are added to it."""
        pa = _arrow()
        self.dir.mkdir(parents=True, exist_ok=True)
        if self.out.exists() and not self.parts():
            batches = [b for b in iter_chunks(self.out, 1 << 20, columns=RESULT_COLUMNS)]
            if batches:
                self.write(_nan_for_null(pa.Table.from_batches(batches).cast(result_schema())))
            self.out.unlink()

    def write(self, table) -> None:
        pa = _arrow()
        existing = self.parts()
        seq = int(existing[-1].stem.split("-")[1]) + 1 if existing else 0
        final = self.dir / f"part-{seq:08d}.parquet"
        tmp = self.dir / f".tmp-{seq:08d}.parquet"
        pa.parquet.write_table(table, tmp)
        os.replace(tmp, final)

    def finish(self) -> None:
        """Join the parts into the output (Parquet or CSV by its extension), part by part."""
        pa = _arrow()
        fmt = file_format(self.out)
        tmp = self.out.with_name(self.out.name + ".tmp")
        schema = result_schema()
        writer = pa.parquet.ParquetWriter(tmp, schema) if fmt == "parquet" else pa.csv.CSVWriter(str(tmp), schema)
        with writer:
            for p in self.parts():
                writer.write_table(pa.parquet.read_table(p).cast(schema))
        os.replace(tmp, self.out)
        shutil.rmtree(self.dir)


@dataclass
class BatchSummary:
    """What a run of :func:`run_batch` did."""

    problems: int
    solved_now: int
    failed_now: int
    skipped: int
    seconds: float
    finished: bool
    contiguous: bool


def run_batch(input_path, cameras_path, out, *, method: str = "auto", threads: int | None = None,
              chunk_rows: int = 262_144, max_problems: int | None = None, progress: bool = True, seed: int = 0,
              **options) -> BatchSummary:
    """Solve every problem of ``input_path`` (observations) with the cameras of ``cameras_path`` and write one
    result row per problem to ``out`` (Parquet or CSV by extension). ``max_problems`` stops after that many
    problems of this run (the output is then left in ``out.parts`` for a rerun to resume). ``options`` go to
    :func:`resect.solve_pnp_batch`."""
    from .bench.progress import Progress

    file_format(out)
    if chunk_rows < 1:
        raise _resect.InputError(f"chunk_rows must be >= 1, got {chunk_rows}")
    cams = read_cameras(cameras_path)
    layout = scan(input_path, chunk_rows)
    parts = ResultParts(out)
    done = parts.done_ids()
    remaining = layout.problems - int(np.isin(layout.ids, done).sum())
    started = time.perf_counter()
    if remaining == 0 and not parts.parts() and parts.out.exists():
        return BatchSummary(problems=layout.problems, solved_now=0, failed_now=0, skipped=len(done), seconds=0.0,
                            finished=True, contiguous=layout.contiguous)
    parts.start()
    if layout.contiguous:
        groups = _complete_problems(iter_chunks(input_path, chunk_rows, id_type=cams.id_type))
    else:
        groups = _spilled_problems(input_path, chunk_rows, layout, parts.dir, cams.id_type, done)
    bar = Progress("batch", remaining, enabled=progress)
    solved = failed = 0
    budget = np.inf if max_problems is None else int(max_problems)
    for table in groups:
        if solved + failed >= budget:
            break
        cols = _columns_of(table)
        if len(done):
            keep = ~np.isin(cols["problem_id"], done)
            cols = {k: v[keep] for k, v in cols.items()}
        cols = _first_problems(cols, budget - solved - failed)
        if not len(cols["problem_id"]):
            continue
        res = solve_table(cols, cams, method, threads, seed, **options)
        parts.write(_result_table(res))
        bad = int(sum(1 for e in res["error"] if e))
        failed += bad
        solved += len(res["error"]) - bad
        elapsed = time.perf_counter() - bar.started
        bar.update(solved + failed, f"{solved + failed}/{bar.total} problems  {(solved + failed) / elapsed:,.0f}/s")
    bar.close()
    finished = solved + failed >= remaining
    if finished:
        parts.finish()
    return BatchSummary(problems=layout.problems, solved_now=solved, failed_now=failed, skipped=len(done),
                        seconds=time.perf_counter() - started, finished=finished, contiguous=layout.contiguous)


def _first_problems(cols: dict, budget) -> dict:
    """The rows of the first ``budget`` problems of a grouped table."""
    pid = cols["problem_id"]
    if not np.isfinite(budget) or not len(pid):
        return cols
    starts = np.flatnonzero(np.r_[True, pid[1:] != pid[:-1]])
    if len(starts) <= budget:
        return cols
    end = int(starts[int(budget)])
    return {k: v[:end] for k, v in cols.items()}
