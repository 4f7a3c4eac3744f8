"""OpenCV, imported when first needed: it is a dependency of the ``track`` extra only."""

from __future__ import annotations

import importlib
from types import ModuleType

#: How to install what the tracking applications need.
INSTALL_HINT = "pip install 'resect[track]' (or pip install opencv-python-headless)"


def cv2() -> ModuleType:
    """The ``cv2`` module, or a ModuleNotFoundError saying which extra brings it."""
    try:
        return importlib.import_module("cv2")
    except ImportError:
        raise ModuleNotFoundError(f"marker tracking needs OpenCV (cv2), which is not installed: {INSTALL_HINT}",
                                  name="cv2") from None


def dictionary(name: str) -> object:
    """OpenCV's predefined ArUco dictionary of this canonical name (``DICT_4X4_50``)."""
    aruco = cv2().aruco
    return aruco.getPredefinedDictionary(getattr(aruco, name))
