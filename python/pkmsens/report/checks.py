"""The paper's statements 1-9 (docs/math.md#paper-reproduction): each statement of the paper
checked by computation, with its evidence and a
verdict ("holds", "partly holds", "differs"). The paper's own values come from paper.py and are
only quoted; every number on the "ours" side is computed from the analysis results."""

from __future__ import annotations

import re

import numpy as np

import pkmsens

from . import analysis as A
from . import paper
from .page import Verdict

TOL = 1e-9
DEG_ = np.pi / 180.0
LK = pkmsens.LINKAGE_PARAMETERS


def _rel(ours, theirs):
    return (ours - theirs) / theirs


def _pct(x):
    return f"{100 * x:+.1f} %"


def fmt_pose(p):
    return "(" + ", ".join(f"{v:.2f}" for v in p) + ")"


def _head(v, text):
    v.headline = text
    return v


def item1(L):
    C = L["at"]["O"]
    own = np.zeros((3, 18))
    for i in range(3):
        own[i, 6 * i : 6 * i + 6] = (-1, 0, 0, 1, 1, 1)
    dev_own = float(np.max(np.abs(C - own)))
    other = max(float(np.max(np.abs(C[i, [j for j in range(18) if j // 6 != i]]))) for i in range(3))
    hk = [LK.index(f"{n}{i}") for n in "hk" for i in (1, 2, 3)]
    hk_max = float(np.max(np.abs(C[:, hk])))
    ok = dev_own < 1e-6 and other < 1e-6 and hk_max < 1e-6
    return _head(
        Verdict(
            "1",
            "at O the coefficients are 1, the legs decoupled, h and k without effect",
            "At the isotropic configuration the coefficients equal 1 (variations neither amplified nor "
            "compensated), p_x depends only on leg 1 (p_y on leg 2, p_z on leg 3), and h_i, k_i have no effect "
            "(Figs. 12-13).",
            "holds" if ok else "differs",
            [
                "Row i of C at O is (a, h, k, rho, L, r) = "
                f"({', '.join(f'{v + 0.0:g}' for v in np.round(C[0, :6], 12))}) on leg i: "
                f"max deviation from (-1, 0, 0, 1, 1, 1) = {dev_own:.1e}. |C_mk| = 1 for a, rho, L, r; the a "
                "coefficient is -1 (moving A_i back moves P back).",
                f"Largest coefficient of p_m to the parameters of the other legs: {other:.1e} (decoupled).",
                f"Largest |coefficient| of h_i, k_i: {hk_max:.1e}.",
            ],
            "At O every bar is along its guide (w_i = u_i), so A and B are diagonal and C = -A^-1 B has the "
            "unit, sign-exact entries above.",
        ),
        f"C at O: row i = (-1, 0, 0, 1, 1, 1) on leg i, 0 elsewhere (max deviation {max(dev_own, other, hk_max):.0e}); "
        "paper: 1, decoupled, no h/k effect",
    )


def item2(L, grid_max, wu_q2, vtf_q2):
    C = L["at"]["Q2"]
    cx = float(C[0, LK.index("L1")])
    cn = float(np.linalg.norm(C[:, LK.index("L1")]))
    norms = np.linalg.norm(C, axis=0)[:6]
    coupling = float(np.max(np.abs(C[0, 6:])))
    gmax, gpose = grid_max
    names = ", ".join(f"{n} {v:.3f}" for n, v in zip(A.LEG1, norms))
    closest = min(abs(cx - paper.L1_COEFFICIENT_Q2), abs(cn - paper.L1_COEFFICIENT_Q2))
    near2 = [n for n, v in zip(A.LEG1, norms) if abs(v / paper.COEFFICIENTS_Q2_CLOSE_TO - 1) <= 0.1]
    if closest < 0.2 and coupling > 0.1:
        verdict2 = "holds" if len(near2) == len(A.LEG1) else "partly holds"
    else:
        verdict2 = "differs"
    by_value = {}
    for n, v in zip(A.LEG1, norms):
        by_value.setdefault(round(float(v), 2), []).append(n)
    groups = "; ".join(f"{', '.join(ns)}: {v:.2f}" for v, ns in sorted(by_value.items(), reverse=True))
    return _head(
        Verdict(
            "2",
            "at Q2 the coefficients are coupled and close to 2 (L_1: 1.9)",
            f"At Q2, p_x, p_y, p_z are coupled; the coefficients of p are close to "
            f"{paper.COEFFICIENTS_Q2_CLOSE_TO:g}; the coefficient of L_1 is {paper.L1_COEFFICIENT_Q2:g}, so "
            f"dL_1 = 10 um gives {paper.DL1_10UM_ERROR_UM:g} um; Q2 is numerically the most sensitive "
            "configuration (Figs. 14-15).",
            verdict2,
            [
                f"dp_x/dL_1 = {cx:.4f} ({_pct(_rel(cx, paper.L1_COEFFICIENT_Q2))} from 1.9) and |dp/dL_1| = "
                f"{cn:.4f} ({_pct(_rel(cn, paper.L1_COEFFICIENT_Q2))}): the paper's 1.9 lies between the two "
                "(read off a bar chart, it can be either).",
                f"dL_1 = 10 um gives |dp_x| = {10 * cx:.1f} um and |dp| = {10 * cn:.1f} um (paper: 19 um).",
                f"|C_:k| at Q2 for leg 1: {names}. 'Close to 2' (within 10 %) holds for "
                f"{', '.join(near2) or 'none'} only ({groups}): the statement partly holds.",
                f"Coupling: p_x moves with leg-2/3 parameters by up to {coupling:.3f} mm/mm "
                f"(e.g. dp_x/dL_2 = {C[0, LK.index('L2')]:.4f}).",
                f"Over the {L['grid_n']}^3 grid of C_u (sampled) the largest |C|_F is {gmax:.3f} at "
                f"{fmt_pose(gpose)}: Q2 is the most sensitive point of the grid; per coefficient it is not "
                "([statement 12](#statement-12)).",
            ],
            f"At Q2 the bars are inclined to their guides (w_i . u_i = {', '.join(f'{v:.3f}' for v in wu_q2)}; 1 "
            "at O), "
            f"so A^-1 amplifies and mixes the legs: the velocity transmission factors there are "
            f"{', '.join(f'{v:.3f}' for v in vtf_q2)}.",
        ),
        f"dp_x/dL_1 = {cx:.3f}, |dp/dL_1| = {cn:.3f} (paper 1.9); 'close to 2' for {', '.join(near2) or 'none'} "
        f"only ({groups}); cross-leg coefficients up to {coupling:.3f}; "
        f"largest |C|_F over C_u at {fmt_pose(gpose)} (sampled)",
    )


def _extrema_check(s, curves, s_points, rel=1e-9):
    """For each (label, y) along the diagonal: is the min at O and the max at Q2 (ties accepted)?"""
    bad, n = [], 0
    i_o = int(np.argmin(np.abs(s - s_points["O"])))
    i_q2 = int(np.argmin(np.abs(s - s_points["Q2"])))
    for label, y in curves:
        y = np.asarray(y, float)
        if np.ptp(y) <= rel * max(1.0, np.max(np.abs(y))):
            continue
        n += 1
        scale = max(np.max(np.abs(y)), 1e-300)
        min_ok = y[i_o] <= y.min() + rel * scale
        max_ok = y[i_q2] >= y.max() - rel * scale
        if not (min_ok and max_ok):
            bad.append(
                f"{label}: min at s = {s[np.argmin(y)]:.2f} mm ({y.min():.4g}; at O {y[i_o]:.4g}), "
                f"max at s = {s[np.argmax(y)]:.2f} mm ({y.max():.4g}; at Q2 {y[i_q2]:.4g})"
            )
    return n, bad


def item3(L, D, W, s_points, vtf):
    s = L["s"]
    Cd = L["C_diag"]
    curves = []
    for k, name in enumerate(A.LEG1):
        curves.append((f"|dp_x/d{name}|", np.abs(Cd[:, 0, k])))
        curves.append((f"|dp_y/d{name}|", np.abs(Cd[:, 1, k])))
        curves.append((f"|dp/d{name}|", np.linalg.norm(Cd[:, :, k], axis=1)))
    curves += [(f"global {k}", v) for k, v in L["global_diag"].items()]
    n_link, bad_link = _extrema_check(s, curves, s_points)
    dcurves = [(f"mu_{n}", D["mu"][:, k]) for k, n in enumerate(A.MU_NAMES)]
    dcurves += [(f"nu_{n}", D["nu"][:, k]) for k, n in enumerate(A.NU_NAMES)]
    n_dvm, bad_dvm = _extrema_check(D["s"], dcurves, s_points)
    ev = [
        f"Linkage method (Figs. 8-11): {n_link - len(bad_link)} of {n_link} curves along Q1Q2 have their "
        f"minimum at O and their maximum at Q2.",
        f"Differential vector method (Figs. 21-22): {n_dvm - len(bad_dvm)} of {n_dvm} indices (mu_k, nu_r) "
        "have their minimum at O and their maximum at Q2.",
    ]
    nw, bad_w = 0, []
    if W is not None:
        wc = [
            (f"worst-case {q} ({ps} parameters)", W[ps][q])
            for ps in ("raw", "paper")
            for q in ("position", "orientation")
        ]
        nw, bad_w = _extrema_check(W["s"], wc, s_points)
        ev.append(f"Worst case (Fig. 23): {nw - len(bad_w)} of {nw} curves have their minimum at O and maximum at Q2.")
    bad = bad_link + bad_dvm + bad_w
    ev += [f"Exception: {b}" for b in bad]
    nu = D["nu"][:, A.NU_NAMES.index("dl")]
    i_o = int(np.argmin(np.abs(D["s"])))
    ev.append(
        f"The paper excepts dl from 'minimum at O'. Ours: nu_dl = {nu[0]:.5f} rad/mm at Q1, "
        f"{nu[i_o]:.5f} at O, {nu[-1]:.5f} at Q2: dl too is smallest at O, but it is the one index "
        f"that stays large there ({100 * nu[i_o] / nu[-1]:.0f} % of its Q2 value)."
    )
    ev.append("Zero-valued curves at O count as minima there (h, k and the angular mu vanish at O).")
    verdict = "holds" if not bad else ("partly holds" if len(bad) <= 3 else "differs")
    return _head(
        Verdict(
            "3",
            "all sensitivities are smallest at O and largest at Q2 along Q1Q2",
            "All sensitivity coefficients are a minimum when P = O and a maximum when P = Q2 (Figs. 8-11, 21-23); "
            "'except for dl' (differential vector method).",
            verdict,
            ev,
            f"O is the isotropic point (velocity transmission factors {', '.join(f'{v:.3f}' for v in vtf['O'])}); "
            "Q2 is "
            "the point of the diagonal closest to the singularities (factors "
            f"{', '.join(f'{v:.3f}' for v in vtf['Q2'])}; "
            f"Q1: {', '.join(f'{v:.3f}' for v in vtf['Q1'])}).",
        ),
        f"minimum at O and maximum at Q2 for {n_link - len(bad_link)}/{n_link} linkage curves, "
        f"{n_dvm - len(bad_dvm)}/{n_dvm} indices mu, nu" + (f", {nw - len(bad_w)}/{nw} worst cases" if nw else ""),
    )


def item4(L, G_J, G_Jt):
    ma = L["mean_abs"]
    own = np.array([ma[i, 6 * i : 6 * i + 6] for i in range(3)])  # p_i to leg i
    mn = L["mean_norm"].reshape(3, 6)
    spread_own = float(np.max(np.ptp(own, axis=0) / np.max(own, axis=0)))
    spread_norm = float(np.max(np.ptp(mn, axis=0) / np.max(mn, axis=0)))
    cross = ma[0, 6:12]
    cross2 = ma[1, 12:18]
    jn = G_J.reshape(3, 11)
    jt = G_Jt.reshape(3, 6)
    spread_j = float(np.max(np.ptp(jn, axis=0) / np.maximum(np.max(jn, axis=0), 1e-300)))
    spread_jt = float(np.max(np.ptp(jt, axis=0) / np.maximum(np.max(jt, axis=0), 1e-300)))
    ok = max(spread_own, spread_norm, spread_j, spread_jt) < 1e-6
    return _head(
        Verdict(
            "4",
            "same-type parameters of different legs have the same effect (symmetry)",
            "Variations in design parameters of the same type from one leg to another have the same influence "
            "on the location of the end-effector (Figs. 4-7, 12-15); p_x (p_y, p_z) is very sensitive to leg 1 "
            "(2, 3), contrary to the others.",
            "holds" if ok else "differs",
            [
                f"Mean over C_u of |dp_i/dq_k| on its own leg i (Figs. 4-6): largest relative spread between legs "
                f"{spread_own:.1e} (leg-1 values {', '.join(f'{v:.4f}' for v in own[0])}).",
                f"Mean over C_u of |dp/dq_k| (Fig. 7): spread between legs {spread_norm:.1e}.",
                f"Cross-leg components are small and equal up to an exchange of h and k: mean |dp_x/d(leg 2)| = "
                f"({', '.join(f'{v:.4f}' for v in cross)}), mean |dp_y/d(leg 3)| = "
                f"({', '.join(f'{v:.4f}' for v in cross2)}) for (a, h, k, rho, L, r).",
                f"Differential vector method, mean over C_u of |J_:k| per leg (33 columns): spread {spread_j:.1e}; "
                f"of |J_theta_:k| (18 columns): spread {spread_jt:.1e}.",
                "Pointwise the legs differ (except on the diagonal); the equality holds for the cube means because C_u "
                "is invariant under the coordinate permutation that maps leg 1 to legs 2 and 3.",
            ],
            "The three legs are the same leg turned by the permutation x -> y -> z, and so is the cube.",
        ),
        f"means over C_u equal from leg to leg to {max(spread_own, spread_norm, spread_j, spread_jt):.0e} "
        "(linkage and differential vector method)",
    )


def item5(D):
    mu, nu = D["at"]["O"]["mu"], D["at"]["O"]["nu"]
    mu_nz = [f"{n} = {v:.4f}" for n, v in zip(A.MU_NAMES, mu) if abs(v) > 1e-9]
    nu_nz = [f"{n} = {v:.4f}" for n, v in zip(A.NU_NAMES, nu) if abs(v) > 1e-9]
    mu_zero = max(abs(v) for n, v in zip(A.MU_NAMES, mu) if n not in ("dL", "dex"))
    nu_zero = max(abs(v) for n, v in zip(A.NU_NAMES, nu) if n not in ("dl", "dthAy", "dgy"))
    ok = {s.split(" ")[0] for s in mu_nz} == {"dL", "dex"} and {s.split(" ")[0] for s in nu_nz} == {
        "dl",
        "dthAy",
        "dgy",
    }
    return _head(
        Verdict(
            "5",
            "at O, position depends only on dL, dex; orientation only on dl, dthAy, dgy",
            "In the isotropic configuration only dL_i and de_ix move the end-effector; only dl_i, dthAiy and "
            "dgamma_iy turn it (the paper says 'two kinds' and lists three).",
            "holds" if ok else "differs",
            [
                f"Non-zero mu_k at O: {', '.join(mu_nz)} (sqrt 3 = {np.sqrt(3):.4f}: one unit per leg, three legs); "
                f"largest of the other nine: {mu_zero:.1e}.",
                f"Non-zero nu_r at O: {', '.join(nu_nz)}; largest of the other three: {nu_zero:.1e}.",
                f"nu_dthAy = {nu[A.NU_NAMES.index('dthAy')]:.4f} is the paper's index arccos((tr Q_r - 1)/2) of "
                "the rotation "
                "composed of the three components nu_x, nu_y, nu_z; the small-angle form sqrt(nu_x^2 + nu_y^2 + "
                "nu_z^2) is "
                f"{D['nu_small'][int(np.argmin(np.abs(D['s']))), A.NU_NAMES.index('dthAy')]:.4f} (Fig. 22b, dotted).",
            ],
            "At O, w_i = u_i: the lever arms rho_i (u_i x w_i) and r (c0 x w_i) vanish, so angles do not move "
            "P, and only rotations about the normal of each parallelogram plane turn the platform.",
        ),
        f"non-zero at O: mu of {', '.join(x.split(' ')[0] for x in mu_nz)}; nu of "
        f"{', '.join(x.split(' ')[0] for x in nu_nz)}",
    )


def item6(D, I7=None, a_default=None):
    s, mu, nu = D["s"], D["mu"], D["nu"]
    ndl, ndm = nu[:, A.NU_NAMES.index("dl")], nu[:, A.NU_NAMES.index("dm")]
    ratio = ndl / np.where(ndm > 0, ndm, np.nan)
    ang = [A.MU_NAMES.index(n) for n in A.MU_ANGULAR]
    nz = np.abs(s) > 1e-9
    top2 = np.array(
        [set(np.array(A.MU_ANGULAR)[np.argsort(-mu[i, ang])[:2]]) == {"dthAy", "dthAz"} for i in range(len(s))]
    )
    frac = float(np.mean(top2[nz]))
    fail_s = s[nz & ~top2]
    i1 = 0
    q1 = {n: mu[i1, A.MU_NAMES.index(n)] for n in A.MU_ANGULAR}
    q1_rank = sorted(q1, key=lambda n: -q1[n])
    mdl, mdm, mdL = (mu[:, A.MU_NAMES.index(n)] for n in ("dl", "dm", "dL"))
    i_o = int(np.argmin(np.abs(s)))
    mu_dl_q1 = float(mdl[0])
    nu_dl_q1 = float(ndl[0])
    ev = [
        f"nu_dl > nu_dm everywhere on Q1Q2 (away from O, where nu_dm = 0): nu_dl/nu_dm from "
        f"{np.nanmin(ratio):.2f} to {np.nanmax(ratio[np.isfinite(ratio)]):.2f}; nu_dl = {ndl[-1]:.4f} vs "
        f"nu_dm = {ndm[-1]:.4f} rad/mm at Q2.",
        f"dthAy and dthAz are the two largest angular mu_k on {100 * frac:.0f} % of the diagonal (O excluded)"
        + (
            f"; not on s in [{fail_s.min():.1f}, {fail_s.max():.1f}] mm, near Q1, where the ranking is "
            f"{' > '.join(f'{n} ({q1[n]:.1f})' for n in q1_rank[:3])} mm/rad at Q1"
            if fail_s.size
            else ""
        )
        + f". At Q2: dthAy {mu[-1, A.MU_NAMES.index('dthAy')]:.1f}, dthAz {mu[-1, A.MU_NAMES.index('dthAz')]:.1f}, "
        f"dgy {mu[-1, A.MU_NAMES.index('dgy')]:.1f}, dthAx = dgx {mu[-1, A.MU_NAMES.index('dthAx')]:.1f} mm/rad.",
        f"Influence of dl, dm on the position is low (Fig. 21a): mu_dl/mu_dL = {mdl[-1] / mdL[-1]:.2f}, "
        f"mu_dm/mu_dL = {mdm[-1] / mdL[-1]:.2f} at Q2; both are {mdl[i_o]:.1e} at O (negligible).",
        f"Paper: dl = 10 um gives about {paper.DL_10UM_Q1_UM:g} um at Q1, read off Fig. 22a. Ours: "
        f"mu_dl(Q1) x 10 um = {10 * mu_dl_q1:.2f} um of position error (Fig. 21a, a position figure: "
        f"{_pct(_rel(10 * mu_dl_q1, paper.DL_10UM_Q1_UM))}); nu_dl(Q1) x 10 um = {1e-2 * nu_dl_q1 * 1e6:.0f} urad "
        f"= {np.degrees(1e-2 * nu_dl_q1):.4f} deg of orientation error (Fig. 22a). The stated 3 um matches "
        "neither well; the position reading (2.2 um) is the nearer.",
    ]
    why_a = ""
    if I7 is not None:
        a = I7["a"]
        full = a[I7["frac_top2"] > 0.999]
        cr = A.crossing(a, I7["mu_dthAz_q1"] - I7["mu_dgy_q1"], 0.0)
        off = float(np.mean(I7["a"] - I7["rho_q1"]))
        ev.append(
            "Against a (the paper gives none): dthAy, dthAz are the top two on the whole diagonal "
            + (f"for a >= {full.min():.0f} mm" if full.size else "for no explored a")
            + f" (explored {a.min():.0f}-{a.max():.0f} mm); at our a = {a_default:.2f} mm on {100 * frac:.0f} % of it."
            + (f" At Q1, mu_dthAz = mu_dgy at a = {', '.join(f'{c:.0f}' for c in cr)} mm." if cr else "")
        )
        why_a = (
            f" The lever arm at Q1 is rho_1(Q1) = a - {off:.1f} mm: it vanishes near our default a, so a guide "
            "pivot further back (larger a) makes dthAz the second angular error everywhere."
        )
    nus, nul = D["nu_small"], nu
    j = A.NU_NAMES.index("dthAy")
    lam = paper.TOL_ANGLE_DEG * DEG_
    ev.append(
        "The paper's nu for an angular parameter is the angle of the rotation R_z(nu_z) R_y(nu_y) R_x(nu_x) built "
        "from rad/rad gains, not a gain itself: nu(lambda J) != lambda nu(J). For dthAy at Q2 nu = "
        f"{nul[-1, j]:.4f} while the small-angle form sqrt(nu_x^2 + nu_y^2 + nu_z^2) = {nus[-1, j]:.4f} is the gain "
        f"a small error sees (a {paper.TOL_ANGLE_DEG:g} deg error turns the platform by "
        f"{nus[-1, j] * paper.TOL_ANGLE_DEG:.4f} deg, not {nul[-1, j] * paper.TOL_ANGLE_DEG:.4f}; "
        f"lambda = {lam:.2e} rad)."
    )
    verdict = "holds" if frac > 0.999 else "partly holds"
    a_full = None
    if I7 is not None:
        full_ = I7["a"][I7["frac_top2"] > 0.999]
        a_full = float(full_.min()) if full_.size else None
    return _head(
        Verdict(
            "6",
            "dl matters more than dm for orientation; dthAy, dthAz are the most influential angular errors on position",
            "dl_i influences the orientation more than dm_i (Fig. 22a); dthAiy and dthAiz are the most influential "
            "angular errors on the position (Fig. 21b); dl_i, dm_i have a low influence on the position.",
            verdict,
            ev,
            "The guide angles dthAy, dthAz act through the lever arm rho_i (the slider's distance from A_i), which is "
            f"short near Q1 ({I7['rho_q1'][int(np.argmin(np.abs(I7['a'] - a_default)))]:.0f} mm at our a) and long "
            "near Q2; "
            "dgy does not depend on rho_i. So near Q1 the ranking depends on a." + why_a
            if I7 is not None
            else "The guide angles act through the lever arm rho_i, which depends on a (not given by the paper).",
        ),
        (
            f"holds for a >= {a_full:.0f} mm; near Q1 it depends on a"
            if a_full is not None
            else "near Q1 it depends on a"
        )
        + f" (nu_dl/nu_dm >= {np.nanmin(ratio):.2f} on Q1Q2; at our a dthAy, dthAz are the top two angular mu on "
        f"{100 * frac:.0f} % of Q1Q2, near Q1 dgy is second)",
    )


def item7(I7, a_default, named):
    a = I7["a"]
    i = int(np.argmin(np.abs(a - a_default)))
    target = paper.DTHAY_1DEG_Q2_MM
    rows = {
        "mu_dthAy x 1 deg (index of Fig. 21b, three legs)": I7["mu_1deg"],
        "one leg, linear": I7["one_leg_linear"],
        "one leg, exact model": I7["one_leg_exact"],
        "three legs at once, exact model": I7["three_legs_exact"],
    }
    ev = [f"With a = {a_default:.2f} mm (start of stroke; rho_1 = {I7['rho_q2'][i]:.2f} mm at Q2):"]
    for k, v in rows.items():
        cr = A.crossing(a, v, target)
        where = (
            f"equals 4.8 mm at a = {', '.join(f'{c:.0f}' for c in cr)} mm"
            if cr
            else f"does not reach 4.8 mm for a in [{a.min():.0f}, {a.max():.0f}] mm"
        )
        ev.append(f"{k}: {v[i]:.2f} mm ({_pct(_rel(v[i], target))}); {where}.")
    for nk, a_ in named.items():
        if abs(a_ - a_default) > 1e-6:
            ev.append(
                f"At a = {a_:.2f} mm ({nk}): "
                + "; ".join(f"{k.split(' (')[0]} {float(np.interp(a_, a, v)):.2f} mm" for k, v in rows.items())
                + "."
            )
    ev.append(
        "The curves over a and where 4.8 mm falls, for the index and for one leg: [Fig. E1](#fig-e1) and "
        "[Table E1](#table-e1)."
    )
    mu_i = I7["mu_1deg"][i]
    ok = abs(_rel(mu_i, target)) < 0.1
    cr_mu = A.crossing(a, I7["mu_1deg"], target)
    cr_1 = A.crossing(a, I7["one_leg_exact"], target)
    return _head(
        Verdict(
            "7",
            "dthAy = 1 deg gives about 4.8 mm at Q2",
            "If dthAiy = 1 degree, the position error is about 4.8 mm at Q2, read off Fig. 21b.",
            "holds" if ok else "undecidable",
            ev,
            "Undecidable while a is not given: the error is mostly rho_i times the angle, so it grows linearly "
            "with a, which the paper does not give; "
            "nor does it say whether it read the index mu (three legs combined, as Fig. 21b shows) or the effect of "
            "one leg's dthAy. " + _why7(rows, i, a),
        ),
        f"{mu_i:.2f} mm (index mu, 3 legs) / {I7['one_leg_exact'][i]:.2f} mm (one leg, exact) at our a, paper 4.8 mm; "
        f"4.8 mm at a = {', '.join(f'{c:.0f}' for c in cr_mu) or '-'} / "
        f"{', '.join(f'{c:.0f}' for c in cr_1) or '-'} mm",
    )


def _why7(rows, i, a):
    lo = min(v[i] for v in rows.values())
    hi = max(v[i] for v in rows.values())
    t = paper.DTHAY_1DEG_Q2_MM
    if lo < t < hi:
        txt = f"At our a the readings span {lo:.2f}-{hi:.2f} mm, around the paper's 4.8 mm"
    else:
        txt = f"At our a every reading is {'above' if lo > t else 'below'} 4.8 mm ({lo:.2f}-{hi:.2f} mm)"
    cr = {k: A.crossing(a, v, t) for k, v in rows.items()}
    got = [f"{k.split(' (')[0]} at a = {', '.join(f'{c:.0f}' for c in c_)} mm" for k, c_ in cr.items() if c_]
    return txt + ("; 4.8 mm is met by " + "; ".join(got) + "." if got else "; none meets 4.8 mm in the explored a.")


def _where(v, arr, unit):
    lo, hi = float(np.min(arr)), float(np.max(arr))
    if lo <= v <= hi:
        return f"the range contains the paper's {v:g} {unit}"
    side = "below" if v < lo else "above"
    return f"the paper's {v:g} {unit} is {100 * abs(v / (lo if v < lo else hi) - 1):.0f} % {side} it"


def item8(W, I8, a_default, named, SV=None):
    i = int(np.argmin(np.abs(I8["a"] - a_default)))
    ev = []
    sv_text = ""
    if SV is not None:
        pd_, od_ = SV["position"], np.degrees(SV["orientation"])
        sv_text = (
            f"A sampled maximum explains them: over {SV['n']} random vertices (+-t on each of the paper's 33 "
            f"parameters) the largest error at Q2 is {pd_.min():.2f}-{pd_.max():.2f} mm and {od_.min():.2f}-"
            f"{od_.max():.2f} deg for a = {SV['a'].min():.0f}-{SV['a'].max():.0f} mm (sampled: a lower bound of "
            f"the exact worst case): {_where(paper.WORST_POSITION_Q2_MM, pd_, 'mm')}, "
            f"{_where(paper.WORST_ORIENTATION_Q2_DEG, od_, 'deg')}. "
        )
        ev.append(
            "Sampled maximum (the paper's Monte Carlo read as a worst case): " + sv_text.split(": ", 1)[1].strip()
        )
    for ps in ("raw", "paper"):
        pos = W[ps]["position"][-1]
        ori = np.degrees(W[ps]["orientation"][-1])
        pb = np.asarray(W[ps]["position_bounds"])[-1]
        ob = np.degrees(np.asarray(W[ps]["orientation_bounds"])[-1])
        n = 60 if ps == "raw" else 33
        ev.append(
            f"{ps} parameters ({n}): exact worst case at Q2 {pos:.3f} mm "
            f"({_pct(_rel(pos, paper.WORST_POSITION_Q2_MM))} from 0.7) and {ori:.3f} deg "
            f"({_pct(_rel(ori, paper.WORST_ORIENTATION_Q2_DEG))} from 0.4); cheap bounds sum t|J_k| = "
            f"{pb[0]:.3f} mm / {ob[0]:.3f} deg and |sum t|J_k|| = {pb[1]:.3f} mm / {ob[1]:.3f} deg."
        )
    best = None
    for ps in ("raw", "paper"):
        for j, lab in enumerate(("exact", "bound sum t|J_k|", "bound |sum t|J_k||")):
            y = I8[ps]["position"] if j == 0 else I8[ps]["position_bounds"][:, j - 1]
            cr = A.crossing(I8["a"], y, paper.WORST_POSITION_Q2_MM)
            if cr:
                ev.append(f"{ps}, {lab}: position reaches 0.7 mm at a = {', '.join(f'{c:.0f}' for c in cr)} mm.")
            yo = np.degrees(I8[ps]["orientation"] if j == 0 else I8[ps]["orientation_bounds"][:, j - 1])
            d = abs(yo[i] - paper.WORST_ORIENTATION_Q2_DEG)
            if best is None or d < best[0]:
                best = (d, ps, lab, yo[i])
    for ps in ("raw", "paper"):
        y = I8[ps]["position"]
        if not A.crossing(I8["a"], y, paper.WORST_POSITION_Q2_MM):
            j = int(np.argmin(y))
            ev.append(
                f"{ps}, exact: the position worst case at Q2 stays above 0.7 mm for every explored a "
                f"({I8['a'].min():.0f}-{I8['a'].max():.0f} mm); its minimum is {y[j]:.3f} mm at a = "
                f"{I8['a'][j]:.0f} mm."
            )
    for nk, a_ in named.items():
        if abs(a_ - a_default) > 1e-6:
            ev.append(
                f"At a = {a_:.2f} mm ({nk}): exact position worst case at Q2 "
                + ", ".join(
                    f"{float(np.interp(a_, I8['a'], I8[ps]['position'])):.3f} mm ({ps})" for ps in ("raw", "paper")
                )
                + "."
            )
    ev.append(
        f"Orientation does not depend on a. Closest to 0.4 deg: {best[1]} parameters, {best[2]}: {best[3]:.3f} deg."
    )
    ev.append("Minimum at O and maximum at Q2 along Q1Q2: see statement 3.")
    pos = W["raw"]["position"][-1]
    ori = np.degrees(W["raw"]["orientation"][-1])
    ok = abs(_rel(pos, 0.7)) < 0.15 and abs(_rel(ori, 0.4)) < 0.15
    po_ = np.degrees(W["paper"]["orientation"][-1])
    yp = I8["paper"]["position"]
    jmin = int(np.argmin(yp))
    a_min, p_min = float(I8["a"][jmin]), float(yp[jmin])
    rho0 = named.get("rho_i = 0 at Q2")
    where = f" (rho_i = 0 at Q2 is a = {rho0:.1f} mm)" if rho0 is not None else ""
    ori_best = best[3]
    return _head(
        Verdict(
            "8",
            "worst case along Q1Q2 with 0.05 mm / 0.03 deg: 0.7 mm and 0.4 deg at Q2",
            "With length and angular tolerances of 0.05 mm and 0.03 deg, the maximum position and orientation "
            "errors (worst case) are a minimum at O and a maximum at Q2, where they equal 0.7 mm and 0.4 deg.",
            "holds" if ok else "differs",
            ev,
            f"The paper's values are below the exact maximum for every parameter set and every a, so no bound "
            f"explains them. {sv_text}"
            f"Orientation differs: the orientation worst case does not depend on a, and the closest any parameter set "
            f"or bound comes to 0.4 deg at Q2 is {ori_best:.3f} deg; the position value is reached with the paper's "
            f"parameters near the smallest a explored, {p_min:.3f} mm at a = {a_min:.0f} mm{where}. The paper "
            "gives neither its parameter set nor how it maximised (exact vertex of the zonotope or a "
            "sum of absolute contributions), nor a; the position worst case moves with all three, the "
            "orientation worst case with the first two.",
        ),
        f"orientation differs: {ori:.3f} deg (raw) / {po_:.3f} deg (paper's 33) at Q2 for any a, paper 0.4 deg; "
        f"position {pos:.3f} mm at our a, {p_min:.3f} mm (paper's 33) at a = {a_min:.0f} mm"
        + (
            f"; a sampled maximum (3000 random vertices) gives {np.min(SV['position']):.2f}-"
            f"{np.max(SV['position']):.2f} mm and {np.degrees(np.min(SV['orientation'])):.2f}-"
            f"{np.degrees(np.max(SV['orientation'])):.2f} deg for a = {SV['a'].min():.0f}-{SV['a'].max():.0f} mm"
            if SV is not None
            else ""
        ),
    )


def item9(T_default, T_best, G, Gf, Gn, named):
    ev = []
    for T in (T_default, T_best):
        cells = []
        for k, pp, po in zip(A.POSES, paper.TABLE1_POSITION, paper.TABLE1_ORIENTATION):
            r = T["poses"][k]
            cells.append(
                f"{k}: {r['cf_p_position']:.4f} (paper {pp:.4f}) / {r['cf_p_orientation']:.4f} (paper {po:.4f})"
            )
        ev.append(f"{T['label']}: P(|dp| <= 0.3 mm) / P(dtheta <= 0.25 deg), closed form: " + "; ".join(cells) + ".")
    same = (G["best"]["set"], G["best"]["k_sigma"], G["best"]["a"]) == (
        Gf["best"]["set"],
        Gf["best"]["k_sigma"],
        Gf["best"]["a"],
    )
    for GG, what in (
        (
            G,
            f"k_sigma in {{{', '.join(f'{k:g}' for k in G['k'])}}}"
            + (" (a finer k_sigma grid, 0.8-3 in steps of 0.1, finds the same)" if same else ""),
        ),
        (
            Gf,
            f"k_sigma from {Gf['k'].min():g} to {Gf['k'].max():g} in steps of "
            f"{(Gf['k'][1] - Gf['k'][0]) if len(Gf['k']) > 1 else 0:.2g}",
        ),
    ):
        if same and GG is Gf:
            continue
        b = GG["best"]
        ev.append(
            f"Closest to the paper's six numbers for parameter set raw/paper, {what}, a from "
            f"{GG['a'].min():.0f} to {GG['a'].max():.0f} mm: {b['set']} parameters, k_sigma = {b['k_sigma']:g}, "
            f"a = {b['a']:.0f} mm{' (an end of the explored range)' if b['at_range_edge'] else ''}: RMS "
            f"difference {b['rms']:.4f}, chi^2 = {b['chi2']:.0f} for the 6 values with the binomial SE of "
            f"{paper.TABLE1_SAMPLES} samples; ({', '.join(f'{v:.4f}' for v in b['P'])})."
        )
    for ia, (nk, a_) in enumerate(named.items()):
        cand = [(Gn["rms"][js, jk, ia], js, jk) for js in range(2) for jk in range(len(Gn["k"]))]
        r_, js, jk = min(cand)
        ev.append(
            f"At a = {a_:.2f} mm ({nk}) the closest is {Gn['sets'][js]} parameters, k_sigma = {Gn['k'][jk]:g}: "
            f"RMS {r_:.4f} ({', '.join(f'{v:.4f}' for v in Gn['P'][js, jk, ia])})."
        )
    bp, bo = Gf["best_position"], Gf["best_orientation"]
    ev.append(
        f"The three position values alone are matched best by {bp['set']}, k_sigma = {bp['k_sigma']:g}, "
        f"a = {bp['a']:.0f} mm (RMS {bp['rms_position']:.4f}: {', '.join(f'{v:.4f}' for v in bp['P'][:3])}); "
        f"the three orientation values alone by {bo['set']}, k_sigma = {bo['k_sigma']:g} (RMS "
        f"{bo['rms_orientation']:.4f}: {', '.join(f'{v:.4f}' for v in bo['P'][3:])}; independent of a)."
    )
    ev.append(
        f"Conventions of the fine grid that match all six values within two standard errors of the paper's "
        f"sampling: {int(Gf['within_2se'])} of {Gf['rms'].size}."
    )
    r = T_best["poses"]
    po = [r[k]["cf_p_position"] for k in A.POSES]
    pr = [r[k]["cf_p_orientation"] for k in A.POSES]
    ev.append(
        f"Paper's reading 'P_position highest at O': ours {'yes' if po[1] > max(po[0], po[2]) else 'no'} "
        f"({', '.join(f'{v:.4f}' for v in po)}). 'P_orientation the same at Q1 and O, lower at Q2': ours "
        f"{pr[0]:.4f}, {pr[1]:.4f}, {pr[2]:.4f} (Q1 and O differ by {abs(pr[0] - pr[1]):.4f}, vs the "
        f"paper's 0.0001)."
    )
    d = T_default["poses"]
    dev = max(abs(d[k]["cf_p_position"] - pp) for k, pp in zip(A.POSES, paper.TABLE1_POSITION))
    b = Gf["best"]
    if Gf["within_2se"]:
        tail = (
            f"{int(Gf['within_2se'])} explored conventions reproduce all six values within the paper's sampling error."
        )
    else:
        po = bo["P"][3:]
        tail = (
            f"No explored convention reproduces all six values within the paper's sampling error; the closest "
            f"still misses by RMS {b['rms']:.3f}. The paper's orientation row has nearly equal values at Q1, O "
            f"and Q2 ({', '.join(f'{v:.4f}' for v in paper.TABLE1_ORIENTATION)}); ours, with sigma chosen to fit "
            f"that row, gives {', '.join(f'{v:.4f}' for v in po)}: our orientation error grows much more from "
            f"O to Q2 than the paper's, so one sigma cannot fit all three."
        )
    return _head(
        Verdict(
            "9",
            "Table 1: P(|dp| <= 0.3 mm) and P(dtheta <= 0.25 deg) at Q1, O, Q2",
            f"P(|dp| <= 0.3 mm) = {', '.join(f'{v:.4f}' for v in paper.TABLE1_POSITION)} and P(dtheta <= 0.25 deg) "
            f"= {', '.join(f'{v:.4f}' for v in paper.TABLE1_ORIENTATION)} at Q1, O, Q2, from 'more than three "
            "thousand' normally distributed sets of variations.",
            "holds" if dev < 0.02 else "differs",
            ev,
            "The paper does not state sigma, a or the sampled parameter set. With sigma = t/3 (a tolerance read as a "
            "3-sigma bound) our probabilities are "
            f"{', '.join(f'{d[k][c]:.4f}' for c in ('cf_p_position', 'cf_p_orientation') for k in A.POSES)}: "
            "the errors sit far inside the thresholds. " + tail,
        ),
        f"sigma = t/3: {', '.join(f'{d[k][c]:.4f}' for c in ('cf_p_position', 'cf_p_orientation') for k in A.POSES)}; "
        f"closest ({b['set']}, k_sigma = {b['k_sigma']:g}, a = {b['a']:.0f} mm): RMS {b['rms']:.3f} from the paper",
    )


def compensation(study=None):
    """The paper's conclusion on compensation, checked with a simulated calibration (pkmsens.calibration_study:
    a machine with errors at the paper's tolerances, position measurements at designed poses, the errors
    identified, the joint commands compensated by the calibrated inverse kinematics)."""
    title = "the errors can be compensated in position but not in orientation"
    said = (
        "The paper's conclusion: calibration and compensation in the controller can correct the position error of "
        "the end-effector, not its orientation error (a 3-DOF translational machine cannot turn its platform)."
    )
    if study is None:
        return _head(
            Verdict(
                title=title,
                item="10",
                paper=said,
                verdict="not yet checked",
                evidence=["Needs the calibration work of pkmsens, not in this version."],
            ),
            "not yet checked: waits for calibration",
        )
    rms = lambda v: float(np.sqrt(np.mean(np.asarray(v) ** 2)))  # noqa: E731
    pb, pa = rms(study["position_before"]), rms(study["position_after"])
    ob, oa = np.degrees(rms(study["orientation_before"])), np.degrees(rms(study["orientation_after"]))
    n = len(study["points"])
    pos_ok = pa < 0.2 * pb
    ori_same = abs(oa / ob - 1) < 0.2 if ob > 0 else True
    ev = [
        f"A simulated Orthoglide with errors drawn at the paper's tolerances (0.05 mm, 0.03 deg, sigma = t/3), "
        f"{len(study['design'].rho)} designed position measurements with {1000 * study['noise']:g} um noise, "
        "the 60 raw errors identified (docs/math.md#identification) and the joint commands computed by the "
        "calibrated inverse kinematics (docs/math.md#compensation).",
        f"Position error over {n} poses of C_u: RMS {pb:.4f} mm with the nominal commands, {pa:.5f} mm "
        f"compensated ({pa / pb:.1%} of it).",
        f"Orientation error: RMS {ob:.4f} deg with the nominal commands, {oa:.4f} deg compensated "
        f"({oa / ob - 1:+.1%}): the three joint commands cannot turn the platform.",
        "This is a best case, not what calibration buys a real machine: one machine drawn from the same "
        "60-parameter model that is identified, 5 um noise, nothing unmodelled; and 'orientation unchanged' follows "
        "from the kinematics by construction. Over many machines with joint play, a payload compliance and the "
        "bars' thermal expansion: [calibration Monte Carlo](#calibration-mc) (Fig. B8). The paper says "
        "'compensated' (§3.2.1).",
    ]
    verdict = "holds" if pos_ok and ori_same else "differs"
    return _head(
        Verdict(
            "10",
            title,
            said,
            verdict,
            ev,
            "The platform of a 3-DOF translational machine has three joint inputs for three position coordinates: "
            "changing them moves P but leaves the orientation error where the geometry puts it.",
        ),
        f"position RMS {pb:.3f} -> {pa:.4f} mm, orientation {ob:.3f} -> {oa:.3f} deg after calibration (one "
        "simulated machine, nothing unmodelled: a best case; with unmodelled effects: Fig. B8)",
    )


def vtf_bounds(m, vt, grid_n):
    """The velocity transmission factors over C_u against [1/2, 2]; C_u's corners are given to 0.01 mm,
    so a cube shrunk by that last digit is checked too."""
    lo, hi = paper.VTF_BOUNDS
    ok = vt["min"] >= lo - 1e-12 and vt["max"] <= hi + 1e-12
    wlo, whi = m.workspace
    axes = [np.linspace(wlo[i] + 0.01, whi[i] - 0.01, grid_n) for i in range(3)]
    G = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    v2 = m.velocity_transmission_factors(G)
    ok2 = v2.min() >= lo - 1e-12 and v2.max() <= hi + 1e-12
    ev = [
        f"Singular values of dP/drho over the {grid_n}^3 grid of C_u (sampled): {vt['min']:.5f} to {vt['max']:.5f}.",
        f"At Q1: {', '.join(f'{v:.5f}' for v in vt['at']['Q1'])}; at O: "
        f"{', '.join(f'{v:.4f}' for v in vt['at']['O'])}; at Q2: {', '.join(f'{v:.5f}' for v in vt['at']['Q2'])}.",
    ]
    if not ok:
        ev.append(
            f"On the cube shrunk by 0.01 mm on every side (the last digit of the paper's corners -73.21 and "
            f"126.79): {v2.min():.5f} to {v2.max():.5f}, {'within' if ok2 else 'still outside'} [1/2, 2]."
        )
    verdict = "holds" if ok or ok2 else "differs"
    return _head(
        Verdict(
            "11",
            "the velocity transmission factors stay between 1/2 and 2 throughout C_u",
            "The prescribed workspace C_u is chosen so that the velocity transmission factors are bounded between 1/2 "
            "and 2 (the design criterion of the Orthoglide).",
            verdict,
            ev,
            "Q1 and Q2 are the vertices of C_u on the diagonal where the bounds are reached; O is isotropic.",
        ),
        f"{vt['min']:.4f} to {vt['max']:.4f} over C_u (sampled on a {grid_n}^3 grid; paper: within [1/2, 2]"
        + ("" if ok else ", to the rounding of its corners")
        + ")",
    )


def item12(R):
    """The paper's assumption that a bound met at Q1 and Q2 holds over all of C_u, per coefficient of C
    (analysis.coefficient_maxima: a sampled search, labelled as such)."""
    kinds = np.asarray(R["kinds"])
    at = np.asarray(R["peaks_at_Q2"])
    groups = ("own-leg coefficient", "cross-leg coefficient", "column norm", "per-axis worst case")
    count = {g: (int(np.sum(at[kinds == g])), int(np.sum(kinds == g))) for g in groups}
    lab = list(R["labels"])
    ev = [
        f"Method: {R['method']}.",
        "At Q2 against the maximum over C_u (sampled search): "
        + "; ".join(f"{g}s: {c[0]} of {c[1]} peak at Q2" for g, c in count.items())
        + " (a tie with Q2 to 1e-9 counts as a peak at Q2).",
    ]
    off = [i for i in np.argsort(-(R["max"] / np.maximum(R["at_Q2"], 1e-12))) if not at[i]]
    for i in off[:6]:
        ev.append(
            f"{lab[i]}: {R['max'][i]:.3f} at {fmt_pose(R['argmax'][i])} against {R['at_Q2'][i]:.3f} at Q2 "
            f"({_pct(R['max'][i] / R['at_Q2'][i] - 1)}); {R['at_Q1'][i]:.3f} at Q1."
        )
    if len(off) > 6:
        ev.append(f"... and {len(off) - 6} more; all {len(lab)} quantities in [Table B5](#table-b5).")
    ev.append("The maps of the two largest excesses: [Fig. B5](#fig-b5).")
    own_ok = all(count[g][0] == count[g][1] for g in groups if g != "cross-leg coefficient")
    cross_ok = count["cross-leg coefficient"][0] == count["cross-leg coefficient"][1]
    verdict = "holds" if own_ok and cross_ok else ("partly holds" if own_ok else "differs")
    n_cross_off = count["cross-leg coefficient"][1] - count["cross-leg coefficient"][0]
    i0 = lab.index("|dp_x/dL2|") if "|dp_x/dL2|" in [lab[i] for i in off] else (off[0] if off else None)
    head = (
        "own-leg coefficients, column norms and per-axis worst cases peak at Q2; "
        f"{n_cross_off} of {count['cross-leg coefficient'][1]} cross-leg coefficients peak elsewhere"
        + (
            f" (e.g. {lab[i0]} {R['max'][i0]:.3f} at {fmt_pose(R['argmax'][i0])} vs {R['at_Q2'][i0]:.3f} at Q2)"
            if i0 is not None
            else ""
        )
        + " (sampled search)"
    )
    return _head(
        Verdict(
            "12",
            "a bound met at Q1 and Q2 holds over all of C_u (the paper's assumption, per coefficient)",
            "The paper analyses Q1, O and Q2 (and the diagonal Q1Q2) and treats Q2 as the most sensitive "
            "configuration, so that a tolerance meeting a requirement at Q1 and Q2 meets it over the whole "
            "prescribed workspace C_u. It checks only along the diagonal; the report's statement 2 checks |C|_F.",
            verdict,
            ev,
            "Along the diagonal every leg is inclined alike; at a corner such as (126.79, 126.79, -73.21) two legs "
            "are inclined (near their singular side) and the third is not, and a coefficient of p_x to leg 2 is "
            "largest there. The norms (over p or over the legs) and the per-axis worst cases, which sum many "
            "coefficients, still peak at Q2 (sampled search): a bound on |dp| or on one axis met at Q2 holds "
            "over C_u, a bound on one cross-leg coefficient does not.",
        ),
        head,
    )


_WHERE = re.compile(
    r"\b(over C_u|over the (whole )?cube|throughout C_u|over the slices|grid of C_u|C_u \(sampled)", re.I
)
_EXTREME = re.compile(
    r"\b(largest|smallest|maximum|minimum|max over|min over|peaks?|extremes?|from [-\d.]+ .{0,40}?to [-\d.]+)\b"
    r"|\d \.\. [-\d]|\d to \d",
    re.I,
)
_MEAN = re.compile(r"\bmeans? (over|throughout) C_u|spread between legs", re.I)
_LABEL = re.compile(r"\b(sampled|exact)\b", re.I)


def unlabelled_ranges(text: str) -> list:
    """The sentences (and table rows) of a report text that report an extreme or a range over the workspace
    C_u without saying how it was found: every such range must come from a method that cannot miss an
    interior extremum (and say "exact") or say that it is "sampled"."""
    out = []
    for line in text.splitlines():
        for sent in re.split(r"(?<=[.;])\s+(?=[A-Z(])", line) if not line.startswith("|") else [line]:
            if _WHERE.search(sent) and _EXTREME.search(sent) and not _MEAN.search(sent) and not _LABEL.search(sent):
                out.append(sent.strip())
    return out
