import numpy as np
import pytest

import resect as rs

cv2 = pytest.importorskip("cv2")

K = np.array([[812.5, 0.0, 331.2], [0.0, 806.1, 242.7], [0.0, 0.0, 1.0]])
DISTORTIONS = {
    "k1k2p1p2": [-0.28, 0.07, 1e-3, -5e-4],
    "k3": [-0.25, 0.08, -8e-4, 6e-4, -0.015],
    "rational": [0.4, -0.1, 2e-4, -3e-4, 0.01, 0.5, -0.05, 0.02],
}
W, H = 640, 480


def grid(w=W, h=H, n=25):
    u, v = np.meshgrid(np.linspace(0, w - 1, n), np.linspace(0, h - 1, n))
    return np.column_stack([u.ravel(), v.ravel()])


def camera_points(rng, n=300, spread=0.45):
    xy = rng.uniform(-spread, spread, (n, 2))
    z = rng.uniform(0.5, 20.0, n)
    return np.column_stack([xy * z[:, None], z])


@pytest.mark.parametrize("name", DISTORTIONS)
def test_opencv_project_matches_cv2(name):
    dist = np.array(DISTORTIONS[name])
    cam = rs.Camera.opencv(K, dist, W, H)
    pts = camera_points(np.random.default_rng(0))
    ours = cam.project(pts)
    ref, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), K, dist)
    np.testing.assert_allclose(ours, ref.reshape(-1, 2), atol=1e-6, rtol=0)


@pytest.mark.parametrize("name", DISTORTIONS)
def test_opencv_unproject_matches_cv2_undistort(name):
    dist = np.array(DISTORTIONS[name])
    cam = rs.Camera.opencv(K, dist, W, H)
    px = grid()
    b = cam.unproject(px)
    np.testing.assert_allclose(np.linalg.norm(b, axis=1), 1.0, atol=1e-14)
    ours = b[:, :2] / b[:, 2:]
    # cv2's default stops after 5 fixed-point iterations; iterate to convergence for a fair comparison
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 1000, 1e-15)
    ref = cv2.undistortPoints(px.reshape(-1, 1, 2), K, dist, criteria=criteria).reshape(-1, 2)
    # compared in pixels: normalized difference times the focal length
    np.testing.assert_allclose(ours * K[0, 0], ref * K[0, 0], atol=1e-6, rtol=0)


@pytest.mark.parametrize("name", DISTORTIONS)
def test_opencv_round_trip_over_the_whole_image(name):
    cam = rs.Camera.opencv(K, DISTORTIONS[name], W, H)
    px = grid(n=60)
    back = cam.project(cam.unproject(px))
    assert np.max(np.abs(back - px)) < 1e-9


def test_fisheye_matches_cv2_fisheye():
    D = np.array([0.05, -0.01, 0.002, -0.0005])
    Kf = np.array([[380.0, 0.0, 639.5], [0.0, 380.0, 479.5], [0.0, 0.0, 1.0]])
    cam = rs.Camera.fisheye(Kf, D, 1280, 960)
    rng = np.random.default_rng(2)
    pts = camera_points(rng, spread=1.5)
    ours = cam.project(pts)
    ref, _ = cv2.fisheye.projectPoints(pts.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), Kf, D)
    np.testing.assert_allclose(ours, ref.reshape(-1, 2), atol=1e-6, rtol=0)
    px = grid(1280, 960, 40)
    b = cam.unproject(px)
    back = cam.project(b)
    assert np.max(np.abs(back - px)) < 1e-9
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 1000, 1e-15)
    ref = cv2.fisheye.undistortPoints(px.reshape(-1, 1, 2), Kf, D, criteria=criteria).reshape(-1, 2)
    # cv2.fisheye.undistortPoints works in normalized coordinates and does not invert its own projection beyond
    # about 80 deg off-axis (its round trip is off by tens of px there); compare where it does
    front = b[:, 2] > np.cos(np.radians(80))
    np.testing.assert_allclose(b[front, :2] / b[front, 2:] * Kf[0, 0], ref[front] * Kf[0, 0], atol=1e-6, rtol=0)


@pytest.mark.parametrize("model,params", [
    ("SIMPLE_PINHOLE", [800, 320, 240]),
    ("PINHOLE", [800, 790, 320, 240]),
    ("SIMPLE_RADIAL", [800, 320, 240, -0.1]),
    ("RADIAL", [800, 320, 240, -0.1, 0.02]),
    ("OPENCV", [800, 790, 320, 240, -0.1, 0.02, 1e-3, -1e-3]),
    ("OPENCV_FISHEYE", [500, 500, 320, 240, 0.05, -0.01, 0.002, -0.0005]),
])
def test_colmap_models_round_trip_and_match_opencv(model, params):
    cam = rs.Camera.colmap(model, params, W, H, pixel_origin="corner")
    px = grid(n=40)
    assert np.max(np.abs(cam.project(cam.unproject(px)) - px)) < 1e-9
    if model in ("OPENCV", "PINHOLE"):
        fx, fy, cx, cy = params[:4]
        Kc = np.array([[fx, 0, cx - 0.5], [0, fy, cy - 0.5], [0, 0, 1.0]])
        dist = np.array(params[4:] if model == "OPENCV" else [0, 0, 0, 0], dtype=float)
        pts = camera_points(np.random.default_rng(3))
        ref, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), Kc, dist)
        np.testing.assert_allclose(cam.project(pts), ref.reshape(-1, 2), atol=1e-6, rtol=0)


def test_colmap_bad_model_and_count():
    with pytest.raises(rs.InputError, match="NOT_A_MODEL"):
        rs.Camera.colmap("NOT_A_MODEL", [1, 2, 3], W, H, pixel_origin="corner")
    with pytest.raises(rs.InputError, match="PINHOLE"):
        rs.Camera.colmap("PINHOLE", [800, 320, 240], W, H, pixel_origin="corner")


def test_photogrammetric_crane_camera_round_trip_over_the_whole_image():
    cam = rs.Camera.crane_paper()
    px = grid(8688, 5792, 60)
    back = cam.project(cam.unproject(px))
    assert np.max(np.abs(back - px)) < 1e-9


def test_photogrammetric_principal_point_and_focal_length():
    # without distortion, the principal point offset (mm, y up) moves the image of the optical axis
    cam = rs.Camera.photogrammetric(50.0, 0.005, 1001, 801, dx_mm=0.5, dy_mm=-0.25)
    px = cam.project(np.array([[0.0, 0.0, 10.0], [1.0, 0.0, 10.0]]))
    np.testing.assert_allclose(px[0], [500 + 0.5 / 0.005, 400 + 0.25 / 0.005], atol=1e-9)
    np.testing.assert_allclose(px[1, 0] - px[0, 0], 50.0 * 0.1 / 0.005, atol=1e-9)


def test_bad_camera_parameters_raise():
    with pytest.raises(rs.InputError):
        rs.Camera.pinhole(0.0, 800, 320, 240)
    with pytest.raises(rs.InputError):
        rs.Camera.pinhole(np.nan, 800, 320, 240)
    with pytest.raises(rs.InputError, match="coefficients"):
        rs.Camera.opencv(K, [0.1, 0.2, 0.3])
    with pytest.raises(rs.InputError, match="width"):
        rs.Camera.pinhole(800, 800, 320, 240, width=640)
    with pytest.raises(rs.InputError, match=r"shape \(4, 2\)"):
        rs.Camera.pinhole(800, 800, 320, 240).project(np.zeros((4, 2)))


def test_points_behind_the_camera_project_to_nan_and_bad_undistortion_raises():
    cam = rs.Camera.opencv(K, [-0.6, 0.0, 0.0, 0.0])
    px = cam.project(np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]))
    assert np.all(np.isnan(px[0])) and np.all(np.isfinite(px[1]))
    # far outside the image, where k1 = -0.6 folds the image back, undistortion has no answer
    with pytest.raises(rs.InputError, match="pixel 1"):
        cam.unproject(np.array([[331.2, 242.7], [331.2 + 5000.0, 242.7 + 5000.0]]))


# The registry of camera models: every registered model through the generic paths, the stub's list of them.

import json
import os
from pathlib import Path

from resect import _resect

STUB = Path(__file__).resolve().parents[1] / "python" / "resect" / "_resect.pyi"
STUB_BEGIN, STUB_END = "# begin camera models", "# end camera models"


def _stub_models_block() -> str:
    """The stub's generated lines, from the compiled module's registry."""
    def literal(alias, names):
        return f"{alias} = Literal[{', '.join(json.dumps(n) for n in names)}]"
    return "\n".join([literal("_CameraModelName", _resect.CAMERA_MODELS),
                      literal("_ColmapModelName", _resect.COLMAP_MODELS)])


def test_stub_lists_every_registered_model():
    lines = STUB.read_text(encoding="utf-8").split("\n")
    begin = next(i for i, line in enumerate(lines) if line.startswith(STUB_BEGIN))
    end = next(i for i, line in enumerate(lines) if line.startswith(STUB_END))
    keep = begin + 1
    while lines[keep].startswith("#"):  # the rest of the opening comment
        keep += 1
    block, want = "\n".join(lines[keep:end]), _stub_models_block()
    if block != want and os.environ.get("RESECT_UPDATE_STUBS"):
        STUB.write_text("\n".join(lines[:keep] + [want] + lines[end:]), encoding="utf-8")
        return
    assert block == want, "the stub's camera models are not the registry's: rerun this test with " \
        "RESECT_UPDATE_STUBS=1 to regenerate them"


def test_the_registry_reaches_python():
    assert rs.Camera.MODELS == tuple(_resect.CAMERA_MODELS)
    assert {"pinhole", "opencv", "fisheye", "photogrammetric"} <= set(rs.Camera.MODELS)
    assert len(set(rs.Camera.MODELS)) == len(rs.Camera.MODELS)
    assert {"SIMPLE_PINHOLE", "PINHOLE", "SIMPLE_RADIAL", "RADIAL", "OPENCV", "FULL_OPENCV",
            "OPENCV_FISHEYE"} <= set(rs.Camera.COLMAP_MODELS)
    with pytest.raises(rs.InputError, match="unknown camera model 'bogus'; the models are: pinhole"):
        rs.Camera.from_params("bogus", [1.0])
    with pytest.raises(rs.InputError, match="unknown camera model"):
        rs.Camera.model_params("bogus")


@pytest.mark.parametrize("model", rs.Camera.MODELS)
def test_every_registered_model_round_trips_through_params_dict_and_colmap(model):
    cam = rs.Camera.example(model)
    assert cam.model == model
    names = rs.Camera.model_params(model)
    assert cam.param_names == names and len(cam.params) == len(names)
    # params
    again = rs.Camera.from_params(model, cam.params, cam.width, cam.height)
    assert again.model == model and np.array_equal(again.params, cam.params)
    assert (again.width, again.height) == (cam.width, cam.height)
    # dict, as JSON
    d = json.loads(json.dumps(cam.to_dict()))
    back = rs.Camera.from_dict(d)
    assert back.model == model and np.array_equal(back.params, cam.params)
    assert (back.width, back.height) == (cam.width, cam.height)
    # COLMAP, where the model has a counterpart
    w, h = (cam.width, cam.height) if cam.width is not None else (W, H)
    found = cam.to_colmap()
    if found is not None:
        name, params = found
        assert name in rs.Camera.COLMAP_MODELS
        sized = rs.Camera.from_params(model, cam.params, w, h)
        colmap = rs.Camera.colmap(name, params, w, h, pixel_origin="corner")
        assert colmap.model == model and np.allclose(colmap.params, sized.params, rtol=0, atol=1e-12)
        d = colmap.to_dict()
        assert np.array_equal(rs.Camera.from_dict(d).params, colmap.params)
    # the same pixels through every path
    pts = np.array([[0.1, -0.05, 2.0], [0.0, 0.0, 1.0]])
    np.testing.assert_array_equal(back.project(pts), cam.project(pts))
    # a wrong count names the model
    with pytest.raises(rs.InputError, match=f"the {model} model takes {len(names)} parameters"):
        rs.Camera.from_params(model, list(cam.params)[:-1])


def test_named_constructors_are_the_generic_path():
    Kp = np.array([[800.0, 0.5, 320.0], [0.0, 790.0, 240.0], [0.0, 0.0, 1.0]])
    pairs = [
        (rs.Camera.pinhole(800, 790, 320, 240, 640, 480, skew=0.5),
         rs.Camera.from_params("pinhole", [800, 790, 320, 240, 0.5], 640, 480)),
        (rs.Camera.opencv(Kp, [-0.2, 0.05, 1e-3, -1e-3, 0.01]),
         rs.Camera.from_params("opencv", [800, 790, 320, 240, 0.5, -0.2, 0.05, 1e-3, -1e-3, 0.01, *[0] * 9])),
        (rs.Camera.fisheye(K, [0.05, -0.01, 0.002, -0.0005], W, H),
         rs.Camera.from_params("fisheye", [812.5, 806.1, 331.2, 242.7, 0.05, -0.01, 0.002, -0.0005], W, H)),
        (rs.Camera.photogrammetric(50.0, 0.005, 1001, 801, dx_mm=0.5, k1=-0.1, s2=1e-4),
         rs.Camera.from_params("photogrammetric", [50, 0.005, 0.005, 1001, 801, 0.5, 0, -0.1, 0, 0, 0, 0, 1e-4])),
    ]
    for named, generic in pairs:
        assert named.model == generic.model
        np.testing.assert_array_equal(named.params, generic.params)
        assert (named.width, named.height) == (generic.width, generic.height)
    assert rs.Camera.pinhole(800, 800, 320, 240).to_colmap() == ("PINHOLE", [800.0, 800.0, 320.5, 240.5])
    assert rs.Camera.pinhole(800, 800, 320, 240, skew=1.0).to_colmap() is None
    assert rs.Camera.crane_paper().to_colmap() is None
    with pytest.raises(rs.InputError, match="whole number of pixels"):
        rs.Camera.from_params("photogrammetric", [50, 0.005, 0.005, 1001.5, 801, 0, 0, 0, 0, 0, 0, 0, 0])
    with pytest.raises(rs.InputError, match="contradicts"):
        rs.Camera.from_params("photogrammetric", [50, 0.005, 0.005, 1001, 801, 0, 0, 0, 0, 0, 0, 0, 0], 640, 480)
