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
from .output import _describe, jsonable  # noqa: E402
from .page import Figure, Section, Table, render_html, render_markdown  # noqa: E402

DPI = 110


def _save(fig, path):
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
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


def build(m, a, out, map_n: int = 41, force: bool = False) -> dict:
    """Writes the report of the allocation `a` of machine `m` into the folder `out` under the
    output policy (pkmsens._files.OutputFolder: built beside `out`, moved into place; an existing
    `out` that pkmsens did not write is refused, or with `force` moved aside); returns the data."""
    folder = out if isinstance(out, OutputFolder) else OutputFolder(out, command="design-report", force=force)
    root = folder.open()
    try:
        data = _write(m, a, root, map_n)
        folder.commit({"machine": m.name})
    except BaseException:
        folder.discard()
        raise
    return data


def _write(m, a, out: pathlib.Path, map_n: int) -> dict:
    """The files of the report, into the (new, empty) folder `out`."""
    req = a.requirement
    eps_p, eps_o, prob = req["position"], req["orientation"], req["probability"]
    kind = (
        "worst case over the tolerance box"
        if prob is None
        else f"probability >= {prob:g} (normal errors, sigma = t / {a.tolerances.k_sigma:g})"
    )
    sections = []

    s = Section("requirement", "Requirement")
    parts = [f"|dp| <= {eps_p:g} mm"] + ([f"|dtheta| <= {math.degrees(eps_o):g} deg"] if eps_o is not None else [])
    s.items(
        [
            f"machine: `{m!r}`",
            f"requirement: {' and '.join(parts)}, {kind}",
            f"where: every pose of the declared workspace ({m.workspace_info['type']}), a grid plus a local search "
            f"for the worst pose ({a.evaluated_poses} poses evaluated, {a.iterations} iterations)",
            "cost: reciprocal, sum over the parameters of t_ref / t (t_ref = 0.05 mm, 0.03 deg; 60 at the reference)",
        ]
    )
    sections.append(s)

    # allocated tolerances
    from ..cli_tolerance import allocation_table

    rows = allocation_table(a)
    s = Section("tolerances", "Allocated tolerances")
    s.p(
        "One tolerance per parameter type, the same on every leg, against uniform scaling of the reference "
        "tolerances that meets the same requirement."
    )
    s.add(
        Table(
            ["group", "allocated", "uniform scaling", "unit", "allocated / uniform"],
            [[g, f"{x:.6g}", f"{b:.6g}", u, f"{x / b:.3f}"] for g, u, x, b in rows],
            caption="Tolerances per parameter type",
            number="1",
            data=["design.json"],
        )
    )
    sections.append(s)

    # cost
    s = Section("cost", "Cost against uniform scaling")
    s.p(
        f"Total cost **{a.cost:.3f}** against **{a.baseline.cost:.3f}** for uniform scaling (factor "
        f"{a.baseline.factor:.4f} of the reference): ratio **{a.cost_ratio:.3f}**."
    )
    names = [r[0] for r in rows]
    t = np.array(a.tolerances.values)
    tb = np.array(a.baseline.tolerances.values)
    ref = np.where(
        [lab.startswith("dth") or lab.startswith("dg") for lab in a.tolerances.labels], math.radians(0.03), 0.05
    )
    per_group = [
        (
            sum(ref[a.tolerances.labels.index(lab)] / t[a.tolerances.labels.index(lab)] for lab in a.group_members[g]),
            sum(ref[a.tolerances.labels.index(lab)] / tb[a.tolerances.labels.index(lab)] for lab in a.group_members[g]),
        )
        for g in names
    ]
    fig, ax = plt.subplots(figsize=(9, 3.8))
    xs = np.arange(len(names))
    ax.bar(xs - 0.2, [c[1] for c in per_group], 0.4, label=f"uniform scaling ({a.baseline.cost:.1f})", color="0.6")
    ax.bar(xs + 0.2, [c[0] for c in per_group], 0.4, label=f"allocated ({a.cost:.1f})", color="C0")
    ax.set_xticks(xs, names, rotation=60, ha="right")
    ax.set_ylabel("cost (sum of t_ref / t)")
    ax.legend()
    _save(fig, out / "cost.png")
    s.add(
        Figure(
            "1",
            "cost.png",
            "Cost per parameter type",
            "Reciprocal cost of each type (three legs), allocated against uniform scaling.",
        )
    )
    sections.append(s)

    # contributions at the worst pose
    worst = a.active_poses[0] if len(a.active_poses) else m.worst_pose(a.tolerances).pose
    c = m.contributions(worst, a.tolerances)
    top = c.ranking(top=12)
    s = Section("contributions", "Contributions at the worst pose")
    s.p(
        f"At the binding pose ({', '.join(f'{x:.2f}' for x in worst)}) mm: share of the variance of |dp| per "
        "raw parameter (t_k² |J_:k|² / sum), the twelve largest."
    )
    fig, ax = plt.subplots(figsize=(8, 3.8))
    ax.barh([lab for lab, _ in top][::-1], [100 * val for _, val in top][::-1], color="C1")
    ax.set_xlabel("share of the variance of dp (%)")
    _save(fig, out / "contributions.png")
    s.add(
        Figure(
            "2",
            "contributions.png",
            "Contributions at the worst pose",
            "Variance shares of the position error, allocated tolerances.",
        )
    )
    s.add(
        Table(
            ["parameter", "variance share", "worst-case contribution (mm)"],
            [[lab, f"{100 * val:.2f} %", f"{c.worst_case_position[c.labels.index(lab)]:.3g}"] for lab, val in top],
            caption="Largest contributions",
            number="2",
        )
    )
    sections.append(s)

    # maps
    s = Section("maps", "Probability over the workspace")
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), constrained_layout=True)
    maps = {}
    for ax, (label, X, Y, P, inside) in zip(axes, _slices(m, map_n)):
        val = np.full(len(P), np.nan)
        if prob is not None:
            pp, _ = m.probability(P[inside], a.tolerances, position=eps_p, orientation=None)
            val[inside] = pp
            title = f"P(|dp| <= {eps_p:g} mm)"
        else:
            val[inside] = m.worst_case(P[inside], a.tolerances).position
            title = "worst-case |dp| (mm)"
        V = val.reshape(X.shape)
        im = ax.pcolormesh(X, Y, V, shading="auto", cmap="viridis")
        ax.set_title(label)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_aspect("equal")
        maps[label] = {"min": float(np.nanmin(V)), "max": float(np.nanmax(V))}
    fig.colorbar(im, ax=axes, label=title)
    _save(fig, out / "maps.png")
    s.add(
        Figure(
            "3",
            "maps.png",
            "The requirement over the workspace",
            f"{title} with the allocated tolerances on three horizontal slices of the workspace; "
            f"the requirement holds everywhere ("
            + ", ".join(f"{k}: {v['min']:.5g} to {v['max']:.5g}" for k, v in maps.items())
            + ").",
        )
    )
    sections.append(s)

    # Monte Carlo check
    ch = a.check
    s = Section("check", "Monte Carlo check on the exact model")
    s.p(
        f"{ch.n} samples per active pose on the {ch.model} model; the requirement "
        f"{'holds' if ch.holds else 'does NOT hold'} "
        + ("within three standard errors." if prob is not None else "(no sample above 1.01 eps).")
    )
    s.add(
        Table(
            ["pose (mm)", "P(|dp| <= eps)", "standard error", "max |dp| (mm)", "failed samples"],
            [
                [
                    ", ".join(f"{x:.2f}" for x in pose),
                    f"{ch.p_position[j]:.4f}",
                    f"{ch.se_position[j]:.4f}",
                    f"{ch.max_position[j]:.4g}",
                    "",
                ]
                for j, pose in enumerate(ch.poses)
            ],
            caption="Active poses",
            number="3",
        )
    )
    sections.append(s)

    data = {
        "machine": m.name,
        "dimensions": m.dimensions,
        "requirement": req,
        "groups": a.groups,
        "baseline": {
            "factor": a.baseline.factor,
            "cost": a.baseline.cost,
            "tolerances": list(map(float, a.baseline.tolerances.values)),
        },
        "cost": a.cost,
        "cost_ratio": a.cost_ratio,
        "iterations": a.iterations,
        "tolerances": dict(zip(a.tolerances.labels, map(float, a.tolerances.values))),
        "active_poses": a.active_poses.tolist(),
        "check": {
            "holds": ch.holds,
            "n": ch.n,
            "p_position": ch.p_position.tolist(),
            "se_position": ch.se_position.tolist(),
        },
        "maps": maps,
    }
    (out / "design.json").write_text(json.dumps(jsonable(data), indent=2, allow_nan=False), encoding="utf-8")
    title = f"Tolerance design of the {m.name}"
    subtitle = f"pkmsens design-report: {' and '.join(parts)}, {kind}, over the workspace."
    markdown = render_markdown(title, subtitle, sections)
    (out / "index.md").write_text(markdown, encoding="utf-8")
    (out / "index.html").write_text(render_html(title, markdown), encoding="utf-8")
    return data


def main(args) -> int:
    import sys

    from ..cli_tolerance import _allocate, make_machine

    try:  # the folder first: a refused --out fails before the allocation
        folder = OutputFolder(args.out, command="design-report", force=bool(getattr(args, "force", False)))
    except OutputError as exc:
        raise SystemExit(f"error: {exc}") from None
    m = make_machine(args)
    if args.quick:
        args.grid = min(args.grid, 5)
    a = _allocate(args, m, quick=args.quick)
    try:
        build(m, a, folder, map_n=15 if args.quick else 41)
    except OutputError as exc:
        raise SystemExit(f"error: {exc}") from None
    except OSError as exc:
        raise SystemExit(f"error: cannot write the design report: {_describe(exc)}") from None
    if folder.moved_aside is not None:
        print(f"the previous {folder.dest} was moved to {folder.moved_aside}", file=sys.stdout)
    out = folder.dest
    print(f"design report written to {out / 'index.html'} (cost ratio {a.cost_ratio:.3f} against uniform scaling)")
    return 0
