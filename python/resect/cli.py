"""The ``resect`` command line: ``resect solve INPUT.json``, ``resect batch INPUT``, ``resect measure PROJECT``,
``resect report PROJECT``, ``resect demo``, ``resect bench ...``, ``resect --version``.

Exit codes: 0 success, 2 bad input (message on stderr, no traceback), 1 no pose found.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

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

        stages = tuple(args.stages.split(",")) if args.stages else chen_chang.STAGES
        trials = args.trials or (chen_chang.QUICK_TRIALS if args.quick else 500)
        stereo_trials = chen_chang.QUICK_STEREO_TRIALS if args.quick else 100
        report = chen_chang.run(trials=trials, out_dir=out, with_peers=not args.no_peers, stages=stages,
                                stereo_trials=stereo_trials)
        print(f"wrote {out}/tables.md, the JSON results and figures")
        if report.get("cells") and any(c["experiment"] == "noise" for c in report["cells"]):
            print("\nsuccess rate (rotation error < 1 deg), W = 50 deg, against S (deg)")
            print(chen_chang.success_table(report))
        if report.get("stereo"):
            from .bench.chen_chang_stereo import tables

            print()
            print(tables(report["stereo"]))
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


def _cmd_bench_prior(args) -> int:
    from .bench import prior

    if args.trials < 1:
        raise _resect.InputError(f"--trials must be >= 1, got {args.trials}")
    out = args.out or "bench/results/prior"
    report = prior.run(trials=args.trials, out_dir=out, seed=args.seed)
    print(f"wrote {out}/results.json")
    print(f"\n{report['protocol']}: bad poses (e_att >= 10 deg)")
    print(prior.table(report))
    return 0


def _cmd_measure(args) -> int:
    from . import measure

    result = measure.measure(measure.read_project(args.project))
    out = measure.write_results(result, args.out)
    print(f"wrote {out}/results.json, poses.csv, points.csv, displacements.csv")
    sig = [d for d in result.displacements if d.significant]
    print(f"{len(result.images)} images, {len(result.displacements)} displacements tested "
          f"(chi-square, 3 dof, threshold {result.threshold:.3f}), {len(sig)} significant")
    for d in sig:
        v, s = d.vector, d.std
        print(f"  {d.epoch} {d.target:<6} d = ({v[0]:.2f}, {v[1]:.2f}, {v[2]:.2f}) +- ({s[0]:.2f}, {s[1]:.2f}, "
              f"{s[2]:.2f})  T = {d.statistic:.1f}")
    return 0


def _cmd_report(args) -> int:
    from . import measure, report

    result = measure.measure(measure.read_project(args.project))
    measure.write_results(result, None if args.out is None else Path(args.out) / "results")
    path = report.write_report(result, args.out or Path(args.project) / "report")
    print(f"wrote {path}")
    return 0


def _cmd_batch(args) -> int:
    from .dataset import run_batch

    if args.threads is not None and args.threads < 1:
        raise _resect.InputError(f"--threads must be >= 1, got {args.threads}")
    s = run_batch(args.input, args.cameras, args.out, method=args.method, threads=args.threads,
                  chunk_rows=args.chunk_rows, max_problems=args.max_problems, progress=not args.quiet, seed=args.seed)
    rate = (s.solved_now + s.failed_now) / s.seconds if s.seconds > 0 else float("nan")
    print(f"{s.solved_now} solved, {s.failed_now} failed, {s.skipped} done before; {s.problems} problems "
          f"({'contiguous' if s.contiguous else 'grouped by spilling'}) in {s.seconds:.1f} s ({rate:,.0f}/s)")
    if s.finished:
        print(f"wrote {args.out}")
    else:
        print(f"stopped after {s.solved_now + s.failed_now} problems; partial results in {args.out}.parts, "
              "run the same command again to resume")
    return 0


def _cmd_bench_batch(args) -> int:
    from .bench import batch as bench_batch

    report = bench_batch.run(out_dir=args.out, problems=args.problems, repeats=args.repeats,
                             large_rows=args.rows, large_n=args.n, with_cluster=not args.no_cluster)
    print(bench_batch.table(report))
    print(f"wrote {args.out}/results.json")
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
    batch = sub.add_parser("batch", help="solve every problem of an observation table (Parquet or CSV, "
                                         "docs/formats.md) on all cores; reruns resume")
    batch.add_argument("input", help="observations: problem_id, camera_id, X, Y, Z, u, v (.parquet or .csv)")
    batch.add_argument("--cameras", required=True, help="camera table: camera_id, model, width, height, params")
    batch.add_argument("--out", required=True, help="results, one row per problem (.parquet or .csv)")
    batch.add_argument("--method", default="auto", choices=("auto", "ransac"), help="solver (default: auto)")
    batch.add_argument("--threads", type=int, default=None, help="threads (default: all cores)")
    batch.add_argument("--chunk-rows", type=int, default=262_144, help="rows read at a time (default 262144)")
    batch.add_argument("--max-problems", type=int, default=None,
                       help="stop after this many problems (a rerun resumes)")
    batch.add_argument("--seed", type=int, default=0, help="RANSAC seed; problem p uses seed + p (default 0)")
    batch.add_argument("--quiet", action="store_true", help="no progress bar")
    batch.set_defaults(func=_cmd_batch)
    demo = sub.add_parser("demo", help="the crane example of Wang & Zhao 2019: every method against the truth")
    demo.set_defaults(func=_cmd_demo)
    meas = sub.add_parser("measure", help="poses, intersections and displacements of a measurement project "
                                          "(docs/formats.md)")
    meas.add_argument("project", help="project folder (holding project.json)")
    meas.add_argument("--out", default=None, help="results folder (default PROJECT/results)")
    meas.set_defaults(func=_cmd_measure)
    rep = sub.add_parser("report", help="the HTML report of a measurement project")
    rep.add_argument("project", help="project folder (holding project.json)")
    rep.add_argument("--out", default=None, help="report folder (default PROJECT/report)")
    rep.set_defaults(func=_cmd_report)
    bench = sub.add_parser("bench", help="reproducible benchmarks against the peers")
    bench_sub = bench.add_subparsers(dest="bench", required=True)
    paper = bench_sub.add_parser("paper", help="reproduce a paper's simulated experiments")
    paper.add_argument("paper", choices=["wang-zhao", "chen-chang"], help="which paper")
    paper.add_argument("--trials", type=int, default=None,
                       help="scenes per figure point (default 1000 for wang-zhao, 500 for chen-chang)")
    paper.add_argument("--out", default=None, help="output folder (default bench/results/PAPER)")
    paper.add_argument("--methods", default=None, help="comma-separated methods of ours (default: all)")
    paper.add_argument("--no-peers", action="store_true", help="leave OpenCV and PoseLib out")
    paper.add_argument("--quick", action="store_true",
                       help="chen-chang: reduced size for CI (2 devices per cell, 4 stereo noise draws)")
    paper.add_argument("--stages", default=None,
                       help="chen-chang: comma-separated stages among rotation,k,noise,stereo (default: all)")
    paper.set_defaults(func=_cmd_bench_paper)
    prior = bench_sub.add_parser("prior", help="pose priors on the coplanar n = 4, sigma = 3 px protocol")
    prior.add_argument("--trials", type=int, default=1000, help="scenes (default 1000)")
    prior.add_argument("--seed", type=int, default=0, help="seed of the scenes and the priors' noise")
    prior.add_argument("--out", default=None, help="output folder (default bench/results/prior)")
    prior.set_defaults(func=_cmd_bench_prior)
    bbatch = bench_sub.add_parser("batch", help="batch throughput (1 and 2 threads, LocalCluster) and a large run")
    bbatch.add_argument("--problems", type=int, default=None, help="problems per throughput case "
                        "(default 4000 for n = 10, 1000 for n = 100)")
    bbatch.add_argument("--repeats", type=int, default=3, help="runs per case; the median is reported")
    bbatch.add_argument("--rows", type=int, default=10_000_000, help="rows of the large run (0: none)")
    bbatch.add_argument("--n", type=int, default=50, help="points per problem of the large run")
    bbatch.add_argument("--no-cluster", action="store_true", help="leave the Dask LocalCluster out")
    bbatch.add_argument("--out", default="bench/results/batch", help="output folder")
    bbatch.set_defaults(func=_cmd_bench_batch)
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
