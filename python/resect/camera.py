"""Camera models: pixels <-> unit bearing vectors of the camera frame (x right, y down, z forward).

Pixel origin: the centre of the top-left pixel (OpenCV). Models: pinhole; OpenCV's model with up to 14
coefficients (radial-tangential, rational, thin prism, tilted sensor); OpenCV fisheye (Kannala-Brandt); FOV
(Devernay-Faugeras); the division model (Fitzgibbon); COLMAP's THIN_PRISM_FISHEYE and RAD_TAN_THIN_PRISM_FISHEYE;
every perspective COLMAP model by its COLMAP name and parameters (``Camera.colmap``, told where the parameters have
their pixel origin); the photogrammetric metric camera of the crane paper (Wang & Zhao 2019, Tables 1-2;
Heikkilae 2000).

Every model the core registers (``Camera.MODELS``, with ``Camera.COLMAP_MODELS``) is built by
``Camera.from_params``; the named constructors are thin wrappers over it.
"""

from __future__ import annotations

from typing import Any, Literal, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _resect, _schema
from ._colmap_models import colmap_model_params
from ._schema import Field
from ._validate import (MAX_IMAGE_SIDE, as_array, as_coefficients, as_count, as_finite_float, as_points,
                        input_error, type_error)

#: How many distortion coefficients OpenCV's model takes (``cv2.projectPoints``): none, 4, 5, 8, 12 or 14.
OPENCV_DIST_COUNTS: tuple[int, ...] = (0, 4, 5, 8, 12, 14)

#: Where a COLMAP camera's principal point has its origin (``Camera.colmap``): ``"corner"`` of the top-left pixel
#: (COLMAP's convention) or its ``"center"`` (resect's).
PixelOrigin = Literal["corner", "center"]


def _size(width: Any, height: Any) -> tuple[int | None, int | None]:
    if (width is None) != (height is None):
        raise input_error("give both width and height, or neither", argument="height" if height is None else "width")
    if width is None:
        return None, None
    return as_count(width, "width", 1, MAX_IMAGE_SIDE), as_count(height, "height", 1, MAX_IMAGE_SIDE)


def _pixel_origin(value: Any) -> PixelOrigin:
    if value is None:
        raise input_error("pixel_origin is required: 'corner' for COLMAP's convention (the principal point moves by "
                          "-0.5 px; move COLMAP's keypoints by -0.5 px too) or 'center' for parameters already in "
                          "resect's convention (used unchanged)", argument="pixel_origin")
    if isinstance(value, str) and value == "corner":
        return "corner"
    if isinstance(value, str) and value == "center":
        return "center"
    make = input_error if isinstance(value, str) else type_error
    raise make(f"pixel_origin must be 'corner' or 'center', got {value!r}", argument="pixel_origin")


def _unshifted(core: "_resect.Camera", model: str, params: list[float], width: int | None,
               height: int | None) -> "_resect.Camera":
    """The camera ``core`` (built by the core from COLMAP's parameters, its principal point moved by -0.5 px) with
    the principal point as COLMAP's parameters give it, exactly."""
    colmap_names = colmap_model_params(model) or ()
    ours = list(core.params)
    for name in ("cx", "cy"):
        ours[list(core.param_names).index(name)] = params[colmap_names.index(name)]
    return _resect.Camera.from_params(core.model, ours, width, height)


class Camera:
    """A central camera model. Build it with one of the class methods."""

    __slots__ = ("_core",)

    #: The names of the registered camera models, as ``model`` gives them.
    MODELS: tuple[str, ...] = tuple(_resect.CAMERA_MODELS)
    #: The COLMAP models ``colmap`` accepts.
    COLMAP_MODELS: tuple[str, ...] = tuple(_resect.COLMAP_MODELS)

    def __init__(self, core: "_resect.Camera") -> None:
        self._core = core

    @classmethod
    def from_params(cls, model: str, params: Sequence[float], width: int | None = None,
                    height: int | None = None) -> "Camera":
        """A camera of any registered model (``Camera.MODELS``) from its parameters in the order of its
        ``param_names`` (``Camera.model_params(model)``; pixels in our convention), as ``params`` gives them back."""
        p = as_array(np.ravel(params), "params")
        w, h = _size(width, height)
        return cls(_resect.Camera.from_params(str(model), p.tolist(), w, h))

    @staticmethod
    def model_params(model: str) -> tuple[str, ...]:
        """The parameter names of a registered model, in order."""
        return tuple(_resect.Camera.model_params(str(model)))

    @classmethod
    def example(cls, model: str) -> "Camera":
        """A camera of a registered model with the example calibration the model declares (no image size unless
        the size is part of the model)."""
        return cls(_resect.Camera.example(str(model)))

    @classmethod
    def pinhole(cls, fx: float, fy: float, cx: float, cy: float, width: int | None = None,
                height: int | None = None, skew: float = 0.0) -> "Camera":
        """A pinhole camera (focal lengths, principal point and skew in px)."""
        vals = [as_finite_float(v, n) for v, n in ((fx, "fx"), (fy, "fy"), (cx, "cx"), (cy, "cy"), (skew, "skew"))]
        w, h = _size(width, height)
        return cls(_resect.Camera.from_params("pinhole", vals, w, h))

    @classmethod
    def opencv(cls, K: ArrayLike, dist: ArrayLike | None = (), width: int | None = None,
               height: int | None = None) -> "Camera":
        """OpenCV's model: calibration matrix K and distortion k1 k2 p1 p2 [k3 [k4 k5 k6 [s1 s2 s3 s4 [tau_x
        tau_y]]]] as cv2 uses them.

        ``dist`` as OpenCV takes and returns it: ``None`` or an empty array for no distortion, else 4, 5, 8, 12 or
        14 coefficients as a list or an array (n,), (1, n) or (n, 1) (``cv2.calibrateCamera`` returns (1, 5); (1, 8)
        with ``CALIB_RATIONAL_MODEL``, (1, 12) with ``CALIB_THIN_PRISM_MODEL``, (1, 14) with ``CALIB_TILTED_MODEL``).
        """
        K = as_array(K, "K", shape=(3, 3))
        if abs(K[2, 0]) > 0 or abs(K[2, 1]) > 0 or K[2, 2] != 1.0 or K[1, 0] != 0.0:
            raise _resect.InputError(f"K must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]], got {K.tolist()}")
        d = as_coefficients(dist, "dist")
        if d.size not in OPENCV_DIST_COUNTS:
            raise input_error(f"dist has {d.size} coefficients; expected none, 4, 5, 8, 12 or 14 "
                              f"(k1 k2 p1 p2 [k3 [k4 k5 k6 [s1 s2 s3 s4 [tau_x tau_y]]]])", argument="dist")
        coeffs = np.zeros(14)
        coeffs[: d.size] = d
        params = [K[0, 0], K[1, 1], K[0, 2], K[1, 2], K[0, 1], *coeffs.tolist()]
        return cls(_resect.Camera.from_params("opencv", params, *_size(width, height)))

    @classmethod
    def fisheye(cls, K: ArrayLike, dist: ArrayLike | None, width: int | None = None,
                height: int | None = None) -> "Camera":
        """OpenCV's fisheye model (Kannala-Brandt, k1 k2 k3 k4), as cv2.fisheye uses it.

        ``dist``: the 4 coefficients as a list or an array (4,), (4, 1) (``cv2.fisheye.calibrate``'s D) or (1, 4);
        ``None`` or an empty array for none (the equidistant projection).
        """
        K = as_array(K, "K", shape=(3, 3))
        d = as_coefficients(dist, "dist")
        if d.size == 0:
            d = np.zeros(4)
        if d.size != 4:
            raise input_error(f"fisheye dist has {d.size} coefficients; expected none or 4 (k1 k2 k3 k4)",
                              argument="dist")
        params = [K[0, 0], K[1, 1], K[0, 2], K[1, 2], *d.tolist()]
        return cls(_resect.Camera.from_params("fisheye", params, *_size(width, height)))

    @classmethod
    def colmap(cls, model: str, params: Sequence[float], width: int, height: int, *,
               pixel_origin: PixelOrigin | None = None) -> "Camera":
        """A COLMAP camera: model name (``Camera.COLMAP_MODELS``), its parameters in COLMAP's order, image size.

        ``pixel_origin`` is required and says where ``params``' principal point has its origin:

        - ``"corner"``: COLMAP's convention, the corner of the top-left pixel (``cameras.txt`` and ``cameras.bin``
          as they are). The principal point is moved by -0.5 px to resect's convention (the centre of that pixel),
          so COLMAP's keypoints (``images.txt``, ``images.bin``) must be moved by -0.5 px too, in x and y, before
          they go to a solver; ``resect.io.read_colmap`` does both.
        - ``"center"``: the parameters are already in resect's convention and are used unchanged; keypoints must
          be in resect's convention as well. COLMAP's parameters and COLMAP's keypoints, both unchanged, are also
          consistent with each other this way.

        Mixing the two (a ``"corner"`` camera with COLMAP's keypoints unchanged) biases every pixel by half a pixel,
        which is why there is no default: a missing or unknown ``pixel_origin`` raises InputError naming it.
        """
        origin = _pixel_origin(pixel_origin)
        p = as_array(np.ravel(params), "params")
        w, h = _size(width, height)
        core = _resect.Camera.colmap(str(model), p.tolist(), w, h)
        if origin == "center":
            core = _unshifted(core, str(model), p.tolist(), w, h)
        return cls(core)

    @classmethod
    def from_pycolmap(cls, camera: Any, *, pixel_origin: PixelOrigin | None = None) -> "Camera":
        """A camera from a ``pycolmap.Camera``, read through its attributes ``model`` (a ``CameraModelId``, whose
        ``name`` is COLMAP's model name, or the name itself), ``params``, ``width`` and ``height``; pycolmap itself
        is not imported. pycolmap keeps COLMAP's pixel convention: ``pixel_origin`` as for :meth:`colmap`
        (``"corner"``, and the keypoints moved by -0.5 px; or ``"center"`` with pycolmap's keypoints unchanged)."""
        try:
            model, params, width, height = camera.model, camera.params, camera.width, camera.height
        except AttributeError:
            raise input_error(f"camera must be a pycolmap.Camera (with model, params, width and height), got "
                              f"{type(camera).__name__}", argument="camera") from None
        return cls.colmap(str(getattr(model, "name", model)), params, width, height, pixel_origin=pixel_origin)

    @classmethod
    def from_poselib(cls, camera: Any, *, pixel_origin: PixelOrigin | None = None) -> "Camera":
        """A camera from PoseLib: a camera dict (``{"model": "SIMPLE_RADIAL", "width": ..., "height": ...,
        "params": [...]}``, COLMAP's model names and parameter order) or a ``poselib.Camera`` (its
        ``model_name()``, ``params``, ``width``, ``height``). PoseLib applies the parameters as they are, so they
        carry whatever pixel origin your keypoints have: ``pixel_origin`` as for :meth:`colmap` (``"center"`` when
        you give PoseLib and resect the same keypoints; ``"corner"`` for COLMAP's calibration with COLMAP's
        keypoints moved by -0.5 px)."""
        if isinstance(camera, dict):
            missing = [k for k in ("model", "width", "height", "params") if k not in camera]
            if missing:
                raise input_error(f"the PoseLib camera dict lacks {', '.join(missing)}", argument="camera")
            model, params, width, height = camera["model"], camera["params"], camera["width"], camera["height"]
        else:
            try:
                model, params, width, height = camera.model_name(), camera.params, camera.width, camera.height
            except AttributeError:
                raise input_error(f"camera must be a PoseLib camera dict or a poselib.Camera, got "
                                  f"{type(camera).__name__}", argument="camera") from None
        return cls.colmap(str(model), params, width, height, pixel_origin=pixel_origin)

    @classmethod
    def photogrammetric(cls, f_mm: float, pixel_mm: float, width: int, height: int, dx_mm: float = 0.0,
                        dy_mm: float = 0.0, k1: float = 0.0, k2: float = 0.0, q1: float = 0.0, q2: float = 0.0,
                        s1: float = 0.0, s2: float = 0.0) -> "Camera":
        """The crane paper's metric camera: focal length and principal point offset (from the image centre, y up)
        in mm, square pixels of ``pixel_mm``, radial k1 k2, decentering q1 q2, thin prism s1 s2 (Heikkilae 2000),
        the distortion acting on normalized image coordinates."""
        w, h = _size(width, height)
        if w is None or h is None:
            raise _resect.InputError("a photogrammetric camera needs its image width and height")
        vals = [as_finite_float(v, n) for v, n in ((f_mm, "f_mm"), (pixel_mm, "pixel_mm"), (dx_mm, "dx_mm"),
                                                    (dy_mm, "dy_mm"), (k1, "k1"), (k2, "k2"), (q1, "q1"),
                                                    (q2, "q2"), (s1, "s1"), (s2, "s2"))]
        f, pixel, *rest = vals
        return cls(_resect.Camera.from_params("photogrammetric", [f, pixel, pixel, w, h, *rest]))

    @classmethod
    def crane_paper(cls) -> "Camera":
        """The calibrated Canon EOS 5DS of the crane paper (Tables 1-2)."""
        return cls.photogrammetric(57.516, 0.00414, 8688, 5792, dx_mm=0.2898, dy_mm=-1.7181, k1=-0.1259, k2=-0.1309)

    @classmethod
    def from_dict(cls, d: Any, path: str = "camera") -> "Camera":
        """A camera from one of its JSON forms (``docs/formats.md``; the tables :data:`PARAMS_FORMS`,
        :data:`NAMED_FORMS` and :data:`COLMAP_FORMS`), as ``to_dict`` writes it or as a user does. A malformed
        form raises InputError naming the field's path under ``path`` (``camera.params: expected 5 numbers, got
        4``)."""
        d = _schema.obj(d, path)
        model = _schema.text(d["model"], f"{path}.model") if "model" in d else None
        if model is None:
            raise input_error(f"{path}.model: missing", argument=f"{path}.model")
        form, fields = camera_form(model, "params" in d, path)
        v = _schema.read_fields(d, path, fields, form)
        try:
            return cls._from_fields(model, v)
        except _resect.InputError as exc:
            raise input_error(f"{path}: {exc}", argument=path) from None

    @classmethod
    def _from_fields(cls, model: str, v: dict[str, Any]) -> "Camera":
        size = (v.get("width"), v.get("height"))
        if model in PARAMS_FORMS and "params" in v:
            return cls.from_params(model, v["params"], *size)
        if model == "pinhole":
            return cls.pinhole(v["fx"], v["fy"], v["cx"], v["cy"], *size, skew=v.get("skew", 0.0))
        if model == "opencv":
            return cls.opencv(v["K"], v.get("dist", ()), *size)
        if model == "fisheye":
            return cls.fisheye(v["K"], v["dist"], *size)
        if model == "photogrammetric":
            return cls.photogrammetric(v["f_mm"], v["pixel_mm"], v["width"], v["height"],
                                       **{k: v[k] for k in _PHOTOGRAMMETRIC_OPTIONAL if k in v})
        return cls.colmap(model.upper(), v["params"], v["width"], v["height"],
                          pixel_origin=v.get("pixel_origin", "corner"))

    def to_dict(self) -> dict[str, Any]:
        """The JSON form of this camera: its model's name and parameters (:data:`PARAMS_FORMS`), and the image
        size when it is known. ``Camera.from_dict(cam.to_dict())`` is ``cam``, bit for bit."""
        d: dict[str, Any] = {"model": self.model, "params": self.params.tolist()}
        if self.width is not None:
            d["width"], d["height"] = self.width, self.height
        return d

    def to_colmap(self) -> tuple[str, list[float]] | None:
        """COLMAP's model name and parameters of this camera (COLMAP's pixel convention: the principal point moved
        back by half a pixel), or None when COLMAP has no such model (skew, photogrammetric)."""
        found = self._core.to_colmap()
        return None if found is None else (found[0], list(found[1]))

    @property
    def model(self) -> str:
        """The model name."""
        return self._core.model

    @property
    def params(self) -> NDArray[np.float64]:
        """The model parameters, in the order of ``param_names``."""
        return np.asarray(self._core.params, dtype=np.float64)

    @property
    def param_names(self) -> tuple[str, ...]:
        """The names of ``params``, in order."""
        return tuple(self._core.param_names)

    @property
    def width(self) -> int | None:
        """Image width (px), if known."""
        return self._core.width

    @property
    def height(self) -> int | None:
        """Image height (px), if known."""
        return self._core.height

    def project(self, points_cam: ArrayLike) -> NDArray[np.float64]:
        """Pixels (N, 2) of camera-frame points (N, 3); rows the model cannot image (behind the camera, outside the
        distortion's valid domain) are NaN."""
        return self._core.project(as_array(points_cam, "points_cam", columns=3))

    def unproject(self, pixels: ArrayLike) -> NDArray[np.float64]:
        """Unit bearings (N, 3) of pixels (N, 2); raises InputError naming the first pixel whose undistortion
        does not converge."""
        # the compiled module checks the values (and names the first NaN or inf)
        return self._core.unproject(as_points(pixels, "pixels", 2))

    def __repr__(self) -> str:
        p = ", ".join(f"{v:.6g}" for v in self.params)
        return f"Camera({self.model}, [{p}], size={self.width}x{self.height})"


# The JSON forms of a camera (docs/formats.md), one table per model: the fields each form takes.
_MODEL = Field("model", "text")
_SIZE = (Field("width", "size"), Field("height", "size"))
_SIZE_OPTIONAL = (Field("width", "size", required=False), Field("height", "size", required=False))
_PHOTOGRAMMETRIC_OPTIONAL = ("dx_mm", "dy_mm", "k1", "k2", "q1", "q2", "s1", "s2")

#: resect's own form of every registered model (what ``to_dict`` writes): ``params`` in the order of
#: ``Camera.model_params(model)``, in resect's pixel convention; the image size if known.
PARAMS_FORMS: dict[str, tuple[Field, ...]] = {
    m: (_MODEL, Field("params", "numbers", (len(_resect.Camera.model_params(m)),)), *_SIZE_OPTIONAL)
    for m in _resect.CAMERA_MODELS
}

#: The named forms of the registered models: the fields of ``Camera.pinhole``, ``opencv``, ``fisheye`` and
#: ``photogrammetric``.
NAMED_FORMS: dict[str, tuple[Field, ...]] = {
    "pinhole": (_MODEL, *(Field(n, "number") for n in ("fx", "fy", "cx", "cy")),
                Field("skew", "number", required=False), *_SIZE_OPTIONAL),
    "opencv": (_MODEL, Field("K", "matrix"), Field("dist", "numbers", OPENCV_DIST_COUNTS, required=False),
               *_SIZE_OPTIONAL),
    "fisheye": (_MODEL, Field("K", "matrix"), Field("dist", "numbers", (0, 4)), *_SIZE_OPTIONAL),
    "photogrammetric": (_MODEL, Field("f_mm", "number"), Field("pixel_mm", "number"), *_SIZE,
                        *(Field(n, "number", required=False) for n in _PHOTOGRAMMETRIC_OPTIONAL)),
}

#: COLMAP's form of every COLMAP model ``Camera.colmap`` accepts (the name in capitals): ``params`` in COLMAP's
#: order, the image size, and where the principal point has its origin (``"corner"``, the default, or
#: ``"center"``).
COLMAP_FORMS: dict[str, tuple[Field, ...]] = {
    m: (_MODEL, Field("params", "numbers", (len(colmap_model_params(m) or ()),)), *_SIZE,
        Field("pixel_origin", "text", required=False))
    for m in _resect.COLMAP_MODELS
}


def camera_form(model: str, has_params: bool, path: str = "camera") -> tuple[str, tuple[Field, ...]]:
    """The name and the fields of the camera form that ``model`` (and whether the object has ``params``) selects:
    a registered model's name (lower case) with ``params`` is its own form, without them its named form; any other
    name is COLMAP's (in any case)."""
    if model in PARAMS_FORMS and has_params:
        return f"the {model} model's params form", PARAMS_FORMS[model]
    if model in NAMED_FORMS:
        return f"the {model} form", NAMED_FORMS[model]
    if model.upper() in COLMAP_FORMS:
        return f"COLMAP's {model.upper()} form", COLMAP_FORMS[model.upper()]
    known = ", ".join([*PARAMS_FORMS, *COLMAP_FORMS])
    raise input_error(f"{path}.model: expected one of {known}, got {_schema.describe(model)}",
                      argument=f"{path}.model")
