"""Workspace tools: grids of the declared workspace and membership (docs/math.md#synthesis);
the worst-pose search is in _worst_pose. pkmsens.Machine's workspace methods forward here."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from . import _labels
from . import _validate as v
from ._result import Result
from ._typing import BoolArray1, PoseGrid, Poses

if TYPE_CHECKING:
    pass

MEASURES = ("position", "orientation")
WORST_POSE_KINDS = ("worst_case", "probability")
_INSIDE_RTOL = 1e-9  # relative slack of contains(): poses on the boundary are inside


@dataclass(frozen=True, eq=False, repr=False)
class WorstPose(Result):
    """The pose of the workspace where an error measure is worst.

    pose (3,) mm; value: the measure there (worst case: max |dp| in mm or max |dtheta| in rad over
    the tolerance box; probability: P(|error| <= threshold)); grid_pose and grid_value: the worst
    pose of the grid the search started from; measure and kind as asked."""

    _UNITS = {
        "pose": "mm",
        "grid_pose": "mm",
        "value": "mm, rad or probability (by kind and measure)",
        "grid_value": "mm, rad or probability",
    }

    pose: np.ndarray
    value: float
    grid_pose: np.ndarray
    grid_value: float
    measure: str
    kind: str

    def to_dataframe(self) -> Any:
        """One row: the worst pose x, y, z (mm) and its value, the grid's worst pose and value,
        measure and kind.

        Returns
        -------
        pandas.DataFrame

        Raises
        ------
        ImportError
            pandas is not installed (``pip install "pkmsens[pandas]"``).
        """
        pd = _labels.pandas()
        p, g = np.asarray(self.pose, float), np.asarray(self.grid_pose, float)
        row = {"x": p[0], "y": p[1], "z": p[2], "value": float(self.value)}
        row.update(grid_x=g[0], grid_y=g[1], grid_z=g[2], grid_value=float(self.grid_value))
        row.update(measure=self.measure, kind=self.kind)
        return pd.DataFrame([row])


def workspace_grid(machine, n: int = 11) -> PoseGrid:
    n = v.integer(n, "n", minimum=2)
    if n > 201:
        raise ValueError(f"n must be <= 201 (at most 201^3 poses), got {n}")
    ws = machine.workspace_info
    lo, hi = np.array(ws["lo"], float), np.array(ws["hi"], float)
    if ws["type"] == "box":
        axes = [np.linspace(lo[i], hi[i], n) for i in range(3)]
        X, Y, Z = np.meshgrid(*axes, indexing="ij")
        return PoseGrid(np.column_stack([X.ravel(), Y.ravel(), Z.ravel()]))
    center = 0.5 * (lo[:2] + hi[:2])
    radius = float(ws["radius"])
    ring = [center]
    for j in range(1, n):
        phi = 2 * np.pi * np.arange(6 * j) / (6 * j)
        ring.extend(center + radius * j / (n - 1) * np.column_stack([np.cos(phi), np.sin(phi)]))
    ring = np.array(ring)
    z = np.linspace(lo[2], hi[2], n)
    return PoseGrid(np.column_stack([np.tile(ring, (n, 1)), np.repeat(z, len(ring))]))


def contains(machine, p: Poses) -> bool | BoolArray1:
    P, single = v.poses(p)
    inside = _inside(machine, P)
    return bool(inside[0]) if single else inside


def _inside(machine, P: np.ndarray) -> np.ndarray:
    ws = machine.workspace_info
    lo, hi = np.array(ws["lo"], float), np.array(ws["hi"], float)
    slack = _INSIDE_RTOL * max(1.0, float(np.max(np.abs(np.concatenate([lo, hi])))))
    if ws["type"] == "box":
        return np.all((P >= lo - slack) & (P <= hi + slack), axis=1)
    center = 0.5 * (lo[:2] + hi[:2])
    r2 = np.sum((P[:, :2] - center) ** 2, axis=1)
    radius = float(ws["radius"])
    return (r2 <= (radius + slack) ** 2) & (P[:, 2] >= lo[2] - slack) & (P[:, 2] <= hi[2] + slack)


def _warn_outside(machine, P: np.ndarray, name: str = "p") -> None:
    outside = ~_inside(machine, P)
    if np.any(outside):
        k = int(np.argmax(outside))
        warnings.warn(
            f"{int(outside.sum())} of the {len(P)} poses in {name} lie outside the declared "
            f"workspace of {machine.name} (first: {name}[{k}] = {tuple(np.round(P[k], 6))} mm); "
            "the results are computed anyway",
            UserWarning,
            stacklevel=v.caller_stacklevel(),
        )
