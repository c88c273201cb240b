"""A real machine: the nominal machine with given raw errors, as it really moves
(docs/math.md#calibration, docs/math.md#compensation)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from . import _core
from . import _validate as v
from ._tolerance import _warn_large_angles
from ._typing import SeedLike
from .measurements import KINDS, Measurements

if TYPE_CHECKING:
    from ._machine import Machine


class RealMachine:
    """The nominal machine with given raw errors, as it really moves (docs/math.md#calibration,
    docs/math.md#compensation). Usually made by ``m.with_errors(errors)`` or found by
    ``m.identify(...)`` (``fit.machine``). Every rho/p argument is (3,) or a batch (N, 3), computed
    in C++. The nominal machine's dimensions and named points are attributes (``real.L``).

    Parameters
    ----------
    nominal : Machine
        The nominal machine.
    errors : array_like
        The 60 raw errors in ``RAW_PARAMETERS`` order, mm and rad (kept read-only in ``errors``).

    Raises
    ------
    TypeError
        nominal is not a pkmsens machine.
    ValueError
        Not 60 finite numbers.

    Warns
    -----
    UnitsWarning
        An angle error above 0.1 rad, at the caller's line.

    Examples
    --------
    >>> import numpy as np, pkmsens
    >>> m = pkmsens.Orthoglide()
    >>> real = pkmsens.RealMachine(m, np.zeros(60))
    >>> real == m.with_errors(np.zeros(60))
    True
    """

    def __init__(self, nominal: Machine, errors: npt.ArrayLike):
        if not isinstance(getattr(nominal, "_core", None), _core.Machine):  # a pkmsens.Machine
            raise TypeError(f"nominal must be a pkmsens machine, got {type(nominal).__name__}")
        e = np.array(v.vector(errors, "errors", 60), copy=True)
        if v.called_by_user(through=("with_errors",)):  # not for errors pkmsens estimated itself
            _warn_large_angles(e, "errors")  # a UnitsWarning at the caller's line for angles > 0.1 rad
        self._core = _core.RealMachine(nominal._core, e)
        e.setflags(write=False)
        self.nominal = nominal
        self.errors = e

    @property
    def name(self) -> str:
        """The nominal machine's name."""
        return self.nominal.name

    def __getattr__(self, key):
        # The nominal machine's dimensions (real.L) and named points (real.O) as attributes.
        if key.startswith("_") or key in ("nominal", "errors"):
            raise AttributeError(key)
        nominal = self.__dict__.get("nominal")
        if nominal is not None and (key in nominal.dimensions or key in nominal.points):
            return getattr(nominal, key)
        raise AttributeError(f"RealMachine has no attribute {key!r}")

    def __reduce__(self):
        # Pickled as its nominal machine and its errors (the C++ object is rebuilt).
        return (RealMachine, (self.nominal, np.array(self.errors)))

    def __eq__(self, other):
        if not isinstance(other, RealMachine):
            return NotImplemented
        return self.nominal == other.nominal and np.array_equal(self.errors, other.errors)

    def __hash__(self):
        return hash((self.nominal, self.errors.tobytes()))

    def _plain_dict(self) -> dict:
        """The JSON form (pkmsens._result.plain): the machine's name, nominal dimensions and errors."""
        return {"machine": self.name, "dimensions": self.nominal.dimensions, "errors": self.errors}

    def __repr__(self):
        return f"{self.nominal!r}.with_errors(<60 errors, max |e| = {np.abs(self.errors).max():.3g}>)"

    @staticmethod
    def _out(res, single):
        return res[0] if single else res

    def forward_kinematics(self, rho: npt.ArrayLike) -> np.ndarray:
        """Where the real platform goes at commanded joint coordinates (the exact model solved for the
        pose).

        Parameters
        ----------
        rho : array_like
            Commanded joint coordinates (3,) or a batch (N, 3), mm.

        Returns
        -------
        ndarray
            Positions (3,) or (N, 3), mm.

        Raises
        ------
        ValueError
            A wrong shape, or joint coordinates with no assembly.

        Examples
        --------
        >>> import numpy as np, pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> real = m.with_errors(np.zeros(60))
        >>> np.allclose(real.forward_kinematics(m.inverse_kinematics(m.Q2)), m.Q2)
        True
        """
        R, single = v.poses(rho, "rho")
        return self._out(self._core.pose(R)[0], single)

    def pose(self, rho: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Position and orientation of the real platform at commanded joint coordinates.

        Parameters
        ----------
        rho : array_like
            Commanded joint coordinates (3,) or a batch (N, 3), mm.

        Returns
        -------
        position : ndarray
            (3,) or (N, 3), mm.
        theta : ndarray
            Rotation vector (3,) or (N, 3), rad.

        Raises
        ------
        ValueError
            A wrong shape, or joint coordinates with no assembly.
        """
        R, single = v.poses(rho, "rho")
        P, th = self._core.pose(R)
        return (P[0], th[0]) if single else (P, th)

    def inverse_kinematics(self, p: npt.ArrayLike, tolerance: float = 1e-10) -> np.ndarray:
        """The commanded joint coordinates that put the real platform at p (compensation of the position
        error; the orientation error of a 3-DOF machine cannot be compensated).

        Parameters
        ----------
        p : array_like
            Poses (3,) or (N, 3), mm.
        tolerance : float, optional
            On max |P - p|, mm.

        Returns
        -------
        ndarray
            rho (3,) or (N, 3), mm.

        Raises
        ------
        ValueError
            p out of reach (``pkmsens.UnreachablePoseError``) or a solve that does not converge.

        Examples
        --------
        >>> import numpy as np, pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> real = m.with_errors(np.full(60, 1e-3))
        >>> bool(np.abs(real.forward_kinematics(real.inverse_kinematics(m.O)) - m.O).max() < 1e-9)
        True
        """
        P, single = v.poses(p)
        tol = v.positive(tolerance, "tolerance")
        return self._out(self._core.inverse_kinematics(P, tol, 30), single)

    def jacobian(self, rho: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Exact derivatives of the real pose at commanded rho, for the current errors (not only at zero
        error).

        Parameters
        ----------
        rho : array_like
            Commanded joint coordinates (3,) or a batch (N, 3), mm.

        Returns
        -------
        de : ndarray
            dX/de (6, 60) (or (N, 6, 60)): rows dP (mm) then dtheta (rad) per raw error.
        drho : ndarray
            dP/drho (3, 3) (or (N, 3, 3)), mm/mm.
        """
        R, single = v.poses(rho, "rho")
        J, Jr = self._core.jacobian(R)
        return (J[0], Jr[0]) if single else (J, Jr)

    def measure(
        self,
        kind: str,
        rho: npt.ArrayLike,
        rho_b: npt.ArrayLike | None = None,
        noise: float = 0.0,
        noise_angle: float = 0.0,
        seed: SeedLike = 0,
        sigma: float | None = None,
        sigma_angle: float | None = None,
        instrument_frame: npt.ArrayLike | None = None,
        bed: npt.ArrayLike | None = None,
    ) -> Measurements:
        """Simulated measurements of this real machine at commanded joint coordinates.

        Parameters
        ----------
        kind : {"position", "pose", "height", "distance"}
            What is measured. A height is that of the real platform above the bed plane (mm); a
            distance that between the platform positions at rho and rho_b.
        rho : array_like
            Commanded joint coordinates (N, 3), mm.
        rho_b : array_like or None, optional
            The second commanded points (N, 3) of kind="distance" (only then).
        noise : float, optional
            Standard deviation of the Gaussian noise added to the lengths, mm.
        noise_angle : float, optional
            Of the noise added to the angles, rad.
        seed : int, numpy.random.Generator, numpy.random.SeedSequence or None, optional
            The seed of numpy's default generator (mapped as in ``Machine.monte_carlo``).
        sigma : float or None, optional
            The standard deviation recorded with the measurements (mm; default noise, or 1e-3 mm when
            noise-free).
        sigma_angle : float or None, optional
            Of the angles (rad; default noise_angle, or 1e-5 rad).
        instrument_frame : array_like or None, optional
            (6,): translation (mm) and rotation vector (rad) of the instrument frame (position, pose).
        bed : array_like or None, optional
            (3,): height z0 (mm) and tilts about x and y (rad) of the bed plane (height).

        Returns
        -------
        Measurements

        Raises
        ------
        ValueError
            An unknown kind, rho_b missing or misplaced, negative noise, wrong shapes.

        Examples
        --------
        >>> import numpy as np, pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> real = m.with_errors(np.zeros(60))
        >>> real.measure("position", m.inverse_kinematics(m.calibration_grid(2)), noise=0.005, seed=1)
        Measurements(8 position)
        """
        v.choice(kind, "kind", KINDS)
        R, _ = v.poses(rho, "rho")
        noise = v.nonnegative(noise, "noise")
        noise_angle = v.nonnegative(noise_angle, "noise_angle")
        rng = np.random.default_rng(v.seed(seed))
        sig = v.positive(sigma, "sigma", allow_none=True)
        sig = sig if sig is not None else (noise if noise > 0 else 1e-3)
        siga = v.positive(sigma_angle, "sigma_angle", allow_none=True)
        siga = siga if siga is not None else (noise_angle if noise_angle > 0 else 1e-5)
        nuisance = np.zeros(9)
        if instrument_frame is not None:
            nuisance[:6] = v.vector(instrument_frame, "instrument_frame", 6)
        if bed is not None:
            nuisance[6:] = v.vector(bed, "bed", 3)
        n = len(R)
        if kind == "distance":
            if rho_b is None:
                raise ValueError("kind='distance' needs rho_b (N, 3), the second commanded points")
            B, _ = v.poses(rho_b, "rho_b")
            if len(B) != n:
                raise ValueError(f"rho_b must have {n} rows like rho, got {len(B)}")
        elif rho_b is not None:
            raise ValueError(f"rho_b is only for kind='distance', not {kind!r}")
        else:
            B = np.full((n, 3), np.nan)
        # The model's prediction: residuals against zero values with unit sigma.
        code = KINDS.index(kind)
        zero = np.zeros((n, 6))
        pred, _ = _core.calibration_residuals(
            self._core, np.full(n, code, dtype=np.int32), R, B, zero, np.ones(n), np.ones(n), nuisance, False
        )
        rows = {"position": 3, "pose": 6, "height": 1, "distance": 1}[kind]
        pred = pred.reshape(n, rows)
        if kind == "position":
            return Measurements.positions(R, pred + noise * rng.standard_normal((n, 3)), sig)
        if kind == "pose":
            return Measurements.poses(
                R,
                pred[:, :3] + noise * rng.standard_normal((n, 3)),
                pred[:, 3:] + noise_angle * rng.standard_normal((n, 3)),
                sig,
                siga,
            )
        if kind == "height":
            return Measurements.heights(R, pred[:, 0] + noise * rng.standard_normal(n), sig)
        return Measurements.distances(R, B, np.abs(pred[:, 0] + noise * rng.standard_normal(n)), sig)
