"""The manylinux check of `make wheel`: ``auditwheel show`` on the built wheel must report it consistent with a
manylinux platform tag no newer than the one in the wheel's name (the oldest glibc the wheel claims to run on).

Usage: python tests/wheel_audit.py AUDITWHEEL WHEEL; prints auditwheel's verdict on one line, exits 1 unless the
wheel is compliant."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

TAG = re.compile(r"manylinux_(\d+)_(\d+)_(\w+)")
CONSISTENT = re.compile(r'is consistent with the following platform tag: "([^"]+)"')


def main(auditwheel: str, wheel: str) -> int:
    run = subprocess.run([auditwheel, "show", wheel], capture_output=True, text=True)
    report = " ".join(run.stdout.split())  # auditwheel wraps its sentences
    if run.returncode != 0:
        print(f"wheel_audit: auditwheel show failed ({run.returncode}): {report} {run.stderr.strip()}", file=sys.stderr)
        return 1
    found = CONSISTENT.search(report)
    claimed = TAG.search(Path(wheel).name)
    if claimed is None:
        print(f"wheel_audit: {Path(wheel).name} has no manylinux tag in its name", file=sys.stderr)
        return 1
    if found is None or TAG.fullmatch(found.group(1)) is None:
        print(f"wheel_audit: auditwheel reports no manylinux compliance: {report}", file=sys.stderr)
        return 1
    audited = TAG.fullmatch(found.group(1))
    assert audited is not None
    if (int(audited[1]), int(audited[2])) > (int(claimed[1]), int(claimed[2])) or audited[3] != claimed[3]:
        print(f"wheel_audit: the wheel's name claims {claimed[0]}, auditwheel finds only {found.group(1)}: {report}",
              file=sys.stderr)
        return 1
    print(report[: found.end()] + ".")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1], sys.argv[2]))
