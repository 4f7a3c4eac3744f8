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
  started at the true pose) is the reference. Each noise cell also records the paired comparison of ``auto`` and
  PoseLib on the same devices (devices only one of them solves) and a 95% Wilson interval per success rate.
- ``stereo`` (Section 6, Tables 1-3): see :mod:`resect.bench.chen_chang_stereo`.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, Sequence, cast

import numpy as np

from .. import _resect
from ..gpnp import GpnpMethod, refine_gpnp, solve_gpnp
from ..metrics import point_to_ray_rms, rotation_angle_deg
from ..pose import Pose
from ..rays import Rays
from ..sim import Scene, chen_chang_scene
from . import peers as peer_lib
from .._progress import Progress

SUCCESS_DEG = 1.0
STAGES = ("rotation", "k", "noise", "stereo")
#: Devices per cell and stereo noise draws in quick mode (CI).
QUICK_TRIALS = 2
QUICK_STEREO_TRIALS = 4
PAPER_METHODS = ("chen-chang-init", "chen-chang", "gauss-newton", "levenberg-marquardt")
REFERENCE = "angular-from-truth"


def _stats(rows: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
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


def _measure(scene: Scene, pose: Pose | None, iterations: int, seconds: float) -> dict[str, Any]:
    if pose is None:
        return {"rot": np.nan, "trans": np.nan, "dist": np.nan, "iterations": 0, "seconds": seconds}
    truth = scene.pose_true
    return {"rot": rotation_angle_deg(truth.R, pose.R), "trans": float(np.linalg.norm(truth.t - pose.t)),
            "dist": point_to_ray_rms(pose, scene.object_points, cast(Rays, scene.observations_true)),
            "iterations": iterations, "seconds": seconds}


def run_scene(scene: Scene, methods: list[str], k: int,
              poselib_run: peer_lib.GeneralizedPeer | None) -> dict[str, Any]:
    """Every method on one device."""
    rays = scene.rays
    assert rays is not None  # a generalized scene
    row: dict[str, Any] = {}
    for m in methods:
        t0 = time.perf_counter()
        try:
            pose: Pose | None = solve_gpnp(scene.object_points, rays, cast("GpnpMethod", m), triples=k,
                                           max_starts=0 if m == "chen-chang" else 20)
            it = pose.iterations if pose is not None else 0
        except _resect.ResectError:
            pose, it = None, 0
        row[m] = _measure(scene, pose, it, time.perf_counter() - t0)
    if poselib_run is not None:
        t0 = time.perf_counter()
        r = poselib_run(scene.object_points, rays.origins, rays.directions)
        row["poselib-generalized"] = _measure(scene, None if r is None else Pose(*r), 0, time.perf_counter() - t0)
    t0 = time.perf_counter()
    ref = refine_gpnp(scene.pose_true, scene.object_points, rays)
    row[REFERENCE] = _measure(scene, ref, ref.iterations, time.perf_counter() - t0)
    return row


def cells(trials: int, stages: Sequence[str] = STAGES) -> list[tuple[str, float, int, float, float, int]]:
    """(experiment, x, n, w_deg, s_deg, K) of every cell of the simulation stages among ``stages``."""
    out: list[tuple[str, float, int, float, float, int]] = [
        ("rotation", float(w), 50, float(w), 0.0, 100) for w in range(20, 141, 20)]
    out += [("k", float(k), 50, 50.0, s, k) for s in (0.0, 1.0) for k in (10, 25, 50, 100, 200)]
    out += [("noise", s, n, 50.0, s, 100) for n in (4, 6, 10, 50) for s in (0.5, 1.0, 2.0, 3.0, 4.0, 5.0)]
    return [c for c in out if c[0] in stages]


def wilson_interval(successes: int, trials: int, z: float = 1.959964) -> tuple[float, float]:
    """The 95% Wilson score interval of a binomial proportion."""
    if trials == 0:
        return (0.0, 1.0)
    p = successes / trials
    centre = (p + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * np.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / (1 + z * z / trials)
    return (float(max(0.0, centre - half)), float(min(1.0, centre + half)))


def _sign_test_p(a: int, b: int) -> float:
    """Two-sided exact McNemar (sign) test p-value for a devices only one method solves and b only the other."""
    from math import comb

    m = a + b
    if m == 0:
        return 1.0
    tail = sum(comb(m, i) for i in range(min(a, b) + 1)) / 2.0**m
    return float(min(1.0, 2 * tail))


def _paired(rows: list[dict[str, Any]], a: str, b: str) -> dict[str, Any]:
    ok = {m: np.array([r[m]["rot"] < SUCCESS_DEG for r in rows]) for m in (a, b)}
    only_a, only_b = int((ok[a] & ~ok[b]).sum()), int((ok[b] & ~ok[a]).sum())
    return {"methods": [a, b], f"{a}_only": only_a, f"{b}_only": only_b, "sign_test_p": _sign_test_p(only_a, only_b)}


def run(trials: int = 500, out_dir: str | Path = "bench/results/chen-chang", with_peers: bool = True,
        seed: int = 20040701, progress: bool = True, stages: Sequence[str] = STAGES, stereo_trials: int = 100) -> dict[str, Any]:
    """Run the stages, write ``results.json`` (simulations), ``stereo.json`` (Section 6), ``tables.md`` and the
    figures to ``out_dir``, return the results."""
    unknown = set(stages) - set(STAGES)
    if unknown or not stages:
        raise _resect.InputError(f"unknown stages {sorted(unknown)}; choose from {', '.join(STAGES)}")
    todo = cells(trials, stages)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    report: dict[str, Any] = {}
    if todo:
        bar = Progress("chen-chang", len(todo), progress)
        results = []
        for i, (exp, x, n, w, s, k) in enumerate(todo):
            methods = list(PAPER_METHODS) + ["auto"] if exp != "k" else ["chen-chang-init", "chen-chang"]
            poselib_run = (peer_lib.poselib_generalized(float(np.radians(max(3 * s, 0.5))))
                           if with_peers and exp == "noise" else None)
            index = cells(trials).index((exp, x, n, w, s, k))  # the seed does not depend on the stages run
            rows = [run_scene(chen_chang_scene(n_rays=n, w_deg=w, s_deg=s, seed=seed + 100_003 * index + t), methods,
                              k, poselib_run) for t in range(trials)]
            cell = {"experiment": exp, "x": x, "n": n, "w_deg": w, "s_deg": s, "K": k, "methods": _stats(rows)}
            if "poselib-generalized" in rows[0]:
                cell["paired"] = _paired(rows, "auto", "poselib-generalized")
            results.append(cell)
            bar.update(i + 1, f"{exp} x={x:g} n={n}")
        bar.close()
        report = {"protocol": "Chen & Chang 2004 Section 5 via resect.sim.chen_chang_scene", "trials": trials,
                  "seed": seed, "success_deg": SUCCESS_DEG, "peers": peer_lib.versions(), "cells": results}
        (out / "results.json").write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
        try:
            from ..plots import chen_chang_figures

            chen_chang_figures(report, out)
        except ImportError:
            pass
    if "stereo" in stages:
        from . import chen_chang_stereo

        draws = 2 * (stereo_trials + 1)
        bar = Progress("chen-chang stereo", draws, progress)
        done = [0]

        def step(_: int) -> None:
            done[0] += 1
            bar.update(done[0], "Section 6")

        report["stereo"] = chen_chang_stereo.run(trials=stereo_trials, progress=step)
        bar.close()
        (out / "stereo.json").write_text(json.dumps(report["stereo"], indent=1) + "\n", encoding="utf-8")
        try:
            from ..plots import chen_chang_stereo_figure

            chen_chang_stereo_figure(report["stereo"], out)
        except ImportError:
            pass
    # tables.md covers both parts: a part not run now comes from the folder's earlier results.
    tables_report = dict(report)
    if not todo and (out / "results.json").exists():
        tables_report.update(json.loads((out / "results.json").read_text(encoding="utf-8")))
    if "stereo" not in stages and (out / "stereo.json").exists():
        tables_report["stereo"] = json.loads((out / "stereo.json").read_text(encoding="utf-8"))
    (out / "tables.md").write_text(tables_md(tables_report), encoding="utf-8")
    return report


def _pct(v: float) -> str:
    return f"{100 * v:.1f}"


def success_ci_table(report: dict[str, Any]) -> str:
    """auto against PoseLib in every noise cell: success rates with 95% Wilson intervals and the paired counts
    (markdown)."""
    cells_ = [c for c in report.get("cells", []) if c["experiment"] == "noise" and "paired" in c]
    lines = ["| n | S (deg) | auto % [95% CI] | PoseLib % [95% CI] | auto only | PoseLib only | sign test p |",
             "|---|---|---|---|---|---|---|"]
    for c in sorted(cells_, key=lambda c: (c["n"], c["s_deg"])):
        parts = []
        for m in ("auto", "poselib-generalized"):
            st = c["methods"][m]
            k = int(round(st["success_rate"] * st["trials"]))
            lo, hi = wilson_interval(k, st["trials"])
            parts.append(f"{_pct(st['success_rate'])} [{_pct(lo)}, {_pct(hi)}]")
        p = c["paired"]
        lines.append(f"| {c['n']} | {c['s_deg']:g} | {parts[0]} | {parts[1]} | {p['auto_only']} | "
                     f"{p['poselib-generalized_only']} | {p['sign_test_p']:.2f} |")
    return "\n".join(lines)


def _metric_table(cells_: list[dict[str, Any]], metric: str, group: str, x: str, fmt: str = ".4g") -> str:
    out = []
    for g in sorted({c[group] for c in cells_}):
        sub = sorted((c for c in cells_ if c[group] == g), key=lambda c: c[x])
        methods = list(sub[0]["methods"])
        out.append(f"{group} = {g}")
        out.append(f"{'method':<22}" + "".join(f"{c[x]:>10g}" for c in sub))
        for m in methods:
            vals = [c["methods"][m].get(metric) for c in sub]
            out.append(f"{m:<22}" + "".join(f"{v:>10{fmt}}" if v is not None else f"{'-':>10}" for v in vals))
    return "\n".join(out)


def tables_md(report: dict[str, Any]) -> str:
    """Every table of the run as markdown (the simulations, then Section 6)."""
    lines = []
    if report.get("cells"):
        cs = report["cells"]
        noise = [c for c in cs if c["experiment"] == "noise"]
        lines += [f"# Chen & Chang 2004 protocol, {report['trials']} devices per cell", ""]
        if noise:
            lines += ["## success rate (rotation error < 1 deg), W = 50 deg, against S (deg)", "", "```",
                      success_table(report), "```", ""]
            if any("paired" in c for c in noise):
                lines += ["## auto against PoseLib: success rate, 95% Wilson interval, paired counts", "",
                          "Devices only one of the two solves (rotation error < 1 deg), and the two-sided exact "
                          "sign (McNemar) test on them.", "", success_ci_table(report), ""]
            for metric, title in (("median_rot_deg", "median rotation error (deg)"),
                                  ("median_trans", "median translation error"),
                                  ("median_us", "median time per call (us, from Python)")):
                lines += [f"## {title}, W = 50 deg, against S", "", "```",
                          _metric_table(noise, metric, "n", "s_deg"), "```", ""]
        rot = [c for c in cs if c["experiment"] == "rotation"]
        if rot:
            lines += ["## Fig. 5: noise-free, n = 50, against W (deg): mean 3D distance error and iterations", "",
                      "```", _metric_table(rot, "mean_distance_error", "n", "w_deg"), "",
                      _metric_table(rot, "mean_iterations", "n", "w_deg"), "```", ""]
        ks = [c for c in cs if c["experiment"] == "k"]
        if ks:
            lines += ["## Figs. 6a / 7c: against K, W = 50, n = 50 (s_deg 0 then 1): mean 3D distance error", "",
                      "```", _metric_table(ks, "mean_distance_error", "s_deg", "K"), "```", ""]
    if report.get("stereo"):
        from .chen_chang_stereo import tables

        lines.append(tables(report["stereo"]))
    return "\n".join(lines) + "\n"


def success_table(report: dict[str, Any]) -> str:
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
