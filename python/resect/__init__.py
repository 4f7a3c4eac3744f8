"""resect: camera pose estimation (space resection, PnP) for central cameras and generalized imaging devices.

Conventions: pose world -> camera, ``X_c = R X_w + t``; the camera looks along +z with x right and y down; pixel
origin at the centre of the top-left pixel. See ``docs/conventions.md``.
"""

from ._resect import DegenerateError, InputError, NoSolutionError, ResectError, __version__
from ._validate import InputTypeError
from .prior import PosePrior
from . import colmap, crane, io, metrics, sim
from .batch import BatchResult, pack_problems, solve_pnp_batch
from .camera import Camera
from .intersect import IntersectedPoint, intersect
from .gpnp import (GPNP_METHODS, GPNP_SCALES, NP3P_CASES, GpnpMethod, GpnpScale, Np3pCase, np3p, refine_gpnp,
                   solve_gpnp, solve_gpnp_all)
from .minimal import p3p
from .pose import Pose
from .rays import Rays, Rig
from .robust import ransac_gpnp, ransac_pnp
from .sequence import TRACK_MODES, PoseTracker, track_gpnp, track_pnp
from .stereo import CatadioptricDevice, RayMap, distance_to_curve, matching_curve, triangulate
from .solve import (LOSSES, PNP_METHODS, UNKNOWN_INTRINSICS, LossName, PnpMethod, UnknownIntrinsics, WangZhaoOptions,
                    refine_pose, solve_pnp, solve_pnp_all)


__all__ = [
    "Camera", "Pose", "PosePrior", "WangZhaoOptions", "Rays", "Rig", "solve_pnp", "solve_pnp_all", "refine_pose",
    "PNP_METHODS", "PnpMethod", "LOSSES", "LossName", "UNKNOWN_INTRINSICS", "UnknownIntrinsics", "GpnpMethod", "Np3pCase", "solve_gpnp", "solve_gpnp_all", "np3p", "refine_gpnp", "GPNP_METHODS", "NP3P_CASES", "GPNP_SCALES", "GpnpScale", "RayMap",
    "CatadioptricDevice",
    "triangulate", "matching_curve", "distance_to_curve", "ransac_pnp", "ransac_gpnp", "p3p",
    "solve_pnp_batch", "pack_problems", "BatchResult", "track_pnp", "track_gpnp", "PoseTracker", "TRACK_MODES",
    "intersect", "IntersectedPoint", "ResectError", "InputError", "InputTypeError", "DegenerateError", "NoSolutionError", "colmap", "crane", "io", "metrics", "sim", "__version__",
]
