"""The simulations of Chen & Chang 2004 (IEEE TPAMI 26(7)), Section 5, for the paper's methods, our ``auto`` and
PoseLib's generalized absolute pose, on the same devices (``rs.sim.chen_chang_scene``: 50 rays from a disk of
radius 10, random directions, one point per ray at a distance in [10, 500], Euler angles in [0, W], direction noise
uniform within a cone of S degrees).

Experiments:
- ``rotation`` (Fig. 5a-b): noise-free, W = 20..140 deg, n = 50: the 3D distance error (the square root of
  eq. 18's mean) of Algorithm 1 alone (K = 100) and with Algorithm 2, the baselines, and their iterations.
- ``k`` (Figs. 6a and 7c): K = 10, 25, 50, 100, 200 at S = 0 and S = 1 deg, W = 50.
- ``noise`` (Fig. 7a-b): W = 50, S = 0.5..5 deg, n = 4, 6, 10, 50: median rotation error (deg), median translation
  error, success rate (rotation error < 1 deg) and iterations. ``angular-from-truth`` (the angular-error minimum
  started at the true pose) is the reference.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from .. import _resect
from ..gpnp import refine_gpnp, solve_gpnp
from ..metrics import point_to_ray_rms, rotation_angle_deg
from ..pose import Pose
from ..sim import chen_chang_scene
from . import peers as peer_lib
from .progress import Progress

SUCCESS_DEG = 1.0
PAPER_METHODS = ("chen-chang-init", "chen-chang", "gauss-newton", "levenberg-marquardt")
REFERENCE = "angular-from-truth"


def _stats(rows: list[dict]) -> dict:
    out = {}
    for m in rows[0]:
        rot = np.array([r[m]["rot"] for r in rows])
        ok = np.isfinite(rot)
        tr = np.array([r[m]["trans"] for r in rows])
        dist = np.array([r[m]["dist"] for r in rows])
        it = np.array([r[m]["iterations"] for r in rows])
        out[m] = {
            "trials": len(rows),
            "failures": int((~ok).sum()),
            "median_rot_deg": float(np.median(rot[ok])) if ok.any() else None,
            "mean_rot_deg": float(np.mean(rot[ok])) if ok.any() else None,
            "median_trans": float(np.median(tr[ok])) if ok.any() else None,
            "mean_distance_error": float(np.mean(dist[ok])) if ok.any() else None,
            "success_rate": float(np.mean(ok & (rot < SUCCESS_DEG))),
            "mean_iterations": float(np.mean(it[ok])) if ok.any() else None,
            "median_us": float(np.median([r[m]["seconds"] for r in rows]) * 1e6),
        }
    return out


def _measure(scene, pose: Pose | None, iterations: int, seconds: float) -> dict:
    if pose is None:
        return {"rot": np.nan, "trans": np.nan, "dist": np.nan, "iterations": 0, "seconds": seconds}
    truth = scene.pose_true
    return {"rot": rotation_angle_deg(truth.R, pose.R), "trans": float(np.linalg.norm(truth.t - pose.t)),
            "dist": point_to_ray_rms(pose, scene.object_points, scene.observations_true),
            "iterations": iterations, "seconds": seconds}


def run_scene(scene, methods: list[str], k: int, poselib_run) -> dict:
    """Every method on one device."""
    row = {}
    for m in methods:
        t0 = time.perf_counter()
        try:
            pose = solve_gpnp(scene.object_points, scene.rays, m, triples=k, max_starts=0 if m == "chen-chang" else 20)
            it = pose.iterations
        except _resect.ResectError:
            pose, it = None, 0
        row[m] = _measure(scene, pose, it, time.perf_counter() - t0)
    if poselib_run is not None:
        t0 = time.perf_counter()
        r = poselib_run(scene.object_points, scene.rays.origins, scene.rays.directions)
        row["poselib-generalized"] = _measure(scene, None if r is None else Pose(*r), 0, time.perf_counter() - t0)
    t0 = time.perf_counter()
    ref = refine_gpnp(scene.pose_true, scene.object_points, scene.rays)
    row[REFERENCE] = _measure(scene, ref, ref.iterations, time.perf_counter() - t0)
    return row


def cells(trials: int):
    """(experiment, x, n, w_deg, s_deg, K) of every cell."""
    out: list[tuple[str, float, int, float, float, int]] = [
        ("rotation", float(w), 50, float(w), 0.0, 100) for w in range(20, 141, 20)]
    out += [("k", float(k), 50, 50.0, s, k) for s in (0.0, 1.0) for k in (10, 25, 50, 100, 200)]
    out += [("noise", s, n, 50.0, s, 100) for n in (4, 6, 10, 50) for s in (0.5, 1.0, 2.0, 3.0, 4.0, 5.0)]
    return out


def run(trials: int = 500, out_dir: str | Path = "bench/results/chen-chang", with_peers: bool = True,
        seed: int = 20040701, progress: bool = True) -> dict:
    """Run every experiment, write ``results.json`` and the figures to ``out_dir``, return the results."""
    todo = cells(trials)
    bar = Progress("chen-chang", len(todo), progress)
    results = []
    for i, (exp, x, n, w, s, k) in enumerate(todo):
        methods = list(PAPER_METHODS) + ["auto"] if exp != "k" else ["chen-chang-init", "chen-chang"]
        poselib_run = peer_lib.poselib_generalized(np.radians(max(3 * s, 0.5))) if with_peers and exp == "noise" else None
        rows = [run_scene(chen_chang_scene(n_rays=n, w_deg=w, s_deg=s, seed=seed + 100_003 * i + t), methods, k,
                          poselib_run) for t in range(trials)]
        results.append({"experiment": exp, "x": x, "n": n, "w_deg": w, "s_deg": s, "K": k,
                        "methods": _stats(rows)})
        bar.update(i + 1, f"{exp} x={x:g} n={n}")
    bar.close()
    report = {"protocol": "Chen & Chang 2004 Section 5 via resect.sim.chen_chang_scene", "trials": trials,
              "seed": seed, "success_deg": SUCCESS_DEG, "peers": peer_lib.versions(), "cells": results}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    try:
        from ..plots import chen_chang_figures

        chen_chang_figures(report, out)
    except ImportError:
        pass
    return report


def success_table(report: dict) -> str:
    """Success rates (rotation error < 1 deg) of the noise experiment: a row per (method, n), a column per S."""
    cells_ = [c for c in report["cells"] if c["experiment"] == "noise"]
    ss = sorted({c["s_deg"] for c in cells_})
    ns = sorted({c["n"] for c in cells_})
    methods = list(cells_[0]["methods"])
    lines = [f"{'method':<22}{'n':>4}" + "".join(f"{s:>8g}" for s in ss)]
    for m in methods:
        for n in ns:
            vals = []
            for s in ss:
                c = next(c for c in cells_ if c["n"] == n and c["s_deg"] == s)
                v = c["methods"].get(m, {}).get("success_rate")
                vals.append(f"{v:>8.3f}" if v is not None else f"{'-':>8}")
            lines.append(f"{m:<22}{n:>4}" + "".join(vals))
    return "\n".join(lines)
