"""Tables that the design report and the command line both print (no plotting: importing it is
cheap)."""

from __future__ import annotations

import math

from .._labels import is_angle


def allocation_table(a) -> list[tuple[str, str, float, float]]:
    """(group, unit, allocated, baseline) rows, in mm or deg."""
    rows = []
    base = dict(zip(a.baseline.tolerances.labels, a.baseline.tolerances.values))
    for name, x in a.groups.items():
        angle = is_angle(a.group_members[name][0])
        b = base[a.group_members[name][0]]
        rows.append((name, "deg" if angle else "mm", math.degrees(x) if angle else x, math.degrees(b) if angle else b))
    return rows
