"""What an error says besides its message: the reason and the fields of the core's error as attributes, one test
per cause reachable from Python, each with the class, the attributes and the message as it reads."""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
import pytest

import resect as rs


def raised(kind: type[rs.ResectError], call: Callable[[], Any]) -> rs.ResectError:
    """The error of ``kind`` that ``call`` raises, its attributes checked against the declared ones."""
    with pytest.raises(kind) as info:
        call()
    err = info.value
    undeclared = [name for name in vars(err) if not hasattr(rs.ResectError, name)]
    assert not undeclared, f"attributes not declared on ResectError: {undeclared}"
    return err


def attributes(err: rs.ResectError) -> dict[str, Any]:
    return dict(vars(err))


@pytest.fixture
def scene() -> Any:
    return rs.sim.wang_zhao_scene(n=8, noise_px=0.0, seed=11)


@pytest.fixture
def device() -> Any:
    return rs.sim.chen_chang_scene(n_rays=10, seed=1)


def test_the_class_holds_none_for_every_attribute() -> None:
    names = ("reason", "argument", "index", "value", "actual", "expected", "reference", "parameter", "requirement",
             "what", "name", "choices", "method", "required", "hint", "distinct", "total", "coplanar",
             "in_front", "behind", "configuration", "count")
    for cls in (rs.ResectError, rs.InputError, rs.DegenerateError, rs.NoSolutionError):
        assert all(getattr(cls, n) is None for n in names), cls
    # an error raised by hand has them all None, and its attributes can be set
    err = rs.InputError("by hand")
    assert err.reason is None and err.argument is None and str(err) == "by hand"


def test_length_mismatch(scene, device) -> None:
    err = raised(rs.InputError, lambda: rs.solve_pnp(scene.object_points, scene.image_points[:7], scene.camera))
    assert attributes(err) == {"reason": "length_mismatch", "argument": "image_points", "actual": 7,
                               "reference": "object_points", "expected": 8}
    assert str(err) == "object_points has 8 rows but image_points has 7; give one image point per object point"
    # the same from the other entry points of a central camera
    for call in (lambda: rs.refine_pose(scene.pose_true, scene.object_points, scene.image_points[:7], scene.camera),
                 lambda: rs.ransac_pnp(scene.object_points, scene.image_points[:7], scene.camera, seed=1)):
        again = raised(rs.InputError, call)
        assert attributes(again) == attributes(err) and str(again) == str(err)
    err = raised(rs.InputError, lambda: rs.solve_gpnp(device.object_points[:9], device.rays))
    assert (err.reason, err.argument, err.actual, err.expected) == ("length_mismatch", "rays", 10, 9)
    assert str(err) == "object_points has 9 points but rays has 10; give one ray per object point"
    err = raised(rs.InputError, lambda: rs.ransac_pnp(scene.object_points, scene.image_points, scene.camera,
                                                      scores=[1.0, 2.0], seed=1))
    assert (err.reason, err.argument, err.actual, err.expected) == ("length_mismatch", "scores", 2, 8)
    assert str(err) == "object_points has 8 points but scores has 2; give one score per object point"


@pytest.mark.parametrize("form", ["float64", "list", "fortran"])
def test_not_finite(scene, form) -> None:
    obj = scene.object_points.copy()
    obj[3, 1] = np.nan
    given = {"float64": obj, "list": obj.tolist(), "fortran": np.asfortranarray(obj)}[form]
    err = raised(rs.InputError, lambda: rs.solve_pnp(given, scene.image_points, scene.camera))
    assert (err.reason, err.argument, err.index) == ("not_finite", "object_points", 3)
    assert np.array_equal(err.value, obj[3], equal_nan=True)
    assert str(err) == "object_points holds a non-finite value (NaN or inf) at index (3, 1)"
    px = scene.image_points.copy()
    px[5, 0] = np.inf
    err = raised(rs.InputError, lambda: rs.ransac_pnp(scene.object_points, px, scene.camera, seed=1))
    assert (err.reason, err.argument, err.index, err.value) == ("not_finite", "image_points", 5, list(px[5]))
    assert str(err) == "image_points holds a non-finite value (NaN or inf) at index (5, 0)"


def test_not_finite_in_the_core(scene) -> None:
    scores = np.arange(8.0)
    scores[3] = np.nan
    err = raised(rs.InputError, lambda: rs.ransac_pnp(scene.object_points, scene.image_points, scene.camera,
                                                      scores=scores, seed=1))
    assert (err.reason, err.argument, err.index) == ("not_finite", "scores", 3)
    assert np.isnan(err.value).all() and len(err.value) == 1
    assert str(err) == "scores[3] = (NaN) is not finite"


def test_too_few_points(scene) -> None:
    err = raised(rs.InputError, lambda: rs.solve_pnp(scene.object_points[:3], scene.image_points[:3], scene.camera,
                                                     method="epnp"))
    assert attributes(err) == {"reason": "too_few_points", "method": "epnp", "required": 4, "actual": 3}
    assert str(err) == "epnp needs at least 4 points, got 3; add correspondences or choose another method"


def test_wrong_count(device) -> None:
    err = raised(rs.InputError, lambda: rs.np3p(device.object_points, device.rays))
    assert attributes(err) == {"reason": "wrong_count", "method": "np3p", "required": 3, "actual": 10,
                               "hint": 'use method "auto" or "chen-chang" for more'}
    assert str(err) == 'np3p solves exactly 3 correspondences, got 10; use method "auto" or "chen-chang" for more'


def test_unknown_name(scene, device) -> None:
    err = raised(rs.InputError, lambda: rs.solve_pnp(scene.object_points, scene.image_points, scene.camera,
                                                     method="nope"))
    assert attributes(err) == {"reason": "unknown_name", "argument": "method", "what": "PnP method", "name": "nope",
                               "choices": list(rs.PNP_METHODS)}
    assert str(err) == f"unknown method 'nope'; choose one of {', '.join(rs.PNP_METHODS)}"
    err = raised(rs.InputError, lambda: rs.solve_gpnp(device.object_points, device.rays, method="nope"))
    assert (err.reason, err.argument, err.what, err.name, err.choices) == (
        "unknown_name", "method", "generalized PnP method", "nope", list(rs.GPNP_METHODS))
    three = rs.Rays(device.rays.origins[:3], device.rays.directions[:3])
    err = raised(rs.InputError, lambda: rs.np3p(device.object_points[:3], three, case="bogus"))
    assert attributes(err) == {"reason": "unknown_name", "argument": "case", "what": "NP3P case", "name": "bogus",
                               "choices": list(rs.NP3P_CASES)}
    assert str(err) == f'unknown NP3P case "bogus"; choose one of: {", ".join(rs.NP3P_CASES)}'


def test_out_of_range(scene, device) -> None:
    err = raised(rs.InputError, lambda: rs.ransac_pnp(scene.object_points, scene.image_points, scene.camera,
                                                      confidence=1.0, seed=1))
    assert attributes(err) == {"reason": "out_of_range", "parameter": "confidence", "argument": "confidence",
                               "value": 1.0, "requirement": "in (0, 1), e.g. 0.9999"}
    assert str(err) == "confidence must be in (0, 1), e.g. 0.9999, got 1"
    # the core's parameters under the names the caller gave them
    err = raised(rs.InputError, lambda: rs.ransac_pnp(scene.object_points, scene.image_points, scene.camera,
                                                      threshold_px=0, seed=1))
    assert (err.reason, err.parameter, err.argument, err.value) == ("out_of_range", "threshold_px", "threshold_px",
                                                                    0.0)
    assert str(err).startswith("threshold_px must be finite and > 0 (the inlier bound")
    err = raised(rs.InputError, lambda: rs.solve_gpnp(device.object_points, device.rays, sigma_rad=-1.0))
    assert (err.reason, err.parameter, err.value) == ("out_of_range", "sigma_rad", -1.0)
    assert str(err) == "sigma_rad must be finite and > 0 (radians), got -1"


def test_too_few_distinct_points(scene) -> None:
    # eight rows at three positions: repeated points are data, but a pose needs four distinct ones
    obj = scene.object_points[[0, 1, 2, 0, 1, 2, 0, 1]]
    px = scene.image_points[[0, 1, 2, 0, 1, 2, 0, 1]]
    err = raised(rs.DegenerateError, lambda: rs.solve_pnp(obj, px, scene.camera, method="epnp"))
    assert attributes(err) == {"reason": "too_few_distinct_points", "method": "epnp", "required": 4,
                               "distinct": 3, "total": 8, "argument": "object_points"}
    assert str(err) == ("epnp needs at least 4 distinct object points and these 8 rows hold 3 distinct positions "
                        "(repeated points count once toward the minimum)")
    again = raised(rs.DegenerateError, lambda: rs.ransac_pnp(obj, px, scene.camera, seed=1))
    assert (again.reason, again.distinct, again.total) == ("too_few_distinct_points", 3, 8)


def test_behind_image_plane(scene) -> None:
    # an equidistant fisheye of 200 px focal length: pixels 400 px from the centre look 115 deg off the axis
    K = np.array([[200.0, 0.0, 320.0], [0.0, 200.0, 240.0], [0.0, 0.0, 1.0]])
    camera = rs.Camera.fisheye(K, [0.0, 0.0, 0.0, 0.0])
    angles = np.linspace(0, 2 * np.pi, 9)[:8]
    px = np.column_stack([320 + 400 * np.cos(angles), 240 + 400 * np.sin(angles)])
    err = raised(rs.InputError, lambda: rs.solve_pnp(scene.object_points, px, camera, method="epnp"))
    assert attributes(err) == {"reason": "behind_image_plane", "method": "epnp", "required": 4, "in_front": 0,
                               "behind": list(range(8))}
    assert str(err) == ("epnp works on normalized image coordinates and needs at least 4 bearings with z > 0, got 0; "
                        "bearings 0, 1, 2, 3, 4, 5, 6, 7 have z <= 0 (use dlt for such wide fields of view)")


def test_degenerate_configuration(scene, device) -> None:
    t = np.linspace(0, 1, 8)[:, None]
    line = np.array([0.0, 0.0, 5.0]) + t * np.array([1.0, 0.5, 0.2])
    err = raised(rs.DegenerateError, lambda: rs.solve_pnp(line, scene.camera.project(line), scene.camera))
    assert attributes(err) == {"reason": "degenerate_configuration", "configuration": "collinear_points"}
    assert str(err) == ("object points are collinear; a pose needs at least 3 non-collinear points (the rotation "
                        "about their line is undetermined)")
    t = np.linspace(0, 1, 10)[:, None]
    err = raised(rs.DegenerateError, lambda: rs.solve_gpnp(t * np.array([1.0, 2.0, 3.0]), device.rays))
    assert (err.reason, err.configuration) == ("degenerate_configuration", "collinear_generalized")
    assert str(err).startswith("object points are collinear (the colinear singular case of Chen & Chang")
    parallel = rs.Rays(device.rays.origins, np.tile([0.0, 0.0, 1.0], (10, 1)))
    err = raised(rs.DegenerateError, lambda: rs.solve_gpnp(device.object_points, parallel))
    assert (err.reason, err.configuration) == ("degenerate_configuration", "parallel_rays")
    assert str(err).startswith("all rays are parallel (the orthographic singular case")


def test_wrong_scene_kind() -> None:
    s = rs.sim.wang_zhao_scene(n=8, noise_px=0.0, seed=22)
    err = raised(rs.DegenerateError, lambda: rs.solve_pnp(s.object_points, s.image_points, s.camera, method="rpp"))
    assert attributes(err) == {"reason": "wrong_scene_kind", "method": "rpp", "coplanar": False}
    assert str(err) == ('rpp works on coplanar object points only and these are non-coplanar; use method "auto" or '
                        "another method for non-coplanar points")


def test_no_pose_found(device) -> None:
    # three rays in random directions: no pose puts the three points on them
    directions = np.random.default_rng(0).normal(size=(3, 3))
    rays = rs.Rays(device.rays.origins[:3], directions)
    err = raised(rs.NoSolutionError, lambda: rs.np3p(device.object_points[:3], rays))
    assert attributes(err) == {"reason": "no_pose_found", "method": "np3p", "count": 3, "what": "correspondences"}
    assert str(err) == ("np3p found no pose for these 3 correspondences; check the correspondences or try another "
                        "method")


def test_errors_known_by_their_message_only(device) -> None:
    err = raised(rs.InputError, lambda: rs.Rays(device.rays.origins[:9], device.rays.directions))
    assert attributes(err) == {"reason": "invalid_input"} and err.argument is None
    assert str(err) == "rays have 9 origins but 10 directions; give one origin per direction"


def test_checks_before_conversion_name_the_argument(scene) -> None:
    err = raised(rs.InputError, lambda: rs.solve_pnp(scene.object_points[:, :2], scene.image_points, scene.camera))
    assert attributes(err) == {"argument": "object_points"} and err.reason is None
    assert str(err) == "object_points has shape (8, 2); expected (N, 3), (N, 1, 3) or (1, N, 3)"
    err = raised(rs.InputError, lambda: rs.solve_pnp([["a", "b", "c"]] * 8, scene.image_points, scene.camera))
    assert attributes(err) == {"argument": "object_points"}
    assert str(err) == "object_points has dtype <U1; expected numbers"
    err = raised(rs.InputError, lambda: rs.ransac_pnp(scene.object_points, scene.image_points, scene.camera,
                                                      seed=-3))
    assert attributes(err) == {"argument": "seed"}
    err = raised(rs.InputError, lambda: rs.Pose(np.eye(2), np.zeros(3)))
    assert err.argument == "R" and str(err) == "R has shape (2, 2); expected (3, 3)"


def test_the_bindings_own_checks_name_the_argument(scene) -> None:
    # the compiled module reached without the Python layer's conversion: its shape check
    err = raised(rs.InputError, lambda: rs._resect.ransac_pnp(np.zeros((8, 2)), scene.image_points,
                                                              scene.camera._core, 1.0, 0.99, 100, 10, 0))
    assert attributes(err) == {"argument": "object_points"}
    assert str(err) == "object_points has shape [8, 2]; expected (N, 3)"
