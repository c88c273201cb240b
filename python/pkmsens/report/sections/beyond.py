"""Beyond the paper: the linearisation error over C_u, and the worst case and the closed form over
the whole cube (at the stated convention)."""

from __future__ import annotations

import numpy as np

from .. import analysis as A
from .. import checks
from .. import plotting as F
from ..context import Context
from ..page import Table

ID, TITLE = "beyond", "Beyond the paper"
SUBSECTIONS = (
    ("linearisation", "Linearisation error over C_u"),
    ("cube", "Worst case and closed form over the whole cube"),
    ("coefficients", "Sensitivity coefficients over the whole cube (statement 12)"),
    ("dimensions", "The results against the dimensions d, L, r and a"),
    ("sobol", "Global sensitivity: Sobol indices on the exact model"),
    ("calibration-mc", "Calibration Monte Carlo with unmodelled effects (statement 10)"),
)
INTRO = (
    "Results the paper does not show: how good its linear model is, and the tolerance results over the whole "
    "workspace rather than its diagonal."
)
CUBE_LABELS = {
    "wc_position": "worst-case position (mm)",
    "wc_orientation_deg": "worst-case orientation (deg)",
    "p_position_default": "P(|dp| ≤ 0.3 mm), stated convention",
    "p_orientation_default": "P(dθ ≤ 0.25°), stated convention",
    "p_position_closest": "P(|dp| ≤ 0.3 mm), fit (exploration)",
    "p_orientation_closest": "P(dθ ≤ 0.25°), fit (exploration)",
}


def _fmt_value(key, v):
    """Probabilities close to 1 as 1 - P in scientific notation; others with 4 decimals."""
    if key.startswith("p") and v > 1 - 1e-12:
        return "1 (to round-off)"
    if key.startswith("p") and v > 0.9999:
        return f"1 - {1 - v:.1e}"
    return f"{v:.4f}"


def _fmt_at(key, v, pose):
    return "many points" if key.startswith("p") and v > 1 - 1e-12 else checks.fmt_pose(pose)


def build(ctx: Context) -> None:
    m, S = ctx.m, ctx.S
    ctx.sec(ID).p(INTRO)
    LM = A.linearisation_map(m, S)
    LS = A.linearisation_scaling(m, S)
    fit = ctx.data["fit"]
    CM = A.cube_maps(m, fit["machine"], S, fit["tol"])
    _figures(ctx, ctx.sec("linearisation"), ctx.sec("cube"), LM, LS, CM, fit["label"])
    _coefficients(ctx, ctx.sec("coefficients"), ctx.data["coef_max"])
    _dimensions(ctx, ctx.sec("dimensions"))
    _sobol(ctx, ctx.sec("sobol"))
    _calibration_mc(ctx, ctx.sec("calibration-mc"))


def _calibration_mc(ctx, sec):
    """Fig. B8 and Table B8: the calibration Monte Carlo (analysis.calibration_monte_carlo)."""
    R = ctx.data.get("calibration_mc") or A.calibration_monte_carlo(ctx.m, ctx.S.calib_machines, seed=ctx.S.seed)
    ctx.data["calibration_mc"] = R
    U = R["unmodelled"]
    um = 1000.0
    med = {k: float(np.median(R[k])) for k in ("before", "after_best", "after_real", "ori_before", "ori_after")}
    p95 = {k: float(np.percentile(R[k], 95)) for k in ("before", "after_best", "after_real")}
    cols = {k: R[k] for k in ("before", "after_best", "after_real", "ori_before", "ori_after", "ori_pred_err")}
    rel = ctx.out.csv(
        "figB8_calibration_monte_carlo",
        cols,
        f"Calibration Monte Carlo over {R['n_machines']} simulated machines: RMS over {R['check_points']} poses of "
        "C_u of the position error (mm) with the nominal commands (before), after compensation with nothing "
        "unmodelled (after_best) and with the unmodelled effects (after_real); orientation error (rad) before / "
        "after and the error of the calibrated model's prediction of it (ori_pred_err)\n"
        f"unmodelled: {U.describe()}",
    )
    sec.p(
        f"Statement 10's simulation on one machine is a best case: the data come from the very model that is "
        f"identified. Here {R['n_machines']} machines are drawn at the paper's tolerances, measured at {R['k']} "
        f"designed poses ({um * R['noise']:g} µm noise) and calibrated, once with nothing unmodelled and once "
        f"with what a real machine adds: {U.describe()}. Median RMS position error over C_u: "
        f"{um * med['before']:.1f} µm before, {um * med['after_best']:.1f} µm after in the best case, "
        f"**{um * med['after_real']:.1f} µm after with the unmodelled effects** (95th percentile "
        f"{um * p95['before']:.1f}, {um * p95['after_best']:.1f} and {um * p95['after_real']:.1f} µm). The "
        f"orientation error is unchanged ({np.degrees(med['ori_before']):.4f} -> {np.degrees(med['ori_after']):.4f} "
        "deg median): this follows from the kinematics (three joint commands cannot turn the platform), not from "
        "the simulation."
    )
    path = ctx.figure(
        sec,
        "B8",
        f"Median RMS position error {um * med['before']:.1f} -> {um * med['after_best']:.1f} µm (best case) and "
        f"-> {um * med['after_real']:.1f} µm (with unmodelled effects); the calibrated model's orientation "
        f"prediction is off by {np.degrees(np.median(R['ori_pred_err'])):.3f} deg (median), more than the "
        f"orientation error itself ({np.degrees(med['ori_before']):.3f} deg).",
        [rel],
        n=R["n_machines"],
        c=R["check_points"],
        k=R["k"],
        noise=f"{um * R['noise']:g}",
        unmodelled=U.describe(),
    )
    F.ecdf_panels(
        path,
        [
            (
                "position error over C_u (RMS per machine)",
                "mm",
                [
                    ("nominal commands", R["before"], dict(color="0.4")),
                    ("calibrated, nothing unmodelled (best case)", R["after_best"], dict(color="C2", ls="--")),
                    ("calibrated, with unmodelled effects", R["after_real"], dict(color="C3")),
                ],
            ),
            (
                "orientation error (RMS per machine)",
                "rad",
                [
                    ("nominal commands", R["ori_before"], dict(color="0.4")),
                    ("compensated (unchanged)", R["ori_after"], dict(color="C3", ls="--")),
                    ("error of the calibrated model's prediction", R["ori_pred_err"], dict(color="C1", ls=":")),
                ],
            ),
        ],
        f"Calibration over {R['n_machines']} simulated machines (best case and with unmodelled effects)",
    )
    rows = []
    for kind, v in R["estimate_rms_over_sigma"].items():
        idf = R["orientation_identifiable"].get(kind)
        rows.append(
            [
                kind,
                "dl: the mismatch" if idf is None else (", ".join(idf) if idf else "none (only in combinations)"),
                f"{v:.2f}",
            ]
        )
    sec.add(
        Table(
            [
                "orientation-causing kind",
                "base parameters among its 3 (position measurements)",
                "RMS estimate error / sigma",
            ],
            rows,
            caption=f"Identifiability of the parameters that turn the platform from position-only measurements "
            f"({R['k']} designed poses; rank {R['rank']} of 60); estimate error over the {R['n_machines']} machines "
            "with unmodelled effects, in units of the parameter's sigma (1: no better than the tolerance)",
            number="B8",
            data=[rel],
        )
    )
    sec.p(
        "Position measurements do not identify what turns the platform: the bar-pair mismatch, the y-angles of the "
        "slider and platform sides and most of the others enter only in combinations with position parameters "
        "(the calibration's combinations: "
        + "; ".join(R["combinations"][:2])
        + "; ...), so their estimates absorb position errors and the calibrated model's predicted orientation is "
        "no guide to the real one. Orientation errors are met by tolerances (the summary's second table) or by "
        "measuring orientation (kind 'pose')."
    )
    ctx.results["calibration_monte_carlo"] = {
        "n_machines": R["n_machines"],
        "median_mm": {k: med[k] for k in ("before", "after_best", "after_real")},
        "p95_mm": p95,
        "median_orientation_deg": {k: float(np.degrees(med[k])) for k in ("ori_before", "ori_after")},
        "median_orientation_prediction_error_deg": float(np.degrees(np.median(R["ori_pred_err"]))),
        "estimate_rms_over_sigma": R["estimate_rms_over_sigma"],
        "unmodelled": U.describe(),
    }


def _sobol(ctx, sec):
    """Fig. B7: Sobol indices per kind at Q2 (pkmsens.sobol_indices)."""
    import pkmsens

    m = ctx.m
    ne, nl = ctx.S.sobol_n
    R = pkmsens.sobol_indices(m, m.Q2, A.tolerances("raw", 3.0), n=ne, n_linear=nl, groups="type", seed=ctx.S.seed)
    lab = list(R.labels)
    cols = {"kind": lab}
    for j, o in enumerate(R.outputs):
        cols[f"{o}_first"], cols[f"{o}_total"] = R.first[j], R.total[j]
        cols[f"{o}_first_lo"], cols[f"{o}_first_hi"] = R.first_ci[j, :, 0], R.first_ci[j, :, 1]
        cols[f"{o}_total_lo"], cols[f"{o}_total_hi"] = R.total_ci[j, :, 0], R.total_ci[j, :, 1]
    rel = ctx.out.csv(
        "figB7_sobol",
        cols,
        f"Sobol first-order and total indices of |dp| (position) and |dtheta| (orientation) at Q2 per kind of raw "
        f"error, exact model\n{R.method}; {R.n_exact} exact and {R.n_linear} linear paired samples; lo/hi: "
        f"{100 * R.confidence:.0f} % bootstrap ({R.bootstrap} replicates)",
    )

    def top(j, which):
        v = (R.first if which == "first" else R.total)[j]
        o = np.argsort(-v)[:3]
        return ", ".join(f"{lab[i]} {v[i]:.3f}" for i in o)

    sec.math(
        r"S_i = \frac{\mathrm{Var}(E[Y \mid X_i])}{\mathrm{Var}\,Y},\quad "
        r"S_{Ti} = \frac{E[\mathrm{Var}(Y \mid X_{\sim i})]}{\mathrm{Var}\,Y},\qquad "
        r"\hat S_i = \frac{\overline{f_B\,(f_{AB_i} - f_A)}}{\hat V},\quad "
        r"\hat S_{Ti} = \frac{\overline{(f_A - f_{AB_i})^2}}{2\hat V}"
    )
    sec.p(
        "Variance-based (global) sensitivity complements the paper's local coefficients: the first-order index "
        "S_i is the share of the variance of |dp| (or |dθ|) that one kind of error explains alone, the total "
        "index S_Ti the share it takes part in, interactions included. Because |dp| is a norm of the sum of all "
        f"contributions, interactions are large: the first-order indices of |dp| sum to {R.first[0].sum():.2f} "
        f"and the totals to {R.total[0].sum():.2f}; the variance shares of the summary (linear, per component) are "
        "a different measure."
    )
    paths = ctx.figure(
        sec,
        "B7",
        f"|dp|: largest total {top(0, 'total')}; largest first order {top(0, 'first')}. |dθ|: largest total "
        f"{top(1, 'total')}. Largest 95 % half-width {R.half_width:.3f}.",
        [rel],
        n_exact=f"{R.n_exact:,}",
        n_linear=f"{R.n_linear:,}",
    )
    F.sobol_bars(
        paths,
        lab,
        [
            (f"|dp| at Q2 (variance {R.variance[0]:.2e} mm²)", R.first[0], R.first_ci[0], R.total[0], R.total_ci[0]),
            (
                f"|dθ| at Q2 (variance {R.variance[1]:.2e} rad²)",
                R.first[1],
                R.first_ci[1],
                R.total[1],
                R.total_ci[1],
            ),
        ],
        "Sobol indices at Q2, exact model, per kind of raw error",
    )
    ctx.results["sobol_Q2"] = R.to_dict()


def _dimensions(ctx, sec):
    """Fig. B6: the paper's results as each of a, d, L, r is scaled (analysis.dimension_sweep)."""
    m = ctx.m
    R = A.dimension_sweep(m, ctx.S.dim_factors)
    f = R["factors"]
    cols = {"factor": f}
    for dim in A.DIMENSIONS:
        for k, v in R[dim].items():
            cols[f"{dim}_{k}"] = v
    rel = ctx.out.csv(
        "figB6_dimensions",
        cols,
        "The paper's results as each dimension is scaled by factor (the others at the prototype's; a held when L "
        "and r vary)\nvalue: the scaled dimension (mm); wc_*: exact worst case at Q2 (mm, rad), raw parameters, "
        "0.05 mm / 0.03 deg; p_*: P(|dp| <= 0.3 mm), P(dtheta <= 0.25 deg) at Q2, sigma = t/3; nu_dl_O: "
        "small-angle nu_dl at O (rad/mm); mu_dthAy_Q2 (mm/rad)",
    )
    style = {
        "a": dict(color="C0"),
        "d": dict(color="C1", ls="--"),
        "L": dict(color="C2", ls="-."),
        "r": dict(color="C3", ls=":"),
    }

    def curves(key, conv=1.0):
        return [(f"{dim} x factor", R[dim][key] * conv, dict(lw=2, **style[dim])) for dim in A.DIMENSIONS]

    nu_cf = [("closed form sqrt(3)/d", np.sqrt(3) / R["d"]["value"], dict(color="k", ls=":", lw=1.2))]
    panels = [
        ("worst-case position at Q2", "mm", curves("wc_position"), []),
        ("worst-case orientation at Q2", "deg", curves("wc_orientation", 1 / A.DEG), []),
        ("P(|dp| ≤ 0.3 mm) at Q2", "probability", curves("p_position"), []),
        ("P(dθ ≤ 0.25°) at Q2", "probability", curves("p_orientation"), []),
        ("nu_dl at O (small-angle)", "rad/mm", curves("nu_dl_O") + nu_cf, []),
        ("mu_dthAy at Q2", "mm/rad", curves("mu_dthAy_Q2"), []),
    ]
    b = R["base"]

    def slope(dim, key):
        y = R[dim][key]
        i = int(np.argmin(np.abs(f - 1.0)))
        j = min(i + 1, len(f) - 1)
        k = max(i - 1, 0)
        return float((np.log(y[j]) - np.log(y[k])) / (np.log(f[j]) - np.log(f[k])))

    el = {dim: slope(dim, "wc_position") for dim in A.DIMENSIONS}
    eo = {dim: slope(dim, "wc_orientation") for dim in A.DIMENSIONS}
    i1 = int(np.argmin(np.abs(f - 1.0)))
    sec.p(
        "How the paper's results move with the dimensions it fixes (L, d, r) and the one it does not give (a). "
        "Elasticities at the prototype (d log result / d log dimension) of the worst case at Q2: position "
        + ", ".join(f"{d_} {el[d_]:+.2f}" for d_ in A.DIMENSIONS)
        + "; orientation "
        + ", ".join(f"{d_} {eo[d_]:+.2f}" for d_ in A.DIMENSIONS)
        + f". nu_dl at O is sqrt(3)/d = {np.sqrt(3) / b['d']:.5f} rad/mm (small-angle; "
        f"{R['d']['nu_dl_O'][i1]:.5f} computed): it depends on d only."
    )
    paths = ctx.figure(
        sec,
        "B6",
        f"At factor 1 (the prototype): {R['a']['wc_position'][i1]:.3f} mm and "
        f"{np.degrees(R['a']['wc_orientation'][i1]):.3f} deg at Q2. Largest elasticity of the position worst case: "
        f"{max(el, key=lambda k: abs(el[k]))} ({max(el.values(), key=abs):+.2f}); of the orientation worst case: "
        f"{max(eo, key=lambda k: abs(eo[k]))} ({max(eo.values(), key=abs):+.2f}).",
        [rel],
        a=f"{b['a']:.2f}",
        d=f"{b['d']:g}",
        L=f"{b['L']:g}",
        r=f"{b['r']:g}",
    )
    F.convention_curves(paths, f, panels, "dimension / prototype's", "The paper's results against the dimensions")
    ctx.results["dimensions"] = {
        "elasticity_worst_position_Q2": el,
        "elasticity_worst_orientation_Q2": eo,
        "nu_dl_O_closed_form": float(np.sqrt(3) / b["d"]),
    }


def _coefficients(ctx, sec, R):
    """Statement 12's table (every quantity: max over C_u, where, at Q2) and the maps of the two largest excesses."""
    m = ctx.m
    lab = list(R["labels"])
    sec.p(
        "The paper treats Q2 as the most sensitive configuration. Per coefficient of C, per column norm and per "
        f"axis of the worst case, the maximum over C_u against its value at Q2 ({R['method']}). Verdict: "
        "[statement 12](#statement-12)."
    )
    sec.math(
        r"\max_{p \in C_u} |C_{mk}(p)|\quad \mathrm{against}\quad |C_{mk}(Q_2)|,\qquad C = -\mathbf{A}^{-1}\mathbf{B}"
    )
    rows, cols = [], {c: [] for c in ("quantity", "kind", "max", "x", "y", "z", "at_Q2", "at_Q1", "peaks_at_Q2")}
    for i in range(len(lab)):
        p = R["argmax"][i]
        vals = (lab[i], R["kinds"][i], R["max"][i], *p, R["at_Q2"][i], R["at_Q1"][i], R["peaks_at_Q2"][i])
        for c, v in zip(cols, vals):
            cols[c].append(v)
        if not R["peaks_at_Q2"][i] or R["kinds"][i] != "cross-leg coefficient":
            rows.append(
                [
                    lab[i],
                    R["kinds"][i],
                    f"{R['max'][i]:.4f}",
                    checks.fmt_pose(p),
                    f"{R['at_Q2'][i]:.4f}",
                    "yes" if R["peaks_at_Q2"][i] else "no",
                ]
            )
    rel = ctx.out.csv(
        "tableB5_coefficient_maxima",
        cols,
        "Maximum over C_u (sampled search) of each linkage coefficient |dp_m/dq_k|, column norm |dp/dq_k| and "
        f"per-axis worst case (linkage t = 0.05 mm; raw 0.05 mm / 0.03 deg)\n{R['method']}",
    )
    zs, x, y, SP = A.slices(m, ctx.S.slice_n)
    V = A.coefficient_quantities(m, SP.reshape(-1, 3))[0].reshape(3, len(x), len(y), -1)
    ratio = R["max"] / np.maximum(R["at_Q2"], 1e-12)
    pick = [i for i in np.argsort(-ratio) if R["kinds"][i] == "cross-leg coefficient"]
    chosen = [lab.index("|dp_x/dL2|"), lab.index("|dp_x/da2|")]
    lo, hi = m.workspace
    marks = {"Q1": (0, lo[0], lo[1]), "O": (1, 0.0, 0.0), "Q2": (2, hi[0], hi[1])}
    path = ctx.figure(
        sec,
        "B5",
        n=len(x),
        ours="; ".join(
            f"{lab[i]}: {R['max'][i]:.3f} at {checks.fmt_pose(R['argmax'][i])}, {R['at_Q2'][i]:.3f} at Q2"
            for i in chosen
        )
        + f". The largest excess over Q2 of any cross-leg coefficient: {lab[pick[0]]} ({ratio[pick[0]]:.2f} x).",
        data=[rel],
    )
    F.heatmaps(
        path,
        x,
        y,
        [[V[iz, :, :, i] for iz in range(3)] for i in chosen],
        [lab[i] + " (mm/mm)" for i in chosen],
        [f"z = {z:.2f} mm" for z in zs],
        "Cross-leg coefficients of C over C_u",
        marks=marks,
        extra_marks=[
            [(int(np.argmin(np.abs(zs - R["argmax"][i][2]))), R["argmax"][i][0], R["argmax"][i][1])] for i in chosen
        ],
    )
    sec.add(
        Table(
            ["quantity", "kind", "max over C_u (sampled)", "at (mm)", "at Q2", "peaks at Q2"],
            rows,
            caption=f"Maxima over C_u ({R['method']}); cross-leg coefficients that peak at Q2 are in the CSV only",
            number="B5",
            data=[rel],
        )
    )


def _figures(ctx, sec_lin, sec_cube, LM, LS, CM, closest_label):
    lo, hi = ctx.m.workspace
    zs = LM["z"]
    col_titles = [f"z = {z:.2f} mm" for z in zs]
    marks = {"Q1": (0, lo[0], lo[1]), "O": (1, 0.0, 0.0), "Q2": (2, hi[0], hi[1])}
    n = len(LM["x"])
    X, Y = np.meshgrid(LM["x"], LM["y"], indexing="ij")
    cols = {"x_mm": [], "y_mm": [], "z_mm": []}
    keys = ("rel_rms_position", "rel_rms_orientation", "rel_q99_position", "rel_q99_orientation")
    for k in keys:
        cols[k] = []
    for iz, z in enumerate(zs):
        cols["x_mm"] += list(X.ravel())
        cols["y_mm"] += list(Y.ravel())
        cols["z_mm"] += [z] * X.size
        for k in keys:
            cols[k] += list(LM[k][iz].ravel())
    rel = ctx.out.csv(
        "figB1_linearisation_map",
        cols,
        f"Linearisation error over C_u: exact against linear model, same {LM['samples']} raw "
        "draws per pose (tolerances 0.05 mm / 0.03 deg, normal, sigma = t/3)\n"
        "rel_rms = RMS|exact - linear| / RMS|linear| (per-sample pose error vectors); rel_q99 = "
        "q99(exact)/q99(linear) - 1 of the error norms",
    )
    mx = {
        k: (float(np.max(np.abs(LM[k]))), LM["poses"].reshape(-1, 3)[int(np.argmax(np.abs(LM[k]).ravel()))])
        for k in keys
    }
    path = ctx.figure(
        sec_lin,
        "B1",
        n=n,
        samples=LM["samples"],
        ours=f"Largest relative RMS difference over the slices (sampled): position {mx['rel_rms_position'][0]:.2e} at "
        f"{checks.fmt_pose(mx['rel_rms_position'][1])}, orientation {mx['rel_rms_orientation'][0]:.2e} at "
        f"{checks.fmt_pose(mx['rel_rms_orientation'][1])}; largest change of the 0.99 quantile: position "
        f"{mx['rel_q99_position'][0]:.2e}, orientation {mx['rel_q99_orientation'][0]:.2e}. Failed Newton "
        f"solves: {LM['n_failed']}.",
        data=[rel],
    )
    F.heatmaps(
        path,
        LM["x"],
        LM["y"],
        [list(LM["rel_rms_position"]), list(LM["rel_rms_orientation"])],
        ["position: RMS|dp_exact − dp_lin| / RMS|dp_lin|", "orientation: RMS|θ_exact − θ_lin| / RMS|θ_lin|"],
        col_titles,
        "Linearisation error of the pose error (exact vs linear model, same draws)",
        log="auto",
        marks=marks,
    )
    ctx.results["linearisation_map_max"] = {k: {"value": v[0], "pose": v[1]} for k, v in mx.items()}
    # scaling
    cols = {"scale": LS["scales"]}
    curves = []
    for i, k in enumerate(A.POSES):
        for key, ls in (("rel_rms_position", "-"), ("rel_rms_orientation", "--")):
            cols[f"{key}_{k}"] = LS[k][key]
            curves.append(
                (
                    f"{'position' if 'position' in key else 'orientation'} at {k}",
                    LS[k][key],
                    dict(color=f"C{i}", ls=ls, marker="o"),
                )
            )
    rel = ctx.out.csv(
        "figB2_linearisation_scaling",
        cols,
        "Relative RMS linearisation error at Q1, O, Q2 when every tolerance is multiplied by scale",
    )
    q2 = LS["Q2"]
    path = ctx.figure(
        sec_lin,
        "B2",
        "At Q2: "
        + ", ".join(
            f"x{f:g}: {p:.1e} / {o:.1e}"
            for f, p, o in zip(LS["scales"], q2["rel_rms_position"], q2["rel_rms_orientation"])
        )
        + " (position / orientation): the error grows in proportion to the tolerances, as a first-order model "
        "predicts.",
        [rel],
    )
    F.loglog_lines(
        path,
        LS["scales"],
        curves,
        "tolerance scale factor (1 = 0.05 mm, 0.03 deg)",
        "relative RMS linearisation error",
        "Linearisation error against tolerance size",
    )
    # worst case and closed form over the cube
    zc = CM["z"]
    col_titles = [f"z = {z:.2f} mm" for z in zc]
    xs, ys = CM["x"], CM["y"]
    Xc, Yc = np.meshgrid(xs, ys, indexing="ij")
    cols = {"x_mm": [], "y_mm": [], "z_mm": []}
    for k in CM["maps"]:
        cols[k] = []
    for iz, z in enumerate(zc):
        cols["x_mm"] += list(Xc.ravel())
        cols["y_mm"] += list(Yc.ravel())
        cols["z_mm"] += [z] * Xc.size
        for k, v in CM["maps"].items():
            cols[k] += list(v[iz].ravel())
    rel = ctx.out.csv(
        "figB3-B5_cube_slices",
        cols,
        "Worst case (raw parameters, mm and deg) and closed-form probabilities on slices of C_u\n"
        f"stated: raw, sigma = t/3; fit (exploration only): {closest_label}",
    )
    ext_rows = []
    for k, (vmin, pmin, vmax, pmax) in CM["extremes"].items():
        ext_rows.append(
            [
                CUBE_LABELS.get(k, k),
                _fmt_value(k, vmin),
                _fmt_at(k, vmin, pmin),
                _fmt_value(k, vmax),
                _fmt_at(k, vmax, pmax),
            ]
        )
    ecols = {
        "quantity": list(CM["extremes"]),
        "min": [v[0] for v in CM["extremes"].values()],
        "min_x": [v[1][0] for v in CM["extremes"].values()],
        "min_y": [v[1][1] for v in CM["extremes"].values()],
        "min_z": [v[1][2] for v in CM["extremes"].values()],
        "max": [v[2] for v in CM["extremes"].values()],
        "max_x": [v[3][0] for v in CM["extremes"].values()],
        "max_y": [v[3][1] for v in CM["extremes"].values()],
        "max_z": [v[3][2] for v in CM["extremes"].values()],
    }
    rel_e = ctx.out.csv(
        "cube_extremes",
        ecols,
        f"Minimum and maximum over C_u (sampled: {CM['cube_n']}^3 grid and the three slices) with locations (mm)",
    )
    e = CM["extremes"]
    path = ctx.figure(
        sec_cube,
        "B3",
        n=len(xs),
        ours=f"Over C_u (sampled: {CM['cube_n']}^3 grid and the slices): position from "
        f" {e['wc_position'][0]:.3f} mm at {checks.fmt_pose(e['wc_position'][1])} to "
        f"{e['wc_position'][2]:.3f} mm at {checks.fmt_pose(e['wc_position'][3])}; orientation from "
        f"{e['wc_orientation_deg'][0]:.3f} deg at {checks.fmt_pose(e['wc_orientation_deg'][1])} to "
        f"{e['wc_orientation_deg'][2]:.3f} deg at {checks.fmt_pose(e['wc_orientation_deg'][3])}.",
        data=[rel, rel_e],
    )
    F.heatmaps(
        path,
        xs,
        ys,
        [list(CM["maps"]["wc_position"]), list(CM["maps"]["wc_orientation_deg"])],
        ["worst-case position error (mm)", "worst-case orientation error (deg)"],
        col_titles,
        "Exact worst case over C_u (tolerances 0.05 mm, 0.03 deg, raw parameters)",
        marks=marks,
    )
    for num, tag, label in (
        ("B4", "default", "raw parameters, sigma = t/3"),
        ("E5", "closest", f"fit: {closest_label}"),
    ):
        pp, po = CM["maps"][f"p_position_{tag}"], CM["maps"][f"p_orientation_{tag}"]
        ep, eo = e[f"p_position_{tag}"], e[f"p_orientation_{tag}"]
        path = ctx.figure(
            sec_cube if num == "B4" else ctx.sec("explore"),
            num,
            label=label,
            ours=f"Over C_u (sampled: {CM['cube_n']}^3 grid and the slices): "
            f"P(|dp| <= 0.3 mm) from {_fmt_value('p', ep[0])} at {_fmt_at('p', ep[0], ep[1])} to "
            f"{_fmt_value('p', ep[2])} at {_fmt_at('p', ep[2], ep[3])}; P(dθ <= 0.25 deg) from "
            f"{_fmt_value('p', eo[0])} at {_fmt_at('p', eo[0], eo[1])} to {_fmt_value('p', eo[2])} at "
            f"{_fmt_at('p', eo[2], eo[3])}.",
            data=[rel, rel_e],
        )
        F.heatmaps(
            path,
            xs,
            ys,
            [list(1 - pp), list(1 - po)],
            ["1 − P(|dp| ≤ 0.3 mm)", "1 − P(dθ ≤ 0.25°)"],
            col_titles,
            f"Closed-form probabilities over C_u: {label}",
            log=True,
            marks=marks,
            vmin=1e-6,
        )
    sec_cube.add(
        Table(
            ["quantity", "minimum", "at (mm)", "maximum", "at (mm)"],
            ext_rows,
            caption=f"Extremes over C_u (sampled: {CM['cube_n']}^3 grid plus the three slices)",
            number="B",
            data=[rel_e],
        )
    )
    ctx.results["cube_extremes"] = {
        k: {"min": v[0], "min_at": v[1], "max": v[2], "max_at": v[3]} for k, v in CM["extremes"].items()
    }
