"""``resect batch`` output that cannot be silently corrupted: one run per output (an OS lock), page checksums on
every Parquet file it writes and verified on every one it reads, problem ids that are integers (never truncated),
every input column's type checked with its file, column and row, and an output that is never an input."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import resect as rs
from resect.batch import id_numbers, seeds_from_ids
from resect.bench.batch import synthetic_problems, write_cameras
from resect.cli import main

pa = pytest.importorskip("pyarrow")
import pyarrow.csv  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402

from resect import dataset  # noqa: E402
from resect.dataset.lock import OutputLock  # noqa: E402
from resect.dataset.tables import check_problem_ids  # noqa: E402

#: Subprocesses import the package under test, not an installed one.
ENV = {**os.environ, "PYTHONPATH": str(Path(rs.__file__).resolve().parents[1])}


def _cli(*args):
    return [sys.executable, "-m", "resect", "batch", *map(str, args)]


def _one_line_error(err: str, *words: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, lines[0])


def _obs(problems=6, n=6, seed=3):
    return synthetic_problems(problems, n, seed=seed)


@pytest.fixture
def files(tmp_path):
    cols = _obs()
    pq.write_table(pa.table(cols), tmp_path / "obs.parquet", write_page_checksum=True)
    write_cameras(tmp_path / "cams.parquet")
    write_cameras(tmp_path / "cams.csv")
    return tmp_path, cols


def _run(capsys, obs, cams, out, *extra):
    code = main(["batch", str(obs), "--cameras", str(cams), "--out", str(out), "--quiet", *map(str, extra)])
    return code, capsys.readouterr().err


# -- one run per output ---------------------------------------------------------------------------------------------


def test_second_run_on_the_same_out_is_refused_naming_the_first(files, capsys):
    tmp, _ = files
    out = tmp / "r.parquet"
    held = OutputLock(Path(str(out) + ".parts"), out)
    held.acquire()
    try:
        code, err = _run(capsys, tmp / "obs.parquet", tmp / "cams.parquet", out)
    finally:
        held.release()
    assert code == 2
    _one_line_error(err, str(out), "another run", f"pid {os.getpid()}", "started 20")
    assert not out.exists()
    code, err = _run(capsys, tmp / "obs.parquet", tmp / "cams.parquet", out)  # released: the run proceeds
    assert code == 0 and pq.read_table(out).num_rows == 6


def test_two_concurrent_runs_one_proceeds_each_problem_once(tmp_path):
    cols = synthetic_problems(3000, 6, seed=4)
    pq.write_table(pa.table(cols), tmp_path / "obs.parquet")
    write_cameras(tmp_path / "cams.parquet")
    out = tmp_path / "out.parquet"
    cmd = _cli(tmp_path / "obs.parquet", "--cameras", tmp_path / "cams.parquet", "--out", out, "--chunk-rows", "30",
               "--threads", "1", "--quiet")
    first = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=ENV)
    lock = tmp_path / "out.parquet.parts" / "lock"
    deadline = time.time() + 60
    while time.time() < deadline and first.poll() is None and not (lock.exists() and lock.read_text()):
        time.sleep(0.01)
    second = subprocess.run(cmd, capture_output=True, text=True, env=ENV, timeout=120)
    still_running = first.poll() is None
    first.wait(timeout=300)
    assert first.returncode == 0, first.stderr.read()
    if not still_running:
        pytest.skip("the first run ended before the second started")
    assert second.returncode == 2
    _one_line_error(second.stderr, str(out), "another run", f"pid {first.pid}")
    ids = pq.read_table(out).column("problem_id").to_numpy()
    assert len(ids) == 3000 and np.array_equal(np.sort(ids), np.unique(cols["problem_id"]))
    assert not (tmp_path / "out.parquet.parts").exists()


def test_a_killed_run_leaves_no_lock_that_blocks(files, capsys):
    tmp, _ = files
    out = tmp / "k.parquet"
    parts = Path(str(out) + ".parts")
    code = "\n".join(["import os, sys", "from pathlib import Path", "from resect.dataset.lock import OutputLock",
                      f"OutputLock(Path({str(parts)!r}), Path({str(out)!r})).acquire()", "os._exit(0)"])
    subprocess.run([sys.executable, "-c", code], check=True, env=ENV)
    assert (parts / "lock").read_text().startswith("pid ")  # the file stays, the lock went with the process
    assert _run(capsys, tmp / "obs.parquet", tmp / "cams.parquet", out)[0] == 0


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL], ids=["INT", "TERM", "KILL"])
def test_a_stopped_run_resumes_under_the_lock(tmp_path, sig):
    cols = synthetic_problems(1500, 6, seed=5)
    pq.write_table(pa.table(cols), tmp_path / "obs.parquet")
    write_cameras(tmp_path / "cams.parquet")
    out = tmp_path / "out.parquet"
    cmd = _cli(tmp_path / "obs.parquet", "--cameras", tmp_path / "cams.parquet", "--out", out, "--chunk-rows", "60",
               "--threads", "1", "--quiet")
    # SIGINT at its default, as a terminal gives it (a shell without job control starts background jobs with it
    # ignored)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    parts = tmp_path / "out.parquet.parts"
    deadline = time.time() + 60
    while time.time() < deadline and len(list(parts.glob("part-*"))) < 3 and proc.poll() is None:
        time.sleep(0.01)
    os.kill(proc.pid, sig)
    proc.wait(timeout=60)
    if proc.returncode == 0:
        pytest.skip("the run ended before it could be stopped")
    assert not out.exists() and (parts / "lock").exists()
    rerun = subprocess.run(cmd, capture_output=True, text=True, env=ENV, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    ids = pq.read_table(out).column("problem_id").to_numpy()
    assert len(ids) == 1500 and np.array_equal(np.sort(ids), np.unique(cols["problem_id"]))


# -- page checksums -------------------------------------------------------------------------------------------------


def _flip_a_data_page_byte(path: Path, column: str = "X") -> None:
    """Flip the last byte of ``column``'s first chunk: a byte of its last data page's values (which the page
    checksum covers; a page header is not covered)."""
    meta = pq.ParquetFile(path).metadata
    names = [meta.schema.column(i).path.split(".")[0] for i in range(meta.num_columns)]
    chunk = meta.row_group(0).column(names.index(column))
    start = chunk.dictionary_page_offset or chunk.data_page_offset
    at = start + chunk.total_compressed_size - 1
    data = bytearray(path.read_bytes())
    data[at] ^= 0x5A
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("which", ["input", "camera table", "part"])
def test_a_corrupt_page_is_an_error_naming_the_file(tmp_path, capsys, which):
    cols = _obs(problems=40)
    obs, cams, out = tmp_path / "obs.parquet", tmp_path / "cams.parquet", tmp_path / "r.parquet"
    pq.write_table(pa.table(cols), obs, write_page_checksum=True, compression="none", use_dictionary=False)
    pq.write_table(pa.table({"camera_id": [1], "model": ["PINHOLE"], "width": [640], "height": [480],
                             "params": [[800.0, 800.0, 320.0, 240.0]]}), cams, write_page_checksum=True,
                   compression="none", use_dictionary=False)
    if which == "input":
        bad = obs
    elif which == "camera table":
        bad = cams
    else:
        assert _run(capsys, obs, cams, out, "--max-problems", "20", "--chunk-rows", "60")[0] == 0
        bad = sorted(Path(str(out) + ".parts").glob("part-*.parquet"))[0]
        assert pq.ParquetFile(bad).metadata.row_group(0).column(0).compression == "SNAPPY"
    _flip_a_data_page_byte(bad, "params" if which == "camera table" else "problem_id" if which == "part" else "X")
    code, err = _run(capsys, obs, cams, out)
    assert code == 2
    _one_line_error(err, str(bad), "checksum")
    assert not out.exists()


def test_written_parts_and_output_carry_page_checksums(files, capsys):
    tmp, _ = files
    out = tmp / "r.parquet"
    assert _run(capsys, tmp / "obs.parquet", tmp / "cams.parquet", out, "--max-problems", "3")[0] == 0
    part = sorted(Path(str(out) + ".parts").glob("part-*.parquet"))[0]
    assert _run(capsys, tmp / "obs.parquet", tmp / "cams.parquet", out)[0] == 0
    for path in (out,):
        _flip_a_data_page_byte(path, "rms")
        with pytest.raises(OSError, match="checksum"):
            pq.read_table(path, page_checksum_verification=True)
    assert not part.exists()


# -- problem ids ----------------------------------------------------------------------------------------------------


def _write_obs(tmp, cols, fmt):
    path = tmp / f"obs.{fmt}"
    if fmt == "parquet":
        pq.write_table(pa.table(cols), path)
    else:
        pa.csv.write_csv(pa.table(cols), path)
    return path


def _with_ids(ids):
    cols = _obs(problems=2, n=4)
    cols["problem_id"] = ids
    return cols


BAD_PARQUET_IDS = [  # (id column of 8 rows, the row named)
    ("float-whole", pa.array([0.0] * 4 + [1.0] * 4), 1),
    ("float-quarter", pa.array([0.25] * 4 + [0.5] * 4), 1),
    ("nan", pa.array([np.nan] * 8), 1),
    ("bool", pa.array([False] * 4 + [True] * 4), 1),
    ("blank-text", pa.array(["a"] * 4 + [" "] * 4), 5),
    ("empty", pa.array([1, 1, 1, 1, 2, None, 2, 2], pa.int64()), 6),
    ("above-int64", pa.array([1] * 4 + [2**63] * 4, pa.uint64()), 5),
]


@pytest.mark.parametrize("name,ids,row", BAD_PARQUET_IDS, ids=[r[0] for r in BAD_PARQUET_IDS])
def test_parquet_problem_ids_must_be_integers(tmp_path, capsys, name, ids, row):
    write_cameras(tmp_path / "cams.parquet")
    obs = _write_obs(tmp_path, _with_ids(ids), "parquet")
    code, err = _run(capsys, obs, tmp_path / "cams.parquet", tmp_path / "r.parquet")
    assert code == 2
    _one_line_error(err, str(obs), f"column problem_id, row {row}:")
    assert not (tmp_path / "r.parquet.parts").exists()  # a refused run leaves no work folder behind


BAD_CSV_IDS = [  # (the id of each row as text, the row named)
    ("float-whole", ["0.0"] * 4 + ["1.0"] * 4, 1),
    ("float-later", ["1"] * 4 + ["2", "2", "2.25", "2"], 7),
    ("nan", ["1"] * 4 + ["nan"] * 4, 5),
    ("bool", ["true"] * 8, 1),
    ("mixed", ["1"] * 4 + ["b"] * 4, 5),
    ("mixed-text-first", ["a"] * 4 + ["2"] * 4, 5),
    ("float-among-text", ["a"] * 4 + ["b", "b", "1e3", "b"], 7),
    ("empty", ["1"] * 4 + ["2", "", "2", "2"], 6),
    ("above-int64", ["1"] * 4 + [str(2**63)] * 4, 5),
]


@pytest.mark.parametrize("name,ids,row", BAD_CSV_IDS, ids=[r[0] for r in BAD_CSV_IDS])
def test_csv_problem_ids_must_be_integers(tmp_path, capsys, name, ids, row):
    write_cameras(tmp_path / "cams.csv")
    cols = _with_ids(pa.array(ids, pa.string()))
    obs = _write_obs(tmp_path, cols, "csv")
    code, err = _run(capsys, obs, tmp_path / "cams.csv", tmp_path / "r.csv", "--chunk-rows", "3")
    assert code == 2
    _one_line_error(err, str(obs), f"column problem_id, row {row}:")


@pytest.mark.parametrize("dtype", [np.int8, np.int16, np.uint16, np.int32, np.uint32, np.uint64, np.int64])
def test_problem_ids_of_any_integer_type_are_kept(tmp_path, capsys, dtype):
    write_cameras(tmp_path / "cams.parquet")
    cols = _obs(problems=5, n=5)
    cols["problem_id"] = (cols["problem_id"] * 7 + 3).astype(dtype)
    obs = _write_obs(tmp_path, cols, "parquet")
    assert _run(capsys, obs, tmp_path / "cams.parquet", tmp_path / "r.parquet")[0] == 0
    got = pq.read_table(tmp_path / "r.parquet").column("problem_id").to_numpy()
    assert sorted(got.tolist()) == sorted(set(int(i) for i in cols["problem_id"]))


@pytest.mark.parametrize("ids,row", [
    (np.array([0.0, 0.0, 1.0]), 1),
    (np.array([1, 1, np.nan]), 1),
    (np.array([True, True]), 1),
    (np.array([1, 1, 2.5], dtype=object), 3),
    (np.array([1, "2"], dtype=object), 2),
    (np.array([1, True], dtype=object), 2),
    (np.array(["a", 3], dtype=object), 2),
    (np.array(["a", " "], dtype=object), 2),
    (np.array(["a", None], dtype=object), 2),
    (np.array([1, 2**63], dtype=object), 2),
    (np.array([1, 2**63], dtype=np.uint64), 2),
])
def test_python_problem_ids_must_be_integers(ids, row):
    with pytest.raises(rs.InputError, match=f"problem_id, row {row}:"):
        check_problem_ids(ids)


def test_python_problem_ids_of_integer_types_or_text_pass():
    for ids in (np.array([3, 3, 5], dtype=np.int8), np.array([2**63 - 1], dtype=np.uint64),
                np.array([1, np.int32(2)], dtype=object)):
        got = check_problem_ids(ids)
        assert got.dtype == np.int64 and got.tolist() == [int(i) for i in ids]
    for ids in (np.array(["a", "b"]), np.array(["a", "0.5"], dtype=object)):
        got = check_problem_ids(ids)
        assert got.dtype == object and got.tolist() == list(ids)


TEXT_IDS = ["img-%03d" % i for i in range(30)]


def _text_id_files(tmp):
    cols = synthetic_problems(30, 8, seed=6, outliers=0.2)
    cols["problem_id"] = np.array([TEXT_IDS[i] for i in cols["problem_id"]], dtype=object)
    table = pa.table(cols)
    pq.write_table(table, tmp / "obs.parquet")
    pa.csv.write_csv(table, tmp / "obs.csv")
    order = np.arange(30 * 8).reshape(30, 8).T.ravel()
    pq.write_table(table.take(pa.array(order)), tmp / "interleaved.parquet", row_group_size=40)
    write_cameras(tmp / "cams.parquet")
    return cols


def _sorted_results(path):
    table = pq.read_table(path) if path.suffix == ".parquet" else pa.csv.read_csv(
        path, convert_options=pa.csv.ConvertOptions(column_types={"warnings": pa.string(), "error": pa.string()}))
    return table.to_pandas().sort_values("problem_id").reset_index(drop=True)


def test_text_problem_ids_in_every_layout(tmp_path):
    cols = _text_id_files(tmp_path)
    runs = [("obs.parquet", "a.parquet", 50), ("obs.csv", "b.csv", 70), ("interleaved.parquet", "c.parquet", 90)]
    got = []
    for obs, out, chunk in runs:
        s = dataset.run_batch(tmp_path / obs, tmp_path / "cams.parquet", tmp_path / out, method="ransac", seed=3,
                              chunk_rows=chunk, progress=False)
        assert s.finished and s.solved_now == 30
        got.append(_sorted_results(tmp_path / out))
    assert got[0].problem_id.tolist() == TEXT_IDS
    assert pq.read_table(tmp_path / "a.parquet").schema.field("problem_id").type == pa.string()
    for other in got[1:]:
        assert other.problem_id.tolist() == TEXT_IDS
        np.testing.assert_array_equal(other[["qw", "qx", "qy", "qz", "tx", "ty", "tz"]].to_numpy(),
                                      got[0][["qw", "qx", "qy", "qz", "tx", "ty", "tz"]].to_numpy())
    # each problem's RANSAC seed is seed + the id's number (BLAKE2b of its text)
    k = 7
    rows = cols["problem_id"] == TEXT_IDS[k]
    obj = np.column_stack([cols["X"], cols["Y"], cols["Z"]])[rows]
    img = np.column_stack([cols["u"], cols["v"]])[rows]
    cam = dataset.read_cameras(tmp_path / "cams.parquet").cameras[0]
    pose = rs.ransac_pnp(obj, img, cam, seed=int(seeds_from_ids([TEXT_IDS[k]], 3)[0]))
    np.testing.assert_array_equal(got[0].loc[k, ["qw", "qx", "qy", "qz"]].to_numpy(dtype=float), pose.quaternion)


def test_id_numbers_of_text_ids_are_blake2b():
    import hashlib

    want = int.from_bytes(hashlib.blake2b(b"img-001", digest_size=8).digest(), "little")
    assert id_numbers(np.array(["img-001", "x", "img-001"], dtype=object)).tolist() == [
        want, id_numbers(["x"])[0], want]
    assert seeds_from_ids(["img-001"], 5)[0] == (want + 5) % 2**64


def test_text_problem_ids_resume(tmp_path):
    _text_id_files(tmp_path)
    for out in ("r.parquet", "r.csv"):
        out = tmp_path / out
        first = dataset.run_batch(tmp_path / "obs.csv", tmp_path / "cams.parquet", out, chunk_rows=40,
                                  max_problems=11, progress=False)
        assert not first.finished
        second = dataset.run_batch(tmp_path / "obs.csv", tmp_path / "cams.parquet", out, progress=False)
        assert second.finished and second.skipped == 11
        assert _sorted_results(out).problem_id.tolist() == TEXT_IDS


def test_parts_and_input_of_different_id_kinds_are_refused(tmp_path, capsys):
    _text_id_files(tmp_path)
    out = tmp_path / "r.parquet"
    dataset.run_batch(tmp_path / "obs.parquet", tmp_path / "cams.parquet", out, max_problems=5, progress=False)
    pq.write_table(pa.table(synthetic_problems(4, 6, seed=2)), tmp_path / "ints.parquet")
    code, err = _run(capsys, tmp_path / "ints.parquet", tmp_path / "cams.parquet", out)
    assert code == 2
    _one_line_error(err, "text problem ids, the input integer ones")


def test_dask_partition_keeps_text_ids():
    pytest.importorskip("pandas")
    import pandas as pd

    from resect import dask as rdask
    from resect.bench.batch import CAMERA

    cols = synthetic_problems(5, 6, seed=1)
    cols["problem_id"] = np.array(["p%d" % i for i in cols["problem_id"]], dtype=object)
    got = rdask.solve_partition(pd.DataFrame(cols), [CAMERA])
    assert got.problem_id.tolist() == ["p0", "p1", "p2", "p3", "p4"] and (got.error == "").all()
    cols["problem_id"] = cols["problem_id"].astype(object)
    cols["problem_id"][7] = 3
    with pytest.raises(rs.InputError, match="row"):
        rdask.solve_partition(pd.DataFrame(cols), [CAMERA])


# -- every column's type --------------------------------------------------------------------------------------------


def _bad_obs_parquet(column, values):
    def make(tmp):
        cols = _obs(problems=2, n=4)
        cols[column] = values
        return _write_obs(tmp, cols, "parquet")
    return make


def _bad_obs_csv(column, row, text):
    def make(tmp):
        cols = {k: pa.array([str(v) for v in vals]) for k, vals in _obs(problems=2, n=4).items()}
        values = cols[column].to_pylist()
        values[row - 1] = text
        cols[column] = pa.array(values)
        path = tmp / "obs.csv"
        pa.csv.write_csv(pa.table(cols), path)
        return path
    return make


BAD_COLUMNS = [  # (name, the observation file maker, the words of the error)
    ("X-text-parquet", _bad_obs_parquet("X", pa.array(["1"] * 8)), "column X, row 1: a string value"),
    ("u-bool-parquet", _bad_obs_parquet("u", pa.array([True] * 8)), "column u, row 1: a bool value"),
    ("camera-float-parquet", _bad_obs_parquet("camera_id", pa.array([1.0] * 8)), "column camera_id, row 1: a double"),
    ("camera-empty-parquet", _bad_obs_parquet("camera_id", pa.array([1] * 7 + [None], pa.int64())),
     "column camera_id, row 8: empty"),
    ("Y-text-csv", _bad_obs_csv("Y", 5, "abc"), "column Y, row 5: not a number"),
    ("v-comma-csv", _bad_obs_csv("v", 2, "1,5"), "row 2"),
    ("camera-text-csv", _bad_obs_csv("camera_id", 3, "left"), "column camera_id, row 3: not an integer"),
]


@pytest.mark.parametrize("name,make,words", BAD_COLUMNS, ids=[r[0] for r in BAD_COLUMNS])
def test_observation_columns_are_checked(tmp_path, capsys, name, make, words):
    write_cameras(tmp_path / "cams.parquet")
    obs = make(tmp_path)
    code, err = _run(capsys, obs, tmp_path / "cams.parquet", tmp_path / "r.parquet")
    assert code == 2
    _one_line_error(err, str(obs), words)


def test_empty_coordinates_are_the_problems_own_error(tmp_path, capsys):
    write_cameras(tmp_path / "cams.parquet")
    obs = _bad_obs_csv("X", 2, "")(tmp_path)
    assert _run(capsys, obs, tmp_path / "cams.parquet", tmp_path / "r.parquet")[0] == 0
    errors = pq.read_table(tmp_path / "r.parquet").column("error").to_pylist()
    assert "not finite" in errors[0] and errors[1] == ""


CAMERA_CSV = "camera_id,model,width,height,params\n"
BAD_CAMERAS = [  # (name, file name, contents or a Parquet table, the words of the error)
    ("width-fraction-csv", "c.csv", CAMERA_CSV + "1,PINHOLE,640.5,480,800 800 320 240\n",
     "column width, row 1: not an integer"),
    ("height-empty-csv", "c.csv", CAMERA_CSV + "1,PINHOLE,640,480,800 800 320 240\n2,PINHOLE,640,,1 1 1 1\n",
     "column height, row 2: empty"),
    ("params-text-csv", "c.csv", CAMERA_CSV + "1,PINHOLE,640,480,800 abc 320 240\n",
     "row 1: column params is not a list of numbers"),
    ("width-text-parquet", "c.parquet", {"width": pa.array(["640"])}, "column width, row 1: a string value"),
    ("width-float-parquet", "c.parquet", {"width": pa.array([640.0])}, "column width, row 1: a double value"),
    ("camera-float-parquet", "c.parquet", {"camera_id": pa.array([1.5])}, "column camera_id, row 1: a double"),
    ("model-int-parquet", "c.parquet", {"model": pa.array([3])}, "column model, row 1: a int64 value"),
    ("params-text-parquet", "c.parquet", {"params": pa.array(["800 800 320 240"])}, "column params holds string"),
]


@pytest.mark.parametrize("name,file,contents,words", BAD_CAMERAS, ids=[r[0] for r in BAD_CAMERAS])
def test_camera_columns_are_checked(files, capsys, name, file, contents, words):
    tmp, _ = files
    path = tmp / file
    if isinstance(contents, str):
        path.write_text(contents)
    else:
        good = {"camera_id": pa.array([1]), "model": pa.array(["PINHOLE"]), "width": pa.array([640]),
                "height": pa.array([480]), "params": pa.array([[800.0, 800.0, 320.0, 240.0]])}
        pq.write_table(pa.table({**good, **contents}), path)
    code, err = _run(capsys, tmp / "obs.parquet", path, tmp / "r.parquet")
    assert code == 2
    _one_line_error(err, words)


def test_camera_records_need_integer_sizes():
    row = {"camera_id": 1, "model": "PINHOLE", "width": 640.5, "height": 480, "params": [800, 800, 320, 240]}
    with pytest.raises(rs.InputError, match="row 1: column width is not an integer"):
        dataset.CameraTable.from_records([row])
    with pytest.raises(rs.InputError, match="column height is not an integer"):
        dataset.CameraTable.from_records([{**row, "width": 640, "height": True}])


@pytest.mark.parametrize("params,kind,words", [
    ([800, "abc", 320, 240], rs.InputError, r"column params is not a list of numbers \(entry 2 is 'abc'\)"),
    ("800 800 x 240", rs.InputError, r"column params is not a list of numbers \(entry 3 is 'x'\)"),
    ([800, None, 320, 240], rs.InputError, r"column params is not a list of numbers \(entry 2 is None\)"),
    (None, rs.InputTypeError, r"column params is not a list of numbers, got NoneType"),
    (800.0, rs.InputTypeError, r"column params is not a list of numbers, got float"),
])
def test_camera_records_name_the_params_column_and_the_argument(params, kind, words):
    row = {"camera_id": 1, "model": "PINHOLE", "width": 640, "height": 480, "params": params}
    with pytest.raises(kind, match=r"^the camera table, row 2: " + words) as err:
        dataset.CameraTable.from_records([{**row, "params": [800, 800, 320, 240], "camera_id": 0}, row])
    assert err.value.argument == "cameras"
    assert err.value.index == 1
    assert err.value.column == "params"


# -- the output is never an input -----------------------------------------------------------------------------------


def _same_as_input(tmp):
    return tmp / "obs.parquet", "the input file"


def _symlink_to_input(tmp):
    (tmp / "link.parquet").symlink_to(tmp / "obs.parquet")
    return tmp / "link.parquet", "the input file"


def _same_as_cameras(tmp):
    return tmp / "cams.parquet", "the camera table file"


def _input_in_work_folder(tmp):
    folder = tmp / "w.parquet.parts"
    folder.mkdir()
    os.replace(tmp / "obs.parquet", folder / "obs.parquet")
    return tmp / "w.parquet", "inside the work folder"


OUTS = [("same", _same_as_input), ("symlink", _symlink_to_input), ("cameras", _same_as_cameras),
        ("work-folder", _input_in_work_folder)]


@pytest.mark.parametrize("name,make", OUTS, ids=[o[0] for o in OUTS])
def test_out_may_not_be_an_input(files, capsys, name, make):
    tmp, _ = files
    out, words = make(tmp)
    obs = tmp / "w.parquet.parts" / "obs.parquet" if name == "work-folder" else tmp / "obs.parquet"
    before = obs.read_bytes()
    code, err = _run(capsys, obs, tmp / "cams.parquet", out)
    assert code == 2
    _one_line_error(err, words)
    assert obs.read_bytes() == before
