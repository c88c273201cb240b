"""``pkmsens compare A B C``: machines side by side on an equal footing (pkmsens.compare; degrees
only here, always labelled; the library works in mm and rad)."""

from __future__ import annotations

import math
import re
import sys

from . import common as cli_common
from . import tolerance as T

MACHINE_FILE = re.compile(r"^[^\x00-\x1f]{1,4096}\.toml$")  # a path ending in .toml, no control characters
MACHINE_SPEC = re.compile(r"^([a-z][a-z0-9_]{0,63})(?::(.*))?$")  # NAME or NAME:L=400,d=80


def register(sub) -> None:
    """Adds the command compare to the subparsers `sub`."""
    s = T._parser(
        sub,
        "compare",
        help="compare machines side by side on an equal footing",
        description="Compare machines on an equal footing (the same workspace volume, or the same "
        "smallest velocity transmission factor then the same volume): sensitivity indices mu and nu, "
        "the linear-vs-exact model gap, the worst case and the probability for the same tolerances, "
        "the cheapest tolerances that meet the same requirement, the dominant error types, and which "
        "machine is least sensitive (docs/compare.md).",
        epilog="machines: a built-in name (see `pkmsens machines`), NAME:dim=value,... for other\n"
        "dimensions (orthoglide:L=400), or a machine file FILE.toml (loaded at runtime, as\n--machine-file FILE).\n\n"
        "example:\n  pkmsens compare orthoglide orthoglide:L=400 linear_delta --grid 5\n"
        "  pkmsens compare orthoglide linear_delta --footing vtf --out comparison",
    )
    s.add_argument("machines", nargs="*", metavar="MACHINE", help="machines to compare (see below)")
    s.add_argument(
        "--machine-file",
        action="append",
        dest="machine_files",
        default=[],
        metavar="FILE",
        help="a machine file (.toml) loaded at runtime, compared after the MACHINEs (repeatable)",
    )
    s.add_argument(
        "--footing",
        choices=("workspace", "vtf"),
        default="workspace",
        help="equal footing: the declared workspaces (default) or each resized to the same smallest VTF; "
        "both then scaled to the same volume",
    )
    s.add_argument(
        "--workspace-scale-mm",
        default="200",
        help="side of the cube whose volume every compared region gets (mm, default 200), or 'none' (as given)",
    )
    s.add_argument("--vtf", type=float, default=None, help="with --footing vtf: the smallest VTF (default 0.5)")
    s.add_argument("--length-mm", type=float, default=0.05, help="tolerance of every length (mm, default 0.05)")
    s.add_argument("--angle-deg", type=float, default=0.03, help="tolerance of every angle (deg, default 0.03)")
    s.add_argument("--k-sigma", type=float, default=3.0, help="t = k sigma of the normal errors (default 3)")
    s.add_argument("--position-mm", default="0.3", help="requirement on |dp| (mm, default 0.3), or 'none'")
    s.add_argument("--orientation-deg", default="0.25", help="requirement on |dtheta| (deg, default 0.25), or 'none'")
    s.add_argument(
        "--probability", default="0.99", help="required probability in (0, 1), or 'worst' (worst case; default 0.99)"
    )
    s.add_argument("--grid", type=int, default=11, help="grid points per axis of each workspace (2 to 21, default 11)")
    s.add_argument("--gap-samples", type=int, default=200, help="draws per pose for the model gap (default 200)")
    s.add_argument(
        "--check-samples",
        type=int,
        default=2000,
        help="exact Monte Carlo samples of each synthesis check (default 2000)",
    )
    s.add_argument("--seed", type=int, default=0, help="seed of the draws (default 0)")
    s.add_argument("--no-synthesis", action="store_true", help="skip the tolerance synthesis")
    s.add_argument(
        "--wrench",
        default=None,
        metavar="FX,FY,FZ[,MX,MY,MZ]",
        help="a working load at the tool point (N, N mm): each machine's largest deflection under it, and its "
        "synthesis with the deflection taken off the requirement (machines with elastic data)",
    )
    s.add_argument(
        "--stiffness-n-per-mm",
        type=float,
        default=None,
        help="required smallest translational stiffness over the workspace (N/mm)",
    )
    s.add_argument("--deflection-mm", type=float, default=None, help="allowed largest deflection under --wrench (mm)")
    s.add_argument(
        "--stiffness", action="store_true", help="compare the stiffness too (without a load or a requirement)"
    )
    s.add_argument("--out", default=None, metavar="DIR", help="also write a page with the figures into DIR")
    s.add_argument("--format", choices=("png", "svg", "both"), default="png", help="figure files of --out")
    s.add_argument(
        "--force",
        action="store_true",
        help="move an existing --out that pkmsens did not write aside (to OUT.old-TIMESTAMP) instead of refusing",
    )
    T._json_option(s)
    s.set_defaults(func=cmd_compare)


def _number_or_none(text: str, option: str, none_words=("none",)):
    if text.strip().lower() in none_words:
        return None
    try:
        return float(text)
    except ValueError:
        raise SystemExit(
            f"error: {option} must be a number or {' or '.join(map(repr, none_words))}, got {text!r}"
        ) from None


def parse_machine(text: str):
    """A MACHINE argument by whitelist: a built-in name, NAME:dim=value,..., or a path FILE.toml."""
    from .. import _core
    from .. import _machine as mach

    infos = {i["name"]: i for i in _core.machines()}
    m = MACHINE_SPEC.match(text)
    if m and m.group(1) in infos:
        name, dims_text = m.group(1), m.group(2)
        try:
            dims = T.parse_dims(dims_text) if dims_text else {}
        except SystemExit as exc:  # the shared --dims message, said of this MACHINE argument
            why = str(exc.code).removeprefix("error: ").removeprefix("--dims ")
            raise SystemExit(f"error: {text}: {why}") from None
        allowed = [d["name"] for d in infos[name]["dimensions"]]
        for key in dims:
            if key not in allowed:
                raise SystemExit(f"error: {text}: unknown dimension {key!r} for {name}; allowed: {', '.join(allowed)}")
        try:
            return mach.machine(name, **dims)
        except (TypeError, ValueError) as exc:
            raise SystemExit(f"error: {text}: {exc}") from None
    if MACHINE_FILE.match(text):
        return text  # compare() loads it (pkmsens.load_machine) or says why it cannot
    raise SystemExit(
        f"error: unknown machine {text!r}; give a built-in name ({', '.join(infos)}), NAME:dim=value,... "
        "or a machine file ending in .toml"
    )


def _print_table(t: dict) -> None:
    header, rows = t["header"], t["rows"]
    widths = [max(len(str(h)), *(len(str(r[j])) for r in rows)) for j, h in enumerate(header)]
    print(t["title"])
    print("  ".join(str(h).ljust(w) for h, w in zip(header, widths)).rstrip())
    for r in rows:
        print("  ".join(str(x).ljust(w) for x, w in zip(r, widths)).rstrip())
    print(f"({t['note']})\n")


def cmd_compare(args) -> int:
    import pkmsens

    from .._files import OutputError, OutputFolder

    texts = list(args.machines) + list(args.machine_files)
    if not texts:
        raise SystemExit("error: give at least one MACHINE (a name, NAME:dim=value,... or FILE.toml) or --machine-file")
    if len(texts) > 32:
        raise SystemExit(f"error: at most 32 machines, got {len(texts)}")
    for path in args.machine_files:
        if not MACHINE_FILE.match(path):
            raise SystemExit(f"error: --machine-file must be a path ending in .toml, got {path!r}")
    folder = None
    if args.out is not None:
        try:  # the folder first: a refused --out fails before the computation
            folder = OutputFolder(args.out, command="compare", force=bool(args.force))
        except OutputError as exc:
            raise SystemExit(f"error: {exc}") from None
    machines = [parse_machine(t) for t in args.machines] + list(args.machine_files)
    scale = _number_or_none(args.workspace_scale_mm, "--workspace-scale-mm")
    position = _number_or_none(args.position_mm, "--position-mm")
    orientation = _number_or_none(args.orientation_deg, "--orientation-deg")
    probability = T.parse_probability(args.probability)
    # The options in the command's own units and names (the library would name its arguments).
    for option, value in (
        ("--workspace-scale-mm", scale),
        ("--position-mm", position),
        ("--orientation-deg", orientation),
        ("--vtf", args.vtf),
    ):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise SystemExit(f"error: {option} must be finite and > 0, got {value:g}")
    if position is None and orientation is None:
        raise SystemExit("error: give --position-mm and/or --orientation-deg (not both 'none')")
    if probability is not None and not 0 < probability < 1:
        raise SystemExit(f"error: --probability must be in (0, 1) or 'worst', got {probability:g}")
    if not 2 <= args.grid <= 21:
        raise SystemExit(f"error: --grid must be in [2, 21], got {args.grid}")
    for option, value, least in (("--gap-samples", args.gap_samples, 2), ("--check-samples", args.check_samples, 1)):
        if value < least:
            raise SystemExit(f"error: {option} must be >= {least}, got {value}")
    wrench = cli_common.parse_wrench(args.wrench)
    for option, value in (("--stiffness-n-per-mm", args.stiffness_n_per_mm), ("--deflection-mm", args.deflection_mm)):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise SystemExit(f"error: {option} must be finite and > 0, got {value:g}")
    if args.deflection_mm is not None and wrench is None:
        raise SystemExit("error: --deflection-mm needs --wrench (the load whose deflection it bounds)")
    if args.vtf is not None and args.footing != "vtf":
        raise SystemExit("error: --vtf is only used with --footing vtf")
    stack, caught = T._recording()
    with stack:
        try:
            tol = pkmsens.Tolerances(length=args.length_mm, angle=math.radians(args.angle_deg), k_sigma=args.k_sigma)
            c = pkmsens.compare(
                machines,
                workspace_scale=scale,
                tolerances=tol,
                footing=args.footing,
                vtf=args.vtf,
                requirement={
                    "position": position,
                    "orientation": None if orientation is None else math.radians(orientation),
                    "probability": probability,
                    **({"stiffness": args.stiffness_n_per_mm} if args.stiffness_n_per_mm is not None else {}),
                    **({"deflection": args.deflection_mm} if args.deflection_mm is not None else {}),
                },
                stiffness=bool(args.stiffness),
                wrench=wrench,
                grid=args.grid,
                synthesis=not args.no_synthesis,
                check_samples=args.check_samples,
                gap_samples=args.gap_samples,
                seed=args.seed,
            )
        except (ValueError, TypeError, OverflowError) as exc:
            raise SystemExit(f"error: {exc}") from None
        except ImportError as exc:  # a machine file needs derive and sympy (pkmsens[derive])
            raise SystemExit(f"error: machine files need derive and sympy: {exc}") from None
    T._cli_warnings(caught, args.angle_deg)
    if folder is not None:
        import matplotlib

        matplotlib.use("Agg")  # the command writes figure files
        from ..report import compare as page

        try:
            root = folder.open()
            try:
                page.write_folder(root, c, args.format)
                folder.commit({"machines": list(c.labels)})
            except BaseException:
                folder.discard()
                raise
        except OutputError as exc:
            raise SystemExit(f"error: {exc}") from None
        except OSError as exc:
            raise SystemExit(f"error: cannot write the comparison: {exc.strerror or exc}") from None
    if args.json:
        from .common import UNITS, print_json

        d = c.to_dict()
        d["units"] = {**UNITS, **d.get("units", {})}  # the document's units, then each quantity's
        print_json(d)
    else:
        for q in c.QUANTITIES:
            if q == "synthesis" and args.no_synthesis:
                continue
            _print_table(c.table(q))
        print("Conclusion: " + c.conclusion)
        print("CPU time per machine (s): " + ", ".join(f"{lab} {t:.2f}" for lab, t in zip(c.labels, c.cpu_seconds)))
    if folder is not None:
        if folder.moved_aside is not None:
            print(f"the previous {folder.dest} was moved to {folder.moved_aside}", file=sys.stderr)
        print(f"comparison written to {folder.dest / 'index.html'}", file=sys.stderr if args.json else sys.stdout)
    return 0
