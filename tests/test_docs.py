"""The user guide: the site builds without warnings, and every Python snippet of it runs and prints what its
comments say (a ``print(...)  # expected`` line checks the printed line). Blocks marked ```python run; fragments
that need the reader's own data are marked ```py."""

from __future__ import annotations

import contextlib
import io
import re
import subprocess
import sys
from pathlib import Path

import pytest

from common import ROOT

DOCS = ROOT / "docs"
BLOCK = re.compile(r"```python\n(.*?)```", re.S)
EXPECTED = re.compile(r"^print\(.*\)\s+#\s*(.+)$")


def _pages_with_code() -> list[Path]:
    return sorted(p for p in DOCS.rglob("*.md") if "```python" in p.read_text())


def _expected_lines(code: str) -> list[str | None]:
    """One entry per top-level print: the text after its comment, or None."""
    out: list[str | None] = []
    for line in code.splitlines():
        if line.startswith("print("):
            m = EXPECTED.match(line)
            out.append(m.group(1).strip() if m else None)
    return out


@pytest.mark.parametrize("page", _pages_with_code(), ids=lambda p: p.name)
def test_snippets_run_and_print_what_they_say(page: Path) -> None:
    namespace: dict = {"__name__": "__docs__"}
    for code in BLOCK.findall(page.read_text()):
        buffer = io.StringIO()
        with contextlib.redirect_stdout(buffer):
            exec(compile(code, str(page), "exec"), namespace)
        printed = buffer.getvalue().splitlines()
        expected = _expected_lines(code)
        checked = [(e, p) for e, p in zip(expected, printed) if e is not None]
        assert len(printed) >= len([e for e in expected if e is not None])
        for want, got in checked:
            assert " ".join(got.split()) == " ".join(want.split()), f"{page.name}: printed {got!r}, says {want!r}"


def test_site_builds_without_warnings(tmp_path: Path) -> None:
    mkdocs = str(Path(sys.executable).parent / "mkdocs")
    run = subprocess.run([mkdocs, "build", "--strict", "--site-dir", str(tmp_path / "site")], cwd=ROOT,
                         capture_output=True, text=True, env={"NO_MKDOCS_2_WARNING": "1", "PATH": "/usr/bin:/bin"})
    assert run.returncode == 0, run.stdout + run.stderr
    assert (tmp_path / "site" / "api" / "python" / "index.html").read_text().count("solve_pnp") > 3
