"""``resect batch``: the problems of an observation table grouped whole (streamed when contiguous, spilled into
buckets by problem id otherwise), solved by :func:`resect.solve_pnp_batch`, written part by part and resumable."""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator

import numpy as np
from numpy.typing import NDArray

from .. import _resect
from ..batch import RESULT_COLUMNS, id_numbers, seeds_from_ids, solve_pnp_batch
from .lock import OutputLock
from .tables import (CameraTable, Columns, Layout, PathLike, _arrow, _columns_of, _ids, _nan_for_null,
                     _result_table, check_problem_ids, file_format, iter_chunks, open_parquet, read_cameras,
                     read_parquet,
                     result_schema, scan, write_parquet)


def _complete_problems(batches: Iterable[Any]) -> Iterator[Any]:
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


def _bucket_of(ids: NDArray[Any], buckets: int) -> NDArray[np.int64]:
    """A well-mixed bucket of each id (Fibonacci hashing of :func:`resect.batch.id_numbers`)."""
    with np.errstate(over="ignore"):
        h = id_numbers(ids) * np.uint64(0x9E3779B97F4A7C15)
    return ((h >> np.uint64(32)) % np.uint64(buckets)).astype(np.int64)


def _spilled_problems(path: PathLike, chunk_rows: int, layout: Layout, workdir: Path, id_type: Any,
                      done: NDArray[Any]) -> Iterator[Any]:
    """Input whose problems are not contiguous: rows spilled into buckets by problem id, each bucket sorted."""
    pa = _arrow()
    buckets = int(min(512, max(1, -(-layout.rows // chunk_rows))))
    spill = Path(tempfile.mkdtemp(prefix="spill-", dir=workdir))
    writers: dict[int, Any] = {}
    try:
        for batch in iter_chunks(path, chunk_rows, id_type=id_type):
            ids = _ids(batch.select(["problem_id"]))
            rows = np.flatnonzero(~np.isin(ids, done)) if len(done) else np.arange(len(ids))
            which = _bucket_of(ids[rows], buckets)
            order = np.argsort(which, kind="stable")  # rows grouped by bucket, in file order within one
            grouped = batch.take(pa.array(rows[order]))
            bounds = np.searchsorted(which[order], np.arange(buckets + 1))
            for b in map(int, np.flatnonzero(np.diff(bounds))):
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


def solve_table(cols: Columns, cameras: CameraTable, method: str = "auto", threads: int | None = None, seed: int = 0,
                **options: Any) -> Columns:
    """Solve the problems of a table sorted (or grouped) by problem id; returns the result columns."""
    pid = check_problem_ids(cols["problem_id"])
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


class ResultParts:
    """The work folder ``OUTPUT.parts`` of a run: one Parquet part per solved chunk, written atomically."""

    def __init__(self, out: PathLike) -> None:
        self.out = Path(out)
        self.dir = Path(str(out) + ".parts")

    def parts(self) -> list[Path]:
        return sorted(self.dir.glob("part-*.parquet")) if self.dir.is_dir() else []

    def done_ids(self) -> NDArray[Any]:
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
                table = pa.Table.from_batches(batches)
                self.write(_nan_for_null(table.cast(result_schema(table.schema.field("problem_id").type))))
            self.out.unlink()

    def write(self, table: Any) -> None:
        existing = self.parts()
        seq = int(existing[-1].stem.split("-")[1]) + 1 if existing else 0
        final = self.dir / f"part-{seq:08d}.parquet"
        tmp = self.dir / f".tmp-{seq:08d}.parquet"
        write_parquet(table, tmp)
        os.replace(tmp, final)

    def finish(self) -> None:
        """Join the parts into the output (Parquet or CSV by its extension), part by part."""
        pa = _arrow()
        fmt = file_format(self.out)
        tmp = self.out.with_name(self.out.name + ".tmp")
        parts = self.parts()
        schema = open_parquet(parts[0]).schema_arrow if parts else result_schema()
        writer = (pa.parquet.ParquetWriter(tmp, schema, write_page_checksum=True) if fmt == "parquet"
                  else pa.csv.CSVWriter(str(tmp), schema))
        with writer:
            for p in parts:
                writer.write_table(read_parquet(p).cast(schema))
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


def run_batch(input_path: PathLike, cameras_path: PathLike, out: PathLike, *, method: str = "auto",
              threads: int | None = None, chunk_rows: int = 262_144, max_problems: int | None = None,
              progress: bool = True, seed: int = 0, **options: Any) -> BatchSummary:
    """Solve every problem of ``input_path`` (observations) with the cameras of ``cameras_path`` and write one
    result row per problem to ``out`` (Parquet or CSV by extension). ``max_problems`` stops after that many
    problems of this run (the output is then left in ``out.parts`` for a rerun to resume). ``options`` go to
    :func:`resect.solve_pnp_batch`.

    One run at a time writes ``out``: a second run on the same ``out`` while the first runs raises
    :class:`InputError` naming the first (:mod:`resect.dataset.lock`)."""
    file_format(out)
    if chunk_rows < 1:
        raise _resect.InputError(f"chunk_rows must be >= 1, got {chunk_rows}")
    check_output_path(out, {"input": input_path, "camera table": cameras_path})
    parts = ResultParts(out)
    lock = OutputLock(parts.dir, parts.out)
    lock.acquire()
    try:
        return _run_locked(input_path, cameras_path, parts, method=method, threads=threads, chunk_rows=chunk_rows,
                           max_problems=max_problems, progress=progress, seed=seed, **options)
    finally:
        if parts.dir.is_dir() and os.listdir(parts.dir) == ["lock"]:  # nothing written (an error, an early stop)
            shutil.rmtree(parts.dir, ignore_errors=True)
        lock.release()


def check_output_path(out: PathLike, inputs: dict[str, PathLike]) -> None:
    """Refuse an output that is one of the input files (after following symlinks), or whose work folder
    ``OUTPUT.parts`` (removed when the run finishes) holds one."""
    target = Path(out).resolve()
    folder = Path(str(out) + ".parts").resolve()
    for what, path in inputs.items():
        given = Path(path).resolve()
        if given == target or given.is_relative_to(target):
            raise _resect.InputError(f"--out {out} is the {what} file {path}; write the results to another file")
        if given.is_relative_to(folder):
            raise _resect.InputError(f"the {what} file {path} is inside the work folder {folder} of --out {out}, "
                                     "which the run removes; move it or choose another --out")


def _run_locked(input_path: PathLike, cameras_path: PathLike, parts: ResultParts, *, method: str,
                threads: int | None, chunk_rows: int, max_problems: int | None, progress: bool, seed: int,
                **options: Any) -> BatchSummary:
    """:func:`run_batch` once the output's lock is held."""
    from .._progress import Progress

    cams = read_cameras(cameras_path)
    layout = scan(input_path, chunk_rows)
    done = parts.done_ids()
    if len(done) and len(layout.ids) and (done.dtype == object) != (layout.ids.dtype == object):
        kinds = ("text", "integer") if done.dtype == object else ("integer", "text")
        raise _resect.InputError(f"the results in {parts.dir} (or {parts.out}) have {kinds[0]} problem ids, "
                                 f"the input {kinds[1]} ones; choose another --out")
    remaining = layout.problems - int(np.isin(layout.ids, done).sum())
    started = time.perf_counter()
    if remaining == 0 and not parts.parts() and parts.out.exists():
        shutil.rmtree(parts.dir, ignore_errors=True)  # only the lock (and a killed run's spill) is in it
        return BatchSummary(problems=layout.problems, solved_now=0, failed_now=0, skipped=len(done), seconds=0.0,
                            finished=True, contiguous=layout.contiguous)
    parts.start()
    if layout.contiguous:
        groups = _complete_problems(iter_chunks(input_path, chunk_rows, id_type=cams.id_type))
    else:
        groups = _spilled_problems(input_path, chunk_rows, layout, parts.dir, cams.id_type, done)
    bar = Progress("batch", remaining, enabled=progress)
    solved = failed = 0
    budget: float = np.inf if max_problems is None else int(max_problems)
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


def _first_problems(cols: Columns, budget: float) -> Columns:
    """The rows of the first ``budget`` problems of a grouped table."""
    pid = cols["problem_id"]
    if not np.isfinite(budget) or not len(pid):
        return cols
    starts = np.flatnonzero(np.r_[True, pid[1:] != pid[:-1]])
    if len(starts) <= budget:
        return cols
    end = int(starts[int(budget)])
    return {k: v[:end] for k, v in cols.items()}
