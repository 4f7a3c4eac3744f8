import json
import subprocess
import sys

import numpy as np
import pytest

import resect as rs
from common import crane_file
from resect.cli import main


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert rs.__version__ in capsys.readouterr().out


def test_solve_prints_every_convention_and_residuals(capsys):
    assert main(["solve", crane_file("coplanar")]) == 0
    out = capsys.readouterr().out
    for word in ("alpha beta gamma", "omega phi kappa", "quaternion", "rvec", "residuals", "point      4",
                 "verdict"):
        assert word in out


def test_solve_prints_the_verdict_and_its_warnings(tmp_path, capsys):
    problem = json.loads(open(crane_file()).read())
    problem["image_points"][0] = [p + 400.0 for p in problem["image_points"][0]]
    path = tmp_path / "outlier.json"
    path.write_text(json.dumps(problem))
    assert main(["solve", str(path)]) == 0
    out = capsys.readouterr().out
    assert "NOT trusted" in out and "warning:" in out
    assert main(["solve", str(path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["trusted"] is False and d["warnings"]


def test_solve_json_matches_the_truth():
    problem = rs.io.read_problem(crane_file())
    result = subprocess.run([sys.executable, "-m", "resect", "solve", crane_file(), "--json", "--method", "epnp"],
                            capture_output=True, text=True, check=True)
    d = json.loads(result.stdout)
    assert d["method"] == "epnp"
    assert np.linalg.norm(np.array(d["center"]) - problem.pose_true.center) < 500.0  # mm, at 58 m with 0.5 px
    assert len(d["residuals_px"]) == 4 and d["point_ids"] == ["1", "3", "5", "6"]


@pytest.mark.parametrize("content,message", [
    ("{not json", "not valid JSON"),
    ('{"camera": {"model": "PINHOLE", "params": [800, 320, 240, 1], "width": 640, "height": 480}}', "object_points"),
    ('{"camera": {"model": "PINHOLE", "params": [800, 800, 320, 240], "width": 640, "height": 480},'
     ' "object_points": [[0, 0], [1, 1]], "image_points": [[0, 0], [1, 1]]}', r"shape \(2, 2\)"),
    ('{"camera": {"model": "PINHOLE", "params": [800, 800, 320, 240], "width": 640, "height": 480},'
     ' "object_points": [[0, 0, 5], [1, 0, 5], [0, 1, 5], [1, 1, 5.5]], "image_points": [[0, 0], [1, 1], [2, 2]]}',
     "image points per object point|has 3"),
])
def test_bad_input_exits_2_with_a_message_and_no_traceback(tmp_path, content, message):
    path = tmp_path / "p.json"
    path.write_text(content)
    result = subprocess.run([sys.executable, "-m", "resect", "solve", str(path)], capture_output=True, text=True)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    import re

    assert re.search(message, result.stderr), result.stderr


def test_missing_file_exits_2(tmp_path):
    result = subprocess.run([sys.executable, "-m", "resect", "solve", str(tmp_path / "nope.json")],
                            capture_output=True, text=True)
    assert result.returncode == 2 and "cannot read" in result.stderr


def test_demo_prints_both_point_sets():
    result = subprocess.run([sys.executable, "-m", "resect", "demo"], capture_output=True, text=True, check=True)
    assert "coplanar control points 1, 2, 3, 4" in result.stdout
    assert "noncoplanar control points 1, 3, 5, 6" in result.stdout
    assert "LM from truth" in result.stdout
