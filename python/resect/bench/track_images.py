"""Marker tracking on rendered sequences: resect's pipeline (detection, then the sequence's poses) against OpenCV's
own (``cv2.aruco`` detection, then ``cv2.solvePnP`` frame by frame), on the same frames, against the true poses."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import partial
from typing import Any, Callable, TypeVar

import numpy as np
from numpy.typing import NDArray

from .. import metrics
from ..pose import Pose
from ..track import _opencv
from ..track.detect import Detector, detector_parameters
from ..track.markers import MarkerMap, marker_map_from_dict
from ..track.pipeline import TRACK_MODES, _poses, has_sequence_estimator
from ..track.render import RenderedSequence, RenderSettings, render_sequence

#: A pose is bad when its attitude error (``resect.metrics.attitude_error_deg``) reaches this (deg).
BAD_ATTITUDE_DEG = 10.0

Observation = tuple[NDArray[np.float64], NDArray[np.float64]]


@dataclass(frozen=True)
class Scene:
    """One rendered sequence: a name, a map, the render settings and, optionally, a viewing distance."""

    name: str
    marker_map: MarkerMap
    settings: RenderSettings = field(default_factory=RenderSettings)
    distance: float | None = None
    max_tilt_deg: float = 45.0


def single_marker_map(size: float = 0.1) -> MarkerMap:
    return marker_map_from_dict({"dictionary": "DICT_4X4_50", "markers": [{"id": 0, "size": size}]})


def board_map(size: float = 0.08, spacing: float = 0.11) -> MarkerMap:
    """Six markers of DICT_4X4_50 in a 3 x 2 grid on a plane."""
    markers = [{"id": 10 + 3 * row + col, "size": size, "t": [(col - 1) * spacing, (0.5 - row) * spacing, 0.0]}
               for row in range(2) for col in range(3)]
    return marker_map_from_dict({"dictionary": "DICT_4X4_50", "markers": markers})


def scenes() -> list[Scene]:
    """The sequences: one marker near (about 160 px wide) and far (about 25 px, noisier), a board of six markers,
    and the board with blocks over a marker's corner in half of the frames."""
    single, board = single_marker_map(), board_map()
    return [
        Scene("single marker", single),
        Scene("single marker, far", single, RenderSettings(noise_sigma=4.0, blur_sigma_px=0.9), distance=2.4),
        Scene("board of 6", board),
        Scene("board of 6, occlusions", board, RenderSettings(occlusion_rate=0.5, occlusion_size=0.5)),
    ]


def _opencv_observations(frames: list[NDArray[np.uint8]], marker_map: MarkerMap) -> tuple[list[Observation | None],
                                                                                          float]:
    """OpenCV's own detection (``ArucoDetector``, sub-pixel refinement) of the map's markers; the seconds taken."""
    cv2 = _opencv.cv2()
    assert marker_map.dictionary is not None
    detector = cv2.aruco.ArucoDetector(_opencv.dictionary(marker_map.dictionary), detector_parameters())
    out: list[Observation | None] = []
    start = time.perf_counter()
    for image in frames:
        corners, ids, _ = detector.detectMarkers(image)
        obj, img = [], []
        for quad, marker_id in zip(corners, [] if ids is None else ids.ravel().tolist()):
            marker = marker_map.marker(int(marker_id))
            if marker is not None:
                obj.append(marker.corners)
                img.append(quad.reshape(4, 2).astype(np.float64))
        out.append((np.vstack(obj), np.vstack(img)) if obj else None)
    return out, time.perf_counter() - start


def _opencv_poses(observations: list[Observation | None], K: NDArray[np.float64], flag: int,
                  min_points: int) -> list[Pose | None]:
    cv2 = _opencv.cv2()
    poses: list[Pose | None] = []
    for obs in observations:
        if obs is None or len(obs[0]) < min_points:
            poses.append(None)
            continue
        try:
            ok, rvec, tvec = cv2.solvePnP(obs[0], obs[1], K, None, flags=flag)
        except cv2.error:
            ok = False
        poses.append(Pose.from_rvec(rvec.ravel(), tvec.ravel()) if ok else None)
    return poses


def _summary(poses: list[Pose | None], truth: list[Pose], seconds: float) -> dict[str, Any]:
    """The share of posed frames with a bad attitude, the median errors, the frames without a pose, the time."""
    att = [metrics.attitude_error_deg(t.R, p.R) for p, t in zip(poses, truth) if p is not None]
    pos = [float(np.linalg.norm(p.center - t.center)) for p, t in zip(poses, truth) if p is not None]
    pct = [metrics.position_error_pct(t.center, p.center) for p, t in zip(poses, truth) if p is not None]
    n = len(truth)
    return {
        "frames": n,
        "no_pose": n - len(att),
        "bad_share": float(np.mean(np.asarray(att) >= BAD_ATTITUDE_DEG)) if att else None,
        "median_attitude_deg": float(np.median(att)) if att else None,
        "median_position": float(np.median(pos)) if pos else None,
        "median_position_pct": float(np.median(pct)) if pct else None,
        "ms_per_frame": 1000.0 * seconds / max(n, 1),
    }


T = TypeVar("T")


def _verdicts(poses: list[Pose | None], truth: list[Pose]) -> dict[str, Any]:
    """resect's verdicts against the truth: the share of posed frames it trusts, and of those the share with a
    bad attitude."""
    trusted = [metrics.attitude_error_deg(t.R, p.R) for p, t in zip(poses, truth) if p is not None and p.trusted]
    posed = sum(p is not None for p in poses)
    return {"trusted_share": len(trusted) / posed if posed else None,
            "bad_share_of_trusted": float(np.mean(np.asarray(trusted) >= BAD_ATTITUDE_DEG)) if trusted else None}


def _timed(fn: Callable[[], T]) -> tuple[T, float]:
    """``fn()`` and the seconds it took."""
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def _resect_methods(seq: RenderedSequence, seed: int) -> dict[str, dict[str, Any]]:
    """resect's pipeline: its detector, then each mode (one, ``frame``, while resect has no sequence
    estimator: the modes would all solve frame by frame)."""
    detector = Detector(seq.marker_map)
    start = time.perf_counter()
    observations = [detector.detect(f).observation() for f in seq.frames]
    detect_s = time.perf_counter() - start
    modes = TRACK_MODES if has_sequence_estimator() else ("frame",)
    out = {}
    for mode in modes:
        (poses, _), pose_s = _timed(partial(_poses, observations, seq.camera, mode, seed=seed))
        summary = _summary(poses, seq.poses, detect_s + pose_s)
        out[f"resect {mode}"] = {**summary, **_verdicts(poses, seq.poses)}
    return out


def _opencv_methods(seq: RenderedSequence) -> dict[str, dict[str, Any]]:
    """OpenCV: IPPE_SQUARE for one marker; IPPE and SQPNP for several."""
    cv2 = _opencv.cv2()
    observations, detect_s = _opencv_observations(seq.frames, seq.marker_map)
    K = np.array([[seq.camera.params[0], 0.0, seq.camera.params[2]], [0.0, seq.camera.params[1],
                                                                         seq.camera.params[3]], [0.0, 0.0, 1.0]])
    if len(seq.marker_map.markers) == 1:
        flags = {"opencv IPPE_SQUARE": cv2.SOLVEPNP_IPPE_SQUARE}
    else:
        flags = {"opencv IPPE": cv2.SOLVEPNP_IPPE, "opencv SQPNP": cv2.SOLVEPNP_SQPNP}
    out = {}
    for name, flag in flags.items():
        poses, pose_s = _timed(partial(_opencv_poses, observations, K, flag, 4))
        out[name] = _summary(poses, seq.poses, detect_s + pose_s)
    return out


def run_rendered_pipeline(quick: bool, seed: int) -> dict[str, Any]:
    """Render every scene of :func:`scenes` (``quick``: 40 frames each, else 300; seeded), run resect's pipeline
    and OpenCV's on the same frames, and return per scene and method the share of posed frames with an attitude
    error of 10 deg or more, the median attitude (deg) and camera-centre errors (map units and % of the
    distance), the frames without a pose and the time per frame (detection and pose, ms); for resect also the
    share of posed frames it trusts and the share of bad poses among those."""
    n_frames = 40 if quick else 300
    out: dict[str, Any] = {"quick": quick, "seed": seed, "frames_per_scene": n_frames,
                           "bad_attitude_deg": BAD_ATTITUDE_DEG,
                           "sequence_estimator": has_sequence_estimator(), "scenes": []}
    for i, scene in enumerate(scenes()):
        seq = render_sequence(scene.marker_map, n_frames, seed=seed + i, settings=scene.settings,
                              distance=scene.distance, max_tilt_deg=scene.max_tilt_deg)
        methods = {**_resect_methods(seq, seed), **_opencv_methods(seq)}
        out["scenes"].append({"name": scene.name, "markers": len(scene.marker_map.markers),
                              "occluded_frames": sum(bool(o) for o in seq.occluded), "methods": methods})
    return out


def table(report: dict[str, Any]) -> str:
    """The results as a Markdown table."""
    lines = ["| scene | method | bad (>= 10 deg) | median e_att (deg) | median centre error | no pose | ms/frame "
             "| trusted (bad among them) |", "|---|---|---|---|---|---|---|---|"]

    def fmt(v: Any, spec: str) -> str:
        return "-" if v is None else format(v, spec)

    for scene in report["scenes"]:
        for name, m in scene["methods"].items():
            lines.append(f"| {scene['name']} | {name} | {fmt(m['bad_share'], '.1%')} | "
                         f"{fmt(m['median_attitude_deg'], '.3f')} | {fmt(m['median_position'], '.4f')} "
                         f"({fmt(m['median_position_pct'], '.2f')} %) | {m['no_pose']}/{m['frames']} | "
                         f"{m['ms_per_frame']:.2f} | {fmt(m.get('trusted_share'), '.0%')} "
                         f"({fmt(m.get('bad_share_of_trusted'), '.0%')}) |")
    return "\n".join(lines)
