"""The worst pose of the workspace: the error measures maximised over poses (the worst case, the
quantile or the miss probability, with cached error maps), a bounded local search from the worst grid
points, and Machine.worst_pose (docs/math.md#synthesis)."""

from __future__ import annotations

import math

import numpy as np

from . import _core, _workspace
from . import _validate as v
from ._error_map import _ball_probability, _ball_quantile, _error_map
from ._optional import require
from ._tolerance import Tolerances, _check_tol
from ._workspace import MEASURES, WORST_POSE_KINDS, WorstPose


class _Measure:
    """A scalar error measure at poses, "larger is worse", with cached error maps.

    kind "worst_case": the exact worst case over the tolerance box; "quantile": the q-quantile of the
    error norm (normal errors); "probability": 1 - P(|error| <= threshold)."""

    def __init__(self, machine, parameters: str, measure: str, kind: str, level=None, prob=None):
        self.machine, self.parameters = machine, parameters
        self.rows = slice(0, 3) if measure == "position" else slice(3, 6)
        self.measure, self.kind, self.level = measure, kind, level
        self.T = None if prob is None else prob.T
        self.sel = None if prob is None else prob.sel
        self.elastic = None if prob is None else getattr(prob, "elastic", None)

    def jac(self, P: np.ndarray) -> np.ndarray:
        J = _error_map(self.machine, P, self.parameters)[:, self.rows]
        if self.elastic is not None:
            J = J * self.elastic.factors(P)[:, self.rows, None]
        return J if self.T is None else J @ self.T

    def score_j(self, Jm: np.ndarray, t: np.ndarray, k_sigma: float, P: np.ndarray | None = None) -> np.ndarray:
        if self.kind == "worst_case":
            d = _core.worst_case(self.machine._core, P, t, "uniform", 3.0, self.parameters)
            if self.elastic is not None:
                return np.asarray(d[self.measure]) * self.elastic.factors(P)[:, self.rows.start]
            return np.asarray(d[self.measure])
        var = (t / k_sigma) ** 2
        if self.sel is not None:
            var = var[self.sel]
        if self.kind == "quantile":
            return _ball_quantile(Jm, var, self.level)
        return 1.0 - _ball_probability(Jm, var, self.level)

    def score(self, P: np.ndarray, t: np.ndarray, k_sigma: float) -> np.ndarray:
        P = np.ascontiguousarray(P, dtype=float)
        return self.score_j(None if self.kind == "worst_case" else self.jac(P), t, k_sigma, P)

    def worst_signs(self, P: np.ndarray, t: np.ndarray) -> np.ndarray:
        """(N, K) the sign vectors of the box vertices that maximise the error at P."""
        d = _core.worst_case(self.machine._core, np.ascontiguousarray(P), t, "uniform", 3.0, self.parameters)
        e = np.asarray(d[f"{self.measure}_errors"])
        return np.where(e < 0, -1.0, 1.0)


def _local_maximise(machine, meas: _Measure, t: np.ndarray, k_sigma: float, start: np.ndarray):
    """Bounded local search (L-BFGS-B, central differences in one batch) for the largest score."""
    minimize = require("scipy.optimize", "synthesis", "m.allocate_tolerances").minimize

    ws = machine.workspace_info
    lo, hi = np.array(ws["lo"], float), np.array(ws["hi"], float)
    size = float(np.max(hi - lo))
    h = 1e-5 * size
    if ws["type"] == "box":

        def to_pose(z):
            return np.atleast_2d(z)

        z0, zb = start.copy(), list(zip(lo, hi))
        scale = np.ones(3)
    else:
        c = 0.5 * (lo[:2] + hi[:2])
        R = float(ws["radius"])

        def to_pose(z):
            z = np.atleast_2d(z)
            return np.column_stack([c[0] + z[:, 0] * np.cos(z[:, 1]), c[1] + z[:, 0] * np.sin(z[:, 1]), z[:, 2]])

        d = start[:2] - c
        z0 = np.array([np.hypot(*d), math.atan2(d[1], d[0]), start[2]])
        zb = [(0.0, R), (None, None), (lo[2], hi[2])]
        scale = np.array([1.0, 1.0 / max(R, 1e-9), 1.0])

    def f(z):
        Z = np.vstack([z] + [z + s * h * scale[i] * np.eye(3)[i] for i in range(3) for s in (1, -1)])
        for i, (a, b) in enumerate(zb):  # keep the stencil inside the bounds
            if a is not None:
                Z[:, i] = np.clip(Z[:, i], a, b)
        try:
            s = meas.score(to_pose(Z), t, k_sigma)
        except _DeflectionExceeds:
            raise
        except ValueError:
            return np.inf, np.zeros(3)
        g = np.array([(s[1 + 2 * i] - s[2 + 2 * i]) / max(Z[1 + 2 * i, i] - Z[2 + 2 * i, i], 1e-300) for i in range(3)])
        return -s[0], -g

    res = minimize(f, z0, jac=True, method="L-BFGS-B", bounds=zb, options={"maxiter": 60, "ftol": 1e-12, "gtol": 1e-12})
    pose = to_pose(res.x)[0]
    return pose, float(meas.score(pose[None], t, k_sigma)[0])


def _search_worst(
    machine,
    meas: _Measure,
    t: np.ndarray,
    k_sigma: float,
    grid: np.ndarray,
    starts: int = 3,
    scores: np.ndarray | None = None,
):
    """(index of the worst grid pose, worst pose found, its score): grid scan, then local searches
    from the `starts` worst grid poses."""
    if scores is None:
        scores = meas.score(grid, t, k_sigma)
    order = np.argsort(-scores)
    best_pose, best = grid[order[0]].copy(), float(scores[order[0]])
    for k in order[:starts]:
        pose, s = _local_maximise(machine, meas, t, k_sigma, grid[k])
        if s > best and _workspace._inside(machine, pose[None])[0]:
            best_pose, best = pose, s
    return int(order[0]), best_pose, best


def worst_pose(
    machine,
    tol: Tolerances,
    measure: str = "position",
    kind: str = "worst_case",
    threshold: float | None = None,
    n: int = 11,
) -> WorstPose:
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
    grid = _workspace.workspace_grid(machine, n)
    meas = _Measure(machine, tol.parameters, measure, kind, threshold)
    t = np.asarray(tol.values, float)
    gk, pose, score = _search_worst(machine, meas, t, tol.k_sigma, grid, starts=3)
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


class _DeflectionExceeds(ValueError):
    """The elastic deflection alone reaches the requirement at a pose (nothing is left to the tolerances)."""
