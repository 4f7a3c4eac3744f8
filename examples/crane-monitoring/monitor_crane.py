"""The crane monitoring project: every image's pose, every target intersected in every epoch, each epoch compared
with the reference (chi-square test on the displacement with its covariance), and the HTML report."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from resect import measure, report


def main() -> None:
    project = measure.read_project(Path(__file__).resolve().parent)
    result = measure.measure(project)
    with tempfile.TemporaryDirectory() as tmp:
        page = report.write_report(result, Path(tmp) / "report")
        print(f"report: {page.name}, {'ok' if page.stat().st_size > 10_000 else 'too small'}")
    significant = [d for d in result.displacements if d.significant]
    print(f"{len(result.images)} images, {len(result.displacements)} displacements tested, "
          f"{len(significant)} significant at threshold {result.threshold:.2f}")
    for d in significant:
        print(f"  {d.epoch} {d.target:<4} |d| = {np.linalg.norm(d.vector):5.1f} mm  T = {d.statistic:6.1f}")


if __name__ == "__main__":
    main()
