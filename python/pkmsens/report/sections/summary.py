"""The top of the report: a one-screen summary for designers (what matters most, where, how much,
which tolerance to tighten first), then the verdicts on the paper's statements."""

from __future__ import annotations

import numpy as np

from ..._labels import is_angle
from .. import analysis as A
from .. import checks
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
    A.PAIR_LABEL: "bar-pair mismatch of the parallelogram",
}


def _named(k, share):
    return f"{k} ({MEANING.get(k, k)}; {100 * share:.0f} %)"


def _ranked(shares, top):
    """The ranking with ties shown: kinds whose shares print alike are joined by '='."""
    groups, out = [], []
    for k in top:
        if groups and f"{100 * shares[groups[-1][0]]:.0f}" == f"{100 * shares[k]:.0f}":
            groups[-1].append(k)
        else:
            groups.append([k])
    for g in groups:
        if len(g) == 1:
            out.append(_named(g[0], shares[g[0]]))
        else:
            out.append(
                " = ".join(f"{k} ({MEANING.get(k, k)})" for k in g) + f" (tied, {100 * shares[g[0]]:.0f} % each)"
            )
    return ", ".join(out)


def _tol_text(al, kinds):
    out = []
    for k in kinds:
        v = al.groups[k]
        ang = is_angle(al.group_members[k][0])
        free = v >= (100 * (0.03 * DEG if ang else 0.05)) * (1 - 1e-9)
        out.append(f"{k} {'free (at the bound)' if free else (f'{v / DEG:.4f} deg' if ang else f'{v:.4f} mm')}")
    return ", ".join(out)


def _spec_text(spec) -> str:
    """The rounded specification in one cell: how it was rounded, whether the rounded set still meets
    the requirement, and a few of its physical entries."""
    chk = spec.check
    verdict = (
        "not re-checked"
        if chk is None
        else f"re-checked: {'holds' if chk.holds else 'misses'} (closed form over a grid, exact-model Monte Carlo "
        f"with {chk.n} samples at the binding poses)"
    )
    shown = [r for r in spec.rows if r["status"] == "specified"][:4]
    entries = "; ".join(f"{r['name']}: {r['display']:g} {r['display_unit']}" for r in shown)
    return (
        f"rounded down to {spec.rounding} preferred numbers (Allocation.specification), {verdict}; e.g. {entries} "
        "(the full table with feature and datum: Allocation.specification().to_csv())"
    )


def build(ctx: Context) -> None:
    m, d = ctx.m, ctx.data
    sec = ctx.sec(ID)
    W, T = d["W"], d["T_default"]
    Ds = A.designer(m, ctx.S)
    d["designer"] = Ds
    sp, so = Ds["shares_position"], Ds["shares_orientation"]
    i_o = int(np.argmin(np.abs(W["s"])))
    P = Ds["probability"]
    qp, qo = Ds["quantile_position"], Ds["quantile_orientation"]
    ell = Ds["tool_length"]
    lin = ctx.results["linearisation_map_max"]
    worst = max(lin["rel_rms_position"]["value"], lin["rel_rms_orientation"]["value"])
    sec.p(
        "For the paper's tolerances (0.05 mm on every length, 0.03 deg on every angle) on the 60 raw errors of "
        f"the machine, normal with sigma = t/3, linear model (within {100 * worst:.2g} % of the exact model over "
        f"C_u, sampled on slices, [Fig. B1](#fig-b1)), guide pivot a = {m.a:.2f} mm (the paper gives none)."
    )
    # the corners of C_u, worst first
    order = np.argsort(-Ds["corner_worst_position"])
    corners = "; ".join(
        f"{checks.fmt_pose(Ds['corners'][k])}: {Ds['corner_worst_position'][k]:.3f} mm / "
        f"{np.degrees(Ds['corner_worst_orientation'][k]):.3f} deg"
        for k in order[:4]
    )
    a_sh = Ds["a_share"]
    a_text = ", ".join(f"{100 * v['dthAy']:.1f} % at a = {a:.0f} mm" for a, v in a_sh.items())
    al_u, al_c = Ds["allocation"]["uncalibrated"], Ds["allocation"]["position calibrated"]
    req = (
        f"|dp| ≤ {Ds['requirement_mm']:g} mm and dθ ≤ {Ds['requirement_deg']:g} deg with probability "
        f"{100 * P:.2f} % at the 8 corners of C_u (normal errors, sigma = t/3)"
    )
    pos_kinds = ("dax", "drho", "dCx", "dthAy", "dthAz", "dL1", "dL2", "day", "dCy")
    ori_kinds = ("dthAy", "dthBy", "dthCy", "dthAx", "db", "dc", "dL1", "dL2")
    t1, t2 = al_c.groups["dL1"], al_c.groups["dL2"]
    t_pair = float(np.hypot(t1, t2))  # sigma of dL1 - dL2 is the root sum of squares of theirs
    rows_u = [
        [
            "where it is worst",
            f"at Q2 (the corner nearest the singularities): worst case {W['raw']['position'][-1]:.3f} mm "
            f"and {np.degrees(W['raw']['orientation'][-1]):.3f} deg, against "
            f"{W['raw']['position'][i_o]:.3f} mm and {np.degrees(W['raw']['orientation'][i_o]):.3f} deg at O; "
            f"the other bad corners (exact worst case, position / orientation): {corners}",
        ],
        [
            "how much (stated convention)",
            f"P(|dp| ≤ 0.3 mm) = {T['poses']['Q2']['cf_p_position']:.4f} at Q2, "
            f"{T['poses']['O']['cf_p_position']:.4f} at O; the {100 * P:.2f} % quantile of |dp| is "
            f"{qp['Q2']:.3f} mm at Q2 ({qp['O']:.3f} at O, {qp['Q1']:.3f} at Q1), of dθ "
            f"{np.degrees(qo['Q2']):.4f} deg at Q2 (closed form)",
        ],
        [
            "what matters most for position at Q2 (share of the variance, three legs)",
            _ranked(sp, Ds["top_position"]),
        ],
        [
            "this ranking depends on the guide pivot a (not in the paper)",
            f"dthAy acts through the lever arm rho_i: its share of the position variance at Q2 is {a_text}",
        ],
        [
            "tighten first",
            f"{Ds['top_position'][0]} (halving its tolerance removes {75 * sp[Ds['top_position'][0]]:.0f} % of the "
            f"position variance at Q2), then {Ds['top_position'][1]}",
        ],
        [
            f"allowable tolerances for {req}",
            "from the synthesis (m.allocate_tolerances, docs/math.md#synthesis, one tolerance per type, "
            f"reciprocal cost {al_u.cost_ratio:.2f} of the uniform baseline; checked on the exact model: "
            f"{'holds' if al_u.check.holds else 'fails'}): " + _tol_text(al_u, pos_kinds + ("dthBy", "dthCy")),
        ],
        [
            "for the drawing",
            _spec_text(Ds["specification"]),
        ],
    ]
    rows_c = [
        [
            "what calibration removes",
            "position errors are compensated by the calibrated inverse kinematics (statement 10, a best case); "
            "what is left is the orientation error: the three joint commands cannot turn the platform",
        ],
        [
            "what turns the platform at Q2 (share of the orientation variance)",
            _ranked(so, Ds["top_orientation"]) + "; the paper's dm is the small sides db, dc",
        ],
        [
            "match the two bars of each parallelogram",
            f"the two bars turn the platform only by their difference (at every pose): specify the pair mismatch "
            f"|dL1 − dL2| ≤ {t_pair:.4f} mm (3 sigma, from the allocation below) rather than each length; its "
            f"share of the orientation variance at the paper's tolerances is {100 * so[A.PAIR_LABEL]:.0f} %",
        ],
        [
            "tool-tip effect of the orientation error",
            f"a tool {ell:g} mm long moves its tip by about {ell:g} mm x dθ: {ell * qo['Q2']:.3f} mm at Q2 for the "
            f"{100 * P:.2f} % quantile of dθ ({np.degrees(qo['Q2']):.4f} deg), {ell * qo['O']:.3f} mm at O; "
            "calibration of P does not remove it",
        ],
        [
            f"allowable tolerances for dθ ≤ {Ds['requirement_deg']:g} deg ({100 * P:.2f} %, 8 corners), position "
            "calibrated",
            f"from the synthesis (reciprocal cost {al_c.cost_ratio:.2f} of the uniform baseline; exact-model check "
            f"{'holds' if al_c.check.holds else 'fails'}): "
            + _tol_text(al_c, ori_kinds + ("dax", "drho", "dCx"))
            + " (free: no requirement reaches them once position is calibrated)",
        ],
    ]
    cal = d.get("calibration")
    if cal is not None:
        rms = lambda v: float(np.sqrt(np.mean(np.asarray(v) ** 2)))  # noqa: E731
        rows_c.append(
            [
                "what calibration buys (simulated, best case)",
                f"position RMS over C_u {rms(cal['position_before']):.3f} -> {rms(cal['position_after']):.4f} mm; "
                f"orientation {np.degrees(rms(cal['orientation_before'])):.3f} -> "
                f"{np.degrees(rms(cal['orientation_after'])):.3f} deg, on one simulated machine with nothing "
                "unmodelled ([statement 10](#statement-10))"
                + (
                    f"; over {d['calibration_mc']['n_machines']} machines with unmodelled effects the median is "
                    f"{1000 * float(np.median(d['calibration_mc']['after_real'])):.1f} µm (best case "
                    f"{1000 * float(np.median(d['calibration_mc']['after_best'])):.1f} µm, before "
                    f"{1000 * float(np.median(d['calibration_mc']['before'])):.1f} µm: "
                    "[calibration Monte Carlo](#calibration-mc))"
                    if "calibration_mc" in d
                    else ""
                ),
            ]
        )
    rows_u.append(
        [
            "the paper's Table 1",
            (
                "not reproducible by any convention of independent normal errors on the linear model (a bound, "
                "2-SE criterion, "
                if d["bound_summary"]["orientation_q2_all_excluded"]
                else "not excluded by the bound ("
            )
            + "[Table 1](#table1)); its other statements: [verdicts](#verdicts)",
        ]
    )
    sec.p("Variance shares (linear model, normal errors) and the tool-tip effect of an orientation error:")
    sec.math(
        r"s_k = \frac{\sum_{i=1}^{3} |J_{:,k_i}|^2\,\sigma_{k_i}^2}{\sum_{j=1}^{60} |J_{:,j}|^2\,\sigma_j^2},"
        r"\qquad \delta_{\mathrm{tip}} \approx \ell\,|\delta\theta|"
    )
    sec.add(Table(["question", "answer"], rows_u, caption="For an uncalibrated machine"))
    sec.add(Table(["question", "answer"], rows_c, caption="Once position is calibrated"))
    ctx.results["designer_summary"] = {
        "position_variance_share_Q2": sp,
        "orientation_variance_share_Q2": so,
        "dthAy_position_share_Q2_by_a": {f"{a:.2f}": v["dthAy"] for a, v in a_sh.items()},
        "quantile": {
            "probability": P,
            "position_mm": {k: float(v) for k, v in qp.items()},
            "orientation_deg": {k: float(np.degrees(v)) for k, v in qo.items()},
        },
        "tool_length_mm": ell,
        "pair_mismatch_tolerance_mm": t_pair,
        "allocation_uncalibrated": {k: float(v) for k, v in al_u.groups.items()},
        "allocation_position_calibrated": {k: float(v) for k, v in al_c.groups.items()},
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
