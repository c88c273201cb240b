"""Delta-printer firmware parameters of the linear Delta (docs/math.md#firmware).

The firmwares (Klipper, RepRapFirmware) model a linear Delta with 10 parameters: the delta
radius, three tower angles, three arm lengths and three endstop positions. In pkmsens' exact
model they are raw errors: delta radius change dR and tower angle change beta_i move the
carriage-joint line of tower i to (R0 + dR) (cos beta_i y_i + sin beta_i z_i) (R0 = R_a - r_e, the
firmware's delta_radius), i.e. day_i = (R0 + dR) cos beta_i - R0, daz_i = (R0 + dR) sin beta_i; an arm
length change is dL1_i = dL2_i; an endstop change is drho_i (the real carriage sits drho_i above
where the firmware believes).

* ``project(calibrated)``: the 10 firmware parameters that best reproduce a calibrated machine's
  positions over the workspace, and the residual error the firmware cannot represent;
* ``fit(machine, measurements, n=6 | 9)``: the firmware-style calibration of the same data (6:
  radius, two tower angles (tower c is the frame's reference), three endstops; 9: plus three arm
  lengths).
Klipper's names and units: ``[printer] delta_radius`` (mm), ``[stepper_a|b|c] angle`` (degrees),
``arm_length`` (mm), ``position_endstop`` (mm; reported as the change to add)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _core
from . import _validate as v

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


def _raw_index(label: str) -> int:
    return list(_core.RAW_PARAMETERS).index(label)


def _check_delta(machine):
    if machine.name != "linear_delta":
        raise ValueError(f"firmware parameters exist for the linear Delta only, not for {machine.name!r}")


class FirmwareModel:
    """Raw errors (60) as a function of the free firmware parameters q (mm, rad for angles)."""

    def __init__(self, machine, free=tuple(range(10))):
        _check_delta(machine)
        self.R0 = float(machine.dimensions["R_a"] - machine.dimensions["r_e"])
        self.free = np.asarray(free, dtype=int)
        self.iday = [_raw_index(f"day{i + 1}") for i in range(3)]
        self.idaz = [_raw_index(f"daz{i + 1}") for i in range(3)]
        self.idL = [(_raw_index(f"dL1{i + 1}"), _raw_index(f"dL2{i + 1}")) for i in range(3)]
        self.idrho = [_raw_index(f"drho{i + 1}") for i in range(3)]

    def full(self, q) -> np.ndarray:
        x = np.zeros(10)
        x[self.free] = q
        return x

    def errors(self, q) -> np.ndarray:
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

    def jacobian(self, q) -> np.ndarray:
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


@dataclass
class FirmwareFit:
    """Firmware parameters and what they leave.

    values: the 10 parameter changes (delta_radius mm, angles rad, arm lengths mm, endstops mm);
    klipper: {section: {option: value}} in Klipper's names and units; machine: the machine the
    firmware believes in (nominal with the firmware's errors); free: the parameters that were
    fitted; residual_rms / residual_max: 3-D position error (mm) over the bed at the given heights
    after the firmware's compensation of the reference machine (None if no reference);
    residual_map: (points (N, 3), errors (N, 3)); iterations; rms (of the weighted fit residuals)."""

    values: dict
    klipper: dict
    machine: object
    free: tuple
    residual_rms: float | None
    residual_max: float | None
    residual_map: tuple | None
    iterations: int
    rms: float

    def klipper_config(self) -> str:
        """The parameters as Klipper config lines (position_endstop as a change to add)."""
        lines = []
        for section, opts in self.klipper.items():
            lines.append(f"[{section}]")
            lines.extend(f"{k}: {val:.4f}" for k, val in opts.items())
            lines.append("")
        return "\n".join(lines)


def _klipper(machine, x) -> dict:
    L = float(machine.dimensions["L"])
    R0 = float(machine.dimensions["R_a"] - machine.dimensions["r_e"])
    out = {"printer": {"delta_radius": R0 + x[0]}}
    for i, t in enumerate(TOWERS):
        out[t] = {
            "angle": NOMINAL_ANGLES_DEG[i] + np.rad2deg(x[1 + i]),
            "arm_length": L + x[4 + i],
            "position_endstop_change": x[7 + i],
        }
    return out


def bed_points(machine, heights=(0.0, 60.0), n: int = 9) -> np.ndarray:
    """A square grid of n x n clipped to the bed disc (the workspace radius) at each height (mm)."""
    r = float(machine.workspace_info["radius"])
    g = np.linspace(-r, r, n)
    X, Y = np.meshgrid(g, g, indexing="ij")
    keep = X**2 + Y**2 <= r**2 * (1 + 1e-12)
    return np.vstack([np.column_stack([X[keep], Y[keep], np.full(keep.sum(), float(z))]) for z in heights])


def position_error_map(reference, model, points) -> np.ndarray:
    """3-D position errors (N, 3) of the real machine ``reference`` when commanded by a controller
    that believes in ``model`` (a RealMachine, or a nominal Machine): reference.FK(model.IK(p)) - p."""
    return reference.forward_kinematics(model.inverse_kinematics(points)) - points


def _finish(machine, model, q, free, reference, heights, n, iterations, rms) -> FirmwareFit:
    x = model.full(q)
    fw_machine = machine.with_errors(model.errors(q))
    res_rms = res_max = res_map = None
    if reference is not None:
        pts = bed_points(machine, heights, n)
        err = position_error_map(reference, fw_machine, pts)
        d = np.linalg.norm(err, axis=1)
        res_rms, res_max, res_map = float(np.sqrt(np.mean(d**2))), float(d.max()), (pts, err)
    return FirmwareFit(
        values=dict(zip(PARAMETERS, map(float, x))),
        klipper=_klipper(machine, x),
        machine=fw_machine,
        free=tuple(PARAMETERS[i] for i in free),
        residual_rms=res_rms,
        residual_max=res_max,
        residual_map=res_map,
        iterations=iterations,
        rms=rms,
    )


def project(calibrated, heights=(0.0, 60.0), n: int = 9, grid: int = 7) -> FirmwareFit:
    """The 10 firmware parameters whose machine best reproduces the positions of ``calibrated``
    (a RealMachine, e.g. ``fit.machine``) over the workspace (least squares over a grid of
    commanded points), and the residual 3-D error map over the bed at ``heights`` (mm) that the
    firmware cannot represent (tower tilts, effector and joint errors)."""
    from ._calibration import solve
    from ._real_machine import RealMachine

    if not isinstance(calibrated, RealMachine):
        raise TypeError(
            f"calibrated must be a RealMachine (m.with_errors(e) or fit.machine), got {type(calibrated).__name__}"
        )
    machine = calibrated.nominal
    _check_delta(machine)
    grid = v.integer(grid, "grid", minimum=3)
    pts = machine.calibration_grid(grid)
    rho = machine.inverse_kinematics(pts)
    data = calibrated.measure("position", rho, sigma=1.0)
    model = FirmwareModel(machine, SUBSETS[10])
    scale = np.where(np.isin(np.arange(10), (1, 2, 3)), 1.0 / machine.dimensions["L"], 1.0)
    q, _, r, _, _, _, it = solve(machine, data, model, np.array([], dtype=int), np.zeros(10), None, scale)
    return _finish(machine, model, q, SUBSETS[10], calibrated, heights, n, it, float(np.sqrt(np.mean(r**2))))


def fit(machine, measurements, n: int = 9, reference=None, heights=(0.0, 60.0), grid: int = 9) -> FirmwareFit:
    """Firmware-style calibration: fit the n = 6 (delta radius, angles of towers a and b,
    three endstops) or n = 9 (plus three arm lengths) firmware parameters to the measurements,
    as the firmwares do (Gauss-Newton on the exact model restricted to those parameters).
    reference: the true machine (simulations) for the residual error map over the bed."""
    from ._calibration import _check_measurements, solve

    _check_delta(machine)
    data = _check_measurements(measurements)
    if n not in (6, 9):
        raise ValueError(f"n must be 6 or 9 (firmware parameter sets), got {n!r}")
    free = SUBSETS[n]
    model = FirmwareModel(machine, free)
    scale = np.array([1.0 / machine.dimensions["L"] if i in (1, 2, 3) else 1.0 for i in free])
    if data.rows < len(free):
        raise ValueError(f"measurements: {data.rows} rows for {len(free)} firmware parameters")
    q, _, r, _, _, _, it = solve(machine, data, model, np.array([], dtype=int), np.zeros(len(free)), None, scale)
    return _finish(machine, model, q, free, reference, heights, grid, it, float(np.sqrt(np.mean(r[: data.rows] ** 2))))
