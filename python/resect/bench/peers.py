"""The peer libraries' PnP methods behind one signature, for benchmarks on the same scenes as ours.

Each peer is a function ``(object_points, image_points, K) -> (R, t) or None`` (None when the peer refuses the input
or fails). Peers are available only when their package is installed (``pip install resect[compare]``).
"""

from __future__ import annotations

from typing import Callable, Optional

import numpy as np

#: Peers that apply to coplanar points only.
PLANAR_ONLY = frozenset({"opencv-ippe"})

PeerResult = Optional[tuple[np.ndarray, np.ndarray]]
Peer = Callable[[np.ndarray, np.ndarray, np.ndarray], PeerResult]


def _opencv_peers() -> dict[str, Peer]:
    try:
        import cv2
    except ImportError:
        return {}

    def solve(flag: int, refine_lm: bool = False) -> Peer:
        def run(obj, img, K):
            try:
                ok, rvec, tvec = cv2.solvePnP(obj, img, K, None, flags=flag)
                if not ok:
                    return None
                if refine_lm:
                    rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, None, rvec, tvec)
            except cv2.error:
                return None
            R, _ = cv2.Rodrigues(rvec)
            t = np.ravel(tvec)
            if not (np.all(np.isfinite(R)) and np.all(np.isfinite(t))):
                return None
            return R, t

        return run

    return {
        "opencv-iterative": solve(cv2.SOLVEPNP_ITERATIVE),
        "opencv-epnp": solve(cv2.SOLVEPNP_EPNP),
        "opencv-sqpnp": solve(cv2.SOLVEPNP_SQPNP),
        "opencv-sqpnp+lm": solve(cv2.SOLVEPNP_SQPNP, refine_lm=True),
        "opencv-ippe": solve(cv2.SOLVEPNP_IPPE),
    }


def _poselib_peers(threshold_px: float) -> dict[str, Peer]:
    try:
        import poselib
    except ImportError:
        return {}

    def run(obj, img, K):
        camera = {"model": "PINHOLE", "width": 0, "height": 0, "params": [K[0, 0], K[1, 1], K[0, 2], K[1, 2]]}
        try:
            pose, _ = poselib.estimate_absolute_pose(img, obj, camera,
                                                     {"max_reproj_error": threshold_px, "min_iterations": 10}, {})
        except Exception:
            return None
        R, t = np.asarray(pose.R), np.asarray(pose.t)
        if not (np.all(np.isfinite(R)) and np.all(np.isfinite(t))):
            return None
        return R, t

    return {"poselib-ransac": run}


def available_peers(threshold_px: float = 12.0) -> dict[str, Peer]:
    """Every installed peer method by name; PoseLib's RANSAC uses ``threshold_px``."""
    return {**_opencv_peers(), **_poselib_peers(threshold_px)}


def versions() -> dict[str, str]:
    """Versions of the installed peers."""
    out = {}
    try:
        import cv2

        out["opencv"] = cv2.__version__
    except ImportError:
        pass
    try:
        from importlib.metadata import version

        out["poselib"] = version("poselib")
    except Exception:
        pass
    return out


def _rotation_to_z(v: np.ndarray) -> np.ndarray:
    """A rotation taking the unit vector ``v`` to +z."""
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(v, z)
    s, c = np.linalg.norm(axis), float(v @ z)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = axis / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    a = np.arctan2(s, c)
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K


def poselib_generalized(threshold_rad: float, min_iterations: int | None = None):
    """PoseLib's ``estimate_generalized_absolute_pose`` on rays (each ray a unit-focal camera looking along it), as
    ``(object_points, origins, directions) -> (R, t) or None``; None when PoseLib is not installed.
    ``min_iterations``: PoseLib's RANSAC option of that name (its default when None)."""
    try:
        import poselib
    except ImportError:
        return None
    from ..pose import Pose

    camera = {"model": "PINHOLE", "width": 0, "height": 0, "params": [1.0, 1.0, 0.0, 0.0]}
    ransac_options = {"max_reproj_error": float(np.tan(threshold_rad))}
    if min_iterations is not None:
        ransac_options["min_iterations"] = int(min_iterations)

    def run(obj, origins, directions):
        exts, p2, p3 = [], [], []
        for c, v, X in zip(origins, directions, obj):
            R = _rotation_to_z(v)
            ext = poselib.CameraPose()
            ext.q = Pose(R, np.zeros(3)).quaternion
            ext.t = -R @ c
            exts.append(ext)
            p2.append(np.zeros((1, 2)))
            p3.append(X[None])
        try:
            pose, _ = poselib.estimate_generalized_absolute_pose(
                p2, p3, exts, [camera] * len(exts), ransac_options, {})
        except Exception:
            return None
        R, t = np.asarray(pose.R), np.asarray(pose.t)
        return (R, t) if np.all(np.isfinite(R)) and np.all(np.isfinite(t)) else None

    return run
