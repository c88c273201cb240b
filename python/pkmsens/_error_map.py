"""The linear error model per pose: the error maps (raw or paper parameters), their covariances'
eigen-decomposition, the ball probability and quantile of |dp| and |dtheta| (docs/math.md#closed-form-probability),
the standard deviation of each distribution, and Machine.quantile. Feature modules build on it;
it imports no feature module."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core, _workspace
from . import _validate as v
from ._tolerance import Tolerances, _check_tol
from ._typing import Poses


def _labels(parameters: str) -> tuple:
    return tuple(_core.RAW_PARAMETERS if parameters == "raw" else _core.POSITION_PARAMETERS)


def _error_map(machine, P: np.ndarray, parameters: str) -> np.ndarray:
    """(N, 6, K): rows dp then dtheta per unit error of each parameter (K = 60 raw or 33 paper)."""
    if parameters == "raw":
        return np.asarray(machine._core.raw_jacobian(P))
    d = machine._core.dvm(P)
    J, Jt = np.asarray(d["J"]), np.asarray(d["J_theta"])
    pos = list(_core.POSITION_PARAMETERS)
    cols = [pos.index(s) for s in _core.ORIENTATION_PARAMETERS]
    out = np.zeros((len(P), 6, 33))
    out[:, :3] = J
    out[:, 3:, cols] = Jt
    return out


def _eig(Jm: np.ndarray, var: np.ndarray):
    """Eigenvalues (N, 3), clamped >= 0, and eigenvectors of the covariances Jm diag(var) Jm^T."""
    cov = np.einsum("nik,k,njk->nij", Jm, var, Jm)
    lam, U = np.linalg.eigh(cov)
    scale = np.maximum(lam[:, -1:], 1e-300)
    return np.where(lam > 1e-12 * scale, lam, 0.0), U


def _ball_probability(Jm: np.ndarray, var: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """P(|X| <= radius) for X ~ N(0, Jm diag(var) Jm^T), per pose (radius broadcast to (N,))."""
    lam, _ = _eig(Jm, var)
    radius = np.broadcast_to(np.asarray(radius, float), (len(Jm),))
    out = np.ones(len(Jm))
    live = lam[:, -1] > 0
    if np.any(live):
        out[live] = _core.gchisq_cdf_batch(np.ascontiguousarray(lam[live]), np.ascontiguousarray(radius[live] ** 2))
    return out


def _ball_quantile(Jm: np.ndarray, var: np.ndarray, q: float, gradient: bool = False):
    """The q-quantile r of |X| (N,), and with gradient=True also dr / d var (N, K)."""
    lam, U = _eig(Jm, var)
    n = len(Jm)
    r = np.zeros(n)
    live = lam[:, -1] > 0
    if np.any(live):
        x = _core.gchisq_quantile_batch(np.ascontiguousarray(lam[live]), np.full(int(live.sum()), float(q)))
        r[live] = np.sqrt(x)
    if not gradient:
        return r
    grad = np.zeros((n, Jm.shape[2]))
    if np.any(live):
        lw = np.ascontiguousarray(lam[live])
        _, dlam, dx = _core.gchisq_cdf_gradient_batch(lw, np.ascontiguousarray(r[live] ** 2))
        proj = np.einsum("nji,njk->nik", U[live], Jm[live]) ** 2  # (d lambda_i / d var_k)
        dF = np.einsum("ni,nik->nk", dlam, proj)  # d cdf / d var_k
        grad[live] = -dF / dx[:, None] / (2.0 * r[live][:, None])  # implicit function theorem
    return r, grad


_UNIT_RANGE = (2.0**-300, 2.0**300)  # values whose squares (times any Jacobian entry) stay normal


def _unit(x: np.ndarray, axis=None):
    """A power of two u such that max |x| / u lies in [1, 2), where max |x| (over axis, keepdims)
    is outside _UNIT_RANGE; 1 where it is inside (or 0): x / u is then exact and unchanged."""
    m = np.max(np.abs(x), axis=axis, keepdims=axis is not None)
    lo, hi = _UNIT_RANGE
    scaled = (m > 0) & np.isfinite(m) & ((m < lo) | (m > hi))
    e = np.frexp(np.where(scaled, m, 1.0))[1] - 1
    u = np.where(scaled, np.ldexp(1.0, e), 1.0)
    return float(u) if axis is None else u


def _std_factor(distribution: str, k_sigma: float) -> float:
    """The standard deviation of one error divided by its tolerance t (docs/math.md#distributions)."""
    if distribution == "uniform":
        return 1.0 / math.sqrt(3.0)
    if distribution == "truncnormal":
        k = float(k_sigma)
        phi = math.exp(-0.5 * k * k) / math.sqrt(2.0 * math.pi)
        mass = math.erf(k / math.sqrt(2.0))
        return math.sqrt(max(1.0 - 2.0 * k * phi / mass, 0.0)) / k
    return 1.0 / float(k_sigma)


def describe_distribution(distribution: str, k_sigma: float, shift: float = 0.0) -> str:
    """The distribution of the errors in words, to be stated beside every number."""
    if distribution == "uniform":
        text = "uniform on [-t, t]"
    elif distribution == "truncnormal":
        text = f"normal, sigma = t / {k_sigma:g}, truncated to [-t, t]"
    else:
        text = f"normal, sigma = t / {k_sigma:g}"
    if shift:
        text += f", mean shifted by {shift:g} t (worst signs)"
    return text


def quantile(machine, p: Poses, tol: Tolerances, q: npt.ArrayLike) -> tuple[Any, Any]:
    tol = _check_tol(tol)
    if tol.distribution != "normal":
        raise ValueError(
            f"the closed-form quantile needs distribution='normal', got {tol.distribution!r}; "
            "use monte_carlo(...).quantile for other distributions"
        )
    P, single = v.poses(p)
    qa = v._numeric_array(q, "q").reshape(np.shape(q))
    if not np.all((qa > 0) & (qa < 1)):
        raise ValueError(f"q must be in (0, 1) (exclusive), got {q!r}")
    _workspace._warn_outside(machine, P)
    G = _error_map(machine, P, tol.parameters)
    # The quantiles are homogeneous of degree 1 in the tolerances: extreme ones are computed
    # in a scaled unit (a power of two, exact), where their variances neither underflow nor
    # overflow, and scaled back (1 otherwise: the same numbers as without scaling).
    sigma = np.asarray(tol.sigma, float)
    unit = _unit(sigma)
    var = (sigma / unit) ** 2
    out = []
    for rows in (slice(0, 3), slice(3, 6)):
        res = unit * np.stack([_ball_quantile(G[:, rows], var, float(qq)) for qq in qa.ravel()], axis=-1)
        res = res.reshape((len(P),) + qa.shape)
        out.append(res[0] if single else res)
    if single and qa.ndim == 0:
        return float(out[0]), float(out[1])
    return out[0], out[1]
