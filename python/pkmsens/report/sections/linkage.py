"""Linkage kinematic analysis (paper Figs. 4-15): mean sensitivities over C_u, leg-1 and global
sensitivities along Q1Q2, bars at O and Q2. Figures that differ only in data are rows of tables."""

from __future__ import annotations

import numpy as np

import pkmsens

from .. import analysis as A
from .. import plotting as F
from ..context import Context, coincide_note, coincident_groups, with_period

ID, TITLE = "linkage", "Linkage kinematic analysis (paper Figs. 4-15)"
SUBSECTIONS = (
    ("linkage-mean", "Mean sensitivities over C_u (Figs. 4-7)"),
    ("linkage-diagonal", "Along the diagonal Q1Q2 (Figs. 8-11)"),
    ("linkage-bars", "At O and at Q2 (Figs. 12-15)"),
)
INTRO = (
    "C = -A^-1 B (docs/math.md#linkage-method), 3 x 18, columns (a, h, k, rho, L, r) per leg; all parameters "
    "are lengths, so every coefficient is in mm/mm. The paper does not define the plotted quantities; we plot "
    "the magnitudes |C_mk|, |C_:k|_2 and the norms |C_m,:|_2, |C|_F (signed values are in the CSV files)."
)
LK = list(pkmsens.LINKAGE_PARAMETERS)
MEAN_COMPONENTS = (("4", 0, "p_x"), ("5", 1, "p_y"), ("6", 2, "p_z"))  # figure, row of C, name
DIAGONAL = (
    ("8", 0, "p_x", "|dp_x/dq_k| (mm/mm)"),
    ("9", 1, "p_y", "|dp_y/dq_k| (mm/mm)"),
    ("10", None, "p", "|dp/dq_k|_2 (mm/mm)"),
)  # row None: the column norm
BARS = (("12", "O", "px"), ("13", "O", "p"), ("14", "Q2", "px"), ("15", "Q2", "p"))


def build(ctx: Context) -> None:
    L = A.linkage(ctx.m, ctx.S)
    ctx.data["L"] = L
    ctx.sec(ID).p(INTRO)
    ctx.sec(ID).p("Each leg is one implicit equation; the linkage sensitivity matrix (docs/math.md#linkage-method):")
    ctx.sec(ID).math(
        r"F_i(P, q_i) = |C_i - B_i|^2 - L_i^2 = 0,\qquad \mathbf{A}\,\delta P + \mathbf{B}\,\delta q = 0,"
        r"\qquad C = -\mathbf{A}^{-1}\mathbf{B}\quad(3 \times 18)"
    )
    _means(ctx, L)
    _diagonal(ctx, L)
    _bars(ctx, L)


def _means(ctx, L):
    n = L["grid_n"]
    cols = {"parameter": LK}
    for _, row, name in MEAN_COMPONENTS:
        cols[f"mean_abs_d{name}"] = L["mean_abs"][row]
    cols["mean_norm_dp"] = L["mean_norm"]
    rel = ctx.out.csv(
        "fig04-07_mean_over_Cu",
        cols,
        f"Mean over C_u of |dp_m/dq_k| and |dp/dq_k| (mm/mm), mean over a uniform {n}^3 grid of C_u, bounds included",
    )
    for num, row, name in MEAN_COMPONENTS:
        vals = L["mean_abs"][row]
        top = ", ".join(f"{LK[k]} {vals[k]:.3f}" for k in np.argsort(-vals)[:4])
        own = range(6 * row, 6 * row + 6)
        other = [k for k in range(18) if k not in own]
        ours = (
            f"Largest: {top}. Own leg (leg {row + 1}): {', '.join(f'{LK[k]} {vals[k]:.3f}' for k in own)}; "
            f"other legs at most {vals[other].max():.3f}."
        )
        paths = ctx.figure("linkage-mean", num, ours, [rel], n=n)
        F.parameter_bars(
            paths,
            LK,
            vals,
            f"mean |d{name}/dq_k| over C_u (mm/mm)",
            f"Fig. {num}: mean sensitivity of {name} throughout C_u",
        )
    vals = L["mean_norm"]
    ours = (
        f"a_i = rho_i = r_i {vals[0]:.3f}, L_i {vals[4]:.3f}, h_i = k_i {vals[1]:.3f}, identical for the three "
        "legs (statement 4)."
    )
    paths = ctx.figure("linkage-mean", "7", ours, [rel], n=n)
    F.parameter_bars(paths, LK, vals, "mean |dp/dq_k| over C_u (mm/mm)", "Fig. 7: mean sensitivity of p throughout C_u")


def _diagonal(ctx, L):
    s, Cd = L["s"], L["C_diag"]
    i_o = int(np.argmin(np.abs(s)))
    cols = {"s_mm": s}
    for m_i, m_name in ((0, "px"), (1, "py")):
        for k, n in enumerate(A.LEG1):
            cols[f"abs_d{m_name}_d{n}"] = np.abs(Cd[:, m_i, k])
    for k, n in enumerate(A.LEG1):
        cols[f"norm_dp_d{n}"] = np.linalg.norm(Cd[:, :, k], axis=1)
    for k, v in L["global_diag"].items():
        cols[f"global_{k}"] = v
    rel = ctx.out.csv(
        "fig08-11_diagonal",
        cols,
        "Linkage sensitivities along Q1Q2 (mm/mm); s = p_x = p_y = p_z (mm)\n"
        "abs_dpx_da1 = |C_x,a1|, norm_dp_da1 = |C_:,a1|_2, global_p = |C|_F, global_px = |C_x,:|_2",
    )
    for num, row, name, ylabel in DIAGONAL:
        ys = [np.linalg.norm(Cd[:, :, k], axis=1) if row is None else np.abs(Cd[:, row, k]) for k in range(6)]
        labels = list(A.LEG1)
        note = coincide_note(coincident_groups(labels, ys))
        ours = (
            "At Q1 / O / Q2: "
            + "; ".join(f"{n}: {ys[k][0]:.3f} / {ys[k][i_o]:.3f} / {ys[k][-1]:.3f}" for k, n in enumerate(labels))
            + "."
        )
        paths = ctx.figure("linkage-diagonal", num, ours, [rel], n=len(s), note=with_period(note))
        F.diagonal_lines(
            paths,
            s,
            list(zip(labels, ys)),
            ylabel,
            f"Fig. {num}: sensitivity of {name} to leg-1 parameters along Q1Q2",
            ctx.sp,
            note,
        )
    g = L["global_diag"]
    labels = ["|C|_F (p)", "|C_x,:| (p_x)", "|C_y,:| (p_y)", "|C_z,:| (p_z)"]
    ys = [g["p"], g["px"], g["py"], g["pz"]]
    note = coincide_note(coincident_groups(labels, ys))
    ours = (
        f"|C|_F: {g['p'][0]:.3f} at Q1, {g['p'][i_o]:.3f} at O, {g['p'][-1]:.3f} at Q2; "
        f"|C_x,:|: {g['px'][0]:.3f}, {g['px'][i_o]:.3f}, {g['px'][-1]:.3f}."
    )
    paths = ctx.figure("linkage-diagonal", "11", ours, [rel], note=with_period(note))
    F.diagonal_lines(
        paths,
        s,
        list(zip(labels, ys)),
        "global sensitivity (mm/mm)",
        "Fig. 11: global sensitivities along Q1Q2",
        ctx.sp,
        note,
    )


def _bars(ctx, L):
    cols = {"parameter": LK}
    for k in ("O", "Q2"):
        C = L["at"][k]
        for r_, n in enumerate(("px", "py", "pz")):
            cols[f"C_{n}_{k}"] = C[r_]
        cols[f"norm_dp_{k}"] = np.linalg.norm(C, axis=0)
    rel = ctx.out.csv(
        "fig12-15_at_O_Q2", cols, "Linkage sensitivity matrix C (signed, mm/mm) and column norms at O and Q2"
    )
    for num, pose, kind in BARS:
        C = L["at"][pose]
        vals = np.abs(C[0]) if kind == "px" else np.linalg.norm(C, axis=0)
        name = "p_x" if kind == "px" else "p"
        ylabel = "|dp_x/dq_k| (mm/mm)" if kind == "px" else "|dp/dq_k|_2 (mm/mm)"
        signed = ", ".join(f"{LK[k]} {C[0, k]:+.3f}" for k in range(18) if abs(C[0, k]) > 5e-4)
        ours = (
            f"Signed dp_x/dq_k: {signed}."
            if kind == "px"
            else f"Leg 1: {', '.join(f'{LK[k]} {vals[k]:.3f}' for k in range(6))}; same on legs 2, 3."
        )
        paths = ctx.figure("linkage-bars", num, ours, [rel])
        F.parameter_bars(paths, LK, vals, ylabel, f"Fig. {num}: sensitivity of {name} at {pose}")
