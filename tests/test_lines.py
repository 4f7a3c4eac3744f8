"""Points and lines from Python: solve_pnp and ransac_pnp with lines=(line_points, line_pixels). A steel frame seen as
its edges: exact without noise, lines alone, more accurate than its few points at 1 px, outlying edges removed by
RANSAC, arguments that do not go with lines named."""

import numpy as np
import pytest

import resect as rs

CAMERA = rs.Camera.opencv(np.array([[800.0, 0, 640], [0, 800, 480], [0, 0, 1]]), [-0.05, 0.01, 0, 0])


def _frame() -> tuple[np.ndarray, np.ndarray]:
    """A 4 x 3 x 2 m box: its 12 edges and two braces as world lines (the edges' end points), and 4 points."""
    corners = np.array([[x, y, z] for x in (0, 4) for y in (0, 3) for z in (0, 2)], float)
    edges = [(a, b) for a in range(8) for b in range(a + 1, 8) if np.sum(corners[a] != corners[b]) == 1]
    braces = [(0, 7), (1, 6)]
    lines = np.array([[corners[a], corners[b]] for a, b in edges + braces])
    points = np.array([[1.0, 1.0, 0.5], [3.0, 2.0, 1.5], [2.0, 0.5, 1.0], [0.5, 2.5, 1.8]])
    return lines, points


def _view(seed: int, noise_px: float) -> tuple[rs.Pose, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    lines, points = _frame()
    centre = np.array([2.0, 1.5, 1.0]) + rng.uniform([-3, -3, 9], [3, 3, 12])
    forward = np.array([2.0, 1.5, 1.0]) - centre  # looking at the box's centre
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0, 0, 1.0])
    right /= np.linalg.norm(right)
    truth = rs.Pose.from_center(np.array([right, np.cross(forward, right), forward]), centre)

    def pixels(world: np.ndarray) -> np.ndarray:
        return CAMERA.project(truth.transform(world)) + rng.normal(0, noise_px, (len(world), 2))
    line_pixels = pixels(lines.reshape(-1, 3)).reshape(-1, 2, 2)
    return truth, lines, line_pixels, points, pixels(points)


def _rotation_deg(a: rs.Pose, b: rs.Pose) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(a.R.T @ b.R) - 1) / 2, -1, 1))))


def test_noise_free_points_and_lines_and_lines_alone_are_exact() -> None:
    for seed in range(5):
        truth, lines, line_pixels, points, image = _view(seed, 0.0)
        both = rs.solve_pnp(points, image, CAMERA, lines=(lines, line_pixels))
        alone = rs.solve_pnp(None, None, CAMERA, lines=(lines, line_pixels))
        for pose in (both, alone):
            assert np.allclose(pose.R, truth.R, atol=1e-9) and np.allclose(pose.t, truth.t, atol=1e-8)
            assert pose.fit_ok and not pose.ambiguous, pose.warnings
        assert both.residuals is not None and len(both.residuals) == len(points) + len(lines)


def test_edges_beat_four_points_at_one_pixel() -> None:
    points_only, with_lines, covered = [], [], 0
    for seed in range(40):
        truth, lines, line_pixels, points, image = _view(100 + seed, 1.0)
        points_only.append(_rotation_deg(rs.solve_pnp(points, image, CAMERA), truth))
        pose = rs.solve_pnp(points, image, CAMERA, lines=(lines, line_pixels), sigma_px=1.0)
        with_lines.append(_rotation_deg(pose, truth))
        assert pose.covariance is not None
        covered += with_lines[-1] <= 3 * np.degrees(np.sqrt(np.max(np.linalg.eigvalsh(pose.covariance[:3, :3]))))
    assert np.median(with_lines) < 0.5 * np.median(points_only), (np.median(with_lines), np.median(points_only))
    assert covered >= 38


def test_ransac_removes_outlying_edges_and_points() -> None:
    truth, lines, line_pixels, points, image = _view(7, 0.5)
    rng = np.random.default_rng(7)
    extra = rng.uniform([0, 0, 0], [4, 3, 2], (16, 3))
    extra_image = CAMERA.project(truth.transform(extra)) + rng.normal(0, 0.5, (16, 2))
    points, image = np.vstack([points, extra]), np.vstack([image, extra_image])
    bad_lines = np.array([1, 4, 9])
    line_pixels = line_pixels.copy()
    line_pixels[bad_lines] += rng.uniform(30, 60, (3, 2, 2))
    image[[0, 5, 11]] += 40.0
    pose = rs.ransac_pnp(points, image, CAMERA, lines=(lines, line_pixels), threshold_px=3.0)
    assert pose.inliers is not None and pose.line_inliers is not None
    assert not pose.line_inliers[bad_lines].any() and pose.line_inliers.sum() == len(lines) - 3
    assert not pose.inliers[[0, 5, 11]].any() and pose.inliers.sum() == len(points) - 3
    assert _rotation_deg(pose, truth) < 0.2


def test_arguments_that_do_not_go_with_lines_are_named() -> None:
    _, lines, line_pixels, points, image = _view(1, 0.0)
    with pytest.raises(rs.InputError) as e:
        rs.solve_pnp(points, image, CAMERA, method="epnp", lines=(lines, line_pixels))
    assert e.value.argument == "method"
    with pytest.raises(rs.InputError) as e:
        rs.solve_pnp(points, image, CAMERA, lines=(lines, line_pixels[:-1]))
    assert e.value.argument == "lines"
    with pytest.raises(rs.InputError) as e:
        rs.solve_pnp(points, image, CAMERA, lines=(lines[:, :, :2], line_pixels))
    assert e.value.argument == "line_points"
    degenerate = line_pixels.copy()
    degenerate[2, 1] = degenerate[2, 0]
    with pytest.raises(rs.InputError) as e:
        rs.solve_pnp(points, image, CAMERA, lines=(lines, degenerate))
    assert e.value.argument == "line_pixels"
    with pytest.raises(rs.InputError):
        rs.solve_pnp(points[:1], image[:1], CAMERA, lines=(lines[:1], line_pixels[:1]))


def test_too_few_features_report_their_counts() -> None:
    _, lines, line_pixels, points, image = _view(2, 0.0)
    with pytest.raises(rs.InputError) as e:
        rs.solve_pnp(points[:1], image[:1], CAMERA, lines=(lines[:1], line_pixels[:1]))
    assert (e.value.reason, e.value.points, e.value.lines, e.value.required) == ("too_few_features", 1, 1, 3)
