"""``resect bench real``: a small run on the real colmap-boxes model, through the CLI and through the Python
function, with the values that can go wrong checked (accuracy against COLMAP, rates, refusals, timing ratios)."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from resect.bench import peers, real
from resect.camera import Camera
from resect.cli import main

MODEL = Path(__file__).parent / "data" / "colmap-boxes"
PEERS = ("opencv-sqpnp+lm", "opencv-usac", "poselib-ransac")


def _rate(v):
    return v is None or 0.0 <= v <= 1.0


def _check_report(report, images):
    assert report["model"] == "colmap-boxes" and report["images"] == images
    assert isinstance(report["cpu"]["avx2"], bool) and isinstance(report["cpu"]["avx512"], list)
    full = report["full"]["summary"]
    for name in ("resect-auto", "resect-ransac", *PEERS):
        assert full[name]["images"] == images
        assert full[name]["solved"] + full[name]["refused"] + full[name]["failed"] == images
    # refusals are counted (the goal is none); every image resect does solve agrees with COLMAP's pose
    assert isinstance(full["resect-auto"]["refused"], int)
    if full["resect-auto"]["solved"]:
        assert full["resect-auto"]["median_rotation_deg"] < 0.01
    assert full["resect-ransac"]["refused"] == 0 and full["resect-ransac"]["median_rotation_deg"] < 0.01
    assert report["full"]["distinct_summary"]["resect-auto"]["median_rotation_deg"] < 0.01
    for name in PEERS:
        assert full[name]["solved"] == images and full[name]["median_rotation_deg"] < 0.1
        assert full[name]["median_centre_depth"] < 1e-3
    for pair in ("resect-ransac / opencv-usac", "resect-ransac / poselib-ransac"):
        ratio = report["full"]["ratios"][pair]["ratio"]
        assert report["full"]["ratios"][pair]["problems"] == images and 0 < ratio["min"] <= ratio["max"] < math.inf

    by_n = report["subsets"]["by_n"]
    assert set(by_n) == {"4", "6", "10"}
    assert report["subsets"]["flag"] in ("ambiguous", "not trusted")
    for n, methods in by_n.items():
        assert {"resect-auto", "resect-sqpnp", "resect-epnp", "opencv-sqpnp+lm", "opencv-epnp+lm",
                "poselib-ransac", real.REFERENCE} <= set(methods)
        for name, s in methods.items():
            assert s["trials"] == images * report["settings"]["subsets"]
            assert _rate(s["bad_rate"]) and _rate(s["bad_flagged"]) and _rate(s["good_flagged"])
            assert 0 <= s["refused"] + s["failed"] <= s["bad"] <= s["trials"]
        # the reference is LM on the subset from COLMAP's pose: other methods that find its minimum agree with it
        assert methods["resect-auto"]["median_to_reference_deg"] < 1e-3
        assert methods[real.REFERENCE]["median_to_reference_deg"] == 0.0
        assert methods["resect-auto"]["bad_with_pose"] + methods["resect-auto"]["good_poses"] \
            + methods["resect-auto"]["refused"] + methods["resect-auto"]["failed"] == methods["resect-auto"]["trials"]
    # ten points of a real image give the attitude to well under 5 deg
    assert by_n["10"][real.REFERENCE]["bad_rate"] <= 0.2

    summary = report["outliers"]["summary"]
    assert set(summary) == {"0.3", "0.5", "0.7"}
    for rate, s in summary.items():
        for name in ("resect-ransac", "opencv-usac", "poselib-ransac"):
            m = s["methods"][name]
            assert m["problems"] == images and _rate(m["success_rate"]) and m["median_us"] > 0
        assert s["methods"]["resect-ransac"]["success_rate"] == 1.0
        assert s["methods"]["resect-ransac"]["median_rotation_deg"] < 0.2


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("real")
    code = main(["bench", "real", str(MODEL), "--quick", "--images", "2", "--subsets", "6", "--seed", "3",
                 "--out", str(out), "--quiet"])
    return code, out


def test_cli_writes_the_tables_and_the_json(cli_run, capsys):
    code, out = cli_run
    assert code == 0
    report = json.loads((out / "results.json").read_text())
    _check_report(report, 2)
    assert report["settings"] == {"subsets": 6, "outlier_draws": 1, "timing_reps": 3, "seed": 3,
                                  "max_images": 2, "quick": True}
    md = (out / "tables.md").read_text()
    for heading in ("## Full n", "## Timing", "## Subsets of distinct 3D points", "flag themselves",
                    "## Injected outliers"):
        assert heading in md
    assert "| resect-ransac / poselib-ransac |" in md.replace("| full n, all rows ", "")


def test_python_function_matches_the_protocol(tmp_path):
    settings = real.settings_for(quick=True, subsets=4, seed=1, max_images=3)
    report = real.run(MODEL, out_dir=tmp_path, settings=settings, progress=False)
    _check_report(report, 3)
    assert json.loads((tmp_path / "results.json").read_text())["settings"]["max_images"] == 3
    # the same seed draws the same subsets and outliers
    again = real.run(MODEL, out_dir=tmp_path / "again", settings=settings, progress=False)
    for n in ("4", "6", "10"):
        assert again["subsets"]["by_n"][n]["resect-auto"]["median_rotation_deg"] == \
            report["subsets"]["by_n"][n]["resect-auto"]["median_rotation_deg"]


def test_bad_arguments_exit_2(tmp_path):
    assert main(["bench", "real", str(MODEL), "--subsets", "0", "--out", str(tmp_path)]) == 2
    assert main(["bench", "real", str(MODEL), "--images", "0", "--out", str(tmp_path)]) == 2
    assert main(["bench", "real", str(tmp_path / "missing"), "--out", str(tmp_path)]) == 2


def test_pure_parts():
    rng = np.random.default_rng(0)
    obj = np.array([[0.0, 0, 5], [1, 0, 5], [0.0, 0, 5], [0, 1, 6], [1, 0, 5]])
    assert real.distinct_rows(obj).tolist() == [0, 1, 3]
    subsets = real.draw_subsets(rng, np.array([0, 1, 3, 7]), 3, 50)
    assert subsets.shape == (50, 3) and all(len(set(s)) == 3 for s in subsets.tolist())
    img = np.zeros((10, 2))
    out, mask = real.inject_outliers(rng, img, 0.3, 640, 480)
    assert mask.sum() == 3 and np.all(out[~mask] == 0) and np.all(out[mask] >= -0.5)
    assert np.all(out[mask][:, 0] <= 639.5) and np.all(out[mask][:, 1] <= 479.5)
    assert real.spread([3.0, 1.0, 2.0]) == {"median": 2.0, "min": 1.0, "max": 3.0} and real.spread([]) is None
    flags = real.cpu_features()
    assert set(flags) == {"model", "cpus", "avx2", "fma", "avx512"}


def test_peer_camera_forms():
    """A SIMPLE_RADIAL camera (f, cx, cy, k; resect's pixel convention) -> K and dist [k, 0, 0, 0, 0] for OpenCV and
    the same model for PoseLib; RADIAL and OPENCV likewise; a fisheye camera has no OpenCV form, skew none at all."""
    K = np.array([[700.0, 0, 319.5], [0, 700.0, 239.5], [0, 0, 1]])
    simple_radial = Camera.opencv(K, [-0.01, 0, 0, 0], 640, 480)
    K_cv, dist = peers.opencv_camera(simple_radial)
    assert np.array_equal(K_cv, K) and dist.tolist() == [-0.01, 0, 0, 0, 0]
    assert peers.poselib_camera(simple_radial) == {"model": "SIMPLE_RADIAL", "width": 640, "height": 480,
                                                   "params": [700.0, 319.5, 239.5, -0.01]}
    radial = Camera.opencv(K, [-0.01, 0.002, 0, 0], 640, 480)
    assert peers.opencv_camera(radial)[1].tolist() == [-0.01, 0.002, 0, 0, 0]
    assert peers.colmap_camera(radial) == ("RADIAL", [700.0, 319.5, 239.5, -0.01, 0.002])
    K2 = np.array([[700.0, 0, 319.5], [0, 710.0, 239.5], [0, 0, 1]])
    opencv = Camera.opencv(K2, [-0.01, 0.002, 1e-4, -2e-4], 640, 480)
    assert peers.opencv_camera(opencv)[1].tolist() == [-0.01, 0.002, 1e-4, -2e-4, 0]
    assert peers.colmap_camera(opencv) == ("OPENCV", [700.0, 710.0, 319.5, 239.5, -0.01, 0.002, 1e-4, -2e-4])
    rational = Camera.opencv(K2, [-0.01, 0.002, 0, 0, 0, 0.1, 0, 0], 640, 480)
    assert len(peers.opencv_camera(rational)[1]) == 8 and peers.colmap_camera(rational)[0] == "FULL_OPENCV"
    fisheye = Camera.fisheye(K, [0.01, 0, 0, 0], 640, 480)
    assert peers.opencv_camera(fisheye) is None and peers.colmap_camera(fisheye)[0] == "OPENCV_FISHEYE"
    assert peers.opencv_camera(Camera.pinhole(700, 700, 320, 240, skew=1.0)) is None
    assert peers.colmap_camera(Camera.pinhole(700, 700, 320, 240, skew=1.0)) is None
    assert peers.colmap_camera(Camera.pinhole(700, 700, 320, 240)) == ("SIMPLE_PINHOLE", [700.0, 320.0, 240.0])


def test_a_missing_peer_is_said_and_its_columns_left_out(monkeypatch, tmp_path):
    monkeypatch.setattr(real, "_installed", lambda module: module != "poselib")
    images = real.read_model(MODEL)[:1]
    assert any("PoseLib is not installed" in note for note in real.peer_notes(images))
    assert "poselib-ransac" not in real.full_methods(images[0], 0)
    report = real.run(MODEL, out_dir=tmp_path, settings=real.settings_for(quick=True, subsets=2, max_images=1),
                      progress=False)
    assert "poselib-ransac" not in report["full"]["summary"]
    assert "Note: PoseLib is not installed" in (tmp_path / "tables.md").read_text()
