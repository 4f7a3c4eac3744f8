"""Figures of the benchmarks (matplotlib, imported only here: ``pip install resect[plot]``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterator

#: A benchmark's results as its JSON holds them.
Report = dict[str, Any]


def _series(report: Report, experiment: str, coplanar: bool,
            key: str) -> Iterator[tuple[str, list[Any], list[float]]]:
    rows = [c for c in report["cells"] if c["experiment"] == experiment and c["coplanar"] == coplanar]
    xs = [c["x"] for c in rows]
    enough = 0.5 * report["trials"]  # a method that applied to fewer scenes of a cell is left out of it
    for m in report["methods"]:
        ys = [c["methods"][m][key] if c["methods"].get(m, {}).get("trials", 0) >= enough else None for c in rows]
        if any(y is not None for y in ys):
            yield m, xs, [float("nan") if y is None else y for y in ys]


def _style(method: str) -> dict[str, Any]:
    if method in ("lm-from-truth", "angular-from-truth"):
        return {"color": "black", "linestyle": "--", "linewidth": 1.5}
    if method.startswith(("opencv", "poselib")):
        return {"linestyle": ":", "marker": "x", "markersize": 4}
    return {"linestyle": "-", "marker": "o", "markersize": 3}


def wang_zhao_figures(report: Report, out: Path) -> list[Path]:
    """Figs. 6-10 of the crane paper: mean errors against n and sigma, correct-pose rate against tilt."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    specs = [("points", "number of points n (sigma = 3 px)", "fig6_7_points"),
             ("noise", "pixel noise sigma (px, n = 4)", "fig8_9_noise")]
    for experiment, xlabel, name in specs:
        fig, axes = plt.subplots(2, 3, figsize=(17, 9))
        for row, coplanar in enumerate((False, True)):
            for col, (key, ylabel) in enumerate((("median_pos_pct", "median position error (%)"),
                                                 ("median_att_deg", "median attitude error (deg)"),
                                                 ("bad_rate", "bad poses (e_att >= 10 deg)"))):
                ax = axes[row, col]
                for m, xs, ys in _series(report, experiment, coplanar, key):
                    ax.plot(xs, ys, label=m, **_style(m))
                ax.set_xlabel(xlabel)
                ax.set_ylabel(ylabel)
                ax.set_title(("coplanar" if coplanar else "non-coplanar") + f": {ylabel}")
                if key != "bad_rate":
                    ax.set_yscale("log")
                ax.grid(True, alpha=0.3)
        axes[0, 2].legend(fontsize=7, ncol=2)
        fig.suptitle(f"Wang & Zhao 2019 protocol, {report['trials']} scenes per point")
        fig.tight_layout()
        path = out / f"{name}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    fig, ax = plt.subplots(figsize=(8, 5))
    for m, xs, ys in _series(report, "tilt", False, "correct_rate"):
        ax.plot(xs, [100 * y for y in ys], label=m, **_style(m))
    ax.set_xlabel("attitude angle (deg)")
    ax.set_ylabel("correct poses (e_att < 5 deg), %")
    ax.set_title(f"Fig. 10 protocol: n = 4, sigma = 2 px, {report['trials']} scenes per angle")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    path = out / "fig10_tilt.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    written.append(path)
    return written


def chen_chang_figures(report: Report, out: Path) -> list[Path]:
    """Figs. 5a-b, 6a/7c and 7a of Chen & Chang 2004 on our runs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def series(experiment: str, key: str, n: int | None = None,
               s_deg: float | None = None) -> Iterator[tuple[str, list[Any], list[float]]]:
        rows = [c for c in report["cells"] if c["experiment"] == experiment and (n is None or c["n"] == n)
                and (s_deg is None or c["s_deg"] == s_deg)]
        methods = list(rows[0]["methods"]) if rows else []
        for m in methods:
            yield m, [c["x"] for c in rows], [c["methods"][m].get(key) or float("nan") for c in rows]

    written = []
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.5))
    for ax, key, label in ((axes[0], "mean_distance_error", "mean 3D distance error (sqrt eq. 18)"),
                           (axes[1], "mean_iterations", "mean iterations")):
        for m, xs, ys in series("rotation", key):
            ax.plot(xs, ys, label=m, **_style(m))
        ax.set_xlabel("W_sim (deg), noise-free, n = 50")
        ax.set_ylabel(label)
        ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    written.append(out / "fig5_rotation.png")
    fig.savefig(written[-1], dpi=90)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(13, 4.5))
    for ax, s_deg in zip(axes, (0.0, 1.0)):
        for m, xs, ys in series("k", "mean_distance_error", s_deg=s_deg):
            ax.plot(xs, ys, label=m, **_style(m))
        ax.set_xlabel(f"K (triples of Algorithm 1), S = {s_deg:g} deg, W = 50, n = 50")
        ax.set_ylabel("mean 3D distance error")
        ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    written.append(out / "fig6_7c_k.png")
    fig.savefig(written[-1], dpi=90)
    plt.close(fig)

    ns = sorted({c["n"] for c in report["cells"] if c["experiment"] == "noise"})
    fig, axes = plt.subplots(2, len(ns), figsize=(5 * len(ns), 8.5))
    for col, n in enumerate(ns):
        for row, (key, label) in enumerate((("median_rot_deg", "median rotation error (deg)"),
                                            ("success_rate", "success (rotation error < 1 deg)"))):
            ax = axes[row, col]
            for m, xs, ys in series("noise", key, n=n):
                ax.plot(xs, ys, label=m, **_style(m))
            ax.set_xlabel(f"S_sim (deg), W = 50, n = {n}")
            ax.set_ylabel(label)
            if key != "success_rate":
                ax.set_yscale("log")
            ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    written.append(out / "fig7_noise.png")
    fig.savefig(written[-1], dpi=90)
    plt.close(fig)
    return written


def chen_chang_stereo_figure(stereo: Report, out: Path) -> Path:
    """Figs. 13b / 14c of Chen & Chang 2004 in simulation: the matching curves of five pixels of device A in device
    B's image, with B's measured pixel of the same point (first noisy draw of each experiment)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    exps = [e for e in stereo["experiments"] if e["sigma_px"] > 0]
    fig, axes = plt.subplots(1, len(exps), figsize=(5.5 * len(exps), 5.2), squeeze=False)
    for ax, e in zip(axes[0], exps):
        for k, c in enumerate(e["first_trial_curves"]):
            curve = np.asarray(c["curve_b"])
            if len(curve):
                ax.plot(curve[:, 0], curve[:, 1], lw=1, color=f"C{k}")
            d = e["curve_distances_px"]["first_trial"][k]
            ax.plot(*c["pixel_b"], "x", color=f"C{k}", ms=8, label=f"point {k + 1}: {d:.2f} px from its curve")
        u0, u1, v0, v1 = e["image_domain_b"]
        ax.set_xlim(u0, u1)
        ax.set_ylim(v1, v0)
        ax.set_aspect("equal")
        name = "experiment 2, B slanted 10 deg" if e["slant_deg"] else "experiment 1, parallel pair"
        ax.set_title(f"{name}: matching curves in B, sigma = {e['sigma_px']:g} px", fontsize=9)
        ax.set_xlabel("u (px)")
        ax.set_ylabel("v (px)")
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    path = out / "section6_matching_curves.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def speed_figure(report: Report, out: Path) -> Path:
    """Median time per call against n (log-log): ``auto`` and the PnP peers, and ``auto``'s scaling run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 4.5))
    rows = report["pnp"]
    names = sorted({k for r in rows for k in r["times_us"]})
    for name in names:
        xs = [r["n"] for r in rows if name in r["times_us"]]
        ys = [r["times_us"][name] for r in rows if name in r["times_us"]]
        axes[0].plot(xs, ys, label=name, **_style(name))
    axes[0].set_xlabel("number of points n (crane scenes, sigma = 1 px)")
    axes[0].set_ylabel("median time per call from Python (us)")
    scaling = report["scaling"]
    ns = [int(n) for n in scaling["times_us"]]
    axes[1].plot(ns, list(scaling["us_per_point"].values()), label="resect-auto", **_style("resect-auto"))
    for name, peer in scaling.get("peers", {}).items():
        axes[1].plot([int(n) for n in peer["us_per_point"]], list(peer["us_per_point"].values()), label=name,
                     **_style(name))
    axes[1].set_xlabel("number of points n")
    axes[1].set_ylabel("median time per point (us)")
    for ax in axes:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    path = out / "speed.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
