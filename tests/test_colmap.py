"""The COLMAP reader on a real model (tests/data/colmap-boxes, see its SOURCE.md), in COLMAP's TEXT format and
written here to its BINARY format: its images, cameras, poses and correspondences, resect's pixel convention, the
poses ransac_pnp finds on every image, finding the model in a folder, and the errors of broken files."""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import resect as rs
from resect._colmap_models import COLMAP_CAMERA_MODELS
from resect.colmap import COLMAP_PIXEL_OFFSET, read_colmap

MODEL = Path(__file__).parent / "data" / "colmap-boxes"
FILES = ("cameras", "images", "points3D")

# COLMAP's model ids, and how many parameters each model has (COLMAP's documentation, as resect's table lists them)
MODEL_IDS = {name: (i, len(params)) for i, (name, params) in enumerate(COLMAP_CAMERA_MODELS)}


# --- a COLMAP model as plain data, from its text files, to its binary files ---------------------------------------


@dataclass
class Model:
    cameras: list[tuple[int, str, int, int, list[float]]]
    images: list[tuple[int, list[float], int, str, np.ndarray, np.ndarray]]  # id, q+t, camera, name, xy, ids
    points: list[tuple[int, list[float], list[int], float, list[int]]]  # id, xyz, rgb, error, track


def _lines(path: Path) -> list[str]:
    return [line for line in path.read_text().splitlines() if not line.startswith("#")]


def parse_text(folder: Path) -> Model:
    cameras = [(int(f[0]), f[1], int(f[2]), int(f[3]), [float(v) for v in f[4:]])
               for f in (line.split() for line in _lines(folder / "cameras.txt"))]
    lines = _lines(folder / "images.txt")
    images = []
    for header, keypoints in zip(lines[::2], lines[1::2]):
        h, k = header.split(), keypoints.split()
        xy = np.array([[float(x), float(y)] for x, y in zip(k[0::3], k[1::3])]).reshape(-1, 2)
        images.append((int(h[0]), [float(v) for v in h[1:8]], int(h[8]), h[9], xy,
                       np.array([int(i) for i in k[2::3]], dtype=np.int64)))
    points = [(int(f[0]), [float(v) for v in f[1:4]], [int(v) for v in f[4:7]], float(f[7]), [int(v) for v in f[8:]])
              for f in (line.split() for line in _lines(folder / "points3D.txt"))]
    return Model(cameras, images, points)


def cameras_bin(model: Model) -> bytes:
    out = [struct.pack("<Q", len(model.cameras))]
    for camera_id, name, width, height, params in model.cameras:
        out.append(struct.pack("<IiQQ", camera_id, MODEL_IDS[name][0], width, height))
        out.append(struct.pack(f"<{len(params)}d", *params))
    return b"".join(out)


def images_bin(model: Model) -> bytes:
    out = [struct.pack("<Q", len(model.images))]
    keypoint = np.dtype([("x", "<f8"), ("y", "<f8"), ("id", "<i8")])
    for image_id, qt, camera_id, name, xy, ids in model.images:
        rows = np.empty(len(ids), dtype=keypoint)
        rows["x"], rows["y"], rows["id"] = xy[:, 0], xy[:, 1], ids
        out += [struct.pack("<I7dI", image_id, *qt, camera_id), name.encode() + b"\0",
                struct.pack("<Q", len(ids)), rows.tobytes()]
    return b"".join(out)


def points_bin(model: Model) -> bytes:
    out = [struct.pack("<Q", len(model.points))]
    for point_id, xyz, rgb, error, track in model.points:
        out.append(struct.pack("<Q3d3BdQ", point_id, *xyz, *rgb, error, len(track) // 2))
        out.append(struct.pack(f"<{len(track)}I", *track))
    return b"".join(out)


def write_bin(model: Model, folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "cameras.bin").write_bytes(cameras_bin(model))
    (folder / "images.bin").write_bytes(images_bin(model))
    (folder / "points3D.bin").write_bytes(points_bin(model))
    return folder


def copy_text(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name in FILES:
        (folder / f"{name}.txt").write_text((MODEL / f"{name}.txt").read_text())
    return folder


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1.0, 1.0))))


@pytest.fixture(scope="module")
def model() -> Model:
    return parse_text(MODEL)


@pytest.fixture(scope="module")
def images() -> list[rs.colmap.ColmapImage]:
    return read_colmap(MODEL)


@pytest.fixture(scope="module")
def binary(model: Model, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_bin(model, tmp_path_factory.mktemp("colmap") / "bin")


# --- the real model ------------------------------------------------------------------------------------------------


def test_the_model_is_read_whole(images: list) -> None:
    assert [im.image_id for im in images] == list(range(1, 15))
    assert images[0].name == "14table.jpeg" and images[0].camera_id == 5
    # SIMPLE_RADIAL is OpenCV's model with one focal length and k1 alone
    for im in images:
        p = dict(zip(im.camera.param_names, im.camera.params))
        assert im.camera.model == "opencv" and p["fx"] == p["fy"] and p["k1"] != 0, im.camera
        assert all(v == 0 for k, v in p.items() if k not in ("fx", "fy", "cx", "cy", "k1")), im.camera
    counts = [len(im.object_points) for im in images]
    assert min(counts) > 500 and 1000 < np.mean(counts) < 1300
    for im in images:
        assert im.object_points.shape == (len(im.point3d_ids), 3) == (len(im.image_points), 3)
        assert np.all(im.point3d_ids >= 0)
        np.testing.assert_allclose(im.pose.R @ im.pose.R.T, np.eye(3), atol=1e-12)
    # the rows are kept as COLMAP has them, repeated 3D points included
    assert any(len(np.unique(im.point3d_ids)) < len(im.point3d_ids) for im in images)


def test_first_image_matches_the_files(images: list) -> None:
    im = images[0]
    # images.txt: "1 0.965575 0.00163509 0.256211 0.0449129 -7.03849 -0.0381815 2.19232 5 14table.jpeg"
    np.testing.assert_allclose(im.pose.t, [-7.03849, -0.0381815, 2.19232])
    expected = rs.Pose.from_quaternion([0.965575, 0.00163509, 0.256211, 0.0449129], [0, 0, 0]).R
    np.testing.assert_allclose(im.pose.R, expected, atol=1e-12)
    # cameras.txt, camera 5; the principal point in resect's convention
    line = next(l for l in (MODEL / "cameras.txt").read_text().splitlines() if l.startswith("5 "))
    f, cx, cy = (float(v) for v in line.split()[4:7])
    assert (im.camera.width, im.camera.height) == (768, 1024)
    params = dict(zip(im.camera.param_names, im.camera.params))
    assert (params["fx"], params["cx"], params["cy"]) == (f, cx - COLMAP_PIXEL_OFFSET, cy - COLMAP_PIXEL_OFFSET)
    # the keypoints likewise: the first with a 3D point is "292.431 301.044 1"
    np.testing.assert_array_equal(im.image_points[0], [292.431 - 0.5, 301.044 - 0.5])
    assert im.point3d_ids[0] == 1


def test_keypoints_reproject_under_colmaps_poses(images: list) -> None:
    # COLMAP reports a mean reprojection error of about 1.1 px for this model
    for im in images:
        pixels = im.camera.project((im.pose.R @ im.object_points.T).T + im.pose.t)
        errors = np.linalg.norm(pixels - im.image_points, axis=1)
        assert np.median(errors) < 1.0, im.name


def test_ransac_pnp_agrees_with_colmap_on_every_image(images: list) -> None:
    angles = []
    for im in images:
        pose = rs.ransac_pnp(im.object_points, im.image_points, im.camera, threshold_px=4.0, seed=1)
        angles.append(_angle_deg(pose.R, im.pose.R))
        centre, colmap_centre = -pose.R.T @ pose.t, -im.pose.R.T @ im.pose.t
        assert np.linalg.norm(centre - colmap_centre) < 1e-3 * np.linalg.norm(colmap_centre), im.name
        assert pose.inliers is not None and pose.inliers.mean() > 0.95, im.name
    # keypoints left in COLMAP's convention (half a pixel off) give poses about 0.045 deg off
    assert max(angles) < 0.005 and float(np.median(angles)) < 0.001, angles


def test_the_binary_model_reads_as_the_text_one(images: list, binary: Path) -> None:
    assert rs.io.read_colmap is read_colmap
    again = rs.io.read_colmap(binary)
    assert [im.image_id for im in again] == [im.image_id for im in images]
    for a, b in zip(images, again):
        assert (a.name, a.camera_id) == (b.name, b.camera_id)
        assert (a.camera.model, a.camera.width, a.camera.height) == (b.camera.model, b.camera.width, b.camera.height)
        np.testing.assert_array_equal(a.camera.params, b.camera.params)
        np.testing.assert_array_equal(a.pose.R, b.pose.R)
        np.testing.assert_array_equal(a.pose.t, b.pose.t)
        for field in ("object_points", "image_points", "point3d_ids"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)


def test_a_folder_holding_one_model_is_read_and_binary_is_preferred(model: Model, tmp_path: Path) -> None:
    sparse = tmp_path / "sparse"
    write_bin(model, sparse / "0")
    assert len(read_colmap(sparse)) == 14
    # COLMAP reads the binary files of a folder that holds both formats; so do we (the text one here is broken)
    copy_text(sparse / "0")
    (sparse / "0" / "images.txt").write_text("not a model\n")
    assert len(read_colmap(sparse / "0")) == 14


# --- Camera.colmap's pixel origin ----------------------------------------------------------------------------------


def test_camera_colmap_is_told_the_pixel_origin() -> None:
    corner = rs.Camera.colmap("PINHOLE", [800, 790, 320.3, 240.7], 640, 480, pixel_origin="corner")
    center = rs.Camera.colmap("PINHOLE", [800, 790, 320.3, 240.7], 640, 480, pixel_origin="center")
    np.testing.assert_array_equal(corner.params, [800, 790, 320.3 - 0.5, 240.7 - 0.5, 0])
    np.testing.assert_array_equal(center.params, [800, 790, 320.3, 240.7, 0])
    assert (center.width, center.height) == (640, 480)
    # the same pixel of the image in each convention
    point = np.array([[0.1, -0.2, 2.0]])
    np.testing.assert_allclose(corner.project(point), center.project(point) - 0.5, atol=1e-12)
    for missing in ({}, {"pixel_origin": None}):
        with pytest.raises(rs.InputError, match="pixel_origin is required: 'corner'.*'center'") as err:
            rs.Camera.colmap("PINHOLE", [800, 790, 320, 240], 640, 480, **missing)  # type: ignore[arg-type]
        assert err.value.argument == "pixel_origin"
    with pytest.raises(rs.InputError, match="pixel_origin must be 'corner' or 'center', got 'top-left'"):
        rs.Camera.colmap("PINHOLE", [800, 790, 320, 240], 640, 480, pixel_origin="top-left")  # type: ignore[arg-type]
    # the JSON form is COLMAP's convention unless it says otherwise
    d = {"model": "PINHOLE", "params": [800, 790, 320, 240], "width": 640, "height": 480}
    assert rs.Camera.from_dict(d).params[2] == 319.5
    assert rs.Camera.from_dict({**d, "pixel_origin": "center"}).params[2] == 320.0


@pytest.mark.parametrize("name", rs.Camera.COLMAP_MODELS)
def test_center_keeps_every_colmap_models_parameters(name: str) -> None:
    model_id, _ = MODEL_IDS[name]
    # the intrinsics and the few shape parameters by name, every distortion coefficient small
    named = {"f": 500.0, "fx": 500.0, "fy": 510.0, "cx": 320.25, "cy": 240.75, "omega": 0.9, "alpha": 0.6,
             "beta": 1.1}
    small = [0.01, -0.002, 1e-4, -1e-4, 1e-4, -1e-5, 2e-5, -2e-5, 1e-5, 3e-5, -3e-5, 1e-5]
    coefficients = iter(small)
    params = [named[n] if n in named else next(coefficients) for n in COLMAP_CAMERA_MODELS[model_id][1]]
    corner = rs.Camera.colmap(name, params, 640, 480, pixel_origin="corner")
    center = rs.Camera.colmap(name, params, 640, 480, pixel_origin="center")
    assert center.model == corner.model
    shift = np.array([0.5 if n in ("cx", "cy") else 0.0 for n in corner.param_names])
    np.testing.assert_array_equal(center.params, corner.params + shift)
    assert center.to_colmap() is not None


# --- finding the model ---------------------------------------------------------------------------------------------


def test_a_folder_with_no_model_or_several_says_so(model: Model, tmp_path: Path) -> None:
    with pytest.raises(rs.InputError, match="no COLMAP model in .*cameras, images and points3D") as err:
        read_colmap(tmp_path)
    assert err.value.argument == "path"
    write_bin(model, tmp_path / "0")
    copy_text(tmp_path / "1")
    with pytest.raises(rs.InputError, match=r"holds 2 COLMAP models \(0, 1\); pass the folder of one"):
        read_colmap(tmp_path)
    with pytest.raises(rs.InputError, match="cannot read .*nowhere: no such folder"):
        read_colmap(tmp_path / "nowhere")
    with pytest.raises(rs.InputError, match="is a file; pass the folder"):
        read_colmap(tmp_path / "0" / "images.bin")
    (tmp_path / "1" / "points3D.txt").unlink()
    with pytest.raises(rs.InputError, match="holds an incomplete COLMAP model: points3D.txt missing"):
        read_colmap(tmp_path / "1")


# --- broken files --------------------------------------------------------------------------------------------------


def test_a_broken_text_model_is_named_by_file_and_line(model: Model, tmp_path: Path) -> None:
    copy_text(tmp_path)
    lines = (MODEL / "images.txt").read_text().splitlines()
    lines[4] = lines[4].replace(" 5 14table.jpeg", " 99 14table.jpeg")
    (tmp_path / "images.txt").write_text("\n".join(lines) + "\n")
    with pytest.raises(rs.InputError, match=r"images.txt:5: camera 99 is not in cameras.txt") as err:
        read_colmap(tmp_path)
    assert err.value.argument == "path"
    lines[4] = lines[4].replace(" 99 14table.jpeg", " 5 14table.jpeg").replace("0.965575", "0.96x")
    (tmp_path / "images.txt").write_text("\n".join(lines) + "\n")
    with pytest.raises(rs.InputError, match=r"images.txt:5: expected numbers, got '0.96x 0.00163509"):
        read_colmap(tmp_path)
    (tmp_path / "images.txt").write_bytes((MODEL / "images.txt").read_bytes().replace(b"14table", b"14t\xffble"))
    with pytest.raises(rs.InputError, match=r"images.txt:5: not UTF-8 text"):
        read_colmap(tmp_path)


def test_a_missing_3d_point_names_the_image(model: Model, tmp_path: Path) -> None:
    gone = int(model.images[2][5][model.images[2][5] >= 0][0])
    lines = (MODEL / "points3D.txt").read_text().splitlines()
    copy_text(tmp_path / "txt")
    (tmp_path / "txt" / "points3D.txt").write_text(
        "\n".join(l for l in lines if not l.startswith(f"{gone} ")) + "\n")
    with pytest.raises(rs.InputError, match=rf"images.txt:\d+: image \d+ \(\S+\) refers to 3D point {gone}.*"
                                            r"which is not in points3D.txt"):
        read_colmap(tmp_path / "txt")
    fewer = Model(model.cameras, model.images, [p for p in model.points if p[0] != gone])
    name = model.images[2][3]
    with pytest.raises(rs.InputError, match=rf"images.bin: image record \d+ at byte \d+: image \d+ \({name}\)"
                                            rf" refers to 3D point {gone}.*which is not in points3D.bin"):
        read_colmap(write_bin(fewer, tmp_path / "bin"))


@pytest.mark.parametrize("file", FILES)
def test_a_truncated_binary_file_names_the_file_and_byte(model: Model, binary: Path, tmp_path: Path,
                                                         file: str) -> None:
    data = (binary / f"{file}.bin").read_bytes()
    for cut in (3, 8 + 30, len(data) // 2, len(data) - 1):
        write_bin(model, tmp_path)
        (tmp_path / f"{file}.bin").write_bytes(data[:cut])
        with pytest.raises(rs.InputError, match=rf"{file}.bin: truncated( at byte \d+|: it declares)") as err:
            read_colmap(tmp_path)
        assert err.value.argument == "path"
    # and bytes after the last record
    (tmp_path / f"{file}.bin").write_bytes(data + b"\0" * 5)
    with pytest.raises(rs.InputError, match=rf"{file}.bin: 5 bytes after the last of its \d+ "):
        read_colmap(tmp_path)


def test_a_camera_model_resect_does_not_read_is_named(model: Model, tmp_path: Path) -> None:
    cameras = list(model.cameras)
    cameras[1] = (cameras[1][0], "EQUIRECTANGULAR", 768, 1024, [768.0, 1024.0])
    with pytest.raises(rs.InputError, match=r"cameras.bin: camera record 1 at byte \d+: camera \d+ has COLMAP's "
                                            r"camera model EQUIRECTANGULAR, which resect does not support"):
        read_colmap(write_bin(Model(cameras, model.images, model.points), tmp_path / "fov"))
    data = bytearray(cameras_bin(model))
    struct.pack_into("<i", data, 8 + 4, 42)
    write_bin(model, tmp_path / "42")
    (tmp_path / "42" / "cameras.bin").write_bytes(bytes(data))
    with pytest.raises(rs.InputError, match=r"cameras.bin: camera record 0 at byte 8: camera \d+ has the unknown "
                                            r"camera model id 42 \(COLMAP's are 0 to 17\)"):
        read_colmap(tmp_path / "42")
    copy_text(tmp_path / "txt")
    (tmp_path / "txt" / "cameras.txt").write_text("1 EQUIRECTANGULAR 768 1024 768 1024\n")
    with pytest.raises(rs.InputError, match=r"cameras.txt:1: camera 1 has COLMAP's camera model EQUIRECTANGULAR"):
        read_colmap(tmp_path / "txt")
    (tmp_path / "txt" / "cameras.txt").write_text("1 PINHOLE 768 1024 800 800 384\n")
    with pytest.raises(rs.InputError, match=r"cameras.txt:1: camera 1: COLMAP model PINHOLE takes 4 parameters"):
        read_colmap(tmp_path / "txt")
