"""Batch pose estimation: solve_pnp_batch against one call at a time, the batch file format and ``resect batch``
(chunks, non-contiguous problems, failures, resume), and resect.dask on a LocalCluster."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import resect as rs
from resect.batch import RansacOptions, seeds_from_ids
from resect.bench.batch import CAMERA, synthetic_problems, write_cameras

pa = pytest.importorskip("pyarrow")
import pyarrow.csv  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402

from resect import dataset  # noqa: E402
from resect.cli import main  # noqa: E402


def _error_text(exc: Exception) -> str:
    return f"{type(exc).__name__}: {exc}"


def _mixed_problems():
    """Problems of two cameras, coplanar and not, n = 4..12, with a few that must fail."""
    cams = [rs.Camera.pinhole(800, 800, 319.5, 239.5, 640, 480),
            rs.Camera.colmap("OPENCV", [700, 710, 330, 250, -0.05, 0.01, 0.001, -0.001], 640, 480,
                             pixel_origin="corner")]
    probs = []
    for i in range(40):
        s = rs.sim.wang_zhao_scene(n=4 + i % 9, noise_px=1.0, coplanar=i % 3 == 0, seed=100 + i)
        cam = cams[i % 2]
        img = cam.project(s.pose_true.transform(s.object_points)) + (s.image_points - s.observations_true)
        probs.append((s.object_points, img, cam))
    obj, img, cam = probs[5]
    probs[5] = (np.repeat(obj[:1], len(obj), axis=0), img, cam)  # every point the same: degenerate
    obj, img, cam = probs[7]
    bad = obj.copy()
    bad[2, 1] = np.nan
    probs[7] = (bad, img, cam)  # not finite
    probs[11] = (probs[11][0][:2], probs[11][1][:2], probs[11][2])  # too few points
    return probs


def _assert_same_pose(pose: rs.Pose, res: rs.BatchResult, i: int) -> None:
    assert res.error[i] == ""
    np.testing.assert_array_equal(res.quaternion[i], pose.quaternion)
    np.testing.assert_array_equal(res.translation[i], pose.t)
    # numpy's -R^T t may round the last bit differently from the core's
    np.testing.assert_allclose(res.center[i], pose.center, rtol=1e-15, atol=1e-15 * np.abs(pose.center).max())
    assert res.rms[i] == pose.rms
    assert res.converged[i] == pose.converged


def test_batch_equals_one_call_at_a_time():
    probs = _mixed_problems()
    res = rs.solve_pnp_batch(**rs.pack_problems(probs), threads=2)
    assert len(res) == len(probs)
    failed = 0
    for i, (obj, img, cam) in enumerate(probs):
        assert res.num_points[i] == len(obj)
        try:
            pose = rs.solve_pnp(obj, img, cam)
        except rs.ResectError as exc:
            failed += 1
            assert res.error[i].split(":")[0] == type(exc).__name__, (i, res.error[i], exc)
            assert np.isnan(res.quaternion[i]).all() and not res.converged[i] and res.num_inliers[i] == 0
            if i != 7:  # the Python layer words the NaN check itself
                assert res.error[i] == _error_text(exc)
            with pytest.raises(type(exc)):
                res.pose(i)
            continue
        _assert_same_pose(pose, res, i)
        assert res.cost[i] == pose.cost and res.ambiguous[i] == pose.ambiguous
        assert res.num_inliers[i] == len(obj)
        np.testing.assert_allclose(res.pose(i).R, pose.R, atol=1e-15)
    assert failed == 3 and res.ok.sum() == len(probs) - 3


def test_batch_ransac_equals_ransac_pnp():
    cols = synthetic_problems(12, 60, seed=3, outliers=0.3)
    obj = np.column_stack([cols["X"], cols["Y"], cols["Z"]])
    img = np.column_stack([cols["u"], cols["v"]])
    off = np.arange(13) * 60
    cam = rs.Camera.colmap(CAMERA["model"], CAMERA["params"], 640, 480, pixel_origin="corner")
    seeds = seeds_from_ids(np.arange(12) * 7, seed=5)
    opts = RansacOptions(threshold_px=3.0, min_iterations=30)
    res = rs.solve_pnp_batch(obj, img, off, cam, method="ransac", seeds=seeds, ransac=opts, threads=2)
    for i in range(12):
        rows = slice(off[i], off[i + 1])
        pose = rs.ransac_pnp(obj[rows], img[rows], cam, threshold_px=3.0, min_iterations=30, seed=int(seeds[i]))
        _assert_same_pose(pose, res, i)
        assert res.num_inliers[i] == pose.inliers.sum() > 30
        np.testing.assert_allclose(res.cost[i], 0.5 * pose.rms ** 2 * pose.inliers.sum(), rtol=1e-15)
    one = rs.solve_pnp_batch(obj, img, off, cam, method="ransac", seeds=seeds, ransac=opts, threads=1)
    np.testing.assert_array_equal(one.quaternion, res.quaternion)


def test_batch_bad_input():
    kw = rs.pack_problems(_mixed_problems()[:3])
    with pytest.raises(rs.InputError, match="offsets"):
        rs.solve_pnp_batch(**{**kw, "offsets": kw["offsets"][::-1]})
    with pytest.raises(rs.InputError, match="threads"):
        rs.solve_pnp_batch(**kw, threads=0)
    with pytest.raises(rs.InputError, match="unknown method"):
        rs.solve_pnp_batch(**kw, method="nope")
    with pytest.raises(rs.InputError, match="camera_index"):
        rs.solve_pnp_batch(**{**kw, "camera_index": [0]})
    res = rs.solve_pnp_batch(**{**kw, "camera_index": [0, 5, 0]})
    assert res.error[1] == "InputError: camera index 5 is not in the camera list of 2 cameras"
    assert res.error[0] == res.error[2] == ""
    empty = rs.solve_pnp_batch(np.zeros((0, 3)), np.zeros((0, 2)), [0], [])
    assert len(empty) == 0


def _dataset(tmp_path, problems=120, n=8):
    cols = synthetic_problems(problems, n, seed=11, outliers=0.0)
    cols["problem_id"] = cols["problem_id"] * 3 + 1000  # ids need not be 0..P-1
    cols["camera_id"][n:2 * n] = 9  # problem 1: unknown camera
    cols["camera_id"][2 * n] = 9  # problem 2: two cameras
    cols["X"][3 * n + 1] = np.nan  # problem 3: not finite
    table = pa.table(cols)
    pq.write_table(table, tmp_path / "obs.parquet", row_group_size=100)
    pa.csv.write_csv(table, tmp_path / "obs.csv")
    # the same rows with the problems interleaved: row k of every problem, then row k + 1, ...
    order = np.arange(problems * n).reshape(problems, n).T.ravel()
    pq.write_table(table.take(pa.array(order)), tmp_path / "interleaved.parquet", row_group_size=100)
    write_cameras(tmp_path / "cams.parquet")
    write_cameras(tmp_path / "cams.csv")
    return cols


def _read(path):
    # the text columns as text (an all-empty column would be inferred as nulls)
    text = pa.csv.ConvertOptions(column_types={"warnings": pa.string(), "error": pa.string()})
    table = pq.read_table(path) if str(path).endswith(".parquet") else pa.csv.read_csv(path, convert_options=text)
    return table.to_pandas().sort_values("problem_id").reset_index(drop=True)


def _expected(cols, method="auto"):
    import pandas as pd

    res = dataset.solve_table({k: np.asarray(v) for k, v in cols.items()},
                              dataset.CameraTable.from_records([CAMERA]), method)
    return pd.DataFrame(res).sort_values("problem_id").reset_index(drop=True)


def _assert_frames_equal(a, b):
    assert list(a.columns) == list(rs.batch.RESULT_COLUMNS) == list(b.columns)
    for c in a.columns:
        x, y = a[c].to_numpy(), b[c].to_numpy()
        if x.dtype.kind == "f":
            np.testing.assert_array_equal(x, y, err_msg=c)
        else:
            assert [str(v) for v in x] == [str(v) for v in y], c


def test_batch_files_all_layouts(tmp_path):
    cols = _dataset(tmp_path)
    want = _expected(cols)
    assert want.error[1].startswith("InputError: camera_id 9 of problem 1003 is not in the camera table")
    assert "more than one camera_id" in want.error[2] and "not finite" in want.error[3]
    assert (want.error[4:] == "").all() and want.converged[4:].all()
    runs = [("obs.parquet", "cams.parquet", "a.parquet", 50), ("obs.csv", "cams.csv", "b.csv", 70),
            ("interleaved.parquet", "cams.parquet", "c.parquet", 90), ("obs.parquet", "cams.csv", "d.csv", 10**6)]
    for obs, cams, out, chunk in runs:
        s = dataset.run_batch(tmp_path / obs, tmp_path / cams, tmp_path / out, chunk_rows=chunk, progress=False)
        assert s.finished and s.problems == 120 and s.failed_now == 3 and s.solved_now == 117
        assert s.contiguous == (obs != "interleaved.parquet")
        assert not (tmp_path / f"{out}.parts").exists()
        _assert_frames_equal(_read(tmp_path / out), want)


def test_batch_resume_after_max_problems(tmp_path):
    cols = _dataset(tmp_path)
    out = tmp_path / "r.csv"
    first = dataset.run_batch(tmp_path / "obs.parquet", tmp_path / "cams.parquet", out, chunk_rows=64,
                              max_problems=45, progress=False)
    assert not first.finished and first.solved_now + first.failed_now == 45 and not out.exists()
    second = dataset.run_batch(tmp_path / "obs.parquet", tmp_path / "cams.parquet", out, chunk_rows=64,
                               progress=False)
    assert second.finished and second.skipped == 45 and second.solved_now + second.failed_now == 75
    _assert_frames_equal(_read(out), _expected(cols))
    again = dataset.run_batch(tmp_path / "obs.parquet", tmp_path / "cams.parquet", out, progress=False)
    assert again.finished and again.solved_now + again.failed_now == 0 and again.skipped == 120


def test_batch_resume_after_kill(tmp_path):
    cols = synthetic_problems(1200, 6, seed=4)
    pq.write_table(pa.table(cols), tmp_path / "obs.parquet")
    write_cameras(tmp_path / "cams.parquet")
    out = tmp_path / "out.parquet"
    cmd = [sys.executable, "-m", "resect", "batch", str(tmp_path / "obs.parquet"), "--cameras",
           str(tmp_path / "cams.parquet"), "--out", str(out), "--chunk-rows", "60", "--threads", "1", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL)
    parts = tmp_path / "out.parquet.parts"
    deadline = time.time() + 60
    while time.time() < deadline and len(list(parts.glob("part-*"))) < 3 and proc.poll() is None:
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    if proc.returncode != -signal.SIGKILL:
        pytest.skip("the run ended before it could be killed")
    done = dataset.ResultParts(out).done_ids()
    assert 0 < len(done) < 1200 and not out.exists()
    assert main(["batch", str(tmp_path / "obs.parquet"), "--cameras", str(tmp_path / "cams.parquet"), "--out",
                 str(out), "--quiet"]) == 0
    _assert_frames_equal(_read(out), _expected(cols))


def test_batch_json_summary(tmp_path, capsys):
    _dataset(tmp_path, problems=30)
    obs, cams, out = str(tmp_path / "obs.parquet"), str(tmp_path / "cams.parquet"), tmp_path / "s.csv"
    run = ["batch", obs, "--cameras", cams, "--out", str(out), "--quiet", "--chunk-rows", "40", "--json"]
    assert main([*run, "--max-problems", "10"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["finished"] is False and first["skipped"] == 0
    assert first["solved"] == 7 and first["failed"] == 3  # problems 1, 2 and 3 fail
    assert first["problems"] == 30 and first["out"] == str(out) and first["parts"] == f"{out}.parts"
    assert main(run) == 0
    second = json.loads(capsys.readouterr().out)
    assert second["finished"] is True and second["parts"] is None and second["skipped"] == 10
    assert second["solved"] == 20 and second["failed"] == 0
    assert second["seconds"] >= 0 and second["contiguous"] is True
    assert out.exists() and len(out.read_text().splitlines()) == 31


def test_batch_ransac_files_match_local(tmp_path):
    cols = synthetic_problems(20, 40, seed=8, outliers=0.25)
    pq.write_table(pa.table(cols), tmp_path / "obs.parquet")
    write_cameras(tmp_path / "cams.parquet")
    assert main(["batch", str(tmp_path / "obs.parquet"), "--cameras", str(tmp_path / "cams.parquet"), "--out",
                 str(tmp_path / "o.parquet"), "--method", "ransac", "--threads", "2", "--quiet",
                 "--chunk-rows", "100"]) == 0
    got = _read(tmp_path / "o.parquet")
    _assert_frames_equal(got, _expected(cols, "ransac"))
    assert (got.num_inliers < 40).all() and (got.num_inliers > 20).all()


def test_batch_cli_errors(tmp_path, capsys):
    _dataset(tmp_path, problems=4)
    table = pq.read_table(tmp_path / "obs.parquet").drop_columns(["u"])
    pq.write_table(table, tmp_path / "no_u.parquet")
    cams = str(tmp_path / "cams.parquet")
    assert main(["batch", str(tmp_path / "no_u.parquet"), "--cameras", cams, "--out", str(tmp_path / "x.csv")]) == 2
    assert "lacks the columns u" in capsys.readouterr().err
    assert main(["batch", str(tmp_path / "obs.parquet"), "--cameras", cams, "--out", str(tmp_path / "x.txt")]) == 2
    (tmp_path / "bad_cams.csv").write_text("camera_id,model,width,height,params\n1,NOPE,640,480,1 2 3\n")
    assert main(["batch", str(tmp_path / "obs.parquet"), "--cameras", str(tmp_path / "bad_cams.csv"), "--out",
                 str(tmp_path / "x.csv")]) == 2
    assert "camera 1" in capsys.readouterr().err


def test_dask_local_cluster_matches_local_batch():
    pytest.importorskip("dask.dataframe")
    distributed = pytest.importorskip("dask.distributed")
    import dask.dataframe as dd
    import pandas as pd

    from resect import dask as rdask

    cols = synthetic_problems(200, 10, seed=21, outliers=0.1)
    cols["X"][5] = np.inf
    frame = pd.DataFrame(cols)
    want = _expected(cols, "ransac")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster):
        by_index = rdask.solve_pnp(dd.from_pandas(frame.set_index("problem_id"), npartitions=4), [CAMERA],
                                   method="ransac").compute()
        shuffled = rdask.solve_pnp(dd.from_pandas(frame, npartitions=3), pd.DataFrame([CAMERA]),
                                   method="ransac").compute()
    for got in (by_index, shuffled):
        got = got.sort_values("problem_id").reset_index(drop=True)
        _assert_frames_equal(got, want)
    assert want.error[0].startswith("InputError") and (want.error[1:] == "").all()


def test_generated_problems_are_exact_without_noise():
    cols = synthetic_problems(30, 10, seed=2, sigma_px=0.0)
    obj = np.column_stack([cols["X"], cols["Y"], cols["Z"]])
    img = np.column_stack([cols["u"], cols["v"]])
    cam = rs.Camera.colmap(CAMERA["model"], CAMERA["params"], 640, 480, pixel_origin="corner")
    res = rs.solve_pnp_batch(obj, img, np.arange(31) * 10, cam)
    assert res.ok.all() and (res.rms < 1e-9).all()
    for i in range(30):
        assert (res.pose(i).transform(obj[10 * i:10 * i + 10])[:, 2] > 0).all()


def test_batch_text_camera_ids(tmp_path):
    cols = synthetic_problems(10, 8, seed=1)
    cols["camera_id"] = np.where(cols["problem_id"] % 2 == 0, "left", "nope").astype(object)
    pa.csv.write_csv(pa.table(cols), tmp_path / "obs.csv")
    pq.write_table(pa.table(cols), tmp_path / "obs.parquet")
    (tmp_path / "cams.csv").write_text("camera_id,model,width,height,params\nleft,PINHOLE,640,480,800 800 320 240\n")
    for obs in ("obs.csv", "obs.parquet"):
        out = tmp_path / f"{obs}.out.parquet"
        s = dataset.run_batch(tmp_path / obs, tmp_path / "cams.csv", out, progress=False)
        assert s.solved_now == 5 and s.failed_now == 5
        got = _read(out)
        assert (got.error[1::2] == [f"InputError: camera_id 'nope' of problem {p} is not in the camera table"
                                    for p in range(1, 10, 2)]).all()
        assert (got.error[::2] == "").all() and (got.rms[::2] < 5).all()
