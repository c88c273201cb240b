"""Priors on the 60 raw errors for calibration (docs/math.md#priors).

A prior says how large the errors of a machine of this kind usually are; the MAP calibration
(``Machine.identify(measurements, prior=...)``) uses it to fix what the data cannot see and to
keep the rest plausible, and ``prior="auto"`` scales it by evidence.

* ``delta_printer(...)``: a hobby delta printer (aluminium-extrusion frame, printed or moulded
  corners, carbon or aluminium rods with ball or magnetic joints, endstop switches), as
  tolerances t (normal, sigma = t / k_sigma, k_sigma = 2 by default):

  ============================  ==========  =================================================
  raw errors                    t           why
  ============================  ==========  =================================================
  ``day``, ``daz`` (tower       0.4 mm      extrusion cut length +-0.2-0.5 mm and corner parts
  position: radius, angle)                  +-0.2-0.3 mm (printed or moulded) place a tower
  ``drho`` (endstop)            0.5 mm      switch mounting on the tower; the trigger itself
                                            repeats to 0.01-0.05 mm
  ``dL1``, ``dL2`` (rods)       0.3 mm      kit rods are matched to 0.1-0.3 mm; jig-made pairs
                                            to 0.05 mm
  ``dthAy``, ``dthAz`` (tower   0.25 deg    extrusion straightness and corner squareness:
  lean)                                     0.25 deg is 0.44 mm per 100 mm of height
  other lengths (joints,        0.05 mm     carriage and effector machining / printing of the
  effector, rod spacing)                    joint seats
  other angles                  0.05 deg    the same parts' squareness
  ============================  ==========  =================================================

  ``scale`` multiplies every tolerance (an owner's printer is often worse than this: let
  ``prior="auto"`` choose the scale by evidence).
* ``default_prior(machine)``: delta_printer for the linear Delta, the paper's tolerances
  (0.05 mm, 0.03 deg, 3 sigma) otherwise;
* ``scaled(prior, factor)``: every tolerance times factor;
* ``load(path)``: a prior from a small TOML or CSV file of standard deviations by raw-parameter
  label (lengths mm, angles degrees), parsed by whitelist."""

from __future__ import annotations

import csv
import math
import os
from typing import TYPE_CHECKING

import numpy as np

from . import _core, _labels
from . import _validate as v
from ._optional import tomllib as _tomllib
from ._tolerance import Tolerances

if TYPE_CHECKING:
    from ._machine import Machine

RAW = tuple(_core.RAW_PARAMETERS)
STEMS = tuple(dict.fromkeys(label[:-1] for label in RAW))
PRIOR_FILE_UNITS = "mm and deg"
_MAX_FILE_BYTES = 64 * 1024


def delta_printer(
    machine: Machine | None = None,
    lean_deg: float = 0.25,
    other_mm: float = 0.05,
    other_deg: float = 0.05,
    k_sigma: float = 2.0,
    scale: float = 1.0,
    tower_mm: float = 0.4,
    endstop_mm: float = 0.5,
    rod_mm: float = 0.3,
) -> Tolerances:
    """The prior of a hobby delta printer (module docstring): normal, sigma = t / k_sigma, with
    tolerances t on each kind of error, all times ``scale``.

    Parameters
    ----------
    machine : Machine or None, optional
        Unused (the numbers are in mm and degrees, not relative to the size; accepted for symmetry
        with ``default_prior``).
    lean_deg : float, optional
        Tower directions (dthAy, dthAz), degrees.
    other_mm : float, optional
        The other lengths, mm.
    other_deg : float, optional
        The other angles, degrees.
    k_sigma : float, optional
        sigma = t / k_sigma.
    scale : float, optional
        Every tolerance times scale.
    tower_mm : float, optional
        The tower positions (day, daz), mm.
    endstop_mm : float, optional
        The endstops (drho), mm.
    rod_mm : float, optional
        The rods (dL1, dL2), mm.

    Returns
    -------
    Tolerances

    Examples
    --------
    >>> from pkmsens import priors
    >>> p = priors.delta_printer()
    >>> p.distribution, p.k_sigma
    ('normal', 2.0)
    """
    scale = v.positive(scale, "scale")
    for name, val in (
        ("lean_deg", lean_deg),
        ("other_mm", other_mm),
        ("other_deg", other_deg),
        ("tower_mm", tower_mm),
        ("endstop_mm", endstop_mm),
        ("rod_mm", rod_mm),
    ):
        v.nonnegative(val, name)
    vals = np.empty(60)
    for i, label in enumerate(RAW):
        stem = label[:-1]
        if stem in ("day", "daz"):
            vals[i] = tower_mm
        elif stem == "drho":
            vals[i] = endstop_mm
        elif stem in ("dL1", "dL2"):
            vals[i] = rod_mm
        elif stem in ("dthAy", "dthAz"):
            vals[i] = np.deg2rad(lean_deg)
        elif _labels.is_angle(stem):
            vals[i] = np.deg2rad(other_deg)
        else:
            vals[i] = other_mm
    if scale != 1.0:
        vals = vals * scale
    return Tolerances(values=vals, k_sigma=k_sigma)


def default_prior(machine: Machine) -> Tolerances:
    """The default prior of a machine: ``delta_printer()`` for the linear Delta; the paper's
    tolerances (0.05 mm, 0.03 deg, normal, 3 sigma) for the others.

    Parameters
    ----------
    machine : Machine
        The machine.

    Returns
    -------
    Tolerances
    """
    if getattr(machine, "name", None) == "linear_delta":
        return delta_printer(machine)
    return Tolerances(length=0.05, angle=np.deg2rad(0.03))


def scaled(prior: Tolerances, factor: float) -> Tolerances:
    """The same prior with every tolerance multiplied by a factor.

    Parameters
    ----------
    prior : Tolerances
        The prior.
    factor : float
        > 0.

    Returns
    -------
    Tolerances

    Raises
    ------
    ValueError
        factor <= 0 or not finite.
    """
    if not isinstance(prior, Tolerances) or prior.parameters != "raw":
        raise TypeError("prior must be a pkmsens.Tolerances on the raw errors (parameters='raw')")
    factor = v.positive(factor, "factor")
    return Tolerances(values=np.asarray(prior.values) * factor, k_sigma=prior.k_sigma, distribution=prior.distribution)


def _expand(label: str) -> list:
    if label in RAW:
        return [RAW.index(label)]
    if label in STEMS:
        return [RAW.index(label + str(i)) for i in (1, 2, 3)]
    raise ValueError(
        f"prior file: unknown parameter {label!r}; allowed: the raw labels (drho1, dthAy2, ...), their stems "
        f"for all three legs ({', '.join(STEMS)}), 'length' and 'angle' (defaults)"
    )


def _number(text, where: str) -> float:
    if isinstance(text, bool) or not isinstance(text, (int, float, str)):
        raise ValueError(f"prior file: {where}: a number is required, got {text!r}")
    try:
        x = float(text)
    except ValueError:
        raise ValueError(f"prior file: {where}: not a number: {text!r}") from None
    if not math.isfinite(x) or x < 0:
        raise ValueError(f"prior file: {where}: a standard deviation must be finite and >= 0, got {text!r}")
    return x


def from_sigmas(entries: dict) -> Tolerances:
    """A normal prior from standard deviations.

    Parameters
    ----------
    entries : dict
        {label: sigma}, lengths in mm and angles in DEGREES; labels: raw labels, stems for all three
        legs (``dthAy``), "length" and "angle" for every other length / angle; a sigma of 0 fixes
        the parameter at 0.

    Returns
    -------
    Tolerances

    Raises
    ------
    ValueError
        Unknown labels, negative sigmas, or parameters not covered.

    Examples
    --------
    >>> from pkmsens import priors
    >>> p = priors.from_sigmas({"length": 0.05, "angle": 0.05})
    >>> p.values.shape
    (60,)
    """
    if not isinstance(entries, dict) or not entries:
        raise ValueError("prior file: no standard deviations given")
    sig = np.full(60, np.nan)
    is_angle = _labels.angle_mask("raw")
    for key in ("length", "angle"):
        if key in entries:
            x = _number(entries[key], key)
            sig[is_angle if key == "angle" else ~is_angle] = np.deg2rad(x) if key == "angle" else x
    for key in sorted((k for k in entries if k not in ("length", "angle")), key=lambda k: (k in RAW, k)):
        if not isinstance(key, str):
            raise ValueError(f"prior file: keys must be parameter labels, got {key!r}")
        x = _number(entries[key], key)
        for i in _expand(key):
            sig[i] = np.deg2rad(x) if is_angle[i] else x
    missing = [RAW[i] for i in np.flatnonzero(np.isnan(sig))]
    if missing:
        raise ValueError(
            f"prior file: no standard deviation for {', '.join(missing[:6])}{' ...' if len(missing) > 6 else ''}; "
            "give them, their stems, or the defaults 'length' (mm) and 'angle' (deg)"
        )
    return Tolerances(values=sig, k_sigma=1.0)


def load(path: str | os.PathLike[str]) -> Tolerances:
    """A prior from a file of standard deviations (lengths mm, angles degrees).

    TOML (``.toml``, read with tomllib, or tomli on Python 3.10): ``units = "mm and deg"``
    (required) and a table ``[sigma]`` of ``label = value`` (raw labels such as ``drho1``, stems
    such as ``dthAy`` for the three legs, ``length`` / ``angle`` for the rest). CSV (``.csv``): a
    header ``parameter,sigma`` then one ``label,value`` a line; lines starting with # are
    comments. Nothing else is accepted.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    Tolerances

    Raises
    ------
    ValueError
        Another extension, a malformed file, unknown keys or labels (the message names them).
    """
    path = os.fspath(path)
    try:
        size = os.path.getsize(path)
    except OSError as exc:
        raise ValueError(f"prior file {path!r}: {exc.strerror or exc}") from None
    if size > _MAX_FILE_BYTES:
        raise ValueError(f"prior file {path!r}: {size} bytes, more than the {_MAX_FILE_BYTES} allowed")
    ext = os.path.splitext(path)[1].lower()
    if ext == ".toml":
        tomllib = _tomllib()
        try:
            with open(path, "rb") as f:
                doc = tomllib.load(f)
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(f"prior file {path!r}: not valid TOML: {exc}") from None
        extra = set(doc) - {"units", "sigma"}
        if extra:
            raise ValueError(f"prior file {path!r}: unknown keys {sorted(extra)}; allowed: units, [sigma]")
        if doc.get("units") != PRIOR_FILE_UNITS:
            raise ValueError(f"prior file {path!r}: units must be {PRIOR_FILE_UNITS!r} (lengths mm, angles degrees)")
        table = doc.get("sigma")
        if not isinstance(table, dict):
            raise ValueError(f"prior file {path!r}: a [sigma] table of label = standard deviation is required")
        return from_sigmas(table)
    if ext == ".csv":
        try:
            with open(path, newline="", encoding="utf-8") as f:
                lines = [ln for ln in f.read().splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
        except UnicodeDecodeError:
            raise ValueError(f"prior file {path!r}: not UTF-8 text") from None
        try:
            rows = list(csv.reader(lines, strict=True))
        except csv.Error as exc:
            raise ValueError(f"prior file {path!r}: not valid CSV ({exc}); expected lines 'parameter,sigma'") from None
        if not rows or [c.strip() for c in rows[0]] != ["parameter", "sigma"]:
            raise ValueError(f"prior file {path!r}: the first line must be the header 'parameter,sigma'")
        entries = {}
        for k, row in enumerate(rows[1:], start=2):
            if len(row) != 2:
                raise ValueError(f"prior file {path!r}: line {k}: two cells (parameter,sigma) expected, got {row}")
            label = row[0].strip()
            if label in entries:
                raise ValueError(f"prior file {path!r}: {label!r} given twice")
            entries[label] = row[1].strip()
        return from_sigmas(entries)
    raise ValueError(f"prior file {path!r}: the name must end in .toml or .csv")
