"""Tolerance specifications and the results of the tolerance analysis (SPEC 4)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from . import _core
from . import _validate as v

DISTRIBUTIONS = ("normal", "uniform", "truncnormal")
PARAMETER_SETS = ("raw", "paper")
MODELS = ("linear", "exact")
MAX_TOLERANCE = 1e6  # mm or rad: far beyond any machine, and keeps every product finite


def _is_angle(parameters: str) -> np.ndarray:
    labels = _core.RAW_PARAMETERS if parameters == "raw" else _core.POSITION_PARAMETERS
    return np.array([s.startswith("dth") or s.startswith("dg") for s in labels])


class Tolerances:
    """Tolerances of the error parameters and their distribution.

    Tolerances(*, length=0.05, angle=np.deg2rad(0.03), distribution="normal", k_sigma=3.0,
               parameters="raw", values=None)       (keyword-only: Tolerances(0.03, 0.05) is refused)

    * per kind: ``length`` (mm) for every length parameter, ``angle`` (rad) for every angle;
    * or per parameter: ``values`` of shape (60,) for ``parameters="raw"`` (RAW_PARAMETERS order)
      or (33,) for ``parameters="paper"`` (POSITION_PARAMETERS, the 33 parameters of J; the 18
      orientation parameters are among them, so one sample drives position and orientation);
    * ``distribution``: "normal" (sigma = t / k_sigma), "uniform" (on [-t, t]) or "truncnormal"
      (the normal cut at +-t).
    """

    __slots__ = ("_distribution", "_parameters", "_k_sigma", "_values", "_length", "_angle")

    def __init__(
        self,
        *,
        length: float = 0.05,
        angle: float = np.deg2rad(0.03),
        distribution: str = "normal",
        k_sigma: float = 3.0,
        parameters: str = "raw",
        values: npt.ArrayLike | None = None,
    ) -> None:
        self._distribution = v.choice(distribution, "distribution", DISTRIBUTIONS)
        self._parameters = v.choice(parameters, "parameters", PARAMETER_SETS)
        self._k_sigma = v.positive(k_sigma, "k_sigma")
        count = 60 if parameters == "raw" else 33
        if values is not None:
            vals = np.array(v.vector(values, "values", count), copy=True)  # never freeze the caller's array
            if np.any(vals < 0):
                raise ValueError(f"values must be >= 0 (tolerances in mm and rad), got a minimum of {vals.min()}")
            self._length = self._angle = None
        else:
            self._length = v.nonnegative(length, "length")
            self._angle = v.nonnegative(angle, "angle")
            vals = np.where(_is_angle(parameters), self._angle, self._length)
        if np.any(vals > MAX_TOLERANCE):
            raise ValueError(f"tolerances must be <= {MAX_TOLERANCE:g} (mm or rad), got {vals.max():g}")
        with np.errstate(over="ignore"):
            sigma = vals / self._k_sigma
        if not np.all(np.isfinite(sigma)):
            raise ValueError(f"k_sigma = {self._k_sigma:g} is too small: sigma = t / k_sigma overflows")
        _warn_large_angles(vals, "values" if values is not None else "angle", parameters)
        vals.setflags(write=False)
        self._values = vals

    # Validated once, then read-only: the attributes cannot be reassigned (and no others added).
    @property
    def distribution(self) -> str:
        """ "normal", "uniform" or "truncnormal"."""
        return self._distribution

    @property
    def parameters(self) -> str:
        """ "raw" (the 60 raw errors) or "paper" (the 33 parameters of J)."""
        return self._parameters

    @property
    def k_sigma(self) -> float:
        """sigma = t / k_sigma for the normal distributions."""
        return self._k_sigma

    @property
    def values(self) -> np.ndarray:
        """The tolerance t_k of every parameter (mm or rad; read-only array, order of ``labels``)."""
        return self._values

    @property
    def length(self) -> float | None:
        """The tolerance of every length (mm) when given per kind, else None."""
        return self._length

    @property
    def angle(self) -> float | None:
        """The tolerance of every angle (rad) when given per kind, else None."""
        return self._angle

    def __getstate__(self):
        return {k: getattr(self, k) for k in self.__slots__}

    def __setstate__(self, state):
        for k, val in state.items():
            object.__setattr__(self, k, val)
        self._values = np.array(self._values, dtype=np.float64)  # unpickled arrays are writeable
        self._values.setflags(write=False)

    @property
    def labels(self) -> tuple:
        """The parameter labels of ``values``."""
        return tuple(_core.RAW_PARAMETERS if self.parameters == "raw" else _core.POSITION_PARAMETERS)

    @property
    def sigma(self) -> np.ndarray:
        """Standard deviations t / k_sigma (of the untruncated normal)."""
        return self.values / self.k_sigma

    def _args(self):
        return self.values, self.distribution, self.k_sigma, self.parameters

    def __repr__(self):
        if self.length is not None:
            what = f"length={self.length:g}, angle={self.angle:g}"
        else:
            what = f"values=<{len(self.values)} values>"
        return (
            f"Tolerances({what}, distribution={self.distribution!r}, k_sigma={self.k_sigma:g}, "
            f"parameters={self.parameters!r})"
        )


ANGLE_WARNING = 0.1  # rad (5.7 deg): larger angle tolerances or errors are probably degrees by mistake


def _warn_large_angles(values: np.ndarray, name: str, parameters: str = "raw") -> None:
    """A UserWarning when an angle entry of values (..., K) exceeds ANGLE_WARNING rad."""
    vals = np.abs(np.asarray(values, float))
    angles = vals[..., _is_angle(parameters)]
    if angles.size and angles.max() > ANGLE_WARNING:
        labels = np.array(_core.RAW_PARAMETERS if parameters == "raw" else _core.POSITION_PARAMETERS)[
            _is_angle(parameters)
        ]
        k = int(np.argmax(angles.reshape(-1, angles.shape[-1]).max(axis=0)))
        warnings.warn(
            f"{name}: angle {labels[k]} = {angles.max():g} rad ({np.rad2deg(angles.max()):.3g} deg) is above "
            f"{ANGLE_WARNING:g} rad; angles are in radians (np.deg2rad converts degrees)",
            UserWarning,
            stacklevel=3,
        )


def _check_tol(tol) -> Tolerances:
    if not isinstance(tol, Tolerances):
        raise TypeError(f"tol must be a pkmsens.Tolerances, got {type(tol).__name__}")
    return tol


@dataclass(frozen=True)
class WorstCase:
    """Exact worst case over the tolerance box (a batch adds a leading N axis).

    position (mm) and orientation (rad): max |J e| over |e_k| <= t_k (zonotope's farthest vertex);
    position_bounds / orientation_bounds: the cheap bounds (sum_k t_k |J_:k|, |sum_k t_k |J_:k||);
    position_errors / orientation_errors: the maximising error vectors."""

    position: float | np.ndarray
    orientation: float | np.ndarray
    position_bounds: np.ndarray
    orientation_bounds: np.ndarray
    position_errors: np.ndarray
    orientation_errors: np.ndarray


class MonteCarloResult:
    """Statistics of a Monte Carlo run at one pose (streamed in C++).

    p_position, p_orientation: P(|dp| <= position), P(|dtheta| <= orientation) (NaN if no
    threshold was given), se_position, se_orientation their standard errors; mean, std:
    (position mm, orientation rad) of the norms; quantile(q) -> (position, orientation);
    histogram_position / histogram_orientation: (edges, density); samples: (n, 6) when kept
    (dp in mm, then the orientation error vector in rad); n_failed and failed_indices: samples
    of the exact model whose Newton solve failed (excluded from the statistics)."""

    def __init__(self, raw, model: str, pose: np.ndarray, tol: Tolerances):
        self._raw = raw
        self.model = model
        self.pose = pose
        self.tolerances = tol
        pos, ori = raw.position, raw.orientation
        self.n, self.n_ok, self.n_failed = raw.n, raw.n_ok, raw.n_failed
        self.failed_indices = np.array(raw.failed_indices, dtype=np.int64)
        self.p_position, self.p_orientation = pos.p, ori.p
        self.se_position, self.se_orientation = pos.se, ori.se
        self.mean = (pos.mean, ori.mean)
        # The sample standard deviation of a single sample is taken as 0 (never NaN).
        self.std = (pos.std if raw.n_ok > 1 else 0.0, ori.std if raw.n_ok > 1 else 0.0)
        self.max = (pos.max, ori.max)
        self.histogram_position = (np.array(pos.hist_edges), np.array(pos.hist_density))
        self.histogram_orientation = (np.array(ori.hist_edges), np.array(ori.hist_density))
        self.overflow = (pos.overflow, ori.overflow)
        self.threads = raw.threads
        self._samples = None

    def quantile(self, q: npt.ArrayLike) -> tuple[float | np.ndarray, float | np.ndarray]:
        """(position, orientation) quantiles of the error norms; q in [0, 1] (scalar or array)."""
        qa = np.asarray(q, dtype=float)
        if qa.dtype.kind not in "f" or not np.all((qa >= 0) & (qa <= 1)):
            raise ValueError(f"q must be in [0, 1], got {q!r}")
        fp = np.vectorize(self._raw.position.quantile, otypes=[float])
        fo = np.vectorize(self._raw.orientation.quantile, otypes=[float])
        return fp(qa)[()], fo(qa)[()]

    @property
    def samples(self) -> np.ndarray:
        if self._raw.samples.size == 0:
            raise ValueError("samples were not kept: run monte_carlo(..., keep_samples=True)")
        if self._samples is None:
            self._samples = self._raw.samples
        return self._samples

    def __repr__(self):
        return (
            f"MonteCarloResult(model={self.model!r}, n={self.n}, p_position={self.p_position:.4f}"
            f"+-{self.se_position:.4f}, p_orientation={self.p_orientation:.4f}+-{self.se_orientation:.4f}, "
            f"n_failed={self.n_failed})"
        )
