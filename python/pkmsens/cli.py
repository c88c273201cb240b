"""Command line interface: ``pkmsens COMMAND --help``.

Commands:
  sensitivity   labelled tables of the linkage matrix C, mu and nu at one pose
  machines      the available machines, their dimensions and named points
  reproduce     regenerate every figure and table of the paper into a report folder
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from . import _machine as mach
from . import _core
from . import cli_tolerance


def machine_names() -> list[str]:
    return [info["name"] for info in _core.machines()]


def parse_pose(text: str, machine) -> np.ndarray:
    """A named point of the machine (Q2) or x,y,z in mm."""
    if text in machine.points:
        return machine.points[text]
    try:
        values = [float(s) for s in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 3:
        names = ", ".join(machine.points)
        raise SystemExit(f"error: --pose must be a named point ({names}) or x,y,z in mm, got {text!r}")
    return np.array(values)


def _table(title, row_labels, col_labels, data, fmt="{:10.4f}") -> str:
    width = max(10, max(len(c) for c in col_labels) + 1)
    lines = [title, " " * 8 + "".join(c.rjust(width) for c in col_labels)]
    for label, row in zip(row_labels, data):
        lines.append(label.ljust(8) + "".join(fmt.format(x).rjust(width) for x in row))
    return "\n".join(lines)


def cmd_sensitivity(args) -> int:
    from . import LINKAGE_PARAMETERS, ORIENTATION_PARAMETERS, POSITION_PARAMETERS

    if args.machine not in machine_names():
        raise SystemExit(f"error: unknown machine {args.machine!r}; available: {', '.join(machine_names())}")
    m = mach.machine(args.machine)
    p = parse_pose(args.pose, m)
    try:
        C = m.linkage_sensitivity(p)
        mu = m.mu(p)
        nu = m.nu(p)
        vtf = m.velocity_transmission_factors(p)
    except ValueError as exc:
        raise SystemExit(f"error: {exc}")
    print(f"{m!r} at p = ({p[0]:g}, {p[1]:g}, {p[2]:g}) mm")
    print(f"velocity transmission factors: {', '.join(f'{x:.4f}' for x in vtf)}\n")
    for leg in range(3):
        cols = list(LINKAGE_PARAMETERS[6 * leg:6 * leg + 6])
        print(_table(f"Linkage sensitivity C = -A^-1 B, leg {leg + 1} (mm/mm)",
                     ["p_x", "p_y", "p_z", "|p|"], cols,
                     np.vstack([C[:, 6 * leg:6 * leg + 6], np.linalg.norm(C[:, 6 * leg:6 * leg + 6], axis=0)])))
        print()
    names = [s[:-1] for s in POSITION_PARAMETERS[:11]]
    print(_table("Position sensitivity indices mu_k (mm per mm, or mm per rad for angles)",
                 ["mu"], names, [mu]))
    print()
    onames = [s[:-1] for s in ORIENTATION_PARAMETERS[:6]]
    print(_table("Orientation sensitivity indices nu_r (rad per mm, or rad per rad for angles)",
                 ["nu"], onames, [nu], fmt="{:10.5f}"))
    return 0


def cmd_machines(args) -> int:
    for info in _core.machines():
        cls = getattr(mach, info["class_name"], None)
        how = f"pkmsens.{info['class_name']}()" if cls else f"pkmsens.machine({info['name']!r})"
        print(f"{info['name']}  ({how})")
        print(f"  {info['description']}")
        print(f"  machine file: {info['source']}")
        dims = ", ".join(f"{d['name']}={d['default']:g}{' (derived)' if d['derived'] else ''}"
                         for d in info["dimensions"])
        print(f"  dimensions (mm): {dims}")
        ws = info["workspace"]
        if ws["type"] == "box":
            print(f"  workspace: box {tuple(ws['lo'])} .. {tuple(ws['hi'])}")
        else:
            print(f"  workspace: cylinder radius {ws['radius']:g}, z in [{ws['lo'][2]:g}, {ws['hi'][2]:g}]")
        print("  points: " + ", ".join(f"{k}={tuple(v)}" for k, v in info["points"].items()))
    return 0


def cmd_reproduce(args) -> int:
    from .report import reproduce

    return reproduce.main(args)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="pkmsens", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")

    s = sub.add_parser("sensitivity", help="tables of C, mu and nu at one pose",
                       description="Print the linkage sensitivity matrix C, the indices mu and nu "
                                   "and the velocity transmission factors at one pose.")
    s.add_argument("--machine", default="orthoglide", help="machine name (see `pkmsens machines`)")
    s.add_argument("--pose", default="O", help="a named point (Q1, O, Q2 for the Orthoglide) or x,y,z in mm")
    s.set_defaults(func=cmd_sensitivity)

    s = sub.add_parser("machines", help="list the available machines",
                       description="List the available machines with their dimensions and points.")
    s.set_defaults(func=cmd_machines)

    s = sub.add_parser("reproduce", help="regenerate the paper's figures and tables",
                       description="Write a report folder (HTML + Markdown, PNG figures, CSV/JSON data) "
                                   "regenerating every figure and table of the paper beside the paper's values.")
    s.add_argument("--out", default="report", help="output folder (default: report)")
    s.add_argument("--quick", action="store_true", help="small grids and sample counts (for tests)")
    s.add_argument("--seed", type=int, default=0, help="Monte Carlo seed (default 0)")
    s.add_argument("--threads", type=int, default=0, help="threads for Monte Carlo (0: all cores)")
    s.add_argument("--format", choices=("png", "svg", "both"), default="png", help="figure files (default png)")
    s.add_argument("--force", action="store_true", help="replace --out even if it is not a pkmsens report")
    s.add_argument("--no-progress", action="store_true", help="no progress bars")
    s.set_defaults(func=cmd_reproduce)
    cli_tolerance.register(sub)
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
