"""Pose of generalized (non-central) imaging devices from 3D points and their rays (Chen & Chang 2004)."""

from __future__ import annotations

import numpy as np

from . import _resect
from ._validate import as_array, as_seed
from .pose import Pose
from .rays import Rays

#: The method names :func:`solve_gpnp` accepts ("auto" first).
GPNP_METHODS: tuple[str, ...] = tuple(_resect.GPNP_METHODS)
#: The cases of Chen & Chang's Sections 3.1-3.2 :func:`np3p` can be forced to ("auto" first: detected).
NP3P_CASES: tuple[str, ...] = tuple(_resect.NP3P_CASES)


def _pose(d: dict) -> Pose:
    stats = dict(d.get("stats") or {})
    stats["point_to_ray_rms"] = d["point_to_ray_rms"]
    stats["angular_rms_rad"] = d["angular_rms_rad"]
    return Pose(d["R"], d["t"], rms=d["angular_rms_rad"], iterations=d["iterations"], converged=d["converged"],
                method=d["method"], stats=stats, covariance=d.get("covariance"))


def solve_gpnp_all(object_points, rays: Rays, method: str = "auto", *, triples: int = 100, max_starts: int = 20,
                   refine: bool = False, seed: int = 0, sigma_rad: float | None = None,
                   np3p_case: str = "auto") -> list[Pose]:
    """Every pose the method finds, best first (see :func:`solve_gpnp`; ``np3p_case``: see :func:`np3p`)."""
    if not isinstance(rays, Rays):
        raise _resect.InputError(f"rays must be a resect.Rays, got {type(rays).__name__}")
    obj = as_array(object_points, "object_points", columns=3)
    if len(obj) != len(rays):
        raise _resect.InputError(f"object_points has {len(obj)} rows but there are {len(rays)} rays; "
                                 "give one ray per object point")
    name = str(method).lower().replace("_", "-")
    if name not in GPNP_METHODS:
        raise _resect.InputError(f"unknown method {method!r}; choose one of {', '.join(GPNP_METHODS)}")
    if int(triples) < 1 or int(max_starts) < 0:
        raise _resect.InputError(f"triples must be >= 1 and max_starts >= 0, got {triples}, {max_starts}")
    s = as_seed(seed)
    sigma = None if sigma_rad is None else float(sigma_rad)
    if sigma is not None and not (np.isfinite(sigma) and sigma > 0):
        raise _resect.InputError(f"sigma_rad must be finite and > 0, got {sigma_rad}")
    found = _resect.solve_gpnp(obj, rays.origins, rays.directions, name, int(triples), int(max_starts),
                               bool(refine), s, sigma, np3p_case=str(np3p_case))
    return [_pose(d) for d in found]


def solve_gpnp(object_points, rays: Rays, method: str = "auto", *, triples: int = 100, max_starts: int = 20,
               refine: bool = False, seed: int = 0, sigma_rad: float | None = None) -> Pose:
    """The pose world -> device from world points (N, 3) and the rays (device frame) that observe them.

    ``method``: one of :data:`GPNP_METHODS`: ``auto`` (Algorithm 1 with exact NP3P triples, multi-start ICP, then
    the angular-error refinement), ``np3p`` (exactly 3 points), ``chen-chang-init`` (Algorithm 1, ``triples`` = K),
    ``icp``, ``chen-chang`` (Algorithm 1 + multi-start Algorithm 2, ``max_starts`` restarts, 0 = all),
    ``gauss-newton``, ``levenberg-marquardt`` (the paper's baselines on the point-to-ray objective).
    ``refine``: finish a non-auto method with the angular-error refinement. ``pose.rms`` is the RMS angular error
    (rad); ``pose.stats`` has both objectives. ``pose.covariance`` (rotation increment, device origin in the world;
    see :class:`Pose`) is first order on the angular residuals, with ``sigma_rad`` when given, else the
    a-posteriori variance factor.
    """
    return solve_gpnp_all(object_points, rays, method, triples=triples, max_starts=max_starts, refine=refine,
                          seed=seed, sigma_rad=sigma_rad)[0]


def np3p(object_points3, rays3: Rays, case: str = "auto") -> list[Pose]:
    """Every exact solution (up to 8) of the non-perspective three-point problem (Chen & Chang, Section 3).

    ``case``: one of :data:`NP3P_CASES`. ``auto`` solves the detected case (``pose.stats["geometry"]`` names it):
    ``perspective`` (rays through one point: P3P), ``partially-parallel`` (two rays parallel), ``parallel-planes``
    (the rays in parallel planes) and ``linear-pushbroom`` (also the origins on one line crossing those planes)
    in closed form (at most 4 solutions), otherwise ``general`` (the eighth-order polynomial). Forcing a case on rays
    without its geometry raises :class:`InputError`; ``general`` works on every non-singular geometry.
    """
    name = str(case).lower().replace("_", "-")
    if name not in NP3P_CASES:
        raise _resect.InputError(f"unknown NP3P case {case!r}; choose one of {', '.join(NP3P_CASES)}")
    return solve_gpnp_all(object_points3, rays3, "np3p", np3p_case=name)


def refine_gpnp(pose: Pose, object_points, rays: Rays) -> Pose:
    """Levenberg-Marquardt on the angular error of the rays, started from ``pose``."""
    obj = as_array(object_points, "object_points", columns=3)
    d = _resect.refine_gpnp_angular(pose.R, pose.t, obj, rays.origins, rays.directions)
    return Pose(d["R"], d["t"], iterations=d["iterations"], converged=d["converged"], method="angular-lm")
