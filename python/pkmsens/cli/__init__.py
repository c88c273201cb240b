"""Command line interface: ``pkmsens COMMAND --help`` (every command is listed by ``pkmsens --help``;
the conventions shared by every command are in pkmsens.cli.common)."""

# Conventions of every command: a command that prints a table also takes --json
# (add_json_option, print_json: the same data as one JSON document on stdout); progress bars
# are drawn only on a terminal (never when stderr is redirected, nor when TQDM_DISABLE is set;
# pkmsens._progress); a closed pipe (pkmsens ... | head) ends the command quietly (main). New
# commands live in their own module with a register(subparsers) function, added to
# build_parser with one line. Every parser is a cli_common.Parser (negative numbers are values);
# --machine/--dims come from cli_common.add_machine_options, '-' reads standard input, and the
# --json documents carry a units object and follow pkmsens/schemas/COMMAND.json.
from __future__ import annotations

import argparse
import errno
import os
import sys

import numpy as np

from .. import _core, _plugin
from .. import _machine as mach
from . import calibrate as cli_calibrate
from . import common as cli_common
from . import compare as cli_compare
from . import tolerance as cli_tolerance
from .common import Parser, add_json_option, add_machine_options, machine_names, parse_pose, print_json, with_units  # noqa: F401  (pkmsens.cli.print_json, ...)

DESCRIPTION = """\
pkmsens: sensitivity, tolerance and calibration analysis of Delta-linear parallel
kinematic machines (the Orthoglide, linear Delta / delta 3D printers).

Lengths are in mm and angles in degrees on the command line (options ending in
-mm and -deg); --json output is in mm and rad and says so in its units object.
A file option given as - reads standard input. Run 'pkmsens COMMAND --help' for
the options of a command, 'pkmsens completion bash' for shell completion."""


def _table(title, row_labels, col_labels, data, fmt="{:10.4f}") -> str:
    width = max(10, max(len(c) for c in col_labels) + 1)
    lines = [title, " " * 8 + "".join(c.rjust(width) for c in col_labels)]
    for label, row in zip(row_labels, data):
        lines.append(label.ljust(8) + "".join(fmt.format(x).rjust(width) for x in row))
    return "\n".join(lines)


def cmd_sensitivity(args) -> int:
    from .. import LINKAGE_PARAMETERS, ORIENTATION_PARAMETERS, POSITION_PARAMETERS

    m = cli_common.build_machine(args)
    p = parse_pose(args.pose, m)
    try:
        C = m.linkage_sensitivity(p)
        mu = m.mu(p)
        nu = m.nu(p)
        vtf = m.velocity_transmission_factors(p)
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None
    if args.json:
        print_json(
            {
                "machine": m.name,
                "dimensions": m.dimensions,
                "pose": p,
                "velocity_transmission_factors": vtf,
                "linkage_sensitivity": {
                    "rows": ["p_x", "p_y", "p_z"],
                    "columns": list(LINKAGE_PARAMETERS),
                    "values": C,
                },
                "mu": {"labels": [s[:-1] for s in POSITION_PARAMETERS[:11]], "values": mu},
                "nu": {"labels": [s[:-1] for s in ORIENTATION_PARAMETERS[:6]], "values": nu},
            }
            | {
                "units": {
                    **cli_common.UNITS,
                    "pose": "mm",
                    "dimensions": "mm",
                    "velocity_transmission_factors": "1",
                    "linkage_sensitivity": "mm/mm (lengths), mm/rad (angles)",
                    "mu": "mm/mm (lengths), mm/rad (angles)",
                    "nu": "rad/mm (lengths), rad/rad (angles)",
                }
            }
        )
        return 0
    print(f"{m!r} at p = ({p[0]:g}, {p[1]:g}, {p[2]:g}) mm")
    print(f"velocity transmission factors: {', '.join(f'{x:.4f}' for x in vtf)}\n")
    for leg in range(3):
        cols = list(LINKAGE_PARAMETERS[6 * leg : 6 * leg + 6])
        print(
            _table(
                f"Linkage sensitivity C = -A^-1 B, leg {leg + 1} (mm/mm)",
                ["p_x", "p_y", "p_z", "|p|"],
                cols,
                np.vstack([C[:, 6 * leg : 6 * leg + 6], np.linalg.norm(C[:, 6 * leg : 6 * leg + 6], axis=0)]),
            )
        )
        print()
    names = [s[:-1] for s in POSITION_PARAMETERS[:11]]
    print(_table("Position sensitivity indices mu_k (mm per mm, or mm per rad for angles)", ["mu"], names, [mu]))
    print()
    onames = [s[:-1] for s in ORIENTATION_PARAMETERS[:6]]
    print(
        _table(
            "Orientation sensitivity indices nu_r (rad per mm, or rad per rad for angles)",
            ["nu"],
            onames,
            [nu],
            fmt="{:10.5f}",
        )
    )
    return 0


def cmd_machines(args) -> int:
    infos = _core.machines()
    for info in infos:
        # The value each dimension really has in the machine built without arguments: a derived
        # dimension is computed from the others (derive checks that the file's default agrees).
        used = mach.machine(info["name"]).dimensions
        for d in info["dimensions"]:
            d["value"] = used[d["name"]]
    if args.json:
        print_json([with_units(info, dimensions="mm", workspace="mm", points="mm") for info in infos])
        return 0
    for info in infos:
        cls = getattr(mach, info["class_name"], None)
        how = f"pkmsens.{info['class_name']}()" if cls else f"pkmsens.machine({info['name']!r})"
        print(f"{info['name']}  ({how})")
        print(f"  {info['description']}")
        print(f"  machine file: {info['source']}")
        dims = ", ".join(
            f"{d['name']}={d['value']:g}{' (derived)' if d['derived'] else ''}" for d in info["dimensions"]
        )
        print(f"  dimensions (mm): {dims}")
        ws = info["workspace"]
        if ws["type"] == "box":
            print(f"  workspace: box {tuple(ws['lo'])} .. {tuple(ws['hi'])}")
        else:
            print(f"  workspace: cylinder radius {ws['radius']:g}, z in [{ws['lo'][2]:g}, {ws['hi'][2]:g}]")
        print("  points: " + ", ".join(f"{k}={tuple(v)}" for k, v in info["points"].items()))
    return 0


def cmd_reproduce(args) -> int:
    import matplotlib

    matplotlib.use("Agg")  # the command writes PNG files; a program may choose the backend
    from .. import _progress
    from ..report import reproduce

    # Bars only on a terminal and without TQDM_DISABLE, like everywhere else.
    args.no_progress = not _progress.enabled(not args.no_progress)
    return reproduce.main(args)


def build_parser() -> argparse.ArgumentParser:
    from .. import __version__

    ap = Parser(prog="pkmsens", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--version", action="version", version=f"pkmsens {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")

    s = sub.add_parser(
        "sensitivity",
        help="tables of C, mu and nu at one pose",
        description="Print the linkage sensitivity matrix C, the indices mu and nu "
        "and the velocity transmission factors at one pose.",
    )
    add_machine_options(s)
    s.add_argument("--pose", default="O", help="a named point (Q1, O, Q2 for the Orthoglide) or x,y,z in mm")
    add_json_option(s)
    s.set_defaults(func=cmd_sensitivity)

    s = sub.add_parser(
        "machines",
        help="list the available machines",
        description="List the available machines with their dimensions and points.",
    )
    add_json_option(s)
    s.set_defaults(func=cmd_machines)

    s = sub.add_parser(
        "reproduce",
        help="regenerate the paper's figures and tables",
        description="Write a report folder (HTML + Markdown, PNG/SVG figures, CSV/JSON data) "
        "regenerating every figure and table of the paper beside the paper's values.",
    )
    s.add_argument("--out", default="report", help="output folder (default: report)")
    s.add_argument("--quick", action="store_true", help="small grids and sample counts (for tests)")
    s.add_argument("--seed", type=int, default=0, help="Monte Carlo seed (default 0)")
    s.add_argument("--threads", type=int, default=0, help="threads for Monte Carlo (0: all cores)")
    s.add_argument("--format", choices=("png", "svg", "both"), default="png", help="figure files (default png)")
    s.add_argument(
        "--force",
        action="store_true",
        help="move an existing --out that pkmsens did not write aside (to OUT.old-TIMESTAMP) instead of refusing",
    )
    s.add_argument("--no-progress", action="store_true", help="no progress bars")
    s.set_defaults(func=cmd_reproduce)
    cli_tolerance.register(sub)
    cli_calibrate.register(sub)
    cli_compare.register(sub)
    s = sub.add_parser(
        "completion",
        help="print a shell completion script",
        description="Print a completion script for bash generated from the parser (the commands, their "
        "options, the choices of options, machine names and file names). Use it with\n"
        "  source <(pkmsens completion bash)\n"
        "or save it as ~/.local/share/bash-completion/completions/pkmsens.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    s.add_argument("shell", choices=("bash",), help="the shell (bash)")
    s.set_defaults(func=cmd_completion)
    _add_machine_file_options(sub)
    cli_common.mark_stdin_options(sub)
    return ap


def cmd_completion(args) -> int:
    sys.stdout.write(cli_common.bash_completion(build_parser()))
    return 0


def _add_machine_file_options(sub) -> None:
    """--machine-file FILE on every command that takes --machine (and on `machines`): the machine
    file is loaded at runtime (pkmsens.load_machine) and stands for --machine."""
    for name, parser in sub.choices.items():
        if "--machine" in parser._option_string_actions or name == "machines":
            parser.add_argument(
                "--machine-file",
                metavar="FILE",
                default=None,
                help="a machine file (.toml) loaded at runtime (compiled once, then cached); replaces --machine",
            )


def _load_machine_file(args) -> None:
    path = getattr(args, "machine_file", None)
    if path is None:
        return
    try:
        m = _plugin.load_machine(path)
    except (ValueError, TypeError) as exc:
        raise SystemExit(f"error: --machine-file {path}: {exc}") from None
    except ImportError as exc:
        raise SystemExit(f"error: --machine-file needs derive and sympy: {exc}") from None
    except OSError as exc:
        raise SystemExit(f"error: --machine-file {path}: {exc}") from None
    if hasattr(args, "machine"):
        args.machine = m.name


_OUTPUT_ERRNOS = {errno.ENOSPC, errno.EIO, errno.EBADF, errno.EDQUOT, errno.EFBIG, errno.EINVAL}


def _silence_stdout() -> None:
    """Point file descriptor 1 at /dev/null, so that Python's own flush at exit cannot fail
    again (the recipe of the Python docs on SIGPIPE)."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        return  # not a real file (a test's capture): nothing is flushed at exit
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, fd)
    os.close(devnull)


def _stdout_usable() -> bool:
    if sys.stdout is None:
        return False
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        return True  # a file-like object (a test's capture)
    try:
        os.fstat(fd)
    except OSError:
        return False
    return True


def main(argv=None) -> int:
    """Run one command; returns the exit status (0, 1 with an ``error: ...`` line on stderr,
    2 for a usage error). Standard output closed (``>&-``) or unwritable (``/dev/full``) is an
    error line and status 1; a reader that went away (``| head``) ends the command quietly."""
    if not _stdout_usable():
        if sys.stderr is not None:
            print("error: standard output is closed; nothing was done", file=sys.stderr)
        return 1
    stdin_path = None
    try:
        args = build_parser().parse_args(argv)
        with cli_common.stdin_inputs(args) as stdin_path:
            _load_machine_file(args)
            cli_common.resolve_machine(args)
            with cli_common.units_in_degrees(args):
                status = args.func(args)
            sys.stdout.flush()
    except SystemExit as exc:
        if stdin_path is not None and isinstance(exc.code, str):
            raise SystemExit(cli_common.stdin_message(exc.code, stdin_path)) from None
        raise
    except BrokenPipeError:
        # The reader went away (pkmsens ... | head): no traceback, and no second error when
        # Python flushes stdout at exit.
        _silence_stdout()
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        if exc.filename is None and exc.errno in _OUTPUT_ERRNOS:  # a write to stdout failed
            _silence_stdout()
            print(f"error: cannot write to standard output: {exc.strerror or exc}", file=sys.stderr)
            return 1
        where = f": {exc.filename}" if exc.filename else ""
        print(f"error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 1
    return status


if __name__ == "__main__":
    sys.exit(main())
