"""Machine and workspace (paper Figs. 1-3)."""

from __future__ import annotations

from .. import analysis as A
from .. import checks
from .. import plotting as F
from ..context import Context, f4
from ..page import Table

ID, TITLE = "machine", "Machine and workspace (paper Figs. 1-3)"


def build(ctx: Context) -> None:
    m, S = ctx.m, ctx.S
    sec = ctx.sec(ID)
    lo, hi = m.workspace
    rmin, rmax = A.stroke(m)
    vt = A.vtf_over_cube(m, S)
    ctx.data["vtf"] = vt
    ctx.results["machine"] = {
        "dimensions": m.dimensions,
        "workspace": [lo, hi],
        "rho_range": [rmin, rmax],
        "vtf_min": vt["min"],
        "vtf_max": vt["max"],
        "vtf_at": vt["at"],
        "points": {k: m.points[k] for k in A.POSES},
    }
    geoms = [A.geometry(m, m.O), A.geometry(m, m.Q2)]
    cols = {"leg": [], "point": [], "pose": [], "x": [], "y": [], "z": []}
    for pose_name, g in zip(("O", "Q2"), geoms):
        for i in range(3):
            for name, pt in (
                ("A", g["A"][i]),
                ("B", g["B"][i]),
                ("B1", g["Bj"][i][0]),
                ("B2", g["Bj"][i][1]),
                ("C", g["C"][i]),
                ("C1", g["Cj"][i][0]),
                ("C2", g["Cj"][i][1]),
            ):
                cols["leg"].append(i + 1)
                cols["point"].append(name)
                cols["pose"].append(pose_name)
                for c, v in zip("xyz", pt):
                    cols[c].append(v)
    rel = ctx.out.csv(
        "fig01-03_machine_points",
        cols,
        "Nominal points of the three legs (mm, base frame) at O and Q2\n"
        "point: A guide origin, B slider, B1/B2 and C1/C2 parallelogram corners, C platform joint",
    )
    ours = (
        f"a = {m.a:.2f} mm (not in the paper: start of the stroke), rho_i in [{rmin:.2f}, {rmax:.2f}] mm over "
        f"C_u. Velocity transmission factors over the {S.grid_n}^3 grid: {vt['min']:.4f} to {vt['max']:.4f} "
        f"(paper: bounded between 1/2 and 2); at Q1 {', '.join(f4(v) for v in vt['at']['Q1'])}, at O "
        f"{', '.join(f4(v) for v in vt['at']['O'])}, at Q2 {', '.join(f4(v) for v in vt['at']['Q2'])}."
    )
    paths = ctx.figure(sec, "1-3", ours, [rel])
    ctx.data["label_overlaps"] = F.machine_3d(
        paths, geoms, ["platform at O (isotropic)", "platform at Q2"], lo, hi, {k: m.points[k] for k in A.POSES}
    )
    sec.add(
        Table(
            ["quantity", "value", "source"],
            [
                ["L, d, r (mm)", f"{m.L:g}, {m.d:g}, {m.r:g}", "paper (prototype)"],
                ["a = |OA_i| (mm)", f"{m.a:.2f}", "not in the paper; default r + L + 73.21 (start of the stroke)"],
                ["C_u", f"[{lo[0]:g}, {hi[0]:g}]^3 mm", "paper"],
                ["Q1, O, Q2", ", ".join(checks.fmt_pose(m.points[k]) for k in A.POSES), "paper"],
                [
                    "rho_i over C_u (mm)",
                    f"{rmin:.2f} .. {rmax:.2f}",
                    "ours (exact: convexity of rho_i, docs/math.md#stroke)",
                ],
                [
                    "velocity transmission factors over C_u",
                    f"{vt['min']:.4f} .. {vt['max']:.4f}",
                    f"ours, sampled on a {ctx.S.grid_n}^3 grid (paper: within [1/2, 2])",
                ],
            ],
            caption="Machine data",
        )
    )
