"""Command line of the tolerance analysis and synthesis: ``pkmsens tolerance``, ``pkmsens allocate``
and ``pkmsens design-report`` (degrees only here, always labelled; the library works in mm and rad)."""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import re
import sys
import textwrap
import warnings

import numpy as np

from .._files import OutputError, OutputFolder
from ..report.output import _describe
from ..report.tables import allocation_table
from . import common as cli_common


def _parser(sub, name: str, **kwargs) -> argparse.ArgumentParser:
    """A command's parser (a cli_common.Parser, like every parser of pkmsens: negative numbers
    such as --pose -73.21,-73.21,-73.21 are values) whose epilog keeps its layout."""
    kwargs["description"] = textwrap.fill(kwargs["description"], 78)
    return sub.add_parser(name, formatter_class=argparse.RawDescriptionHelpFormatter, **kwargs)


def register(sub) -> None:
    """Adds the commands tolerance, allocate and design-report to the subparsers `sub`."""
    s = _parser(
        sub,
        "tolerance",
        help="worst case, probabilities and contributions of tolerances",
        description="Tolerance analysis at one pose: the exact worst case over the tolerance box, "
        "the closed-form probabilities (normal errors, sigma = t / 3) and the "
        "parameters that contribute most.",
        epilog="example:\n  pkmsens tolerance --machine orthoglide --length-mm 0.05 --angle-deg 0.03 \\\n"
        "      --pose -73.21,-73.21,-73.21 --position-mm 0.3 --orientation-deg 0.25",
    )
    _common(s)
    s.add_argument("--length-mm", type=float, default=0.05, help="tolerance of every length (mm, default 0.05)")
    s.add_argument("--angle-deg", type=float, default=0.03, help="tolerance of every angle (deg, default 0.03)")
    s.add_argument("--pose", default=None, help="a named point or x,y,z in mm (default: the machine's first point)")
    s.add_argument("--position-mm", type=float, default=None, help="threshold of |dp| for the probability (mm)")
    s.add_argument(
        "--orientation-deg", type=float, default=None, help="threshold of |dtheta| for the probability (deg)"
    )
    s.add_argument("--top", type=int, default=8, help="contributions shown (default 8)")
    s.add_argument(
        "--spec",
        default=None,
        metavar="FILE.csv",
        help="check a full per-parameter specification (columns label, tolerance, unit) against "
        "--position-mm/--orientation-deg at --probability over the workspace: closed form at every grid "
        "pose, exact-model Monte Carlo at the binding poses (n >= 9 P (1 - P) / 0.001^2)",
    )
    s.add_argument("--probability", default="0.99", help="with --spec: the required probability, or 'worst'")
    s.add_argument("--joint", action="store_true", help="with --spec: position AND orientation both met")
    s.add_argument(
        "--distribution",
        choices=("normal", "uniform", "truncnormal"),
        default="normal",
        help="with --spec: distribution of each error within its tolerance (default normal)",
    )
    s.add_argument("--grid", type=int, default=11, help="with --spec: grid points per axis (default 11)")
    _json_option(s)
    s.set_defaults(func=cmd_tolerance)

    s = _parser(
        sub,
        "allocate",
        help="the cheapest tolerances meeting an accuracy target",
        description="Tolerance synthesis: the cheapest tolerances (one per parameter type) such "
        "that P(|dp| <= E) >= P everywhere in the workspace (and the same for the "
        "orientation), compared with uniform scaling of 0.05 mm / 0.03 deg.",
        epilog="example:\n  pkmsens allocate --machine orthoglide --position-mm 0.05 --probability 0.99\n\n"
        "--cost FILE: JSON or TOML with the keys of allocate_tolerances(cost=...), in mm\n"
        'and rad, e.g. {"model": "reciprocal", "b": {"dL1": 0.1, "dL2": 0.1}}.',
    )
    _common(s)
    _requirement(s)
    s.add_argument("--cost", default=None, metavar="FILE", help="cost model file (JSON or TOML, see below)")
    _groups_option(s)
    s.add_argument("--grid", type=int, default=11, help="grid points per axis of the workspace (default 11)")
    _synthesis_options(s)
    s.add_argument(
        "--spec-out",
        default=None,
        metavar="DIR",
        help="write the rounded, re-checked specification (specification.csv, specification.json) into DIR",
    )
    s.add_argument(
        "--rounding",
        default="R10",
        help="rounding of --spec-out: R10 (preferred numbers), IT (ISO 286 grades for lengths), none, "
        "or a step in mm (default R10)",
    )
    _json_option(s)
    s.set_defaults(func=cmd_allocate)

    s = _parser(
        sub,
        "design-report",
        help="a designer's page: allocation, contributions, maps",
        description="Write a designer's report (HTML and Markdown page, PNG figures, JSON data): "
        "the requirement, the allocated tolerances, their cost against uniform "
        "scaling, the contributions at the worst pose, maps of the probability "
        "over the workspace and the Monte Carlo check.",
        epilog="example:\n  pkmsens design-report --machine linear_delta --position-mm 0.05 \\\n"
        "      --probability 0.99 --out design",
    )
    _common(s)
    _requirement(s)
    s.add_argument("--cost", default=None, metavar="FILE", help="cost model file (JSON or TOML)")
    _groups_option(s)
    s.add_argument("--grid", type=int, default=11, help="grid points per axis of the workspace (default 11)")
    _synthesis_options(s)
    s.add_argument("--out", default="design", help="output folder (default: design)")
    s.add_argument(
        "--force",
        action="store_true",
        help="move an existing --out that pkmsens did not write aside (to OUT.old-TIMESTAMP) instead of refusing",
    )
    s.add_argument("--quick", action="store_true", help="coarse grids and few samples (for tests)")
    s.set_defaults(func=cmd_design_report)


def _groups_option(s) -> None:
    s.add_argument(
        "--groups",
        choices=("type", "parameter", "physical"),
        default="type",
        help="one tolerance per parameter type (default), per parameter, or per physical part type "
        "(the two bars of a parallelogram by side, whatever the leg frame)",
    )


def _synthesis_options(s) -> None:
    s.add_argument(
        "--bounds",
        default=None,
        metavar="FILE",
        help='bounds file (JSON or TOML): {"length" | "angle" | group: [lower, upper]} in mm and rad',
    )
    s.add_argument(
        "--distribution",
        choices=("normal", "uniform", "truncnormal"),
        default="normal",
        help="distribution of each error within its tolerance (default normal, sigma = t / --k-sigma)",
    )
    s.add_argument("--k-sigma", type=float, default=3.0, help="t = k sigma (normal, truncnormal; default 3)")
    s.add_argument(
        "--shift", type=float, default=0.0, help="process mean shift, a fraction of each tolerance (default 0)"
    )
    s.add_argument(
        "--wrench",
        default=None,
        metavar="FX,FY,FZ[,MX,MY,MZ]",
        help="a working load at the tool point (N, N mm, base frame): its elastic deflection at each pose "
        "(the machine's elastic data) is taken off the requirement before the tolerances share it",
    )


def _common(s) -> None:
    cli_common.add_machine_options(s)


def _requirement(s) -> None:
    s.add_argument("--position-mm", type=float, required=True, help="allowed |dp| (mm)")
    s.add_argument("--orientation-deg", type=float, default=None, help="allowed |dtheta| (deg)")
    s.add_argument(
        "--probability",
        default="0.99",
        help="required probability in (0, 1), or 'worst' for a worst-case requirement (default 0.99)",
    )
    s.add_argument(
        "--joint",
        action="store_true",
        help="the probability is that position AND orientation are both met (default: each separately)",
    )


# ---- parsing -----------------------------------------------------------------------------------------
def parse_dims(text) -> dict:
    """'L=320,d=80' (or a list of such texts) -> {'L': 320.0, 'd': 80.0}: by whitelist
    (cli_common.parse_dims; the names are checked by the machine)."""
    if not text:
        return {}
    return cli_common.parse_dims(text)


def make_machine(args):
    """The machine of --machine (or --machine-file) with its --dims (names: the machine's)."""
    if args.machine is None:
        cli_common.resolve_machine(args)
    return cli_common.build_machine(args)


def parse_probability(text: str):
    if text.strip().lower() in ("worst", "worst-case", "none"):
        return None
    try:
        p = float(text)
    except ValueError:
        raise SystemExit(f"error: --probability must be a number in (0, 1) or 'worst', got {text!r}") from None
    return p


COST_FILE_LIMIT = 1 << 20  # bytes: a cost file is a few lines


def load_bounds(path: str | None):
    """The --bounds file (JSON, or TOML by its .toml suffix): {"length" | "angle" | group: [lower,
    upper]} in mm and rad, as allocate_tolerances(bounds=...)."""
    if path is None:
        return None
    data = load_cost(path, option="--bounds")
    out = {}
    for key, pair in data.items():
        if not isinstance(pair, (list, tuple)) or len(pair) != 2:
            raise SystemExit(f"error: --bounds: {key!r} must be a pair [lower, upper] (mm or rad), got {pair!r}")
        out[key] = tuple(pair)
    return out


def load_cost(path: str | None, option: str = "--cost"):
    """The --cost file (JSON, or TOML by its .toml suffix): a regular file of at most
    COST_FILE_LIMIT bytes, read without blocking (pkmsens._files.read_text)."""
    if path is None:
        return "reciprocal"
    from .._files import read_text

    p = pathlib.Path(path)
    try:
        text = read_text(path, limit=COST_FILE_LIMIT, what=option)
    except OSError as exc:
        raise SystemExit(f"error: {option}: cannot read {path}: {exc.strerror or exc}") from None
    except (ValueError, TypeError) as exc:
        raise SystemExit(f"error: {exc}") from None
    try:
        if p.suffix.lower() == ".toml":
            from .._optional import tomllib

            data = tomllib().loads(text)  # tomli on Python 3.10
        else:
            data = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise SystemExit(
            f"error: {option}: {path} is not valid {'TOML' if p.suffix.lower() == '.toml' else 'JSON'}: {exc}"
        ) from None
    if not isinstance(data, dict):
        raise SystemExit(f"error: {option}: {path} must hold a table/object of settings")
    return data


# Ranges of the numbers of these commands (degrees on the command line, always labelled).
MAX_POSITION_MM = 1000.0  # an accuracy requirement or threshold of |dp| beyond 1 m is no requirement
MAX_ANGLE_DEG = 180.0


def _number(value, option: str, unit: str, hi: float, zero_ok: bool = False):
    """A finite number of an option in (0, hi] (or [0, hi]); None passes."""
    if value is None:
        return None
    lo_ok = value >= 0 if zero_ok else value > 0
    if not (math.isfinite(value) and lo_ok and value <= hi):
        lo = "[0" if zero_ok else "(0"
        raise SystemExit(f"error: {option} must be a finite number in {lo}, {hi:g}] {unit}, got {value:g}")
    return value


def _json_option(parser) -> None:
    from .common import add_json_option

    add_json_option(parser)


def _print_json(data) -> None:
    from .common import print_json

    print_json(data)


def _fmt_pose(p) -> str:
    return "(" + ", ".join(f"{x:.3f}" for x in p) + ")"


def _run(fn):
    try:
        return fn()
    except (ValueError, TypeError) as exc:
        raise SystemExit(f"error: {exc}") from None


# ---- commands -----------------------------------------------------------------------------------------
# The advice that ends the library's large-angle warning on the command line (pkmsens._tolerance
# units_hint: a context variable, so this changes no other thread's warnings).
CLI_UNITS_HINT = "the option is in degrees: check the value"


def _cli_warnings(caught, angle_deg: float | None = None, option: str = "--angle-deg") -> None:
    """The library's warnings recorded during a command, printed as ``warning: ...`` lines; the
    large-angle one speaks of the option in degrees (never of radians or np.deg2rad)."""
    said = False
    for w in caught:
        text = str(w.message)
        if CLI_UNITS_HINT in text and angle_deg is not None:
            if not said:
                print(
                    f"warning: {option} {angle_deg:g} deg is an unusually large angle tolerance (above "
                    f"{math.degrees(_angle_limit()):.3g} deg); {option} is in degrees: check the value",
                    file=sys.stderr,
                )
                said = True
        else:
            print(f"warning: {text}", file=sys.stderr)


def _recording():
    """A block that records the library's warnings and sets the command line's units hint (for
    the main thread of a command; the hint itself is context-local)."""
    import contextlib

    from .._tolerance import _context, units_hint

    stack = contextlib.ExitStack()
    caught = stack.enter_context(warnings.catch_warnings(record=True))
    warnings.simplefilter("always")
    stack.enter_context(_context(units_hint, CLI_UNITS_HINT))
    return stack, caught


def _angle_limit() -> float:
    from .._tolerance import ANGLE_WARNING

    return ANGLE_WARNING


def cmd_spec_check(args) -> int:
    """pkmsens tolerance --spec FILE.csv: the re-check of a full specification."""
    import pkmsens

    from ..specification import read_specification

    _number(args.position_mm, "--position-mm", "mm", MAX_POSITION_MM)
    _number(args.orientation_deg, "--orientation-deg", "deg", MAX_ANGLE_DEG)
    if args.position_mm is None and args.orientation_deg is None:
        raise SystemExit("error: --spec needs a requirement: --position-mm and/or --orientation-deg")
    m = make_machine(args)
    prob = parse_probability(args.probability)
    eo = None if args.orientation_deg is None else math.radians(args.orientation_deg)
    try:
        tol = read_specification(args.spec, m)
    except OSError as exc:
        raise SystemExit(f"error: --spec: cannot read {args.spec}: {exc.strerror or exc}") from None
    except (ValueError, TypeError) as exc:
        raise SystemExit(f"error: --spec: {exc}") from None
    tol = pkmsens.Tolerances(values=tol.values, distribution=args.distribution)
    req = {"position": args.position_mm, "orientation": eo, "probability": prob, "joint": bool(args.joint)}
    stack, caught = _recording()
    with stack:
        c = _run(lambda: m.check_specification(tol, req, grid=args.grid))
    _cli_warnings(caught)
    if args.json:
        _print_json(
            {
                "machine": m.name,
                "requirement": req,
                "distribution": c.distribution,
                "holds": c.holds,
                "n": c.n,
                "min_probability": c.min_probability,
                "closed_form": c.closed_form,
                "grid_poses": len(c.poses),
                "min_closed_form": {
                    "position": float(np.nanmin(c.p_position)) if req["position"] else None,
                    "orientation": float(np.nanmin(c.p_orientation)) if eo else None,
                    "joint": float(np.nanmin(c.p_joint)) if req["joint"] else None,
                },
                "binding_poses": c.binding_poses,
                "monte_carlo": {
                    "position": c.mc_position,
                    "se_position": c.se_position,
                    "orientation": c.mc_orientation,
                    "se_orientation": c.se_orientation,
                    "joint": c.mc_joint,
                    "se_joint": c.se_joint,
                },
                "note": c.note,
                "units": {**cli_common.UNITS, "requirement": "mm (position), rad (orientation)"},
            }
        )
        return 0
    what = "worst case" if prob is None else f"P >= {prob:g}" + (" (joint: both met)" if args.joint else "")
    parts = ([f"|dp| <= {args.position_mm:g} mm"] if args.position_mm else []) + (
        [f"|dtheta| <= {args.orientation_deg:g} deg"] if eo else []
    )
    print(f"{m!r}: specification {args.spec} ({c.distribution}) against {' and '.join(parts)}, {what}")
    if prob is not None:
        lows = []
        if req["position"]:
            lows.append(f"P(|dp|) >= {np.nanmin(c.p_position):.6f}")
        if eo:
            lows.append(f"P(|dtheta|) >= {np.nanmin(c.p_orientation):.6f}")
        if req["joint"]:
            lows.append(f"P(both) >= {np.nanmin(c.p_joint):.6f}")
        print(f"closed form ({c.closed_form}) at {len(c.poses)} grid poses: " + ", ".join(lows))
    else:
        print(
            f"worst case at {len(c.poses)} grid poses: max |dp| {np.max(c.worst_case_position):.6f} mm, "
            f"max |dtheta| {math.degrees(np.max(c.worst_case_orientation)):.6f} deg"
        )
    print(f"exact-model Monte Carlo, {c.n} samples at each binding pose:")
    for j, pose in enumerate(c.binding_poses):
        vals = []
        for name, p_, se in (
            ("P(|dp|)", c.mc_position, c.se_position),
            ("P(|dtheta|)", c.mc_orientation, c.se_orientation),
            ("P(both)", c.mc_joint, c.se_joint),
        ):
            if not np.isnan(p_[j]):
                vals.append(f"{name} = {p_[j]:.5f} +- {se[j]:.5f}")
        print(f"  {_fmt_pose(pose)}  " + ", ".join(vals))
    print(f"the specification {'MEETS' if c.holds else 'DOES NOT MEET'} the requirement ({c.note})")
    return 0 if c.holds else 1


def cmd_tolerance(args) -> int:
    import pkmsens

    from .common import parse_pose

    if args.spec is not None:
        return cmd_spec_check(args)

    _number(args.length_mm, "--length-mm", "mm", MAX_POSITION_MM)
    _number(args.angle_deg, "--angle-deg", "deg", MAX_ANGLE_DEG)
    _number(args.position_mm, "--position-mm", "mm", MAX_POSITION_MM, zero_ok=True)
    _number(args.orientation_deg, "--orientation-deg", "deg", MAX_ANGLE_DEG, zero_ok=True)
    if args.top < 1:
        raise SystemExit(f"error: --top must be >= 1, got {args.top}")
    m = make_machine(args)
    p = parse_pose(args.pose, m) if args.pose else next(iter(m.points.values()))
    # Every number is computed before anything is printed: a failure prints one error line only.
    stack, caught = _recording()
    with stack:
        tol = _run(lambda: pkmsens.Tolerances(length=args.length_mm, angle=math.radians(args.angle_deg)))
        wc = _run(lambda: m.worst_case(p, tol))
        pp = po = None
        eo = None if args.orientation_deg is None else math.radians(args.orientation_deg)
        pj = None
        if args.position_mm is not None or args.orientation_deg is not None:
            pp, po = _run(lambda: m.probability(p, tol, position=args.position_mm, orientation=eo))
        if args.position_mm and eo:
            pj = _run(lambda: m.probability(p, tol, args.position_mm, eo, joint=True))
        c = _run(lambda: m.contributions(p, tol))
        qp, qo = _run(lambda: m.quantile(p, tol, np.array([0.5, 0.99])))
    _cli_warnings(caught, args.angle_deg)
    top = c.order_position[: args.top]
    if args.json:  # the same numbers in the library's units (mm, rad), labelled
        _print_json(
            {
                "machine": m.name,
                "dimensions": m.dimensions,
                "pose": p,
                "tolerances": {"length": tol.length, "angle": tol.angle, "k_sigma": tol.k_sigma},
                "worst_case": {
                    "position": wc.position,
                    "orientation": wc.orientation,
                    "position_bounds": wc.position_bounds,
                },
                "quantiles": {"q": [0.5, 0.99], "position": qp, "orientation": qo},
                "probability": {
                    "position_threshold": args.position_mm,
                    "position": pp,
                    "orientation_threshold": eo,
                    "orientation": po,
                    "joint": pj,
                },
                "contributions": [
                    {
                        "parameter": c.labels[k],
                        "variance_position": c.variance_position[k],
                        "worst_case_position": c.worst_case_position[k],
                        "variance_orientation": c.variance_orientation[k],
                        "worst_case_orientation": c.worst_case_orientation[k],
                    }
                    for k in top
                ],
                "units": {
                    **cli_common.UNITS,
                    "pose": "mm",
                    "dimensions": "mm",
                    "variance_position": "share of the variance (1)",
                    "variance_orientation": "share of the variance (1)",
                },
            }
        )
        return 0
    print(
        f"{m!r} at p = {_fmt_pose(p)} mm; tolerances {args.length_mm:g} mm, {args.angle_deg:g} deg "
        f"(normal errors, sigma = t / {tol.k_sigma:g})"
    )
    print(
        f"worst case: |dp| <= {wc.position:.5f} mm, |dtheta| <= {math.degrees(wc.orientation):.5f} deg "
        f"(cheap bounds {wc.position_bounds[0]:.5f} / {wc.position_bounds[1]:.5f} mm)"
    )
    print(
        f"quantiles of |dp|: 50 % {qp[0]:.5f} mm, 99 % {qp[1]:.5f} mm; of |dtheta|: 50 % "
        f"{math.degrees(qo[0]):.5f} deg, 99 % {math.degrees(qo[1]):.5f} deg"
    )
    if args.position_mm is not None:
        print(f"P(|dp| <= {args.position_mm:g} mm) = {pp:.6f}")
    if eo is not None:
        print(f"P(|dtheta| <= {args.orientation_deg:g} deg) = {po:.6f}")
    if pj is not None:
        print(f"P(both: |dp| <= {args.position_mm:g} mm and |dtheta| <= {args.orientation_deg:g} deg) = {pj:.6f}")
    print("\ntop contributions at p (share of the variance; worst-case contribution t_k |J_:k|):")
    print(f"  {'parameter':10s} {'var |dp|':>9s} {'wc dp (mm)':>11s} {'var |dth|':>10s} {'wc dth (deg)':>13s}")
    for k in top:
        print(
            f"  {c.labels[k]:10s} {c.variance_position[k]:9.4f} {c.worst_case_position[k]:11.6f} "
            f"{c.variance_orientation[k]:10.4f} {math.degrees(c.worst_case_orientation[k]):13.6f}"
        )
    return 0


def _allocate(args, m, quick=False):
    _number(args.position_mm, "--position-mm", "mm", MAX_POSITION_MM)
    _number(args.orientation_deg, "--orientation-deg", "deg", MAX_ANGLE_DEG)
    prob = parse_probability(args.probability)
    eo = None if args.orientation_deg is None else math.radians(args.orientation_deg)
    cost = load_cost(args.cost)
    bounds = load_bounds(getattr(args, "bounds", None))
    groups = getattr(args, "groups", "type")
    shift = getattr(args, "shift", 0.0)
    wrench = cli_common.parse_wrench(getattr(args, "wrench", None))
    if not (math.isfinite(shift) and 0.0 <= shift < 1.0):
        raise SystemExit(f"error: --shift must be in [0, 1) (a fraction of each tolerance), got {shift:g}")
    try:
        stack, caught = _recording()
        with stack:
            a = m.allocate_tolerances(
                position=args.position_mm,
                orientation=eo,
                probability=prob,
                groups=groups,
                cost=cost,
                bounds=bounds,
                distribution=getattr(args, "distribution", "normal"),
                k_sigma=getattr(args, "k_sigma", 3.0),
                grid=args.grid,
                check_samples=2000 if quick else 20000,
                joint=bool(getattr(args, "joint", False)),
                shift=shift,
                **({"verify_samples": 20000} if quick else {}),
                **({"wrench": wrench} if wrench is not None else {}),
            )
    except (ValueError, TypeError) as exc:
        if re.search(r"must be <= \S+ \(a tolerance in", str(exc)):
            # The requirement is met only by tolerances beyond the largest one pkmsens accepts.
            raise SystemExit(
                f"error: no allocation: the requirement (--position-mm {args.position_mm:g}"
                + ("" if args.orientation_deg is None else f", --orientation-deg {args.orientation_deg:g}")
                + ") is so loose that the tolerances meeting it exceed the largest tolerance pkmsens accepts; "
                "give a tighter requirement"
            ) from None
        raise SystemExit(f"error: {exc}") from None
    _cli_warnings(caught)
    return a


def _rounding(text: str):
    if text in ("R10", "IT", "none"):
        return text
    try:
        step = float(text)
    except ValueError:
        raise SystemExit(f"error: --rounding must be R10, IT, none or a step in mm, got {text!r}") from None
    if not (math.isfinite(step) and step > 0):
        raise SystemExit(f"error: --rounding step must be a finite number > 0 (mm), got {text!r}")
    return step


def cmd_allocate(args) -> int:
    from .._files import OutputError

    m = make_machine(args)
    rounding = _rounding(args.rounding)
    if args.spec_out is not None:
        from .._files import check_output_folder

        try:
            check_output_folder(args.spec_out, option="--spec-out")
        except OutputError as exc:
            raise SystemExit(f"error: {exc}") from None
    a = _allocate(args, m)
    spec = None
    if args.spec_out is not None:
        try:
            spec = a.specification(rounding=rounding)
            spec.write(args.spec_out)
        except (ValueError, TypeError) as exc:
            raise SystemExit(f"error: {exc}") from None
    req = a.requirement
    if args.json:  # mm and rad, labelled
        ch = a.check
        _print_json(
            {
                "machine": m.name,
                "requirement": req,
                "groups": {
                    name: {"tolerance": x, "members": list(a.group_members[name])} for name, x in a.groups.items()
                },
                "tolerances": dict(zip(a.tolerances.labels, a.tolerances.values)),
                "cost": a.cost,
                "cost_model": a.cost_model,
                "distribution": _distribution_words(a),
                "specification": None
                if spec is None
                else {"folder": str(args.spec_out), "rounding": spec.rounding, "holds": spec.check.holds},
                "baseline": {"factor": a.baseline.factor, "cost": a.baseline.cost},
                "cost_ratio": a.cost_ratio,
                "iterations": a.iterations,
                "active_poses": a.active_poses,
                "probability": None
                if a.probability is None
                else {"position": a.probability[0], "orientation": a.probability[1]},
                "worst_case": None
                if a.worst_case is None
                else {"position": a.worst_case.position, "orientation": a.worst_case.orientation},
                "joint_probability": a.joint_probability,
                "check": {
                    "model": ch.model,
                    "n": ch.n,
                    "holds": ch.holds,
                    "p_joint": ch.p_joint,
                    "se_joint": ch.se_joint,
                    "p_position": ch.p_position,
                    "se_position": ch.se_position,
                    "p_orientation": ch.p_orientation,
                    "se_orientation": ch.se_orientation,
                },
                "units": {**cli_common.UNITS, "groups": "mm (lengths) or rad (angles)", "cost": "cost units"},
            }
        )
        return 0
    what = "worst case" if req["probability"] is None else f"P >= {req['probability']:g}"
    if req["probability"] is not None and req["orientation"] is not None:
        what += ", both met together (joint)" if req.get("joint") else ", each met separately"
    extra = "" if req["orientation"] is None else f", |dtheta| <= {math.degrees(req['orientation']):g} deg"
    print(
        f"{m!r}: |dp| <= {req['position']:g} mm{extra} ({what}) over "
        f"the workspace; {len(a.groups)} groups, {a.iterations} iterations"
    )
    print(f"errors: {_distribution_words(a)}; cost: {a.cost_model.get('model')} {a.cost_model.get('formula', '')}")
    print(f"\n  {'group':8s} {'allocated':>12s} {'uniform':>12s}  unit")
    for name, unit, x, b in allocation_table(a):
        print(f"  {name:8s} {x:12.6f} {b:12.6f}  {unit}")
    print(
        f"\ncost {a.cost:.3f} against {a.baseline.cost:.3f} for uniform scaling (factor {a.baseline.factor:.4f} "
        f"of 0.05 mm / 0.03 deg): ratio {a.cost_ratio:.3f}"
    )
    print("active poses (mm):")
    for j, pose in enumerate(a.active_poses):
        if a.probability is not None:
            vals = [f"P(|dp|) = {a.probability[0][j]:.6f}"] if req["position"] is not None else []
            if req["orientation"] is not None:
                vals.append(f"P(|dtheta|) = {a.probability[1][j]:.6f}")
        else:
            vals = [f"max |dp| = {a.worst_case.position[j]:.6f} mm"]
            if req["orientation"] is not None:
                vals.append(f"max |dtheta| = {math.degrees(a.worst_case.orientation[j]):.6f} deg")
        if a.joint_probability is not None:
            vals.append(f"P(both) = {a.joint_probability[j]:.6f}")
        print(f"  {_fmt_pose(pose)}  " + ", ".join(vals))
    ch = a.check
    print(
        f"exact-model Monte Carlo check ({ch.n} samples per active pose): "
        f"{'holds' if ch.holds else 'DOES NOT HOLD'}"
        + (
            f"; P(|dp|) = {np.nanmin(ch.p_position):.4f} +- {ch.se_position[np.nanargmin(ch.p_position)]:.4f} at worst"
            if req["probability"] is not None and req["position"] is not None and len(ch.poses)
            else ""
        )
    )
    if spec is not None:
        print(
            f"specification ({spec.rounding}) written to {args.spec_out}: re-checked, "
            f"{'meets' if spec.check.holds else 'DOES NOT MEET'} the requirement ({spec.check.note})"
        )
    return 0


def _distribution_words(a) -> str:
    from .._synthesis import describe_distribution

    r = a.requirement
    return describe_distribution(
        r.get("distribution", a.tolerances.distribution), r.get("k_sigma", a.tolerances.k_sigma), r.get("shift") or 0.0
    )


def cmd_design_report(args) -> int:
    import matplotlib

    matplotlib.use("Agg")  # the command writes PNG files (importing the report changes no backend)
    from ..report import design

    return _design_report(args, design)


def _design_report(args, design) -> int:
    try:  # the folder first: a refused --out fails before the allocation
        folder = OutputFolder(args.out, command="design-report", force=bool(getattr(args, "force", False)))
    except OutputError as exc:
        raise SystemExit(f"error: {exc}") from None
    m = make_machine(args)
    if args.quick:
        args.grid = min(args.grid, 5)
    a = _allocate(args, m, quick=args.quick)
    try:
        design.build(m, a, folder, map_n=15 if args.quick else 41, dpi=50 if args.quick else design.DPI)
    except OutputError as exc:
        raise SystemExit(f"error: {exc}") from None
    except OSError as exc:
        raise SystemExit(f"error: cannot write the design report: {_describe(exc)}") from None
    if folder.moved_aside is not None:
        print(f"the previous {folder.dest} was moved to {folder.moved_aside}", file=sys.stdout)
    out = folder.dest
    print(f"design report written to {out / 'index.html'} (cost ratio {a.cost_ratio:.3f} against uniform scaling)")
    return 0
