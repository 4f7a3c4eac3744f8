"""No Rust panic crosses into Python: the bindings turn one into rs.ResectError (the development build has a
deliberately panicking function behind the `test-panic` feature; `make develop` builds with it)."""

import pytest

import resect as rs
from resect import _resect


def test_a_panic_inside_the_core_is_a_resect_error() -> None:
    with pytest.raises(rs.ResectError) as info:
        _resect._panic_for_tests()
    assert "internal error" in str(info.value) and "deliberate panic" in str(info.value)
    # the module still works after it
    s = rs.sim.wang_zhao_scene(n=6, seed=1)
    assert rs.solve_pnp(s.object_points, s.image_points, s.camera).rms < 1e-6
