"""The peer libraries' PnP methods behind one signature, for benchmarks on the same scenes as ours.

Each peer is a function ``(object_points, image_points, K) -> (R, t) or None`` (None when the peer refuses the input
or fails). Peers are available only when their package is installed (``pip install resect[compare]``).

For cameras with distortion (real models): :func:`opencv_pnp` and :func:`opencv_ransac` take OpenCV's distortion
coefficients too, :func:`poselib_absolute` a COLMAP camera dict, and :func:`opencv_camera` and
:func:`poselib_camera` give those forms of a resect camera.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable, Optional, Protocol, Sequence

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from ..camera import Camera

#: Peers that apply to coplanar points only.
PLANAR_ONLY = frozenset({"opencv-ippe"})

_F64 = NDArray[np.float64]
PeerResult = Optional[tuple[_F64, _F64]]
Peer = Callable[[_F64, _F64, _F64], PeerResult]
#: A generalized peer: ``(object_points, origins, directions) -> (R, t) or None``.
GeneralizedPeer = Callable[[_F64, _F64, _F64], PeerResult]
#: A robust peer's answer: ``(R, t, inlier mask)``, or None when it fails.
RobustResult = Optional[tuple[_F64, _F64, NDArray[np.bool_]]]


class DistortedPeer(Protocol):
    """An OpenCV solver with the camera's distortion: ``(object_points, image_points, K, dist=None)``."""

    def __call__(self, obj: _F64, img: _F64, K: _F64, dist: _F64 | None = None) -> PeerResult: ...


class DistortedRobustPeer(Protocol):
    """An OpenCV robust solver with the camera's distortion: ``(object_points, image_points, K, dist=None)``."""

    def __call__(self, obj: _F64, img: _F64, K: _F64, dist: _F64 | None = None) -> RobustResult: ...


def _finite_pose(R: _F64, t: _F64) -> PeerResult:
    return (R, t) if np.all(np.isfinite(R)) and np.all(np.isfinite(t)) else None


def opencv_pnp(flag: int, refine_lm: bool = False) -> DistortedPeer:
    """OpenCV's ``solvePnP`` with ``flag`` (a ``cv2.SOLVEPNP_*``), followed by ``solvePnPRefineLM`` when
    ``refine_lm``, as ``(object_points, image_points, K, dist=None) -> (R, t) or None``."""
    import cv2

    def run(obj: _F64, img: _F64, K: _F64, dist: _F64 | None = None) -> PeerResult:
        try:
            ok, rvec, tvec = cv2.solvePnP(obj, img, K, dist, flags=flag)
            if not ok:
                return None
            if refine_lm:
                rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, dist, rvec, tvec)
        except cv2.error:
            return None
        R = np.asarray(cv2.Rodrigues(rvec)[0], dtype=np.float64)
        return _finite_pose(R, np.ravel(np.asarray(tvec, dtype=np.float64)))

    return run


def opencv_ransac(flag: int, threshold_px: float, confidence: float, max_iterations: int) -> DistortedRobustPeer:
    """OpenCV's ``solvePnPRansac`` with ``flag`` (``cv2.USAC_MAGSAC``, ``cv2.USAC_DEFAULT``, ...), its inlier
    threshold, confidence and iteration cap, as ``(object_points, image_points, K, dist=None) -> (R, t, inliers)
    or None``."""
    import cv2

    def run(obj: _F64, img: _F64, K: _F64, dist: _F64 | None = None) -> RobustResult:
        try:
            ok, rvec, tvec, inl = cv2.solvePnPRansac(obj, img, K, dist, iterationsCount=max_iterations,
                                                     reprojectionError=threshold_px, confidence=confidence,
                                                     flags=flag)
        except cv2.error:
            return None
        if not ok or inl is None:
            return None
        found = _finite_pose(np.asarray(cv2.Rodrigues(rvec)[0], dtype=np.float64),
                             np.ravel(np.asarray(tvec, dtype=np.float64)))
        if found is None:
            return None
        mask = np.zeros(len(obj), dtype=bool)
        mask[np.ravel(inl)] = True
        return found[0], found[1], mask

    return run


def poselib_absolute(obj: _F64, img: _F64, camera: dict[str, Any], ransac_options: dict[str, Any]) -> RobustResult:
    """PoseLib's ``estimate_absolute_pose`` (LO-RANSAC, then its bundle adjustment) with a COLMAP camera dict
    (``model``, ``width``, ``height``, ``params``; the pixels in the same convention as its principal point), as
    ``(R, t, inliers)`` or None when it fails. Raises ImportError without PoseLib."""
    import poselib

    try:
        pose, info = poselib.estimate_absolute_pose(img, obj, camera, ransac_options, {})
    except Exception:
        return None
    found = _finite_pose(np.asarray(pose.R, dtype=np.float64), np.asarray(pose.t, dtype=np.float64))
    if found is None:
        return None
    return found[0], found[1], np.asarray(info["inliers"], dtype=bool)


def opencv_camera(camera: Camera) -> tuple[_F64, _F64] | None:
    """OpenCV's ``K`` and distortion coefficients (k1 k2 p1 p2 k3, and the rational, thin prism and tilt terms up
    to the last one used: 5, 8, 12 or 14 of them) of a resect camera, or None when OpenCV's ``solvePnP`` cannot
    take the model (fisheye, photogrammetric, skew). resect's pixel convention is OpenCV's, so the parameters are
    taken as they are."""
    p = camera.params
    if camera.model not in ("pinhole", "opencv") or p[4] != 0.0:
        return None
    K = np.array([[p[0], 0.0, p[2]], [0.0, p[1], p[3]], [0.0, 0.0, 1.0]])
    dist = np.zeros(14)
    dist[: len(p) - 5] = p[5:]
    used = max((i + 1 for i in np.flatnonzero(dist)), default=0)
    count = next(c for c in (5, 8, 12, 14) if c >= used)
    return K, dist[:count]


def colmap_camera(camera: Camera) -> tuple[str, list[float]] | None:
    """The smallest COLMAP model (and its parameters) that is the same projection as a resect camera, its principal
    point in resect's pixel convention (pass the pixels in resect's convention too); None when COLMAP has no such
    model (skew, photogrammetric)."""
    p = [float(v) for v in camera.params]
    if camera.model == "fisheye":
        return "OPENCV_FISHEYE", p
    if camera.model not in ("pinhole", "opencv") or p[4] != 0.0:
        return None
    fx, fy, cx, cy = p[:4]
    d = p[5:] + [0.0] * (13 - len(p))
    k1, k2, p1, p2 = d[:4]
    if any(d[4:]):
        return "FULL_OPENCV", [fx, fy, cx, cy, *d]
    if fx != fy or p1 or p2:
        return "OPENCV", [fx, fy, cx, cy, k1, k2, p1, p2]
    if k2:
        return "RADIAL", [fx, cx, cy, k1, k2]
    if k1:
        return "SIMPLE_RADIAL", [fx, cx, cy, k1]
    return "SIMPLE_PINHOLE", [fx, cx, cy]


def poselib_camera(camera: Camera) -> dict[str, Any] | None:
    """PoseLib's camera dict of a resect camera (:func:`colmap_camera`), or None when COLMAP has no such model."""
    found = colmap_camera(camera)
    if found is None:
        return None
    return {"model": found[0], "width": camera.width or 0, "height": camera.height or 0, "params": found[1]}


def _opencv_peers() -> dict[str, Peer]:
    try:
        import cv2
    except ImportError:
        return {}

    solve = opencv_pnp
    return {
        "opencv-iterative": solve(cv2.SOLVEPNP_ITERATIVE),
        "opencv-epnp": solve(cv2.SOLVEPNP_EPNP),
        "opencv-sqpnp": solve(cv2.SOLVEPNP_SQPNP),
        "opencv-sqpnp+lm": solve(cv2.SOLVEPNP_SQPNP, refine_lm=True),
        "opencv-ippe": solve(cv2.SOLVEPNP_IPPE),
    }


def opencv_sqpnp_lm(dist: Sequence[float]) -> Peer | None:
    """OpenCV's SQPnP followed by ``solvePnPRefineLM``, both given the distortion coefficients ``dist`` (OpenCV's
    order), as a :data:`Peer`; None when OpenCV is not installed."""
    try:
        import cv2
    except ImportError:
        return None
    run = opencv_pnp(cv2.SOLVEPNP_SQPNP, refine_lm=True)
    d = np.asarray(dist, dtype=np.float64)
    return lambda obj, img, K: run(obj, img, K, d)


def _poselib_peers(threshold_px: float) -> dict[str, Peer]:
    try:
        import poselib  # noqa: F401
    except ImportError:
        return {}

    def run(obj: _F64, img: _F64, K: _F64) -> PeerResult:
        camera = {"model": "PINHOLE", "width": 0, "height": 0, "params": [K[0, 0], K[1, 1], K[0, 2], K[1, 2]]}
        found = poselib_absolute(obj, img, camera, {"max_reproj_error": threshold_px, "min_iterations": 10})
        return None if found is None else (found[0], found[1])

    return {"poselib-ransac": run}


def available_peers(threshold_px: float = 12.0) -> dict[str, Peer]:
    """Every installed peer method by name; PoseLib's RANSAC uses ``threshold_px``."""
    return {**_opencv_peers(), **_poselib_peers(threshold_px)}


def versions() -> dict[str, str]:
    """Versions of the installed peers."""
    out: dict[str, str] = {}
    try:
        import cv2

        out["opencv"] = str(cv2.__version__)
    except ImportError:
        pass
    try:
        from importlib.metadata import version

        out["poselib"] = version("poselib")
    except Exception:
        pass
    return out


def rotations_to_z(directions: _F64) -> _F64:
    """The rotations (N, 3, 3) taking each unit row of ``directions`` to +z, all at once: the rotation about
    ``v x z`` by the angle between them, ``R = I + [k]x + [k]x^2 / (1 + v_z)`` with ``k = v x z``, whose rows are
    ``(1 - a^2/(1+c), -ab/(1+c), -a)``, ``(-ab/(1+c), 1 - b^2/(1+c), -b)``, ``(a, b, c)`` for ``v = (a, b, c)``,
    with ``1 + c = (a^2 + b^2) / (1 - c)`` for ``c < 0`` (no cancellation near -z); -z itself gets the half turn
    ``diag(1, -1, -1)``."""
    v = np.asarray(directions, dtype=np.float64)
    a, b, c = v[:, 0], v[:, 1], v[:, 2]
    one_plus_c = np.where(c >= 0.0, 1.0 + c, (a * a + b * b) / (1.0 - np.minimum(c, 0.0)))
    opposite = one_plus_c <= 1e-300
    h = 1.0 / np.where(opposite, 1.0, one_plus_c)
    R = np.empty((len(v), 3, 3))
    R[:, 0, 0] = 1.0 - a * a * h
    R[:, 0, 1] = R[:, 1, 0] = -a * b * h
    R[:, 0, 2] = -a
    R[:, 1, 1] = 1.0 - b * b * h
    R[:, 1, 2] = -b
    R[:, 2] = v
    R[opposite] = np.diag([1.0, -1.0, -1.0])
    return R


def poselib_ray_cameras(origins: _F64, directions: _F64) -> list[Any]:
    """One ``poselib.CameraPose`` per ray (device -> camera, ``[R | -R c]``, ``R`` taking the ray to +z): the
    extrinsics of PoseLib's generalized estimator, computed for all rays at once with numpy, then only the
    objects made in a loop."""
    import poselib

    R = rotations_to_z(directions)
    Rt = np.empty((len(R), 3, 4))
    Rt[:, :, :3] = R
    Rt[:, :, 3] = -np.einsum("nij,nj->ni", R, np.asarray(origins, dtype=np.float64))
    exts = [poselib.CameraPose() for _ in range(len(Rt))]
    for ext, m in zip(exts, Rt):
        ext.Rt = m
    return exts


def poselib_generalized(threshold_rad: float, min_iterations: int | None = None,
                        prebuilt: bool = False) -> GeneralizedPeer | None:
    """PoseLib's ``estimate_generalized_absolute_pose`` on rays (each ray a unit-focal camera looking along it), as
    ``(object_points, origins, directions) -> (R, t) or None``; None when PoseLib is not installed.
    ``min_iterations``: PoseLib's RANSAC option of that name (its default when None). The inputs (the per-ray
    extrinsics of :func:`poselib_ray_cameras`, zero image points) are built inside the call, as a user pays them;
    with ``prebuilt`` they are built once per distinct input and cached, so the call times PoseLib's solver alone
    (with its argument conversion)."""
    try:
        import poselib
    except ImportError:
        return None

    camera = poselib.Camera("PINHOLE", [1.0, 1.0, 0.0, 0.0], 0, 0)
    ransac_options: dict[str, float | int] = {"max_reproj_error": float(np.tan(threshold_rad))}
    if min_iterations is not None:
        ransac_options["min_iterations"] = int(min_iterations)
    cache: dict[tuple[int, int, int], tuple[Any, ...]] = {}

    def inputs(obj: _F64, origins: _F64, directions: _F64) -> tuple[Any, Any, list[Any], list[Any]]:
        n = len(obj)
        return (np.zeros((n, 1, 2)), np.asarray(obj, dtype=np.float64)[:, None, :],
                poselib_ray_cameras(origins, directions), [camera] * n)

    def run(obj: _F64, origins: _F64, directions: _F64) -> PeerResult:
        if prebuilt:
            key = (id(obj), id(origins), id(directions))
            if key not in cache:
                cache[key] = (obj, origins, directions, inputs(obj, origins, directions))
            p2, p3, exts, cams = cache[key][3]
        else:
            p2, p3, exts, cams = inputs(obj, origins, directions)
        try:
            pose, _ = poselib.estimate_generalized_absolute_pose(p2, p3, exts, cams, ransac_options, {})
        except Exception:
            return None
        R, t = np.asarray(pose.R, dtype=np.float64), np.asarray(pose.t, dtype=np.float64)
        return (R, t) if np.all(np.isfinite(R)) and np.all(np.isfinite(t)) else None

    return run
