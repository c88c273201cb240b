"""The designer's report of ``pkmsens design-report``: the requirement, the allocated tolerances, their
cost against uniform scaling, the contributions at the worst pose, maps of the probability over the
workspace and the exact-model Monte Carlo check (HTML + Markdown page, PNG figures, JSON data)."""

from __future__ import annotations

import json
import math
import pathlib

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .._files import OutputError, OutputFolder  # noqa: E402
from .._error_map import _std_factor, describe_distribution  # noqa: E402
from .._synthesis import exact_samples  # noqa: E402
from .._tolerance import Tolerances  # noqa: E402
from .output import _describe, jsonable  # noqa: E402
from .page import Figure, Section, Table, render_html, render_markdown  # noqa: E402
from .tables import allocation_table  # noqa: E402

DPI = 110


_dpi = {"value": DPI}


def _save(fig, path):
    fig.savefig(path, dpi=_dpi["value"], bbox_inches="tight")
    plt.close(fig)


def _slices(m, n):
    """Three horizontal slices of the workspace: (label, X, Y, Z grid (n, n, 3), inside mask)."""
    ws = m.workspace_info
    lo, hi = np.array(ws["lo"], float), np.array(ws["hi"], float)
    out = []
    for label, z in (("bottom", lo[2]), ("middle", 0.5 * (lo[2] + hi[2])), ("top", hi[2])):
        x, y = np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n)
        X, Y = np.meshgrid(x, y, indexing="xy")
        P = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, z)])
        out.append((f"{label}, z = {z:g} mm", X, Y, P, m.contains(P)))
    return out


def build(m, a, out, map_n: int = 41, force: bool = False, dpi: int = DPI) -> dict:
    """Writes the report of the allocation `a` of machine `m` into the folder `out` under the
    output policy (pkmsens._files.OutputFolder: built beside `out`, moved into place; an existing
    `out` that pkmsens did not write is refused, or with `force` moved aside); returns the data."""
    _dpi["value"] = int(dpi)  # the figures' resolution (the command's --quick: 50)
    folder = out if isinstance(out, OutputFolder) else OutputFolder(out, command="design-report", force=force)
    root = folder.open()
    try:
        data = _write(m, a, root, map_n)
        folder.commit({"machine": m.name})
    except BaseException:
        folder.discard()
        raise
    return data


def _uniform_what_if(m, a, pose, n: int = 100_000) -> dict:
    """P and the largest sampled errors at `pose` if the parts are spread uniformly over their tolerances
    (exact model, numpy draws), and the exact worst case over the tolerance box (linear model)."""
    req = a.requirement
    t = np.asarray(a.tolerances.values, float)
    X = exact_samples(m, pose, t, "uniform", 3.0, 0.0, n, 7, a.tolerances.parameters)
    dpn, dtn = np.linalg.norm(X[:, :3], axis=1), np.linalg.norm(X[:, 3:], axis=1)
    wc = m.worst_case(pose, a.tolerances)
    out = {"n": int(len(X)), "worst_case_position": float(wc.position), "worst_case_orientation": float(wc.orientation)}
    if req["position"] is not None:
        out["p_position"] = float(np.mean(dpn <= req["position"]))
    if req["orientation"] is not None:
        out["p_orientation"] = float(np.mean(dtn <= req["orientation"]))
    if req["position"] is not None and req["orientation"] is not None:
        out["p_joint"] = float(np.mean((dpn <= req["position"]) & (dtn <= req["orientation"])))
    return out


def _write(m, a, out: pathlib.Path, map_n: int) -> dict:
    """The files of the report, into the (new, empty) folder `out`."""
    req = a.requirement
    eps_p, eps_o, prob = req["position"], req["orientation"], req["probability"]
    joint = bool(req.get("joint"))
    dist = describe_distribution(
        req.get("distribution", a.tolerances.distribution),
        req.get("k_sigma", a.tolerances.k_sigma),
        req.get("shift") or 0.0,
    )
    if prob is None:
        kind = "worst case over the tolerance box"
    else:
        both = eps_p is not None and eps_o is not None
        how = " (joint: both met together)" if joint else (" (each met separately)" if both else "")
        kind = f"probability >= {prob:g}{how}, errors {dist}"
    cm = a.cost_model or {}
    cost_text = f"{cm.get('model', '?')}, {cm.get('formula', '')}" + "".join(
        f", {k} = {cm[k]}" for k in ("a", "b", "k", "c") if k in cm
    )
    sections = []

    s = Section("requirement", "Requirement")
    parts = ([f"|dp| <= {eps_p:g} mm"] if eps_p is not None else []) + (
        [f"|dtheta| <= {math.degrees(eps_o):g} deg"] if eps_o is not None else []
    )
    items = [
        f"machine: `{m!r}`",
        f"requirement: {' and '.join(parts)}, {kind}",
        f"where: every pose of the declared workspace ({m.workspace_info['type']}), a grid plus a local search "
        f"for the worst pose ({a.evaluated_poses} poses evaluated, {a.iterations} iterations)",
        f"cost: {cost_text} (docs/math.md#cost-model; every parameter costs 1 at its reference)",
    ]
    if req.get("errors") and req["errors"] != "independent":
        items.append(f"errors: {req['errors']}")
    s.items(items)
    sections.append(s)

    # allocated tolerances
    rows = allocation_table(a)
    s = Section("tolerances", "Allocated tolerances")
    s.p(
        "One tolerance per group, against uniform scaling of the reference tolerances that meets the same "
        f"requirement (errors {dist})."
    )
    s.add(
        Table(
            ["group", "allocated", "uniform scaling", "unit", "allocated / uniform"],
            [[g, f"{x:.4g}", f"{b:.4g}", u, f"{x / b:.3f}"] for g, u, x, b in rows],
            caption="Tolerances per group",
            number="1",
            data=["design.json"],
        )
    )
    sections.append(s)

    # the drawing-ready specification
    spec = None
    if a.tolerances.parameters == "raw" and a.machine is not None:
        spec = a.specification(rounding="R10", verify=False)
        s = Section("specification", "Specification for the drawing")
        s.p(
            "Every raw error with its physical name, the feature it tolerances and its datum, rounded down to "
            "Renard R10 preferred numbers (labels follow the physical part: dLp / dLn are the bars on the + / - "
            "side, whatever the leg frame). Tolerances at their upper bound do not bind: free (>= bound). "
            f"Errors {dist}. Also in specification.csv and specification.json."
        )
        s.add(
            Table(
                ["label", "physical", "name", "datum", "tolerance", "unit", "status"],
                [
                    [
                        r["label"],
                        r["physical"],
                        r["name"],
                        r["datum"],
                        f"{r['display']:.3g}",
                        r["display_unit"],
                        r["status"],
                    ]
                    for r in spec.rows
                ],
                caption="Specification (R10)",
                number="2",
                data=["specification.csv", "specification.json"],
            )
        )
        # the legend of one leg, drawn from the machine's geometry (a leg whose frame is turned, if any)
        from .._features import turned_legs
        from .leg_figure import draw_leg

        leg = (turned_legs(m._machine_name) or (1,))[0]
        fig = draw_leg(m, leg)
        _save(fig, out / "leg_legend.png")
        plt.close(fig)
        s.add(
            Figure(
                "0",
                "leg_legend.png",
                f"Legend: leg {leg} and its raw errors",
                f"Leg {leg} drawn from the machine's geometry (leg frame, a0, c0, the bars at the workspace centre), "
                "every raw error where it acts as raw label = physical label, with the names, features and datums "
                "of the specification table.",
            )
        )
        sections.append(s)

    # cost
    s = Section("cost", "Cost against uniform scaling")
    s.p(
        f"Total cost **{a.cost:.3f}** against **{a.baseline.cost:.3f}** for uniform scaling (factor "
        f"{a.baseline.factor:.4f} of the reference): ratio **{a.cost_ratio:.3f}** (cost model: {cost_text})."
    )
    names = [r[0] for r in rows]
    if a.cost_terms:
        ca, cb = (np.asarray(x) for x in a.cost_terms)
        labels = list(a.tolerances.labels)
        per_group = [
            (
                sum(ca[labels.index(lab)] for lab in a.group_members[g]),
                sum(cb[labels.index(lab)] for lab in a.group_members[g]),
            )
            for g in names
        ]
        fig, ax = plt.subplots(figsize=(9, 3.8))
        xs = np.arange(len(names))
        ax.bar(xs - 0.2, [c[1] for c in per_group], 0.4, label=f"uniform scaling ({a.baseline.cost:.1f})", color="0.6")
        ax.bar(xs + 0.2, [c[0] for c in per_group], 0.4, label=f"allocated ({a.cost:.1f})", color="C0")
        ax.set_xticks(xs, names, rotation=60, ha="right")
        ax.set_ylabel(f"cost ({cm.get('model', '')})")
        ax.legend()
        _save(fig, out / "cost.png")
        s.add(
            Figure(
                "1",
                "cost.png",
                "Cost per group",
                f"Cost of each group ({cm.get('model', '')} model: {cm.get('formula', '')}), allocated against "
                "uniform scaling.",
            )
        )
    else:
        s.p("The cost is a user function: no per-group split.")
    sections.append(s)

    # contributions at the worst pose, for every measure of the requirement
    worst = a.active_poses[0] if len(a.active_poses) else m.worst_pose(a.tolerances).pose
    c = m.contributions(worst, a.tolerances)
    measures = [mm for mm, e in (("position", eps_p), ("orientation", eps_o)) if e is not None]
    s = Section("contributions", "Contributions at the worst pose")
    s.p(
        f"At the binding pose ({', '.join(f'{x:.2f}' for x in worst)}) mm: share of the variance of "
        + " and of ".join("|dp|" if mm == "position" else "|dtheta|" for mm in measures)
        + " per raw parameter (t_k² |J_:k|² / sum), the twelve largest."
    )
    fig, axes = plt.subplots(1, len(measures), figsize=(8 * len(measures), 3.8), squeeze=False)
    for ax, mm in zip(axes[0], measures):
        top = c.ranking(measure=mm, top=12)
        ax.barh([lab for lab, _ in top][::-1], [100 * val for _, val in top][::-1], color="C1")
        ax.set_xlabel(f"share of the variance of {'dp' if mm == 'position' else 'dtheta'} (%)")
    _save(fig, out / "contributions.png")
    s.add(Figure("2", "contributions.png", "Contributions at the worst pose", "Variance shares, allocated tolerances."))
    table_rows = []
    for mm in measures:
        wc_vals = c.worst_case_position if mm == "position" else c.worst_case_orientation
        for lab, val in c.ranking(measure=mm, top=8):
            w = wc_vals[c.labels.index(lab)]
            table_rows.append(
                [mm, lab, f"{100 * val:.2f} %", f"{w:.3g} mm" if mm == "position" else f"{math.degrees(w):.3g} deg"]
            )
    s.add(
        Table(
            ["measure", "parameter", "variance share", "worst-case contribution"],
            table_rows,
            caption="Largest contributions",
            number="3",
        )
    )
    sections.append(s)

    # maps: one row per measure (and the joint), one colour scale per slice
    s = Section("maps", "Probability over the workspace")
    rows_m = list(measures) + (["joint"] if joint else [])
    fig, axes = plt.subplots(len(rows_m), 3, figsize=(14, 4.3 * len(rows_m)), constrained_layout=True, squeeze=False)
    maps = {}
    closed = a.tolerances.distribution == "normal" and not req.get("shift")
    for r_i, what in enumerate(rows_m):
        for ax, (label, X, Y, P, inside) in zip(axes[r_i], _slices(m, map_n)):
            val = np.full(len(P), np.nan)
            if prob is not None:
                tol_n = a.tolerances if closed else _surrogate(a)
                if what == "joint":
                    val[inside] = m.probability(P[inside], tol_n, eps_p, eps_o, joint=True)
                    title = "P(both)"
                else:
                    pp, po = m.probability(
                        P[inside],
                        tol_n,
                        position=eps_p if what == "position" else None,
                        orientation=eps_o if what == "orientation" else None,
                    )
                    val[inside] = pp if what == "position" else po
                    title = (
                        f"P(|dp| <= {eps_p:g} mm)"
                        if what == "position"
                        else f"P(|dtheta| <= {math.degrees(eps_o):g} deg)"
                    )
            else:
                wc = m.worst_case(P[inside], a.tolerances)
                val[inside] = wc.position if what == "position" else np.degrees(wc.orientation)
                title = "worst-case |dp| (mm)" if what == "position" else "worst-case |dtheta| (deg)"
            V = val.reshape(X.shape)
            im = ax.pcolormesh(X, Y, V, shading="auto", cmap="viridis")
            cb = fig.colorbar(im, ax=ax, label=title, shrink=0.85)  # one colour scale per slice
            cb.formatter.set_useOffset(False)
            cb.update_ticks()
            ax.set_title(f"{what}: {label}")
            ax.set_xlabel("x (mm)")
            ax.set_ylabel("y (mm)")
            ax.set_aspect("equal")
            key = label if what == "position" else f"{what}: {label}"
            maps[key] = {"min": float(np.nanmin(V)), "max": float(np.nanmax(V))}
    _save(fig, out / "maps.png")
    s.add(
        Figure(
            "3",
            "maps.png",
            "The requirement over the workspace",
            (
                ""
                if closed or prob is None
                else "Normal surrogate of the same variances (the exact distribution is checked by Monte Carlo below). "
            )
            + "Each slice has its own colour scale ("
            + ", ".join(f"{k}: {v['min']:.5g} to {v['max']:.5g}" for k, v in maps.items())
            + ").",
        )
    )
    sections.append(s)

    # Monte Carlo check
    ch = a.check
    s = Section("check", "Monte Carlo check on the exact model")
    s.p(
        f"{ch.n} samples per pose on the {ch.model} model (errors {dist}); the requirement "
        f"{'holds' if ch.holds else 'does NOT hold'} "
        + ("within three standard errors." if prob is not None else "(no sample above 1.01 eps).")
        + (f" {ch.note}." if ch.note else "")
    )
    head = ["pose (mm)"]
    if eps_p is not None:
        head += ["P(|dp| <= eps)", "se", "max |dp| (mm)"]
    if eps_o is not None:
        head += ["P(|dtheta| <= eps)", "se", "max |dtheta| (deg)"]
    if len(ch.p_joint):
        head += ["P(both)", "se"]
    body = []
    for j, pose in enumerate(ch.poses):
        row = [", ".join(f"{x:.2f}" for x in pose)]
        if eps_p is not None:
            row += [f"{ch.p_position[j]:.5f}", f"{ch.se_position[j]:.5f}", f"{ch.max_position[j]:.4g}"]
        if eps_o is not None:
            row += [
                f"{ch.p_orientation[j]:.5f}",
                f"{ch.se_orientation[j]:.5f}",
                f"{math.degrees(ch.max_orientation[j]):.4g}",
            ]
        if len(ch.p_joint):
            row += [f"{ch.p_joint[j]:.5f}", f"{ch.se_joint[j]:.5f}"]
        body.append(row)
    s.add(Table(head, body, caption="Binding poses", number="4"))
    lines = []
    if a.joint_probability is not None and not joint:
        lines.append(
            f"Joint probability (both met) at the binding poses, closed form: {np.min(a.joint_probability):.5f} "
            "(the requirement was separate)"
        )
    wi = _uniform_what_if(m, a, worst)
    what_if = f"What if the parts are uniform within tolerance (at the binding pose, {wi['n']} exact-model samples): "
    bits = []
    if "p_position" in wi:
        bits.append(f"P(|dp| <= {eps_p:g} mm) = {wi['p_position']:.4f}")
    if "p_orientation" in wi:
        bits.append(f"P(|dtheta| <= {math.degrees(eps_o):g} deg) = {wi['p_orientation']:.4f}")
    if "p_joint" in wi:
        bits.append(f"P(both) = {wi['p_joint']:.4f}")
    bits.append(
        f"worst case over the tolerance box |dp| <= {wi['worst_case_position']:.4g} mm, |dtheta| <= "
        f"{math.degrees(wi['worst_case_orientation']):.4g} deg"
    )
    lines.append(what_if + ", ".join(bits))
    s.items(lines)
    sections.append(s)

    data = {
        "machine": m.name,
        "dimensions": m.dimensions,
        "requirement": req,
        "distribution": dist,
        "cost_model": cm,
        "groups": a.groups,
        "baseline": {
            "factor": a.baseline.factor,
            "cost": a.baseline.cost,
            "tolerances": list(map(float, a.baseline.tolerances.values)),
        },
        "cost": a.cost,
        "cost_ratio": a.cost_ratio,
        "iterations": a.iterations,
        "units": {"tolerances": "mm and rad", "thresholds": "mm and rad"},
        "tolerances": dict(zip(a.tolerances.labels, map(float, a.tolerances.values))),
        "active_poses": a.active_poses.tolist(),
        "joint_probability": None if a.joint_probability is None else list(map(float, a.joint_probability)),
        "check": {
            "holds": ch.holds,
            "n": ch.n,
            "p_position": ch.p_position.tolist(),
            "se_position": ch.se_position.tolist(),
            "p_orientation": ch.p_orientation.tolist(),
            "se_orientation": ch.se_orientation.tolist(),
            "p_joint": ch.p_joint.tolist(),
            "se_joint": ch.se_joint.tolist(),
        },
        "uniform_what_if": wi,
        "maps": maps,
    }
    (out / "design.json").write_text(json.dumps(jsonable(data), indent=2, allow_nan=False), encoding="utf-8")
    if spec is not None:
        (out / "specification.csv").write_text(spec.to_csv(), encoding="utf-8")
        (out / "specification.json").write_text(spec.to_json(), encoding="utf-8")
    title = f"Tolerance design of the {m.name}"
    subtitle = f"pkmsens design-report: {' and '.join(parts)}, {kind}, over the workspace."
    markdown = render_markdown(title, subtitle, sections)
    (out / "index.md").write_text(markdown, encoding="utf-8")
    (out / "index.html").write_text(render_html(title, markdown), encoding="utf-8")
    return data


def _surrogate(a):
    """Normal tolerances with the same variances as the allocation's errors (for the maps)."""
    r = a.requirement
    c = _std_factor(a.tolerances.distribution, a.tolerances.k_sigma)
    shift = r.get("shift") or 0.0
    k_eff = 1.0 / math.sqrt(c * c + shift * shift)
    return Tolerances(
        values=a.tolerances.values, distribution="normal", k_sigma=k_eff, parameters=a.tolerances.parameters
    )


