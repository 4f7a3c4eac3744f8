"""The peer libraries' PnP methods behind one signature, for benchmarks on the same scenes as ours.

Each peer is a function ``(object_points, image_points, K) -> (R, t) or None`` (None when the peer refuses the input
or fails). Peers are available only when their package is installed (``pip install resect[compare]``).
"""

from __future__ import annotations

from typing import Any, Callable, Optional, Sequence

import numpy as np
from numpy.typing import NDArray

#: Peers that apply to coplanar points only.
PLANAR_ONLY = frozenset({"opencv-ippe"})

_F64 = NDArray[np.float64]
PeerResult = Optional[tuple[_F64, _F64]]
Peer = Callable[[_F64, _F64, _F64], PeerResult]
#: A generalized peer: ``(object_points, origins, directions) -> (R, t) or None``.
GeneralizedPeer = Callable[[_F64, _F64, _F64], PeerResult]


def _opencv_solver(flag: int, refine_lm: bool = False, dist: Sequence[float] | None = None) -> Peer:
    """``cv2.solvePnP`` with ``flag`` (OpenCV must be installed), then ``solvePnPRefineLM`` when ``refine_lm``, both
    given the distortion coefficients ``dist`` (OpenCV's order; none by default)."""
    import cv2

    d = None if dist is None else np.asarray(dist, dtype=np.float64)

    def run(obj: _F64, img: _F64, K: _F64) -> PeerResult:
        try:
            ok, rvec, tvec = cv2.solvePnP(obj, img, K, d, flags=flag)
            if not ok:
                return None
            if refine_lm:
                rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, d, rvec, tvec)
        except cv2.error:
            return None
        R = np.asarray(cv2.Rodrigues(rvec)[0], dtype=np.float64)
        t = np.ravel(np.asarray(tvec, dtype=np.float64))
        if not (np.all(np.isfinite(R)) and np.all(np.isfinite(t))):
            return None
        return R, t

    return run


def _opencv_peers() -> dict[str, Peer]:
    try:
        import cv2
    except ImportError:
        return {}
    return {
        "opencv-iterative": _opencv_solver(cv2.SOLVEPNP_ITERATIVE),
        "opencv-epnp": _opencv_solver(cv2.SOLVEPNP_EPNP),
        "opencv-sqpnp": _opencv_solver(cv2.SOLVEPNP_SQPNP),
        "opencv-sqpnp+lm": _opencv_solver(cv2.SOLVEPNP_SQPNP, refine_lm=True),
        "opencv-ippe": _opencv_solver(cv2.SOLVEPNP_IPPE),
    }


def opencv_sqpnp_lm(dist: Sequence[float]) -> Peer | None:
    """OpenCV's SQPnP followed by ``solvePnPRefineLM``, both given the distortion coefficients ``dist`` (OpenCV's
    order); None when OpenCV is not installed."""
    try:
        import cv2
    except ImportError:
        return None
    return _opencv_solver(cv2.SOLVEPNP_SQPNP, refine_lm=True, dist=dist)


def _poselib_peers(threshold_px: float) -> dict[str, Peer]:
    try:
        import poselib
    except ImportError:
        return {}

    def run(obj: _F64, img: _F64, K: _F64) -> PeerResult:
        camera = {"model": "PINHOLE", "width": 0, "height": 0, "params": [K[0, 0], K[1, 1], K[0, 2], K[1, 2]]}
        try:
            pose, _ = poselib.estimate_absolute_pose(img, obj, camera,
                                                     {"max_reproj_error": threshold_px, "min_iterations": 10}, {})
        except Exception:
            return None
        R, t = np.asarray(pose.R, dtype=np.float64), np.asarray(pose.t, dtype=np.float64)
        if not (np.all(np.isfinite(R)) and np.all(np.isfinite(t))):
            return None
        return R, t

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
