"""mkdocs hook: the benchmark figures recorded under bench/results/ are served as figures/bench/<benchmark>/<file>,
so the guide shows the plots the benchmarks wrote without a copy of them in docs/."""

from __future__ import annotations

from pathlib import Path

from mkdocs.structure.files import File

RESULTS = Path(__file__).resolve().parents[1] / "bench" / "results"


def on_files(files, config):
    for png in sorted(RESULTS.glob("*/*.png")):
        uri = f"figures/bench/{png.parent.name}/{png.name}"
        files.append(File.generated(config, uri, abs_src_path=str(png)))
    return files
