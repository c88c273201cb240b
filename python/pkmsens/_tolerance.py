"""Tolerance specifications and the results of the tolerance analysis (docs/math.md#tolerance-analysis)."""

from __future__ import annotations

import contextlib
import contextvars
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core, _labels
from . import _validate as v
from ._result import Result
from ._validate import caller_stacklevel

DISTRIBUTIONS = ("normal", "uniform", "truncnormal")
PARAMETER_SETS = ("raw", "paper")
MODELS = ("linear", "exact")
MAX_TOLERANCE = _core.MAX_TOLERANCE  # mm or rad: far beyond any machine, and keeps every product finite


def _is_angle(parameters: str) -> np.ndarray:
    return _labels.angle_mask(parameters)


class Tolerances:
    """Tolerances of the error parameters and their distribution (keyword-only arguments:
    ``Tolerances(0.03, 0.05)`` is refused). Validated once, then read-only.

    Parameters
    ----------
    length : float, optional
        The tolerance of every length parameter, mm (when values is None).
    angle : float, optional
        The tolerance of every angle parameter, rad (default 0.03 deg).
    distribution : {"normal", "uniform", "truncnormal"}, optional
        "normal" (sigma = t / k_sigma), "uniform" (on [-t, t]) or "truncnormal" (the normal cut at
        +-t).
    k_sigma : float, optional
        sigma = t / k_sigma for the normal distributions.
    parameters : {"raw", "paper"}, optional
        The 60 raw errors (``RAW_PARAMETERS``) or the 33 parameters of J (``POSITION_PARAMETERS``;
        the 18 orientation parameters are among them).
    values : array_like, mapping or pandas.Series, optional
        One tolerance per parameter, (60,) or (33,) in label order; a mapping or Series is read by
        label.
    stream : {1, 2}, optional
        The random stream of the Monte Carlo draws (docs/math.md#random-stream-2): 1, the default,
        reproduces every earlier result of a seed bit for bit (Philox4x64-10 and Box-Muller); 2 draws
        the same distributions faster (Philox4x32-10 and a ziggurat), with other numbers for the
        same seed. ``monte_carlo(..., stream=)`` overrides it per call.

    Raises
    ------
    TypeError
        A value of the wrong type.
    ValueError
        A value the core refuses (negative, non-finite, unknown distribution...), or labels missing
        or unknown.

    Warns
    -----
    UnitsWarning
        An angle tolerance above 0.1 rad (degrees given as radians?).

    Examples
    --------
    >>> import pkmsens
    >>> t = pkmsens.Tolerances(length=0.02, distribution="uniform")
    >>> t.values.shape, t.distribution
    ((60,), 'uniform')
    """

    __slots__ = ("_distribution", "_parameters", "_k_sigma", "_values", "_length", "_angle", "_stream")

    def __init__(
        self,
        *,
        length: float = 0.05,
        angle: float = np.deg2rad(0.03),
        distribution: str = "normal",
        k_sigma: float = 3.0,
        parameters: str = "raw",
        values: npt.ArrayLike | None = None,
        stream: int = 1,
    ) -> None:
        # Types and shapes here; the values (the names of distribution and parameters, the
        # tolerances, k_sigma) are checked by the C++ core's Tolerances, whose values are kept.
        v.string(distribution, "distribution")
        v.string(parameters, "parameters")
        k_sigma = v.real(k_sigma, "k_sigma")
        stream = check_stream(stream)
        if values is not None:
            count = _core.parameter_count(parameters)
            # A mapping or a pandas Series is read by label, an array by position.
            values = _labels.by_label(
                values, tuple(_core.RAW_PARAMETERS if parameters == "raw" else _core.POSITION_PARAMETERS)
            )
            core = _core.Tolerances(
                parameters, v.vector(values, "values", count, finite=False), distribution, k_sigma, stream
            )
            self._length = self._angle = None
        else:
            length, angle = v.real(length, "length"), v.real(angle, "angle")
            core = _core.Tolerances.by_kind(length, angle, distribution, k_sigma, parameters, stream)
            self._length, self._angle = length, angle
        self._distribution, self._parameters, self._k_sigma = distribution, parameters, k_sigma
        self._stream = stream
        vals = np.array(core.values, dtype=np.float64)  # a copy: never freeze the caller's array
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

    @property
    def stream(self) -> int:
        """The random stream of the Monte Carlo draws: 1 (the default, reproduces earlier results) or 2."""
        return self._stream

    def __getstate__(self):
        return {k: getattr(self, k) for k in self.__slots__}

    def __setstate__(self, state):
        # Also reads the state of a Tolerances pickled before its attributes were read-only, or
        # before it had a stream (stream 1).
        object.__setattr__(self, "_stream", 1)
        for k, val in state.items():
            object.__setattr__(self, k if k.startswith("_") else "_" + k, val)
        self._values = np.array(self._values, dtype=np.float64)  # unpickled values stay read-only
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

    def to_series(self) -> Any:
        """The tolerances (mm, rad) as a pandas Series indexed by parameter label;
        ``Tolerances(values=series, ...)`` reads it back by label.

        Returns
        -------
        pandas.Series

        Raises
        ------
        ImportError
            pandas is not installed (``pip install "pkmsens[pandas]"``).

        Examples
        --------
        >>> import pkmsens
        >>> t = pkmsens.Tolerances()
        >>> pkmsens.Tolerances(values=t.to_series()) == pkmsens.Tolerances(values=t.values)
        True
        """
        pd = _labels.pandas()
        return pd.Series(np.array(self.values), index=pd.Index(self.labels, name="parameter"), name="tolerance")

    def to_dataframe(self) -> Any:
        """One row per parameter: tolerance t (mm or rad), sigma = t / k_sigma, and whether it is an
        angle.

        Returns
        -------
        pandas.DataFrame

        Raises
        ------
        ImportError
            pandas is not installed (``pip install "pkmsens[pandas]"``).

        Examples
        --------
        >>> import pkmsens
        >>> pkmsens.Tolerances().to_dataframe().shape
        (60, 3)
        """
        pd = _labels.pandas()
        return pd.DataFrame(
            {"tolerance": np.array(self.values), "sigma": self.sigma, "angle": _is_angle(self.parameters)},
            index=pd.Index(self.labels, name="parameter"),
        )

    def __eq__(self, other):
        if not isinstance(other, Tolerances):
            return NotImplemented
        return (
            self.distribution == other.distribution
            and self.parameters == other.parameters
            and self.k_sigma == other.k_sigma
            and self.length == other.length
            and self.angle == other.angle
            and np.array_equal(self.values, other.values)
            and self.stream == other.stream
        )

    def __hash__(self):
        return hash((self.distribution, self.parameters, self.k_sigma, self.values.tobytes()))

    def _plain_dict(self) -> dict:
        """The JSON form (pkmsens._result.plain): values, distribution, k_sigma, parameters."""
        return {
            "values": self.values,
            "distribution": self.distribution,
            "k_sigma": self.k_sigma,
            "parameters": self.parameters,
        }

    def __repr__(self):
        if self.length is not None:
            what = f"length={self.length:g}, angle={self.angle:g}"
        else:
            what = f"values=<{len(self.values)} values>"
        return (
            f"Tolerances({what}, distribution={self.distribution!r}, k_sigma={self.k_sigma:g}, "
            f"parameters={self.parameters!r}" + (f", stream={self.stream}" if self.stream != 1 else "") + ")"
        )


def check_stream(stream) -> int:
    """The random stream as an int: 1 or 2, else TypeError (not an int) or ValueError."""
    if isinstance(stream, bool) or not isinstance(stream, (int, np.integer)):
        raise TypeError(f"stream must be the int 1 or 2, got {type(stream).__name__}")
    if int(stream) not in (1, 2):
        raise ValueError(
            f"stream must be 1 (Philox4x64-10 and Box-Muller, the default that reproduces earlier results) "
            f"or 2 (Philox4x32-10 and the ziggurat, faster), got {int(stream)}"
        )
    return int(stream)


class UnitsWarning(UserWarning):
    """An angle (a tolerance or a raw error) above ``ANGLE_WARNING`` rad: probably degrees given
    where pkmsens takes radians. Raised at the caller's line (the first frame outside pkmsens);
    filter it with ``warnings.filterwarnings("ignore", category=pkmsens.UnitsWarning)``.

    Examples
    --------
    >>> import warnings, pkmsens
    >>> with warnings.catch_warnings(record=True) as w:
    ...     warnings.simplefilter("always")
    ...     t = pkmsens.Tolerances(angle=0.5)  # 0.5 rad = 28.6 deg: degrees by mistake?
    >>> w[0].category is pkmsens.UnitsWarning
    True
    """


ANGLE_WARNING = 0.1  # rad (5.7 deg): larger angle tolerances or errors are probably degrees by mistake

# Context-local settings of the units warning (a context variable per thread or task, never a
# process-wide warnings filter: warnings.catch_warnings is not thread-safe). units_warning False:
# no warning (tolerances pkmsens computed itself, such as the synthesis baseline); units_hint:
# the advice that ends the warning (the CLI, whose options are in degrees, sets its own).
units_warning: contextvars.ContextVar[bool] = contextvars.ContextVar("pkmsens_units_warning", default=True)
units_hint: contextvars.ContextVar[str] = contextvars.ContextVar(
    "pkmsens_units_hint", default="angles are in radians (np.deg2rad converts degrees)"
)


@contextlib.contextmanager
def _context(var: contextvars.ContextVar, value) -> Iterator[None]:
    """Sets a context variable for the duration of a with block (this thread or task only)."""
    token = var.set(value)
    try:
        yield
    finally:
        var.reset(token)


def _computed_tolerances(**kwargs) -> Tolerances:
    """Tolerances(**kwargs) for values pkmsens computed (no units warning: the user gave no angle)."""
    with _context(units_warning, False):
        return Tolerances(**kwargs)


def _warn_large_angles(values: np.ndarray, name: str, parameters: str = "raw") -> None:
    """A UnitsWarning (a UserWarning) at the caller's line when an angle entry of values (..., K)
    exceeds ANGLE_WARNING rad (unless units_warning is False in this context)."""
    if not units_warning.get():
        return
    vals = np.abs(np.asarray(values, float))
    angles = vals[..., _is_angle(parameters)]
    if angles.size and angles.max() > ANGLE_WARNING:
        labels = np.array(_core.RAW_PARAMETERS if parameters == "raw" else _core.POSITION_PARAMETERS)[
            _is_angle(parameters)
        ]
        k = int(np.argmax(angles.reshape(-1, angles.shape[-1]).max(axis=0)))
        warnings.warn(
            f"{name}: angle {labels[k]} = {angles.max():g} rad ({np.rad2deg(angles.max()):.3g} deg) is above "
            f"{ANGLE_WARNING:g} rad; {units_hint.get()}",
            UnitsWarning,
            stacklevel=caller_stacklevel(),
        )


def _check_tol(tol) -> Tolerances:
    if not isinstance(tol, Tolerances):
        raise TypeError(f"tol must be a pkmsens.Tolerances, got {type(tol).__name__}")
    return tol


@dataclass(frozen=True, eq=False, repr=False)
class WorstCase(Result):
    """Exact worst case over the tolerance box (a batch adds a leading N axis).

    position (mm) and orientation (rad): max |J e| over |e_k| <= t_k (zonotope's farthest vertex);
    position_bounds / orientation_bounds: the cheap bounds (sum_k t_k |J_:k|, |sum_k t_k |J_:k||);
    position_errors / orientation_errors: the maximising error vectors."""

    _UNITS = {
        "position": "mm",
        "orientation": "rad",
        "position_bounds": "mm",
        "orientation_bounds": "rad",
        "position_errors": "mm, rad (by parameter)",
        "orientation_errors": "mm, rad (by parameter)",
    }

    position: float | np.ndarray
    orientation: float | np.ndarray
    position_bounds: np.ndarray
    orientation_bounds: np.ndarray
    position_errors: np.ndarray
    orientation_errors: np.ndarray

    def to_dataframe(self) -> Any:
        """The maximising error vectors by parameter label: columns position_errors and
        orientation_errors (mm, rad); a batch has a (pose, parameter) index. The worst cases
        themselves are in ``df.attrs["position"]`` and ``df.attrs["orientation"]``.

        Returns
        -------
        pandas.DataFrame

        Raises
        ------
        ImportError
            pandas is not installed (``pip install "pkmsens[pandas]"``).

        Examples
        --------
        >>> import pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> m.worst_case(m.Q2, pkmsens.Tolerances()).to_dataframe().shape
        (60, 2)
        """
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
