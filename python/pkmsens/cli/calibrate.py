"""Command line: ``pkmsens calibrate`` and ``pkmsens plan-calibration`` (docs/math.md#calibration)."""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass

import numpy as np

from .._labels import is_angle


def _machine(name: str):
    from .. import _core
    from .._machine import machine

    names = [m["name"] for m in _core.machines()]
    if name not in names:
        raise SystemExit(f"error: unknown machine {name!r}; available: {', '.join(names)}")
    return machine(name)


# Sigmas the CLI accepts (mm): below, chi-squares overflow; above, the data say nothing.
SIGMA_RANGE_MM = (1e-6, 100.0)
GRID_RANGE = (2, 30)  # plan-calibration --grid (30: 27000 candidates, tens of MB)
# An estimate the data know only to +-1 mm or +-1 deg (without a prior) is not identified in
# practice: the errors of these machines are tenths of a mm and of a degree.
MAX_STD_MM, MAX_STD_DEG = 1.0, 1.0


@dataclass
class Problem:
    """What ``calibrate`` (and ``plan-calibration --given``) works on: the machine, the
    measurements (None for a plan without data), the firmware configuration they were taken with
    (linear Delta; None: FirmwareConfig.nominal) and where they came from. ``load_problem`` builds
    it from the command line; the lead's --klipper FILE returns one from pkmsens.klipper.load."""

    machine: object
    measurements: object
    current: object = None
    source: str = ""


def _parse_dims(machine_name: str, items) -> dict:
    """--dims NAME=VALUE[,NAME=VALUE...] of machine_name, by whitelist (cli_common.parse_dims)."""
    from .._machine import machine
    from . import common as cli_common

    return cli_common.parse_dims(items, list(machine(machine_name).dimensions), machine_name)


def _build_machine(name: str, dims: dict):
    from .._machine import machine

    _machine(name)
    try:
        return machine(name, **dims)
    except (ValueError, TypeError) as exc:
        raise SystemExit(f"error: --dims: {exc}") from None


def _with_sigmas(data, sigma_height, sigma_distance):
    from ..measurements import KINDS, Measurements

    sig = np.array(data.sigma, copy=True)
    for kind, value, flag in (
        ("height", sigma_height, "--sigma-height"),
        ("distance", sigma_distance, "--sigma-distance"),
    ):
        if value is None:
            continue
        lo, hi = SIGMA_RANGE_MM
        if not (np.isfinite(value) and lo <= value <= hi):
            raise SystemExit(f"error: {flag} must be in [{lo:g}, {hi:g}] mm, got {value!r}")
        mask = data.kind == KINDS.index(kind)
        if not mask.any():
            raise SystemExit(f"error: {flag}: the measurements have no {kind} measurements")
        sig[mask] = value
    lo, hi = SIGMA_RANGE_MM
    bad = (sig < lo) | (sig > hi)
    if bad.any():
        raise SystemExit(
            f"error: measurement sigmas must be in [{lo:g}, {hi:g}] mm; {int(bad.sum())} are not "
            f"(e.g. {sig[bad][0]:g}): fix the file or give --sigma-height / --sigma-distance"
        )
    return Measurements(data.kind, data.rho, data.rho_b, data.value, sig, data.sigma_angle)


def _current_config(m, args):
    from .. import firmware

    if m.name != "linear_delta":
        if getattr(args, "position_endstop", None) is not None:
            raise SystemExit("error: --position-endstop is for the linear Delta only")
        return None
    text = getattr(args, "position_endstop", None)
    if text is None:
        return firmware.FirmwareConfig.nominal(m)
    try:
        vals = [float(t) for t in text.split(",")]
    except ValueError:
        raise SystemExit(f"error: --position-endstop {text!r}: one number or three (a,b,c), mm") from None
    if len(vals) not in (1, 3) or not all(np.isfinite(vals)):
        raise SystemExit(f"error: --position-endstop {text!r}: one number or three (a,b,c), mm")
    return firmware.FirmwareConfig.nominal(m, position_endstop=vals[0] if len(vals) == 1 else vals)


KLIPPER_DIMS = {"r_e": "effector_radius", "d": "rod_spacing"}  # what printer.cfg does not store


def _klipper_problem(args, path: str, flag: str) -> Problem:
    """--klipper printer.cfg (or plan-calibration --given printer.cfg): the machine, the saved
    calibration data and the configuration they were taken with, from pkmsens.klipper.load; --dims
    may give only what Klipper does not store (r_e, the effector joint radius; d, the rod spacing)."""
    import warnings

    from .. import firmware, klipper

    if getattr(args, "machine", None) not in (None, "linear_delta"):
        raise SystemExit(f"error: {flag} reads a delta printer (linear_delta), not --machine {args.machine}")
    if getattr(args, "measurements", None) and flag == "--klipper":
        raise SystemExit("error: give --klipper printer.cfg or --measurements FILE.csv, not both")
    if getattr(args, "position_endstop", None) is not None:
        raise SystemExit(f"error: {flag} reads position_endstop from the printer.cfg; drop --position-endstop")
    from .common import dims_items, parse_dims

    items = dims_items(getattr(args, "dims", None))
    for item in items:
        if item.partition("=")[0].strip() not in KLIPPER_DIMS:
            raise SystemExit(
                f"error: --dims {item!r} with {flag}: the printer.cfg gives the other dimensions; allowed: "
                "r_e=MM (effector joint radius), d=MM (rod spacing)"
            )
    kw = {KLIPPER_DIMS[name]: value for name, value in parse_dims(items).items()}
    for opt, key in (("sigma_height", "sigma_height"), ("sigma_distance", "sigma_distance")):
        if getattr(args, opt, None) is not None:
            kw[key] = getattr(args, opt)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            printer = klipper.load(path, **kw)
        except (OSError, ValueError, TypeError) as exc:
            raise SystemExit(f"error: {flag}: {exc}") from None
    for w in caught:  # the defaults used for what Klipper does not store: say which --dims sets them
        text = (
            str(w.message).replace("effector_radius", "r_e (--dims r_e=MM)").replace("rod_spacing", "d (--dims d=MM)")
        )
        print(f"warning: {text}", file=sys.stderr)
    kd = printer.firmware
    current = firmware.FirmwareConfig(
        kd.delta_radius, kd.angles, kd.arm_lengths, kd.position_endstops, print_radius=kd.print_radius
    )
    args._klipper_printer = printer
    return Problem(printer.machine, printer.measurements, current, path)


def load_problem(args, need_measurements: bool = True) -> Problem:
    """The machine (--machine with --dims) and the measurements (--measurements FILE.csv, with
    --sigma-height / --sigma-distance) of the command line, or all of it from a Klipper
    printer.cfg (--klipper FILE, or plan-calibration --given printer.cfg)."""
    from ..measurements import Measurements

    if getattr(args, "klipper", None):
        problem = _klipper_problem(args, args.klipper, "--klipper")
        if problem.measurements is None and need_measurements:
            raise SystemExit(
                f"error: --klipper {args.klipper}: no calibration data in its SAVE_CONFIG block (run "
                "DELTA_CALIBRATE and SAVE_CONFIG, or DELTA_ANALYZE, first)"
            )
        return problem
    given = getattr(args, "given", None)
    if given and str(given).endswith(".cfg"):
        return _klipper_problem(args, given, "--given")
    if getattr(args, "machine", None) is None:
        raise SystemExit("error: give --machine NAME (or --klipper printer.cfg)")

    dims = _parse_dims(args.machine, getattr(args, "dims", None)) if args.machine in _names() else {}
    m = _build_machine(args.machine, dims)
    path = getattr(args, "measurements", None) or getattr(args, "given", None)
    data = None
    if path is not None:
        try:
            data = Measurements.load_csv(path)
        except (OSError, ValueError, TypeError) as exc:
            flag = "--measurements" if getattr(args, "measurements", None) else "--given"
            raise SystemExit(f"error: {flag}: {exc}") from None
        data = _with_sigmas(data, getattr(args, "sigma_height", None), getattr(args, "sigma_distance", None))
    elif need_measurements:
        raise SystemExit("error: give --measurements FILE.csv")
    return Problem(m, data, _current_config(m, args), str(path or ""))


def _names():
    from .. import _core

    return [m["name"] for m in _core.machines()]


def _prior(args, m):
    from .. import Tolerances, priors

    old = args.prior_length_mm is not None or args.prior_angle_deg is not None
    if old and args.prior is not None:
        raise SystemExit("error: give --prior or --prior-length-mm/--prior-angle-deg, not both")
    if (args.prior_length_mm is None) != (args.prior_angle_deg is None):
        raise SystemExit("error: give both --prior-length-mm and --prior-angle-deg, or neither")
    if args.prior_length_mm is not None:
        if not (args.prior_length_mm > 0 and args.prior_angle_deg > 0):
            raise SystemExit("error: --prior-length-mm and --prior-angle-deg must be > 0")
        return Tolerances(length=args.prior_length_mm, angle=np.deg2rad(args.prior_angle_deg))
    choice = args.prior
    if choice is None or choice == "uniform":
        return None
    if choice == "printer":
        if m.name != "linear_delta":
            raise SystemExit(f"error: --prior printer is the delta-printer prior; for {m.name} use auto or a FILE")
        return priors.delta_printer(m)
    if choice == "auto":
        return "auto"
    try:
        return priors.load(choice)
    except ValueError as exc:
        raise SystemExit(f"error: --prior: {exc}") from None


def _unidentified(m, fit) -> list:
    """(label, std) of estimates the data do not determine: std above MAX_STD_MM (lengths) or
    MAX_STD_DEG (angles); only without a prior (a prior bounds every std)."""
    from .. import RAW_PARAMETERS

    if fit.prior is not None:
        return []
    lim = [np.deg2rad(MAX_STD_DEG) if is_angle(lab) else MAX_STD_MM for lab in RAW_PARAMETERS]
    out = [(RAW_PARAMETERS[i], float(fit.std[i])) for i in range(60) if not fit.std[i] <= lim[i]]
    return [(lab, sd) for lab, sd in out if sd > 0 or not np.isfinite(sd)]


def _base_errors(problem):
    """The current firmware configuration as raw errors of the machine (linear Delta), or None when
    it is the machine's nominal geometry (then identify runs exactly as without it)."""
    if problem.current is None or problem.machine.name != "linear_delta":
        return None
    from .. import firmware

    e = firmware.FirmwareModel(problem.machine).errors(problem.current.values(problem.machine))
    return e if np.any(e) else None


def _fmt(label, x):
    return f"{np.rad2deg(x):.4g} deg" if is_angle(label) else f"{x:.4g} mm"


def cmd_calibrate(args) -> int:
    import warnings

    from .. import RAW_PARAMETERS
    from .._calibration import CalibrationWarning

    if args.out is not None and os.path.exists(args.out) and not os.path.isdir(args.out):
        raise SystemExit(f"error: --out {args.out!r} exists and is not a folder; give a folder name (it is created)")
    _check_outputs(args)  # before the fit: a refused folder costs nothing
    problem = load_problem(args)
    m, data = problem.machine, problem.measurements
    prior = _prior(args, m)
    nuisance = tuple(args.nuisance or ())
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CalibrationWarning)  # reported below, with the exit code
            fit = m.identify(data, prior=prior, nuisance=nuisance or None, base_errors=_base_errors(problem))
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None
    ident = fit.identifiability
    bad = _unidentified(m, fit)
    if bad:
        what = ", ".join(f"{lab} (± {_fmt(lab, sd)})" for lab, sd in bad[:8]) + (" ..." if len(bad) > 8 else "")
        hint = "--prior printer" if m.name == "linear_delta" else "--prior auto (or --prior FILE)"
        print(
            f"error: the data cannot determine {len(bad)} of the estimated errors: {what}. Not printing them. "
            f"Add a prior ({hint}) or measurements that see them (`pkmsens plan-calibration --given "
            f"{problem.source or 'FILE.csv'}`); unidentifiable combinations: "
            + ("; ".join(ident.combinations[:3]) or "none"),
            file=sys.stderr,
        )
        return 1
    status = 0 if not fit.warnings else 2
    fw = None
    if m.name == "linear_delta" and fit.converged:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", CalibrationWarning)
            fw = fit.firmware(current=problem.current)
        fit_warnings = list(fit.warnings) + [str(w.message) for w in caught]
    else:
        fit_warnings = list(fit.warnings)
    prior_text = (
        None
        if prior is None
        else (f"auto (scale {fit.prior_scale:g} of the default)" if isinstance(prior, str) else repr(fit.prior))
    )
    if args.json:
        from .common import UNITS, print_json

        out = {
            "machine": m.name,
            "dimensions": dict(m.dimensions),
            "units": {**UNITS, "dimensions": "mm", "firmware": "as the firmware writes it (mm, deg)"},
            "prior": prior_text,
            "errors": dict(zip(RAW_PARAMETERS, fit.errors)),
            "std": dict(zip(RAW_PARAMETERS, fit.std)),
            "nuisance": fit.nuisance,
            "nuisance_std": fit.nuisance_std,
            "rms_sigma": fit.rms,
            "chi2": fit.chi2,
            "dof": fit.dof,
            "iterations": fit.iterations,
            "converged": bool(fit.converged),
            "warnings": fit_warnings,
            "evidence": fit.evidence,
            "rank": ident.rank,
            "base_parameters": list(ident.base_parameters),
            "combinations": ident.combinations,
            "klipper": fw.klipper if fw is not None else None,
            "firmware": None
            if fw is None
            else {
                "method": fw.method,
                "klipper": fw.config.klipper(),
                "marlin": fw.marlin(),
                "reprap": fw.reprap(),
                "current": fw.current.klipper(),
            },
            "firmware_residual_rms_mm": fw.residual_rms if fw is not None else None,
            "firmware_residual_shape_rms_mm": fw.residual_shape_rms if fw is not None else None,
        }
        print_json(out)
    else:
        print(
            f"{m!r}: {data!r}, {'MAP with prior ' + prior_text if prior is not None else 'no prior (base parameters)'}"
        )
        print(
            f"{fit.iterations} iterations, residual RMS {fit.rms:.4g} sigma (chi2 {fit.chi2:.4g}, dof {fit.dof})"
            + ("" if fit.converged else ", NOT CONVERGED")
            + "\n"
        )
        print("identified errors (mm; angles in deg):")
        print(f"  {'parameter':10s} {'estimate':>12s} {'std':>12s}")
        for label, est, sd in fit.error_table():
            f = np.rad2deg(1) if is_angle(label) else 1.0
            print(f"  {label:10s} {est * f:12.5f} {sd * f:12.5f}")
        if fit.nuisance:
            print("\nnuisance parameters (mm; angles in deg):")
            for k, val in fit.nuisance.items():
                f = np.rad2deg(1) if ("_r" in k or "tilt" in k) else 1.0
                print(f"  {k:10s} {val * f:12.5f} {fit.nuisance_std[k] * f:12.5f}")
        print(f"\nrank {ident.rank} of {len(ident.parameters)}; unidentifiable combinations:")
        for c in ident.combinations:
            print("  " + c)
        print("\n" + fit.summary())
        if fw is not None:
            print(f"\nfirmware values to paste (absolute; method {fw.method!r}); Klipper printer.cfg:")
            print(fw.klipper_config())
            print("Marlin (then M500):\n" + fw.marlin())
            print("RepRapFirmware (config.g):\n" + fw.reprap())
            print(
                f"error the firmware cannot represent (bed, z = 0 and 60 mm, against the calibrated model): shape RMS "
                f"{fw.residual_shape_rms:.4f} mm (without the translation and rotation about z a print cannot see); "
                f"absolute RMS {fw.residual_rms:.4f} mm, max {fw.residual_max:.4f} mm"
            )
    for w in fit_warnings:
        print(f"warning: {w}", file=sys.stderr)
    if not fit.converged:
        print("error: the fit did not converge: its estimates and firmware values are not to be used", file=sys.stderr)
    write_outputs(args, problem, fit, fw, fit_warnings)
    return status if fit.converged else 2


def _check_outputs(args) -> None:
    """The output folders of calibrate (--out, --write-klipper) under the package's output policy
    (pkmsens._files: an allowed folder, no link, only files pkmsens wrote replaced), checked
    before any work."""
    from .._files import OutputError, check_files
    from ..klipper import MODULE_NAME
    from ..report.calibration import check_fit_output

    try:
        if args.out:
            check_fit_output(args.out, force=args.force)
        if getattr(args, "write_klipper", None):
            if not getattr(args, "klipper", None):
                raise SystemExit("error: --write-klipper needs --klipper printer.cfg (the module is for that printer)")
            names = [MODULE_NAME + ext for ext in (".json", ".py", ".cfg")]
            check_files(args.write_klipper, names, force=args.force, option="--write-klipper")
    except OutputError as exc:
        raise SystemExit(f"error: {exc}") from None


def _write_klipper_module(args, problem, fit, fw) -> None:
    """--write-klipper DIR: the Klipper extras module of the calibrated model's correction, for
    the firmware values printed (fw.config: paste them first; the module checks them at start-up)."""
    from .. import klipper

    printer = getattr(args, "_klipper_printer", None)
    if printer is None:
        raise SystemExit("error: --write-klipper needs --klipper printer.cfg (the module is for that printer)")
    if fw is None:
        raise SystemExit("error: --write-klipper: no firmware values (the fit did not converge); nothing written")
    try:
        module = klipper.write_module(
            fit.machine, fw.config, args.write_klipper, bed=fit.nuisance or None, printer=printer, force=args.force
        )
    except (OSError, ValueError) as exc:
        raise SystemExit(f"error: --write-klipper: {exc}") from None
    print(
        f"\nKlipper module written to {args.write_klipper}: {os.path.basename(module.module_path)} (copy it to "
        f"klippy/extras/), {os.path.basename(module.data_path)} and the config section "
        f"{os.path.basename(module.config_path)}; the firmware values above must be in printer.cfg (the module "
        f"checks them); interpolation error {module.max_interpolation_error * 1000:.2f} um at "
        f"{module.check_points} points (docs/delta-printer.md)",
        file=sys.stderr,
    )


def write_outputs(args, problem, fit, fw, fit_warnings) -> None:
    """The files ``calibrate`` writes after a fit (--out DIR: calibration.json and errors.csv,
    atomically). The place for more writers (the lead's --write-klipper DIR)."""
    from .. import RAW_PARAMETERS

    m, ident = problem.machine, fit.identifiability
    if getattr(args, "write_klipper", None):
        _write_klipper_module(args, problem, fit, fw)
    if args.out:
        out = {
            "machine": m.name,
            "dimensions": dict(m.dimensions),
            "errors": dict(zip(RAW_PARAMETERS, map(float, fit.errors))),
            "std": dict(zip(RAW_PARAMETERS, map(float, fit.std))),
            "nuisance": fit.nuisance,
            "rms_sigma": fit.rms,
            "chi2": fit.chi2,
            "dof": fit.dof,
            "iterations": fit.iterations,
            "converged": bool(fit.converged),
            "warnings": fit_warnings,
            "combinations": ident.combinations,
            "units": "mm and rad",
        }
        if fw is not None:
            out["klipper"] = fw.klipper
            out["firmware"] = {"klipper": fw.config.klipper(), "marlin": fw.marlin(), "reprap": fw.reprap()}
        from .._files import OutputError
        from ..report.calibration import write_fit

        try:
            res = write_fit(args.out, out, fit.errors, RAW_PARAMETERS, force=args.force)
        except OutputError as exc:
            raise SystemExit(f"error: {exc}") from None
        for old, moved in res.moved_aside.items():
            print(f"moved {old} aside to {moved}", file=sys.stderr)
        print(f"wrote {res.folder / 'calibration.json'} and errors.csv", file=sys.stderr)
        if not args.json:
            print(f"\nwrote {os.path.join(args.out, 'calibration.json')} and errors.csv")


def _plan_candidates(m, args):
    """Candidate measurements of plan-calibration: for the linear Delta, probe heights on the bed
    plane (z = --bed-z) within --print-radius, or the distances of a printable object (pairs of
    points of a grid on the disc at --object-z, at least a quarter of the radius apart); otherwise the
    workspace grid."""
    from ..measurements import Measurements

    n = args.grid if args.grid is not None else 11
    lo, hi = GRID_RANGE
    if not lo <= n <= hi:
        raise SystemExit(f"error: --grid must be in [{lo}, {hi}] (points per axis), got {n}")
    if m.name != "linear_delta":
        if args.kind == "distance":
            raise SystemExit("error: --kind distance is for the linear Delta (a printed object) only")
        return None, m.calibration_grid(n)
    r_ws = float(m.workspace_info["radius"])
    radius = r_ws if args.print_radius is None else args.print_radius
    if not (np.isfinite(radius) and 0 < radius <= r_ws):
        raise SystemExit(f"error: --print-radius must be in (0, {r_ws:g}] mm, got {radius}")
    g = np.linspace(-radius, radius, n)
    X, Y = np.meshgrid(g, g, indexing="ij")
    keep = X**2 + Y**2 <= radius**2 * (1 + 1e-12)
    if args.kind == "height":
        z = 0.0 if args.bed_z is None else args.bed_z
        pts = np.column_stack([X[keep], Y[keep], np.full(keep.sum(), z)])
        rho = m.inverse_kinematics(pts)
        return Measurements.heights(rho, np.zeros(len(pts)), 1.0), pts
    if args.kind == "distance":
        z = 5.0 if args.object_z is None else args.object_z
        pts = np.column_stack([X[keep], Y[keep], np.full(keep.sum(), z)])
        i, j = np.triu_indices(len(pts), 1)
        d = np.linalg.norm(pts[i] - pts[j], axis=1)
        sel = d >= 0.25 * radius  # pairs a caliper measures well
        i, j = i[sel], j[sel]
        rho = m.inverse_kinematics(pts)
        return Measurements.distances(rho[i], rho[j], d[sel], 1.0), (pts[i], pts[j])
    return None, m.calibration_grid(n)


def cmd_plan(args) -> int:
    if args.points < 1:
        raise SystemExit("error: --points must be >= 1")
    problem = load_problem(args, need_measurements=False)
    m = problem.machine
    cand, pts = _plan_candidates(m, args)
    try:
        if cand is not None or problem.measurements is not None:
            if cand is None:
                from .._calibration import _placeholder

                rho = m.inverse_kinematics(pts)
                cand = _placeholder(args.kind, rho, 1.0, 1.0 / float(m.dimensions["L"]))
            design = m.design_measurements(cand, k=args.points, criterion=args.criterion, given=problem.measurements)
        else:
            design = m.design_calibration(pts, kind=args.kind, k=args.points, criterion=args.criterion)
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None
    second = None
    if design.kind == "distance":
        second = m.forward_kinematics(design.measurements.rho_b)
    if args.json:
        from .common import UNITS, print_json

        print_json(
            {
                "machine": m.name,
                "kind": args.kind,
                "criterion": args.criterion,
                "indices": design.indices,
                "points_mm": design.points,
                "points_b_mm": second,
                "rho_mm": design.rho,
                "observability": design.observability,
                "base_parameters": list(design.base_parameters),
                "given": problem.source or None,
                "units": {**UNITS, "observability": "1"},
            }
        )
        return 0
    print(
        f"{m!r}: {args.points} {args.kind} measurements, criterion {args.criterion} "
        f"({design.passes} exchange passes, {design.swaps} swaps)"
        + (
            f", added to the {len(problem.measurements)} of {problem.source}"
            if problem.measurements is not None
            else ""
        )
    )
    if second is None:
        print(
            f"  {'#':>3s} {'x_mm':>10s} {'y_mm':>10s} {'z_mm':>10s}   "
            f"{'rho1_mm':>10s} {'rho2_mm':>10s} {'rho3_mm':>10s}"
        )
        for i, (p, r) in enumerate(zip(design.points, design.rho)):
            print(f"  {i:3d} {p[0]:10.3f} {p[1]:10.3f} {p[2]:10.3f}   {r[0]:10.3f} {r[1]:10.3f} {r[2]:10.3f}")
    else:
        print(f"  {'#':>3s} {'xa_mm':>9s} {'ya_mm':>9s} {'xb_mm':>9s} {'yb_mm':>9s} {'z_mm':>7s} {'length_mm':>10s}")
        for i, (p, q) in enumerate(zip(design.points, second)):
            print(f"  {i:3d} {p[0]:9.3f} {p[1]:9.3f} {q[0]:9.3f} {q[1]:9.3f} {p[2]:7.2f} {np.linalg.norm(p - q):10.3f}")
    print("observability: " + ", ".join(f"{k} = {val:.4g}" for k, val in design.observability.items()))
    print(f"base parameters ({len(design.base_parameters)}): {' '.join(design.base_parameters)}")
    return 0


def cmd_study(args) -> int:
    from ..report import calibration

    return calibration.main(args)


def _json_option(parser) -> None:
    from .common import add_json_option

    add_json_option(parser)


def register(subparsers) -> None:
    from .common import add_json_option, add_machine_options

    s = subparsers.add_parser(
        "calibrate",
        help="identify a machine's errors from measurements",
        description="Identify the raw errors of a real machine from measurements (CSV written by "
        "Measurements.save_csv): estimates with standard deviations, unidentifiable "
        "combinations, residuals and, for the linear Delta, the firmware parameters.",
    )
    add_machine_options(s, klipper=True)
    s.add_argument("--measurements", default=None, metavar="FILE.csv", help="measurements (CSV, mm and rad)")
    s.add_argument(
        "--klipper",
        default=None,
        metavar="printer.cfg",
        help="a Klipper delta printer: its geometry, the DELTA_CALIBRATE / DELTA_ANALYZE data of its "
        "SAVE_CONFIG block and its bed mesh (docs/delta-printer.md); --dims r_e=MM d=MM give what Klipper "
        "does not store",
    )
    s.add_argument(
        "--write-klipper",
        default=None,
        metavar="DIR",
        help="with --klipper: write the Klipper extras module of the full correction there (after pasting "
        "the printed firmware values)",
    )
    s.add_argument(
        "--prior",
        default=None,
        metavar="printer|uniform|auto|FILE",
        help="prior on the 60 raw errors: printer (a hobby delta printer, pkmsens.priors.delta_printer), "
        "uniform (none: base parameters only; the default), auto (the machine's prior scaled by evidence) or "
        "a TOML/CSV FILE of standard deviations by raw label (mm, deg)",
    )
    s.add_argument(
        "--sigma-height", type=float, default=None, metavar="MM", help="sigma of the height measurements (mm)"
    )
    s.add_argument(
        "--sigma-distance", type=float, default=None, metavar="MM", help="sigma of the distance measurements (mm)"
    )
    s.add_argument(
        "--position-endstop",
        default=None,
        metavar="MM[,MM,MM]",
        help="linear Delta: the position_endstop the data were taken with (one or a,b,c; default 295.6)",
    )
    s.add_argument(
        "--prior-length-mm",
        type=float,
        default=None,
        metavar="T",
        help="prior tolerance of the length errors (mm): MAP estimate of all 60",
    )
    s.add_argument(
        "--prior-angle-deg", type=float, default=None, metavar="T", help="prior tolerance of the angle errors (deg)"
    )
    s.add_argument(
        "--nuisance",
        action="append",
        choices=("frame", "bed"),
        help="estimate the instrument frame or the bed plane too (repeatable)",
    )
    s.add_argument("--out", default=None, metavar="DIR", help="write calibration.json and errors.csv there")
    s.add_argument(
        "--force",
        action="store_true",
        help="move files in --out / --write-klipper that pkmsens did not write aside (to NAME.old-TIMESTAMP) "
        "instead of refusing",
    )
    add_json_option(s)
    s.set_defaults(func=cmd_calibrate)

    s = subparsers.add_parser(
        "plan-calibration",
        help="choose calibration measurement points",
        description="Choose K measurement points from a grid of the workspace maximising the "
        "observability of the identifiable parameters (greedy + exchange).",
    )
    add_machine_options(s)
    s.add_argument(
        "--kind",
        default="position",
        choices=("position", "pose", "height", "distance"),
        help="measurement kind (default: position); linear Delta: height = probe points on the bed, "
        "distance = lengths on a printed object",
    )
    s.add_argument(
        "--given",
        default=None,
        metavar="FILE.csv|printer.cfg",
        help="measurements already taken (CSV, or a Klipper printer.cfg's saved calibration data): add to them",
    )
    s.add_argument(
        "--print-radius", type=float, default=None, metavar="MM", help="linear Delta: reachable bed radius (mm)"
    )
    s.add_argument("--bed-z", type=float, default=None, metavar="MM", help="linear Delta: z of the bed (mm, default 0)")
    s.add_argument(
        "--object-z",
        type=float,
        default=None,
        metavar="MM",
        help="linear Delta: height of the measured object features (mm, default 5)",
    )
    s.add_argument("--points", type=int, default=30, metavar="K", help="number of points (default 30)")
    s.add_argument("--criterion", default="D", choices=("D", "E"), help="D- or E-optimal (default D)")
    s.add_argument(
        "--grid",
        type=int,
        default=None,
        metavar="N",
        help=f"candidates: a grid with N points per axis (default 11, at most {GRID_RANGE[1]})",
    )
    add_json_option(s)
    s.set_defaults(func=cmd_plan)

    s = subparsers.add_parser(
        "calibration-study",
        help="calibration report on simulated machines",
        description="Write a report (HTML + Markdown, PNG figures, CSV/JSON data): an Orthoglide "
        "identified and compensated, and delta printers calibrated by pkmsens against "
        "the firmware-style fits.",
    )
    s.add_argument("--out", default="calibration-report", help="output folder (default: calibration-report)")
    s.add_argument(
        "--force",
        action="store_true",
        help="move an existing --out that pkmsens did not write aside (to OUT.old-TIMESTAMP) instead of refusing",
    )
    s.add_argument("--quick", action="store_true", help="fewer printers and smaller grids (for tests)")
    s.add_argument("--seed", type=int, default=0, help="seed of the simulated errors and noise (default 0)")
    s.set_defaults(func=cmd_study)
