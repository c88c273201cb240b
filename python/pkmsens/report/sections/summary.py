"""The top of the report: a one-screen summary for designers (what matters most, where, how much,
which tolerance to tighten first), then the verdicts on the paper's statements."""
from __future__ import annotations

import numpy as np

import pkmsens

from .. import analysis as A
from ..context import Context
from ..page import Table

ID, TITLE = "summary", "Summary for designers"
VERDICTS_ID, VERDICTS_TITLE = "verdicts", "The paper's statements: verdicts"
DEG = A.DEG


def build(ctx: Context) -> None:
    m, d = ctx.m, ctx.data
    sec = ctx.sec(ID)
    W, T = d["W"], d["T_default"]
    tol = A.tolerances("raw", 3.0)
    q2 = m.Q2
    J6 = m.raw_jacobian(q2)
    sig = tol.sigma
    # share of the position variance at Q2 per kind of raw error (summed over legs)
    kinds = list(dict.fromkeys(lab[:-1] for lab in pkmsens.RAW_PARAMETERS))
    var_p = {k: 0.0 for k in kinds}
    var_o = {k: 0.0 for k in kinds}
    for j, lab in enumerate(pkmsens.RAW_PARAMETERS):
        var_p[lab[:-1]] += float(np.sum(J6[:3, j] ** 2) * sig[j] ** 2)
        var_o[lab[:-1]] += float(np.sum(J6[3:, j] ** 2) * sig[j] ** 2)
    tp, to = sum(var_p.values()), sum(var_o.values())
    top_p = sorted(kinds, key=lambda k: -var_p[k])[:4]
    top_o = sorted(kinds, key=lambda k: -var_o[k])[:3]
    i_o = int(np.argmin(np.abs(W["s"])))
    rows = [
        ["where it is worst", f"at Q2 (the corner nearest the singularities): worst case {W['raw']['position'][-1]:.3f} mm "
                              f"and {np.degrees(W['raw']['orientation'][-1]):.3f} deg, against "
                              f"{W['raw']['position'][i_o]:.3f} mm and {np.degrees(W['raw']['orientation'][i_o]):.3f} "
                              "deg at O"],
        ["how much (stated convention)", f"P(|dp| ≤ 0.3 mm) = {T['poses']['Q2']['cf_p_position']:.4f} at Q2, "
                                         f"{T['poses']['O']['cf_p_position']:.4f} at O (normal errors, sigma = t/3)"],
        ["what matters most for position at Q2", ", ".join(f"{k} ({100 * var_p[k] / tp:.0f} %)" for k in top_p)
         + " of the variance"],
        ["what matters most for orientation at Q2", ", ".join(f"{k} ({100 * var_o[k] / to:.0f} %)" for k in top_o)
         + " of the variance"],
        ["tighten first", f"{top_p[0]} (halving its tolerance removes {75 * var_p[top_p[0]] / tp:.0f} % of the "
                          f"position variance at Q2), then {top_p[1]}; for orientation {top_o[0]}"],
        ["the paper's Table 1", "not reproducible by any normal convention of this model (proved by a bound, "
                                "[Table 1](#table1)); its other statements: [verdicts](#verdicts)"],
    ]
    sec.p("Tolerances 0.05 mm on every length and 0.03 deg on every angle (the paper's), raw errors of the machine, "
          "linear model; the raw error names are explained in docs/math.md#raw-errors.")
    sec.add(Table(["question", "answer"], rows, caption="What a designer needs first"))
    ctx.results["designer_summary"] = {"position_variance_share_Q2": {k: var_p[k] / tp for k in kinds},
                                       "orientation_variance_share_Q2": {k: var_o[k] / to for k in kinds}}
    # verdicts
    vs = ctx.sec(VERDICTS_ID)
    rows = []
    for v in d["verdicts"]:
        rows.append([f"[{v.item}](#{v.anchor})", v.title, v.verdict, v.headline or (v.evidence[0] if v.evidence else "")])
    vs.p("Each of the paper's statements is checked by computation below ([statements](#statements)); this table "
         "gives the verdict and the key numbers. Numbers called the paper's are typed in from its text; all other "
         "numbers are computed by pkmsens for this report.")
    vs.add(Table(["item", "statement", "verdict", "ours against the paper"], rows, caption="Verdicts"))
