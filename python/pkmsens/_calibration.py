"""Calibration of a real machine from its measurements: identifiability and observability,
measurement design, identification (docs/math.md#calibration).

Functions of a machine, to which ``pkmsens.Machine``'s methods forward: ``with_errors``,
``identifiability`` (the core's, pkmsens/calibration.hpp), ``design_calibration`` and ``identify``.

Parameters are scaled for every rank decision and index: lengths in mm, angles in units of
1 mm at the machine's bar length L (an angle of 1/L rad), so that length and angle columns of the
identification Jacobian are comparable (docs/math.md#identifiability)."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from . import _core, firmware, priors
from . import _labels as _labels_mod
from . import _validate as v
from ._least_squares import (
    NUISANCE_GROUPS,
    CalibrationDesign,
    CalibrationWarning,
    _check_measurements,
    _labels,
    _Linear,
    _residuals,
    _scale,
    solve,
)
from ._real_machine import RealMachine
from ._result import Result
from ._tolerance import Tolerances
from .measurements import ROWS, Measurements

if TYPE_CHECKING:
    from .firmware import FirmwareConfig


# Thresholds of the checks after a fit (docs/math.md#identification).
CHECK_PRIOR_SIGMAS = 6.0  # |estimate| / prior sigma beyond which an estimate is implausible
CHECK_CHI2 = 4.0  # chi-square per degree of freedom beyond 1 + max(CHECK_CHI2 - 1, 8 sqrt(2 / dof))


def _parameter_indices(parameters) -> np.ndarray:
    """Raw-parameter indices from None (all 60), labels or integer indices."""
    if parameters is None:
        return np.arange(60)
    if isinstance(parameters, str):
        parameters = [parameters]
    labels = list(_core.RAW_PARAMETERS)
    out = []
    for p in parameters:
        if isinstance(p, str):
            if p not in labels:
                raise ValueError(
                    f"parameters: unknown raw parameter {p!r}; allowed: RAW_PARAMETERS labels such as 'drho1'"
                )
            out.append(labels.index(p))
        elif isinstance(p, (int, np.integer)) and not isinstance(p, bool):
            if not 0 <= p < 60:
                raise ValueError(f"parameters: index {p} out of range [0, 60)")
            out.append(int(p))
        else:
            raise TypeError(f"parameters must be raw-parameter labels or indices, got {type(p).__name__}")
    if not out or len(set(out)) != len(out):
        raise ValueError("parameters must be a non-empty list of distinct raw parameters")
    return np.array(sorted(out))


def _nuisance_indices(nuisance, data: Measurements) -> np.ndarray:
    if nuisance is None or nuisance == ():
        return np.array([], dtype=int)
    if isinstance(nuisance, str):
        nuisance = (nuisance,)
    out = []
    kinds = set(data.kinds)
    for g in nuisance:
        if g not in NUISANCE_GROUPS:
            raise ValueError(f"nuisance must be a subset of ('frame', 'bed'), got {g!r}")
        if g == "frame" and not kinds & {"position", "pose"}:
            raise ValueError("nuisance 'frame' (instrument frame) needs position or pose measurements")
        if g == "bed" and "height" not in kinds:
            raise ValueError("nuisance 'bed' (bed plane) needs height measurements")
        out.extend(60 + i for i in NUISANCE_GROUPS[g])
    return np.array(sorted(set(out)), dtype=int)


def _r_factor(K: np.ndarray) -> np.ndarray:
    """An upper-triangular R with R^T R = K^T K (cheap for tall K)."""
    if K.shape[0] > K.shape[1]:
        return np.linalg.qr(K, mode="r")
    return K


@dataclass(frozen=True, eq=False, repr=False)
class Identifiability(Result):
    """What a set of measurements can tell apart (docs/math.md#identifiability).

    rank, singular_values (of the scaled identification Jacobian), condition_number
    (s_1 / s_r), observability (O1-O5), parameters (labels of the columns considered),
    base_parameters (labels), unidentifiable (label -> coefficient combinations spanning the null
    space), combinations (plain-words sentences: which parameters act as one), covariance (of the
    base parameters, mm and rad, given the measurements' sigmas), rows (residual rows)."""

    _UNITS = {"singular_values": "1 (scaled Jacobian)", "covariance": "mm and rad squared (base parameters)"}
    _REPR = ("rank", "parameters", "rows", "condition_number", "observability", "base_parameters", "combinations")

    rank: int
    singular_values: np.ndarray
    condition_number: float
    observability: dict
    parameters: tuple
    base_parameters: tuple
    unidentifiable: list
    combinations: list
    covariance: np.ndarray
    rows: int
    _null_space: np.ndarray = field(repr=False, default=None)  # (n_params, n - rank) in mm/rad

    def to_dataframe(self) -> Any:
        """One row per parameter considered: whether it is a base parameter (identifiable).

        Returns
        -------
        pandas.DataFrame

        Raises
        ------
        ImportError
            pandas is not installed (``pip install "pkmsens[pandas]"``).
        """
        pd = _labels_mod.pandas()
        base = set(self.base_parameters)
        return pd.DataFrame(
            {"base": [p in base for p in self.parameters]}, index=pd.Index(self.parameters, name="parameter")
        )

    def summary(self) -> str:
        """The rank, condition number, observability and what cannot be separated, in plain words.

        Returns
        -------
        str
        """
        lines = [
            f"rank {self.rank} of {len(self.parameters)} parameters ({self.rows} residual rows), "
            f"condition number {self.condition_number:.4g}",
            "observability: " + ", ".join(f"{k} = {val:.4g}" for k, val in self.observability.items()),
        ]
        if self.combinations:
            lines.append("cannot be separated:")
            lines.extend("  " + c for c in self.combinations)
        return "\n".join(lines)


def _identifiability(K: np.ndarray, cols: np.ndarray, scale: np.ndarray, rtol: float) -> Identifiability:
    """Identifiability from the identification Jacobian K (rows x 69): the core's identifiability
    (pkmsens/calibration.hpp), with labels."""
    labels = _labels()
    d = _core.identifiability(np.ascontiguousarray(K, dtype=float), [int(c) for c in cols], scale, float(rtol))
    return Identifiability(
        rank=int(d["rank"]),
        singular_values=d["singular_values"],
        condition_number=float(d["condition_number"]),
        observability=d["observability"],
        parameters=tuple(labels[c] for c in d["parameters"]),
        base_parameters=tuple(labels[c] for c in d["base_parameters"]),
        unidentifiable=[{labels[c]: float(x) for c, x in row} for row in d["unidentifiable"]],
        combinations=list(d["combinations"]),
        covariance=d["covariance"],
        rows=int(d["rows"]),
        _null_space=d["null_space"],
    )


@dataclass(eq=False, repr=False)
class CalibrationFit(Result):
    """Result of ``Machine.identify`` (docs/math.md#identification).

    errors (60,): estimated raw errors (mm, rad); std (60,): their standard deviations (0 for
    parameters not estimated); nuisance: dict of the estimated nuisance parameters;
    nuisance_std; covariance: over ``estimated`` (labels of the estimated parameters, raw then
    nuisance); residuals: weighted residuals (model - measured) / sigma at the solution; rms:
    their RMS (in units of sigma); chi2, dof; iterations; history: (cost, step norm) per
    iteration (quadratic convergence shows in it); base_parameters: the parameters estimated
    without a prior; prior: the Tolerances used or None; identifiability (at the solution);
    machine: the calibrated machine (``nominal.with_errors(errors)``); evidence (with a prior: the
    Laplace approximation of log p(measurements)); prior_scale, evidence_scan (prior="auto");
    warnings (the checks' sentences); base_errors (what the estimate started from, or None)."""

    _UNITS = {
        "errors": "mm, rad (RAW_PARAMETERS order)",
        "std": "mm, rad",
        "residuals": "units of sigma",
        "rms": "units of sigma",
    }
    _REPR = (
        "rms",
        "chi2",
        "dof",
        "iterations",
        "converged",
        "estimated",
        "errors",
        "std",
        "machine",
        "evidence",
        "warnings",
    )

    errors: np.ndarray
    std: np.ndarray
    nuisance: dict
    nuisance_std: dict
    covariance: np.ndarray
    estimated: tuple
    residuals: np.ndarray
    rms: float
    chi2: float
    dof: int
    iterations: int
    history: list
    base_parameters: tuple
    prior: object
    identifiability: Identifiability
    machine: RealMachine
    measurements: Measurements
    converged: bool = True
    _q: np.ndarray = field(default=None, repr=False)
    _model: object = field(default=None, repr=False)
    evidence: float | None = None
    prior_scale: float | None = None
    evidence_scan: dict | None = None
    warnings: tuple = ()
    base_errors: np.ndarray | None = None

    def to_dataframe(self) -> Any:
        """One row per raw parameter (``RAW_PARAMETERS``): the estimated error and its standard
        deviation (mm or rad) and whether it was estimated.

        Returns
        -------
        pandas.DataFrame

        Raises
        ------
        ImportError
            pandas is not installed (``pip install "pkmsens[pandas]"``).
        """
        pd = _labels_mod.pandas()
        labels = tuple(_core.RAW_PARAMETERS)
        est = set(self.estimated)
        df = pd.DataFrame(
            {"error": np.asarray(self.errors), "std": np.asarray(self.std), "estimated": [k in est for k in labels]},
            index=pd.Index(labels, name="parameter"),
        )
        df.attrs["units"] = dict(self._UNITS)
        return df

    def firmware(self, method: str | None = None, current: FirmwareConfig | None = None, **options: Any) -> Any:
        """Linear Delta only: the firmware values to paste (absolute, Klipper names and units, with
        Marlin and RepRapFirmware lines) and the residual error they cannot represent; see
        ``pkmsens.firmware.recommend``.

        Parameters
        ----------
        method : str or None, optional
            One of ``pkmsens.firmware.METHODS``; None: ``pkmsens.firmware.DEFAULT_METHOD``.
            "predictions": the firmware fit of this calibrated machine's predictions of the
            measurements (independent of what the data cannot see); "data": the firmware fit of the
            measurements; "workspace": the plain projection over the workspace (which depends on the
            unobservable directions); "min-norm", "shape": see ``pkmsens.firmware.project``.
        current : FirmwareConfig or None, optional
            The configuration the measurements were taken with (default the nominal one).
        **options : Any
            heights, n (the bed grid) of ``pkmsens.firmware.project``.

        Returns
        -------
        FirmwareFit

        Raises
        ------
        ValueError
            Another machine than a linear Delta, or an unknown method.
        """
        return firmware.recommend(self, method=method, current=current, **options)

    def summary(self, current: FirmwareConfig | None = None) -> str:
        """What is wrong with the machine in plain words (for the linear Delta: tower leans, endstops,
        rod lengths and tower positions in the owner's terms), what the data cannot identify and which
        measurement would fix that.

        Parameters
        ----------
        current : FirmwareConfig or None, optional
            The printer's current configuration (linear Delta), for the firmware values.

        Returns
        -------
        str
        """
        return plain_summary(self, current=current)

    def error_table(self) -> list[tuple]:
        """The estimated raw parameters.

        Returns
        -------
        list of tuple
            (label, estimate, std), mm or rad.
        """
        labels = _core.RAW_PARAMETERS
        return [(labels[i], float(self.errors[i]), float(self.std[i])) for i in range(60) if self.std[i] > 0]


def _prior_sigma(prior) -> np.ndarray:
    if not isinstance(prior, Tolerances):
        raise TypeError(f"prior must be None or a pkmsens.Tolerances, got {type(prior).__name__}")
    if prior.parameters != "raw":
        raise ValueError("prior must be Tolerances(parameters='raw') (a prior on the 60 raw errors)")
    t = np.asarray(prior.values, dtype=float)
    if prior.distribution == "uniform":
        return t / np.sqrt(3.0)
    return t / prior.k_sigma


def laplace_evidence(r, J, prior_sigma, sigma) -> float:
    """Laplace approximation of the log marginal likelihood log p(y) of a Gaussian-noise model with
    a Gaussian prior N(0, diag(prior_sigma^2)) on the parameters, at the MAP estimate.

    r: the stacked weighted residuals at the estimate ((model - y) / sigma, then q / prior_sigma);
    J: their Jacobian (data rows weighted, then diag(1 / prior_sigma); extra columns without prior
    rows are nuisance parameters with a flat prior, which add a constant); sigma: the data's
    standard deviations (one per data row); prior_sigma: the prior's. log p(y) ~= -|r|^2 / 2 -
    sum log sigma - m/2 log 2 pi - sum log prior_sigma - 1/2 log det(J^T J) (exact for a linear
    model)."""
    r = np.asarray(r, dtype=float)
    sigma = np.asarray(sigma, dtype=float)
    prior_sigma = np.asarray(prior_sigma, dtype=float)
    m = sigma.size
    R = _r_factor(np.asarray(J, dtype=float))
    d = np.abs(np.diag(R))
    if np.any(d <= 0) or not np.all(np.isfinite(d)):
        return -math.inf
    return float(
        -0.5 * (r @ r)
        - np.sum(np.log(sigma))
        - 0.5 * m * math.log(2 * math.pi)
        - np.sum(np.log(prior_sigma))
        - np.sum(np.log(d))
    )


def _row_sigmas(data: Measurements) -> np.ndarray:
    out = []
    for k, s, sa in zip(data.kinds, data.sigma, data.sigma_angle):
        out.extend([s] * 3 + [sa] * 3 if k == "pose" else [s] * ROWS[k])
    return np.array(out, dtype=float)


AUTO_SCALES = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)


def _likely_causes(machine, fit) -> list:
    """Plain-words causes of a poor or implausible calibration, most likely first."""
    causes = []
    data = fit.measurements
    delta = machine.name == "linear_delta"
    if delta:
        L = float(machine.dimensions["L"])
        R0 = float(machine.dimensions["R_a"] - machine.dimensions["r_e"])
        s0 = math.sqrt(L * L - R0 * R0)
        h = data.of_kind("height") if "height" in data.kinds else None
        if h is not None and len(h) >= 3:
            nominal = with_errors(machine, np.zeros(60))
            z = h.value[:, 0]

            def misfit(rho):
                # Median and spread of (nominal model's height - measured height), None out of reach.
                try:
                    d = nominal.forward_kinematics(rho)[:, 2] - z
                except ValueError:
                    return None
                return float(np.median(d)), float(np.std(d))

            as_is = misfit(h.rho)
            with_sqrt = misfit(h.rho + s0)
            steps = misfit(np.median(h.rho, axis=0) + s0 - h.rho)
            spread = math.inf if as_is is None else as_is[1] + abs(as_is[0])
            if with_sqrt is not None and with_sqrt[1] + abs(with_sqrt[0]) < 0.2 * spread:
                causes.append(
                    f"the joint coordinates look {s0:.1f} mm too low: the carriage height is position_endstop + "
                    f"sqrt(arm_length^2 - delta_radius^2) - steps * step_distance; was the sqrt term ({s0:.1f} mm "
                    "here) forgotten?"
                )
            elif steps is not None and steps[1] < 0.2 * spread:
                causes.append(
                    "the joint coordinates run the wrong way (they grow as the effector goes down): step distance "
                    "or units? Klipper's stable positions are steps *down* from the endstop, so "
                    "rho = position_endstop + sqrt(arm_length^2 - delta_radius^2) - steps * step_distance, "
                    "not steps * step_distance"
                )
            elif as_is is None or abs(as_is[0]) > 10:
                causes.append(
                    "the nominal model puts the probe points "
                    + ("out of reach" if as_is is None else f"{as_is[0]:+.1f} mm off the bed")
                    + ": wrong position_endstop, units (mm expected) or step distance"
                )
        e = fit.errors
        big_rho = max(abs(e[_core.RAW_PARAMETERS.index(f"drho{i}")]) for i in (1, 2, 3))
        if big_rho > 20 and not causes:
            causes.append(
                f"endstop errors of {big_rho:.0f} mm: the joint coordinates are offset (forgotten sqrt term, "
                "wrong position_endstop or step distance)"
            )
        leans = [abs(e[_core.RAW_PARAMETERS.index(f"dthA{a}{i}")]) for a in "yz" for i in (1, 2, 3)]
        if max(leans) > math.radians(3):
            causes.append(
                f"tower leans up to {math.degrees(max(leans)):.1f} deg: a scale error of the joint coordinates "
                "(step distance: rotation_distance / (full_steps_per_rotation * microsteps)) or of the units"
            )
        dev = e if fit.base_errors is None else e - fit.base_errors
        rods = float(np.mean([dev[_core.RAW_PARAMETERS.index(f"dL{j}{i}")] for j in (1, 2) for i in (1, 2, 3)]))
        radius = float(np.mean([dev[_core.RAW_PARAMETERS.index(f"day{i}")] for i in (1, 2, 3)]))
        order = (
            "tower order: Klipper's stepper_a, stepper_b, stepper_c are legs 1, 2, 3 at 210, 330 and 90 deg; data "
            "sets taken with different tower orders (e.g. SAVE_CONFIG heights against bed_mesh points) disagree in "
            "a pattern that changes sign between mirror-image probe points"
        )
        dims = (
            f"wrong dimensions (--dims L=, R_a=, r_e=): the data say the rods are {rods:+.2f} mm and the delta radius "
            f"{radius:+.2f} mm off; the machine must be the configuration the data were taken with "
            "(delta_radius = R_a - r_e, arm_length = L)"
        )
        dof = max(fit.dof, 1)
        fits_well = fit.converged and fit.chi2 / dof <= 1 + max(CHECK_CHI2 - 1, 8 * math.sqrt(2 / dof))
        # Data the model explains with implausible estimates point at the dimensions; data it cannot
        # explain (and no conversion above explains) at data sets that disagree.
        causes.extend([dims, order] if fits_well or max(abs(rods), abs(radius)) > 1.0 else [order, dims])
    else:
        causes.append("units (mm and rad expected; poses in degrees?) or the wrong machine dimensions")
    causes.append("measurement sigmas too small for the instrument (--sigma-height, --sigma-distance)")
    return causes


def check_fit(machine, fit, warn: bool = True) -> tuple:
    """The problems of a fit (non-convergence, chi-square per degree of freedom far above 1,
    estimates many prior sigmas out), each as a sentence naming the likely causes; warned as
    CalibrationWarning when warn. Returns the sentences (empty when the fit looks sound)."""
    problems = []
    if not fit.converged:
        problems.append(f"the fit did not converge in {fit.iterations} iterations")
    dof = max(fit.dof, 1)
    red = fit.chi2 / dof
    if not math.isfinite(red) or red > 1 + max(CHECK_CHI2 - 1, 8 * math.sqrt(2 / dof)):
        problems.append(
            f"chi-square per degree of freedom {red:.4g} (residual RMS {fit.rms:.4g} sigma): the model does not "
            "explain the data"
        )
    if fit.prior is not None:
        sig = _prior_sigma(fit.prior)
        with np.errstate(divide="ignore", invalid="ignore"):
            dev = fit.errors if fit.base_errors is None else fit.errors - fit.base_errors
            z = np.where(sig > 0, np.abs(dev) / sig, 0.0)
        k = int(np.argmax(z))
        if z[k] > CHECK_PRIOR_SIGMAS:
            problems.append(
                f"estimates far outside the prior ({_core.RAW_PARAMETERS[k]} at {z[k]:.1f} prior sigmas, "
                f"{int(np.sum(z > CHECK_PRIOR_SIGMAS))} beyond {CHECK_PRIOR_SIGMAS:g})"
            )
    if not problems:
        return ()
    causes = _likely_causes(machine, fit)
    text = "; ".join(problems) + ". Likely causes, most likely first: " + " | ".join(causes)
    if warn:
        warnings.warn(text, CalibrationWarning, stacklevel=v.caller_stacklevel())
    return (text,)


def with_errors(machine, errors: npt.ArrayLike) -> RealMachine:
    return RealMachine(machine, errors)


def _jacobian_for(machine, data: Measurements, errors=None, with_residuals: bool = False):
    e = np.zeros(60) if errors is None else v.vector(errors, "errors", 60)
    real = _core.RealMachine(machine._core, e)
    r, K = _residuals(real, data, np.zeros(9), True)
    return (r, K) if with_residuals else K


def identifiability(
    machine,
    measurements: Measurements | CalibrationDesign,
    parameters: Sequence[str] | None = None,
    nuisance: str | Sequence[str] | None = None,
    errors: npt.ArrayLike | None = None,
    rtol: float = 1e-8,
) -> Identifiability:
    data = _check_measurements(measurements)
    rtol = v.positive(rtol, "rtol")
    cols = np.concatenate([_parameter_indices(parameters), _nuisance_indices(nuisance, data)]).astype(int)
    K = _jacobian_for(machine, data, errors)
    return _identifiability(K, cols, _scale(machine), rtol)


def calibration_grid(machine, n: int = 11, z: npt.ArrayLike | None = None) -> np.ndarray:
    n = v.integer(n, "n", minimum=2)
    if n > 201:
        raise ValueError(f"n must be <= 201 (at most 201^3 candidate poses), got {n}")
    ws = machine.workspace_info
    lo, hi = np.array(ws["lo"], float), np.array(ws["hi"], float)
    if ws["type"] == "box":
        axes = [np.linspace(lo[k], hi[k], n) for k in range(3)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    r = ws["radius"]
    g = np.linspace(-r, r, n)
    X, Y = np.meshgrid(g, g, indexing="ij")
    keep = X**2 + Y**2 <= r**2 * (1 + 1e-12)
    zs = np.linspace(lo[2], hi[2], n) if z is None else np.atleast_1d(np.asarray(z, dtype=float))
    pts = [np.column_stack([X[keep], Y[keep], np.full(keep.sum(), zz)]) for zz in zs]
    return np.vstack(pts)


def design_calibration(
    machine,
    candidates: npt.ArrayLike | None = None,
    kind: str = "position",
    k: int = 30,
    criterion: str = "D",
    parameters: Sequence[str] | None = None,
    nuisance: str | Sequence[str] | None = None,
    joints: bool = False,
    sigma: float = 1.0,
    sigma_angle: float | None = None,
    max_passes: int = 10,
) -> CalibrationDesign:
    v.choice(kind, "kind", ("position", "pose", "height"))
    v.choice(criterion, "criterion", ("D", "E"))
    k = v.integer(k, "k", minimum=1)
    max_passes = v.integer(max_passes, "max_passes", minimum=0)
    sigma = v.positive(sigma, "sigma")
    sigma_angle = v.positive(sigma_angle, "sigma_angle", allow_none=True)
    if sigma_angle is None:
        sigma_angle = sigma / float(machine.dimensions["L"])
    pts = calibration_grid(machine) if candidates is None else v.poses(candidates, "candidates")[0]
    if joints:
        rho = pts
        points = machine.forward_kinematics(rho) if len(rho) else rho
    else:
        points = pts
        rho = machine._core.inverse_kinematics(pts)
    n = len(rho)
    if k > n:
        raise ValueError(f"k = {k} is more than the {n} candidates")
    data = _placeholder(kind, rho, sigma, sigma_angle)
    cols = np.concatenate([_parameter_indices(parameters), _nuisance_indices(nuisance, data)]).astype(int)
    K = _jacobian_for(machine, data)
    ident = _identifiability(K, cols, _scale(machine), 1e-8)
    base = np.array([_labels().index(b) for b in ident.base_parameters])
    q = ROWS[kind]
    if k * q < len(base):
        raise ValueError(
            f"k = {k} {kind} measurements give {k * q} rows, fewer than the {len(base)} base "
            f"parameters these candidates can identify; choose k >= {-(-len(base) // q)}"
        )
    A = (K[:, base] * _scale(machine)[base]).reshape(n, q, len(base))
    chosen, value, passes, swaps = _design(A, k, criterion, max_passes)
    chosen = np.array(chosen)
    sel = data[chosen]
    Ks = K.reshape(n, q, -1)[chosen].reshape(k * q, -1)[:, cols] * _scale(machine)[cols]
    s = np.linalg.svd(_r_factor(Ks), compute_uv=False)
    r = ident.rank
    return CalibrationDesign(
        indices=chosen,
        points=points[chosen].copy(),
        rho=rho[chosen].copy(),
        kind=kind,
        criterion=criterion,
        observability=_core.observability(s[:r], k * q),
        value=value,
        base_parameters=ident.base_parameters,
        measurements=sel,
        passes=passes,
        swaps=swaps,
    )


def design_measurements(
    machine,
    candidates: Measurements,
    k: int,
    criterion: str = "D",
    given: Measurements | None = None,
    parameters: Sequence[str] | None = None,
    nuisance: str | Sequence[str] | None = None,
    max_passes: int = 10,
) -> CalibrationDesign:
    cand = _check_measurements(candidates)
    v.choice(criterion, "criterion", ("D", "E"))
    k = v.integer(k, "k", minimum=1)
    max_passes = v.integer(max_passes, "max_passes", minimum=0)
    if len(set(cand.kinds)) != 1:
        raise ValueError("candidates must be of one kind")
    kind = cand.kinds[0]
    q = ROWS[kind]
    n = len(cand)
    if k > n:
        raise ValueError(f"k = {k} is more than the {n} candidates")
    given_data = None if given is None else _check_measurements(given)
    both = cand if given_data is None else given_data + cand
    cols = np.concatenate([_parameter_indices(parameters), _nuisance_indices(nuisance, both)]).astype(int)
    K_all = _jacobian_for(machine, both)
    ident = _identifiability(K_all, cols, _scale(machine), 1e-8)
    base = np.array([_labels().index(b) for b in ident.base_parameters])
    scale = _scale(machine)[base]
    g_rows = 0 if given_data is None else given_data.rows
    A = (K_all[g_rows:, base] * scale).reshape(n, q, len(base))
    M0 = None
    if given_data is not None:
        Kg = K_all[:g_rows, base] * scale
        M0 = Kg.T @ Kg
    elif k * q < len(base):
        raise ValueError(
            f"k = {k} {kind} measurements give {k * q} rows, fewer than the {len(base)} base parameters "
            f"these candidates can identify; choose k >= {-(-len(base) // q)}"
        )
    chosen, value, passes, swaps = _design(A, k, criterion, max_passes, M0=M0)
    chosen = np.array(chosen)
    sel = cand[chosen]
    total = sel if given_data is None else given_data + sel
    Ks = _jacobian_for(machine, total)[:, cols] * _scale(machine)[cols]
    sv = np.linalg.svd(_r_factor(Ks), compute_uv=False)
    r = int(np.sum(sv > 1e-8 * sv[0])) if sv.size and sv[0] > 0 else 0
    points = machine.forward_kinematics(sel.rho)
    return CalibrationDesign(
        indices=chosen,
        points=np.asarray(points).reshape(-1, 3),
        rho=sel.rho.copy(),
        kind=kind,
        criterion=criterion,
        observability=_core.observability(sv[:r], total.rows),
        value=value,
        base_parameters=ident.base_parameters,
        measurements=sel,
        passes=passes,
        swaps=swaps,
    )


def identify(
    machine,
    measurements: Measurements | CalibrationDesign,
    prior: Tolerances | str | None = None,
    parameters: Sequence[str] | None = None,
    nuisance: str | Sequence[str] | None = None,
    max_iterations: int = 50,
    rtol: float = 1e-8,
    check: bool = True,
    base_errors: npt.ArrayLike | None = None,
) -> CalibrationFit:
    if isinstance(prior, str):
        if prior != "auto":
            raise ValueError(f"prior must be None, a pkmsens.Tolerances or 'auto', got {prior!r}")
        base = priors.default_prior(machine)
        fits = {}
        for c in AUTO_SCALES:
            fits[c] = identify(
                machine,
                measurements,
                priors.scaled(base, c),
                parameters,
                nuisance,
                max_iterations,
                rtol,
                check=False,
                base_errors=base_errors,
            )
        scan = {c: f.evidence for c, f in fits.items()}
        best = max(scan, key=lambda c: scan[c])
        out = fits[best]
        out.prior_scale = best
        out.evidence_scan = scan
        if check:
            out.warnings = check_fit(machine, out)
        return out
    data = _check_measurements(measurements)
    max_iterations = v.integer(max_iterations, "max_iterations", minimum=1)
    rtol = v.positive(rtol, "rtol")
    params = _parameter_indices(parameters)
    ncols = _nuisance_indices(nuisance, data)
    scale = _scale(machine)
    e0 = None if base_errors is None else v.vector(base_errors, "base_errors", 60)
    if e0 is None:
        r0, K0 = _jacobian_for(machine, data, with_residuals=True)
    else:
        r0, K0 = _jacobian_for(machine, data, errors=e0, with_residuals=True)
    cols = np.concatenate([params, ncols]).astype(int)
    ident0 = _identifiability(K0, cols, scale, rtol)
    labels = _labels()
    if prior is None:
        est = np.array([labels.index(b) for b in ident0.base_parameters])
        if data.rows <= ident0.rank:
            raise ValueError(
                f"measurements: {data.rows} residual rows for {ident0.rank} base parameters; "
                f"identification without a prior needs more rows than base parameters "
                f"(add measurements or give a prior)"
            )
        prior_sigma = None
        q_idx = est[est < 60]
        ncols = est[est >= 60]
    else:
        sig = _prior_sigma(prior)
        q_idx = params[sig[params] > 0]  # zero tolerance: the parameter is fixed at 0
        prior_sigma = sig[q_idx]
        if len(ncols):
            Kn = K0[:, ncols] * scale[ncols]
            if np.linalg.matrix_rank(Kn, tol=1e-8 * np.linalg.norm(Kn, 2)) < len(ncols):
                raise ValueError(
                    "nuisance: these measurements cannot determine the nuisance parameters "
                    f"{[labels[c] for c in ncols]} (rank deficient)"
                )
    model = _Linear(q_idx)
    # The first evaluation is at zero errors: the residuals and Jacobian just computed.
    first = None
    if prior_sigma is None:
        first = (r0, np.hstack([K0[:, q_idx], K0[:, ncols]]))
    else:
        first = (
            np.concatenate([r0, np.zeros(len(q_idx))]),
            np.vstack(
                [
                    np.hstack([K0[:, q_idx], K0[:, ncols]]),
                    np.hstack([np.diag(1.0 / prior_sigma), np.zeros((len(q_idx), len(ncols)))]),
                ]
            ),
        )
    q, nu, r, J, history, converged, it = solve(
        machine,
        data,
        model,
        ncols,
        np.zeros(len(q_idx)),
        prior_sigma,
        scale[q_idx],
        max_iterations,
        base_errors=e0,
        first=first,
    )
    e = model.errors(q) if e0 is None else e0 + model.errors(q)
    try:
        Rj = _r_factor(J)
        Rinv = np.linalg.inv(Rj)
        cov = Rinv @ Rinv.T
    except np.linalg.LinAlgError:
        cov = np.full((J.shape[1], J.shape[1]), np.inf)
    std = np.zeros(60)
    std[q_idx] = np.sqrt(np.diag(cov)[: len(q_idx)])
    nstd = np.sqrt(np.diag(cov)[len(q_idx) :])
    rows = data.rows
    res = r[:rows]
    dof = rows - (len(q_idx) + len(ncols)) if prior is None else rows
    real = RealMachine(machine, e)
    ident = ident0  # the structure (rank, null space) is that of the nominal machine
    evidence = None
    if prior_sigma is not None:
        evidence = laplace_evidence(r, J, prior_sigma, _row_sigmas(data))
    out = CalibrationFit(
        errors=e,
        std=std,
        nuisance={labels[c]: float(nu[c - 60]) for c in ncols},
        nuisance_std={labels[c]: float(s) for c, s in zip(ncols, nstd)},
        covariance=cov,
        estimated=tuple(labels[c] for c in np.concatenate([q_idx, ncols]).astype(int)),
        residuals=res,
        rms=float(np.sqrt(np.mean(res**2))),
        chi2=float(res @ res),
        dof=int(dof),
        iterations=it,
        history=history,
        base_parameters=ident0.base_parameters if prior is None else (),
        prior=prior,
        identifiability=ident,
        machine=real,
        measurements=data,
        converged=converged,
        _q=q,
        _model=model,
        evidence=evidence,
        base_errors=e0,
    )
    if check:
        out.warnings = check_fit(machine, out)
    return out


def _placeholder(kind: str, rho: np.ndarray, sigma: float, sigma_angle: float) -> Measurements:
    n = len(rho)
    z3 = np.zeros((n, 3))
    if kind == "position":
        return Measurements.positions(rho, z3, sigma)
    if kind == "pose":
        return Measurements.poses(rho, z3, z3, sigma, sigma_angle)
    return Measurements.heights(rho, np.zeros(n), sigma)


def _design(A: np.ndarray, k: int, criterion: str, max_passes: int, M0=None):
    """Greedy selection plus exchange passes on the blocks A (n, q, r) of the scaled Jacobian;
    M0: the information matrix of measurements already taken (default none)."""
    n, q, r = A.shape
    info_all = np.einsum("nqi,nqj->ij", A, A)
    eps = 1e-10 * np.trace(info_all) / max(r, 1) / n
    I_r = np.eye(r)

    def gains_D(M):
        # log det(M + A_i^T A_i) - log det(M) = log det(I + A_i M^-1 A_i^T), for every candidate.
        Minv = np.linalg.inv(M)
        T = A @ Minv
        G = np.einsum("nqr,npr->nqp", T, A) + np.eye(q)
        return np.linalg.slogdet(G)[1]

    def lam_min(M):
        return float(np.linalg.eigvalsh(M)[0])

    def best_E(M, exclude):
        w, V = np.linalg.eigh(M)
        vmin = V[:, : min(3, r)]
        score = np.einsum("nqr,rk->nqk", A, vmin)
        score = np.sum(score**2, axis=(1, 2))
        score[list(exclude)] = -np.inf
        top = np.argsort(score)[::-1][:20]
        vals = [lam_min(M + A[i].T @ A[i]) for i in top]
        j = int(np.argmax(vals))
        return int(top[j]), vals[j]

    M = eps * I_r if M0 is None else eps * I_r + M0
    chosen: list[int] = []
    for _ in range(k):
        if criterion == "D":
            g = gains_D(M)
            g[chosen] = -np.inf
            i = int(np.argmax(g))
        else:
            i, _ = best_E(M, chosen)
        chosen.append(i)
        M = M + A[i].T @ A[i]

    def value(M):
        return float(np.linalg.slogdet(M)[1]) if criterion == "D" else lam_min(M)

    passes = swaps = 0
    for _ in range(max_passes):
        passes += 1
        improved = False
        for pos in range(k):
            j = chosen[pos]
            M_minus = M - A[j].T @ A[j]
            others = [c for c in chosen if c != j]
            if criterion == "D":
                g = gains_D(M_minus + eps * I_r)
                g_j = g[j]
                g[others] = -np.inf
                c = int(np.argmax(g))
                better = g[c] > g_j + 1e-9
            else:
                c, val = best_E(M_minus, others)
                better = val > lam_min(M) * (1 + 1e-9)
            if better and c != j:
                chosen[pos] = c
                M = M_minus + A[c].T @ A[c]
                swaps += 1
                improved = True
        if not improved:
            break
    return chosen, value(M), passes, swaps


def _candidate_measurements(machine) -> list:
    """(description, Measurements) a delta-printer owner could add, for the summary."""
    out = []
    a, b = calibration_object()
    out.append(
        (
            "the 12 distances of a printed calibration object (Klipper's DELTA_ANALYZE, radius 50 mm)",
            Measurements.distances(machine.inverse_kinematics(a), machine.inverse_kinematics(b), np.ones(12), 1.0),
        )
    )
    a2, b2 = a.copy(), b.copy()
    a2[:, 2] = b2[:, 2] = 60.0
    out.append(
        (
            "the same 12 distances at the top of a 60 mm tall object",
            Measurements.distances(machine.inverse_kinematics(a2), machine.inverse_kinematics(b2), np.ones(12), 1.0),
        )
    )
    p = probe_points(3)
    out.append(
        ("37 probe heights across the bed", Measurements.heights(machine.inverse_kinematics(p), np.zeros(37), 1.0))
    )
    p60 = p.copy()
    p60[:, 2] = 60.0
    out.append(
        (
            "37 probe heights on a flat plate raised to z = 60 mm",
            Measurements.heights(machine.inverse_kinematics(p60), np.zeros(37), 1.0),
        )
    )
    return out


def _deg(x: float) -> str:
    return f"{math.degrees(x):.2f}°"


def plain_summary(fit, current=None) -> str:
    """The owner's-terms summary of a CalibrationFit (CalibrationFit.summary)."""
    m = fit.machine.nominal
    e, sd = fit.errors, fit.std
    idx = {label: i for i, label in enumerate(_core.RAW_PARAMETERS)}
    data = fit.measurements
    kinds = ", ".join(f"{n} {k}" for k, n in data.counts().items())
    lines = [
        f"{m.name}: {kinds}; residual RMS {fit.rms:.3g} sigma (chi2 {fit.chi2:.4g}, dof {fit.dof}), "
        + ("converged" if fit.converged else "NOT converged")
        + (f", prior scale {fit.prior_scale:g} chosen by evidence" if fit.prior_scale is not None else "")
    ]
    for w in fit.warnings:
        lines.append("WARNING: " + w)

    def val(label):
        return float(e[idx[label]]), float(sd[idx[label]])

    def undetermined(x, s):
        return s > 0.5 * abs(x) or s == 0

    if m.name == "linear_delta":
        R0 = float(m.dimensions["R_a"] - m.dimensions["r_e"])
        lines.append("What is wrong with the printer (towers A, B, C = stepper_a, _b, _c = legs 1, 2, 3):")
        for i, t in enumerate("ABC", start=1):
            rad, srad = val(f"dthAz{i}")
            yy, syy = val(f"dthAy{i}")
            tan, stan = -yy, syy
            total = math.hypot(rad, tan)
            parts = []
            if abs(tan) >= 1e-6:
                parts.append(f"{_deg(abs(tan))} {'counter-clockwise' if tan > 0 else 'clockwise'}")
            if abs(rad) >= 1e-6:
                parts.append(f"{_deg(abs(rad))} {'outward' if rad > 0 else 'inward'}")
            if not parts:
                lines.append(f"  tower {t} stands vertical (within 0.0001°)")
                continue
            det = undetermined(tan, stan) and undetermined(rad, srad)
            lines.append(
                f"  tower {t} leans {_deg(total)} ({100 * math.tan(total):.2f} mm per 100 mm of height): "
                + " and ".join(parts)
                + f" (± {_deg(stan)} / {_deg(srad)})"
                + (" — not determined by these data (the prior's guess)" if det else "")
            )
        rho = [val(f"drho{i}") for i in (1, 2, 3)]
        mean = sum(r for r, _ in rho) / 3
        lines.append(
            "  endstops: the real carriage sits "
            + ", ".join(f"{t} {r:+.3f} ± {s:.3f}" for t, (r, s) in zip("ABC", rho))
            + " mm above where the firmware believes; differences from their mean: "
            + ", ".join(f"{t} {r - mean:+.3f}" for t, (r, _) in zip("ABC", rho))
            + " mm"
        )
        rods = []
        for i, t in enumerate("ABC", start=1):
            a1, s1 = val(f"dL1{i}")
            a2, s2 = val(f"dL2{i}")
            rods.append((t, (a1 + a2) / 2, a1 - a2, math.hypot(s1, s2) / 2))
        lines.append(
            "  rods (change of length, mm): "
            + ", ".join(f"{t} {mu:+.3f} ± {s:.3f} (pair differs by {dd:+.3f})" for t, mu, dd, s in rods)
            + f"; spread between towers {max(r[1] for r in rods) - min(r[1] for r in rods):.3f} mm"
        )
        lines.append(
            "  tower positions: radius "
            + ", ".join(f"{t} {val(f'day{i}')[0]:+.3f}" for i, t in enumerate("ABC", start=1))
            + " mm; angle "
            + ", ".join(f"{t} {math.degrees(val(f'daz{i}')[0] / R0):+.3f}°" for i, t in enumerate("ABC", start=1))
            + " (counter-clockwise)"
        )
    else:
        sig = _prior_sigma(fit.prior) if fit.prior is not None else None
        order = np.argsort(-np.abs(e))[:8]
        lines.append("Largest estimated errors (mm; angles in degrees):")
        for k in order:
            if sd[k] == 0 and e[k] == 0:
                continue
            f = math.degrees(1) if _labels_mod.is_angle(_core.RAW_PARAMETERS[k]) else 1.0
            extra = f" ({abs(e[k]) / sig[k]:.1f} prior sigmas)" if sig is not None and sig[k] > 0 else ""
            lines.append(f"  {_core.RAW_PARAMETERS[k]} {e[k] * f:+.4f} ± {sd[k] * f:.4f}{extra}")
    ident = fit.identifiability
    n_un = len(ident.parameters) - ident.rank
    lines.append(
        f"Not identifiable from these data: {n_un} of {len(ident.parameters)} directions "
        f"({len(ident.combinations)} groups); "
        + ("the prior fixes them." if fit.prior is not None else "they are left at 0 (no prior).")
    )
    for c in ident.combinations[:4]:
        lines.append("  " + c)
    if len(ident.combinations) > 4:
        lines.append(f"  ... and {len(ident.combinations) - 4} more (fit.identifiability.combinations)")
    if m.name == "linear_delta" and n_un:
        gains, leans = [], []
        scale = _scale(m)[:60]
        lean_idx = [idx[f"dthA{a}{i}"] for a in "yz" for i in (1, 2, 3)]
        sig = _prior_sigma(fit.prior) if fit.prior is not None else None

        def lean_std(meas):
            # Linearised posterior std of the six lean parameters (deg, RMS) with the prior.
            K = _jacobian_for(m, meas, errors=e)[:, :60]
            keep = sig > 0
            H = K[:, keep].T @ K[:, keep] + np.diag(1.0 / sig[keep] ** 2)
            C = np.linalg.inv(H)
            pos = {j: k for k, j in enumerate(np.flatnonzero(keep))}
            return math.degrees(math.sqrt(np.mean([C[pos[j], pos[j]] for j in lean_idx if j in pos])))

        base_lean = lean_std(data) if sig is not None else None
        for text, extra in _candidate_measurements(m):
            kind = extra.kinds[0]
            own = data.sigma[data.kind == extra.kind[0]]
            s_k = float(np.median(own)) if len(own) else (0.01 if kind == "height" else 0.03)
            extra = Measurements(
                extra.kind, extra.rho, extra.rho_b, extra.value, np.full(len(extra), s_k), extra.sigma_angle
            )
            K = _jacobian_for(m, data + extra)[:, :60] * scale
            sv = np.linalg.svd(_r_factor(K), compute_uv=False)
            r = int(np.sum(sv > 1e-8 * sv[0])) if sv.size and sv[0] > 0 else 0
            if r > ident.rank:
                gains.append((r - ident.rank, text))
            if base_lean is not None:
                leans.append((lean_std(data + extra), text, s_k))
        if gains:
            gains.sort(key=lambda g: -g[0])
            lines.append("Measurements that would identify more:")
            lines.extend(f"  add {text}: {g} more direction{'s' if g > 1 else ''}" for g, text in gains)
        if leans:
            leans.sort()
            best, text, s_k = leans[0]
            lines.append(
                f"The tower leans are known to ± {base_lean:.3f}° (RMS of their std); {text} "
                f"(sigma {s_k:g} mm) would bring that to ± {best:.3f}°"
                + (" — the leans set how straight a tall print comes out" if best < 0.8 * base_lean else "")
            )
    return "\n".join(lines)


def probe_points(rings: int, radius: float = 100.0) -> np.ndarray:
    """Hexagonal probe pattern on the bed (z = 0): 1 + 6 + 12 + ... points in `rings` rings
    (rings = 1: the 7 points of a firmware's DELTA_CALIBRATE; rings = 3: 37 points)."""
    pts = [(0.0, 0.0)]
    for ring in range(1, rings + 1):
        corners = [ring * np.array([np.cos(a), np.sin(a)]) for a in np.deg2rad(np.arange(90, 450, 60))]
        for c in range(6):
            a, b = corners[c], corners[(c + 1) % 6]
            for s in range(ring):
                pts.append(tuple(a + (b - a) * s / ring))
    xy = np.array(pts) * radius / rings
    return np.column_stack([xy, np.zeros(len(xy))])


def calibration_object(radius: float = 50.0, z: float = 5.0):
    """The 12 distances of a printed calibration object (like Klipper's DELTA_ANALYZE): from the
    centre to 6 outer points at 60 degree steps and between neighbouring outer points.
    Returns the pairs of nominal points (a (12, 3), b (12, 3)) in mm."""
    ang = np.deg2rad(np.arange(90, 450, 60))
    outer = np.column_stack([radius * np.cos(ang), radius * np.sin(ang), np.full(6, z)])
    centre = np.array([0.0, 0.0, z])
    a = np.vstack([np.tile(centre, (6, 1)), outer])
    b = np.vstack([outer, np.roll(outer, -1, axis=0)])
    return a, b
