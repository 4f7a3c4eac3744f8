"""Section 6 of Chen & Chang 2004 (IEEE TPAMI 26(7)) in simulation: a stereo pair of non-central catadioptric
devices, each calibrated by a ray map from two surfaces (Section 6.1), each posed from 38 known points, then
measurements on points the poses did not use (Section 6.2): right angles and length ratios (Table 1) and the
distances of corresponding pixels to their matching curves (Tables 2 and 3).

The simulated setup (units: cm, world X right, Y forward, Z up):
- two ``rs.CatadioptricDevice(focal_px=1500)`` (a spherical mirror, no single viewpoint; pixels in [-300, 300]^2,
  about 0.2 deg per pixel), their axes pointing forward (world +Y), centres 30 cm apart along X; in the second
  experiment device B is slanted by 10 deg (rotated about its own x axis, the baseline), as in Fig. 14a;
- each ray map from 48 x 48 calibration marks on the two spheres (radii 5 and 10) of the device; the marks are
  exact, so the interpolation is the only model error;
- 38 known points (an indoor scene 1-3 m away, seen by both devices) pose each device (``solve_gpnp`` auto);
- the test objects, disjoint from the 38 points: five right-angle corners (a vertex and two perpendicular arms
  of 50-100 cm, door-frame size, 1-2 m away), a reference segment (line 0, 100 cm) and five segments with the
  real length ratios of the paper's Table 1, and five points for the matching curves;
- every image measurement (pose points and test points, both devices) gets Gaussian noise of ``sigma_px`` per
  coordinate; each trial draws new noise on the same scene.
"""

from __future__ import annotations

import functools
from typing import Any, Callable, Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _resect
from ..gpnp import solve_gpnp
from ..metrics import rotation_angle_deg
from ..pose import Pose
from ..stereo import CatadioptricDevice, distance_to_curve, matching_curve, triangulate

_F64 = NDArray[np.float64]

FOCAL_PX = 1500.0
MARKS = 48
BASELINE = 30.0
N_POSE_POINTS = 38
SLANT_DEG = 10.0
#: Pixels used (and measured) stay this fraction of the half-width inside the domain (the ray map is most accurate
#: inside its grid).
DOMAIN_MARGIN = 0.85

#: The paper's Table 1 (experiment 1): estimated right angles (real 90 deg) and length ratios (real, estimated).
PAPER_TABLE1 = {
    "angles_deg": [89.9967, 90.0017, 90.0070, 90.0138, 90.0164],
    "ratios_real": [0.7550, 0.8926, 0.0624, 0.1812, 0.0990],
    "ratios_estimated": [0.7384, 0.9005, 0.0623, 0.1809, 0.1043],
}
#: Table 2 (experiment 1): the stored copy of the paper lists no values, only that all are below one pixel.
PAPER_TABLE2_BOUND_PX = 1.0
#: Table 3 (experiment 2, slanted pair): distances (px) to the matching curves.
PAPER_TABLE3_PX = [0.403, 0.177, 0.410, 0.201, 0.347]


def _rot_x(deg: float) -> _F64:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def rig_poses(slant_deg: float) -> tuple[Pose, Pose]:
    """The true poses (world -> device) of devices A and B: the device axis (-z, the mirror's view) forward."""
    r_a = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])
    r_b = _rot_x(slant_deg) @ r_a
    c_b = np.array([BASELINE, 0.0, 0.0])
    return Pose(r_a, np.zeros(3)), Pose(r_b, -r_b @ c_b)


def _pixels(device: CatadioptricDevice, pose: Pose, points_world: _F64) -> tuple[_F64, _F64]:
    """True pixels and whether each point is seen well inside the domain."""
    px, dist = device.project(pose.transform(points_world))
    half = DOMAIN_MARGIN * device.domain[1]
    seen = np.isfinite(dist) & (dist < 1e-6) & np.all(np.abs(np.nan_to_num(px, nan=np.inf)) <= half, axis=1)
    return px, seen


def _orthonormal_pair(rng: np.random.Generator) -> tuple[_F64, _F64]:
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q[:, 0], q[:, 1]


class _Sampler:
    """Draws objects (groups of points) seen by both devices well inside their domains."""

    def __init__(self, devices: Sequence[CatadioptricDevice], poses: Sequence[Pose],
                 rng: np.random.Generator) -> None:
        self.devices, self.poses, self.rng = devices, poses, rng

    def seen(self, pts: _F64) -> bool:
        return all(_pixels(d, p, pts)[1].all() for d, p in zip(self.devices, self.poses))

    def anchor(self, depth: tuple[float, float]) -> _F64:
        """A point at a depth range from the baseline's middle, within 45 deg of the forward axis."""
        while True:
            v = self.rng.normal(size=3)
            v /= np.linalg.norm(v)
            if v[1] > np.cos(np.radians(45)):
                anchor: _F64 = np.array([BASELINE / 2, 0, 0]) + v * self.rng.uniform(*depth)
                return anchor

    def draw(self, make: Callable[[], _F64]) -> _F64:
        for _ in range(10_000):
            pts = make()
            if self.seen(pts):
                return pts
        raise _resect.NoSolutionError("could not place an object seen by both devices")


def build_scene(seed: int, slant_deg: float) -> dict[str, Any]:
    """The devices, their ray maps and true poses, the 38 pose points and the test objects (world frame)."""
    rng = np.random.default_rng(seed)
    devices = [CatadioptricDevice(FOCAL_PX), CatadioptricDevice(FOCAL_PX)]
    maps = [d.ray_map(MARKS, MARKS) for d in devices]
    poses = rig_poses(slant_deg)
    s = _Sampler(devices, poses, rng)
    pose_points = np.array([s.draw(lambda: s.anchor((100, 300))[None])[0] for _ in range(N_POSE_POINTS)])

    def corner() -> _F64:
        u, w = _orthonormal_pair(rng)
        v = s.anchor((100, 200))
        return np.array([v, v + rng.uniform(50, 100) * u, v + rng.uniform(50, 100) * w])

    def segment(length: float) -> _F64:
        u, _ = _orthonormal_pair(rng)
        v = s.anchor((100, 200))
        return np.array([v, v + length * u])

    corners = [s.draw(corner) for _ in range(5)]
    line0 = s.draw(lambda: segment(100.0))
    lines = [s.draw(functools.partial(segment, 100.0 * r)) for r in PAPER_TABLE1["ratios_real"]]
    curve_points = np.array([s.draw(lambda: s.anchor((100, 300))[None])[0] for _ in range(5)])
    return {"devices": devices, "maps": maps, "poses": poses, "pose_points": pose_points, "corners": corners,
            "line0": line0, "lines": lines, "curve_points": curve_points}


def _angle_deg(v: _F64, a: _F64, b: _F64) -> float:
    x, y = a - v, b - v
    return float(np.degrees(np.arccos(np.clip(x @ y / (np.linalg.norm(x) * np.linalg.norm(y)), -1, 1))))


def run_trial(scene: dict[str, Any], sigma_px: float, rng: np.random.Generator) -> dict[str, Any]:
    """Pose both devices from noisy pixels of the 38 points, then measure the test objects."""
    devices, maps, poses = scene["devices"], scene["maps"], scene["poses"]

    def measured(points: _F64, k: int) -> _F64:
        px, _ = _pixels(devices[k], poses[k], points)
        noisy: _F64 = px + rng.normal(scale=sigma_px, size=px.shape)
        return noisy

    est, pose_err = [], []
    for k in range(2):
        rays = maps[k].rays(measured(scene["pose_points"], k))
        pose = solve_gpnp(scene["pose_points"], rays, "auto")
        est.append(pose)
        pose_err.append({"rotation_deg": rotation_angle_deg(poses[k].R, pose.R),
                         "centre": float(np.linalg.norm(poses[k].center - pose.center))})

    def triangulated(points: _F64) -> _F64:
        rays = [maps[k].rays(measured(points, k)) for k in range(2)]
        return triangulate(rays[0], est[0], rays[1], est[1]).points

    angles = [_angle_deg(*triangulated(c)) for c in scene["corners"]]
    lengths = [float(np.linalg.norm(np.diff(triangulated(seg), axis=0))) for seg in [scene["line0"], *scene["lines"]]]
    ratios = [x / lengths[0] for x in lengths[1:]]
    distances, curves = [], []
    inv_a = est[0].inverse()
    for x in scene["curve_points"]:
        px_a, px_b = measured(x[None], 0), measured(x[None], 1)[0]
        ray = maps[0].rays(px_a)
        origin = inv_a.R @ ray.origins[0] + inv_a.t
        direction = inv_a.R @ ray.directions[0]
        curve = matching_curve(origin, direction, maps[1], est[1], depth_min=50.0, depth_max=2000.0, samples=300)
        distances.append(distance_to_curve(px_b, curve) if len(curve) else float("nan"))
        curves.append({"curve_b": np.asarray(curve).tolist(), "pixel_b": px_b.tolist()})
    return {"pose_errors": pose_err, "angles_deg": angles, "ratios": ratios, "curve_distances_px": distances,
            "curves": curves}


def _summary(values: _F64, real: ArrayLike) -> dict[str, Any]:
    """Median estimate and the median and 90th percentile of the relative error, per case (rows: trials)."""
    truth = np.broadcast_to(np.asarray(real, float), values.shape[1:])
    rel = np.abs(values - truth) / np.abs(truth)
    return {"real": truth.tolist(), "median_estimate": np.median(values, axis=0).tolist(),
            "first_trial": values[0].tolist(), "median_relative_error": np.median(rel, axis=0).tolist(),
            "p90_relative_error": np.quantile(rel, 0.9, axis=0).tolist()}


def run_experiment(slant_deg: float, sigma_px: float, trials: int, seed: int,
                   progress: Callable[[int], object] | None = None) -> dict[str, Any]:
    """One stereo experiment: the scene, ``trials`` noise draws, the summaries of every measured quantity."""
    scene = build_scene(seed, slant_deg)
    rng = np.random.default_rng(seed + 1)
    rows = []
    for t in range(trials):
        rows.append(run_trial(scene, sigma_px, rng))
        if progress is not None:
            progress(t + 1)
    ang = np.array([r["angles_deg"] for r in rows])
    rat = np.array([r["ratios"] for r in rows])
    dist = np.array([r["curve_distances_px"] for r in rows])
    rot = np.array([[p["rotation_deg"] for p in r["pose_errors"]] for r in rows])
    cen = np.array([[p["centre"] for p in r["pose_errors"]] for r in rows])
    return {
        "slant_deg": slant_deg, "sigma_px": sigma_px, "trials": trials, "seed": seed,
        "pose_median_rotation_error_deg": np.median(rot, axis=0).tolist(),
        "pose_median_centre_error_cm": np.median(cen, axis=0).tolist(),
        "right_angles": _summary(ang, 90.0),
        "right_angles_median_abs_error_deg": np.median(np.abs(ang - 90.0), axis=0).tolist(),
        "length_ratios": _summary(rat, PAPER_TABLE1["ratios_real"]),
        "curve_distances_px": {"median": np.median(dist, axis=0).tolist(), "first_trial": dist[0].tolist(),
                               "p90": np.quantile(dist, 0.9, axis=0).tolist()},
        "first_trial_curves": rows[0]["curves"],
        "image_domain_b": list(scene["devices"][1].domain),
    }


def run(trials: int = 100, sigmas: Sequence[float] = (0.0, 0.5), seed: int = 20040706,
        progress: Callable[[int], object] | None = None) -> dict[str, Any]:
    """Experiment 1 (parallel pair) and experiment 2 (B slanted by 10 deg) at each noise level."""
    out = []
    for slant in (0.0, SLANT_DEG):
        for sigma in sigmas:
            out.append(run_experiment(slant, float(sigma), trials if sigma > 0 else 1, seed, progress))
    return {"protocol": str(__doc__).split("\n\n")[1].strip(), "focal_px": FOCAL_PX, "marks": MARKS,
            "baseline_cm": BASELINE, "pose_points": N_POSE_POINTS,
            "paper": {"table1": PAPER_TABLE1, "table2_bound_px": PAPER_TABLE2_BOUND_PX, "table3_px": PAPER_TABLE3_PX},
            "experiments": out}


def _fmt_row(label: str, values: Iterable[Any], fmt: str) -> str:
    return f"{label:<34}" + "".join(format(v, fmt).rjust(11) for v in values)


def tables(report: dict[str, Any]) -> str:
    """Markdown tables: Table 1 (right angles, length ratios) and Tables 2-3 (matching-curve distances), ours
    beside the paper's."""
    p = report["paper"]
    lines = ["## Section 6 in simulation: stereo pair of non-central catadioptric devices", ""]
    for e in report["experiments"]:
        exp = "experiment 2 (B slanted 10 deg)" if e["slant_deg"] else "experiment 1 (parallel pair)"
        lines += [f"### {exp}, sigma = {e['sigma_px']:g} px, {e['trials']} noise draws", "", "```"]
        lines.append(_fmt_row("case", range(1, 6), "d"))
        lines.append(_fmt_row("pose rotation error (deg), A / B", e["pose_median_rotation_error_deg"], ".3g"))
        lines.append(_fmt_row("pose centre error (cm), A / B", e["pose_median_centre_error_cm"], ".3g"))
        a = e["right_angles"]
        lines.append(_fmt_row("right angle: median estimate", a["median_estimate"], ".4f"))
        lines.append(_fmt_row("  median |error| (deg)", e["right_angles_median_abs_error_deg"], ".4f"))
        lines.append(_fmt_row("  median relative error", a["median_relative_error"], ".2e"))
        lines.append(_fmt_row("  paper (exp. 1) estimate", p["table1"]["angles_deg"], ".4f"))
        r = e["length_ratios"]
        lines.append(_fmt_row("length ratio: real", r["real"], ".4f"))
        lines.append(_fmt_row("  median estimate", r["median_estimate"], ".4f"))
        lines.append(_fmt_row("  median relative error", r["median_relative_error"], ".2e"))
        lines.append(_fmt_row("  paper (exp. 1) estimate", p["table1"]["ratios_estimated"], ".4f"))
        d = e["curve_distances_px"]
        lines.append(_fmt_row("matching curve distance (px): median", d["median"], ".3f"))
        lines.append(_fmt_row("  90th percentile", d["p90"], ".3f"))
        paper = p["table3_px"] if e["slant_deg"] else [f"<{p['table2_bound_px']:g}"] * 5
        lines.append(f"{'  paper (Table ' + ('3' if e['slant_deg'] else '2') + ')':<34}"
                     + "".join(str(v).rjust(11) for v in paper))
        lines += ["```", ""]
    return "\n".join(lines)
