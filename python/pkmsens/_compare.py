"""Side-by-side comparison of machines on an equal footing (docs/compare.md, docs/math.md#comparison).

Every machine is put on the same footing first, then evaluated over a grid of its (resized)
workspace with the same tolerances and the same accuracy requirement:

* footing "workspace" (the default): each machine's declared workspace, with the whole machine
  scaled uniformly (every dimension, its workspace and its named points) so that the workspaces
  have the same volume, that of a cube of side ``workspace_scale`` mm;
* footing "vtf": each machine's declared workspace first resized about its centre (a homothety)
  until the smallest velocity transmission factor over it equals ``vtf``, then the machine scaled
  as above. The regions then have the same volume and the same distance to the serial
  singularities, whatever the designers declared.

The scaling rests on the homogeneity of the kinematics (docs/math.md#comparison): a machine whose
lengths are all multiplied by s has, at the pose s p, the same position errors per unit length
error and s times the position errors per unit angle error (and orientation errors 1/s and 1 times).
Without it, with the paper's absolute tolerances (0.05 mm, 0.03 deg), a larger machine would look
worse only because its angle errors act over longer arms.
"""

from __future__ import annotations

import math
import numbers
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _core, _machine
from . import _labels as _labels_mod
from . import _validate as v
from ._machine import machine
from ._mc_result import quiet_failed_samples
from ._plugin import load_machine
from ._result import Result
from ._synthesis import REFERENCE_ANGLE as _REF_ANGLE
from ._synthesis import REFERENCE_LENGTH as _REF_LENGTH
from ._synthesis import Contributions
from ._tolerance import Tolerances, _check_tol, _context
from ._worst_pose import _DeflectionExceeds

FOOTINGS = ("workspace", "vtf")
DEFAULT_WORKSPACE_SCALE = 200.0  # mm: the side of the Orthoglide's cube C_u
DEFAULT_VTF = 0.5  # the Orthoglide's design bound (VTF within [1/2, 2] over C_u)
DEFAULT_REQUIREMENT = {"position": 0.3, "orientation": math.radians(0.25), "probability": 0.99}
DEFAULT_GRID = 11  # as allocate_tolerances and worst_pose
MAX_GRID = 21
MAX_MACHINES = 32
_REQUIREMENT_KEYS = ("position", "orientation", "probability")
_ELASTIC_KEYS = ("stiffness", "deflection")  # optional: N/mm (smallest translational), mm (under the wrench)
_VTF_ITERATIONS = 40  # bisection steps of the region factor (relative precision ~1e-12)
_VTF_RANGE = (2.0**-8, 2.0**4)  # region factors tried: 1/256 to 16 times the declared workspace

# The raw error types (RAW_PARAMETERS without the leg number), in label order.
TYPES: tuple = tuple(dict.fromkeys(s[:-1] for s in _core.RAW_PARAMETERS))
_TYPE_INDEX = np.array([TYPES.index(s[:-1]) for s in _core.RAW_PARAMETERS])
_IS_ANGLE_TYPE = np.array([_labels_mod.is_angle(s) for s in TYPES])
_MU_ANGLE = np.array([_labels_mod.is_angle(s) for s in _labels_mod.MU_LABELS])
_NU_ANGLE = np.array([_labels_mod.is_angle(s) for s in _labels_mod.NU_LABELS])


# ---- machines: resolve, resize, scale ---------------------------------------------------------------
def _resolve(entry, k: int):
    """A Machine from a Machine, a built-in machine name or the path of a machine file."""
    if isinstance(entry, _machine.Machine):
        if getattr(entry, "_errors", None) is not None:
            raise TypeError(f"machines[{k}]: compare takes nominal machines, not machines with errors")
        return entry
    if isinstance(entry, (str, os.PathLike)) and not isinstance(entry, bytes):
        text = os.fspath(entry)
        names = [i["name"] for i in _core.machines()]
        if isinstance(entry, str) and text in names:
            return _machine.machine(text)
        looks_like_file = isinstance(entry, os.PathLike) or text.endswith(".toml") or os.sep in text
        if not looks_like_file:
            raise ValueError(
                f"machines[{k}]: unknown machine {text!r}; give a Machine, a built-in name "
                f"({', '.join(names)}) or the path of a machine file (.toml)"
            )
        if not os.path.isfile(text):
            raise ValueError(f"machines[{k}]: no machine file {text!r}")
        m = load_machine(text)
        if not isinstance(m, _machine.Machine):
            raise TypeError(f"machines[{k}]: pkmsens.load_machine({text!r}) did not return a Machine")
        return m
    if type(entry).__name__ == "RealMachine":
        raise TypeError(f"machines[{k}]: compare takes nominal machines, not a RealMachine (use its .nominal)")
    raise TypeError(
        f"machines[{k}] must be a pkmsens.Machine, a built-in machine name or a machine file path, "
        f"got {type(entry).__name__}"
    )


def _region_volume(ws: Mapping) -> float:
    lo, hi = np.asarray(ws["lo"], float), np.asarray(ws["hi"], float)
    if ws["type"] == "box":
        return float(np.prod(hi - lo))
    return float(math.pi * float(ws["radius"]) ** 2 * (hi[2] - lo[2]))


def _region_center(ws: Mapping) -> np.ndarray:
    return 0.5 * (np.asarray(ws["lo"], float) + np.asarray(ws["hi"], float))


def _resize(ws: Mapping, k: float, center: np.ndarray) -> dict:
    """The workspace ws under the homothety of ratio k about center."""
    lo, hi = np.asarray(ws["lo"], float), np.asarray(ws["hi"], float)
    return {
        "type": ws["type"],
        "lo": tuple(float(x) for x in center + k * (lo - center)),
        "hi": tuple(float(x) for x in center + k * (hi - center)),
        "radius": float(k * float(ws["radius"])),
    }


def _with_workspace(m, ws: dict, points: dict):
    """The machine m itself when ws is its declared workspace; else a copy of m (same class and
    dimensions) whose workspace and named points are ws and points (mm)."""
    if dict(ws) == dict(m.workspace_info) and all(np.array_equal(points[k], p) for k, p in m.points.items()):
        return m
    out = object.__new__(type(m))
    out.__dict__.update(m.__dict__)
    out._info = {**m._info, "workspace": dict(ws), "points": {k: tuple(float(x) for x in p) for k, p in points.items()}}
    out._points = {k: np.array(p, dtype=float) for k, p in points.items()}
    return out


def _scaled(m, s: float, ws: dict):
    """The machine m with every dimension multiplied by s, and the workspace ws and m's named
    points multiplied by s (about the base frame's origin): the similar machine."""
    ws_s = {
        "type": ws["type"],
        "lo": tuple(s * float(x) for x in ws["lo"]),
        "hi": tuple(s * float(x) for x in ws["hi"]),
        "radius": s * float(ws["radius"]),
    }
    points = {k: s * p for k, p in m.points.items()}
    if s == 1.0:
        return _with_workspace(m, ws_s, points)
    dims = {k: s * val for k, val in m.dimensions.items()}
    try:
        ms = type(m)(**dims)  # the machine's own class (Orthoglide, LinearDelta, a generated one)
    except TypeError as first:
        try:
            ms = machine(m.name, **dims)
        except (TypeError, ValueError):
            raise ValueError(
                f"{m.name}: cannot rebuild the machine with scaled dimensions ({first}); compare it with "
                "workspace_scale=None (as given)"
            ) from None
    return _with_workspace(ms, ws_s, points)


def _min_vtf(m, ws: dict, n: int) -> float:
    """The smallest velocity transmission factor over the grid of ws (0 when a pose is out of reach)."""
    probe = _with_workspace(m, ws, m.points)
    G = probe.workspace_grid(n)
    try:
        vt = np.asarray(m.velocity_transmission_factors(G))
    except ValueError:  # unreachable or singular pose: beyond the region
        return 0.0
    if not np.all(np.isfinite(vt)):
        return 0.0
    return float(vt.min())


def _vtf_factor(m, target: float, n: int) -> float:
    """The factor k of the homothety about the workspace's centre such that the smallest VTF over
    the resized workspace (its grid of n points per axis) is target: bracketed, then bisected."""
    ws = m.workspace_info
    c = _region_center(ws)

    def f(k):
        return _min_vtf(m, _resize(ws, k, c), n)

    lo_k, hi_k = _VTF_RANGE
    at_centre = f(0.0)
    if at_centre < target:
        raise ValueError(
            f"{m.name}: the smallest VTF at the centre of its workspace {tuple(np.round(c, 6))} mm is "
            f"{at_centre:.6g}, below vtf={target:g}: no region around it reaches vtf; give a smaller vtf"
        )
    if f(lo_k) < target:
        raise ValueError(
            f"{m.name}: even a workspace {lo_k:g} times the declared one has a smallest VTF below vtf={target:g}; "
            "give a smaller vtf"
        )
    if f(hi_k) >= target:
        raise ValueError(
            f"{m.name}: the smallest VTF stays >= vtf={target:g} up to {hi_k:g} times the declared workspace; "
            "give a larger vtf"
        )
    for _ in range(_VTF_ITERATIONS):
        mid = math.sqrt(lo_k * hi_k)
        if f(mid) >= target:
            lo_k = mid
        else:
            hi_k = mid
    return lo_k


# ---- the result ---------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False, repr=False)
class Comparison(Result):
    """Result of ``pkmsens.compare``: one row per machine (axis 0) of every array.

    labels: the machines' labels; machines: the machines compared (scaled, with their compared
    workspace and named points); footing, workspace_scale, vtf: the equal footing (docs/compare.md);
    scale (M,): the factor s applied to each machine; region_factor (M,): the homothety of its
    declared workspace (1 for footing "workspace"); workspaces: the compared regions (type, lo, hi,
    radius; mm, in the scaled machine's frame); volume (M,) mm^3; poses (M,): grid poses;
    tolerances, requirement: as used.

    Over each workspace grid: mu_mean, mu_max (M, 11) (``MU_LABELS``; mm/mm for lengths, mm/rad for
    angles) and nu_mean, nu_max (M, 6) (``NU_LABELS``; rad/mm, rad/rad); vtf_min, vtf_max (M,);
    gap_position_mean / _max, gap_orientation_mean / _max (M,): the linear-vs-exact model gap, per
    pose the relative RMS difference of the pose errors of the same ``gap_samples`` raw error draws
    through both models (as the report's linearisation map), and gap_failed (M,) the exact solves
    that failed (excluded); worst_case_position_mean / _max (mm), worst_case_orientation_mean / _max (rad)
    (M,) and worst_pose (M, 3) (mm, where the position worst case is largest);
    probability_position_min / _mean, probability_orientation_min / _mean (M,): P(|error| <=
    requirement) (NaN without that threshold); cost, baseline_cost, cost_ratio (M,): the cheapest
    tolerances meeting the requirement at every grid pose (``allocate_tolerances``, groups "type")
    and the uniform scaling of the reference tolerances; allocated (M, 20): those tolerances by type
    (``types``; mm or rad); allocations: the Allocation of each (None without synthesis);
    shares_position, shares_orientation (M, 20): the mean variance share of each error type (over
    the grid, summed over the legs; ``Machine.contributions``); angle_share_position (M,): the share
    of angle errors; dominant_position / dominant_orientation: the three largest (type, share) per
    machine; least_sensitive: the label of the least sensitive machine (lowest synthesis cost, else
    lowest largest position worst case); conclusion: a short text; cpu_seconds (M,): CPU time per
    machine (all threads).

    elastic: None, or (with ``stiffness=True``, a ``wrench`` or a requirement "stiffness" /
    "deflection") a dict of lists, one entry per machine: "available" (bool: the machine has elastic
    data), "stiffness_min" (the smallest translational stiffness over the grid, N/mm; None without
    data), "stiffness_min_pose" (mm), "rotational_stiffness_min" (N mm/rad), "wrench" ((6,) N, N mm
    or None), "deflection_max" (the largest |dp| under the wrench over the grid, mm), "deflection_max_pose",
    "rotation_max" (rad), "synthesis_under_load" (bool per machine), "meets" (True / False / None:
    the elastic requirements, None when none is given or the machine has no elastic data) and
    "notes" (str per machine: why a value is missing or a requirement fails). The stiffness is that of
    the compared (scaled) machine with its own elastic data (sections, actuator and joint stiffness
    not scaled)."""

    _UNITS = {
        "workspace_scale": "mm",
        "volume": "mm^3",
        "mu_mean": "mm/mm (lengths), mm/rad (angles)",
        "mu_max": "mm/mm (lengths), mm/rad (angles)",
        "nu_mean": "rad/mm (lengths), rad/rad (angles)",
        "nu_max": "rad/mm (lengths), rad/rad (angles)",
        "gap_position_mean": "relative",
        "gap_position_max": "relative",
        "gap_orientation_mean": "relative",
        "gap_orientation_max": "relative",
        "worst_case_position_mean": "mm",
        "worst_case_position_max": "mm",
        "worst_case_orientation_mean": "rad",
        "worst_case_orientation_max": "rad",
        "worst_pose": "mm",
        "allocated": "mm or rad (by type)",
        "cost": "cost units",
        "baseline_cost": "cost units",
        "cpu_seconds": "s",
    }
    _REPR = ("labels", "footing", "workspace_scale", "scale", "cost", "worst_case_position_max", "least_sensitive")

    labels: tuple
    machines: tuple
    footing: str
    workspace_scale: float | None
    vtf: float | None
    scale: np.ndarray
    region_factor: np.ndarray
    workspaces: tuple
    volume: np.ndarray
    poses: np.ndarray
    grid: int
    tolerances: Tolerances
    requirement: dict
    mu_mean: np.ndarray
    mu_max: np.ndarray
    nu_mean: np.ndarray
    nu_max: np.ndarray
    vtf_min: np.ndarray
    vtf_max: np.ndarray
    gap_position_mean: np.ndarray
    gap_position_max: np.ndarray
    gap_orientation_mean: np.ndarray
    gap_orientation_max: np.ndarray
    gap_failed: np.ndarray
    worst_case_position_mean: np.ndarray
    worst_case_position_max: np.ndarray
    worst_case_orientation_mean: np.ndarray
    worst_case_orientation_max: np.ndarray
    worst_pose: np.ndarray
    probability_position_min: np.ndarray
    probability_position_mean: np.ndarray
    probability_orientation_min: np.ndarray
    probability_orientation_mean: np.ndarray
    cost: np.ndarray
    baseline_cost: np.ndarray
    cost_ratio: np.ndarray
    allocated: np.ndarray
    types: tuple
    shares_position: np.ndarray
    shares_orientation: np.ndarray
    angle_share_position: np.ndarray
    dominant_position: tuple
    dominant_orientation: tuple
    least_sensitive: str
    conclusion: str
    cpu_seconds: np.ndarray
    allocations: tuple = field(default=(), repr=False)
    elastic: dict | None = field(default=None, repr=False)

    QUANTITIES = ("footing", "mu", "nu", "gap", "worst_case", "probability", "synthesis", "contributions")

    def _public_fields(self) -> list[str]:
        # elastic only when computed: the JSON of a comparison without it is unchanged
        return [n for n in super()._public_fields() if n != "elastic" or self.elastic is not None]

    def table(self, quantity: str) -> dict:
        """One table of the comparison as text cells: {"title", "header", "rows", "note"}.

        Parameters
        ----------
        quantity : str
            One of "footing", "mu", "nu", "gap", "worst_case", "probability", "synthesis",
            "contributions" (``QUANTITIES``) or "stiffness": the equal footing (scale, region,
            volume, VTF range), the position and orientation sensitivity indices (mean and max over
            the workspace), the linear-vs-exact model gap, the worst case, the probability, the
            cheapest tolerances (degrees for angles), the variance shares by error type; "stiffness"
            (when ``elastic`` was computed): the smallest stiffness, the largest deflection under
            the wrench and the elastic requirements.

        Returns
        -------
        dict
            title (str), header (list of str), rows (list of lists of str), note (str: units, settings).

        Raises
        ------
        ValueError
            An unknown quantity; "stiffness" for a comparison without stiffness criteria.
        """
        if quantity == "stiffness":
            if self.elastic is None:
                raise ValueError(
                    "this comparison has no stiffness criteria: give compare(..., stiffness=True), a wrench= or a "
                    "requirement 'stiffness' / 'deflection'"
                )
            return _table_stiffness(self)
        v.choice(quantity, "quantity", self.QUANTITIES + ("stiffness",))
        return _TABLES[quantity](self)

    def to_dataframe(self, quantity: str = "worst_case") -> Any:
        """One table of the comparison (``table``) as a DataFrame of strings, the machines as
        columns or rows as printed (needs pandas).

        Parameters
        ----------
        quantity : str, optional
            As ``table``.

        Returns
        -------
        pandas.DataFrame

        Raises
        ------
        ValueError
            An unknown quantity.
        ImportError
            pandas is not installed (``pip install "pkmsens[pandas]"``).
        """
        pd = _labels_mod.pandas()
        t = self.table(quantity)
        return pd.DataFrame(t["rows"], columns=t["header"])


def _g(x: float, digits: int = 4) -> str:
    if x is None or not np.isfinite(x):
        return "-"
    return f"{x:.{digits}g}"


def _stat_rows(labels, mean, maxi, names, angle, unit_len, unit_ang):
    rows = []
    for j, name in enumerate(names):
        unit = unit_ang if angle[j] else unit_len
        rows.append([f"{name} ({unit})"] + [c for i in range(len(labels)) for c in (_g(mean[i, j]), _g(maxi[i, j]))])
    return rows


def _stat_header(labels):
    return ["index"] + [f"{lab} {what}" for lab in labels for what in ("mean", "max")]


def _table_footing(c: Comparison) -> dict:
    rows = []
    for i, lab in enumerate(c.labels):
        ws = c.workspaces[i]
        lo, hi = ws["lo"], ws["hi"]
        if ws["type"] == "box":
            region = "box " + " x ".join(f"[{lo[j]:.4g}, {hi[j]:.4g}]" for j in range(3))
        else:
            region = f"cylinder r = {ws['radius']:.4g}, z in [{lo[2]:.4g}, {hi[2]:.4g}]"
        dims = ", ".join(f"{k}={val:.5g}" for k, val in c.machines[i].dimensions.items())
        rows.append(
            [
                lab,
                _g(c.scale[i], 6),
                _g(c.region_factor[i], 6),
                dims,
                region,
                _g(np.cbrt(c.volume[i]), 5),
                str(int(c.poses[i])),
                f"{c.vtf_min[i]:.4f} .. {c.vtf_max[i]:.4f}",
            ]
        )
    how = (
        "declared workspaces"
        if c.footing == "workspace"
        else f"declared workspaces resized about their centres to a smallest VTF of {c.vtf:g}"
    )
    size = (
        f"machines scaled to equal volumes (cube side {c.workspace_scale:g} mm)"
        if c.workspace_scale is not None
        else "machines as given (not scaled)"
    )
    return {
        "title": "Equal footing: scale, compared region and velocity transmission factors",
        "header": [
            "machine",
            "scale s",
            "region factor k",
            "dimensions (mm)",
            "region (mm)",
            "cube side (mm)",
            "poses",
            "VTF range",
        ],
        "rows": rows,
        "note": f"footing {c.footing!r}: {how}, {size}; grid of {c.grid} points per axis (box: n^3 poses; "
        "cylinder: n levels of rings).",
    }


def _table_mu(c: Comparison) -> dict:
    return {
        "title": "Position sensitivity indices mu_k over each workspace (mean and max)",
        "header": _stat_header(c.labels),
        "rows": _stat_rows(c.labels, c.mu_mean, c.mu_max, _labels_mod.MU_LABELS, _MU_ANGLE, "mm/mm", "mm/rad"),
        "note": "mu_k: |dp| per unit error of parameter type k of one leg (docs/math.md#sensitivity-indices).",
    }


def _table_nu(c: Comparison) -> dict:
    return {
        "title": "Orientation sensitivity indices nu_r over each workspace (mean and max)",
        "header": _stat_header(c.labels),
        "rows": _stat_rows(c.labels, c.nu_mean, c.nu_max, _labels_mod.NU_LABELS, _NU_ANGLE, "rad/mm", "rad/rad"),
        "note": "nu_r: |dtheta| per unit error of orientation parameter type r of one leg.",
    }


def _table_gap(c: Comparison) -> dict:
    rows = [
        [
            lab,
            _pct(c.gap_position_mean[i]),
            _pct(c.gap_position_max[i]),
            _pct(c.gap_orientation_mean[i]),
            _pct(c.gap_orientation_max[i]),
        ]
        for i, lab in enumerate(c.labels)
    ]
    return {
        "title": "Linear-vs-exact model gap over each workspace",
        "header": ["machine", "position mean", "position max", "orientation mean", "orientation max"],
        "rows": rows,
        "note": "Per pose, the same raw error draws through the exact model (Newton on the closure) and the linear "
        "one: relative RMS of the difference of the pose errors, sqrt(mean |e_exact - e_linear|^2) / "
        "sqrt(mean |e_linear|^2), in %; mean and max over the grid. " + _tol_note(c.tolerances),
    }


def _pct(x) -> str:
    return "-" if not np.isfinite(x) else f"{100 * x:.3g} %"


def _table_worst_case(c: Comparison) -> dict:
    rows = [
        [
            lab,
            _g(c.worst_case_position_mean[i]),
            _g(c.worst_case_position_max[i]),
            "(" + ", ".join(f"{x:.4g}" for x in c.worst_pose[i]) + ")",
            _g(math.degrees(c.worst_case_orientation_mean[i])),
            _g(math.degrees(c.worst_case_orientation_max[i])),
        ]
        for i, lab in enumerate(c.labels)
    ]
    return {
        "title": "Worst case over the tolerance box, over each workspace",
        "header": [
            "machine",
            "|dp| mean (mm)",
            "|dp| max (mm)",
            "at (mm)",
            "|dtheta| mean (deg)",
            "|dtheta| max (deg)",
        ],
        "rows": rows,
        "note": _tol_note(c.tolerances),
    }


def _table_probability(c: Comparison) -> dict:
    r = c.requirement
    pos = f"|dp| <= {r['position']:g} mm" if r["position"] is not None else "|dp| (no threshold)"
    ori = f"|dtheta| <= {math.degrees(r['orientation']):g} deg" if r["orientation"] is not None else "|dtheta| (none)"
    rows = [
        [
            lab,
            _g(c.probability_position_min[i], 6),
            _g(c.probability_position_mean[i], 6),
            _g(c.probability_orientation_min[i], 6),
            _g(c.probability_orientation_mean[i], 6),
        ]
        for i, lab in enumerate(c.labels)
    ]
    return {
        "title": f"Probability of {pos} and of {ori}, over each workspace",
        "header": ["machine", "P position min", "P position mean", "P orientation min", "P orientation mean"],
        "rows": rows,
        "note": "Closed form (normal errors on the linear model). " + _tol_note(c.tolerances),
    }


def _table_synthesis(c: Comparison) -> dict:
    rows = [
        ["cost"] + [_g(x, 5) for x in c.cost],
        ["baseline cost"] + [_g(x, 5) for x in c.baseline_cost],
        ["cost / baseline"] + [_g(x, 4) for x in c.cost_ratio],
    ]
    for j, t in enumerate(c.types):
        conv = math.degrees if _IS_ANGLE_TYPE[j] else float
        unit = "deg" if _IS_ANGLE_TYPE[j] else "mm"
        ref = _REF_ANGLE if _IS_ANGLE_TYPE[j] else _REF_LENGTH
        cells = [
            f"free (>= {_g(conv(x), 4)})" if x >= 100 * ref * (1 - 1e-9) else _g(conv(x), 4) for x in c.allocated[:, j]
        ]
        rows.append([f"{t} ({unit})"] + cells)
    r = c.requirement
    req = []
    if r["position"] is not None:
        req.append(f"|dp| <= {r['position']:g} mm")
    if r["orientation"] is not None:
        req.append(f"|dtheta| <= {math.degrees(r['orientation']):g} deg")
    how = f"each with probability >= {r['probability']:g}" if r["probability"] is not None else "in the worst case"
    return {
        "title": "Cheapest tolerances meeting the same requirement (tolerance synthesis)",
        "header": ["quantity"] + list(c.labels),
        "rows": rows,
        "note": f"Requirement {' and '.join(req)} {how} at every grid pose; one tolerance per error type (all "
        "legs), cost sum of t_ref / t (t_ref 0.05 mm, 0.03 deg: 60 at the reference; docs/math.md#cost-model); "
        "baseline: the reference tolerances scaled uniformly; free (>= bound): at its upper bound 100 t_ref, which "
        "does not bind (the error acts on nothing the requirement sees).",
    }


def _table_contributions(c: Comparison) -> dict:
    rows = []
    for i, lab in enumerate(c.labels):
        rows.append(
            [
                lab,
                ", ".join(f"{t} {100 * s:.3g} %" for t, s in c.dominant_position[i]),
                f"{100 * c.angle_share_position[i]:.3g} %",
                ", ".join(f"{t} {100 * s:.3g} %" for t, s in c.dominant_orientation[i]),
            ]
        )
    return {
        "title": "Dominant error types (mean variance shares over each workspace, summed over the legs)",
        "header": ["machine", "position: top 3 types", "position: angle errors", "orientation: top 3 types"],
        "rows": rows,
        "note": "Shares t_k^2 |J_:k|^2 / sum (Machine.contributions), averaged over the grid. "
        + _tol_note(c.tolerances),
    }


def _table_stiffness(c: Comparison) -> dict:
    e = c.elastic
    r = c.requirement
    w = e["wrench"]
    required = any(r.get(k) is not None for k in _ELASTIC_KEYS)
    rows = []
    for i, lab in enumerate(c.labels):
        if not e["available"][i]:
            rows.append([lab, "-", "-", "-", "-", "-", "unknown" if required else "-", e["notes"][i]])
            continue
        pose = "(" + ", ".join(f"{x:.4g}" for x in e["stiffness_min_pose"][i]) + ")"
        dmax = "-" if e["deflection_max"][i] is None else _g(1000.0 * e["deflection_max"][i])
        rot = "-" if e["rotation_max"][i] is None else _g(math.degrees(e["rotation_max"][i]))
        meets = {True: "yes", False: "no", None: "-"}[e["meets"][i]]
        rows.append(
            [
                lab,
                _g(e["stiffness_min"][i]),
                pose,
                _g(e["rotational_stiffness_min"][i]),
                dmax,
                rot,
                meets,
                e["notes"][i],
            ]
        )
    req = []
    if r.get("stiffness") is not None:
        req.append(f"smallest translational stiffness >= {r['stiffness']:g} N/mm at every grid pose")
    if r.get("deflection") is not None:
        req.append(f"|dp| under the wrench <= {r['deflection']:g} mm at every grid pose")
    load = (
        "no wrench given (no deflection)"
        if w is None
        else f"wrench ({', '.join(f'{x:g}' for x in w)}) N, N mm at the tool point, linear deflection K^-1 w"
        + (
            "; the synthesis uses what it leaves (allocate_tolerances(wrench=))"
            if any(e["synthesis_under_load"])
            else ""
        )
    )
    return {
        "title": "Stiffness and deflection over each workspace (virtual-joint model)",
        "header": [
            "machine",
            "smallest k_t (N/mm)",
            "at (mm)",
            "smallest k_r (N mm/rad)",
            "largest |dp| under the wrench (um)",
            "largest |dtheta| (deg)",
            "meets the elastic requirement",
            "note",
        ],
        "rows": rows,
        "note": "k_t, k_r: the smallest eigenvalue of the translational (rotational) stiffness (C_tt)^-1, "
        "(C_rr)^-1 over the grid (Machine.stiffness_indices, docs/stiffness.md); the compared (scaled) machine "
        "with its own elastic data (sections, actuator and joint stiffness not scaled); "
        + load
        + "; requirement: "
        + ("; ".join(req) if req else "none")
        + ".",
    }


def _tol_note(tol: Tolerances) -> str:
    if tol.length is not None:
        what = f"{tol.length:g} mm and {math.degrees(tol.angle):g} deg"
    else:
        what = "per-parameter values"
    return f"Tolerances {what}, {tol.distribution} (k_sigma {tol.k_sigma:g})."


_TABLES = {
    "footing": _table_footing,
    "mu": _table_mu,
    "nu": _table_nu,
    "gap": _table_gap,
    "worst_case": _table_worst_case,
    "probability": _table_probability,
    "synthesis": _table_synthesis,
    "contributions": _table_contributions,
}


# ---- the computation -------------------------------------------------------------------------------------
def _requirement(requirement) -> dict:
    if requirement is None:
        return dict(DEFAULT_REQUIREMENT)
    if not isinstance(requirement, Mapping):
        raise TypeError(
            f"requirement must be a mapping {{position, orientation, probability}}, got {type(requirement).__name__}"
        )
    unknown = [k for k in requirement if k not in _REQUIREMENT_KEYS + _ELASTIC_KEYS]
    if unknown:
        raise ValueError(
            f"requirement: unknown keys {unknown}; allowed: {', '.join(_REQUIREMENT_KEYS + _ELASTIC_KEYS)}"
        )
    r = {k: requirement.get(k) for k in _REQUIREMENT_KEYS}
    for key, unit in zip(_ELASTIC_KEYS, ("N/mm", "mm")):
        if key in requirement:  # only when given: the requirement of a comparison without it is unchanged
            r[key] = v.positive(requirement[key], f"requirement['{key}']", allow_none=True)
            if r[key] is not None and not math.isfinite(r[key]):
                raise ValueError(f"requirement['{key}'] must be finite and > 0 ({unit}), got {r[key]}")
    r["position"] = v.positive(r["position"], "requirement['position']", allow_none=True)
    r["orientation"] = v.positive(r["orientation"], "requirement['orientation']", allow_none=True)
    if r["position"] is None and r["orientation"] is None:
        raise ValueError("requirement needs a position (mm) and/or an orientation (rad) threshold")
    for key in ("position", "orientation"):
        if r[key] is not None and not math.isfinite(r[key]):
            raise ValueError(f"requirement['{key}'] must be finite and > 0, got {r[key]}")
    p = r["probability"]
    if p is not None:
        p = v.real(p, "requirement['probability']")
        if not 0.0 < p < 1.0:
            raise ValueError(f"requirement['probability'] must be in (0, 1) or None (worst case), got {p}")
        r["probability"] = p
    return r


def _labels_for(machines, labels) -> tuple:
    if labels is None:
        out, seen = [], {}
        for m in machines:
            seen[m.name] = seen.get(m.name, 0) + 1
            out.append(m.name if seen[m.name] == 1 else f"{m.name} ({seen[m.name]})")
        return tuple(out)
    if isinstance(labels, str) or not isinstance(labels, Sequence):
        raise TypeError("labels must be a sequence of str, one per machine")
    if len(labels) != len(machines):
        raise ValueError(f"labels must have one entry per machine ({len(machines)}), got {len(labels)}")
    for k, lab in enumerate(labels):
        if not isinstance(lab, str) or not lab.strip():
            raise TypeError(f"labels[{k}] must be a non-empty str, got {lab!r}")
    if len(set(labels)) != len(labels):
        raise ValueError("labels must be distinct")
    return tuple(labels)


def _by_type(x: np.ndarray) -> np.ndarray:
    """(..., 60) per raw parameter -> (..., 20) summed over the legs, by type."""
    out = np.zeros(x.shape[:-1] + (len(TYPES),))
    for j in range(len(TYPES)):
        out[..., j] = x[..., _TYPE_INDEX == j].sum(axis=-1)
    return out


def _rel_rms(diff: np.ndarray, ref: np.ndarray) -> float:
    """sqrt(mean |diff|^2) / sqrt(mean |ref|^2) over samples (0 when ref is 0)."""
    den = float(np.sqrt(np.mean(np.sum(ref**2, axis=1))))
    return float(np.sqrt(np.mean(np.sum(diff**2, axis=1)))) / den if den > 0 else 0.0


def _elastic_row(m, G, req: dict, wrench) -> dict:
    """The stiffness criteria of one machine over the grid G (N, 3): the smallest stiffness, the
    largest deflection under the wrench, the elastic requirements; a machine without elastic data
    gets None and a note (no error)."""
    row: dict[str, Any] = dict(
        available=False,
        stiffness_min=None,
        stiffness_min_pose=None,
        rotational_stiffness_min=None,
        deflection_max=None,
        deflection_max_pose=None,
        rotation_max=None,
        meets=None,
        notes="",
    )
    if m.elastic is None:
        row["notes"] = (
            f"no elastic data: the machine file of {m.name} has no [elastic] table (docs/stiffness.md#the-elastic-data)"
        )
        return row
    K = np.asarray(m.stiffness(G))
    C = np.linalg.inv(K)
    kt = np.linalg.eigvalsh(np.linalg.inv(C[:, :3, :3]))[:, 0]
    kr = np.linalg.eigvalsh(np.linalg.inv(C[:, 3:, 3:]))[:, 0]
    j = int(np.argmin(kt))
    row.update(
        available=True,
        stiffness_min=float(kt[j]),
        stiffness_min_pose=[float(x) for x in G[j]],
        rotational_stiffness_min=float(kr.min()),
    )
    if wrench is not None:
        x = np.linalg.solve(K, np.broadcast_to(wrench, (len(G), 6))[..., None])[..., 0]
        dp, dt = np.linalg.norm(x[:, :3], axis=1), np.linalg.norm(x[:, 3:], axis=1)
        k = int(np.argmax(dp))
        row.update(
            deflection_max=float(dp[k]), deflection_max_pose=[float(c) for c in G[k]], rotation_max=float(dt.max())
        )
    fails = []
    if req.get("stiffness") is not None and row["stiffness_min"] < req["stiffness"]:
        fails.append(f"k_t {row['stiffness_min']:.4g} < {req['stiffness']:g} N/mm")
    if req.get("deflection") is not None and row["deflection_max"] > req["deflection"]:
        fails.append(f"|dp| {row['deflection_max']:.4g} > {req['deflection']:g} mm")
    if req.get("stiffness") is not None or req.get("deflection") is not None:
        row["meets"] = not fails
    row["notes"] = "; ".join(fails)
    return row


def _evaluate(
    m, G, tol: Tolerances, req: dict, synthesis: bool, check_samples: int, gap_samples: int, seed, wrench=None
) -> dict:
    """Every quantity of one machine over the grid G (N, 3); wrench (6,) or None: the load of the
    synthesis (only for a machine with elastic data)."""
    out: dict[str, Any] = {}
    mu, nu = np.asarray(m.mu(G)), np.asarray(m.nu(G))
    out["mu_mean"], out["mu_max"] = mu.mean(axis=0), mu.max(axis=0)
    out["nu_mean"], out["nu_max"] = nu.mean(axis=0), nu.max(axis=0)
    vt = np.asarray(m.velocity_transmission_factors(G))
    out["vtf_min"], out["vtf_max"] = float(vt.min()), float(vt.max())
    wc = m.worst_case(G, tol)
    wp, wo = np.asarray(wc.position, float), np.asarray(wc.orientation, float)
    out["worst_case_position_mean"], out["worst_case_position_max"] = float(wp.mean()), float(wp.max())
    out["worst_case_orientation_mean"], out["worst_case_orientation_max"] = float(wo.mean()), float(wo.max())
    out["worst_pose"] = G[int(np.argmax(wp))].copy()
    # The model gap: the same raw draws (one seed) through the linear and the exact model (Newton on
    # the closure) at every pose: relative RMS of the difference of the pose-error vectors.
    kw = dict(n=gap_samples, seed=seed, keep_samples=True, position=None, orientation=None, bins=8)
    with _context(quiet_failed_samples, True):  # failed exact samples are excluded and counted
        ex = m.monte_carlo(G, tol, model="exact", **kw)
    lin = m.monte_carlo(G, tol, model="linear", gaussian_shortcut=False, **kw)
    gp, go, failed = np.zeros(len(G)), np.zeros(len(G)), 0
    for q, (a_res, b_res) in enumerate(zip(lin, ex)):
        a, b = np.asarray(a_res.samples), np.asarray(b_res.samples)
        ok = np.ones(len(a), bool)
        if b_res.n_failed:
            ok[np.asarray(b_res.failed_indices, int)] = False
            failed += int(b_res.n_failed)
        a, b = a[ok], b[ok]
        gp[q] = _rel_rms(b[:, :3] - a[:, :3], a[:, :3])
        go[q] = _rel_rms(b[:, 3:] - a[:, 3:], a[:, 3:])
    out["gap_position"], out["gap_orientation"], out["gap_failed"] = gp, go, failed
    pp, po = m.probability(G, tol, position=req["position"], orientation=req["orientation"])
    pp, po = np.asarray(pp, float), np.asarray(po, float)
    out["probability_position_min"], out["probability_position_mean"] = float(np.min(pp)), float(np.mean(pp))
    out["probability_orientation_min"], out["probability_orientation_mean"] = float(np.min(po)), float(np.mean(po))
    con = m.contributions(G, tol)
    out["shares_position"] = _by_type(np.asarray(con.variance_position).mean(axis=0))
    out["shares_orientation"] = _by_type(np.asarray(con.variance_orientation).mean(axis=0))
    # The existing ranking tool on the type-aggregated contributions (worst-case parts: mean of t_k |J_:k|).
    agg = Contributions(
        labels=TYPES,
        variance_position=out["shares_position"],
        variance_orientation=out["shares_orientation"],
        worst_case_position=_by_type(np.asarray(con.worst_case_position).mean(axis=0)),
        worst_case_orientation=_by_type(np.asarray(con.worst_case_orientation).mean(axis=0)),
        order_position=np.argsort(-out["shares_position"], kind="stable"),
        order_orientation=np.argsort(-out["shares_orientation"], kind="stable"),
    )
    out["dominant_position"] = tuple(agg.ranking("position", top=3))
    out["dominant_orientation"] = tuple(agg.ranking("orientation", top=3))
    out["angle_share_position"] = float(out["shares_position"][_IS_ANGLE_TYPE].sum())
    out["allocation"] = None
    out["synthesis_note"] = ""
    if synthesis:
        load = wrench if wrench is not None and m.elastic is not None else None
        try:
            a = m.allocate_tolerances(
                position=req["position"],
                orientation=req["orientation"],
                probability=req["probability"],
                poses=G,
                groups="type",
                check_samples=check_samples,
                seed=seed,
                wrench=load,
            )
        except _DeflectionExceeds as exc:  # nothing left to the tolerances: no allocation, an infinite cost
            a = None
            out["synthesis_note"] = f"no tolerances meet the requirement under the load: {exc}"
        out["allocation"] = a
        out["synthesis_under_load"] = load is not None
    return out


def compare(
    machines: Sequence[Any],
    workspace_scale: float | None = DEFAULT_WORKSPACE_SCALE,
    tolerances: Tolerances | None = None,
    *,
    footing: str = "workspace",
    vtf: float | None = None,
    requirement: Mapping[str, float | None] | None = None,
    grid: int = DEFAULT_GRID,
    synthesis: bool = True,
    check_samples: int = 2000,
    gap_samples: int = 200,
    seed: int = 0,
    labels: Sequence[str] | None = None,
    stiffness: bool = False,
    wrench: Any = None,
) -> Comparison:
    """Compare machines side by side on an equal footing (docs/compare.md).

    Each machine is scaled (all its dimensions, its workspace and named points) so that the compared
    regions have the same volume, then evaluated over a grid of its region with the same tolerances
    and requirement: sensitivity indices, linear-vs-exact model gap, worst case, probability, the
    cheapest tolerances that meet the requirement, and the dominant error types; the conclusion
    names the least sensitive machine (lowest synthesis cost). Needs scipy for the synthesis.

    Parameters
    ----------
    machines : sequence
        Machines: ``pkmsens.Machine`` instances, built-in machine names (``pkmsens.machines()``), or
        paths of machine files (loaded with ``pkmsens.load_machine`` when this pkmsens has it).
    workspace_scale : float or None, optional
        The side (mm) of the cube whose volume every compared region is given (default 200 mm, the
        Orthoglide's C_u); None: the machines as given, not scaled.
    tolerances : Tolerances or None, optional
        Normal tolerances on the 60 raw errors (default ``Tolerances()``: 0.05 mm, 0.03 deg, k_sigma 3).
    footing : {"workspace", "vtf"}, optional
        "workspace": the declared workspaces; "vtf": each declared workspace resized about its centre
        until its smallest velocity transmission factor is ``vtf``.
    vtf : float or None, optional
        The smallest VTF of footing "vtf" (default 0.5, the Orthoglide's design bound).
    requirement : mapping or None, optional
        {"position": mm or None, "orientation": rad or None, "probability": P in (0, 1) or None (worst
        case)}: the thresholds of the probabilities and the requirement of the synthesis (default
        0.3 mm, 0.25 deg, 0.99: the Orthoglide paper's); optionally "stiffness" (N/mm: the smallest
        translational stiffness at every grid pose must reach it) and "deflection" (mm: the largest
        |dp| under ``wrench``, which it needs): the elastic requirements (``Comparison.elastic``;
        the least sensitive machine is then chosen among the machines that meet them).
    grid : int, optional
        Points per axis of each workspace grid (2 to 21; ``Machine.workspace_grid``).
    synthesis : bool, optional
        Compute the cheapest tolerances (``allocate_tolerances``); False skips it.
    check_samples : int, optional
        Exact-model Monte Carlo samples per active pose of each synthesis check.
    gap_samples : int, optional
        Raw error draws per pose pushed through both models for the linear-vs-exact gap.
    seed : int, optional
        The seed of those draws and of the synthesis checks.
    labels : sequence of str or None, optional
        One label per machine (default the machine names, numbered when repeated).
    stiffness : bool, optional
        Compute the stiffness criteria (``Comparison.elastic``, ``table("stiffness")``) even without
        a wrench or an elastic requirement. A machine without elastic data gets none and a note.
    wrench : array_like (6,) or None, optional
        A working load (force N, moment N mm) at the tool point: the largest deflection per machine,
        and the synthesis of each machine with elastic data under it (``allocate_tolerances(wrench=)``:
        the tolerances may use only what the deflection leaves; a machine whose deflection alone
        reaches the requirement gets an infinite cost). None: no load.

    Returns
    -------
    Comparison
        Per machine (axis 0): the footing, every quantity, the allocations, the conclusion.

    Raises
    ------
    TypeError
        A machine or argument of the wrong type.
    ValueError
        An unknown machine name, a bad footing, scale, tolerance or requirement (a "deflection"
        without a wrench), a wrench of another shape than (6,), or a machine that fails (named in
        the message).

    Examples
    --------
    >>> import pkmsens
    >>> c = pkmsens.compare(["orthoglide", "linear_delta"], grid=3, synthesis=False)
    >>> c.labels, [round(float(s), 4) for s in c.scale]
    (('orthoglide', 'linear_delta'), [1.0, 0.9166])
    """
    if isinstance(machines, (str, bytes, os.PathLike)) or not isinstance(machines, Sequence):
        raise TypeError("machines must be a sequence (list or tuple) of machines, names or machine file paths")
    if not 1 <= len(machines) <= MAX_MACHINES:
        raise ValueError(f"machines must hold 1 to {MAX_MACHINES} machines, got {len(machines)}")
    v.choice(footing, "footing", FOOTINGS)
    if workspace_scale is not None:
        workspace_scale = v.positive(workspace_scale, "workspace_scale")
        if not math.isfinite(workspace_scale):
            raise ValueError(f"workspace_scale must be finite and > 0 (mm) or None, got {workspace_scale}")
    if footing == "vtf":
        vtf = DEFAULT_VTF if vtf is None else v.positive(vtf, "vtf")
        if not math.isfinite(vtf):
            raise ValueError(f"vtf must be finite and > 0, got {vtf}")
    elif vtf is not None:
        raise ValueError("vtf= is only used with footing='vtf'")
    tol = Tolerances() if tolerances is None else _check_tol(tolerances)
    if tol.parameters != "raw":
        raise ValueError("tolerances must be on the raw errors (parameters='raw'): the exact model acts on them")
    if tol.distribution != "normal":
        raise ValueError(
            f"tolerances must be normal (distribution='normal') for the closed-form probabilities and the "
            f"synthesis, got {tol.distribution!r}"
        )
    req = _requirement(requirement)
    grid = v.integer(grid, "grid", minimum=2)
    if grid > MAX_GRID:
        raise ValueError(f"grid must be in [2, {MAX_GRID}], got {grid}")
    if not isinstance(synthesis, bool):
        raise TypeError(f"synthesis must be True or False, got {synthesis!r}")
    check_samples = v.integer(check_samples, "check_samples", minimum=1)
    gap_samples = v.integer(gap_samples, "gap_samples", minimum=2)
    if not isinstance(seed, numbers.Integral) or isinstance(seed, bool):
        raise TypeError(f"seed must be an integer, got {type(seed).__name__}")
    if not isinstance(stiffness, bool):
        raise TypeError(f"stiffness must be True or False, got {stiffness!r}")
    if wrench is not None:
        w, _ = v.poses(wrench, "wrench", width=6)
        if np.ndim(wrench) != 1:
            raise ValueError(f"wrench must have shape (6,) (force N, moment N mm), got shape {np.shape(wrench)}")
        wrench = w[0].copy()
    if req.get("deflection") is not None and wrench is None:
        raise ValueError("requirement['deflection'] (mm) needs a wrench= (the load that deflects the machines)")
    elastic = stiffness or wrench is not None or any(req.get(k) is not None for k in _ELASTIC_KEYS)
    resolved = [_resolve(e, k) for k, e in enumerate(machines)]
    labs = _labels_for(resolved, labels)

    rows, used, scales, factors, regions, volumes, counts, cpu = [], [], [], [], [], [], [], []
    for lab, m in zip(labs, resolved):
        t0 = time.process_time()
        try:
            ws = dict(m.workspace_info)
            k = 1.0
            if footing == "vtf":
                k = _vtf_factor(m, vtf, grid)
                ws = _resize(ws, k, _region_center(ws))
            vol = _region_volume(ws)
            s = 1.0 if workspace_scale is None else workspace_scale / math.cbrt(vol)
            ms = _scaled(m, s, ws)
            G = np.asarray(ms.workspace_grid(grid))
            row = _evaluate(ms, G, tol, req, synthesis, check_samples, gap_samples, seed, wrench)
            if elastic:
                row["elastic"] = _elastic_row(ms, G, req, wrench)
        except (ValueError, TypeError) as exc:
            raise type(exc)(f"machine {lab!r}: {exc}") from exc
        cpu.append(time.process_time() - t0)
        rows.append(row)
        used.append(ms)
        scales.append(s)
        factors.append(k)
        regions.append(dict(ms.workspace_info))
        volumes.append(_region_volume(ms.workspace_info))
        counts.append(len(G))

    def col(key):
        return np.array([r[key] for r in rows], dtype=float)

    def stat(key, f):
        return np.array([f(r[key]) for r in rows], dtype=float)

    allocs = tuple(r["allocation"] for r in rows)
    if synthesis:  # an allocation refused under the load (None): infinite cost, no tolerances
        cost = np.array([np.inf if a is None else a.cost for a in allocs])
        base = np.array([np.inf if a is None else a.baseline.cost for a in allocs])
        allocated = np.array(
            [[np.nan] * len(TYPES) if a is None else [a.groups[t] for t in TYPES] for a in allocs], dtype=float
        )
    else:
        cost = base = np.full(len(rows), np.nan)
        allocated = np.full((len(rows), len(TYPES)), np.nan)
    out = dict(
        labels=labs,
        machines=tuple(used),
        footing=footing,
        workspace_scale=workspace_scale,
        vtf=vtf if footing == "vtf" else None,
        scale=np.array(scales),
        region_factor=np.array(factors),
        workspaces=tuple(regions),
        volume=np.array(volumes),
        poses=np.array(counts),
        grid=grid,
        tolerances=tol,
        requirement=req,
        mu_mean=np.array([r["mu_mean"] for r in rows]),
        mu_max=np.array([r["mu_max"] for r in rows]),
        nu_mean=np.array([r["nu_mean"] for r in rows]),
        nu_max=np.array([r["nu_max"] for r in rows]),
        vtf_min=col("vtf_min"),
        vtf_max=col("vtf_max"),
        gap_position_mean=stat("gap_position", np.mean),
        gap_position_max=stat("gap_position", np.max),
        gap_orientation_mean=stat("gap_orientation", np.mean),
        gap_orientation_max=stat("gap_orientation", np.max),
        gap_failed=np.array([r["gap_failed"] for r in rows], dtype=int),
        worst_case_position_mean=col("worst_case_position_mean"),
        worst_case_position_max=col("worst_case_position_max"),
        worst_case_orientation_mean=col("worst_case_orientation_mean"),
        worst_case_orientation_max=col("worst_case_orientation_max"),
        worst_pose=np.array([r["worst_pose"] for r in rows]),
        probability_position_min=col("probability_position_min"),
        probability_position_mean=col("probability_position_mean"),
        probability_orientation_min=col("probability_orientation_min"),
        probability_orientation_mean=col("probability_orientation_mean"),
        cost=cost,
        baseline_cost=base,
        cost_ratio=_ratio(cost, base),
        allocated=allocated,
        types=TYPES,
        shares_position=np.array([r["shares_position"] for r in rows]),
        shares_orientation=np.array([r["shares_orientation"] for r in rows]),
        angle_share_position=col("angle_share_position"),
        dominant_position=tuple(r["dominant_position"] for r in rows),
        dominant_orientation=tuple(r["dominant_orientation"] for r in rows),
        cpu_seconds=np.array(cpu),
        allocations=allocs if synthesis else (),
    )
    if elastic:
        keys = (
            "available",
            "stiffness_min",
            "stiffness_min_pose",
            "rotational_stiffness_min",
            "deflection_max",
            "deflection_max_pose",
            "rotation_max",
            "meets",
            "notes",
        )
        e = {k: [r["elastic"][k] for r in rows] for k in keys}
        e["wrench"] = None if wrench is None else [float(x) for x in wrench]
        e["synthesis_under_load"] = [bool(r.get("synthesis_under_load", False)) for r in rows]
        for i, r in enumerate(rows):
            note = r.get("synthesis_note", "")
            if synthesis and wrench is not None and not e["available"][i]:
                note = "its synthesis is without the load"
            if note:
                e["notes"][i] = "; ".join(x for x in (e["notes"][i], note) if x)
        out["elastic"] = e
    best, text = _conclusion(out)
    return Comparison(**out, least_sensitive=best, conclusion=text)


def _ratio(cost: np.ndarray, base: np.ndarray) -> np.ndarray:
    """cost / base, NaN where both are infinite (an allocation refused under the load), no warning."""
    with np.errstate(invalid="ignore"):
        return cost / base


def _ranked(values: np.ndarray, labels) -> list:
    return [labels[i] for i in np.argsort(values, kind="stable")]


def _conclusion(c: dict) -> tuple[str, str]:
    """The least sensitive machine and a short text saying why (numbers of the comparison)."""
    labels = c["labels"]
    wc = c["worst_case_position_max"]
    by_wc = _ranked(wc, labels)
    e = c.get("elastic")
    required = any(c["requirement"].get(k) is not None for k in _ELASTIC_KEYS)
    meets = e["meets"] if e is not None and required else None
    # with elastic requirements: the machines that meet them first (unknown and failing ones after)
    rank_key = np.zeros(len(labels)) if meets is None else np.array([0.0 if x else 1.0 for x in meets])
    cost = c["cost"]
    if np.all(np.isfinite(cost) | np.isposinf(cost)) and np.any(np.isfinite(cost)):
        order = _ranked(cost, labels) if meets is None else [labels[i] for i in np.lexsort((cost, rank_key))]
        best = order[0]
        i = labels.index(best)
        crit = (
            f"the cheapest tolerances that meet the requirement cost {c['cost'][i]:.4g} "
            f"({c['cost_ratio'][i]:.3g} of its uniform baseline)"
        )
        others = ", ".join(f"{lab} {c['cost'][labels.index(lab)]:.4g}" for lab in order[1:])
    else:
        order = by_wc if meets is None else [labels[i] for i in np.lexsort((wc, rank_key))]
        best = order[0]
        i = labels.index(best)
        crit = f"its largest position worst case over the workspace is {wc[i]:.4g} mm"
        others = ", ".join(f"{lab} {wc[labels.index(lab)]:.4g} mm" for lab in order[1:])
    if len(labels) == 1:
        head = f"{best} alone: {crit}."
    else:
        head = f"{best} is the least sensitive of the {len(labels)} machines: {crit}" + (
            f" (then {others})." if others else "."
        )
    if len(labels) > 1 and order != by_wc:
        head += (
            " The ranking by the largest position worst case differs: " + ", ".join(by_wc) + " (the synthesis weighs "
            "every pose and both requirements; the worst case is one pose and one measure)."
        )
    if meets is not None:
        ok = [lab for lab, x in zip(labels, meets) if x]
        bad = [f"{lab} ({n})" for lab, x, n in zip(labels, meets, e["notes"]) if x is False]
        unknown = [lab for lab, x in zip(labels, meets) if x is None]
        head += (
            " Elastic requirement: "
            + (f"met by {', '.join(ok)}" if ok else "met by none of the machines")
            + (f"; not met by {', '.join(bad)}" if bad else "")
            + (f"; unknown (no elastic data) for {', '.join(unknown)}" if unknown else "")
            + (
                " (the ranking puts the machines that meet it first)."
                if ok
                else " (the ranking ignores it: no machine meets it)."
            )
        )
    why = []
    for k, lab in enumerate(labels):
        dom = ", ".join(f"{t} {100 * s:.0f} %" for t, s in c["dominant_position"][k])
        domo = ", ".join(f"{t} {100 * s:.0f} %" for t, s in c["dominant_orientation"][k][:2])
        why.append(
            f"{lab}: position error {100 * c['angle_share_position'][k]:.0f} % from angle errors, led by {dom}; "
            f"orientation led by {domo}"
        )
    return best, head + " Dominant error types (variance shares over the workspace): " + "; ".join(why) + "."
