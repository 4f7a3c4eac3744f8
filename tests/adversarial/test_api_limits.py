"""The limits of docs/reliability.md ("Limits"): each limit passes validation (the call then fails on a later
argument made bad on purpose, or runs and is cheap) and the limit + 1 raises InputError naming the argument;
the counts that would allocate without a bound are refused in a process with 2 GiB of address space, which exits
normally with the InputError printed, not killed by a signal."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from typing import Any, Callable

import numpy as np
import pytest

import resect as rs
from resect._validate import max_threads

S = rs.sim.wang_zhao_scene(8, seed=5)
OBJ, IMG, CAM = S.object_points, S.image_points, S.camera
G = rs.sim.chen_chang_scene(10, seed=5)
IDENTITY = rs.Pose(np.eye(3), np.zeros(3))
DEVICE = rs.CatadioptricDevice()
RAYMAP = DEVICE.ray_map(8, 8)
BATCH = dict(object_points=OBJ, image_points=IMG, offsets=[0, 8], cameras=CAM)


def _gpnp_points(n: int) -> np.ndarray:
    return np.random.default_rng(0).normal(size=(n, 3))


# id, call(value, later): ``later`` False makes an argument checked after the limited one bad, so that a
# limit which passes validation ends on that argument (named ``after``); the limit; the argument named
LIMITS: list[tuple[str, Callable[[Any, bool], Any], int, str, str | None]] = [
    ("solve_pnp.max_iterations", lambda v, ok: rs.solve_pnp(OBJ, IMG, CAM, max_iterations=v,
                                                            ambiguity_significance=0.05 if ok else 2.0),
     10**6, "max_iterations", "ambiguity_significance"),
    ("refine_pose.max_iterations", lambda v, ok: rs.refine_pose(S.pose_true, OBJ, IMG, CAM if ok else "x",
                                                                max_iterations=v),
     10**6, "max_iterations", "camera"),
    ("WangZhaoOptions.max_iterations", lambda v, ok: rs.solve_pnp(OBJ, IMG, CAM, "wang-zhao",
                                                                  wang_zhao=rs.WangZhaoOptions(max_iterations=v),
                                                                  prior=None if ok else "x"),
     10**6, "max_iterations", "prior"),
    ("ransac_pnp.max_iterations", lambda v, ok: rs.ransac_pnp(OBJ, IMG, CAM, max_iterations=v, seed=0 if ok else "a"),
     10**6, "max_iterations", "seed"),
    ("ransac_pnp.min_iterations", lambda v, ok: rs.ransac_pnp(OBJ, IMG, CAM, min_iterations=v, seed=0 if ok else "a"),
     10**6, "min_iterations", "seed"),
    ("ransac_gpnp.max_iterations", lambda v, ok: rs.ransac_gpnp(G.object_points, G.rays, max_iterations=v,
                                                                seed=0 if ok else "a"),
     10**6, "max_iterations", "seed"),
    ("solve_pnp_batch.max_iterations", lambda v, ok: rs.solve_pnp_batch(**BATCH, max_iterations=v,
                                                                        sigma_px=None if ok else -1),
     10**6, "max_iterations", "sigma_px"),
    ("solve_pnp_batch.threads", lambda v, ok: rs.solve_pnp_batch(**BATCH, threads=v, max_iterations=100 if ok else 0),
     max_threads(), "threads", "max_iterations"),
    ("solve_gpnp.triples", lambda v, ok: rs.solve_gpnp(G.object_points, G.rays, "auto" if ok else "nope", triples=v),
     10**5, "triples", "method"),
    ("solve_gpnp.triples_x_points", lambda v, ok: rs.solve_gpnp(_gpnp_points(v), G.rays, "auto" if ok else "nope",
                                                                triples=10**5),
     10**4, "triples", "method"),
    ("solve_gpnp.max_starts", lambda v, ok: rs.solve_gpnp(G.object_points, G.rays, "auto" if ok else "nope",
                                                          max_starts=v),
     10**5, "max_starts", "method"),
    ("sim.wang_zhao_scene.n", lambda v, ok: rs.sim.wang_zhao_scene(n=v, noise_px=0.0 if ok else "a"),
     10**6, "n", "noise_px"),
    ("sim.chen_chang_scene.n_rays", lambda v, ok: rs.sim.chen_chang_scene(n_rays=v, w_deg=50.0 if ok else "a"),
     10**6, "n_rays", "w_deg"),
    ("CatadioptricDevice.ray_map.rows", lambda v, ok: DEVICE.ray_map(v, 4 if ok else 3), 10**5, "rows", "cols"),
    ("CatadioptricDevice.ray_map.rows_x_cols", lambda v, ok: DEVICE.ray_map(v, 1000), 1000, "rows", None),
    ("matching_curve.samples", lambda v, ok: rs.matching_curve([0, 0, -20], [0, 0, 1], RAYMAP, IDENTITY, samples=v,
                                                              tolerance=1e-6 if ok else -1.0),
     10**4, "samples", "tolerance"),
    ("Camera.width", lambda v, ok: rs.Camera.from_params("pinhole", [800, 800, 320, 240, 0], v, 480 if ok else 0),
     2**31 - 1, "width", "height"),
    ("Rig.rays.camera_index", lambda v, ok: rs.Rig([CAM] * 3, [IDENTITY] * 3).rays(v, IMG if ok else "abc"), 2,
     "camera_index", "pixels"),
]


@pytest.mark.parametrize("call, limit, argument, after", [pytest.param(*r[1:], id=r[0]) for r in LIMITS])
def test_limit(call: Callable[[Any, bool], Any], limit: int, argument: str, after: str | None) -> None:
    if after is None:
        call(limit, True)  # cheap: runs
    else:
        with pytest.raises(rs.InputError) as passed:
            call(limit, False)
        assert passed.value.argument == after, str(passed.value)
    with pytest.raises(rs.InputError) as refused:
        call(limit + 1, True)
    assert refused.value.argument == argument, str(refused.value)
    assert refused.value.reason == "out_of_range"


SCRIPT = """
import resource, sys
resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))
import numpy as np
import resect as rs
s = rs.sim.wang_zhao_scene(8)
g = rs.sim.chen_chang_scene(10)
identity = rs.Pose(np.eye(3), np.zeros(3))
try:
    {call}
except rs.InputError as err:
    print("InputError", err.argument, err)
    sys.exit(0)
print("no error")
sys.exit(3)
"""

ALLOCATIONS = [
    ("solve_gpnp.triples.1e9", "rs.solve_gpnp(g.object_points, g.rays, triples=10**9)", "triples"),
    ("solve_gpnp.triples.2^62", "rs.solve_gpnp(g.object_points, g.rays, 'chen-chang-init', triples=2**62)", "triples"),
    ("solve_gpnp.max_starts.2^62", "rs.solve_gpnp(g.object_points, g.rays, 'chen-chang', max_starts=2**62)", "max_starts"),
    ("sim.wang_zhao_scene.n", "rs.sim.wang_zhao_scene(n=10**10)", "n"),
    ("sim.chen_chang_scene.n_rays", "rs.sim.chen_chang_scene(n_rays=10**10)", "n_rays"),
    ("CatadioptricDevice.ray_map", "rs.CatadioptricDevice(500).ray_map(10**5, 10**5)", "rows"),
    ("matching_curve.samples", "rs.matching_curve([0, 0, -20], [0, 0, 1], rs.CatadioptricDevice().ray_map(8, 8), "
                               "identity, samples=10**10)", "samples"),
    ("solve_pnp_batch.threads", "rs.solve_pnp_batch(s.object_points, s.image_points, [0, 8], s.camera, "
                                "threads=10000)", "threads"),
    ("ransac_pnp.max_iterations", "rs.ransac_pnp(s.object_points, s.image_points, s.camera, max_iterations=2**62)",
     "max_iterations"),
]


@pytest.mark.skipif(sys.platform != "linux", reason="RLIMIT_AS is enforced on Linux")
@pytest.mark.parametrize("call, argument", [pytest.param(*r[1:], id=r[0]) for r in ALLOCATIONS])
def test_refused_before_allocating(call: str, argument: str) -> None:
    script = textwrap.dedent(SCRIPT).replace("{call}", call)
    env = {**os.environ, "RAYON_NUM_THREADS": "2"}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 0, f"exit {done.returncode}: {done.stdout}{done.stderr}"
    assert done.stdout.startswith(f"InputError {argument} "), done.stdout + done.stderr
