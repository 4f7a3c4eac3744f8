"""The crane example of Wang & Zhao 2019 (IEEE Access 7), Section V.B.

Control points: Table 3 (mm). Camera: the calibrated Canon EOS 5DS of Tables 1-2 (8688 x 5792 px, 4.14 um
pixels, f = 57.516 mm, principal point offset 0.2898, -1.7181 mm, k1 = -0.1259, k2 = -0.1309). Camera centre: the
position of Table 4. Table 4's angles (0.9, 56.8, 9.4 deg) are in a convention the paper does not state: under every
standard convention they put the control points outside the frame. So the example aims the camera from Table 4's
position at the centre of the bounding box of the six control points, with the image's up direction along the world +Z (the points'
Z is their height above the ground); the attitude this gives is stored with the data and printed by the demo.

Image points are synthesized through the calibrated model with 0.5 px Gaussian noise (seeded) and stored, for the
coplanar set (points 1, 2, 3, 4) and the non-coplanar set (1, 3, 5, 6). ``python examples/crane/make_data.py``
writes them again.
"""

from __future__ import annotations

from importlib import resources
from typing import Any

import numpy as np

from ._validate import input_error, type_error
from .camera import Camera
from .io import Problem, problem_from_dict
from .metrics import delta_o, delta_phi_deg
from .pose import Pose

#: Table 3: control point number -> (X, Y, Z) in mm.
CONTROL_POINTS_MM: dict[int, tuple[float, float, float]] = {
    1: (-1255.0, -530.0, 20130.0),
    2: (455.0, 6970.0, 20130.0),
    3: (23015.0, -530.0, 20130.0),
    4: (24725.0, 6970.0, 20130.0),
    5: (455.0, -1030.0, 3050.0),
    6: (455.0, 8530.0, 3050.0),
}
#: Table 4: the camera position in mm.
CAMERA_CENTER_MM = (44630.3, -44985.8, 1526.5)
#: Table 4's angles as printed (degrees); not used, see the module docstring.
TABLE4_ANGLES_DEG = (0.9, 56.8, 9.4)
#: The two point sets of Section V.B.
POINT_SETS = {"coplanar": (1, 2, 3, 4), "noncoplanar": (1, 3, 5, 6)}
#: Pixel noise of the synthesized observations (px).
NOISE_PX = 0.5


def aimed_pose() -> Pose:
    """The example's true pose: from Table 4's position towards the centre of the control points' bounding box,
    image up = +Z."""
    c = np.array(CAMERA_CENTER_MM)
    pts = np.array(list(CONTROL_POINTS_MM.values()))
    target = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    z = (target - c) / np.linalg.norm(target - c)
    x = np.cross(z, np.array([0.0, 0.0, 1.0]))  # right = forward x up
    x /= np.linalg.norm(x)
    y = np.cross(z, x)  # down
    return Pose.from_center(np.vstack([x, y, z]), c)


def synthesize(seed: int = 2019) -> dict[str, dict[str, Any]]:
    """The example's two problems as JSON-ready dicts."""
    camera = Camera.crane_paper()
    pose = aimed_pose()
    rng = np.random.default_rng(seed)
    last_pixel = np.array([camera.width or 0, camera.height or 0]) - 1.0
    problems = {}
    for name, ids in POINT_SETS.items():
        obj = np.array([CONTROL_POINTS_MM[i] for i in ids])
        exact = camera.project(pose.transform(obj))
        if not np.all(np.isfinite(exact)) or np.any(exact < 0) or np.any(exact > last_pixel):
            raise RuntimeError(f"crane points of set {name} fall outside the image: {exact}")
        noisy = exact + rng.normal(0.0, NOISE_PX, exact.shape)
        problems[name] = {
            "name": f"crane_{name}",
            "description": f"Wang & Zhao 2019 crane, control points {', '.join(map(str, ids))} ({name}), "
                           f"image points synthesized with {NOISE_PX} px noise",
            "camera": {"model": "photogrammetric", "f_mm": 57.516, "pixel_mm": 0.00414, "width": 8688,
                       "height": 5792, "dx_mm": 0.2898, "dy_mm": -1.7181, "k1": -0.1259, "k2": -0.1309},
            "point_ids": [str(i) for i in ids],
            "object_points": obj.tolist(),
            "image_points": noisy.tolist(),
            "image_points_exact": exact.tolist(),
            "pose_true": {"R": pose.R.tolist(), "t": pose.t.tolist(), "center": pose.center.tolist(),
                          "euler_yxz_deg": pose.euler_yxz_deg.tolist()},
        }
    return problems


def load(name: str) -> Problem:
    """One of the stored problems: ``"coplanar"`` or ``"noncoplanar"``."""
    import json

    if not isinstance(name, str):
        raise type_error(f"name must be a text ({', '.join(POINT_SETS)}), got {name!r}", argument="name")
    if name not in POINT_SETS:
        raise input_error(f"no crane problem {name!r}; choose one of {list(POINT_SETS)}", reason="unknown_name",
                          argument="name", what="crane problem", name=str(name), choices=list(POINT_SETS))
    text = resources.files("resect").joinpath("data", f"crane_{name}.json").read_text(encoding="utf-8")
    return problem_from_dict(json.loads(text), f"crane_{name}")


def evaluate(name: str) -> list[dict[str, object]]:
    """Every method on one problem: Delta-O (mm) and Delta-phi (deg) of eq. 26 against the truth, the rms and
    whether resect trusts the pose."""
    from . import _resect
    from .solve import PNP_METHODS, refine_pose, solve_pnp

    p = load(name)
    assert p.pose_true is not None
    rows: list[dict[str, object]] = []
    for method in PNP_METHODS:
        try:
            pose = solve_pnp(p.object_points, p.image_points, p.camera, method=method)
        except _resect.ResectError as exc:
            rows.append({"method": method, "error": str(exc)})
            continue
        rows.append({"method": method, "delta_o_mm": delta_o(p.pose_true, pose),
                     "delta_phi_deg": delta_phi_deg(p.pose_true, pose), "rms_px": pose.rms,
                     "trusted": pose.trusted})
    ref = refine_pose(p.pose_true, p.object_points, p.image_points, p.camera)
    rows.append({"method": "LM from truth", "delta_o_mm": delta_o(p.pose_true, ref),
                 "delta_phi_deg": delta_phi_deg(p.pose_true, ref), "rms_px": ref.rms, "trusted": ref.trusted})
    return rows


#: The baseline failures the demo expects, and why: (point set, method) -> the reason. Rows whose method does not
#: apply (too few points, a planar-only method on non-coplanar points) are expected too: the message says why.
EXPECTED_FAILURES: dict[tuple[str, str], str] = {
    ("coplanar", "oi"): "OI (Lu, Hager & Mjolsness 2000), from its weak-perspective start on four coplanar points, "
                        "settles in a far-off minimum of its object-space error: a known weakness of OI on planar "
                        "targets (Schweighofer & Pinz 2006, the reason RPP exists); rpp, ippe and auto find the pose",
}
#: A method fails the demo when its attitude is this far from the truth (deg) or it does not apply.
FAILED_DELTA_PHI_DEG = 1.0


def note(name: str, row: dict[str, object]) -> str:
    """``""`` for a pose near the truth; ``"expected"`` for a failure :data:`EXPECTED_FAILURES` (or the method's
    own requirement) explains; ``"UNEXPECTED"`` for any other failure."""
    if "error" in row:
        return "expected"
    delta = row["delta_phi_deg"]
    assert isinstance(delta, float)
    if delta < FAILED_DELTA_PHI_DEG:
        return ""
    return "expected" if (name, row["method"]) in EXPECTED_FAILURES else "UNEXPECTED"


def demo_report() -> dict[str, Any]:
    """What the demo prints, as JSON-ready data: the truth and, per point set, every method's row with its note."""
    truth = aimed_pose()
    sets = {}
    for name, ids in POINT_SETS.items():
        rows = [{**row, "note": note(name, row), "why": EXPECTED_FAILURES.get((name, str(row["method"])), "")}
                for row in evaluate(name)]
        sets[name] = {"control_points": list(ids), "methods": rows}
    return {"truth": {"center": truth.center.tolist(), "euler_yxz_deg": truth.euler_yxz_deg.tolist()},
            "noise_px": NOISE_PX, "point_sets": sets}


def run_demo() -> None:
    """Print the crane example's table (the demo of ``make demo`` and ``resect demo``)."""
    report = demo_report()
    a, c = report["truth"]["euler_yxz_deg"], report["truth"]["center"]
    print("Crane example (Wang & Zhao 2019, Section V.B): Canon EOS 5DS, f = 57.516 mm, 8688 x 5792 px")
    print(f"true camera centre (Table 4)  X {c[0]:.1f}  Y {c[1]:.1f}  Z {c[2]:.1f} mm")
    print(f"true attitude (aimed at the crane)  alpha {a[0]:.3f}  beta {a[1]:.3f}  gamma {a[2]:.3f} deg")
    print(f"image points: synthesized through the calibrated model, {NOISE_PX} px noise\n")
    footnotes: list[str] = []
    for name, entry in report["point_sets"].items():
        print(f"{name} control points {', '.join(map(str, entry['control_points']))}")
        print(f"  {'method':<16}{'Delta-O (mm)':>14}{'Delta-phi (deg)':>17}{'rms (px)':>11}{'trusted':>9}  note")
        for row in entry["methods"]:
            mark = row["note"]
            if row["why"]:
                footnotes.append(row["why"])
                mark += f" [{len(footnotes)}]"
            if "error" in row:
                print(f"  {row['method']:<16}  not applicable ({mark}): {row['error']}")
            else:
                trusted = "yes" if row["trusted"] else "no"
                print(f"  {row['method']:<16}{row['delta_o_mm']:>14.2f}{row['delta_phi_deg']:>17.4f}"
                      f"{row['rms_px']:>11.3f}{trusted:>9}  {mark}".rstrip())
        print()
    print(f"A method fails here when its attitude is {FAILED_DELTA_PHI_DEG:g} deg or more from the truth or it does "
          "not apply; 'expected' marks the failures that are known limits of those baselines, not faults of resect.\n"
          "trusted: whether resect vouches for the pose (converged, residuals the noise explains, not ambiguous); "
          "the failed pose is not.")
    for i, text in enumerate(footnotes, 1):
        print(f"[{i}] {text}")
