"""The crane monitoring example (``examples/crane-monitoring/``): the crane of Wang & Zhao 2019 (Table 3's six
control points, taken as stable), target points along its two top girders and two legs, three camera stations
around it (the paper's Canon EOS 5DS with its calibrated distortion, Tables 1-2; the first station at Table 4's
position), and three epochs: the reference, then the girders sagging by up to 5 mm and 10 mm (a half sine along
the span) while the legs stay put. Observations are synthesized through the camera model with 0.5 px Gaussian
noise. ``synthesize_project`` writes the project folder (format in ``docs/formats.md``) with the simulated
displacements under ``truth``.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..camera import Camera
from ..crane import CAMERA_CENTER_MM, CONTROL_POINTS_MM
from ..pose import Pose

NOISE_PX = 0.5
#: The girders' span along X (from control point 1 to 4) and their height (mm).
SPAN_MM = (-1255.0, 24725.0)
GIRDER_Z_MM = 20130.0
#: Camera stations (mm): Table 4's position and two more around the crane.
STATIONS_MM = {"S1": CAMERA_CENTER_MM, "S2": (-22000.0, -42000.0, 1800.0), "S3": (46000.0, 52000.0, 2000.0)}
#: Peak sag of the girders per epoch (mm, downwards).
SAG_MM = {"E0": 0.0, "E1": 5.0, "E2": 10.0}
REFERENCE = "E0"


def target_points() -> dict[str, np.ndarray]:
    """Targets: G1-G5 and G6-G10 along the two girders, L1-L3 and L4-L6 up the two legs (mm)."""
    pts: dict[str, np.ndarray] = {}
    xs = np.linspace(3000.0, 20000.0, 5)
    for k, x in enumerate(xs):
        pts[f"G{k + 1}"] = np.array([x, -530.0, GIRDER_Z_MM])
        pts[f"G{k + 6}"] = np.array([x, 6970.0, GIRDER_Z_MM])
    for k, z in enumerate((7000.0, 11000.0, 15000.0)):
        f = (z - 3050.0) / (GIRDER_Z_MM - 3050.0)
        pts[f"L{k + 1}"] = np.array([455.0, -1030.0 + f * 500.0, z])
        pts[f"L{k + 4}"] = np.array([455.0, 8530.0 - f * 1560.0, z])
    return pts


def displacement(target: np.ndarray, epoch: str) -> np.ndarray:
    """The simulated displacement (mm) of a target at an epoch: the girders' half-sine sag, nothing elsewhere."""
    if abs(target[2] - GIRDER_Z_MM) > 1.0:
        return np.zeros(3)
    a, b = SPAN_MM
    return np.array([0.0, 0.0, -SAG_MM[epoch] * np.sin(np.pi * (target[0] - a) / (b - a))])


def station_pose(centre: ArrayLike) -> Pose:
    """A station looking at the centre of the crane's bounding box, image up along +Z."""
    c = np.asarray(centre, dtype=float)
    pts = np.array(list(CONTROL_POINTS_MM.values()))
    aim = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    z = (aim - c) / np.linalg.norm(aim - c)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    return Pose.from_center(np.vstack([x, np.cross(z, x), z]), c)


CAMERA = {"model": "photogrammetric", "f_mm": 57.516, "pixel_mm": 0.00414, "width": 8688, "height": 5792,
          "dx_mm": 0.2898, "dy_mm": -1.7181, "k1": -0.1259, "k2": -0.1309}


def _write_points(path: Path, points: dict[str, np.ndarray]) -> None:
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["id", "x", "y", "z"])
        for pid, p in points.items():
            w.writerow([pid, *(f"{v:.3f}" for v in p)])


def synthesize_project(root: str | Path, seed: int = 2019) -> Path:
    """Write the example project into ``root`` (created); returns ``root``."""
    root = Path(root)
    (root / "observations").mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    camera = Camera.from_dict(CAMERA)
    control = {str(k): np.array(v) for k, v in CONTROL_POINTS_MM.items()}
    targets = target_points()
    _write_points(root / "control_points.csv", control)
    _write_points(root / "target_points.csv", targets)
    epochs = []
    for epoch in SAG_MM:
        images = []
        moved = {tid: p + displacement(p, epoch) for tid, p in targets.items()}
        for station, centre in STATIONS_MM.items():
            pose = station_pose(centre)
            ids = list(control) + list(moved)
            xyz = np.array([control[i] if i in control else moved[i] for i in ids])
            px = camera.project(pose.transform(xyz))
            last = [(camera.width or 0) - 1, (camera.height or 0) - 1]
            if not (np.all(np.isfinite(px)) and np.all(px >= 0) and np.all(px <= last)):
                raise RuntimeError(f"points fall outside the image of station {station}")
            px = px + rng.normal(0.0, NOISE_PX, px.shape)
            name = f"{epoch}-{station}"
            rel = f"observations/{name}.csv"
            with (root / rel).open("w", newline="", encoding="utf-8") as f:
                w = csv.writer(f)
                w.writerow(["id", "u", "v"])
                for pid, (u, v) in zip(ids, px):
                    w.writerow([pid, f"{u:.4f}", f"{v:.4f}"])
            images.append({"name": name, "camera": "canon-5ds", "observations": rel})
        epochs.append({"name": epoch, "images": images})
    project = {
        "format": "resect-measure-1",
        "name": "crane-monitoring",
        "description": "Wang & Zhao 2019 crane (Table 3 control points), 16 targets on girders and legs, three "
                       f"stations, three epochs with the girders sagging 0, 5 and 10 mm; {NOISE_PX} px noise "
                       f"(seed {seed})",
        "units": "mm",
        "sigma_px": NOISE_PX,
        "significance": 0.05,
        "reference_epoch": REFERENCE,
        "cameras": {"canon-5ds": CAMERA},
        "control_points": "control_points.csv",
        "target_points": "target_points.csv",
        "epochs": epochs,
        "truth": {"displacements_mm": {e: {tid: displacement(p, e).tolist() for tid, p in targets.items()}
                                       for e in SAG_MM if e != REFERENCE},
                  "stations_mm": {s: list(c) for s, c in STATIONS_MM.items()}},
    }
    (root / "project.json").write_text(json.dumps(project, indent=1) + "\n", encoding="utf-8")
    return root
