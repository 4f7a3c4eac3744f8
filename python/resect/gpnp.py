"""Pose of generalized (non-central) imaging devices from 3D points and their rays (Chen & Chang 2004)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal, cast

from numpy.typing import ArrayLike

from . import _resect
from ._validate import as_float, as_points, as_seed, input_error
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




def _solve(object_points: ArrayLike, rays: Rays, method: str, triples: int, max_starts: int, refine: bool,
           seed: int, sigma_rad: float | None, np3p_case: str, first_only: bool) -> list[Pose]:
    if not isinstance(rays, Rays):
        raise _resect.InputError(f"rays must be a resect.Rays, got {type(rays).__name__}")
    obj = as_points(object_points, "object_points", 3)  # the core checks one ray per point
    name = method if method in _METHOD_SET else str(method).lower().replace("_", "-")
    if name not in _METHOD_SET:
        raise input_error(f"unknown method {method!r}; choose one of {', '.join(GPNP_METHODS)}",
                          reason="unknown_name", what="generalized PnP method", name=str(method),
                          choices=list(GPNP_METHODS))
    if triples.__class__ is not int or max_starts.__class__ is not int:
        triples, max_starts = int(triples), int(max_starts)
    if triples < 1 or max_starts < 0:
        raise _resect.InputError(f"triples must be >= 1 and max_starts >= 0, got {triples}, {max_starts}")
    s = seed if seed.__class__ is int and 0 <= seed < 2**64 else as_seed(seed)
    sigma = None if sigma_rad is None else as_float(sigma_rad, "sigma_rad")  # finite and > 0: the core checks
    found = _resect.solve_gpnp(obj, rays.origins, rays.directions, name, triples, max_starts, bool(refine), s,
                               sigma, np3p_case, first_only)
    return found


_METHOD_SET = frozenset(GPNP_METHODS)


def solve_gpnp_all(object_points: ArrayLike, rays: Rays, method: GpnpMethod = "auto", *, triples: int = 100,
                   max_starts: int = 20, refine: bool = False, seed: int = 0, sigma_rad: float | None = None,
                   np3p_case: Np3pCase = "auto") -> list[Pose]:
    """Every pose the method finds, best first (see :func:`solve_gpnp`; ``np3p_case``: see :func:`np3p`)."""
    return _solve(object_points, rays, method, triples, max_starts, refine, seed, sigma_rad, str(np3p_case), False)


def solve_gpnp(object_points: ArrayLike, rays: Rays, method: GpnpMethod = "auto", *, triples: int = 100,
               max_starts: int = 20, refine: bool = False, seed: int = 0, sigma_rad: float | None = None) -> Pose:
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
    """
    return _solve(object_points, rays, method, triples, max_starts, refine, seed, sigma_rad, "auto", True)[0]


def np3p(object_points3: ArrayLike, rays3: Rays, case: Np3pCase = "auto") -> list[Pose]:
    """Every exact solution (up to 8) of the non-perspective three-point problem (Chen & Chang, Section 3).

    ``case``: one of :data:`NP3P_CASES`. ``auto`` solves the detected case (``pose.stats["geometry"]`` names it):
    ``perspective`` (rays through one point: P3P), ``partially-parallel`` (two rays parallel), ``parallel-planes``
    (the rays in parallel planes) and ``linear-pushbroom`` (also the origins on one line crossing those planes)
    in closed form (at most 4 solutions), otherwise ``general`` (the eighth-order polynomial). Forcing a case on rays
    without its geometry raises :class:`InputError`; ``general`` works on every non-singular geometry.
    """
    return _solve(object_points3, rays3, "np3p", 100, 20, False, 0, None, str(case), False)  # the core reads case


def refine_gpnp(pose: Pose, object_points: ArrayLike, rays: Rays) -> Pose:
    """Levenberg-Marquardt on the angular error of the rays, started from ``pose``."""
    obj = as_points(object_points, "object_points", 3)
    return _resect.refine_gpnp_angular(pose.R, pose.t, obj, rays.origins, rays.directions)
