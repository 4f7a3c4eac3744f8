"""``resect bench track``: poses of moving-camera sequences against the truth.

Seeded sequences of a camera moving about a planar target (:func:`resect.sim.target_sequence`: a 10 cm square
marker, a board of four markers, the crane's coplanar control points; smooth and jerky motion; pixel noise 0.5 to
3 px) solved five ways on the same frames:

- ``opencv per frame``: OpenCV's IPPE_SQUARE on the marker's four corners (IPPE on the board and the crane's
  points), the best of its two poses, as marker users run it;
- ``resect per frame``: ``solve_pnp`` on each frame alone;
- ``resect online``: the causal :class:`resect.PoseTracker`;
- ``resect offline``: ``track_pnp`` on the whole sequence;
- ``LM from the truth``: Levenberg-Marquardt started at the true pose of each frame, the best any single-frame
  method can do (the single-frame limit).

Per method: the share of frames with an attitude error of 10 deg or more ("bad"), the median attitude error, the
flips (consecutive frames whose estimated turn differs from the true one by more than 30 deg) and, for the online
tracker, the time per frame against ``solve_pnp``'s on the same frames. The rendered-image pipeline (markers
drawn into frames, detected, tracked) runs beside it against OpenCV's ``aruco`` + ``solvePnP``
(:mod:`resect.bench.track_images`).
"""

from __future__ import annotations

import json
import time
from importlib import resources
from pathlib import Path
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from .. import metrics
from .._progress import Progress
from ..pose import Pose
from ..sequence import PoseTracker, track_pnp
from ..sim import SequenceFrame, sequence_camera, square_marker, target_sequence
from ..solve import refine_pose
from .speed import cpu

#: The attitude error (deg) from which a frame's pose is bad.
BAD_ATTITUDE_DEG = 10.0
#: Consecutive frames whose estimated turn differs from the true one by more than this (deg) flip.
FLIP_DEG = 30.0
#: The pixel noises of the full run and of the quick one.
NOISES = (0.5, 1.0, 2.0, 3.0)
QUICK_NOISES = (1.0, 2.0)
#: Sequences per case and their frames: 8 x 600 = 4,800 frames a case (quick: 2 x 300).
SEQUENCES, FRAMES = 8, 600
QUICK_SEQUENCES, QUICK_FRAMES = 2, 300
METHODS = ("opencv per frame", "resect per frame", "resect online", "resect offline", "LM from the truth")


def _board(size: float = 0.1, gap: float = 0.05) -> NDArray[np.float64]:
    """Four square markers of side ``size`` on a 2 x 2 grid ``gap`` apart: 16 corners in the z = 0 plane."""
    step = (size + gap) / 2.0
    return np.vstack([square_marker(size) + [sx * step, sy * step, 0.0] for sx in (-1, 1) for sy in (-1, 1)])


def _crane_targets() -> NDArray[np.float64]:
    """The crane's coplanar control points (mm) of Wang & Zhao 2019."""
    text = resources.files("resect").joinpath("data/crane_coplanar.json").read_text(encoding="utf-8")
    return np.asarray(json.loads(text)["object_points"], dtype=np.float64)


def targets() -> dict[str, tuple[NDArray[np.float64], tuple[float, float]]]:
    """The targets and the camera distances (in target sizes) they are seen from."""
    return {"marker": (square_marker(0.1), (6.0, 15.0)), "board": (_board(), (3.0, 8.0)),
            "crane targets": (_crane_targets(), (1.5, 4.0))}


def _frames(target: NDArray[np.float64], seq: list[SequenceFrame]) -> list[tuple[Any, Any] | None]:
    return [(target[f.visible], f.image_points) if len(f.visible) >= 4 else None for f in seq]


def _opencv_per_frame(frames: list[tuple[Any, Any] | None], square: bool) -> list[Pose | None]:
    """OpenCV's IPPE (IPPE_SQUARE on a marker's corners): the lower reprojection error of its two poses."""
    import cv2

    cam = sequence_camera()
    fx, fy, cx, cy = cam.params[:4]
    K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    flag = cv2.SOLVEPNP_IPPE_SQUARE if square else cv2.SOLVEPNP_IPPE
    out: list[Pose | None] = []
    for f in frames:
        if f is None:
            out.append(None)
            continue
        obj, img = f
        # IPPE takes the plane z = 0: the points moved there, the pose moved back (t = t' - R c)
        c = np.array([0.0, 0.0, float(np.mean(obj[:, 2]))])
        ok, rvecs, tvecs, errors = cv2.solvePnPGeneric(obj - c, img, K, None, flags=flag)
        if not ok or len(rvecs) == 0:
            out.append(None)
            continue
        best = int(np.argmin(np.ravel(errors)))
        moved = Pose.from_rvec(np.ravel(rvecs[best]), np.ravel(tvecs[best]))
        out.append(Pose(moved.R, moved.t - moved.R @ c))
    return out


def _limit(seq: list[SequenceFrame], frames: list[tuple[Any, Any] | None]) -> list[Pose | None]:
    cam = sequence_camera()
    return [refine_pose(s.pose_true, f[0], f[1], cam) if f is not None else None for s, f in zip(seq, frames)]


def _errors(seq: list[SequenceFrame], poses: list[Pose | None]) -> list[float | None]:
    return [metrics.attitude_error_deg(s.pose_true.R, p.R) if p is not None else None for s, p in zip(seq, poses)]


def _flips(seq: list[SequenceFrame], poses: list[Pose | None]) -> int:
    """Consecutive posed frames whose estimated turn differs from the true turn by more than :data:`FLIP_DEG`."""
    flips = 0
    for k in range(1, len(seq)):
        a, b = poses[k - 1], poses[k]
        if a is None or b is None:
            continue
        turn = b.R @ a.R.T
        true_turn = seq[k].pose_true.R @ seq[k - 1].pose_true.R.T
        flips += metrics.attitude_error_deg(true_turn, turn) > FLIP_DEG
    return flips


def _online_with_times(frames: list[tuple[Any, Any] | None]) -> tuple[list[Pose | None], float, float]:
    """The online tracker over the frames, and the seconds it and ``solve_pnp`` per frame took (the faster of
    two alternating rounds each)."""
    from ..solve import solve_pnp

    cam = sequence_camera()
    posed = [f for f in frames if f is not None]
    single = online = float("inf")
    poses: list[Pose | None] = []
    for _ in range(2):
        start = time.perf_counter()
        for obj, img in posed:
            solve_pnp(obj, img, cam)
        single = min(single, time.perf_counter() - start)
        tracker = PoseTracker(cam)
        start = time.perf_counter()
        poses = []
        for f in frames:
            if f is None:
                tracker.skip()
            poses.append(None if f is None else tracker.update(*f))
        online = min(online, time.perf_counter() - start)
    return poses, online, single


def _case(name: str, target: NDArray[np.float64], distance: tuple[float, float], motion: str, noise: float,
          sequences: int, n_frames: int) -> dict[str, Any]:
    """Every method on ``sequences`` seeded sequences of one target, motion and noise."""
    cam = sequence_camera()
    errors: dict[str, list[float | None]] = {m: [] for m in METHODS}
    trusted: dict[str, list[float]] = {m: [] for m in METHODS}
    flips = {m: 0 for m in METHODS}
    online_s = single_s = 0.0
    for seed in range(sequences):
        seq = target_sequence(target, n_frames, motion=motion, noise_px=noise, distance=distance, seed=seed)
        frames = _frames(target, seq)
        online, t_online, t_single = _online_with_times(frames)
        online_s, single_s = online_s + t_online, single_s + t_single
        runs: dict[str, Callable[[], list[Pose | None]]] = {
            "opencv per frame": lambda: _opencv_per_frame(frames, square=name == "marker"),
            "resect per frame": lambda: track_pnp(frames, cam, mode="frame"),
            "resect online": lambda: online,
            "resect offline": lambda: track_pnp(frames, cam, mode="offline"),
            "LM from the truth": lambda: _limit(seq, frames),
        }
        for method, run in runs.items():
            poses = run()
            errs = _errors(seq, poses)
            errors[method].extend(errs)
            trusted[method].extend(e for e, p in zip(errs, poses) if e is not None and p is not None and p.trusted)
            flips[method] += _flips(seq, poses)
    frames_total = sum(e is not None for e in errors["LM from the truth"])
    out: dict[str, Any] = {"target": name, "motion": motion, "noise_px": noise, "frames": frames_total,
                           "online_ratio_to_solve_pnp": online_s / single_s if single_s else None,
                           "online_us_per_frame": 1e6 * online_s / max(frames_total, 1),
                           "solve_pnp_us_per_frame": 1e6 * single_s / max(frames_total, 1), "methods": {}}
    for method in METHODS:
        posed = np.array([e for e in errors[method] if e is not None])
        missing = sum(e is None for e in errors[method]) - sum(e is None for e in errors["LM from the truth"])
        good = np.array(trusted[method])
        out["methods"][method] = {
            "bad_share": float(np.mean(posed >= BAD_ATTITUDE_DEG)) if posed.size else None,
            "median_attitude_deg": float(np.median(posed)) if posed.size else None,
            "flips": flips[method], "no_pose": int(missing),
            "trusted_share": good.size / posed.size if posed.size else None,
            "bad_share_of_trusted": float(np.mean(good >= BAD_ATTITUDE_DEG)) if good.size else None}
    return out


def run(quick: bool = False, out_dir: str | Path | None = None, progress: bool = True,
        images: bool = True) -> dict[str, Any]:
    """Every case (and, with ``images``, the rendered-image pipeline); writes ``results.json`` and
    ``table.md`` to ``out_dir`` when given."""
    noises = QUICK_NOISES if quick else NOISES
    sequences, n_frames = (QUICK_SEQUENCES, QUICK_FRAMES) if quick else (SEQUENCES, FRAMES)
    cases = [(name, t, d, motion, noise) for name, (t, d) in targets().items()
             for motion in ("smooth", "jerky") for noise in noises]
    bar = Progress("bench track", len(cases) + int(images), enabled=progress)
    report: dict[str, Any] = {"quick": quick, "cpu": cpu(), "sequences_per_case": sequences,
                              "frames_per_sequence": n_frames, "bad_attitude_deg": BAD_ATTITUDE_DEG,
                              "flip_deg": FLIP_DEG, "cases": []}
    for i, (name, target, distance, motion, noise) in enumerate(cases):
        report["cases"].append(_case(name, target, distance, motion, noise, sequences, n_frames))
        bar.update(i + 1, f"{name} {motion} {noise} px")
    if images:
        from .track_images import run_rendered_pipeline

        report["rendered"] = run_rendered_pipeline(quick, seed=0)
        bar.update(len(cases) + 1, "rendered images")
    bar.close()
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "results.json").write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
        (out / "table.md").write_text(table(report) + "\n", encoding="utf-8")
    return report


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{100 * v:.1f} %"


def table(report: dict[str, Any]) -> str:
    """The results as Markdown: bad frames per method and case, the flips, the online tracker's cost."""
    lines = ["| target | motion | sigma (px) | frames | " + " | ".join(METHODS) + " | flips online / offline "
             "| online / solve_pnp |", "|---|---|---|---|" + "---|" * len(METHODS) + "---|---|"]
    for c in report["cases"]:
        m = c["methods"]
        bad = " | ".join(_pct(m[k]["bad_share"]) for k in METHODS)
        ratio = c["online_ratio_to_solve_pnp"]
        lines.append(f"| {c['target']} | {c['motion']} | {c['noise_px']:g} | {c['frames']} | {bad} | "
                     f"{m['resect online']['flips']} / {m['resect offline']['flips']} | "
                     f"{'-' if ratio is None else f'{ratio:.2f}'} |")
    trust = [k for k in METHODS if k.startswith("resect")]
    lines += ["", "Trusted poses (`pose.trusted`): their share, and the share of bad ones among them.", "",
              "| target | motion | sigma (px) | " + " | ".join(trust) + " |", "|---|---|---|" + "---|" * len(trust)]
    for c in report["cases"]:
        m = c["methods"]
        cells = " | ".join(f"{_pct(m[k].get('trusted_share'))} ({_pct(m[k].get('bad_share_of_trusted'))})"
                           for k in trust)
        lines.append(f"| {c['target']} | {c['motion']} | {c['noise_px']:g} | {cells} |")
    if "rendered" in report:
        from .track_images import table as images_table

        lines += ["", images_table(report["rendered"])]
    return "\n".join(lines)


def main(args: Any) -> int:
    """``resect bench track [--quick] [--out DIR]``."""
    out = getattr(args, "out", None) or "bench/results/track"
    report = run(quick=bool(getattr(args, "quick", False)), out_dir=out)
    print(f"wrote {out}/results.json and {out}/table.md\n")
    print(table(report))
    return 0
