import copy
import pickle

import numpy as np
import pytest

import resect as rs
from common import center_errors as rel_errors, crane


CASES = [("dlt", False, 6), ("dlt", True, 4), ("epnp", False, 4), ("epnp", True, 4), ("auto", False, 4),
         ("auto", True, 4)]


@pytest.mark.parametrize("method,coplanar,n_min", CASES)
def test_noise_free_scenes_are_recovered_exactly(method, coplanar, n_min):
    for n in sorted({n_min, n_min + 1, 8, 15, 50}):
        for seed in range(10):
            s = rs.sim.wang_zhao_scene(n=n, noise_px=0.0, coplanar=coplanar, seed=seed)
            for refine in (False, True):
                if not refine and n == 4 and not coplanar and method in ("epnp", "auto"):
                    continue  # counted in the test below
                pose = rs.solve_pnp(s.object_points, s.image_points, s.camera, method=method, refine=refine)
                er, ec = rel_errors(s.pose_true, pose)
                assert er < 1e-9 and ec < 1e-9, (method, coplanar, n, seed, refine, er, ec)
                assert pose.method == method and pose.rms < 1e-6


def test_unrefined_epnp_with_four_non_coplanar_points():
    # EPnP's relinearized N = 4 case is exact on almost every scene; on about 2 in 1000 the Gauss-Newton on the
    # betas ends within 1e-2 deg instead, and the default refinement makes every one exact.
    exact = 0
    for seed in range(300):
        s = rs.sim.wang_zhao_scene(n=4, noise_px=0.0, seed=seed)
        raw = rs.solve_pnp(s.object_points, s.image_points, s.camera, method="epnp", refine=False)
        er, ec = rel_errors(s.pose_true, raw)
        exact += er < 1e-9 and ec < 1e-9
        assert er < 1e-3
    assert exact >= 297


@pytest.mark.parametrize("scale", [1e-3, 1e5])
def test_coordinates_in_mm_and_tiny_units_are_exact(scale):
    s = rs.sim.wang_zhao_scene(n=8, noise_px=0.0, seed=3)
    obj = s.object_points * scale + np.array([4.4e4, -4.5e4, 1.5e3]) * (scale > 1)
    truth = rs.Pose.from_center(s.pose_true.R, s.pose_true.center * scale + np.array([4.4e4, -4.5e4, 1.5e3]) * (scale > 1))
    for method in ("dlt", "epnp", "auto"):
        er, ec = rel_errors(truth, rs.solve_pnp(obj, s.image_points, s.camera, method=method, refine=False))
        assert er < 1e-9 and ec < 1e-9, (method, er, ec)


def test_distorted_camera_is_exact_through_the_full_model():
    K = np.array([[900.0, 0.0, 640.0], [0.0, 905.0, 360.0], [0.0, 0.0, 1.0]])
    cam = rs.Camera.opencv(K, [-0.3, 0.1, 1e-3, -1e-3, -0.02], 1280, 720)
    s = rs.sim.wang_zhao_scene(n=12, seed=5)
    px = cam.project(s.pose_true.transform(s.object_points))
    pose = rs.solve_pnp(s.object_points, px, cam)
    er, ec = rel_errors(s.pose_true, pose)
    assert er < 1e-9 and ec < 1e-9
    assert pose.converged and pose.rms < 1e-7


def test_crane_example_solves_to_the_noise_level():
    p = crane("noncoplanar")
    pose = rs.solve_pnp(p.object_points, p.image_points, p.camera)
    # 0.5 px of noise on 4 points at ~60 m: a few centimetres, a few hundredths of a degree
    assert rs.metrics.delta_o(p.pose_true, pose) < 100.0
    assert rs.metrics.delta_phi_deg(p.pose_true, pose) < 0.2
    assert pose.rms < 1.0


def test_noisy_refined_pose_matches_lm_from_the_truth():
    errs = {"epnp": [], "auto": [], "truth": []}
    for seed in range(100):
        s = rs.sim.wang_zhao_scene(n=10, noise_px=1.0, seed=1000 + seed)
        for m in ("epnp", "auto"):
            errs[m].append(rs.metrics.rotation_angle_deg(s.pose_true.R, rs.solve_pnp(s.object_points, s.image_points, s.camera, method=m).R))
        ref = rs.refine_pose(s.pose_true, s.object_points, s.image_points, s.camera)
        errs["truth"].append(rs.metrics.rotation_angle_deg(s.pose_true.R, ref.R))
    truth = np.mean(errs["truth"])
    for m in ("epnp", "auto"):
        assert abs(np.mean(errs[m]) / truth - 1) < 0.02, (m, np.mean(errs[m]), truth)


def test_solve_pnp_all_is_sorted_and_starts_with_solve_pnp():
    s = rs.sim.wang_zhao_scene(n=6, noise_px=1.0, coplanar=True, seed=7)
    poses = rs.solve_pnp_all(s.object_points, s.image_points, s.camera, method="auto")
    costs = [p.cost for p in poses]
    assert costs == sorted(costs) and len(poses) >= 1
    best = rs.solve_pnp(s.object_points, s.image_points, s.camera, method="auto")
    np.testing.assert_allclose(best.R, poses[0].R, atol=1e-12)


def test_result_fields():
    s = rs.sim.wang_zhao_scene(n=8, noise_px=0.5, seed=2)
    pose = rs.solve_pnp(s.object_points, s.image_points, s.camera, method="epnp")
    assert pose.residuals.shape == (8,) and pose.iterations >= 1 and pose.converged
    assert pose.cost == pytest.approx(0.5 * np.sum(pose.residuals**2), rel=1e-9)
    assert pose.rms == pytest.approx(np.sqrt(np.mean(pose.residuals**2)), rel=1e-9)
    raw = rs.solve_pnp(s.object_points, s.image_points, s.camera, method="epnp", refine=False)
    assert raw.iterations == 0 and raw.cost >= pose.cost
    assert set(rs.PNP_METHODS) >= {"auto", "dlt", "epnp"}


# --- bad input: a clear, typed error for each ----------------------------------------------------------------

@pytest.fixture
def scene():
    return rs.sim.wang_zhao_scene(n=8, noise_px=0.0, seed=11)


def test_wrong_shapes(scene):
    with pytest.raises(rs.InputError, match=r"object_points has shape \(8, 2\); expected \(N, 3\)"):
        rs.solve_pnp(scene.object_points[:, :2], scene.image_points, scene.camera)
    with pytest.raises(rs.InputError, match=r"image_points has shape \(8, 3\)"):
        rs.solve_pnp(scene.object_points, np.column_stack([scene.image_points, np.ones(8)]), scene.camera)
    with pytest.raises(rs.InputError, match="dtype"):
        rs.solve_pnp([["a", "b", "c"]] * 8, scene.image_points, scene.camera)


def test_integer_and_fortran_arrays_are_accepted(scene):
    obj = np.asfortranarray(np.round(scene.object_points * 1000).astype(np.int64))
    pose = rs.solve_pnp(obj, np.asfortranarray(scene.image_points), scene.camera)
    assert np.isfinite(pose.R).all()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_values(scene, bad):
    obj = scene.object_points.copy()
    obj[3, 1] = bad
    with pytest.raises(rs.InputError, match=r"non-finite .* index \(3, 1\)"):
        rs.solve_pnp(obj, scene.image_points, scene.camera)
    px = scene.image_points.copy()
    px[5, 0] = bad
    with pytest.raises(rs.InputError, match="non-finite"):
        rs.solve_pnp(scene.object_points, px, scene.camera)


def test_mismatched_counts(scene):
    with pytest.raises(rs.InputError, match="8 rows but image_points has 7"):
        rs.solve_pnp(scene.object_points, scene.image_points[:7], scene.camera)


@pytest.mark.parametrize("method,n,required", [("epnp", 3, 4), ("auto", 3, 4), ("dlt", 5, 6)])
def test_too_few_points(scene, method, n, required):
    with pytest.raises(rs.InputError, match=f"{method} needs at least {required} points, got {n}"):
        rs.solve_pnp(scene.object_points[:n], scene.image_points[:n], scene.camera, method=method)


def test_collinear_points(scene):
    t = np.linspace(0, 1, 8)[:, None]
    obj = np.array([0.0, 0.0, 5.0]) + t * np.array([1.0, 0.5, 0.2])
    px = scene.camera.project(obj)
    with pytest.raises(rs.DegenerateError, match="collinear"):
        rs.solve_pnp(obj, px, scene.camera)


def test_repeated_points_are_data(scene):
    # a point seen at two keypoints, and two points at one position: every row counts, the pose stays exact
    rows = np.r_[np.arange(len(scene.object_points)), [1, 1, 4]]
    obj, px = scene.object_points[rows], scene.image_points[rows]
    for method in ("auto", "epnp", "sqpnp", "dlt", "wang-zhao"):
        pose = rs.solve_pnp(obj, px, scene.camera, method=method)
        assert rs.metrics.rotation_angle_deg(pose.R, scene.pose_true.R) < 1e-6, method
    assert len(rs.solve_pnp_all(obj, px, scene.camera)[0].residuals) == len(rows)
    batch = rs.solve_pnp_batch(np.vstack([obj, obj]), np.vstack([px, px]), [0, len(rows), 2 * len(rows)],
                               scene.camera)
    assert batch.ok.all()
    assert np.allclose(batch.pose(1).R, scene.pose_true.R, atol=1e-8)


def test_unknown_method_and_bad_options(scene):
    with pytest.raises(rs.InputError, match="unknown method 'nope'"):
        rs.solve_pnp(scene.object_points, scene.image_points, scene.camera, method="nope")
    with pytest.raises(rs.InputError, match="max_iterations"):
        rs.solve_pnp(scene.object_points, scene.image_points, scene.camera, max_iterations=0)
    with pytest.raises(rs.InputError, match="resect.Camera"):
        rs.solve_pnp(scene.object_points, scene.image_points, "pinhole")


def test_every_method_is_exact_where_it_applies():
    coplanar_only = {"rpp", "ippe"}
    for method in rs.PNP_METHODS:
        for coplanar in (False, True):
            if method in coplanar_only and not coplanar:
                continue
            s = rs.sim.wang_zhao_scene(n=8, noise_px=0.0, coplanar=coplanar, seed=21)
            pose = rs.solve_pnp(s.object_points, s.image_points, s.camera, method=method)
            er, ec = rel_errors(s.pose_true, pose)
            assert er < 1e-8 and ec < 1e-8, (method, coplanar, er, ec)


def test_coplanar_only_methods_refuse_non_coplanar_points():
    s = rs.sim.wang_zhao_scene(n=8, noise_px=0.0, seed=22)
    for method in ("rpp", "ippe"):
        with pytest.raises(rs.DegenerateError, match="coplanar object points only"):
            rs.solve_pnp(s.object_points, s.image_points, s.camera, method=method)


def test_wang_zhao_reports_its_path_and_takes_typed_options():
    s = rs.sim.wang_zhao_scene(n=6, noise_px=1.0, seed=23)
    pose = rs.solve_pnp(s.object_points, s.image_points, s.camera, method="wang-zhao")
    assert "path" in pose.stats and "iterations" in pose.stats
    paper = rs.solve_pnp(s.object_points, s.image_points, s.camera, method="wang-zhao",
                         wang_zhao=rs.WangZhaoOptions.paper())
    assert "path" in paper.stats
    with pytest.raises(rs.InputError, match="max_iterations"):
        rs.solve_pnp(s.object_points, s.image_points, s.camera, method="wang-zhao",
                     wang_zhao=rs.WangZhaoOptions(max_iterations=0))
    auto = rs.solve_pnp(s.object_points, s.image_points, s.camera)
    assert auto.stats["path"] == "fast" and auto.stats["starts"] >= 1
    flat = rs.sim.wang_zhao_scene(n=6, noise_px=1.0, coplanar=True, seed=23)
    assert rs.solve_pnp(flat.object_points, flat.image_points, flat.camera).stats["path"] == "fast"
    full = rs.solve_pnp(flat.object_points, flat.image_points, flat.camera, fast_path=False)
    assert full.stats["path"] == "full" and full.stats["starts"] >= 3


def test_ambiguity_on_a_coplanar_four_point_scene_lists_the_alternatives():
    flagged = 0
    for seed in range(40):
        s = rs.sim.wang_zhao_scene(n=4, noise_px=3.0, coplanar=True, seed=300 + seed)
        poses = rs.solve_pnp_all(s.object_points, s.image_points, s.camera, sigma_px=3.0)
        assert all(p.ambiguous == poses[0].ambiguous for p in poses)
        flagged += poses[0].ambiguous
    assert 0 < flagged < 40
    s = rs.sim.wang_zhao_scene(n=30, noise_px=0.5, seed=5)
    assert not rs.solve_pnp(s.object_points, s.image_points, s.camera, sigma_px=0.5).ambiguous


def test_p3p_returns_every_solution_including_the_truth():
    for seed in range(20):
        s = rs.sim.wang_zhao_scene(n=3, noise_px=0.0, seed=seed)
        b = s.pose_true.transform(s.object_points)
        for poses in (rs.p3p(s.object_points, b), rs.p3p(s.object_points, s.image_points, s.camera),
                      rs.p3p(s.object_points.tolist(), (b * 7.0).tolist())):
            assert 1 <= len(poses) <= 4
            errors = [np.abs(p.R - s.pose_true.R).max() + np.abs(p.t - s.pose_true.t).max() for p in poses]
            assert min(errors) < 1e-9
            assert all(p.method == "p3p" and np.allclose(p.R @ p.R.T, np.eye(3)) for p in poses)


def test_p3p_poses_read_like_every_other_pose():
    s = rs.sim.wang_zhao_scene(n=3, noise_px=0.0, seed=3)
    b = s.pose_true.transform(s.object_points)
    poses = rs.p3p(s.object_points, b)
    p = poses[0]
    assert type(p) is rs.Pose and p.R.shape == (3, 3) and p.t.shape == (3,) and p.R.flags.c_contiguous
    assert (p.cost, p.rms, p.residuals, p.stats, p.inliers, p.covariance) == (None,) * 6
    assert (p.iterations, p.converged, p.ambiguous, p.method) == (0, True, False, "p3p")
    d = p.to_dict()
    assert d["method"] == "p3p" and d["iterations"] == 0 and "covariance" not in d
    for q in (copy.copy(p), copy.deepcopy(p), pickle.loads(pickle.dumps(p))):
        assert np.array_equal(q.R, p.R) and np.array_equal(q.t, p.t) and q.method == "p3p" and q.cost is None
    p.cost = 1.5
    assert p.cost == 1.5
    with pytest.raises(AttributeError, match="no_such"):
        p.no_such  # noqa: B018
    # Views and Fortran-ordered arrays are read as they are.
    strided = np.repeat(b, 2, axis=0)[::2]
    assert not strided.flags.c_contiguous
    found = rs.p3p(np.asfortranarray(s.object_points), strided)
    assert min(np.abs(q.R - s.pose_true.R).max() for q in found) < 1e-9


def test_p3p_rejects_bad_input():
    s = rs.sim.wang_zhao_scene(n=4, noise_px=0.0, seed=1)
    with pytest.raises(rs.InputError, match="exactly 3"):
        rs.p3p(s.object_points, s.image_points, s.camera)
    obj = s.object_points[:3].copy()
    obj[1, 2] = np.nan
    with pytest.raises(rs.InputError, match=r"non-finite .* index \(1, 2\)"):
        rs.p3p(obj, s.image_points[:3], s.camera)
    with pytest.raises(rs.InputError, match="shape"):
        rs.p3p(s.object_points[:3], s.image_points[:3])
    with pytest.raises(rs.InputError, match="resect.Camera"):
        rs.p3p(s.object_points[:3], s.image_points[:3], camera="pinhole")
