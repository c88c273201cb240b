"""Differential vector method (paper Figs. 21-22): the indices mu and nu along Q1Q2. The four
figures are one table: which index, which parameters, which units."""

from __future__ import annotations

import numpy as np

from .. import analysis as A
from .. import plotting as F
from ..context import Context, coincide_note, coincident_groups, with_period

ID, TITLE = "dvm", "Differential vector method (paper Figs. 21-22)"
INTRO = (
    "delta p = J eps_q (3 x 33) and delta theta = J_theta eps_theta (3 x 18) from the closed forms of "
    "docs/math.md#closed-forms; mu_k and nu_r combine the three legs (docs/math.md#sensitivity-indices). Paper "
    "Figs. 16-20 are sketches of the vector chains used in the derivation, not results: they are not "
    "regenerated; the library implements those chains (and checks them against the exact model)."
)
DEG = A.DEG
# figure, index, parameters, y label, plot title, unit of the "ours" line, right axis, dotted small-angle form
FIGURES = (
    (
        "21a",
        "mu",
        A.MU_DIMENSIONAL,
        "mu_k (mm of position per mm)",
        "mu along Q1Q2, dimensional parameters",
        "",
        None,
        False,
    ),
    (
        "21b",
        "mu",
        A.MU_ANGULAR,
        "mu_k (mm of position per rad)",
        "mu along Q1Q2, angular parameters",
        " (mm/rad)",
        (lambda y: y * DEG, lambda y: y / DEG, "mm per degree"),
        False,
    ),
    (
        "22a",
        "nu",
        A.NU_DIMENSIONAL,
        "nu_r (rad of orientation per mm)",
        "nu along Q1Q2, dimensional parameters",
        " (rad/mm)",
        (np.degrees, np.radians, "degree per mm"),
        True,
    ),
    (
        "22b",
        "nu",
        A.NU_ANGULAR,
        "nu_r (rad of orientation per rad)",
        "nu along Q1Q2, angular parameters",
        " (rad/rad)",
        None,
        True,
    ),
)


def build(ctx: Context) -> None:
    D = A.dvm(ctx.m, ctx.S)
    ctx.data["D"] = D
    sec = ctx.sec(ID)
    sec.p(INTRO)
    sec.p("The paper's indices (docs/math.md#sensitivity-indices), summed over the three legs:")
    sec.math(
        r"\mu_k = \sqrt{\sum_{i=1}^{3}\ \sum_{m \in \{x,y,z\}} J_{m,\,11(i-1)+k}^{2}},\qquad"
        r" \nu_{x r} = \sqrt{\sum_{j} (J_{\theta\theta})_{x,\,6j+r}^{2}}\ \ (\mathrm{likewise}\ y, z)"
    )
    sec.math(
        r"Q_r = R_z(\nu_{zr})\,R_y(\nu_{yr})\,R_x(\nu_{xr}),\qquad \nu_r = \arccos\frac{\mathrm{tr}\,Q_r - 1}{2}"
        r"\qquad(\nu(\lambda J) \neq \lambda\,\nu(J))"
    )
    s = D["s"]
    cols = {"s_mm": s}
    for k, n in enumerate(A.MU_NAMES):
        cols[f"mu_{n}"] = D["mu"][:, k]
    for k, n in enumerate(A.NU_NAMES):
        cols[f"nu_{n}"] = D["nu"][:, k]
    for k, n in enumerate(A.NU_NAMES):
        cols[f"nu_small_angle_{n}"] = D["nu_small"][:, k]
    rel = ctx.out.csv(
        "fig21-22_mu_nu_diagonal",
        cols,
        "Sensitivity indices along Q1Q2; s = p_x = p_y = p_z (mm)\n"
        "mu: mm/mm for dL de dl dm, mm/rad for dthA dg; nu: rad/mm for dl dm, rad/rad for angles; "
        "nu via the paper's Q_r (arccos), nu_small_angle = sqrt(nu_x^2+nu_y^2+nu_z^2)",
    )
    i_o = int(np.argmin(np.abs(s)))
    names = {"mu": A.MU_NAMES, "nu": A.NU_NAMES}
    for num, index, params, ylabel, title, unit, secondary, dotted in FIGURES:
        ys = [D[index][:, names[index].index(n)] for n in params]
        labels = list(params)
        note = coincide_note(coincident_groups(labels, ys))
        ours = (
            f"Q1 / O / Q2{unit}: "
            + "; ".join(f"{n} {y[0]:.4g} / {y[i_o]:.4g} / {y[-1]:.4g}" for n, y in zip(labels, ys))
            + "."
        )
        if num == "21b":
            ours += f" dthAy at Q2: {ys[labels.index('dthAy')][-1] * DEG:.2f} mm per degree (statement 7)."
        extra = _dotted(s, [D["nu_small"][:, A.NU_NAMES.index(n)] for n in params]) if dotted else None
        paths = ctx.figure(sec, num, ours, [rel], note=with_period(note))
        F.diagonal_lines(
            paths,
            s,
            list(zip(labels, ys)),
            ylabel,
            f"Fig. {num}: {title}",
            ctx.sp,
            note,
            secondary=secondary,
            extra=extra,
            inside=num in ("21b", "22a"),  # their curves leave room inside: no empty band beside the plot
        )


def _dotted(s, small):
    """Draws the small-angle form of nu dotted, in the colours of the curves."""

    def extra(ax):
        for i, y in enumerate(small):
            ax.plot(s, y, color=f"C{i}", ls=":", lw=1.2, alpha=0.8)
        ax.plot([], [], color="0.3", ls=":", lw=1.2, label="small-angle form (dotted)")

    return extra
