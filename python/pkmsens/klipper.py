"""Klipper delta printers: read a ``printer.cfg`` (geometry and calibration data) and write a
Klipper extras module that runs pkmsens' full compensation (docs/delta-printer.md).

* ``load(path, ...)`` reads the configuration as Klipper does (``[include ...]`` glob patterns
  relative to the including file, ``#`` and ``;`` comments, indented continuation lines, the
  ``#*# SAVE_CONFIG`` block) and returns a ``KlipperPrinter``: the printer's firmware values
  (``KlipperDelta``), the pkmsens machine (``pkmsens.LinearDelta``) with the firmware's machine
  (a ``RealMachine``: what Klipper's kinematics compute, to 1e-12 mm), and the saved
  DELTA_CALIBRATE / DELTA_ANALYZE data and bed mesh as ``pkmsens.Measurements``.
* ``write_module(calibrated, firmware, out_dir, ...)`` writes ``pkmsens_correction.py`` (a
  Klipper extras module: standard library only), its data (a 3-D grid of corrections over the
  print volume) and its config section.

Conventions (verified in Klipper's klippy/kinematics/delta.py, klippy/extras/delta_calibrate.py):

* towers ``stepper_a``, ``stepper_b``, ``stepper_c`` are pkmsens' legs 1, 2, 3; a tower at angle
  ``angle`` (degrees, from +x, counter-clockwise seen from above) stands at ``delta_radius *
  (cos angle, sin angle)`` (defaults 210, 330, 90), as pkmsens' leg frames (radial direction
  (cos, sin, 0));
* pkmsens' joint coordinate rho_i is Klipper's carriage height: the z of the carriage's virtual
  point (the rod end shifted by the effector offset) in the frame whose z = 0 is the bed and whose
  nozzle is the platform point. At the endstop it is ``position_endstop + sqrt(arm_length^2 -
  delta_radius^2)``;
* a stable position (DELTA_CALIBRATE's ``heightN_pos`` and friends) counts steps DOWN from the
  endstop: rho = position_endstop + sqrt(arm_length^2 - delta_radius^2) - steps * step_distance;
* ``heightN`` is the height of the nozzle above the bed at that stable position (the probe's
  z_offset: the probe triggers with the nozzle z_offset above the bed), ``manual_heightN`` the
  height entered by hand; ``distanceN`` the distance between the nozzle positions at
  ``distanceN_pos1`` and ``distanceN_pos2``.
"""

from __future__ import annotations

import glob
import json
import math
import os
import re
import stat
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from . import _core
from . import _validate as _v
from ._files import check_files, write_files
from ._machine import LinearDelta
from ._real_machine import RealMachine
from ._typing import SeedLike
from .measurements import Measurements

if TYPE_CHECKING:
    from ._machine import Machine
    from .firmware import FirmwareConfig, FirmwareFit

__all__ = ["KlipperDelta", "KlipperPrinter", "KlipperModule", "load", "write_module", "parse_config"]

TOWERS = ("stepper_a", "stepper_b", "stepper_c")
DEFAULT_ANGLES = (210.0, 330.0, 90.0)
# pkmsens' defaults for the two dimensions Klipper does not store (machines/linear_delta.toml).
DEFAULT_EFFECTOR_RADIUS = 30.0
DEFAULT_ROD_SPACING = 50.0
MAX_TOWER_ANGLE_CHANGE = 15.0  # degrees from 210, 330, 90 that pkmsens' leg frames accept

# Limits of the reader (a printer.cfg with its includes is some 10-100 kB).
MAX_FILE_BYTES = 4 * 1024 * 1024
MAX_TOTAL_BYTES = 16 * 1024 * 1024
MAX_FILES = 256
MAX_INCLUDE_DEPTH = 16
MAX_INDEXED = 999  # Klipper reads height0 ... height998

AUTOSAVE_HEADER = (
    "\n#*# <---------------------- SAVE_CONFIG ---------------------->\n"
    "#*# DO NOT EDIT THIS BLOCK OR BELOW. The contents are auto-generated.\n#*#\n"
)
_FLOAT = re.compile(r"^[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$")
_INT = re.compile(r"^[+-]?\d+$")
_OPTION = re.compile(r"^(?P<key>.*?)\s*[=:]\s*(?P<value>.*)$")
_SECTION = re.compile(r"^\[(?P<name>.+)\]$")


# ---- the config reader ------------------------------------------------------------------------
@dataclass(frozen=True)
class _Value:
    text: str
    file: str
    line: int


class Config:
    """A parsed Klipper configuration: ``sections`` {name: {option (lower case): _Value}}, in
    file order, with where each value came from (file, line) for the error messages."""

    def __init__(self, files: list[str]):
        self.sections: dict[str, dict[str, _Value]] = {}
        self.section_where: dict[str, tuple[str, int]] = {}
        self.files = files

    def has(self, section: str) -> bool:
        return section in self.sections

    def value(self, section: str, key: str) -> _Value | None:
        return self.sections.get(section, {}).get(key)

    def where(self, section: str, key: str | None = None) -> str:
        v = self.value(section, key) if key is not None else None
        if v is not None:
            return f"{v.file}:{v.line}: [{section}] {key}"
        f, line = self.section_where.get(section, (self.files[0] if self.files else "?", 0))
        return f"{f}:{line}: [{section}]" + (f" {key}" if key else "")

    def error(self, section: str, key: str | None, problem: str) -> ValueError:
        return ValueError(f"{self.where(section, key)}: {problem}")

    def _require(self, section, key):
        if section not in self.sections:
            raise ValueError(f"{self.files[0]}: no [{section}] section; a delta printer's config needs it")
        v = self.value(section, key)
        if v is None:
            raise self.error(section, None, f"option {key!r} is required and missing")
        return v

    def get(self, section, key, default=None, required=False) -> str | None:
        v = self._require(section, key) if required else self.value(section, key)
        return default if v is None else v.text

    def getfloat(self, section, key, default=None, required=False, above=None, minval=None):
        v = self._require(section, key) if required else self.value(section, key)
        if v is None:
            return default
        text = v.text.strip()
        if not _FLOAT.match(text) or not math.isfinite(float(text)):
            raise self.error(section, key, f"must be a finite number (mm or degrees), got {text!r}")
        x = float(text)
        if above is not None and not x > above:
            raise self.error(section, key, f"must be above {above:g}, got {x:g}")
        if minval is not None and x < minval:
            raise self.error(section, key, f"must be at least {minval:g}, got {x:g}")
        return x

    def getint(self, section, key, default=None, required=False, minval=None):
        v = self._require(section, key) if required else self.value(section, key)
        if v is None:
            return default
        text = v.text.strip()
        if not _INT.match(text):
            raise self.error(section, key, f"must be an integer, got {text!r}")
        x = int(text)
        if minval is not None and x < minval:
            raise self.error(section, key, f"must be at least {minval}, got {x}")
        return x

    def getfloats(self, section, key, count=None, required=True, sep=","):
        v = self._require(section, key) if required else self.value(section, key)
        if v is None:
            return None
        parts = [p.strip() for p in v.text.split(sep)] if v.text.strip() else []
        if count is not None and len(parts) != count:
            raise self.error(section, key, f"must be {count} numbers separated by {sep!r}, got {v.text.strip()!r}")
        out = []
        for p in parts:
            if not _FLOAT.match(p) or not math.isfinite(float(p)):
                raise self.error(section, key, f"must be finite numbers separated by {sep!r}, got {p!r}")
            out.append(float(p))
        return out


def _read_file(path: str, budget: list) -> str:
    """The text of a regular file, read without blocking (O_NONBLOCK: a FIFO or device is
    refused, not waited on) and bounded in size."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        raise ValueError(f"{path}: cannot open the config file ({exc.strerror})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ValueError(f"{path}: not a regular file (config files must be regular files)")
        if st.st_size > MAX_FILE_BYTES:
            raise ValueError(f"{path}: {st.st_size} bytes; config files larger than {MAX_FILE_BYTES} bytes are refused")
        chunks, n = [], 0
        while True:
            b = os.read(fd, 1 << 16)
            if not b:
                break
            n += len(b)
            if n > MAX_FILE_BYTES:
                raise ValueError(f"{path}: config files larger than {MAX_FILE_BYTES} bytes are refused")
            chunks.append(b)
    finally:
        os.close(fd)
    budget[0] += n
    if budget[0] > MAX_TOTAL_BYTES:
        raise ValueError(f"{path}: the config and its includes exceed {MAX_TOTAL_BYTES} bytes in total")
    try:
        text = b"".join(chunks).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    if "\x00" in text:
        raise ValueError(f"{path}: contains NUL bytes; not a config file")
    return text.removeprefix("\ufeff").replace("\r\n", "\n")


class _Parser:
    """Klipper's reading rules (klippy/configfile.py): ``#`` starts a comment anywhere on a line,
    ``;`` at the start of a line or after whitespace; ``key: value`` or ``key = value`` (keys in
    lower case); a line indented deeper than its option continues the value; a repeated section
    or option overrides the earlier one; ``[include PATTERN]`` reads the files matching the glob
    pattern (sorted; relative to the including file's folder; a pattern without wildcards must
    match a file) at that place."""

    def __init__(self, cfg: Config):
        self.cfg = cfg
        self.budget = [0]
        self.stack: list[str] = []

    def parse_text(self, text: str, filename: str, first_line: int = 1, includes: bool = True) -> None:
        section = None
        key = None
        key_indent = -1
        cont: list[str] = []

        def flush():
            nonlocal key, cont
            if key is not None:
                old = self.cfg.sections[section][key]
                value = "\n".join([old.text] + cont).rstrip() if cont else old.text
                self.cfg.sections[section][key] = _Value(value, old.file, old.line)
            key, cont = None, []

        for k, raw in enumerate(text.split("\n")):
            lineno = first_line + k
            line = raw.split("#", 1)[0]
            stripped = line.strip()
            if not stripped or stripped.startswith(";"):
                continue
            m = re.search(r"\s;", line)
            if m:
                line = line[: m.start()]
                stripped = line.strip()
            indent = len(line) - len(line.lstrip())
            if key is not None and indent > key_indent:
                cont.append(stripped)
                continue
            flush()
            where = f"{filename}:{lineno}"
            if stripped.startswith("["):
                mo = _SECTION.match(stripped)
                if not mo:
                    raise ValueError(f"{where}: a section header must be '[name]', got {stripped!r}")
                name = mo.group("name")
                if name != name.strip() or not name:
                    raise ValueError(f"{where}: section name {name!r} has spaces at its ends")
                if name.startswith("include "):
                    if not includes:
                        raise ValueError(f"{where}: [include ...] is not allowed in the SAVE_CONFIG block")
                    self.include(filename, name[8:].strip(), where)
                    section = None
                    continue
                section = name
                self.cfg.sections.setdefault(name, {})
                self.cfg.section_where.setdefault(name, (filename, lineno))
                continue
            mo = _OPTION.match(stripped)
            if not mo or not mo.group("key").strip():
                raise ValueError(f"{where}: expected 'option: value' (or '[section]'), got {stripped!r}")
            if section is None:
                raise ValueError(
                    f"{where}: option {mo.group('key').strip()!r} outside a section (after the file's start or an "
                    "[include ...] line a '[section]' header must come first)"
                )
            key = mo.group("key").strip().lower()
            key_indent = indent
            self.cfg.sections[section][key] = _Value(mo.group("value").strip(), filename, lineno)
        flush()

    def include(self, including: str, pattern: str, where: str) -> None:
        if not pattern:
            raise ValueError(f"{where}: [include] needs a file name or glob pattern")
        if len(self.stack) >= MAX_INCLUDE_DEPTH:
            raise ValueError(f"{where}: includes nested deeper than {MAX_INCLUDE_DEPTH} levels")
        full = os.path.join(os.path.dirname(including), pattern)
        names = sorted(glob.glob(full))
        if not names and not glob.has_magic(full):
            raise ValueError(f"{where}: include file {full!r} does not exist")
        for name in names:
            self.read(name, where)

    def read(self, filename: str, where: str | None = None, main: bool = False) -> str | None:
        path = os.path.realpath(filename)
        if path in self.stack:
            raise ValueError(f"{where or filename}: include cycle: {filename!r} includes itself (through its includes)")
        if len(self.cfg.files) >= MAX_FILES:
            raise ValueError(f"{where or filename}: more than {MAX_FILES} config files")
        text = _read_file(filename, self.budget)
        self.cfg.files.append(filename)
        autosave = None
        if main:
            text, autosave = _split_autosave(text, filename)
        self.stack.append(path)
        try:
            self.parse_text(text, filename)
        finally:
            self.stack.pop()
        return autosave


def _split_autosave(text: str, filename: str):
    """(regular text, autosave (text, first line) or None) as Klipper's ConfigAutoSave splits them."""
    pos = text.find(AUTOSAVE_HEADER)
    if pos < 0:
        if "\n#*# " in text:
            line = text[: text.find("\n#*# ")].count("\n") + 2
            raise ValueError(
                f"{filename}:{line}: '#*# ' lines without the SAVE_CONFIG header line "
                f"{AUTOSAVE_HEADER.strip().splitlines()[0]!r}; Klipper ignores such a block"
            )
        return text, None
    regular = text[:pos]
    rest = text[pos + len(AUTOSAVE_HEADER) :]
    first = text[: pos + len(AUTOSAVE_HEADER)].count("\n") + 1
    lead = len(rest) - len(rest.lstrip())
    first += rest[:lead].count("\n")
    body = rest.strip()
    if "\n#*# " in regular or AUTOSAVE_HEADER in rest:
        raise ValueError(
            f"{filename}: the SAVE_CONFIG block is corrupted ('#*# ' lines before its header, or two headers)"
        )
    out = []
    for k, line in enumerate(body.split("\n")):
        if body and (not line.startswith("#*#") or (len(line) >= 4 and not line.startswith("#*# "))):
            raise ValueError(
                f"{filename}:{first + k}: a line after the SAVE_CONFIG header that does not start with '#*# '; "
                "Klipper ignores the whole block when it is edited"
            )
        out.append(line[4:])
    return regular, ("\n".join(out), first)


def parse_config(path: str | os.PathLike[str]) -> Config:
    """Read a Klipper config file with its includes and SAVE_CONFIG block (``load`` uses it; public
    for tools that need other sections). SAVE_CONFIG options that the regular config (or an
    include) also sets are ignored, as Klipper does at start-up, with a warning.

    Parameters
    ----------
    path : str or os.PathLike
        The printer.cfg.

    Returns
    -------
    Config

    Raises
    ------
    ValueError
        A malformed file (naming the file and line), include loops, or limits exceeded.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a file name, got {type(path).__name__}")
    filename = os.fspath(path)
    cfg = Config([])
    parser = _Parser(cfg)
    autosave = parser.read(filename, main=True)
    if autosave is not None:
        saved = Config([filename])
        _Parser(saved).parse_text(autosave[0], filename, first_line=autosave[1], includes=False)
        for sec, opts in saved.sections.items():
            target = cfg.sections.setdefault(sec, {})
            cfg.section_where.setdefault(sec, saved.section_where[sec])
            for key, val in opts.items():
                if key in target:
                    old = target[key]
                    warnings.warn(
                        f"{val.file}:{val.line}: SAVE_CONFIG [{sec}] {key} is ignored: {old.file}:{old.line} sets it "
                        "too, and Klipper uses the regular config's value (comment that line out to use the saved one)",
                        UserWarning,
                        stacklevel=3,
                    )
                    continue
                target[key] = val
    return cfg


# ---- the firmware values ----------------------------------------------------------------------
_VALUE_FIELDS = ("delta_radius", "angles", "arm_lengths", "position_endstops")


@dataclass(frozen=True)
class KlipperDelta:
    """The 10 kinematic values of a Klipper delta printer (Klipper's names and units: mm and
    degrees) with the step distances (mm per step) and the print volume.

    ``endstop_heights()`` the carriage heights at the endstops (mm), ``carriage_heights(steps)`` /
    ``stable_positions(rho)`` convert stable positions (steps down from the endstop) and carriage
    heights rho (pkmsens' joint coordinates), ``forward(rho)`` / ``inverse(p)`` Klipper's
    kinematics (trilateration / the carriage height over the nozzle), ``config()`` the values
    as config lines."""

    delta_radius: float
    angles: tuple
    arm_lengths: tuple
    position_endstops: tuple
    step_distances: tuple = (0.0125, 0.0125, 0.0125)
    print_radius: float | None = None
    minimum_z_position: float = 0.0

    def __post_init__(self):
        def vec(name):
            vals = tuple(float(x) for x in getattr(self, name))
            if len(vals) != 3 or not all(map(math.isfinite, vals)):
                raise ValueError(f"{name} must be 3 finite numbers (towers a, b, c), got {getattr(self, name)!r}")
            object.__setattr__(self, name, vals)

        for name in ("angles", "arm_lengths", "position_endstops", "step_distances"):
            vec(name)
        r = float(self.delta_radius)
        if not (math.isfinite(r) and r > 0):
            raise ValueError(f"delta_radius must be > 0 (mm), got {self.delta_radius!r}")
        object.__setattr__(self, "delta_radius", r)
        if any(a <= r for a in self.arm_lengths):
            raise ValueError(f"arm_lengths must exceed delta_radius = {r:g} mm, got {self.arm_lengths}")
        if any(s <= 0 for s in self.step_distances):
            raise ValueError(f"step_distances must be > 0 (mm per step), got {self.step_distances}")
        pr = r if self.print_radius is None else float(self.print_radius)
        if not (math.isfinite(pr) and pr > 0):
            raise ValueError(f"print_radius must be > 0 (mm), got {self.print_radius!r}")
        object.__setattr__(self, "print_radius", pr)
        object.__setattr__(self, "minimum_z_position", float(self.minimum_z_position))

    # Klipper's formulas, written from klippy/kinematics/delta.py's documented behaviour.
    def towers(self) -> np.ndarray:
        """The tower positions: delta_radius (cos angle, sin angle).

        Returns
        -------
        ndarray
            (3, 2), mm.

        Examples
        --------
        >>> from pkmsens import klipper
        >>> values = {"delta_radius": 134.4, "angles": (210.0, 330.0, 90.0)}
        >>> values.update(arm_lengths=(269.0,) * 3, position_endstops=(295.6,) * 3)
        >>> d = klipper.KlipperDelta.from_dict(values)
        >>> d.towers().round(3).tolist()
        [[-116.394, -67.2], [116.394, -67.2], [0.0, 134.4]]
        """
        a = np.deg2rad(self.angles)
        return self.delta_radius * np.column_stack([np.cos(a), np.sin(a)])

    def endstop_heights(self) -> np.ndarray:
        """The carriage heights at the endstops: position_endstop + sqrt(arm^2 - delta_radius^2).

        Returns
        -------
        ndarray
            (3,), mm.
        """
        arm = np.asarray(self.arm_lengths)
        return np.asarray(self.position_endstops) + np.sqrt(arm**2 - self.delta_radius**2)

    def carriage_heights(self, steps: npt.ArrayLike) -> np.ndarray:
        """Carriage heights rho (pkmsens' joint coordinates) at stable positions.

        Parameters
        ----------
        steps : array_like
            Stable positions (3,) or (N, 3): steps down from the endstops.

        Returns
        -------
        ndarray
            rho, mm, of the same shape.
        """
        return self.endstop_heights() - np.asarray(steps, dtype=float) * np.asarray(self.step_distances)

    def stable_positions(self, rho: npt.ArrayLike) -> np.ndarray:
        """Stable positions of carriage heights (the inverse of ``carriage_heights``).

        Parameters
        ----------
        rho : array_like
            Carriage heights (3,) or (N, 3), mm.

        Returns
        -------
        ndarray
            Steps down from the endstops, of the same shape.
        """
        return (self.endstop_heights() - np.asarray(rho, dtype=float)) / np.asarray(self.step_distances)

    def inverse(self, p: npt.ArrayLike) -> np.ndarray:
        """Klipper's inverse kinematics: the carriage heights z + sqrt(arm^2 - dxy^2) for nozzle positions.

        Parameters
        ----------
        p : array_like
            Nozzle positions (3,) or (N, 3), mm.

        Returns
        -------
        ndarray
            Carriage heights, mm, of the same shape.

        Examples
        --------
        >>> from pkmsens import klipper
        >>> values = {"delta_radius": 134.4, "angles": (210.0, 330.0, 90.0)}
        >>> values.update(arm_lengths=(269.0,) * 3, position_endstops=(295.6,) * 3)
        >>> d = klipper.KlipperDelta.from_dict(values)
        >>> d.forward(d.inverse([0.0, 0.0, 0.0])).round(6).tolist()
        [0.0, 0.0, 0.0]
        """
        P = np.asarray(p, dtype=float)
        t = self.towers()
        d2 = (P[..., None, 0] - t[:, 0]) ** 2 + (P[..., None, 1] - t[:, 1]) ** 2
        arm2 = np.asarray(self.arm_lengths) ** 2
        if np.any(d2 >= arm2):
            raise ValueError("position out of reach of the arms (horizontal distance to a tower >= arm_length)")
        return P[..., None, 2] + np.sqrt(arm2 - d2)

    def forward(self, rho: npt.ArrayLike) -> np.ndarray:
        """Klipper's forward kinematics: the trilateration of the three spheres of radius arm_length
        about (tower, carriage height), the lower root.

        Parameters
        ----------
        rho : array_like
            Carriage heights (3,) or (N, 3), mm.

        Returns
        -------
        ndarray
            Nozzle positions, mm, of the same shape.
        """
        R = np.atleast_2d(np.asarray(rho, dtype=float))
        t = self.towers()
        c = np.concatenate([np.broadcast_to(t, (len(R), 3, 2)), R[:, :, None]], axis=2)
        out = np.array([_trilaterate(ci, self.arm_lengths) for ci in c])
        return out[0] if np.ndim(rho) == 1 else out

    def config(self) -> str:
        """The values as Klipper config lines (sections [printer], [stepper_a|b|c]).

        Returns
        -------
        str
        """
        lines = ["[printer]", f"delta_radius: {self.delta_radius:.6f}", ""]
        for i, t in enumerate(TOWERS):
            lines += [
                f"[{t}]",
                f"angle: {self.angles[i]:.6f}",
                f"arm_length: {self.arm_lengths[i]:.6f}",
                f"position_endstop: {self.position_endstops[i]:.6f}",
                "",
            ]
        return "\n".join(lines)

    def top(self) -> float:
        """Klipper's cone_start_z: the height up to which the whole print radius is reachable.

        Returns
        -------
        float
            mm.
        """
        return float(min(h - a for h, a in zip(self.endstop_heights(), self.arm_lengths)))

    def errors(self, machine: Machine) -> np.ndarray:
        """The 60 raw errors that make ``machine`` move as this firmware computes, rho being these
        carriage heights: tower i's joint line moved to delta_radius (cos, sin)(angle_i), its rods
        arm_length_i long (errors day, daz, dL1 = dL2).

        Parameters
        ----------
        machine : Machine
            The nominal LinearDelta.

        Returns
        -------
        ndarray
            (60,) raw errors, mm and rad.

        Raises
        ------
        ValueError
            Another machine than the linear Delta.
        """
        return _firmware_errors(machine, self)

    @classmethod
    def from_dict(
        cls, values: dict, step_distances: Sequence[float] = (0.0125, 0.0125, 0.0125), print_radius: float | None = None
    ) -> KlipperDelta:
        """A KlipperDelta from a plain dict of Klipper values.

        Parameters
        ----------
        values : dict
            Flat {"delta_radius", "angles", "arm_lengths", "position_endstops"} (mm, degrees), or by
            section as in printer.cfg {"printer": {"delta_radius"}, "stepper_a": {"angle",
            "arm_length", "position_endstop"}, ...} (angles default 210, 330, 90; position_endstop is
            the absolute value, not a change).
        step_distances : sequence of float, optional
            mm per step of each tower.
        print_radius : float or None, optional
            mm; default delta_radius.

        Returns
        -------
        KlipperDelta

        Raises
        ------
        ValueError
            Missing, unknown or invalid values (the message names them).
        """
        if not isinstance(values, dict):
            raise TypeError(f"values must be a dict, got {type(values).__name__}")
        if "printer" in values:
            try:
                radius = values["printer"]["delta_radius"]
                towers = [values[t] for t in TOWERS]
                angles = [t.get("angle", d) for t, d in zip(towers, DEFAULT_ANGLES)]
                arms = [t["arm_length"] for t in towers]
                if any("position_endstop" not in t for t in towers):
                    raise ValueError(
                        "each stepper needs the absolute position_endstop (a position_endstop_change is not enough)"
                    )
                ends = [t["position_endstop"] for t in towers]
            except (KeyError, TypeError, AttributeError) as exc:
                raise ValueError(
                    f"Klipper values by section need printer.delta_radius and stepper_a|b|c arm_length and "
                    f"position_endstop (missing {exc})"
                ) from None
            return cls(radius, angles, arms, ends, step_distances, print_radius)
        missing = [f for f in _VALUE_FIELDS if f not in values]
        if missing:
            raise ValueError(f"Klipper values need {', '.join(_VALUE_FIELDS)}; missing {', '.join(missing)}")
        return cls(*(values[f] for f in _VALUE_FIELDS), step_distances=step_distances, print_radius=print_radius)


def _trilaterate(centers, arms):
    """The lower intersection of three spheres (centers (3, 3), radii arms)."""
    p1, p2, p3 = (np.asarray(c, dtype=float) for c in centers)
    r1, r2, r3 = arms
    ex = p2 - p1
    d = np.linalg.norm(ex)
    ex /= d
    i = ex @ (p3 - p1)
    ey = p3 - p1 - i * ex
    j = np.linalg.norm(ey)
    ey /= j
    ez = np.cross(ex, ey)
    x = (r1**2 - r2**2 + d**2) / (2 * d)
    y = (r1**2 - r3**2 + i**2 + j**2 - 2 * i * x) / (2 * j)
    z2 = r1**2 - x**2 - y**2
    if z2 < 0:
        raise ValueError("carriage heights out of reach: the three arm spheres do not meet")
    z = math.sqrt(z2)
    a = p1 + x * ex + y * ey + z * ez
    b = p1 + x * ex + y * ey - z * ez
    return a if a[2] < b[2] else b


def _raw_index(label: str) -> int:
    return list(_core.RAW_PARAMETERS).index(label)


def _firmware_errors(machine, fw: KlipperDelta, endstop_heights=None) -> np.ndarray:
    if getattr(machine, "name", None) != "linear_delta":
        raise ValueError("the Klipper conversion is for the linear Delta (pkmsens.LinearDelta) only")
    R0 = float(machine.R_a - machine.r_e)
    L = float(machine.L)
    e = np.zeros(60)
    ref = fw.endstop_heights() if endstop_heights is None else np.asarray(endstop_heights, dtype=float)
    for i in range(3):
        beta = math.radians(fw.angles[i] - DEFAULT_ANGLES[i])
        e[_raw_index(f"day{i + 1}")] = fw.delta_radius * math.cos(beta) - R0
        e[_raw_index(f"daz{i + 1}")] = fw.delta_radius * math.sin(beta)
        e[_raw_index(f"dL1{i + 1}")] = e[_raw_index(f"dL2{i + 1}")] = fw.arm_lengths[i] - L
        # The firmware's carriage height for a given step count, minus rho's.
        e[_raw_index(f"drho{i + 1}")] = fw.endstop_heights()[i] - ref[i]
    return e


def _angle_change(a: float, nominal: float) -> float:
    return (a - nominal + 180.0) % 360.0 - 180.0


# ---- the printer ---------------------------------------------------------------------------------
@dataclass
class KlipperPrinter:
    """What ``load`` read from a printer.cfg.

    firmware: the ``KlipperDelta`` values of the config; machine: the ``pkmsens.LinearDelta``
    (L = mean arm_length, R_a = delta_radius + effector_radius, r_e = effector_radius, d =
    rod_spacing); firmware_errors (60) and firmware_machine (``machine.with_errors(...)``): the
    machine as Klipper computes it (tower angles, arm lengths; its forward kinematics at rho is
    Klipper's position at the stable position); measurements: DELTA_CALIBRATE's heights, the
    manual heights, DELTA_ANALYZE's distances and the usable bed mesh points (``None`` if there
    are none), also apart as calibrate_measurements and mesh_measurements; heights,
    manual_heights, distances: the raw SAVE_CONFIG data [(value, steps (3,))] / [(d, steps1,
    steps2)]; mesh: the bed mesh profile's values (dict) or None; probe: {"x_offset",
    "y_offset", "z_offset"} or None; calibrate_radius: [delta_calibrate] radius or None;
    files: the files read; notes: what was left out and why."""

    path: str
    firmware: KlipperDelta
    machine: object
    firmware_errors: np.ndarray
    firmware_machine: object
    measurements: Measurements | None
    calibrate_measurements: Measurements | None
    mesh_measurements: Measurements | None
    heights: list
    manual_heights: list
    distances: list
    mesh: dict | None
    probe: dict | None
    calibrate_radius: float | None
    effector_radius: float
    rod_spacing: float
    files: list = field(default_factory=list)
    notes: list = field(default_factory=list)

    def carriage_heights(self, steps: npt.ArrayLike) -> np.ndarray:
        """pkmsens' rho of stable positions, in this config.

        Parameters
        ----------
        steps : array_like
            Steps down from the endstops, (3,) or (N, 3).

        Returns
        -------
        ndarray
            rho, mm.
        """
        return self.firmware.carriage_heights(steps)

    def firmware_machine_for(self, values: KlipperDelta):
        """The RealMachine that moves as Klipper would with new values, in this config's rho (the same
        step counts): a change of the endstop heights shifts the carriage heights by the change.

        Parameters
        ----------
        values : KlipperDelta
            The new values.

        Returns
        -------
        RealMachine
        """
        if not isinstance(values, KlipperDelta):
            raise TypeError(f"values must be a KlipperDelta, got {type(values).__name__}")
        e = _firmware_errors(self.machine, values, endstop_heights=self.firmware.endstop_heights())
        return self.machine.with_errors(e)


def _step_distance(cfg: Config, t: str) -> float:
    rd = cfg.value(t, "rotation_distance")
    if rd is None:
        sd = cfg.getfloat(t, "step_distance", above=0.0)
        if sd is not None:
            return sd
        if cfg.value(t, "gear_ratio") is not None:
            raise cfg.error(
                t, "gear_ratio", "a rotary stepper (gear_ratio without rotation_distance) is not a delta tower"
            )
        raise cfg.error(
            t,
            None,
            "rotation_distance (with microsteps) or the legacy step_distance is required to convert steps to mm",
        )
    rotation = cfg.getfloat(t, "rotation_distance", above=0.0)
    micro = cfg.getint(t, "microsteps", required=True, minval=1)
    full = cfg.getint(t, "full_steps_per_rotation", 200, minval=1)
    if full % 4:
        raise cfg.error(t, "full_steps_per_rotation", f"must be a multiple of 4, got {full}")
    gearing = 1.0
    gv = cfg.value(t, "gear_ratio")
    if gv is not None and gv.text.strip():
        for pair in gv.text.split(","):
            parts = [p.strip() for p in pair.split(":")]
            if len(parts) != 2 or not all(_FLOAT.match(p) for p in parts) or not all(float(p) > 0 for p in parts):
                raise cfg.error(
                    t, "gear_ratio", f"must be 'a:b' pairs of positive numbers separated by ',', got {pair!r}"
                )
            gearing *= float(parts[0]) / float(parts[1])
    return rotation / (full * micro * gearing)


def _indexed(cfg: Config, section: str, stem: str, pos_keys: tuple) -> list:
    """Klipper's reading of stemN / stemN_pos...: N = 0, 1, ... up to the first missing one."""
    out = []
    for i in range(MAX_INDEXED):
        value = cfg.getfloat(section, f"{stem}{i}")
        if value is None:
            break
        steps = []
        for suffix in pos_keys:
            key = f"{stem}{i}{suffix}"
            if cfg.value(section, key) is None:
                raise cfg.error(section, f"{stem}{i}", f"has no {key} (its stable position: three step counts)")
            steps.append(np.array(cfg.getfloats(section, key, count=3)))
        out.append((value, *steps))
    opts = cfg.sections.get(section, {})
    pat = re.compile(rf"^{re.escape(stem)}(\d+)(?:{'|'.join(map(re.escape, pos_keys))})?$")
    stray = sorted(k for k in opts if pat.match(k) and int(pat.match(k).group(1)) >= len(out))
    if stray:
        warnings.warn(
            f"{cfg.where(section, stray[0])}: ignored as Klipper does ({stem}0 ... {stem}{len(out) - 1} are read, "
            f"up to the first missing index): {', '.join(stray)}",
            UserWarning,
            stacklevel=4,
        )
    return out


def _probe(cfg: Config):
    found = [s for s in ("probe", "bltouch", "smart_effector") if cfg.has(s)]
    if not found:
        return None
    if len(found) > 1:
        raise cfg.error(found[1], None, f"two probes ([{found[0]}] and [{found[1]}]); Klipper allows one")
    s = found[0]
    return {
        "section": s,
        "x_offset": cfg.getfloat(s, "x_offset", 0.0),
        "y_offset": cfg.getfloat(s, "y_offset", 0.0),
        "z_offset": cfg.getfloat(s, "z_offset", required=True),
    }


def _mesh(cfg: Config, name: str):
    section = f"bed_mesh {name}"
    profiles = sorted(s[9:] for s in cfg.sections if s.startswith("bed_mesh "))
    if not cfg.has(section):
        return None, profiles
    version = cfg.getint(section, "version", 0)
    if version != 1:
        raise cfg.error(section, "version", f"bed mesh profile version {version}; pkmsens reads version 1 (Klipper's)")
    xc = cfg.getint(section, "x_count", required=True, minval=2)
    yc = cfg.getint(section, "y_count", required=True, minval=2)
    params = {"name": name, "version": version, "x_count": xc, "y_count": yc}
    for k in ("min_x", "max_x", "min_y", "max_y"):
        params[k] = cfg.getfloat(section, k, required=True)
    for k in ("mesh_x_pps", "mesh_y_pps"):
        params[k] = cfg.getint(section, k, minval=0)
    params["algo"] = cfg.get(section, "algo")
    params["tension"] = cfg.getfloat(section, "tension")
    if not (params["max_x"] > params["min_x"] and params["max_y"] > params["min_y"]):
        raise cfg.error(section, "max_x", "the mesh needs max_x > min_x and max_y > min_y")
    v = cfg._require(section, "points")
    rows = [r for r in (line.strip() for line in v.text.split("\n")) if r]
    if len(rows) != yc:
        raise cfg.error(section, "points", f"{len(rows)} rows of points for y_count = {yc}")
    points = []
    for r in rows:
        vals = [p.strip() for p in r.split(",") if p.strip()]
        if len(vals) != xc or not all(_FLOAT.match(p) and math.isfinite(float(p)) for p in vals):
            raise cfg.error(section, "points", f"each row must be x_count = {xc} numbers separated by ',', got {r!r}")
        points.append([float(p) for p in vals])
    params["points"] = np.array(points)  # [y index][x index], mm
    return params, profiles


def load(
    path: str | os.PathLike[str],
    *,
    effector_radius: float | None = None,
    rod_spacing: float | None = None,
    sigma_height: float = 0.01,
    sigma_distance: float = 0.05,
    mesh: str | None = "default",
) -> KlipperPrinter:
    """Read a Klipper delta printer's config (``printer.cfg`` with its includes and the SAVE_CONFIG
    block): the machine, the firmware's machine and the saved calibration data as Measurements
    (docs/delta-printer.md).

    Parameters
    ----------
    path : str or os.PathLike
        The printer.cfg.
    effector_radius : float or None, optional
        The effector joint radius r_e, mm, which Klipper does not store (a UserWarning names the
        default used when not given).
    rod_spacing : float or None, optional
        The rod spacing d, mm (likewise).
    sigma_height : float, optional
        Standard deviation (mm) recorded with the heights (probe and manual).
    sigma_distance : float, optional
        With the distances, mm.
    mesh : str or None, optional
        The saved bed mesh profile whose points become height measurements (None: no mesh); a
        missing profile is skipped; a relative mesh (zero_reference_position,
        relative_reference_index) is kept out of the measurements (a note and a warning say so).

    Returns
    -------
    KlipperPrinter

    Raises
    ------
    ValueError
        A malformed or unsupported item (naming the file, line, section and option), or a file
        the input policy refuses.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a file name, got {type(path).__name__}")
    for nm, val in (("sigma_height", sigma_height), ("sigma_distance", sigma_distance)):
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not (math.isfinite(val) and val > 0):
            raise ValueError(f"{nm} must be a number > 0 (mm), got {val!r}")
    if mesh is not None and not isinstance(mesh, str):
        raise TypeError(f"mesh must be a bed mesh profile name or None, got {type(mesh).__name__}")
    dims = {}
    for nm, val, default in (
        ("effector_radius", effector_radius, DEFAULT_EFFECTOR_RADIUS),
        ("rod_spacing", rod_spacing, DEFAULT_ROD_SPACING),
    ):
        if val is None:
            warnings.warn(
                f"{nm} not given: Klipper does not store it; using pkmsens' default {default:g} mm "
                f"(pass {nm}=... with your printer's value)",
                UserWarning,
                stacklevel=2,
            )
            val = default
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not (math.isfinite(val) and val > 0):
            raise ValueError(f"{nm} must be a number > 0 (mm), got {val!r}")
        dims[nm] = float(val)

    cfg = parse_config(path)
    if not cfg.has("printer"):
        raise ValueError(f"{cfg.files[0]}: no [printer] section")
    kin = cfg.get("printer", "kinematics", required=True).strip()
    if kin != "delta":
        raise cfg.error(
            "printer", "kinematics", f"pkmsens reads linear delta printers (kinematics: delta), got {kin!r}"
        )
    radius = cfg.getfloat("printer", "delta_radius", required=True, above=0.0)
    print_radius = cfg.getfloat("printer", "print_radius", radius, above=0.0)
    min_z = cfg.getfloat("printer", "minimum_z_position", 0.0)
    for t in TOWERS:
        if not cfg.has(t):
            raise ValueError(f"{cfg.files[0]}: no [{t}] section; a delta printer has stepper_a, stepper_b, stepper_c")
    arm_a = cfg.getfloat("stepper_a", "arm_length", required=True, above=radius)
    pe_a = cfg.getfloat("stepper_a", "position_endstop", required=True)
    arms, angles, endstops, steps = [], [], [], []
    for i, t in enumerate(TOWERS):
        arms.append(cfg.getfloat(t, "arm_length", arm_a, above=radius))
        endstops.append(cfg.getfloat(t, "position_endstop", pe_a))
        a = cfg.getfloat(t, "angle", DEFAULT_ANGLES[i])
        if abs(_angle_change(a, DEFAULT_ANGLES[i])) > MAX_TOWER_ANGLE_CHANGE:
            raise cfg.error(
                t,
                "angle",
                f"{a:g} degrees; pkmsens' towers a, b, c stand near 210, 330, 90 degrees (within "
                f"{MAX_TOWER_ANGLE_CHANGE:g}): a printer whose towers are ordered otherwise is not supported",
            )
        angles.append(a)
        steps.append(_step_distance(cfg, t))
    if print_radius >= min(arms) - radius:
        print_radius_note = f"print_radius {print_radius:g} mm reaches the arms' limit; using {min(arms) - radius:g}"
        print_radius = min(arms) - radius - 1e-6
    else:
        print_radius_note = None
    fw = KlipperDelta(radius, tuple(angles), tuple(arms), tuple(endstops), tuple(steps), print_radius, min_z)

    notes = [print_radius_note] if print_radius_note else []
    probe = _probe(cfg)
    cal_radius = cfg.getfloat("delta_calibrate", "radius", above=0.0) if cfg.has("delta_calibrate") else None
    heights = _indexed(cfg, "delta_calibrate", "height", ("_pos",)) if cfg.has("delta_calibrate") else []
    manual = _indexed(cfg, "delta_calibrate", "manual_height", ("_pos",)) if cfg.has("delta_calibrate") else []
    dists = _indexed(cfg, "delta_calibrate", "distance", ("_pos1", "_pos2")) if cfg.has("delta_calibrate") else []

    L = float(np.mean(arms))
    machine = LinearDelta(L=L, R_a=radius + dims["effector_radius"], r_e=dims["effector_radius"], d=dims["rod_spacing"])
    errors = fw.errors(machine)
    fw_machine = machine.with_errors(errors)

    def reachable(stem, suffix, entries, column):
        for i, entry in enumerate(entries):
            try:
                fw.forward(fw.carriage_heights(entry[column]))
            except ValueError:
                raise cfg.error(
                    "delta_calibrate",
                    f"{stem}{i}{suffix}",
                    f"the stable position {tuple(float(x) for x in entry[column])} (steps down from the "
                    "endstops) is out of reach of the config's kinematics",
                ) from None

    reachable("height", "_pos", heights, 1)
    reachable("manual_height", "_pos", manual, 1)
    reachable("distance", "_pos1", dists, 1)
    reachable("distance", "_pos2", dists, 2)
    parts = []
    hs = heights + manual
    if hs:
        rho = fw.carriage_heights(np.array([h[1] for h in hs]))
        parts.append(Measurements.heights(rho, [h[0] for h in hs], sigma_height))
    if dists:
        ra = fw.carriage_heights(np.array([d[1] for d in dists]))
        rb = fw.carriage_heights(np.array([d[2] for d in dists]))
        for i, d in enumerate(dists):
            if d[0] < 0:
                raise cfg.error("delta_calibrate", f"distance{i}", f"distances must be >= 0 (mm), got {d[0]:g}")
        parts.append(Measurements.distances(ra, rb, [d[0] for d in dists], sigma_distance))
    cal_meas = _sum(parts)

    mesh_params, mesh_meas = None, None
    if mesh is not None:
        mesh_params, profiles = _mesh(cfg, mesh)
        if mesh_params is None and profiles:
            notes.append(f"no bed mesh profile {mesh!r} (saved profiles: {', '.join(profiles)})")
        if mesh_params is not None:
            mesh_meas = _mesh_measurements(cfg, fw, mesh_params, probe, sigma_height, notes)
    usable = [m for m in (cal_meas, mesh_meas) if m is not None]
    return KlipperPrinter(
        path=os.fspath(path),
        firmware=fw,
        machine=machine,
        firmware_errors=errors,
        firmware_machine=fw_machine,
        measurements=_sum(usable),
        calibrate_measurements=cal_meas,
        mesh_measurements=mesh_meas,
        heights=heights,
        manual_heights=manual,
        distances=dists,
        mesh=mesh_params,
        probe=probe,
        calibrate_radius=cal_radius,
        effector_radius=dims["effector_radius"],
        rod_spacing=dims["rod_spacing"],
        files=list(cfg.files),
        notes=notes,
    )


def _sum(parts):
    if not parts:
        return None
    out = parts[0]
    for p in parts[1:]:
        out = out + p
    return out


def _mesh_measurements(cfg, fw: KlipperDelta, params: dict, probe, sigma: float, notes: list):
    """A bed mesh point z at probe position (x, y) (Klipper: the probe triggered with the nozzle at
    (x - x_offset, y - y_offset, z + z_offset) of the firmware's kinematics) is a height
    measurement: at those carriage heights the nozzle is z_offset above the bed."""
    section = f"bed_mesh {params['name']}"
    if probe is None:
        notes.append(f"[{section}] left out: no [probe] / [bltouch] section gives the probe's offsets")
        return None
    for key in ("zero_reference_position", "relative_reference_index"):
        if cfg.value("bed_mesh", key) is not None:
            msg = (
                f"[{section}] left out of the measurements: [bed_mesh] {key} makes its heights relative "
                "(shifted by an unknown constant); probe a mesh without it to use the mesh"
            )
            notes.append(msg)
            warnings.warn(f"{cfg.where('bed_mesh', key)}: {msg}", UserWarning, stacklevel=4)
            return None
    xc, yc = params["x_count"], params["y_count"]
    xs = np.linspace(params["min_x"], params["max_x"], xc)
    ys = np.linspace(params["min_y"], params["max_y"], yc)
    X, Y = np.meshgrid(xs, ys)  # [y][x] like the points
    Z = params["points"]
    keep = np.ones_like(Z, dtype=bool)
    mesh_radius = cfg.getfloat("bed_mesh", "mesh_radius", above=0.0) if cfg.has("bed_mesh") else None
    if mesh_radius is not None:
        origin = cfg.getfloats("bed_mesh", "mesh_origin", count=2, required=False) or [0.0, 0.0]
        # A round bed's mesh is padded to a square with copies of the row ends: not measured.
        keep = (X - origin[0]) ** 2 + (Y - origin[1]) ** 2 <= (mesh_radius + 0.01) ** 2
    P = np.column_stack([X[keep] - probe["x_offset"], Y[keep] - probe["y_offset"], Z[keep] + probe["z_offset"]])
    try:
        rho = fw.inverse(P)
    except ValueError:
        raise cfg.error(section, "points", "a mesh point is out of reach of the arms with this config") from None
    return Measurements.heights(rho, np.full(len(P), probe["z_offset"]), sigma)


# ---- the compensation module ----------------------------------------------------------------------
MODULE_NAME = "pkmsens_correction"
DATA_FORMAT = "pkmsens-klipper-correction"
DATA_VERSION = 1


@dataclass
class KlipperModule:
    """What ``write_module`` wrote: module_path (the extras module), data_path (its grid),
    config_path (the config section, also in ``config``); grid: spacing (mm), shape (nx, ny, nz);
    radius, z_range: the volume covered (mm); max_interpolation_error: the largest difference
    (mm) between the grid's interpolation and the exact correction at check_points random points
    of the volume; segment_length: the longest segment (mm) the module sends to the toolhead;
    max_correction (mm)."""

    module_path: str
    data_path: str
    config_path: str
    config: str
    grid: float
    shape: tuple
    radius: float
    z_range: tuple
    max_interpolation_error: float
    check_points: int
    segment_length: float
    max_correction: float


def module_source() -> str:
    """The source of the Klipper extras module (pure Python, standard library only)."""
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "klipper_extras", MODULE_NAME + ".py")
    with open(here, encoding="utf-8") as f:
        return f.read()


def _as_values(obj, printer) -> KlipperDelta | None:
    """KlipperDelta values of a KlipperDelta, an object with the four Klipper fields
    (pkmsens.firmware's FirmwareConfig) or a dict of Klipper values; None for anything else."""
    if isinstance(obj, KlipperDelta):
        return obj
    steps = printer.firmware.step_distances if isinstance(printer, KlipperPrinter) else (0.0125,) * 3
    if isinstance(obj, dict):
        return KlipperDelta.from_dict(obj, steps)
    if obj is None or not all(hasattr(obj, f) for f in _VALUE_FIELDS):
        return None
    return KlipperDelta(*(getattr(obj, f) for f in _VALUE_FIELDS), step_distances=steps)


def _firmware_machine(calibrated, firmware, printer):
    """(firmware RealMachine, KlipperDelta values or None, the volume's KlipperDelta or None)."""
    if isinstance(firmware, KlipperPrinter):
        return firmware.firmware_machine, firmware.firmware, firmware.firmware
    values = _as_values(firmware, printer)
    if values is not None:
        if not isinstance(printer, KlipperPrinter):
            raise TypeError(
                "firmware given as Klipper values needs printer= (the KlipperPrinter whose stable "
                "positions define the calibration's rho)"
            )
        return printer.firmware_machine_for(values), values, printer.firmware
    fw = firmware if isinstance(firmware, RealMachine) else getattr(firmware, "machine", None)
    if not isinstance(fw, RealMachine):
        raise TypeError(
            "firmware must be a KlipperPrinter, KlipperDelta (with printer=), a RealMachine (the machine the "
            f"firmware computes) or a FirmwareFit, got {type(firmware).__name__}"
        )
    if fw.nominal != calibrated.nominal:
        raise ValueError("firmware and calibrated must be the same nominal machine (their rho must agree)")
    values = _as_values(getattr(firmware, "config", None), printer)
    return fw, values, printer.firmware if isinstance(printer, KlipperPrinter) else None


def _correction(calibrated, fw, bed, P) -> np.ndarray:
    """commanded - requested at requested points P (N, 3) (relative to the bed plane): the point
    the firmware must be told so that the real nozzle reaches P."""
    Q = np.array(P, dtype=float)
    if bed is not None:
        z0, tx, ty = bed
        Q[:, 2] += z0 + math.tan(tx) * Q[:, 1] - math.tan(ty) * Q[:, 0]
    return fw.forward_kinematics(calibrated.inverse_kinematics(Q)) - P


def _catmull_rom(t):
    t2 = t * t
    t3 = t2 * t
    return np.stack([(-t3 + 2 * t2 - t) / 2, (3 * t3 - 5 * t2 + 2) / 2, (-3 * t3 + 4 * t2 + t) / 2, (t3 - t2) / 2], -1)


def _interpolate(C, origin, h, P) -> np.ndarray:
    """Tricubic Catmull-Rom interpolation of the grid C (nx, ny, nz, 3) at P (N, 3) (numpy; the
    module does the same in pure Python). Coordinates are clamped to the grid's inner domain."""
    n = np.array(C.shape[:3])
    f = (np.asarray(P) - origin) / h
    f = np.clip(f, 1.0, n - 2.0)
    i = np.minimum(np.floor(f).astype(int), n - 3)
    t = f - i
    w = [_catmull_rom(t[:, k]) for k in range(3)]
    out = np.zeros((len(P), 3))
    for a in range(4):
        for b in range(4):
            for c in range(4):
                out += (w[0][:, a] * w[1][:, b] * w[2][:, c])[:, None] * C[
                    i[:, 0] + a - 1, i[:, 1] + b - 1, i[:, 2] + c - 1
                ]
    return out


def _grid(calibrated, fw, bed, radius, z_range, h, reach):
    """Nodes from -radius - h to radius + h (x, y) and z0 - h to z1 + h; nodes beyond reach are
    moved radially onto it (and the top layers' unreachable nodes down) before evaluation."""
    n_xy = int(math.ceil(2 * radius / h)) + 3
    n_z = int(math.ceil((z_range[1] - z_range[0]) / h)) + 3
    half = (n_xy - 3) * h / 2
    origin = np.array([-half - h, -half - h, z_range[0] - h])
    xs = origin[0] + h * np.arange(n_xy)
    zs = origin[2] + h * np.arange(n_z)
    X, Y, Z = np.meshgrid(xs, xs, zs, indexing="ij")
    P = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    r = np.hypot(P[:, 0], P[:, 1])
    s = np.minimum(1.0, reach / np.maximum(r, 1e-12))
    Q = P.copy()
    Q[:, :2] *= s[:, None]
    C = _correction(calibrated, fw, bed, Q)
    return origin, C.reshape(n_xy, n_xy, n_z, 3)


def _max_curvature(C, h, radius, origin) -> float:
    """An upper bound (1/mm) of the second directional derivative of the correction inside the
    cylinder, from second differences of the grid (the norm of the per-component Hessians)."""
    H = np.zeros(C.shape[:3] + (3, 3, 3))  # [..., component, i, j]
    for a in range(3):
        for b in range(3):
            if a == b:
                d = (np.roll(C, -1, a) - 2 * C + np.roll(C, 1, a)) / h**2
            else:
                d = (
                    np.roll(np.roll(C, -1, a), -1, b)
                    - np.roll(np.roll(C, -1, a), 1, b)
                    - np.roll(np.roll(C, 1, a), -1, b)
                    + np.roll(np.roll(C, 1, a), 1, b)
                ) / (4 * h**2)
            H[..., :, a, b] = d
    inner = H[1:-1, 1:-1, 1:-1]
    n = C.shape[0]
    xs = origin[0] + h * np.arange(1, n - 1)
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    mask = X**2 + Y**2 <= (radius + h) ** 2
    sel = inner[mask]  # (M, nz, 3, 3, 3)
    norms = np.sqrt((sel**2).sum(axis=(-2, -1)))  # Frobenius norm (>= the spectral norm) per component
    return float(np.sqrt((norms**2).sum(axis=-1)).max()) if norms.size else 0.0


def _random_points(rng, n, radius, z_range):
    r = radius * np.sqrt(rng.random(n))
    th = 2 * np.pi * rng.random(n)
    z = z_range[0] + (z_range[1] - z_range[0]) * rng.random(n)
    return np.column_stack([r * np.cos(th), r * np.sin(th), z])


def write_module(
    calibrated: RealMachine,
    firmware: KlipperPrinter | KlipperDelta | FirmwareConfig | Mapping[str, float] | RealMachine | FirmwareFit,
    out_dir: str | os.PathLike[str],
    *,
    grid: float = 10.0,
    radius: float | None = None,
    z_range: tuple | None = None,
    bed: npt.ArrayLike | None = None,
    printer: KlipperPrinter | None = None,
    tolerance: float = 0.005,
    check_points: int = 500,
    seed: SeedLike = 0,
    force: bool = False,
) -> KlipperModule:
    """Write the Klipper extras module ``pkmsens_correction.py`` (standard library only), its data
    ``pkmsens_correction.json`` and its config section ``pkmsens_correction.cfg`` into out_dir
    (created if missing; each file written atomically; symlinked targets refused).

    The module moves the real nozzle to each requested point p: it sends the firmware the point
    firmware.forward_kinematics(calibrated.inverse_kinematics(p)), a tricubic Catmull-Rom
    interpolation of a grid of corrections refined until the interpolation error at check_points
    random points is within tolerance / 2, and splits moves into segments short enough that lines
    stay straight within tolerance.

    Parameters
    ----------
    calibrated : RealMachine
        The calibrated machine (``fit.machine``), in the rho of the printer's stable positions.
    firmware : KlipperPrinter, KlipperDelta, FirmwareConfig, mapping, RealMachine or FirmwareFit
        What the printer will run: a KlipperPrinter (its current config); or new values with
        printer= (a KlipperDelta, a FirmwareConfig or a dict of Klipper values); a RealMachine (the
        machine the firmware computes, over the same nominal machine); or a FirmwareFit (its
        ``machine``; its ``config`` values are checked by the module against the printer's at
        start-up).
    out_dir : str or os.PathLike
        The folder.
    grid : float, optional
        The starting grid spacing, mm.
    radius : float or None, optional
        The corrected cylinder's radius, mm (default print_radius).
    z_range : tuple or None, optional
        (low, high) mm; default minimum_z_position to Klipper's cone start.
    bed : array_like, dict or None, optional
        (z0 mm, tilt_x, tilt_y rad) of the bed plane z = z0 + tan(tilt_x) y - tan(tilt_y) x in the
        calibrated machine's frame, or ``fit.nuisance`` of ``identify(..., nuisance="bed")``: the
        requested z is then the height above the bed.
    printer : KlipperPrinter or None, optional
        The printer whose stable positions define rho (with new values).
    tolerance : float, optional
        mm.
    check_points : int, optional
        Random points checking the interpolation.
    seed : int, numpy.random.Generator, numpy.random.SeedSequence or None, optional
        Of those points.
    force : bool, optional
        Move existing files aside instead of refusing.

    Returns
    -------
    KlipperModule

    Raises
    ------
    ValueError
        Bad arguments, a folder the output policy refuses, existing files without force, or a
        correction that cannot meet the tolerance.
    """
    if not isinstance(calibrated, RealMachine):
        raise TypeError(f"calibrated must be a RealMachine (fit.machine), got {type(calibrated).__name__}")
    if calibrated.name != "linear_delta":
        raise ValueError("the Klipper module is for the linear Delta only")
    if printer is not None and not isinstance(printer, KlipperPrinter):
        raise TypeError(f"printer must be a KlipperPrinter (pkmsens.klipper.load), got {type(printer).__name__}")
    fw, values, volume = _firmware_machine(calibrated, firmware, printer)

    def num(x, name, lo=0.0):
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x <= lo:
            raise ValueError(f"{name} must be a number > {lo:g}, got {x!r}")
        return float(x)

    h = num(grid, "grid (mm)", 0.5)
    tol = num(tolerance, "tolerance (mm)", 1e-5)
    if isinstance(check_points, bool) or not isinstance(check_points, int) or check_points < 10:
        raise ValueError(f"check_points must be an integer >= 10, got {check_points!r}")
    nominal = calibrated.nominal
    reach_limit = float(nominal.L - (nominal.R_a - nominal.r_e))
    if radius is None:
        radius = volume.print_radius if volume is not None else float(nominal.workspace_info["radius"])
    radius = num(radius, "radius (mm)")
    if radius >= reach_limit:
        raise ValueError(f"radius must be below the arms' reach {reach_limit:.3f} mm, got {radius:g}")
    if z_range is None:
        z_range = (
            (volume.minimum_z_position, volume.top())
            if volume is not None
            else tuple(nominal.workspace[0][2:]) + (float(nominal.workspace[1][2]),)
        )
    try:
        z_range = (float(z_range[0]), float(z_range[1]))
    except (TypeError, ValueError, IndexError):
        raise ValueError(f"z_range must be (z_min, z_max) in mm, got {z_range!r}") from None
    if not all(map(math.isfinite, z_range)) or not z_range[1] > z_range[0]:
        raise ValueError(f"z_range must be finite with z_max > z_min, got {z_range!r}")
    if isinstance(bed, dict):  # fit.nuisance of m.identify(..., nuisance="bed")
        bed = tuple(bed.get(k, 0.0) for k in ("bed_z0", "bed_tilt_x", "bed_tilt_y"))
    if bed is not None:
        try:
            bed = tuple(float(b) for b in bed)
        except (TypeError, ValueError):
            raise ValueError(f"bed must be (z0 mm, tilt_x rad, tilt_y rad), got {bed!r}") from None
        if len(bed) != 3 or not all(map(math.isfinite, bed)):
            raise ValueError(f"bed must be (z0 mm, tilt_x rad, tilt_y rad), got {bed!r}")
    out_dir = os.fspath(out_dir)
    names = [MODULE_NAME + ".json", MODULE_NAME + ".py", MODULE_NAME + ".cfg"]
    check_files(out_dir, names, force=force, option="out_dir")  # before the computation

    rng = np.random.default_rng(_v.seed(seed))
    T = _random_points(rng, check_points, radius, z_range)
    try:
        exact = _correction(calibrated, fw, bed, T)
    except ValueError as exc:
        raise ValueError(f"the print volume (radius {radius:g} mm, z {z_range}) is not reachable: {exc}") from None
    reach = min(radius + 3 * h, reach_limit - 2.0)
    for _ in range(6):
        origin, C = _grid(calibrated, fw, bed, radius, z_range, h, reach)
        err = float(np.linalg.norm(_interpolate(C, origin, h, T) - exact, axis=1).max())
        if err <= tol / 2:
            break
        h *= 0.7
        reach = min(radius + 3 * h, reach_limit - 2.0)
    else:
        raise ValueError(
            f"the correction grid cannot reach {tol / 2:g} mm of interpolation error (got {err:g} mm at "
            f"{h / 0.7:g} mm spacing): is the calibrated machine far from the firmware's?"
        )
    curv = _max_curvature(C, h, radius, origin)
    budget = max(tol - err, tol / 2)
    seg = math.sqrt(8 * budget / curv) if curv > 0 else 100.0
    seg = float(min(max(seg, 0.5), 100.0))
    data = {
        "format": DATA_FORMAT,
        "version": DATA_VERSION,
        "origin": [float(x) for x in origin],
        "step": h,
        "shape": list(C.shape[:3]),
        "radius": radius,
        "z_range": list(z_range),
        "segment_length": seg,
        "tolerance": tol,
        "max_interpolation_error": err,
        "firmware": None
        if values is None
        else {
            "delta_radius": values.delta_radius,
            "angles": list(values.angles),
            "arm_lengths": list(values.arm_lengths),
            "position_endstops": list(values.position_endstops),
        },
        "correction": C.ravel().round(9).tolist(),
    }
    module_path = os.path.join(out_dir, MODULE_NAME + ".py")
    data_path = os.path.join(out_dir, MODULE_NAME + ".json")
    config_path = os.path.join(out_dir, MODULE_NAME + ".cfg")
    config = (
        f"# pkmsens full compensation (docs/delta-printer.md): copy {MODULE_NAME}.py to klippy/extras/,\n"
        f"# {MODULE_NAME}.json next to printer.cfg, paste this section into printer.cfg, restart.\n"
        f"[{MODULE_NAME}]\n"
        f"grid_file: {MODULE_NAME}.json\n"
        "#   the correction grid, relative to printer.cfg's folder\n"
        "#enable: True\n"
        "#   False starts with the correction off (PKMSENS_CORRECTION ENABLE=1 switches it on)\n"
        f"#max_segment: {seg:.3f}\n"
        "#   the longest segment (mm) a move is split into (default: the grid file's value)\n"
    )
    if values is not None:
        config = (
            "# The correction is computed for these firmware values; the module refuses to start when\n"
            "# the printer's config differs:\n"
            + "".join(("#   " + line).rstrip() + "\n" for line in values.config().splitlines())
        ) + config
    write_files(
        out_dir,
        dict(zip(names, [json.dumps(data, separators=(",", ":")), module_source(), config])),
        command="klipper.write_module",
        force=force,
        option="out_dir",
    )
    return KlipperModule(
        module_path=module_path,
        data_path=data_path,
        config_path=config_path,
        config=config,
        grid=h,
        shape=tuple(int(n) for n in C.shape[:3]),
        radius=radius,
        z_range=z_range,
        max_interpolation_error=err,
        check_points=check_points,
        segment_length=seg,
        max_correction=float(np.linalg.norm(exact, axis=1).max()),
    )
