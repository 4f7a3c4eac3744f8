"""The type stubs match the compiled module and the package type-checks (mypy's stubtest)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_stubtest_passes() -> None:
    run = subprocess.run([sys.executable, "-m", "mypy.stubtest", "resect", "--mypy-config-file", "pyproject.toml",
                          "--allowlist", "python/stubtest-allowlist.txt"], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stdout + run.stderr
