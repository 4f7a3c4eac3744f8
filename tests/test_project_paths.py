"""Measurement project files stay inside the project: every path of project.json resolves inside the folder and
names a regular UTF-8 file within the size limits; errors name the file (and line) and never repeat its content.
Each case runs ``resect measure`` in a subprocess with a timeout, so a FIFO that would block fails the test instead
of hanging it."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import resect as rs
from common import ROOT
from resect.measure import files

EXAMPLE = ROOT / "examples" / "crane-monitoring"
#: Subprocesses import the package under test, not an installed one.
ENV = {**os.environ, "PYTHONPATH": str(Path(rs.__file__).resolve().parents[1])}
PASSWD = Path("/etc/passwd")


@pytest.fixture
def project(tmp_path):
    root = tmp_path / "project"
    shutil.copytree(EXAMPLE, root, ignore=shutil.ignore_patterns("results", "report"))
    return root


def _set(root: Path, **entries) -> None:
    """Replace entries of project.json: ``control_points=...`` or ``observations=...`` (the first image's)."""
    d = json.loads((root / "project.json").read_text())
    for key, value in entries.items():
        if key == "observations":
            d["epochs"][0]["images"][0]["observations"] = value
        else:
            d[key] = value
    (root / "project.json").write_text(json.dumps(d))


def _measure(root: Path, command: str = "measure") -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "resect", command, str(root), "--out", str(root.parent / "out")],
                          capture_output=True, text=True, env=ENV, timeout=60)


def _traversal(root):
    _set(root, control_points="../../../../../../../../etc/passwd")
    return "control_points ../../../../../../../../etc/passwd is outside the project folder"


def _absolute(root):
    _set(root, control_points="/etc/passwd")
    return "control_points /etc/passwd is outside the project folder"


def _symlink_outside(root):
    (root / "observations" / "link.csv").symlink_to(PASSWD)
    _set(root, observations="observations/link.csv")
    return "observations/link.csv is outside the project folder"


def _symlinked_project_json(root):
    (root / "project.json").unlink()
    (root / "project.json").symlink_to(PASSWD)
    return "project.json project.json is outside the project folder"


def _fifo(root):
    os.mkfifo(root / "observations" / "pipe.csv")
    _set(root, observations="observations/pipe.csv")
    return "observations/pipe.csv: a FIFO, not a regular file"


def _dev_zero(root):
    _set(root, target_points="/dev/zero")
    return "target_points /dev/zero is outside the project folder"


def _symlink_to_dev_zero(root):
    (root / "zero.csv").symlink_to("/dev/zero")
    _set(root, target_points="zero.csv")
    return "target_points zero.csv is outside the project folder"


def _directory(root):
    _set(root, control_points="observations")
    return "observations: a directory, not a regular file"


def _oversized(root):
    with open(root / "big.csv", "wb") as f:
        f.truncate(files.MAX_FILE_BYTES + 1)  # sparse: no disk used
    _set(root, control_points="big.csv")
    return f"big.csv: {files.MAX_FILE_BYTES + 1} bytes, over the limit"


def _long_field(root):
    (root / "long.csv").write_text("id,x,y,z\n1,0,0,0\n" + "2" * (files.MAX_FIELD_CHARS + 1) + ",1,2,3\n")
    _set(root, control_points="long.csv")
    return f"long.csv:3: a field over the limit of {files.MAX_FIELD_CHARS} characters"


def _not_utf8(root):
    (root / "latin1.csv").write_bytes(b"id,x,y,z\n1,0,0,0\n\xe9t\xe9,1,2,3\n")
    _set(root, control_points="latin1.csv")
    return "latin1.csv:3: not UTF-8 text"


def _passwd_copied_in(root):
    shutil.copyfile(PASSWD, root / "passwd.csv")
    _set(root, control_points="passwd.csv")
    return "passwd.csv:1: the header line must name the columns id, x, y, z"


def _passwd_as_rows(root):
    (root / "rows.csv").write_text("id,x,y,z\n" + PASSWD.read_text().splitlines()[0] + "\n")
    _set(root, control_points="rows.csv")
    return "rows.csv:2: expected 4 columns (as the header), got 1"


def _not_a_number(root):
    (root / "observations" / "E0-S1.csv").write_text("id,u,v\n1,10,root:x\n")
    return "observations/E0-S1.csv:2: column v is not a number"


def _not_a_path(root):
    _set(root, control_points=["control_points.csv"])
    return "control_points must be a path relative to the project folder"


REFUSED = [("traversal", _traversal), ("absolute", _absolute), ("symlink-outside", _symlink_outside),
           ("symlinked-project-json", _symlinked_project_json), ("fifo", _fifo), ("dev-zero", _dev_zero),
           ("symlink-to-dev-zero", _symlink_to_dev_zero), ("directory", _directory), ("oversized", _oversized),
           ("long-field", _long_field), ("not-utf8", _not_utf8), ("passwd-copied-in", _passwd_copied_in),
           ("passwd-as-rows", _passwd_as_rows), ("not-a-number", _not_a_number), ("not-a-path", _not_a_path)]


@pytest.mark.parametrize("command", ["measure", "report"])
@pytest.mark.parametrize("name,make", REFUSED, ids=[r[0] for r in REFUSED])
def test_refused_with_one_line_naming_the_file(project, name, make, command):
    words = make(project)
    result = _measure(project, command)
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    assert words in lines[0], lines[0]
    assert "root:" not in result.stdout + result.stderr
    assert not (project.parent / "out").exists()


def test_a_csv_with_a_byte_order_mark_is_read(project):
    for rel in ("control_points.csv", "observations/E0-S1.csv"):
        path = project / rel
        path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    result = _measure(project)
    assert result.returncode == 0, result.stderr
    want = rs.measure.measure(rs.measure.read_project(EXAMPLE))
    got = json.loads((project.parent / "out" / "results.json").read_text())
    assert len(got["images"]) == len(want.images)
    assert got["images"][0]["control_ids"] == want.images[0].control_ids


def test_a_path_inside_through_dot_dot_and_symlinks_is_accepted(project):
    (project / "data").mkdir()
    shutil.move(project / "control_points.csv", project / "data" / "control.csv")
    (project / "control_link.csv").symlink_to(project / "data" / "control.csv")
    _set(project, control_points="observations/../control_link.csv")
    assert _measure(project).returncode == 0


def test_the_csv_field_limit_is_restored(project):
    before = __import__("csv").field_size_limit()
    rs.measure.read_project(project)
    assert __import__("csv").field_size_limit() == before
