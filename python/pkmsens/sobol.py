"""Variance-based global sensitivity: Sobol first-order and total indices of the pose error norms |dp| and
|dtheta| on the exact model at one pose (docs/math.md#sobol).

The estimator is pick-freeze (Saltelli 2010 for the first-order numerator, Jansen 1999 for the total) with
the linear model as a control variate: the exact model f (Newton on the closure, ``machine.pose_error``) is
evaluated on a small paired sample and the linear model g (|J e|, the raw Jacobian) on a large one, and

    E[f_B (f_ABi - f_A)] = E[g_B (g_ABi - g_A)] + E[f_B (f_ABi - f_A) - g_B (g_ABi - g_A)]

with the first term from the large sample (cheap: g_ABi = |J e_A + J_:i (e_Bi - e_Ai)|) and the second, whose
terms are small because f and g differ by the linearisation error only, from the small one. Every
expectation is unbiased for the exact model's; the confidence intervals are a bootstrap over both samples
(rows of the small one, batches of the large one).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _core
from ._tolerance import Tolerances

OUTPUTS = ("position", "orientation")


@dataclass(frozen=True)
class SobolIndices:
    """Sobol indices of |dp| (row 0) and |dtheta| (row 1) at one pose.

    labels: the inputs (raw parameters or groups); first, total: (2, k); first_ci, total_ci: (2, k, 2) bootstrap
    percentile intervals at ``confidence``; mean, variance: (2,) of the exact outputs (mm, rad);
    n_exact / n_linear: the paired sample sizes of the exact and the linear model (model evaluations:
    n_exact * (k + 2) exact, n_linear * (k + 2) linear)."""

    labels: tuple
    first: np.ndarray
    total: np.ndarray
    first_ci: np.ndarray
    total_ci: np.ndarray
    mean: np.ndarray
    variance: np.ndarray
    n_exact: int
    n_linear: int
    confidence: float
    bootstrap: int
    outputs: tuple = OUTPUTS
    method: str = field(default="pick-freeze (Saltelli 2010 first order, Jansen total), linear control variate")

    @property
    def half_width(self) -> float:
        """The largest half-width of any interval (first and total, both outputs)."""
        return float(max(np.max(np.diff(self.first_ci, axis=-1)), np.max(np.diff(self.total_ci, axis=-1))) / 2)

    def to_dict(self) -> dict:
        """The indices as plain JSON-serialisable data.

        Returns
        -------
        dict
            labels, sample sizes, and per output the first-order and total indices with their intervals.
        """
        out = {"labels": list(self.labels), "n_exact": self.n_exact, "n_linear": self.n_linear}
        for j, o in enumerate(self.outputs):
            out[o] = {
                "first": dict(zip(self.labels, self.first[j].tolist())),
                "total": dict(zip(self.labels, self.total[j].tolist())),
                "first_ci": dict(zip(self.labels, self.first_ci[j].tolist())),
                "total_ci": dict(zip(self.labels, self.total_ci[j].tolist())),
                "mean": float(self.mean[j]),
                "variance": float(self.variance[j]),
            }
        return out


def _groups(groups, labels):
    labels = list(labels)
    if groups is None:
        return labels, [[j] for j in range(len(labels))]
    if isinstance(groups, str):
        if groups != "type":
            raise ValueError(f"groups must be None, 'type' or a dict {{name: [labels]}}, got {groups!r}")
        kinds = list(dict.fromkeys(lab[:-1] for lab in labels))
        return kinds, [[j for j, lab in enumerate(labels) if lab[:-1] == k] for k in kinds]
    if not isinstance(groups, dict) or not groups:
        raise ValueError("groups must be None, 'type' or a non-empty dict {name: [labels]}")
    names, cols, seen = [], [], set()
    for name, members in groups.items():
        if isinstance(members, str):
            members = [members]
        idx = []
        for lab in members:
            if lab not in labels:
                raise ValueError(f"group {name!r}: unknown parameter {lab!r} (allowed: the 60 RAW_PARAMETERS)")
            if lab in seen:
                raise ValueError(f"group {name!r}: parameter {lab!r} is in two groups")
            seen.add(lab)
            idx.append(labels.index(lab))
        if not idx:
            raise ValueError(f"group {name!r} is empty")
        names.append(str(name))
        cols.append(idx)
    return names, cols


def _draw(rng, n, tol):
    """(n, 60) raw errors of the tolerances' distribution (normal sigma = t/k_sigma, or uniform +-t)."""
    if tol.distribution == "normal":
        return rng.standard_normal((n, 60)) * np.asarray(tol.sigma, float)
    if tol.distribution == "uniform":
        return rng.uniform(-1.0, 1.0, (n, 60)) * np.asarray(tol.values, float)
    raise ValueError(f"sobol_indices: distribution {tol.distribution!r} is not supported (normal or uniform)")


def _norms(X):
    return np.sqrt(np.einsum("...j,...j->...", X, X))


def sobol_indices(
    machine: Any,
    pose: Any,
    tolerances: Any,
    n: int = 2000,
    *,
    n_linear: int = 200_000,
    groups: str | Mapping[str, Sequence[str]] | None = None,
    bootstrap: int = 200,
    confidence: float = 0.95,
    seed: int = 0,
) -> SobolIndices:
    """Sobol first-order and total indices of |dp| and |dtheta| at ``pose`` on the exact model
    (docs/math.md#sobol).

    tolerances: a Tolerances on the 60 raw parameters (normal or uniform). n: the paired sample of the exact
    model (n * (k + 2) Newton solves, k inputs); n_linear: the paired sample of the linear control variate.
    groups: None (each of the 60 raw parameters), "type" (the 20 kinds, three legs together) or
    {name: [raw labels]} (disjoint). bootstrap: replicates of the confidence intervals (0: none).

    Parameters
    ----------
    machine : Machine
        The machine.
    pose : array_like
        One pose (3,), mm.
    tolerances : Tolerances
        On the 60 raw parameters, normal or uniform.
    n : int, optional
        The paired sample of the exact model (>= 100).
    n_linear : int, optional
        The paired sample of the linear control variate (>= 1000).
    groups : None, "type" or mapping, optional
        The inputs whose indices are estimated.
    bootstrap : int, optional
        Bootstrap replicates of the confidence intervals (0: none).
    confidence : float, optional
        The level of the intervals.
    seed : int, optional
        The seed of the samples.

    Returns
    -------
    SobolIndices
        first, total (per output |dp|, |dtheta|), their intervals, labels, sample sizes.
    """
    if not isinstance(tolerances, Tolerances):
        raise TypeError(f"tolerances must be a pkmsens.Tolerances, got {type(tolerances).__name__}")
    if tolerances.parameters != "raw":
        raise ValueError("sobol_indices needs tolerances on the 60 raw parameters (parameters='raw')")
    for name, val, lo in (("n", n, 100), ("n_linear", n_linear, 1000), ("bootstrap", bootstrap, 0)):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < lo:
            raise ValueError(f"{name} must be an integer >= {lo}, got {val!r}")
    if n_linear < n:
        raise ValueError(f"n_linear ({n_linear}) must be at least n ({n})")
    if not (isinstance(confidence, (int, float)) and 0 < confidence < 1):
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    p = np.asarray(pose, float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError(f"pose must be 3 finite coordinates (mm), got {pose!r}")
    names, cols = _groups(groups, tuple(_core.RAW_PARAMETERS))
    k = len(cols)
    J6 = np.asarray(machine.raw_jacobian(p), float)  # (6, 60)
    rng = np.random.default_rng(seed)
    A = _draw(rng, n_linear, tolerances)
    B = _draw(rng, n_linear, tolerances)
    # ---- linear model on the large sample: g = |J e| (position rows 0..2, orientation rows 3..5)
    JA, JB = A @ J6.T, B @ J6.T  # (N, 6)
    gA = np.stack([_norms(JA[:, :3]), _norms(JA[:, 3:])])  # (2, N)
    gB = np.stack([_norms(JB[:, :3]), _norms(JB[:, 3:])])
    c0 = np.concatenate([gA, gB], axis=1).mean(axis=1)[:, None]  # (2, 1): the estimators are shift-invariant
    gAc, gBc = gA - c0, gB - c0
    # batches of the large sample: the bootstrap resamples batches (their sums carry its sampling error at a
    # fraction of the cost of resampling every row); the first n rows are also kept row by row
    nb = max(50, min(2000, n_linear // 100))
    starts = np.linspace(0, n_linear, nb + 1).astype(int)
    size = np.diff(starts).astype(float)
    Ub, Tb = np.empty((k, 2, nb)), np.empty((k, 2, nb))
    Ug, Tg = np.empty((k, 2, n)), np.empty((k, 2, n))
    for i, c in enumerate(cols):
        X = JA + (B[:, c] - A[:, c]) @ J6[:, c].T
        gABc = np.stack([_norms(X[:, :3]), _norms(X[:, 3:])]) - c0
        u = gBc * (gABc - gAc)
        t = 0.5 * (gAc - gABc) ** 2
        Ub[i], Tb[i] = np.add.reduceat(u, starts[:-1], axis=1), np.add.reduceat(t, starts[:-1], axis=1)
        Ug[i], Tg[i] = u[:, :n], t[:, :n]
    V1 = 0.5 * (gAc + gBc)
    V2 = 0.5 * (gAc**2 + gBc**2)
    V1b, V2b = np.add.reduceat(V1, starts[:-1], axis=1), np.add.reduceat(V2, starts[:-1], axis=1)
    # ---- exact model on the first n rows of the same sample
    a, b = A[:n], B[:n]
    P = np.repeat(p[None, :], n, axis=0)

    def exact(E):
        dp, th = machine.pose_error(P, E)
        y = np.stack([_norms(np.asarray(dp, float)), _norms(np.asarray(th, float))])
        if not np.all(np.isfinite(y)):
            bad = int(np.sum(~np.all(np.isfinite(y), axis=0)))
            raise ValueError(
                f"sobol_indices: the exact model failed for {bad} of {n} error sets (tolerances too large for "
                "Newton on the closure?)"
            )
        return y - c0

    fAc, fBc = exact(a), exact(b)
    Uf, Tf = np.empty((k, 2, n)), np.empty((k, 2, n))
    for i, c in enumerate(cols):
        E = a.copy()
        E[:, c] = b[:, c]
        fABc = exact(E)
        Uf[i] = fBc * (fABc - fAc) - Ug[i]  # the correction f - g, paired rows
        Tf[i] = 0.5 * (fAc - fABc) ** 2 - Tg[i]
    Vf1 = 0.5 * (fAc + fBc) - V1[:, :n]
    Vf2 = 0.5 * (fAc**2 + fBc**2) - V2[:, :n]

    def estimate(cb, wf):
        """Indices for batch counts cb (large sample) and row weights wf (small, summing to 1)."""
        rows = float(cb @ size)
        m1 = (V1b @ cb) / rows + Vf1 @ wf
        m2 = (V2b @ cb) / rows + Vf2 @ wf
        var = m2 - m1**2
        return ((Ub @ cb) / rows + Uf @ wf) / var, ((Tb @ cb) / rows + Tf @ wf) / var, var, m1

    S, ST, var, m1 = estimate(np.ones(nb), np.full(n, 1.0 / n))
    if np.any(var <= 0):
        raise ValueError("sobol_indices: the output has no variance at this pose (all tolerances zero?)")
    mean = c0[:, 0] + m1
    lo_q, hi_q = (1 - confidence) / 2, 1 - (1 - confidence) / 2
    if bootstrap:
        Sb = np.empty((bootstrap, k, 2))
        STb = np.empty((bootstrap, k, 2))
        for r in range(bootstrap):
            cb = np.bincount(rng.integers(0, nb, nb), minlength=nb).astype(float)
            wf = np.bincount(rng.integers(0, n, n), minlength=n) / n
            Sb[r], STb[r], _, _ = estimate(cb, wf)
        first_ci = np.quantile(Sb, [lo_q, hi_q], axis=0).transpose(2, 1, 0)  # (2 outputs, k, 2)
        total_ci = np.quantile(STb, [lo_q, hi_q], axis=0).transpose(2, 1, 0)
    else:
        first_ci = np.full((2, k, 2), np.nan)
        total_ci = np.full((2, k, 2), np.nan)
    return SobolIndices(
        labels=tuple(names),
        first=S.T.copy(),
        total=ST.T.copy(),
        first_ci=first_ci,
        total_ci=total_ci,
        mean=np.asarray(mean, float),
        variance=np.asarray(var, float),
        n_exact=int(n),
        n_linear=int(n_linear),
        confidence=float(confidence),
        bootstrap=int(bootstrap),
    )
