"""Speed against the peers, from Python, call overhead included (``resect bench speed``).

Every measurement is the median of many single calls (``time.perf_counter`` around each call), on the same scenes
for every library, in the same run, the libraries taking turns in blocks of back-to-back calls, so that the ratios
hold on any machine (and through changes of its speed during the run) even when the absolute times do not.

Parts:
- ``pnp``: ``rs.solve_pnp(method="auto")`` against OpenCV SQPNP and EPNP and PoseLib's RANSAC (min_iterations 10)
  on the crane paper's non-coplanar scenes (``rs.sim.wang_zhao_scene``, sigma 1 px), n = 4, 10, 50, 200, with the
  mean attitude error of each (equal accuracy is part of the target).
- ``pnp_coplanar``: the same on coplanar points (n = 4, a square marker's corners, and 10), OpenCV's IPPE beside.
- ``p3p``: ``rs.p3p`` against ``poselib.p3p`` on noise-free triples.
- ``ransac``: ``rs.ransac_pnp`` against PoseLib's ``estimate_absolute_pose`` and OpenCV's ``solvePnPRansac``
  (USAC_DEFAULT), default options, 1000 matches with 50 % outliers uniform in the image, sigma 1 px: time,
  inlier recall and attitude error.
- ``gpnp``: ``rs.solve_gpnp(method="auto")`` against PoseLib's generalized estimator (min_iterations 10) on Chen &
  Chang's protocol (``rs.sim.chen_chang_scene``, n = 50, W = 50 deg, S = 0.5 deg); PoseLib's per-ray inputs are
  built inside its timed call (the ratio's reference), and its time with them prebuilt is reported beside.
- ``scaling``: ``rs.solve_pnp(method="auto")`` time per point from n = 10 to 100,000 (10,000 with ``quick``),
  and the time per added point between consecutive n (free of the fixed cost per call); OpenCV's SQPNP and EPNP
  beside.

``resect bench unproject`` (:func:`run_unproject`, written to ``unproject.json`` beside the above) times the
distortion models:
- ``unproject``: ``Camera.unproject`` against ``cv2.undistortPoints`` (OpenCV with 5, 8, 12 and 14 coefficients,
  COLMAP's SIMPLE_RADIAL, RADIAL and OPENCV) and ``cv2.fisheye.undistortPoints`` (OPENCV_FISHEYE) on n = 1000 and
  2000 pixels uniform over the image, OpenCV with its default criteria (5 iterations; 10 and 1e-8 for the fisheye)
  and with ``COUNT + EPS, 100, 1e-12 px`` (a round-trip error like ours), with the round-trip error of each (pixels
  of the undistorted points projected back by the same library); and against pycolmap's ``cam_ray_from_img`` for
  every COLMAP model that OpenCV does not have (FOV, DIVISION, RADIAL_FISHEYE, THIN_PRISM_FISHEYE,
  RAD_TAN_THIN_PRISM_FISHEYE), when pycolmap is installed.
- ``pnp_distorted``: ``rs.solve_pnp(method="auto")`` through a SIMPLE_RADIAL camera (k = -0.2) against OpenCV
  ``solvePnP(SQPNP)`` + ``solvePnPRefineLM`` given the same distortion, on the crane scenes with n = 1000 and 2000
  (the points projected through the distorted camera, sigma 1 px), with the mean attitude error of each.
"""

from __future__ import annotations

import json
import platform
from functools import partial
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from .. import _resect
from ..metrics import attitude_error_deg
from ..minimal import p3p
from ..robust import ransac_pnp
from ..camera import Camera
from ..rays import Rays
from ..sim import Scene, chen_chang_scene, wang_zhao_scene
from ..solve import solve_pnp
from ..gpnp import solve_gpnp
from . import peers as peer_lib

PNP_NS = (4, 10, 50, 200)
#: The coplanar part's n: a square marker's four corners and a small planar target.
PNP_COPLANAR_NS = (4, 10)
#: The targets of the issue, as the largest allowed ratio of our time to the peer's.
TARGETS = {"pnp": 0.5, "pnp_coplanar": 0.5, "p3p": 1.0, "ransac": 0.5, "gpnp": 0.1, "scaling": 2.0, "unproject": 1.0,
           "pnp_distorted": 0.5}
UNPROJECT_NS = (1000, 2000)
#: OpenCV's termination criteria for a round-trip error like ours: COUNT + EPS, 100 iterations, 1e-12 (px for
#: ``undistortPoints``, the change of the angle for the fisheye).
ACCURATE_CRITERIA = (3, 100, 1e-12)


def _median_us(call: Callable[[Any], object], scenes: list[Any], reps: int) -> float:
    """Median time (us) of ``call(scene)`` over ``reps`` calls on each scene (one untimed call first)."""
    samples = []
    clock = time.perf_counter
    for s in scenes:
        call(s)
        for _ in range(reps):
            t0 = clock()
            call(s)
            samples.append(clock() - t0)
    return float(np.median(samples) * 1e6)


def _medians_us(calls: dict[str, Callable[[Any], object]], scenes: list[Any], reps: int,
                rounds: int = 5) -> dict[str, float]:
    """Median time (us) of each ``call(scene)`` over ``reps`` calls per scene, the libraries taking turns in
    ``rounds`` blocks of back-to-back calls (warm, as a loop over many problems runs them), so that a change of the
    machine's speed during the run touches them alike."""
    samples: dict[str, list[float]] = {name: [] for name in calls}
    clock = time.perf_counter
    block = max(1, reps // rounds)
    for s in scenes:
        for _ in range(max(1, reps // block)):
            for name, call in calls.items():
                call(s)
                for _ in range(block):
                    t0 = clock()
                    call(s)
                    samples[name].append(clock() - t0)
    return {name: float(np.median(v) * 1e6) for name, v in samples.items()}


def _pinhole_K() -> NDArray[np.float64]:
    return np.array([[800.0, 0.0, 319.5], [0.0, 800.0, 239.5], [0.0, 0.0, 1.0]])


def _pnp_peers(coplanar: bool = False) -> dict[str, Callable[..., Any]]:
    """The full PnP solvers of the peers as ``(object_points, image_points, K) -> (R, t) or None`` (with OpenCV's
    IPPE on coplanar points)."""
    found = peer_lib.available_peers(threshold_px=12.0)
    names = ("opencv-sqpnp", "opencv-epnp", "poselib-ransac") + (("opencv-ippe",) if coplanar else ())
    return {k: found[k] for k in names if k in found}


def bench_pnp(scenes_per_n: int, reps: int, coplanar: bool = False,
              ns: tuple[int, ...] = PNP_NS) -> list[dict[str, Any]]:
    """``auto`` against the peers at every n of ``ns``, on coplanar points or not."""
    K = _pinhole_K()
    peers = _pnp_peers(coplanar)
    rows = []
    for n in ns:
        scenes = [wang_zhao_scene(n=n, noise_px=1.0, coplanar=coplanar, seed=1000 * n + k)
                  for k in range(scenes_per_n)]
        calls: dict[str, Callable[..., Any]] = {"resect-auto": lambda s: solve_pnp(s.object_points, s.image_points, s.camera)}
        for name, peer in peers.items():
            calls[name] = lambda s, p=peer: p(s.object_points, s.image_points, K)
        times = _medians_us(calls, scenes, reps)
        errors = {"resect-auto": [attitude_error_deg(s.pose_true.R, solve_pnp(s.object_points, s.image_points,
                                                                               _camera(s)).R) for s in scenes]}
        for name, peer in peers.items():
            errs = []
            for s in scenes:
                r = peer(s.object_points, s.image_points, K)
                errs.append(attitude_error_deg(s.pose_true.R, r[0]) if r is not None else float("inf"))
            errors[name] = errs
        fastest = min((t, k) for k, t in times.items() if k != "resect-auto") if peers else (None, None)
        rows.append({
            "n": n, "times_us": times,
            "mean_att_deg": {k: float(np.mean(v)) for k, v in errors.items()},
            "bad_rate": {k: float(np.mean(np.asarray(v) >= 10.0)) for k, v in errors.items()},
            "fastest_peer": fastest[1],
            "ratio": times["resect-auto"] / fastest[0] if fastest[0] else None,
        })
    return rows


def bench_p3p(problems: int, reps: int) -> dict[str, Any]:
    """``rs.p3p`` against ``poselib.p3p`` on noise-free triples (bearings given)."""
    scenes = []
    for k in range(problems):
        s = wang_zhao_scene(n=3, noise_px=0.0, seed=77 + k)
        b = s.pose_true.transform(s.object_points)
        scenes.append((s.object_points, b / np.linalg.norm(b, axis=1)[:, None]))
    calls: dict[str, Callable[..., Any]] = {"resect-p3p": lambda s: p3p(s[0], s[1])}
    try:
        import poselib

        calls["poselib-p3p"] = lambda s: poselib.p3p(s[1], s[0])
    except ImportError:
        pass
    out: dict[str, Any] = {"times_us": _medians_us(calls, scenes, reps)}
    t = out["times_us"]
    out["ratio"] = t["resect-p3p"] / t["poselib-p3p"] if "poselib-p3p" in t else None
    return out


def _camera(s: Scene) -> Camera:
    assert s.camera is not None  # a central scene
    return s.camera


def _rays(s: Scene) -> Rays:
    assert s.rays is not None  # a generalized scene
    return s.rays


def _outlier_scene(seed: int, n: int = 1000,
                   outlier_ratio: float = 0.5) -> tuple[Scene, NDArray[np.float64], NDArray[np.bool_]]:
    s = wang_zhao_scene(n=n, noise_px=1.0, seed=seed)
    rng = np.random.default_rng(seed)
    image = s.image_points.copy()
    bad = rng.random(n) < outlier_ratio
    image[bad] = rng.uniform([0.0, 0.0], [640.0, 480.0], size=(int(bad.sum()), 2))
    return s, image, ~bad


def _ransac_peers() -> dict[str, Callable[..., Any]]:
    """Robust peers at their default options as ``(object_points, image_points, K) -> (R, inlier mask) or None``."""
    out: dict[str, Callable[..., Any]] = {}
    try:
        import poselib

        def run_poselib(obj: NDArray[np.float64], img: NDArray[np.float64],
                        K: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
            camera = {"model": "PINHOLE", "width": 640, "height": 480,
                      "params": [K[0, 0], K[1, 1], K[0, 2], K[1, 2]]}
            pose, info = poselib.estimate_absolute_pose(img, obj, camera, {}, {})
            return np.asarray(pose.R), np.asarray(info["inliers"], dtype=bool)

        out["poselib-ransac"] = run_poselib
    except ImportError:
        pass
    try:
        import cv2

        def run_opencv(obj: NDArray[np.float64], img: NDArray[np.float64],
                       K: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.bool_]] | None:
            ok, rvec, _, inl = cv2.solvePnPRansac(obj, img, K, None, flags=cv2.USAC_DEFAULT)
            if not ok or inl is None:
                return None
            mask = np.zeros(len(obj), dtype=bool)
            mask[np.ravel(inl)] = True
            return np.asarray(cv2.Rodrigues(rvec)[0], dtype=np.float64), mask

        out["opencv-usac"] = run_opencv
    except ImportError:
        pass
    return out


def _without_camera(peer: Callable[..., Any]) -> Callable[..., Any]:
    return lambda obj, img, K, cam: peer(obj, img, K)


def _on_problem(estimator: Callable[..., Any], K: NDArray[np.float64]) -> Callable[[Any], object]:
    return lambda q: estimator(q[0].object_points, q[1], K, q[0].camera)


def bench_ransac(scenes: int, reps: int) -> dict[str, Any]:
    """1000 matches, 50 % outliers: time, inlier recall and attitude error of every robust estimator."""
    K = _pinhole_K()
    problems = [_outlier_scene(5000 + k) for k in range(scenes)]
    def ours(obj: NDArray[np.float64], img: NDArray[np.float64], K: NDArray[np.float64],
             cam: Camera) -> tuple[NDArray[np.float64], NDArray[np.bool_] | None]:
        p = ransac_pnp(obj, img, cam, seed=1)
        return p.R, p.inliers

    estimators: dict[str, Callable[..., Any]] = {"resect-ransac": ours}
    for name, peer in _ransac_peers().items():
        estimators[name] = _without_camera(peer)
    out: dict[str, Any] = {"recall": {}, "mean_att_deg": {}}
    out["times_us"] = _medians_us({name: _on_problem(est, K) for name, est in estimators.items()}, problems, reps)
    for name, est in estimators.items():
        recall, att = [], []
        for s, img, truth in problems:
            r = est(s.object_points, img, K, s.camera)
            if r is None:
                recall.append(0.0)
                att.append(float("inf"))
                continue
            recall.append(float((r[1] & truth).sum() / truth.sum()))
            att.append(attitude_error_deg(s.pose_true.R, r[0]))
        out["recall"][name] = float(np.mean(recall))
        out["mean_att_deg"][name] = float(np.mean(att))
    ours = out["times_us"]["resect-ransac"]
    out["ratio"] = {k: ours / v for k, v in out["times_us"].items() if k != "resect-ransac"}
    return out


def bench_gpnp(scenes: int, reps: int) -> dict[str, Any]:
    """``solve_gpnp`` (auto) against PoseLib's generalized estimator (min_iterations 10) at n = 50."""
    problems = [chen_chang_scene(n_rays=50, w_deg=50.0, s_deg=0.5, seed=900 + k) for k in range(scenes)]
    out: dict[str, Any] = {"mean_att_deg": {}}
    calls: dict[str, Callable[[Any], object]] = {"resect-gpnp-auto": lambda s: solve_gpnp(s.object_points, s.rays)}
    peer = peer_lib.poselib_generalized(float(np.radians(2.0)), min_iterations=10)
    if peer is not None:
        calls["poselib-generalized"] = lambda s: peer(s.object_points, s.rays.origins, s.rays.directions)
    out["times_us"] = _medians_us(calls, problems, reps)
    out["mean_att_deg"]["resect-gpnp-auto"] = float(np.mean(
        [attitude_error_deg(s.pose_true.R, solve_gpnp(s.object_points, _rays(s)).R) for s in problems]))
    if peer is not None:
        att = []
        for s in problems:
            r = peer(s.object_points, _rays(s).origins, _rays(s).directions)
            att.append(attitude_error_deg(s.pose_true.R, r[0]) if r is not None else float("inf"))
        out["mean_att_deg"]["poselib-generalized"] = float(np.mean(att))
        out["ratio"] = out["times_us"]["resect-gpnp-auto"] / out["times_us"]["poselib-generalized"]
        # PoseLib's solver alone: its per-ray extrinsics built once, outside the timed call (not the target's
        # reference, which is what a user pays).
        prebuilt = peer_lib.poselib_generalized(float(np.radians(2.0)), min_iterations=10, prebuilt=True)
        assert prebuilt is not None  # PoseLib is installed
        out["times_us"]["poselib-generalized-prebuilt"] = _median_us(
            lambda s: prebuilt(s.object_points, s.rays.origins, s.rays.directions), problems, reps)
    else:
        out["ratio"] = None
    return out


def _spreads(times: dict[int, float]) -> dict[str, Any]:
    """Time per point and per added point (between consecutive n) from median times per call, with the spread
    (largest over smallest) of each."""
    per_point = {n: t / n for n, t in times.items()}
    ordered = sorted(times)
    # the cost of one more point between consecutive n: a fixed cost per call (validation, starts, the result's
    # objects) weighs on the time per point at small n but not on this
    marginal = {b: (times[b] - times[a]) / (b - a) for a, b in zip(ordered, ordered[1:])}
    return {"times_us": times, "us_per_point": per_point, "spread": max(per_point.values()) / min(per_point.values()),
            "us_per_added_point": marginal,
            "spread_added_point": max(marginal.values()) / min(marginal.values()) if marginal else None}


def bench_scaling(ns: tuple[int, ...], budget_s: float, rounds: int = 5) -> dict[str, Any]:
    """``auto`` time per point against n, and OpenCV's SQPNP and EPNP beside (whose time per point carries their
    own fixed cost per call). Each n gets about ``budget_s`` seconds of calls, in ``rounds`` blocks of back-to-back
    calls (each after an untimed one) taking turns with the other n."""
    K = _pinhole_K()
    calls: dict[str, Callable[..., Any]] = {"resect-auto": lambda s: solve_pnp(s.object_points, s.image_points, s.camera)}
    for name, peer in _pnp_peers().items():
        if name.startswith("opencv"):
            calls[name] = lambda s, p=peer: p(s.object_points, s.image_points, K)
    scenes = {n: wang_zhao_scene(n=n, noise_px=1.0, seed=31 + n) for n in ns}
    clock = time.perf_counter
    samples: dict[str, dict[int, list[float]]] = {name: {n: [] for n in ns} for name in calls}
    block: dict[tuple[str, int], int] = {}
    for _ in range(rounds):
        for n in ns:
            for name, call in calls.items():
                s = scenes[n]
                t0 = clock()
                call(s)
                if (name, n) not in block:  # the block's length from this first call's time
                    block[name, n] = max(1, int(budget_s / rounds / max(clock() - t0, 1e-7)))
                for _ in range(block[name, n]):
                    t0 = clock()
                    call(s)
                    samples[name][n].append(clock() - t0)
    times = {name: {n: float(np.median(v) * 1e6) for n, v in per_n.items()} for name, per_n in samples.items()}
    out = _spreads(times.pop("resect-auto"))
    out["peers"] = {name: _spreads(t) for name, t in times.items()}
    return out


def run(quick: bool = False, out_dir: str | Path = "bench/results/speed", progress: bool = True,
        smoke: bool = False) -> dict[str, Any]:
    """Every part; writes ``results.json`` and ``speed.png`` to ``out_dir``. ``smoke``: one scene and one or two
    calls per measurement (for the tests; the numbers mean nothing)."""
    scale = 1 if quick else 5
    say = print if progress else (lambda *a, **k: None)
    report: dict[str, Any] = {"quick": quick, "smoke": smoke, "peers": peer_lib.versions(), "targets": TARGETS}
    say("pnp ...", flush=True)
    report["pnp"] = bench_pnp(scenes_per_n=1, reps=1) if smoke else bench_pnp(4 * scale, 10 * scale)
    say("pnp coplanar ...", flush=True)
    report["pnp_coplanar"] = (bench_pnp(1, 1, coplanar=True, ns=PNP_COPLANAR_NS) if smoke
                              else bench_pnp(4 * scale, 10 * scale, coplanar=True, ns=PNP_COPLANAR_NS))
    say("p3p ...", flush=True)
    report["p3p"] = bench_p3p(2, 2) if smoke else bench_p3p(20 * scale, 20 * scale)
    say("ransac ...", flush=True)
    report["ransac"] = bench_ransac(1, 1) if smoke else bench_ransac(2 * scale, 2 if quick else 4)
    say("gpnp ...", flush=True)
    report["gpnp"] = bench_gpnp(1, 1) if smoke else bench_gpnp(2 * scale, 3 * scale)
    say("scaling ...", flush=True)
    ns = (10, 100) if smoke else (10, 100, 1000, 10_000) if quick else (10, 100, 1000, 10_000, 100_000)
    report["scaling"] = bench_scaling(ns, budget_s=0.002 if smoke else 0.1 * scale, rounds=1 if smoke else 5)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    try:
        from ..plots import speed_figure

        speed_figure(report, out)
    except ImportError:
        say("matplotlib is not installed: figure skipped (pip install resect[plot])")
    return report


#: The COLMAP models of the ``unproject`` part that OpenCV does not have (pycolmap is their peer), in COLMAP's
#: order and pixel convention, for a 1280 x 960 image.
_PYCOLMAP_ONLY = {
    "RADIAL_FISHEYE": [600.0, 640.0, 480.0, 0.04, -0.006],
    "FOV": [650.0, 652.0, 640.0, 480.0, 0.93],
    "DIVISION": [800.0, 802.0, 640.0, 480.0, -0.22],
    "THIN_PRISM_FISHEYE": [600.0, 601.0, 640.0, 480.0, 0.04, -0.006, 3e-4, -2e-4, 5e-4, -5e-5, 4e-4, -3e-4],
    "RAD_TAN_THIN_PRISM_FISHEYE": [600.0, 601.0, 640.0, 480.0, 0.03, -0.006, 0.001, -1e-4, 1e-5, -1e-6, 3e-4,
                                   -2e-4, 1e-3, -2e-4, -5e-4, 1e-4],
}


def _unproject_cameras() -> dict[str, tuple[Camera, dict[str, Any]]]:
    """The cameras of the ``unproject`` part, each with what its peer needs: for OpenCV ``K``, ``dist`` and whether
    it is a fisheye; for pycolmap the COLMAP model's ``colmap`` name and parameters. A 1280 x 960 image; the
    fisheye's field stays within 90 deg of the axis, which OpenCV's model represents."""
    w, h = 1280, 960
    opencv = {
        "opencv-5": [-0.25, 0.08, 1e-3, -5e-4, 0.01],
        "opencv-8": [0.9, -0.1, 4e-4, -3e-4, 0.002, 1.2, 0.05, 0.001],
        "opencv-12": [-0.25, 0.08, 1e-3, -5e-4, 0.01, 0.01, -0.002, 3e-4, 1.5e-3, -4e-4, -1e-3, 2e-4],
        "opencv-14": [-0.25, 0.08, 1e-3, -5e-4, 0.01, 0.01, -0.002, 3e-4, 1.5e-3, -4e-4, -1e-3, 2e-4, 0.02, -0.015],
    }
    cameras: dict[str, Camera] = {name: Camera.opencv(np.array([[1000.0, 0, 639.5], [0, 1000.0, 479.5], [0, 0, 1]]),
                                                      dist, w, h) for name, dist in opencv.items()}
    colmap = {
        "SIMPLE_RADIAL": [1000.0, 640.0, 480.0, -0.1],
        "RADIAL": [1000.0, 640.0, 480.0, -0.12, 0.03],
        "OPENCV": [1000.0, 1002.0, 640.0, 480.0, -0.2, 0.05, 1e-3, -5e-4],
        "OPENCV_FISHEYE": [600.0, 601.0, 640.0, 480.0, 0.05, -0.01, 0.002, -0.0005],
    }
    cameras.update({name: Camera.colmap(name, params, w, h, pixel_origin="corner") for name, params in colmap.items()})
    # how many of OpenCV's coefficients (k1 k2 p1 p2 k3 k4 k5 k6 s1 s2 s3 s4 tau_x tau_y) each non-fisheye model has
    counts = {"opencv-5": 5, "opencv-8": 8, "opencv-12": 12, "opencv-14": 14, "SIMPLE_RADIAL": 4, "RADIAL": 4,
              "OPENCV": 4}
    out: dict[str, tuple[Camera, dict[str, Any]]] = {}
    for name, cam in cameras.items():
        p = cam.params
        K = np.array([[p[0], 0.0, p[2]], [0.0, p[1], p[3]], [0.0, 0.0, 1.0]])
        fisheye = cam.model == "fisheye"
        dist = p[4:8] if fisheye else p[5:5 + counts[name]]
        out[name] = (cam, {"K": K, "dist": np.asarray(dist, dtype=np.float64), "fisheye": fisheye})
    for name, params in _PYCOLMAP_ONLY.items():
        out[name] = (Camera.colmap(name, params, w, h, pixel_origin="corner"), {"colmap": (name, params)})
    return out


def _pycolmap_peer(colmap: tuple[str, list[float]], width: int, height: int) -> dict[str, Any] | None:
    """pycolmap's camera of a COLMAP model, its unprojection of (N, 2) pixels in resect's convention (to bearings)
    and its round trip; None without pycolmap."""
    try:
        import pycolmap
    except ImportError:
        return None
    ref = pycolmap.Camera.create_from_model_name(1, colmap[0], 1.0, width, height)
    ref.params = colmap[1]

    def unproject(px: NDArray[np.float64]) -> Any:
        return ref.cam_ray_from_img(px + 0.5)

    def round_trip(px: NDArray[np.float64], rays: Any) -> NDArray[np.float64]:
        back = np.asarray(ref.img_from_cam(np.asarray(rays, dtype=np.float64)), dtype=np.float64) - 0.5
        return np.asarray(np.linalg.norm(back - px, axis=1), dtype=np.float64)

    return {"unproject": unproject, "round_trip": round_trip}


def _opencv_undistort(cv: dict[str, Any], criteria: tuple[int, int, float] | None) -> Callable[[Any], Any]:
    """``cv2.undistortPoints`` (or its fisheye counterpart) of (N, 2) pixels as (N, 2) normalized coordinates."""
    import cv2

    undistort: Callable[..., Any] = cv2.fisheye.undistortPoints if cv["fisheye"] else cv2.undistortPoints
    if criteria is None:
        return lambda px: undistort(px.reshape(-1, 1, 2), cv["K"], cv["dist"])
    return lambda px: undistort(px.reshape(-1, 1, 2), cv["K"], cv["dist"], criteria=criteria)


def _opencv_round_trip(cv: dict[str, Any], px: NDArray[np.float64], undistorted: Any) -> NDArray[np.float64]:
    """The distance (px) from each pixel to OpenCV's projection of its undistorted point."""
    import cv2

    n = np.asarray(undistorted, dtype=np.float64).reshape(-1, 2)
    points = np.c_[n, np.ones(len(n))].reshape(-1, 1, 3)
    project = cv2.fisheye.projectPoints if cv["fisheye"] else cv2.projectPoints
    back, _ = project(points, np.zeros(3), np.zeros(3), cv["K"], cv["dist"])
    return np.asarray(np.linalg.norm(np.asarray(back).reshape(-1, 2) - px, axis=1), dtype=np.float64)


def bench_unproject(pixel_sets: int, reps: int) -> list[dict[str, Any]]:
    """``Camera.unproject`` against OpenCV's undistortion (default and accurate criteria) for every camera of
    :func:`_unproject_cameras` at every n of :data:`UNPROJECT_NS`: median ns per point, ratios, round-trip errors."""
    try:
        import cv2  # noqa: F401

        have_opencv = True
    except ImportError:
        have_opencv = False
    rows = []
    for name, (cam, cv) in _unproject_cameras().items():
        assert cam.width is not None and cam.height is not None
        corner = np.array([cam.width - 0.5, cam.height - 0.5])
        for n in UNPROJECT_NS:
            sets = [np.random.default_rng(7000 + 100 * n + k).uniform(-0.5, corner, size=(n, 2))
                    for k in range(pixel_sets)]
            calls: dict[str, Callable[[Any], object]] = {"resect": cam.unproject}
            trips: dict[str, Callable[[NDArray[np.float64], Any], NDArray[np.float64]]] = {}
            if "colmap" in cv:
                peer = _pycolmap_peer(cv["colmap"], cam.width, cam.height)
                if peer is not None:
                    calls["pycolmap"], trips["pycolmap"] = peer["unproject"], peer["round_trip"]
            elif have_opencv:
                calls["opencv-default"] = _opencv_undistort(cv, None)
                calls["opencv-accurate"] = _opencv_undistort(cv, ACCURATE_CRITERIA)
                for k in ("opencv-default", "opencv-accurate"):
                    trips[k] = partial(_opencv_round_trip, cv)
            ns_per_point = {k: t * 1e3 / n for k, t in _medians_us(calls, sets, reps).items()}
            round_trip = {"resect": np.concatenate([np.linalg.norm(cam.project(cam.unproject(px)) - px, axis=1)
                                                    for px in sets])}
            for k, trip in trips.items():
                round_trip[k] = np.concatenate([trip(px, calls[k](px)) for px in sets])
            ours = ns_per_point["resect"]
            rows.append({
                "camera": name, "n": n, "ns_per_point": ns_per_point,
                "round_trip_px": {k: {"max": float(np.max(e)), "median": float(np.median(e))}
                                  for k, e in round_trip.items()},
                "ratio": {k: ours / t for k, t in ns_per_point.items() if k != "resect"},
            })
    return rows


def _distorted_scene(n: int, k: float, seed: int) -> tuple[Scene, Camera, NDArray[np.float64]]:
    """A crane scene seen through a SIMPLE_RADIAL camera with the scene camera's intrinsics and ``k``: the scene,
    the camera and the pixels (the scene's noise added to the distorted projections)."""
    s = wang_zhao_scene(n=n, noise_px=1.0, seed=seed)
    pin = _camera(s)
    p = pin.params
    assert pin.width is not None and pin.height is not None
    cam = Camera.colmap("SIMPLE_RADIAL", [p[0], p[2], p[3], k], pin.width, pin.height, pixel_origin="center")
    noise = s.image_points - np.asarray(s.observations_true)
    return s, cam, cam.project(s.pose_true.transform(s.object_points)) + noise


def bench_pnp_distorted(scenes_per_n: int, reps: int, k: float = -0.2) -> list[dict[str, Any]]:
    """``auto`` through a SIMPLE_RADIAL camera against OpenCV SQPNP + ``solvePnPRefineLM`` with its distortion."""
    rows = []
    peer = peer_lib.opencv_sqpnp_lm([k, 0.0, 0.0, 0.0])
    for n in UNPROJECT_NS:
        problems = [_distorted_scene(n, k, seed=4000 + 10 * n + j) for j in range(scenes_per_n)]
        K = np.array([[problems[0][1].params[0], 0.0, problems[0][1].params[2]],
                      [0.0, problems[0][1].params[1], problems[0][1].params[3]], [0.0, 0.0, 1.0]])
        calls: dict[str, Callable[[Any], object]] = {"resect-auto": lambda q: solve_pnp(q[0].object_points, q[2], q[1])}
        if peer is not None:
            calls["opencv-sqpnp+lm"] = lambda q: peer(q[0].object_points, q[2], K)
        times = _medians_us(calls, problems, reps)
        att = {"resect-auto": [attitude_error_deg(s.pose_true.R, solve_pnp(s.object_points, img, cam).R)
                               for s, cam, img in problems]}
        if peer is not None:
            found = [peer(s.object_points, img, K) for s, _, img in problems]
            att["opencv-sqpnp+lm"] = [attitude_error_deg(s.pose_true.R, r[0]) if r is not None else float("inf")
                                      for (s, _, _), r in zip(problems, found)]
        rows.append({
            "n": n, "k": k, "times_us": times,
            "mean_att_deg": {name: float(np.mean(v)) for name, v in att.items()},
            "ratio": times["resect-auto"] / times["opencv-sqpnp+lm"] if peer is not None else None,
        })
    return rows


def cpu() -> dict[str, Any]:
    """The processor and the instruction sets that matter here (from ``/proc/cpuinfo`` where there is one)."""
    flags: set[str] = set()
    name = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "model name":
                name = value.strip()
            elif key.strip() == "flags":
                flags = set(value.split())
    except OSError:
        pass
    return {"model": name, **{f: f in flags for f in ("sse2", "avx2", "fma", "avx512f")}}


def run_unproject(quick: bool = False, out_dir: str | Path = "bench/results/speed", progress: bool = True,
                  smoke: bool = False) -> dict[str, Any]:
    """The ``unproject`` and ``pnp_distorted`` parts; writes ``unproject.json`` to ``out_dir``. ``smoke``: one
    pixel set or scene and one call per measurement (for the tests; the numbers mean nothing)."""
    scale = 1 if quick else 5
    say = print if progress else (lambda *a, **k: None)
    report: dict[str, Any] = {"quick": quick, "smoke": smoke, "peers": peer_lib.versions(), "cpu": cpu(),
                              "targets": {k: TARGETS[k] for k in ("unproject", "pnp_distorted")},
                              "opencv_accurate_criteria": ACCURATE_CRITERIA}
    say("unproject ...", flush=True)
    report["unproject"] = bench_unproject(1, 1) if smoke else bench_unproject(3, 20 * scale)
    say("pnp_distorted ...", flush=True)
    report["pnp_distorted"] = bench_pnp_distorted(1, 1) if smoke else bench_pnp_distorted(2 * scale, 5 * scale)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "unproject.json").write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    return report


def unproject_table(report: dict[str, Any]) -> str:
    """The ``unproject`` and ``pnp_distorted`` parts: times, ratios of ours to OpenCV's, round-trip errors."""
    c = report["cpu"]
    lines = [f"cpu: {c['model']} (AVX2 {c['avx2']}, FMA {c['fma']}, AVX-512 {c['avx512f']})", "",
             "unproject, median ns per point (round-trip error px: max / median); ratio = resect / OpenCV"]
    for row in report["unproject"]:
        cells = "  ".join(f"{k} {_fmt(v)} ({_fmt(row['round_trip_px'][k]['max'])} / "
                          f"{_fmt(row['round_trip_px'][k]['median'])})" for k, v in row["ns_per_point"].items())
        ratios = ", ".join(f"{k} {_fmt(v)}" for k, v in row["ratio"].items())
        lines.append(f"  {row['camera']:<15}{row['n']:>6}  {cells}  ratio: {ratios}")
    lines.append(f"target: ratio <= {TARGETS['unproject']} against OpenCV at a like accuracy")
    lines.append("")
    lines.append("solve_pnp auto through SIMPLE_RADIAL, median us per call (mean attitude error deg)")
    for row in report["pnp_distorted"]:
        cells = "  ".join(f"{k} {_fmt(v)} ({_fmt(row['mean_att_deg'][k])})" for k, v in row["times_us"].items())
        lines.append(f"  n = {row['n']:<6}{cells}  ratio {_fmt(row['ratio'])}")
    lines.append(f"target: ratio <= {TARGETS['pnp_distorted']}")
    return "\n".join(lines)


def _fmt(v: float | None) -> str:
    return "-" if v is None else f"{v:.3g}"


def _pnp_table(rows: list[dict[str, Any]], title: str, target: float) -> list[str]:
    names = sorted({k for row in rows for k in row["times_us"]}, key=lambda k: (k != "resect-auto", k))
    lines = [title]
    lines.append(f"{'n':>6}" + "".join(f"{k:>24}" for k in names) + f"{'ratio to fastest':>20}")
    for row in rows:
        cells = "".join(f"{_fmt(row['times_us'].get(k)) + ' (' + _fmt(row['mean_att_deg'].get(k)) + ')':>24}"
                        for k in names)
        lines.append(f"{row['n']:>6}{cells}{_fmt(row['ratio']):>20}")
    lines.append(f"target: ratio <= {target}")
    return lines


def table(report: dict[str, Any]) -> str:
    """The medians (us) and the ratios of our time to the peer's, with the targets."""
    lines = _pnp_table(report["pnp"], "solve_pnp auto, median us per call (mean attitude error deg)", TARGETS["pnp"])
    if "pnp_coplanar" in report:
        lines.append("")
        lines += _pnp_table(report["pnp_coplanar"], "solve_pnp auto on coplanar points, median us per call (mean "
                            "attitude error deg)", TARGETS["pnp_coplanar"])
    p = report["p3p"]
    lines.append("")
    lines.append("p3p, median us: " + ", ".join(f"{k} {_fmt(v)}" for k, v in p["times_us"].items())
                 + f"; ratio {_fmt(p.get('ratio'))} (target <= {TARGETS['p3p']})")
    r = report["ransac"]
    lines.append("")
    lines.append("ransac, 1000 matches, 50% outliers: median us, inlier recall, mean attitude error deg")
    for k, v in r["times_us"].items():
        lines.append(f"  {k:<20}{_fmt(v):>10}{_fmt(r['recall'][k]):>10}{_fmt(r['mean_att_deg'][k]):>10}"
                     + (f"   ratio {_fmt(r['ratio'][k])}" if k in r["ratio"] else ""))
    lines.append(f"target: ratio <= {TARGETS['ransac']} against each")
    g = report["gpnp"]
    lines.append("")
    lines.append("solve_gpnp auto, n = 50: " + ", ".join(f"{k} {_fmt(v)} us" for k, v in g["times_us"].items())
                 + f"; ratio {_fmt(g.get('ratio'))} (target <= {TARGETS['gpnp']})")
    s = report["scaling"]
    lines.append("")
    lines.append("auto, us per point: " + ", ".join(f"n={n} {_fmt(v)}" for n, v in s["us_per_point"].items())
                 + f"; spread {_fmt(s['spread'])} (target <= {TARGETS['scaling']})")
    if s.get("us_per_added_point"):
        lines.append("auto, us per added point: " + ", ".join(f"to n={n} {_fmt(v)}"
                                                            for n, v in s["us_per_added_point"].items())
                     + f"; spread {_fmt(s['spread_added_point'])}")
    for name, p in s.get("peers", {}).items():
        lines.append(f"{name}, us per point: " + ", ".join(f"n={n} {_fmt(v)}" for n, v in p["us_per_point"].items())
                     + f"; spread {_fmt(p['spread'])}; per added point spread {_fmt(p['spread_added_point'])}")
    return "\n".join(lines)
