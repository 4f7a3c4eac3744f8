"""COLMAP's camera models as its files know them: the model id of ``cameras.bin`` (the index in
:data:`COLMAP_CAMERA_MODELS`), the name of ``cameras.txt`` and the parameters in COLMAP's order. Which of them resect
supports is the core's business (``Camera.COLMAP_MODELS``); this table only says what COLMAP writes."""

from __future__ import annotations

#: (name, parameters) of every COLMAP camera model, indexed by COLMAP's model id.
COLMAP_CAMERA_MODELS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("SIMPLE_PINHOLE", ("f", "cx", "cy")),
    ("PINHOLE", ("fx", "fy", "cx", "cy")),
    ("SIMPLE_RADIAL", ("f", "cx", "cy", "k")),
    ("RADIAL", ("f", "cx", "cy", "k1", "k2")),
    ("OPENCV", ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2")),
    ("OPENCV_FISHEYE", ("fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4")),
    ("FULL_OPENCV", ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")),
    ("FOV", ("fx", "fy", "cx", "cy", "omega")),
    ("SIMPLE_RADIAL_FISHEYE", ("f", "cx", "cy", "k")),
    ("RADIAL_FISHEYE", ("f", "cx", "cy", "k1", "k2")),
    ("THIN_PRISM_FISHEYE", ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "sx1", "sy1")),
    ("RAD_TAN_THIN_PRISM_FISHEYE", ("fx", "fy", "cx", "cy", "k0", "k1", "k2", "k3", "k4", "k5", "p0", "p1", "s0",
                                    "s1", "s2", "s3")),
    ("SIMPLE_DIVISION", ("f", "cx", "cy", "k")),
    ("DIVISION", ("fx", "fy", "cx", "cy", "k")),
    ("SIMPLE_FISHEYE", ("f", "cx", "cy")),
    ("FISHEYE", ("fx", "fy", "cx", "cy")),
    ("EUCM", ("fx", "fy", "cx", "cy", "alpha", "beta")),
    ("EQUIRECTANGULAR", ("w", "h")),
)


def colmap_model_params(name: str) -> tuple[str, ...] | None:
    """The parameter names of the COLMAP model ``name`` (any case), or None for a name COLMAP does not have."""
    wanted = name.strip().upper()
    return next((params for model, params in COLMAP_CAMERA_MODELS if model == wanted), None)
