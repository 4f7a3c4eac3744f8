import json

import pytest

from resect.cli import main


def test_bench_paper_writes_results_and_figures(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "wz"
    assert main(["bench", "paper", "wang-zhao", "--trials", "2", "--out", str(out), "--methods", "epnp"]) == 0
    report = json.loads((out / "results.json").read_text())
    assert report["trials"] == 2
    experiments = {c["experiment"] for c in report["cells"]}
    assert experiments == {"points", "noise", "tilt"}
    cell = report["cells"][0]["methods"]
    assert "epnp" in cell and "lm-from-truth" in cell
    assert cell["epnp"]["trials"] == 2
    for name in ("fig6_7_points.png", "fig8_9_noise.png", "fig10_tilt.png"):
        assert (out / name).stat().st_size > 10_000
    assert "correct poses" in capsys.readouterr().out


def test_bench_rejects_bad_arguments(capsys):
    assert main(["bench", "paper", "wang-zhao", "--trials", "0"]) == 2
    assert main(["bench", "paper", "wang-zhao", "--methods", "nope"]) == 2


def test_bench_chen_chang_quick(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "cc"
    assert main(["bench", "paper", "chen-chang", "--quick", "--trials", "1", "--out", str(out), "--no-peers",
                 "--stages", "rotation,k,noise"]) == 0
    report = json.loads((out / "results.json").read_text())
    assert {c["experiment"] for c in report["cells"]} == {"rotation", "k", "noise"}
    noise = next(c for c in report["cells"] if c["experiment"] == "noise")
    assert {"auto", "chen-chang", "angular-from-truth"} <= set(noise["methods"])
    for name in ("fig5_rotation.png", "fig6_7c_k.png", "fig7_noise.png"):
        assert (out / name).stat().st_size > 10_000
    assert "success rate" in capsys.readouterr().out
    assert "median rotation error" in (out / "tables.md").read_text()
    assert main(["bench", "paper", "chen-chang", "--stages", "nope", "--out", str(out)]) == 2


def test_bench_chen_chang_stereo_quick(tmp_path):
    """Section 6 in quick mode: exact without noise, and errors within what the image noise allows."""
    import importlib.util

    import numpy as np

    import resect as rs
    from resect.bench import chen_chang_stereo as cs

    out = tmp_path / "cc6"
    assert main(["bench", "paper", "chen-chang", "--quick", "--stages", "stereo", "--out", str(out)]) == 0
    report = json.loads((out / "stereo.json").read_text())
    assert "Section 6 in simulation" in (out / "tables.md").read_text()
    if importlib.util.find_spec("matplotlib"):
        assert (out / "section6_matching_curves.png").stat().st_size > 10_000
    exps = report["experiments"]
    assert [(e["slant_deg"], e["sigma_px"]) for e in exps] == [(0, 0), (0, 0.5), (10, 0), (10, 0.5)]
    # the device's angular size of a pixel, and the triangulation's depth error it gives at the farthest corner
    dev = rs.CatadioptricDevice(cs.FOCAL_PX)
    d = dev.true_rays([[100.0, 0.0], [101.0, 0.0]]).directions
    rad_per_px = np.arccos(np.clip(d[0] @ d[1], -1, 1))
    for e in exps:
        angles = np.array(e["right_angles"]["first_trial"])
        ratios = e["length_ratios"]
        dist = np.array(e["curve_distances_px"]["median"])
        if e["sigma_px"] == 0:
            assert max(e["pose_median_rotation_error_deg"]) < 1e-5
            assert np.all(np.abs(angles - 90) < 1e-3)
            assert max(ratios["median_relative_error"]) < 1e-4
            assert np.all(dist < 0.01)
        else:
            depth_err = 300.0**2 * rad_per_px * e["sigma_px"] / cs.BASELINE
            angle_sd = np.degrees(np.sqrt(2) * depth_err / 50.0)  # arms are at least 50 cm
            assert np.all(np.abs(angles - 90) < 4 * angle_sd)
            assert np.all(np.abs(np.array(e["right_angles_median_abs_error_deg"])) > 1e-3)
            assert max(e["pose_median_rotation_error_deg"]) < 10 * np.degrees(rad_per_px * e["sigma_px"])
            # a corresponding pixel is off its matching curve by the noise of two images, not more
            assert np.all(dist < 3 * np.sqrt(2) * e["sigma_px"])
            assert np.all(dist > 0.01)


def test_per_device_comparison_with_poselib():
    """A device of the (n = 4, S = 1 deg) cell where PoseLib stops in a wrong minimum and auto does not."""
    import numpy as np

    pytest.importorskip("poselib")
    import resect as rs
    from resect.bench import chen_chang, chen_chang_devices, peers

    index = chen_chang.cells(500).index(("noise", 1.0, 4, 50.0, 1.0, 100))
    scene = rs.sim.chen_chang_scene(n_rays=4, w_deg=50.0, s_deg=1.0, seed=20040701 + 100_003 * index + 109)
    rec = chen_chang_devices.compare_device(scene, peers.poselib_generalized(np.radians(3.0)))
    assert rec["rot_deg"]["auto"] < 1 < rec["rot_deg"]["poselib"]
    assert rec["auto_to_reference_deg"] < 1e-5 and rec["poselib_refined_to_auto_deg"] < 1e-5
    assert rec["auto"]["angles2"] < rec["poselib"]["angles2"] and rec["auto"]["tangents2"] < rec["poselib"]["tangents2"]


def test_bench_speed_smoke(tmp_path):
    pytest.importorskip("matplotlib")
    from resect.bench import speed
    from resect.cli import build_parser

    report = speed.run(out_dir=tmp_path, progress=False, smoke=True)
    saved = json.loads((tmp_path / "results.json").read_text())
    assert [row["n"] for row in saved["pnp"]] == list(speed.PNP_NS)
    for row in saved["pnp"]:
        assert row["times_us"]["resect-auto"] > 0 and row["mean_att_deg"]["resect-auto"] < 5.0
    assert [row["n"] for row in saved["pnp_coplanar"]] == list(speed.PNP_COPLANAR_NS)
    for row in saved["pnp_coplanar"]:
        assert row["times_us"]["resect-auto"] > 0 and row["mean_att_deg"]["resect-auto"] < 5.0
    assert saved["p3p"]["times_us"]["resect-p3p"] > 0
    assert saved["ransac"]["recall"]["resect-ransac"] > 0.95
    assert saved["gpnp"]["mean_att_deg"]["resect-gpnp-auto"] < 5.0
    assert set(saved["scaling"]["us_per_point"]) == {"10", "100"}
    assert (tmp_path / "speed.png").stat().st_size > 10_000
    text = speed.table(report)
    assert "solve_pnp auto" in text and "coplanar points" in text and "ransac" in text and "target" in text
    args = build_parser().parse_args(["bench", "speed", "--quick", "--out", str(tmp_path)])
    assert args.quick and args.func.__name__ == "_cmd_bench_speed"


def test_bench_unproject_smoke(tmp_path):
    pytest.importorskip("cv2")
    from resect.bench import speed
    from resect.cli import build_parser

    report = speed.run_unproject(out_dir=tmp_path, progress=False, smoke=True)
    saved = json.loads((tmp_path / "unproject.json").read_text())
    with_opencv = {"opencv-5", "opencv-8", "opencv-12", "opencv-14", "SIMPLE_RADIAL", "RADIAL", "OPENCV",
                   "OPENCV_FISHEYE"}
    assert {row["camera"] for row in saved["unproject"]} == with_opencv | set(speed._PYCOLMAP_ONLY)
    try:
        import pycolmap  # noqa: F401
        colmap_peer = {"pycolmap"}
    except ImportError:
        colmap_peer = set()
    for row in saved["unproject"]:
        peers = {"opencv-default", "opencv-accurate"} if row["camera"] in with_opencv else colmap_peer
        assert row["n"] in speed.UNPROJECT_NS and set(row["ratio"]) == peers
        # ours round-trips to 1e-10 px; the peers (OpenCV at its accurate criteria, pycolmap's Newton to its own
        # tolerance) to well below a thousandth of a pixel
        assert row["round_trip_px"]["resect"]["max"] < 1e-10, row
        for peer in peers - {"opencv-default"}:
            assert row["round_trip_px"][peer]["max"] < 1e-6, row
    for row in saved["pnp_distorted"]:
        att = row["mean_att_deg"]
        assert row["ratio"] > 0 and abs(att["resect-auto"] - att["opencv-sqpnp+lm"]) < 1e-3, row
    text = speed.unproject_table(report)
    assert "SIMPLE_RADIAL" in text and "target" in text
    args = build_parser().parse_args(["bench", "unproject", "--quick", "--out", str(tmp_path)])
    assert args.quick and args.func.__name__ == "_cmd_bench_unproject"
