"""Prior knowledge of a pose for :func:`resect.solve_pnp` (``prior=``): the arguments checked here, each error
naming its argument, before the core builds its :class:`_resect.PosePrior`."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _resect
from ._validate import as_array, as_positive_float, input_error


class _PosePriorType(type):
    """``isinstance(x, PosePrior)`` holds for the core's priors, which ``PosePrior(...)`` returns."""

    def __instancecheck__(cls, instance: Any) -> bool:
        return isinstance(instance, _resect.PosePrior)


def _direction(value: Any, name: str) -> list[float] | None:
    if value is None:
        return None
    v = as_array(value, name, shape=(3,))
    scale = float(np.max(np.abs(v)))
    if scale == 0:
        raise input_error(f"{name} {v.tolist()} is not a direction (all zero)", reason="not_a_direction",
                          argument=name, index=0, value=v.tolist())
    scaled: list[float] = (v / scale).tolist()  # scaled: the core's norm cannot overflow
    return scaled


def _pair(value: Any, sigma: Any, name: str, sigma_name: str) -> float | None:
    if (value is None) != (sigma is None):
        missing = sigma_name if sigma is None else name
        raise input_error(f"{name} and {sigma_name} go together: give both or neither ({missing} is missing)",
                          argument=missing)
    return None if sigma is None else as_positive_float(sigma, sigma_name)


class PosePrior(metaclass=_PosePriorType):
    """A prior on the pose: an approximate camera ``center`` (world units) with ``center_sigma``, the direction of
    ``gravity`` in the camera frame (any length; ``gravity_world``, default (0, 0, -1), the same direction in the
    world) with ``gravity_sigma_deg``, an ``attitude`` (a rotation world -> camera) with ``attitude_sigma_deg``.
    Each value goes with its sigma (finite and > 0); a missing partner, a wrong shape, a NaN, a zero direction or
    a matrix that is no rotation raises :class:`InputError` naming the argument. Returns the core's prior."""

    def __new__(cls, center: Any = None, center_sigma: Any = None, gravity: Any = None,  # type: ignore[misc]
                gravity_sigma_deg: Any = None, attitude: Any = None, attitude_sigma_deg: Any = None,
                gravity_world: Any = None) -> _resect.PosePrior:
        c = None if center is None else as_array(center, "center", shape=(3,)).tolist()
        cs = _pair(center, center_sigma, "center", "center_sigma")
        g = _direction(gravity, "gravity")
        gs = _pair(gravity, gravity_sigma_deg, "gravity", "gravity_sigma_deg")
        gw = _direction(gravity_world, "gravity_world")
        if gw is not None and g is None:
            # the core's words (resect_core::refine::prior::GRAVITY_WORLD_WITHOUT_GRAVITY)
            raise input_error("gravity_world needs gravity (the same direction in the camera frame): gravity is "
                              "missing", argument="gravity")
        a = None if attitude is None else as_array(attitude, "attitude", shape=(3, 3))
        asd = _pair(attitude, attitude_sigma_deg, "attitude", "attitude_sigma_deg")
        try:
            return _resect.PosePrior(c, cs, g, gs, None if a is None else a.tolist(), asd, gw)
        except _resect.InputError as exc:
            if exc.argument is None and a is not None and "attitude" in str(exc):
                exc.argument = "attitude"
            raise
