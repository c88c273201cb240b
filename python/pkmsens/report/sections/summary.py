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
# what each kind of raw error is (docs/math.md#raw-errors), for the designer's table
MEANING = {
    "dax": "guide origin A_i along the guide",
    "day": "guide origin A_i across the guide",
    "daz": "guide origin A_i, second cross direction",
    "drho": "joint offset of the slider",
    "dthAx": "guide direction, about x_i",
    "dthAy": "guide direction, about y_i",
    "dthAz": "guide direction, about z_i",
    "db": "slider side B_i1B_i2 length",
    "dthBx": "slider side angle, about x_i",
    "dthBy": "slider side angle, about y_i",
    "dthBz": "slider side angle, about z_i",
    "dL1": "length of bar 1 of the parallelogram",
    "dL2": "length of bar 2 of the parallelogram",
    "dc": "platform side C_i1C_i2 length",
    "dthCx": "platform side angle, about x_i",
    "dthCy": "platform side angle, about y_i",
    "dthCz": "platform side angle, about z_i",
    "dCx": "platform joint C_i, along the guide",
    "dCy": "platform joint C_i, across",
    "dCz": "platform joint C_i, second cross direction",
}


def _named(k, share):
    return f"{k} ({MEANING.get(k, k)}; {100 * share:.0f} %)"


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
    var_p = dict.fromkeys(kinds, 0.0)
    var_o = dict.fromkeys(kinds, 0.0)
    for j, lab in enumerate(pkmsens.RAW_PARAMETERS):
        var_p[lab[:-1]] += float(np.sum(J6[:3, j] ** 2) * sig[j] ** 2)
        var_o[lab[:-1]] += float(np.sum(J6[3:, j] ** 2) * sig[j] ** 2)
    tp, to = sum(var_p.values()), sum(var_o.values())
    top_p = sorted(kinds, key=lambda k: -var_p[k])[:4]
    top_o = sorted(kinds, key=lambda k: -var_o[k])[:3]
    i_o = int(np.argmin(np.abs(W["s"])))
    rows = [
        [
            "where it is worst",
            f"at Q2 (the corner nearest the singularities): worst case {W['raw']['position'][-1]:.3f} mm "
            f"and {np.degrees(W['raw']['orientation'][-1]):.3f} deg, against "
            f"{W['raw']['position'][i_o]:.3f} mm and {np.degrees(W['raw']['orientation'][i_o]):.3f} "
            "deg at O",
        ],
        [
            "how much (stated convention)",
            f"P(|dp| ≤ 0.3 mm) = {T['poses']['Q2']['cf_p_position']:.4f} at Q2, "
            f"{T['poses']['O']['cf_p_position']:.4f} at O (normal errors, sigma = t/3)",
        ],
        [
            "what matters most for position at Q2 (share of the variance, three legs)",
            ", ".join(_named(k, var_p[k] / tp) for k in top_p),
        ],
        ["what matters most for orientation at Q2", ", ".join(_named(k, var_o[k] / to) for k in top_o)],
        [
            "tighten first",
            f"{top_p[0]} (halving its tolerance removes {75 * var_p[top_p[0]] / tp:.0f} % of the "
            f"position variance at Q2), then {top_p[1]}; for orientation {top_o[0]}",
        ],
        [
            "the paper's Table 1",
            (
                "not reproducible by any normal convention of this model (proved by a bound, "
                if d["bound_summary"]["orientation_q2_all_excluded"]
                else "not excluded by the bound ("
            )
            + "[Table 1](#table1)); its other statements: "
            "[verdicts](#verdicts)",
        ],
    ]
    lin = ctx.results["linearisation_map_max"]
    worst = max(lin["rel_rms_position"]["value"], lin["rel_rms_orientation"]["value"])
    sec.p(
        "For the paper's tolerances (0.05 mm on every length, 0.03 deg on every angle) on the 60 raw errors of "
        f"the machine, normal with sigma = t/3, linear model (within {100 * worst:.2g} % of the exact model over "
        "C_u, [Fig. B1](#fig-b1))."
    )
    cal = d.get("calibration")
    if cal is not None:
        rms = lambda v: float(np.sqrt(np.mean(np.asarray(v) ** 2)))  # noqa: E731
        rows.append(
            [
                "what calibration buys",
                f"position RMS over C_u {rms(cal['position_before']):.3f} -> {rms(cal['position_after']):.4f} mm; "
                f"orientation {np.degrees(rms(cal['orientation_before'])):.3f} -> "
                f"{np.degrees(rms(cal['orientation_after'])):.3f} deg: tolerances that turn the platform (above) "
                "cannot be calibrated away ([statement 10](#statement-10))",
            ]
        )
    sec.add(Table(["question", "answer"], rows, caption="What a designer needs first"))
    ctx.results["designer_summary"] = {
        "position_variance_share_Q2": {k: var_p[k] / tp for k in kinds},
        "orientation_variance_share_Q2": {k: var_o[k] / to for k in kinds},
    }
    # verdicts
    vs = ctx.sec(VERDICTS_ID)
    rows = []
    for v in d["verdicts"]:
        rows.append(
            [f"[{v.item}](#{v.anchor})", v.title, v.verdict, v.headline or (v.evidence[0] if v.evidence else "")]
        )
    vs.p(
        "Each of the paper's statements is checked by computation below ([statements](#statements)); this table "
        "gives the verdict and the key numbers. Numbers called the paper's are typed in from its text; all other "
        "numbers are computed by pkmsens for this report."
    )
    vs.add(Table(["item", "statement", "verdict", "ours against the paper"], rows, caption="Verdicts"))
