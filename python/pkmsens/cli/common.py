"""The shared parser layer of the ``pkmsens`` command line: the bottom of the pkmsens.cli package
(every command module imports it; it imports none of them).

Every command's parser is a :class:`Parser`, so that the conventions hold everywhere:

* negative numbers are values, never options (``--pose -73.21,-73.21,-73.21``): no option of
  pkmsens looks like ``-<digit>`` or ``-.``;
* ``--machine NAME`` (default :data:`DEFAULT_MACHINE`, or what ``--machine-file FILE`` /
  ``--klipper printer.cfg`` give) and ``--dims NAME=VALUE[,NAME=VALUE...]`` (repeatable; mm; parsed
  by whitelist: the machine's own dimension names, finite numbers > 0) on every command that takes
  a machine (:func:`add_machine_options`, :func:`machine_dims`);
* ``-`` for standard input on every option that reads a file (:data:`STDIN_OPTIONS`): the input
  is read once, at most :data:`STDIN_LIMIT` bytes, into a private temporary file that the
  command's own reader then checks as usual (:func:`stdin_inputs`);
* the library's radians warning (pkmsens.UnitsWarning) is said in degrees, naming the degree
  option the user typed (:func:`units_in_degrees`);
* ``--json`` output labels its units (a ``units`` object) and follows the schema of the command,
  ``pkmsens/schemas/COMMAND.json`` (docs/cli.md#json-output);
* ``pkmsens completion bash`` prints a bash completion script generated from the parser.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import re
import shlex
import shutil
import sys
import tempfile
import warnings

import numpy as np

DEFAULT_MACHINE = "orthoglide"

# "-<digit or .>..." is a value (a negative number or coordinate), never an option.
NEGATIVE_VALUE = re.compile(r"^-[\d.]")


class Parser(argparse.ArgumentParser):
    """The argument parser of pkmsens and of each of its commands: negative numbers as values."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_VALUE


# ---- --machine and --dims ------------------------------------------------------------------------
def add_machine_options(parser, *, klipper: bool = False, dims_help: str | None = None) -> None:
    """--machine NAME (default: DEFAULT_MACHINE; with ``klipper``, none when --klipper gives the
    machine) and --dims NAME=VALUE[,NAME=VALUE...] (repeatable, mm). --machine-file FILE is added
    to every parser with --machine by cli.build_parser."""
    extra = "; not needed with --klipper" if klipper else ""
    parser.add_argument(
        "--machine",
        default=None,
        help=f"machine name (see `pkmsens machines`; default {DEFAULT_MACHINE}{extra})",
    )
    parser.add_argument(
        "--dims",
        action="append",
        default=None,
        metavar="NAME=VALUE",
        help=dims_help
        or "dimensions of the machine in mm, e.g. L=320,d=80 (repeatable; names: the machine's dimensions)",
    )


def resolve_machine(args) -> None:
    """args.machine after parsing: the default machine when none was given (and no --klipper or
    --given printer.cfg gives it)."""
    if not hasattr(args, "machine") or args.machine is not None:
        return
    if getattr(args, "klipper", None):
        return
    given = getattr(args, "given", None)
    if given and str(given).endswith(".cfg"):
        return
    args.machine = DEFAULT_MACHINE


_NAME = re.compile(r"[A-Za-z_]\w{0,63}")


def dims_items(items) -> list[str]:
    """The NAME=VALUE items of --dims (a list of the repeated option's texts, or one text), each
    text split at its commas."""
    if items is None:
        return []
    if isinstance(items, str):
        items = [items]
    out = []
    for text in items:
        if not isinstance(text, str):
            raise SystemExit(f"error: --dims {text!r}: expected NAME=VALUE (mm), e.g. L=320,d=80")
        if text.strip():  # an empty --dims "" gives no dimension (a stray comma is an error)
            out += text.split(",")
    return out


def parse_dims(items, allowed=None, what: str | None = None, option: str = "--dims") -> dict:
    """--dims NAME=VALUE[,NAME=VALUE...] by whitelist: a name (letters, digits, _), one of
    ``allowed`` when given (the machine ``what``'s dimensions), a finite number > 0 (mm), each
    name once. Returns {name: value}."""
    dims: dict = {}
    for item in dims_items(items):
        name, eq, text = item.partition("=")
        name = name.strip()
        if not eq or "=" in text or not _NAME.fullmatch(name):
            raise SystemExit(
                f"error: {option} {item!r}: expected NAME=VALUE (mm), e.g. L=320,d=80 (pairs separated by commas)"
            )
        if allowed is not None and name not in allowed:
            of = f" of {what}" if what else ""
            raise SystemExit(f"error: {option}: unknown dimension {name!r}{of}; allowed: {', '.join(allowed)}")
        try:
            value = float(text)
        except ValueError:
            raise SystemExit(f"error: {option} {name}: {text.strip()!r} is not a number (mm)") from None
        if not (math.isfinite(value) and value > 0):
            raise SystemExit(f"error: {option} {name}: must be a finite length > 0 (mm), got {text.strip()!r}")
        if name in dims:
            raise SystemExit(f"error: {option} {name} given twice")
        dims[name] = value
    return dims


MAX_WRENCH = 1e7  # N and N mm: far beyond any machine's load


def parse_wrench(text, option: str = "--wrench"):
    """--wrench FX,FY,FZ[,MX,MY,MZ] by whitelist: 3 or 6 finite numbers (N, then N mm) about the
    tool point P in the base frame; None when not given. Returns a list of 6 floats."""
    if text is None:
        return None
    items = [t.strip() for t in str(text).split(",")]
    if len(items) not in (3, 6):
        raise SystemExit(
            f"error: {option} {text!r}: expected 3 forces FX,FY,FZ (N) or 6 values FX,FY,FZ,MX,MY,MZ (N, N mm), "
            f"got {len(items)} values"
        )
    out = []
    for name, item in zip(("FX", "FY", "FZ", "MX", "MY", "MZ"), items):
        try:
            value = float(item)
        except ValueError:
            raise SystemExit(f"error: {option} {name}: {item!r} is not a number") from None
        if not (math.isfinite(value) and abs(value) <= MAX_WRENCH):
            raise SystemExit(
                f"error: {option} {name}: must be a finite number of magnitude <= {MAX_WRENCH:g}, got {item!r}"
            )
        out.append(value)
    out += [0.0] * (6 - len(out))
    if not any(out):
        raise SystemExit(f"error: {option}: every component is zero (give a load, or leave the option out)")
    return out


def machine_names() -> list[str]:
    from .. import _core

    return [info["name"] for info in _core.machines()]


def dimension_names(name: str) -> list[str]:
    from .. import _core

    return [d["name"] for info in _core.machines() if info["name"] == name for d in info["dimensions"]]


def check_machine_name(name: str) -> None:
    names = machine_names()
    if name not in names:
        raise SystemExit(f"error: unknown machine {name!r}; available: {', '.join(names)}")


def machine_dims(args) -> dict:
    """The --dims of the command line for --machine (checked by whitelist)."""
    check_machine_name(args.machine)
    return parse_dims(getattr(args, "dims", None), dimension_names(args.machine), args.machine)


def build_machine(args):
    """The machine of --machine (or --machine-file) with its --dims."""
    from .. import _machine as mach

    dims = machine_dims(args)
    try:
        return mach.machine(args.machine, **dims)
    except (TypeError, ValueError) as exc:
        raise SystemExit(f"error: --dims: {exc}") from None


# ---- '-' for standard input ---------------------------------------------------------------------
# The options that read a file, by argparse dest: (option, how the content's format is told).
STDIN_OPTIONS = {
    "measurements": ("--measurements", "csv"),
    "given": ("--given", "csv-or-cfg"),
    "klipper": ("--klipper", "cfg"),
    "prior": ("--prior", "toml-or-csv"),
    "spec": ("--spec", "csv"),
    "cost": ("--cost", "json-or-toml"),
    "bounds": ("--bounds", "json-or-toml"),
    "machine_file": ("--machine-file", "toml"),
}
STDIN_LIMIT = 1 << 28  # bytes: the largest input any reader accepts (Measurements.load_csv)
STDIN_NAME = "<stdin>"


def mark_stdin_options(sub) -> None:
    """Adds "- reads standard input" to the help of every option of STDIN_OPTIONS (the
    subparsers ``sub`` of cli.build_parser)."""
    for parser in sub.choices.values():
        for action in parser._actions:
            if action.dest in STDIN_OPTIONS and action.option_strings and action.help:
                if action.option_strings[-1] == STDIN_OPTIONS[action.dest][0]:
                    action.help += " (- reads standard input)"


def _suffix(kind: str, data: bytes) -> str:
    text = data[:65536].decode("utf-8", "replace").lstrip("\ufeff")
    lines = [s.strip() for s in text.splitlines() if s.strip() and not s.strip().startswith(("#", ";"))]
    first = lines[0] if lines else ""
    if kind in ("csv", "cfg", "toml"):
        return "." + kind
    if kind == "csv-or-cfg":  # a printer.cfg has [sections]
        return ".cfg" if any(s.startswith("[") for s in lines) else ".csv"
    if kind == "toml-or-csv":  # TOML: key = value or [table]; CSV: a header of names
        return ".toml" if first.startswith("[") or "=" in first else ".csv"
    if kind == "json-or-toml":
        return ".json" if first.startswith("{") else ".toml"
    raise AssertionError(kind)


def _read_stdin(limit: int) -> bytes:
    stream = getattr(sys.stdin, "buffer", None)
    if stream is None:
        if sys.stdin is None:
            raise SystemExit("error: standard input is closed; '-' cannot be read")
        data = sys.stdin.read(limit + 1)
        data = data.encode("utf-8") if isinstance(data, str) else data
    else:
        data = stream.read(limit + 1)
    if len(data) > limit:
        raise SystemExit(f"error: standard input has more than the limit of {limit} bytes")
    return data


@contextlib.contextmanager
def stdin_inputs(args):
    """Replaces the file option given as ``-`` (at most one per command) by a private temporary
    copy of standard input, removed afterwards; error messages name it <stdin>."""
    dashes = [dest for dest in STDIN_OPTIONS if getattr(args, dest, None) == "-"]
    if not dashes:
        yield None
        return
    if len(dashes) > 1:
        names = " and ".join(STDIN_OPTIONS[d][0] for d in dashes)
        raise SystemExit(f"error: only one option can read standard input ('-'); got {names}")
    dest = dashes[0]
    option, kind = STDIN_OPTIONS[dest]
    data = _read_stdin(STDIN_LIMIT)
    folder = tempfile.mkdtemp(prefix="pkmsens-stdin-")  # mode 0700, only this user
    path = os.path.join(folder, "stdin" + _suffix(kind, data))
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o600)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        setattr(args, dest, path)
        yield path
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def stdin_message(text: str, path: str | None) -> str:
    """An error message with the temporary copy of standard input named <stdin>."""
    if path is None or not isinstance(text, str):
        return text
    return text.replace(path, STDIN_NAME)


# ---- the units warning in degrees ----------------------------------------------------------------
def degree_options(args) -> list[tuple[str, float]]:
    """(option, value) of the options in degrees given (dest ending in _deg), largest first."""
    out = []
    for dest, value in vars(args).items():
        if dest.endswith("_deg") and isinstance(value, (int, float)) and math.isfinite(value):
            out.append(("--" + dest.replace("_", "-"), float(value)))
    return sorted(out, key=lambda t: -abs(t[1]))


@contextlib.contextmanager
def units_in_degrees(args):
    """While a command runs: the library's UnitsWarning (angles above ANGLE_WARNING rad) said as a
    ``warning:`` line about the degree option that caused it (never of radians or np.deg2rad);
    one that no degree option explains (a file in rad) is printed as ``warning: TEXT``, each once.
    Other warnings are shown (or raised, under ``-W error``) as usual."""
    from .._tolerance import ANGLE_WARNING, UnitsWarning

    limit_deg = math.degrees(ANGLE_WARNING)
    big = [(o, v) for o, v in degree_options(args) if abs(v) > limit_deg]
    said = set()
    previous = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if not (isinstance(category, type) and issubclass(category, UnitsWarning)):
            return previous(message, category, filename, lineno, file, line)
        if big:
            option, value = big[0]
            text = (
                f"warning: {option} {value:g} deg is an unusually large angle (above {limit_deg:.3g} deg); "
                f"{option} is in degrees: check the value"
            )
        else:
            text = f"warning: {message}"
        if text not in said:
            said.add(text)
            print(text, file=sys.stderr)

    with warnings.catch_warnings():  # restores the filters and showwarning afterwards
        warnings.simplefilter("always", UnitsWarning)  # each one reaches show (which says it once)
        warnings.showwarning = show
        yield


# ---- JSON -------------------------------------------------------------------------------------------
#: The ``units`` object of every --json document: lengths in mm, angles in rad (the library's units;
#: the command line's degree options are converted), probabilities and shares as fractions.
UNITS = {"length": "mm", "angle": "rad", "probability": "1"}


def with_units(data: dict, **extra) -> dict:
    """data with a ``units`` object (UNITS and the command's own entries) added at the end."""
    out = dict(data)
    out["units"] = {**UNITS, **extra}
    return out


def schema_path(command: str) -> str:
    """The JSON Schema (draft 2020-12) of ``pkmsens COMMAND --json``."""
    return os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "schemas", f"{command}.json")


# ---- shell completion ---------------------------------------------------------------------------
_FILE_METAVARS = re.compile(r"FILE|DIR|\.csv|\.cfg|\.toml", re.IGNORECASE)


def _words(parser) -> dict:
    """{"options": [...], "choices": {option: [...]}, "files": [options], "dirs": [options]} of a
    parser (options: its long options and the choices of its positional arguments)."""
    options, choices, files, dirs = [], {}, [], []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            continue
        if not action.option_strings:  # a positional argument: its choices are words to offer
            options += [str(c) for c in action.choices or ()]
            continue
        options += [o for o in action.option_strings if o.startswith("--") or len(action.option_strings) == 1]
        long = action.option_strings[-1]
        if action.choices:
            choices[long] = [str(c) for c in action.choices]
        elif action.nargs != 0:
            meta = str(action.metavar or "")
            if action.dest in ("out", "spec_out", "write_klipper") or "DIR" in meta:
                dirs.append(long)
            elif action.dest in STDIN_OPTIONS or _FILE_METAVARS.search(meta):
                files.append(long)
    return {"options": sorted(set(options)), "choices": choices, "files": files, "dirs": dirs}


def bash_completion(parser, prog: str = "pkmsens") -> str:
    """A bash completion script for ``prog`` generated from the parser: the commands, each
    command's options, the choices of options with choices, file and folder names for options
    that read or write them, and machine names for --machine (from ``pkmsens machines``' list)."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    commands = list(sub.choices)
    func = "_" + re.sub(r"\W", "_", prog) + "_complete"
    top = _words(parser)
    lines = [
        f"# bash completion for {prog} (generated by `{prog} completion bash`; source it, or save it as",
        f"# ~/.local/share/bash-completion/completions/{prog})",
        f"{func}() {{",
        "    local cur prev cmd i",
        '    cur="${COMP_WORDS[COMP_CWORD]}"',
        '    prev="${COMP_WORDS[COMP_CWORD-1]}"',
        '    cmd=""',
        "    for ((i = 1; i < COMP_CWORD; i++)); do",
        '        case "${COMP_WORDS[i]}" in',
        f'            {"|".join(commands)}) cmd="${{COMP_WORDS[i]}}"; break ;;',
        "        esac",
        "    done",
        '    if [[ -z "$cmd" ]]; then',
        f'        COMPREPLY=($(compgen -W {shlex.quote(" ".join(commands + top["options"]))} -- "$cur"))',
        "        return 0",
        "    fi",
        '    case "$cmd" in',
    ]
    machines = " ".join(machine_names())
    for name in commands:
        w = _words(sub.choices[name])
        lines.append(f"        {name})")
        lines.append('            case "$prev" in')
        for option, values in w["choices"].items():
            words = shlex.quote(" ".join(values))
            lines.append(f'                {option}) COMPREPLY=($(compgen -W {words} -- "$cur")); return 0 ;;')
        if "--machine" in w["options"]:
            lines.append(
                f'                --machine) COMPREPLY=($(compgen -W {shlex.quote(machines)} -- "$cur")); return 0 ;;'
            )
        if w["files"]:
            lines.append(f'                {"|".join(w["files"])}) COMPREPLY=($(compgen -f -- "$cur")); return 0 ;;')
        if w["dirs"]:
            lines.append(f'                {"|".join(w["dirs"])}) COMPREPLY=($(compgen -d -- "$cur")); return 0 ;;')
        lines.append("            esac")
        if name == "compare":  # MACHINE arguments: names (or FILE.toml)
            lines.append(
                '            if [[ "$cur" != -* ]]; then COMPREPLY=($(compgen -W '
                f'{shlex.quote(machines)} -- "$cur") $(compgen -f -X "!*.toml" -- "$cur")); return 0; fi'
            )
        lines.append(f'            COMPREPLY=($(compgen -W {shlex.quote(" ".join(w["options"]))} -- "$cur"))')
        lines.append("            ;;")
    lines += ["    esac", "    return 0", "}", f"complete -o filenames -F {func} {prog}", ""]
    return "\n".join(lines)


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


def add_json_option(parser: argparse.ArgumentParser) -> None:
    """The --json flag of a command that prints tables (read back with ``args.json``)."""
    parser.add_argument("--json", action="store_true", help="print the data as one JSON document instead of tables")


def _jsonable(obj):
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())  # NaN inside an array becomes null too
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, float) and not np.isfinite(obj):
        return None  # JSON has no NaN or inf
    return obj


def print_json(data) -> None:
    """Prints data (dicts, lists, numbers, strings, numpy arrays) as JSON on stdout; NaN and
    inf become null."""
    print(json.dumps(_jsonable(data), indent=2, allow_nan=False))
