"""The conventions of the report (what the paper leaves open and what we chose)."""

from __future__ import annotations

from ..context import Context
from ..page import Table

ID, TITLE = "conventions", "Conventions"


def build(ctx: Context) -> None:
    m, S = ctx.m, ctx.S
    rows = [
        ["units", "mm and rad inside; degrees only where labelled (deg)"],
        [
            "machine",
            f"L = {m.L:g}, d = {m.d:g}, r = {m.r:g} mm (paper); a = {m.a:.2f} mm: start of the stroke that "
            "covers C_u (the paper gives no a)",
        ],
        ["diagonal Q1Q2", f"{S.diag_n} points (plus O), s = p_x = p_y = p_z from {m.Q1[0]:g} to {m.Q2[0]:g} mm"],
        [
            "linkage figure quantities",
            "sensitivity of p_m to q_k: |C_mk|; of p: |C_:k|_2; global of p_m: |C_m,:|_2; global of p: |C|_F",
        ],
        [
            "mean throughout C_u",
            f"mean over a uniform {S.grid_n}^3 grid of C_u, bounds included"
            + (" (the full run uses 21^3)" if S.quick else ""),
        ],
        [
            "mu_k, nu_r",
            "mu_k = sqrt(sum_i sum_m J[m, 11i+k]^2); nu_r = arccos((tr Q_r - 1)/2) with the paper's "
            "Q_r = Rz Ry Rx of the row norms of J_theta; small-angle form shown dotted",
        ],
        ["tolerances", "0.05 mm on every length parameter, 0.03 deg on every angle parameter (paper)"],
        [
            "parameter set",
            "raw: the 60 raw errors (default, docs/math.md#raw-errors); paper: the 33 parameters of J "
            "(18 of J_theta among them) — the paper does not say which it sampled",
        ],
        [
            "worst case",
            "exact max of |J e| over the box |e_k| <= t_k (zonotope vertex), plus the bounds "
            "sum t_k|J_k| and |sum t_k|J_k||",
        ],
        [
            "stated convention",
            "normal, sigma = t / 3 (a tolerance read as a 3-sigma bound; the paper gives no "
            "sigma), raw parameters, the default a: used by every figure and table outside the "
            "exploration",
        ],
        ["orientation error", "rotation angle |dtheta| of the platform (linear model: |J_theta e|)"],
        [
            "probabilities",
            f"closed form (generalized chi-square CDF of the linear model) and Monte Carlo, "
            f"{S.mc_n:,} samples per pose, seed {S.seed}, with standard errors",
        ],
        [
            "explored",
            f"a from {S.a_values.min():.0f} to {S.a_values.max():.0f} mm ({len(S.a_values)} values), "
            "k_sigma, parameter set, distribution, measure, legs, model: fits only, in the exploration",
        ],
        [
            "figure numbering",
            "the paper's figures in their order in its source: 4-7 sensi-(px, py, pz, p)-Cu, "
            "8-10 influence-vardim-(px, py, p), 11 influence_pxpypzp, 12-13 rob-iso-sensi-(px, p), "
            "14-15 rob-Q2-sensi-(px, p), 21 deltar-vardim-varang, 22 deltatheta-vardim-varang, 23 "
            "calcul-deltap-deltatheta, 24-26 distr-Q1/iso/Q2; E: conventions explored, B: beyond "
            "the paper",
        ],
    ]
    ctx.sec(ID).add(Table(["what", "convention used here"], rows, caption="Conventions of this report"))
