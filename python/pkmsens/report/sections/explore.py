"""How statements 7-9 move with the conventions the paper does not state (sigma, a, the parameter
set, the distribution, the measure of the error, the legs perturbed, the model): curves, the fit
closest to the paper's Table 1 (labelled as a fit) and every convention tried in one table."""

from __future__ import annotations

import numpy as np

import pkmsens

from .. import analysis as A
from .. import paper
from .. import plotting as F
from ..context import Context, f4
from ..page import Table

DEG = A.DEG

ID, TITLE = "explore", "How statements 7-9 move with sigma, a and the parameter set (fits)"
INTRO = (
    "The paper does not state sigma, a, the sampled parameter set or its measure of the error. Statement 7 and "
    "the position parts of statements 8 and 9 depend on a (the lever arm rho_i of the guide angles), statements "
    "8 and 9 on the parameter set, statement 9 on sigma. The figures below show how our numbers move. Every "
    "convention fitted here to the paper's numbers is a **fit**, not the paper's convention; the report's "
    "figures elsewhere use the stated convention. Table 1's bound ([Table 1](#table1)) shows that no normal "
    "convention can reproduce the paper's Table 1, whatever the fit."
)


def build(ctx: Context) -> None:
    m, S = ctx.m, ctx.S
    sec = ctx.sec(ID)
    sec.p(INTRO)
    I7, I8 = A.item7_over_a(S), A.item8_over_a(S)
    G = A.item9_grid(S, S.a_values, S.k_sigmas)
    Gf = A.item9_grid(S, S.a_values, S.k_fine)
    ctx.data.update(I7=I7, I8=I8, G=G, Gf=Gf, Gn=A.item9_grid(S, np.array(list(A.named_a(m).values())), S.k_fine))
    b = Gf["best"]
    mb = pkmsens.Orthoglide(a=b["a"])
    label = f"{b['set']} parameters, k_sigma = {b['k_sigma']:g}, a = {b['a']:.0f} mm"
    tol = A.tolerances(b["set"], b["k_sigma"])
    T_best = A.table1(mb, S, tol, f"fit: {label}")
    ctx.data["fit"] = {"machine": mb, "tol": tol, "label": label, "T": T_best}
    ctx.data["T_best"] = T_best
    ctx.data["widened"] = A.widened_conventions(S, sorted(A.named_a(m).values()))


def figures(ctx: Context) -> None:
    """The figures and tables of this section (after the statements, whose headlines they quote)."""
    d = ctx.data
    sec = ctx.sec(ID)
    _figures(ctx, sec, d["I7"], d["I8"], d["G"], d["Gf"])
    _fit_table(ctx, sec, d["fit"]["T"])
    _tried(ctx, sec, d["widened"])


def _fit_table(ctx, sec, T):
    rows = []
    for k, pp, po in zip(A.POSES, paper.TABLE1_POSITION, paper.TABLE1_ORIENTATION):
        r = T["poses"][k]
        rows.append(
            [
                k,
                f"{r['mc_p_position']:.4f} ± {r['mc_se_position']:.1e}",
                f4(r["cf_p_position"]),
                f4(pp),
                f"{r['mc_p_orientation']:.4f} ± {r['mc_se_orientation']:.1e}",
                f4(r["cf_p_orientation"]),
                f4(po),
            ]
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
            caption=f"Table 1 at the fitted normal convention (a fit, not the paper's): {ctx.data['fit']['label']}",
            number="1-fit",
        )
    )


def _tried(ctx, sec, W):
    cols = {
        c: []
        for c in (
            "distribution",
            "parameters",
            "measure",
            "legs",
            "model",
            "tried",
            "best",
            "rms",
            "P_pos_Q1",
            "P_pos_O",
            "P_pos_Q2",
            "P_ori_Q1",
            "P_ori_O",
            "P_ori_Q2",
        )
    }
    rows = []
    for w in sorted(W, key=lambda w: w["rms"]):
        for c in ("distribution", "parameters", "measure", "legs", "model", "tried", "best", "rms"):
            cols[c].append(w[c])
        for j, c in enumerate(("P_pos_Q1", "P_pos_O", "P_pos_Q2", "P_ori_Q1", "P_ori_O", "P_ori_Q2")):
            cols[c].append(w["P"][j])
        rows.append(
            [
                w["distribution"],
                w["parameters"],
                w["measure"],
                w["legs"],
                "linkage C (position only)" if w["model"] == "C" else "J (differential vector method)",
                str(w["tried"]),
                w["best"],
                f"{w['rms']:.4f}",
                ", ".join("–" if not np.isfinite(v) else f"{v:.3f}" for v in w["P"]),
            ]
        )
    rel = ctx.out.csv(
        "conventions_tried",
        cols,
        "Every convention family tried for Table 1, with its closest member (a fit) and the RMS of "
        "its differences to the paper's values\nP_*: probabilities of that member (nan: not defined "
        "for the linkage model)",
    )
    k = ctx.S.k_wide
    sec.p(
        f"Every family of conventions tried, each over k_sigma in {{{', '.join(f'{x:g}' for x in k)}}} (normal) and "
        "the values of a with a meaning; uniform errors on [-t, t] by a Monte Carlo of the linear model "
        f"({ctx.S.uniform_n:,} samples per pose). Sorted by the RMS distance of the closest member to the "
        "paper's six values (three for the linkage model)."
    )
    sec.add(
        Table(
            [
                "distribution",
                "parameters",
                "measure of the error",
                "legs perturbed",
                "model",
                "conventions tried",
                "closest (fit)",
                "RMS to paper",
                "P at Q1, O, Q2 (position; orientation)",
            ],
            rows,
            caption="Every convention tried",
            number="E-all",
            data=[rel],
        )
    )


def _figures(ctx, sec, I7, I8, G, Gf):
    # E1: item 7
    rel = ctx.out.csv(
        "figE1_item7_vs_a",
        {
            "a_mm": I7["a"],
            "mu_dthAy_times_1deg_mm": I7["mu_1deg"],
            "one_leg_linear_mm": I7["one_leg_linear"],
            "one_leg_exact_mm": I7["one_leg_exact"],
            "three_legs_exact_mm": I7["three_legs_exact"],
            "rho1_at_Q2_mm": I7["rho_q2"],
        },
        "Position error at Q2 for dthAy = 1 deg as a function of a (mm)",
    )
    path = ctx.figure(sec, "E1", ctx.verdicts["7"].headline if "7" in ctx.verdicts else "", [rel])
    F.convention_curves(
        path,
        I7["a"],
        [
            (
                "|dp| at Q2 for dthAy = 1 deg",
                "position error (mm)",
                [
                    ("mu_dthAy x 1 deg (index, 3 legs)", I7["mu_1deg"], dict(color="C0", lw=2)),
                    ("one leg, linear", I7["one_leg_linear"], dict(color="C1", lw=2)),
                    ("one leg, exact", I7["one_leg_exact"], dict(color="C1", lw=1.2, ls="--")),
                    ("three legs at once, exact", I7["three_legs_exact"], dict(color="C2", lw=2)),
                ],
                [(paper.DTHAY_1DEG_Q2_MM, "paper: about 4.8 mm", 0)],
            )
        ],
        "a, guide origin |OA_i| (mm)",
        "Statement 7 against the unstated a",
        vlines=ctx.named_a_lines(),
    )
    named = A.named_a(ctx.m)
    head = [f"a = {v:.2f} mm ({k})" for k, v in named.items()]
    sec.add(
        Table(
            ["|dp| at Q2 for dthAy = 1 deg", *head, "a giving 4.8 mm (paper)"],
            [
                [
                    k,
                    *[f"{float(np.interp(a_, I7['a'], v)):.3f} mm" for a_ in named.values()],
                    ", ".join(f"{c:.0f} mm" for c in A.crossing(I7["a"], v, paper.DTHAY_1DEG_Q2_MM)) or "none in range",
                ]
                for k, v in (
                    ("mu_dthAy x 1 deg (3 legs, index)", I7["mu_1deg"]),
                    ("one leg, linear", I7["one_leg_linear"]),
                    ("one leg, exact", I7["one_leg_exact"]),
                    ("three legs at once, exact", I7["three_legs_exact"]),
                )
            ],
            caption="Statement 7 against a (paper: about 4.8 mm)",
            number="E1",
            data=[rel],
        )
    )
    # E2: item 8
    cols = {"a_mm": I8["a"]}
    for ps in ("raw", "paper"):
        cols[f"{ps}_position_mm"] = I8[ps]["position"]
        cols[f"{ps}_position_bound_sum_mm"] = I8[ps]["position_bounds"][:, 0]
        cols[f"{ps}_position_bound_abs_mm"] = I8[ps]["position_bounds"][:, 1]
        cols[f"{ps}_orientation_deg"] = np.degrees(I8[ps]["orientation"])
        cols[f"{ps}_orientation_bound_sum_deg"] = np.degrees(I8[ps]["orientation_bounds"][:, 0])
        cols[f"{ps}_orientation_bound_abs_deg"] = np.degrees(I8[ps]["orientation_bounds"][:, 1])
    rel = ctx.out.csv("figE2_item8_vs_a", cols, "Worst case at Q2 against a (tolerances 0.05 mm, 0.03 deg)")
    panels = []
    for q, unit, conv, pv in (
        ("position", "mm", 1.0, paper.WORST_POSITION_Q2_MM),
        ("orientation", "deg", 1 / DEG, paper.WORST_ORIENTATION_Q2_DEG),
    ):
        curves = []
        for ps, col in (("raw", "C0"), ("paper", "C3")):
            curves += [
                (f"exact, {ps} parameters", I8[ps][q] * conv, dict(color=col, lw=2.2)),
                (f"bound sum t|J_k|, {ps}", I8[ps][f"{q}_bounds"][:, 0] * conv, dict(color=col, lw=1.2, ls="--")),
                (f"bound |sum t|J_k||, {ps}", I8[ps][f"{q}_bounds"][:, 1] * conv, dict(color=col, lw=1.2, ls=":")),
            ]
        panels.append((f"worst-case {q} at Q2", f"{q} error ({unit})", curves, [(pv, f"paper: {pv:g} {unit}", 0)]))
    path = ctx.figure(sec, "E2", ctx.verdicts["8"].headline if "8" in ctx.verdicts else "", [rel])
    F.convention_curves(
        path,
        I8["a"],
        panels,
        "a, guide origin |OA_i| (mm)",
        "Statement 8 against the unstated conventions",
        vlines=ctx.named_a_lines(),
    )
    rows = []
    for ps in ("raw", "paper"):
        for j, lab in enumerate(("exact", "bound sum t|J_k|", "bound |sum t|J_k||")):
            y = I8[ps]["position"] if j == 0 else I8[ps]["position_bounds"][:, j - 1]
            yo = I8[ps]["orientation"] if j == 0 else I8[ps]["orientation_bounds"][:, j - 1]
            rows.append(
                [
                    ps,
                    lab,
                    *[f"{float(np.interp(a_, I8['a'], y)):.3f} mm" for a_ in named.values()],
                    ", ".join(f"{c:.0f} mm" for c in A.crossing(I8["a"], y, paper.WORST_POSITION_Q2_MM))
                    or f"none (min {y.min():.3f} mm)",
                    f"{np.degrees(yo[0]):.3f} deg",
                ]
            )
    sec.add(
        Table(
            [
                "parameters",
                "maximum",
                *[f"position, {h}" for h in head],
                "a giving 0.7 mm (paper)",
                "orientation (any a; paper 0.4 deg)",
            ],
            rows,
            caption="Statement 8: worst case at Q2 against the conventions",
            number="E2",
            data=[rel],
        )
    )
    # E3: item 9 against a for each (set, k)
    cols = {"a_mm": G["a"]}
    for js, ps in enumerate(G["sets"]):
        for jk, k in enumerate(G["k"]):
            for j, lab in enumerate(("pos_Q1", "pos_O", "pos_Q2", "ori_Q1", "ori_O", "ori_Q2")):
                cols[f"{ps}_k{k:g}_{lab}"] = G["P"][js, jk, :, j]
            cols[f"{ps}_k{k:g}_rms"] = G["rms"][js, jk]
    rel = ctx.out.csv(
        "figE3_item9_vs_a",
        cols,
        "Closed-form Table 1 against a for each parameter set and k_sigma (sigma = t / k_sigma)\n"
        "rms: root mean square of the six differences to the paper's Table 1",
    )
    panels = []
    se = np.sqrt(G["paper"] * (1 - G["paper"]) / paper.TABLE1_SAMPLES)
    for j, (q, k) in enumerate([(q, k) for q in ("position", "orientation") for k in A.POSES]):
        curves = []
        for js, ps in enumerate(G["sets"]):
            for jk, kk in enumerate(G["k"]):
                curves.append(
                    (
                        f"{ps}, k_sigma = {kk:g}",
                        G["P"][js, jk, :, j],
                        dict(color=f"C{jk}", ls="-" if ps == "raw" else "--", lw=1.8),
                    )
                )
        thr = "|dp| ≤ 0.3 mm" if q == "position" else "dθ ≤ 0.25°"
        panels.append(
            (
                f"P({thr}) at {k}",
                "probability",
                curves,
                [(G["paper"][j], "paper (band: ±2 SE of 3000 samples)", 2 * se[j])],
            )
        )
    path = ctx.figure(sec, "E3", ctx.verdicts["9"].headline if "9" in ctx.verdicts else "", [rel])
    F.convention_curves(
        path, G["a"], panels, "a (mm)", "Table 1 against the unstated conventions", vlines=ctx.named_a_lines()
    )
    # E4: distance maps (fine k grid)
    cols = {"set": [], "k_sigma": [], "a_mm": [], "rms": [], "chi2": []}
    for js, ps in enumerate(Gf["sets"]):
        for jk, k in enumerate(Gf["k"]):
            for ia, a in enumerate(Gf["a"]):
                for c, v in (
                    ("set", ps),
                    ("k_sigma", k),
                    ("a_mm", a),
                    ("rms", Gf["rms"][js, jk, ia]),
                    ("chi2", Gf["chi2"][js, jk, ia]),
                ):
                    cols[c].append(v)
    rel = ctx.out.csv(
        "figE4_item9_distance", cols, "Distance of the closed-form Table 1 to the paper's, on a fine (k_sigma, a) grid"
    )
    b = Gf["best"]
    path = ctx.figure(
        sec,
        "E4",
        f"Minimum: {b['set']} parameters, k_sigma = {b['k_sigma']:g}, a = {b['a']:.0f} mm, RMS {b['rms']:.4f}.",
        [rel],
    )
    marks = []
    for js in range(2):
        jk, ia = np.unravel_index(np.argmin(Gf["rms"][js]), Gf["rms"][js].shape)
        marks.append((Gf["a"][ia], Gf["k"][jk]))
    F.distance_maps(
        path,
        Gf["a"],
        Gf["k"],
        [Gf["rms"][0], Gf["rms"][1]],
        ["raw parameters (60)", "paper parameters (33 / 18)"],
        marks,
        "RMS distance to the paper's Table 1",
        "RMS of the six differences",
    )
    # table: the best sigma for each parameter set at each named a, and the overall best
    Gn = ctx.data["Gn"]
    rows = [["paper (its values)", "", "", *[f4(v) for v in G["paper"]], ""]]
    for ia, (nk, a_) in enumerate(named.items()):
        for js, ps in enumerate(Gn["sets"]):
            jk = int(np.argmin(Gn["rms"][js, :, ia]))
            rows.append(
                [
                    ps,
                    f"{Gn['k'][jk]:g}",
                    f"{a_:.2f} ({nk})",
                    *[f4(v) for v in Gn["P"][js, jk, ia]],
                    f4(Gn["rms"][js, jk, ia]),
                ]
            )
    rows.append(
        [f"{b['set']} (closest overall)", f"{b['k_sigma']:g}", f"{b['a']:.0f}", *[f4(v) for v in b["P"]], f4(b["rms"])]
    )
    sec.add(
        Table(
            [
                "parameters",
                "best k_sigma",
                "a (mm)",
                "P_pos Q1",
                "P_pos O",
                "P_pos Q2",
                "P_ori Q1",
                "P_ori O",
                "P_ori Q2",
                "RMS to paper",
            ],
            rows,
            caption="Closed-form Table 1: for each parameter set and named a, the k_sigma (fine grid) that comes "
            "closest to the paper; last row the closest convention overall",
            number="E3",
            data=[rel],
        )
    )
