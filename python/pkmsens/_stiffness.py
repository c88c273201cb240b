"""Stiffness of the machines (docs/math.md#stiffness): the Cartesian stiffness by the virtual-joint
method, deflections under loads, the error budget (geometric plus elastic) and the relation of
stiffness to the sensitivity indices; pkmsens.Machine's stiffness methods forward here."""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core, _error_map, _registry, _workspace
from . import _validate as v
from ._optional import tomllib
from ._result import Result
from ._tolerance import Tolerances, _check_tol
from ._typing import Array, Poses

#: A typical machining load for the maps and the report: 100 N across the tool (N, N mm).
MACHINING_WRENCH = (100.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True, eq=False, repr=False)
class Deflection(Result):
    """Deflection of the tool point under a wrench (a batch adds a leading N axis).

    dp (3,) mm and dtheta (3,) rad; stiffness (6, 6): the tangent stiffness at the end (the
    Cartesian stiffness when linear); bar_forces (3, 2): axial force of bar j of leg i (N,
    tension > 0); increments: load increments of the non-linear path (0 when linear)."""

    _UNITS = {"dp": "mm", "dtheta": "rad", "stiffness": "N/mm, N/rad, N mm/mm, N mm/rad", "bar_forces": "N"}

    dp: np.ndarray
    dtheta: np.ndarray
    stiffness: np.ndarray
    bar_forces: np.ndarray
    increments: Any


@dataclass(frozen=True, eq=False, repr=False)
class StiffnessIndices(Result):
    """Translational and rotational stiffness at a pose (a batch adds a leading N axis).

    translational (3,): eigenvalues (N/mm, ascending) of (C_tt)^-1, C = K^-1 the Cartesian
    compliance (the stiffness against a force when the platform may turn freely);
    translational_directions (3, 3): their unit eigenvectors (columns); rotational (3,) N mm/rad
    and rotational_directions likewise from C_rr."""

    _UNITS = {
        "translational": "N/mm",
        "rotational": "N mm/rad",
        "translational_directions": "",
        "rotational_directions": "",
    }

    translational: np.ndarray
    translational_directions: np.ndarray
    rotational: np.ndarray
    rotational_directions: np.ndarray


@dataclass(frozen=True, eq=False, repr=False)
class ErrorBudget(Result):
    """Geometric plus elastic position error at a pose (a batch adds a leading N axis).

    geometric: the tolerances' worst case (or quantile) of |dp| (mm); elastic: |dp| of the
    deflection under the wrench (mm); total = geometric + elastic (the bound of
    |dp_geometric + dp_elastic| by the triangle inequality, exact when they are aligned);
    geometric_share and elastic_share: their fractions of the total; method: "worst_case" or
    "quantile q"."""

    _UNITS = {"geometric": "mm", "elastic": "mm", "total": "mm", "geometric_share": "", "elastic_share": ""}

    geometric: Any
    elastic: Any
    total: Any
    geometric_share: Any
    elastic_share: Any
    method: str


def elastic_from_file(data: bytes) -> dict | None:
    """The [elastic] table of a machine file's bytes in the layout of ``Machine.elastic``, checked
    by derive's whitelist (derive/elastic.py), or None when the file has none. Used for machines
    loaded at run time (``pkmsens.load_machine``), whose data are not in the compiled defaults."""
    from derive import elastic as de

    table = tomllib().loads(data.decode("utf-8")).get("elastic")
    e = de.parse(table)
    if e is None:
        return None

    def link(x: Any) -> dict:
        if x.kind == "rigid":
            return {"rigid": True}
        if x.kind == "beam":
            return dict(zip(de.SECTION, x.section))
        return {"compliance": [list(r) for r in x.compliance]}

    return {
        "actuator": {"stiffness": e.actuator_stiffness},
        "guide": link(e.guide),
        "carriage": link(e.carriage),
        "bars": link(e.bars),
        "effector": link(e.effector),
        "joints": {
            "type": e.joint_type,
            "translational_stiffness": e.joint_translational_stiffness,
            "rotational_stiffness": e.joint_rotational_stiffness,
        },
    }


def _optional_toml(data: bytes) -> dict:
    return dict(tomllib().loads(data.decode("utf-8")))


def _runtime_elastic(name: str) -> dict | None:
    entry = _registry.RUNTIME_FILES.get(name)
    return None if entry is None else elastic_from_file(entry[0])


def _indices(K: np.ndarray) -> StiffnessIndices:
    C = np.linalg.inv(K)
    kt, vt = np.linalg.eigh(np.linalg.inv(C[:, :3, :3]))
    kr, vr = np.linalg.eigh(np.linalg.inv(C[:, 3:, 3:]))
    return StiffnessIndices(kt, vt, kr, vr)


def _default_elastic(machine) -> dict | None:
    d = _core.elastic_defaults(machine._machine_name)
    if d is None:  # a machine loaded at run time: its file's table
        return _runtime_elastic(machine._machine_name)
    return copy.deepcopy(d["model"])


def elastic(machine) -> dict | None:
    return _default_elastic(machine)


def elastic_source(machine) -> str | None:
    d = _core.elastic_defaults(machine._machine_name)
    if d is None:
        entry = _registry.RUNTIME_FILES.get(machine._machine_name)
        if entry is None or elastic_from_file(entry[0]) is None:
            return None
        table = _optional_toml(entry[0]).get("elastic", {})
        return str(table.get("source", ""))
    return str(d["source"])


def _elastic(machine, elastic: dict | None) -> dict | None:
    if elastic is None:
        return None if _core.elastic_defaults(machine._machine_name) is not None else _default_elastic(machine)
    if not isinstance(elastic, dict):
        raise TypeError(f"elastic must be a dict (the layout of m.elastic) or None, got {type(elastic).__name__}")
    merged = _default_elastic(machine) or {}
    merged.update(copy.deepcopy(elastic))
    return merged


@v.batched()
def stiffness(machine, p: Poses, elastic: dict | None = None) -> Array:
    return _core.stiffness(machine._core, p, _elastic(machine, elastic))


@v.batched()
def leg_stiffness(machine, p: Poses, elastic: dict | None = None) -> Array:
    return _core.leg_stiffness(machine._core, p, _elastic(machine, elastic))


@v.batched()
def stiffness_indices(machine, p: Poses, elastic: dict | None = None) -> StiffnessIndices:
    return _indices(_core.stiffness(machine._core, p, _elastic(machine, elastic)))


def deflection(
    machine,
    p: Poses,
    wrench: npt.ArrayLike,
    nonlinear: bool = False,
    elastic: dict | None = None,
) -> Deflection:
    P, single = v.poses(p, "p")
    W, one = v.poses(wrench, "wrench", width=6)
    if W.shape[0] not in (1, P.shape[0]):
        raise ValueError(f"wrench must have shape (6,) or ({P.shape[0]}, 6), got {np.shape(wrench)}")
    nonlinear = bool(nonlinear)
    r = _core.deflection(machine._core, P, W, _elastic(machine, elastic), nonlinear)
    out = Deflection(r["dx"][:, :3], r["dx"][:, 3:], r["stiffness"], r["bar_forces"], r["increments"])
    if single:
        return Deflection(out.dp[0], out.dtheta[0], out.stiffness[0], out.bar_forces[0], int(out.increments[0]))
    return out


def error_budget(
    machine,
    p: Poses,
    tolerances: Tolerances,
    wrench: npt.ArrayLike = MACHINING_WRENCH,
    quantile: float | None = None,
    nonlinear: bool = False,
    elastic: dict | None = None,
) -> ErrorBudget:
    tol = _check_tol(tolerances)
    P, single = v.poses(p, "p")
    if quantile is None:
        geo = np.atleast_1d(machine.worst_case(P, tol).position)
        method = "worst_case"
    else:
        q = float(v.real(quantile, "quantile"))
        geo = np.atleast_1d(_error_map.quantile(machine, P, tol, q)[0])
        method = f"quantile {q:g}"
    el = np.linalg.norm(np.atleast_2d(deflection(machine, P, wrench, nonlinear, elastic).dp), axis=-1)
    total = geo + el
    with np.errstate(invalid="ignore", divide="ignore"):
        gs = np.where(total > 0, geo / total, 0.0)
    es = 1.0 - gs
    if single:
        return ErrorBudget(float(geo[0]), float(el[0]), float(total[0]), float(gs[0]), float(es[0]), method)
    return ErrorBudget(geo, el, total, gs, es, method)


def stiffness_sensitivity_correlation(
    machine, poses: Poses | None = None, n: int = 7, elastic: dict | None = None
) -> dict:
    if poses is None:
        P = np.asarray(_workspace.workspace_grid(machine, n), float)  # type: ignore[attr-defined]
    else:
        P, _ = v.poses(poses, "poses")
    k_min = np.atleast_2d(stiffness_indices(machine, P, elastic).translational)[:, 0]
    mu = np.atleast_2d(machine.mu(P))  # type: ignore[attr-defined]
    norm = np.linalg.norm(mu, axis=1)

    def pearson(a, b):
        a, b = a - a.mean(), b - b.mean()
        den = np.sqrt((a * a).sum() * (b * b).sum())
        return float((a * b).sum() / den) if den > 1e-300 * len(a) and np.ptp(b) > 1e-12 * np.abs(b).max() else np.nan

    def ranks(a):
        order = np.argsort(a, kind="stable")
        r = np.empty(len(a))
        r[order] = np.arange(len(a))
        # average ranks of ties
        _, inv, counts = np.unique(a, return_inverse=True, return_counts=True)
        sums = np.bincount(inv, weights=r)
        return (sums / counts)[inv]

    kr_min = np.atleast_2d(stiffness_indices(machine, P, elastic).rotational)[:, 0]
    nu_norm = np.linalg.norm(np.atleast_2d(machine.nu(P)), axis=1)  # type: ignore[attr-defined]
    rk = ranks(k_min)
    return {
        "kr_min": kr_min,
        "pearson_rotational_nu": pearson(kr_min, nu_norm),
        "spearman_rotational_nu": pearson(ranks(kr_min), ranks(nu_norm)),
        "k_min": k_min,
        "mu": mu,
        "pearson": np.array([pearson(k_min, mu[:, j]) for j in range(mu.shape[1])]),
        "spearman": np.array([pearson(rk, ranks(mu[:, j])) for j in range(mu.shape[1])]),
        "pearson_norm": pearson(k_min, norm),
        "spearman_norm": pearson(rk, ranks(norm)),
        "argmin": P[int(np.argmin(k_min))],
        "argmax_mu": P[int(np.argmax(norm))],
    }


def stiffness_map(
    machine,
    tolerances: Tolerances | None = None,
    wrench: npt.ArrayLike = MACHINING_WRENCH,
    poses: Poses | None = None,
    n: int = 7,
    elastic: dict | None = None,
) -> dict:
    tol = Tolerances() if tolerances is None else _check_tol(tolerances)
    if poses is None:
        P = np.asarray(_workspace.workspace_grid(machine, n), float)  # type: ignore[attr-defined]
    else:
        P, _ = v.poses(poses, "poses")
    K = _core.stiffness(machine._core, P, _elastic(machine, elastic))
    ind = _indices(K)
    W, _ = v.poses(wrench, "wrench", width=6)
    if W.shape[0] != 1:
        raise ValueError(f"wrench must have shape (6,), got {np.shape(wrench)}")
    dp = np.linalg.solve(K, np.broadcast_to(W[0], (len(P), 6))[..., None])[:, :3, 0]
    defl = np.linalg.norm(dp, axis=1)
    geo = np.atleast_1d(machine.worst_case(P, tol).position)  # type: ignore[attr-defined]
    return {
        "poses": P,
        "k_min": ind.translational[:, 0],
        "k_min_direction": ind.translational_directions[:, :, 0],
        "kr_min": ind.rotational[:, 0],
        "kr_min_direction": ind.rotational_directions[:, :, 0],
        "deflection": defl,
        "geometric": geo,
        "elastic_share": defl / (defl + geo),
        "mu": np.atleast_2d(machine.mu(P)),  # type: ignore[attr-defined]
        "nu": np.atleast_2d(machine.nu(P)),  # type: ignore[attr-defined]
    }


def stiffness_dimension_sensitivity(
    machine, p: Poses, elastic: dict | None = None, relative_step: float = 1e-5
) -> dict:
    h = float(v.real(relative_step, "relative_step"))
    if not 0 < h <= 0.01:
        raise ValueError(f"relative_step must be in (0, 0.01], got {relative_step!r}")
    P, single = v.poses(p, "p")
    dims = dict(machine.dimensions)  # type: ignore[attr-defined]
    elastic = _elastic(machine, elastic)
    out = {}
    for name, value in dims.items():
        step = h * value
        k = []
        for sign in (1.0, -1.0):
            moved = _moved(machine, {**dims, name: value + sign * step})
            k.append(np.atleast_2d(_indices(_core.stiffness(moved, P, elastic)).translational)[:, 0])
        d = (k[0] - k[1]) / (2 * step)
        out[name] = float(d[0]) if single else d
    return out


def _moved(machine, dims: dict) -> Any:
    return _core.Machine(machine._machine_name, dims)
