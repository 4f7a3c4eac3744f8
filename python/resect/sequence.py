"""Poses of a sequence of frames: a camera moving smoothly while it sees a target. The frames together choose among
each frame's local minima (the two-fold ambiguity of a planar target) and pool their noise.

``track_pnp(frames, camera, mode="offline")`` solves a whole sequence: a Viterbi pass chooses one minimum per frame
under a constant-velocity motion model, then every pose is refined jointly on all frames' residuals and the motion.
``PoseTracker`` is the causal (online) tracker, one frame at a time; ``mode="online"`` runs it over a list.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Sequence

from numpy.typing import ArrayLike

from . import _resect
from ._validate import (MAX_ITERATIONS, as_count, as_finite_float, as_open_unit, as_points, as_positive_float,
                        as_seed, input_error, instance_of)
from .camera import Camera
from .gpnp import solve_gpnp
from .pose import Pose
from .rays import Rays
from .robust import ransac_gpnp, ransac_pnp
from .solve import solve_pnp

#: The modes of :func:`track_pnp`.
TRACK_MODES = ("offline", "online", "frame")
#: The inlier threshold of the per-frame RANSAC when none is given (``ransac_pnp``'s default).
DEFAULT_THRESHOLD_PX = 3.5
#: The largest lag of the online tracker (its window holds 12 frames).
MAX_LAG = 11


def _process_noise(value: Any) -> tuple[float, float] | None:
    if value is None:
        return None
    try:
        angular_deg, position = value
    except (TypeError, ValueError):
        raise input_error(f"process_noise must be (angular_deg, position), got {value!r}",
                          argument="process_noise") from None
    a = as_positive_float(angular_deg, "process_noise[0] (angular_deg)")
    p = as_positive_float(position, "process_noise[1] (position)")
    return math.radians(a), p


def _ransac(ransac: bool, threshold_px: float | None, confidence: float, max_iterations: int,
            seed: int | None) -> tuple[float, float, int, int] | None:
    if not ransac:
        return None
    threshold = DEFAULT_THRESHOLD_PX if threshold_px is None else threshold_px
    return (as_positive_float(threshold, "threshold_px"), as_open_unit(confidence, "confidence"),
            as_count(max_iterations, "max_iterations", 1, MAX_ITERATIONS), as_seed(seed))


def _frame_arrays(frame: Any, k: int) -> tuple[Any, Any] | None:
    if frame is None:
        return None
    try:
        obj, img = frame
    except (TypeError, ValueError):
        raise input_error(f"frames[{k}] must be (object_points, image_points) or None, got {type(frame).__name__}",
                          argument="frames", frame=k) from None
    return (as_points(obj, f"frames[{k}] object_points", 3), as_points(img, f"frames[{k}] image_points", 2))


def _ray_frame(frame: Any, k: int) -> tuple[Any, Rays] | None:
    if frame is None:
        return None
    try:
        obj, rays = frame
    except (TypeError, ValueError):
        raise input_error(f"frames[{k}] must be (object_points, rays) or None, got {type(frame).__name__}",
                          argument="frames", frame=k) from None
    rays = instance_of(rays, Rays, f"frames[{k}] rays", "a resect.Rays")
    return as_points(obj, f"frames[{k}] object_points", 3), rays


def _checked_sequence(frames: Any, mode: str, times: Any) -> list[float] | None:
    if mode not in TRACK_MODES:
        raise input_error(f"mode must be one of {', '.join(TRACK_MODES)}, got {mode!r}", argument="mode")
    if isinstance(frames, (str, bytes)) or not hasattr(frames, "__len__"):
        raise input_error(f"frames must be a list of observation pairs, got {type(frames).__name__}",
                          argument="frames")
    if times is None:
        return None
    time_list = [as_finite_float(t, f"times[{k}]") for k, t in enumerate(list(times))]
    if len(time_list) != len(frames):
        raise input_error(f"times has {len(time_list)} entries but frames has {len(frames)}; give one per frame",
                          argument="times")
    return time_list


def track_gpnp(frames: Sequence[Any], mode: str = "offline", *, times: ArrayLike | None = None,
               process_noise: tuple[float, float] | None = None, sigma_rad: float | None = None,
               ransac: bool = False, threshold_rad: float = 0.01, confidence: float = 0.9999,
               max_iterations: int = 10000, seed: int | None = 0, ambiguity_significance: float = 0.05,
               lag: int = 0) -> list[Pose | None]:
    """One pose (world -> device) per frame of a generalized device's sequence, as :func:`track_pnp` for a camera.

    ``frames``: a list of ``(object_points, rays)`` pairs (:class:`Rays` in the device frame) or ``None``. The
    residuals are the angles between each ray and its point (``sigma_rad``: their noise, default estimated;
    ``threshold_rad``: the per-frame RANSAC's inlier bound). ``mode="frame"`` solves each frame with
    ``solve_gpnp``.
    """
    time_list = _checked_sequence(frames, mode, times)
    arrays = [_ray_frame(f, k) for k, f in enumerate(frames)]
    noise = _process_noise(process_noise)
    sigma = None if sigma_rad is None else as_positive_float(sigma_rad, "sigma_rad")
    significance = as_open_unit(ambiguity_significance, "ambiguity_significance")
    robust = _ransac(ransac, threshold_rad, confidence, max_iterations, seed)
    held = as_count(lag, "lag", 0, MAX_LAG)
    if mode == "frame":
        return [_one_device_frame(a, sigma, robust) for a in arrays]
    rays = [None if a is None else (a[0], a[1].origins, a[1].directions) for a in arrays]
    poses: list[Pose | None] = _resect.track_gpnp(rays, mode, time_list, noise, sigma, significance, robust, held)
    return poses


def _one_device_frame(arrays: tuple[Any, Rays] | None, sigma: float | None,
                      robust: tuple[float, float, int, int] | None) -> Pose | None:
    if arrays is None:
        return None
    obj, rays = arrays
    if robust is not None:
        return _unless_skipped(lambda: ransac_gpnp(obj, rays, threshold=robust[0], confidence=robust[1],
                                                   max_iterations=robust[2], seed=robust[3], sigma_rad=sigma))
    return _unless_skipped(lambda: solve_gpnp(obj, rays, sigma_rad=sigma))


def _unless_skipped(solve: Callable[[], Pose]) -> Pose | None:
    """``solve()``, or None where the frame has no pose of its own (degenerate, no solution, too few points), as
    the sequence paths skip such a frame."""
    try:
        return solve()
    except (_resect.DegenerateError, _resect.NoSolutionError):
        return None
    except _resect.InputError as e:
        if getattr(e, "reason", "") in ("too_few_points", "too_few_distinct_points"):
            return None
        raise


def track_pnp(frames: Sequence[Any], camera: Camera, mode: str = "offline", *,
              times: ArrayLike | None = None, process_noise: tuple[float, float] | None = None,
              sigma_px: float | None = None, ransac: bool = False, threshold_px: float | None = None,
              confidence: float = 0.9999, max_iterations: int = 10000, seed: int | None = 0,
              ambiguity_significance: float = 0.05, lag: int = 0) -> list[Pose | None]:
    """One pose per frame of a sequence seen by one camera.

    ``frames``: a list of ``(object_points, image_points)`` pairs (``(N, 3)`` and ``(N, 2)``, OpenCV's layouts
    too; frames may see different points) or ``None`` for a frame without observations. Returns one
    :class:`Pose` per frame, ``None`` where a frame has none (no observations, too few or degenerate points).

    ``mode``: ``"offline"`` (the whole sequence: a Viterbi choice among each frame's minima, then the joint
    refinement of every pose under the motion model; each pose has the smoother's precision), ``"online"`` (the
    causal :class:`PoseTracker` over the list: each pose from its frame and the ones before it, and with ``lag``
    the ``lag`` frames after it), ``"frame"`` (``solve_pnp`` per frame, no motion).

    ``times``: the time of each frame (increasing; default the frame numbers). ``process_noise``: ``(angular_deg,
    position)``, how much the angular velocity (degrees per unit of time) and the velocity of the camera centre
    (world units per unit of time) change over one unit of time, one standard deviation; default 0.29 deg and
    0.2 % of the camera distance per frame interval. ``sigma_px``: the pixel noise (default: estimated from the
    frames' residuals). ``ransac``: RANSAC on each frame first (``threshold_px``, default 3.5, ``confidence``,
    ``max_iterations``, ``seed``), its inliers then form the frame.

    Each pose keeps its verdicts: ``ambiguous`` when the sequence still cannot choose the frame's minimum (or
    cannot pin its attitude down), ``fit_ok`` on the frame's own residuals; ``pose.stats["path"]`` is
    ``sequence-offline`` or ``sequence-online``, ``pose.stats["track"]`` what the tracker did at the frame.
    """
    camera = instance_of(camera, Camera, "camera", "a resect.Camera")
    time_list = _checked_sequence(frames, mode, times)
    arrays = [_frame_arrays(f, k) for k, f in enumerate(frames)]
    noise = _process_noise(process_noise)
    sigma = None if sigma_px is None else as_positive_float(sigma_px, "sigma_px")
    significance = as_open_unit(ambiguity_significance, "ambiguity_significance")
    robust = _ransac(ransac, threshold_px, confidence, max_iterations, seed)
    held = as_count(lag, "lag", 0, MAX_LAG)
    if mode == "frame":
        return [_one_frame(a, camera, sigma, robust) for a in arrays]
    poses: list[Pose | None] = _resect.track_pnp(arrays, camera._core, mode, time_list, noise, sigma, significance,
                                                 robust, held)
    return poses


def _one_frame(arrays: tuple[Any, Any] | None, camera: Camera, sigma: float | None,
               robust: tuple[float, float, int, int] | None) -> Pose | None:
    if arrays is None:
        return None
    obj, img = arrays
    if robust is not None:
        return _unless_skipped(lambda: ransac_pnp(obj, img, camera, threshold_px=robust[0], confidence=robust[1],
                                                  max_iterations=robust[2], seed=robust[3], sigma_px=sigma))
    return _unless_skipped(lambda: solve_pnp(obj, img, camera, sigma_px=sigma))


class PoseTracker:
    """The causal pose tracker: ``tracker.update(object_points, image_points) -> Pose | None``, one frame at a time.

    Each update solves the latest 12 frames as :func:`track_pnp` solves a whole sequence (the choice of each
    frame's minimum under the motion model, then the joint refinement), so that a track that met the mirror
    branch of a planar target's two minima turns back as soon as the frames tell them apart. The options are
    those of :func:`track_pnp`; ``camera=None`` tracks a generalized device (``update(object_points, rays)``,
    ``sigma_px`` then the rays' angular noise in radians). With ``lag`` L, ``update`` returns the pose of the frame given L updates before
    (None for the first L; ``pose.stats["frame"]`` is its number) and ``finish()`` the last L as ``(frame,
    pose)`` pairs. ``update``'s ``time`` defaults to the frame's number; ``skip()`` marks a frame without
    observations, ``reset()`` forgets the motion.
    """

    def __init__(self, camera: Camera | None, *, process_noise: tuple[float, float] | None = None,
                 sigma_px: float | None = None, ransac: bool = False, threshold_px: float | None = None,
                 confidence: float = 0.9999, max_iterations: int = 10000, seed: int | None = 0,
                 ambiguity_significance: float = 0.05, lag: int = 0):
        if camera is not None:
            camera = instance_of(camera, Camera, "camera", "a resect.Camera or None (a generalized device)")
        self.camera = camera
        self._inner = _resect._PoseTracker(
            None if camera is None else camera._core, _process_noise(process_noise),
            None if sigma_px is None else as_positive_float(sigma_px, "sigma_px"),
            as_open_unit(ambiguity_significance, "ambiguity_significance"),
            _ransac(ransac, threshold_px, confidence, max_iterations, seed), as_count(lag, "lag", 0, MAX_LAG))

    def update(self, object_points: ArrayLike, observations: Any, time: float | None = None) -> Pose | None:
        """The pose of the next frame, ``None`` when the frame has none (too few or degenerate points).
        ``observations``: the (N, 2) image points through the tracker's camera, or the :class:`Rays` of a
        generalized device (a tracker made with ``camera=None``)."""
        obj = as_points(object_points, "object_points", 3)
        t = None if time is None else as_finite_float(time, "time")
        if self.camera is None:
            rays = instance_of(observations, Rays, "rays", "a resect.Rays")
            result: Pose | None = self._inner.update(obj, (rays.origins, rays.directions), t)
        else:
            result = self._inner.update(obj, as_points(observations, "image_points", 2), t)
        return result

    def finish(self) -> list[tuple[int, Pose]]:
        """The poses the lag still holds back, oldest first, as ``(frame, pose)`` pairs."""
        return [(int(k), p) for k, p in self._inner.finish()]

    def skip(self) -> None:
        """A frame without observations: the motion carries on."""
        self._inner.skip()

    def reset(self) -> None:
        """Forget the motion: the next frame starts the track anew."""
        self._inner.reset()

    @property
    def frames(self) -> int:
        """The frames given so far (skipped ones included)."""
        return int(self._inner.frames)

