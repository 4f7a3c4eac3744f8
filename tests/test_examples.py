"""The examples: each runs and prints its checked-in expected output (numbers to the precision printed), and
each type-checks with mypy --strict."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from common import ROOT

EXAMPLES = sorted(p.parent for p in (ROOT / "examples").glob("*/expected_output.txt"))
NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def _script(folder: Path) -> Path:
    scripts = [p for p in folder.glob("*.py") if not p.name.startswith(("make_", "_"))]
    assert len(scripts) == 1, f"{folder}: expected one example script, found {scripts}"
    return scripts[0]


def _same_token(want: str, got: str) -> bool:
    """Equal, or both numbers that agree to the last printed digit (one unit of slack for rounding)."""
    if want == got:
        return True
    w, g = want.rstrip(",%"), got.rstrip(",%")
    if not (NUMBER.match(w) and NUMBER.match(g)):
        return False
    mantissa = w.lower().split("e")[0]
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    scale = 10.0 ** int(w.lower().split("e")[1]) if "e" in w.lower() else 1.0
    return abs(float(w) - float(g)) <= 1.01 * scale * 10.0 ** -decimals + 1e-9 * abs(float(w))


@pytest.mark.parametrize("folder", EXAMPLES, ids=lambda p: p.name)
def test_example_prints_its_expected_output(folder: Path) -> None:
    run = subprocess.run([sys.executable, str(_script(folder))], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    want = (folder / "expected_output.txt").read_text().splitlines()
    got = run.stdout.splitlines()
    assert len(got) == len(want), run.stdout
    for line_want, line_got in zip(want, got):
        tw, tg = line_want.split(), line_got.split()
        assert len(tw) == len(tg) and all(map(_same_token, tw, tg)), f"\nwant: {line_want}\ngot:  {line_got}"


def test_examples_type_check_strict() -> None:
    scripts = [str(_script(f)) for f in EXAMPLES]
    run = subprocess.run([sys.executable, "-m", "mypy", "--strict", "--no-incremental", *scripts],
                         capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stdout + run.stderr
