"""What every section of the report shares: the machine, the settings, the output folder, the
page sections (in page order), the computed results and the verdicts.

A section module receives a :class:`Context`, computes through ``analysis``, draws through
``plotting``, and adds blocks to its page section with :meth:`Context.figure`, ``sec.add(Table)``
and ``sec.p(text)``. Results that later sections need go into ``ctx.data`` (shared arrays) and
``ctx.results`` (written to data/results.json).
"""

from __future__ import annotations

import numpy as np

import pkmsens

from . import analysis as A
from . import captions, paper
from .output import Output
from .page import Figure, Section


class Context:
    def __init__(self, out: Output, S: A.Settings):
        self.out = out
        self.S = S
        self.m = pkmsens.Orthoglide()
        self.sp = {k: float(self.m.points[k][0]) for k in A.POSES}  # s of Q1, O, Q2 on the diagonal
        self.sections: dict[str, Section] = {}
        self.verdicts: dict = {}
        self.results: dict = {}
        self.data: dict = {}
        self.timings: dict[str, float] = {}

    def add_section(self, id_: str, title: str, level: int = 2) -> Section:
        s = Section(id_, title, level=level)
        self.sections[id_] = s
        return s

    def sec(self, id_: str) -> Section:
        return self.sections[id_]

    def named_a_lines(self):
        return [(v, f"a = {v:.1f} mm: {k}") for k, v in A.named_a(self.m).items()]

    def figure(
        self, sec: str | Section, number: str, ours: str, data: list, paper_text: str | None = None, **fields
    ) -> list:
        """Register figure ``number`` (title, caption and file name from captions.FIGURES, filled
        with ``fields``) in a section; returns the file paths the plotting function must write."""
        spec = captions.FIGURES[number]
        if paper_text is None:
            paper_text = captions.paper_text(number)
        files = self.out.figure_paths(spec["name"].format(**fields))
        fig = Figure(
            number,
            files[0][1],
            spec["title"].format(**fields),
            spec["caption"].format(**fields),
            paper_text,
            ours,
            list(data),
            [rel for _, rel in files[1:]],
        )
        (self.sections[sec] if isinstance(sec, str) else sec).add(fig)
        self.out.figures.append(fig)
        return [p for p, _ in files]


def f4(x) -> str:
    return f"{x:.4f}"


def cap(text: str) -> str:
    return text[:1].upper() + text[1:]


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


def coincide_note(groups) -> str:
    if not groups:
        return ""
    return "coinciding curves: " + "; ".join(" = ".join(g) for g in groups)


def with_period(text: str) -> str:
    return f" {cap(text)}." if text else ""


__all__ = ["Context", "f4", "cap", "coincident_groups", "coincide_note", "with_period", "paper"]
