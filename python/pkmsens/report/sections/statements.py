"""The paper's statements checked (items 1-9, and the claims not yet checked)."""

from __future__ import annotations

import numpy as np

from .. import analysis as A
from .. import checks
from ..context import Context

ID, TITLE = "statements", "The paper's statements checked"


def build(ctx: Context) -> None:
    m, S, d = ctx.m, ctx.S, ctx.data
    L, D, W = d["L"], d["D"], d["W"]
    gmax = (float(L["global_grid"]["p"].max()), L["grid"][int(np.argmax(L["global_grid"]["p"]))])
    _, Gpts = A.cube_grid(m, S.grid_n)
    dv = m.dvm(Gpts)
    GJ = np.linalg.norm(dv.J, axis=1).mean(axis=0)
    GJt = np.linalg.norm(dv.J_theta, axis=1).mean(axis=0)
    geo_q2 = A.geometry(m, m.Q2)
    wu_q2 = [float(np.dot(w, u)) for w, u in zip(geo_q2["w"], geo_q2["u"])]
    vtf = d["vtf"]["at"]
    named = A.named_a(m)
    V = [
        checks.item1(L),
        checks.item2(L, gmax, wu_q2, vtf["Q2"]),
        checks.item3(L, D, W, ctx.sp, vtf),
        checks.item4(L, GJ, GJt),
        checks.item5(D),
        checks.item6(D, d["I7"], m.a),
        checks.item7(d["I7"], m.a, named),
        checks.item8(W, d["I8"], m.a, named, _sampled_vertices(ctx)),
        checks.item9(d["T_default"], d["T_best"], d["G"], d["Gf"], d["Gn"], named),
        checks.compensation(_calibration(ctx)),
        checks.vtf_bounds(m, d["vtf"], S.grid_n),
        checks.item12(_coefficients(ctx)),
    ]
    b = d["bound_summary"]
    v9 = V[8]
    v9.evidence.insert(
        0,
        f"Anderson bound ([Table 1](#table1)): any normal convention matching the paper's P at O "
        f"gives at most P_pos(Q2) = {b['paper_norm_pos_q2']:.4f} and P_ori(Q2) = "
        f"{b['paper_norm_ori_q2']:.4f} (paper's 33 parameters, three legs; paper 0.7276 and 0.9453).",
    )
    v9.evidence.insert(
        1,
        "The bound assumes independent normal errors (one draw per parameter and leg) on the paper's linear model, "
        "and its exclusion is a two-standard-error criterion on the paper's ~3000-sample estimates, not a "
        "deduction (margins in [Table 1-bound](#table-1-bound)).",
    )
    sh = d.get("shared")
    if sh is not None:
        g = {(r["parameters"], r["quantity"], r["measure"], r["pose"]): r for r in sh["bounds"]}
        br = sh["fit"]["best_rms"]
        v9.evidence.insert(
            2,
            "Read as one draw per parameter type shared by the three legs, the bound rises to P_ori(Q2) <= "
            f"{g[('paper', 'orientation', 'norm', 'Q2')]['bound']:.3f} and P_pos(Q2) <= "
            f"{g[('paper', 'position', 'norm', 'Q2')]['bound']:.3f}, which no longer excludes the paper's Q2 "
            f"values; a search over that family still fits none of the six (best RMS {br['rms']:.3f}, chi^2 = "
            f"{br['chi2']:.0f}; smallest chi^2 {sh['fit']['best_chi2']['chi2']:.0f}) ([Table 1-shared]"
            "(#table-1-shared)).",
        )
    if b["orientation_q2_all_excluded"]:
        v9.verdict = "differs"
        v9.headline = (
            f"differs: P_ori(Q2) <= {b['paper_norm_ori_q2']:.3f} for every convention of independent normal errors "
            f"on the linear model matching P at O (paper 0.9453; a 2-SE criterion); P_pos(Q2) <= "
            f"{b['paper_norm_pos_q2']:.3f} (paper 0.7276); shared draws: no fit either"
        )
    for v in V:
        ctx.verdicts[v.item] = v
        ctx.sec(ID).add(v)
    ctx.data["verdicts"] = V


def _sampled_vertices(ctx):
    """Statement 8: the sampled maximum over random vertices of the tolerance box, for a from 158 to 415 mm."""
    a = np.union1d(ctx.S.a_values, list(A.named_a(ctx.m).values()))
    a = a[(a >= 157.0) & (a <= 415.0)]  # from rho_i = 0 at Q2 (157.8 mm) to the default
    SV = A.sampled_vertex_max(a, n=3000, seed=ctx.S.seed)
    ctx.results["item8_sampled_vertex_max"] = {
        "a": SV["a"].tolist(),
        "position_mm": SV["position"].tolist(),
        "orientation_deg": np.degrees(SV["orientation"]).tolist(),
        "n": SV["n"],
    }
    return SV


def _coefficients(ctx):
    """Statement 12: the maximum over C_u of every coefficient of C (a sampled search), for the maps of beyond."""
    R = A.coefficient_maxima(ctx.m, n=ctx.S.coef_n)
    ctx.data["coef_max"] = R
    ctx.results["coefficient_maxima"] = {
        lab: {"max": float(v), "argmax": p.tolist(), "at_Q2": float(q), "at_Q1": float(q1), "peaks_at_Q2": bool(a)}
        for lab, v, p, q, q1, a in zip(R["labels"], R["max"], R["argmax"], R["at_Q2"], R["at_Q1"], R["peaks_at_Q2"])
    }
    ctx.results["coefficient_maxima_method"] = R["method"]
    return R


def _calibration(ctx):
    """The simulated calibration of the Orthoglide (pkmsens.calibration_study), smaller in --quick."""
    from pkmsens import calibration_study

    S = ctx.S
    if S.quick:
        study = calibration_study.orthoglide_study(seed=S.seed, k=30, grid=5, check_grid=4)
    else:
        study = calibration_study.orthoglide_study(seed=S.seed)
    ctx.data["calibration"] = study
    return study
