"""The HTML report of a measurement project (``resect report PROJECT --out DIR``): one self-contained file (the
figures embedded as PNG data URIs, drawn with matplotlib) with

1. a summary table: per epoch, its images, targets, significant displacements and the largest one;
2. the scene in 3D: control and target points, camera stations and their viewing directions;
3. the image residual vectors of every photo (control points, and targets of the reference epoch);
4. the pose precision per station and epoch (centre and angles, one sigma);
5. the deformation vectors of every epoch against the reference in two views (along the girder X-Z, across Y-Z),
   exaggerated, with their 95% error ellipses, significant ones in red; and the table of every displacement.
"""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from ..measure import MeasureResult

#: The 95% quantile of chi-square with 2 degrees of freedom: the scale of a 2D 95% error ellipse is its root.
CHI2_2_95 = 5.991464547107979


def _png(fig: Any) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _scene_figure(r: MeasureResult) -> str:
    import matplotlib.pyplot as plt

    p = r.project
    fig = plt.figure(figsize=(8, 6))
    ax = fig.add_subplot(projection="3d")
    c = np.array(list(p.control_points.values()))
    t = np.array(list(p.target_points.values()))
    ax.scatter(*c.T, marker="^", s=50, color="tab:blue", label="control points")
    ax.scatter(*t.T, marker="o", s=20, color="tab:orange", label="target points")
    ref = [i for i in r.images if i.epoch == p.reference_epoch]
    extent = np.ptp(np.vstack([c, t]), axis=0).max()
    for i in ref:
        o = i.pose.center
        d = i.pose.R[2] * 0.25 * extent
        ax.scatter(*o, marker="s", s=40, color="black")
        ax.quiver(*o, *d, color="black", linewidth=1.2)
        ax.text(*o, f"  {i.image.split('-')[-1]}", fontsize=9)
    ax.set_xlabel(f"X [{p.units}]")
    ax.set_ylabel(f"Y [{p.units}]")
    ax.set_zlabel(f"Z [{p.units}]")
    ax.set_title("Scene: control and target points, camera stations and viewing directions")
    ax.legend(loc="upper left")
    return _png(fig)


def _residual_figures(r: MeasureResult) -> list[tuple[str, str]]:
    import matplotlib.pyplot as plt

    p = r.project
    out = []
    scale = 500.0
    for i in r.images:
        cam = p.cameras[i.camera]
        image = next(im for e in p.epochs if e.name == i.epoch for im in e.images if im.name == i.image)
        fig, ax = plt.subplots(figsize=(6, 4))
        uv = np.array([image.observations[pid] for pid in i.control_ids])
        ax.quiver(uv[:, 0], uv[:, 1], i.residuals_px[:, 0] * scale, i.residuals_px[:, 1] * scale, angles="xy",
                  scale_units="xy", scale=1, color="tab:blue", label="control")
        pts = r.points[i.epoch]
        k = [ep.name for ep in p.epochs].index(i.epoch)
        idx = [im.name for im in p.epochs[k].images].index(i.image)
        for tid, x in pts.items():
            if idx in x.images:
                j = x.images.index(idx)
                u, v = image.observations[tid]
                e = x.residuals[j] * scale
                ax.annotate("", (u + e[0], v + e[1]), (u, v),
                            arrowprops={"arrowstyle": "->", "color": "red" if x.outlier[j] else "tab:orange"})
                ax.plot(u, v, ".", color="tab:orange", markersize=3)
        ax.set_xlim(0, cam.width or uv[:, 0].max() * 1.1)
        ax.set_ylim(cam.height or uv[:, 1].max() * 1.1, 0)
        ax.set_aspect("equal")
        ax.set_title(f"{i.image}: residuals x{scale:.0f} (rms {i.pose.rms:.2f} px)")
        ax.set_xlabel("u [px]")
        ax.set_ylabel("v [px]")
        out.append((i.image, _png(fig)))
    return out


def _precision_figure(r: MeasureResult) -> str:
    import matplotlib.pyplot as plt

    p = r.project
    names = [i.image for i in r.images]
    sc = np.array([i.pose.std_center for i in r.images])
    sa = np.array([i.pose.std_angles_deg for i in r.images]) * 3600.0
    x = np.arange(len(names))
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for k, lab in enumerate("XYZ"):
        a1.bar(x + (k - 1) * 0.27, sc[:, k], width=0.27, label=f"sigma {lab}")
    for k, lab in enumerate(("alpha", "beta", "gamma")):
        a2.bar(x + (k - 1) * 0.27, sa[:, k], width=0.27, label=f"sigma {lab}")
    a1.set_ylabel(f"centre [{p.units}]")
    a2.set_ylabel("angle [arcsec]")
    a1.legend(fontsize=8)
    a2.legend(fontsize=8)
    a2.set_xticks(x, names, rotation=45, ha="right")
    a1.set_title("Pose precision per station and epoch (one sigma, first order)")
    return _png(fig)


def _ellipse(ax: Any, centre: NDArray[np.float64], cov2: NDArray[np.float64], scale: float, color: str) -> None:
    vals, vecs = np.linalg.eigh(cov2)
    t = np.linspace(0, 2 * np.pi, 60)
    circle = np.stack([np.cos(t), np.sin(t)])
    pts = vecs @ (np.sqrt(np.clip(vals, 0, None) * CHI2_2_95)[:, None] * circle) * scale
    ax.plot(centre[0] + pts[0], centre[1] + pts[1], color=color, linewidth=0.8)


def _deformation_figure(r: MeasureResult, epoch: str) -> str:
    import matplotlib.pyplot as plt

    p = r.project
    disp = [d for d in r.displacements if d.epoch == epoch]
    ref = r.points[p.reference_epoch]
    extent = np.ptp(np.array([x.point for x in ref.values()]), axis=0).max()
    biggest = max([np.linalg.norm(d.vector) for d in disp] + [1e-12])
    scale = 0.08 * extent / biggest
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, (a, b), title in zip(axes, ((0, 2), (1, 2)), ("along the girder (X-Z)", "across (Y-Z)")):
        for d in disp:
            x0 = ref[d.target].point[[a, b]]
            v = d.vector[[a, b]] * scale
            color = "tab:red" if d.significant else "tab:gray"
            ax.plot(*x0, "o", color="tab:orange", markersize=3)
            ax.annotate("", x0 + v, x0, arrowprops={"arrowstyle": "->", "color": color})
            _ellipse(ax, x0 + v, d.covariance[np.ix_([a, b], [a, b])], scale, color)
        ax.set_aspect("equal")
        ax.set_xlabel(f"{'XYZ'[a]} [{p.units}]")
        ax.set_ylabel(f"{'XYZ'[b]} [{p.units}]")
        ax.set_title(f"{epoch} - {p.reference_epoch}, {title}")
    fig.suptitle(f"Displacements x{scale:.0f} with 95% error ellipses; red: significant "
                 f"(chi-square test, alpha = {p.significance})", fontsize=10)
    return _png(fig)


def _table(header: list[str], rows: list[list[Any]]) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


_STYLE = """
body { font-family: sans-serif; margin: 2em; color: #222; max-width: 1100px; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }
th { background: #eee; }
td.sig { color: #b00; font-weight: bold; }
img { max-width: 100%; display: block; margin: 0.5em 0; }
.grid { display: flex; flex-wrap: wrap; gap: 0.5em; }
.grid img { width: 48%; }
"""

# Marks the page once every image has decoded (a browser test reads it back).
_SCRIPT = """
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var ok = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length;
  document.body.setAttribute('data-images', imgs.length);
  document.body.setAttribute('data-images-loaded', ok);
});
"""


def build_html(r: MeasureResult) -> str:
    """The report as one HTML string."""
    p = r.project
    u = p.units
    summary = []
    for e in p.epochs:
        disp = [d for d in r.displacements if d.epoch == e.name]
        sig = [d for d in disp if d.significant]
        big = max(disp, key=lambda d: np.linalg.norm(d.vector), default=None)
        summary.append([e.name + (" (reference)" if e.name == p.reference_epoch else ""), len(e.images),
                        len(r.points[e.name]), f"{len(sig)} / {len(disp)}" if disp else "-",
                        f"{np.linalg.norm(big.vector):.2f} ({big.target})" if big else "-",
                        ", ".join(r.missing[e.name]) or "-"])
    # every image's pose is solved with sigma_px, so it carries its precision
    poses = [[i.image, *(f"{v:.1f}" for v in i.pose.center),
              *(f"{v:.2f}" for v in cast("NDArray[np.float64]", i.pose.std_center)),
              *(f"{v:.4f}" for v in i.pose.euler_yxz_deg),
              *(f"{3600 * v:.1f}" for v in cast("NDArray[np.float64]", i.pose.std_angles_deg)),
              f"{i.pose.rms:.3f}"] for i in r.images]
    disp_rows = []
    truth = p.truth.get("displacements_mm", {}) if isinstance(p.truth, dict) else {}
    for d in r.displacements:
        row = [d.epoch, d.target, *(f"{v:.2f}" for v in d.vector), *(f"{v:.2f}" for v in d.std),
               f"{d.statistic:.2f}", f"{d.p_value:.3g}", "yes" if d.significant else "no"]
        if truth:
            row.append(" ".join(f"{v:.2f}" for v in truth.get(d.epoch, {}).get(d.target, [])))
        disp_rows.append(row)
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'>",
        f"<title>{html.escape(p.name)}: deformation report</title><style>{_STYLE}</style>",
        f"<script>{_SCRIPT}</script></head><body>",
        f"<h1>{html.escape(p.name)}: deformation report</h1>",
        f"<p>{html.escape(p.description)}</p>",
        f"<p>Image noise sigma {p.sigma_px} px; reference epoch {html.escape(p.reference_epoch)}; a displacement "
        f"d is significant when d<sup>T</sup> (S<sub>e</sub> + S<sub>ref</sub>)<sup>-1</sup> d &gt; "
        f"chi<sup>2</sup><sub>{1 - p.significance:g}</sub>(3) = {r.threshold:.3f}.</p>",
        "<h2>Summary</h2>",
        _table(["epoch", "images", "targets", "significant", f"largest displacement [{u}]", "not intersected"],
               summary),
        "<h2>Scene</h2>", f"<img alt='scene' src='{_scene_figure(r)}'>",
        "<h2>Pose precision</h2>", f"<img alt='pose precision' src='{_precision_figure(r)}'>",
        _table(["image", "X", "Y", "Z", "sX", "sY", "sZ", "alpha", "beta", "gamma", "s_alpha\"", "s_beta\"",
                "s_gamma\"", "rms px"], poses),
        "<h2>Deformation</h2>",
    ]
    for e in p.epochs:
        if e.name != p.reference_epoch:
            parts.append(f"<img alt='deformation {html.escape(e.name)}' src='{_deformation_figure(r, e.name)}'>")
    header = ["epoch", "target", f"dX [{u}]", "dY", "dZ", "sdX", "sdY", "sdZ", "T", "p", "significant"]
    if truth:
        header.append("simulated")
    parts.append(_table(header, disp_rows))
    parts.append("<h2>Image residuals</h2><div class='grid'>")
    for name, src in _residual_figures(r):
        parts.append(f"<img alt='residuals {html.escape(name)}' src='{src}'>")
    parts.append("</div></body></html>")
    return "\n".join(parts)


def write_report(r: MeasureResult, out_dir: str | Path) -> Path:
    """Write ``report.html`` into ``out_dir``; returns its path."""
    import matplotlib

    matplotlib.use("Agg")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "report.html"
    path.write_text(build_html(r), encoding="utf-8")
    return path
