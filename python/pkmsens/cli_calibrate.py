"""Command line: ``pkmsens calibrate`` and ``pkmsens plan-calibration`` (docs/math.md#calibration)."""

from __future__ import annotations

import json
import os

import numpy as np


def _machine(name: str):
    from . import _core
    from ._machine import machine

    names = [m["name"] for m in _core.machines()]
    if name not in names:
        raise SystemExit(f"error: unknown machine {name!r}; available: {', '.join(names)}")
    return machine(name)


def cmd_calibrate(args) -> int:
    from . import RAW_PARAMETERS, Tolerances
    from .measurements import Measurements

    m = _machine(args.machine)
    try:
        data = Measurements.load_csv(args.measurements)
    except (OSError, ValueError, TypeError) as exc:
        raise SystemExit(f"error: --measurements: {exc}") from None
    prior = None
    if (args.prior_length_mm is None) != (args.prior_angle_deg is None):
        raise SystemExit("error: give both --prior-length-mm and --prior-angle-deg, or neither")
    if args.prior_length_mm is not None:
        if not (args.prior_length_mm > 0 and args.prior_angle_deg > 0):
            raise SystemExit("error: --prior-length-mm and --prior-angle-deg must be > 0")
        prior = Tolerances(length=args.prior_length_mm, angle=np.deg2rad(args.prior_angle_deg))
    nuisance = tuple(args.nuisance or ())
    try:
        fit = m.identify(data, prior=prior, nuisance=nuisance or None)
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None
    ident = fit.identifiability
    fw = fit.firmware() if m.name == "linear_delta" else None
    if args.json:
        from .cli import print_json

        print_json(
            {
                "machine": m.name,
                "units": "mm and rad",
                "prior": repr(prior) if prior else None,
                "errors": dict(zip(RAW_PARAMETERS, fit.errors)),
                "std": dict(zip(RAW_PARAMETERS, fit.std)),
                "nuisance": fit.nuisance,
                "nuisance_std": fit.nuisance_std,
                "rms_sigma": fit.rms,
                "chi2": fit.chi2,
                "dof": fit.dof,
                "iterations": fit.iterations,
                "rank": ident.rank,
                "base_parameters": list(ident.base_parameters),
                "combinations": ident.combinations,
                "klipper": fw.klipper if fw is not None else None,
                "firmware_residual_rms_mm": fw.residual_rms if fw is not None else None,
            }
        )
        return 0
    print(f"{m!r}: {data!r}, {'MAP with prior ' + repr(prior) if prior else 'no prior (base parameters)'}")
    print(f"{fit.iterations} iterations, residual RMS {fit.rms:.4g} sigma (chi2 {fit.chi2:.4g}, dof {fit.dof})\n")
    print("identified errors (mm; angles in deg):")
    print(f"  {'parameter':10s} {'estimate':>12s} {'std':>12s}")
    for label, est, sd in fit.error_table():
        f = np.rad2deg(1) if label.startswith("dth") else 1.0
        print(f"  {label:10s} {est * f:12.5f} {sd * f:12.5f}")
    if fit.nuisance:
        print("\nnuisance parameters (mm; angles in deg):")
        for k, val in fit.nuisance.items():
            f = np.rad2deg(1) if ("_r" in k or "tilt" in k) else 1.0
            print(f"  {k:10s} {val * f:12.5f} {fit.nuisance_std[k] * f:12.5f}")
    print(f"\nrank {ident.rank} of {len(ident.parameters)}; unidentifiable combinations:")
    for c in ident.combinations:
        print("  " + c)
    if fw is not None:
        print("\nfirmware parameters (Klipper; position_endstop_change is added to position_endstop):")
        print(fw.klipper_config())
        print(
            f"residual error the firmware cannot represent (bed, z = 0 and 60 mm): RMS {fw.residual_rms:.4f} mm, "
            f"max {fw.residual_max:.4f} mm"
        )
    if args.out:
        os.makedirs(args.out, exist_ok=True)
        out = {
            "machine": m.name,
            "errors": dict(zip(RAW_PARAMETERS, map(float, fit.errors))),
            "std": dict(zip(RAW_PARAMETERS, map(float, fit.std))),
            "nuisance": fit.nuisance,
            "rms_sigma": fit.rms,
            "chi2": fit.chi2,
            "dof": fit.dof,
            "iterations": fit.iterations,
            "combinations": ident.combinations,
            "units": "mm and rad",
        }
        if fw is not None:
            out["klipper"] = fw.klipper
        with open(os.path.join(args.out, "calibration.json"), "w") as f:
            json.dump(out, f, indent=1)
        np.savetxt(
            os.path.join(args.out, "errors.csv"),
            fit.errors[None],
            delimiter=",",
            header=",".join(RAW_PARAMETERS) + "  (mm, rad)",
        )
        print(f"\nwrote {os.path.join(args.out, 'calibration.json')} and errors.csv")
    return 0


def cmd_plan(args) -> int:
    m = _machine(args.machine)
    if args.points < 1:
        raise SystemExit("error: --points must be >= 1")
    try:
        design = m.design_calibration(
            None if args.grid is None else m.calibration_grid(args.grid),
            kind=args.kind,
            k=args.points,
            criterion=args.criterion,
        )
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None
    if args.json:
        from .cli import print_json

        print_json(
            {
                "machine": m.name,
                "kind": args.kind,
                "criterion": args.criterion,
                "indices": design.indices,
                "points_mm": design.points,
                "rho_mm": design.rho,
                "observability": design.observability,
                "base_parameters": list(design.base_parameters),
            }
        )
        return 0
    print(
        f"{m!r}: {args.points} {args.kind} measurements, criterion {args.criterion} "
        f"({design.passes} exchange passes, {design.swaps} swaps)"
    )
    print(f"  {'#':>3s} {'x_mm':>10s} {'y_mm':>10s} {'z_mm':>10s}   {'rho1_mm':>10s} {'rho2_mm':>10s} {'rho3_mm':>10s}")
    for i, (p, r) in enumerate(zip(design.points, design.rho)):
        print(f"  {i:3d} {p[0]:10.3f} {p[1]:10.3f} {p[2]:10.3f}   {r[0]:10.3f} {r[1]:10.3f} {r[2]:10.3f}")
    print("observability: " + ", ".join(f"{k} = {val:.4g}" for k, val in design.observability.items()))
    print(f"base parameters ({len(design.base_parameters)}): {' '.join(design.base_parameters)}")
    return 0


def cmd_study(args) -> int:
    from .report import calibration

    return calibration.main(args)


def _json_option(parser) -> None:
    from .cli import add_json_option

    add_json_option(parser)


def register(subparsers) -> None:
    from .cli import add_json_option

    s = subparsers.add_parser(
        "calibrate",
        help="identify a machine's errors from measurements",
        description="Identify the raw errors of a real machine from measurements (CSV written by "
        "Measurements.save_csv): estimates with standard deviations, unidentifiable "
        "combinations, residuals and, for the linear Delta, the firmware parameters.",
    )
    s.add_argument("--machine", required=True, help="machine name (see `pkmsens machines`)")
    s.add_argument("--measurements", required=True, metavar="FILE.csv", help="measurements (CSV, mm and rad)")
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
    add_json_option(s)
    s.set_defaults(func=cmd_calibrate)

    s = subparsers.add_parser(
        "plan-calibration",
        help="choose calibration measurement points",
        description="Choose K measurement points from a grid of the workspace maximising the "
        "observability of the identifiable parameters (greedy + exchange).",
    )
    s.add_argument("--machine", required=True, help="machine name (see `pkmsens machines`)")
    s.add_argument(
        "--kind",
        default="position",
        choices=("position", "pose", "height"),
        help="measurement kind (default: position)",
    )
    s.add_argument("--points", type=int, default=30, metavar="K", help="number of points (default 30)")
    s.add_argument("--criterion", default="D", choices=("D", "E"), help="D- or E-optimal (default D)")
    s.add_argument(
        "--grid", type=int, default=None, metavar="N", help="candidates: a grid with N points per axis (default 11)"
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
    s.add_argument("--quick", action="store_true", help="fewer printers and smaller grids (for tests)")
    s.add_argument("--seed", type=int, default=0, help="seed of the simulated errors and noise (default 0)")
    s.set_defaults(func=cmd_study)
