"""``resect bench batch``: throughput of :func:`resect.solve_pnp_batch` (problems per second) for n = 10 and 100 on
1 and 2 threads and on a Dask LocalCluster, and ``resect batch`` on a large generated observation table with its
memory peak (the VmHWM of the subprocess that runs it).

The problems come from a vectorized generator (numpy, seeded): a pinhole camera (f = 800 px, 640 x 480), ``n``
points at random pixels and depths 4..8 in front of a camera of random attitude and position, Gaussian pixel noise
of ``sigma`` px and, optionally, a fraction of outliers uniform in the image.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from ..camera import Camera

#: The camera of the generated problems (COLMAP PINHOLE parameters, COLMAP's pixel origin).
CAMERA: dict[str, Any] = {"camera_id": 1, "model": "PINHOLE", "width": 640, "height": 480, "params": [800.0, 800.0, 320.0, 240.0]}


def _random_rotations(rng: np.random.Generator, count: int) -> NDArray[np.float64]:
    """(count, 3, 3) rotations from uniform unit quaternions."""
    q = rng.normal(size=(count, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=1),
    ], axis=1)


def synthetic_problems(problems: int, n: int, seed: int = 0, sigma_px: float = 1.0, outliers: float = 0.0,
                       first_id: int = 0) -> dict[str, NDArray[Any]]:
    """The observation columns (docs/formats.md) of ``problems`` problems of ``n`` points each, camera_id 1."""
    rng = np.random.default_rng(seed)
    f, w, h = 800.0, 640, 480
    cx, cy = (w - 1) / 2, (h - 1) / 2
    uv = rng.uniform([0, 0], [w - 1, h - 1], size=(problems, n, 2))
    depth = rng.uniform(4.0, 8.0, size=(problems, n, 1))
    cam_pts = np.concatenate([(uv - [cx, cy]) / f, np.ones((problems, n, 1))], axis=2) * depth
    R = _random_rotations(rng, problems)
    t = rng.uniform(-2.0, 2.0, size=(problems, 3))
    world = np.einsum("pji,pnj->pni", R, cam_pts - t[:, None, :])  # X = R^T (X_c - t)
    pixels = uv + rng.normal(scale=sigma_px, size=uv.shape)
    if outliers > 0:
        bad = rng.random((problems, n)) < outliers
        pixels[bad] = rng.uniform([0, 0], [w - 1, h - 1], size=(int(bad.sum()), 2))
    ids = np.repeat(np.arange(first_id, first_id + problems, dtype=np.int64), n)
    world, pixels = world.reshape(-1, 3), pixels.reshape(-1, 2)
    return {"problem_id": ids, "camera_id": np.ones(len(ids), dtype=np.int64), "X": world[:, 0], "Y": world[:, 1],
            "Z": world[:, 2], "u": pixels[:, 0], "v": pixels[:, 1]}


def write_cameras(path: str | Path) -> None:
    """The camera table of the generated problems (Parquet or CSV by extension)."""
    import pyarrow as pa
    import pyarrow.csv
    import pyarrow.parquet

    if str(path).endswith(".csv"):
        Path(path).write_text("camera_id,model,width,height,params\n"
                              f"1,PINHOLE,640,480,{' '.join(str(v) for v in CAMERA['params'])}\n")
        return
    pa.parquet.write_table(pa.table({k: [v] for k, v in CAMERA.items()}), path)


def write_observations(path: str | Path, problems: int, n: int, seed: int = 0, block: int = 20_000,
                       interleaved: bool = False, **kw: Any) -> int:
    """A Parquet observation table written ``block`` problems at a time (bounded memory); returns the rows.
    ``interleaved``: within each block, row k of every problem, then row k + 1, ... (problems not contiguous)."""
    import pyarrow as pa
    import pyarrow.parquet

    writer = None
    rows = 0
    for k, start in enumerate(range(0, problems, block)):
        cols = synthetic_problems(min(block, problems - start), n, seed=seed + k, first_id=start, **kw)
        table = pa.table(cols)
        if interleaved:
            count = table.num_rows // n
            table = table.take(pa.array(np.arange(count * n).reshape(count, n).T.ravel()))
        writer = writer or pa.parquet.ParquetWriter(path, table.schema)
        writer.write_table(table)
        rows += table.num_rows
    if writer is not None:
        writer.close()
    return rows


def _packed(problems: int, n: int, seed: int, outliers: float = 0.0) -> tuple[
        NDArray[np.float64], NDArray[np.float64], NDArray[np.int64], Camera, dict[str, NDArray[Any]]]:
    cols = synthetic_problems(problems, n, seed=seed, outliers=outliers)
    obj = np.column_stack([cols["X"], cols["Y"], cols["Z"]])
    img = np.column_stack([cols["u"], cols["v"]])
    offsets = np.arange(problems + 1, dtype=np.int64) * n
    cam = Camera.colmap(CAMERA["model"], CAMERA["params"], CAMERA["width"], CAMERA["height"], pixel_origin="corner")
    return obj, img, offsets, cam, cols


def _cpu_seconds() -> float:
    u = resource.getrusage(resource.RUSAGE_SELF)
    return u.ru_utime + u.ru_stime


def _rate(fn: Callable[[], object], problems: int, repeats: int, warmup: bool = False) -> tuple[float, float]:
    """The median problems per second of ``repeats`` runs, and the median CPU seconds of this process per
    problem (which shows whether a slower wall time comes from extra work or from a busy machine)."""
    if warmup:
        fn()
    times: list[float] = []
    cpu: list[float] = []
    for _ in range(repeats):
        c, t = _cpu_seconds(), time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
        cpu.append(_cpu_seconds() - c)
    return problems / float(np.median(times)), float(np.median(cpu)) / problems


def threads_throughput(n: int, problems: int, repeats: int, method: str = "auto") -> dict[str, Any]:
    """Problems per second of solve_pnp_batch on 1 and 2 threads (median of ``repeats``), the two taking turns
    run by run so that a change of the machine's speed during the case touches both alike; the speedup is also
    the median of the ratios of neighbouring runs."""
    from ..batch import solve_pnp_batch

    obj, img, off, cam, _ = _packed(problems, n, seed=n, outliers=0.3 if method == "ransac" else 0.0)
    times: dict[int, list[float]] = {1: [], 2: []}
    cpu: dict[int, list[float]] = {1: [], 2: []}
    for _ in range(repeats):
        for threads in (1, 2):
            c, t = _cpu_seconds(), time.perf_counter()
            solve_pnp_batch(obj, img, off, cam, method=method, threads=threads)
            times[threads].append(time.perf_counter() - t)
            cpu[threads].append(_cpu_seconds() - c)
    out: dict[str, Any] = {}
    for threads in (1, 2):
        rate = problems / float(np.median(times[threads]))
        per_problem = float(np.median(cpu[threads])) / problems
        out[f"threads_{threads}"] = rate
        out[f"cpu_us_per_problem_{threads}"] = 1e6 * per_problem
        out[f"cores_used_{threads}"] = per_problem * rate  # CPU seconds per wall second: < threads on a busy machine
    out["speedup"] = float(np.median(np.asarray(times[1]) / np.asarray(times[2])))
    out["load_average"] = os.getloadavg()[0]
    return out


def cluster_throughput(n: int, problems: int, repeats: int, partitions: int = 8) -> float:
    """Problems per second of resect.dask.solve_pnp on a LocalCluster of 2 single-thread worker processes."""
    import importlib

    import pandas as pd

    from .. import dask as rdask

    # (dask's functions carry no annotations: called through Any)
    dd: Any = importlib.import_module("dask.dataframe")
    distributed: Any = importlib.import_module("dask.distributed")
    Client, LocalCluster = distributed.Client, distributed.LocalCluster

    _, _, _, _, cols = _packed(problems, n, seed=n)
    ddf = dd.from_pandas(pd.DataFrame(cols).set_index("problem_id"), npartitions=partitions)
    ddf = ddf.persist()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        ddf = client.persist(ddf)
        rate: float = _rate(lambda: rdask.solve_pnp(ddf, [CAMERA], threads=1).compute(), problems, repeats,
                            warmup=True)[0]
        return rate


def large_run(workdir: str | Path, rows: int, n: int, threads: int | None = None, method: str = "auto",
              interleaved: bool = False) -> dict[str, Any]:
    """``resect batch`` on a generated table of ``rows`` rows in a subprocess: time and memory peak."""
    folder = Path(workdir)
    folder.mkdir(parents=True, exist_ok=True)
    obs, cams, out = folder / "observations.parquet", folder / "cameras.parquet", folder / "results.parquet"
    problems = rows // n
    t = time.perf_counter()
    rows = write_observations(obs, problems, n, seed=7, interleaved=interleaved,
                              outliers=0.2 if method == "ransac" else 0.0)
    generate = time.perf_counter() - t
    write_cameras(cams)
    args = [str(obs), "--cameras", str(cams), "--out", str(out), "--quiet", "--method", method]
    if threads:
        args += ["--threads", str(threads)]
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", _PEAK_REPORTING_BATCH, *args], capture_output=True, text=True)
    seconds = time.perf_counter() - t
    if proc.returncode != 0:
        raise RuntimeError(f"resect batch failed: {proc.stdout}{proc.stderr}")
    log, _, peak_kib = proc.stdout.strip().rpartition("\n")
    import pyarrow.parquet as pq

    res = pq.read_table(out, columns=["error"]).column(0).to_pylist()
    return {"rows": rows, "n": n, "problems": problems, "method": method, "interleaved": interleaved,
            "generate_seconds": generate, "seconds": seconds, "problems_per_second": problems / seconds,
            "peak_resident_mib": int(peak_kib) / 1024, "failed": sum(1 for e in res if e),
            "input_mib": obs.stat().st_size / 2**20, "log": log.strip()}


# ``resect batch`` that prints its own peak resident set (VmHWM, KiB) last: the rusage of a child would also count
# the pages of this process at fork time.
_PEAK_REPORTING_BATCH = """
import sys
from resect.cli import main
rc = main(["batch", *sys.argv[1:]])
print(next(l.split()[1] for l in open("/proc/self/status") if l.startswith("VmHWM")))
sys.exit(rc)
"""


def run(out_dir: str | Path = "bench/results/batch", problems: int | None = None, repeats: int = 3, large_rows: int = 10_000_000,
        large_n: int = 50, with_cluster: bool = True) -> dict[str, Any]:
    """The whole benchmark; writes ``out_dir/results.json``."""
    report: dict[str, Any] = {"machine": {"cpus": os.cpu_count()}, "throughput": {}, "cluster": {}}
    for n in (10, 100):
        count = problems or (4000 if n == 10 else 1000)
        report["throughput"][f"n={n}"] = {"problems": count, **threads_throughput(n, count, repeats)}
        report["throughput"][f"n={n} ransac 30% outliers"] = {
            "problems": count // 4, **threads_throughput(n, count // 4, repeats, method="ransac")}
        if with_cluster:
            report["cluster"][f"n={n}"] = {"problems": count, "problems_per_second":
                                           cluster_throughput(n, count, repeats)}
    report["maxrss_mib_after_throughput"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    if large_rows:
        import tempfile

        for key, method, interleaved in (("large", "auto", False), ("large_interleaved_ransac", "ransac", True)):
            with tempfile.TemporaryDirectory(prefix="resect-batch-") as work:  # the table stays out of the tree
                report[key] = large_run(work, large_rows, large_n, method=method, interleaved=interleaved)
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    (Path(out_dir) / "results.json").write_text(json.dumps(report, indent=2))
    return report


def table(report: dict[str, Any]) -> str:
    """The figures as a text table."""
    lines = ["case                         problems   1 thread/s  2 threads/s  speedup  cpu us/problem (1, 2)  "
             "cores used (1, 2)  cluster/s  load"]
    for key, r in report["throughput"].items():
        c = report["cluster"].get(key, {}).get("problems_per_second")
        lines.append(f"{key:<28} {r['problems']:>8} {r['threads_1']:>12,.0f} {r['threads_2']:>12,.0f} "
                     f"{r['speedup']:>8.2f}  {r['cpu_us_per_problem_1']:>9.0f} {r['cpu_us_per_problem_2']:>9.0f}    "
                     f"{r['cores_used_1']:>8.2f} {r['cores_used_2']:>6.2f}     "
                     f"{'' if c is None else f'{c:>10,.0f}'}  {r['load_average']:.1f}")
    for key in ("large", "large_interleaved_ransac"):
        if key in report:
            g = report[key]
            lines.append(f"\nresect batch --method {g['method']} on {g['rows']:,} rows "
                         f"({'interleaved' if g['interleaved'] else 'contiguous'}, n = {g['n']}, "
                         f"{g['problems']:,} problems): {g['seconds']:.1f} s, {g['problems_per_second']:,.0f} "
                         f"problems/s, peak resident {g['peak_resident_mib']:.0f} MiB, {g['failed']} failed")
    return "\n".join(lines)
