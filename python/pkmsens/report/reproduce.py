"""``pkmsens reproduce``: regenerate every figure and table of the paper into a report folder.

    pkmsens reproduce --out DIR [--quick] [--seed S] [--threads T] [--no-progress]

writes DIR/index.html and DIR/report.md (the same content), DIR/figures/*.png and DIR/data/*.csv
and *.json. Every result is computed here through the public pkmsens API; the paper's values
(typed in, report/paper.py) appear only beside them, in "paper" columns.
"""
from __future__ import annotations

import csv
import json
import pathlib
import platform
import sys
import time

import numpy as np

import pkmsens

from . import analysis as A
from . import figures as F
from . import paper
from . import statements as ST
from .page import Figure, Section, Table, Verdict, render_html, render_markdown

DEG = A.DEG


# ---- output folder -------------------------------------------------------------------------------
class Output:
    """The report folder: figures/, data/, and a registry of what was written."""

    def __init__(self, root):
        self.root = pathlib.Path(root)
        (self.root / "figures").mkdir(parents=True, exist_ok=True)
        (self.root / "data").mkdir(parents=True, exist_ok=True)
        self.figures: list[Figure] = []
        self.data: list[tuple[str, str]] = []

    def fig(self, name):
        rel = f"figures/{name}.png"
        return self.root / rel, rel

    def csv(self, name, columns: dict, comment: str) -> str:
        """columns: name -> 1-D array (equal lengths); comment lines start with '#'."""
        rel = f"data/{name}.csv"
        names = list(columns)
        arrs = [np.asarray(columns[k]) for k in names]
        n = len(arrs[0])
        with open(self.root / rel, "w", newline="") as f:
            for line in comment.strip().splitlines():
                f.write(f"# {line}\n")
            w = csv.writer(f, lineterminator="\n")
            w.writerow(names)
            for i in range(n):
                w.writerow([_cell(a[i]) for a in arrs])
        self.data.append((rel, comment.strip().splitlines()[0]))
        return rel

    def json(self, name, obj, what: str) -> str:
        rel = f"data/{name}.json"
        with open(self.root / rel, "w") as f:
            json.dump(_jsonable(obj), f, indent=1, sort_keys=False)
            f.write("\n")
        self.data.append((rel, what))
        return rel


def _cell(v):
    if isinstance(v, (str, np.str_)):
        return str(v)
    v = float(v)
    return repr(v) if np.isfinite(v) else "nan"


def _jsonable(o):
    if isinstance(o, dict):
        return {str(k): _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return _jsonable(o.tolist())
    if isinstance(o, (np.floating, float)):
        return float(o) if np.isfinite(o) else None
    if isinstance(o, (np.integer,)):
        return int(o)
    return o


def f4(x):
    return f"{x:.4f}"


def coincident_groups(labels, curves, rtol=1e-9):
    """Groups (of two or more labels) whose curves are equal to rtol."""
    groups, used = [], set()
    for i in range(len(curves)):
        if i in used:
            continue
        g = [i]
        for j in range(i + 1, len(curves)):
            if j not in used and np.allclose(curves[i], curves[j], rtol=rtol, atol=1e-12):
                g.append(j)
        if len(g) > 1:
            used.update(g)
            groups.append([labels[k] for k in g])
    return groups


CUBE_LABELS = {"wc_position": "worst-case position (mm)", "wc_orientation_deg": "worst-case orientation (deg)",
               "p_position_default": "P(|dp| ≤ 0.3 mm), default", "p_orientation_default": "P(dθ ≤ 0.25°), default",
               "p_position_closest": "P(|dp| ≤ 0.3 mm), closest", "p_orientation_closest": "P(dθ ≤ 0.25°), closest"}


def _fmt_value(key, v):
    """Probabilities close to 1 as 1 - P in scientific notation; others with 4 decimals."""
    if key.startswith("p") and v > 1 - 1e-12:
        return "1 (to round-off)"
    if key.startswith("p") and v > 0.9999:
        return f"1 - {1 - v:.1e}"
    return f"{v:.4f}"


def _fmt_at(key, v, pose):
    return "many points" if key.startswith("p") and v > 1 - 1e-12 else ST._fmt_pose(pose)


def _cap(text):
    return text[:1].upper() + text[1:]


def coincide_note(groups):
    if not groups:
        return ""
    return "coinciding curves: " + "; ".join(" = ".join(g) for g in groups)


# ---- the report ----------------------------------------------------------------------------------
class Report:
    def __init__(self, out: Output, S: A.Settings):
        self.out = out
        self.S = S
        self.m = pkmsens.Orthoglide()
        self.sp = {k: float(self.m.points[k][0]) for k in A.POSES}      # s of Q1, O, Q2 on the diagonal
        self.sections: list[Section] = []
        self.verdicts: dict[str, Verdict] = {}
        self.results: dict = {}
        self.timings: dict[str, float] = {}
        self.tol_api = A.has_tolerance_api()

    def named_a_lines(self):
        return [(v, f"a = {v:.1f} mm: {k}") for k, v in A.named_a(self.m).items()]

    def section(self, id_, title, level=2):
        s = Section(id_, title, level=level)
        self.sections.append(s)
        return s

    def figure(self, sec: Section, number, name, title, caption, paper_text, ours, data):
        path, rel = self.out.fig(name)
        fig = Figure(number, rel, title, caption, paper_text, ours, data)
        sec.add(fig)
        self.out.figures.append(fig)
        return path

    # ---- machine ---------------------------------------------------------------------------------
    def machine(self, sec):
        m = self.m
        lo, hi = m.workspace
        rmin, rmax = A.stroke(m)
        vt = A.vtf_over_cube(m, self.S)
        self.results["machine"] = {"dimensions": m.dimensions, "workspace": [lo, hi], "rho_range": [rmin, rmax],
                                   "vtf_min": vt["min"], "vtf_max": vt["max"], "vtf_at": vt["at"],
                                   "points": {k: m.points[k] for k in A.POSES}}
        geoms = [A.geometry(m, m.O), A.geometry(m, m.Q2)]
        path = self.figure(
            sec, "1-3", "fig01-03_machine", "The Orthoglide, its workspace cube C_u and the points Q1, O, Q2",
            "Schematic 3-D view drawn from the nominal geometry (SPEC 1) with the platform at O (left) and at Q2 "
            "(right): guides (pale bands from A_i along x, y, z over the stroke), sliders B_i, parallelograms "
            "B_i1B_i2C_i2C_i1, "
            "platform joints C_i and the tool point P; grey: the cube C_u and its diagonal Q1Q2.",
            "Fig. 1: basic kinematic architecture; Fig. 2: morphology of the i-th leg (PRPaRR); Fig. 3: the "
            "Cartesian workspace C_u (200 mm cube) and Q1, Q2, the vertices on x = y = z closest to the "
            "singularities.",
            f"a = {m.a:.2f} mm (not in the paper: start of the stroke), rho_i in [{rmin:.2f}, {rmax:.2f}] mm over "
            f"C_u. Velocity transmission factors over the {self.S.grid_n}^3 grid: {vt['min']:.4f} to "
            f"{vt['max']:.4f} (paper: bounded between 1/2 and 2); at Q1 {', '.join(f4(v) for v in vt['at']['Q1'])}, "
            f"at O {', '.join(f4(v) for v in vt['at']['O'])}, at Q2 {', '.join(f4(v) for v in vt['at']['Q2'])}.",
            [])
        F.machine_3d(path, geoms, ["platform at O (isotropic)", "platform at Q2"], lo, hi,
                     {k: m.points[k] for k in A.POSES})
        cols = {"leg": [], "point": [], "pose": [], "x": [], "y": [], "z": []}
        for pose_name, g in zip(("O", "Q2"), geoms):
            for i in range(3):
                for name, pt in (("A", g["A"][i]), ("B", g["B"][i]), ("B1", g["Bj"][i][0]), ("B2", g["Bj"][i][1]),
                                 ("C", g["C"][i]), ("C1", g["Cj"][i][0]), ("C2", g["Cj"][i][1])):
                    cols["leg"].append(i + 1)
                    cols["point"].append(name)
                    cols["pose"].append(pose_name)
                    for c, v in zip("xyz", pt):
                        cols[c].append(v)
        self.out.figures[-1].data.append(self.out.csv(
            "fig01-03_machine_points", cols, "Nominal points of the three legs (mm, base frame) at O and Q2\n"
            "point: A guide origin, B slider, B1/B2 and C1/C2 parallelogram corners, C platform joint"))
        sec.add(Table(["quantity", "value", "source"], [
            ["L, d, r (mm)", f"{m.L:g}, {m.d:g}, {m.r:g}", "paper (prototype)"],
            ["a = |OA_i| (mm)", f"{m.a:.2f}", "not in the paper; SPEC 1 default r + L + 73.21"],
            ["C_u", f"[{lo[0]:g}, {hi[0]:g}]^3 mm", "paper"],
            ["Q1, O, Q2", ", ".join(ST._fmt_pose(m.points[k]) for k in A.POSES), "paper"],
            ["rho_i over C_u (mm)", f"{rmin:.2f} .. {rmax:.2f}", "ours"],
            ["velocity transmission factors over C_u", f"{vt['min']:.4f} .. {vt['max']:.4f}",
             "ours (paper: within [1/2, 2])"]], caption="Machine data"))

    # ---- linkage -------------------------------------------------------------------------------
    def linkage(self, secs):
        L = A.linkage(self.m, self.S)
        self.L = L
        LK = list(pkmsens.LINKAGE_PARAMETERS)
        sec47, sec811, sec1215 = secs
        gridtxt = f"mean over a uniform {L['grid_n']} x {L['grid_n']} x {L['grid_n']} grid of C_u, bounds included"
        # figures 4-7
        comp = {"4": (0, "p_x"), "5": (1, "p_y"), "6": (2, "p_z")}
        mean_cols = {"parameter": LK}
        for num, (row, name) in comp.items():
            vals = L["mean_abs"][row]
            mean_cols[f"mean_abs_d{name}"] = vals
        mean_cols["mean_norm_dp"] = L["mean_norm"]
        rel = self.out.csv("fig04-07_mean_over_Cu", mean_cols,
                           f"Mean over C_u of |dp_m/dq_k| and |dp/dq_k| (mm/mm), {gridtxt}")
        for num, (row, name) in comp.items():
            vals = L["mean_abs"][row]
            order = np.argsort(-vals)
            top = ", ".join(f"{LK[k]} {vals[k]:.3f}" for k in order[:4])
            own = slice(6 * row, 6 * row + 6)
            oth = [k for k in range(18) if not (6 * row <= k < 6 * row + 6)]
            path = self.figure(
                sec47, num, f"fig{int(num):02d}_mean_{name.replace('_', '')}_Cu",
                f"Mean sensitivity of {name} throughout C_u",
                f"|d{name}/dq_k|, {gridtxt}, for the 18 design parameters (a, h, k, rho, L, r of each leg).",
                paper.FIGURES[num][1] + ". " + paper.SAYS["4-7"] if num == "4" else paper.FIGURES[num][1] + ".",
                f"Largest: {top}. Own leg (leg {row + 1}): {', '.join(f'{LK[k]} {vals[k]:.3f}' for k in range(18)[own])}; "
                f"other legs at most {vals[oth].max():.3f}.", [rel])
            F.parameter_bars(path, LK, vals, f"mean |d{name}/dq_k| over C_u (mm/mm)",
                             f"Fig. {num}: mean sensitivity of {name} throughout C_u")
        vals = L["mean_norm"]
        path = self.figure(
            sec47, "7", "fig07_mean_p_Cu", "Mean sensitivity of p throughout C_u",
            f"|dp/dq_k|_2 (norm of column k of C), {gridtxt}.", paper.FIGURES["7"][1] + ".",
            f"a_i = rho_i = r_i {vals[0]:.3f}, L_i {vals[4]:.3f}, h_i = k_i {vals[1]:.3f}, identical for the three "
            "legs (statement 4).", [rel])
        F.parameter_bars(path, LK, vals, "mean |dp/dq_k| over C_u (mm/mm)",
                         "Fig. 7: mean sensitivity of p throughout C_u")

        # figures 8-11 along the diagonal
        s, Cd = L["s"], L["C_diag"]
        diag_cols = {"s_mm": s}
        for m_i, m_name in ((0, "px"), (1, "py")):
            for k, n in enumerate(A.LEG1):
                diag_cols[f"abs_d{m_name}_d{n}"] = np.abs(Cd[:, m_i, k])
        for k, n in enumerate(A.LEG1):
            diag_cols[f"norm_dp_d{n}"] = np.linalg.norm(Cd[:, :, k], axis=1)
        for k, v in L["global_diag"].items():
            diag_cols[f"global_{k}"] = v
        rel = self.out.csv("fig08-11_diagonal", diag_cols,
                           "Linkage sensitivities along Q1Q2 (mm/mm); s = p_x = p_y = p_z (mm)\n"
                           "abs_dpx_da1 = |C_x,a1|, norm_dp_da1 = |C_:,a1|_2, global_p = |C|_F, global_px = |C_x,:|_2")
        for num, (key, ylabel, name) in {"8": ("px", "|dp_x/dq_k| (mm/mm)", "p_x"),
                                         "9": ("py", "|dp_y/dq_k| (mm/mm)", "p_y"),
                                         "10": ("p", "|dp/dq_k|_2 (mm/mm)", "p")}.items():
            if key == "p":
                ys = [np.linalg.norm(Cd[:, :, k], axis=1) for k in range(6)]
            else:
                ys = [np.abs(Cd[:, 0 if key == "px" else 1, k]) for k in range(6)]
            labels = list(A.LEG1)
            groups = coincident_groups(labels, ys)
            vals_txt = "; ".join(f"{n}: {ys[k][0]:.3f} / {ys[k][np.argmin(np.abs(s))]:.3f} / {ys[k][-1]:.3f}"
                                 for k, n in enumerate(labels))
            path = self.figure(
                sec811, num, f"fig{int(num):02d}_leg1_{key}_diagonal",
                f"Sensitivity of {name} to the parameters of leg 1 along Q1Q2",
                f"Coefficients of {name} to a1, h1, k1, rho1, L1, r1 for P on the diagonal "
                f"({len(s)} points). {_cap(coincide_note(groups))}.",
                paper.FIGURES[num][1] + ". " + paper.SAYS["8-10"],
                f"At Q1 / O / Q2: {vals_txt}.", [rel])
            F.diagonal_lines(path, s, list(zip(labels, ys)), ylabel,
                             f"Fig. {num}: sensitivity of {name} to leg-1 parameters along Q1Q2", self.sp,
                             coincide_note(groups))
        g = L["global_diag"]
        labels = ["|C|_F (p)", "|C_x,:| (p_x)", "|C_y,:| (p_y)", "|C_z,:| (p_z)"]
        ys = [g["p"], g["px"], g["py"], g["pz"]]
        groups = coincident_groups(labels, ys)
        path = self.figure(
            sec811, "11", "fig11_global_diagonal", "Global sensitivities of p, p_x, p_y, p_z along Q1Q2",
            f"|C|_F for p, and the row norms |C_m,:|_2 for p_x, p_y, p_z. {_cap(coincide_note(groups))} "
            "(on the diagonal the three coordinates play symmetric roles).",
            paper.FIGURES["11"][1] + ". " + paper.SAYS["11"],
            f"|C|_F: {g['p'][0]:.3f} at Q1, {g['p'][np.argmin(np.abs(s))]:.3f} at O, {g['p'][-1]:.3f} at Q2; "
            f"|C_x,:|: {g['px'][0]:.3f}, {g['px'][np.argmin(np.abs(s))]:.3f}, {g['px'][-1]:.3f}.", [rel])
        F.diagonal_lines(path, s, list(zip(labels, ys)), "global sensitivity (mm/mm)",
                         "Fig. 11: global sensitivities along Q1Q2", self.sp, coincide_note(groups))

        # figures 12-15: bars at O and Q2
        at_cols = {"parameter": LK}
        for k in ("O", "Q2"):
            C = L["at"][k]
            for r_, n in enumerate(("px", "py", "pz")):
                at_cols[f"C_{n}_{k}"] = C[r_]
            at_cols[f"norm_dp_{k}"] = np.linalg.norm(C, axis=0)
        rel = self.out.csv("fig12-15_at_O_Q2", at_cols,
                           "Linkage sensitivity matrix C (signed, mm/mm) and column norms at O and Q2")
        for num, pose, kind in (("12", "O", "px"), ("13", "O", "p"), ("14", "Q2", "px"), ("15", "Q2", "p")):
            C = L["at"][pose]
            vals = np.abs(C[0]) if kind == "px" else np.linalg.norm(C, axis=0)
            name = "p_x" if kind == "px" else "p"
            ylabel = "|dp_x/dq_k| (mm/mm)" if kind == "px" else "|dp/dq_k|_2 (mm/mm)"
            where = "the isotropic configuration O" if pose == "O" else "Q2"
            signed = ", ".join(f"{LK[k]} {C[0, k]:+.3f}" for k in range(18) if abs(C[0, k]) > 5e-4)
            ours = (f"Signed dp_x/dq_k: {signed}." if kind == "px"
                    else f"Leg 1: {', '.join(f'{LK[k]} {vals[k]:.3f}' for k in range(6))}; same on legs 2, 3.")
            path = self.figure(
                sec1215, num, f"fig{int(num):02d}_{pose}_{kind}", f"Sensitivity of {name} at {where}",
                f"{ylabel.split(' (')[0]} for the 18 parameters with P at {pose}.",
                paper.FIGURES[num][1] + ". " + (paper.SAYS["12-13"] if pose == "O" else paper.SAYS["14-15"]),
                ours, [rel])
            F.parameter_bars(path, LK, vals, ylabel, f"Fig. {num}: sensitivity of {name} at {pose}")

    # ---- differential vector method --------------------------------------------------------------
    def dvm(self, sec):
        D = A.dvm(self.m, self.S)
        self.D = D
        s = D["s"]
        cols = {"s_mm": s}
        for k, n in enumerate(A.MU_NAMES):
            cols[f"mu_{n}"] = D["mu"][:, k]
        for k, n in enumerate(A.NU_NAMES):
            cols[f"nu_{n}"] = D["nu"][:, k]
        for k, n in enumerate(A.NU_NAMES):
            cols[f"nu_small_angle_{n}"] = D["nu_small"][:, k]
        rel = self.out.csv("fig21-22_mu_nu_diagonal", cols,
                           "Sensitivity indices along Q1Q2 (SPEC 3.4); s = p_x = p_y = p_z (mm)\n"
                           "mu: mm/mm for dL de dl dm, mm/rad for dthA dg; nu: rad/mm for dl dm, rad/rad for angles; "
                           "nu via the paper's Q_r (arccos), nu_small_angle = sqrt(nu_x^2+nu_y^2+nu_z^2)")
        i_o = int(np.argmin(np.abs(s)))

        def at3(y):
            return f"{y[0]:.4g} / {y[i_o]:.4g} / {y[-1]:.4g}"

        def mu(n):
            return D["mu"][:, A.MU_NAMES.index(n)]

        def nu(n):
            return D["nu"][:, A.NU_NAMES.index(n)]

        # 21a
        labels = list(A.MU_DIMENSIONAL)
        ys = [mu(n) for n in labels]
        groups = coincident_groups(labels, ys)
        path = self.figure(
            sec, "21a", "fig21a_mu_dimensional", "Sensitivity of the position to dimensional variations along Q1Q2",
            f"mu_k = sqrt(sum over legs and components of J[m, 11 i + k]^2) (SPEC 3.4) for dL, dex, dey, dez, dl, dm "
            f"(mm/mm). {_cap(coincide_note(groups))}.",
            paper.FIGURES["21a"][1] + ". " + paper.SAYS["21a"],
            "Q1 / O / Q2: " + "; ".join(f"{n} {at3(y)}" for n, y in zip(labels, ys)) + ".", [rel])
        F.diagonal_lines(path, s, list(zip(labels, ys)), "mu_k (mm of position per mm)",
                         "Fig. 21a: mu along Q1Q2, dimensional parameters", self.sp, coincide_note(groups))
        # 21b
        labels = list(A.MU_ANGULAR)
        ys = [mu(n) for n in labels]
        groups = coincident_groups(labels, ys)
        path = self.figure(
            sec, "21b", "fig21b_mu_angular", "Sensitivity of the position to angular variations along Q1Q2",
            f"mu_k for dthAx, dthAy, dthAz, dgx, dgy (left axis mm/rad, right axis mm/deg). "
            f"{_cap(coincide_note(groups))}.",
            paper.FIGURES["21b"][1] + ". " + paper.SAYS["21b"],
            "Q1 / O / Q2 (mm/rad): " + "; ".join(f"{n} {at3(y)}" for n, y in zip(labels, ys)) +
            f". dthAy at Q2: {mu('dthAy')[-1] * DEG:.2f} mm per degree (statement 7).", [rel])
        F.diagonal_lines(path, s, list(zip(labels, ys)), "mu_k (mm of position per rad)",
                         "Fig. 21b: mu along Q1Q2, angular parameters", self.sp, coincide_note(groups),
                         secondary=(lambda y: y * DEG, lambda y: y / DEG, "mm per degree"))
        # 22a
        labels = list(A.NU_DIMENSIONAL)
        ys = [nu(n) for n in labels]
        path = self.figure(
            sec, "22a", "fig22a_nu_dimensional", "Sensitivity of the orientation to dimensional variations along Q1Q2",
            "nu_r = arccos((tr Q_r - 1)/2) with the paper's Q_r (SPEC 3.4) for dl and dm (left axis rad/mm, right "
            "axis deg/mm); dotted: the small-angle form sqrt(nu_x^2 + nu_y^2 + nu_z^2), which coincides here. "
            "dL and de have no effect on the orientation (they are not in J_theta).",
            paper.FIGURES["22a"][1] + ". " + paper.SAYS["22a"],
            "Q1 / O / Q2 (rad/mm): " + "; ".join(f"{n} {at3(y)}" for n, y in zip(labels, ys)) + ".", [rel])
        small = {n: D["nu_small"][:, A.NU_NAMES.index(n)] for n in A.NU_NAMES}

        def dotted(names):
            def extra(ax):
                for i, n in enumerate(names):
                    ax.plot(s, small[n], color=f"C{i}", ls=":", lw=1.2, alpha=0.8)
                ax.plot([], [], color="0.3", ls=":", lw=1.2, label="small-angle form (dotted)")
            return extra

        F.diagonal_lines(path, s, list(zip(labels, ys)), "nu_r (rad of orientation per mm)",
                         "Fig. 22a: nu along Q1Q2, dimensional parameters", self.sp,
                         secondary=(lambda y: np.degrees(y), lambda y: np.radians(y), "degree per mm"),
                         extra=dotted(labels))
        # 22b
        labels = list(A.NU_ANGULAR)
        ys = [nu(n) for n in labels]
        groups = coincident_groups(labels, ys)
        path = self.figure(
            sec, "22b", "fig22b_nu_angular", "Sensitivity of the orientation to angular variations along Q1Q2",
            f"nu_r for dthAx, dthAy, dgx, dgy (rad/rad); dotted: the small-angle form, which differs because the "
            f"components nu_x, nu_y, nu_z are of order 1 rad per rad. {_cap(coincide_note(groups))}.",
            paper.FIGURES["22b"][1] + ". " + paper.SAYS["22b"],
            "Q1 / O / Q2 (rad/rad): " + "; ".join(f"{n} {at3(y)}" for n, y in zip(labels, ys)) + ".", [rel])
        F.diagonal_lines(path, s, list(zip(labels, ys)), "nu_r (rad of orientation per rad)",
                         "Fig. 22b: nu along Q1Q2, angular parameters", self.sp, coincide_note(groups),
                         extra=dotted(labels))

    # ---- tolerance analysis ----------------------------------------------------------------------
    def worst_case(self, sec):
        W = A.worst_case_diagonal(self.m, self.S)
        self.W = W
        s = W["s"]
        cols = {"s_mm": s}
        for ps in ("raw", "paper"):
            cols[f"{ps}_position_mm"] = W[ps]["position"]
            cols[f"{ps}_position_bound_sum_mm"] = W[ps]["position_bounds"][:, 0]
            cols[f"{ps}_position_bound_abs_mm"] = W[ps]["position_bounds"][:, 1]
            cols[f"{ps}_orientation_deg"] = np.degrees(W[ps]["orientation"])
            cols[f"{ps}_orientation_bound_sum_deg"] = np.degrees(W[ps]["orientation_bounds"][:, 0])
            cols[f"{ps}_orientation_bound_abs_deg"] = np.degrees(W[ps]["orientation_bounds"][:, 1])
        rel = self.out.csv("fig23_worst_case_diagonal", cols,
                           "Worst case along Q1Q2 for tolerances 0.05 mm (lengths) and 0.03 deg (angles)\n"
                           "exact max of |J e| over the tolerance box, and the bounds sum_k t_k|J_k| (bound_sum) and "
                           "|sum_k t_k |J_k|| (bound_abs); raw = 60 raw parameters, paper = the 33 (18) of J (J_theta)")
        i_o = int(np.argmin(np.abs(s)))
        for sub, q, unit, conv, pv, plabel in (
                ("a", "position", "mm", 1.0, paper.WORST_POSITION_Q2_MM, "paper (text): 0.7 mm at Q2"),
                ("b", "orientation", "deg", 1 / DEG, paper.WORST_ORIENTATION_Q2_DEG, "paper (text): 0.4 deg at Q2")):
            curves = []
            for ps, col in (("raw", "C0"), ("paper", "C3")):
                n = "60 raw" if ps == "raw" else ("33 paper" if q == "position" else "18 paper")
                curves.append((f"exact worst case, {n} parameters", W[ps][q] * conv, dict(color=col, lw=2.2)))
                curves.append((f"bound sum t|J_k|, {n}", W[ps][f"{q}_bounds"][:, 0] * conv,
                               dict(color=col, lw=1.2, ls="--")))
                curves.append((f"bound |sum t|J_k||, {n}", W[ps][f"{q}_bounds"][:, 1] * conv,
                               dict(color=col, lw=1.2, ls=":")))
            r, p_ = W["raw"][q] * conv, W["paper"][q] * conv
            path = self.figure(
                sec, f"23{sub}", f"fig23{sub}_worst_{q}", f"Maximum {q} error along Q1Q2 (tolerances 0.05 mm, 0.03 deg)",
                f"Exact worst case max |J e| over |e_k| <= t_k (the farthest vertex of the error zonotope, SPEC 4) "
                f"for the raw and for the paper's parameters, with the two cheap bounds. Star: the paper's value.",
                paper.FIGURES[f"23{sub}"][1] + ". " + paper.SAYS["23"],
                f"Raw: {r[0]:.3f} / {r[i_o]:.3f} / {r[-1]:.3f} {unit} at Q1 / O / Q2; paper set: {p_[0]:.3f} / "
                f"{p_[i_o]:.3f} / {p_[-1]:.3f} {unit}. Paper: {pv:g} {unit} at Q2 (statement 8).", [rel])
            F.worst_case_diagonal(path, s, curves, f"maximum {q} error ({unit})",
                                  f"Fig. 23{sub}: maximum {q} error along Q1Q2", self.sp, pv, plabel)

    def table1_and_pdfs(self, sec_pdf, sec_t1, T_default, T_best):
        cols_t = {"pose": [], "convention": [], "mc_p_position": [], "mc_se_position": [], "cf_p_position": [],
                  "paper_p_position": [], "mc_p_orientation": [], "mc_se_orientation": [], "cf_p_orientation": [],
                  "paper_p_orientation": [], "n_samples": []}
        for T in (T_default, T_best):
            for k, pp, po in zip(A.POSES, paper.TABLE1_POSITION, paper.TABLE1_ORIENTATION):
                r = T["poses"][k]
                for c, v in (("pose", k), ("convention", T["label"]), ("mc_p_position", r["mc_p_position"]),
                             ("mc_se_position", r["mc_se_position"]), ("cf_p_position", r["cf_p_position"]),
                             ("paper_p_position", pp), ("mc_p_orientation", r["mc_p_orientation"]),
                             ("mc_se_orientation", r["mc_se_orientation"]), ("cf_p_orientation", r["cf_p_orientation"]),
                             ("paper_p_orientation", po), ("n_samples", r["n"])):
                    cols_t[c].append(v)
        rel_t = self.out.csv("table1", cols_t,
                             "Table 1: P(|dp| <= 0.3 mm) and P(dtheta <= 0.25 deg) at Q1, O, Q2\n"
                             "mc: Monte Carlo (linear model) with standard error se; cf: closed form (generalized "
                             "chi-square); paper_*: the paper's printed values (typed in, not computed)")
        for T, tag in ((T_default, "default"), (T_best, "closest")):
            rows = []
            for k, pp, po in zip(A.POSES, paper.TABLE1_POSITION, paper.TABLE1_ORIENTATION):
                r = T["poses"][k]
                rows.append([k if k != "O" else "O (isotropic)",
                             f"{r['mc_p_position']:.4f} ± {r['mc_se_position']:.1e}", f4(r["cf_p_position"]), f4(pp),
                             f"{r['mc_p_orientation']:.4f} ± {r['mc_se_orientation']:.1e}", f4(r["cf_p_orientation"]),
                             f4(po)])
            sec_t1.add(Table(["configuration", "P(|dp| ≤ 0.3 mm), Monte Carlo ± SE", "closed form", "paper",
                              "P(dθ ≤ 0.25°), Monte Carlo ± SE", "closed form", "paper"], rows,
                             caption=f"Table 1 ({tag} convention): {T['label']}; Monte Carlo n = "
                                     f"{T['poses']['Q1']['n']:,} per pose, seed {self.S.seed}",
                             number=f"1-{tag}", data=[rel_t]))
        # pdfs (figures 24-26)
        for num, k in (("24", "Q1"), ("25", "O"), ("26", "Q2")):
            cols = {}
            for T, tag in ((T_default, "default"), (T_best, "closest")):
                r = T["poses"][k]
                ep, dp_ = r["hist_position"]
                eo, do_ = r["hist_orientation"]
                gp, fp = r["pdf_position"]
                go, fo = r["pdf_orientation"]
                cols[tag] = (ep, dp_, eo, do_, gp, fp, go, fo)
            data = []
            for T, tag in ((T_default, "default"), (T_best, "closest")):
                ep, dp_, eo, do_, gp, fp, go, fo = cols[tag]
                data.append(self.out.csv(
                    f"fig{num}_histograms_{k}_{tag}",
                    {"position_bin_lo_mm": ep[:-1], "position_bin_hi_mm": ep[1:], "position_density_per_mm": dp_,
                     "orientation_bin_lo_deg": np.degrees(eo[:-1]), "orientation_bin_hi_deg": np.degrees(eo[1:]),
                     "orientation_density_per_deg": do_ * DEG},
                    f"Monte Carlo histograms (pdf) of |dp| and dtheta at {k}, {T['label']}"))
                data.append(self.out.csv(
                    f"fig{num}_closed_form_pdf_{k}_{tag}",
                    {"position_mm": gp, "position_cdf": T["poses"][k]["cdf_position"][1], "position_pdf_per_mm": fp,
                     "orientation_deg": np.degrees(go), "orientation_cdf": T["poses"][k]["cdf_orientation"][1],
                     "orientation_pdf_per_deg": fo * DEG},
                    f"Closed-form CDF and pdf (central differences of the CDF) of |dp| and dtheta at {k}, {T['label']}"))
            where = {"Q1": "Q1", "O": "the isotropic configuration O", "Q2": "Q2"}[k]
            for sub, q in (("a", "position"), ("b", "orientation")):
                series = []
                for T, tag, color in ((T_default, "default", "C0"), (T_best, "closest", "C3")):
                    e, dn, g, pdf = (*cols[tag][0:2], *cols[tag][4:6]) if q == "position" else (
                        *cols[tag][2:4], *cols[tag][6:8])
                    if q == "orientation":
                        e, dn, g, pdf = np.degrees(e), dn * DEG, np.degrees(g), pdf * DEG
                    series.append((T["short"], e, dn, g, pdf, color))
                d0 = T_default["poses"][k]
                d1 = T_best["poses"][k]
                pk = "mc_p_position" if q == "position" else "mc_p_orientation"
                ck = "cf_p_position" if q == "position" else "cf_p_orientation"
                thr = paper.THRESHOLD_POSITION_MM if q == "position" else paper.THRESHOLD_ORIENTATION_DEG
                unit = "mm" if q == "position" else "deg"
                mean_i = 0 if q == "position" else 1
                conv = 1.0 if q == "position" else 1 / DEG
                path = self.figure(
                    sec_pdf, f"{num}{sub}", f"fig{num}{sub}_pdf_{q}_{k}",
                    f"pdf of the {q} error at {where}",
                    f"Histogram of {self.S.mc_n:,} Monte Carlo samples (linear model, normal errors) and the "
                    f"closed-form pdf (numerical derivative of the generalized chi-square CDF) for the default "
                    f"convention and for the convention closest to the paper's Table 1. Dashed: the Table 1 threshold.",
                    paper.FIGURES[num][1] + ". " + paper.SAYS["24-26"],
                    f"Default: mean {d0['mean'][mean_i] * conv:.4f} {unit}, P(<= {thr:g} {unit}) = {d0[pk]:.4f} (MC) / "
                    f"{d0[ck]:.4f} (closed form); closest: mean {d1['mean'][mean_i] * conv:.4f} {unit}, P = "
                    f"{d1[pk]:.4f} / {d1[ck]:.4f}.", data)
                F.pdf_panel(path, series, f"{'|dp|' if q == 'position' else 'dθ'} ({unit})",
                            f"Fig. {num}{sub}: pdf of the {q} error at {k}", thr,
                            f"threshold {thr:g} {unit} (Table 1)")

    # ---- conventions -----------------------------------------------------------------------------
    def conventions_explored(self, sec, I7, I8, G, Gf):
        # E1: item 7
        rel = self.out.csv("figE1_item7_vs_a", {"a_mm": I7["a"], "mu_dthAy_times_1deg_mm": I7["mu_1deg"],
                                               "one_leg_linear_mm": I7["one_leg_linear"],
                                               "one_leg_exact_mm": I7["one_leg_exact"],
                                               "three_legs_exact_mm": I7["three_legs_exact"], "rho1_at_Q2_mm": I7["rho_q2"]},
                           "Position error at Q2 for dthAy = 1 deg as a function of a (mm)")
        path = self.figure(
            sec, "E1", "figE1_item7_vs_a", "Statement 7: position error at Q2 for dthAy = 1 deg, against a",
            "mu_dthAy x 1 deg (the index of Fig. 21b: all three legs combined as a root sum of squares), the effect "
            "of dthAy on one leg (linear and exact model) and of dthAy = 1 deg on all three legs at once (exact). "
            "Horizontal: the paper's 4.8 mm; vertical: values of a with a meaning (our default: the start of the "
            "stroke; rho_i = 0 at O; rho_i = 0 at Q2).",
            paper.SAYS["21b"], self.verdicts["7"].headline if "7" in self.verdicts else "", [rel])
        F.convention_curves(path, I7["a"], [(
            "|dp| at Q2 for dthAy = 1 deg", "position error (mm)",
            [("mu_dthAy x 1 deg (index, 3 legs)", I7["mu_1deg"], dict(color="C0", lw=2)),
             ("one leg, linear", I7["one_leg_linear"], dict(color="C1", lw=2)),
             ("one leg, exact", I7["one_leg_exact"], dict(color="C1", lw=1.2, ls="--")),
             ("three legs at once, exact", I7["three_legs_exact"], dict(color="C2", lw=2))],
            [(paper.DTHAY_1DEG_Q2_MM, "paper: about 4.8 mm", 0)])],
            "a, guide origin |OA_i| (mm)", "Statement 7 against the unstated a", vlines=self.named_a_lines())
        named = A.named_a(self.m)
        head = [f"a = {v:.2f} mm ({k})" for k, v in named.items()]
        sec.add(Table(["|dp| at Q2 for dthAy = 1 deg", *head, "a giving 4.8 mm (paper)"],
                      [[k, *[f"{float(np.interp(a_, I7['a'], v)):.3f} mm" for a_ in named.values()],
                        ", ".join(f"{c:.0f} mm" for c in A.crossing(I7["a"], v, paper.DTHAY_1DEG_Q2_MM)) or "none in range"]
                       for k, v in (("mu_dthAy x 1 deg (3 legs, index)", I7["mu_1deg"]),
                                    ("one leg, linear", I7["one_leg_linear"]), ("one leg, exact", I7["one_leg_exact"]),
                                    ("three legs at once, exact", I7["three_legs_exact"]))],
                      caption="Statement 7 against a (paper: about 4.8 mm)", number="E1", data=[rel]))
        # E2: item 8
        cols = {"a_mm": I8["a"]}
        for ps in ("raw", "paper"):
            cols[f"{ps}_position_mm"] = I8[ps]["position"]
            cols[f"{ps}_position_bound_sum_mm"] = I8[ps]["position_bounds"][:, 0]
            cols[f"{ps}_position_bound_abs_mm"] = I8[ps]["position_bounds"][:, 1]
            cols[f"{ps}_orientation_deg"] = np.degrees(I8[ps]["orientation"])
            cols[f"{ps}_orientation_bound_sum_deg"] = np.degrees(I8[ps]["orientation_bounds"][:, 0])
            cols[f"{ps}_orientation_bound_abs_deg"] = np.degrees(I8[ps]["orientation_bounds"][:, 1])
        rel = self.out.csv("figE2_item8_vs_a", cols, "Worst case at Q2 against a (tolerances 0.05 mm, 0.03 deg)")
        panels = []
        for q, unit, conv, pv in (("position", "mm", 1.0, paper.WORST_POSITION_Q2_MM),
                                  ("orientation", "deg", 1 / DEG, paper.WORST_ORIENTATION_Q2_DEG)):
            curves = []
            for ps, col in (("raw", "C0"), ("paper", "C3")):
                curves += [(f"exact, {ps} parameters", I8[ps][q] * conv, dict(color=col, lw=2.2)),
                           (f"bound sum t|J_k|, {ps}", I8[ps][f"{q}_bounds"][:, 0] * conv, dict(color=col, lw=1.2, ls="--")),
                           (f"bound |sum t|J_k||, {ps}", I8[ps][f"{q}_bounds"][:, 1] * conv, dict(color=col, lw=1.2, ls=":"))]
            panels.append((f"worst-case {q} at Q2", f"{q} error ({unit})", curves, [(pv, f"paper: {pv:g} {unit}", 0)]))
        path = self.figure(
            sec, "E2", "figE2_item8_vs_a", "Statement 8: worst case at Q2 against a, parameter set and bound",
            "Exact worst case and the two cheap bounds at Q2 for the raw (60) and the paper's (33 / 18) parameters. "
            "The orientation does not depend on a. Vertical lines: the values of a with a meaning.", paper.SAYS["23"],
            self.verdicts["8"].headline if "8" in self.verdicts else "", [rel])
        F.convention_curves(path, I8["a"], panels, "a, guide origin |OA_i| (mm)",
                            "Statement 8 against the unstated conventions", vlines=self.named_a_lines())
        rows = []
        for ps in ("raw", "paper"):
            for j, lab in enumerate(("exact", "bound sum t|J_k|", "bound |sum t|J_k||")):
                y = I8[ps]["position"] if j == 0 else I8[ps]["position_bounds"][:, j - 1]
                yo = I8[ps]["orientation"] if j == 0 else I8[ps]["orientation_bounds"][:, j - 1]
                rows.append([ps, lab, *[f"{float(np.interp(a_, I8['a'], y)):.3f} mm" for a_ in named.values()],
                             ", ".join(f"{c:.0f} mm" for c in A.crossing(I8["a"], y, paper.WORST_POSITION_Q2_MM))
                             or f"none (min {y.min():.3f} mm)", f"{np.degrees(yo[0]):.3f} deg"])
        sec.add(Table(["parameters", "maximum", *[f"position, {h}" for h in head], "a giving 0.7 mm (paper)",
                       "orientation (any a; paper 0.4 deg)"], rows,
                      caption="Statement 8: worst case at Q2 against the conventions", number="E2", data=[rel]))
        # E3: item 9 against a for each (set, k)
        cols = {"a_mm": G["a"]}
        for js, ps in enumerate(G["sets"]):
            for jk, k in enumerate(G["k"]):
                for j, lab in enumerate(("pos_Q1", "pos_O", "pos_Q2", "ori_Q1", "ori_O", "ori_Q2")):
                    cols[f"{ps}_k{k:g}_{lab}"] = G["P"][js, jk, :, j]
                cols[f"{ps}_k{k:g}_rms"] = G["rms"][js, jk]
        rel = self.out.csv("figE3_item9_vs_a", cols,
                           "Closed-form Table 1 against a for each parameter set and k_sigma (sigma = t / k_sigma)\n"
                           "rms: root mean square of the six differences to the paper's Table 1")
        panels = []
        se = np.sqrt(G["paper"] * (1 - G["paper"]) / paper.TABLE1_SAMPLES)
        for j, (q, k) in enumerate([(q, k) for q in ("position", "orientation") for k in A.POSES]):
            curves = []
            for js, ps in enumerate(G["sets"]):
                for jk, kk in enumerate(G["k"]):
                    curves.append((f"{ps}, k_sigma = {kk:g}", G["P"][js, jk, :, j],
                                   dict(color=f"C{jk}", ls="-" if ps == "raw" else "--", lw=1.8)))
            thr = "|dp| ≤ 0.3 mm" if q == "position" else "dθ ≤ 0.25°"
            panels.append((f"P({thr}) at {k}", "probability", curves,
                           [(G["paper"][j], "paper (band: ±2 SE of 3000 samples)", 2 * se[j])]))
        path = self.figure(
            sec, "E3", "figE3_item9_vs_a", "Statement 9: Table 1 (closed form) against a, sigma and parameter set",
            "Each panel one cell of Table 1; solid: raw parameters, dashed: the paper's; colour: k_sigma. Gold: the "
            "paper's value with a band of two binomial standard errors of its 3000-sample estimate.",
            paper.SAYS["24-26"], self.verdicts["9"].headline if "9" in self.verdicts else "", [rel])
        F.convention_curves(path, G["a"], panels, "a (mm)", "Table 1 against the unstated conventions",
                            vlines=self.named_a_lines())
        # E4: distance maps (fine k grid)
        cols = {"set": [], "k_sigma": [], "a_mm": [], "rms": [], "chi2": []}
        for js, ps in enumerate(Gf["sets"]):
            for jk, k in enumerate(Gf["k"]):
                for ia, a in enumerate(Gf["a"]):
                    for c, v in (("set", ps), ("k_sigma", k), ("a_mm", a), ("rms", Gf["rms"][js, jk, ia]),
                                 ("chi2", Gf["chi2"][js, jk, ia])):
                        cols[c].append(v)
        rel = self.out.csv("figE4_item9_distance", cols,
                           "Distance of the closed-form Table 1 to the paper's, on a fine (k_sigma, a) grid")
        b = Gf["best"]
        path = self.figure(
            sec, "E4", "figE4_item9_distance", "Which convention comes closest to the paper's Table 1",
            "RMS of the six differences between our closed-form Table 1 and the paper's, over k_sigma and a, for "
            "both parameter sets (log colour scale). Star: the minimum of each panel.",
            "", f"Minimum: {b['set']} parameters, k_sigma = {b['k_sigma']:g}, a = {b['a']:.0f} mm, RMS {b['rms']:.4f}.",
            [rel])
        marks = []
        for js in range(2):
            jk, ia = np.unravel_index(np.argmin(Gf["rms"][js]), Gf["rms"][js].shape)
            marks.append((Gf["a"][ia], Gf["k"][jk]))
        F.distance_maps(path, Gf["a"], Gf["k"], [Gf["rms"][0], Gf["rms"][1]],
                        ["raw parameters (60)", "paper parameters (33 / 18)"], marks,
                        "RMS distance to the paper's Table 1", "RMS of the six differences")
        # table: the best sigma for each parameter set at each named a, and the overall best
        Gn = self.Gn
        rows = [["paper (its values)", "", "", *[f4(v) for v in G["paper"]], ""]]
        for ia, (nk, a_) in enumerate(named.items()):
            for js, ps in enumerate(Gn["sets"]):
                jk = int(np.argmin(Gn["rms"][js, :, ia]))
                rows.append([ps, f"{Gn['k'][jk]:g}", f"{a_:.2f} ({nk})", *[f4(v) for v in Gn["P"][js, jk, ia]],
                             f4(Gn["rms"][js, jk, ia])])
        rows.append([f"{b['set']} (closest overall)", f"{b['k_sigma']:g}", f"{b['a']:.0f}", *[f4(v) for v in b["P"]],
                     f4(b["rms"])])
        sec.add(Table(["parameters", "best k_sigma", "a (mm)", "P_pos Q1", "P_pos O", "P_pos Q2", "P_ori Q1", "P_ori O",
                       "P_ori Q2", "RMS to paper"], rows,
                      caption="Closed-form Table 1: for each parameter set and named a, the k_sigma (fine grid) that comes "
                              "closest to the paper; last row the closest convention overall", number="E3", data=[rel]))

    # ---- beyond the paper ------------------------------------------------------------------------
    def beyond(self, sec_lin, sec_cube, LM, LS, CM, closest_label):
        lo, hi = self.m.workspace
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
        rel = self.out.csv("figB1_linearisation_map", cols,
                           f"Linearisation error over C_u: exact against linear model, same {LM['samples']} raw "
                           "draws per pose (tolerances 0.05 mm / 0.03 deg, normal, sigma = t/3)\n"
                           "rel_rms = RMS|exact - linear| / RMS|linear| (per-sample pose error vectors); rel_q99 = "
                           "q99(exact)/q99(linear) - 1 of the error norms")
        mx = {k: (float(np.max(np.abs(LM[k]))), LM["poses"].reshape(-1, 3)[int(np.argmax(np.abs(LM[k]).ravel()))])
              for k in keys}
        path = self.figure(
            sec_lin, "B1", "figB1_linearisation_map", "Linearisation error over C_u at the paper's tolerances",
            f"Per pose of three slices ({n} x {n} each), {LM['samples']} sets of the 60 raw errors (normal, sigma = "
            "t/3) drawn once and pushed through the exact model (Newton on the six bar constraints) and through the "
            "linear model: relative RMS of the difference of the pose-error vectors.",
            "", f"Largest relative RMS difference: position {mx['rel_rms_position'][0]:.2e} at "
                f"{ST._fmt_pose(mx['rel_rms_position'][1])}, orientation {mx['rel_rms_orientation'][0]:.2e} at "
                f"{ST._fmt_pose(mx['rel_rms_orientation'][1])}; largest change of the 0.99 quantile: position "
                f"{mx['rel_q99_position'][0]:.2e}, orientation {mx['rel_q99_orientation'][0]:.2e}. Failed Newton "
                f"solves: {LM['n_failed']}.", [rel])
        F.heatmaps(path, LM["x"], LM["y"], [list(LM["rel_rms_position"]), list(LM["rel_rms_orientation"])],
                   ["position: RMS|dp_exact − dp_lin| / RMS|dp_lin|", "orientation: RMS|θ_exact − θ_lin| / RMS|θ_lin|"],
                   col_titles, "Linearisation error of the pose error (exact vs linear model, same draws)",
                   log="auto", marks=marks)
        self.results["linearisation_map_max"] = {k: {"value": v[0], "pose": v[1]} for k, v in mx.items()}
        # scaling
        cols = {"scale": LS["scales"]}
        curves = []
        for i, k in enumerate(A.POSES):
            for key, ls in (("rel_rms_position", "-"), ("rel_rms_orientation", "--")):
                cols[f"{key}_{k}"] = LS[k][key]
                curves.append((f"{'position' if 'position' in key else 'orientation'} at {k}", LS[k][key],
                               dict(color=f"C{i}", ls=ls, marker="o")))
        rel = self.out.csv("figB2_linearisation_scaling", cols,
                           "Relative RMS linearisation error at Q1, O, Q2 when every tolerance is multiplied by scale")
        q2 = LS["Q2"]
        path = self.figure(
            sec_lin, "B2", "figB2_linearisation_scaling", "Linearisation error against the size of the tolerances",
            "All tolerances multiplied by the factor on the horizontal axis (1 = 0.05 mm / 0.03 deg); relative RMS "
            "difference between exact and linear pose errors (same draws).", "",
            "At Q2: " + ", ".join(f"x{f:g}: {p:.1e} / {o:.1e}" for f, p, o in
                                  zip(LS["scales"], q2["rel_rms_position"], q2["rel_rms_orientation"])) +
            " (position / orientation): the error grows in proportion to the tolerances, as a first-order model "
            "predicts.", [rel])
        F.loglog_lines(path, LS["scales"], curves, "tolerance scale factor (1 = 0.05 mm, 0.03 deg)",
                       "relative RMS linearisation error", "Linearisation error against tolerance size")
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
        rel = self.out.csv("figB3-B5_cube_slices", cols,
                           "Worst case (raw parameters, mm and deg) and closed-form probabilities on slices of C_u\n"
                           f"default: raw, k_sigma = 3; closest: {closest_label}")
        ext_rows = []
        for k, (vmin, pmin, vmax, pmax) in CM["extremes"].items():
            ext_rows.append([CUBE_LABELS.get(k, k), _fmt_value(k, vmin), _fmt_at(k, vmin, pmin), _fmt_value(k, vmax),
                             _fmt_at(k, vmax, pmax)])
        ecols = {"quantity": list(CM["extremes"]), "min": [v[0] for v in CM["extremes"].values()],
                 "min_x": [v[1][0] for v in CM["extremes"].values()], "min_y": [v[1][1] for v in CM["extremes"].values()],
                 "min_z": [v[1][2] for v in CM["extremes"].values()], "max": [v[2] for v in CM["extremes"].values()],
                 "max_x": [v[3][0] for v in CM["extremes"].values()], "max_y": [v[3][1] for v in CM["extremes"].values()],
                 "max_z": [v[3][2] for v in CM["extremes"].values()]}
        rel_e = self.out.csv("cube_extremes", ecols,
                             f"Minimum and maximum over C_u ({CM['cube_n']}^3 grid and the three slices) with locations (mm)")
        e = CM["extremes"]
        path = self.figure(
            sec_cube, "B3", "figB3_worst_case_cube", "Worst case over the whole cube C_u",
            f"Exact worst case (raw parameters, 0.05 mm / 0.03 deg) on the slices z = lo, 0, hi ({len(xs)} x {len(xs)} "
            "points each).", "The paper shows the worst case along Q1Q2 only (Fig. 23).",
            f"Over C_u: position from {e['wc_position'][0]:.3f} mm at {ST._fmt_pose(e['wc_position'][1])} to "
            f"{e['wc_position'][2]:.3f} mm at {ST._fmt_pose(e['wc_position'][3])}; orientation from "
            f"{e['wc_orientation_deg'][0]:.3f} deg at {ST._fmt_pose(e['wc_orientation_deg'][1])} to "
            f"{e['wc_orientation_deg'][2]:.3f} deg at {ST._fmt_pose(e['wc_orientation_deg'][3])}.", [rel, rel_e])
        F.heatmaps(path, xs, ys, [list(CM["maps"]["wc_position"]), list(CM["maps"]["wc_orientation_deg"])],
                   ["worst-case position error (mm)", "worst-case orientation error (deg)"], col_titles,
                   "Exact worst case over C_u (tolerances 0.05 mm, 0.03 deg, raw parameters)", marks=marks)
        for num, tag, label in (("B4", "default", "raw parameters, k_sigma = 3"), ("B5", "closest", closest_label)):
            pp, po = CM["maps"][f"p_position_{tag}"], CM["maps"][f"p_orientation_{tag}"]
            ep, eo = e[f"p_position_{tag}"], e[f"p_orientation_{tag}"]
            path = self.figure(
                sec_cube, num, f"fig{num}_probability_cube_{tag}",
                f"Closed-form probabilities over C_u ({tag} convention)",
                f"1 - P(|dp| <= 0.3 mm) and 1 - P(dθ <= 0.25 deg) ({label}) on the slices z = lo, 0, hi, log colour "
                "scale (values below 1e-6, the accuracy of the closed form, are clipped).",
                "The paper gives the probabilities at Q1, O and Q2 only (Table 1).",
                f"P(|dp| <= 0.3 mm) from {_fmt_value('p', ep[0])} at {_fmt_at('p', ep[0], ep[1])} to "
                f"{_fmt_value('p', ep[2])} at {_fmt_at('p', ep[2], ep[3])}; P(dθ <= 0.25 deg) from "
                f"{_fmt_value('p', eo[0])} at {_fmt_at('p', eo[0], eo[1])} to {_fmt_value('p', eo[2])} at "
                f"{_fmt_at('p', eo[2], eo[3])}.",
                [rel, rel_e])
            F.heatmaps(path, xs, ys, [list(1 - pp), list(1 - po)],
                       ["1 − P(|dp| ≤ 0.3 mm)", "1 − P(dθ ≤ 0.25°)"], col_titles,
                       f"Closed-form probabilities over C_u: {label}", log=True, marks=marks, vmin=1e-6)
        sec_cube.add(Table(["quantity", "minimum", "at (mm)", "maximum", "at (mm)"], ext_rows,
                           caption=f"Extremes over C_u ({CM['cube_n']}^3 grid plus the three slices)", number="B",
                           data=[rel_e]))
        self.results["cube_extremes"] = {k: {"min": v[0], "min_at": v[1], "max": v[2], "max_at": v[3]}
                                         for k, v in CM["extremes"].items()}


# ---- main --------------------------------------------------------------------------------------
def build(out_dir, quick=False, seed=0, threads=0, progress=True) -> dict:
    """Write the whole report into out_dir; returns a summary (paths, timings, verdicts)."""
    from tqdm.auto import tqdm

    t_start = time.perf_counter()
    S = A.Settings.make(quick, seed=seed, threads=threads, progress=progress)
    out = Output(out_dir)
    R = Report(out, S)
    m = R.m
    # the explored a always contains the values of a with a meaning (our default among them)
    S.a_values = np.union1d(S.a_values, np.array(list(A.named_a(m).values())))
    secs = {}

    def sec(key, title, level=2):
        secs[key] = R.section(key, title, level)
        return secs[key]

    # The page order (sections are filled while the work runs).
    sec("summary", "Summary: the paper's statements and our verdicts")
    sec("conventions", "Conventions")
    sec("machine", "Machine and workspace (paper Figs. 1-3)")
    sec("linkage", "Linkage kinematic analysis (paper Figs. 4-15)")
    sec("linkage-mean", "Mean sensitivities over C_u (Figs. 4-7)", 3)
    sec("linkage-diagonal", "Along the diagonal Q1Q2 (Figs. 8-11)", 3)
    sec("linkage-bars", "At O and at Q2 (Figs. 12-15)", 3)
    sec("dvm", "Differential vector method (paper Figs. 21-22)")
    sec("tolerance", "Tolerance analysis (paper Figs. 23-26 and Table 1)")
    sec("worst-case", "Worst case along Q1Q2 (Fig. 23)", 3)
    sec("table1", "Table 1: probabilities at Q1, O, Q2", 3)
    sec("pdfs", "pdfs of the errors at Q1, O, Q2 (Figs. 24-26)", 3)
    sec("statements", "The paper's statements checked (SPEC 5, items 1-9)")
    sec("explore", "How statements 7-9 move with sigma, a and the parameter set")
    sec("beyond", "Beyond the paper")
    sec("linearisation", "Linearisation error over C_u", 3)
    sec("cube", "Worst case and closed form over the whole cube", 3)
    sec("files", "Figure numbering, data files and run")

    stages = ["machine", "linkage", "dvm", "worst case", "conventions (7-9)", "Table 1 and pdfs", "linearisation map",
              "cube maps", "statements", "figures E (conventions)", "figures B (beyond)", "page"]
    if not R.tol_api:
        stages = ["machine", "linkage", "dvm", "statements", "page"]
    bar = tqdm(total=len(stages), desc="reproduce", unit="stage", disable=not progress, leave=True)
    clock = [time.perf_counter()]

    def stage(name):
        bar.set_postfix_str(name)

    def done(name):
        now = time.perf_counter()
        R.timings[name] = now - clock[0]
        clock[0] = now
        bar.update(1)

    stage("machine"); R.machine(secs["machine"]); done("machine")
    stage("linkage"); R.linkage((secs["linkage-mean"], secs["linkage-diagonal"], secs["linkage-bars"])); done("linkage")
    stage("dvm"); R.dvm(secs["dvm"]); done("dvm")

    W = T_default = T_best = G = Gf = I7 = I8 = None
    if R.tol_api:
        stage("worst case"); R.worst_case(secs["worst-case"]); W = R.W; done("worst case")
        stage("conventions (7-9)")
        I7 = A.item7_over_a(S)
        I8 = A.item8_over_a(S)
        G = A.item9_grid(S, S.a_values, S.k_sigmas)
        Gf = A.item9_grid(S, S.a_values, S.k_fine)
        R.Gn = A.item9_grid(S, np.array(list(A.named_a(m).values())), S.k_fine)
        done("conventions (7-9)")
        stage("Table 1 and pdfs")
        T_default = A.table1(m, S, A.tolerances("raw", 3.0), f"default: raw parameters, k_sigma = 3, a = {m.a:.2f} mm")
        T_default["short"] = "default: raw, σ = t/3"
        b = Gf["best"]
        mb = pkmsens.Orthoglide(a=b["a"])
        closest_label = f"{b['set']} parameters, k_sigma = {b['k_sigma']:g}, a = {b['a']:.0f} mm"
        T_best = A.table1(mb, S, A.tolerances(b["set"], b["k_sigma"]), f"closest: {closest_label}")
        T_best["short"] = f"closest: {b['set']}, σ = t/{b['k_sigma']:g}, a = {b['a']:.0f} mm"
        R.table1_and_pdfs(secs["pdfs"], secs["table1"], T_default, T_best)
        done("Table 1 and pdfs")
        stage("linearisation map")
        n_lin = int(np.prod(A.slices(m, S.lin_slice_n)[3].shape[:2]))
        with tqdm(total=n_lin, desc="exact vs linear", unit="pose", disable=not progress, leave=False) as b2:
            LM = A.linearisation_map(m, S, b2)
        LS = A.linearisation_scaling(m, S)
        done("linearisation map")
        stage("cube maps"); CM = A.cube_maps(m, mb, S, A.tolerances(b["set"], b["k_sigma"])); done("cube maps")

    stage("statements")
    L, D = R.L, R.D
    gmax = (float(L["global_grid"]["p"].max()), L["grid"][int(np.argmax(L["global_grid"]["p"]))])
    _, Gpts = A.cube_grid(m, S.grid_n)
    dv = m.dvm(Gpts)
    GJ = np.linalg.norm(dv.J, axis=1).mean(axis=0)
    GJt = np.linalg.norm(dv.J_theta, axis=1).mean(axis=0)
    geo_q2 = A.geometry(m, m.Q2)
    wu_q2 = [float(np.dot(w, u)) for w, u in zip(geo_q2["w"], geo_q2["u"])]
    vtf = A.vtf_over_cube(m, S)["at"]
    V = [ST.item1(L), ST.item2(L, gmax, wu_q2, vtf["Q2"]), ST.item3(L, D, W, R.sp, vtf),
         ST.item4(L, GJ, GJt), ST.item5(D), ST.item6(D, I7, m.a)]
    if R.tol_api:
        named = A.named_a(m)
        V += [ST.item7(I7, m.a, named), ST.item8(W, I8, m.a, named), ST.item9(T_default, T_best, G, Gf, R.Gn, named)]
    for v in V:
        R.verdicts[v.item] = v
        secs["statements"].add(v)
    done("statements")

    if R.tol_api:
        stage("figures E (conventions)"); R.conventions_explored(secs["explore"], I7, I8, G, Gf)
        done("figures E (conventions)")
        stage("figures B (beyond)"); R.beyond(secs["linearisation"], secs["cube"], LM, LS, CM, closest_label)
        done("figures B (beyond)")

    # ---- text sections ---------------------------------------------------------------------------
    stage("page")
    t0 = time.perf_counter()
    _summary(secs["summary"], R)
    _conventions(secs["conventions"], R, S)
    _intro_texts(secs, R, S)
    results = _results_json(R, S, L, D, W, T_default, T_best, G, Gf, I7, I8)
    rel_r = out.json("results", results, "All computed results, the statements and verdicts, settings and timings")
    rel_p = out.json("paper_values", _paper_values(), "The paper's values as typed in (not computed)")
    rel_s = out.json("statements", [v.__dict__ for v in V], "The statement checks: paper, evidence, verdict")
    R.timings["page"] = time.perf_counter() - t0
    total = time.perf_counter() - t_start
    R.timings["total"] = total
    _files_section(secs["files"], R, S, total)
    title = "pkmsens: reproduction of 'Sensitivity analysis of the Orthoglide'"
    subtitle = (f"Caro, Wenger, Bennis, Chablat: every figure and table of the paper regenerated by pkmsens "
                f"{pkmsens.__version__}, beside the paper's values and statements. "
                f"{'Quick run (small grids and sample counts): numbers are indicative only. ' if quick else ''}"
                f"Also as Markdown: [report.md](report.md). Data: [data/](data/).")
    html_text = render_html(title, subtitle, R.sections)
    md_text = render_markdown(title, subtitle.replace("Also as Markdown: [report.md](report.md)",
                                                      "Also as HTML: [index.html](index.html)"), R.sections)
    (out.root / "index.html").write_text(html_text, encoding="utf-8")
    (out.root / "report.md").write_text(md_text, encoding="utf-8")
    bar.update(1)
    bar.close()
    # rewrite results.json with the final timing
    results["timings_s"] = R.timings
    (out.root / rel_r).write_text(json.dumps(_jsonable(results), indent=1) + "\n")
    return {"out": str(out.root), "figures": [f.path for f in out.figures], "data": [d for d, _ in out.data],
            "timings": R.timings, "verdicts": {k: v.verdict for k, v in R.verdicts.items()},
            "tolerance_api": R.tol_api, "extra": [rel_p, rel_s]}


def _summary(sec, R):
    rows = []
    for k in sorted(R.verdicts, key=int):
        v = R.verdicts[k]
        rows.append([f"[{k}](#{v.anchor})", v.title, v.verdict, v.headline or (v.evidence[0] if v.evidence else "")])
    sec.p("Each of the paper's statements listed in SPEC 5 is checked by computation below "
          "([statements](#statements)); this table gives the verdict and the key numbers. "
          "Numbers marked *paper* are the paper's, typed in from its text; all other numbers are computed by "
          "pkmsens for this report.")
    sec.add(Table(["item", "statement", "verdict", "ours against the paper"], rows, caption="Verdicts"))
    if not R.tol_api:
        sec.p("**This pkmsens build has no tolerance API (worst_case / probability / monte_carlo): Figs. 23-26, "
              "Table 1, statements 7-9 and the maps beyond the paper are missing.**")


def _conventions(sec, R, S):
    m = R.m
    rows = [
        ["units", "mm and rad inside; degrees only where labelled (deg)"],
        ["machine", f"L = {m.L:g}, d = {m.d:g}, r = {m.r:g} mm (paper); a = {m.a:.2f} mm: start of the stroke that "
                    "covers C_u (SPEC 1; the paper gives no a)"],
        ["diagonal Q1Q2", f"{S.diag_n} points (plus O), s = p_x = p_y = p_z from {m.Q1[0]:g} to {m.Q2[0]:g} mm"],
        ["linkage figure quantities (SPEC 2)", "sensitivity of p_m to q_k: |C_mk|; of p: |C_:k|_2; global of p_m: "
                                              "|C_m,:|_2; global of p: |C|_F"],
        ["mean throughout C_u", f"mean over a uniform {S.grid_n}^3 grid of C_u, bounds included"
                                + (" (the full run uses 21^3)" if S.quick else "")],
        ["mu_k, nu_r (SPEC 3.4)", "mu_k = sqrt(sum_i sum_m J[m, 11i+k]^2); nu_r = arccos((tr Q_r - 1)/2) with the "
                                  "paper's Q_r = Rz Ry Rx of the row norms of J_theta; small-angle form shown dotted"],
        ["tolerances", "0.05 mm on every length parameter, 0.03 deg on every angle parameter (paper)"],
        ["parameter set", "raw: the 60 raw errors of SPEC 3.1 (default); paper: the 33 parameters of J (18 of "
                          "J_theta among them) — the paper does not say which it sampled"],
        ["worst case", "exact max of |J e| over the box |e_k| <= t_k (zonotope vertex), plus the bounds "
                       "sum t_k|J_k| and |sum t_k|J_k||"],
        ["distribution", "normal, sigma = t / k_sigma with k_sigma = 3 by default (the paper gives no sigma); "
                         "explored: k_sigma in {" + ", ".join(f"{k:g}" for k in S.k_sigmas) + "} and a fine grid"],
        ["orientation error", "rotation angle |dtheta| of the platform (linear model: |J_theta e|)"],
        ["probabilities", f"closed form (generalized chi-square CDF of the linear model) and Monte Carlo, "
                          f"{S.mc_n:,} samples per pose, seed {S.seed}, with standard errors"],
        ["explored a", f"{S.a_values.min():.0f} to {S.a_values.max():.0f} mm ({len(S.a_values)} values)"],
        ["closest convention", "minimum over the explored grid of the RMS of the six differences to the paper's "
                               "Table 1"],
        ["figure numbering", "the paper's figures in their order in its source (SPEC 5): 4-7 sensi-*-Cu, 8-10 "
                             "influence-vardim-*, 11 influence_pxpypzp, 12-13 rob-iso-*, 14-15 rob-Q2-*, 21 "
                             "deltar-vardim-varang, 22 deltatheta-vardim-varang, 23 calcul-deltap-deltatheta, "
                             "24-26 distr-Q1/iso/Q2; E: conventions explored, B: beyond the paper"],
    ]
    sec.add(Table(["what", "convention used here"], rows, caption="Conventions of this report"))


def _intro_texts(secs, R, S):
    secs["linkage"].blocks.insert(0, ("p",
        "C = -A^-1 B (SPEC 2), 3 x 18, columns (a, h, k, rho, L, r) per leg; all parameters are lengths, so every "
        "coefficient is in mm/mm. The paper does not define the plotted quantities; we plot the magnitudes |C_mk|, "
        "|C_:k|_2 and the norms of SPEC 2 (signed values are in the CSV files)."))
    secs["dvm"].blocks.insert(0, ("p",
        "delta p = J eps_q (3 x 33) and delta theta = J_theta eps_theta (3 x 18) from the closed forms of SPEC 3.3; "
        "mu_k and nu_r combine the three legs (SPEC 3.4). Paper Figs. 16-20 are sketches of the vector chains used in "
        "the derivation, not results: they are not regenerated; the library implements those chains (and checks "
        "them against the exact model)."))
    secs["tolerance"].blocks.insert(0, ("p",
        "Tolerances 0.05 mm on lengths and 0.03 deg on angles (paper). Worst case: exact, no sampling. "
        "Probabilities: normal errors on the linear model, closed form and Monte Carlo."))
    secs["table1"].blocks.insert(0, ("p", "Two conventions side by side: the **default** (raw parameters, sigma = t/3, default a) and the "
                     "**closest** to the paper's six numbers among those explored "
                     "([section on conventions](#explore)). The paper's numbers are its own Monte Carlo estimates "
                     "from about 3000 samples (binomial SE 0.003-0.008)."))
    secs["explore"].blocks.insert(0, ("p",
        "The paper does not state sigma, a or the sampled parameter set. Items 7-9 depend on them: item 7 and the "
        "position parts of items 8 and 9 on a (the lever arm rho_i of the guide angles), items 8 and 9 on the "
        "parameter set, item 9 on sigma. The figures below show how our numbers move; the closest convention is the "
        "minimum RMS distance to the paper's Table 1 over the explored grid."))
    secs["beyond"].blocks.insert(0, ("p", "Results the paper does not show: how good its linear model is, and the "
                                         "tolerance results over the whole workspace rather than its diagonal."))


def _files_section(sec, R, S, total):
    rows = []
    for num, (label, cap) in paper.FIGURES.items():
        figs = [f for f in R.out.figures if f.number == num or (num in ("24", "25", "26") and f.number.startswith(num))]
        links = ", ".join(f"[{f.path}]({f.path})" for f in figs) or "not regenerated (derivation sketches)"
        rows.append([num, label, cap, links])
    sec.add(Table(["report no.", "label in the paper's source", "paper caption", "PNG"], rows,
                  caption="Figure numbering: report number -> the paper's figure"))
    sec.add(Table(["file", "content"], [[f"[{d}]({d})", w] for d, w in R.out.data],
                  caption="Data files (CSV with '#' comment lines giving units, JSON)"))
    rows = [["command", f"pkmsens reproduce --out DIR{' --quick' if S.quick else ''} --seed {S.seed} --threads "
                        f"{S.threads}"],
            ["pkmsens", pkmsens.__version__], ["python, numpy", f"{platform.python_version()}, {np.__version__}"],
            ["machine", f"{platform.machine()}, {platform.system()}"]]
    rows += [[f"time: {k}", f"{v:.2f} s"] for k, v in R.timings.items() if k != "total"]
    rows.append(["time: total (before writing the page)", f"{total:.2f} s"])
    sec.add(Table(["run", ""], rows, caption="Run"))


def _paper_values():
    keys = [k for k in dir(paper) if k.isupper()]
    return {k: getattr(paper, k) for k in keys}


def _results_json(R, S, L, D, W, T_default, T_best, G, Gf, I7, I8):
    LK = list(pkmsens.LINKAGE_PARAMETERS)
    res = {"settings": {k: v for k, v in S.__dict__.items()}, "machine": R.results.get("machine"),
           "linkage": {"mean_abs": dict(zip(["px", "py", "pz"], [dict(zip(LK, r)) for r in L["mean_abs"]])),
                       "mean_norm": dict(zip(LK, L["mean_norm"])),
                       "C_O": L["at"]["O"], "C_Q2": L["at"]["Q2"], "C_Q1": L["at"]["Q1"]},
           "dvm": {k: {"mu": dict(zip(A.MU_NAMES, D["at"][k]["mu"])), "nu": dict(zip(A.NU_NAMES, D["at"][k]["nu"]))}
                   for k in A.POSES},
           "verdicts": {k: {"verdict": v.verdict, "title": v.title, "evidence": v.evidence}
                        for k, v in R.verdicts.items()},
           "timings_s": R.timings}
    if W is not None:
        res["worst_case_Q2"] = {ps: {"position_mm": W[ps]["position"][-1],
                                     "orientation_deg": np.degrees(W[ps]["orientation"][-1]),
                                     "position_bounds_mm": W[ps]["position_bounds"][-1],
                                     "orientation_bounds_deg": np.degrees(W[ps]["orientation_bounds"][-1])}
                                for ps in ("raw", "paper")}
        res["table1"] = {T["label"]: {k: {kk: T["poses"][k][kk] for kk in
                                          ("mc_p_position", "mc_se_position", "cf_p_position", "mc_p_orientation",
                                           "mc_se_orientation", "cf_p_orientation", "n", "n_failed", "mean", "std")}
                                      for k in A.POSES} for T in (T_default, T_best)}
        res["closest_convention"] = G["best"]
        res["closest_convention_fine"] = Gf["best"]
        res["item7_at_default_a"] = {k: float(np.interp(R.m.a, I7["a"], I7[k]))
                                     for k in ("mu_1deg", "one_leg_linear", "one_leg_exact", "three_legs_exact")}
    res.update({k: v for k, v in R.results.items() if k != "machine"})
    return res


def main(args) -> int:
    out = pathlib.Path(getattr(args, "out", "report"))
    progress = not getattr(args, "no_progress", False)
    try:
        summary = build(out, quick=bool(getattr(args, "quick", False)), seed=int(getattr(args, "seed", 0)),
                        threads=int(getattr(args, "threads", 0)), progress=progress)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    t = summary["timings"]["total"]
    v = summary["verdicts"]
    print(f"report written to {out / 'index.html'} and {out / 'report.md'}: {len(summary['figures'])} figures, "
          f"{len(summary['data'])} data files, {t:.1f} s")
    print("statements: " + ", ".join(f"{k} {v[k]}" for k in sorted(v, key=int)))
    if not summary["tolerance_api"]:
        print("error: this pkmsens build has no tolerance API (Orthoglide.worst_case / probability / monte_carlo); "
              "figures 23-26, Table 1 and statements 7-9 are missing", file=sys.stderr)
        return 2
    return 0
