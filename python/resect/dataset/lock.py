"""One run at a time per output: an OS lock (``fcntl.flock``, non-blocking) on ``OUTPUT.parts/lock``.

The lock belongs to the open file, so the operating system releases it when the process ends, however it ends: a
killed run leaves no lock that blocks the next. The file holds who took it (pid, host, start time) for the message
of a second run, which is refused rather than made to wait.
"""

from __future__ import annotations

import fcntl
import os
import socket
import time
from pathlib import Path

from .. import _resect


def owner_text() -> str:
    """What the lock file records: this process's pid, host and start time (UTC)."""
    started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    return f"pid {os.getpid()} on {socket.gethostname()}, started {started}"


def _held_by(fd: int) -> str:
    """The owner line of a lock file that another run holds (empty while it has not written it yet)."""
    os.lseek(fd, 0, os.SEEK_SET)
    text = os.read(fd, 1024).decode("utf-8", "replace").strip()
    return text.splitlines()[0] if text else "details not written yet"


class OutputLock:
    """The lock of one output's work folder: :meth:`acquire` takes it or raises :class:`InputError` naming the run
    that holds it; :meth:`release` lets it go (the file itself may be removed with the folder while held)."""

    def __init__(self, folder: Path, out: Path) -> None:
        self.path = folder / "lock"
        self.out = out
        self.fd: int | None = None

    def acquire(self) -> None:
        while True:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _held_by(fd)
                os.close(fd)
                raise _resect.InputError(f"{self.out} is being written by another run ({holder}); wait for it to "
                                         "finish or choose another --out") from None
            try:  # the folder may have been removed (a run finishing) between open and lock: take the new file
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, (owner_text() + "\n").encode())
        os.fsync(fd)
        self.fd = fd

    def release(self) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None
