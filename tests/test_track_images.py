"""Marker tracking from images: rendered sequences through ``resect track`` and ``resect.track``, against the poses
they were rendered at; marker map errors; missing inputs."""

from __future__ import annotations

import csv
import json
import sys

import numpy as np
import pytest

import resect as rs
from resect.cli import build_parser, main

cv2 = pytest.importorskip("cv2")

from resect.track import _opencv  # noqa: E402
from resect.track.markers import (marker_corners, marker_map_from_dict, marker_map_to_dict,  # noqa: E402
                                  read_marker_map, write_marker_map)
from resect.track.pipeline import CSV_COLUMNS, track_images  # noqa: E402
from resect.track.render import RenderSettings, render_sequence  # noqa: E402
from resect.track.video import write_images, write_video  # noqa: E402

#: The tolerances of a pose from one frame's corners (the per-frame path; a smoothed sequence does better): the
#: attitude error (deg) of every frame and the camera centre's error as a share of its distance to the object.
MAX_ATTITUDE_DEG = 1.5
MAX_CENTRE_SHARE = 0.02
#: The median attitude error (deg) over a sequence.
MEDIAN_ATTITUDE_DEG = 0.3

SINGLE = {"dictionary": "DICT_4X4_50", "markers": [{"id": 3, "size": 0.1}]}
BOARD = {"dictionary": "DICT_4X4_50", "units": "m", "markers": [
    {"id": 1, "size": 0.08, "t": [-0.06, 0.06, 0.0]},
    {"id": 2, "size": 0.08, "t": [0.06, 0.06, 0.0]},
    {"id": 5, "size": 0.08, "t": [-0.06, -0.06, 0.0]},
    {"id": 7, "size": 0.08, "rvec": [0.0, 0.0, 0.5], "t": [0.06, -0.06, 0.0]},
]}


@pytest.fixture(scope="module")
def single():
    return render_sequence(marker_map_from_dict(SINGLE), 16, seed=11)


@pytest.fixture(scope="module")
def board():
    return render_sequence(marker_map_from_dict(BOARD), 16, seed=12, settings=RenderSettings(occlusion_rate=0.5))


def _write_inputs(tmp_path, seq, marker_dict):
    (tmp_path / "map.json").write_text(json.dumps(marker_dict))
    (tmp_path / "cam.json").write_text(json.dumps(seq.camera.to_dict()))
    return str(tmp_path / "map.json"), str(tmp_path / "cam.json")


def _read_csv(path):
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        return reader.fieldnames, list(reader)


def _pose_of_row(row):
    if not row["rvec_x"]:
        return None
    return rs.Pose.from_rvec([float(row[f"rvec_{a}"]) for a in "xyz"], [float(row[f"t_{a}"]) for a in "xyz"])


def _assert_close(poses, truth, max_deg=MAX_ATTITUDE_DEG, max_share=MAX_CENTRE_SHARE, median_deg=MEDIAN_ATTITUDE_DEG):
    assert len(poses) == len(truth)
    att = []
    for i, (pose, true) in enumerate(zip(poses, truth)):
        assert pose is not None, f"frame {i} has no pose"
        att.append(rs.metrics.attitude_error_deg(true.R, pose.R))
        share = np.linalg.norm(pose.center - true.center) / np.linalg.norm(true.center)
        assert att[-1] < max_deg and share < max_share, (i, att[-1], share)
    assert np.median(att) < median_deg


def test_single_marker_through_the_cli(tmp_path, single, capsys):
    markers, camera = _write_inputs(tmp_path, single, SINGLE)
    write_images(single.frames, tmp_path / "frames")
    out = tmp_path / "poses.csv"
    assert main(["track", str(tmp_path / "frames"), "--markers", markers, "--camera", camera, "--out", str(out),
                 "--overlay", str(tmp_path / "overlay"), "--quiet"]) == 0
    assert f"{len(single.frames)} of {len(single.frames)} frames with a pose" in capsys.readouterr().out
    columns, rows = _read_csv(out)
    assert tuple(columns) == CSV_COLUMNS
    assert [int(r["frame"]) for r in rows] == list(range(len(single.frames)))
    assert all(r["markers"] == "1" and r["points"] == "4" and r["marker_ids"] == "3" for r in rows)
    assert all(r["time_s"] == "" for r in rows)  # images carry no time
    assert all(r[k] in ("0", "1") for r in rows for k in ("converged", "ambiguous", "fit_ok", "trusted"))
    _assert_close([_pose_of_row(r) for r in rows], single.poses)
    for r in rows:  # the centre column is the pose's centre
        pose = _pose_of_row(r)
        assert np.allclose([float(r[f"center_{a}"]) for a in "xyz"], pose.center, atol=1e-8)
    overlays = sorted((tmp_path / "overlay").glob("*.png"))
    assert len(overlays) == len(single.frames)
    drawn = cv2.imread(str(overlays[0]))
    assert drawn.shape == (*single.frames[0].shape, 3)
    # the axes are drawn in colour on the gray frame
    assert np.any(np.abs(drawn[:, :, 2].astype(int) - drawn[:, :, 1].astype(int)) > 100)


def test_several_markers_with_occlusions_in_python(board):
    # a block over a corner mostly hides the marker; where the marker is still found, the covered corner can be
    # pixels off: RANSAC sets it aside
    tracked = track_images(board.frames, board.marker_map, board.camera, "offline", ransac=True)
    _assert_close([t.pose for t in tracked], board.poses)
    occluded = [i for i, o in enumerate(board.occluded) if o]
    assert occluded, "the sequence should have occluded frames"
    hidden = [board.occluded[i][0] not in tracked[i].detection.marker_ids for i in occluded]
    assert sum(hidden) >= len(occluded) / 2
    for t, visible in zip(tracked, board.visible):
        assert set(t.detection.marker_ids) <= set(visible)
        assert t.detection.n_points == 4 * t.detection.n_markers


def test_a_pose_off_by_a_covered_corner_is_not_trusted(board):
    tracked = track_images(board.frames, board.marker_map, board.camera, "frame")
    trusted = [(t.pose, true) for t, true in zip(tracked, board.poses) if t.pose is not None and t.pose.trusted]
    assert len(trusted) >= len(tracked) - sum(bool(o) for o in board.occluded)
    _assert_close([p for p, _ in trusted], [true for _, true in trusted])


def test_several_markers_from_a_video_through_the_cli(tmp_path, board, capsys):
    markers, camera = _write_inputs(tmp_path, board, BOARD)
    video = write_video(board.frames, tmp_path / "board.avi", fps=25.0)
    out, overlay = tmp_path / "poses.csv", tmp_path / "overlay.avi"
    assert main(["track", str(video), "--markers", markers, "--camera", camera, "--out", str(out),
                 "--overlay", str(overlay), "--mode", "online", "--ransac", "--quiet"]) == 0
    capsys.readouterr()
    _, rows = _read_csv(out)
    assert len(rows) == len(board.frames)
    assert [float(r["time_s"]) for r in rows] == pytest.approx(np.arange(len(rows)) / 25.0)
    # the rendered camera orbits the board in 16 frames (up to 16 deg a frame): the online tracker starts from a
    # smooth video's motion and learns this one's as it goes, so its first frames trail the per-frame poses
    _assert_close([_pose_of_row(r) for r in rows], board.poses, max_deg=2.5, max_share=0.03, median_deg=1.5)
    assert all(int(r["markers"]) <= len(v) for r, v in zip(rows, board.visible))
    capture = cv2.VideoCapture(str(overlay))
    assert capture.isOpened() and int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) == len(board.frames)
    capture.release()


def test_the_frame_mode_and_ransac_give_a_pose_per_frame(tmp_path, board, capsys):
    markers, camera = _write_inputs(tmp_path, board, BOARD)
    write_images(board.frames[:6], tmp_path / "frames")
    out = tmp_path / "poses.csv"
    assert main(["track", str(tmp_path / "frames" / "frame_*.png"), "--markers", markers, "--camera", camera,
                 "--out", str(out), "--mode", "frame", "--ransac", "--sigma-px", "0.5", "--json", "--quiet"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["frames"] == summary["posed"] == 6 and summary["mode"] == "frame"
    _, rows = _read_csv(out)
    _assert_close([_pose_of_row(r) for r in rows], board.poses[:6])


def test_a_frame_without_markers_has_empty_pose_cells(tmp_path, single, capsys):
    markers, camera = _write_inputs(tmp_path, single, SINGLE)
    frames = [single.frames[0], np.full_like(single.frames[0], 128), single.frames[2]]
    write_images(frames, tmp_path / "frames")
    out = tmp_path / "poses.csv"
    assert main(["track", str(tmp_path / "frames"), "--markers", markers, "--camera", camera, "--out", str(out),
                 "--mode", "frame", "--quiet"]) == 0
    _, rows = _read_csv(out)
    assert rows[1]["markers"] == "0" and rows[1]["points"] == "0"
    assert all(rows[1][c] == "" for c in CSV_COLUMNS[5:])
    assert rows[0]["rvec_x"] and rows[2]["rvec_x"]


def test_a_charuco_board_gives_its_corners():
    board_map = marker_map_from_dict({"charuco": {"squares_x": 5, "squares_y": 4, "square_length": 0.04,
                                                  "marker_length": 0.03, "dictionary": "DICT_5X5_100"}})
    seq = render_sequence(board_map, 4, seed=5, max_tilt_deg=35.0)
    tracked = track_images(seq.frames, board_map, seq.camera, "frame")
    assert all(t.detection.n_points == 12 and not t.detection.marker_ids for t in tracked)
    _assert_close([t.pose for t in tracked], seq.poses)


def test_an_apriltag_is_tracked():
    tag_map = marker_map_from_dict({"dictionary": "DICT_APRILTAG_36h11", "markers": [{"id": 7, "size": 0.1}]})
    seq = render_sequence(tag_map, 6, seed=6)
    tracked = track_images(seq.frames, tag_map, seq.camera, "offline")
    assert all(tuple(t.detection.marker_ids) == (7,) for t in tracked)
    _assert_close([t.pose for t in tracked], seq.poses)


def test_marker_corners_in_opencvs_order():
    # top-left, top-right, bottom-right, bottom-left with y up, as cv2.SOLVEPNP_IPPE_SQUARE takes them
    assert marker_corners(2.0).tolist() == [[-1, 1, 0], [1, 1, 0], [1, -1, 0], [-1, -1, 0]]
    m = marker_map_from_dict(BOARD)
    assert np.allclose(m.marker(1).corners[0], [-0.1, 0.1, 0.0])
    assert m.marker(4) is None


def test_a_marker_map_round_trips(tmp_path):
    m = marker_map_from_dict(BOARD)
    path = tmp_path / "map.json"
    write_marker_map(m, path)
    again = read_marker_map(path)
    assert again.ids == m.ids and again.units == "m"
    assert np.allclose(again.points, m.points, atol=1e-12)
    assert marker_map_to_dict(again)["dictionary"] == "DICT_4X4_50"


@pytest.mark.parametrize("edit, field", [
    (lambda d: d["markers"][1].update(size=-1), "markers[1].size"),
    (lambda d: d["markers"][0].update(sise=0.1), "markers[0].sise"),
    (lambda d: d["markers"][2].update(id=50), "markers[2].id"),
    (lambda d: d["markers"][3].update(id=1), "markers[3].id"),
    (lambda d: d["markers"][0].update(R=[[1, 0, 0], [0, 1, 0], [0, 0, 2]]), "markers[0].R"),
    (lambda d: d["markers"][0].update(t=[0, 0]), "markers[0].t"),
    (lambda d: d.update(dictionary="DICT_4X4_51"), "dictionary"),
    (lambda d: d.pop("dictionary"), "dictionary"),
    (lambda d: d.update(charuco={"squares_x": 5, "squares_y": 4, "square_length": 0.04, "marker_length": 0.05,
                                 "dictionary": "DICT_4X4_50"}), "charuco.marker_length"),
])
def test_a_wrong_marker_map_names_the_field(tmp_path, single, edit, field, capsys):
    d = json.loads(json.dumps(BOARD))
    edit(d)
    with pytest.raises(rs.InputError) as error:
        marker_map_from_dict(d)
    assert str(error.value).startswith(f"{field}:") and error.value.argument == field
    (tmp_path / "map.json").write_text(json.dumps(d))
    (tmp_path / "cam.json").write_text(json.dumps(single.camera.to_dict()))
    assert main(["track", str(tmp_path), "--markers", str(tmp_path / "map.json"), "--camera",
                 str(tmp_path / "cam.json"), "--out", str(tmp_path / "p.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "map.json" in err and field in err


def test_a_missing_video_is_a_clear_error(tmp_path, single, capsys):
    markers, camera = _write_inputs(tmp_path, single, SINGLE)
    for video, message in ((tmp_path / "missing.mp4", "no such file or folder"),
                           (tmp_path / "none_*.png", "no file matches"),
                           (tmp_path / "map.json", "not a video OpenCV can read")):
        assert main(["track", str(video), "--markers", markers, "--camera", camera,
                     "--out", str(tmp_path / "p.csv")]) == 2
        err = capsys.readouterr().err
        assert err.startswith("resect: error: cannot open" if "no file" not in message else "resect: error: no file")
        assert message in err and str(video) in err
    assert not (tmp_path / "p.csv").exists()


def test_a_wrong_camera_file_names_the_field(tmp_path, single, capsys):
    markers, _ = _write_inputs(tmp_path, single, SINGLE)
    (tmp_path / "cam.json").write_text(json.dumps({"model": "pinhole", "params": [600, 600, 320]}))
    assert main(["track", str(tmp_path), "--markers", markers, "--camera", str(tmp_path / "cam.json"),
                 "--out", str(tmp_path / "p.csv")]) == 2
    assert "camera.params" in capsys.readouterr().err


def test_without_opencv_the_error_names_the_extra(tmp_path, single, monkeypatch, capsys):
    markers, camera = _write_inputs(tmp_path, single, SINGLE)
    monkeypatch.setitem(sys.modules, "cv2", None)  # import cv2 now raises ImportError
    with pytest.raises(ModuleNotFoundError, match=r"resect\[track\]"):
        _opencv.cv2()
    assert main(["track", str(tmp_path), "--markers", markers, "--camera", camera,
                 "--out", str(tmp_path / "p.csv")]) == 2
    assert "pip install 'resect[track]'" in capsys.readouterr().err


def test_bench_track_is_wired():
    args = build_parser().parse_args(["bench", "track", "--quick", "--out", "somewhere"])
    assert args.quick and args.out == "somewhere" and args.func.__name__ == "_cmd_bench_track"
    args = build_parser().parse_args(["bench", "track"])
    assert not args.quick and args.out is None


def test_the_rendered_benchmark_runs_quickly():
    from resect.bench.track_images import run_rendered_pipeline

    report = run_rendered_pipeline(quick=True, seed=0)
    names = [s["name"] for s in report["scenes"]]
    assert len(names) == 4 and any("occlusions" in n for n in names)
    for scene in report["scenes"]:
        assert any(m.startswith("resect") for m in scene["methods"])
        assert any(m.startswith("opencv") for m in scene["methods"])
        for m in scene["methods"].values():
            assert {"bad_share", "median_attitude_deg", "median_position", "no_pose", "ms_per_frame"} <= set(m)
    near = report["scenes"][0]["methods"]
    assert all(m["bad_share"] == 0.0 and m["no_pose"] == 0 for m in near.values())


def test_the_overlay_falls_back_when_no_codec_opens(tmp_path, single, monkeypatch):
    from resect.track import video

    messages = []
    monkeypatch.setitem(video.CODECS, ".mp4", ("XXXX",))  # a codec no container takes
    written = write_video(single.frames[:3], tmp_path / "o.mp4", notify=messages.append)
    assert written == tmp_path / "o.avi" and "o.avi" in messages[0]
    monkeypatch.setattr(video.OverlayWriter, "_candidates", lambda self: [])
    written = write_video(single.frames[:3], tmp_path / "p.mp4", notify=messages.append)
    assert written == tmp_path / "p" and len(list(written.glob("*.png"))) == 3 and "folder" in messages[1]


@pytest.mark.parametrize("name, argv", [
    ("_cmd_track", ["track", "v.mp4", "--markers", "m.json", "--camera", "c.json", "--out", "p.csv"]),
    ("_cmd_bench_track", ["bench", "track", "--quick"]),
])
def test_an_internal_error_of_the_track_commands_is_one_line(monkeypatch, capsys, name, argv):
    from resect.cli import commands

    def broken(args):
        raise RuntimeError("the core\nbroke")

    monkeypatch.setattr(commands, name, broken)
    assert main(argv) == 3
    assert capsys.readouterr().err == ("resect: internal error: RuntimeError: the core broke; rerun with --debug "
                                       "for the traceback\n")


def test_the_sequence_estimator_is_used_when_resect_has_it(board, monkeypatch):
    from resect.track.pipeline import _poses

    calls = []

    def fake_track_pnp(frames, camera, mode="offline", *, process_noise=None, sigma_px=None, ransac=False,
                       threshold_px=None, seed=None):
        calls.append((len(frames), mode, sigma_px, ransac, threshold_px, seed))
        return [None if f is None else rs.solve_pnp(f[0], f[1], camera) for f in frames]

    monkeypatch.setattr(rs, "track_pnp", fake_track_pnp, raising=False)
    tracked = track_images(board.frames[:4], board.marker_map, board.camera, "online", sigma_px=0.5)
    assert calls == [(4, "online", 0.5, False, None, 0)]
    assert all(t.pose is not None for t in tracked)
    _, estimator = _poses([None], board.camera, "offline")
    assert estimator == "track_pnp"
