"""A one-line progress bar on stderr (no dependency)."""

from __future__ import annotations

import sys
import time


class Progress:
    """``update(done, label)`` redraws ``[#####     ] 42.0%  label  ETA 12 s``; ``close()`` ends the line."""

    def __init__(self, name: str, total: int, enabled: bool = True):
        self.name, self.total, self.enabled = name, max(total, 1), enabled
        self.started = time.perf_counter()

    def update(self, done: int, label: str = "") -> None:
        if not self.enabled:
            return
        frac = done / self.total
        elapsed = time.perf_counter() - self.started
        eta = elapsed / frac - elapsed if frac > 0 else float("nan")
        sys.stderr.write(f"\r[{self.name}] [{'#' * int(30 * frac):<30}] {100 * frac:5.1f}%  {label}  ETA {eta:5.0f} s ")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
