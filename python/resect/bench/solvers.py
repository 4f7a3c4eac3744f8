"""``resect bench solvers``: the minimal solvers against PoseLib's on the same random instances, in one run.

The instances follow PoseLib's benchmark protocol: a rotation uniform on SO(3), a translation in [-1, 1]^3, and
points seen along random bearings within a 70 deg field of view at depths in [0.1, 10] (for the generalized
solvers, rays from origins in [-1, 1]^3). Per solver pair the table gives, for resect and PoseLib:

- ``exact``: the share of noise-free instances where a returned solution is the truth to 1e-6 (rotation angle in
  radians and translation relative to its norm);
- ``noisy``: the median, over instances with 1e-3 rad of bearing noise (1 px at a focal length of 1000 px), of the
  rotation error of the solution nearest the truth (degrees);
- ``us``: the time per call from Python (median of alternating rounds), and the ratio resect / PoseLib.

PoseLib's upright solvers take gravity along the y axis of both frames; the same instances are given to resect
with that gravity stated explicitly. Its 1D radial solver takes the image lines through the centre.
"""

from __future__ import annotations

import functools
import json
import os
import platform
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

import resect as rs
from resect import minimal

_Instance = dict[str, Any]


@dataclass
class _Pair:
    """One problem, solved by resect and by PoseLib on the same instance: each call takes the instance's inputs
    as that library wants them (prepared once, outside the timing) and its result is read by ``poses``."""

    name: str
    peer: str
    make: Callable[[np.random.Generator, float], _Instance]
    ours: Callable[[_Instance], Any]
    theirs: Callable[[Any, _Instance], Any]
    radial: bool = False
    #: PoseLib scales the device side (``alpha (p + lambda d) = R X + t'``, ``alpha = 1 / scale``): its
    #: translation is ours divided by the scale.
    peer_scales_device: bool = False


def _rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return np.array(rs.Pose.from_quaternion(q, [0, 0, 0]).R, dtype=np.float64)


def _yaw(rng: np.random.Generator) -> np.ndarray:
    a = rng.uniform(-np.pi, np.pi)
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _bearings(rng: np.random.Generator, n: int) -> np.ndarray:
    half = np.tan(np.radians(35))
    xy = rng.uniform(-half, half, size=(n, 2))
    b = np.column_stack([xy, np.ones(n)])
    unit: np.ndarray = b / np.linalg.norm(b, axis=1, keepdims=True)
    return unit


def _central(rng: np.random.Generator, n: int, noise: float, upright: bool = False) -> _Instance:
    R = _yaw(rng) if upright else _rotation(rng)
    t = rng.uniform(-1, 1, 3)
    b = _bearings(rng, n)
    depth = rng.uniform(0.1, 10, n)
    X = ((b * depth[:, None]) - t) @ R  # R^T (lambda b - t)
    noisy = b + rng.normal(0, noise, b.shape)
    return {"R": R, "t": t, "X": X, "b": noisy / np.linalg.norm(noisy, axis=1, keepdims=True)}


def _generalized(rng: np.random.Generator, n: int, noise: float, upright: bool = False) -> _Instance:
    R = _yaw(rng) if upright else _rotation(rng)
    t = rng.uniform(-1, 1, 3)
    origins = rng.uniform(-1, 1, (n, 3))
    d = _bearings(rng, n)
    depth = rng.uniform(0.1, 10, n)
    X = ((origins + d * depth[:, None]) - t) @ R
    noisy = d + rng.normal(0, noise, d.shape)
    return {"R": R, "t": t, "X": X, "p": origins, "d": noisy / np.linalg.norm(noisy, axis=1, keepdims=True)}


def _radial(rng: np.random.Generator, noise: float) -> _Instance:
    inst = _central(rng, 5, noise)
    inst["u"] = inst["b"][:, :2] / inst["b"][:, 2:]  # pixels of focal 1 about the centre
    inst["lines"] = [np.array([-u[1], u[0], 0.0]) for u in inst["u"]]
    return inst


def _unit(v: np.ndarray) -> np.ndarray:
    unit: np.ndarray = v / np.linalg.norm(v, axis=-1, keepdims=True)
    return unit


def _with_lines(rng: np.random.Generator, points: int, lines: int, noise: float, through_points: bool = False
                ) -> _Instance:
    """``points`` point correspondences and ``lines`` image lines: of world lines (a point in view and a random
    direction), or with ``through_points`` lines through the images of world points; the noise tilts the lines'
    plane normals."""
    inst = _central(rng, points + lines, noise)
    R, t = inst["R"], inst["t"]
    anchors = inst["X"][points:]
    cam = anchors @ R.T + t
    if through_points:
        normals = np.cross(cam, rng.normal(size=cam.shape))
    else:
        V = _unit(rng.normal(size=(lines, 3)))
        inst["V"] = V
        normals = np.cross(cam, V @ R.T)
    inst["l"] = _unit(_unit(normals) + rng.normal(0, noise, normals.shape))
    inst["LX"] = anchors
    inst["X"], inst["b"] = inst["X"][:points], inst["b"][:points]
    return inst


def _on_lines(rng: np.random.Generator, points: int, lines: int, noise: float, generalized: bool = False
              ) -> _Instance:
    """Upright instances: ``points`` point correspondences and ``lines`` bearings of points that lie on known world
    lines (the point seen, and the line through it with a random direction); or, ``generalized``, points on rays
    with the world scaled by a random factor."""
    make = _generalized if generalized else _central
    inst = make(rng, points + lines, noise, upright=True)
    if generalized:
        scale = rng.uniform(0.5, 2.0)
        inst["X"] = inst["X"] / scale
        inst["scale"] = scale
        return inst
    V = _unit(rng.normal(size=(lines, 3)))
    inst["LB"], inst["V"] = inst["b"][points:], V
    inst["LX"] = inst["X"][points:] + V * rng.uniform(-2, 2, (lines, 1))
    inst["X"], inst["b"] = inst["X"][:points], inst["b"][:points]
    return inst


def _with_focal(rng: np.random.Generator, noise: float) -> _Instance:
    """Four points and their pixels about the principal point at a focal length in [100, 1000] px."""
    inst = _central(rng, 4, noise)
    inst["f"] = rng.uniform(100, 1000)
    inst["u"] = inst["f"] * inst["b"][:, :2] / inst["b"][:, 2:]
    return inst


def _scaled_generalized(rng: np.random.Generator, noise: float) -> _Instance:
    """Four points on rays, the world scaled by a random factor in [0.5, 2]."""
    inst = _generalized(rng, 4, noise)
    scale = rng.uniform(0.5, 2.0)
    inst["X"] = inst["X"] / scale
    inst["scale"] = scale
    return inst


def _for_poselib(inst: _Instance) -> _Instance:
    """The instance's arrays as the lists of vectors PoseLib's bindings take."""
    for key in ("X", "b", "p", "d", "l", "LX", "V", "LB", "u"):
        if key in inst:
            inst["pl_" + key] = list(inst[key])
    return inst


_Y = [0.0, 1.0, 0.0]


_GRAVITY_Y = ([0.0, 1.0, 0.0], [0.0, 1.0, 0.0])


def _poses(found: Any, scales_device: bool = False) -> list[tuple[np.ndarray, np.ndarray]]:
    """(R, t) of each solution: a list of poses, of (pose, value...) tuples, or PoseLib's (poses, values)."""
    if isinstance(found, tuple):
        if scales_device:
            return [(np.asarray(p.R), np.asarray(p.t) / a) for p, a in zip(*found)]
        found = found[0]
    out = []
    for s in found:
        p = s[0] if isinstance(s, tuple) else s
        out.append((np.asarray(p.R), np.asarray(p.t)))
    return out


def _pairs() -> list[_Pair]:
    return [
        _Pair("p3p", "p3p", lambda rng, s: _central(rng, 3, s), lambda i: rs.p3p(i["X"], i["b"]),
              lambda pl, i: pl.p3p(i["pl_b"], i["pl_X"])),
        _Pair("p5p_radial", "p5lp_radial", lambda rng, s: _radial(rng, s),
              lambda i: minimal.p5p_radial(i["X"], i["u"]),
              lambda pl, i: pl.p5lp_radial(i["lines"], i["pl_X"]), radial=True),
        _Pair("p4pf", "p4pf", lambda rng, s: _with_focal(rng, s), lambda i: minimal.p4pf(i["X"], i["u"]),
              lambda pl, i: pl.p4pf(i["pl_u"], i["pl_X"], True)),
        _Pair("gp3p", "gp3p", lambda rng, s: _generalized(rng, 3, s), lambda i: minimal.gp3p(i["X"], i["rays"]),
              lambda pl, i: pl.gp3p(i["pl_p"], i["pl_d"], i["pl_X"])),
        _Pair("gp4ps", "gp4ps", lambda rng, s: _scaled_generalized(rng, s),
              lambda i: minimal.gp4ps(i["X"], i["rays"]),
              lambda pl, i: pl.gp4ps(i["pl_p"], i["pl_d"], i["pl_X"], True), peer_scales_device=True),
        _Pair("up2p", "up2p", lambda rng, s: _central(rng, 2, s, upright=True),
              lambda i: minimal.up2p(i["X"], i["b"], _GRAVITY_Y),
              lambda pl, i: pl.up2p(i["pl_b"], i["pl_X"])),
        _Pair("ugp2p", "ugp2p", lambda rng, s: _generalized(rng, 2, s, upright=True),
              lambda i: minimal.ugp2p(i["X"], i["rays"], _GRAVITY_Y),
              lambda pl, i: pl.ugp2p(i["pl_p"], i["pl_d"], i["pl_X"])),
        _Pair("ugp3ps", "ugp3ps", lambda rng, s: _on_lines(rng, 3, 0, s, generalized=True),
              lambda i: minimal.ugp3ps(i["X"], i["rays"], _GRAVITY_Y),
              lambda pl, i: pl.ugp3ps(i["pl_p"], i["pl_d"], i["pl_X"], False), peer_scales_device=True),
        _Pair("up4pl", "up4pl", lambda rng, s: _on_lines(rng, 0, 4, s),
              lambda i: minimal.up4pl(i["LB"], i["LX"], i["V"], _GRAVITY_Y),
              lambda pl, i: pl.up4pl(i["pl_LB"], i["pl_LX"], i["pl_V"])),
        _Pair("up1p2pl", "up1p2pl", lambda rng, s: _on_lines(rng, 1, 2, s),
              lambda i: minimal.up1p2pl(i["b"], i["X"], i["LB"], i["LX"], i["V"], _GRAVITY_Y),
              lambda pl, i: pl.up1p2pl(i["pl_b"], i["pl_X"], i["pl_LB"], i["pl_LX"], i["pl_V"])),
        _Pair("p3ll", "p3ll", lambda rng, s: _with_lines(rng, 0, 3, s),
              lambda i: minimal.p3ll(i["l"], i["LX"], i["V"]),
              lambda pl, i: pl.p3ll(i["pl_l"], i["pl_LX"], i["pl_V"])),
        _Pair("p6lp", "p6lp", lambda rng, s: _with_lines(rng, 0, 6, s, through_points=True),
              lambda i: minimal.p6lp(i["l"], i["LX"]),
              lambda pl, i: pl.p6lp(i["pl_l"], i["pl_LX"])),
        _Pair("p2p1ll", "p2p1ll", lambda rng, s: _with_lines(rng, 2, 1, s),
              lambda i: minimal.p2p1ll(i["b"], i["X"], i["l"], i["LX"], i["V"]),
              lambda pl, i: pl.p2p1ll(i["pl_b"], i["pl_X"], i["pl_l"], i["pl_LX"], i["pl_V"])),
        _Pair("p1p2ll", "p1p2ll", lambda rng, s: _with_lines(rng, 1, 2, s),
              lambda i: minimal.p1p2ll(i["b"], i["X"], i["l"], i["LX"], i["V"]),
              lambda pl, i: pl.p1p2ll(i["pl_b"], i["pl_X"], i["pl_l"], i["pl_LX"], i["pl_V"])),
    ]


def _errors(truth: _Instance, found: list[tuple[np.ndarray, np.ndarray]], radial: bool) -> tuple[float, float]:
    """The smallest rotation angle (rad) and relative translation error over the solutions; for a 1D radial
    camera, of its two rows (rotation rows and translation up to a common sign)."""
    best = (np.inf, np.inf)
    t_true = truth["t"][:2] if radial else truth["t"]
    for R, t in found:
        if radial:
            rot = float(min(np.linalg.norm(R[:2] - s * truth["R"][:2]) for s in (1, -1)))
            tr = float(min(np.linalg.norm(t[:2] - s * t_true) for s in (1, -1)) / max(float(np.linalg.norm(t_true)), 1e-12))
        else:
            rot = float(np.arccos(np.clip((np.trace(R.T @ truth["R"]) - 1) / 2, -1, 1)))
            tr = float(np.linalg.norm(t - t_true) / max(float(np.linalg.norm(t_true)), 1e-12))
        if max(rot, tr) < max(*best):
            best = (rot, tr)
    return best


def _seconds_per_call(fn: Callable[[], object], calls: int) -> float:
    start = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - start) / calls


def _run_pair(pair: _Pair, pl: Any, instances: int, rounds: int, seed: int) -> dict[str, Any]:
    rng = np.random.default_rng(seed)

    def made(noise: float) -> _Instance:
        inst = _for_poselib(pair.make(rng, noise))
        if "p" in inst:
            inst["rays"] = rs.Rays(inst["p"], inst["d"])
        return inst

    exact = [made(0.0) for _ in range(instances)]
    noisy = [made(1e-3) for _ in range(instances)]
    row: dict[str, Any] = {"solver": pair.name, "peer": pair.peer, "instances": instances}
    solvers: tuple[tuple[str, Callable[[_Instance], Any]], ...] = (
        ("resect", pair.ours), ("poselib", lambda i: pair.theirs(pl, i)))
    for who, solve in solvers:
        device = who == "poselib" and pair.peer_scales_device
        hits = sum(max(*_errors(i, _poses(solve(i), device), pair.radial)) < 1e-6 for i in exact)
        rot = [_errors(i, _poses(solve(i), device), pair.radial)[0] for i in noisy]
        row[who] = {"exact": hits / instances, "noisy_median_deg": float(np.degrees(np.median(rot)))}
        if pair.radial:  # the error of the rotation's two rows, not an angle
            row[who]["noisy_median_deg"] = float(np.median(rot))
    timing = exact[: min(200, instances)]
    times: dict[str, list[float]] = {"resect": [], "poselib": []}
    for _ in range(rounds):  # alternating rounds: both see the same machine state
        for who, solve in solvers:
            per = [_seconds_per_call(functools.partial(solve, inst), 5) for inst in timing]
            times[who].append(float(np.mean(per)))
    for who in times:
        row[who]["us"] = 1e6 * float(np.median(times[who]))
        row[who]["us_range"] = [1e6 * min(times[who]), 1e6 * max(times[who])]
    row["ratio"] = row["resect"]["us"] / row["poselib"]["us"]
    return row


def _machine() -> dict[str, Any]:
    flags = ""
    try:
        flags = next(line for line in Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("flags"))
    except (OSError, StopIteration):
        pass
    cpu = platform.processor() or platform.machine()
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                   if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "avx2": " avx2" in flags, "avx512f": " avx512f" in flags,
            "fma": " fma" in flags, "python": platform.python_version(), "resect": rs.__version__}


def run(quick: bool = False, out_dir: str | None = None) -> dict[str, Any]:
    """Every solver pair on the same instances; the report (and, with ``out_dir``, results.json and table.md)."""
    import poselib

    instances, rounds = (300, 3) if quick else (10000, 5)
    report: dict[str, Any] = {"machine": _machine(), "poselib": getattr(poselib, "__version__", "?"),
                              "protocol": __doc__.split("\n\n")[1].replace("\n", " "), "rows": []}
    for k, pair in enumerate(_pairs()):
        report["rows"].append(_run_pair(pair, poselib, instances, rounds, seed=100 + k))
    if out_dir:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "results.json").write_text(json.dumps(report, indent=2))
        (out / "table.md").write_text(table(report) + "\n")
    return report


def table(report: dict[str, Any]) -> str:
    """The markdown table of a report."""
    m = report["machine"]
    features = ", ".join(k for k in ("avx2", "avx512f", "fma") if m.get(k)) or "none of AVX2, AVX-512, FMA"
    lines = [f"{m['cpu']}, {m['cores']} cores ({features}); PoseLib {report['poselib']}, from Python", "",
             "| solver | PoseLib | exact resect | exact PoseLib | noisy resect (deg) | noisy PoseLib (deg) "
             "| resect us | PoseLib us | ratio |", "|---|---|---|---|---|---|---|---|---|"]
    for r in report["rows"]:
        a, b = r["resect"], r["poselib"]
        lines.append(f"| {r['solver']} | {r['peer']} | {100 * a['exact']:.2f} % | {100 * b['exact']:.2f} % "
                     f"| {a['noisy_median_deg']:.4f} | {b['noisy_median_deg']:.4f} | {a['us']:.2f} | {b['us']:.2f} "
                     f"| {r['ratio']:.2f} |")
    if any(r["solver"] == "p5p_radial" for r in report["rows"]):
        lines += ["", "For the 1D radial camera the noisy columns are the median error of the rotation's first two rows "
                  "(Frobenius norm), not an angle."]
    return "\n".join(lines)


def main(args: Any) -> int:
    """``resect bench solvers [--quick] [--out DIR]``."""
    out = getattr(args, "out", None) or "bench/results/solvers"
    report = run(quick=bool(getattr(args, "quick", False)), out_dir=out)
    print(f"wrote {out}/results.json and {out}/table.md\n")
    print(table(report))
    return 0
