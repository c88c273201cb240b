"""Two calibration studies on simulated machines (docs/math.md#calibration), shared by the
report (``pkmsens calibration-study``), the notebook examples/calibration.ipynb and the bench.

* ``orthoglide_study``: an Orthoglide with errors at the paper's tolerances, position measurements
  at designed poses with 5 um noise: errors recovered, position error after compensation over C_u
  at the noise level, orientation error unchanged (a 3-DOF machine cannot compensate it).
* ``printer_study``: delta printers whose towers also lean, probed like a firmware does (heights at
  7, then 37 points) and then with the 12 distances of a printed calibration object: pkmsens'
  calibration (MAP with a prior) against the 6- and 9-parameter firmware-style fits, 3-D position
  error over the bed at z = 0 and 60 mm before and after."""

from __future__ import annotations

import numpy as np

from . import _calibration, _core, firmware
from . import _validate as v
from ._calibration import calibration_object, probe_points  # noqa: F401  (public here too)
from ._machine import LinearDelta, Orthoglide
from ._tolerance import Tolerances
from .measurements import Measurements
from .priors import delta_printer

RAW = tuple(_core.RAW_PARAMETERS)


def _rms(d) -> float:
    return float(np.sqrt(np.mean(np.asarray(d) ** 2)))


# ---- Orthoglide -----------------------------------------------------------------------------------
def orthoglide_study(seed: int = 0, k: int = 40, noise: float = 0.005, grid: int = 7, check_grid: int = 6) -> dict:
    """Simulated Orthoglide at the paper's tolerances (0.05 mm, 0.03 deg, normal, 3 sigma)."""
    m = Orthoglide()
    seed = v.seed(seed)
    rng = np.random.default_rng(seed)
    tol = Tolerances(length=0.05, angle=np.deg2rad(0.03))
    e = rng.normal(size=60) * tol.sigma
    real = m.with_errors(e)
    design = m.design_calibration(m.calibration_grid(grid), kind="position", k=k, criterion="D", sigma=noise)
    meas = real.measure("position", design.rho, noise=noise, seed=seed + 1)
    fit = m.identify(meas)
    fit_map = m.identify(meas, prior=tol)
    pts = m.calibration_grid(check_grid)
    before = real.forward_kinematics(m.inverse_kinematics(pts)) - pts
    rho_c = fit.machine.inverse_kinematics(pts)
    after = real.forward_kinematics(rho_c) - pts
    _, th_before = real.pose(m.inverse_kinematics(pts))
    _, th_after = real.pose(rho_c)
    return {
        "machine": m,
        "errors": e,
        "design": design,
        "measurements": meas,
        "fit": fit,
        "fit_map": fit_map,
        "points": pts,
        "position_before": np.linalg.norm(before, axis=1),
        "position_after": np.linalg.norm(after, axis=1),
        "orientation_before": np.linalg.norm(th_before, axis=1),
        "orientation_after": np.linalg.norm(th_after, axis=1),
        "noise": noise,
    }


# ---- delta printer ---------------------------------------------------------------------------------
def printer_tolerances(
    machine=None, lean_deg: float = 0.25, other_mm: float = 0.05, other_deg: float = 0.05, k_sigma: float = 2.0
) -> Tolerances:
    """Alias of ``pkmsens.priors.delta_printer`` (the prior of a hobby delta printer): 0.4 mm on
    the radius and tower position (day, daz), 0.5 mm on the endstops (drho), 0.3 mm on the arms
    (dL1, dL2), lean_deg on the tower directions (dthAy, dthAz); other_mm / other_deg on the rest.
    Normal with sigma = t / k_sigma."""
    return delta_printer(machine, lean_deg=lean_deg, other_mm=other_mm, other_deg=other_deg, k_sigma=k_sigma)


def printer_measurements(
    m, real, seed: int, noise: float = 0.01, rings: int = 3, distances: bool = True
) -> Measurements:
    """Heights at the probe points (commanded by the nominal firmware model) and the distances of
    a printed object (its points commanded by the nominal model, measured on the real print)."""
    probe = probe_points(rings)
    meas = real.measure("height", m.inverse_kinematics(probe), noise=noise, seed=seed)
    if distances:
        a, b = calibration_object()
        meas = meas + real.measure(
            "distance", m.inverse_kinematics(a), rho_b=m.inverse_kinematics(b), noise=noise, seed=seed + 1
        )
    return meas


def printer_study(
    printers: int = 10,
    seed: int = 0,
    noise: float = 0.01,
    heights=(0.0, 60.0),
    bed_grid: int = 9,
    lean_deg: float = 0.25,
) -> dict:
    """pkmsens' calibration with a prior against the firmware-style fits on simulated printers.

    For each printer: errors drawn from printer_tolerances(); measurements: 7 heights (a firmware's
    first pass), then 37 heights + 12 distances; fits: pkmsens MAP (prior = the tolerances),
    firmware 6 (7 heights) and 9 parameters (37 + 12); RMS 3-D position error over the bed at the
    heights (mm) when the printer is commanded by each model. Returns per-printer arrays and the
    ratio pkmsens / firmware-9 of the RMS errors (mean over printers, and the ratio of the means)."""
    m = LinearDelta()
    tol = printer_tolerances(m, lean_deg=lean_deg)
    seed = v.seed(seed)
    rng = np.random.default_rng(seed)
    pts = firmware.bed_points(m, heights, bed_grid)
    rows = []
    last = None
    for k in range(printers):
        e = rng.normal(size=60) * tol.sigma
        real = m.with_errors(e)
        meas7 = printer_measurements(m, real, seed + 100 * k, noise, rings=1, distances=False)
        meas = printer_measurements(m, real, seed + 100 * k + 50, noise, rings=3, distances=True)
        fw6 = firmware.fit(m, meas7, n=6, reference=real, heights=heights, grid=bed_grid)
        fw9 = firmware.fit(m, meas, n=9, reference=real, heights=heights, grid=bed_grid)
        ours = m.identify(meas, prior=tol)
        err_before = firmware.position_error_map(real, m, pts)
        err_ours = firmware.position_error_map(real, ours.machine, pts)
        rows.append(
            (
                _rms(np.linalg.norm(err_before, axis=1)),
                fw6.residual_rms,
                fw9.residual_rms,
                _rms(np.linalg.norm(err_ours, axis=1)),
            )
        )
        last = {
            "errors": e,
            "measurements": meas,
            "fw6": fw6,
            "fw9": fw9,
            "fit": ours,
            "points": pts,
            "before": err_before,
            "ours": err_ours,
            "projection": ours.firmware(heights=heights, n=bed_grid),
        }
    R = np.array(rows)
    return {
        "machine": m,
        "tolerances": tol,
        "rms_before": R[:, 0],
        "rms_fw6": R[:, 1],
        "rms_fw9": R[:, 2],
        "rms_ours": R[:, 3],
        "ratio_each": R[:, 3] / R[:, 2],
        "ratio": float(np.mean(R[:, 3]) / np.mean(R[:, 2])),
        "ratio_mean": float(np.mean(R[:, 3] / R[:, 2])),
        "last": last,
        "heights": tuple(heights),
        "noise": noise,
    }


# ---- firmware values and full compensation (issue 20 targets) ---------------------------------------
def klipper_measurements(m, real, seed: int, noise: float = 0.01) -> Measurements:
    """What a Klipper owner has: DELTA_CALIBRATE's 7 probe heights, DELTA_ANALYZE's 12 distances of
    the printed object and 37 more probe points (a bed mesh), commanded by the nominal model."""
    meas = real.measure("height", m.inverse_kinematics(probe_points(1)), noise=noise, seed=seed)
    a, b = calibration_object()
    meas = meas + real.measure(
        "distance", m.inverse_kinematics(a), rho_b=m.inverse_kinematics(b), noise=noise, seed=seed + 1
    )
    return meas + real.measure("height", m.inverse_kinematics(probe_points(3)), noise=noise, seed=seed + 2)


FIRMWARE_STUDY_CASES = ("current", "klipper9", "predictions", "shape", "min-norm", "data", "workspace", "full")


def shape_error_floor(m, measurements: Measurements, prior: Tolerances, points) -> float:
    """The smallest expected shape error any calibration from these measurements can reach on
    printers drawn from ``prior`` (linearised at the nominal machine): the root-mean-square over the
    points, after removing the best translation and rotation about z, of the posterior uncertainty
    of the errors, sqrt(trace(P G S G^T P) / N), with S = (K^T K + diag(1/sigma^2))^-1 the
    posterior covariance of the 60 errors (K the measurements' weighted Jacobian), G the stacked
    (3N, 60) position rows of ``raw_jacobian(points)`` and P the projection that removes the
    translation and the z rotation. The posterior mean minimises every expected quadratic loss, so
    no estimator does better on average (to first order); ``identify`` with the same prior is that
    estimator (tests/python/test_firmware.py)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    K = np.asarray(_calibration._jacobian_for(m, measurements))[:, :60]
    sigma = np.asarray(prior.sigma, dtype=float)
    if np.any(sigma <= 0):
        raise ValueError("shape_error_floor: every prior sigma must be > 0")
    S = np.linalg.inv(K.T @ K + np.diag(1.0 / sigma**2))
    n = len(pts)
    G = np.asarray(m.raw_jacobian(pts))[:, :3, :].reshape(3 * n, 60)
    B = np.zeros((3 * n, 4))
    B[0::3, 0] = B[1::3, 1] = B[2::3, 2] = 1.0
    B[0::3, 3], B[1::3, 3] = -pts[:, 1], pts[:, 0]
    Q, _ = np.linalg.qr(B)
    PG = G - Q @ (Q.T @ G)
    return float(np.sqrt(np.einsum("ij,jk,ik->", PG, S, PG) / n))


def firmware_study(
    printers: int = 10,
    seed: int = 0,
    noise: float = 0.01,
    radius: float = 80.0,
    heights=(0.0, 60.0),
    bed_grid: int = 9,
    lean_deg: float = 0.25,
    prior="printer",
) -> dict:
    """Shape error (firmware.shape_error: RMS 3-D error over the bed disc of ``radius`` at
    ``heights`` after removing the best translation and rotation about z) and absolute RMS error
    of simulated leaning-tower printers (errors drawn from priors.delta_printer(lean_deg)) with the
    current (nominal) configuration, Klipper's 9-parameter calibration (firmware.fit(n=9) with
    Klipper's weights), the firmware values of each method of firmware.project, and full
    compensation by the calibrated model (identify with the printer prior, or prior="auto"), all
    from klipper_measurements. Returns {"shape": {case: (printers,)}, "absolute": ..., "data_rms":
    (weighted RMS on the measured data of current and each firmware method), "ratios": ...,
    "floor": shape_error_floor of the design with the printer prior (mm; nan for another prior),
    "floor_ratio": floor / Klipper's mean shape error}."""
    m = LinearDelta()
    tol = printer_tolerances(m, lean_deg=lean_deg)
    seed = v.seed(seed)
    rng = np.random.default_rng(seed)
    pts = firmware.bed_points(m, heights, bed_grid, radius=radius)
    shape = {c: [] for c in FIRMWARE_STUDY_CASES}
    absolute = {c: [] for c in FIRMWARE_STUDY_CASES}
    data_rms = {c: [] for c in FIRMWARE_STUDY_CASES if c not in ("full",)}
    for k in range(printers):
        e = rng.normal(size=60) * tol.sigma
        real = m.with_errors(e)
        meas = klipper_measurements(m, real, seed + 100 * k, noise)
        fit = m.identify(meas, prior=tol if prior == "printer" else prior)
        models = {
            "current": m,
            "klipper9": firmware.fit(m, meas, n=9, weights="klipper").machine,
            "full": fit.machine,
        }
        for method in firmware.METHODS:
            models[method] = firmware.project(
                fit.machine, measurements=None if method == "workspace" else meas, method=method
            ).machine
        for c in FIRMWARE_STUDY_CASES:
            s = firmware.shape_error(pts, firmware.position_error_map(real, models[c], pts))
            shape[c].append(s["shape_rms"])
            absolute[c].append(s["absolute_rms"])
            if c in data_rms:
                data_rms[c].append(firmware.data_rms(models[c], meas))
    shape = {c: np.array(x) for c, x in shape.items()}
    absolute = {c: np.array(x) for c, x in absolute.items()}
    ratios = {c: float(np.mean(shape[c]) / np.mean(shape["klipper9"])) for c in FIRMWARE_STUDY_CASES}
    # the design is the same for every printer (only the noise differs): one floor
    floor = shape_error_floor(m, meas, tol, pts) if printers and prior == "printer" else float("nan")
    return {
        "floor": floor,
        "floor_ratio": floor / float(np.mean(shape["klipper9"])) if printers else float("nan"),
        "shape": shape,
        "absolute": absolute,
        "data_rms": {c: np.array(x) for c, x in data_rms.items()},
        "ratios": ratios,
        "printers": printers,
        "noise": noise,
        "radius": radius,
        "heights": tuple(heights),
    }
