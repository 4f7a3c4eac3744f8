import numpy as np
import pytest

import resect as rs
from common import random_rotation


@pytest.mark.parametrize("seed", range(20))
def test_every_rotation_form_round_trips(seed):
    rng = np.random.default_rng(seed)
    R = random_rotation(rng)
    C = rng.normal(size=3) * 100
    pose = rs.Pose.from_center(R, C)
    np.testing.assert_allclose(pose.center, C, atol=1e-10)
    np.testing.assert_allclose(rs.Pose.from_quaternion(pose.quaternion, pose.t).R, R, atol=1e-13)
    np.testing.assert_allclose(rs.Pose.from_rvec(pose.rvec, pose.t).R, R, atol=1e-12)
    back = rs.Pose.from_euler_yxz_deg(*pose.euler_yxz_deg, C)
    np.testing.assert_allclose(back.R, R, atol=1e-9)
    back = rs.Pose.from_omega_phi_kappa_deg(*pose.omega_phi_kappa_deg, C)
    np.testing.assert_allclose(back.R, R, atol=1e-9)
    np.testing.assert_allclose(rs.Pose.from_photogrammetric(pose.R_photo, C).R, R, atol=1e-15)


def test_rvec_matches_opencv_rodrigues():
    cv2 = pytest.importorskip("cv2")
    rng = np.random.default_rng(1)
    for _ in range(20):
        rvec = rng.normal(size=3)
        R_cv, _ = cv2.Rodrigues(rvec)
        np.testing.assert_allclose(rs.Pose.from_rvec(rvec, np.zeros(3)).R, R_cv, atol=1e-12)


def test_photogrammetric_collinearity_of_the_crane_paper():
    # eq. 1: x = -f X'/Z', y = -f Y'/Z' with p' = R_photo (p - p_s) equals our projection with y flipped
    rng = np.random.default_rng(3)
    R = random_rotation(rng)
    pose = rs.Pose.from_center(R, np.array([1.0, 2.0, 3.0]))
    p = pose.center + R.T @ np.array([0.3, -0.2, 5.0])
    pp = pose.R_photo @ (p - pose.center)
    x, y = -pp[0] / pp[2], -pp[1] / pp[2]
    pc = pose.transform(p)[0]
    assert np.allclose([x, y], [pc[0] / pc[2], -pc[1] / pc[2]], atol=1e-12)


def test_compose_inverse_transform():
    rng = np.random.default_rng(5)
    a = rs.Pose(random_rotation(rng), rng.normal(size=3))
    b = rs.Pose(random_rotation(rng), rng.normal(size=3))
    x = rng.normal(size=(7, 3))
    np.testing.assert_allclose(a.compose(b).transform(x), a.transform(b.transform(x)), atol=1e-12)
    np.testing.assert_allclose(a.inverse().transform(a.transform(x)), x, atol=1e-12)


def test_to_dict_is_json_ready():
    import json

    pose = rs.Pose.from_euler_yxz_deg(10, 20, 30, [1, 2, 3])
    d = json.loads(json.dumps(pose.to_dict()))
    np.testing.assert_allclose(d["euler_yxz_deg"], [10, 20, 30], atol=1e-9)
    np.testing.assert_allclose(d["center"], [1, 2, 3], atol=1e-12)


def test_bad_rotation_and_shapes_raise_input_error():
    with pytest.raises(rs.InputError, match="not a rotation"):
        rs.Pose(np.eye(3) * 2, np.zeros(3))
    with pytest.raises(rs.InputError, match=r"shape \(2, 2\)"):
        rs.Pose(np.eye(2), np.zeros(3))
    with pytest.raises(rs.InputError, match="non-finite"):
        rs.Pose(np.eye(3), [0, np.nan, 0])
    assert issubclass(rs.InputError, rs.ResectError) and issubclass(rs.ResectError, ValueError)
