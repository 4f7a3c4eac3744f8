"""Pose priors on the crane paper's hardest simulated case (Wang & Zhao 2019, Section V.A): coplanar points, n = 4,
sigma = 3 px, random attitude (``rs.sim.wang_zhao_scene``). For every scene: ``auto`` without a prior, LM started
at the truth (the reference), and ``auto`` with each prior:

- ``center``: the camera centre with sigma = 5% of the distance from the camera to the points' centroid, the prior
  centre itself drawn around the truth with that sigma;
- ``gravity``: world -Z measured in the camera frame by a level good to 2 deg (tilted by that noise);
- ``attitude``: the rotation turned by 5 deg noise per axis, sigma 5 deg.

Reported: the share of bad poses (e_att >= 10 deg) and the median attitude error per estimator.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _resect
from ..metrics import attitude_error_deg
from ..sim import Scene, wang_zhao_scene
from ..solve import refine_pose, solve_pnp

BAD_DEG = 10.0
SIGMA_PX = 3.0
ESTIMATORS = ("no prior", "lm-from-truth", "center 5%", "gravity 2 deg", "attitude 5 deg")


def _rotation(rvec: ArrayLike) -> NDArray[np.float64]:
    return _resect.matrix_from_rvec(np.asarray(rvec, dtype=np.float64))


def _priors(scene: Scene, rng: np.random.Generator) -> dict[str, _resect.PosePrior]:
    truth = scene.pose_true
    d = float(np.linalg.norm(truth.center - scene.object_points.mean(axis=0)))
    g_world = np.array([0.0, 0.0, -1.0])
    tilt = _rotation(np.append(rng.normal(0.0, np.radians(2.0), 2), 0.0))
    turn = _rotation(rng.normal(0.0, np.radians(5.0), 3))
    return {
        "center 5%": _resect.PosePrior(center=truth.center + rng.normal(0.0, 0.05 * d, 3), center_sigma=0.05 * d),
        "gravity 2 deg": _resect.PosePrior(gravity=tilt @ truth.R @ g_world, gravity_sigma_deg=2.0,
                                           gravity_world=g_world),
        "attitude 5 deg": _resect.PosePrior(attitude=np.ascontiguousarray(turn @ truth.R), attitude_sigma_deg=5.0),
    }


def run(trials: int = 1000, out_dir: str | Path | None = None, seed: int = 0) -> dict[str, Any]:
    """Run the comparison over ``trials`` scenes; write ``results.json`` to ``out_dir`` when given."""
    rng = np.random.default_rng(seed)
    errors: dict[str, list[float]] = {name: [] for name in ESTIMATORS}
    for k in range(trials):
        s = wang_zhao_scene(4, SIGMA_PX, coplanar=True, seed=10_000 + seed * trials + k)
        camera = s.camera
        assert camera is not None  # a central scene
        poses = {"no prior": solve_pnp(s.object_points, s.image_points, camera, sigma_px=SIGMA_PX),
                 "lm-from-truth": refine_pose(s.pose_true, s.object_points, s.image_points, camera)}
        for name, prior in _priors(s, rng).items():
            poses[name] = solve_pnp(s.object_points, s.image_points, camera, sigma_px=SIGMA_PX, prior=prior)
        for name, pose in poses.items():
            errors[name].append(attitude_error_deg(s.pose_true.R, pose.R))
    report = {
        "protocol": f"wang-zhao coplanar n = 4, sigma = {SIGMA_PX} px, {trials} scenes, seed {seed}",
        "bad_deg": BAD_DEG,
        "estimators": {name: {"bad_rate": float(np.mean(np.asarray(e) >= BAD_DEG)),
                              "median_att_deg": float(np.median(e))} for name, e in errors.items()},
    }
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "results.json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    return report


def table(report: dict[str, Any]) -> str:
    """The report as a text table."""
    lines = [f"{'estimator':<18}{'bad poses':>10}{'median e_att (deg)':>20}"]
    for name, row in report["estimators"].items():
        lines.append(f"{name:<18}{100 * row['bad_rate']:>9.1f}%{row['median_att_deg']:>20.3f}")
    return "\n".join(lines)
