"""From frames to poses: detect the map's markers in every frame, estimate the sequence of poses, write the poses
table and the overlay."""

from __future__ import annotations

import csv
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Literal, Sequence

import numpy as np
from numpy.typing import NDArray

from .. import _resect
from .._progress import Progress
from .._validate import input_error
from ..camera import Camera
from ..pose import Pose
from ..robust import ransac_pnp
from ..solve import solve_pnp
from .detect import Detection, Detector
from .markers import MarkerMap, read_json_file
from .video import FrameSource, OverlayWriter, draw_overlay, open_frames

log = logging.getLogger("resect.track")

#: How a sequence is estimated: ``offline`` (the whole sequence smoothed), ``online`` (a causal tracker, each pose
#: from the frames up to it) or ``frame`` (each frame on its own).
TrackMode = Literal["offline", "online", "frame"]
TRACK_MODES: tuple[TrackMode, ...] = ("offline", "online", "frame")

#: The columns of the poses table, one row per frame; the pose columns are empty for a frame without a pose.
CSV_COLUMNS: tuple[str, ...] = (
    "frame", "time_s", "markers", "points", "marker_ids",
    "rvec_x", "rvec_y", "rvec_z", "t_x", "t_y", "t_z", "center_x", "center_y", "center_z",
    "rms_px", "converged", "ambiguous", "fit_ok", "trusted", "method",
)

Observation = tuple[NDArray[np.float64], NDArray[np.float64]]

#: Fewest points a frame needs for a pose.
MIN_POINTS = 4


@dataclass(frozen=True)
class TrackedFrame:
    """One frame's detection and pose (None when it has none)."""

    index: int
    time_s: float | None
    detection: Detection
    pose: Pose | None


@dataclass(frozen=True)
class TrackResult:
    """The frames of a run, the mode asked for and the estimator that ran (``track_pnp`` or per-frame
    ``solve_pnp``), and where the overlay went (None without one)."""

    frames: list[TrackedFrame]
    mode: str
    estimator: str
    overlay: Path | None = None

    @property
    def posed(self) -> int:
        return sum(f.pose is not None for f in self.frames)


def read_camera_file(path: str | Path) -> Camera:
    """A camera from a JSON file holding one of the camera forms (``Camera.from_dict``), or a problem file's
    ``camera``; errors name the file and the field."""
    data = read_json_file(path, "camera file")
    if isinstance(data, dict) and "model" not in data and "camera" in data:
        data = data["camera"]
    try:
        return Camera.from_dict(data, "camera")
    except _resect.InputError as exc:
        raise input_error(f"{path}: {exc}", argument=getattr(exc, "argument", None)) from None


def has_sequence_estimator() -> bool:
    """Whether resect offers ``track_pnp`` (sequence estimation); without it every mode solves frame by frame."""
    import resect

    return hasattr(resect, "track_pnp")


def _check_mode(mode: str) -> TrackMode:
    for m in TRACK_MODES:
        if mode == m:
            return m
    raise input_error(f"unknown mode {mode!r}; choose one of {', '.join(TRACK_MODES)}", argument="mode")


def _solve_frame(observation: Observation | None, camera: Camera, sigma_px: float | None, ransac: bool,
                 threshold_px: float | None, seed: int | None) -> Pose | None:
    """One frame's pose on its own, or None when it has too few points or no pose is found."""
    if observation is None or len(observation[0]) < MIN_POINTS:
        return None
    obj, img = observation
    try:
        if ransac and len(obj) > MIN_POINTS:
            return ransac_pnp(obj, img, camera, threshold_px=3.5 if threshold_px is None else threshold_px,
                              seed=seed, sigma_px=sigma_px)
        return solve_pnp(obj, img, camera, sigma_px=sigma_px)
    except (_resect.NoSolutionError, _resect.DegenerateError):
        return None


def _poses(frames: Sequence[Observation | None], camera: Camera, mode: TrackMode = "offline", *,
           sigma_px: float | None = None, ransac: bool = False, threshold_px: float | None = None,
           seed: int | None = 0) -> tuple[list[Pose | None], str]:
    """The poses of a sequence of observations and the estimator used: resect's ``track_pnp`` when it exists,
    else ``solve_pnp`` (``ransac_pnp`` with ``ransac``) frame by frame. The one place the estimator is chosen."""
    import resect

    track = getattr(resect, "track_pnp", None)
    if track is not None:
        poses = track(list(frames), camera, mode, sigma_px=sigma_px, ransac=ransac, threshold_px=threshold_px,
                      seed=seed)
        return list(poses), "track_pnp"
    if mode != "frame":
        log.info("resect.track_pnp is not available: mode %s solves each frame on its own", mode)
    return [_solve_frame(f, camera, sigma_px, ransac, threshold_px, seed) for f in frames], "solve_pnp per frame"


def detect_frames(frames: Iterable[Any], detector: Detector, progress: Progress | None = None) -> list[Detection]:
    """The detection of every image (arrays, or :class:`~resect.track.video.Frame` objects)."""
    out = []
    for i, frame in enumerate(frames):
        out.append(detector.detect(getattr(frame, "image", frame)))
        if progress is not None:
            progress.update(i + 1, f"frame {i + 1}")
    return out


def track_images(images: Iterable[NDArray[Any]], marker_map: MarkerMap, camera: Camera,
                 mode: TrackMode = "offline", *, sigma_px: float | None = None, ransac: bool = False,
                 threshold_px: float | None = None, seed: int | None = 0) -> list[TrackedFrame]:
    """Detect the map in each image (in memory) and estimate the sequence's poses; one entry per image."""
    mode = _check_mode(mode)
    detections = detect_frames(images, Detector(marker_map))
    poses, _ = _poses([d.observation() for d in detections], camera, mode, sigma_px=sigma_px, ransac=ransac,
                      threshold_px=threshold_px, seed=seed)
    return [TrackedFrame(i, None, d, p) for i, (d, p) in enumerate(zip(detections, poses))]


def _write_overlay(source: FrameSource, frames: list[TrackedFrame], camera: Camera, marker_map: MarkerMap,
                   path: str | Path, progress: bool) -> Path:
    axis = 0.5 * marker_map.extent
    bar = Progress("overlay", len(frames), enabled=progress)
    with OverlayWriter(path, fps=source.fps or 30.0) as writer:
        for frame, tracked in zip(source, frames):
            writer.write(draw_overlay(frame.image, camera, tracked.pose, tracked.detection, axis,
                                      label=f"frame {frame.index}"))
            bar.update(frame.index + 1)
    bar.close()
    return writer.written_to


def track_video(source: str | Path, marker_map: MarkerMap, camera: Camera, mode: TrackMode = "offline", *,
                sigma_px: float | None = None, ransac: bool = False, threshold_px: float | None = None,
                seed: int | None = 0, overlay: str | Path | None = None, progress: bool = False) -> TrackResult:
    """The poses of every frame of a video file, an image folder or a glob pattern (``open_frames``): the markers
    detected, the sequence estimated in ``mode``, and with ``overlay`` the frames drawn again with the object's
    axes and the detected corners (a second pass over the source)."""
    mode = _check_mode(mode)
    frames = open_frames(source)
    bar = Progress("detect", len(frames), enabled=progress)
    times: list[float | None] = []
    detections: list[Detection] = []
    detector = Detector(marker_map)
    for frame in frames:
        detections.append(detector.detect(frame.image))
        times.append(frame.time_s)
        bar.update(frame.index + 1, f"{detections[-1].n_markers} markers")
    bar.close()
    poses, estimator = _poses([d.observation() for d in detections], camera, mode, sigma_px=sigma_px,
                              ransac=ransac, threshold_px=threshold_px, seed=seed)
    tracked = [TrackedFrame(i, t, d, p) for i, (t, d, p) in enumerate(zip(times, detections, poses))]
    written = None if overlay is None else _write_overlay(frames, tracked, camera, marker_map, overlay, progress)
    return TrackResult(tracked, mode, estimator, written)


def _flag(value: bool) -> int:
    return int(bool(value))


def csv_row(frame: TrackedFrame) -> list[Any]:
    """The poses table's row of one frame (:data:`CSV_COLUMNS`)."""
    d = frame.detection
    head: list[Any] = [frame.index, "" if frame.time_s is None else f"{frame.time_s:.6f}", d.n_markers, d.n_points,
                       " ".join(str(i) for i in d.marker_ids)]
    p = frame.pose
    if p is None:
        return head + [""] * (len(CSV_COLUMNS) - len(head))
    numbers = [*p.rvec, *p.t, *p.center]
    rms = "" if p.rms is None or not np.isfinite(p.rms) else f"{p.rms:.6g}"
    return head + [f"{v:.10g}" for v in numbers] + [rms, _flag(p.converged), _flag(p.ambiguous), _flag(p.fit_ok),
                                                    _flag(p.trusted), p.method or ""]


def write_poses_csv(frames: Sequence[TrackedFrame], path: str | Path) -> Path:
    """The poses table (:data:`CSV_COLUMNS`), one row per frame, to ``path``."""
    path = Path(path)
    if path.parent != Path(""):
        path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(CSV_COLUMNS)
        for frame in frames:
            w.writerow(csv_row(frame))
    return path
