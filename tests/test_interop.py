"""Poses and cameras to and from COLMAP, pycolmap and PoseLib.

pycolmap's layout, as its bindings define it (``pycolmap/geometry``): ``Rotation3d(xyzw)`` with the property ``quat``
(Eigen's coefficients, x, y, z, w) and ``matrix()``; ``Rigid3d(rotation, translation)`` with the attributes
``rotation`` (a Rotation3d) and ``translation`` (3,), cam_from_world for ``image.cam_from_world``; ``Camera`` with
``model`` (a ``CameraModelId`` whose ``name`` is COLMAP's model name), ``width``, ``height``, ``params``. The
stand-ins below have that layout, so the conversions are tested without pycolmap; tests/test_interop_real.py checks
them against pycolmap and PoseLib themselves.
"""

from __future__ import annotations

import sys
import types
from dataclasses import dataclass

import numpy as np
import pytest

import resect as rs

try:
    import poselib
except ImportError:  # the PoseLib tests are skipped
    poselib = None

needs_poselib = pytest.mark.skipif(poselib is None, reason="the PoseLib conversions are checked against PoseLib")

Q_WXYZ = np.array([0.7, -0.3, 0.5, 0.41])
Q_WXYZ = Q_WXYZ / np.linalg.norm(Q_WXYZ)
T = np.array([0.4, -1.2, 5.0])


@dataclass
class StandInRotation3d:
    quat: np.ndarray  # x, y, z, w

    def matrix(self) -> np.ndarray:
        x, y, z, w = self.quat
        return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


@dataclass
class StandInRigid3d:
    rotation: StandInRotation3d
    translation: np.ndarray


@dataclass
class StandInModelId:
    name: str


@dataclass
class StandInCamera:
    model: StandInModelId
    width: int
    height: int
    params: np.ndarray


def _same(a: rs.Pose, b: rs.Pose, tol: float = 1e-12) -> None:
    np.testing.assert_allclose(a.R, b.R, atol=tol)
    np.testing.assert_allclose(a.t, b.t, atol=tol)


# --- COLMAP -------------------------------------------------------------------------------------------------------

def test_colmap_qvec_tvec_both_ways() -> None:
    pose = rs.Pose.from_colmap(Q_WXYZ, T)
    _same(pose, rs.Pose.from_quaternion(Q_WXYZ, T))
    qvec, tvec = pose.to_colmap()
    np.testing.assert_allclose(qvec, Q_WXYZ, atol=1e-15)
    np.testing.assert_array_equal(tvec, T)
    _same(rs.Pose.from_colmap(-Q_WXYZ, T), pose)  # q and -q: one rotation; to_colmap gives w >= 0
    assert rs.Pose.from_colmap(-Q_WXYZ, T).to_colmap()[0][0] > 0
    # 90 deg about z, scalar first: x_cam = -y_world
    quarter = rs.Pose.from_colmap([np.sqrt(0.5), 0, 0, np.sqrt(0.5)], [0, 0, 0])
    np.testing.assert_allclose(quarter.R, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    tvec[0] = 99.0
    assert pose.t[0] == T[0]  # to_colmap hands out a copy


def test_read_colmap_uses_the_same_conversion(tmp_path) -> None:
    cam = rs.Camera.pinhole(500, 500, 320, 240, 640, 480)
    pose = rs.Pose.from_colmap(Q_WXYZ, T)
    pts = np.random.default_rng(0).uniform(-1, 1, (6, 3))
    px = cam.project(pose.transform(pts)) + 0.5
    (tmp_path / "cameras.txt").write_text("1 PINHOLE 640 480 500 500 320.5 240.5\n")
    (tmp_path / "images.txt").write_text(" ".join(["1", *map(repr, Q_WXYZ.tolist()), *map(repr, T.tolist()), "1",
                                                   "a.png"]) + "\n"
                                         + " ".join(f"{u!r} {v!r} {k + 1}" for k, (u, v) in enumerate(px.tolist())) + "\n")
    (tmp_path / "points3D.txt").write_text("".join(f"{k + 1} {x!r} {y!r} {z!r} 0 0 0 0\n"
                                                   for k, (x, y, z) in enumerate(pts.tolist())))
    (image,) = rs.io.read_colmap(tmp_path)
    _same(image.pose, pose, 0.0)
    _same(rs.solve_pnp(image.object_points, image.image_points, image.camera), pose, 1e-9)


# --- pycolmap, through stand-ins of its layout ---------------------------------------------------------------------

def test_from_pycolmap_reads_the_quaternion_scalar_last() -> None:
    xyzw = Q_WXYZ[[1, 2, 3, 0]]
    rigid = StandInRigid3d(StandInRotation3d(xyzw), T.copy())
    pose = rs.Pose.from_pycolmap(rigid)
    _same(pose, rs.Pose.from_colmap(Q_WXYZ, T))
    np.testing.assert_allclose(pose.R, rigid.rotation.matrix(), atol=1e-15)
    # read as if it were scalar first, the quaternion would give another rotation
    assert np.abs(rs.Pose.from_quaternion(xyzw, T).R - pose.R).max() > 0.1


def test_from_pycolmap_refuses_what_is_not_a_rigid3d() -> None:
    with pytest.raises(rs.InputError) as info:
        rs.Pose.from_pycolmap((Q_WXYZ, T))
    assert info.value.argument == "rigid3d"
    with pytest.raises(rs.InputError, match=r"rigid3d.rotation.quat has shape \(3,\)"):
        rs.Pose.from_pycolmap(StandInRigid3d(StandInRotation3d(np.zeros(3)), T))


@pytest.fixture
def fake_pycolmap(monkeypatch):
    """A module named pycolmap with Rotation3d(xyzw) and Rigid3d(rotation, translation)."""
    module = types.ModuleType("pycolmap")
    module.Rotation3d = lambda xyzw: StandInRotation3d(np.asarray(xyzw, dtype=float))
    module.Rigid3d = lambda rotation, translation: StandInRigid3d(rotation, np.asarray(translation, dtype=float))
    monkeypatch.setitem(sys.modules, "pycolmap", module)
    return module


def test_to_pycolmap_builds_a_rigid3d_scalar_last(fake_pycolmap) -> None:
    pose = rs.Pose.from_colmap(Q_WXYZ, T)
    rigid = pose.to_pycolmap()
    np.testing.assert_allclose(rigid.rotation.quat, Q_WXYZ[[1, 2, 3, 0]], atol=1e-15)
    np.testing.assert_allclose(rigid.rotation.matrix(), pose.R, atol=1e-15)
    np.testing.assert_array_equal(rigid.translation, T)
    _same(rs.Pose.from_pycolmap(rigid), pose)


def test_camera_from_pycolmap() -> None:
    params = np.array([800.0, 320.5, 240.5, -0.02])
    for model in (StandInModelId("SIMPLE_RADIAL"), "SIMPLE_RADIAL"):
        camera = StandInCamera(model, 640, 480, params)  # type: ignore[arg-type]
        for origin in ("corner", "center"):
            ours = rs.Camera.from_pycolmap(camera, pixel_origin=origin)
            ref = rs.Camera.colmap("SIMPLE_RADIAL", params, 640, 480, pixel_origin=origin)
            assert ours.model == ref.model and np.array_equal(ours.params, ref.params)
            assert (ours.width, ours.height) == (640, 480)
    corner = rs.Camera.from_pycolmap(camera, pixel_origin="corner")
    assert corner.params[corner.param_names.index("cx")] == 320.0
    with pytest.raises(rs.InputError) as info:
        rs.Camera.from_pycolmap(camera)
    assert info.value.argument == "pixel_origin"
    with pytest.raises(rs.InputError) as info:
        rs.Camera.from_pycolmap({"model": "PINHOLE"}, pixel_origin="corner")
    assert info.value.argument == "camera"


# --- pycolmap itself --------------------------------------------------------------------------------------------

def test_real_pycolmap_rigid3d_and_camera() -> None:
    pycolmap = pytest.importorskip("pycolmap", reason="pycolmap is not installed; its stand-ins are tested above")
    rigid = pycolmap.Rigid3d(pycolmap.Rotation3d(Q_WXYZ[[1, 2, 3, 0]]), T)
    pose = rs.Pose.from_pycolmap(rigid)
    _same(pose, rs.Pose.from_colmap(Q_WXYZ, T))
    np.testing.assert_allclose(pose.R, rigid.rotation.matrix(), atol=1e-12)
    back = pose.to_pycolmap()
    np.testing.assert_allclose(back.matrix(), rigid.matrix(), atol=1e-12)
    camera = pycolmap.Camera(model="SIMPLE_RADIAL", width=640, height=480, params=[800.0, 320.5, 240.5, -0.02])
    ours = rs.Camera.from_pycolmap(camera, pixel_origin="corner")
    ref = rs.Camera.colmap("SIMPLE_RADIAL", [800.0, 320.5, 240.5, -0.02], 640, 480, pixel_origin="corner")
    assert ours.model == ref.model and np.array_equal(ours.params, ref.params)


# --- PoseLib --------------------------------------------------------------------------------------------------------

@needs_poselib
def test_poselib_camera_pose_both_ways() -> None:
    theirs = poselib.CameraPose()
    theirs.q, theirs.t = Q_WXYZ, T
    pose = rs.Pose.from_poselib(theirs)
    np.testing.assert_allclose(pose.R, theirs.R, atol=1e-15)
    np.testing.assert_allclose(pose.center, np.ravel(theirs.center()), atol=1e-12)
    back = pose.to_poselib()
    np.testing.assert_allclose(back.q, Q_WXYZ, atol=1e-15)
    np.testing.assert_allclose(back.R, pose.R, atol=1e-15)
    np.testing.assert_array_equal(back.t, T)
    with pytest.raises(rs.InputError) as info:
        rs.Pose.from_poselib({"q": Q_WXYZ, "t": T})
    assert info.value.argument == "camera_pose"


CAMERA = {"model": "SIMPLE_RADIAL", "width": 640, "height": 480, "params": [800.0, 319.5, 239.5, -0.05]}


@needs_poselib
def test_camera_from_poselib_dict_and_object() -> None:
    for camera in (CAMERA, poselib.Camera(CAMERA["model"], CAMERA["params"], 640, 480)):
        ours = rs.Camera.from_poselib(camera, pixel_origin="center")
        ref = rs.Camera.colmap("SIMPLE_RADIAL", CAMERA["params"], 640, 480, pixel_origin="center")
        assert ours.model == ref.model and np.array_equal(ours.params, ref.params)
    with pytest.raises(rs.InputError) as info:
        rs.Camera.from_poselib(CAMERA)
    assert info.value.argument == "pixel_origin"
    with pytest.raises(rs.InputError, match="lacks width, height") as info:
        rs.Camera.from_poselib({"model": "PINHOLE", "params": [1, 1, 0, 0]}, pixel_origin="center")
    assert info.value.argument == "camera"


def _poselib_scene(n: int = 40) -> tuple[np.ndarray, np.ndarray, rs.Pose]:
    """Points and the pixels PoseLib's own camera and pose project them to."""
    truth = poselib.CameraPose()
    truth.q, truth.t = Q_WXYZ, T
    pts = np.random.default_rng(1).uniform(-1.5, 1.5, (n, 3))
    cam_pts = pts @ truth.R.T + truth.t
    pl_camera = poselib.Camera(CAMERA["model"], CAMERA["params"], 640, 480)
    return pts, pl_camera.project(cam_pts[:, :2] / cam_pts[:, 2:]), rs.Pose.from_poselib(truth)


@needs_poselib
def test_poselib_projection_and_resect_give_one_pose() -> None:
    pts, px, truth = _poselib_scene()
    cam = rs.Camera.from_poselib(CAMERA, pixel_origin="center")
    np.testing.assert_allclose(cam.project(truth.transform(pts)), px, atol=1e-9)
    _same(rs.solve_pnp(pts, px, cam), truth, 1e-9)

    rng = np.random.default_rng(2)
    noisy = px + rng.normal(0.0, 0.5, px.shape)
    theirs, info = poselib.estimate_absolute_pose(noisy, pts, CAMERA, {"max_reproj_error": 4.0},
                                                  {"loss_type": "TRIVIAL"})
    converted = rs.Pose.from_poselib(theirs)
    ours = rs.ransac_pnp(pts, noisy, cam, threshold_px=4.0)
    assert all(info["inliers"]) and ours.inliers.all()
    _same(converted, ours, 1e-7)
    _same(rs.solve_pnp(pts, noisy, cam), converted, 1e-7)
