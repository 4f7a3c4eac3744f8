"""Every camera model against its reference implementation: OpenCV's 12- and 14-coefficient models against
cv2.projectPoints and cv2.undistortPoints; every COLMAP model resect has against pycolmap's projection (the
pixel of each of resect's bearings, over the whole image); PoseLib's DIVISION against poselib where it has the
model. Then round trips over the image and poses through every model with the solvers and RANSAC."""

import numpy as np
import pytest

import resect as rs
from common import random_rotation, rotation_error_rad

W, H = 1280, 960


def grid(w=W, h=H, n=41):
    """n x n pixels from corner to corner of the image, the outer pixel corners included."""
    u, v = np.meshgrid(np.linspace(-0.5, w - 0.5, n), np.linspace(-0.5, h - 0.5, n))
    return np.column_stack([u.ravel(), v.ravel()])


# ---- OpenCV's thin prism and tilted models ------------------------------------------------------------------

K = np.array([[1000.0, 0.0, 640.3], [0.0, 1004.0, 480.7], [0.0, 0.0, 1.0]])
OPENCV_DIST = {
    "thin prism (12)": [-0.25, 0.06, 8e-4, -4e-4, 2e-3, 0.01, -0.002, 3e-4, 1.5e-3, -4e-4, -1e-3, 2e-4],
    "tilted (14)": [-0.25, 0.06, 8e-4, -4e-4, 2e-3, 0.01, -0.002, 3e-4, 1.5e-3, -4e-4, -1e-3, 2e-4, 0.02, -0.015],
    "tilt only (14)": [0.0] * 12 + [0.05, 0.03],
}


@pytest.mark.parametrize("name", OPENCV_DIST)
def test_opencv_12_and_14_coefficients_match_cv2_over_the_image(name):
    cv2 = pytest.importorskip("cv2", reason="OpenCV is the reference of its own model")
    dist = np.array(OPENCV_DIST[name])
    cam = rs.Camera.opencv(K, dist.reshape(1, -1), W, H)  # (1, n) as cv2.calibrateCamera returns it
    assert cam.params[5:].tolist() == (dist.tolist() + [0.0] * 14)[:14]
    px = grid()
    bearings = cam.unproject(px)
    points = bearings * np.random.default_rng(3).uniform(0.5, 30.0, (len(px), 1))
    ref, _ = cv2.projectPoints(points, np.zeros(3), np.zeros(3), K, dist)
    assert np.max(np.abs(ref.reshape(-1, 2) - px)) < 1e-9  # OpenCV images resect's bearing at the pixel
    assert np.max(np.abs(cam.project(points) - ref.reshape(-1, 2))) < 1e-9
    # and OpenCV's own undistortion, iterated to convergence, finds the same normalized points
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 1000, 1e-15)
    undistorted = cv2.undistortPoints(px.reshape(-1, 1, 2), K, dist, criteria=criteria).reshape(-1, 2)
    ours = bearings[:, :2] / bearings[:, 2:]
    assert np.max(np.abs(ours - undistorted)) * K[0, 0] < 1e-6


@pytest.mark.parametrize("name", OPENCV_DIST)
def test_opencv_12_and_14_round_trip_over_the_image(name):
    cam = rs.Camera.opencv(K, OPENCV_DIST[name], W, H)
    px = grid(n=61)
    assert np.max(np.abs(cam.project(cam.unproject(px)) - px)) < 1e-10


def test_opencv_refuses_other_coefficient_counts_naming_dist():
    for count in (3, 6, 7, 9, 13, 15):
        with pytest.raises(rs.InputError, match="dist has .* expected none, 4, 5, 8, 12 or 14") as info:
            rs.Camera.opencv(K, [0.01] * count)
        assert info.value.argument == "dist"


# ---- COLMAP's models against pycolmap -------------------------------------------------------------------

#: A realistic calibration of every COLMAP model resect has, in COLMAP's order and pixel convention, for a
#: 1280 x 960 image.
COLMAP_CAMERAS = {
    "SIMPLE_PINHOLE": [1000.0, 640.0, 480.0],
    "PINHOLE": [1000.0, 1003.0, 640.2, 479.7],
    "SIMPLE_RADIAL": [1000.0, 640.0, 480.0, -0.1],
    "RADIAL": [1000.0, 640.0, 480.0, -0.12, 0.03],
    "OPENCV": [1000.0, 1002.0, 640.0, 480.0, -0.2, 0.05, 1e-3, -5e-4],
    "FULL_OPENCV": [900.0, 901.0, 641.0, 479.0, 0.9, -0.1, 4e-4, -3e-4, 0.002, 1.2, 0.05, 0.001],
    "OPENCV_FISHEYE": [420.0, 421.0, 640.0, 480.0, 0.05, -0.01, 0.002, -0.0005],
    "SIMPLE_RADIAL_FISHEYE": [430.0, 640.0, 480.0, 0.04],
    "RADIAL_FISHEYE": [430.0, 640.0, 480.0, 0.04, -0.006],
    "SIMPLE_FISHEYE": [450.0, 640.0, 480.0],
    "FISHEYE": [450.0, 451.0, 640.0, 480.0],
    "FOV": [650.0, 652.0, 640.0, 480.0, 0.93],
    "SIMPLE_DIVISION": [800.0, 640.0, 480.0, -0.22],
    "DIVISION": [800.0, 802.0, 640.0, 480.0, 0.08],
    "THIN_PRISM_FISHEYE": [430.0, 431.0, 640.0, 480.0, 0.04, -0.006, 3e-4, -2e-4, 5e-4, -5e-5, 4e-4, -3e-4],
    "EUCM": [600.0, 601.0, 640.0, 480.0, 0.63, 1.04],
    "RAD_TAN_THIN_PRISM_FISHEYE": [480.0, 481.0, 640.0, 480.0, 0.03, -0.006, 0.001, -1e-4, 1e-5, -1e-6, 3e-4,
                                   -2e-4, 1e-3, -2e-4, -5e-4, 1e-4],
}


def test_every_colmap_model_resect_has_is_covered():
    assert set(COLMAP_CAMERAS) == set(rs.Camera.COLMAP_MODELS)


def pycolmap_camera(pycolmap, name):
    cam = pycolmap.Camera.create_from_model_name(1, name, 1.0, W, H)
    cam.params = COLMAP_CAMERAS[name]
    return cam


def reference_pixels(name, cam):
    """The pixels of the grid whose bearings lie in front of the camera; for FOV also away from the centre, where
    COLMAP evaluates the model through a series (r² < 1e-4) instead of its formula."""
    px = grid()
    b = cam.unproject(px)
    keep = b[:, 2] > 1e-3
    if name == "FOV":
        keep &= np.sum((b[:, :2] / b[:, 2:]) ** 2, axis=1) >= 1e-4
    return px[keep], b[keep]


@pytest.mark.parametrize("name", COLMAP_CAMERAS)
def test_colmap_models_project_as_pycolmap_over_the_image(name):
    pycolmap = pytest.importorskip("pycolmap", reason="pycolmap is the reference of COLMAP's models")
    if name not in pycolmap.CameraModelId.__members__:
        pytest.skip(f"this pycolmap has no {name}")
    ref = pycolmap_camera(pycolmap, name)
    cam = rs.Camera.from_pycolmap(ref, pixel_origin="corner")
    assert cam.to_colmap()[0] in rs.Camera.COLMAP_MODELS
    px, bearings = reference_pixels(name, cam)
    assert len(px) > 0.5 * 41 * 41
    points = bearings * np.random.default_rng(5).uniform(0.5, 30.0, (len(px), 1))
    theirs = np.asarray(ref.img_from_cam(points)) - 0.5  # COLMAP's pixel origin is the corner
    # COLMAP images resect's bearing of every pixel at that pixel, and resect projects like COLMAP
    assert np.max(np.abs(theirs - px)) < 1e-9, name
    assert np.max(np.abs(cam.project(points) - theirs)) < 1e-9, name
    # with the centre convention the parameters are used as they are, and so are COLMAP's pixels
    same = rs.Camera.from_pycolmap(ref, pixel_origin="center")
    assert np.max(np.abs(same.project(points) - (theirs + 0.5))) < 1e-9, name


@pytest.mark.parametrize("name", COLMAP_CAMERAS)
def test_colmap_models_round_trip_over_the_image(name):
    cam = rs.Camera.colmap(name, COLMAP_CAMERAS[name], W, H, pixel_origin="corner")
    px = grid(n=61)
    bearings = cam.unproject(px)
    assert np.allclose(np.linalg.norm(bearings, axis=1), 1.0, rtol=0, atol=1e-14)
    assert np.max(np.abs(cam.project(bearings * 3.0) - px)) < 1e-10, name


def test_division_matches_poselib():
    poselib = pytest.importorskip("poselib", reason="PoseLib is the reference of its DIVISION model")
    params = [800.0, 802.0, 640.0, 480.0, -0.22]
    ref = poselib.Camera("DIVISION", params, W, H)
    if ref.model_name() != "DIVISION":
        pytest.skip(f"poselib {getattr(poselib, '__version__', '')} has no DIVISION model")
    cam = rs.Camera.from_poselib(ref, pixel_origin="center")
    px = grid()
    bearings = cam.unproject(px)
    theirs = np.array([ref.project(b) for b in bearings])
    assert np.max(np.abs(theirs - px)) < 1e-9


def test_the_division_model_is_poselibs_formula():
    """PoseLib's DIVISION unprojects a pixel to (x, y, 1 + k r²) normalized (x, y its normalized coordinates) and
    projects by the quadratic's root 2 / (z + sqrt(z² - 4 k ρ²)): the formula, checked where poselib lacks it."""
    fx, fy, cx, cy, k = 800.0, 802.0, 640.0, 480.0, -0.22
    cam = rs.Camera.from_poselib({"model": "DIVISION", "params": [fx, fy, cx, cy, k], "width": W, "height": H},
                                 pixel_origin="center")
    px = grid()
    x, y = (px[:, 0] - cx) / fx, (px[:, 1] - cy) / fy
    ray = np.column_stack([x, y, 1.0 + k * (x * x + y * y)])
    np.testing.assert_allclose(cam.unproject(px), ray / np.linalg.norm(ray, axis=1)[:, None], rtol=0, atol=1e-15)
    rho, z = np.hypot(ray[:, 0], ray[:, 1]), ray[:, 2]
    r = 2.0 / (z + np.sqrt(z * z - 4.0 * k * rho * rho))
    np.testing.assert_allclose(cam.project(ray), np.column_stack([fx * r * ray[:, 0] + cx, fy * r * ray[:, 1] + cy]),
                               rtol=0, atol=1e-9)


# ---- every model through the solvers --------------------------------------------------------------------

def every_model_camera():
    yield "opencv tilted", rs.Camera.opencv(K, OPENCV_DIST["tilted (14)"], W, H)
    for name, params in COLMAP_CAMERAS.items():
        yield name, rs.Camera.colmap(name, params, W, H, pixel_origin="corner")


def scene_through(cam, n, seed):
    """n world points whose pixels cover the image, and the true pose."""
    rng = np.random.default_rng(seed)
    px = rng.uniform([0.0, 0.0], [W - 1.0, H - 1.0], (n, 2))
    b = cam.unproject(px)
    points_cam = b * rng.uniform(4.0, 12.0, (n, 1))
    R, t = random_rotation(rng), rng.normal(0.0, 2.0, 3)
    world = (points_cam - t) @ R  # R^T (p - t)
    return world, px, rs.Pose(R, t)


@pytest.mark.parametrize("name,cam", list(every_model_camera()))
def test_every_model_serves_the_solvers_and_ransac(name, cam):
    world, px, truth = scene_through(cam, 40, seed=11)
    for method in ("auto", "epnp", "sqpnp", "dlt", "wang-zhao"):
        pose = rs.solve_pnp(world, px, cam, method=method)
        assert rotation_error_rad(truth, pose) < 1e-8, (name, method)
        assert pose.rms < 1e-6, (name, method)
    rng = np.random.default_rng(12)
    noisy = px.copy()
    outliers = rng.choice(len(px), 10, replace=False)
    noisy[outliers] = rng.uniform([0.0, 0.0], [W - 1.0, H - 1.0], (10, 2))
    pose = rs.ransac_pnp(world, noisy, cam, threshold_px=2.0)
    assert rotation_error_rad(truth, pose) < 1e-8, name
    assert not np.any(np.asarray(pose.inliers)[outliers]) if pose.inliers is not None else True
