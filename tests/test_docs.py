"""The user guide: the site builds without warnings, and every Python snippet of it runs and prints what its
comments say (a ``print(...)  # expected`` line checks the printed line). Blocks marked ```python run; fragments
that need the reader's own data are marked ```py. The snippets run in a folder holding ``sparse/0``, the real COLMAP
model of tests/data/colmap-boxes, where COLMAP puts a reconstruction; a block that imports an optional package that
is not installed (pycolmap), and the blocks after it on its page, are skipped, and the test says so."""

from __future__ import annotations

import contextlib
import importlib.util
import io
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from common import ROOT

DOCS = ROOT / "docs"
BLOCK = re.compile(r"```python\n(.*?)```", re.S)
EXPECTED = re.compile(r"^print\(.*\)\s+#\s*(.+)$")
#: The packages a snippet may import that the dev stack has but a user's install need not (requirements-dev.txt).
OPTIONAL = ("pycolmap",)
IMPORTS = re.compile(r"^(?:import|from)\s+(\w+)", re.M)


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


def _missing_optional(code: str) -> list[str]:
    """The optional packages ``code`` imports that are not installed."""
    return [m for m in IMPORTS.findall(code) if m in OPTIONAL and importlib.util.find_spec(m) is None]


@pytest.mark.parametrize("page", _pages_with_code(), ids=lambda p: p.name)
def test_snippets_run_and_print_what_they_say(page: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    shutil.copytree(ROOT / "tests" / "data" / "colmap-boxes", tmp_path / "sparse" / "0")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__docs__"}
    blocks = BLOCK.findall(page.read_text())
    for k, code in enumerate(blocks):
        missing = _missing_optional(code)
        if missing:
            pytest.skip(f"{page.name}: {len(blocks) - k} of {len(blocks)} snippets need {', '.join(missing)}, which "
                        f"is not installed (the {k} before them ran)")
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


def _json_block_after(page: Path, heading: str) -> dict:
    """The first ```json block after ``heading`` on ``page``, parsed."""
    import json

    text = page.read_text(encoding="utf-8")
    block = re.search(r"```json\n(.*?)```", text[text.index(heading):], re.S)
    assert block, heading
    return json.loads(block.group(1))


def _resect(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "resect", *args], capture_output=True, text=True)


def test_the_formats_problem_example_solves_to_its_pose(tmp_path: Path) -> None:
    import json

    import numpy as np

    problem = _json_block_after(DOCS / "formats.md", "## Problem (JSON)")
    path = tmp_path / "problem.json"
    path.write_text(json.dumps(problem))
    run = _resect("solve", str(path), "--json")
    assert run.returncode == 0, run.stderr
    d = json.loads(run.stdout)
    said = re.search(r"with an rms of ([0-9.]+) px", (DOCS / "formats.md").read_text()).group(1)
    assert f"{d['rms']:.{len(said.split('.')[1])}f}" == said
    assert d["trusted"] and np.allclose(d["center"], problem["pose_true"]["center"], atol=1e-3)
    assert np.allclose(d["euler_yxz_deg"], problem["pose_true"]["euler_yxz_deg"], atol=0.01)
    assert _resect("solve", str(path)).returncode == 0


def test_the_formats_project_example_measures(tmp_path: Path) -> None:
    import json
    import shutil

    project = _json_block_after(DOCS / "formats.md", "## Measurement project (folder)")
    folder = tmp_path / "project"
    shutil.copytree(ROOT / "examples" / "crane-monitoring", folder)
    (folder / "project.json").write_text(json.dumps(project))
    run = _resect("measure", str(folder), "--out", str(tmp_path / "results"))
    assert run.returncode == 0, run.stderr
    assert "6 images" in run.stdout
    results = json.loads((tmp_path / "results" / "results.json").read_text())
    assert {i["epoch"] for i in results["images"]} == {"E0", "E1"}


def test_robust_md_gives_ransac_pnps_real_signature() -> None:
    import inspect

    import resect as rs

    params = inspect.signature(rs.ransac_pnp).parameters.values()
    real = ", ".join(p.name if p.default is p.empty else f"{p.name}={p.default!r}" for p in params)
    written = re.search(r"`rs\.ransac_pnp\((.*?)\)`", (DOCS / "robust.md").read_text(), re.S)
    assert written and " ".join(written.group(1).split()) == real


def _command_lines(page: Path) -> list[str]:
    """The ``resect ...`` lines of the command-line listings (indented blocks) of ``page``."""
    return [line.split("#")[0].strip() for line in page.read_text().splitlines()
            if line.startswith("    resect ")]


@pytest.mark.parametrize("page", [ROOT / "README.md", DOCS / "index.md"], ids=lambda p: p.name)
def test_command_listings_offer_only_options_the_commands_have(page: Path) -> None:
    import argparse

    from resect.cli import build_parser

    lines = _command_lines(page)
    assert len(lines) >= 3
    for line in lines:
        parsers = [build_parser()]  # the command's parser; several for ``a|b``
        for word in line.split()[1:]:
            subs = [a for a in parsers[0]._actions if isinstance(a, argparse._SubParsersAction)]
            if not subs or not all(name in subs[0].choices for name in word.split("|")):
                break
            parsers = [subs[0].choices[name] for name in word.split("|")]
        for parser in parsers:
            options = {s for a in parser._actions for s in a.option_strings}
            for option in re.findall(r"(?<![\w-])--?[a-z][\w-]*", line):
                assert option in options, f"{page.name}: {line!r} offers {option}, which {parser.prog} lacks"
