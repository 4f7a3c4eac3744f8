"""The COLMAP TEXT reader on a real model (tests/data/colmap-boxes, see its SOURCE.md): its images, cameras,
poses and correspondences, resect's pixel convention, and the poses ransac_pnp finds on every image."""

from pathlib import Path

import numpy as np
import pytest

import resect as rs
from resect.colmap import COLMAP_PIXEL_OFFSET, read_colmap

MODEL = Path(__file__).parent / "data" / "colmap-boxes"


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1.0, 1.0))))


@pytest.fixture(scope="module")
def images() -> list:
    return read_colmap(MODEL)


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
    assert any(abs(v - (cx - COLMAP_PIXEL_OFFSET)) < 1e-12 for v in params.values())
    assert any(abs(v - (cy - COLMAP_PIXEL_OFFSET)) < 1e-12 for v in params.values())
    assert any(abs(v - f) < 1e-12 for v in params.values())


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


def test_a_broken_model_is_named_by_file_and_line(tmp_path: Path) -> None:
    for name in ("cameras.txt", "images.txt", "points3D.txt"):
        (tmp_path / name).write_text((MODEL / name).read_text())
    lines = (MODEL / "images.txt").read_text().splitlines()
    lines[4] = lines[4].replace(" 5 14table.jpeg", " 99 14table.jpeg")
    (tmp_path / "images.txt").write_text("\n".join(lines) + "\n")
    with pytest.raises(rs.InputError, match=r"images.txt:5: camera 99 is not in cameras.txt") as err:
        read_colmap(tmp_path)
    assert err.value.argument == "folder"
    with pytest.raises(rs.InputError, match="cannot read"):
        read_colmap(tmp_path / "nowhere")
