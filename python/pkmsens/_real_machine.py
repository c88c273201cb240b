"""A real machine: the nominal machine with given raw errors, as it really moves
(docs/math.md#calibration, docs/math.md#compensation)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from . import _core
from . import _validate as v
from ._typing import SeedLike
from .measurements import KINDS, Measurements

if TYPE_CHECKING:
    from ._machine import Machine


class RealMachine:
    """The machine ``nominal`` with the 60 raw errors ``errors`` (RAW_PARAMETERS order, mm and rad).

    ``forward_kinematics(rho)`` / ``pose(rho)``: where the real platform goes at commanded joint
    coordinates rho (the exact model solved for the pose); ``inverse_kinematics(p)``: the commands
    that put it at p (compensation; ValueError when p is out of reach); ``jacobian(rho)``: exact
    derivatives of the pose with respect to the errors and to rho; ``measure(...)``: simulated
    measurements. Every rho/p argument is (3,) or a batch (N, 3), computed in C++."""

    def __init__(self, nominal: Machine, errors: npt.ArrayLike):
        from ._machine import Machine

        if not isinstance(nominal, Machine):
            raise TypeError(f"nominal must be a pkmsens machine, got {type(nominal).__name__}")
        e = np.array(v.vector(errors, "errors", 60), copy=True)
        from ._tolerance import _warn_large_angles, called_by_user

        if called_by_user(through=("with_errors",)):  # not for errors pkmsens estimated itself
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

    def __repr__(self):
        return f"{self.nominal!r}.with_errors(<60 errors, max |e| = {np.abs(self.errors).max():.3g}>)"

    @staticmethod
    def _out(res, single):
        return res[0] if single else res

    def forward_kinematics(self, rho: npt.ArrayLike) -> np.ndarray:
        """Platform position (mm) the real machine reaches at commanded joint coordinates rho."""
        R, single = v.poses(rho, "rho")
        return self._out(self._core.pose(R)[0], single)

    def pose(self, rho: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(position (mm), rotation vector (rad)) of the real platform at commanded rho."""
        R, single = v.poses(rho, "rho")
        P, th = self._core.pose(R)
        return (P[0], th[0]) if single else (P, th)

    def inverse_kinematics(self, p: npt.ArrayLike, tolerance: float = 1e-10) -> np.ndarray:
        """Commanded joint coordinates (mm) that put the real platform at p (compensation of the
        position error; the orientation error of a 3-DOF machine cannot be compensated).
        Raises ValueError when p is out of reach. tolerance: on max |P - p| (mm)."""
        P, single = v.poses(p)
        tol = v.positive(tolerance, "tolerance")
        return self._out(self._core.inverse_kinematics(P, tol, 30), single)

    def jacobian(self, rho: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Exact (dX/de (6, 60): rows dP (mm) then dtheta (rad) per raw error; dP/drho (3, 3)) at
        commanded rho, for the current errors (not only at zero error)."""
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
        """Simulated measurements of this real machine at commanded rho (N, 3).

        kind: "position", "pose", "height" or "distance" (then rho_b (N, 3) gives the second
        points). noise: standard deviation (mm) of the Gaussian noise added to the lengths,
        noise_angle (rad) to the angles; seed: of numpy's default generator (an int, a Generator
        (one draw), a SeedSequence or None: see ``Machine.monte_carlo``). sigma, sigma_angle:
        the standard deviations recorded with the measurements (default: the noise levels, or
        1e-3 mm and 1e-5 rad when noise-free). instrument_frame (6,): translation (mm) and rotation
        vector (rad) of the instrument frame (position, pose); bed (3,): height z0 (mm) and tilts
        about x and y (rad) of the bed plane (height). A height measurement reports the height (mm) of
        the real platform above the bed plane."""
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
