"""The ``resect`` command line: ``resect solve INPUT.json``, ``resect demo``, ``resect --version``.

Exit codes: 0 success, 2 bad input (message on stderr, no traceback), 1 no pose found.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from . import __version__, _resect
from .io import read_problem
from .pose import Pose
from .solve import PNP_METHODS, solve_pnp


def _print_pose(pose: Pose, ids, residuals_px: np.ndarray, out=None) -> None:
    out = sys.stdout if out is None else out
    c = pose.center
    print(f"method            {pose.method}  (iterations {pose.iterations}, converged {pose.converged})", file=out)
    print(f"rms reprojection  {pose.rms:.4f} px", file=out)
    print(f"camera centre     X {c[0]:.4f}  Y {c[1]:.4f}  Z {c[2]:.4f}", file=out)
    a = pose.euler_yxz_deg
    print(f"alpha beta gamma  {a[0]:.6f}  {a[1]:.6f}  {a[2]:.6f} deg  (crane paper, y-x-z)", file=out)
    o = pose.omega_phi_kappa_deg
    print(f"omega phi kappa   {o[0]:.6f}  {o[1]:.6f}  {o[2]:.6f} deg", file=out)
    q = pose.quaternion
    print(f"quaternion wxyz   {q[0]:.9f}  {q[1]:.9f}  {q[2]:.9f}  {q[3]:.9f}", file=out)
    r = pose.rvec
    print(f"rvec              {r[0]:.9f}  {r[1]:.9f}  {r[2]:.9f}", file=out)
    t = pose.t
    print(f"tvec              {t[0]:.6f}  {t[1]:.6f}  {t[2]:.6f}", file=out)
    print("R (world -> camera, x right, y down, z forward)", file=out)
    for row in pose.R:
        print("  " + "  ".join(f"{v: .9f}" for v in row), file=out)
    print("residuals (px)", file=out)
    for i, e in zip(ids, residuals_px):
        print(f"  point {i:>6}  du {e[0]: .4f}  dv {e[1]: .4f}  |e| {np.hypot(*e):.4f}", file=out)


def _cmd_solve(args) -> int:
    problem = read_problem(args.input)
    pose = solve_pnp(problem.object_points, problem.image_points, problem.camera, method=args.method)
    projected = problem.camera.project(pose.transform(problem.object_points))
    residuals = projected - problem.image_points
    if args.json:
        d = pose.to_dict()
        d["point_ids"] = problem.point_ids
        d["residuals_px"] = residuals.tolist()
        json.dump(d, sys.stdout, indent=2)
        print()
    else:
        _print_pose(pose, problem.point_ids, residuals)
    return 0


def _cmd_demo(args) -> int:
    from . import crane

    crane.run_demo()
    return 0


def _cmd_bench_paper(args) -> int:
    if args.trials is not None and args.trials < 1:
        raise _resect.InputError(f"--trials must be >= 1, got {args.trials}")
    out = args.out or f"bench/results/{args.paper}"
    if args.paper == "chen-chang":
        from .bench import chen_chang

        report = chen_chang.run(trials=args.trials or 500, out_dir=out, with_peers=not args.no_peers)
        print(f"wrote {out}/results.json and figures")
        print("\nsuccess rate (rotation error < 1 deg), W = 50 deg, against S (deg)")
        print(chen_chang.success_table(report))
        return 0
    from .bench import wang_zhao

    methods = args.methods.split(",") if args.methods else None
    for m in methods or ():
        if m not in PNP_METHODS:
            raise _resect.InputError(f"unknown method {m!r}; choose from {', '.join(PNP_METHODS)}")
    report = wang_zhao.run(trials=args.trials or 1000, out_dir=out, methods=methods, with_peers=not args.no_peers)
    print(f"wrote {out}/results.json and figures")
    print("\nbad poses (e_att >= 10 deg), n = 4..15, sigma = 3 px, non-coplanar")
    print(wang_zhao.table(report, "points", False, "bad_rate"))
    print("\nbad poses (e_att >= 10 deg), n = 4..15, sigma = 3 px, coplanar")
    print(wang_zhao.table(report, "points", True, "bad_rate"))
    print("\ncorrect poses (e_att < 5 deg), n = 4, sigma = 2 px, against the attitude angle")
    print(wang_zhao.table(report, "tilt", False, "correct_rate"))
    return 0


def _cmd_bench_speed(args) -> int:
    from .bench import speed

    out = args.out or "bench/results/speed"
    report = speed.run(quick=args.quick, out_dir=out)
    print(f"wrote {out}/results.json and speed.png\n")
    print(speed.table(report))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="resect", description="Camera pose estimation (space resection, PnP).")
    parser.add_argument("--version", action="version", version=f"resect {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    solve = sub.add_parser("solve", help="solve the pose of one image from a JSON problem (docs/formats.md)")
    solve.add_argument("input", help="problem file (JSON)")
    solve.add_argument("--method", default="auto", choices=PNP_METHODS, help="solver (default: auto)")
    solve.add_argument("--json", action="store_true", help="print the result as JSON")
    solve.set_defaults(func=_cmd_solve)
    demo = sub.add_parser("demo", help="the crane example of Wang & Zhao 2019: every method against the truth")
    demo.set_defaults(func=_cmd_demo)
    bench = sub.add_parser("bench", help="reproducible benchmarks against the peers")
    bench_sub = bench.add_subparsers(dest="bench", required=True)
    paper = bench_sub.add_parser("paper", help="reproduce a paper's simulated experiments")
    paper.add_argument("paper", choices=["wang-zhao", "chen-chang"], help="which paper")
    paper.add_argument("--trials", type=int, default=None,
                       help="scenes per figure point (default 1000 for wang-zhao, 500 for chen-chang)")
    paper.add_argument("--out", default=None, help="output folder (default bench/results/PAPER)")
    paper.add_argument("--methods", default=None, help="comma-separated methods of ours (default: all)")
    paper.add_argument("--no-peers", action="store_true", help="leave OpenCV and PoseLib out")
    paper.set_defaults(func=_cmd_bench_paper)
    speed = bench_sub.add_parser("speed", help="time auto, p3p, RANSAC and generalized PnP against the peers")
    speed.add_argument("--quick", action="store_true", help="fewer scenes and repetitions, n up to 10,000")
    speed.add_argument("--out", default=None, help="output folder (default bench/results/speed)")
    speed.set_defaults(func=_cmd_bench_speed)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except _resect.InputError as exc:
        print(f"resect: error: {exc}", file=sys.stderr)
        return 2
    except _resect.DegenerateError as exc:
        print(f"resect: error: degenerate input: {exc}", file=sys.stderr)
        return 2
    except _resect.NoSolutionError as exc:
        print(f"resect: no pose found: {exc}", file=sys.stderr)
        return 1
