"""The real COLMAP model of tests/data/colmap-boxes through the estimation entry points, rows as COLMAP has them
(repeated points included): nothing refused, and the poses agree with COLMAP's bundle adjustment."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import resect as rs

MODEL = Path(__file__).parent / "data" / "colmap-boxes"


@pytest.fixture(scope="module")
def images() -> list[rs.colmap.ColmapImage]:
    return rs.colmap.read_colmap(MODEL)


def repeated_rows(image: rs.colmap.ColmapImage) -> int:
    _, counts = np.unique(image.object_points, axis=0, return_counts=True)
    return int((counts - 1).sum())


def test_the_model_repeats_points(images) -> None:
    # the rows as COLMAP has them: a 3D point seen at two keypoints of one image, or two points at one position
    assert sum(repeated_rows(im) > 0 for im in images) == len(images)


def test_solve_pnp_takes_every_image_and_agrees_with_colmap(images) -> None:
    errors = []
    for im in images:
        pose = rs.solve_pnp(im.object_points, im.image_points, im.camera)
        assert len(pose.residuals) == len(im.object_points)
        errors.append(rs.metrics.rotation_angle_deg(pose.R, im.pose.R))
    assert max(errors) < 0.005 and float(np.median(errors)) < 0.001, errors


def test_the_batch_takes_every_image(images) -> None:
    obj = np.vstack([im.object_points for im in images])
    px = np.vstack([im.image_points for im in images])
    offsets = np.r_[0, np.cumsum([len(im.object_points) for im in images])]
    result = rs.solve_pnp_batch(obj, px, offsets, [im.camera for im in images], np.arange(len(images)))
    assert result.ok.all(), result.error
    for i, im in enumerate(images):
        assert rs.metrics.rotation_angle_deg(result.pose(i).R, im.pose.R) < 0.005


@pytest.mark.parametrize("n", [4, 5, 6])
def test_the_fast_path_answers_what_the_full_search_answers(images, n) -> None:
    # seeded subsets of distinct 3D points: auto's answer and its ambiguity verdict are those of its full search
    rng = np.random.default_rng(n)
    for im in images:
        _, first = np.unique(im.object_points, axis=0, return_index=True)
        for _ in range(12):
            rows = rng.choice(first, n, replace=False)
            obj, px = im.object_points[rows], im.image_points[rows]
            try:
                auto = rs.solve_pnp(obj, px, im.camera)
            except rs.ResectError:
                continue
            full = rs.solve_pnp(obj, px, im.camera, fast_path=False)
            assert full.stats["path"] == "full"
            assert np.radians(rs.metrics.rotation_angle_deg(auto.R, full.R)) < 1e-9, (im.name, rows)
            # the translation to 1e-8 of its length: at 4 points its weakest direction is the least well determined
            # part of the pose (differences about 1e-7 of its standard deviation, the rounding of the gradient there)
            assert np.linalg.norm(auto.t - full.t) < 1e-8 * np.linalg.norm(full.t), (im.name, rows)
            assert auto.ambiguous == full.ambiguous, (im.name, rows)


def test_four_point_poses_that_are_off_are_not_trusted(images) -> None:
    # seeded 4-point subsets of distinct points, no sigma given: a pose more than 5 deg or 10 % of the viewing depth
    # from COLMAP's is bad; most bad poses must say so (not trusted), few good ones may
    rng = np.random.default_rng(4)
    bad_flags, good_flags = [], []
    for im in images:
        _, first = np.unique(im.object_points, axis=0, return_index=True)
        depth = float(np.median(im.pose.transform(im.object_points)[:, 2]))
        for _ in range(50):
            rows = rng.choice(first, 4, replace=False)
            try:
                pose = rs.solve_pnp(im.object_points[rows], im.image_points[rows], im.camera)
            except rs.ResectError:
                continue
            off = (rs.metrics.rotation_angle_deg(pose.R, im.pose.R) > 5.0
                   or np.linalg.norm(pose.center - im.pose.center) > 0.1 * depth)
            (bad_flags if off else good_flags).append(not pose.trusted)
    assert len(bad_flags) >= 10
    assert np.mean(bad_flags) >= 0.8, (np.mean(bad_flags), len(bad_flags))
    assert np.mean(good_flags) <= 0.2, np.mean(good_flags)
