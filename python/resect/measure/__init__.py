"""Deformation measurement projects (``resect measure PROJECT``; format in ``docs/formats.md``).

A project is a folder with ``project.json``: control points and target points (CSV), cameras, and epochs, each
with its images' observations (CSV). For every epoch: the pose of every image from its control points
(``solve_pnp`` with the project's ``sigma_px``, with its first-order covariance), every target intersected from
the epoch's images (``intersect``, the poses' covariances propagated), and, against the reference epoch, every
target's displacement ``d = X_e - X_ref`` with the covariance ``S_d = S_e + S_ref`` (independent epochs) and the
test statistic ``T = d^T S_d^-1 d``, chi-square with 3 degrees of freedom when the target did not move: the
displacement is significant when ``T > chi2_{1 - significance}(3)``.

Results are written to ``PROJECT/results/``: ``results.json`` (everything), ``poses.csv``, ``points.csv`` and
``displacements.csv``.
"""

from __future__ import annotations

import csv
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Hashable, Mapping, NoReturn, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _resect
from .._validate import input_error
from ..camera import Camera
from ..intersect import IntersectedPoint, intersect
from ..pose import Pose
from ..solve import solve_pnp
from .files import csv_rows, project_file, read_text

FORMAT = "resect-measure-1"


@dataclass
class Image:
    """One photo of an epoch: its name, camera name and observations (point id -> pixel)."""

    name: str
    camera: str
    observations: dict[str, NDArray[np.float64]]


@dataclass
class Epoch:
    """One epoch: its name and images."""

    name: str
    images: list[Image]


@dataclass
class Project:
    """A measurement project as read from its folder."""

    root: Path
    name: str
    units: str
    sigma_px: float
    significance: float
    reference_epoch: str
    cameras: dict[str, Camera]
    control_points: dict[str, NDArray[np.float64]]
    target_points: dict[str, NDArray[np.float64]]
    epochs: list[Epoch]
    description: str = ""
    truth: dict[str, Any] = field(default_factory=dict)


def _fail(msg: str) -> NoReturn:
    raise _resect.InputError(msg)


def _number(text: str, column: str, where: str) -> float:
    try:
        return float(text)
    except ValueError:
        _fail(f"{where}: column {column} is not a number")


def _read_table(path: Path, columns: tuple[str, ...], what: str, shown: Path) -> dict[str, NDArray[np.float64]]:
    """Rows of an id column and number columns (:func:`files.csv_rows`), the numbers finite, each id once."""
    table: dict[str, NDArray[np.float64]] = {}
    lines: dict[str, int] = {}
    for line, (pid, *values) in csv_rows(path, columns, shown):
        where = f"{shown}:{line}"
        pid = pid.strip()
        if not pid:
            _fail(f"{where}: column id is empty")
        numbers = np.array([_number(v, c, where) for v, c in zip(values, columns[1:])])
        if not np.all(np.isfinite(numbers)):
            _fail(f"{where}: the {what} is not finite")
        if pid in table:
            _fail(f"{where}: the id of line {lines[pid]} again; each point is listed once")
        table[pid], lines[pid] = numbers, line
    return table


def _read_points_csv(path: Path, shown: Path | None = None) -> dict[str, NDArray[np.float64]]:
    """``id,x,y,z`` rows (a header line naming them); extra columns are ignored."""
    return _read_table(path, ("id", "x", "y", "z"), "point", shown or path)


def _read_observations_csv(path: Path, shown: Path | None = None) -> dict[str, NDArray[np.float64]]:
    """``id,u,v`` rows: the pixel of each point in one image."""
    return _read_table(path, ("id", "u", "v"), "pixel", shown or path)


def _entry(d: Any, key: str, where: str) -> Any:
    if not isinstance(d, dict) or key not in d:
        _fail(f"{where} has no {key!r} entry; see docs/formats.md")
    return d[key]


def read_project(root: str | Path) -> Project:
    """Read and check a project folder. Every file it names is read under the rules of
    :mod:`resect.measure.files` (inside the folder, a regular file, at most 64 MiB, UTF-8)."""
    root = Path(root)
    path = root / "project.json"
    if not os.path.lexists(path):
        _fail(f"cannot read {path}: no such file; a project folder holds project.json (docs/formats.md)")
    try:
        d = json.loads(read_text(project_file(root, "project.json", "project.json"), path))
    except json.JSONDecodeError as exc:
        _fail(f"{path} is not valid JSON: {exc}")
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        _fail(f"{path}: format must be {FORMAT!r}")
    for key in ("cameras", "control_points", "target_points", "epochs", "reference_epoch"):
        _entry(d, key, str(path))
    if not isinstance(d["cameras"], dict) or not isinstance(d["epochs"], list):
        _fail(f"{path}: cameras must be an object and epochs a list; see docs/formats.md")

    def table(value: object, what: str, read: Any) -> dict[str, NDArray[np.float64]]:
        result: dict[str, NDArray[np.float64]] = read(project_file(root, value, what), root / str(value))
        return result

    cameras = {}
    for k, v in d["cameras"].items():
        try:
            cameras[str(k)] = Camera.from_dict(v, path=f"cameras.{k}")
        except _resect.InputError as exc:  # the field's path under cameras, in the file's name
            raise input_error(f"{path}: {exc}", argument=getattr(exc, "argument", None)) from None
    epochs = []
    for e in d["epochs"]:
        images = []
        ename = str(_entry(e, "name", f"{path}: an epoch"))
        for im in e.get("images", []):
            name = str(_entry(im, "name", f"{path}: an image of epoch {ename!r}"))
            cam = str(im.get("camera", ""))
            if cam not in cameras:
                _fail(f"image {name!r} of epoch {ename!r} uses camera {cam!r}, not among "
                      f"{sorted(cameras)}")
            obs = table(im.get("observations"), f"the observations of image {name!r}", _read_observations_csv)
            images.append(Image(name, cam, obs))
        epochs.append(Epoch(ename, images))
    names = [e.name for e in epochs]
    if len(set(names)) != len(names):
        _fail(f"{path}: epoch names must be unique, got {names}")
    if d["reference_epoch"] not in names:
        _fail(f"{path}: reference_epoch {d['reference_epoch']!r} is not one of the epochs {names}")
    try:
        sigma = float(d.get("sigma_px", 1.0))
        alpha = float(d.get("significance", 0.05))
    except (TypeError, ValueError):
        _fail(f"{path}: sigma_px and significance must be numbers")
    if not (math.isfinite(sigma) and sigma > 0):
        _fail(f"{path}: sigma_px must be > 0, got {sigma}")
    if not 0 < alpha < 1:
        _fail(f"{path}: significance must be in (0, 1), got {alpha}")
    control = table(d["control_points"], "control_points", _read_points_csv)
    targets = table(d["target_points"], "target_points", _read_points_csv)
    shared = set(control) & set(targets)
    if shared:
        _fail(f"{path}: ids {sorted(shared)} are both control and target points")
    return Project(root=root, name=str(d.get("name", root.name)), units=str(d.get("units", "")), sigma_px=sigma,
                   significance=alpha, reference_epoch=str(d["reference_epoch"]), cameras=cameras,
                   control_points=control, target_points=targets, epochs=epochs,
                   description=str(d.get("description", "")), truth=d.get("truth", {}))


def chi2_3_cdf(x: float) -> float:
    """The chi-square distribution function with 3 degrees of freedom: ``erf(sqrt(x/2)) - sqrt(2x/pi) e^(-x/2)``."""
    if x <= 0:
        return 0.0
    return math.erf(math.sqrt(x / 2.0)) - math.sqrt(2.0 * x / math.pi) * math.exp(-x / 2.0)


def chi2_3_quantile(p: float) -> float:
    """The inverse of :func:`chi2_3_cdf` (bisection)."""
    lo, hi = 0.0, 1.0
    while chi2_3_cdf(hi) < p:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if chi2_3_cdf(mid) < p else (lo, mid)
    return 0.5 * (lo + hi)


@dataclass
class ImageResult:
    """The pose of one image and its control-point residuals (px, projected minus measured)."""

    epoch: str
    image: str
    camera: str
    pose: Pose
    control_ids: list[str]
    residuals_px: NDArray[np.float64]


@dataclass
class Displacement:
    """A target's displacement from the reference epoch and its test."""

    epoch: str
    target: str
    vector: NDArray[np.float64]
    covariance: NDArray[np.float64]
    statistic: float
    p_value: float
    significant: bool

    @property
    def std(self) -> NDArray[np.float64]:
        std: NDArray[np.float64] = np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))
        return std


@dataclass
class MeasureResult:
    """Everything ``measure`` computes."""

    project: Project
    images: list[ImageResult]
    points: dict[str, dict[str, IntersectedPoint]]
    displacements: list[Displacement]
    threshold: float
    missing: dict[str, list[str]]


def solve_image(project: Project, epoch: str, image: Image) -> ImageResult:
    """The pose of one image from its control points, with the project's sigma."""
    ids = [pid for pid in image.observations if pid in project.control_points]
    if len(ids) < 4:
        _fail(f"image {image.name} of epoch {epoch} sees {len(ids)} control points; a pose needs at least 4")
    obj = np.array([project.control_points[i] for i in ids])
    img = np.array([image.observations[i] for i in ids])
    cam = project.cameras[image.camera]
    pose = solve_pnp(obj, img, cam, sigma_px=project.sigma_px)
    residuals = cam.project(pose.transform(obj)) - img
    return ImageResult(epoch, image.name, image.camera, pose, ids, residuals)


def compare(reference: IntersectedPoint, current: IntersectedPoint, epoch: str, target: str,
            threshold: float) -> Displacement:
    """The displacement of one target and its chi-square test."""
    d = current.point - reference.point
    cov = current.covariance + reference.covariance
    t = float(d @ np.linalg.solve(cov, d))
    return Displacement(epoch, target, d, cov, t, 1.0 - chi2_3_cdf(t), t > threshold)


def measure(project: Project) -> MeasureResult:
    """Poses, intersections and displacements of every epoch."""
    images: list[ImageResult] = []
    points: dict[str, dict[str, IntersectedPoint]] = {}
    missing: dict[str, list[str]] = {}
    for epoch in project.epochs:
        solved = [solve_image(project, epoch.name, im) for im in epoch.images]
        images.extend(solved)
        target_obs: list[Mapping[Hashable, ArrayLike]] = [
            {pid: uv for pid, uv in im.observations.items() if pid in project.target_points} for im in epoch.images]
        cams = [project.cameras[im.camera] for im in epoch.images]
        found = intersect([r.pose for r in solved], cams, target_obs, sigma_px=project.sigma_px)
        points[epoch.name] = cast("dict[str, IntersectedPoint]", found)
        missing[epoch.name] = sorted(set(project.target_points) - set(found))
    threshold = chi2_3_quantile(1.0 - project.significance)
    ref = points[project.reference_epoch]
    displacements = []
    for epoch in project.epochs:
        if epoch.name == project.reference_epoch:
            continue
        for tid in project.target_points:
            if tid in ref and tid in points[epoch.name]:
                displacements.append(compare(ref[tid], points[epoch.name][tid], epoch.name, tid, threshold))
    return MeasureResult(project, images, points, displacements, threshold, missing)


def _write_csv(path: Path, header: list[str], rows: list[list[Any]]) -> None:
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def result_to_dict(r: MeasureResult) -> dict[str, Any]:
    """The JSON form of a result."""
    p = r.project
    return {
        "format": FORMAT + "-results",
        "project": p.name,
        "units": p.units,
        "sigma_px": p.sigma_px,
        "significance": p.significance,
        "reference_epoch": p.reference_epoch,
        "test": "T = d^T (S_e + S_ref)^-1 d against chi2_{1 - significance}(3)",
        "threshold": r.threshold,
        "images": [{"epoch": i.epoch, "image": i.image, "camera": i.camera, "pose": i.pose.to_dict(),
                    "control_ids": i.control_ids, "residuals_px": i.residuals_px.tolist()} for i in r.images],
        "points": {e: {tid: x.to_dict() for tid, x in pts.items()} for e, pts in r.points.items()},
        "missing_targets": r.missing,
        "displacements": [{"epoch": d.epoch, "target": d.target, "vector": d.vector.tolist(),
                           "std": d.std.tolist(), "covariance": d.covariance.tolist(), "statistic": d.statistic,
                           "p_value": d.p_value, "significant": d.significant} for d in r.displacements],
    }


def write_results(r: MeasureResult, out_dir: str | Path | None = None) -> Path:
    """Write ``results.json``, ``poses.csv``, ``points.csv`` and ``displacements.csv``; returns the folder."""
    out = Path(out_dir) if out_dir is not None else r.project.root / "results"
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(result_to_dict(r), indent=1) + "\n", encoding="utf-8")
    rows: list[list[Any]] = []
    for i in r.images:
        # every image's pose is solved with sigma_px, so it carries its precision
        c, sc = i.pose.center, cast("NDArray[np.float64]", i.pose.std_center)
        a, sa = i.pose.euler_yxz_deg, cast("NDArray[np.float64]", i.pose.std_angles_deg)
        rows.append([i.epoch, i.image, i.camera, *np.round(c, 4), *np.round(sc, 4), *np.round(a, 6),
                     *np.round(sa, 6), round(float(cast(float, i.pose.rms)), 4)])
    _write_csv(out / "poses.csv", ["epoch", "image", "camera", "X", "Y", "Z", "sX", "sY", "sZ", "alpha_deg",
                                   "beta_deg", "gamma_deg", "s_alpha_deg", "s_beta_deg", "s_gamma_deg", "rms_px"],
               rows)
    rows = []
    names = {e.name: [im.name for im in e.images] for e in r.project.epochs}
    for e, pts in r.points.items():
        for tid, x in pts.items():
            flagged = [names[e][k] for k, o in zip(x.images, x.outlier) if o]
            rows.append([e, tid, *np.round(x.point, 4), *np.round(x.std, 4), len(x.images), " ".join(flagged)])
    _write_csv(out / "points.csv", ["epoch", "id", "X", "Y", "Z", "sX", "sY", "sZ", "images", "outlier_images"],
               rows)
    rows = [[d.epoch, d.target, *np.round(d.vector, 4), *np.round(d.std, 4),
             round(float(np.linalg.norm(d.vector)), 4), round(d.statistic, 4), f"{d.p_value:.3g}",
             int(d.significant)] for d in r.displacements]
    _write_csv(out / "displacements.csv", ["epoch", "id", "dX", "dY", "dZ", "sdX", "sdY", "sdZ", "length", "T",
                                           "p_value", "significant"], rows)
    return out
