"""Matplotlib figures of the report (Agg backend). Each function draws one figure from arrays it is
given and saves it to every path it is given (PNG and/or SVG, by extension); the same arrays are
written as CSV by the caller. Shared by every section of the report (and by other reports)."""

from __future__ import annotations

import functools

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.patches import Patch

DPI = 120
LEG_COLORS = ("#1f77b4", "#d62728", "#2ca02c")
STYLES = [
    dict(ls="-", marker="o"),
    dict(ls="--", marker="s"),
    dict(ls=":", marker="^"),
    dict(ls="-.", marker="D"),
    dict(ls=(0, (5, 1, 1, 1)), marker="v"),
    dict(ls=(0, (1, 1)), marker="x"),
]

# The report's style, applied around each figure function (importing this module changes no
# matplotlib setting; the CLI picks the Agg backend).
STYLE = {
    "font.size": 11,
    "axes.titlesize": 12,
    "axes.labelsize": 11,
    "legend.fontsize": 10,
    "xtick.labelsize": 10,
    "ytick.labelsize": 10,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "savefig.bbox": "tight",
    "figure.dpi": DPI,
    "svg.fonttype": "none",
    "svg.hashsalt": "pkmsens",
}


def _save(fig, paths):
    """Save to one path or a list of paths (format from the extension), then close the figure."""
    try:
        for path in [paths] if isinstance(paths, (str, bytes)) or not isinstance(paths, (list, tuple)) else paths:
            fig.savefig(path, dpi=DPI, metadata={"Date": None} if str(path).endswith(".svg") else None)
    finally:
        plt.close(fig)


def _mark_poses(ax, s_points):
    """Vertical lines and labels at Q1, O, Q2 on a diagonal plot (s = p_x = p_y = p_z)."""
    for name, s in s_points.items():
        ax.axvline(s, color="0.45", lw=0.8, ls=":", zorder=0)
        ax.text(s, 1.01, name, transform=ax.get_xaxis_transform(), ha="center", va="bottom", fontsize=10, color="0.25")


DIAG_XLABEL = "position along Q1Q2: p_x = p_y = p_z (mm)"


def diagonal_lines(
    path, s, curves, ylabel, title, s_points, coincide_note="", secondary=None, logy=False, extra=None, inside=False
):
    """curves: list of (label, y) drawn with distinct line styles so coinciding curves stay visible. inside:
    the legend (with the coincidence note as its title) inside the axes where the curves leave room, for
    figures whose curves leave a large empty area (no empty band beside the plot)."""
    fig, ax = plt.subplots(figsize=(8, 4.6))
    n = len(s)
    every = max(1, n // 12)
    for i, (label, y) in enumerate(curves):
        st = STYLES[i % len(STYLES)]
        ax.plot(
            s,
            y,
            ls=st["ls"],
            marker=st["marker"],
            markevery=(i * max(1, every // len(curves)) % every, every),
            ms=5,
            lw=1.8,
            label=label,
            color=f"C{i}",
        )
    if extra:
        extra(ax)
    ax.set_xlabel(DIAG_XLABEL)
    ax.set_ylabel(ylabel)
    if logy:
        ax.set_yscale("log")
    _mark_poses(ax, s_points)
    ax.set_title(title, pad=18)
    x_leg = 1.02
    if secondary is not None:
        f, finv, lab = secondary
        sec = ax.secondary_yaxis("right", functions=(f, finv))
        sec.set_ylabel(lab)
        x_leg = 1.16
    if inside:
        note = coincide_note or None
        ax.legend(loc="best", framealpha=0.92, title=note, title_fontsize=9, fontsize=9.5)
        _save(fig, path)
        return
    leg = ax.legend(loc="upper left", bbox_to_anchor=(x_leg, 1.0), framealpha=0.9, borderaxespad=0)
    if coincide_note:
        note = coincide_note.replace("coinciding curves: ", "coinciding curves:\n").replace("; ", "\n")
        ax.text(
            x_leg,
            0.0,
            note,
            transform=ax.transAxes,
            ha="left",
            va="bottom",
            fontsize=9,
            bbox=dict(fc="white", ec="0.7", alpha=0.9),
        )
    del leg
    _save(fig, path)


def parameter_bars(path, labels, values, ylabel, title, note=""):
    """18 bars, coloured by leg (labels end with the leg number), value printed on each bar."""
    fig, ax = plt.subplots(figsize=(9, 4.4))
    x = np.arange(len(labels))
    colors = [LEG_COLORS[int(lab[-1]) - 1] for lab in labels]
    ax.bar(x, values, color=colors, edgecolor="black", lw=0.5)
    top = max(float(np.max(values)), 1e-12)
    for xi, v in zip(x, values):
        ax.text(
            xi,
            v + 0.015 * top,
            f"{v:.3g}" if abs(v) >= 5e-4 else "0",
            ha="center",
            va="bottom",
            fontsize=8,
            rotation=90,
        )
    ax.set_xticks(x)
    ax.set_xticklabels(labels, rotation=0)
    ax.set_ylim(0, top * 1.22)
    ax.set_xlabel("design parameter q_k (legs 1, 2, 3)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(
        handles=[Patch(color=LEG_COLORS[leg], label=f"leg {leg + 1}") for leg in range(3)],
        loc="upper right",
        ncol=3,
        framealpha=0.9,
    )
    ax.grid(axis="x", visible=False)
    if note:
        ax.text(
            0.01,
            0.98,
            note,
            transform=ax.transAxes,
            ha="left",
            va="top",
            fontsize=9,
            bbox=dict(fc="white", ec="0.7", alpha=0.9),
        )
    _save(fig, path)


def machine_3d(path, geoms, titles, lo, hi, points):
    """Schematic 3-D view: guides (over the stroke), sliders, parallelogram bars, platform; cube C_u;
    Q1, O, Q2. geoms: from analysis.geometry (with 'u' and 'stroke'). Point labels are placed in
    screen space and moved apart until none overlaps another; returns the list of overlapping
    label pairs (empty)."""
    from mpl_toolkits.mplot3d import proj3d

    fig = plt.figure(figsize=(12, 5.8))
    labels = []  # (axes, text, 3-D point, colour)
    for k, (g, title) in enumerate(zip(geoms, titles)):
        ax = fig.add_subplot(1, len(geoms), k + 1, projection="3d")
        c = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        for i in range(8):
            for j in range(i + 1, 8):
                if np.sum(c[i] != c[j]) == 1:
                    ax.plot(*zip(c[i], c[j]), color="0.35", lw=1.1)
        ax.plot(*zip(points["Q1"], points["Q2"]), color="0.4", ls="--", lw=1.0)
        for name, pnt in points.items():
            ax.scatter(*pnt, color="k", s=18, depthshade=False)
            at_p = np.allclose(pnt, g["P"])
            labels.append((ax, f"{name} = P" if at_p else name, np.asarray(pnt, float), "m" if at_p else "k"))
        for i in range(3):
            col = LEG_COLORS[i]
            A, B = g["A"][i], g["B"][i]
            u = g["u"][i]
            ax.plot(*zip(A, A + u * g["stroke"]), color=col, lw=4.0, alpha=0.25, solid_capstyle="butt")  # guide
            ax.scatter(*A, color=col, marker="s", s=25, depthshade=False)
            ax.scatter(*B, color=col, marker="o", s=28, depthshade=False)
            labels.append((ax, f"A{i + 1}", np.asarray(A, float), col))
            labels.append((ax, f"B{i + 1}", np.asarray(B, float), col))
            (b1, b2), (c1, c2) = g["Bj"][i], g["Cj"][i]
            ax.plot(*zip(b1, b2), color=col, lw=2.5)
            ax.plot(*zip(c1, c2), color=col, lw=2.5)
            ax.plot(*zip(b1, c1), color=col, lw=1.6)
            ax.plot(*zip(b2, c2), color=col, lw=1.6)
            ax.plot(*zip(g["C"][i], g["P"]), color="k", lw=2.0)  # platform
        ax.scatter(*g["P"], color="m", s=40, depthshade=False)
        if not any(np.allclose(pnt, g["P"]) for pnt in points.values()):
            labels.append((ax, "P", np.asarray(g["P"], float), "m"))
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_zlabel("z (mm)")
        ax.set_title(title)
        allpts = np.vstack([c] + [np.array(g["A"])] + [np.array(g["B"])])
        m0, m1 = allpts.min(0), allpts.max(0)
        span = (m1 - m0).max() / 2
        mid = (m0 + m1) / 2
        ax.set_xlim(mid[0] - span, mid[0] + span)
        ax.set_ylim(mid[1] - span, mid[1] + span)
        ax.set_zlim(mid[2] - span, mid[2] + span)
        ax.view_init(elev=25, azim=35)
        ax.set_box_aspect((1, 1, 1))
    for i in range(3):
        fig.axes[-1].plot([], [], color=LEG_COLORS[i], lw=2, label=f"leg {i + 1} (guide, slider, parallelogram)")
    fig.axes[-1].plot([], [], color="k", lw=2, label="platform C_i-P")
    fig.axes[-1].plot([], [], color="0.35", lw=1, label="workspace cube C_u")
    fig.legend(loc="lower center", ncol=5, fontsize=9, frameon=False)
    fig.canvas.draw()
    placed, texts = [], []
    renderer = fig.canvas.get_renderer()
    for ax, text, pnt, col in labels:
        x2, y2, _ = proj3d.proj_transform(*pnt, ax.get_proj())
        px, py = ax.transData.transform((x2, y2))
        t = fig.text(
            0,
            0,
            text,
            color=col,
            fontsize=9,
            transform=None,
            ha="left",
            va="bottom",
            bbox=dict(fc="white", ec="none", alpha=0.7, pad=0.5),
        )
        for step in range(60):  # try positions around the point, nearest first
            ring, k = divmod(step, 8)
            ang = np.pi / 4 * k + np.pi / 8
            r = 6 + 9 * ring
            t.set_position((px + r * np.cos(ang), py + r * np.sin(ang)))
            t.set_ha("left" if np.cos(ang) >= 0 else "right")
            t.set_va("bottom" if np.sin(ang) >= 0 else "top")
            bb = t.get_window_extent(renderer).expanded(1.05, 1.1)
            if not any(bb.overlaps(o) for o in placed):
                break
        placed.append(t.get_window_extent(renderer))
        texts.append(t)
    overlaps = [
        (a.get_text(), b.get_text())
        for i, a in enumerate(texts)
        for b in texts[i + 1 :]
        if a.get_window_extent(renderer).overlaps(b.get_window_extent(renderer))
    ]
    _save(fig, path)
    return overlaps


def worst_case_diagonal(path, s, curves, ylabel, title, s_points, paper_value=None, paper_label=""):
    fig, ax = plt.subplots(figsize=(8, 4.6))
    for label, y, style in curves:
        ax.plot(s, y, label=label, **style)
    if paper_value is not None:
        ax.plot(
            [s_points["Q2"]],
            [paper_value],
            marker="*",
            ms=16,
            color="gold",
            mec="k",
            ls="none",
            label=paper_label,
            zorder=5,
        )
    ax.set_xlabel(DIAG_XLABEL)
    ax.set_ylabel(ylabel)
    _mark_poses(ax, s_points)
    ax.set_title(title, pad=18)
    ax.set_ylim(bottom=0)
    ax.legend(loc="upper left", framealpha=0.9)
    _save(fig, path)


def pdf_panel(path, series, xlabel, title, threshold, threshold_label):
    """series: list of (label, hist edges, hist density, cf grid, cf pdf, color)."""
    fig, ax = plt.subplots(figsize=(8, 4.6))
    xmax = 0.0
    for label, edges, dens, g, pdf, color in series:
        ax.stairs(dens, edges, fill=True, alpha=0.28, color=color, label=f"{label}: Monte Carlo histogram")
        ax.plot(g, pdf, color=color, lw=2.0, label=f"{label}: closed form")
        xmax = max(xmax, float(g[-1]))
    ax.axvline(threshold, color="k", ls="--", lw=1.2, label=threshold_label)
    ax.set_xlim(0, max(xmax, threshold * 1.08))
    legend_loc = "best"  # never over the threshold line (matplotlib avoids the drawn lines)
    ax.set_ylim(bottom=0)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("probability density (1/" + xlabel.split("(")[-1].rstrip(")") + ")")
    ax.set_title(title)
    ax.legend(loc=legend_loc, fontsize=9, framealpha=0.92)
    _save(fig, path)


def convention_curves(path, x, panels, xlabel, suptitle, vlines=()):
    """panels: list of (title, ylabel, curves [(label, y, style)], hlines [(y, label, band)]);
    vlines: [(x, label)] marked on every panel (named values of a)."""
    n = len(panels)
    cols = min(n, 3)
    rows = int(np.ceil(n / cols))
    size = (8.5, 4.8) if n == 1 else (4.6 * cols + 0.6, 3.9 * rows + 0.4)
    fig, axes = plt.subplots(rows, cols, figsize=size, squeeze=False)
    for ax, (title, ylabel, curves, hlines) in zip(axes.ravel(), panels):
        for label, y, style in curves:
            ax.plot(x, y, label=label, **style)
        for y, label, band in hlines:
            ax.axhline(y, color="goldenrod", lw=2.0, ls="-", label=label)
            if band:
                ax.axhspan(y - band, y + band, color="gold", alpha=0.25)
        for (xv, lab), ls, col in zip(vlines, (":", "-.", "--"), ("0.2", "C4", "C5")):
            ax.axvline(xv, color=col, ls=ls, lw=1.3, label=lab)
        ax.set_title(title)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    handles, labels = axes.ravel()[0].get_legend_handles_labels()
    fig.suptitle(suptitle)
    fig.tight_layout()
    if n == 1:
        axes[0, 0].legend(handles, labels, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=9.5, borderaxespad=0)
    else:
        fig.legend(
            handles,
            labels,
            loc="upper center",
            ncol=min(4, len(labels)),
            fontsize=9.5,
            frameon=False,
            bbox_to_anchor=(0.5, 0.0),
        )
    _save(fig, path)


def heatmaps(
    path,
    x,
    y,
    grids,
    row_labels,
    col_titles,
    suptitle,
    log=False,
    marks=None,
    xlabel="x (mm)",
    ylabel="y (mm)",
    vmin=None,
    extra_marks=None,
):
    """grids: list (rows) of lists (cols) of 2-D arrays indexed [ix, iy]; one colour bar per row, labelled
    row_labels[r] (quantity and unit); columns titled col_titles."""
    rows, cols = len(grids), len(grids[0])
    fig, axes = plt.subplots(
        rows,
        cols,
        figsize=(4.0 * cols + 1.6, 3.6 * rows + 0.6),
        squeeze=False,
        sharex=True,
        sharey=True,
        layout="constrained",
    )
    for r in range(rows):
        vals = np.concatenate([np.ravel(g) for g in grids[r]])
        fin = vals[np.isfinite(vals)]
        norm = None
        use_log = log
        if log == "auto":
            pos = fin[fin > 0]
            use_log = bool(pos.size and pos.max() / pos.min() > 20)
        if use_log:
            pos = fin[fin > 0]
            lo_ = pos.min() if pos.size else 1e-12
            if vmin:
                lo_ = max(lo_, vmin)
            hi_ = pos.max() if pos.size else 1.0
            if hi_ <= lo_:
                hi_ = lo_ * 10
            norm = LogNorm(vmin=lo_, vmax=hi_)
        im = None
        for c in range(cols):
            ax = axes[r, c]
            g = np.array(grids[r][c], float)
            if use_log:
                g = np.clip(g, norm.vmin, None)
                im = ax.pcolormesh(x, y, g.T, shading="nearest", cmap="viridis", norm=norm)
            else:
                im = ax.pcolormesh(x, y, g.T, shading="nearest", cmap="viridis", vmin=fin.min(), vmax=fin.max())
            ax.set_title(col_titles[c], fontsize=10)
            if r == rows - 1:
                ax.set_xlabel(xlabel)
            if c == 0:
                ax.set_ylabel(ylabel)
            ax.set_aspect("equal")
            ax.grid(False)
            if marks:
                xm, ym = (x[0] + x[-1]) / 2, (y[0] + y[-1]) / 2
                for name, (cc, px, py) in marks.items():
                    if cc == c:
                        ax.plot(px, py, "w*", ms=13, mec="k", clip_on=False, zorder=5)
                        dx = 6 if px <= xm else -6
                        dy = 6 if py <= ym else -6
                        ax.annotate(
                            name,
                            (px, py),
                            xytext=(dx, dy),
                            textcoords="offset points",
                            color="w",
                            fontsize=10,
                            fontweight="bold",
                            ha="left" if dx > 0 else "right",
                            va="bottom" if dy > 0 else "top",
                            bbox=dict(fc="k", alpha=0.45, lw=0, pad=1),
                        )
            if extra_marks:
                for cc, px, py in extra_marks[r]:
                    if cc == c:
                        ax.plot(px, py, "rx", ms=14, mew=3, clip_on=False, zorder=6)
        cb = fig.colorbar(im, ax=list(axes[r]), shrink=0.92)
        cb.set_label(row_labels[r])
    fig.suptitle(suptitle)
    _save(fig, path)


def distance_maps(path, a, k, grids, titles, best_marks, suptitle, cbar_label):
    """Distance to the paper's Table 1 on the (a, k_sigma) plane, one panel per parameter set."""
    fig, axes = plt.subplots(1, len(grids), figsize=(5.4 * len(grids) + 0.8, 4.2), squeeze=False)
    allv = np.concatenate([np.ravel(g) for g in grids])
    norm = LogNorm(vmin=max(allv.min(), 1e-4), vmax=allv.max())
    im = None
    for ax, g, t, bm in zip(axes[0], grids, titles, best_marks):
        im = ax.pcolormesh(a, k, g, shading="nearest", cmap="magma_r", norm=norm)
        if bm is not None:
            ax.plot(bm[0], bm[1], "c*", ms=15, mec="k", label=f"closest: a={bm[0]:g} mm, k={bm[1]:g}")
            ax.legend(loc="upper right", fontsize=9)
        ax.set_xlabel("a, guide origin |OA_i| (mm)")
        ax.set_ylabel("k_sigma (sigma = t / k_sigma)")
        ax.set_title(t)
        ax.grid(False)
    cb = fig.colorbar(im, ax=list(axes[0]))
    cb.set_label(cbar_label)
    fig.suptitle(suptitle)
    _save(fig, path)


def loglog_lines(path, x, curves, xlabel, ylabel, title):
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for label, y, style in curves:
        ax.loglog(x, np.maximum(np.abs(y), 1e-16), label=label, **style)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=9, ncol=2)
    _save(fig, path)


def sobol_bars(path, labels, panels, title):
    """panels: list of (subtitle, first (k,), first_ci (k, 2), total (k,), total_ci (k, 2)); grouped bars with
    the bootstrap intervals as error bars."""
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 3.4 * len(panels) + 0.6), squeeze=False, sharex=True)
    x = np.arange(len(labels))
    for ax, (sub, S, Sci, T, Tci) in zip(axes[:, 0], panels):
        for off, v, ci, lab, col in ((-0.2, S, Sci, "first order S_i", "C0"), (0.2, T, Tci, "total S_Ti", "C3")):
            err = np.abs(np.vstack([v - ci[:, 0], ci[:, 1] - v]))
            ax.bar(x + off, v, 0.4, yerr=err, capsize=2, color=col, alpha=0.85, label=lab)
        ax.set_title(sub)
        ax.set_ylabel("index")
        ax.legend(loc="upper right", fontsize=9)
    axes[-1, 0].set_xticks(x)
    axes[-1, 0].set_xticklabels(labels, rotation=60, ha="right")
    fig.suptitle(title)
    fig.tight_layout()
    _save(fig, path)


def ecdf_panels(path, panels, suptitle):
    """panels: list of (title, xlabel, [(label, values, style)]); empirical CDFs, log x."""
    fig, axes = plt.subplots(1, len(panels), figsize=(6.2 * len(panels), 4.4), squeeze=False)
    for ax, (title, xlabel, series) in zip(axes[0], panels):
        for label, vals, style in series:
            v = np.sort(np.asarray(vals, float))
            ax.step(v, np.arange(1, len(v) + 1) / len(v), where="post", label=label, **style)
        ax.set_xscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("fraction of machines")
        ax.set_title(title)
        ax.legend(loc="lower right", fontsize=9)
    fig.suptitle(suptitle)
    fig.tight_layout()
    _save(fig, path)


def _styled(draw):
    @functools.wraps(draw)
    def wrapper(*args, **kwargs):
        with plt.rc_context(STYLE):
            return draw(*args, **kwargs)

    return wrapper


for _name, _obj in list(globals().items()):
    if not _name.startswith("_") and callable(_obj) and getattr(_obj, "__module__", None) == __name__:
        globals()[_name] = _styled(_obj)
del _name, _obj
