"""Many PnP problems in one call: columnar input (all points in one array, problem ``i`` owning rows
``offsets[i]:offsets[i+1]``), solved in parallel by the core (rayon, the GIL released) with exactly the code of
:func:`resect.solve_pnp` and :func:`resect.ransac_pnp`, columnar results. A problem that fails gets its error text
and never stops the batch.

The same per-problem results come from the dataset files of ``resect batch`` (:mod:`resect.dataset`) and from
Dask dataframes (:mod:`resect.dask`): RANSAC seeds derive from the problem id, not from a problem's position.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

from . import _resect
from ._validate import (MAX_ITERATIONS, as_array, as_count, as_finite_float, as_flag, as_open_unit,
                        as_positive_float, as_seed, input_error, instance_of, max_threads, read_array,
                        type_error)
from .camera import Camera
from .pose import Pose
from .solve import WangZhaoOptions, _method

#: The result columns of the batch format (docs/formats.md), in order.
RESULT_COLUMNS: tuple[str, ...] = ("problem_id", "qw", "qx", "qy", "qz", "tx", "ty", "tz", "cx", "cy", "cz", "rms",
                                   "cost", "num_points", "num_inliers", "converged", "ambiguous", "fit_ok",
                                   "trusted", "warnings", "error")

#: The methods of :func:`solve_pnp_batch`: every PnP method and ``ransac``.
BATCH_METHODS: tuple[str, ...] = (*_resect.PNP_METHODS, "ransac")


@dataclass(frozen=True)
class RansacOptions:
    """The options of :func:`resect.ransac_pnp` for ``method="ransac"`` (same defaults)."""

    threshold_px: float = 3.5
    confidence: float = 0.9999
    max_iterations: int = 10000
    min_iterations: int = 20

    def _checked(self) -> RansacOptions:
        """The options checked, as the types the core reads (by name); an error names the field."""
        return RansacOptions(as_positive_float(self.threshold_px, "threshold_px"),
                             as_open_unit(self.confidence, "confidence"),
                             as_count(self.max_iterations, "max_iterations", 1, MAX_ITERATIONS),
                             as_count(self.min_iterations, "min_iterations", 0, MAX_ITERATIONS))


@dataclass
class BatchResult:
    """One entry per problem: ``quaternion`` (P, 4: w, x, y, z), ``translation`` (P, 3), ``center`` (P, 3),
    ``rms``, ``cost`` (P,), ``num_points``, ``num_inliers`` (P,), ``converged``, ``ambiguous``, ``fit_ok`` (P,),
    ``warnings`` (list of P texts, the pose's warnings joined by ``"; "``) and ``error`` (list of P texts, ``""``
    where the problem was solved; else ``"ErrorClass: message"`` with the exception one call would raise), and
    ``trusted`` (converged, fit_ok, not ambiguous). Failed problems hold NaN, 0 inliers and False."""

    quaternion: NDArray[np.float64]
    translation: NDArray[np.float64]
    center: NDArray[np.float64]
    rms: NDArray[np.float64]
    cost: NDArray[np.float64]
    num_points: NDArray[np.int64]
    num_inliers: NDArray[np.int64]
    converged: NDArray[np.bool_]
    ambiguous: NDArray[np.bool_]
    fit_ok: NDArray[np.bool_]
    warnings: list[str]
    error: list[str]

    def __len__(self) -> int:
        return len(self.error)

    @property
    def trusted(self) -> NDArray[np.bool_]:
        """Which poses can be taken as they are: converged, a fit the noise explains, not ambiguous."""
        return self.converged & self.fit_ok & ~self.ambiguous

    @property
    def ok(self) -> NDArray[np.bool_]:
        """Which problems were solved."""
        return np.array([e == "" for e in self.error], dtype=bool)

    def pose(self, i: int) -> Pose:
        """The pose of problem ``i`` (raises the problem's error when it failed)."""
        i = as_count(i, "i", -len(self.error), len(self.error) - 1)
        if self.error[i]:
            kind, _, message = self.error[i].partition(": ")
            raise getattr(_resect, kind, _resect.ResectError)(message)
        pose = Pose.from_quaternion(self.quaternion[i], self.translation[i])
        pose.rms, pose.cost = float(self.rms[i]), float(self.cost[i])
        pose.converged, pose.ambiguous = bool(self.converged[i]), bool(self.ambiguous[i])
        pose.fit_ok = bool(self.fit_ok[i])
        pose.warnings = tuple(w for w in self.warnings[i].split("; ") if w)
        return pose

    def columns(self, problem_ids: ArrayLike) -> dict[str, NDArray[Any]]:
        """The result table of docs/formats.md as a dict of columns (``RESULT_COLUMNS``)."""
        cols: dict[str, NDArray[Any]] = {"problem_id": np.asarray(problem_ids)}
        for name, array, k in (("q", self.quaternion, "wxyz"), ("t", self.translation, "xyz"),
                               ("c", self.center, "xyz")):
            for j, axis in enumerate(k):
                cols[name + axis] = array[:, j]
        cols.update(rms=self.rms, cost=self.cost, num_points=self.num_points, num_inliers=self.num_inliers,
                    converged=self.converged, ambiguous=self.ambiguous, fit_ok=self.fit_ok, trusted=self.trusted,
                    warnings=np.asarray(self.warnings, dtype=object), error=np.asarray(self.error, dtype=object))
        return cols


def _float_rows(value: ArrayLike, name: str, columns: int) -> NDArray[np.float64]:
    """(N, columns) float64, C-contiguous (also from OpenCV's (N, 1, columns) and (1, N, columns)); non-finite
    values are left to each problem's own validation."""
    return as_array(value, name, columns=columns, finite=False)


def _int_vector(value: ArrayLike, name: str, length: int | None = None,
                dtype: DTypeLike = np.int64) -> NDArray[Any]:
    a = read_array(value, name, "a 1-D integer array")
    if a.ndim != 1 or not (np.issubdtype(a.dtype, np.integer) or a.size == 0):
        raise type_error(f"{name} must be a 1-D integer array, got dtype {a.dtype} and shape {a.shape}",
                         argument=name)
    if length is not None and len(a) != length:
        raise input_error(f"{name} has {len(a)} entries; expected {length} (one per problem)", argument=name,
                          reason="length_mismatch", actual=len(a), expected=length)
    if np.dtype(dtype) == np.uint64 and a.size and a.dtype.kind == "i" and a.min() < 0:
        raise input_error(f"{name} holds a negative value; expected integers in [0, 2^64)", argument=name)
    return np.ascontiguousarray(a.astype(dtype, copy=False))


def id_numbers(problem_ids: ArrayLike) -> NDArray[np.uint64]:
    """Each problem id as a number modulo 2^64: an integer id itself; a text id the first 8 bytes (little-endian)
    of the BLAKE2b hash of its UTF-8 text."""
    a = np.asarray(problem_ids)
    if a.dtype.kind in "OUS" and a.size:
        unique, inverse = np.unique(a.astype(object), return_inverse=True)
        hashed = np.array([int.from_bytes(hashlib.blake2b(str(v).encode(), digest_size=8).digest(), "little")
                           for v in unique], dtype=np.uint64)
        return hashed[inverse.reshape(-1)]
    return np.asarray(a, dtype=np.int64).view(np.uint64)


def seeds_from_ids(problem_ids: ArrayLike, seed: int = 0) -> NDArray[np.uint64]:
    """The RANSAC seed of each problem: ``seed + problem_id`` modulo 2^64 (independent of batching; a text id
    counts as :func:`id_numbers` says)."""
    s = as_seed(seed)
    with np.errstate(over="ignore"):
        return (id_numbers(problem_ids) + np.uint64(s)).astype(np.uint64)


def _camera_list(cameras: Any) -> list[Camera]:
    if isinstance(cameras, (str, bytes, dict)) or not hasattr(cameras, "__iter__"):
        raise type_error(f"cameras must be a resect.Camera or a list of them, got {type(cameras).__name__}",
                         argument="cameras")
    cams = list(cameras)
    for c in cams:
        instance_of(c, Camera, "cameras", "resect.Camera (or a list of them)")
    return cams


def solve_pnp_batch(object_points: ArrayLike, image_points: ArrayLike, offsets: ArrayLike,
                    cameras: Camera | Sequence[Camera], camera_index: ArrayLike | None = None,
                    method: str = "auto", *, threads: int | None = None, seeds: ArrayLike | None = None,
                    refine: bool = True,
                    max_iterations: int = 100, sigma_px: float | None = None, ambiguity_significance: float = 0.05,
                    wang_zhao: WangZhaoOptions | None = None, ransac: RansacOptions | None = None) -> BatchResult:
    """Solve P problems at once.

    ``object_points`` (N, 3) and ``image_points`` (N, 2) hold every problem's rows; ``offsets`` (P + 1,) cuts them
    (problem ``i`` is rows ``offsets[i]:offsets[i+1]``); ``cameras`` is one camera or a list, ``camera_index``
    (P,) picks each problem's camera (default 0). ``method``: one of :data:`BATCH_METHODS`; every PnP method runs
    as :func:`resect.solve_pnp` with the same options (``refine``, ``max_iterations``, ``sigma_px``,
    ``ambiguity_significance``, ``wang_zhao``), ``ransac`` as :func:`resect.ransac_pnp` with ``ransac`` options
    and the per-problem ``seeds`` (default ``0, 1, ..., P - 1``: the default seed 0 plus the problem's position,
    as :func:`seeds_from_ids` gives them for ids ``0 .. P - 1``). ``threads``: the number of threads (default all
    cores; at most 256, or the machine's cores when it has more). Use :func:`pack_problems` to turn a list of
    problems into these arrays.
    """
    th = None if threads is None else as_count(threads, "threads", 1, max_threads())
    if not isinstance(method, str):
        raise type_error(f"method must be a name, got {method!r}", argument="method")
    name = method.lower().replace("_", "-")
    name = name if name == "ransac" else _method(name)
    n_iter = as_count(max_iterations, "max_iterations", 1, MAX_ITERATIONS)
    sigma = None if sigma_px is None else as_positive_float(sigma_px, "sigma_px")
    alpha = as_open_unit(ambiguity_significance, "ambiguity_significance")
    wz = None if wang_zhao is None else instance_of(wang_zhao, WangZhaoOptions, "wang_zhao",
                                                    "resect.WangZhaoOptions")._checked()
    ro = (RansacOptions() if ransac is None
          else instance_of(ransac, RansacOptions, "ransac", "resect.batch.RansacOptions"))._checked()
    flag = as_flag(refine, "refine")
    # the same rules as solve_pnp: numbers only (no texts, no complex numbers); NaN and inf are each problem's
    # own error
    obj = _float_rows(object_points, "object_points", 3)
    img = _float_rows(image_points, "image_points", 2)
    off = _int_vector(offsets, "offsets")
    p = max(len(off) - 1, 0)
    cams = [cameras] if isinstance(cameras, Camera) else _camera_list(cameras)
    idx = np.zeros(p, dtype=np.int64) if camera_index is None else _int_vector(camera_index, "camera_index", p)
    sd = (np.arange(p, dtype=np.uint64) if seeds is None
          else _int_vector(seeds, "seeds", p, dtype=np.uint64))
    found = _resect.solve_pnp_batch(obj, img, off, idx, [c._core for c in cams], sd, name, th, flag, n_iter,
                                    sigma, alpha, wz, ro)
    return BatchResult(quaternion=found.quaternion, translation=found.translation, center=found.center,
                       rms=found.rms, cost=found.cost, num_points=found.num_points, num_inliers=found.num_inliers,
                       converged=found.converged, ambiguous=found.ambiguous, fit_ok=found.fit_ok,
                       warnings=found.warnings, error=found.error)


def pack_problems(problems: Iterable[tuple[ArrayLike, ArrayLike, Camera]]) -> dict[str, Any]:
    """Problems given as ``(object_points, image_points, camera)`` triples as the keyword arguments of
    :func:`solve_pnp_batch` (``solve_pnp_batch(**pack_problems(problems))``)."""
    objs: list[np.ndarray] = []
    imgs: list[np.ndarray] = []
    sizes: list[int] = [0]
    cams: list[Camera] = []
    index: list[int] = []
    seen: dict[int, int] = {}
    for object_points, image_points, cam in problems:
        instance_of(cam, Camera, "camera", "resect.Camera")
        obj = _float_rows(object_points, "object_points", 3)
        img = _float_rows(image_points, "image_points", 2)
        if len(obj) != len(img):
            raise input_error(f"a problem has {len(obj)} object points but {len(img)} image points",
                              reason="length_mismatch", argument="image_points", actual=len(img),
                              reference="object_points", expected=len(obj))
        if id(cam) not in seen:
            seen[id(cam)] = len(cams)
            cams.append(cam)
        index.append(seen[id(cam)])
        objs.append(obj)
        imgs.append(img)
        sizes.append(len(obj))
    return {"object_points": np.concatenate(objs) if objs else np.zeros((0, 3)),
            "image_points": np.concatenate(imgs) if imgs else np.zeros((0, 2)),
            "offsets": np.cumsum(sizes, dtype=np.int64), "cameras": cams,
            "camera_index": np.asarray(index, dtype=np.int64)}
