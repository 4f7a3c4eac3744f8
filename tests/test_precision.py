"""Pose precision, priors and forward intersection through the Python API."""

import numpy as np
import pytest

import resect as rs
from common import crane as _crane


def test_solve_pnp_reports_its_covariance_and_where_sigma_comes_from():
    p = _crane()
    given = rs.solve_pnp(p.object_points, p.image_points, p.camera, sigma_px=0.5)
    assert given.covariance.shape == (6, 6)
    assert given.stats["sigma_source"] == "given" and given.stats["sigma"] == 0.5
    assert given.stats["redundancy"] == 2 * len(p.object_points) - 6
    post = rs.solve_pnp(p.object_points, p.image_points, p.camera)
    assert post.stats["sigma_source"] == "a-posteriori"
    ratio = post.stats["sigma"] / 0.5
    np.testing.assert_allclose(post.std_center, given.std_center * ratio, rtol=1e-9)
    np.testing.assert_allclose(post.std_angles_deg, given.std_angles_deg * ratio, rtol=1e-6)
    assert np.all(given.std_center > 0) and np.all(given.std_opk_deg > 0)
    d = given.to_dict()
    assert len(d["std_angles_deg"]) == 3 and len(d["covariance"]) == 6


def test_ransac_and_gpnp_carry_covariances():
    s = rs.sim.wang_zhao_scene(30, 1.0, seed=3)
    pose = rs.ransac_pnp(s.object_points, s.image_points, s.camera, seed=1, sigma_px=1.0)
    assert pose.covariance.shape == (6, 6) and pose.stats["sigma_source"] == "given"
    assert pose.stats["redundancy"] == 2 * int(pose.inliers.sum()) - 6
    g = rs.sim.chen_chang_scene(40, 50.0, 0.5, seed=4)
    gp = rs.solve_gpnp(g.object_points, g.rays)
    assert gp.stats["sigma_source"] == "a-posteriori" and gp.std_center.shape == (3,)
    gg = rs.solve_gpnp(g.object_points, g.rays, sigma_rad=1e-3)
    assert gg.stats["sigma_source"] == "given"


def test_pose_prior_is_typed_and_validated():
    prior = rs.PosePrior(center=[1.0, 2.0, 3.0], center_sigma=0.5, gravity=[0, 1, 0], gravity_sigma_deg=1.0)
    assert prior.center == [1.0, 2.0, 3.0] and prior.gravity_world == [0.0, 0.0, -1.0]
    with pytest.raises(rs.InputError):
        rs.PosePrior(center=[1.0, 2.0, 3.0])
    with pytest.raises(rs.InputError):
        rs.PosePrior(center=[1.0, 2.0, 3.0], center_sigma=-1.0)
    with pytest.raises(rs.InputError):
        rs.PosePrior(attitude=np.eye(3) * 2, attitude_sigma_deg=1.0)
    p = _crane()
    with pytest.raises(rs.InputError):
        rs.solve_pnp(p.object_points, p.image_points, p.camera, prior={"center": [0, 0, 0]})


@pytest.mark.parametrize("make", [rs.PosePrior, rs._resect.PosePrior], ids=["python", "core"])
def test_gravity_world_without_gravity_names_the_missing_gravity(make):
    with pytest.raises(rs.InputError, match=r"^gravity_world needs gravity \(the same direction in the camera "
                                            r"frame\): gravity is missing$") as err:
        make(gravity_world=[0, 0, 1])
    assert err.value.argument == "gravity"
    with pytest.raises(rs.InputError, match="gravity is missing"):
        make(center=[1.0, 2.0, 3.0], center_sigma=0.5, gravity_world=[0, 0, 1])


def test_a_centre_prior_pulls_the_pose_and_tightens_it():
    p = _crane("coplanar")
    free = rs.solve_pnp(p.object_points, p.image_points, p.camera, sigma_px=0.5)
    prior = rs.PosePrior(center=p.pose_true.center, center_sigma=10.0)
    held = rs.solve_pnp(p.object_points, p.image_points, p.camera, sigma_px=0.5, prior=prior)
    assert np.linalg.norm(held.center - p.pose_true.center) < np.linalg.norm(free.center - p.pose_true.center)
    assert np.all(held.std_center < free.std_center) and np.all(held.std_center <= 10.0 * 1.0001)
    assert held.stats["redundancy"] == free.stats["redundancy"] + 3


def test_intersect_from_three_crane_stations():
    cam = rs.Camera.crane_paper()
    target = np.array([12000.0, 3000.0, 15000.0])
    poses = []
    for c in ([40000.0, -40000.0, 2000.0], [-15000.0, -45000.0, 1500.0], [10000.0, 50000.0, 3000.0]):
        z = (target - c) / np.linalg.norm(target - c)
        x = np.cross(z, [0.0, 0.0, 1.0])
        x /= np.linalg.norm(x)
        poses.append(rs.Pose.from_center(np.vstack([x, np.cross(z, x), z]), c))
    obs = [{"T1": cam.project(pz.transform(target[None]))[0], "lonely": [1.0, 2.0]} for pz in poses[:1]]
    obs += [{"T1": cam.project(pz.transform(target[None]))[0]} for pz in poses[1:]]
    pts = rs.intersect(poses, cam, obs, sigma_px=0.5)
    assert set(pts) == {"T1"}
    t1 = pts["T1"]
    np.testing.assert_allclose(t1.point, target, rtol=1e-9)
    assert t1.images == (0, 1, 2) and t1.redundancy == 3 and not t1.outlier.any()
    assert np.all(t1.std > 0) and t1.residuals.shape == (3, 2)
    with pytest.raises(rs.InputError):
        rs.intersect(poses, cam, obs[:2])


def test_intersect_rays_of_a_generalized_device_and_attitude_priors_from_lists():
    target = np.array([0.3, -0.2, 5.0])
    devices = [rs.Pose(np.eye(3), np.zeros(3)),
               rs.Pose(rs._resect.matrix_from_rvec(np.array([0.0, 0.3, 0.0])), [-1.5, 0.0, 0.2])]
    origin = np.array([0.2, 0.1, 0.0])
    obs = [{"P": np.concatenate([origin, d.transform(target[None])[0] - origin])} for d in devices]
    p = rs.intersect(devices, None, obs, sigma_rad=1e-4)["P"]
    np.testing.assert_allclose(p.point, target, atol=1e-9)
    prior = rs.PosePrior(attitude=np.eye(3).tolist(), attitude_sigma_deg=2.0)
    assert prior.attitude.shape == (3, 3)
    with pytest.raises(rs.InputError):
        rs.PosePrior(attitude=[[1.0, 0.0], [0.0, 1.0]], attitude_sigma_deg=2.0)
