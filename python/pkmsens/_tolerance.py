"""Tolerance specifications and the results of the tolerance analysis (SPEC 4)."""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from . import _core, _labels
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

    def __init__(self, *, length=0.05, angle=np.deg2rad(0.03), distribution="normal", k_sigma=3.0,
                 parameters="raw", values=None):
        self.distribution = v.choice(distribution, "distribution", DISTRIBUTIONS)
        self.parameters = v.choice(parameters, "parameters", PARAMETER_SETS)
        self.k_sigma = v.positive(k_sigma, "k_sigma")
        count = 60 if parameters == "raw" else 33
        if values is not None:
            # A mapping or a pandas Series is read by label, an array by position.
            values = _labels.by_label(values, tuple(_core.RAW_PARAMETERS if parameters == "raw" else _core.POSITION_PARAMETERS))
            vals = np.array(v.vector(values, "values", count), copy=True)  # never freeze the caller's array
            if np.any(vals < 0):
                raise ValueError(f"values must be >= 0 (tolerances in mm and rad), got a minimum of {vals.min()}")
            self.values = vals
            self.length = self.angle = None
        else:
            self.length = v.nonnegative(length, "length")
            self.angle = v.nonnegative(angle, "angle")
            self.values = np.where(_is_angle(parameters), self.angle, self.length)
        if np.any(self.values > MAX_TOLERANCE):
            raise ValueError(f"tolerances must be <= {MAX_TOLERANCE:g} (mm or rad), got {self.values.max():g}")
        with np.errstate(over="ignore"):
            sigma = self.values / self.k_sigma
        if not np.all(np.isfinite(sigma)):
            raise ValueError(f"k_sigma = {self.k_sigma:g} is too small: sigma = t / k_sigma overflows")
        _warn_large_angles(self.values, "values" if values is not None else "angle", parameters)
        self.values.setflags(write=False)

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

    def to_series(self):
        """The tolerances (mm, rad) as a pandas Series indexed by parameter label (needs pandas);
        ``Tolerances(values=series, ...)`` reads it back by label."""
        pd = _labels.pandas()
        return pd.Series(np.array(self.values), index=pd.Index(self.labels, name="parameter"), name="tolerance")

    def to_dataframe(self):
        """One row per parameter: tolerance t (mm or rad), sigma = t / k_sigma, and whether it is
        an angle (needs pandas)."""
        pd = _labels.pandas()
        return pd.DataFrame({"tolerance": np.array(self.values), "sigma": self.sigma,
                             "angle": _is_angle(self.parameters)},
                            index=pd.Index(self.labels, name="parameter"))

    def __eq__(self, other):
        if not isinstance(other, Tolerances):
            return NotImplemented
        return (self.distribution == other.distribution and self.parameters == other.parameters
                and self.k_sigma == other.k_sigma and self.length == other.length and self.angle == other.angle
                and np.array_equal(self.values, other.values))

    def __hash__(self):
        return hash((self.distribution, self.parameters, self.k_sigma, self.values.tobytes()))

    def __setstate__(self, state):
        # Unpickled values stay read-only, like those of a constructed Tolerances.
        self.__dict__.update(state)
        self.values = np.array(self.values, dtype=np.float64)
        self.values.setflags(write=False)

    def __repr__(self):
        if self.length is not None:
            what = f"length={self.length:g}, angle={self.angle:g}"
        else:
            what = f"values=<{len(self.values)} values>"
        return (f"Tolerances({what}, distribution={self.distribution!r}, k_sigma={self.k_sigma:g}, "
                f"parameters={self.parameters!r})")


ANGLE_WARNING = 0.1  # rad (5.7 deg): larger angle tolerances or errors are probably degrees by mistake


def _warn_large_angles(values: np.ndarray, name: str, parameters: str = "raw") -> None:
    """A UserWarning when an angle entry of values (..., K) exceeds ANGLE_WARNING rad."""
    vals = np.abs(np.asarray(values, float))
    angles = vals[..., _is_angle(parameters)]
    if angles.size and angles.max() > ANGLE_WARNING:
        labels = np.array(_core.RAW_PARAMETERS if parameters == "raw" else _core.POSITION_PARAMETERS)[_is_angle(parameters)]
        k = int(np.argmax(angles.reshape(-1, angles.shape[-1]).max(axis=0)))
        warnings.warn(f"{name}: angle {labels[k]} = {angles.max():g} rad ({np.rad2deg(angles.max()):.3g} deg) is above "
                      f"{ANGLE_WARNING:g} rad; angles are in radians (np.deg2rad converts degrees)",
                      UserWarning, stacklevel=3)


def _check_tol(tol) -> Tolerances:
    if not isinstance(tol, Tolerances):
        raise TypeError(f"tol must be a pkmsens.Tolerances, got {type(tol).__name__}")
    return tol


@dataclass(frozen=True, eq=False)
class WorstCase(_labels.ArrayEq):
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

    def to_dataframe(self):
        """The maximising error vectors by parameter label (needs pandas): columns
        position_errors, orientation_errors (mm, rad); a batch has a (pose, parameter) index.
        The worst cases themselves are in ``df.attrs["position"]``, ``df.attrs["orientation"]``."""
        pd = _labels.pandas()
        pe, oe = np.asarray(self.position_errors), np.asarray(self.orientation_errors)
        labels = tuple(_core.RAW_PARAMETERS if pe.shape[-1] == 60 else _core.POSITION_PARAMETERS)
        if pe.ndim == 1:
            index = pd.Index(labels, name="parameter")
        else:
            index = pd.MultiIndex.from_product([range(pe.shape[0]), labels], names=["pose", "parameter"])
        df = pd.DataFrame({"position_errors": pe.reshape(-1), "orientation_errors": oe.reshape(-1)}, index=index)
        df.attrs["position"] = np.asarray(self.position).tolist()
        df.attrs["orientation"] = np.asarray(self.orientation).tolist()
        return df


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

    def quantile(self, q):
        """(position, orientation) quantiles of the error norms; q in [0, 1] (scalar or array)."""
        qa = np.asarray(q, dtype=float)
        if qa.dtype.kind not in "f" or not np.all((qa >= 0) & (qa <= 1)):
            raise ValueError(f"q must be in [0, 1], got {q!r}")
        fp = np.vectorize(self._raw.position.quantile, otypes=[float])
        fo = np.vectorize(self._raw.orientation.quantile, otypes=[float])
        return fp(qa)[()], fo(qa)[()]

    @property
    def samples(self):
        if self._raw.samples.size == 0:
            raise ValueError("samples were not kept: run monte_carlo(..., keep_samples=True)")
        if self._samples is None:
            self._samples = self._raw.samples
        return self._samples

    # ---- pickling and equality -----------------------------------------------------------------
    def __reduce__(self):
        return (_rebuild_monte_carlo, (_RawSnapshot.of(self._raw), self.model, self.pose, self.tolerances))

    def __eq__(self, other):
        if not isinstance(other, MonteCarloResult):
            return NotImplemented
        return (self.model == other.model and self.tolerances == other.tolerances
                and _labels.same(self.pose, other.pose)
                and _labels.same(_RawSnapshot.of(self._raw).state(), _RawSnapshot.of(other._raw).state()))

    __hash__ = None

    def __repr__(self):
        return (f"MonteCarloResult(model={self.model!r}, n={self.n}, p_position={self.p_position:.4f}"
                f"+-{self.se_position:.4f}, p_orientation={self.p_orientation:.4f}+-{self.se_orientation:.4f}, "
                f"n_failed={self.n_failed})")


_STATS_FIELDS = ("mean", "std", "min", "max", "count_le", "threshold", "p", "se", "hist_edges", "hist_density",
                 "overflow", "n_ok", "range", "fine_counts")


class _StatsSnapshot:
    """The statistics of one norm of a Monte Carlo run as plain values (what a pickled
    MonteCarloResult keeps); quantile() is the C++ NormStats::quantile, operation for operation."""

    def __init__(self, **state):
        for k in _STATS_FIELDS:
            setattr(self, k, state[k])

    @classmethod
    def of(cls, stats) -> _StatsSnapshot:
        if isinstance(stats, cls):
            return stats
        state = {k: getattr(stats, k) for k in _STATS_FIELDS}
        for k in ("hist_edges", "hist_density"):
            state[k] = np.array(state[k], dtype=np.float64)
        state["fine_counts"] = np.array(state["fine_counts"], dtype=np.uint64)
        for k in ("count_le", "overflow", "n_ok"):
            state[k] = int(state[k])
        for k in ("mean", "std", "min", "max", "threshold", "p", "se", "range"):
            state[k] = float(state[k])
        return cls(**state)

    def state(self) -> dict:
        return {k: getattr(self, k) for k in _STATS_FIELDS}

    def quantile(self, q: float) -> float:
        if not (q >= 0.0 and q <= 1.0):
            raise ValueError(f"quantile: q must be in [0, 1], got {q}")
        if self.n_ok == 0:
            return float("nan")
        if q == 0.0:
            return self.min
        if q == 1.0:
            return self.max
        target = q * float(self.n_ok)
        F = len(self.fine_counts)
        w = self.range / float(F)
        cum = 0.0
        counts = self.fine_counts
        for b in np.flatnonzero(counts):  # empty bins change nothing
            c = float(counts[b])
            if cum + c >= target:
                x = (float(b) + (target - cum) / c) * w
                return min(max(x, self.min), self.max)
            cum += c
        if self.overflow == 0:
            return self.max
        frac = min(1.0, max(0.0, (target - cum) / float(self.overflow)))
        return min(max(self.range + frac * (self.max - self.range), self.min), self.max)


class _RawSnapshot:
    """A C++ Monte Carlo result (McResult) as plain values, for pickling."""

    _FIELDS = ("n", "n_ok", "n_failed", "failed_indices", "threads", "cancelled")

    def __init__(self, position, orientation, samples, **state):
        self.position, self.orientation, self.samples = position, orientation, samples
        for k in self._FIELDS:
            setattr(self, k, state[k])

    @classmethod
    def of(cls, raw) -> _RawSnapshot:
        if isinstance(raw, cls):
            return raw
        state = {k: getattr(raw, k, False) for k in cls._FIELDS}
        state["failed_indices"] = np.array(state["failed_indices"], dtype=np.int64)
        for k in ("n", "n_ok", "n_failed", "threads"):
            state[k] = int(state[k])
        state["cancelled"] = bool(state["cancelled"])
        return cls(_StatsSnapshot.of(raw.position), _StatsSnapshot.of(raw.orientation),
                   np.array(raw.samples, dtype=np.float64), **state)

    def state(self) -> dict:
        """Everything but the thread count (the statistics do not depend on it)."""
        out = {k: getattr(self, k) for k in self._FIELDS if k != "threads"}
        out["position"], out["orientation"] = self.position.state(), self.orientation.state()
        out["samples"] = self.samples
        return out


def _rebuild_monte_carlo(raw: _RawSnapshot, model: str, pose, tol) -> MonteCarloResult:
    return MonteCarloResult(raw, model, np.array(pose, dtype=np.float64), tol)
