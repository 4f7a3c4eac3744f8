"""Measurement projects: reading, the crane monitoring example's displacements against the simulated ones, the
false alarm rate of stable targets, and the HTML report (parsed, and rendered in headless Chromium when present)."""

import base64
import html.parser
import io
import json
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import resect as rs
from resect import measure
from resect.measure import crane_monitoring

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "crane-monitoring"


@pytest.fixture(scope="module")
def example():
    return measure.measure(measure.read_project(EXAMPLE))


def test_chi_square_3_distribution():
    assert measure.chi2_3_quantile(0.95) == pytest.approx(7.814727903251178, rel=1e-9)
    assert measure.chi2_3_cdf(measure.chi2_3_quantile(0.5)) == pytest.approx(0.5, abs=1e-12)
    assert measure.chi2_3_cdf(0.0) == 0.0


def test_the_committed_example_is_what_the_generator_writes(tmp_path):
    crane_monitoring.synthesize_project(tmp_path)
    for name in ("project.json", "control_points.csv", "target_points.csv", "observations/E1-S2.csv"):
        assert (tmp_path / name).read_text() == (EXAMPLE / name).read_text(), name


def test_bad_projects_give_input_errors(tmp_path):
    with pytest.raises(rs.InputError, match="project.json"):
        measure.read_project(tmp_path)
    root = crane_monitoring.synthesize_project(tmp_path / "p")
    d = json.loads((root / "project.json").read_text())
    d["reference_epoch"] = "E9"
    (root / "project.json").write_text(json.dumps(d))
    with pytest.raises(rs.InputError, match="reference_epoch"):
        measure.read_project(root)
    d["reference_epoch"] = "E0"
    d["epochs"][0]["images"][0]["camera"] = "nikon"
    (root / "project.json").write_text(json.dumps(d))
    with pytest.raises(rs.InputError, match="nikon"):
        measure.read_project(root)
    d["epochs"][0]["images"][0]["camera"] = "canon-5ds"
    (root / "project.json").write_text(json.dumps(d))
    (root / "observations" / "E0-S1.csv").write_text("id,u,v\n1,10,x\n")
    with pytest.raises(rs.InputError, match="E0-S1.csv:2"):
        measure.read_project(root)


def _normalized_errors(result):
    truth = result.project.truth["displacements_mm"]
    out = []
    for d in result.displacements:
        e = d.vector - np.asarray(truth[d.epoch][d.target])
        out.append((d, float(e @ np.linalg.solve(d.covariance, e)), e / d.std))
    return out


def test_displacements_match_the_simulated_ones_within_their_precision(example):
    errors = _normalized_errors(example)
    assert len(errors) == 2 * len(example.project.target_points)
    # Each (estimated - simulated) is chi-square with 3 dof under the stated covariance.
    assert max(t for _, t, _ in errors) < 16.27  # chi2_0.999(3)
    assert max(np.abs(z).max() for _, _, z in errors) < 3.5
    mean = np.mean([t for _, t, _ in errors])
    assert 1.5 < mean < 5.0, mean
    # The largest sags (10 mm at mid-span, about 4.5 sigma) are detected.
    truth = example.project.truth["displacements_mm"]
    for d in example.displacements:
        if d.epoch == "E2" and np.linalg.norm(truth[d.epoch][d.target]) > 9.0:
            assert d.significant, d.target


def test_stable_targets_are_flagged_at_about_the_significance_level(tmp_path):
    flagged = tests = 0
    chi = []
    for seed in range(25):
        r = measure.measure(measure.read_project(crane_monitoring.synthesize_project(tmp_path / str(seed), seed)))
        truth = r.project.truth["displacements_mm"]
        for d, t, _ in _normalized_errors(r):
            chi.append(t)
            if not np.any(truth[d.epoch][d.target]):
                tests += 1
                flagged += d.significant
    rate = flagged / tests
    # 300 tests of stable targets at alpha = 0.05 (correlated within an epoch through the shared poses).
    assert 0.015 <= rate <= 0.10, rate
    assert abs(np.mean(chi) - 3.0) < 0.5, np.mean(chi)


def test_results_are_written_next_to_the_project(example, tmp_path):
    out = measure.write_results(example, tmp_path / "results")
    d = json.loads((out / "results.json").read_text())
    assert d["threshold"] == pytest.approx(7.8147, abs=1e-3)
    assert len(d["images"]) == 9 and len(d["displacements"]) == 32
    lines = (out / "displacements.csv").read_text().splitlines()
    assert lines[0].startswith("epoch,id,dX") and len(lines) == 33
    assert len((out / "poses.csv").read_text().splitlines()) == 10
    assert len((out / "points.csv").read_text().splitlines()) == 1 + 3 * 16


def test_cli_measure_and_report(tmp_path):
    from resect.cli import main

    assert main(["measure", str(EXAMPLE), "--out", str(tmp_path / "res")]) == 0
    assert (tmp_path / "res" / "displacements.csv").exists()
    assert main(["measure", str(tmp_path / "nowhere")]) == 2


def test_cli_measure_json(example, tmp_path, capsys):
    from resect.cli import main

    assert main(["measure", str(EXAMPLE), "--out", str(tmp_path / "res"), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["out"] == str(tmp_path / "res") and d["images"] == 9 and d["tested"] == 32
    assert d["threshold"] == pytest.approx(7.8147, abs=1e-3)
    want = {(x.epoch, x.target): x for x in example.displacements}
    assert {(x["epoch"], x["target"]) for x in d["displacements"]} == set(want)
    assert d["significant"] == sum(x.significant for x in example.displacements) > 0
    for x in d["displacements"]:
        w = want[x["epoch"], x["target"]]
        np.testing.assert_allclose(x["vector"], w.vector, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(x["std"], w.std, rtol=1e-12)
        assert x["significant"] == w.significant and x["statistic"] == pytest.approx(w.statistic, rel=1e-12)
    written = json.loads((tmp_path / "res" / "results.json").read_text())
    assert [(x["epoch"], x["target"], x["significant"]) for x in written["displacements"]] == \
        [(x["epoch"], x["target"], x["significant"]) for x in d["displacements"]]


@pytest.mark.parametrize("edit,message", [
    (lambda c: c.update(f_mm="long"), 'cameras.canon-5ds.f_mm: expected a number, got "long"'),
    (lambda c: c.pop("pixel_mm"), "cameras.canon-5ds.pixel_mm: missing"),
    (lambda c: c.update(f_mm=-1.0), "cameras.canon-5ds: camera focal length"),
])
def test_a_bad_camera_is_one_line_naming_its_path(tmp_path, edit, message):
    import sys

    root = crane_monitoring.synthesize_project(tmp_path / "p")
    d = json.loads((root / "project.json").read_text())
    edit(d["cameras"]["canon-5ds"])
    (root / "project.json").write_text(json.dumps(d))
    run = subprocess.run([sys.executable, "-m", "resect", "measure", str(root), "--out", str(tmp_path / "out")],
                         capture_output=True, text=True)
    assert run.returncode == 2 and run.stdout == "", run.stderr
    assert len(run.stderr.splitlines()) == 1, run.stderr
    assert run.stderr.startswith(f"resect: error: {root / 'project.json'}: {message}"), run.stderr


class _Images(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.images, self.tables, self.headings = [], 0, []
        self._in_h = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.images.append(a.get("src", ""))
        elif tag == "table":
            self.tables += 1
        self._in_h = tag in ("h1", "h2")

    def handle_data(self, data):
        if self._in_h and data.strip():
            self.headings.append(data.strip())
            self._in_h = False


@pytest.fixture(scope="module")
def report_path(example, tmp_path_factory):
    pytest.importorskip("matplotlib")
    from resect import report

    return report.write_report(example, tmp_path_factory.mktemp("report"))


def test_the_report_is_self_contained_with_every_figure(report_path):
    import matplotlib.image

    text = report_path.read_text(encoding="utf-8")
    p = _Images()
    p.feed(text)
    assert p.headings[:3] == ["crane-monitoring: deformation report", "Summary", "Scene"]
    assert {"Pose precision", "Deformation", "Image residuals"} <= set(p.headings)
    assert p.tables >= 3
    # scene + precision + 2 deformation epochs + 9 residual plots, each a PNG with content.
    assert len(p.images) == 13
    for src in p.images:
        assert src.startswith("data:image/png;base64,")
        img = matplotlib.image.imread(io.BytesIO(base64.b64decode(src.split(",", 1)[1])), format="png")
        assert img.shape[0] > 100 and img.shape[1] > 100 and img[..., :3].std() > 0.01
    assert "http://" not in text and "https://" not in text


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


@pytest.mark.skipif(_chromium() is None, reason="no Chromium on this machine")
def test_the_report_renders_in_headless_chromium(report_path, tmp_path):
    import matplotlib.image

    exe = _chromium()
    common = [exe, "--headless", "--disable-gpu", "--no-sandbox", "--hide-scrollbars",
              f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=10000"]
    url = report_path.resolve().as_uri()
    dom = subprocess.run(common + ["--dump-dom", url], capture_output=True, text=True, timeout=120).stdout
    assert 'data-images="13"' in dom and 'data-images-loaded="13"' in dom, dom[:500]
    shot = tmp_path / "shot.png"
    subprocess.run(common + [f"--screenshot={shot}", "--window-size=1200,2400", url], capture_output=True,
                   timeout=120)
    img = matplotlib.image.imread(shot)
    assert img.shape[0] >= 2000 and img[..., :3].std() > 0.05
    assert math.isfinite(float(img.mean()))
