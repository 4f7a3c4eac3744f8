"""Ctrl-C at any moment of the ``resect`` command, its imports included: exit code 130 and the one line
``resect: interrupted``, no traceback. The command runs as its console script does (the ``[project.scripts]`` entry
point of pyproject.toml, imported and called in a fresh interpreter); a ``sitecustomize`` interrupts it while a
given module is being imported, by raising KeyboardInterrupt or by sending the process a real SIGINT, so the moment
is the same on every run."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from common import ROOT

try:
    import tomllib
except ImportError:  # Python < 3.11
    tomllib = None

SITECUSTOMIZE = textwrap.dedent('''
    import os
    import signal
    import sys

    class _Interrupt:
        """Interrupts the import of the module RESECT_TEST_INTERRUPT_AT names (once)."""

        def find_spec(self, name, path=None, target=None):
            if name == os.environ.get("RESECT_TEST_INTERRUPT_AT"):
                del os.environ["RESECT_TEST_INTERRUPT_AT"]
                if os.environ.get("RESECT_TEST_INTERRUPT_HOW") == "signal":
                    os.kill(os.getpid(), signal.SIGINT)  # Python raises KeyboardInterrupt at the next bytecode
                    return None
                raise KeyboardInterrupt
            return None

    sys.meta_path.insert(0, _Interrupt())
''')


def _as_at_a_terminal() -> None:
    """SIGINT at its default in the child, as a terminal gives it: a shell without job control starts background
    commands with SIGINT ignored, and Python then leaves it ignored (no KeyboardInterrupt to test)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _entry_point() -> tuple[str, str]:
    """The module and function of the ``resect`` console script."""
    text = (ROOT / "pyproject.toml").read_text()
    if tomllib is not None:
        target = tomllib.loads(text)["project"]["scripts"]["resect"]
    else:
        target = next(line.split("=", 1)[1].strip().strip('"') for line in text.splitlines()
                      if line.startswith("resect ="))
    module, function = target.split(":")
    return module, function


def _run_script(tmp_path: Path, args: list[str], at: str | None, how: str = "raise") -> subprocess.CompletedProcess:
    """``resect ARGS`` as its console script runs it, interrupted while ``at`` is imported."""
    (tmp_path / "sitecustomize.py").write_text(SITECUSTOMIZE)
    module, function = _entry_point()
    script = f"import sys\nfrom {module} import {function}\nsys.exit({function}())\n"
    paths = [str(tmp_path), *[p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(paths), "MPLBACKEND": "Agg"}
    env.pop("RESECT_TEST_INTERRUPT_AT", None)
    if at is not None:
        env["RESECT_TEST_INTERRUPT_AT"] = at
        env["RESECT_TEST_INTERRUPT_HOW"] = how
    return subprocess.run([sys.executable, "-c", script, *args], capture_output=True, text=True, env=env,
                          cwd=tmp_path, timeout=300, preexec_fn=_as_at_a_terminal)


def test_the_script_runs_uninterrupted(tmp_path: Path) -> None:
    run = _run_script(tmp_path, ["--version"], None)
    assert run.returncode == 0 and run.stdout.startswith("resect "), run.stderr


@pytest.mark.parametrize("how", ["raise", "signal"])
@pytest.mark.parametrize("at", ["numpy", "numpy.linalg", "resect", "resect._resect", "resect.cli", "argparse"])
def test_ctrl_c_while_the_command_imports(tmp_path: Path, at: str, how: str) -> None:
    run = _run_script(tmp_path, ["--version"], at, how)
    assert (run.returncode, run.stdout, run.stderr) == (130, "", "resect: interrupted\n")


@pytest.mark.parametrize("how", ["raise", "signal"])
def test_ctrl_c_while_a_command_imports_matplotlib(tmp_path: Path, how: str) -> None:
    pytest.importorskip("matplotlib", reason="the report imports matplotlib")
    run = _run_script(tmp_path, ["report", str(ROOT / "examples" / "crane-monitoring"), "--out",
                                 str(tmp_path / "report")], "matplotlib", how)
    assert (run.returncode, run.stderr) == (130, "resect: interrupted\n")


def test_ctrl_c_while_the_command_works(tmp_path: Path) -> None:
    """A real SIGINT from outside, once the command is at work: the same exit."""
    (tmp_path / "sitecustomize.py").write_text("")
    module, function = _entry_point()
    script = (f"import sys, time\nfrom {module} import {function}\nfrom resect.cli import commands\n"
              "def wait(args):\n    print('ready', flush=True)\n    time.sleep(60)\n    return 0\n"
              f"commands._cmd_demo = wait\nsys.exit({function}())\n")
    proc = subprocess.Popen([sys.executable, "-c", script, "demo"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=_as_at_a_terminal)
    try:
        assert proc.stdout is not None and proc.stdout.readline() == "ready\n"
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert (proc.returncode, err) == (130, "resect: interrupted\n")
