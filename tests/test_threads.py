"""The Python API called from 8 threads at once (the core releases the GIL) gives the results of serial calls."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import Any, Callable

import numpy as np

import resect as rs


def _jobs() -> list[Callable[[], Any]]:
    jobs: list[Callable[[], Any]] = []
    for k in range(24):
        s = rs.sim.wang_zhao_scene(n=8 + k % 5, noise_px=1.0, coplanar=k % 3 == 0, seed=100 + k)
        g = rs.sim.chen_chang_scene(n_rays=12, w_deg=50.0, s_deg=1.0, seed=200 + k)
        assert g.rays is not None
        jobs.append(lambda s=s: rs.solve_pnp(s.object_points, s.image_points, s.camera))
        jobs.append(lambda s=s, k=k: rs.ransac_pnp(s.object_points, s.image_points, s.camera, seed=k))
        jobs.append(lambda g=g: rs.solve_gpnp(g.object_points, g.rays))
    return jobs


def _key(pose: rs.Pose) -> tuple[bytes, bytes]:
    return np.asarray(pose.R).tobytes(), np.asarray(pose.t).tobytes()


def test_eight_threads_match_serial_calls() -> None:
    jobs = _jobs()
    serial = [_key(job()) for job in jobs]
    with ThreadPoolExecutor(max_workers=8) as pool:
        threaded = list(pool.map(lambda job: _key(job()), jobs * 2))
    assert threaded == serial * 2
