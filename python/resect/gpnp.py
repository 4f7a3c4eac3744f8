"""Pose of generalized (non-central) imaging devices from 3D points and their rays (Chen & Chang 2004)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal, cast

from numpy.typing import ArrayLike

from . import _resect
from ._validate import (MAX_STARTS, MAX_TRIPLE_WORK, MAX_TRIPLES, as_count, as_flag, as_float, as_points, as_seed,
                        input_error, instance_of, type_error)
from .pose import Pose
from .rays import Rays

if TYPE_CHECKING:
    from typing import TypeAlias

#: A method name of :func:`solve_gpnp` (the names of :data:`GPNP_METHODS`).
GpnpMethod: TypeAlias = Literal["auto", "np3p", "chen-chang-init", "icp", "chen-chang", "gauss-newton", "levenberg-marquardt"]
#: A case of :func:`np3p` (the names of :data:`NP3P_CASES`).
Np3pCase: TypeAlias = Literal["auto", "general", "partially-parallel", "perspective", "parallel-planes", "linear-pushbroom"]

#: The method names :func:`solve_gpnp` accepts ("auto" first).
GPNP_METHODS: tuple[GpnpMethod, ...] = cast("tuple[GpnpMethod, ...]", tuple(_resect.GPNP_METHODS))
#: The cases of Chen & Chang's Sections 3.1-3.2 :func:`np3p` can be forced to ("auto" first: detected).
NP3P_CASES: tuple[Np3pCase, ...] = cast("tuple[Np3pCase, ...]", tuple(_resect.NP3P_CASES))
#: The ``scale`` of :func:`solve_gpnp`: the world points in the device's units, or in units of their own.
GpnpScale: TypeAlias = Literal["known", "unknown"]
#: The values ``scale`` takes.
GPNP_SCALES: tuple[GpnpScale, ...] = ("known", "unknown")




def _solve(object_points: ArrayLike, rays: Rays, method: str, triples: int, max_starts: int, refine: bool,
           seed: int, sigma_rad: float | None, np3p_case: str, first_only: bool,
           case_argument: str = "np3p_case") -> list[Pose]:
    if triples.__class__ is not int or not 1 <= triples <= MAX_TRIPLES:
        triples = as_count(triples, "triples", 1, MAX_TRIPLES)
    if max_starts.__class__ is not int or not 0 <= max_starts <= MAX_STARTS:
        max_starts = as_count(max_starts, "max_starts", 0, MAX_STARTS)
    instance_of(rays, Rays, "rays", "resect.Rays")
    obj = as_points(object_points, "object_points", 3)  # the core checks one ray per point
    if triples * len(obj) > MAX_TRIPLE_WORK:
        raise input_error(f"triples x points must be at most {MAX_TRIPLE_WORK:.0e} (the point-to-ray errors of "
                          f"Algorithm 1), got {triples} x {len(obj)}", reason="out_of_range", argument="triples",
                          parameter="triples", value=triples,
                          requirement=f"triples x points <= {MAX_TRIPLE_WORK}")
    name: str
    if method.__class__ is str and method in _METHOD_SET:
        name = method
    elif not isinstance(method, str):
        raise type_error(f"method must be a name ({', '.join(GPNP_METHODS)}), got {method!r}", argument="method")
    else:
        name = method.lower().replace("_", "-")
    if name not in _METHOD_SET:
        raise input_error(f"unknown method {method!r}; choose one of {', '.join(GPNP_METHODS)}",
                          reason="unknown_name", argument="method", what="generalized PnP method",
                          name=str(method), choices=list(GPNP_METHODS))
    refine = refine if refine.__class__ is bool else as_flag(refine, "refine")
    s = seed if seed.__class__ is int and 0 <= seed < 2**64 else as_seed(seed)
    sigma = None if sigma_rad is None else as_float(sigma_rad, "sigma_rad")  # finite and > 0: the core checks
    try:
        found = _resect.solve_gpnp(obj, rays.origins, rays.directions, name, triples, max_starts, refine, s,
                                   sigma, np3p_case, first_only)
    except _resect.InputError as exc:
        if exc.reason == "unknown_name" and exc.argument is None:  # the core checks the NP3P case's name
            exc.argument = case_argument
        raise
    return found


_METHOD_SET = frozenset(GPNP_METHODS)


def _scaled(object_points: ArrayLike, rays: Rays, method: str, sigma_rad: float | None,
            first_only: bool) -> list[Pose]:
    """The poses with the world's scale unknown, each with ``scale`` and ``scale_std`` set."""
    if method != "auto":
        raise input_error(f"scale='unknown' is solved by method 'auto' only, got method {method!r}",
                          reason="invalid_input", argument="method")
    instance_of(rays, Rays, "rays", "resect.Rays")
    obj = as_points(object_points, "object_points", 3)
    sigma = None if sigma_rad is None else as_float(sigma_rad, "sigma_rad")
    poses = []
    for pose, scale, scale_std in _resect.solve_gpnp_scaled(obj, rays.origins, rays.directions, sigma, first_only):
        pose.scale, pose.scale_std = scale, scale_std
        poses.append(pose)
    return poses


def _scale_is_unknown(scale: str) -> bool:
    if scale.__class__ is str and scale in GPNP_SCALES:
        return scale == "unknown"
    if not isinstance(scale, str):
        raise type_error(f"scale must be 'known' or 'unknown', got {scale!r}", argument="scale")
    raise input_error(f"unknown scale {scale!r}; choose 'known' (world points in the device's units) or 'unknown'",
                      reason="unknown_name", argument="scale", what="scale", name=scale, choices=list(GPNP_SCALES))


def solve_gpnp_all(object_points: ArrayLike, rays: Rays, method: GpnpMethod = "auto", *, triples: int = 100,
                   max_starts: int = 20, refine: bool = False, seed: int = 0, sigma_rad: float | None = None,
                   np3p_case: Np3pCase = "auto", scale: GpnpScale = "known") -> list[Pose]:
    """Every pose the method finds, best first (see :func:`solve_gpnp`; ``np3p_case``: see :func:`np3p`)."""
    if not isinstance(np3p_case, str):
        raise type_error(f"np3p_case must be a name ({', '.join(NP3P_CASES)}), got {np3p_case!r}",
                         argument="np3p_case")
    if _scale_is_unknown(scale):
        return _scaled(object_points, rays, method, sigma_rad, False)
    return _solve(object_points, rays, method, triples, max_starts, refine, seed, sigma_rad, np3p_case, False)


def solve_gpnp(object_points: ArrayLike, rays: Rays, method: GpnpMethod = "auto", *, triples: int = 100,
               max_starts: int = 20, refine: bool = False, seed: int = 0, sigma_rad: float | None = None,
               scale: GpnpScale = "known") -> Pose:
    """The pose world -> device from world points (N, 3) and the rays (device frame) that observe them.

    ``method``: one of :data:`GPNP_METHODS`: ``auto`` (a fast path of a few exact NP3P starts refined on the
    angular error, kept when the test of its answer passes, else Algorithm 1 with exact NP3P triples, multi-start
    ICP, then the angular-error refinement; ``pose.stats["path"]`` says which), ``np3p`` (exactly 3 points),
    ``chen-chang-init`` (Algorithm 1, ``triples`` = K), ``icp``, ``chen-chang`` (Algorithm 1 + multi-start
    Algorithm 2, ``max_starts`` restarts, 0 = all), ``gauss-newton``, ``levenberg-marquardt`` (the paper's
    baselines on the point-to-ray objective). ``refine``: finish a non-auto method with the angular-error
    refinement. ``seed`` (default 0, as every seed of resect) draws the random triples. ``sigma_rad``: the noise of the ray directions (radians per component); ``auto``'s fast path tests
    its answer against it (0.01 when not given: noisier data takes the full search). ``pose.rms`` is the RMS
    angular error (rad); ``pose.stats`` has both objectives. ``pose.covariance`` (rotation increment, device origin
    in the world; see :class:`Pose`) is first order on the angular residuals, with ``sigma_rad`` when given, else
    the a-posteriori variance factor.

    ``scale="unknown"``: the world points are in units of their own (a SLAM or SfM map without metric scale); the
    device sees ``pose.scale * R X + t``. Four points at least, and rays from two origins at least (a central
    camera cannot see the scale: ``DegenerateError`` with configuration ``central_rays``). Starts from the
    four-point solver gP4Ps on four-point subsets, refined on the angular error with the scale. ``pose.scale_std``
    is the scale's standard deviation; ``pose.ambiguous`` is also set when the scale is not pinned to 25 % (two
    standard deviations: a rig whose baseline is small against its distance to the points barely sees the scale),
    or when another minimum or a loose attitude explains the data. ``pose.covariance`` is the pose's with the scale
    eliminated. ``method`` must be ``auto``; ``triples``, ``max_starts``, ``refine`` and ``seed`` do not apply.
    """
    if _scale_is_unknown(scale):
        return _scaled(object_points, rays, method, sigma_rad, True)[0]
    return _solve(object_points, rays, method, triples, max_starts, refine, seed, sigma_rad, "auto", True)[0]


def np3p(object_points3: ArrayLike, rays3: Rays, case: Np3pCase = "auto") -> list[Pose]:
    """Every exact solution (up to 8) of the non-perspective three-point problem (Chen & Chang, Section 3).

    ``case``: one of :data:`NP3P_CASES`. ``auto`` solves the detected case (``pose.stats["geometry"]`` names it):
    ``perspective`` (rays through one point: P3P), ``partially-parallel`` (two rays parallel), ``parallel-planes``
    (the rays in parallel planes) and ``linear-pushbroom`` (also the origins on one line crossing those planes)
    in closed form (at most 4 solutions), otherwise ``general`` (the eighth-order polynomial). Forcing a case on rays
    without its geometry raises :class:`InputError`; ``general`` works on every non-singular geometry.
    """
    if not isinstance(case, str):
        raise type_error(f"case must be a name ({', '.join(NP3P_CASES)}), got {case!r}", argument="case")
    return _solve(object_points3, rays3, "np3p", 100, 20, False, 0, None, case, False, "case")  # the core reads case


def refine_gpnp(pose: Pose, object_points: ArrayLike, rays: Rays) -> Pose:
    """Levenberg-Marquardt on the angular error of the rays, started from ``pose``."""
    instance_of(pose, Pose, "pose", "resect.Pose")
    instance_of(rays, Rays, "rays", "resect.Rays")
    obj = as_points(object_points, "object_points", 3)
    return _resect.refine_gpnp_angular(pose.R, pose.t, obj, rays.origins, rays.directions)
