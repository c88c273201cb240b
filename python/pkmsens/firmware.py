"""Delta-printer firmware parameters of the linear Delta (docs/math.md#firmware).

The firmwares (Klipper, Marlin, RepRapFirmware) model a linear Delta with 10 parameters: the delta
radius, three tower angles, three arm lengths and three endstop positions. In pkmsens' exact
model they are raw errors: delta radius change dR and tower angle change beta_i move the
carriage-joint line of tower i to (R0 + dR) (cos beta_i y_i + sin beta_i z_i) (R0 = R_a - r_e, the
firmware's delta_radius), i.e. day_i = (R0 + dR) cos beta_i - R0, daz_i = (R0 + dR) sin beta_i; an arm
length change is dL1_i = dL2_i; an endstop change is drho_i (the real carriage sits drho_i above
where the firmware believes).

The joint coordinate rho of pkmsens is the firmware's carriage height (Klipper's
``z + sqrt(arm_length**2 - dx**2 - dy**2)``); measurements are commanded through the *current*
configuration (``FirmwareConfig``, default ``FirmwareConfig.nominal(machine)``). The values to
paste are absolute: the carriage height at the endstop is ``position_endstop + sqrt(arm_length**2
- delta_radius**2)`` in Klipper, so the new ``position_endstop`` is that height (current height
plus the fitted drho) minus ``sqrt`` with the *new* arm length and radius.

* ``fit(machine, measurements, n=6 | 9)``: the firmware-style calibration of the data (what
  Klipper's DELTA_CALIBRATE (6: radius, angles of towers a and b, three endstops; tower c is the
  frame's reference) and DELTA_ANALYZE (9: plus three arm lengths) do);
* ``project(calibrated, measurements=...)``: the firmware values of a calibrated machine with the
  directions the data cannot see fixed by the data: ``method="predictions"`` (the firmware fit of
  the calibrated machine's predictions of the measurements: two calibrated machines with the same
  predictions give the same values) or ``"min-norm"`` (the calibrated errors with their component
  in the data's null space removed, then projected over the workspace); ``method="workspace"``
  (no measurements) is the plain projection over the workspace;
* ``FirmwareFit.config``: the absolute values as ``FirmwareConfig``, with ``klipper_config()``,
  ``marlin()`` (``M665 L R H X Y Z A B C`` / ``M666 X Y Z``) and ``reprap()`` (``M665 L R H B X Y Z``
  / ``M666 X Y Z A B``) lines;
* ``shape_error(points, errors)``: the RMS 3-D error after removing the best translation and
  rotation about z (which a print cannot see), and the absolute RMS."""

from __future__ import annotations

import math
import os
import tempfile
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from . import _core
from . import _validate as v
from ._least_squares import (
    CalibrationWarning,  # noqa: F401  (re-exported: pkmsens.firmware.CalibrationWarning)
    _check_measurements,
    _scale,
)
from ._least_squares import (
    solve as _solve,
)
from ._optional import require as _require
from ._real_machine import RealMachine
from .measurements import KINDS, ROWS, Measurements

if TYPE_CHECKING:
    from ._calibration import CalibrationFit
    from ._machine import Machine

PARAMETERS = (
    "delta_radius",
    "angle_a",
    "angle_b",
    "angle_c",
    "arm_length_a",
    "arm_length_b",
    "arm_length_c",
    "endstop_a",
    "endstop_b",
    "endstop_c",
)
TOWERS = ("stepper_a", "stepper_b", "stepper_c")
NOMINAL_ANGLES_DEG = (210.0, 330.0, 90.0)
SUBSETS = {6: (0, 1, 2, 7, 8, 9), 9: (0, 1, 2, 4, 5, 6, 7, 8, 9), 10: tuple(range(10))}
_RAW = None
# position_endstop of the stock Klipper configuration the LinearDelta defaults come from
# (config/printer-anycubic-kossel-plus-2017.cfg: arm_length 269.0, delta_radius 134.4).
DEFAULT_POSITION_ENDSTOP = 295.6
METHODS = ("predictions", "shape", "min-norm", "data", "workspace")
# The method CalibrationFit.firmware() uses by default: chosen by measurement on simulated
# leaning-tower printers (bench/bench_firmware.py; docs/math.md#firmware).
DEFAULT_METHOD = "shape"
SHAPE_RADIUS_FRACTION = 0.7  # method "shape": the bed disc, 0.7 of the workspace radius (80 mm)


def _raw_index(label: str) -> int:
    return list(_core.RAW_PARAMETERS).index(label)


def _check_delta(machine):
    if machine.name != "linear_delta":
        raise ValueError(f"firmware parameters exist for the linear Delta only, not for {machine.name!r}")


class FirmwareModel:
    """The 60 raw errors of a linear Delta as a function of the free firmware parameters q (the
    changes of ``PARAMETERS`` against the nominal machine: delta radius mm, tower angles rad, arm
    lengths mm, endstops mm).

    Parameters
    ----------
    machine : Machine
        The nominal linear Delta.
    free : sequence of int, optional
        The indices into ``PARAMETERS`` of the free parameters (``SUBSETS`` has the firmwares' 6
        and 9).
    base : array_like or None, optional
        The values (10,) of the parameters that are not free (default 0).

    Raises
    ------
    ValueError
        Another machine than the linear Delta.

    Examples
    --------
    >>> import numpy as np, pkmsens
    >>> from pkmsens.firmware import FirmwareModel
    >>> model = FirmwareModel(pkmsens.LinearDelta())
    >>> e = model.errors(np.r_[0.5, np.zeros(9)])  # delta_radius + 0.5 mm
    >>> float(e[pkmsens.RAW_PARAMETERS.index("day1")])
    0.5
    """

    def __init__(self, machine: Machine, free: Sequence[int] = tuple(range(10)), base: npt.ArrayLike | None = None):
        _check_delta(machine)
        self.base = np.zeros(10) if base is None else np.asarray(base, dtype=float).reshape(10)
        self.R0 = float(machine.dimensions["R_a"] - machine.dimensions["r_e"])
        self.free = np.asarray(free, dtype=int)
        self.iday = [_raw_index(f"day{i + 1}") for i in range(3)]
        self.idaz = [_raw_index(f"daz{i + 1}") for i in range(3)]
        self.idL = [(_raw_index(f"dL1{i + 1}"), _raw_index(f"dL2{i + 1}")) for i in range(3)]
        self.idrho = [_raw_index(f"drho{i + 1}") for i in range(3)]

    def full(self, q: npt.ArrayLike) -> np.ndarray:
        """All 10 parameter values: base with the free ones set to q.

        Parameters
        ----------
        q : array_like
            The free parameters' values.

        Returns
        -------
        ndarray
            (10,).
        """
        x = self.base.copy()
        x[self.free] = q
        return x

    def errors(self, q: npt.ArrayLike) -> np.ndarray:
        """The raw errors a firmware configuration stands for.

        Parameters
        ----------
        q : array_like
            The free parameters' values (delta radius mm, angles rad, arm lengths mm, endstops mm).

        Returns
        -------
        ndarray
            (60,) raw errors, mm and rad.
        """
        x = self.full(q)
        e = np.zeros(60)
        R = self.R0 + x[0]
        for i in range(3):
            b = x[1 + i]
            e[self.iday[i]] = R * np.cos(b) - self.R0
            e[self.idaz[i]] = R * np.sin(b)
            e[list(self.idL[i])] = x[4 + i]
            e[self.idrho[i]] = x[7 + i]
        return e

    def jacobian(self, q: npt.ArrayLike) -> np.ndarray:
        """The derivatives of ``errors(q)`` with respect to the free parameters.

        Parameters
        ----------
        q : array_like
            The free parameters' values.

        Returns
        -------
        ndarray
            (60, len(free)).
        """
        x = self.full(q)
        D = np.zeros((60, 10))
        R = self.R0 + x[0]
        for i in range(3):
            b = x[1 + i]
            D[self.iday[i], 0] = np.cos(b)
            D[self.idaz[i], 0] = np.sin(b)
            D[self.iday[i], 1 + i] = -R * np.sin(b)
            D[self.idaz[i], 1 + i] = R * np.cos(b)
            D[list(self.idL[i]), 4 + i] = 1.0
            D[self.idrho[i], 7 + i] = 1.0
        return D[:, self.free]


# ---- firmware configurations ------------------------------------------------------------------
def _floats3(value, name: str) -> tuple:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size == 1:
        arr = np.repeat(arr, 3)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be 3 finite numbers (towers a, b, c) or one for all, got {value!r}")
    return tuple(float(a) for a in arr)


@dataclass(frozen=True)
class FirmwareConfig:
    """A delta printer's firmware configuration in Klipper's names and units (mm, degrees).

    delta_radius; angles (towers a, b, c: Klipper ``[stepper_a] angle`` ..., degrees
    counter-clockwise from +x, nominally 210, 330, 90); arm_lengths; position_endstops (Klipper's
    ``position_endstop``: the effector's z at the centre when that tower's carriage is at its
    endstop); print_radius (optional, for RepRapFirmware's ``M665 B``). Klipper's tower a, b, c are
    pkmsens' legs 1, 2, 3."""

    delta_radius: float
    angles: tuple = NOMINAL_ANGLES_DEG
    arm_lengths: tuple = (269.0, 269.0, 269.0)
    position_endstops: tuple = (DEFAULT_POSITION_ENDSTOP,) * 3
    print_radius: float | None = None

    def __post_init__(self):
        r = v.positive(self.delta_radius, "delta_radius")
        object.__setattr__(self, "delta_radius", r)
        object.__setattr__(self, "angles", _floats3(self.angles, "angles"))
        object.__setattr__(self, "arm_lengths", _floats3(self.arm_lengths, "arm_lengths"))
        object.__setattr__(self, "position_endstops", _floats3(self.position_endstops, "position_endstops"))
        if min(self.arm_lengths) <= r:
            raise ValueError(f"arm_lengths {self.arm_lengths} must exceed delta_radius {r} (Klipper's rule)")
        if self.print_radius is not None:
            object.__setattr__(self, "print_radius", v.positive(self.print_radius, "print_radius"))

    @classmethod
    def nominal(
        cls, machine: Machine, position_endstop: float = DEFAULT_POSITION_ENDSTOP, print_radius: float | None = None
    ) -> FirmwareConfig:
        """The configuration a nominal LinearDelta stands for: delta_radius R_a - r_e, angles 210, 330,
        90, arm_length L.

        Parameters
        ----------
        machine : Machine
            The nominal linear Delta.
        position_endstop : float or sequence of float, optional
            One value or three, mm (default the stock Klipper Kossel Plus value 295.6).
        print_radius : float or None, optional
            mm; default the workspace radius.

        Returns
        -------
        FirmwareConfig

        Raises
        ------
        ValueError
            Another machine than the linear Delta.

        Examples
        --------
        >>> import pkmsens
        >>> from pkmsens.firmware import FirmwareConfig
        >>> cfg = FirmwareConfig.nominal(pkmsens.LinearDelta())
        >>> round(cfg.delta_radius, 2), cfg.angles
        (134.4, (210.0, 330.0, 90.0))
        """
        _check_delta(machine)
        pr = float(machine.workspace_info["radius"]) if print_radius is None else print_radius
        return cls(
            delta_radius=float(machine.dimensions["R_a"] - machine.dimensions["r_e"]),
            angles=NOMINAL_ANGLES_DEG,
            arm_lengths=(float(machine.dimensions["L"]),) * 3,
            position_endstops=position_endstop,
            print_radius=pr,
        )

    @property
    def endstop_heights(self) -> tuple:
        """Carriage height at each endstop (mm): position_endstop + sqrt(arm_length^2 - delta_radius^2)
        (what Klipper's kinematics stores as the absolute endstop)."""
        return tuple(
            pe + math.sqrt(a * a - self.delta_radius**2) for pe, a in zip(self.position_endstops, self.arm_lengths)
        )

    def carriage_heights(self, points: npt.ArrayLike) -> np.ndarray:
        """Carriage heights of the towers for effector points in this configuration:
        z + sqrt(arm^2 - (x - x_t)^2 - (y - y_t)^2) (Klipper's calc_stable_position before the steps).

        Parameters
        ----------
        points : array_like
            Effector points (N, 3), mm.

        Returns
        -------
        ndarray
            (N, 3), mm.
        """
        P, _ = v.poses(points, "points")
        th = np.deg2rad(self.angles)
        tx, ty = self.delta_radius * np.cos(th), self.delta_radius * np.sin(th)
        a2 = np.square(self.arm_lengths)
        q = a2[None, :] - (P[:, :1] - tx[None, :]) ** 2 - (P[:, 1:2] - ty[None, :]) ** 2
        if np.any(q <= 0):
            raise ValueError("points out of the arms' reach")
        return P[:, 2:3] + np.sqrt(q)

    def values(self, machine: Machine) -> np.ndarray:
        """The 10 firmware parameter changes of this configuration against the nominal machine (delta
        radius mm, angles rad, arm lengths mm, and 0 for the endstops: the joint coordinate is this
        configuration's carriage height).

        Parameters
        ----------
        machine : Machine
            The nominal linear Delta.

        Returns
        -------
        ndarray
            (10,), in ``PARAMETERS`` order.
        """
        _check_delta(machine)
        R0 = float(machine.dimensions["R_a"] - machine.dimensions["r_e"])
        L = float(machine.dimensions["L"])
        x = np.zeros(10)
        x[0] = self.delta_radius - R0
        x[1:4] = np.deg2rad(np.array(self.angles) - np.array(NOMINAL_ANGLES_DEG))
        x[4:7] = np.array(self.arm_lengths) - L
        return x

    def believed_machine(self, machine: Machine):
        """The machine this configuration's firmware believes in: its inverse kinematics are this
        configuration's carriage heights.

        Parameters
        ----------
        machine : Machine
            The nominal linear Delta.

        Returns
        -------
        RealMachine
        """
        return machine.with_errors(FirmwareModel(machine).errors(self.values(machine)))

    def klipper(self) -> dict:
        """The values in Klipper's names.

        Returns
        -------
        dict
            {section: {option: value}}: the lines to paste into printer.cfg (mm, degrees).
        """
        out = {"printer": {"delta_radius": self.delta_radius}}
        for i, t in enumerate(TOWERS):
            out[t] = {
                "angle": self.angles[i],
                "arm_length": self.arm_lengths[i],
                "position_endstop": self.position_endstops[i],
            }
        return out

    def klipper_config(self, digits: int = 4) -> str:
        """Klipper config lines: [printer] delta_radius, [stepper_a|b|c] angle, arm_length,
        position_endstop (absolute values to paste).

        Parameters
        ----------
        digits : int, optional
            Decimals of the values.

        Returns
        -------
        str
        """
        lines = []
        for section, opts in self.klipper().items():
            lines.append(f"[{section}]")
            lines.extend(f"{k}: {val:.{digits}f}" for k, val in opts.items())
            lines.append("")
        return "\n".join(lines)

    def marlin(self) -> str:
        """Marlin G-code (save with M500): ``M665 L R H X Y Z A B C`` and ``M666 X Y Z``.

        Notes
        -----
        Marlin (delta.cpp recalc_delta_settings, M665.cpp, M666.cpp, homeaxis in motion.cpp): tower i
        at angle 210 + X, 330 + Y, 90 + Z (degrees, counter-clockwise: the trims are Klipper's angle
        minus the nominal angle); rod length L + A, L + B, L + C; carriage height at home
        delta_height + sqrt(rod^2 - R^2) after each tower homed and backed off by its M666 adjustment
        (which must be <= 0): the belief H + sqrt(rod_i^2 - R^2) must equal the real carriage height,
        position_endstop_i + sqrt(rod_i^2 - R^2) + adj_i, so position_endstop_i = H - adj_i:
        H = min(position_endstop), adj_i = H - position_endstop_i. Marlin backs off a few extra steps
        common to all towers and, with a bed probe, takes its Z offset into H: check Z with a paper
        test after loading.

        Returns
        -------
        str
        """
        L = float(np.mean(self.arm_lengths))
        H = min(self.position_endstops)
        trim = [a - n for a, n in zip(self.angles, NOMINAL_ANGLES_DEG)]
        rod = [a - L for a in self.arm_lengths]
        adj = [H - pe for pe in self.position_endstops]
        return (
            f"M665 L{L:.4f} R{self.delta_radius:.4f} H{H:.4f} X{trim[0]:.4f} Y{trim[1]:.4f} Z{trim[2]:.4f} "
            f"A{rod[0]:.4f} B{rod[1]:.4f} C{rod[2]:.4f}\nM666 X{adj[0]:.4f} Y{adj[1]:.4f} Z{adj[2]:.4f}"
        )

    def reprap(self) -> str:
        """RepRapFirmware G-code (config.g or config-override.g): ``M665 L R H B X Y Z`` and
        ``M666 X Y Z A B``.

        Notes
        -----
        RepRapFirmware (LinearDeltaKinematics.cpp, Recalc and Configure): tower A at angle 210 + X, B
        at 330 + Y, C at 90 + Z (degrees, counter-clockwise); one diagonal per tower (``L a:b:c``);
        carriage height at the endstop homedHeight + sqrt(L_i^2 - R^2) + endstop adjustment (M666,
        added), so position_endstop_i = H + adj_i with H their mean (RRF normalises the adjustments to
        mean 0); no bed tilt (A0 B0: percent).

        Returns
        -------
        str
        """
        H = float(np.mean(self.position_endstops))
        adj = [pe - H for pe in self.position_endstops]
        trim = [a - n for a, n in zip(self.angles, NOMINAL_ANGLES_DEG)]
        arms = ":".join(f"{a:.4f}" for a in self.arm_lengths)
        b = f" B{self.print_radius:.1f}" if self.print_radius is not None else ""
        return (
            f"M665 L{arms} R{self.delta_radius:.4f} H{H:.4f}{b} X{trim[0]:.4f} Y{trim[1]:.4f} Z{trim[2]:.4f}\n"
            f"M666 X{adj[0]:.4f} Y{adj[1]:.4f} Z{adj[2]:.4f} A0.00 B0.00"
        )


def _current(machine, current) -> FirmwareConfig:
    if current is None:
        return FirmwareConfig.nominal(machine)
    if not isinstance(current, FirmwareConfig):
        raise TypeError(f"current must be a pkmsens.firmware.FirmwareConfig or None, got {type(current).__name__}")
    return current


def _new_config(machine, x, current: FirmwareConfig) -> FirmwareConfig:
    """Absolute values for the fitted parameters x (changes against the nominal machine; drho against
    the current configuration's carriage heights)."""
    L = float(machine.dimensions["L"])
    R0 = float(machine.dimensions["R_a"] - machine.dimensions["r_e"])
    R = R0 + float(x[0])
    arms = tuple(L + float(x[4 + i]) for i in range(3))
    angles = tuple(NOMINAL_ANGLES_DEG[i] + float(np.rad2deg(x[1 + i])) for i in range(3))
    heights = current.endstop_heights
    pe = tuple(heights[i] + float(x[7 + i]) - math.sqrt(arms[i] ** 2 - R * R) for i in range(3))
    return FirmwareConfig(R, angles, arms, pe, current.print_radius)


@dataclass
class FirmwareFit:
    """Firmware parameters and what they leave.

    values: the 10 parameter changes against the nominal machine (delta_radius mm, angles rad,
    arm lengths mm, endstops drho mm: the real carriage above the current configuration's belief);
    klipper: {section: {option: value}} in Klipper's names and units (absolute position_endstop and
    position_endstop_change = new - current position_endstop); machine: the machine the firmware
    believes in (nominal with the firmware's errors); free: the parameters that were fitted;
    residual_rms / residual_max: 3-D position error (mm) over the bed at the given heights after the
    firmware's compensation of the reference machine (None if no reference); residual_map:
    (points (N, 3), errors (N, 3)); iterations; rms (of the weighted fit residuals); config: the
    absolute values (FirmwareConfig: klipper_config(), marlin(), reprap()); current: the
    configuration the measurements were taken with; method; converged; residual_shape_rms: the
    residual's shape error (shape_error: without the translation and rotation about z a print
    cannot see)."""

    values: dict
    klipper: dict
    machine: object
    free: tuple
    residual_rms: float | None
    residual_max: float | None
    residual_map: tuple | None
    iterations: int
    rms: float
    config: FirmwareConfig | None = None
    current: FirmwareConfig | None = None
    method: str = "workspace"
    converged: bool = True
    residual_shape_rms: float | None = None

    def klipper_config(self) -> str:
        """The parameters as Klipper config lines (absolute values to paste).

        Returns
        -------
        str
        """
        return self.config.klipper_config()

    def marlin(self) -> str:
        """Marlin M665/M666 lines (see ``FirmwareConfig.marlin``).

        Returns
        -------
        str
        """
        return self.config.marlin()

    def reprap(self) -> str:
        """RepRapFirmware M665/M666 lines (see ``FirmwareConfig.reprap``).

        Returns
        -------
        str
        """
        return self.config.reprap()


def _klipper(machine, x, current=None) -> dict:
    cur = _current(machine, current)
    new = _new_config(machine, x, cur)
    out = new.klipper()
    for i, t in enumerate(TOWERS):
        out[t]["position_endstop_change"] = new.position_endstops[i] - cur.position_endstops[i]
    return out


def bed_points(
    machine: Machine, heights: Sequence[float] = (0.0, 60.0), n: int = 9, radius: float | None = None
) -> np.ndarray:
    """Commanded points over the bed: a square grid of n x n clipped to the bed disc, at each height.

    Parameters
    ----------
    machine : Machine
        The machine (its workspace radius is the default radius).
    heights : sequence of float, optional
        mm.
    n : int, optional
        Grid points per side.
    radius : float or None, optional
        The disc's radius, mm.

    Returns
    -------
    ndarray
        (M, 3) points, mm.

    Examples
    --------
    >>> import pkmsens
    >>> from pkmsens import firmware
    >>> firmware.bed_points(pkmsens.LinearDelta(), heights=(0.0,), n=3).shape
    (5, 3)
    """
    r = float(machine.workspace_info["radius"]) if radius is None else v.positive(radius, "radius")
    g = np.linspace(-r, r, n)
    X, Y = np.meshgrid(g, g, indexing="ij")
    keep = X**2 + Y**2 <= r**2 * (1 + 1e-12)
    return np.vstack([np.column_stack([X[keep], Y[keep], np.full(keep.sum(), float(z))]) for z in heights])


def position_error_map(
    reference: Machine | RealMachine, model: Machine | RealMachine, points: npt.ArrayLike
) -> np.ndarray:
    """3-D position errors of the real machine ``reference`` when commanded by a controller that
    believes in ``model``: reference.FK(model.IK(p)) - p.

    Parameters
    ----------
    reference : Machine or RealMachine
        The machine that moves.
    model : Machine or RealMachine
        The machine the controller believes in.
    points : array_like
        The requested points (N, 3), mm.

    Returns
    -------
    ndarray
        (N, 3) errors, mm.
    """
    return reference.forward_kinematics(model.inverse_kinematics(points)) - points


def shape_error(points: npt.ArrayLike, errors: npt.ArrayLike) -> dict:
    """What a print sees of a 3-D error map: the error after removing the best translation and
    rotation about z (least squares; a print is free to sit anywhere on the bed at any angle).

    Parameters
    ----------
    points : array_like
        (N, 3) points, mm.
    errors : array_like
        (N, 3) errors at them, mm.

    Returns
    -------
    dict
        ``shape_rms`` (mm), ``absolute_rms`` (mm, without removing them), the removed
        ``translation`` (3,) mm and ``rotation_z`` (rad).
    """
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    E = np.asarray(errors, dtype=float).reshape(-1, 3)
    if P.shape != E.shape or not len(P):
        raise ValueError("points and errors must be (N, 3) arrays of the same shape")
    # Where the points really went, q = p + error; the best rotation about z and translation taking
    # p onto q (2-D Procrustes in x, y; the mean in z).
    Q = P + E
    pc = P[:, :2] - P[:, :2].mean(axis=0)
    qc = Q[:, :2] - Q[:, :2].mean(axis=0)
    phi = math.atan2(float(np.sum(pc[:, 0] * qc[:, 1] - pc[:, 1] * qc[:, 0])), float(np.sum(pc * qc)))
    c, s_ = math.cos(phi), math.sin(phi)
    rot = np.column_stack([c * P[:, 0] - s_ * P[:, 1], s_ * P[:, 0] + c * P[:, 1], P[:, 2]])
    t = (Q - rot).mean(axis=0)
    left = Q - rot - t
    sol = np.r_[t, phi]
    return {
        "shape_rms": float(np.sqrt(np.mean(np.sum(left**2, axis=1)))),
        "absolute_rms": float(np.sqrt(np.mean(np.sum(E**2, axis=1)))),
        "translation": sol[:3].copy(),
        "rotation_z": float(sol[3]),
    }


def _finish(
    machine, model, q, free, reference, heights, n, iterations, rms, current=None, method="workspace", converged=True
) -> FirmwareFit:
    x = model.full(q)
    cur = _current(machine, current)
    fw_machine = machine.with_errors(model.errors(q))
    res_rms = res_max = res_map = res_shape = None
    if reference is not None:
        pts = bed_points(machine, heights, n)
        err = position_error_map(reference, fw_machine, pts)
        d = np.linalg.norm(err, axis=1)
        res_rms, res_max, res_map = float(np.sqrt(np.mean(d**2))), float(d.max()), (pts, err)
        res_shape = shape_error(pts, err)["shape_rms"]
    return FirmwareFit(
        values=dict(zip(PARAMETERS, map(float, x))),
        klipper=_klipper(machine, x, cur),
        machine=fw_machine,
        free=tuple(PARAMETERS[i] for i in free),
        residual_rms=res_rms,
        residual_max=res_max,
        residual_map=res_map,
        iterations=iterations,
        rms=rms,
        config=_new_config(machine, x, cur),
        current=cur,
        method=method,
        converged=bool(converged),
        residual_shape_rms=res_shape,
    )


def predictions(calibrated: RealMachine, measurements: Measurements):
    """The measurements ``calibrated`` predicts at the same commanded points, with the same sigmas
    (noise-free values of the same kinds).

    Parameters
    ----------
    calibrated : RealMachine
        The machine that predicts.
    measurements : Measurements
        Where and what was measured.

    Returns
    -------
    Measurements
    """
    data = _check_measurements(measurements)
    kind, rho, rho_b, value, sigma, sigma_angle = data._arrays()
    r, _ = _core.calibration_residuals(
        calibrated._core, kind, rho, rho_b, value, sigma, sigma_angle, np.zeros(9), False
    )
    new = np.array(value, copy=True)
    row = 0
    for k in range(len(kind)):
        name = KINDS[kind[k]]
        q = ROWS[name]
        scale = np.full(q, sigma[k])
        if name == "pose":
            scale[3:] = sigma_angle[k]
        new[k, :q] = value[k, :q] + r[row : row + q] * scale
        row += q
    if np.any(new[kind == KINDS.index("distance"), 0] < 0):
        raise ValueError("predicted distances are negative")
    return Measurements(kind, rho, rho_b, new, sigma, sigma_angle)


def data_rms(model: Machine | RealMachine, measurements: Measurements) -> float:
    """How well a machine explains measurements: the RMS of the weighted residuals
    (model - measured) / sigma.

    Parameters
    ----------
    model : Machine or RealMachine
        The machine (a nominal Machine: zero errors).
    measurements : Measurements
        The data.

    Returns
    -------
    float
        In units of sigma.
    """
    data = _check_measurements(measurements)
    real = model if isinstance(model, RealMachine) else model.with_errors(np.zeros(60))
    r, _ = _core.calibration_residuals(real._core, *data._arrays(), np.zeros(9), False)
    return float(np.sqrt(np.mean(r**2)))


def _default_n(data) -> int:
    return 9 if set(data.kinds) & {"distance", "position", "pose"} else 6


def project(
    calibrated: RealMachine,
    heights: Sequence[float] = (0.0, 60.0),
    n: int = 9,
    grid: int = 7,
    measurements: Measurements | None = None,
    method: str | None = None,
    current: FirmwareConfig | None = None,
    radius: float | None = None,
    shape_heights: Sequence[float] = (0.0, 30.0, 60.0),
) -> FirmwareFit:
    """The firmware values of a calibrated machine.

    method "workspace" (the default without measurements): the 10 firmware parameters whose
    machine best reproduces the positions of ``calibrated`` over the workspace (least squares over
    a grid of commanded points); this depends on what the data cannot see. With measurements (the
    data it was calibrated from): "predictions" fits the firmware parameters (9 with distances,
    else 6) to the calibrated machine's predictions of the measurements, so two calibrated machines
    with the same predictions give the same values; "min-norm" removes from the calibrated errors
    their component in the null space of the data's identification Jacobian (scaled parameters, at
    zero error) and projects the rest over the workspace; "shape" minimises the shape error over
    the bed (``shape_error``).

    Parameters
    ----------
    calibrated : RealMachine
        The calibrated machine (``fit.machine``).
    heights : sequence of float, optional
        Heights (mm) of the residual error map over the bed.
    n : int, optional
        Grid points per side of that map.
    grid : int, optional
        Grid points per axis of the workspace fit.
    measurements : Measurements or None, optional
        The data the machine was calibrated from.
    method : str or None, optional
        One of ``METHODS``; default "workspace" without measurements, else ``DEFAULT_METHOD``.
    current : FirmwareConfig or None, optional
        The configuration the measurements were taken with (absolute values; default
        ``FirmwareConfig.nominal(machine)``).
    radius : float or None, optional
        The bed radius of the maps, mm.
    shape_heights : sequence of float, optional
        Heights (mm) of the method "shape".

    Returns
    -------
    FirmwareFit
        values, klipper, config (absolute values), residual_rms / residual_max / residual_map
        (the 3-D error over the bed of ``calibrated`` commanded by the firmware values: what the
        firmware cannot represent).

    Raises
    ------
    ValueError
        Another machine than the linear Delta, an unknown method, or a method that needs
        measurements without them.
    """
    if not isinstance(calibrated, RealMachine):
        raise TypeError(
            f"calibrated must be a RealMachine (m.with_errors(e) or fit.machine), got {type(calibrated).__name__}"
        )
    machine = calibrated.nominal
    _check_delta(machine)
    if method is None:
        method = "workspace" if measurements is None else "predictions"
    v.choice(method, "method", METHODS)
    if method != "workspace" and measurements is None:
        raise ValueError(f"method {method!r} needs the measurements the machine was calibrated from")
    if method == "predictions":
        pred = predictions(calibrated, measurements)
        out = fit(machine, pred, n=_default_n(pred), reference=calibrated, heights=heights, grid=n, current=current)
        out.method = "predictions"
        return out
    if method == "data":
        out = fit(
            machine,
            measurements,
            n=_default_n(measurements),
            reference=calibrated,
            heights=heights,
            grid=n,
            current=current,
        )
        out.method = "data"
        return out
    if method in ("min-norm", "shape"):
        ident = machine.identifiability(measurements)
        scale = _scale(machine)[:60]
        N = ident._null_space[:60] / scale[:, None]
        Q, _ = np.linalg.qr(N)
        es = calibrated.errors / scale
        e_min = (es - Q @ (Q.T @ es)) * scale
        calibrated_min = RealMachine(machine, e_min)
    else:
        calibrated_min = calibrated
    cur = _current(machine, current)
    grid = v.integer(grid, "grid", minimum=3)
    if method == "shape":
        # What a print sees: the bed volume (radius, heights), free of the translation in x, y and
        # the rotation about z that neither the data nor a print can see.
        r_print = SHAPE_RADIUS_FRACTION * float(machine.workspace_info["radius"]) if radius is None else radius
        pts = bed_points(machine, shape_heights, grid, radius=r_print)
        # Free only where the data cannot see them either (heights and distances; a position
        # instrument sees the translation and rotation).
        sees_frame = bool(set(_check_measurements(measurements).kinds) & {"position", "pose"})
        ncols = np.array([], dtype=int) if sees_frame else np.array([60, 61, 65])
    else:
        pts = machine.calibration_grid(grid)
        ncols = np.array([], dtype=int)
    rho = machine.inverse_kinematics(pts)
    data = calibrated_min.measure("position", rho, sigma=1.0)
    if len(ncols):
        # With the rotation about z free, tower c's angle stays the current one (the frame's
        # reference, as in the firmwares' own calibration).
        free = SUBSETS[9]
        base = cur.values(machine)
        model = FirmwareModel(machine, free, base=base)
        scale = np.array([1.0 / machine.dimensions["L"] if i in (1, 2, 3) else 1.0 for i in free])
        q0 = base[list(free)]
    else:
        free = SUBSETS[10]
        model = FirmwareModel(machine, free)
        scale = np.where(np.isin(np.arange(10), (1, 2, 3)), 1.0 / machine.dimensions["L"], 1.0)
        q0 = np.zeros(10)
    q, _, r, _, _, conv, it = _solve(machine, data, model, ncols, q0, None, scale)
    return _finish(
        machine, model, q, free, calibrated, heights, n, it, float(np.sqrt(np.mean(r**2))), cur, method, conv
    )


def klipper_weights(measurements: Measurements):
    """The measurements with Klipper's DELTA_ANALYZE weighting instead of their sigmas: Klipper
    minimises z_weight * sum(height errors^2) + sum(distance errors^2) with z_weight =
    len(distances) / (0.5 * len(heights)) (1 without distances): heights get sigma
    1 / sqrt(z_weight) mm, distances 1 mm.

    Parameters
    ----------
    measurements : Measurements
        Heights and distances.

    Returns
    -------
    Measurements
    """
    data = _check_measurements(measurements)
    kind = data.kind
    h = kind == KINDS.index("height")
    dd = kind == KINDS.index("distance")
    if np.any(~(h | dd)):
        raise ValueError("Klipper's weighting is for height and distance measurements only")
    zw = dd.sum() / (0.5 * h.sum()) if dd.any() and h.any() else 1.0
    sigma = np.where(h, 1.0 / math.sqrt(zw), 1.0)
    return Measurements(kind, data.rho, data.rho_b, data.value, sigma, data.sigma_angle)


def fit(
    machine: Machine,
    measurements: Measurements,
    n: int = 9,
    reference: Machine | RealMachine | None = None,
    heights: Sequence[float] = (0.0, 60.0),
    grid: int = 9,
    current: FirmwareConfig | None = None,
    weights: str | None = None,
) -> FirmwareFit:
    """Firmware-style calibration: fit 6 (delta radius, angles of towers a and b, three endstops) or
    9 (plus three arm lengths) firmware parameters to the measurements as the firmwares do
    (Gauss-Newton on the exact model restricted to those parameters), starting from the current
    configuration (so the result is never worse than it on the weighted data).

    Parameters
    ----------
    machine : Machine
        The nominal linear Delta.
    measurements : Measurements
        Heights (and distances).
    n : {6, 9, 10}, optional
        The number of parameters (``SUBSETS``).
    reference : Machine, RealMachine or None, optional
        The true machine (simulations), for the residual error map over the bed.
    heights : sequence of float, optional
        Heights (mm) of that map.
    grid : int, optional
        Its grid points per side.
    current : FirmwareConfig or None, optional
        The configuration the measurements were taken with (absolute values; default
        ``FirmwareConfig.nominal(machine)``).
    weights : {None, "klipper"}, optional
        None: 1 / sigma; "klipper": Klipper's DELTA_ANALYZE weighting (``klipper_weights``).

    Returns
    -------
    FirmwareFit

    Raises
    ------
    ValueError
        Another machine, an unknown n or weights.
    """
    _check_delta(machine)
    data = _check_measurements(measurements)
    if n not in (6, 9):
        raise ValueError(f"n must be 6 or 9 (firmware parameter sets), got {n!r}")
    if weights is not None:
        v.choice(weights, "weights", ("klipper",))
    if weights == "klipper":
        data = klipper_weights(data)
    cur = _current(machine, current)
    free = SUBSETS[n]
    x0 = cur.values(machine) if current is not None else None
    model = FirmwareModel(machine, free, base=x0)
    scale = np.array([1.0 / machine.dimensions["L"] if i in (1, 2, 3) else 1.0 for i in free])
    if data.rows < len(free):
        raise ValueError(f"measurements: {data.rows} rows for {len(free)} firmware parameters")
    q0 = np.zeros(len(free)) if x0 is None else x0[list(free)]
    q, _, r, _, _, conv, it = _solve(machine, data, model, np.array([], dtype=int), q0, None, scale)
    return _finish(
        machine,
        model,
        q,
        free,
        reference,
        heights,
        grid,
        it,
        float(np.sqrt(np.mean(r[: data.rows] ** 2))),
        cur,
        "data",
        conv,
    )


def recommend(
    calibration: CalibrationFit, method: str | None = None, current: FirmwareConfig | None = None, **options: Any
) -> FirmwareFit:
    """The firmware values to paste for a CalibrationFit: ``project(fit.machine,
    measurements=fit.measurements, method=...)``, never worse than the current configuration on
    the measured data: if they would be (weighted RMS of the residuals), the firmware fit of the
    data (which starts from the current configuration and only descends) is returned instead,
    with a warning.

    Parameters
    ----------
    calibration : CalibrationFit
        The result of ``m.identify``.
    method : str or None, optional
        One of ``METHODS`` (default ``DEFAULT_METHOD``).
    current : FirmwareConfig or None, optional
        The configuration the measurements were taken with.
    **options : Any
        Further arguments of ``project``.

    Returns
    -------
    FirmwareFit

    Warns
    -----
    CalibrationWarning
        The values of the method would explain the data worse than the current configuration.
    """

    method = DEFAULT_METHOD if method is None else method
    data = calibration.measurements
    out = project(calibration.machine, measurements=data, method=method, current=current, **options)
    if method == "workspace":
        return out
    cur = _current(calibration.machine.nominal, current)
    before = data_rms(cur.believed_machine(calibration.machine.nominal), data)
    if data_rms(out.machine, data) > before:
        warnings.warn(
            f"firmware values by {method!r} explain the measurements worse than the current configuration "
            f"({data_rms(out.machine, data):.4g} against {before:.4g} sigma RMS); using the firmware fit of the "
            "data instead",
            CalibrationWarning,
            stacklevel=2,
        )
        out = project(calibration.machine, measurements=data, method="data", current=current, **options)
    return out


def bed_error_maps(
    calibration: CalibrationFit,
    reference: Machine | RealMachine | None = None,
    firmware_fit: FirmwareFit | None = None,
    current: FirmwareConfig | None = None,
    z: float = 0.0,
    radius: float = 80.0,
    n: int = 41,
) -> dict:
    """The bed error maps (3-D error, mm) of a printer before calibration (the current
    configuration), with the firmware values, and with full compensation by the calibrated model
    (the Klipper module), on an n x n grid clipped to the disc of ``radius`` at height z.

    Parameters
    ----------
    calibration : CalibrationFit
        The calibration.
    reference : Machine, RealMachine or None, optional
        The true machine the errors are taken against (simulations); default the calibrated
        machine itself (then the compensated map is zero by construction and the others are the
        model's prediction).
    firmware_fit : FirmwareFit or None, optional
        Default ``calibration.firmware(current=current)``.
    current : FirmwareConfig or None, optional
        The configuration the measurements were taken with.
    z : float, optional
        Height of the maps, mm.
    radius : float, optional
        Radius of the disc, mm.
    n : int, optional
        Grid points per side.

    Returns
    -------
    dict
        {"points": (N, 3), "x", "y" (n,), "mask" (n, n), "before", "firmware", "module": (N, 3)
        errors (mm), "shape": {name: shape_error dict}}.
    """
    cal = calibration.machine
    ref = cal if reference is None else reference
    if not isinstance(ref, RealMachine):
        raise TypeError("reference must be a RealMachine (the true machine) or None")
    machine = cal.nominal
    _check_delta(machine)
    n = v.integer(n, "n", minimum=3)
    radius = v.positive(radius, "radius")
    fw = calibration.firmware(current=current) if firmware_fit is None else firmware_fit
    cur = _current(machine, current if current is not None else fw.current)
    g = np.linspace(-radius, radius, n)
    X, Y = np.meshgrid(g, g, indexing="ij")
    mask = X**2 + Y**2 <= radius**2 * (1 + 1e-12)
    pts = np.column_stack([X[mask], Y[mask], np.full(mask.sum(), float(z))])
    maps = {
        "before": position_error_map(ref, cur.believed_machine(machine), pts),
        "firmware": position_error_map(ref, fw.machine, pts),
        "module": position_error_map(ref, cal, pts),
    }
    out = {"points": pts, "x": g, "y": g, "mask": mask, "z": float(z)}
    out.update(maps)
    out["shape"] = {k: shape_error(pts, e) for k, e in maps.items()}
    return out


def plot_bed_error_maps(maps: dict, path: str | os.PathLike[str] | None = None, component: str = "z"):
    """Three panels (before, firmware values, full compensation) of a ``bed_error_maps`` result: the
    z error or the 3-D error norm, in mm, on one colour scale. Needs matplotlib
    (``pip install "pkmsens[report]"``).

    Parameters
    ----------
    maps : dict
        A ``bed_error_maps`` result.
    path : str, os.PathLike or None, optional
        Write a PNG there.
    component : {"z", "norm"}, optional
        What is drawn.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ImportError
        matplotlib is not installed.
    ValueError
        An unknown component.
    """
    matplotlib = _require("matplotlib", "report", "plot_bed_error_maps")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    v.choice(component, "component", ("z", "norm"))
    mask = maps["mask"]
    titles = {"before": "before (current config)", "firmware": "firmware values", "module": "full compensation"}
    grids = {}
    for k in titles:
        e = maps[k]
        val = e[:, 2] if component == "z" else np.linalg.norm(e, axis=1)
        grid = np.full(mask.shape, np.nan)
        grid[mask] = val
        grids[k] = grid
    lim = max(float(np.nanmax(np.abs(g))) for g in grids.values()) or 1e-6
    fig, axes = plt.subplots(1, 3, figsize=(12, 4), constrained_layout=True)
    extent = (maps["x"][0], maps["x"][-1], maps["y"][0], maps["y"][-1])
    for ax, (k, title) in zip(axes, titles.items()):
        im = ax.imshow(
            grids[k].T,
            origin="lower",
            extent=extent,
            cmap="RdBu_r" if component == "z" else "viridis",
            vmin=-lim if component == "z" else 0.0,
            vmax=lim,
        )
        s = maps["shape"][k]["shape_rms"]
        ax.set_title(f"{title}\nshape RMS {s:.3f} mm")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
    fig.colorbar(im, ax=axes, label=("z error" if component == "z" else "3-D error") + f" (mm) at z = {maps['z']:g} mm")
    if path is not None:
        folder = os.path.dirname(os.path.abspath(os.fspath(path)))
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".png")
        os.close(fd)
        try:
            fig.savefig(tmp, dpi=110)
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
    return fig
