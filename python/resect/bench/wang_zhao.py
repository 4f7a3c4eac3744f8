"""The simulated experiments of Wang & Zhao 2019 (IEEE Access 7), Section V.A, Figs. 6-10, for every method of
ours and every installed peer, on the same scenes (``rs.sim.wang_zhao_scene``: f = 800 px, 640 x 480, points in
[-2,2]^2 x [0,4] or z = 0, random attitude; the camera distance follows the simulator's documented rule, the paper
leaves it unspecified).

Experiments:
- ``points``: n = 4..15, sigma = 3 px (Figs. 6 and 7), non-coplanar and coplanar.
- ``noise``: sigma = 0..6 px step 0.5, n = 4 (Figs. 8 and 9), non-coplanar and coplanar.
- ``tilt``: attitude 0..80 deg step 10, sigma = 2 px, n = 4, non-coplanar (Fig. 10): the correct-pose rate.

For every cell and method: mean and median attitude error e_att (deg) and position error e_pos (%), the share of bad
poses (e_att >= 10 deg), the correct-pose rate (e_att < 5 deg), failures (no pose returned) and the median time.
A failure (no pose) counts as a bad pose and is left out of the means; a method that does not apply to a cell
(too few points, or coplanar-only on a non-coplanar scene) is left out of that cell. ``lm-from-truth`` (Levenberg-Marquardt on the
reprojection error started at the true pose) is the reference a method cannot beat on average.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike

from .. import _resect
from ..metrics import attitude_error_deg, position_error_pct
from ..pose import Pose
from ..solve import PNP_METHODS, PnpMethod, refine_pose, solve_pnp
from . import peers as peer_lib
from .._progress import Progress

BAD_DEG = 10.0
CORRECT_DEG = 5.0
REFERENCE = "lm-from-truth"


@dataclass
class Cell:
    """One point of a figure: its scenes' errors for every method."""

    experiment: str
    coplanar: bool
    x: float
    att: dict[str, list[float]] = field(default_factory=dict)
    pos: dict[str, list[float]] = field(default_factory=dict)
    seconds: dict[str, list[float]] = field(default_factory=dict)

    def add(self, method: str, att: float, pos: float, seconds: float) -> None:
        self.att.setdefault(method, []).append(att)
        self.pos.setdefault(method, []).append(pos)
        self.seconds.setdefault(method, []).append(seconds)

    def summary(self) -> dict[str, Any]:
        out = {}
        for m, att in self.att.items():
            a = np.array(att)
            p = np.array(self.pos[m])
            ok = np.isfinite(a)
            out[m] = {
                "trials": int(a.size),
                "failures": int((~ok).sum()),
                "mean_att_deg": float(a[ok].mean()) if ok.any() else None,
                "median_att_deg": float(np.median(a[ok])) if ok.any() else None,
                "mean_pos_pct": float(p[ok].mean()) if ok.any() else None,
                "median_pos_pct": float(np.median(p[ok])) if ok.any() else None,
                "bad_rate": float(np.mean(~ok | (a >= BAD_DEG))),
                "correct_rate": float(np.mean(ok & (a < CORRECT_DEG))),
                "median_us": float(np.median(self.seconds[m]) * 1e6),
            }
        return {"experiment": self.experiment, "coplanar": self.coplanar, "x": self.x, "methods": out}


def _errors(truth: Pose, R: ArrayLike, t: ArrayLike) -> tuple[float, float]:
    pose = Pose(R, t)
    return attitude_error_deg(truth.R, pose.R), position_error_pct(truth.center, pose.center)


def run_cell(experiment: str, coplanar: bool, x: float, n: int, sigma: float, tilt: float | None, trials: int,
             seed: int, ours: list[str], peers: dict[str, Any]) -> Cell:
    """Every method on ``trials`` scenes of one cell (scene seeds ``seed .. seed + trials - 1``)."""
    from ..sim import wang_zhao_scene

    cell = Cell(experiment, coplanar, x)
    for k in range(trials):
        s = wang_zhao_scene(n=n, noise_px=sigma, coplanar=coplanar, attitude_deg=tilt, seed=seed + k)
        K = np.array([[800.0, 0.0, 319.5], [0.0, 800.0, 239.5], [0.0, 0.0, 1.0]])
        camera = s.camera
        assert camera is not None  # a central scene
        for m in ours:
            t0 = time.perf_counter()
            try:
                pose = solve_pnp(s.object_points, s.image_points, camera, method=cast("PnpMethod", m))
                e = _errors(s.pose_true, pose.R, pose.t)
            except (_resect.InputError, _resect.DegenerateError):
                continue  # the method does not apply here (too few points, or the wrong kind of scene)
            except _resect.ResectError:
                e = (np.nan, np.nan)
            cell.add(m, *e, time.perf_counter() - t0)
        for name, peer in peers.items():
            if name in peer_lib.PLANAR_ONLY and not coplanar:
                continue
            t0 = time.perf_counter()
            r = peer(s.object_points, s.image_points, K)
            dt = time.perf_counter() - t0
            cell.add(name, *(_errors(s.pose_true, *r) if r is not None else (np.nan, np.nan)), dt)
        t0 = time.perf_counter()
        ref = refine_pose(s.pose_true, s.object_points, s.image_points, camera)
        cell.add(REFERENCE, *_errors(s.pose_true, ref.R, ref.t), time.perf_counter() - t0)
    return cell


def cells(trials: int) -> list[tuple[str, bool, float, int, float, float | None]]:
    """(experiment, coplanar, x, n, sigma, tilt) of every cell of Figs. 6-10."""
    out: list[tuple[str, bool, float, int, float, float | None]] = []
    for coplanar in (False, True):
        out += [("points", coplanar, float(n), n, 3.0, None) for n in range(4, 16)]
        out += [("noise", coplanar, float(s), 4, float(s), None) for s in np.arange(0.0, 6.01, 0.5)]
    out += [("tilt", False, float(a), 4, 2.0, float(a)) for a in range(0, 81, 10)]
    return out


def run(trials: int = 1000, out_dir: str | Path = "bench/results/wang-zhao", methods: list[str] | None = None,
        with_peers: bool = True, seed: int = 20190325, progress: bool = True) -> dict[str, Any]:
    """Run every experiment, write ``results.json`` and the figures to ``out_dir``, return the results."""
    ours = [m for m in (methods or PNP_METHODS)]
    peers = peer_lib.available_peers() if with_peers else {}
    todo = cells(trials)
    results = []
    bar = Progress("wang-zhao", len(todo), progress)
    for i, (exp, cop, x, n, sigma, tilt) in enumerate(todo):
        cell_seed = seed + 100_003 * i
        results.append(run_cell(exp, cop, x, n, sigma, tilt, trials, cell_seed, ours, peers).summary())
        bar.update(i + 1, f"{exp} {'coplanar' if cop else 'non-coplanar'} x={x:g}")
    bar.close()
    report = {
        "protocol": "Wang & Zhao 2019 Section V.A via resect.sim.wang_zhao_scene",
        "trials": trials,
        "seed": seed,
        "bad_deg": BAD_DEG,
        "correct_deg": CORRECT_DEG,
        "peers": peer_lib.versions(),
        "methods": ours + list(peers) + [REFERENCE],
        "cells": results,
    }
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    try:
        from ..plots import wang_zhao_figures

        wang_zhao_figures(report, out)
    except ImportError:
        if progress:
            sys.stderr.write("matplotlib is not installed: figures skipped (pip install resect[plot])\n")
    return report


def table(report: dict[str, Any], experiment: str, coplanar: bool, key: str) -> str:
    """A plain-text table of one statistic of one experiment: a row per method, a column per x (a method that
    applied to fewer than half of a cell's scenes shows '-')."""
    rows = [c for c in report["cells"] if c["experiment"] == experiment and c["coplanar"] == coplanar]
    xs = [c["x"] for c in rows]
    head = f"{'method':<20}" + "".join(f"{x:>9g}" for x in xs)
    lines = [head]
    for m in report["methods"]:
        vals = []
        for c in rows:
            entry = c["methods"].get(m, {})
            v = entry.get(key) if entry.get("trials", 0) >= 0.5 * report["trials"] else None
            vals.append(f"{v:>9.4g}" if v is not None else f"{'-':>9}")
        lines.append(f"{m:<20}" + "".join(vals))
    return "\n".join(lines)
