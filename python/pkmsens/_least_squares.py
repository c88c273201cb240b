"""The calibration's least squares: the parameter labels and scales (lengths mm, angles in units of
1/L rad), the measurements' check, the residuals and Jacobians of the exact model, and the
Levenberg-Marquardt fit (``solve``) that ``Machine.identify`` and ``pkmsens.firmware`` share
(docs/math.md#identification). It imports no feature module."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _core
from . import _labels as _labels_mod
from ._result import Result
from .measurements import Measurements

# The 9 nuisance parameters, after the 60 raw errors (the core's CALIBRATION_PARAMETERS).
NUISANCE_PARAMETERS: tuple = tuple(_core.CALIBRATION_PARAMETERS[60:])
NUISANCE_GROUPS = {"frame": range(0, 6), "bed": range(6, 9)}


class CalibrationWarning(UserWarning):
    """A calibration whose result should not be trusted as it stands: a chi-square per degree of
    freedom far above 1, a fit that did not converge, or estimates many prior sigmas out. The
    message names the likely cause (units, tower order, step distance, wrong dimensions)."""


def _labels() -> tuple:
    return tuple(_core.CALIBRATION_PARAMETERS)


def _scale(machine) -> np.ndarray:
    """Scale of each of the 69 parameters (mm for lengths, 1/L rad for angles): the core's."""
    return np.asarray(_core.calibration_scale(machine._core))


@dataclass(frozen=True, eq=False, repr=False)
class CalibrationDesign(Result):
    """Chosen measurement points (docs/math.md#measurement-design).

    indices (into the candidates), points (poses, mm), rho (commanded joint coordinates, mm),
    kind, criterion ("D" or "E"), observability (O1-O5 of the chosen points), value (the
    criterion: log det of the information matrix on the base parameters, or its smallest
    eigenvalue), base_parameters, measurements (unit-sigma placeholders at the chosen points, for
    identifiability), passes (exchange passes run), swaps (exchanges made)."""

    _UNITS = {"points": "mm", "rho": "mm"}

    indices: np.ndarray
    points: np.ndarray
    rho: np.ndarray
    kind: str
    criterion: str
    observability: dict
    value: float
    base_parameters: tuple
    measurements: Measurements
    passes: int
    swaps: int

    def to_dataframe(self) -> Any:
        """One row per chosen point (index: its candidate index): x, y, z and rho_1..3 (mm).

        Returns
        -------
        pandas.DataFrame

        Raises
        ------
        ImportError
            pandas is not installed (``pip install "pkmsens[pandas]"``).
        """
        pd = _labels_mod.pandas()
        P, R = np.asarray(self.points).reshape(-1, 3), np.asarray(self.rho).reshape(-1, 3)
        cols = {"x": P[:, 0], "y": P[:, 1], "z": P[:, 2], "rho_1": R[:, 0], "rho_2": R[:, 1], "rho_3": R[:, 2]}
        return pd.DataFrame(cols, index=pd.Index(np.asarray(self.indices).reshape(-1), name="candidate"))


def _check_measurements(data) -> Measurements:
    if isinstance(data, CalibrationDesign):
        return data.measurements
    if not isinstance(data, Measurements):
        raise TypeError(
            f"measurements must be a pkmsens.Measurements (or a CalibrationDesign), got {type(data).__name__}"
        )
    if len(data) == 0:
        raise ValueError("measurements is empty")
    return data


def _residuals(real_core, data: Measurements, nuisance: np.ndarray, jacobian: bool):
    return _core.calibration_residuals(real_core, *data._arrays(), nuisance, jacobian)


class _Linear:
    """The raw errors as a function of the estimated parameters q: e = E q (a selection)."""

    def __init__(self, indices):
        self.indices = np.asarray(indices, dtype=int)
        self.E = np.zeros((60, len(self.indices)))
        self.E[self.indices, np.arange(len(self.indices))] = 1.0

    def errors(self, q):
        return self.E @ q

    def jacobian(self, q):
        return self.E


def solve(
    machine,
    data: Measurements,
    model,
    nuisance_cols: np.ndarray,
    q0: np.ndarray,
    prior_sigma: np.ndarray | None,
    q_scale: np.ndarray,
    max_iterations: int = 50,
    tolerance: float = 1e-10,
    base_errors: np.ndarray | None = None,
    first=None,
):
    """Levenberg-Marquardt (starting as pure Gauss-Newton) on the exact model, with the exact
    Jacobian at the current estimate: minimises |r(q, n)|^2 + |q / prior_sigma|^2 over q (the
    model's parameters, errors e = model.errors(q)) and the nuisance parameters n.

    first: (r, K) already computed at the start (zero errors and nuisance), if known.
    Stops when the step (scaled) or the decrease of the cost it brings is negligible.
    Returns (q, nuisance (9,), r, J (weighted, with prior rows), history, converged)."""
    nq = len(q0)
    nn = len(nuisance_cols)
    x = np.concatenate([q0, np.zeros(nn)])
    xs = np.concatenate([q_scale, _scale(machine)[nuisance_cols]])
    base = np.zeros(60) if base_errors is None else base_errors

    def evaluate(x, jac=True, known=None):
        if known is not None:
            return known
        e = base + model.errors(x[:nq])
        nu = np.zeros(9)
        nu[nuisance_cols - 60] = x[nq:]
        real = _core.RealMachine(machine._core, e)
        r, K = _residuals(real, data, nu, jac)
        if prior_sigma is not None:
            r = np.concatenate([r, x[:nq] / prior_sigma])
        if not jac:
            return r, None
        J = np.hstack([K[:, :60] @ model.jacobian(x[:nq]), K[:, nuisance_cols]])
        if prior_sigma is not None:
            J = np.vstack([J, np.hstack([np.diag(1.0 / prior_sigma), np.zeros((nq, nn))])])
        return r, J

    r, J = evaluate(x, known=first if (first is not None and base_errors is None and not np.any(q0)) else None)
    cost = float(r @ r)
    history = [(cost, 0.0)]
    lam = 0.0
    converged = False
    it = 0
    for it in range(1, max_iterations + 1):  # noqa: B007  (it is the iteration count returned)
        Js = J * xs
        g = Js.T @ r
        H = Js.T @ Js
        d = np.diag(H).copy()
        d[d <= 0] = 1.0
        while True:
            try:
                step_s = -np.linalg.solve(H + lam * np.diag(d), g)
            except np.linalg.LinAlgError:
                lam = max(lam * 10, 1e-9)
                continue
            x_new = x + step_s * xs
            try:
                r_new, _ = evaluate(x_new, jac=False)
                cost_new = float(r_new @ r_new)
            except ValueError:
                cost_new = np.inf
            if cost_new <= cost * (1 + 1e-14) or lam > 1e12:
                break
            lam = max(lam * 10, 1e-6)
        if not np.isfinite(cost_new):
            break
        step_norm = float(np.linalg.norm(step_s))
        x = x_new
        decrease = cost - cost_new
        small = (
            step_norm <= tolerance * (1 + np.linalg.norm(x / xs))
            or 0 <= decrease <= 1e-8 * cost_new  # negligible against the chi-square
            or abs(decrease) <= 1e-15 * max(cost, 1e-300)
        )
        cost = cost_new
        r, J = evaluate(x)
        history.append((cost, step_norm))
        lam = lam / 10 if lam > 1e-6 else 0.0
        if small:
            converged = True
            break
    nu = np.zeros(9)
    nu[nuisance_cols - 60] = x[nq:]
    return x[:nq], nu, r, J, history, converged, it
