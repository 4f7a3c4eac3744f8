"""Progress on stderr (no dependency): a one-line bar on a terminal, plain log lines elsewhere."""

from __future__ import annotations

import math
import sys
import time
from typing import TextIO


def _is_terminal(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


class Progress:
    """``update(done, label)`` reports progress on ``stream`` (default stderr); ``close()`` ends it.

    On a terminal it redraws ``[name] [#####     ] 42.0%  label  ETA 12 s`` in place. Anywhere else (a log file, a
    pipe, CI) it writes a plain line ``[name] 420/1000 (42.0%)  label  ETA 12 s`` on the first update and then at
    most every ``interval`` seconds, and ``close()`` writes the last one with the time taken. ``enabled=False``
    writes nothing.
    """

    def __init__(self, name: str, total: int, enabled: bool = True, stream: TextIO | None = None,
                 interval: float = 10.0):
        self.name, self.total, self.enabled, self.interval = name, max(total, 1), enabled, interval
        self.stream = sys.stderr if stream is None else stream
        self.terminal = enabled and _is_terminal(self.stream)
        self.started = time.perf_counter()
        self.done, self.last_line = 0, -math.inf

    def update(self, done: int, label: str = "") -> None:
        if not self.enabled:
            return
        self.done = done
        now = time.perf_counter()
        frac = done / self.total
        elapsed = now - self.started
        eta = elapsed / frac - elapsed if frac > 0 else float("nan")
        if self.terminal:
            self.stream.write(f"\r[{self.name}] [{'#' * int(30 * frac):<30}] {100 * frac:5.1f}%  {label}  "
                              f"ETA {eta:5.0f} s ")
        elif now - self.last_line >= self.interval:
            self.last_line = now
            self.stream.write(f"[{self.name}] {done}/{self.total} ({100 * frac:.1f}%)  {label}  ETA {eta:.0f} s\n")
        else:
            return
        self.stream.flush()

    def close(self) -> None:
        if not self.enabled:
            return
        if self.terminal:
            self.stream.write("\n")
        else:
            elapsed = time.perf_counter() - self.started
            self.stream.write(f"[{self.name}] {self.done}/{self.total} done in {elapsed:.1f} s\n")
        self.stream.flush()
