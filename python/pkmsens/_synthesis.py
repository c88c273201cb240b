"""Tolerance synthesis: the cheapest tolerances that meet an accuracy requirement everywhere in a set
of poses, plus the contributions of each parameter
(docs/math.md#synthesis, docs/math.md#cost-model, docs/math.md#contributions); pkmsens.Machine's
synthesis methods forward here.

Method. The variables are one tolerance x_g per group of parameters (t = A x, A the 0/1
membership matrix), optimised on u = log x (the cost b / t is convex in u and the requirements are
homogeneous of degree 1 in t, so log is their natural scale). The requirement at a pose is, per
measure (position |dp|, orientation |dtheta|):
  * probabilistic: the P_req-quantile of |error| is <= eps, i.e. P(|error| <= eps) >= P_req, for
    normal errors (sigma = t / k_sigma) on the linear model: a generalized chi-square quantile with
    the eigenvalues of J S J^T as weights; its gradient comes from the derivatives of the CDF with
    respect to the eigenvalues (d lambda_i / d sigma_k^2 = (u_i . J_:k)^2) and the threshold;
  * worst case: max over the tolerance box of |J e| <= eps (exact zonotope); for a fixed vertex s of
    the box, |J (s * t)| <= eps is a smooth convex constraint, and the worst case is the max over s.
SciPy's SLSQP solves the problem on a growing set of cuts (pose, and for the worst case the
maximising vertex): after each solve the whole pose set is scanned, and (for the workspace) a bounded
local search looks for the worst pose between grid points; violated poses become new cuts until none
is violated. The final tolerances are scaled by the (tiny) remaining excess so that every evaluated
pose meets the requirement (both requirements are homogeneous of degree 1 in t).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import numbers
import threading
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _calibration, _core, _joint, _stiffness, _workspace, specification
from . import _labels as _labels_mod
from . import _validate as v
from ._error_map import (
    _ball_probability,
    _ball_quantile,
    _error_map,
    _labels,
    _std_factor,
    _unit,
    describe_distribution,
)
from ._features import physical_types
from ._least_squares import CalibrationDesign, _check_measurements
from ._mc_result import quiet_failed_samples
from ._optional import require
from ._result import Result
from ._tolerance import Tolerances, WorstCase, _check_tol, _computed_tolerances, _context
from ._typing import Poses, SeedLike
from ._worst_pose import _DeflectionExceeds, _Measure, _search_worst
from .measurements import Measurements

REFERENCE_LENGTH = 0.05  # mm, the paper's length tolerance
REFERENCE_ANGLE = math.radians(0.03)  # rad, the paper's angle tolerance
COST_MODELS = ("reciprocal", "power", "exponential")
GROUPINGS = ("type", "parameter", "physical")
_FEASIBILITY_RTOL = 1e-6  # a pose violates when its error exceeds eps by more than this (relative)
_ACTIVE_RTOL = 1e-3  # a cut is active when its error is within this of eps (relative)


# ---- the linear error maps and the closed forms ---------------------------------------------------


# ---- the elastic share of a requirement (a wrench: docs/synthesis.md#deflection) ------------------------


class _Elastic:
    """The deterministic elastic deflection of the tool point under a constant wrench (linear, the
    machine's elastic data: Machine.deflection) and the thresholds it leaves to the geometric errors:
    eps - |dp_el(p)| (position) and eps - |dtheta_el(p)| (orientation), per pose. By the triangle
    inequality |dp_geo + dp_el| <= |dp_geo| + |dp_el|, so meeting the reduced threshold with the
    geometric error meets the requirement with both (conservative: exact when they are aligned).

    The geometric measures (worst case, quantile) are homogeneous of degree 1 in the error map, so
    a per-pose threshold eps_eff(p) is the common threshold eps on the error map scaled by
    eps / eps_eff(p): ``factors`` gives that scaling per row (N, 6)."""

    def __init__(self, machine, wrench, eps_p, eps_o):
        W, _ = v.poses(wrench, "wrench", width=6)
        if W.shape != (1, 6) or np.ndim(wrench) != 1:
            raise ValueError(
                f"wrench must have shape (6,): (force N, moment N mm) at the tool point, base frame; got shape "
                f"{np.shape(wrench)}"
            )
        self.machine = machine
        self.wrench = W[0].copy()
        self.eps = {"position": eps_p, "orientation": eps_o}
        self.seen = {"position": (0.0, None), "orientation": (0.0, None)}  # the largest deflection evaluated

    def norms(self, P: np.ndarray) -> dict:
        """{measure: (N,)} |dp_el| (mm) and |dtheta_el| (rad) at the poses P (N, 3)."""
        P = np.ascontiguousarray(np.atleast_2d(P), dtype=float)
        d = _stiffness.deflection(self.machine, P, self.wrench)
        out = {
            "position": np.linalg.norm(np.atleast_2d(d.dp), axis=1),
            "orientation": np.linalg.norm(np.atleast_2d(d.dtheta), axis=1),
        }
        for name, x in out.items():
            if len(x):
                k = int(np.argmax(x))
                if x[k] > self.seen[name][0]:
                    self.seen[name] = (float(x[k]), P[k].copy())
        return out

    def thresholds(self, P: np.ndarray) -> dict:
        """{measure: (N,)} what the requirement leaves to the geometric errors at each pose (only the
        required measures); _DeflectionExceeds where the deflection alone reaches the requirement."""
        P = np.ascontiguousarray(np.atleast_2d(P), dtype=float)
        n = self.norms(P)
        out = {}
        for name, eps in self.eps.items():
            if eps is None:
                continue
            left = eps - n[name]
            if np.any(left <= 0):
                k = int(np.argmin(left))
                unit = "mm" if name == "position" else "rad"
                what = "|dp|" if name == "position" else "|dtheta|"
                raise _DeflectionExceeds(
                    f"wrench: the elastic deflection alone, {what} = {n[name][k]:.6g} {unit} at pose "
                    f"{tuple(float(x) for x in np.round(P[k], 4))} mm under the wrench "
                    f"{tuple(float(x) for x in self.wrench)} (N, N mm), reaches the required {name} = {eps:g} "
                    f"{unit}: nothing is left for the geometric errors (the tolerances may only use "
                    f"{name} - {what}_elastic); lower the load, stiffen the machine or loosen the requirement"
                )
            out[name] = left
        return out

    def factors(self, P: np.ndarray) -> np.ndarray:
        """(N, 6): eps / (eps - |d_el(p)|) on the rows of each required measure, 1 elsewhere."""
        th = self.thresholds(P)
        F = np.ones((len(np.atleast_2d(P)), 6))
        for name, left in th.items():
            r = 3 * (name == "orientation")
            F[:, r : r + 3] = (self.eps[name] / left)[:, None]
        return F

    def summary(self, P: np.ndarray) -> dict:
        """The elastic share recorded in Allocation.requirement["elastic"] (over the poses P and every
        pose evaluated)."""
        if len(P):
            self.norms(P)
        out = {
            "wrench": [float(x) for x in self.wrench],
            "model": "linear deflection K^-1 w (Machine.deflection), the machine's elastic data",
            "rule": "per pose, the geometric error must meet eps - |d_elastic(p)| (triangle inequality: conservative)",
        }
        for name in ("position", "orientation"):
            x, at = self.seen[name]
            out[f"{name}_max"] = x
            out[f"{name}_at"] = None if at is None else [float(c) for c in at]
            eps = self.eps[name]
            out[f"{name}_share"] = None if eps is None else x / eps
        return out


def _elastic_map(machine, prob, P: np.ndarray) -> np.ndarray:
    """The error map (N, 6, K) at P, with the rows scaled by the elastic factors when a wrench is given."""
    J = _error_map(machine, P, prob.parameters)
    if getattr(prob, "elastic", None) is not None:
        J = J * prob.elastic.factors(P)[:, :, None]
    return J


# ---- one error measure over poses -----------------------------------------------------------------


# ---- results ---------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False, repr=False)
class Contributions(Result):
    """Per-parameter contributions to the pose error at a pose (a batch adds a leading N axis).

    labels (K,): parameter labels (RAW_PARAMETERS, or POSITION_PARAMETERS for paper tolerances);
    variance_position / variance_orientation (K,): the share t_k^2 |J_:k|^2 / sum of the variance of
    dp / of dtheta (sums to 1); worst_case_position (mm) / worst_case_orientation (rad) (K,): the
    contribution t_k |J_:k| to the worst-case bound; order_position / order_orientation: indices
    sorting the variance shares from largest to smallest. ``ranking()`` lists (label, value) sorted."""

    _UNITS = {
        "variance_position": "share of the variance (sums to 1)",
        "variance_orientation": "share of the variance (sums to 1)",
        "worst_case_position": "mm",
        "worst_case_orientation": "rad",
    }

    labels: tuple
    variance_position: np.ndarray
    variance_orientation: np.ndarray
    worst_case_position: np.ndarray
    worst_case_orientation: np.ndarray
    order_position: np.ndarray
    order_orientation: np.ndarray

    def to_dataframe(self) -> Any:
        """One row per parameter (a (pose, parameter) index for a batch): the variance shares and the
        worst-case contributions (mm, rad; ``df.attrs["units"]``).

        Returns
        -------
        pandas.DataFrame

        Raises
        ------
        ImportError
            pandas is not installed (``pip install "pkmsens[pandas]"``).
        """
        pd = _labels_mod.pandas()
        cols = ("variance_position", "variance_orientation", "worst_case_position", "worst_case_orientation")
        data = {c: np.asarray(getattr(self, c)) for c in cols}
        if data[cols[0]].ndim == 1:
            index = pd.Index(self.labels, name="parameter")
        else:
            n = data[cols[0]].shape[0]
            index = pd.MultiIndex.from_product([range(n), self.labels], names=["pose", "parameter"])
        df = pd.DataFrame({c: a.reshape(-1) for c, a in data.items()}, index=index)
        df.attrs["units"] = dict(self._UNITS)
        return df

    def ranking(
        self, measure: str = "position", kind: str = "variance", top: int | None = None, pose: int | None = None
    ) -> list:
        """The contributions sorted from the largest down.

        Parameters
        ----------
        measure : {"position", "orientation"}, optional
            Of dp or of dtheta.
        kind : {"variance", "worst_case"}, optional
            The variance share, or the worst-case contribution (mm or rad).
        top : int or None, optional
            Only the first ``top``.
        pose : int or None, optional
            The index in a batch (required for a batch).

        Returns
        -------
        list of tuple
            [(label, value), ...].

        Raises
        ------
        ValueError
            An unknown measure or kind, or a batch without pose.
        """
        v.choice(measure, "measure", ("position", "orientation"))
        v.choice(kind, "kind", ("variance", "worst_case"))
        values = getattr(self, f"{kind}_{measure}")
        if values.ndim == 2:
            if pose is None:
                raise ValueError("pose= (an index into the batch) is required for a batch of poses")
            values = values[v.integer(pose, "pose", minimum=0)]
        order = np.argsort(-values, kind="stable")
        if top is not None:
            order = order[: v.integer(top, "top", minimum=1)]
        return [(self.labels[k], float(values[k])) for k in order]


@dataclass(frozen=True, eq=False, repr=False)
class Baseline(Result):
    """Uniform scaling of the reference tolerances that meets the same requirement: factor (the
    multiplier of the reference, 0.05 mm and 0.03 deg unless given in the cost), tolerances and cost."""

    _UNITS = {"cost": "cost units"}

    factor: float
    tolerances: Tolerances
    cost: float


class AllocationWarning(UserWarning):
    """An allocation whose exact-model Monte Carlo check (``Allocation.check``) misses its
    requirement: the tolerances found on the linear model do not meet it on the exact one. The
    message names the poses, the sampled probabilities or worst cases, and the likely cause."""


def _warn_if_missed(a) -> None:
    """Warn (AllocationWarning, at the caller's line) when a.check does not hold."""
    c = getattr(a, "check", None)
    if c is None or c.holds:
        return
    req = a.requirement
    misses = []
    prob = req.get("probability")
    for j, pose in enumerate(np.atleast_2d(c.poses)):
        at = "(" + ", ".join(f"{x:.2f}" for x in pose) + ")"
        if prob is not None:
            pairs = [
                ("P(|dp| <= position)", c.p_position, c.se_position),
                ("P(|dtheta| <= orientation)", c.p_orientation, c.se_orientation),
            ]
            if req.get("joint") and getattr(c, "p_joint", None) is not None:
                pairs = [("P(both met)", c.p_joint, c.se_joint)]
            for what, p_, s_ in pairs:
                if np.isfinite(p_[j]) and p_[j] < prob - 3 * s_[j]:
                    misses.append(f"{what} = {p_[j]:.4f} +- {s_[j]:.4f} at {at}")
        else:
            for what, mx, eps in (
                ("|dp|", c.max_position, req.get("position")),
                ("|dtheta|", c.max_orientation, req.get("orientation")),
            ):
                if eps is not None and np.isfinite(mx[j]) and mx[j] > 1.01 * eps:
                    misses.append(f"largest sampled {what} = {mx[j]:.4g} > {eps:.4g} at {at}")
    want = f"{prob:g}" if prob is not None else "every sample (worst case)"
    errors = str(req.get("errors", ""))
    if "compensated" in errors:
        cause = (
            "the compensated tolerances went to their upper bound, beyond the calibration's linear range "
            "(docs/math.md#calibrated-errors): give bounds that keep them small, e.g. bounds={'length': (lo, 0.5), "
            "'angle': (lo, 0.005)}"
        )
    elif "too few samples" in c.note:
        cause = "too few check samples to resolve the probability: raise check_samples"
    else:
        cause = (
            "the linear model's probability is not the exact model's at these tolerances (large tolerances or a pose "
            "near a singularity): give tighter bounds, or re-check with m.check_specification"
        )
    detail = "; ".join(misses[:4]) or c.note
    warnings.warn(
        f"the allocated tolerances miss the requirement ({want}) in the exact-model check "
        f"({c.n} samples per pose): {detail}. Likely cause: {cause}",
        AllocationWarning,
        stacklevel=v.caller_stacklevel(),
    )


@dataclass(frozen=True, eq=False, repr=False)
class AllocationCheck(Result):
    """Monte Carlo at the active poses on the exact model (linear for paper parameters).

    poses (K, 3); n samples per pose; p_position, se_position, p_orientation, se_orientation (K,):
    estimated P(|error| <= eps) and standard errors (NaN without that requirement); max_position (mm),
    max_orientation (rad) (K,): the largest sampled errors; holds: the requirement holds within three
    standard errors at every active pose (probabilistic; for a joint requirement p_joint, se_joint (K,):
    P(both met), the one tested), or no sample exceeds 1.01 eps (worst case;
    normal samples are replaced by uniform ones on the tolerance box); n_failed: failed exact solves;
    note: what was checked, in words (at the active poses, or at the worst pose of each requirement
    when no pose binds, and whether check_samples can resolve the probability)."""

    _UNITS = {
        "poses": "mm",
        "max_position": "mm",
        "max_orientation": "rad",
        "p_position": "probability",
        "p_orientation": "probability",
    }

    poses: np.ndarray
    model: str
    n: int
    p_position: np.ndarray
    se_position: np.ndarray
    p_orientation: np.ndarray
    se_orientation: np.ndarray
    max_position: np.ndarray
    max_orientation: np.ndarray
    n_failed: int
    holds: bool
    note: str = ""
    p_joint: np.ndarray = field(default_factory=lambda: np.empty(0))
    se_joint: np.ndarray = field(default_factory=lambda: np.empty(0))

    def to_dataframe(self) -> Any:
        """One row per checked pose: x, y, z (mm), the estimated probabilities and their standard
        errors, the largest sampled errors (mm, rad).

        Returns
        -------
        pandas.DataFrame

        Raises
        ------
        ImportError
            pandas is not installed (``pip install "pkmsens[pandas]"``).
        """
        pd = _labels_mod.pandas()
        P = np.asarray(self.poses).reshape(-1, 3)
        df = pd.DataFrame({"x": P[:, 0], "y": P[:, 1], "z": P[:, 2]})
        for c in ("p_position", "se_position", "p_orientation", "se_orientation", "max_position", "max_orientation"):
            df[c] = np.asarray(getattr(self, c), dtype=float).reshape(-1)
        df.attrs["units"] = dict(self._UNITS)
        return df


@dataclass(frozen=True, eq=False, repr=False)
class Allocation(Result):
    """Result of Machine.allocate_tolerances.

    tolerances: the allocated Tolerances (mm, rad); groups: {group name: tolerance}; cost: total cost;
    baseline: uniform scaling meeting the same requirement (Baseline); cost_ratio = cost /
    baseline.cost; active_poses (K, 3): where the requirement binds; probability: (P(|dp| <= eps_p),
    P(|dtheta| <= eps_theta)) at the active poses ((K,) arrays, NaN without that requirement) for a
    probabilistic requirement, else None; worst_case: the WorstCase at the active poses for a
    worst-case requirement, else None; iterations: cutting-plane iterations; check: AllocationCheck;
    requirement: the requirement as given; max_excess: the largest relative excess over eps found at
    any evaluated pose before the final scaling (<= 0 means feasible); evaluated_poses: how many;
    joint_probability: P(|dp| <= eps_p and |dtheta| <= eps_o) at the active poses ((K,), closed form)
    when both requirements are probabilistic, else None. requirement["joint"] says whether the
    requirement was joint (both met together with the probability) or separate (each met with it).
    cost_model: the cost model actually used ({"model", "formula", coefficients}; docs/math.md#cost-model);
    cost_terms: (allocated, baseline) per-parameter costs (K,) of a model cost, () for a callable."""

    _UNITS = {"cost": "cost units", "active_poses": "mm", "groups": "mm or rad (by group)"}
    _REPR = ("cost", "cost_ratio", "groups", "iterations", "active_poses", "requirement", "check", "tolerances")

    tolerances: Tolerances
    groups: dict
    cost: float
    baseline: Baseline
    cost_ratio: float
    active_poses: np.ndarray
    probability: tuple | None
    worst_case: WorstCase | None
    iterations: int
    check: AllocationCheck
    requirement: dict
    max_excess: float = 0.0
    evaluated_poses: int = 0
    group_members: dict = field(default_factory=dict)
    joint_probability: np.ndarray | None = None
    cost_model: dict = field(default_factory=dict)
    bounds: tuple = ()
    machine: Any = field(default=None, repr=False)
    cost_terms: tuple = ()  # (allocated (K,), baseline (K,)) per-parameter costs of a model cost; () for a callable

    def specification(
        self, rounding: str | float = "R10", verify: bool = True, samples: int | None = None, seed: int = 0
    ) -> Any:
        """The drawing-ready Specification (pkmsens.specification): physical names, feature, datum and
        unit per raw error; each tolerance rounded DOWN to a standard value (rounding "R10": Renard
        preferred numbers; "IT": ISO 286 grades at the nominal size, +- IT/2, lengths only, angles R10;
        a number: a step in mm; "none"); tolerances at their upper bound marked "free (>= bound)";
        with verify, the rounded set re-checked (check_specification: closed form on a 7^3 grid, exact
        Monte Carlo at the binding poses with n >= 9 P (1 - P) / 0.001^2).

        Parameters
        ----------
        rounding : {"R10", "IT", "none"} or float, optional
            How each tolerance is rounded down (a float: a step in mm for lengths, angles R10).
        verify : bool, optional
            Re-check the rounded set against the allocation's requirement.
        samples : int or None, optional
            Exact-model Monte Carlo samples per binding pose of the re-check (None: the count above).
        seed : int, optional
            The seed of the re-check.

        Returns
        -------
        Specification
            rows (one per raw error, with its physical name, feature, datum, unit, status), the
            rounded Tolerances, the re-check.
        """
        if self.machine is None:
            raise ValueError("this Allocation does not know its machine (made by hand?): use make_specification")
        return specification.make_specification(
            self.machine, self, rounding=rounding, verify=verify, samples=samples, seed=seed
        )

    def to_dataframe(self) -> Any:
        """One row per group: its allocated tolerance (mm or rad); the cost and the baseline's in
        ``df.attrs``.

        Returns
        -------
        pandas.DataFrame

        Raises
        ------
        ImportError
            pandas is not installed (``pip install "pkmsens[pandas]"``).
        """
        pd = _labels_mod.pandas()
        names = list(self.groups)
        df = pd.DataFrame({"tolerance": [float(self.groups[g]) for g in names]}, index=pd.Index(names, name="group"))
        df.attrs.update(cost=float(self.cost), baseline_cost=float(self.baseline.cost), units=dict(self._UNITS))
        return df


# ---- argument parsing (every check of allocate_tolerances is here) --------------------------------
@dataclass
class _Problem:
    parameters: str
    labels: tuple
    names: list  # group names
    A: np.ndarray  # (K, G) membership
    is_angle: np.ndarray  # (G,)
    ref: np.ndarray  # (G,) reference tolerance per group
    lo: np.ndarray
    hi: np.ndarray
    reqs: list  # [(measure, eps)]
    probability: float | None
    distribution: str
    k_sigma: float
    cost: object  # _Cost
    poses: np.ndarray | None
    grid: int
    start: np.ndarray  # (G,) first iterate, NaN: the uniform baseline
    check_samples: int = 20000
    seed: int = 0
    T: np.ndarray | None = None  # (K, K'): raw errors = T u (correlated or calibrated errors); None: identity
    sel: np.ndarray | None = None  # (K',): the raw parameter whose tolerance each u_j carries
    transform_note: str = ""
    elastic: Any = None  # _Elastic: the deflection under a wrench and the thresholds it leaves; None: no load


def _var(prob, t: np.ndarray) -> np.ndarray:
    """The variances of the independent variables u of the error maps (K' with a transform)."""
    var = (t / prob.k_sigma) ** 2
    return var if prob.sel is None else var[prob.sel]


def _kind_of(label: str) -> bool:
    return _labels_mod.is_angle(label)


def _parse_groups(groups, labels: tuple, machine_name: str = ""):
    types = list(dict.fromkeys(s[:-1] for s in labels))
    if isinstance(groups, str):
        v.choice(groups, "groups", GROUPINGS)
        if groups == "physical":  # one tolerance per physical part type (the bars by side: _features)
            if len(labels) != 60:
                raise ValueError("groups='physical' needs raw parameters (parameters='raw')")
            ptypes = list(physical_types(machine_name, labels))
            names = list(dict.fromkeys(ptypes))
            A = np.zeros((len(labels), len(names)))
            for k, typ in enumerate(ptypes):
                A[k, names.index(typ)] = 1.0
            return names, A
        names = types if groups == "type" else list(labels)
        A = np.zeros((len(labels), len(names)))
        for k, s in enumerate(labels):
            A[k, names.index(s[:-1] if groups == "type" else s)] = 1.0
        return names, A
    if not isinstance(groups, dict) or not groups:
        raise TypeError("groups must be 'type', 'parameter' or a non-empty dict {group name: [labels or types]}")
    names, A = [], np.zeros((len(labels), len(groups)))
    for g, (name, members) in enumerate(groups.items()):
        if not isinstance(name, str):
            raise TypeError(f"group names must be strings, got {name!r}")
        if isinstance(members, str):
            members = [members]
        for item in members:
            if item in labels:
                idx = [labels.index(item)]
            elif item in types:
                idx = [k for k, s in enumerate(labels) if s[:-1] == item]
            else:
                raise ValueError(
                    f"groups[{name!r}]: unknown parameter {item!r}; allowed: a label "
                    f"({', '.join(labels[:3])}, ...) or a type ({', '.join(types)})"
                )
            for k in idx:
                if A[k].any():
                    raise ValueError(
                        f"groups: parameter {labels[k]} is in two groups "
                        f"({names[int(np.argmax(A[k]))] if np.argmax(A[k]) < len(names) else name!r} and {name!r})"
                    )
                A[k, g] = 1.0
        names.append(name)
    missing = [labels[k] for k in range(len(labels)) if not A[k].any()]
    if missing:
        raise ValueError(f"groups must cover every parameter; missing: {', '.join(missing)}")
    return names, A


class _Cost:
    """Total cost of the tolerances t (K,), with its gradient."""

    def __init__(self, spec, labels: tuple, names: list, A: np.ndarray, ref_k: np.ndarray):
        self.callable = None
        self.A = A
        K = len(labels)
        if callable(spec):
            self.callable = spec
            return
        if isinstance(spec, str):
            v.choice(spec, "cost", ("reciprocal",))
            spec = {"model": "reciprocal"}
        if not isinstance(spec, dict):
            raise TypeError("cost must be 'reciprocal', a callable f(t) -> float or a dict (see allocate_tolerances)")
        allowed = {"model", "a", "b", "k", "c", "reference"}
        unknown = set(spec) - allowed
        if unknown:
            raise ValueError(f"cost: unknown keys {sorted(unknown)}; allowed: {sorted(allowed)}")
        self.model = v.choice(spec.get("model", "reciprocal"), "cost['model']", COST_MODELS)
        types = [s[:-1] for s in labels]

        def per_param(key, default):
            out = np.array(np.broadcast_to(np.asarray(default, float), (K,)), dtype=float)
            if key not in spec:
                return out
            val = spec[key]
            if not isinstance(val, dict):
                return np.full(K, v.nonnegative(val, f"cost[{key!r}]"))
            for name, x in val.items():
                x = v.nonnegative(x, f"cost[{key!r}][{name!r}]")
                if name in ("length", "angle"):
                    sel = np.array([_kind_of(s) == (name == "angle") for s in labels])
                elif name in names:
                    sel = A[:, names.index(name)] > 0
                elif name in labels:
                    sel = np.array([s == name for s in labels])
                elif name in types:
                    sel = np.array([t == name for t in types])
                else:
                    raise ValueError(
                        f"cost[{key!r}]: unknown name {name!r}; allowed: 'length', 'angle', "
                        "a group name, a parameter label or type"
                    )
                out[sel] = x
            return out

        # Unit-free defaults (docs/math.md#cost-model): every parameter costs 1 at its reference
        # t_ref whatever the units: reciprocal b = t_ref, power b = t_ref^k (the term (t_ref / t)^k),
        # exponential b = e and c = 1 / t_ref (the term exp(1 - t / t_ref)). NaN in b: the default.
        self.ref = np.asarray(ref_k, float)
        self.a = per_param("a", 0.0)
        self.b = per_param("b", np.nan)
        self.k = per_param("k", 1.0 if self.model != "exponential" else 0.0)
        self.c = per_param("c", 1.0 / ref_k)
        if self.model == "power" and np.any(self.k <= 0):
            raise ValueError("cost['k'] must be > 0 for the reciprocal-power cost a + b / t^k")
        if self.model == "reciprocal":
            self.k = np.ones(K)
        self.default_b = np.isnan(self.b)
        if self.model == "exponential":
            self.b = np.where(self.default_b, math.e, self.b)
        elif self.model == "reciprocal":
            self.b = np.where(self.default_b, self.ref, self.b)  # the former default: bit-identical
            self.default_b[:] = False

    def describe(self) -> dict:
        """The cost model actually used, for reports: model, its formula and coefficients."""
        if self.callable is not None:
            return {"model": "callable", "formula": "a function of the tolerances"}
        form = {"exponential": "a + b exp(-c t)", "power": "a + b / t^k"}.get(self.model, "a + b / t")
        out = {"model": self.model, "formula": form}
        for key in {"power": ("a", "k"), "exponential": ("a", "c")}.get(self.model, ("a",)):
            vals = np.unique(getattr(self, key))
            out[key] = float(vals[0]) if len(vals) == 1 else "per parameter"
        out["b"] = (
            "t_ref^k (unit-free default)"
            if self.model == "power" and self.default_b.all()
            else "e (unit-free default)"
            if self.model == "exponential" and self.default_b.all()
            else "t_ref (unit-free default)"
            if self.model == "reciprocal"
            else "given"
        )
        return out

    def _terms(self, t: np.ndarray) -> np.ndarray:
        """The per-parameter variable parts b f(t) of a model cost (without a)."""
        with np.errstate(over="ignore", under="ignore", divide="ignore", invalid="ignore"):
            if self.model == "exponential":
                return self.b * np.exp(-self.c * t)
            if self.model == "power":
                return np.where(self.default_b, (self.ref / t) ** self.k, self.b / t**self.k)
            return self.b / t**self.k

    def _dterms(self, t: np.ndarray) -> np.ndarray:
        """d terms / d t."""
        with np.errstate(over="ignore", under="ignore", divide="ignore", invalid="ignore"):
            if self.model == "exponential":
                return -(self.b * np.exp(-self.c * t)) * self.c
            if self.model == "power":
                return -self.k * self._terms(t) / t
            return -self.k * self.b / t ** (self.k + 1)

    def check(self, labels: tuple, t_lo: np.ndarray, t_hi: np.ndarray) -> None:
        """Refuses a model cost that is degenerate within the bounds [t_lo, t_hi] (K,): not finite
        (it overflows), or the same at both ends (it does not depend on the tolerances), or with a
        gradient that is not finite. The model costs decrease in every t, so their largest value is
        at the lower bounds."""
        if self.callable is not None:
            return
        form = {"exponential": "a + b exp(-c t)", "power": "a + b / t^k"}.get(self.model, "a + b / t")
        with np.errstate(over="ignore", under="ignore", divide="ignore", invalid="ignore"):
            for where, t in (("lower", t_lo), ("upper", t_hi)):
                total = self.a + self._terms(t)
                dt = self._dterms(t)
                bad = ~np.isfinite(total) | ~np.isfinite(dt * t)
                if np.any(bad) or not np.isfinite(np.sum(total)):
                    j = int(np.argmax(bad)) if np.any(bad) else int(np.argmax(total))
                    raise ValueError(
                        f"cost: the {self.model} cost {form} is not finite (or its gradient is not) for "
                        f"{labels[j]} at its {where} bound t = {t[j]:g} (a = {self.a[j]:g}, "
                        + ("b = t_ref^k, " if self.model == "power" and self.default_b[j] else f"b = {self.b[j]:g}, ")
                        + (f"c = {self.c[j]:g}" if self.model == "exponential" else f"k = {self.k[j]:g}")
                        + "): it overflows; use smaller values (or other bounds) so that the cost stays "
                        "finite for every tolerance within the bounds"
                    )
        lo_terms, hi_terms = self._terms(t_lo), self._terms(t_hi)
        if not np.sum(lo_terms) > np.sum(hi_terms) or not np.any(lo_terms > 0):
            raise ValueError(
                f"cost: the {self.model} cost {form} does not depend on the tolerances within the bounds "
                f"(its value is {float(np.sum(self.a + lo_terms)):g} at the lower bounds and "
                f"{float(np.sum(self.a + hi_terms)):g} at the upper ones: b = 0 for every parameter, or b "
                "vanishes against t^k or exp(-c t)); nothing to optimise: give b > 0 and moderate k or c"
            )

    def value(self, t: np.ndarray) -> float:
        if self.callable is not None:
            c = self.callable(np.array(t, copy=True))
            if isinstance(c, bool) or not isinstance(c, numbers.Real) or not np.isfinite(c):
                raise ValueError(f"the cost function must return a finite real number, got {c!r}")
            return float(c)
        if self.model == "reciprocal":
            return float(np.sum(self.a + self.b / t**self.k))
        return float(np.sum(self.a + self._terms(t)))

    def grad_u(self, x: np.ndarray) -> np.ndarray:
        """d cost / d u_g with x = exp(u), t = A x."""
        t = self.A @ x
        if self.callable is not None:
            g = np.zeros(len(x))
            for i in range(len(x)):
                h = 1e-6
                xp, xm = x.copy(), x.copy()
                xp[i] *= math.exp(h)
                xm[i] *= math.exp(-h)
                g[i] = (self.value(self.A @ xp) - self.value(self.A @ xm)) / (2 * h)
            return g
        dt = self._dterms(t)
        return (dt * t) @ self.A


def _member_indices(members, labels, where: str) -> list:
    types = list(dict.fromkeys(s_[:-1] for s_ in labels))
    if isinstance(members, str):
        members = [members]
    idx = []
    for item in members:
        if item in labels:
            idx.append(labels.index(item))
        elif item in types:
            idx.extend(k for k, s_ in enumerate(labels) if s_[:-1] == item)
        else:
            raise ValueError(
                f"{where}: unknown parameter {item!r}; allowed: a raw label or a type ({', '.join(types)})"
            )
    return sorted(set(idx))


def _calibration_transform(machine, calibrated, labels):
    """(K, K) T with e_res = T e: the raw errors left after a calibration (docs/math.md#calibrated-errors).
    The calibration estimates its base parameters B; the others N stay at nominal. The measurements
    give H_B e_B + H_N e_N with H_N = H_B M (the null space), so e_B is estimated as e_B + M e_N and
    the residual is e_res = (-M e_N on B, e_N on N), which the measurements cannot see."""
    if len(labels) != 60:
        raise ValueError("calibrated= needs raw parameters (parameters='raw')")
    if isinstance(calibrated, str):
        v.choice(calibrated, "calibrated", ("position", "pose", "height"))
        design = _calibration.design_calibration(machine, kind=calibrated)
        what = f"a {calibrated} calibration (design_calibration(kind={calibrated!r}))"
    elif isinstance(calibrated, (CalibrationDesign, Measurements)):
        design = calibrated
        what = "the given calibration measurements"
    else:
        raise TypeError("calibrated must be 'position', 'pose', 'height', a CalibrationDesign or Measurements")
    ident = _calibration.identifiability(machine, design)
    H = np.asarray(_calibration._jacobian_for(machine, _check_measurements(design)), float)[:, :60]
    B = [labels.index(b) for b in ident.base_parameters if b in labels]
    N = [k for k in range(60) if k not in B]
    T = np.zeros((60, 60))
    if N:
        M = np.linalg.lstsq(H[:, B], H[:, N], rcond=None)[0]
        T[np.ix_(N, N)] = np.eye(len(N))
        T[np.ix_(B, N)] = -M
    return T, B, f"compensated by {what}: {len(B)} base parameters estimated, their errors removed"


def _transform(machine, labels, A, names, correlation, calibrated):
    """(T (K, K'), sel (K',), note) for correlated and/or calibrated errors, or (None, None, "")."""
    if correlation is None and calibrated is None:
        return None, None, ""
    K = len(labels)
    scale = np.ones(K)
    extra, notes = [], []
    taken = np.zeros(K, bool)
    if correlation is not None:
        if not isinstance(correlation, dict) or not correlation:
            raise TypeError("correlation must be a dict {name: (members, rho)} or {name: {'members': ..., 'rho': ...}}")
        for name, spec in correlation.items():
            where = f"correlation[{name!r}]"
            if isinstance(spec, dict):
                unknown = set(spec) - {"members", "rho"}
                if unknown:
                    raise ValueError(f"{where}: unknown keys {sorted(unknown)}; allowed: members, rho")
                members, rho = spec.get("members"), spec.get("rho", 1.0)
            elif isinstance(spec, (list, tuple)) and len(spec) == 2 and isinstance(spec[1], numbers.Real):
                members, rho = spec
            else:
                raise TypeError(f"{where} must be (members, rho) or {{'members': [...], 'rho': r}}")
            rho = v.real(rho, f"{where} rho")
            if not 0.0 <= rho <= 1.0:
                raise ValueError(f"{where}: rho must be in [0, 1] (1: one draw for all members), got {rho}")
            idx = _member_indices(members, labels, where)
            if len(idx) < 2:
                raise ValueError(f"{where}: a correlated set needs at least two parameters")
            if np.any(taken[idx]):
                raise ValueError(f"{where}: {labels[idx[int(np.argmax(taken[idx]))]]} is in two correlated sets")
            g = {int(np.argmax(A[k])) for k in idx}
            if len(g) > 1:
                raise ValueError(
                    f"{where}: the members must share one tolerance group (one sigma), but they are in "
                    f"{sorted(names[j] for j in g)}; group them together"
                )
            taken[idx] = True
            scale[idx] = math.sqrt(1.0 - rho)
            col = np.zeros(K)
            col[idx] = math.sqrt(rho)
            extra.append((col, idx[0]))
            notes.append(f"{name}: {len(idx)} errors with correlation {rho:g}")
    T = np.column_stack([np.diag(scale)] + [c for c, _ in extra])
    sel = np.concatenate([np.arange(K), np.array([i for _, i in extra], int)]).astype(int)
    if calibrated is not None:
        Tcal, _, note = _calibration_transform(machine, calibrated, labels)
        T = Tcal @ T
        notes.append(note)
    keep = np.linalg.norm(T, axis=0) > 0
    return T[:, keep], sel[keep], "; ".join(notes)


def _parse_bounds(bounds, names, is_angle, ref):
    lo, hi = ref / 100.0, ref * 100.0
    if bounds is None:
        return lo, hi
    if not isinstance(bounds, dict):
        raise TypeError("bounds must be None or a dict {'length' | 'angle' | group name: (lower, upper)} (mm, rad)")
    lo, hi = lo.copy(), hi.copy()
    for key in sorted(bounds, key=lambda k: k not in ("length", "angle")):  # kinds first, groups override
        pair = bounds[key]
        if not isinstance(pair, (tuple, list)) or len(pair) != 2:
            raise TypeError(f"bounds[{key!r}] must be a pair (lower, upper), got {pair!r}")
        a = v.positive(pair[0], f"bounds[{key!r}][0]")
        b = v.positive(pair[1], f"bounds[{key!r}][1]")
        if a > b:
            raise ValueError(f"bounds[{key!r}] is infeasible: lower {a:g} > upper {b:g}")
        if key in ("length", "angle"):
            sel = is_angle == (key == "angle")
        elif key in names:
            sel = np.array([n == key for n in names])
        else:
            raise ValueError(
                f"bounds: unknown key {key!r}; allowed: 'length', 'angle' or a group name "
                f"({', '.join(map(str, names[:4]))}, ...)"
            )
        lo[sel], hi[sel] = a, b
    return lo, hi


def _parse(
    machine,
    position,
    orientation,
    probability,
    poses,
    groups,
    cost,
    bounds,
    distribution,
    k_sigma,
    parameters,
    grid,
    start=None,
    check_samples=20000,
    seed=0,
    correlation=None,
    calibrated=None,
    wrench=None,
) -> _Problem:
    eps_p = v.positive(position, "position", allow_none=True)
    eps_o = v.positive(orientation, "orientation", allow_none=True)
    if eps_p is None and eps_o is None:
        raise ValueError("give a requirement: position= (mm) and/or orientation= (rad), both > 0")
    if probability is not None:
        if isinstance(probability, bool) or not isinstance(probability, numbers.Real):
            raise TypeError(f"probability must be a real number in (0, 1) or None, got {type(probability).__name__}")
        probability = float(probability)
        if not (0.0 < probability < 1.0):
            raise ValueError(
                f"probability must be in (0, 1) (exclusive), or None for a worst-case requirement; got {probability}"
            )
    # The core checks the distribution, k_sigma and the parameter set (as for Tolerances).
    k_sigma = v.real(k_sigma, "k_sigma")
    _core.Tolerances.by_kind(
        0.0, 0.0, v.string(distribution, "distribution"), k_sigma, v.string(parameters, "parameters")
    )
    if probability is not None and distribution != "normal":
        raise ValueError(
            f"a probabilistic requirement needs distribution='normal' (closed form), got {distribution!r}; "
            "use probability=None for a worst-case requirement"
        )
    check_samples = v.integer(check_samples, "check_samples", minimum=1)
    if check_samples > 10**8:
        raise ValueError(f"check_samples must be <= 1e8, got {check_samples}")
    seed = v.seed(seed)  # int, Generator (one draw), SeedSequence or None (fresh; Allocation.check records it)
    grid = v.integer(grid, "grid", minimum=2)
    if grid > 61:
        raise ValueError(f"grid must be <= 61 points per axis, got {grid}")
    labels = _labels(parameters)
    names, A = _parse_groups(groups, labels, getattr(machine, "name", ""))
    angle_k = np.array([_kind_of(s) for s in labels])
    is_angle = np.array([bool(angle_k[A[:, g] > 0].all()) for g in range(A.shape[1])])
    for g in range(A.shape[1]):
        kinds = set(angle_k[A[:, g] > 0])
        if len(kinds) > 1:
            raise ValueError(f"groups[{names[g]!r}] mixes lengths (mm) and angles (rad); put them in separate groups")
    ref = np.where(is_angle, REFERENCE_ANGLE, REFERENCE_LENGTH)
    if isinstance(cost, dict) and "reference" in cost:
        r = cost["reference"]
        if not isinstance(r, dict) or set(r) - {"length", "angle"}:
            raise ValueError("cost['reference'] must be a dict with keys 'length' (mm) and/or 'angle' (rad)")
        ref = np.where(
            is_angle,
            v.positive(r.get("angle", REFERENCE_ANGLE), "cost['reference']['angle']"),
            v.positive(r.get("length", REFERENCE_LENGTH), "cost['reference']['length']"),
        )
    costf = _Cost(cost, labels, names, A, A @ ref)
    lo, hi = _parse_bounds(bounds, names, is_angle, ref)
    costf.check(labels, A @ lo, A @ hi)
    P = None
    if poses is not None:
        P, _ = v.poses(poses, "poses")
        if len(P) == 0:
            raise ValueError(
                "poses is empty (no poses): give at least one pose, (3,) or (N, 3) in mm, "
                "or poses=None for the whole declared workspace"
            )
        _workspace._warn_outside(machine, P, "poses")
        machine._core.inverse_kinematics(P)  # every pose reachable (ValueError names the pose)
    reqs = [(m, e) for m, e in (("position", eps_p), ("orientation", eps_o)) if e is not None]
    x0 = np.full(len(names), np.nan)
    if isinstance(start, dict):
        unknown = [str(k) for k in start if k not in names]
        if unknown:
            raise ValueError(f"start: unknown groups {unknown}; allowed: {', '.join(map(str, names))}")
        for name, val in start.items():
            x0[names.index(name)] = v.positive(val, f"start[{name!r}]")
    elif start is not None:
        x0 = v.vector(start, "start", len(names))
        if np.any(x0 <= 0):
            raise ValueError(f"start must hold tolerances > 0 (mm, rad), one per group ({len(names)})")
    T, sel, tnote = _transform(machine, labels, A, names, correlation, calibrated)
    if T is not None and probability is None:
        raise ValueError(
            "correlated or calibrated errors need a probabilistic requirement (probability in (0, 1)): "
            "the worst case over the tolerance box is for independent errors"
        )
    elastic = None
    if wrench is not None:
        elastic = _Elastic(machine, wrench, eps_p, eps_o)
        if P is not None:
            elastic.thresholds(P)  # refuse before any work when the deflection alone fails a pose
    return _Problem(
        parameters,
        labels,
        names,
        A,
        is_angle,
        ref,
        lo,
        hi,
        reqs,
        probability,
        distribution,
        k_sigma,
        costf,
        P,
        grid,
        x0,
        check_samples,
        seed,
        T,
        sel,
        tnote,
        elastic,
    )


# ---- the allocation ----------------------------------------------------------------------------------
class _Cuts:
    """The constraints of the current master problem, all of the form log eps - log score(t) >= 0."""

    def __init__(self, prob: _Problem):
        self.prob = prob
        self.J, self.eps, self.req, self.signs, self.poses = [], [], [], [], []

    def add(self, req: int, pose: np.ndarray, Jm: np.ndarray, sign: np.ndarray | None) -> bool:
        for j in range(len(self.poses)):
            if (
                self.req[j] == req
                and np.allclose(self.poses[j], pose, atol=1e-9)
                and (sign is None or np.array_equal(self.signs[j], sign))
            ):
                return False
        self.J.append(Jm)
        self.eps.append(self.prob.reqs[req][1])
        self.req.append(req)
        self.signs.append(sign)
        self.poses.append(np.array(pose, float))
        return True

    def scores(self, x: np.ndarray, gradient: bool = False):
        prob = self.prob
        t = prob.A @ x
        J = np.array(self.J)
        if prob.probability is None:
            S = np.array(self.signs)
            y = np.einsum("cik,ck->ci", J, S * t)
            s = np.linalg.norm(y, axis=1)
            if not gradient:
                return s
            safe = np.maximum(s, 1e-300)
            dt = np.einsum("cik,ci->ck", J, y / safe[:, None]) * S  # d score / d t_k
            return s, (dt * t) @ prob.A  # d score / d u_g
        var = _var(prob, t)
        if not gradient:
            return _ball_quantile(J, var, prob.probability)
        r, dv = _ball_quantile(J, var, prob.probability, gradient=True)
        if prob.sel is not None:  # d var'_j / d var_sel(j) = 1
            raw = np.zeros((len(r), len(t)))
            np.add.at(raw.T, prob.sel, dv.T)
            dv = raw
        return r, (dv * 2.0 * (t / prob.k_sigma) ** 2) @ prob.A


def _solve_master(prob: _Problem, cuts: _Cuts, u0: np.ndarray):
    minimize = require("scipy.optimize", "synthesis", "m.allocate_tolerances").minimize

    eps = np.array(cuts.eps)
    c0 = max(abs(prob.cost.value(prob.A @ np.exp(u0))), 1e-300)  # the scale (a callable may be negative)
    cache = {}

    def evaluate(u):
        key = u.tobytes()
        if key not in cache:
            x = np.exp(u)
            s, g = cuts.scores(x, gradient=True)
            cache.clear()
            cache[key] = (s, g)
        return cache[key]

    def fun(u):
        return prob.cost.value(prob.A @ np.exp(u)) / c0

    def jac(u):
        return prob.cost.grad_u(np.exp(u)) / c0

    def cons(u):
        s, _ = evaluate(u)
        return np.log(eps) - np.log(np.maximum(s, 1e-300))

    def cons_jac(u):
        s, g = evaluate(u)
        return -g / np.maximum(s, 1e-300)[:, None]

    bnds = list(zip(np.log(prob.lo), np.log(prob.hi)))
    res = minimize(
        fun,
        u0,
        jac=jac,
        method="SLSQP",
        bounds=bnds,
        constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
        options={"maxiter": 300, "ftol": 1e-12},
    )
    u = np.clip(res.x, np.log(prob.lo), np.log(prob.hi))
    return u, res


def _measures(machine, prob: _Problem) -> list:
    kind = "worst_case" if prob.probability is None else "quantile"
    return [_Measure(machine, prob.parameters, m, kind, prob.probability, prob) for m, _ in prob.reqs]


def _scan(machine, prob, meas, W, JW, t, exact=False):
    """Per requirement: scores (N,) of every pose of W at t (exact for the worst case; for the
    quantile only the poses that fail P(|error| <= eps) >= P_req, or are the worst, are solved,
    unless exact=True: then every quantile is solved, as the baseline needs the true maximum)."""
    out = []
    for i, (name, eps) in enumerate(prob.reqs):
        Jm = JW[:, 3 * (name == "orientation") : 3 * (name == "orientation") + 3]
        if prob.probability is None:
            out.append(meas[i].score_j(Jm, t, prob.k_sigma, W))
            continue
        var = _var(prob, t)
        if exact:
            out.append(_ball_quantile(Jm, var, prob.probability))
            continue
        p = _ball_probability(Jm, var, eps)
        # cheap ranking by 1 - P; the exact quantile where it matters
        s = np.full(len(W), np.nan)
        idx = np.union1d(np.nonzero(p < prob.probability)[0], np.argsort(p)[:4])
        s[idx] = _ball_quantile(Jm[idx], var, prob.probability)
        # poses not solved: below eps (they pass), rank them under the solved ones by their P
        unsolved = np.isnan(s)
        s[unsolved] = eps * (1.0 - 1e-3) * (1.0 - p[unsolved]) / max(1e-300, 1.0 - prob.probability)
        s[unsolved] = np.minimum(s[unsolved], eps * (1.0 - 1e-3))
        out.append(s)
    return out


_blas_lock = threading.Lock()
_blas_state = {"users": 0, "limiter": None}


@contextlib.contextmanager
def _one_blas_thread():
    """A context limiting BLAS to one thread: SLSQP's tiny LAPACK calls are 10x slower when
    OpenBLAS threads spin on a busy machine (threadpoolctl when installed, else nothing).

    The limit is process-wide, so concurrent allocations share it: the first one in sets it,
    the last one out restores the original (nested threadpool_limits contexts that exit out of
    order would leave BLAS at one thread for good, as warnings.catch_warnings leaves filters)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - optional
        yield
        return
    with _blas_lock:
        if _blas_state["users"] == 0:
            _blas_state["limiter"] = threadpool_limits(limits=1, user_api="blas")
        _blas_state["users"] += 1
    try:
        yield
    finally:
        with _blas_lock:
            _blas_state["users"] -= 1
            if _blas_state["users"] == 0:
                limiter, _blas_state["limiter"] = _blas_state["limiter"], None
                limiter.restore_original_limits()


def allocate(machine, *args, joint: bool = False, shift: float = 0.0, verify_samples=None, **kwargs) -> Allocation:
    names = ("position", "orientation", "probability", "poses", "groups", "cost", "bounds", "distribution", "k_sigma")
    bound = dict(zip(names, args))
    distribution = bound.get("distribution", kwargs.get("distribution", "normal"))
    probability = bound.get("probability", kwargs.get("probability", 0.99))
    shift = v.nonnegative(shift, "shift")
    if shift >= 1.0:
        raise ValueError(
            f"shift (the process mean offset, a fraction of each tolerance) must be in [0, 1), got {shift}"
        )
    with _one_blas_thread():
        if probability is not None and (distribution != "normal" or shift > 0):
            return _allocate_distribution(machine, *args, joint=joint, shift=shift, verify=verify_samples, **kwargs)
        if shift > 0:
            raise ValueError("shift needs a probabilistic requirement (probability in (0, 1))")
        if joint:
            return _allocate_joint(machine, *args, **kwargs)
        return _allocate(machine, *args, **kwargs)


def _draw(rng, distribution: str, k_sigma: float, t: np.ndarray, n: int) -> np.ndarray:
    """n independent error vectors (n, K) of the distribution with tolerances t (numpy, no core)."""
    if distribution == "uniform":
        return rng.uniform(-1.0, 1.0, (n, len(t))) * t
    if distribution == "truncnormal":
        from scipy.stats import truncnorm

        k = float(k_sigma)
        return truncnorm.rvs(-k, k, size=(n, len(t)), random_state=rng) * (t / k)
    return rng.standard_normal((n, len(t))) * (t / float(k_sigma))


def exact_samples(machine, pose, t, distribution, k_sigma, shift, n, seed, parameters="raw", transform=None):
    """(n_ok, 6) exact-model pose errors (dp mm, dtheta rad) at `pose` for errors drawn with numpy
    (independent of the core's sampler): e = shift t s + draw, s the signs of the worst-case vertex
    of |dp| at the pose (the process shift that hurts most), in chunks of 200000."""
    rng = np.random.default_rng(seed)
    t = np.asarray(t, float)
    pose = np.asarray(pose, float)
    mean = np.zeros(len(t))
    if shift:
        d = _core.worst_case(machine._core, pose[None], t, "uniform", 3.0, parameters)
        mean = shift * t * np.where(np.asarray(d["position_errors"])[0] < 0, -1.0, 1.0)
    out = []
    for c in range(0, n, 200000):
        m_ = min(200000, n - c)
        if transform is None:
            E = mean + _draw(rng, distribution, k_sigma, t, m_)
        else:  # e = T u, u_j independent with the tolerance of the raw parameter sel(j)
            T, sel = transform
            E = mean + _draw(rng, distribution, k_sigma, t[sel], m_) @ T.T
        if parameters == "raw":
            dp, th = machine._core.pose_error(np.repeat(pose[None], m_, axis=0), E)
            out.append(np.column_stack([dp, th]))
        else:
            G = _error_map(machine, pose[None], parameters)[0]
            out.append(E @ G.T)
    X = np.vstack(out)
    return X[np.all(np.isfinite(X), axis=1)]


def _allocate_distribution(
    machine,
    position=None,
    orientation=None,
    probability=0.99,
    poses=None,
    groups="type",
    cost="reciprocal",
    bounds=None,
    distribution="normal",
    k_sigma=3.0,
    parameters="raw",
    *,
    joint=False,
    shift=0.0,
    verify=None,
    **kwargs,
) -> Allocation:
    """A probabilistic requirement for errors that are not centred normal (uniform, truncated normal,
    a process shift): the normal allocation with the same second moment per error (sigma_eff^2 = std^2
    + (shift t)^2, the surrogate: the pose error is a sum of 60 independent terms) fixes the shape,
    then one uniform scale s makes the exact-model Monte Carlo probability at the binding poses equal
    the requirement (the P-quantile of max(|dp| / eps_p, |dtheta| / eps_o) over the samples, or of each
    norm for separate requirements: the errors are homogeneous of degree 1 in t to first order), and
    fresh exact-model samples verify the scaled tolerances (docs/math.md#distributions)."""
    P = float(probability)
    if kwargs.get("correlation") is not None or kwargs.get("calibrated") is not None:
        raise ValueError("correlation= and calibrated= are for normal errors without a shift (for now)")
    v.choice(distribution, "distribution", ("normal", "uniform", "truncnormal"))
    k_sigma = v.positive(k_sigma, "k_sigma")
    c = _std_factor(distribution, k_sigma)
    k_eff = 1.0 / math.sqrt(c * c + shift * shift)
    n_ver = 10**6 if verify is None else v.integer(verify, "verify_samples", minimum=1000)
    seed = kwargs.get("seed", 0)
    a = (_allocate_joint if joint else _allocate)(
        machine, position, orientation, P, poses, groups, cost, bounds, "normal", k_eff, parameters, **kwargs
    )
    t = np.asarray(a.tolerances.values, float)
    # where to calibrate: the binding poses and the worst grid pose of each requirement
    cand = list(a.active_poses) + list(a.check.poses)
    poses_c = []
    for q in cand:
        if not any(np.allclose(q, r, atol=1e-6) for r in poses_c):
            poses_c.append(np.asarray(q, float))
    eps = [e for e in (position, orientation) if e is not None]
    cols = [(slice(0, 3), position), (slice(3, 6), orientation)]
    n_cal = max(40000, 2 * n_ver)

    def calibration_samples(q, j):
        """The core's threaded sampler (Philox) when there is no shift; numpy draws otherwise (the
        verification below always uses numpy draws: independent of these)."""
        if shift or parameters != "raw":
            return exact_samples(machine, q, t, distribution, k_sigma, shift, n_cal, seed + 1000 + j, parameters)
        tol_c = Tolerances(values=t, distribution=distribution, k_sigma=k_sigma, parameters=parameters)
        with _context(quiet_failed_samples, True):
            r = machine.monte_carlo(
                q, tol_c, n=n_cal, seed=seed + 1000 + j, threads=0, model="exact", keep_samples=True
            )
        X = r.samples
        return X[np.all(np.isfinite(X), axis=1)]

    wrench = kwargs.get("wrench")
    el = None if wrench is None else _Elastic(machine, wrench, position, orientation)

    def left(q):
        """The thresholds of the geometric errors at q: eps, or eps - |d_el(q)| under a wrench."""
        if el is None:
            return position, orientation
        th = el.thresholds(q)
        return tuple(
            None if e is None else float(th[name][0])
            for name, e in (("position", position), ("orientation", orientation))
        )

    def ratios(X, q):
        th = left(q)
        parts = [np.linalg.norm(X[:, sl], axis=1) / e for (sl, _), e in zip(cols, th) if e is not None]
        return parts, np.max(np.column_stack(parts), axis=1)

    scale = np.inf
    for j, q in enumerate(poses_c):
        parts, both = ratios(calibration_samples(q, j), q)
        if joint and len(eps) == 2:
            scale = min(scale, 1.0 / float(np.quantile(both, P)))
        else:
            for r in parts:
                scale = min(scale, 1.0 / float(np.quantile(r, P)))
    t_s = scale * t
    # verification: fresh samples at every calibration pose
    K = len(poses_c)
    pp, sp, po, so, pj, sj, mp, mo = (np.full(K, np.nan) for _ in range(8))
    n_ok = 0
    for j, q in enumerate(poses_c):
        X = exact_samples(machine, q, t_s, distribution, k_sigma, shift, n_ver, seed + 5000 + j, parameters)
        n_ok = len(X)
        dpn, dtn = np.linalg.norm(X[:, :3], axis=1), np.linalg.norm(X[:, 3:], axis=1)
        mp[j], mo[j] = dpn.max(), dtn.max()
        e_p, e_o = left(q)
        if position is not None:
            pp[j] = np.mean(dpn <= e_p)
            sp[j] = math.sqrt(pp[j] * (1 - pp[j]) / n_ok)
        if orientation is not None:
            po[j] = np.mean(dtn <= e_o)
            so[j] = math.sqrt(po[j] * (1 - po[j]) / n_ok)
        if joint and position is not None and orientation is not None:
            pj[j] = np.mean((dpn <= e_p) & (dtn <= e_o))
            sj[j] = math.sqrt(pj[j] * (1 - pj[j]) / n_ok)
    se0 = math.sqrt(P * (1 - P) / max(n_ok, 1))
    tested = [(pj, sj)] if joint else [(p_, s_) for p_, s_, e in ((pp, sp, position), (po, so, orientation)) if e]
    holds = all(bool(np.all(p_ >= P - 3 * np.maximum(s_, se0))) for p_, s_ in tested)
    desc = describe_distribution(distribution, k_sigma, shift)
    check = AllocationCheck(
        np.array(poses_c),
        "exact" if parameters == "raw" else "linear",
        int(n_ver),
        pp,
        sp,
        po,
        so,
        mp,
        mo,
        int(n_ver - n_ok),
        holds,
        f"errors {desc}; exact-model Monte Carlo (numpy draws, {n_ver} fresh samples per pose) at the "
        f"{K} binding pose(s), after scaling the normal surrogate (sigma = t / {k_eff:.4g}) by {scale:.6g}",
        pj if joint else np.empty(0),
        sj if joint else np.empty(0),
    )
    prob = _parse(
        machine,
        position,
        orientation,
        P,
        poses,
        groups,
        cost,
        bounds,
        "normal",
        k_sigma,
        parameters,
        kwargs.get("grid", 11),
    )
    cost_value = prob.cost.value(t_s)
    tol = Tolerances(values=t_s, distribution=distribution, k_sigma=k_sigma, parameters=parameters)
    req = dict(a.requirement)
    req.update(probability=P, joint=bool(joint), distribution=distribution, k_sigma=k_sigma, shift=shift)
    return dataclasses.replace(
        a,
        tolerances=tol,
        groups={g: scale * x for g, x in a.groups.items()},
        cost=cost_value,
        cost_ratio=cost_value / a.baseline.cost if a.baseline.cost else np.nan,
        probability=None,
        joint_probability=None,
        check=check,
        requirement=req,
        cost_terms=_cost_terms(prob, t_s, np.asarray(a.baseline.tolerances.values, float)),
    )


def _joint_worst(JW: np.ndarray, var: np.ndarray, eps_p: float, eps_o: float):
    """(smallest joint probability, its index) over the poses of JW (N, 6, K) for normal errors of
    variances var: the exact joint (docs/math.md#joint-probability) at the poses in increasing order of
    its lower bound P_p + P_o - 1, until that bound exceeds the smallest joint found (no pose left
    can be lower: exact pruning)."""
    pp = _ball_probability(JW[:, :3], var, eps_p)
    po = _ball_probability(JW[:, 3:], var, eps_o)
    order = np.argsort(pp + po - 1.0)
    lb = (pp + po - 1.0)[order]
    best, where = np.inf, -1
    for c in range(0, len(order), 16):
        if lb[c] >= best:
            break
        idx = order[c : c + 16]
        pj = _joint.joint_probability(JW[idx, :3], JW[idx, 3:], var, eps_p, eps_o, marginals=(pp[idx], po[idx]))
        k = int(np.argmin(pj))
        if pj[k] < best:
            best, where = float(pj[k]), int(idx[k])
    return best, where


def _allocate_joint(
    machine,
    position=None,
    orientation=None,
    probability=0.99,
    poses=None,
    groups="type",
    cost="reciprocal",
    bounds=None,
    distribution="normal",
    k_sigma=3.0,
    parameters="raw",
    **kwargs,
) -> Allocation:
    """The joint requirement P(|dp| <= eps_p and |dtheta| <= eps_o) >= P at every pose: the separate
    allocation at the level q at which the smallest joint probability over the evaluated poses (the
    grid and the active poses) equals P (q from the Bonferroni bound 1 - (1 - P) / 2, which meets the
    joint requirement by the union bound, by secant steps on log(1 - q)), then a final uniform scaling
    (by bisection, the joint probability decreases as the tolerances grow) so that every evaluated
    pose meets it."""
    if kwargs.get("correlation") is not None or kwargs.get("calibrated") is not None:
        raise ValueError("joint=True with correlation= or calibrated= is not supported yet")
    if position is None or orientation is None or probability is None:
        raise ValueError(
            "joint=True needs a probabilistic requirement on both measures: position= (mm), orientation= (rad) "
            "and probability in (0, 1)"
        )
    args = (position, orientation)
    rest = dict(
        poses=poses,
        groups=groups,
        cost=cost,
        bounds=bounds,
        distribution=distribution,
        k_sigma=k_sigma,
        parameters=parameters,
    )
    P = float(probability)
    if not (0.0 < P < 1.0):
        raise ValueError(f"probability must be in (0, 1) (exclusive) for joint=True; got {probability}")
    grid = kwargs.get("grid", 11)
    wrench = kwargs.get("wrench")
    el = None if wrench is None else _Elastic(machine, wrench, float(position), float(orientation))
    q = 1.0 - 0.5 * (1.0 - P)
    hist = []
    a = None
    for _ in range(5):
        a = _allocate(machine, *args, probability=q, **rest, **kwargs)
        Wp = _workspace.workspace_grid(machine, grid) if poses is None else v.poses(poses)[0]
        Wp = np.vstack([np.asarray(Wp, float), a.active_poses]) if len(a.active_poses) else np.asarray(Wp, float)
        JW = _error_map(machine, np.ascontiguousarray(Wp), a.tolerances.parameters)
        if el is not None:  # the thresholds eps - |d_el(p)| as a scaling of the error map
            JW = JW * el.factors(Wp)[:, :, None]
        var = np.asarray(a.tolerances.sigma, float) ** 2
        jmin, _ = _joint_worst(JW, var, float(position), float(orientation))
        hist.append((q, jmin))
        if abs(jmin - P) <= 2e-4 * (1.0 - P):
            break
        y, f = math.log(1.0 - q), math.log(max(1.0 - jmin, 1e-300)) - math.log(1.0 - P)
        if len(hist) == 1:
            y_new = y - f  # 1 - jmin proportional to 1 - q
        else:
            (q0, j0) = hist[-2]
            y0, f0 = math.log(1.0 - q0), math.log(max(1.0 - j0, 1e-300)) - math.log(1.0 - P)
            y_new = y - f * (y - y0) / (f - f0) if f != f0 else y - f
        q = min(max(1.0 - math.exp(y_new), P), 1.0 - 1e-9)
    # Final scaling: every evaluated pose meets the joint requirement.
    t = np.asarray(a.tolerances.values, float)
    ks = a.tolerances.k_sigma
    scale = 1.0
    if jmin < P:
        lo_s, hi_s = 0.5, 1.0
        for _ in range(40):
            mid = 0.5 * (lo_s + hi_s)
            if _joint_worst(JW, (mid * t / ks) ** 2, float(position), float(orientation))[0] >= P:
                lo_s = mid
            else:
                hi_s = mid
        scale = lo_s
    prob = _parse(
        machine,
        position,
        orientation,
        q,
        poses,
        groups,
        cost,
        bounds,
        distribution,
        k_sigma,
        parameters,
        grid,
        wrench=wrench,
    )
    tol = Tolerances(values=scale * t, distribution=a.tolerances.distribution, k_sigma=ks, parameters=parameters)
    cost_value = prob.cost.value(scale * t)
    # The baseline of the joint requirement: the uniform scaling f of the reference tolerances at
    # which the smallest joint probability over the same poses is P (secant steps on log f).
    t_ref = np.asarray(a.baseline.tolerances.values, float) / a.baseline.factor

    def g(f):
        jm = _joint_worst(JW, (f * t_ref / ks) ** 2, float(position), float(orientation))[0]
        return math.log(max(1.0 - jm, 1e-300)) - math.log(1.0 - P), jm

    f0, f1 = a.baseline.factor, 0.98 * a.baseline.factor
    g0, _ = g(f0)
    g1, j1 = g(f1)
    for _ in range(8):
        if abs(g1) < 1e-4 or g1 == g0:
            break
        f2 = math.exp(math.log(f1) - g1 * (math.log(f1) - math.log(f0)) / (g1 - g0))
        f0, g0 = f1, g1
        f1 = f2
        g1, j1 = g(f1)
    while j1 < P:  # on the safe side
        f1 *= 1.0 - 1e-5
        g1, j1 = g(f1)
    t_b = f1 * t_ref
    baseline = Baseline(
        f1,
        Tolerances(values=t_b, distribution=a.tolerances.distribution, k_sigma=ks, parameters=parameters),
        prob.cost.value(t_b),
    )
    active = a.active_poses
    pj = None
    probs = a.probability
    if len(active):
        Ja = _elastic_map(machine, prob, np.ascontiguousarray(active))
        pj = _joint.joint_probability(Ja[:, :3], Ja[:, 3:], (scale * t / ks) ** 2, float(position), float(orientation))
        if prob.elastic is not None:  # P(|J e| <= eps - |d_el|): the scaled map
            var_a = (scale * t / ks) ** 2
            probs = (_ball_probability(Ja[:, :3], var_a, position), _ball_probability(Ja[:, 3:], var_a, orientation))
        else:
            pp, po = machine.probability(active, tol, position=position, orientation=orientation)
            probs = (np.atleast_1d(np.asarray(pp, float)), np.atleast_1d(np.asarray(po, float)))
    check = _check(
        machine,
        dataclasses.replace(prob, probability=P),
        tol,
        a.check.poses,
        float(position),
        float(orientation),
        kwargs.get("check_samples", 20000),
        kwargs.get("seed", 0),
        a.check.note + "; joint requirement: P(both met) tested",
        joint=True,
    )
    dataclasses_replace = dataclasses.replace
    req = dict(a.requirement)
    req.update(probability=P, joint=True, separate_level=q)
    return dataclasses_replace(
        a,
        tolerances=tol,
        groups={name: scale * x for name, x in a.groups.items()},
        cost=cost_value,
        baseline=baseline,
        cost_ratio=cost_value / baseline.cost if baseline.cost else np.nan,
        probability=probs,
        check=check,
        requirement=req,
        joint_probability=pj,
        cost_terms=_cost_terms(prob, scale * t, t_b),
    )


def _allocate(
    machine,
    position=None,
    orientation=None,
    probability=0.99,
    poses=None,
    groups="type",
    cost="reciprocal",
    bounds=None,
    distribution="normal",
    k_sigma=3.0,
    parameters="raw",
    *,
    grid=11,
    check_samples=20000,
    seed=0,
    start=None,
    correlation=None,
    calibrated=None,
    wrench=None,
) -> Allocation:
    require("scipy.optimize", "synthesis", "m.allocate_tolerances")  # before any work
    prob = _parse(
        machine,
        position,
        orientation,
        probability,
        poses,
        groups,
        cost,
        bounds,
        distribution,
        k_sigma,
        parameters,
        grid,
        start,
        check_samples,
        seed,
        correlation,
        calibrated,
        wrench,
    )
    workspace = prob.poses is None
    W = _workspace.workspace_grid(machine, prob.grid) if workspace else prob.poses
    JW = _elastic_map(machine, prob, np.ascontiguousarray(W))
    if prob.T is not None:
        JW = JW @ prob.T
    meas = _measures(machine, prob)
    rows = [3 * (name == "orientation") for name, _ in prob.reqs]

    def worst_over_poses(t, scores=None, exact=False):
        """Per requirement: (pose, score) of the worst pose of W (and between grid points);
        exact=True: every pose's score solved (not only those that fail the requirement)."""
        found = []
        sc = scores if scores is not None else _scan(machine, prob, meas, W, JW, t, exact=exact)
        for i in range(len(prob.reqs)):
            if workspace:
                s_full = sc[i]
                _, pose, s = _search_worst(machine, meas[i], t, prob.k_sigma, W, starts=2, scores=s_full)
            else:
                k = int(np.argmax(sc[i]))
                pose, s = W[k].copy(), float(sc[i][k])
            found.append((pose, s))
        return found

    # Baseline: uniform scaling of the reference (the requirements are homogeneous of degree 1 in t).
    t_ref = prob.A @ prob.ref
    # Exact scores at every pose: the ranking by P(|error| <= eps) of _scan is not the ranking by
    # the quantile, whose true maximum the factor needs (for any probability).
    ref_worst = worst_over_poses(t_ref, exact=True)
    factors = [eps / s if s > 0 else np.inf for (_, eps), (_, s) in zip(prob.reqs, ref_worst)]
    factor = float(min(factors))
    if not np.isfinite(factor):
        raise ValueError("the requirement cannot bind: no parameter moves the measured error at these poses")
    t_base = factor * t_ref
    if not np.all(t_base <= _core.MAX_TOLERANCE):
        j = int(np.argmax(t_base))
        raise ValueError(
            f"the requirement is met by any tolerance: the uniform scaling of the reference tolerances "
            f"that meets it (factor {factor:.6g}, {prob.labels[j]} = {t_base[j]:.6g} "
            f"{'rad' if _kind_of(prob.labels[j]) else 'mm'}) is beyond the largest tolerance pkmsens takes "
            f"({_core.MAX_TOLERANCE:g} mm or rad); give a smaller "
            + " and/or ".join(
                f"{name} (now {eps:g} {'mm' if name == 'position' else 'rad'})" for name, eps in prob.reqs
            )
        )
    baseline_cost = prob.cost.value(t_base)
    if not (np.isfinite(baseline_cost) and baseline_cost > 0):
        raise ValueError(
            f"the cost of the uniform baseline (the reference tolerances times {factor:.6g}) is {baseline_cost:g}: "
            "the cost must be finite and > 0 for the tolerances of the problem (the allocation's cost_ratio "
            "compares its cost with the baseline's); check the cost model or function"
        )
    baseline = Baseline(
        factor,
        _computed_tolerances(
            values=t_base, distribution=prob.distribution, k_sigma=prob.k_sigma, parameters=prob.parameters
        ),
        baseline_cost,
    )

    # Feasibility at the lower bounds (the smallest errors the bounds allow).
    t_lo = prob.A @ prob.lo
    for (name, eps), (pose, s) in zip(prob.reqs, worst_over_poses(t_lo)):
        if s > eps * (1 + _FEASIBILITY_RTOL):
            what = "worst case" if prob.probability is None else f"{prob.probability:g}-quantile"
            unit = "mm" if name == "position" else "rad"
            if prob.elastic is not None:  # the scores are scaled by eps / (eps - |d_el|)
                left = float(prob.elastic.thresholds(pose)[name][0])
                raise ValueError(
                    f"infeasible: even with every tolerance at its lower bound the {what} of the geometric "
                    f"{name} error is {s * left / eps:.6g} {unit} at pose {tuple(np.round(pose, 4))} mm, above "
                    f"the {left:.6g} {unit} that the elastic deflection under the wrench leaves of the required "
                    f"{name} = {eps:g} {unit}; loosen the requirement, lower the load or lower the bounds"
                )
            raise ValueError(
                f"infeasible: even with every tolerance at its lower bound the {what} of the {name} "
                f"error is {s:.6g} {unit} at pose {tuple(np.round(pose, 4))} mm, above the required "
                f"{name} = {eps:g} {unit}; loosen the requirement or lower the bounds"
            )

    # Cutting-plane loop.
    cuts = _Cuts(prob)
    x = np.where(np.isnan(prob.start), factor * prob.ref, prob.start)
    x = np.clip(x, prob.lo, prob.hi)
    u = np.log(x)

    def add_cut(i, pose, t):
        Jm = _elastic_map(machine, prob, pose[None])[0, rows[i] : rows[i] + 3]
        if prob.T is not None:
            Jm = Jm @ prob.T
        sign = meas[i].worst_signs(pose[None], t)[0] if prob.probability is None else None
        return cuts.add(i, pose, Jm, sign)

    scores0 = _scan(machine, prob, meas, W, JW, x @ prob.A.T)
    for i in range(len(prob.reqs)):
        for k in np.argsort(-scores0[i])[:4]:
            add_cut(i, W[k], prob.A @ x)
        add_cut(i, ref_worst[i][0], prob.A @ x)
    iterations, max_excess, evaluated = 0, np.inf, len(W)
    while iterations < 60:
        iterations += 1
        u, res = _solve_master(prob, cuts, u)
        if not res.success:
            raise ValueError(
                f"the tolerance optimisation failed: SLSQP stopped with status {res.status} "
                f"({res.message}) after {res.nit} iterations in cutting-plane iteration {iterations} "
                f"(cost {prob.cost.value(prob.A @ np.exp(np.clip(res.x, np.log(prob.lo), np.log(prob.hi)))):.6g}); "
                "no allocation is returned. A cost must be smooth, finite and bounded below on the bounds "
                "(a callable cost: check its values); otherwise try other bounds, start= or groups"
            )
        x = np.exp(u)
        t = prob.A @ x
        sc = _scan(machine, prob, meas, W, JW, t)
        added = 0
        excess = -np.inf
        for i, (_, eps) in enumerate(prob.reqs):
            ratio = sc[i] / eps - 1.0
            excess = max(excess, float(ratio.max()))
            for k in np.argsort(-ratio)[:5]:
                if ratio[k] > _FEASIBILITY_RTOL:
                    added += add_cut(i, W[k], t)
        if workspace:
            for i, (pose, s) in enumerate(worst_over_poses(t, sc)):
                evaluated += 1
                r = s / prob.reqs[i][1] - 1.0
                excess = max(excess, r)
                if r > _FEASIBILITY_RTOL:
                    added += add_cut(i, pose, t)
        cs = cuts.scores(x) / np.array(cuts.eps) - 1.0
        excess = max(excess, float(cs.max()))
        max_excess = excess
        if not added:
            break
    # Final scaling: every evaluated pose meets the requirement (homogeneity of degree 1 in t).
    if max_excess > 0:
        x = np.maximum(x / (1.0 + max_excess), prob.lo)
    t = prob.A @ x
    tol = Tolerances(values=t, distribution=prob.distribution, k_sigma=prob.k_sigma, parameters=prob.parameters)
    ratios = cuts.scores(x) / np.array(cuts.eps)
    active_idx = [j for j in range(len(ratios)) if ratios[j] > 1.0 - _ACTIVE_RTOL]
    active = []
    for j in active_idx:
        if not any(np.allclose(cuts.poses[j], q, atol=1e-6) for q in active):
            active.append(cuts.poses[j])
    active = np.array(active) if active else np.empty((0, 3))

    eps_p = dict(prob.reqs).get("position")
    eps_o = dict(prob.reqs).get("orientation")
    probs, wc = None, None
    if len(active):
        if prob.probability is not None and (prob.T is not None or prob.elastic is not None):
            # P(|J e| <= eps - |d_el|) = P(|(eps / (eps - |d_el|)) J e| <= eps): the scaled map
            Ja = _elastic_map(machine, prob, np.ascontiguousarray(active))
            if prob.T is not None:
                Ja = Ja @ prob.T
            var_a = _var(prob, t)
            probs = tuple(
                _ball_probability(Ja[:, r : r + 3], var_a, e) if e is not None else np.full(len(active), np.nan)
                for r, e in ((0, eps_p), (3, eps_o))
            )
        elif prob.probability is not None:
            pp, po = machine.probability(active, tol, position=eps_p, orientation=eps_o)
            probs = (np.asarray(pp, float), np.asarray(po, float))
        else:
            wc = machine.worst_case(active, tol)
    if len(active):
        check_poses = active
        note = f"Monte Carlo at the {len(active)} active pose(s)"
    else:
        # No pose binds (the bounds stop every tolerance first): the check samples the worst pose
        # of each requirement instead, and says so.
        check_poses = []
        for pose, _ in worst_over_poses(t):
            if not any(np.allclose(pose, q, atol=1e-6) for q in check_poses):
                check_poses.append(pose)
        check_poses = np.array(check_poses)
        note = (
            "no active pose (the requirement binds nowhere: the bounds stop the tolerances first); "
            f"Monte Carlo at the worst pose of each requirement instead ({len(check_poses)} pose(s))"
        )
    check = _check(machine, prob, tol, check_poses, eps_p, eps_o, prob.check_samples, prob.seed, note)
    cost_value = prob.cost.value(t)
    pj = None
    if len(active) and prob.probability is not None and eps_p is not None and eps_o is not None:
        Ja = _elastic_map(machine, prob, np.ascontiguousarray(active))
        if prob.T is not None:
            Ja = Ja @ prob.T
        pj = _joint.joint_probability(Ja[:, :3], Ja[:, 3:], _var(prob, t), eps_p, eps_o)
    members = {n: tuple(prob.labels[k] for k in np.nonzero(prob.A[:, g])[0]) for g, n in enumerate(prob.names)}
    requirement = {
        "position": eps_p,
        "orientation": eps_o,
        "probability": prob.probability,
        "joint": False,
        "distribution": prob.distribution,
        "k_sigma": prob.k_sigma,
        "shift": 0.0,
        "errors": prob.transform_note or "independent",
    }
    if prob.elastic is not None:
        requirement["wrench"] = [float(x) for x in prob.elastic.wrench]
        requirement["elastic"] = prob.elastic.summary(np.vstack([W, active]) if len(active) else W)
    return Allocation(
        tolerances=tol,
        groups={n: float(x[g]) for g, n in enumerate(prob.names)},
        cost=cost_value,
        baseline=baseline,
        cost_ratio=cost_value / baseline.cost if baseline.cost else np.nan,
        active_poses=active,
        probability=probs,
        worst_case=wc,
        iterations=iterations,
        check=check,
        requirement=requirement,
        max_excess=float(max_excess),
        evaluated_poses=int(evaluated),
        group_members=members,
        joint_probability=pj,
        cost_model=prob.cost.describe(),
        bounds=(prob.A @ prob.lo, prob.A @ prob.hi),
        machine=machine,
        cost_terms=_cost_terms(prob, t, t_base),
    )


def _cost_terms(prob, t, t_base) -> tuple:
    c = prob.cost
    if c.callable is not None:
        return ()
    return (np.asarray(c.a + c._terms(np.asarray(t, float)), float), np.asarray(c.a + c._terms(t_base), float))


def _check(machine, prob, tol, active, eps_p, eps_o, n, seed, note="", joint=False) -> AllocationCheck:
    model = "exact" if prob.parameters == "raw" else "linear"
    K = len(active)
    joint = bool(joint and prob.probability is not None and eps_p is not None and eps_o is not None)
    pj, sj = np.full(K, np.nan), np.full(K, np.nan)
    cols = {k: np.full(K, np.nan) for k in ("pp", "sp", "po", "so", "mp", "mo")}
    failed = 0
    sample_tol = tol
    if prob.probability is None:
        sample_tol = _computed_tolerances(values=tol.values, distribution="uniform", parameters=prob.parameters)
    # The thresholds of the geometric errors per pose: eps, or eps - |d_el(p)| under a wrench.
    th_p = None if eps_p is None else np.full(K, float(eps_p))
    th_o = None if eps_o is None else np.full(K, float(eps_o))
    if getattr(prob, "elastic", None) is not None and K:
        th = prob.elastic.thresholds(np.asarray(active, float))
        th_p, th_o = th.get("position", th_p), th.get("orientation", th_o)
        note += "; thresholds reduced by the elastic deflection under the wrench at each pose"
    for j, pose in enumerate(active):
        eps_p = None if th_p is None else float(th_p[j])
        eps_o = None if th_o is None else float(th_o[j])
        if prob.T is not None:  # correlated or compensated errors: raw errors = T u (numpy draws)
            X = exact_samples(
                machine,
                pose,
                tol.values,
                tol.distribution,
                tol.k_sigma,
                0.0,
                n,
                seed + j,
                prob.parameters,
                transform=(prob.T, prob.sel),
            )
            m_ok = max(len(X), 1)
            failed += n - len(X)
            dpn, dtn = np.linalg.norm(X[:, :3], axis=1), np.linalg.norm(X[:, 3:], axis=1)
            for key, sk, nn, e in (("pp", "sp", dpn, eps_p), ("po", "so", dtn, eps_o)):
                if e is not None:
                    cols[key][j] = np.mean(nn <= e)
                    cols[sk][j] = math.sqrt(cols[key][j] * (1 - cols[key][j]) / m_ok)
            cols["mp"][j], cols["mo"][j] = dpn.max(), dtn.max()
            if joint:
                pj[j] = np.mean((dpn <= eps_p) & (dtn <= eps_o))
                sj[j] = math.sqrt(pj[j] * (1 - pj[j]) / m_ok)
            continue
        # Failed samples are counted in n_failed: monte_carlo does not warn about them here (a
        # context variable of this thread, not a process-wide warnings filter: M1 of issue 26).
        keep = joint
        with _context(quiet_failed_samples, True):
            r = machine.monte_carlo(
                pose,
                sample_tol,
                n=n,
                seed=seed,
                threads=0,
                model=model,
                position=eps_p,
                orientation=eps_o,
                bins=16,
                keep_samples=keep,
            )
        if keep:
            smp = r.samples
            ok_rows = ~np.isnan(smp[:, 0])
            dpn = np.linalg.norm(smp[ok_rows, :3], axis=1)
            both = (dpn <= eps_p) & (np.linalg.norm(smp[ok_rows, 3:], axis=1) <= eps_o)
            n_ok = max(int(ok_rows.sum()), 1)
            pj[j] = float(both.mean()) if ok_rows.any() else np.nan
            sj[j] = math.sqrt(pj[j] * (1.0 - pj[j]) / n_ok)
        failed += r.n_failed
        cols["pp"][j], cols["sp"][j] = r.p_position, r.se_position
        cols["po"][j], cols["so"][j] = r.p_orientation, r.se_orientation
        cols["mp"][j], cols["mo"][j] = r.max
    if prob.probability is not None:
        ok = True
        tested = ((pj, sj, 1.0),) if joint else ((cols["pp"], cols["sp"], eps_p), (cols["po"], cols["so"], eps_o))
        for p, se, eps in tested:
            if eps is not None:
                # The standard error under the requirement, sqrt(P (1 - P) / n), when larger than the
                # estimate's (a small P whose estimate is 0 has se 0: no false alarm then).
                se0 = math.sqrt(prob.probability * (1.0 - prob.probability) / n)
                ok &= bool(np.all(p >= prob.probability - 3 * np.maximum(np.maximum(se, se0), 1e-12)))
        resolution = n * min(prob.probability, 1.0 - prob.probability)
        if resolution < 10:
            note += (
                f"; n min(P, 1 - P) = {resolution:.3g} < 10: too few samples to test P = {prob.probability:g} "
                "(raise check_samples)"
            )
    else:
        ok = True
        for mx, eps in ((cols["mp"], th_p), (cols["mo"], th_o)):
            if eps is not None:
                ok &= bool(np.all(mx <= 1.01 * eps))
    if K == 0:
        ok = False  # nothing was sampled: nothing holds
        note += "; no pose was sampled"
    return AllocationCheck(
        np.array(active),
        model,
        n,
        cols["pp"],
        cols["sp"],
        cols["po"],
        cols["so"],
        cols["mp"],
        cols["mo"],
        int(failed),
        bool(ok),
        note,
        pj if joint else np.empty(0),
        sj if joint else np.empty(0),
    )


# ---- the public methods ------------------------------------------------------------------------------
def allocate_tolerances(
    machine,
    position: float | None = None,
    orientation: float | None = None,
    probability: float | None = 0.99,
    poses: npt.ArrayLike | None = None,
    groups: str | Mapping[str, Sequence[str]] = "type",
    cost: str | Callable[[np.ndarray], float] | Mapping[str, Any] = "reciprocal",
    bounds: Mapping[str, tuple[float, float]] | None = None,
    distribution: str = "normal",
    k_sigma: float = 3.0,
    parameters: str = "raw",
    *,
    grid: int = 11,
    check_samples: int = 20000,
    seed: SeedLike = 0,
    start: Mapping[str, float] | npt.ArrayLike | None = None,
    joint: bool = False,
    shift: float = 0.0,
    verify_samples: int | None = None,
    correlation: Mapping[str, tuple[Sequence[str], float]] | None = None,
    calibrated: Any = None,
    wrench: npt.ArrayLike | None = None,
) -> Allocation:
    if not isinstance(joint, bool):
        raise TypeError(f"joint must be True or False, got {joint!r}")
    a = allocate(
        machine,
        position,
        orientation,
        probability,
        poses,
        groups,
        cost,
        bounds,
        distribution,
        k_sigma,
        parameters,
        grid=grid,
        check_samples=check_samples,
        seed=seed,
        start=start,
        joint=joint,
        shift=shift,
        verify_samples=verify_samples,
        correlation=correlation,
        calibrated=calibrated,
        wrench=wrench,
    )
    _warn_if_missed(a)
    return a


def contributions(machine, p: Poses, tol: Tolerances) -> Contributions:
    tol = _check_tol(tol)
    P, single = v.poses(p)
    _workspace._warn_outside(machine, P)
    G = _error_map(machine, P, tol.parameters)
    t = np.asarray(tol.values, float)
    col = np.linalg.norm(G[:, :3], axis=1) * t, np.linalg.norm(G[:, 3:], axis=1) * t  # (N, K)
    shares = []
    for c in col:
        # The shares are homogeneous of degree 0: each pose's contributions in a scaled unit
        # where their squares neither underflow nor overflow (1 in the usual range).
        s2 = (c / _unit(c, axis=1)) ** 2
        tot = s2.sum(axis=1, keepdims=True)
        shares.append(np.divide(s2, tot, out=np.zeros_like(s2), where=tot > 0))
    orders = [np.argsort(-s, axis=1, kind="stable") for s in shares]
    pick = (lambda a: a[0]) if single else (lambda a: a)
    return Contributions(
        labels=_labels(tol.parameters),
        variance_position=pick(shares[0]),
        variance_orientation=pick(shares[1]),
        worst_case_position=pick(col[0]),
        worst_case_orientation=pick(col[1]),
        order_position=pick(orders[0]),
        order_orientation=pick(orders[1]),
    )
