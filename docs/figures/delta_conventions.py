"""Draws the conventions of a Klipper delta printer as pkmsens reads them (docs/delta-printer.md).

Run at documentation build time by docs/hooks.py (``svg()`` returns the file's bytes); run as a
script it writes ``delta_conventions.svg`` in the current folder. Left: the top view (towers a,
b, c = pkmsens' legs 1, 2, 3 at 210, 330 and 90 degrees from +x, counter-clockwise). Right: a
side view of one tower (not to scale): the bed at z = 0, the endstop, the carriage height rho
counted down from it in steps, the arm and the nozzle.
"""

from __future__ import annotations

import io
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Arc, Circle, FancyArrowPatch  # noqa: E402

BLUE, RED, GREEN, GREY = "#1f5fa8", "#b5281f", "#2b7a3d", "#555555"
TOWERS = (("a", 210.0, 1), ("b", 330.0, 2), ("c", 90.0, 3))


def _arrow(ax, a, b, color, style="-|>", lw=1.2, **kw):
    ax.add_patch(FancyArrowPatch(a, b, arrowstyle=style, mutation_scale=11, color=color, lw=lw, **kw))


def _top(ax):
    R, pr = 1.0, 0.72
    ax.add_patch(Circle((0, 0), pr, fill=False, ls="--", color=GREY, lw=0.9))
    ax.text(0.0, -pr - 0.08, "print_radius", ha="center", va="top", color=GREY, size=8)
    _arrow(ax, (-1.35, 0), (1.45, 0), GREY, lw=0.8)
    _arrow(ax, (0, -1.3), (0, 1.45), GREY, lw=0.8)
    ax.text(1.47, 0.03, "+x", color=GREY, size=9, va="bottom")
    ax.text(-0.05, 1.47, "+y", color=GREY, size=9, ha="right")
    for name, deg, leg in TOWERS:
        a = math.radians(deg)
        x, y = R * math.cos(a), R * math.sin(a)
        ax.plot([0, x], [0, y], color=BLUE, lw=0.8, ls=":")
        ax.add_patch(Circle((x, y), 0.07, color=BLUE))
        off = 0.34
        ax.text(
            x + off * math.cos(a),
            y + off * math.sin(a),
            f"stepper_{name}\nleg {leg}, {deg:g}°",
            ha="center",
            va="center",
            color=BLUE,
            size=8.5,
        )
    ax.add_patch(Arc((0, 0), 0.7, 0.7, theta1=0, theta2=210, color=RED, lw=1.1))
    _arrow(ax, (-0.295, -0.185), (-0.305, -0.170), RED)
    ax.text(0.3, 0.3, "angle: from +x,\ncounter-clockwise\n(seen from above)", color=RED, size=8)
    ax.text(-0.07, 0.55, "delta_radius", color=BLUE, size=8, rotation=90, ha="center", va="center")
    ax.set_xlim(-1.55, 1.65)
    ax.set_ylim(-1.45, 1.6)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title("Top view", size=10)


def _side(ax):
    tower_x, nozzle_x = 2.0, 0.0
    top, rho, z_noz = 6.0, 4.3, 1.0
    ax.plot([-1.2, 2.6], [0, 0], color="k", lw=2)
    ax.text(-1.15, -0.12, "bed: z = 0", va="top", size=8.5)
    ax.plot([tower_x, tower_x], [0, top + 0.6], color=GREY, lw=3, solid_capstyle="butt")
    ax.plot([tower_x - 0.2, tower_x + 0.2], [top, top], color=RED, lw=2)
    endstop = "endstop\nH = position_endstop\n   + sqrt(arm² - delta_radius²)"
    ax.text(tower_x + 0.3, top + 0.15, endstop, va="center", size=8)
    ax.add_patch(plt.Rectangle((tower_x - 0.15, rho - 0.12), 0.3, 0.24, color=BLUE))
    ax.plot([tower_x, nozzle_x], [rho, z_noz], color=BLUE, lw=1.5)
    ax.text(1.05, 2.85, "arm_length", color=BLUE, size=8.5, rotation=55, ha="center")
    ax.add_patch(Circle((nozzle_x, z_noz), 0.08, color=GREEN))
    ax.text(nozzle_x - 0.12, z_noz + 0.05, "nozzle\n(platform point P)", color=GREEN, ha="right", size=8.5)
    _arrow(ax, (tower_x + 0.45, top - 0.05), (tower_x + 0.45, rho + 0.05), RED, style="<|-|>")
    ax.text(
        tower_x + 0.55,
        (top + rho) / 2 - 0.1,
        "steps × step_distance\n(stable position: steps\ncounted down from the endstop)",
        color=RED,
        size=8,
        va="center",
    )
    _arrow(ax, (tower_x - 0.5, 0.0), (tower_x - 0.5, rho), BLUE, style="<|-|>")
    rho_text = "rho (carriage height)\n= H - steps × step_distance"
    ax.text(tower_x - 0.58, rho / 2, rho_text, color=BLUE, size=8, ha="right")
    _arrow(ax, (nozzle_x + 0.25, 0.0), (nozzle_x + 0.25, z_noz), GREEN, style="<|-|>")
    ax.text(nozzle_x + 0.32, z_noz / 2, "heightN: nozzle\nabove the bed", color=GREEN, size=7.5, va="center")
    ax.set_xlim(-1.6, 4.8)
    ax.set_ylim(-0.6, 7.0)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title("Side view of one tower (not to scale)", size=10)


def draw():
    fig, (a, b) = plt.subplots(1, 2, figsize=(10.5, 4.6), gridspec_kw={"width_ratios": [1.0, 1.2]})
    _top(a)
    _side(b)
    fig.tight_layout()
    return fig


def svg() -> bytes:
    """The figure as SVG bytes (no date in the metadata: the same bytes on every build)."""
    plt.rcParams["svg.hashsalt"] = "pkmsens"
    fig = draw()
    buf = io.BytesIO()
    fig.savefig(buf, format="svg", metadata={"Date": None})
    plt.close(fig)
    return buf.getvalue()


if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else "delta_conventions.svg"
    with open(out, "wb") as fh:
        fh.write(svg())
    print(out)
