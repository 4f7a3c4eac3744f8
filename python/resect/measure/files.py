"""The files of a measurement project, read safely: every path of ``project.json`` is relative to the project
folder and stays inside it (after ``..`` and symlinks are resolved), names a regular file (a directory, a FIFO or a
device is refused before it is opened for reading) of at most :data:`MAX_FILE_BYTES`, holds UTF-8 text (a leading
byte-order mark is accepted) and CSV fields of at most :data:`MAX_FIELD_CHARS` characters. Errors name the file and
the line, and never repeat what the file holds."""

from __future__ import annotations

import csv
import io
import os
import stat
from pathlib import Path
from typing import Iterator, NoReturn

from .. import _resect

#: The largest file a project may hold (project.json and each CSV): 64 MiB.
MAX_FILE_BYTES = 64 * 2**20
#: The longest field of a project CSV, in characters.
MAX_FIELD_CHARS = 4096


def _fail(msg: str) -> NoReturn:
    raise _resect.InputError(msg)


def _kind(mode: int) -> str:
    """What a file that is not a regular file is, in words."""
    for test, word in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a device"),
                       (stat.S_ISBLK, "a device"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return word
    return "not a regular file"


def _check_stat(path: Path, st: os.stat_result) -> None:
    if not stat.S_ISREG(st.st_mode):
        _fail(f"{path}: {_kind(st.st_mode)}, not a regular file")
    if st.st_size > MAX_FILE_BYTES:
        _fail(f"{path}: {st.st_size} bytes, over the limit of {MAX_FILE_BYTES} bytes (64 MiB)")


def project_file(root: Path, value: object, what: str) -> Path:
    """The file that ``value`` (a path of ``project.json``, for ``what``) names: relative to ``root``, inside it
    once resolved, a regular file within the size limit."""
    where = root / "project.json"
    if not isinstance(value, str) or not value:
        _fail(f"{where}: {what} must be a path relative to the project folder")
    path = root / value
    try:
        resolved = path.resolve()
    except (OSError, RuntimeError):  # a symlink loop
        _fail(f"{where}: {what} {path} cannot be resolved")
    if not resolved.is_relative_to(root.resolve()):
        _fail(f"{where}: {what} {value} is outside the project folder {root}")
    try:
        st = os.stat(resolved)
    except OSError as exc:
        _fail(f"cannot read {path}: {exc.strerror}")
    _check_stat(path, st)
    return resolved


def read_text(path: Path, shown: Path | None = None) -> str:
    """The UTF-8 text (a byte-order mark dropped) of a regular file that :func:`project_file` accepted; opened
    without blocking and checked again on the open file. ``shown``: the path the messages name."""
    name = shown or path
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as exc:
        _fail(f"cannot read {name}: {exc.strerror}")
    with os.fdopen(fd, "rb") as f:
        _check_stat(name, os.fstat(fd))
        data = f.read(MAX_FILE_BYTES + 1)
    if len(data) > MAX_FILE_BYTES:
        _fail(f"{name}: over the limit of {MAX_FILE_BYTES} bytes (64 MiB)")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        _fail(f"{name}:{line}: not UTF-8 text")


def csv_rows(path: Path, columns: tuple[str, ...], shown: Path | None = None) -> list[tuple[int, list[str]]]:
    """The rows of a project CSV as ``(line, values of columns)``: a header line naming at least ``columns`` (extra
    columns are ignored), every row as many fields as the header, blank lines skipped."""
    previous = csv.field_size_limit(MAX_FIELD_CHARS)  # the csv module's limit is global: set while parsing only
    try:
        return list(_rows(path, columns, shown or path))
    finally:
        csv.field_size_limit(previous)


def _rows(path: Path, columns: tuple[str, ...], name: Path) -> Iterator[tuple[int, list[str]]]:
    reader = csv.reader(io.StringIO(read_text(path, name), newline=""))
    try:
        header = [h.strip() for h in next(reader, [])]
        missing = [c for c in columns if c not in header]
        if missing:
            _fail(f"{name}:1: the header line must name the columns {', '.join(columns)}; it lacks "
                  f"{', '.join(missing)}")
        where = [header.index(c) for c in columns]
        for row in reader:
            if not row:
                continue
            if len(row) != len(header):
                _fail(f"{name}:{reader.line_num}: expected {len(header)} columns (as the header), got {len(row)}")
            yield reader.line_num, [row[k] for k in where]
    except csv.Error as exc:
        too_long = "field larger" in str(exc)
        _fail(f"{name}:{reader.line_num}: " + (f"a field over the limit of {MAX_FIELD_CHARS} characters"
                                               if too_long else "not valid CSV"))
