"""Device-by-device comparison of ``auto`` and PoseLib's ``estimate_generalized_absolute_pose`` on the noise cells
of the Chen & Chang benchmark (the same devices, seeds and PoseLib settings as :mod:`resect.bench.chen_chang`).

For every device where exactly one of the two has a rotation error below 1 deg it records both errors, the
angular-error minimum started from the true pose (the reference), the sum of squared angles and the sum of squared
tangents (PoseLib's image-plane objective without its robust loss) at both poses, and where our angular refinement
started from PoseLib's pose ends. Run: ``python -m resect.bench.chen_chang_devices [OUT.json]``.
"""

from __future__ import annotations

import json
import sys
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _resect
from ..gpnp import refine_gpnp, solve_gpnp
from ..metrics import rotation_angle_deg
from ..pose import Pose
from ..rays import Rays
from ..sim import Scene, chen_chang_scene
from . import chen_chang, peers


def objectives(pose: Pose, points: NDArray[np.float64], rays: Rays) -> dict[str, Any]:
    """Sum of squared angles and of squared tangents between each ray and the direction to its point."""
    w = points @ pose.R.T + pose.t - rays.origins
    w /= np.linalg.norm(w, axis=1)[:, None]
    angle = np.arccos(np.clip(np.sum(w * rays.directions, axis=1), -1, 1))
    return {"angles2": float(np.sum(angle**2)), "tangents2": float(np.sum(np.tan(np.minimum(angle, 1.5)) ** 2))}


def compare_device(scene: Scene, poselib_run: peers.GeneralizedPeer) -> dict[str, Any] | None:
    """The record of one device, or None when both or neither succeed."""
    rays = scene.rays
    assert rays is not None  # a generalized scene
    try:
        auto: Pose | None = solve_gpnp(scene.object_points, rays, "auto")
    except _resect.ResectError:
        auto = None
    r = poselib_run(scene.object_points, rays.origins, rays.directions)
    theirs = Pose(*r) if r is not None else None
    err = {k: rotation_angle_deg(scene.pose_true.R, p.R) if p is not None else float("nan")
           for k, p in (("auto", auto), ("poselib", theirs))}
    if (err["auto"] < chen_chang.SUCCESS_DEG) == (err["poselib"] < chen_chang.SUCCESS_DEG):
        return None
    ref = refine_gpnp(scene.pose_true, scene.object_points, rays)
    out: dict[str, Any] = {"rot_deg": err, "reference_rot_deg": rotation_angle_deg(scene.pose_true.R, ref.R),
                           "reference": objectives(ref, scene.object_points, rays)}
    if auto is not None:
        out["auto"] = objectives(auto, scene.object_points, rays)
        out["auto_to_reference_deg"] = rotation_angle_deg(auto.R, ref.R)
    if theirs is not None:
        out["poselib"] = objectives(theirs, scene.object_points, rays)
        refined = refine_gpnp(theirs, scene.object_points, rays)
        if auto is not None:
            out["poselib_refined_to_auto_deg"] = rotation_angle_deg(refined.R, auto.R)
    return out


def run(trials: int = 500, seed: int = 20040701) -> dict[str, Any]:
    """Every noise cell: the devices where exactly one of auto and PoseLib succeeds, and a summary."""
    all_cells = chen_chang.cells(trials)
    cells: list[dict[str, Any]] = []
    for index, (exp, x, n, w, s, k) in enumerate(all_cells):
        if exp != "noise":
            continue
        run_poselib = peers.poselib_generalized(float(np.radians(max(3 * s, 0.5))))
        if run_poselib is None:
            raise _resect.InputError("PoseLib is not installed (pip install resect[compare])")
        devices = []
        for t in range(trials):
            scene = chen_chang_scene(n_rays=n, w_deg=w, s_deg=s, seed=seed + 100_003 * index + t)
            rec = compare_device(scene, run_poselib)
            if rec is not None:
                devices.append({"device": t, **rec})
        cells.append({"n": n, "s_deg": s, "devices": devices})
    flat = [d for c in cells for d in c["devices"]]
    both = [d for d in flat if "auto" in d and "poselib" in d]
    summary = {
        "devices_one_succeeds": len(flat),
        "auto_only": sum(d["rot_deg"]["auto"] < chen_chang.SUCCESS_DEG for d in flat),
        "auto_at_reference": sum(d.get("auto_to_reference_deg", np.inf) < 1e-5 for d in flat),
        "auto_lower_angles2": sum(d["auto"]["angles2"] <= d["poselib"]["angles2"] for d in both),
        "auto_lower_tangents2": sum(d["auto"]["tangents2"] <= d["poselib"]["tangents2"] for d in both),
        "poselib_refined_reaches_auto": sum(d.get("poselib_refined_to_auto_deg", np.inf) < 1e-5 for d in both),
        "with_both_poses": len(both),
    }
    return {"protocol": __doc__.split("\n\n")[1].strip(), "trials": trials, "seed": seed, "summary": summary,
            "cells": cells}


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    out = args[0] if args else "bench/results/chen-chang/auto_vs_poselib_devices.json"
    report = run()
    with open(out, "w", encoding="utf-8") as f:
        json.dump(report, f, indent=1)
        f.write("\n")
    print(json.dumps(report["summary"], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
