"""The ``resect`` command's entry point ([project.scripts] in pyproject.toml), outside the resect package so that it
runs before any of resect's imports: a Ctrl-C while numpy, the compiled core or the command line load ends the
command as one during its work does (``resect.cli.main``), with exit code 130 and one line on stderr, no
traceback."""

import sys


def _interrupted() -> int:
    print("resect: interrupted", file=sys.stderr)
    return 130


def main() -> int:
    """``resect.cli.main`` once resect is imported; 130 and one line for a Ctrl-C at any moment of the two."""
    try:
        from resect.cli import main as run

        return run()
    except KeyboardInterrupt:
        return _interrupted()
