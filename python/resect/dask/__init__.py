"""Batch pose estimation over a Dask dataframe, on any Dask cluster: each partition's problems are solved by
:func:`resect.solve_pnp_batch` on the worker that holds it, with the same per-problem results as ``resect batch``
and the local batch (RANSAC seeds derive from the problem id).

Needs the ``resect[dask]`` extra (dask[dataframe], distributed, pyarrow).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _resect
from .._validate import as_count, as_seed, max_threads, type_error
from ..batch import RESULT_COLUMNS
from ..dataset import CAMERA_COLUMNS, OBSERVATION_COLUMNS, CameraTable, read_cameras, solve_table
from ..dataset.tables import check_problem_ids


def _camera_records(cameras: Any) -> list[dict[str, Any]]:
    """Plain rows of the camera table (picklable, sent to the workers)."""
    if isinstance(cameras, CameraTable):
        return cameras.records
    if isinstance(cameras, (str, bytes)) or hasattr(cameras, "__fspath__"):
        return read_cameras(cameras).records
    if hasattr(cameras, "to_dict") and hasattr(cameras, "columns"):  # a pandas DataFrame
        cameras = cameras.reset_index().to_dict("records") if "camera_id" not in cameras.columns \
            else cameras.to_dict("records")
    records = CameraTable.from_records(cameras).records
    for r in records:
        r["camera_id"] = r["camera_id"].item() if isinstance(r["camera_id"], np.generic) else r["camera_id"]
    return records


def _frame(cols: dict[str, Any]) -> Any:
    import pandas as pd

    frame = pd.DataFrame({k: cols[k] for k in RESULT_COLUMNS})
    for k in ("problem_id", "num_points", "num_inliers"):
        if np.asarray(cols[k]).dtype != object:  # text problem ids stay text
            frame[k] = frame[k].astype("int64")
    for k in ("converged", "ambiguous", "fit_ok", "trusted"):
        frame[k] = frame[k].astype(bool)
    for k in RESULT_COLUMNS[1:13]:
        frame[k] = frame[k].astype("float64")
    for k in ("warnings", "error"):
        frame[k] = frame[k].astype("str")
    return frame


def _empty_result() -> Any:
    cols: dict[str, Any] = {k: np.zeros(0) for k in RESULT_COLUMNS}
    cols["error"] = cols["warnings"] = np.zeros(0, dtype=object)
    return _frame(cols)


def solve_partition(frame: Any, records: list[dict[str, Any]], method: str = "auto", threads: int | None = 1,
                    seed: int = 0, **options: Any) -> Any:
    """The result rows of one pandas partition (every problem's rows in it)."""
    if frame.index.name == "problem_id":
        frame = frame.reset_index()
    if not len(frame):
        return _empty_result()
    check_problem_ids(frame["problem_id"].to_numpy())  # before sorting: mixed kinds do not sort
    frame = frame.sort_values("problem_id", kind="stable")
    cols: dict[str, Any] = {"problem_id": check_problem_ids(frame["problem_id"].to_numpy()),
            "camera_id": frame["camera_id"].to_numpy()}
    for c in ("X", "Y", "Z", "u", "v"):
        cols[c] = frame[c].to_numpy(dtype=np.float64)
    return _frame(solve_table(cols, CameraTable.from_records(records), method, threads, seed, **options))


def solve_pnp(dataframe: Any, cameras: Any, method: str = "auto", *, threads: int | None = 1, seed: int = 0,
              **options: Any) -> Any:
    """The result table (docs/formats.md) of every problem of a Dask dataframe of observations, lazily.

    ``dataframe`` has the columns ``problem_id, camera_id, X, Y, Z, u, v`` (``problem_id`` may be the index).
    When ``problem_id`` is the index with known divisions, every problem already lies in one partition; otherwise
    the rows are shuffled on ``problem_id`` first. ``cameras``: the camera table (a path, a pandas DataFrame or
    a list of rows with ``camera_id, model, width, height, params``). ``threads``: threads per partition (default 1:
    the cluster's workers give the parallelism). ``method``, ``seed`` and ``options`` as for ``resect batch``
    and :func:`resect.solve_pnp_batch`. Returns a Dask dataframe; ``.compute()`` it or write it with
    ``.to_parquet``.
    """
    if threads is not None:
        as_count(threads, "threads", 1, max_threads())
    as_seed(seed)
    if not isinstance(method, str):
        raise type_error(f"method must be a name, got {method!r}", argument="method")
    records = _camera_records(cameras)
    index_is_id = dataframe.index.name == "problem_id"
    names = set(dataframe.columns) | ({"problem_id"} if index_is_id else set())
    missing = [c for c in OBSERVATION_COLUMNS if c not in names]
    if missing:
        raise _resect.InputError(f"the dataframe lacks the columns {', '.join(missing)}")
    if not (index_is_id and dataframe.known_divisions):
        if index_is_id:
            dataframe = dataframe.reset_index()
        dataframe = dataframe.shuffle(on="problem_id")
    return dataframe.map_partitions(solve_partition, records, method, threads, seed, meta=_empty_result(),
                                    **options)


__all__ = ["solve_pnp", "solve_partition", "CAMERA_COLUMNS"]
