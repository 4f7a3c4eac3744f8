"""Real COLMAP models against OpenCV and PoseLib (``resect bench real DIR``).

Every registered image of a COLMAP model is a resection problem whose reference is COLMAP's own pose of it (bundle
adjusted over all images). Each library gets the image's camera with its distortion: resect the image's
:class:`~resect.Camera`, OpenCV ``K`` and its distortion coefficients (:func:`peers.opencv_camera`), PoseLib the
smallest COLMAP model that is the same projection (:func:`peers.poselib_camera`); all in resect's pixel convention
(OpenCV's). Errors: the geodesic angle (deg) between the rotations, and the distance between the camera centres
(model units, and as a fraction of the image's viewing depth, the median depth of its points in COLMAP's pose).

Parts:
- ``full``: every row of each image (repeated 3D points included, as COLMAP has them): ``solve_pnp`` (auto) and
  ``ransac_pnp`` against OpenCV SQPNP + ``solvePnPRefineLM``, OpenCV ``solvePnPRansac`` (USAC_MAGSAC) and PoseLib's
  ``estimate_absolute_pose``; ``solve_pnp`` and SQPNP + LM also on the rows of distinct 3D points (the first row of
  each kept). A resect call that raises is *refused* (counted, with its message).
- ``subsets``: seeded random subsets of n = 4, 6, 10 rows with distinct 3D points; a pose is *bad* when its rotation
  is more than 5 deg from COLMAP's or its centre further than 10 % of the viewing depth from COLMAP's (no pose is
  bad too). Methods: resect auto, sqpnp and epnp; OpenCV SQPNP + LM and EPnP + LM; PoseLib's LO-RANSAC on the
  subset (P3P samples scored on the other points; 12 px, min_iterations 10, as in the simulated benchmarks); and
  ``lm-from-colmap`` (resect's Levenberg-Marquardt on the subset started at COLMAP's pose, the reference: good by
  definition except where LM leaves). For resect's methods: the share of bad and of good poses the pose itself
  flags (``not pose.trusted`` when poses have that attribute, else ``pose.ambiguous``).
- ``outliers``: 30, 50 and 70 % of each image's rows given image points uniform over the image; ``ransac_pnp``
  against OpenCV USAC_MAGSAC and PoseLib, all at one inlier threshold (3.5 px), confidence 0.9999 and at most
  10,000 iterations (PoseLib also min_iterations 20, resect's default): median rotation error, success rate
  (rotation error < 1 deg), time.
- ``timing``: per problem, every method called in turn on the same rows (A B C A B C ...), the median time of each;
  the ratio of resect's median to each peer's per problem, then the median and range of the ratios. The processor's
  SIMD features (``/proc/cpuinfo``) are recorded with them.
"""

from __future__ import annotations

import json
import os
import platform
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, Callable, Optional, Sequence, cast

import numpy as np
from numpy.typing import NDArray

from .. import _resect
from .._progress import Progress
from ..camera import Camera
from ..colmap import ColmapImage
from ..metrics import rotation_angle_deg
from ..pose import Pose
from ..robust import ransac_pnp
from ..solve import PnpMethod, refine_pose, solve_pnp
from . import peers as peer_lib

_F64 = NDArray[np.float64]

SUBSET_NS = (4, 6, 10)
OUTLIER_RATES = (0.3, 0.5, 0.7)
BAD_ROTATION_DEG = 5.0
BAD_CENTRE_DEPTH = 0.10
SUCCESS_DEG = 1.0
THRESHOLD_PX = 3.5
CONFIDENCE = 0.9999
MAX_ITERATIONS = 10_000
MIN_ITERATIONS = 20
#: PoseLib's options on the clean subsets: those of the simulated benchmarks (``peers.available_peers``).
SUBSET_POSELIB = {"max_reproj_error": 12.0, "min_iterations": 10}
REFERENCE = "lm-from-colmap"
#: (resect method, peer) pairs whose time ratio is reported.
FULL_PAIRS = (("resect-auto", "opencv-sqpnp+lm"), ("resect-auto", "poselib-ransac"),
              ("resect-ransac", "opencv-usac"), ("resect-ransac", "poselib-ransac"))
DISTINCT_PAIRS = (("resect-auto", "opencv-sqpnp+lm"),)
OUTLIER_PAIRS = (("resect-ransac", "opencv-usac"), ("resect-ransac", "poselib-ransac"))


@dataclass(frozen=True)
class Settings:
    """The size of a run: subsets per image and n, outlier draws per image and rate, timed rounds per problem,
    the seed, and how many images (the first by id; None for all)."""

    subsets: int = 200
    outlier_draws: int = 3
    timing_reps: int = 7
    seed: int = 0
    max_images: Optional[int] = None
    quick: bool = False


def settings_for(quick: bool = False, subsets: Optional[int] = None, seed: int = 0,
                 max_images: Optional[int] = None) -> Settings:
    """The default run, or with ``quick`` a reduced one (20 subsets, one outlier draw, three timed rounds);
    ``subsets`` when given overrides either."""
    base = Settings(seed=seed, max_images=max_images, quick=quick)
    if quick:
        base = replace(base, subsets=20, outlier_draws=1, timing_reps=3)
    return base if subsets is None else replace(base, subsets=subsets)


@dataclass(frozen=True)
class Estimate:
    """A method's pose, and for resect's methods whether the pose flags itself (``flagged``)."""

    R: _F64
    t: _F64
    flagged: Optional[bool] = None


#: ``(object_points, image_points) -> Estimate or None`` (None: the peer gave no pose; resect's raise instead).
Estimator = Callable[[_F64, _F64], Optional[Estimate]]


@dataclass(frozen=True)
class Outcome:
    """One method on one problem: its errors against COLMAP (None without a pose), whether resect refused (raised)
    or the method gave no pose, its flag, the time of the call and the refusal's message."""

    rotation_deg: Optional[float]
    centre: Optional[float]
    refused: bool
    failed: bool
    flagged: Optional[bool]
    seconds: float
    R: Optional[_F64] = None
    error: Optional[str] = None

    @property
    def has_pose(self) -> bool:
        return self.rotation_deg is not None


# ---------------------------------------------------------------------------------------------------------------
# the model, the rows, the errors


def read_model(folder: str | Path) -> list[ColmapImage]:
    """The registered images of a COLMAP model: ``rs.io.read_colmap`` when it exists, else
    ``rs.colmap.read_colmap``."""
    from .. import colmap, io

    reader = getattr(io, "read_colmap", None) or colmap.read_colmap
    return cast("list[ColmapImage]", list(reader(folder)))


def distinct_rows(object_points: _F64) -> NDArray[np.int64]:
    """The indices of the first row of each distinct 3D point (by coordinates), in the rows' order."""
    _, first = np.unique(np.asarray(object_points), axis=0, return_index=True)
    return np.sort(first).astype(np.int64)


def viewing_depth(pose: Pose, object_points: _F64) -> float:
    """The median depth of the points in the camera frame of ``pose``."""
    return float(np.median(pose.transform(object_points)[:, 2]))


def centre_of(R: _F64, t: _F64) -> _F64:
    """The camera centre ``-R^T t`` of a world -> camera pose."""
    return np.asarray(-np.asarray(R).T @ np.asarray(t), dtype=np.float64)


def pose_errors(truth: Pose, R: _F64, t: _F64) -> tuple[float, float]:
    """The geodesic rotation error (deg) and the distance between the centres of a pose against ``truth``."""
    return rotation_angle_deg(truth.R, R), float(np.linalg.norm(centre_of(R, t) - truth.center))


def is_bad(outcome: Outcome, depth: float) -> bool:
    """No pose, a rotation more than :data:`BAD_ROTATION_DEG` off, or a centre more than
    :data:`BAD_CENTRE_DEPTH` of the viewing depth off."""
    if outcome.rotation_deg is None or outcome.centre is None:
        return True
    return outcome.rotation_deg > BAD_ROTATION_DEG or outcome.centre > BAD_CENTRE_DEPTH * depth


def draw_subsets(rng: np.random.Generator, rows: NDArray[np.int64], n: int, count: int) -> NDArray[np.int64]:
    """``count`` random sets of ``n`` different entries of ``rows`` (count, n)."""
    return np.array([rng.choice(rows, size=n, replace=False) for _ in range(count)], dtype=np.int64).reshape(count, n)


def inject_outliers(rng: np.random.Generator, image_points: _F64, rate: float, width: float,
                    height: float) -> tuple[_F64, NDArray[np.bool_]]:
    """A copy of ``image_points`` with ``round(rate * N)`` random rows replaced by pixels uniform over the image
    (resect's convention: ``[-0.5, width - 0.5] x [-0.5, height - 0.5]``), and the mask of the replaced rows."""
    n = len(image_points)
    out = np.array(image_points, dtype=np.float64, copy=True)
    chosen = rng.choice(n, size=int(round(rate * n)), replace=False)
    out[chosen] = rng.uniform([-0.5, -0.5], [width - 0.5, height - 0.5], size=(len(chosen), 2))
    mask = np.zeros(n, dtype=bool)
    mask[chosen] = True
    return out, mask


def image_size(image: ColmapImage) -> tuple[float, float]:
    """The image's width and height (px); from the extent of its keypoints when the camera has no size."""
    cam = image.camera
    if cam.width is not None and cam.height is not None:
        return float(cam.width), float(cam.height)
    hi = np.max(image.image_points, axis=0)
    return float(np.ceil(hi[0] + 0.5)), float(np.ceil(hi[1] + 0.5))


def cpu_features(path: str = "/proc/cpuinfo") -> dict[str, Any]:
    """The processor's name, logical CPUs and SIMD features (AVX2, FMA, AVX-512 subsets) from ``/proc/cpuinfo``
    (``None`` entries where it cannot be read)."""
    try:
        text = Path(path).read_text()
    except OSError:
        return {"model": platform.processor() or None, "cpus": os.cpu_count(), "avx2": None, "fma": None,
                "avx512": None}
    flags: set[str] = set()
    model = None
    for line in text.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "flags" and not flags:
            flags = set(value.split())
        elif key.strip() == "model name" and model is None:
            model = value.strip()
    return {"model": model, "cpus": os.cpu_count(), "avx2": "avx2" in flags, "fma": "fma" in flags,
            "avx512": sorted(f for f in flags if f.startswith("avx512"))}


def spread(values: Sequence[float]) -> Optional[dict[str, float]]:
    """Median, smallest and largest of ``values`` (None when empty)."""
    if not len(values):
        return None
    v = np.asarray(values, dtype=np.float64)
    return {"median": float(np.median(v)), "min": float(v.min()), "max": float(v.max())}


def _median(values: Sequence[float]) -> Optional[float]:
    return float(np.median(values)) if len(values) else None


# ---------------------------------------------------------------------------------------------------------------
# the methods


def pose_flag(pose: Pose) -> bool:
    """Whether a pose warns about itself (``not pose.trusted``: not converged, a bad fit, or ambiguous)."""
    return not pose.trusted


def flag_name() -> str:
    """The name of the flag :func:`pose_flag` reads."""
    return "not trusted"


def resect_solver(camera: Camera, method: PnpMethod) -> Estimator:
    def run(obj: _F64, img: _F64) -> Estimate:
        pose = solve_pnp(obj, img, camera, method=method)
        return Estimate(pose.R, pose.t, pose_flag(pose))

    return run


def resect_ransac(camera: Camera, seed: int) -> Estimator:
    def run(obj: _F64, img: _F64) -> Estimate:
        pose = ransac_pnp(obj, img, camera, threshold_px=THRESHOLD_PX, confidence=CONFIDENCE,
                          max_iterations=MAX_ITERATIONS, min_iterations=MIN_ITERATIONS, seed=seed)
        return Estimate(pose.R, pose.t, pose_flag(pose))

    return run


def lm_from(camera: Camera, start: Pose) -> Estimator:
    """resect's Levenberg-Marquardt on the given rows, started at ``start``."""
    def run(obj: _F64, img: _F64) -> Estimate:
        pose = refine_pose(start, obj, img, camera)
        return Estimate(pose.R, pose.t)

    return run


def opencv_solver(peer: peer_lib.DistortedPeer, K: _F64, dist: _F64) -> Estimator:
    def run(obj: _F64, img: _F64) -> Optional[Estimate]:
        found = peer(obj, img, K, dist)
        return None if found is None else Estimate(*found)

    return run


def opencv_robust(peer: peer_lib.DistortedRobustPeer, K: _F64, dist: _F64) -> Estimator:
    def run(obj: _F64, img: _F64) -> Optional[Estimate]:
        found = peer(obj, img, K, dist)
        return None if found is None else Estimate(found[0], found[1])

    return run


def poselib_robust(camera: dict[str, Any], options: dict[str, Any]) -> Estimator:
    def run(obj: _F64, img: _F64) -> Optional[Estimate]:
        found = peer_lib.poselib_absolute(obj, img, camera, options)
        return None if found is None else Estimate(found[0], found[1])

    return run


def _installed(module: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(module) is not None


@dataclass(frozen=True)
class PeerForms:
    """The image's camera as each peer takes it (None: the peer is missing or cannot take the model)."""

    opencv: Optional[tuple[_F64, _F64]]
    poselib: Optional[dict[str, Any]]


def peer_forms(camera: Camera) -> PeerForms:
    return PeerForms(opencv=peer_lib.opencv_camera(camera) if _installed("cv2") else None,
                     poselib=peer_lib.poselib_camera(camera) if _installed("poselib") else None)


def peer_notes(images: Sequence[ColmapImage]) -> list[str]:
    """What the run leaves out, and why: a missing peer, or a camera model a peer cannot take."""
    notes = []
    for module, name in (("cv2", "OpenCV"), ("poselib", "PoseLib")):
        if not _installed(module):
            notes.append(f"{name} is not installed: its columns are left out (pip install resect[compare])")
    for image in images:
        forms = peer_forms(image.camera)
        if _installed("cv2") and forms.opencv is None:
            notes.append(f"image {image.image_id}: OpenCV's solvePnP cannot take its {image.camera.model} camera "
                         "(fisheye, skew or photogrammetric): OpenCV left out for it")
        if _installed("poselib") and forms.poselib is None:
            notes.append(f"image {image.image_id}: no COLMAP model for its {image.camera.model} camera: PoseLib left "
                         "out for it")
    return notes


def full_methods(image: ColmapImage, seed: int) -> dict[str, Estimator]:
    """The methods of the full-n part on one image (the peers that can take its camera)."""
    forms = peer_forms(image.camera)
    methods: dict[str, Estimator] = {"resect-auto": resect_solver(image.camera, "auto"),
                                     "resect-ransac": resect_ransac(image.camera, seed)}
    if forms.opencv is not None:
        import cv2

        K, dist = forms.opencv
        methods["opencv-sqpnp+lm"] = opencv_solver(peer_lib.opencv_pnp(cv2.SOLVEPNP_SQPNP, refine_lm=True), K, dist)
        methods["opencv-usac"] = opencv_robust(_usac(), K, dist)
    if forms.poselib is not None:
        methods["poselib-ransac"] = poselib_robust(forms.poselib, _robust_poselib_options(seed))
    return methods


def _usac() -> peer_lib.DistortedRobustPeer:
    import cv2

    return peer_lib.opencv_ransac(cv2.USAC_MAGSAC, THRESHOLD_PX, CONFIDENCE, MAX_ITERATIONS)


def _robust_poselib_options(seed: int) -> dict[str, Any]:
    return {"max_reproj_error": THRESHOLD_PX, "success_prob": CONFIDENCE, "max_iterations": MAX_ITERATIONS,
            "min_iterations": MIN_ITERATIONS, "seed": seed}


def subset_methods(image: ColmapImage) -> dict[str, Estimator]:
    """The methods of the subsets part on one image, the reference last."""
    forms = peer_forms(image.camera)
    cam = image.camera
    methods: dict[str, Estimator] = {"resect-auto": resect_solver(cam, "auto"),
                                     "resect-sqpnp": resect_solver(cam, "sqpnp"),
                                     "resect-epnp": resect_solver(cam, "epnp")}
    if forms.opencv is not None:
        import cv2

        K, dist = forms.opencv
        methods["opencv-sqpnp+lm"] = opencv_solver(peer_lib.opencv_pnp(cv2.SOLVEPNP_SQPNP, refine_lm=True), K, dist)
        methods["opencv-epnp+lm"] = opencv_solver(peer_lib.opencv_pnp(cv2.SOLVEPNP_EPNP, refine_lm=True), K, dist)
    if forms.poselib is not None:
        methods["poselib-ransac"] = poselib_robust(forms.poselib, dict(SUBSET_POSELIB))
    methods[REFERENCE] = lm_from(cam, image.pose)
    return methods


def outlier_methods(image: ColmapImage, seed: int) -> dict[str, Estimator]:
    """The robust methods of the outliers part on one image."""
    methods = full_methods(image, seed)
    return {k: v for k, v in methods.items() if k in ("resect-ransac", "opencv-usac", "poselib-ransac")}


def attempt(estimator: Estimator, obj: _F64, img: _F64, truth: Pose) -> Outcome:
    """One timed call of a method, its errors against ``truth``; a resect error is a refusal."""
    t0 = time.perf_counter()
    try:
        found = estimator(obj, img)
    except _resect.ResectError as exc:
        return Outcome(None, None, True, False, None, time.perf_counter() - t0, error=str(exc))
    seconds = time.perf_counter() - t0
    if found is None:
        return Outcome(None, None, False, True, None, seconds)
    rot, centre = pose_errors(truth, found.R, found.t)
    return Outcome(rot, centre, False, False, found.flagged, seconds, R=found.R)


def interleaved_us(calls: dict[str, Callable[[], object]], reps: int) -> dict[str, float]:
    """The median time (us) of each call over ``reps`` rounds in which every call runs once, in turn
    (A B C A B C ...), after one untimed round."""
    samples: dict[str, list[float]] = {name: [] for name in calls}
    clock = time.perf_counter
    for call in calls.values():
        call()
    for _ in range(reps):
        for name, call in calls.items():
            t0 = clock()
            call()
            samples[name].append(clock() - t0)
    return {name: float(np.median(v) * 1e6) for name, v in samples.items()}


def _quiet(estimator: Estimator, obj: _F64, img: _F64) -> Callable[[], object]:
    return lambda: estimator(obj, img)


def timed_methods(methods: dict[str, Estimator], outcomes: dict[str, Outcome], obj: _F64, img: _F64,
                  reps: int) -> dict[str, float]:
    """:func:`interleaved_us` of the methods that gave a pose (a refusal is not timed); without rounds
    (``reps`` 0) the times of the single calls that made the outcomes."""
    if reps < 1:
        return {name: o.seconds * 1e6 for name, o in outcomes.items() if o.has_pose}
    calls = {name: _quiet(est, obj, img) for name, est in methods.items() if outcomes[name].has_pose}
    return interleaved_us(calls, reps)


def pair_ratios(times_us: dict[str, float], pairs: Sequence[tuple[str, str]]) -> dict[str, float]:
    """``resect / peer`` for each pair of which both were timed, keyed ``"resect / peer"``."""
    return {f"{a} / {b}": times_us[a] / times_us[b] for a, b in pairs if a in times_us and b in times_us}


def _outcome_record(o: Outcome, depth: float) -> dict[str, Any]:
    return {"rotation_deg": o.rotation_deg, "centre": o.centre,
            "centre_depth": None if o.centre is None else o.centre / depth, "refused": o.refused,
            "failed": o.failed, "flagged": o.flagged, "error": o.error}


# ---------------------------------------------------------------------------------------------------------------
# the parts


def full_image(image: ColmapImage, settings: Settings) -> dict[str, Any]:
    """The full-n part on one image: every method on every row and, for the non-robust ones, on the rows of
    distinct 3D points; the methods' interleaved times and the ratios."""
    obj, img = image.object_points, image.image_points
    depth = viewing_depth(image.pose, obj)
    methods = full_methods(image, settings.seed)
    outcomes = {name: attempt(est, obj, img, image.pose) for name, est in methods.items()}
    times = timed_methods(methods, outcomes, obj, img, settings.timing_reps)
    keep = distinct_rows(obj)
    few: dict[str, Estimator] = {k: methods[k] for k in ("resect-auto", "opencv-sqpnp+lm") if k in methods}
    obj_d, img_d = obj[keep], img[keep]
    few_outcomes: dict[str, Outcome] = {name: attempt(est, obj_d, img_d, image.pose) for name, est in few.items()}
    few_times = timed_methods(few, few_outcomes, obj_d, img_d, settings.timing_reps)
    return {"image_id": image.image_id, "name": image.name, "rows": len(obj), "distinct_rows": len(keep),
            "depth": depth,
            "methods": {name: _outcome_record(o, depth) for name, o in outcomes.items()},
            "distinct": {name: _outcome_record(o, depth) for name, o in few_outcomes.items()},
            "times_us": times, "distinct_times_us": few_times,
            "ratios": pair_ratios(times, FULL_PAIRS), "distinct_ratios": pair_ratios(few_times, DISTINCT_PAIRS)}


def summarize_full(records: Sequence[dict[str, Any]], key: str) -> dict[str, Any]:
    """Per method over the images: how many were solved, refused or failed, the first refusal's message, the
    medians of the errors (deg, model units, fraction of the viewing depth) and the largest rotation error."""
    names = list(dict.fromkeys(name for r in records for name in r[key]))
    out: dict[str, Any] = {}
    for name in names:
        rows = [r[key][name] for r in records if name in r[key]]
        posed = [row for row in rows if row["rotation_deg"] is not None]
        errors = [row["error"] for row in rows if row["error"]]
        out[name] = {"images": len(rows), "solved": len(posed), "refused": sum(row["refused"] for row in rows),
                     "failed": sum(row["failed"] for row in rows), "first_refusal": errors[0] if errors else None,
                     "median_rotation_deg": _median([p["rotation_deg"] for p in posed]),
                     "max_rotation_deg": max((p["rotation_deg"] for p in posed), default=None),
                     "median_centre": _median([p["centre"] for p in posed]),
                     "median_centre_depth": _median([p["centre_depth"] for p in posed])}
    return out


def summarize_ratios(records: Sequence[dict[str, Any]], key: str, times_key: str) -> dict[str, Any]:
    """Per pair: the spread of the per-problem ratios and of each side's median times (us)."""
    pairs = list(dict.fromkeys(p for r in records for p in r[key]))
    out: dict[str, Any] = {}
    for pair in pairs:
        a, b = pair.split(" / ")
        rows = [r for r in records if pair in r[key]]
        out[pair] = {"problems": len(rows), "ratio": spread([r[key][pair] for r in rows]),
                     "resect_us": spread([r[times_key][a] for r in rows]),
                     "peer_us": spread([r[times_key][b] for r in rows])}
    return out


def full_part(images: Sequence[ColmapImage], settings: Settings, bar: Progress, done: int) -> dict[str, Any]:
    records = []
    for image in images:
        records.append(full_image(image, settings))
        done += 1
        bar.update(done, f"full n, image {image.image_id}")
    return {"images": records, "summary": summarize_full(records, "methods"),
            "distinct_summary": summarize_full(records, "distinct"),
            "ratios": summarize_ratios(records, "ratios", "times_us"),
            "distinct_ratios": summarize_ratios(records, "distinct_ratios", "distinct_times_us")}


@dataclass
class SubsetTally:
    """The outcomes of one method at one n, over every subset of every image."""

    rotation_deg: list[float]
    to_reference_deg: list[float]
    seconds: list[float]
    trials: int = 0
    bad: int = 0
    refused: int = 0
    failed: int = 0
    bad_posed: int = 0
    bad_flagged: int = 0
    good: int = 0
    good_flagged: int = 0
    first_refusal: Optional[str] = None

    def add(self, o: Outcome, bad: bool, reference: Optional[Outcome]) -> None:
        self.trials += 1
        self.seconds.append(o.seconds)
        self.refused += o.refused
        self.failed += o.failed
        self.bad += bad
        if o.refused and self.first_refusal is None:
            self.first_refusal = o.error
        if o.rotation_deg is None:
            return
        self.rotation_deg.append(o.rotation_deg)
        if reference is not None and reference.R is not None and o.R is not None:
            self.to_reference_deg.append(rotation_angle_deg(reference.R, o.R))
        if o.flagged is None:
            return
        if bad:
            self.bad_posed += 1
            self.bad_flagged += o.flagged
        else:
            self.good += 1
            self.good_flagged += o.flagged

    def summary(self) -> dict[str, Any]:
        flags = self.bad_posed + self.good > 0
        return {"trials": self.trials, "bad_rate": self.bad / self.trials if self.trials else None,
                "bad": self.bad, "refused": self.refused, "failed": self.failed, "first_refusal": self.first_refusal,
                "median_rotation_deg": _median(self.rotation_deg),
                "median_to_reference_deg": _median(self.to_reference_deg),
                "median_us": _median([s * 1e6 for s in self.seconds]),
                "bad_flagged": (self.bad_flagged / self.bad_posed if self.bad_posed else None) if flags else None,
                "good_flagged": (self.good_flagged / self.good if self.good else None) if flags else None,
                "bad_with_pose": self.bad_posed if flags else None, "good_poses": self.good if flags else None}


def _tally() -> SubsetTally:
    return SubsetTally([], [], [])


def subsets_image(image: ColmapImage, settings: Settings, tallies: dict[tuple[int, str], SubsetTally]) -> None:
    """Every method on the subsets of one image, added to ``tallies`` (by n and method)."""
    rows = distinct_rows(image.object_points)
    depth = viewing_depth(image.pose, image.object_points)
    methods = subset_methods(image)
    for n in SUBSET_NS:
        if len(rows) < n:
            continue
        rng = np.random.default_rng([settings.seed, image.image_id, n])
        for subset in draw_subsets(rng, rows, n, settings.subsets):
            obj, img = image.object_points[subset], image.image_points[subset]
            outcomes = {name: attempt(est, obj, img, image.pose) for name, est in methods.items()}
            reference = outcomes[REFERENCE]
            for name, o in outcomes.items():
                tallies.setdefault((n, name), _tally()).add(o, is_bad(o, depth), reference)


def subsets_part(images: Sequence[ColmapImage], settings: Settings, bar: Progress, done: int) -> dict[str, Any]:
    tallies: dict[tuple[int, str], SubsetTally] = {}
    for image in images:
        subsets_image(image, settings, tallies)
        done += 1
        bar.update(done, f"subsets, image {image.image_id}")
    by_n: dict[str, Any] = {}
    for (n, name), tally in tallies.items():
        by_n.setdefault(str(n), {})[name] = tally.summary()
    return {"per_image": settings.subsets, "flag": flag_name(), "by_n": by_n}


def outliers_problem(image: ColmapImage, rate: float, draw: int, settings: Settings) -> dict[str, Any]:
    """The robust methods on one image with ``rate`` of its rows made outliers (draw ``draw``)."""
    rng = np.random.default_rng([settings.seed, image.image_id, int(round(100 * rate)), draw])
    width, height = image_size(image)
    img, _ = inject_outliers(rng, image.image_points, rate, width, height)
    obj = image.object_points
    methods = outlier_methods(image, settings.seed + draw)
    outcomes = {name: attempt(est, obj, img, image.pose) for name, est in methods.items()}
    times = timed_methods(methods, outcomes, obj, img, settings.timing_reps)
    return {"image_id": image.image_id, "rate": rate, "draw": draw,
            "methods": {name: {"rotation_deg": o.rotation_deg, "refused": o.refused, "failed": o.failed,
                               "error": o.error} for name, o in outcomes.items()},
            "times_us": times, "ratios": pair_ratios(times, OUTLIER_PAIRS)}


def summarize_outliers(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per rate and method: problems, success rate (rotation error < 1 deg; no pose is a failure), refusals, the
    median rotation error and time; per rate and pair the ratios' spread."""
    out: dict[str, Any] = {}
    for rate in dict.fromkeys(r["rate"] for r in records):
        rows = [r for r in records if r["rate"] == rate]
        methods: dict[str, Any] = {}
        for name in dict.fromkeys(m for r in rows for m in r["methods"]):
            entries = [(r["methods"][name], r["times_us"].get(name)) for r in rows if name in r["methods"]]
            rot = [e["rotation_deg"] for e, _ in entries if e["rotation_deg"] is not None]
            methods[name] = {"problems": len(entries), "refused": sum(e["refused"] for e, _ in entries),
                             "failed": sum(e["failed"] for e, _ in entries),
                             "success_rate": sum(r < SUCCESS_DEG for r in rot) / len(entries),
                             "median_rotation_deg": _median(rot),
                             "median_us": _median([t for _, t in entries if t is not None])}
        out[f"{rate:g}"] = {"methods": methods, "ratios": summarize_ratios(rows, "ratios", "times_us")}
    return out


def outliers_part(images: Sequence[ColmapImage], settings: Settings, bar: Progress, done: int) -> dict[str, Any]:
    records = []
    for image in images:
        for rate in OUTLIER_RATES:
            for draw in range(settings.outlier_draws):
                records.append(outliers_problem(image, rate, draw, settings))
        done += 1
        bar.update(done, f"outliers, image {image.image_id}")
    return {"draws_per_image": settings.outlier_draws, "problems": records, "summary": summarize_outliers(records)}


def _versions() -> dict[str, str]:
    from .. import __version__

    return {"resect": str(__version__), "numpy": str(np.__version__), "python": platform.python_version(),
            **peer_lib.versions()}


def run(folder: str | Path, out_dir: str | Path | None = None, settings: Settings = Settings(),
        progress: bool = True) -> dict[str, Any]:
    """Every part on the COLMAP model in ``folder``; writes ``results.json`` and ``tables.md`` to ``out_dir``
    (default ``bench/results/real/<folder's name>``) and returns the results."""
    if settings.subsets < 1 or settings.outlier_draws < 0 or settings.timing_reps < 0:
        raise _resect.InputError("subsets must be >= 1, outlier draws and timing rounds >= 0")
    if settings.max_images is not None and settings.max_images < 1:
        raise _resect.InputError(f"max_images must be >= 1, got {settings.max_images}")
    images = read_model(folder)[: settings.max_images]
    if not images:
        raise _resect.InputError(f"the COLMAP model in {folder} has no registered image")
    notes = peer_notes(images)
    bar = Progress("real", 3 * len(images), progress)
    report: dict[str, Any] = {
        "model": Path(folder).resolve().name, "images": len(images), "settings": asdict(settings),
        "cpu": cpu_features(), "versions": _versions(), "notes": notes,
        "protocol": {"bad_rotation_deg": BAD_ROTATION_DEG, "bad_centre_depth": BAD_CENTRE_DEPTH,
                     "success_deg": SUCCESS_DEG, "threshold_px": THRESHOLD_PX, "confidence": CONFIDENCE,
                     "max_iterations": MAX_ITERATIONS, "min_iterations": MIN_ITERATIONS,
                     "subset_poselib": SUBSET_POSELIB, "subset_ns": list(SUBSET_NS),
                     "outlier_rates": list(OUTLIER_RATES), "opencv_robust": "USAC_MAGSAC",
                     "rotation_error": "geodesic angle (deg)", "reference": REFERENCE}}
    report["full"] = full_part(images, settings, bar, 0)
    report["subsets"] = subsets_part(images, settings, bar, len(images))
    report["outliers"] = outliers_part(images, settings, bar, 2 * len(images))
    bar.close()
    out = Path(out_dir) if out_dir is not None else Path("bench/results/real") / report["model"]
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(report, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    (out / "tables.md").write_text(tables(report) + "\n", encoding="utf-8")
    report["out"] = str(out)
    return report


# ---------------------------------------------------------------------------------------------------------------
# tables


def _g(v: Optional[float], digits: int = 3) -> str:
    return "-" if v is None else f"{v:.{digits}g}"


def _pct(v: Optional[float]) -> str:
    return "-" if v is None else f"{100 * v:.1f} %"


def _small_pct(v: Optional[float]) -> str:
    return "-" if v is None else f"{100 * v:.2g} %"


def _range(s: Optional[dict[str, float]], scale: float = 1.0) -> str:
    if s is None:
        return "-"
    return f"{s['median'] * scale:.3g} [{s['min'] * scale:.3g}-{s['max'] * scale:.3g}]"


def full_table(report: dict[str, Any]) -> str:
    """Full n: per method, images solved / refused / failed and the median errors against COLMAP."""
    lines = ["| method | rows | solved | refused | failed | median rotation error (deg) | largest (deg) | "
             "median centre error | median centre error / depth |",
             "|---|---|---|---|---|---|---|---|---|"]
    for key, rows in (("summary", "all"), ("distinct_summary", "distinct 3D points")):
        for name, s in report["full"][key].items():
            lines.append(f"| {name} | {rows} | {s['solved']}/{s['images']} | {s['refused']} | {s['failed']} | "
                         f"{_g(s['median_rotation_deg'])} | {_g(s['max_rotation_deg'])} | {_g(s['median_centre'])} | "
                         f"{_small_pct(s['median_centre_depth'])} |")
    return "\n".join(lines)


def refusals(report: dict[str, Any]) -> list[str]:
    """The first refusal message of each resect method of the full-n part that refused an image."""
    out = []
    for key, rows in (("summary", "all rows"), ("distinct_summary", "distinct 3D points")):
        for name, s in report["full"][key].items():
            if s["refused"]:
                out.append(f"{name} ({rows}) refused {s['refused']} of {s['images']} images, first: "
                           f"{s['first_refusal']}")
    return out


def ratio_table(ratios: dict[str, Any], label: str) -> list[str]:
    return [f"| {label} | {pair} | {r['problems']} | {_range(r['ratio'])} | {_range(r['resect_us'], 1e-3)} | "
            f"{_range(r['peer_us'], 1e-3)} |" for pair, r in ratios.items()]


def timing_table(report: dict[str, Any]) -> str:
    """The per-problem time ratios (resect / peer): median [range], with each side's median times."""
    lines = ["| rows | resect / peer | problems | ratio, median [range] | resect ms, median [range] | "
             "peer ms, median [range] |", "|---|---|---|---|---|---|"]
    lines += ratio_table(report["full"]["ratios"], "full n, all rows")
    lines += ratio_table(report["full"]["distinct_ratios"], "full n, distinct 3D points")
    for rate, s in report["outliers"]["summary"].items():
        lines += ratio_table(s["ratios"], f"{100 * float(rate):.0f} % outliers")
    return "\n".join(lines)


def subsets_table(report: dict[str, Any]) -> str:
    """Subsets: per n and method the bad rate, refusals and failures, median errors and time."""
    part = report["subsets"]
    lines = [f"| n | method | bad rate | refused | no pose | median rotation error (deg) | "
             f"median rotation to {REFERENCE} (deg) | median us |", "|---|---|---|---|---|---|---|---|"]
    for n, methods in part["by_n"].items():
        for name, s in methods.items():
            lines.append(f"| {n} | {name} | {_pct(s['bad_rate'])} | {s['refused']} | {s['failed']} | "
                         f"{_g(s['median_rotation_deg'])} | {_g(s['median_to_reference_deg'])} | "
                         f"{_g(s['median_us'])} |")
    return "\n".join(lines)


def flags_table(report: dict[str, Any]) -> str:
    """Subsets: for resect's methods, the share of bad and of good poses that flag themselves."""
    part = report["subsets"]
    lines = [f"| n | method | bad poses flagged ({part['flag']}) | good poses flagged | bad poses | good poses |",
             "|---|---|---|---|---|---|"]
    for n, methods in part["by_n"].items():
        for name, s in methods.items():
            if s["bad_with_pose"] is None:
                continue
            lines.append(f"| {n} | {name} | {_pct(s['bad_flagged'])} | {_pct(s['good_flagged'])} | "
                         f"{s['bad_with_pose']} | {s['good_poses']} |")
    return "\n".join(lines)


def outliers_table(report: dict[str, Any]) -> str:
    """Injected outliers: per rate and method the success rate, median rotation error and time."""
    lines = ["| outliers | method | problems | success (< 1 deg) | refused | no pose | median rotation error (deg) | "
             "median ms |", "|---|---|---|---|---|---|---|---|"]
    for rate, s in report["outliers"]["summary"].items():
        for name, m in s["methods"].items():
            ms = None if m["median_us"] is None else m["median_us"] / 1e3
            lines.append(f"| {100 * float(rate):.0f} % | {name} | {m['problems']} | {_pct(m['success_rate'])} | "
                         f"{m['refused']} | {m['failed']} | {_g(m['median_rotation_deg'])} | {_g(ms)} |")
    return "\n".join(lines)


def tables(report: dict[str, Any]) -> str:
    """Every table of a report as markdown, with the run's settings, processor and notes."""
    cpu = report["cpu"]
    s = report["settings"]
    avx512 = ", ".join(cpu["avx512"]) if cpu["avx512"] else "none"
    head = [f"# Real COLMAP model `{report['model']}`: {report['images']} images", "",
            f"Subsets per image and n: {report['subsets']['per_image']}; outlier draws per image and rate: "
            f"{report['outliers']['draws_per_image']}; timed rounds per problem: {s['timing_reps']}; seed {s['seed']}"
            f"{' (quick)' if s['quick'] else ''}.",
            f"Processor: {cpu['model']}, {cpu['cpus']} logical CPUs, AVX2 {cpu['avx2']}, FMA {cpu['fma']}, "
            f"AVX-512: {avx512}. Versions: " + ", ".join(f"{k} {v}" for k, v in report["versions"].items()) + "."]
    head += [f"Note: {n}" for n in report["notes"]]
    parts = ["## Full n: errors against COLMAP's pose", full_table(report)]
    parts += [f"Refused: {r}" for r in refusals(report)]
    parts += ["## Timing: resect's time over the peer's, per problem (interleaved calls on the same rows)",
              timing_table(report),
              f"## Subsets of distinct 3D points: bad = rotation > {BAD_ROTATION_DEG:g} deg or centre > "
              f"{100 * BAD_CENTRE_DEPTH:g} % of the viewing depth from COLMAP's (no pose counts as bad)",
              subsets_table(report),
              "## Subsets: resect's poses that flag themselves", flags_table(report),
              f"## Injected outliers (uniform over the image), threshold {THRESHOLD_PX:g} px", outliers_table(report)]
    return "\n".join(head) + "\n\n" + "\n\n".join(parts)
