"""Smoke test of an installed wheel (run by `make wheel` from outside the source tree): the package imports from
site-packages, solves a pose and refuses bad input, and the ``resect`` command runs from its console script."""

import subprocess
import sys
from pathlib import Path

import numpy as np

import resect as rs

assert "site-packages" in rs.__file__, rs.__file__
cam = rs.Camera.pinhole(800, 800, 319.5, 239.5, width=640, height=480)
scene = rs.sim.wang_zhao_scene(n=8, noise_px=0.0, seed=1)
pose = rs.solve_pnp(scene.object_points, scene.image_points, scene.camera)
assert rs.metrics.rotation_angle_deg(scene.pose_true.R, pose.R) < 1e-7
try:
    rs.solve_pnp(scene.object_points[:2], scene.image_points[:2], cam)
except rs.InputError:
    pass
else:
    raise AssertionError("two points were accepted")
script = Path(sys.executable).parent / "resect"
version = subprocess.run([str(script), "--version"], capture_output=True, text=True, check=True).stdout
assert version == f"resect {rs.__version__}\n", version
import _resect_cli  # the console script's entry point, installed beside the package

assert "site-packages" in _resect_cli.__file__, _resect_cli.__file__
print(f"resect {rs.__version__} wheel OK")
