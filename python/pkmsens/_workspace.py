"""Workspace tools: grids of the declared workspace, membership, and the search for the worst pose
(docs/math.md#synthesis). Mixed into Machine."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, overload

import numpy as np

from . import _labels
from . import _validate as v
from ._result import Result
from ._typing import BoolArray1, Pose, PoseBatch, PoseGrid, Poses

if TYPE_CHECKING:
    from ._tolerance import Tolerances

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


class WorkspaceMixin:
    """workspace_grid, contains and worst_pose for a Machine (lengths mm, angles rad)."""

    # ---- grids and membership ----------------------------------------------------------------
    def workspace_grid(self, n: int = 11) -> PoseGrid:
        """Poses on a grid of the declared workspace, boundary included.

        Box: n points per axis (n^3 poses). Cylinder: n levels in z, each with n rings of radii
        R j / (n - 1) carrying max(1, 6 j) equally spaced points (about uniform density, the rim
        included): n (1 + 3 n (n - 1)) poses.

        Parameters
        ----------
        n : int, optional
            Points per axis (>= 2).

        Returns
        -------
        PoseGrid
            (M, 3) poses, mm.

        Raises
        ------
        ValueError
            n < 2.

        Examples
        --------
        >>> import pkmsens
        >>> pkmsens.Orthoglide().workspace_grid(3).shape
        (27, 3)
        """
        n = v.integer(n, "n", minimum=2)
        if n > 201:
            raise ValueError(f"n must be <= 201 (at most 201^3 poses), got {n}")
        ws = self.workspace_info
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

    @overload
    def contains(self, p: Pose) -> bool: ...
    @overload
    def contains(self, p: PoseBatch) -> BoolArray1: ...
    @overload
    def contains(self, p: Poses) -> bool | BoolArray1: ...
    def contains(self, p: Poses) -> bool | BoolArray1:
        """Whether poses lie in the declared workspace (boundary included).

        Parameters
        ----------
        p : array_like
            One pose (3,) or a batch (N, 3), mm.

        Returns
        -------
        bool or ndarray
            A bool for one pose, a bool array (N,) for a batch.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> m.contains(m.O), m.contains([[0, 0, 0], [500, 0, 0]]).tolist()
        (True, [True, False])
        """
        P, single = v.poses(p)
        inside = self._inside(P)
        return bool(inside[0]) if single else inside

    def _inside(self, P: np.ndarray) -> np.ndarray:
        ws = self.workspace_info
        lo, hi = np.array(ws["lo"], float), np.array(ws["hi"], float)
        slack = _INSIDE_RTOL * max(1.0, float(np.max(np.abs(np.concatenate([lo, hi])))))
        if ws["type"] == "box":
            return np.all((P >= lo - slack) & (P <= hi + slack), axis=1)
        center = 0.5 * (lo[:2] + hi[:2])
        r2 = np.sum((P[:, :2] - center) ** 2, axis=1)
        radius = float(ws["radius"])
        return (r2 <= (radius + slack) ** 2) & (P[:, 2] >= lo[2] - slack) & (P[:, 2] <= hi[2] + slack)

    def _warn_outside(self, P: np.ndarray, name: str = "p") -> None:
        """One UserWarning per call when some of the poses P (N, 3) are outside the workspace."""
        outside = ~self._inside(P)
        if np.any(outside):
            k = int(np.argmax(outside))
            warnings.warn(
                f"{int(outside.sum())} of the {len(P)} poses in {name} lie outside the declared "
                f"workspace of {self.name} (first: {name}[{k}] = {tuple(np.round(P[k], 6))} mm); "
                "the results are computed anyway",
                UserWarning,
                stacklevel=3,
            )

    # ---- worst pose ----------------------------------------------------------------------------
    def worst_pose(
        self,
        tol: Tolerances,
        measure: str = "position",
        kind: str = "worst_case",
        threshold: float | None = None,
        n: int = 11,
    ) -> WorstPose:
        """The pose of the workspace where the error is worst, for tolerances tol: a grid of n points
        per axis (``workspace_grid(n)``) and a bounded local search (L-BFGS-B) from its worst poses.
        Needs scipy (``pip install "pkmsens[synthesis]"``).

        Parameters
        ----------
        tol : Tolerances
            The tolerances.
        measure : {"position", "orientation"}, optional
            |dp| (mm) or |dtheta| (rad).
        kind : {"worst_case", "probability"}, optional
            The largest exact worst case over the tolerance box, or the smallest closed-form
            P(|error| <= threshold) (normal errors).
        threshold : float or None, optional
            The threshold of kind="probability", mm or rad.
        n : int, optional
            Grid points per axis.

        Returns
        -------
        WorstPose
            pose (mm), value, and the grid's worst pose and value.

        Raises
        ------
        ValueError
            An unknown measure or kind, or kind="probability" without a threshold.
        ImportError
            scipy is not installed.

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> w = m.worst_pose(pkmsens.Tolerances(), n=3)
        >>> w.value >= m.worst_case(m.O, pkmsens.Tolerances()).position
        True
        """
        from ._synthesis import _Measure, _search_worst
        from ._tolerance import _check_tol

        tol = _check_tol(tol)
        v.choice(measure, "measure", MEASURES)
        v.choice(kind, "kind", WORST_POSE_KINDS)
        if kind == "probability":
            if threshold is None:
                raise ValueError("kind='probability' needs threshold= (mm for the position, rad for the orientation)")
            threshold = v.positive(threshold, "threshold")
            if tol.distribution != "normal":
                raise ValueError(f"kind='probability' needs distribution='normal', got {tol.distribution!r}")
        elif threshold is not None:
            raise ValueError("threshold= is only used with kind='probability'")
        grid = self.workspace_grid(n)
        meas = _Measure(self, tol.parameters, measure, kind, threshold)
        t = np.asarray(tol.values, float)
        gk, pose, score = _search_worst(self, meas, t, tol.k_sigma, grid, starts=3)
        grid_score = meas.score(grid[gk : gk + 1], t, tol.k_sigma)[0]
        # score is "larger is worse": the worst case itself, or 1 - P for probabilities
        to_value = (lambda s: float(s)) if kind == "worst_case" else (lambda s: float(1.0 - s))
        return WorstPose(
            pose=pose,
            value=to_value(score),
            grid_pose=grid[gk].copy(),
            grid_value=to_value(grid_score),
            measure=measure,
            kind=kind,
        )
