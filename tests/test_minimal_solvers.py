"""The minimal solvers from Python (resect.minimal): each exact on a noise-free instance, wrong counts and bad
gravity named; resect bench solvers runs and its table has every pair."""

import numpy as np
import pytest

import resect as rs
from resect import minimal
from resect.bench import solvers as bench_solvers


def _scene(n: int, seed: int = 0, upright: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    if upright:
        a = rng.uniform(-np.pi, np.pi)
        R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    else:
        R = rs.Pose.from_rvec(rng.normal(size=3), [0, 0, 0]).R
    t = rng.uniform(-1, 1, 3)
    b = np.column_stack([rng.uniform(-0.5, 0.5, (n, 2)), np.ones(n)])
    X = (b * rng.uniform(2, 8, (n, 1)) - t) @ R
    return R, t, X, b


def _has(poses: list[rs.Pose], R: np.ndarray, t: np.ndarray, rows: int = 3) -> bool:
    return any(np.allclose(p.R[:rows], R[:rows], atol=1e-9) and np.allclose(p.t[:rows], t[:rows], atol=1e-9)
               for p in poses)


def test_each_solver_finds_the_truth() -> None:
    R, t, X, b = _scene(5)
    assert _has(minimal.p5p_radial(X, b[:, :2] / b[:, 2:]), R, t, rows=2)
    f = 900.0
    found = minimal.p5pf(X, f * b[:, :2] / b[:, 2:])
    assert any(abs(focal - f) < 1e-6 and _has([p], R, t) for p, focal in found)
    found_r = minimal.p5pfr(X, f * b[:, :2] / b[:, 2:])
    assert any(abs(focal - f) < 1e-6 and abs(k) < 1e-9 for _, focal, k in found_r)
    R, t, X, b = _scene(2, 1, upright=True)
    y = [0.0, 1.0, 0.0]
    assert _has(minimal.up2p(X, b, (y, y)), R, t)
    rays = rs.Rays(np.zeros((2, 3)), b)
    assert _has(minimal.ugp2p(X, rays, (y, y)), R, t)


def test_focal_and_generalized_solvers_find_the_truth() -> None:
    R, t, X, b = _scene(4, 2)
    f = 1200.0
    found = minimal.p4pf(X, f * b[:, :2] / b[:, 2:])
    assert any(abs(focal - f) < 1e-6 * f and _has([p], R, t) for p, focal in found)
    rng = np.random.default_rng(3)
    R, t = rs.Pose.from_rvec(rng.normal(size=3), [0, 0, 0]).R, rng.uniform(-1, 1, 3)
    origins = rng.uniform(-1, 1, (4, 3))
    device = rng.uniform(-3, 3, (4, 3)) + [0, 0, 6]
    directions = device - origins
    X = (device - t) @ R
    rays = rs.Rays(origins[:3], directions[:3])
    assert _has(minimal.gp3p(X[:3], rays), R, t)
    assert len(minimal.gp3p(X[:3], rays)) <= 8
    scale = 0.25
    scaled = minimal.gp4ps(X / scale, rs.Rays(origins, directions))
    assert any(abs(s - scale) < 1e-9 and _has([p], R, t) for p, s in scaled)
    with pytest.raises(rs.InputError, match="exactly 4"):
        minimal.gp4ps(X[:3], rays)


def test_wrong_counts_and_gravity_are_named() -> None:
    _, _, X, b = _scene(5)
    with pytest.raises(rs.InputError, match="exactly 5"):
        minimal.p5p_radial(X[:4], b[:4, :2])
    with pytest.raises(rs.InputError) as info:
        minimal.up2p(X[:2], b[:2], gravity=[0, 1, 0])
    assert info.value.argument == "gravity"


def test_bench_solvers_compares_every_pair_with_poselib() -> None:
    pytest.importorskip("poselib")
    report = bench_solvers.run(quick=True)
    names = [r["solver"] for r in report["rows"]]
    assert {"p3p", "p4pf", "gp3p", "gp4ps", "p5p_radial", "up2p", "ugp2p", "ugp3ps", "up4pl", "up1p2pl", "p3ll", "p6lp", "p2p1ll", "p1p2ll"} <= set(names)
    for r in report["rows"]:
        assert r["resect"]["exact"] >= r["poselib"]["exact"] - 0.01, r
    assert "| p3p | p3p |" in bench_solvers.table(report)
