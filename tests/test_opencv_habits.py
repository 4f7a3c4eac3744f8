"""OpenCV's array habits go straight in: points as (N, 2) / (N, 1, 2) / (1, N, 2) and (N, 3) / (N, 1, 3) /
(1, N, 3), float32 or float64, rvec and tvec as (3,) / (3, 1) / (1, 3), distortion as None, empty or (1, n); the
outputs of cv2.projectPoints, cv2.findChessboardCorners (on a rendered board), the ArUco detector and
cv2.solvePnP are used as they come."""

from __future__ import annotations

import numpy as np
import pytest

import resect as rs
from resect._validate import as_array

cv2 = pytest.importorskip("cv2", reason="the OpenCV habits are checked against OpenCV itself")

W, H = 640, 480
K = np.array([[800.0, 0.0, 320.0], [0.0, 800.0, 240.0], [0.0, 0.0, 1.0]])
DIST5 = np.array([[-0.21, 0.08, 0.0007, -0.0004, -0.01]])  # (1, 5), as cv2.calibrateCamera returns it


def _truth(rvec: tuple[float, float, float], center_on: np.ndarray, distance: float) -> rs.Pose:
    """A pose that looks at the world point ``center_on`` from ``distance`` along its optical axis."""
    R = rs.Pose.from_rvec(np.array(rvec), np.zeros(3)).R
    return rs.Pose(R, -R @ center_on + np.array([0.0, 0.0, distance]))


def _scene(n: int = 20, seed: int = 4) -> tuple[np.ndarray, rs.Pose]:
    rng = np.random.default_rng(seed)
    obj = rng.uniform(-1.0, 1.0, (n, 3))
    return obj, _truth((0.2, -0.3, 0.1), np.zeros(3), 6.0)


def _close(a: rs.Pose, b: rs.Pose, tol: float = 1e-9) -> bool:
    return bool(np.abs(a.R - b.R).max() <= tol and np.abs(a.t - b.t).max() <= tol * max(1.0, np.abs(b.t).max()))


def _angle_deg(a: rs.Pose, b: rs.Pose) -> float:
    return rs.metrics.rotation_angle_deg(a.R, b.R)


# --- the shapes and dtypes ------------------------------------------------------------------------------------

SHAPES = {
    "(N, c)": lambda a: a,
    "(N, 1, c)": lambda a: a[:, None, :],
    "(1, N, c)": lambda a: a[None, :, :],
}
DTYPES = (np.float64, np.float32)


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: d.__name__)
@pytest.mark.parametrize("img_shape", SHAPES, ids=str)
@pytest.mark.parametrize("obj_shape", SHAPES, ids=str)
def test_every_point_shape_gives_the_same_pose(obj_shape: str, img_shape: str, dtype: type) -> None:
    obj, truth = _scene()
    cam = rs.Camera.opencv(K)
    img = cam.project(truth.transform(obj))
    o, i = SHAPES[obj_shape](obj).astype(dtype), SHAPES[img_shape](img).astype(dtype)
    reference = rs.solve_pnp(obj.astype(dtype).astype(np.float64), img.astype(dtype).astype(np.float64), cam)
    for solver in (rs.solve_pnp, lambda *a: rs.solve_pnp_all(*a)[0], lambda *a: rs.ransac_pnp(*a),
                   lambda o_, i_, c: rs.refine_pose(truth, o_, i_, c)):
        pose = solver(o, i, cam)
        tol = 1e-9 if dtype is np.float64 else 1e-4  # float32 rounds the pixels to ~1e-5 px
        assert _close(pose, truth, tol), (solver, pose, truth)
        assert _close(pose, reference, 1e-6)


def test_minimal_batch_and_rays_take_the_same_shapes() -> None:
    obj, truth = _scene(n=12)
    cam = rs.Camera.opencv(K, None)
    img = cam.project(truth.transform(obj))
    found = rs.p3p(obj[:3, None, :], img[None, :3, :].astype(np.float32), cam)
    assert any(_close(p, truth, 1e-4) for p in found)
    bearings = truth.transform(obj[:3])
    assert any(_close(p, truth, 1e-9) for p in rs.p3p(obj[None, :3], bearings[:, None, :]))

    problems = [(obj[:, None, :], img[:, None, :].astype(np.float32), cam), (obj[None], img[None], cam)]
    res = rs.solve_pnp_batch(**rs.pack_problems(problems), threads=1)
    assert res.ok.all() and all(_close(res.pose(k), truth, 1e-4) for k in range(2))
    columnar = rs.solve_pnp_batch(np.vstack([obj, obj])[:, None, :], np.vstack([img, img])[None].astype(np.float32),
                                  [0, 12, 24], cam, threads=1)
    assert columnar.ok.all() and _close(columnar.pose(1), truth, 1e-4)

    origins = np.zeros((12, 1, 3))
    directions = truth.transform(obj)[:, None, :].astype(np.float32)
    rays = rs.Rays(origins, directions)
    assert rays.origins.shape == (12, 3) and len(rays) == 12
    assert _close(rs.solve_gpnp(obj[:, None, :], rays), truth, 1e-4)


def test_one_row_and_ambiguous_shapes() -> None:
    a = as_array(np.ones((1, 1, 2)), "image_points", columns=2)
    assert a.shape == (1, 2)  # (1, 1, 2) is one point
    assert as_array(np.ones(3), "object_points", columns=3).shape == (1, 3)
    assert as_array(np.ones((2, 1, 2)), "image_points", columns=2).shape == (2, 2)
    assert as_array(np.ones((1, 2, 2)), "image_points", columns=2).shape == (2, 2)


@pytest.mark.parametrize("bad", [(8, 2, 1), (2, 8), (8, 3), (2, 4, 2), (8, 1, 1, 2), (8, 1, 3)], ids=str)
def test_other_point_shapes_are_refused_with_the_accepted_ones(bad: tuple[int, ...]) -> None:
    obj, truth = _scene(n=8)
    cam = rs.Camera.opencv(K)
    img = np.ones(bad)
    with pytest.raises(rs.InputError) as info:
        rs.solve_pnp(obj, img, cam)
    assert info.value.argument == "image_points"
    assert str(info.value) == (f"image_points has shape {bad}; expected (N, 2), (N, 1, 2) or (1, N, 2)")
    with pytest.raises(rs.InputError, match=r"expected \(N, 2\), \(N, 1, 2\) or \(1, N, 2\)"):
        rs.ransac_pnp(obj, img, cam)
    with pytest.raises(rs.InputError, match=r"object_points has shape \(8, 3, 1\); expected \(N, 3\), \(N, 1, 3\)"):
        rs.solve_pnp(obj[:, :, None], cam.project(truth.transform(obj)), cam)
    with pytest.raises(rs.InputError, match=r"origins has shape \(8, 3, 1\)"):
        rs.Rays(np.zeros((8, 3, 1)), np.ones((8, 3)))


@pytest.mark.parametrize("shape", [(3,), (3, 1), (1, 3)], ids=str)
def test_rvec_and_tvec_in_every_shape(shape: tuple[int, ...]) -> None:
    rvec, tvec = np.array([0.1, -0.2, 0.3]), np.array([0.5, -1.0, 4.0])
    reference = rs.Pose.from_rvec(rvec, tvec)
    for dtype in DTYPES:
        pose = rs.Pose.from_rvec(rvec.reshape(shape).astype(dtype), tvec.reshape(shape).astype(dtype))
        assert _close(pose, reference, 1e-6 if dtype is np.float32 else 0.0)
        assert _close(rs.Pose(reference.R, tvec.reshape(shape)), reference, 0.0)
        assert _close(rs.Pose.from_center(reference.R, reference.center.reshape(shape)), reference, 1e-12)


@pytest.mark.parametrize("bad", [(3, 3), (1, 1, 3), (2,), (4, 1)], ids=str)
def test_other_vector_shapes_are_refused(bad: tuple[int, ...]) -> None:
    with pytest.raises(rs.InputError) as info:
        rs.Pose.from_rvec(np.zeros(bad), np.zeros(3))
    assert info.value.argument == "rvec"
    assert str(info.value) == f"rvec has shape {bad}; expected (3,), (3, 1) or (1, 3)"
    with pytest.raises(rs.InputError, match=r"tvec has shape .*; expected \(3,\), \(3, 1\) or \(1, 3\)"):
        rs.Pose.from_rvec(np.zeros(3), np.zeros(bad))


# --- distortion -------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("dist", [None, [], (), np.array([]), np.zeros((1, 0)), np.zeros((0,)), np.zeros((1, 5)),
                                  np.zeros((5, 1)), np.zeros((1, 8)), np.zeros(4, dtype=np.float32)],
                         ids=lambda d: "None" if d is None else f"{type(d).__name__}{np.shape(d)}")
def test_no_distortion_in_every_form(dist: object) -> None:
    assert np.array_equal(rs.Camera.opencv(K, dist).params, rs.Camera.opencv(K).params)
    assert np.array_equal(rs.Camera.opencv(K, dist, W, H).params, rs.Camera.pinhole(800, 800, 320, 240).params[:5]
                          .tolist() + [0.0] * 14)


@pytest.mark.parametrize("shape", [(5,), (1, 5), (5, 1)], ids=str)
def test_distortion_in_every_shape(shape: tuple[int, ...]) -> None:
    reference = rs.Camera.opencv(K, DIST5.ravel().tolist())
    assert np.array_equal(rs.Camera.opencv(K, DIST5.reshape(shape)).params, reference.params)
    d8 = np.concatenate([DIST5.ravel(), [0.01, -0.002, 0.003]])
    assert np.array_equal(rs.Camera.opencv(K, d8.reshape(1, 8)).params[5:13], d8)


def test_fisheye_distortion_as_cv2_fisheye_returns_it() -> None:
    D = np.array([[0.05], [-0.01], [0.002], [-0.0005]])  # (4, 1), cv2.fisheye.calibrate's D
    reference = rs.Camera.fisheye(K, D.ravel().tolist())
    for d in (D, D.T, D.astype(np.float32).ravel()):
        assert np.allclose(rs.Camera.fisheye(K, d).params, reference.params, rtol=1e-6)
    assert np.array_equal(rs.Camera.fisheye(K, None).params, rs.Camera.fisheye(K, np.zeros(4)).params)
    assert np.array_equal(rs.Camera.fisheye(K, np.zeros((1, 0))).params, rs.Camera.fisheye(K, [0] * 4).params)


@pytest.mark.parametrize("bad", [np.zeros((2, 5)), np.zeros(6), np.zeros((1, 3)), np.zeros((1, 1, 5))], ids=str)
def test_bad_distortion_is_refused_naming_dist(bad: np.ndarray) -> None:
    with pytest.raises(rs.InputError) as info:
        rs.Camera.opencv(K, bad)
    assert info.value.argument == "dist"
    with pytest.raises(rs.InputError) as info:
        rs.Camera.fisheye(K, bad)
    assert info.value.argument == "dist"


# --- OpenCV's own outputs, straight in --------------------------------------------------------------------------

@pytest.mark.parametrize("dist", [None, np.zeros((1, 5)), np.array([]), DIST5],
                         ids=["None", "zeros(1,5)", "empty", "(1,5)"])
def test_project_points_output_gives_the_exact_pose(dist: np.ndarray | None) -> None:
    obj, truth = _scene(n=30)
    image_points, _ = cv2.projectPoints(obj, truth.rvec, truth.t, K, dist)
    assert image_points.shape == (30, 1, 2) and image_points.dtype == np.float64
    cam = rs.Camera.opencv(K, dist, W, H)
    assert _close(rs.solve_pnp(obj, image_points, cam), truth, 1e-9)
    assert _close(rs.ransac_pnp(obj[:, None, :], image_points, cam), truth, 1e-9)
    assert np.allclose(cam.project(truth.transform(obj)), image_points[:, 0], atol=1e-9)


def test_solve_pnp_rvec_tvec_come_in_as_they_are() -> None:
    obj, truth = _scene(n=30)
    image_points, _ = cv2.projectPoints(obj, truth.rvec, truth.t, K, DIST5)
    ok, rvec, tvec = cv2.solvePnP(obj, image_points, K, DIST5, flags=cv2.SOLVEPNP_SQPNP)
    assert ok and rvec.shape == (3, 1) and tvec.shape == (3, 1)
    theirs = rs.Pose.from_rvec(rvec, tvec)
    assert _close(theirs, truth, 1e-6)
    cam = rs.Camera.opencv(K, DIST5)
    assert _close(rs.refine_pose(theirs, obj, image_points, cam), truth, 1e-9)
    assert _close(rs.Pose(theirs.R, tvec), theirs, 0.0)


def _render(texture: np.ndarray, truth: rs.Pose, metres_per_px: float, supersample: int = 4) -> np.ndarray:
    """The image (H, W) of a planar texture lying on the world plane Z = 0 (texture pixel (u, v), its centre at
    integer coordinates, at world (X, Y) = ((u + 0.5) m, (v + 0.5) m)), seen by the pinhole K from ``truth``:
    warped at ``supersample`` times the resolution, then area-averaged down (pixel centres stay at integers)."""
    m = metres_per_px
    A = np.array([[m, 0.0, 0.5 * m], [0.0, m, 0.5 * m], [0.0, 0.0, 1.0]])  # texture px -> plane (X, Y, 1)
    s = supersample
    up = np.array([[s, 0.0, (s - 1) / 2], [0.0, s, (s - 1) / 2], [0.0, 0.0, 1.0]])  # image px -> fine px
    Hm = up @ K @ np.column_stack([truth.R[:, 0], truth.R[:, 1], truth.t]) @ A
    fine = cv2.warpPerspective(texture, Hm, (W * s, H * s), flags=cv2.INTER_LINEAR, borderValue=160)
    return cv2.resize(fine, (W, H), interpolation=cv2.INTER_AREA)


def test_find_chessboard_corners_output_gives_the_pose() -> None:
    cols, rows, square_px, square_m = 9, 6, 120, 0.03  # inner corners; squares of the texture and the world
    margin = square_px
    board = np.full(((rows + 1) * square_px + 2 * margin, (cols + 1) * square_px + 2 * margin), 255, np.uint8)
    for r in range(rows + 1):
        for c in range(cols + 1):
            if (r + c) % 2 == 0:
                y, x = margin + r * square_px, margin + c * square_px
                board[y:y + square_px, x:x + square_px] = 0
    m = square_m / square_px
    # the inner corners on the plane: texture edges at margin + k square_px - 0.5, i.e. X = (margin + k square_px) m
    grid = np.array([[(margin + (c + 1) * square_px) * m, (margin + (r + 1) * square_px) * m, 0.0]
                     for r in range(rows) for c in range(cols)])
    truth = _truth((0.35, -0.25, 0.05), grid.mean(axis=0), 0.55)
    image = _render(board, truth, m)

    found, corners = cv2.findChessboardCorners(image, (cols, rows))
    # OpenCV 4 returns (N, 1, 2), OpenCV 5 (N, 2); float32 both
    assert found and corners.shape in ((rows * cols, 1, 2), (rows * cols, 2)) and corners.dtype == np.float32
    corners = cv2.cornerSubPix(image, corners, (7, 7), (-1, -1),
                               (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4))
    assert corners.dtype == np.float32
    # OpenCV may start the corner list at either end of the board: the object points follow its order
    flat = corners.reshape(-1, 2)
    projected = rs.Camera.opencv(K).project(truth.transform(grid))
    obj = grid if np.linalg.norm(flat[0] - projected[0]) < np.linalg.norm(flat[0] - projected[-1]) else grid[::-1]
    assert np.abs(flat - rs.Camera.opencv(K).project(truth.transform(obj))).max() < 0.3

    for dist, layout in ((None, corners), (np.zeros((1, 5)), corners.reshape(-1, 1, 2)),
                         (np.array([]), corners.reshape(1, -1, 2))):
        pose = rs.solve_pnp(obj, layout, rs.Camera.opencv(K, dist, W, H))
        assert _angle_deg(pose, truth) < 0.5
        assert np.linalg.norm(pose.center - truth.center) < 0.01 * np.linalg.norm(truth.t)
        assert pose.rms < 0.3


def test_aruco_marker_corners_give_the_pose() -> None:
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    side, gap = 400, 200
    texture = np.full((2 * side + 3 * gap, 2 * side + 3 * gap), 255, np.uint8)
    offsets = {0: (gap, gap), 1: (2 * gap + side, gap), 2: (gap, 2 * gap + side), 3: (2 * gap + side, 2 * gap + side)}
    for marker_id, (x, y) in offsets.items():
        texture[y:y + side, x:x + side] = cv2.aruco.generateImageMarker(dictionary, marker_id, side)
    m = 0.12 / side  # 12 cm markers
    # a marker's outer corners (top-left, top-right, bottom-right, bottom-left) on the plane
    object_corners = {k: np.array([[x, y, 0], [x + side, y, 0], [x + side, y + side, 0], [x, y + side, 0]]) * m
                      for k, (x, y) in offsets.items()}
    truth = _truth((-0.3, 0.4, 0.2), np.array([texture.shape[1] / 2 * m, texture.shape[0] / 2 * m, 0.0]), 0.8)
    image = _render(texture, truth, m)

    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    corners, ids, _ = cv2.aruco.ArucoDetector(dictionary, params).detectMarkers(image)
    assert isinstance(corners, tuple) and sorted(ids.ravel().tolist()) == [0, 1, 2, 3]
    assert all(c.shape == (1, 4, 2) and c.dtype == np.float32 for c in corners)
    cam = rs.Camera.opencv(K, np.zeros((1, 5)), W, H)

    # one marker, its (1, 4, 2) corners as they come
    k = int(ids.ravel()[0])
    pose = rs.solve_pnp(object_corners[k], corners[0], cam)
    assert _angle_deg(pose, truth) < 2.0 and np.linalg.norm(pose.center - truth.center) < 0.02 * 0.8
    # every marker: the corners joined along their middle axis, (1, 16, 2)
    joined = np.concatenate(corners, axis=1)
    obj = np.concatenate([object_corners[int(i)] for i in ids.ravel()])
    pose = rs.solve_pnp(obj, joined, cam)
    assert _angle_deg(pose, truth) < 0.5
    assert np.linalg.norm(pose.center - truth.center) < 0.01 * np.linalg.norm(truth.t)
