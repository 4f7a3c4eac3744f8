"""The JSON forms of cameras and problems: every camera of every model round-trips through to_dict/from_dict (and
JSON text) bit for bit; problem_to_dict round-trips through read_problem; the schema tables match docs/formats.md."""

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import resect as rs
from common import ROOT
from resect import camera as camera_module
from resect._colmap_models import colmap_model_params
from resect.io import POSE_FIELDS, PROBLEM_FIELDS

PROPERTY = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def finite(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


FOCAL, CENTRE, SMALL = finite(1.0, 1e5), finite(-1e4, 1e4), finite(-0.5, 0.5)
SIZES = st.one_of(st.none(), st.tuples(st.integers(1, 100_000), st.integers(1, 100_000)))

#: Parameters in each registered model's order (``Camera.model_params``); photogrammetric draws its size inside.
PARAMS = {
    "pinhole": st.tuples(FOCAL, FOCAL, CENTRE, CENTRE, finite(-100, 100)),
    "opencv": st.tuples(FOCAL, FOCAL, CENTRE, CENTRE, finite(-100, 100), *[SMALL] * 14),
    "fisheye": st.tuples(FOCAL, FOCAL, CENTRE, CENTRE, *[SMALL] * 4),
    "fov": st.tuples(FOCAL, FOCAL, CENTRE, CENTRE, finite(-3.1, 3.1)),
    "division": st.tuples(FOCAL, FOCAL, CENTRE, CENTRE, SMALL),
    "thin_prism_fisheye": st.tuples(FOCAL, FOCAL, CENTRE, CENTRE, *[SMALL] * 8),
    "rad_tan_thin_prism_fisheye": st.tuples(FOCAL, FOCAL, CENTRE, CENTRE, *[SMALL] * 12),
    "eucm": st.tuples(FOCAL, FOCAL, CENTRE, CENTRE, finite(0.0, 1.0), finite(0.01, 10.0)),
}


@st.composite
def photogrammetric(draw):
    w, h = draw(st.integers(1, 20_000)), draw(st.integers(1, 20_000))
    f, px, py = draw(finite(1.0, 500.0)), draw(finite(1e-4, 0.1)), draw(finite(1e-4, 0.1))
    return (f, px, py, float(w), float(h), draw(finite(-5, 5)), draw(finite(-5, 5)), *[draw(SMALL) for _ in range(6)])


PARAMS["photogrammetric"] = photogrammetric()


def test_every_registered_model_has_a_strategy_and_a_form():
    assert set(PARAMS) == set(rs.Camera.MODELS)
    assert set(camera_module.PARAMS_FORMS) == set(rs.Camera.MODELS)
    assert set(camera_module.COLMAP_FORMS) == set(rs.Camera.COLMAP_MODELS)


def assert_same(back, cam):
    assert back.model == cam.model
    assert back.params.tobytes() == cam.params.tobytes()  # bit for bit, the sign of zero included
    assert (back.width, back.height) == (cam.width, cam.height)


def round_trip(cam):
    d = cam.to_dict()
    assert_same(rs.Camera.from_dict(d), cam)
    text = json.dumps(d, allow_nan=False)  # plain JSON: no NaN, no numpy scalars
    assert_same(rs.Camera.from_dict(json.loads(text)), cam)


@pytest.mark.parametrize("model", rs.Camera.MODELS)
@PROPERTY
@given(data=st.data())
def test_to_dict_from_dict_reproduces_every_camera_of_every_model(model, data):
    params = data.draw(PARAMS[model])
    size = (int(params[3]), int(params[4])) if model == "photogrammetric" else data.draw(SIZES)
    cam = rs.Camera.from_params(model, params, *(size or (None, None)))
    round_trip(cam)


@pytest.mark.parametrize("name", rs.Camera.COLMAP_MODELS)
@PROPERTY
@given(data=st.data())
def test_to_dict_from_dict_reproduces_every_colmap_camera(name, data):
    names = colmap_model_params(name)
    draw = {"f": FOCAL, "fx": FOCAL, "fy": FOCAL, "cx": CENTRE, "cy": CENTRE, "alpha": finite(0.0, 1.0),
            "beta": finite(0.01, 10.0), "omega": finite(-3.1, 3.1)}
    params = [data.draw(draw.get(n, SMALL)) for n in names]
    w, h = data.draw(st.integers(1, 100_000)), data.draw(st.integers(1, 100_000))
    origin = data.draw(st.sampled_from(["corner", "center"]))
    cam = rs.Camera.colmap(name, params, w, h, pixel_origin=origin)
    round_trip(cam)
    # the COLMAP form itself, as a file gives it
    d = {"model": name, "params": params, "width": w, "height": h, "pixel_origin": origin}
    assert_same(rs.Camera.from_dict(json.loads(json.dumps(d))), cam)


def test_the_named_forms_give_the_constructors_cameras():
    K = [[800.0, 0.5, 319.5], [0.0, 790.0, 239.5], [0.0, 0.0, 1.0]]
    cases = [
        ({"model": "pinhole", "fx": 800, "fy": 790, "cx": 319.5, "cy": 239.5, "skew": 0.5},
         rs.Camera.pinhole(800, 790, 319.5, 239.5, skew=0.5)),
        ({"model": "opencv", "K": K, "dist": [-0.2, 0.05, 1e-3, -1e-3, 0.01], "width": 640, "height": 480},
         rs.Camera.opencv(K, [-0.2, 0.05, 1e-3, -1e-3, 0.01], 640, 480)),
        ({"model": "opencv", "K": K}, rs.Camera.opencv(K)),
        ({"model": "fisheye", "K": K, "dist": [0.05, -0.01, 0.002, -0.0005]},
         rs.Camera.fisheye(K, [0.05, -0.01, 0.002, -0.0005])),
        ({"model": "photogrammetric", "f_mm": 57.516, "pixel_mm": 0.00414, "width": 8688, "height": 5792,
          "dx_mm": 0.2898, "dy_mm": -1.7181, "k1": -0.1259, "k2": -0.1309}, rs.Camera.crane_paper()),
        ({"model": "simple_radial", "params": [800, 320, 240, -0.05], "width": 640, "height": 480},
         rs.Camera.colmap("SIMPLE_RADIAL", [800, 320, 240, -0.05], 640, 480, pixel_origin="corner")),
    ]
    for d, cam in cases:
        assert_same(rs.Camera.from_dict(d), cam)
        round_trip(rs.Camera.from_dict(d))


def test_to_dict_leaves_out_an_unknown_size():
    d = rs.Camera.example("pinhole").to_dict()
    assert d == {"model": "pinhole", "params": [800.0, 790.0, 319.5, 239.5, 0.0]}
    assert all(type(v) is float for v in d["params"])


def test_a_registered_model_name_takes_its_own_parameters_and_a_capital_name_colmaps():
    with pytest.raises(rs.InputError, match=r"^camera.params: expected 5 numbers, got 4$"):
        rs.Camera.from_dict({"model": "pinhole", "params": [800, 800, 320, 240]})
    with pytest.raises(rs.InputError, match=r"^camera.params: expected 8 numbers, got 13$"):
        rs.Camera.from_dict({"model": "OPENCV", "params": [1.0] * 13, "width": 640, "height": 480})
    with pytest.raises(rs.InputError, match=r"^cameras\[2\].fy: missing"):
        rs.Camera.from_dict({"model": "pinhole", "fx": 800, "cx": 0, "cy": 0}, "cameras[2]")


@settings(max_examples=100, deadline=None)
@given(n=st.integers(1, 30), seed=st.integers(0, 2**32 - 1), truth=st.booleans(), model=st.sampled_from(
    rs.Camera.MODELS))
def test_problem_to_dict_round_trips_through_a_file(tmp_path_factory, n, seed, truth, model):
    rng = np.random.default_rng(seed)
    cam = rs.Camera.example(model) if model != "photogrammetric" else rs.Camera.crane_paper()
    pose = rs.Pose.from_quaternion(rng.normal(size=4) / 2 + [1, 0, 0, 0], rng.normal(size=3)) if truth else None
    if pose is not None:
        pose = rs.Pose.from_quaternion(pose.quaternion / np.linalg.norm(pose.quaternion), pose.t)
    problem = rs.io.Problem(cam, rng.normal(size=(n, 3)) * 1e3, rng.uniform(0, 640, (n, 2)),
                            [f"p{i}" for i in range(n)], pose, f"case{seed}")
    path = tmp_path_factory.mktemp("p") / "problem.json"
    path.write_text(json.dumps(rs.io.problem_to_dict(problem)))
    back = rs.io.read_problem(path)
    assert_same(back.camera, cam)
    assert back.object_points.tobytes() == problem.object_points.tobytes()
    assert back.image_points.tobytes() == problem.image_points.tobytes()
    assert back.point_ids == problem.point_ids and back.name == problem.name
    if pose is None:
        assert back.pose_true is None
    else:
        assert back.pose_true.R.tobytes() == pose.R.tobytes() and back.pose_true.t.tobytes() == pose.t.tobytes()


FORMATS = (ROOT / "docs" / "formats.md").read_text(encoding="utf-8")


def test_formats_md_lists_every_camera_form_with_its_fields():
    for name in rs.Camera.COLMAP_MODELS:
        assert f"{name} ({', '.join(colmap_model_params(name))})" in FORMATS, name
    for model in rs.Camera.MODELS:
        assert f"`{model}` ({', '.join(rs.Camera.model_params(model))})" in FORMATS, model
    for model, fields in camera_module.NAMED_FORMS.items():
        names = [f'"{f.name}"' + ("" if f.required else "?") for f in fields if f.name != "model"]
        assert f'{{"model": "{model}", {", ".join(names)}}}' in FORMATS, model


def test_formats_md_lists_every_problem_field():
    for f in (*PROBLEM_FIELDS, *POSE_FIELDS):
        assert f"`{f.name}`" in FORMATS, f.name


@pytest.mark.parametrize("path", [None, 3, b"problem.json", ["problem.json"]])
def test_the_readers_refuse_what_is_not_a_path_naming_it(path):
    for reader in (rs.io.read_problem, rs.io.read_colmap):
        with pytest.raises(rs.InputTypeError, match=r"^path must be a (file|folder)'s path, got ") as err:
            reader(path)
        assert isinstance(err.value, TypeError) and isinstance(err.value, rs.InputError)
        assert err.value.argument == "path"
