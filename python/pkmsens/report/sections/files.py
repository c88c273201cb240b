"""Figure numbering, data files and the run."""

from __future__ import annotations

import platform

import numpy as np

import pkmsens

from .. import paper
from ..context import Context
from ..page import Table

ID, TITLE = "files", "Figure numbering, data files and run"


def build(ctx: Context) -> None:
    sec, S = ctx.sec(ID), ctx.S
    rows = []
    for num, (label, cap) in paper.FIGURES.items():
        figs = [
            f for f in ctx.out.figures if f.number == num or (num in ("24", "25", "26") and f.number.startswith(num))
        ]
        links = ", ".join(f"[{f.path}]({f.path})" for f in figs) or "not regenerated (derivation sketches)"
        rows.append([num, label, cap, links])
    sec.add(
        Table(
            ["report no.", "label in the paper's source", "paper caption", "figure"],
            rows,
            caption="Figure numbering: report number -> the paper's figure",
        )
    )
    sec.add(
        Table(
            ["file", "content"],
            [[f"[{d}]({d})", w] for d, w in ctx.out.data],
            caption="Data files (CSV with '#' comment lines giving units, JSON)",
        )
    )
    rows = [
        [
            "command",
            f"pkmsens reproduce --out DIR{' --quick' if S.quick else ''} --seed {S.seed} --threads "
            f"{S.threads} --format {ctx.out.fmt}",
        ],
        ["pkmsens", pkmsens.__version__],
        ["python, numpy", f"{platform.python_version()}, {np.__version__}"],
        ["machine", f"{platform.machine()}, {platform.system()}"],
    ]
    rows += [[f"time: {k}", f"{v:.2f} s"] for k, v in ctx.timings.items()]
    sec.add(Table(["item", "value"], rows, caption="Run"))
