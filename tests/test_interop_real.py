"""The pycolmap and PoseLib conversions against the packages themselves (pycolmap 4.2.1, poselib 2.0.5, pinned in
requirements-dev.txt): poses both ways, each camera model's projection over the whole image against the package's
own, COLMAP's poses of a real model read by pycolmap and by ``resect.io.read_colmap``, and a pose PoseLib solves
against resect's. Each half is skipped where its package is not installed (tests/test_interop.py checks the
conversions on stand-ins of the packages' layout)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import resect as rs

MODEL = Path(__file__).parent / "data" / "colmap-boxes"

Q_WXYZ = np.array([0.7, -0.3, 0.5, 0.41])
Q_WXYZ = Q_WXYZ / np.linalg.norm(Q_WXYZ)
T = np.array([0.4, -1.2, 5.0])

WIDTH, HEIGHT = 640, 480

#: The camera models checked here, with parameters in COLMAP's order (pixel origin at the corner, as COLMAP has
#: it): distortions strong enough to move the image's corners by several pixels, every coefficient non-zero.
MODELS: dict[str, list[float]] = {
    "SIMPLE_PINHOLE": [800.0, 320.5, 240.5],
    "PINHOLE": [800.0, 780.0, 321.25, 239.75],
    "SIMPLE_RADIAL": [800.0, 320.5, 240.5, -0.05],
    "RADIAL": [800.0, 320.5, 240.5, -0.05, 0.01],
    "OPENCV": [800.0, 780.0, 321.25, 239.75, -0.05, 0.01, 0.001, -0.002],
    "FULL_OPENCV": [800.0, 780.0, 321.25, 239.75, -0.05, 0.01, 0.001, -0.002, 0.003, 0.01, -0.004, 0.002],
    "OPENCV_FISHEYE": [400.0, 390.0, 321.25, 239.75, 0.02, -0.01, 0.003, -0.001],
}
MODEL_NAMES = ["SIMPLE_PINHOLE", "PINHOLE", "SIMPLE_RADIAL", "RADIAL", "OPENCV", "FULL_OPENCV", "OPENCV_FISHEYE"]


def _pycolmap():
    return pytest.importorskip("pycolmap", reason="pycolmap is not installed (pinned in requirements-dev.txt)")


def _poselib():
    return pytest.importorskip("poselib", reason="poselib is not installed (pinned in requirements-dev.txt)")


def _same(a: rs.Pose, b: rs.Pose, tol: float = 1e-12) -> None:
    np.testing.assert_allclose(a.R, b.R, rtol=0, atol=tol)
    np.testing.assert_allclose(a.t, b.t, rtol=0, atol=tol)


def _poses(rng: np.random.Generator, n: int = 20) -> list[tuple[np.ndarray, np.ndarray]]:
    """(q_wxyz, t) pairs: the fixed one, rotations near identity and near 180 degrees, and random ones (q and -q)."""
    out = [(Q_WXYZ, T), (np.array([1.0, 0, 0, 0]), np.zeros(3)), (np.array([1e-9, 1.0, 0, 0]), T),
           (np.array([0.0, 0.0, 0.0, 1.0]), -T)]
    for _ in range(n):
        q = rng.normal(size=4)
        out.append((q / np.linalg.norm(q), rng.normal(0.0, 10.0, 3)))
    return [(q / np.linalg.norm(q), t) for q, t in out]


def _homogeneous(x: np.ndarray) -> np.ndarray:
    """(x, y, 1) of a normalized image point (2,) or of a ray (3,)."""
    x = np.ravel(x)
    return np.array([x[0], x[1], 1.0]) if x.size == 2 else x / x[2]


def _grid_points(camera_px_to_ray, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixels on a grid covering the whole image, borders and corners included (COLMAP's pixel coordinates), and
    camera-frame points on the rays of those pixels at depths from 0.5 to 20."""
    u, v = np.meshgrid(np.linspace(0.0, width, 17), np.linspace(0.0, height, 13))
    px = np.column_stack([u.ravel(), v.ravel()])
    rays = np.array([_homogeneous(camera_px_to_ray(p)) for p in px])
    depths = np.geomspace(0.5, 20.0, len(px))
    return px, rays / rays[:, 2:] * depths[:, None]


# --- pycolmap: poses ----------------------------------------------------------------------------------------------

def test_pycolmap_rigid3d_round_trips() -> None:
    pycolmap = _pycolmap()
    for q, t in _poses(np.random.default_rng(0)):
        rigid = pycolmap.Rigid3d(pycolmap.Rotation3d(q[[1, 2, 3, 0]]), t)
        pose = rs.Pose.from_pycolmap(rigid)
        matrix = rigid.matrix()
        np.testing.assert_allclose(pose.R, matrix[:, :3], rtol=0, atol=1e-12)
        np.testing.assert_allclose(pose.t, matrix[:, 3], rtol=0, atol=1e-12)
        _same(pose, rs.Pose.from_colmap(q, t))
        back = pose.to_pycolmap()
        assert isinstance(back, pycolmap.Rigid3d)
        np.testing.assert_allclose(back.matrix(), np.column_stack([pose.R, pose.t]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(back.matrix(), matrix, rtol=0, atol=1e-12)
        _same(rs.Pose.from_pycolmap(back), pose)
        # pycolmap transforms points as resect does
        x = np.array([0.3, -2.0, 7.5])
        np.testing.assert_allclose(rigid * x, pose.transform(x[None])[0], rtol=0, atol=1e-11)
        np.testing.assert_allclose(rigid.inverse().matrix(), np.column_stack([pose.R.T, pose.center]),
                                   rtol=0, atol=1e-11)


def test_to_pycolmap_gives_pycolmaps_quaternion_scalar_last() -> None:
    pycolmap = _pycolmap()
    pose = rs.Pose.from_colmap(Q_WXYZ, T)
    rigid = pose.to_pycolmap()
    np.testing.assert_allclose(rigid.rotation.quat, pose.quaternion[[1, 2, 3, 0]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(rigid.rotation.matrix(), pose.R, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(rigid.translation, pose.t)
    # a pose a solver found (not built from a quaternion) too
    cam = rs.Camera.pinhole(800, 800, 319.5, 239.5, 640, 480)
    pts = np.random.default_rng(3).uniform(-1.0, 1.0, (12, 3))
    solved = rs.solve_pnp(pts, cam.project(pose.transform(pts)), cam)
    np.testing.assert_allclose(solved.to_pycolmap().matrix(), np.column_stack([solved.R, solved.t]),
                               rtol=0, atol=1e-12)
    assert isinstance(rigid, pycolmap.Rigid3d)


# --- pycolmap: cameras --------------------------------------------------------------------------------------------

def _pycolmap_camera(pycolmap, name: str):
    camera = pycolmap.Camera(model=name, width=WIDTH, height=HEIGHT, params=MODELS[name])
    assert camera.model.name == name and camera.verify_params()
    return camera


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_camera_from_pycolmap_projects_like_pycolmap(name: str) -> None:
    pycolmap = _pycolmap()
    theirs = _pycolmap_camera(pycolmap, name)
    px, points = _grid_points(theirs.cam_from_img, WIDTH, HEIGHT)
    expected = theirs.img_from_cam(points)
    np.testing.assert_allclose(expected, px, rtol=0, atol=1e-6)  # the grid does cover the image
    corner = rs.Camera.from_pycolmap(theirs, pixel_origin="corner")
    assert (corner.width, corner.height) == (WIDTH, HEIGHT)
    np.testing.assert_allclose(corner.project(points), expected - 0.5, rtol=0, atol=1e-9)
    center = rs.Camera.from_pycolmap(theirs, pixel_origin="center")
    np.testing.assert_allclose(center.project(points), expected, rtol=0, atol=1e-9)
    # and back: resect's rays of pycolmap's pixels
    rays = corner.unproject(expected - 0.5)
    np.testing.assert_allclose(rays, points / np.linalg.norm(points, axis=1, keepdims=True), rtol=0, atol=1e-9)


def test_camera_from_pycolmap_of_create_from_model_name() -> None:
    pycolmap = _pycolmap()
    for name in MODEL_NAMES:
        theirs = pycolmap.Camera.create_from_model_name(1, name, 700.0, WIDTH, HEIGHT)
        ours = rs.Camera.from_pycolmap(theirs, pixel_origin="corner")
        _, points = _grid_points(theirs.cam_from_img, WIDTH, HEIGHT)
        np.testing.assert_allclose(ours.project(points), theirs.img_from_cam(points) - 0.5, rtol=0, atol=1e-9)


# --- pycolmap: a real reconstruction ------------------------------------------------------------------------------

def test_reconstruction_read_by_pycolmap_and_by_read_colmap() -> None:
    pycolmap = _pycolmap()
    rec = pycolmap.Reconstruction(str(MODEL))
    ours = rs.io.read_colmap(MODEL)
    assert [i.image_id for i in ours] == sorted(rec.reg_image_ids()) and len(ours) == 14
    for image in ours:
        theirs = rec.images[image.image_id]
        assert theirs.name == image.name and theirs.camera_id == image.camera_id
        rigid = theirs.cam_from_world()
        _same(rs.Pose.from_pycolmap(rigid), image.pose)
        # pycolmap keeps the file's quaternion as it is, of norm 1 to the 6 digits images.txt gives (its matrix()
        # then is a rotation to about 1e-7); resect normalizes it: the same rotation as pycolmap's of the unit
        # quaternion
        quat = np.asarray(rigid.rotation.quat)
        assert abs(np.linalg.norm(quat) - 1.0) < 1e-6
        unit = pycolmap.Rotation3d(quat / np.linalg.norm(quat))
        np.testing.assert_allclose(unit.matrix(), image.pose.R, rtol=0, atol=1e-12)
        np.testing.assert_allclose(rigid.rotation.matrix(), image.pose.R, rtol=0, atol=2e-6)
        np.testing.assert_array_equal(rigid.translation, image.pose.t)
        np.testing.assert_allclose(image.pose.to_pycolmap().matrix(), np.column_stack([image.pose.R, image.pose.t]),
                                   rtol=0, atol=1e-12)
        np.testing.assert_allclose(theirs.projection_center(), image.pose.center, rtol=0, atol=1e-5)
        camera = rec.cameras[theirs.camera_id]
        from_pycolmap = rs.Camera.from_pycolmap(camera, pixel_origin="corner")
        assert from_pycolmap.model == image.camera.model
        np.testing.assert_array_equal(from_pycolmap.params, image.camera.params)
        # the correspondences: pycolmap's keypoints with a 3D point, moved to resect's pixel origin
        seen = [p for p in theirs.points2D if p.has_point3D()]
        np.testing.assert_array_equal(np.array([p.xy for p in seen]) - 0.5, image.image_points)
        np.testing.assert_array_equal(np.array([rec.points3D[p.point3D_id].xyz for p in seen]), image.object_points)
        # pycolmap's projection of the 3D points and resect's, with the half-pixel shift
        projected = camera.img_from_cam(image.pose.transform(image.object_points))
        np.testing.assert_allclose(image.camera.project(image.pose.transform(image.object_points)),
                                   projected - 0.5, rtol=0, atol=1e-9)


# --- PoseLib ------------------------------------------------------------------------------------------------------

def test_poselib_camera_pose_round_trips() -> None:
    poselib = _poselib()
    for q, t in _poses(np.random.default_rng(1)):
        theirs = poselib.CameraPose()
        theirs.q, theirs.t = q, t
        pose = rs.Pose.from_poselib(theirs)
        np.testing.assert_allclose(pose.R, theirs.R, rtol=0, atol=1e-12)
        np.testing.assert_allclose(pose.t, np.ravel(theirs.t), rtol=0, atol=1e-12)
        np.testing.assert_allclose(pose.center, np.ravel(theirs.center()), rtol=0, atol=1e-11)
        back = pose.to_poselib()
        assert isinstance(back, poselib.CameraPose)
        np.testing.assert_allclose(back.R, theirs.R, rtol=0, atol=1e-12)
        np.testing.assert_allclose(back.Rt, np.column_stack([pose.R, pose.t]), rtol=0, atol=1e-12)
        _same(rs.Pose.from_poselib(back), pose)


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_camera_from_poselib_projects_like_poselib(name: str) -> None:
    poselib = _poselib()
    theirs = poselib.Camera(name, MODELS[name], WIDTH, HEIGHT)
    assert theirs.model_name() == name
    ours = rs.Camera.from_poselib(theirs, pixel_origin="center")
    assert (ours.width, ours.height) == (WIDTH, HEIGHT)

    px, points = _grid_points(lambda p: theirs.unproject(np.atleast_2d(p)), WIDTH, HEIGHT)
    expected = theirs.project(points[:, :2] / points[:, 2:])
    np.testing.assert_allclose(expected, px, rtol=0, atol=1e-6)
    np.testing.assert_allclose(ours.project(points), expected, rtol=0, atol=1e-9)
    from_dict = rs.Camera.from_poselib({"model": name, "width": WIDTH, "height": HEIGHT, "params": MODELS[name]},
                                       pixel_origin="center")
    np.testing.assert_array_equal(from_dict.params, ours.params)
    # COLMAP's calibration given to PoseLib as it is: resect's "corner" camera is the same half a pixel over
    corner = rs.Camera.from_poselib(theirs, pixel_origin="corner")
    np.testing.assert_allclose(corner.project(points), expected - 0.5, rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_poselib_estimate_absolute_pose_equals_solve_pnp(name: str) -> None:
    poselib = _poselib()
    rng = np.random.default_rng(4)
    truth = rs.Pose.from_colmap(Q_WXYZ, T)
    theirs_cam = poselib.Camera(name, MODELS[name], WIDTH, HEIGHT)
    # points in front of the camera whose pixels fall inside the image
    cam_pts = np.column_stack([rng.uniform(-0.35, 0.35, (60, 2)), np.ones(60)]) * rng.uniform(3.0, 8.0, (60, 1))
    pts = truth.inverse().transform(cam_pts)
    px = theirs_cam.project(cam_pts[:, :2] / cam_pts[:, 2:])
    camera = {"model": name, "width": WIDTH, "height": HEIGHT, "params": MODELS[name]}
    pl_pose, info = poselib.estimate_absolute_pose(px, pts, camera, {"max_reproj_error": 2.0},
                                                   {"loss_type": "TRIVIAL"})
    assert all(info["inliers"])
    converted = rs.Pose.from_poselib(pl_pose)
    ours = rs.solve_pnp(pts, px, rs.Camera.from_poselib(theirs_cam, pixel_origin="center"))
    _same(converted, truth, 1e-8)
    _same(ours, truth, 1e-9)
    _same(converted, ours, 1e-8)


def test_from_pycolmap_says_what_to_pass_for_an_image() -> None:
    pycolmap = _pycolmap()
    image = pycolmap.Reconstruction(str(MODEL)).images[1]
    with pytest.raises(rs.InputError, match=r"cam_from_world is a method: call it") as info:
        rs.Pose.from_pycolmap(image.cam_from_world)  # the attribute it was before pycolmap 3.12
    assert info.value.argument == "rigid3d"
    with pytest.raises(rs.InputError, match=r"got Image; pass the image's pose, image.cam_from_world\(\)"):
        rs.Pose.from_pycolmap(image)
    _same(rs.Pose.from_pycolmap(image.cam_from_world()), rs.io.read_colmap(MODEL)[0].pose)
