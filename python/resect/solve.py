"""Pose from 3D-2D correspondences of a central camera (PnP)."""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Literal, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _resect
from ._validate import (MAX_ITERATIONS, as_count, as_finite_float, as_flag, as_open_unit, as_points, as_positive_float,
                        input_error, instance_of, type_error)
from . import lines as _lines
from .camera import Camera
from .pose import Pose
from .prior import with_gravity

if TYPE_CHECKING:
    from typing import TypeAlias

#: A method name of :func:`solve_pnp` (the names of :data:`PNP_METHODS`; any case, ``_`` for ``-`` is accepted).
PnpMethod: TypeAlias = Literal["auto", "dlt", "epnp", "oi", "rpp", "posit", "ansar", "sqpnp", "wang-zhao", "p3p", "ippe"]

#: The method names :func:`solve_pnp` accepts ("auto" first).
PNP_METHODS: tuple[PnpMethod, ...] = cast("tuple[PnpMethod, ...]", tuple(_resect.PNP_METHODS))

#: A loss of the refinement (:func:`solve_pnp`'s ``loss``).
LossName: TypeAlias = Literal["squared", "huber", "cauchy", "truncated"]

#: The losses the refinement accepts.
LOSSES: tuple[LossName, ...] = ("squared", "huber", "cauchy", "truncated")

#: The default scale of each robust loss in units of the noise sigma: Huber's and Cauchy's 95 % efficiency
#: constants under Gaussian noise, and the truncated quadratic at about the 99 % bound of a 2-d residual.
LOSS_SCALE_SIGMAS: dict[str, float] = {"squared": 1.0, "huber": 1.345, "cauchy": 2.3849, "truncated": 3.0}


def _loss(loss: str, loss_scale: float | None, sigma_px: float | None) -> tuple[str, float]:
    """The loss's name and its scale in pixels, checked (an error names ``loss`` or ``loss_scale``)."""
    if not isinstance(loss, str) or loss.lower() not in LOSSES:
        raise input_error(f"unknown loss {loss!r}; choose one of {', '.join(LOSSES)}", reason="unknown_name",
                          argument="loss", what="loss", name=str(loss), choices=list(LOSSES))
    name = loss.lower()
    if loss_scale is None:
        return name, LOSS_SCALE_SIGMAS[name] * (1.0 if sigma_px is None else sigma_px)
    return name, as_positive_float(loss_scale, "loss_scale")


#: What :func:`solve_pnp` can estimate beside the pose (``unknown=``).
UnknownIntrinsics: TypeAlias = Literal["focal", "focal+radial"]

#: The intrinsics :func:`solve_pnp` can estimate with the pose.
UNKNOWN_INTRINSICS: tuple[UnknownIntrinsics, ...] = ("focal", "focal+radial")


def _solve_intrinsics(object_points: ArrayLike, image_points: ArrayLike, camera: Camera, unknown: str,
                      max_iterations: int, sigma_px: float | None, ambiguity_significance: float) -> list[Pose]:
    """The poses with the intrinsics: each pose's ``camera`` and ``intrinsics_std`` set."""
    if not isinstance(unknown, str) or unknown not in UNKNOWN_INTRINSICS:
        raise input_error(f"unknown must be one of {', '.join(UNKNOWN_INTRINSICS)}, got {unknown!r}",
                          reason="unknown_name", argument="unknown", what="unknown intrinsics", name=str(unknown),
                          choices=list(UNKNOWN_INTRINSICS))
    n = as_count(max_iterations, "max_iterations", 1, MAX_ITERATIONS)
    sigma = None if sigma_px is None else as_positive_float(sigma_px, "sigma_px")
    alpha = as_open_unit(ambiguity_significance, "ambiguity_significance")
    obj, img = _inputs(object_points, image_points, camera)
    found = _resect.solve_pnp_intrinsics(obj, img, camera._core, unknown, n, sigma, alpha)
    poses = []
    for pose, core, focal_std, division_std in found:
        estimated = Camera(core)
        pose.camera = estimated
        std: dict[str, float] = {}
        if focal_std is not None:
            params = dict(zip(estimated.param_names, estimated.params))
            std = {"fx": focal_std, "fy": float(focal_std * params["fy"] / params["fx"])}
            if division_std is not None:
                std["k"] = division_std
        pose.intrinsics_std = std or None
        poses.append(pose)
    return poses


def _weights(weights: ArrayLike | None) -> NDArray[np.float64] | None:
    """Per-point weights as a contiguous float64 vector (the core checks their count and values)."""
    if weights is None:
        return None
    try:
        w = np.ascontiguousarray(weights, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise type_error(f"weights must be numbers, one per point: {e}", argument="weights") from None
    if w.ndim != 1:
        w = w.reshape(-1) if w.size and w.ndim == 2 and 1 in w.shape else w
    if w.ndim != 1:
        raise input_error(f"weights must be a vector (N,), got shape {w.shape}", argument="weights")
    return w


@dataclass(frozen=True)
class WangZhaoOptions:
    """Knobs of the ``wang-zhao`` method (Wang & Zhao 2019, Section IV), with their defaults.

    - ``paper_threshold``: ``None`` (default) for the scale-free local-minimum test (the chi-square test on the
      angular residuals with ``sigma_rad`` and ``significance``), or a value of the paper's objective E (its test
      as written; E depends on the scene's scale and noise, computed on the centred points scaled to a mean
      distance of sqrt(3)).
    - ``tolerance``: a run stops when the relative decrease of E falls below it; ``max_iterations`` caps a run.
    - ``try_all_candidates``: re-run from every column of the combination matrix G (default) rather than stopping
      at the first acceptable one.
    - ``flip_behind``: re-run once from the attitude turned by 180 deg about the points' plane normal when a run
      ends with points behind the camera (beyond the paper).
    - ``try_gamma_flip``: when the test fires, also re-run from the first attitude and the G columns with
      gamma + 180 deg (beyond the paper).
    - ``rerun_coplanar``: for coplanar points make the re-runs even when the first pose passes the test and keep
      the smallest E (beyond the paper).
    - ``gauss_newton``: follow each attitude step after the first three with a Gauss-Newton step on the same E,
      kept when it lowers E (beyond the paper; far fewer iterations).
    - ``require_stationary``: the test also requires E to be stationary at the pose (beyond the paper).
    """

    paper_threshold: float | None = None
    sigma_rad: float = 1e-3
    significance: float = 0.01
    tolerance: float = 1e-12
    max_iterations: int = 5000
    try_all_candidates: bool = True
    flip_behind: bool = True
    try_gamma_flip: bool = True
    rerun_coplanar: bool = True
    gauss_newton: bool = True
    require_stationary: bool = True

    @classmethod
    def paper(cls) -> WangZhaoOptions:
        """The method exactly as the paper writes it (its threshold on E, first acceptable G column, no flips, the
        plain alternation)."""
        return cls(paper_threshold=1e-2, try_all_candidates=False, flip_behind=False, try_gamma_flip=False,
                   rerun_coplanar=False, gauss_newton=False, require_stationary=False)

    def _checked(self) -> WangZhaoOptions:
        """The options checked, as the types the core reads (by name); an error names the field."""
        paper = None if self.paper_threshold is None else as_finite_float(self.paper_threshold, "paper_threshold")
        flags = {name: as_flag(getattr(self, name), name) for name in (
            "try_all_candidates", "flip_behind", "try_gamma_flip", "rerun_coplanar", "gauss_newton",
            "require_stationary")}
        return replace(self, paper_threshold=paper, sigma_rad=as_positive_float(self.sigma_rad, "sigma_rad"),
                       significance=as_open_unit(self.significance, "significance"),
                       tolerance=as_positive_float(self.tolerance, "tolerance"),
                       max_iterations=as_count(self.max_iterations, "max_iterations", 1, MAX_ITERATIONS), **flags)


def _inputs(object_points: ArrayLike, image_points: ArrayLike,
            camera: Camera) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    instance_of(camera, Camera, "camera", "resect.Camera")
    # the compiled module checks that the counts match
    return as_points(object_points, "object_points", 3), as_points(image_points, "image_points", 2)


def _plain_rows(a: ArrayLike) -> ArrayLike:
    """OpenCV's layouts, (N, 1, C) arrays and float32 values, as the (N, C) float64 rows the core reads directly (a
    view where one will do); anything else unchanged, for the checks and conversions of :func:`_inputs`."""
    if a.__class__ is np.ndarray:
        arr = cast("np.ndarray", a)
        if arr.ndim == 3 and arr.shape[1] == 1:
            arr = arr.reshape(arr.shape[0], arr.shape[2])
        if arr.dtype != np.float64 and arr.dtype.kind == "f":
            arr = arr.astype(np.float64)
        return arr
    return a


def _method(method: str) -> str:
    if not isinstance(method, str):
        raise type_error(f"method must be a name ({', '.join(PNP_METHODS)}), got {method!r}", argument="method")
    name = method.lower().replace("_", "-")
    if name not in PNP_METHODS:
        raise input_error(f"unknown method {method!r}; choose one of {', '.join(PNP_METHODS)}",
                          reason="unknown_name", argument="method", what="PnP method", name=str(method), choices=list(PNP_METHODS))
    return name


def _solve(object_points: ArrayLike, image_points: ArrayLike, camera: Camera, method: str, refine: bool,
           max_iterations: int, sigma_px: float | None, ambiguity_significance: float,
           wang_zhao: WangZhaoOptions | None, first_only: bool,
           prior: _resect.PosePrior | None = None, fast_path: bool = True, loss: str = "squared",
           loss_scale: float | None = None, weights: ArrayLike | None = None,
           unknown: str | None = None) -> list[Pose]:
    """The core's solutions, the arguments checked."""
    instance_of(camera, Camera, "camera", "resect.Camera")
    if unknown is not None:
        for value, name, default in ((method, "method", "auto"), (prior, "prior", None), (weights, "weights", None),
                                     (loss, "loss", "squared"), (refine, "refine", True)):
            if (value is not None) if default is None else (not isinstance(value, type(default)) or value != default):
                raise input_error(f"{name} cannot be combined with unknown={unknown!r} (the intrinsics are "
                                  f"estimated by their own search and least squares)", argument=name)
        found = _solve_intrinsics(object_points, image_points, camera, unknown, max_iterations, sigma_px,
                                  ambiguity_significance)
        return found[:1] if first_only else found
    if max_iterations.__class__ is not int or not 1 <= max_iterations <= MAX_ITERATIONS:
        max_iterations = as_count(max_iterations, "max_iterations", 1, MAX_ITERATIONS)
    sigma = None if sigma_px is None else as_positive_float(sigma_px, "sigma_px")
    alpha = ambiguity_significance
    if alpha.__class__ is not float or not 0 < alpha < 1:
        alpha = as_open_unit(ambiguity_significance, "ambiguity_significance")
    if wang_zhao is not None:
        wz = instance_of(wang_zhao, WangZhaoOptions, "wang_zhao", "resect.WangZhaoOptions")._checked()
    else:
        wz = None
    if prior is not None:
        instance_of(prior, _resect.PosePrior, "prior", "resect.PosePrior")
    name = method if method.__class__ is str and method in _METHOD_SET else _method(method)
    refine = refine if refine.__class__ is bool else as_flag(refine, "refine")
    fast_path = fast_path if fast_path.__class__ is bool else as_flag(fast_path, "fast_path")
    core = camera._core
    if loss == "squared" and weights is None:
        extra: tuple[str, float, NDArray[np.float64] | None] = ("squared", 1.0, None)
    else:
        extra = (*_loss(loss, loss_scale, sigma), _weights(weights))
    try:  # float64 rows go straight to the core, which checks their shapes and values
        found = _resect.solve_pnp(_plain_rows(object_points), _plain_rows(image_points), core, name, refine, max_iterations, sigma, alpha, wz,
                                  prior, first_only, fast_path, *extra)
    except (TypeError, _resect.InputError):
        # anything else is converted (or refused with the argument's name) first; the core's own error on
        # arrays that needed no conversion comes back from the second call
        obj, img = _inputs(object_points, image_points, camera)
        found = _resect.solve_pnp(obj, img, core, name, refine, max_iterations, sigma, alpha, wz, prior,
                                  first_only, fast_path, *extra)
    if name == "auto" and found and _log.isEnabledFor(logging.DEBUG):
        stats = found[0].stats or {}
        _log.debug("auto took the %s path (%s starts refined; %s)", stats.get("path"), stats.get("starts"),
                   "the fast path stood" if stats.get("path") == "fast" else
                   "an ambiguous or poor fast answer, or fast_path=False")
    return found


_METHOD_SET = frozenset(PNP_METHODS)
_log = logging.getLogger(__name__)


def solve_pnp_all(object_points: ArrayLike, image_points: ArrayLike, camera: Camera, method: PnpMethod = "auto", *,
                  refine: bool = True, max_iterations: int = 100, sigma_px: float | None = None,
                  ambiguity_significance: float = 0.05, wang_zhao: WangZhaoOptions | None = None,
                  prior: _resect.PosePrior | None = None, fast_path: bool = True, loss: LossName = "squared",
                  loss_scale: float | None = None, weights: ArrayLike | None = None,
                  unknown: UnknownIntrinsics | None = None, gravity: ArrayLike | None = None,
                  gravity_sigma_deg: float = 1.0, lines: Any = None) -> list[Pose]:
    """Every distinct pose the method finds (each refined by Levenberg-Marquardt on the reprojection error when
    ``refine``), poses with every point in front of the camera first, then by cost."""
    if lines is not None:
        _lines.refuse_with_lines(method=method != "auto", prior=prior is not None, weights=weights is not None,
                                 unknown=unknown is not None, gravity=gravity is not None,
                                 wang_zhao=wang_zhao is not None, refine=refine is not True)
        sigma = None if sigma_px is None else as_positive_float(sigma_px, "sigma_px")
        return _lines.solve(object_points, image_points, camera, lines, max_iterations, sigma,
                            ambiguity_significance, _loss(loss, loss_scale, sigma), False)
    if gravity is not None:
        if unknown is not None:
            raise input_error(f"gravity cannot be combined with unknown={unknown!r}", argument="gravity")
        prior = with_gravity(prior, gravity, gravity_sigma_deg)
    return _solve(object_points, image_points, camera, method, refine, max_iterations, sigma_px,
                  ambiguity_significance, wang_zhao, False, prior, fast_path, loss, loss_scale, weights, unknown)


def solve_pnp(object_points: ArrayLike, image_points: ArrayLike, camera: Camera, method: PnpMethod = "auto", *,
              refine: bool = True, max_iterations: int = 100, sigma_px: float | None = None,
              ambiguity_significance: float = 0.05, wang_zhao: WangZhaoOptions | None = None,
              prior: _resect.PosePrior | None = None, fast_path: bool = True, loss: LossName = "squared",
              loss_scale: float | None = None, weights: ArrayLike | None = None,
              unknown: UnknownIntrinsics | None = None, gravity: ArrayLike | None = None,
              gravity_sigma_deg: float = 1.0, lines: Any = None) -> Pose:
    """The pose world -> camera from object points (N, 3) and their pixels (N, 2).

    ``method``: one of :data:`PNP_METHODS`. ``auto`` first tries a fast path (P3P starts on a few triples, the
    best refined) and keeps it when the answer is unambiguous and its residuals fit the noise; otherwise, and for
    coplanar points, it refines the starts of every applicable solver and ranks the minima (``pose.stats["path"]``
    says which ran; ``fast_path=False`` runs the full search on every problem, and gives the same answer where
    the fast path stands). ``refine``: polish with Levenberg-Marquardt on the reprojection error
    through the full camera model. ``sigma_px`` (default 1 px) and ``ambiguity_significance`` set the test behind
    ``pose.ambiguous``: another local minimum whose residuals pass the chi-square test
    ``sum r^2 / sigma^2 <= chi2_{1 - significance}(2n - 6)`` makes the pose ambiguous (``solve_pnp_all`` lists
    the alternatives); a pose whose attitude the noise cannot pin down to 10 deg (2 sigma of its first-order
    covariance) is ambiguous too. ``wang_zhao``: the knobs of that method (also used by ``auto``).

    ``prior``: a :class:`PosePrior` (approximate centre, gravity direction, attitude with their sigmas): every
    candidate is refined with it as soft residual terms (weighted against the image residuals with ``sigma_px``,
    default 1 px) and the lowest total cost wins; ``pose.cost`` then includes the prior's share.

    ``pose.covariance`` (6x6, rotation increment then centre; see :class:`Pose`) uses ``sigma_px`` when given,
    else the a-posteriori variance factor, widened by Student's t at small redundancy so that 3 sigma stays the
    99.73 % interval (``stats["sigma_source"]``, ``stats["sigma"]`` the sigma used, ``stats["sigma_a_posteriori"]``
    the factor itself, ``stats["redundancy"] = 2n - 6`` plus the prior's rows); it is ``None`` without redundancy and without ``sigma_px``.

    ``loss``: the refinement's loss on each point's squared residual, ``"squared"`` (least squares, the default),
    ``"huber"``, ``"cauchy"`` or ``"truncated"``, with ``loss_scale`` in pixels (default: 1.345, 2.385 and 3 times
    ``sigma_px`` or 1 px). A robust loss bounds the pull of a point far off; ``fit_ok`` still judges every point,
    so a pose with outliers is not trusted (:func:`ransac_pnp` removes them). ``weights`` (N,): each point's
    inverse variance relative to ``sigma_px`` (4 for a point measured twice as precisely; 0 leaves it out); the
    refinement, the fit test and ``pose.covariance`` take them. Either makes ``auto`` run its full search.

    ``unknown="focal"`` estimates the focal length with the pose (``unknown="focal+radial"`` also a division
    distortion coefficient): ``camera`` is the guess (a pinhole or division camera; its principal point and aspect
    ratio are kept), ``pose.camera`` the camera with the estimates, ``pose.intrinsics_std`` their standard
    deviations (``fx``, ``fy``, ``k``) and ``pose.covariance`` the pose's with the intrinsics' uncertainty. Needs
    4 points (5 with the distortion). A focal length the points cannot pin down to 25 % (2 sigma: a plane seen
    straight on, little depth) makes the pose ``ambiguous``; from 10 % a warning says so.

    ``gravity=(g_camera, g_world)``: the direction of gravity measured in the camera frame (as an inertial unit gives
    it; x right, y down, z forward) and its direction in the world frame (``g_camera`` alone for a world with Z
    up), with ``gravity_sigma_deg`` (default 1 deg; 0 for a hard constraint, the attitude then turns only about
    gravity). It starts the search from the upright two-point solver as well and enters the refinement as a prior
    (:class:`PosePrior`), so it picks the minimum the inertial unit agrees with.

    ``lines=(line_points, line_pixels)``: straight edges as well as (or instead of) points. ``line_points``
    (M, 2, 3) holds two world points on each line (best the points the segment's ends see), ``line_pixels``
    (M, 2, 2) the two pixels of each image segment (any two points of the imaged edge; with a distorting camera
    the edge is straight in the world, not in the image). A line's residuals are its two ends' distances in pixels
    from the plane through the camera centre and the world line. Three features make a pose (3 points, 2 points
    and a line, a point and 2 lines, or 3 lines); ``object_points`` and ``image_points`` may be ``None`` for
    lines alone. ``pose.residuals`` are the points' then the lines'; the verdicts and ``pose.covariance`` take
    both. Only ``method="auto"``, ``loss`` and ``sigma_px`` apply with lines.

    Raises InputError (shapes, NaN, counts), DegenerateError (collinear points, a method given the wrong kind of
    scene) or NoSolutionError.
    """
    if lines is not None:
        _lines.refuse_with_lines(method=method != "auto", prior=prior is not None, weights=weights is not None,
                                 unknown=unknown is not None, gravity=gravity is not None,
                                 wang_zhao=wang_zhao is not None, refine=refine is not True)
        sigma = None if sigma_px is None else as_positive_float(sigma_px, "sigma_px")
        return _lines.solve(object_points, image_points, camera, lines, max_iterations, sigma,
                            ambiguity_significance, _loss(loss, loss_scale, sigma), True)[0]
    if gravity is not None:
        if unknown is not None:
            raise input_error(f"gravity cannot be combined with unknown={unknown!r}", argument="gravity")
        prior = with_gravity(prior, gravity, gravity_sigma_deg)
    return _solve(object_points, image_points, camera, method, refine, max_iterations, sigma_px,
                  ambiguity_significance, wang_zhao, True, prior, fast_path, loss, loss_scale, weights, unknown)[0]


def refine_pose(pose: Pose, object_points: ArrayLike, image_points: ArrayLike, camera: Camera, *,
                max_iterations: int = 100, loss: LossName = "squared", loss_scale: float | None = None,
                weights: ArrayLike | None = None) -> Pose:
    """Levenberg-Marquardt on the reprojection error, started from ``pose`` (``max_iterations`` in [1, 10^6];
    ``loss``, ``loss_scale`` and ``weights`` as in :func:`solve_pnp`, the scale's default with 1 px)."""
    instance_of(pose, Pose, "pose", "resect.Pose")
    n = as_count(max_iterations, "max_iterations", 1, MAX_ITERATIONS)
    obj, img = _inputs(object_points, image_points, camera)
    name, scale = _loss(loss, loss_scale, None)
    return _resect.refine_pnp(pose.R, pose.t, obj, img, camera._core, n, name, scale, _weights(weights))
