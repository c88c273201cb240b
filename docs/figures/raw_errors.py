"""Draws the figure of the 20 raw errors of one leg (docs/math.md#raw-errors).

Run at documentation build time by docs/hooks.py (``svg()`` returns the file's bytes); run as a
script it writes ``raw_errors.svg`` in the current folder, to look at it. The drawing is a
schematic side view of leg i (not to scale): the guide along u_i, the slider B_i, the
parallelogram (small sides along z_i, two bars) and the platform joint C_i with the platform
point P. Each raw error is written where it acts, with its index inside the leg's block of 20.
"""

from __future__ import annotations

import io
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import FancyArrowPatch  # noqa: E402

# Schematic coordinates (arbitrary units): u_i to the right, z_i up.
A = (0.0, 0.0)
B = (4.2, 0.0)
D_HALF = 0.9  # half the small side d/2
C = (9.0, 2.2)
P = (11.0, 2.2)

BLUE, RED, GREEN, GREY = "#1f5fa8", "#b5281f", "#2b7a3d", "#555555"


def _arrow(ax, p, q, color, style="-|>", lw=1.4, rad=0.0, ls="-"):
    ax.add_patch(
        FancyArrowPatch(
            p,
            q,
            arrowstyle=style,
            mutation_scale=11,
            color=color,
            lw=lw,
            linestyle=ls,
            connectionstyle=f"arc3,rad={rad}",
        )
    )


def _label(ax, xy, text, color, ha="center", va="center", size=9.5):
    ax.text(*xy, text, color=color, ha=ha, va=va, size=size)


def draw() -> plt.Figure:
    fig, ax = plt.subplots(figsize=(9.0, 4.8))
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_xlim(-2.2, 13.8)
    ax.set_ylim(-3.1, 4.9)

    # guide of leg i, from its origin A_i along u_i; the frame arrows u_i, z_i
    ax.plot([A[0], 7.0], [0, 0], color=GREY, lw=5, solid_capstyle="butt", alpha=0.35)
    ax.plot(*A, "ko", ms=5)
    _label(ax, (A[0] - 0.3, -0.4), "$A_i$", "k", ha="right")
    _arrow(ax, (-1.8, -2.2), (-0.4, -2.2), "k", lw=1.0)
    _label(ax, (-0.3, -2.2), "$u_i$", "k", ha="left")
    _arrow(ax, (-1.8, -2.2), (-1.8, -0.9), "k", lw=1.0)
    _label(ax, (-1.7, -0.8), "$z_i$", "k", ha="left")

    # errors of the guide: position of A_i (0-2) and direction of the guide (4-6)
    _arrow(ax, A, (-0.6, 0.8), RED, lw=1.2)
    _label(ax, (-2.1, 1.45), "0-2  $\\delta a_i$ (dax, day, daz)\nposition of $A_i$", RED, ha="left", size=8.5)
    _arrow(ax, (2.5, -0.05), (2.35, 0.8), RED, rad=0.35, lw=1.2)
    _label(
        ax,
        (1.0, 1.45),
        "4-6  $\\delta\\theta_{A_i}$\n(dthAx, dthAy, dthAz)\ndirection of the guide",
        RED,
        ha="left",
        size=8.5,
    )

    # slider B_i at rho_i (+ drho_i, index 3)
    ax.add_patch(plt.Rectangle((B[0] - 0.45, -0.3), 0.9, 0.6, color=GREY, alpha=0.6))
    _arrow(ax, (A[0], -1.3), (B[0], -1.3), BLUE, style="<|-|>", lw=1.0)
    _label(ax, (B[0] / 2, -1.6), "$\\rho_i$", BLUE, size=9)
    _arrow(ax, (B[0] + 0.5, 0.0), (B[0] + 1.3, 0.0), RED, lw=1.6)
    _label(ax, (B[0] + 1.4, -0.62), "3  $\\delta\\rho_i$ (drho)", RED, ha="left", size=8.5)

    # small side B_i1 B_i2 (length d + db, index 7; its angle dthB, 8-10)
    b1 = (B[0], D_HALF)
    b2 = (B[0], -D_HALF)
    ax.plot(*zip(b1, b2), color=GREEN, lw=3)
    ax.plot(*zip(b1, b2), "o", color=GREEN, ms=4)
    _label(ax, (b1[0] - 0.2, b1[1] + 0.3), "$B_{i1}$", GREEN, ha="right", size=9)
    _label(ax, (b2[0] - 0.25, b2[1] - 0.05), "$B_{i2}$", GREEN, ha="right", size=9)
    _label(ax, (B[0] + 0.3, -0.55), "$B_i$", "k", ha="left", size=9)
    _label(
        ax,
        (B[0] + 0.9, -1.9),
        "7  $\\delta b_i$ (db): length of $B_{i1}B_{i2}$\n"
        "8-10  $\\delta\\theta_{B_i}$ (dthBx, dthBy, dthBz):\nits angle to the guide",
        GREEN,
        ha="left",
        size=8.5,
    )
    _arrow(ax, (B[0] + 0.85, -1.45), (b2[0] + 0.1, b2[1] - 0.1), GREEN, lw=0.9)

    # platform side C_i1 C_i2 and the platform point P
    c1 = (C[0], C[1] + D_HALF)
    c2 = (C[0], C[1] - D_HALF)
    ax.plot(*zip(c1, c2), color=GREEN, lw=3)
    ax.plot(*zip(c1, c2), "o", color=GREEN, ms=4)
    _label(ax, (c1[0] + 0.2, c1[1] + 0.3), "$C_{i1}$", GREEN, ha="left", size=9)
    _label(ax, (c2[0] + 0.2, c2[1] - 0.35), "$C_{i2}$", GREEN, ha="left", size=9)
    _label(
        ax,
        (C[0] - 0.3, 4.5),
        "13  $\\delta c_i$ (dc): length of $C_{i1}C_{i2}$\n"
        "14-16  $\\delta\\theta_{C_i}$ (dthCx, dthCy, dthCz):\nits angle to the platform",
        GREEN,
        ha="center",
        size=8.5,
    )

    # the two bars (lengths L + dL1, L + dL2: indices 11, 12)
    ax.plot(*zip(b1, c1), color="k", lw=1.8)
    ax.plot(*zip(b2, c2), color="k", lw=1.8)
    mid1 = ((b1[0] + c1[0]) / 2, (b1[1] + c1[1]) / 2)
    mid2 = ((b2[0] + c2[0]) / 2, (b2[1] + c2[1]) / 2)
    _label(ax, (mid1[0] - 0.6, mid1[1] + 0.45), "11  $\\delta L_{i1}$ (dL1)", RED, size=8.5)
    _label(ax, (mid2[0] + 1.6, mid2[1] - 0.05), "12  $\\delta L_{i2}$ (dL2)", RED, size=8.5)

    # platform: C_i = P + R_i (c0 + dC_i)  (indices 17-19)
    ax.plot(*zip(C, P), color=GREY, lw=6, alpha=0.45, solid_capstyle="round")
    ax.plot(*C, "o", color="k", ms=5)
    ax.plot(*P, "s", color="k", ms=7)
    _label(ax, (C[0] + 0.3, C[1] + 0.25), "$C_i$", "k", ha="left", size=9)
    _label(ax, (P[0] + 0.3, P[1] + 0.2), "$P$", "k", ha="left", size=10)
    _arrow(ax, (P[0], P[1] - 0.35), (C[0] + 0.35, C[1] - 0.3), RED, lw=1.2, rad=-0.4)
    _label(
        ax, (11.6, 0.75), "17-19  $\\delta C_i$ (dCx, dCy, dCz)\nposition of $C_i$ from $P$", RED, ha="center", size=8.5
    )

    _label(
        ax,
        (5.8, -2.85),
        "Leg i = 1, 2, 3 (schematic, not to scale). Labels get the leg number appended; leg i is the block\n"
        "20(i-1) ... 20(i-1)+19 of RAW_PARAMETERS. Red: the serial chain and the bars; green: the small sides.",
        GREY,
        size=7.5,
    )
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
    out = sys.argv[1] if len(sys.argv) > 1 else "raw_errors.svg"
    with open(out, "wb") as fh:
        fh.write(svg())
    print(out)
