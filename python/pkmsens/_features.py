"""Drawing names of the raw errors: per machine and raw label, the physical name, the feature it
tolerances, its datum and a label that follows the physical part (docs/tolerances.md#drawing-names).

The names come from the machine files: each file's optional [drawing] table over derive's defaults
(derive/drawing.py), with the legs whose frame is turned 180 deg about the guide computed from the
leg frames. For a built-in machine they are compiled into the core (generated/pkmsens/
drawing_table.hpp, ``pkmsens::drawing_names``); for a machine loaded at run time they are read from
its file's table here, by the same derive code.

Leg frames. The raw errors are expressed in the leg frame R_i (docs/math.md#raw-errors): e1 along
the guide, the small sides B_i1 B_i2 and C_i1 C_i2 along R_i (0, 0, 1) (the leg frame's z: bar j is at
xi_j d/2 along it, xi_1 = +1), so the parallelogram lies in the leg frame's (x, z) plane and the leg
frame's y is its normal (at the poses where the bars run along the guide; the bars tilt out of it
elsewhere). On the Orthoglide the frames of legs 1 and 3 are the cyclic images (x, y, z) -> (z, x, y)
of each other, but leg 2's frame is (y, -z, -x): turned 180 deg about its guide (machines/
orthoglide.toml, `m._core.leg_frames`). So the small sides run along +z (leg 1), -x (leg 2), +y
(leg 3): on leg 2, bar 1 (dL12) is on the negative side of the axis that precedes the guide's
cyclically, where bars 2 are on legs 1 and 3: physically it is the same bar as dL21 and dL23. The
physical labels name the bars by side: `dLp` (bar 1 of a leg that is not turned: on the + side of
the symmetry image of leg 1's small side) and `dLn` (the other). The other errors only change sign
on a turned leg (a +-t tolerance does not). The linear delta's, the Urane SX's and the inclined
Delta's leg frames are rotations of each other about the machine's axis: no leg is turned. The
Triaglide's parallel guides have no such symmetry: its bars keep the leg frame's numbering (dLp:
the bar on the + side of R_i z). tests/python/test_leg_figure.py and tests/cpp/test_drawing.cpp
check these statements against the geometry.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from . import _core, _labels, _registry
from ._optional import tomllib

_RAW = tuple(_core.RAW_PARAMETERS)


@lru_cache(maxsize=64)
def _runtime_table(machine_name: str) -> tuple[tuple[dict, ...], tuple[int, ...]]:
    """The drawing names of a machine loaded at run time, from its file's [drawing] table."""
    from derive import drawing as dd

    entry = _registry.RUNTIME_FILES.get(machine_name)
    if entry is None:
        raise ValueError(
            f"no drawing names for machine {machine_name!r}: not a built-in machine nor one loaded with "
            "pkmsens.load_machine"
        )
    table = dd.parse(tomllib().loads(entry[0].decode("utf-8")).get("drawing"))
    core = _core.Machine(machine_name, {})
    frames = [np.asarray(f).tolist() for f in core.leg_frames]
    d = dd.resolve(table, frames)
    texts = {typ: (name, feature, datum) for typ, name, feature, datum in d.types}
    out = []
    for lab in _RAW:
        typ, leg = lab[:-1], int(lab[-1])
        phys = lab
        if typ in ("dL1", "dL2"):
            plus = (typ == "dL1") != (leg in d.turned_legs)
            phys = ("dLp" if plus else "dLn") + str(leg)
        name, feature, datum = texts[phys[:-1]]
        if phys != lab and leg in d.turned_legs:
            datum += " (leg frame turned 180 deg about the guide: the raw label's bar is swapped)"
        out.append(
            {
                "label": lab,
                "physical": phys,
                "leg": leg,
                "name": f"leg {leg}, {name}",
                "feature": feature,
                "datum": datum,
                "unit": "rad" if _labels.is_angle(lab) else "mm",
            }
        )
    return tuple(out), tuple(d.turned_legs)


@lru_cache(maxsize=16)
def _built_in_table(machine_name: str) -> tuple[dict, ...]:
    return tuple(_core.drawing_names(machine_name))


def _built_in(machine_name: str) -> bool:
    return machine_name not in _core.loaded_machines() and any(i["name"] == machine_name for i in _core.machines())


def _table(machine_name: str) -> tuple[dict, ...]:
    if _built_in(machine_name):
        return _built_in_table(machine_name)
    return _runtime_table(machine_name)[0]


def turned_legs(machine_name: str) -> tuple[int, ...]:
    """The legs (1-based) whose frame is turned 180 deg about their guide (their bars swap sides)."""
    if _built_in(machine_name):
        return tuple(leg for leg in (1, 2, 3) if _core.leg_turned(machine_name, leg))
    return _runtime_table(machine_name)[1]


def physical_label(machine_name: str, label: str) -> str:
    """The label that follows the physical part: dL1/dL2 become dLp/dLn (bar on the + or - side),
    swapped on a turned leg; every other label is unchanged."""
    if label not in _RAW:
        raise ValueError(f"{label!r} is not a raw error label (dax1 ... dCz3)")
    return _table(machine_name)[_RAW.index(label)]["physical"]


def features(machine_name: str, labels) -> list[dict]:
    """Per raw label: {"label", "physical", "leg", "name", "feature", "datum", "unit"} (unit mm or rad)."""
    table = _table(machine_name)
    out = []
    for lab in labels:
        if lab not in _RAW:
            raise ValueError(f"{lab!r} is not a raw error label (dax1 ... dCz3)")
        out.append(dict(table[_RAW.index(lab)]))
    return out


def physical_types(machine_name: str, labels) -> np.ndarray:
    """The physical type of each raw label (dLp/dLn for the bars), for grouping="physical"."""
    return np.array([physical_label(machine_name, lab)[:-1] for lab in labels])
