"""The type stubs match the compiled module (mypy's stubtest), the package type-checks under ``mypy --strict``, and
the method-name Literal types list exactly the names the solvers accept."""

from __future__ import annotations

import subprocess
import sys
import typing

import resect as rs
from common import ROOT


def test_stubtest_passes() -> None:
    run = subprocess.run([sys.executable, "-m", "mypy.stubtest", "resect", "--mypy-config-file", "pyproject.toml",
                          "--allowlist", "python/stubtest-allowlist.txt"], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stdout + run.stderr


def test_package_passes_mypy_strict() -> None:
    run = subprocess.run([sys.executable, "-m", "mypy", "--strict", "--config-file", "pyproject.toml",
                          "python/resect", "python/_resect_cli"], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stdout + run.stderr


def test_method_literals_name_the_runtime_methods() -> None:
    assert typing.get_args(rs.PnpMethod) == rs.PNP_METHODS
    assert typing.get_args(rs.GpnpMethod) == rs.GPNP_METHODS
    assert typing.get_args(rs.Np3pCase) == rs.NP3P_CASES
