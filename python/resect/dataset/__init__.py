"""The columnar batch format (docs/formats.md) and ``resect batch``: observations and cameras in Parquet or CSV
read in chunks, every problem solved by :func:`resect.solve_pnp_batch`, one result row per problem.

Bounded memory whatever the input size:

- A first pass reads only ``problem_id`` and finds whether the rows of each problem are contiguous (and how many
  problems and rows there are, for the progress bar). Memory: 8 bytes per problem (integer ids).
- Contiguous input is streamed chunk by chunk; the last problem of a chunk is carried into the next.
- Otherwise the rows are spilled by a hash of ``problem_id`` into bucket files of about ``chunk_rows`` rows each
  (Arrow IPC, in the output's work folder); each bucket is then read whole, sorted by ``problem_id`` and solved.

Results go to part files in ``OUTPUT.parts/`` (each written whole, then renamed into place); when every problem
is done the parts are joined into OUTPUT and the folder is removed. A rerun on the same OUTPUT skips the problems
of the parts already written, so a stopped or killed run resumes where it stopped.
"""

from __future__ import annotations

from .run import BatchSummary, ResultParts, run_batch, solve_table
from .tables import (CAMERA_COLUMNS, OBSERVATION_COLUMNS, CameraTable, Layout, file_format, iter_chunks,
                     read_cameras, result_schema, scan)

__all__ = ["BatchSummary", "CAMERA_COLUMNS", "CameraTable", "Layout", "OBSERVATION_COLUMNS", "ResultParts",
           "file_format", "iter_chunks", "read_cameras", "result_schema", "run_batch", "scan", "solve_table"]
