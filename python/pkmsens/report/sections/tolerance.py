"""Tolerance analysis (paper Figs. 23-26 and Table 1): worst case along Q1Q2, Table 1 at the stated
convention, the Anderson bound that decides Table 1, and the pdfs at the stated convention."""

from __future__ import annotations

import numpy as np

from .. import analysis as A
from .. import paper
from .. import plotting as F
from ..context import Context, f4
from ..page import Table

ID, TITLE = "tolerance", "Tolerance analysis (paper Figs. 23-26 and Table 1)"
SUBSECTIONS = (
    ("worst-case", "Worst case along Q1Q2 (Fig. 23)"),
    ("table1", "Table 1: probabilities at Q1, O, Q2"),
    ("pdfs", "pdfs of the errors at Q1, O, Q2 (Figs. 24-26)"),
)
INTRO = (
    "Tolerances 0.05 mm on lengths and 0.03 deg on angles (paper). Worst case: exact, no sampling. "
    "Probabilities: normal errors on the linear model, closed form and Monte Carlo, at the stated convention "
    "(raw parameters, sigma = t/3, the default a). Conventions fitted to the paper's numbers appear only in "
    "the [exploration](#explore), labelled as fits."
)
DEG = A.DEG


def build(ctx: Context) -> None:
    ctx.sec(ID).p(INTRO)
    _worst_case(ctx)
    m, S = ctx.m, ctx.S
    T = A.table1(m, S, A.tolerances("raw", 3.0), f"stated: raw parameters, sigma = t/3, a = {m.a:.2f} mm")
    ctx.data["T_default"] = T
    B = A.table1_bounds(m)
    ctx.data["bounds"] = B
    _table1(ctx, T, B)
    _shared(ctx)
    _pdfs(ctx, T)


def _shared(ctx):
    """Table 1 under the shared-draw reading (one draw per parameter type, shared by the three legs)."""
    sec, m, S = ctx.sec("table1"), ctx.m, ctx.S
    SB = A.shared_draw_bounds(m)
    a_vals = np.arange(160.0, 650.1, 30.0) if not S.quick else np.array([160.0, 340.0, 415.0, 500.0, 650.0])
    k_vals = np.round(np.arange(0.5, 3.001, 0.1), 2) if not S.quick else np.array([1.0, 1.4, 1.5, 2.0, 3.0])
    SF = A.shared_draw_fit(a_vals, k_vals)
    ctx.data["shared"] = {"bounds": SB, "fit": SF}
    get = {(b["parameters"], b["quantity"], b["measure"], b["pose"]): b for b in SB}
    pb, ob = get[("paper", "position", "norm", "Q2")], get[("paper", "orientation", "norm", "Q2")]
    p1 = get[("paper", "position", "norm", "Q1")]
    keys = (
        "parameters",
        "quantity",
        "measure",
        "pose",
        "bound",
        "bound_2se",
        "paper",
        "paper_se",
        "margin_se",
        "excluded",
    )
    rel = ctx.out.csv(
        "table1_shared_draw_bounds",
        {k: [b[k] for b in SB] for k in keys},
        "Table 1 bounded under the shared-draw reading (one normal draw per parameter type, the same on the three "
        "legs): the largest P at Q1 / Q2 of any such convention whose P at O equals the paper's\n"
        "margin_se: (paper - 2 paper_se - bound_2se) / paper_se; excluded: bound_2se < paper - 2 paper_se (a 2-SE "
        "criterion); bound_2se: the bound for P at O raised by two SE",
    )
    rows = [
        [
            b["parameters"],
            b["quantity"],
            b["measure"],
            b["pose"],
            f"{b['bound']:.4f}",
            f"{b['bound_2se']:.4f}",
            f"{b['paper']:.4f} ± {b['paper_se']:.4f}",
            f"{b['margin_se']:+.1f}",
            "out of reach" if b["excluded"] else ("below, within 2 SE" if b["bound"] < b["paper"] else "reachable"),
        ]
        for b in SB
    ]
    bc, br = SF["best_chi2"], SF["best_rms"]
    sec.p(
        "**Another reading of the paper's sampling: one draw per parameter type, shared by the three legs** (the "
        "paper writes epsilon_q(1,2,3)k, which can be read as one variation of type k applied to the three legs). "
        "The same argument holds (at O the active kinds act along one direction, (1, 1, 1) for position and "
        "(1, 1, -1) for orientation, so P at O again fixes one sum), but the bound rises: "
        f"**P_ori(Q2) ≤ {ob['bound']:.3f}** and **P_pos(Q2) ≤ {pb['bound']:.3f}** (paper's 33 parameters, norm), "
        "which no longer excludes the paper's Q2 values; P_pos(Q1) is then the cell out of reach "
        f"(≤ {p1['bound']:.3f} against the paper's {p1['paper']:.4f}, {p1['margin_se']:.0f} SE). A search over "
        f"that family with sigma = t/k on every kind ({len(SF['k'])} values of k from {SF['k'].min():g} to "
        f"{SF['k'].max():g}, {len(SF['a'])} values of a from {SF['a'].min():.0f} to {SF['a'].max():.0f} mm, both "
        f"parameter sets) still fits the six values poorly ({SF['within_2se']} members match all six within two "
        "SE): the "
        f"smallest RMS difference is {br['rms']:.3f} ({br['set']}, k = {br['k_sigma']:g}, a = {br['a']:.0f} mm, "
        f"chi^2 = {br['chi2']:.0f}), the smallest chi^2 {bc['chi2']:.0f} ({bc['set']}, k = {bc['k_sigma']:g}, "
        f"a = {bc['a']:.0f} mm, RMS {bc['rms']:.3f})."
    )
    sec.add(
        Table(
            [
                "parameters",
                "quantity",
                "measure",
                "pose",
                "largest P (bound)",
                "paper ± SE",
                "margin (SE)",
                "conclusion",
            ],
            rows,
            caption="Table 1 bounded under the shared-draw reading (one draw per parameter type for the three legs)",
            number="1-shared",
            data=[rel],
        )
    )
    ctx.results["table1_shared_draw"] = {
        "bounds": [{k: b[k] for k in keys} for b in SB],
        "best_rms": dict(br),
        "best_chi2": dict(bc),
        "within_2se": SF["within_2se"],
    }


def _worst_case(ctx):
    W = A.worst_case_diagonal(ctx.m, ctx.S)
    ctx.data["W"] = W
    s = W["s"]
    cols = {"s_mm": s}
    for ps in ("raw", "paper"):
        cols[f"{ps}_position_mm"] = W[ps]["position"]
        cols[f"{ps}_position_bound_sum_mm"] = W[ps]["position_bounds"][:, 0]
        cols[f"{ps}_position_bound_abs_mm"] = W[ps]["position_bounds"][:, 1]
        cols[f"{ps}_orientation_deg"] = np.degrees(W[ps]["orientation"])
        cols[f"{ps}_orientation_bound_sum_deg"] = np.degrees(W[ps]["orientation_bounds"][:, 0])
        cols[f"{ps}_orientation_bound_abs_deg"] = np.degrees(W[ps]["orientation_bounds"][:, 1])
    rel = ctx.out.csv(
        "fig23_worst_case_diagonal",
        cols,
        "Worst case along Q1Q2 for tolerances 0.05 mm (lengths) and 0.03 deg (angles)\n"
        "exact max of |J e| over the tolerance box, and the bounds sum_k t_k|J_k| (bound_sum) and "
        "|sum_k t_k |J_k|| (bound_abs); raw = 60 raw parameters, paper = the 33 (18) of J (J_theta)",
    )
    i_o = int(np.argmin(np.abs(s)))
    for sub, q, unit, conv, pv in (
        ("a", "position", "mm", 1.0, paper.WORST_POSITION_Q2_MM),
        ("b", "orientation", "deg", 1 / DEG, paper.WORST_ORIENTATION_Q2_DEG),
    ):
        curves = []
        for ps, col in (("raw", "C0"), ("paper", "C3")):
            n = "60 raw" if ps == "raw" else ("33 paper" if q == "position" else "18 paper")
            curves.append((f"exact worst case, {n} parameters", W[ps][q] * conv, dict(color=col, lw=2.2)))
            curves.append(
                (f"bound sum t|J_k|, {n}", W[ps][f"{q}_bounds"][:, 0] * conv, dict(color=col, lw=1.2, ls="--"))
            )
            curves.append(
                (f"bound |sum t|J_k||, {n}", W[ps][f"{q}_bounds"][:, 1] * conv, dict(color=col, lw=1.2, ls=":"))
            )
        r, p_ = W["raw"][q] * conv, W["paper"][q] * conv
        ours = (
            f"Raw: {r[0]:.3f} / {r[i_o]:.3f} / {r[-1]:.3f} {unit} at Q1 / O / Q2; paper set: {p_[0]:.3f} / "
            f"{p_[i_o]:.3f} / {p_[-1]:.3f} {unit}. Paper: {pv:g} {unit} at Q2 (statement 8)."
        )
        paths = ctx.figure("worst-case", f"23{sub}", ours, [rel])
        F.worst_case_diagonal(
            paths,
            s,
            curves,
            f"maximum {q} error ({unit})",
            f"Fig. 23{sub}: maximum {q} error along Q1Q2",
            ctx.sp,
            pv,
            f"paper (text): {pv:g} {unit} at Q2",
        )


def _table1(ctx, T, B):
    sec = ctx.sec("table1")
    rows = []
    for k, pp, po in zip(A.POSES, paper.TABLE1_POSITION, paper.TABLE1_ORIENTATION):
        r = T["poses"][k]
        rows.append(
            [
                k if k != "O" else "O (isotropic)",
                f"{r['mc_p_position']:.4f} ± {r['mc_se_position']:.1e}",
                f4(r["cf_p_position"]),
                f4(pp),
                f"{r['mc_p_orientation']:.4f} ± {r['mc_se_orientation']:.1e}",
                f4(r["cf_p_orientation"]),
                f4(po),
            ]
        )
    cols = {
        c: []
        for c in (
            "pose",
            "convention",
            "mc_p_position",
            "mc_se_position",
            "cf_p_position",
            "paper_p_position",
            "mc_p_orientation",
            "mc_se_orientation",
            "cf_p_orientation",
            "paper_p_orientation",
            "n_samples",
        )
    }
    for k, pp, po in zip(A.POSES, paper.TABLE1_POSITION, paper.TABLE1_ORIENTATION):
        r = T["poses"][k]
        for c, v in (
            ("pose", k),
            ("convention", T["label"]),
            ("mc_p_position", r["mc_p_position"]),
            ("mc_se_position", r["mc_se_position"]),
            ("cf_p_position", r["cf_p_position"]),
            ("paper_p_position", pp),
            ("mc_p_orientation", r["mc_p_orientation"]),
            ("mc_se_orientation", r["mc_se_orientation"]),
            ("cf_p_orientation", r["cf_p_orientation"]),
            ("paper_p_orientation", po),
            ("n_samples", r["n"]),
        ):
            cols[c].append(v)
    rel = ctx.out.csv(
        "table1",
        cols,
        "Table 1 at the stated convention: P(|dp| <= 0.3 mm) and P(dtheta <= 0.25 deg)"
        " at Q1, O, Q2\nmc: Monte Carlo (linear model) with standard error se; cf: "
        "closed form (generalized chi-square); paper_*: the paper's printed values "
        "(typed in, not computed)",
    )
    sec.add(
        Table(
            [
                "configuration",
                "P(|dp| ≤ 0.3 mm), Monte Carlo ± SE",
                "closed form",
                "paper",
                "P(dθ ≤ 0.25°), Monte Carlo ± SE",
                "closed form",
                "paper",
            ],
            rows,
            caption=f"Table 1 at the stated convention ({T['label']}); Monte Carlo n = "
            f"{T['poses']['Q1']['n']:,} per pose, seed {ctx.S.seed}",
            number="1",
            data=[rel],
        )
    )
    sec.p(
        "With sigma = t/3 the errors sit far inside the thresholds: every probability is close to 1, far above "
        "the paper's. The paper states no sigma; can any choice of sigmas reproduce its Table 1? The bound below "
        "answers without a search over conventions."
    )
    # the bound
    keys = (
        "parameters",
        "quantity",
        "measure",
        "legs",
        "pose",
        "bound",
        "bound_2se",
        "paper",
        "paper_se",
        "paper_O",
        "paper_O_2se",
        "excluded",
        "margin_se",
        "active",
        "weights",
        "p_O",
    )
    bcols = {c: [] for c in keys}
    brows = []
    for b in B:
        for c in keys:
            v = b[c]
            bcols[c].append(
                " ".join(v)
                if c == "active"
                else " ".join(f"{k}:{w:.3f}" for k, w in v.items())
                if c == "weights"
                else str(v)
                if c == "excluded"
                else v
            )
        if b["excluded"]:
            verdict = "out of reach"
        elif b["bound"] < b["paper"]:
            verdict = "below the paper, within its sampling error"
        else:
            verdict = "reachable"
        brows.append(
            [
                b["parameters"],
                b["quantity"],
                b["measure"],
                b["legs"],
                b["pose"],
                f"{b['bound']:.4f}",
                f"{b['bound_2se']:.4f}",
                f"{b['paper']:.4f} ± {b['paper_se']:.4f}",
                f"{b['margin_se']:+.1f}",
                verdict,
            ]
        )
    relb = ctx.out.csv(
        "table1_anderson_bounds",
        bcols,
        "Anderson bounds on Table 1: the largest P at Q1 / Q2 of any normal convention whose P at O "
        "equals the paper's (bound) or the paper's plus two standard errors (bound_2se)\n"
        "excluded: bound_2se < paper - 2 paper_se (a 2-SE criterion, not a deduction); margin_se: (paper - "
        "2 paper_se - bound_2se) / paper_se, the margin of the criterion;\n"
        "assumes independent normal errors on the paper's linear model;\n"
        "weights: share of the variance at O of each active kind at the maximum; p_O: P at O of the maximising "
        "sigmas (equals paper_O)",
    )
    ctx.results["table1_bounds"] = [{k: b[k] for k in keys + ("sigma",)} for b in B]
    get = {(b["parameters"], b["quantity"], b["measure"], b["legs"], b["pose"]): b for b in B}
    ori_q2 = [b for b in B if b["pose"] == "Q2" and b["quantity"] == "orientation"]
    ori_norm_excluded = all(b["excluded"] for b in ori_q2 if b["measure"] == "norm")
    escape = [f"{b['parameters']} parameters, {b['measure']}, {b['legs']}" for b in ori_q2 if not b["excluded"]]
    ori_excluded = ori_norm_excluded
    pb = get[("paper", "position", "norm", "three legs", "Q2")]
    ob = get[("paper", "orientation", "norm", "three legs", "Q2")]
    ctx.data["bound_summary"] = {
        "orientation_q2_all_excluded": ori_excluded,
        "paper_norm_pos_q2": pb["bound"],
        "paper_norm_ori_q2": ob["bound"],
    }
    margin_o, margin_p = ob["margin_se"], pb["margin_se"]
    sec.p(
        "**The argument.** At O only dL_i and de_ix move the platform and only dl_i, dthA_iy and dg_iy turn it "
        "(statement 5; for the raw errors the corresponding raw kinds, listed in the CSV), whatever a is. At O each "
        "position kind moves P along the guide of its own leg, and each orientation kind turns the platform about "
        "the normal of its leg's parallelogram plane (leg 1: y, leg 2: z, leg 3: x), so the covariance at O "
        "depends on their sigmas only through one sum per leg: matching the paper's P at O fixes that sum and "
        "leaves the ratio between the kinds free. Every other error has no effect at O and, being independent, "
        "centred and normal, can only lower P(x ∈ K) at Q1 and Q2 for any convex set K symmetric about 0 "
        "(Anderson's inequality): the ball |x| ≤ t and the cube max|x_i| ≤ t both are. So the largest P at Q2 "
        "over the free ratio, with every other error dropped, is the most the linear model can give under any "
        "normal convention that matches P at O. "
        f"With the paper's 33 parameters and all three legs perturbed it is **P_pos(Q2) ≤ {pb['bound']:.3f}** "
        f"(paper {pb['paper']:.4f}) and **P_ori(Q2) ≤ {ob['bound']:.3f}** (paper {ob['paper']:.4f})."
    )
    sec.math(
        r"P_{\max}(Q_2) = \max_{w \in \Delta}\ P\left(|J_{Q_2} e| \leq t\right)\ \ \mathrm{s.t.}\ \ "
        r"P\left(|J_O e| \leq t\right) = P_{\mathrm{paper}}(O),\qquad e \sim N(0, \Sigma(w))"
    )
    sec.math(
        r"\mathrm{SE}(P) = \sqrt{P\,(1-P)/3000},\qquad \mathrm{margin} = "
        r"\frac{P_{\mathrm{paper}} - 2\,\mathrm{SE} - P_{\max}^{(+2\,\mathrm{SE\ at\ }O)}}{\mathrm{SE}}"
    )
    sec.p(
        "**What the bound assumes.** (1) The paper's linear model (J, J_theta of the differential vector method; "
        "the exact model differs by about 1e-3 relative, [Fig. B1](#fig-b1)); (2) independent errors, each "
        "centred and normal, one draw per parameter and leg (any sigmas); (3) the paper's measures (the norm "
        "|dp| and the rotation angle). **The exclusion is a statistical criterion, not a deduction:** the "
        "paper's values are estimates from about 3000 samples, and a row is called *out of reach* when even the "
        "bound for a P at O two standard errors above the paper's stays more than two standard errors below the "
        "paper's value. The margins by which the criterion is met (paper - 2 SE - bound_2se, in SE of the "
        f"paper's estimate; paper's 33 parameters, three legs, norm): **{margin_o:.0f} SE** for P_ori(Q2), "
        f"**{margin_p:.0f} SE** for P_pos(Q2); every row's margin is in the table and the CSV. Under another "
        "reading of the paper's "
        "sampling, one draw per parameter type shared by the three legs, the bound changes: see below."
    )
    sec.add(
        Table(
            [
                "parameters",
                "quantity",
                "measure",
                "legs perturbed",
                "pose",
                "largest P (bound)",
                "bound, P at O + 2 SE",
                "paper ± SE",
                "margin (SE)",
                "conclusion",
            ],
            brows,
            caption="Table 1 bounded: the most any normal convention can give at Q1 and Q2 while matching the "
            "paper's P at O",
            number="1-bound",
            data=[relb],
        )
    )
    out = [f"{b['parameters']} {b['quantity']} {b['measure']} {b['legs']} {b['pose']}" for b in B if b["excluded"]]
    within = [
        f"{b['parameters']} {b['quantity']} {b['measure']} {b['legs']} {b['pose']}"
        for b in B
        if not b["excluded"] and b["bound"] < b["paper"]
    ]
    if ori_norm_excluded:
        concl = (
            "**No convention of independent normal errors on the paper's linear model reproduces Table 1** (to "
            "the two-standard-error criterion above). With the paper's own measures (the "
            "norm |dp|_2 and the rotation angle dθ) P_ori(Q2) is out of reach for both parameter sets, whether "
            "the three legs or leg 1 alone are perturbed, even allowing two standard errors of the paper's "
            "sampling at O and at Q2; so no choice of sigma, a or parameter set gives the paper's orientation "
            "row. "
        )
        if escape:
            concl += (
                "Only readings the paper does not use escape the bound for the orientation at Q2: "
                + "; ".join(escape)
                + " (max-abs: the largest component instead of the norm). "
            )
    else:
        concl = "The bound does not exclude every normal reading of the orientation row at Q2. "
    concl += f"Out of reach: {len(out)} of {len(B)} rows"
    concl += f"; below the paper but within its sampling error: {', '.join(within)}." if within else "."
    sec.p(
        concl + " The test suite checks these bounds against a Monte Carlo of the reduced model and checks that "
        "random conventions never exceed them."
    )


def _pdfs(ctx, T):
    sec = ctx.sec("pdfs")
    for num, k in (("24", "Q1"), ("25", "O"), ("26", "Q2")):
        r = T["poses"][k]
        ep, dp_ = r["hist_position"]
        eo, do_ = r["hist_orientation"]
        gp, fp = r["pdf_position"]
        go, fo = r["pdf_orientation"]
        data = [
            ctx.out.csv(
                f"fig{num}_histograms_{k}",
                {
                    "position_bin_lo_mm": ep[:-1],
                    "position_bin_hi_mm": ep[1:],
                    "position_density_per_mm": dp_,
                    "orientation_bin_lo_deg": np.degrees(eo[:-1]),
                    "orientation_bin_hi_deg": np.degrees(eo[1:]),
                    "orientation_density_per_deg": do_ * DEG,
                },
                f"Monte Carlo histograms (pdf) of |dp| and dtheta at {k}, {T['label']}",
            ),
            ctx.out.csv(
                f"fig{num}_closed_form_pdf_{k}",
                {
                    "position_mm": gp,
                    "position_cdf": r["cdf_position"][1],
                    "position_pdf_per_mm": fp,
                    "orientation_deg": np.degrees(go),
                    "orientation_cdf": r["cdf_orientation"][1],
                    "orientation_pdf_per_deg": fo * DEG,
                },
                f"Closed-form CDF and pdf (central differences of the CDF) of |dp| and dtheta at {k}, {T['label']}",
            ),
        ]
        for sub, q in (("a", "position"), ("b", "orientation")):
            if q == "position":
                e, dn, g, pdf = ep, dp_, gp, fp
            else:
                e, dn, g, pdf = np.degrees(eo), do_ * DEG, np.degrees(go), fo * DEG
            thr = paper.THRESHOLD_POSITION_MM if q == "position" else paper.THRESHOLD_ORIENTATION_DEG
            unit = "mm" if q == "position" else "deg"
            conv = 1.0 if q == "position" else 1 / DEG
            mi = 0 if q == "position" else 1
            ours = (
                f"Mean {r['mean'][mi] * conv:.4f} {unit}, P(<= {thr:g} {unit}) = {r[f'mc_p_{q}']:.4f} (Monte Carlo) "
                f"/ {r[f'cf_p_{q}']:.4f} (closed form); paper (Table 1): "
                f"{(paper.TABLE1_POSITION if q == 'position' else paper.TABLE1_ORIENTATION)[A.POSES.index(k)]:.4f}."
            )
            paths = ctx.figure(sec, f"{num}{sub}", ours, data, n=f"{ctx.S.mc_n:,}", a=f"{ctx.m.a:.2f}")
            F.pdf_panel(
                paths,
                [("stated: raw, σ = t/3", e, dn, g, pdf, "C0")],
                f"{'|dp|' if q == 'position' else 'dθ'} ({unit})",
                f"Fig. {num}{sub}: pdf of the {q} error at {k}",
                thr,
                f"threshold {thr:g} {unit} (Table 1)",
            )
