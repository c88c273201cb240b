"""Calibration measurements (docs/math.md#measurements).

Four kinds, each with commanded joint coordinates rho (mm, what the controller believes), the
measured values and a standard deviation sigma:

* ``position``: the platform position p (mm) seen by an instrument (laser tracker, CMM);
* ``pose``: position p (mm) and rotation vector theta (rad), with sigma (mm) and sigma_angle (rad);
* ``height``: the height z (mm) of the platform when a probe touches a flat bed;
* ``distance``: the distance d (mm) between the platform positions at two commanded points
  rho (a) and rho_b (b) (a ball bar, or two features of a printed object).
"""

from __future__ import annotations

import csv
import html
import io
import math
import os
import re
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _files, _result
from . import _validate as v
from ._labels import pandas

KINDS = ("position", "pose", "height", "distance")
ROWS = {"position": 3, "pose": 6, "height": 1, "distance": 1}

# CSV columns (units in the names); unused cells are empty.
CSV_COLUMNS = (
    "kind",
    "rho1_mm",
    "rho2_mm",
    "rho3_mm",
    "rho_b1_mm",
    "rho_b2_mm",
    "rho_b3_mm",
    "x_mm",
    "y_mm",
    "z_mm",
    "theta_x_rad",
    "theta_y_rad",
    "theta_z_rad",
    "height_mm",
    "distance_mm",
    "sigma_mm",
    "sigma_angle_rad",
)
CSV_BANNER = "# pkmsens calibration measurements; lengths in mm, angles in rad"


def _sigma(value, n: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float) if not isinstance(value, (str, bytes)) else None
    if arr is None or arr.dtype.kind not in "f":
        raise TypeError(f"{name} must be a number or an array of shape ({n},)")
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a number or have shape ({n},), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"{name} must be finite and > 0")
    return np.ascontiguousarray(arr)


def _rows(value, name: str, width: int = 3, n: int | None = None) -> np.ndarray:
    arr, _ = v.poses(value, name, width=width)
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"{name} must have {n} rows (one per measurement), got {arr.shape[0]}")
    return arr


def _column(value, name: str, n: int) -> np.ndarray:
    arr = v._numeric_array(value, name)
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},) (one value per measurement), got shape {arr.shape}")
    return arr


class Measurements:
    """Measurements of a real machine for its calibration (mm, rad); see the module docstring.

    Build them with ``Measurements.positions(rho, p, sigma)``, ``.poses(...)``, ``.heights(...)``,
    ``.distances(...)``, combine them with ``+``, index them (``meas[:5]``), save them with
    ``save_csv(path)`` and read them with ``Measurements.load_csv(path)``. A real machine simulates
    them: ``m.with_errors(e).measure(kind, rho, ...)``. The constructor takes the arrays of every
    kind at once (as ``load_csv`` does).

    Parameters
    ----------
    kind : array_like
        (N,) integer kind codes: indices into ``KINDS`` (position, pose, height, distance).
    rho : array_like
        (N, 3) commanded joint coordinates, mm.
    rho_b : array_like
        (N, 3) the second commanded points of distances (NaN for the other kinds), mm.
    value : array_like
        (N, 6) the measured values: a position (mm) in the first 3 columns, a pose's rotation vector
        (rad) in the last 3, a height or a distance (mm) in the first; NaN elsewhere.
    sigma : array_like
        (N,) standard deviations of the lengths, mm.
    sigma_angle : array_like
        (N,) of the angles, rad (NaN but for poses).

    Raises
    ------
    TypeError
        kind is not an integer array.
    ValueError
        An unknown kind code, or arrays of different lengths.

    Examples
    --------
    >>> import pkmsens
    >>> meas = pkmsens.Measurements.heights([[1.0, 2.0, 3.0], [2.0, 2.0, 2.0]], [0.01, -0.02], 0.005)
    >>> meas, len(meas), meas.rows
    (Measurements(2 height), 2, 2)
    """

    def __init__(
        self,
        kind: npt.ArrayLike,
        rho: npt.ArrayLike,
        rho_b: npt.ArrayLike,
        value: npt.ArrayLike,
        sigma: npt.ArrayLike,
        sigma_angle: npt.ArrayLike,
    ):
        codes = np.asarray(kind)
        if codes.size == 0 and codes.dtype.kind == "f":
            codes = codes.astype(np.int32)  # an empty list: no measurement
        if codes.dtype.kind not in "iu" or codes.ndim > 1:
            raise TypeError(
                "kind must be a 1-D array of integer kind codes: "
                + ", ".join(f"{i} ({k})" for i, k in enumerate(KINDS))
                + f"; got {codes.dtype} of shape {codes.shape} (build measurements with Measurements.positions, ...)"
            )
        bad = (codes < 0) | (codes >= len(KINDS))
        if np.any(bad):
            j = int(np.argmax(bad.reshape(-1)))
            raise ValueError(
                f"kind[{j}] = {int(codes.reshape(-1)[j])} is not a kind code; allowed: "
                + ", ".join(f"{i} ({k})" for i, k in enumerate(KINDS))
            )
        self.kind = np.ascontiguousarray(codes, dtype=np.int32).reshape(-1)
        self.rho = np.ascontiguousarray(rho, dtype=float).reshape(-1, 3)
        self.rho_b = np.ascontiguousarray(rho_b, dtype=float).reshape(-1, 3)
        self.value = np.ascontiguousarray(value, dtype=float).reshape(-1, 6)
        self.sigma = np.ascontiguousarray(sigma, dtype=float).reshape(-1)
        self.sigma_angle = np.ascontiguousarray(sigma_angle, dtype=float).reshape(-1)
        n = len(self.kind)
        if not all(len(a) == n for a in (self.rho, self.rho_b, self.value, self.sigma, self.sigma_angle)):
            raise ValueError("measurements: every array needs one row per measurement")
        for a in (self.kind, self.rho, self.rho_b, self.value, self.sigma, self.sigma_angle):
            a.setflags(write=False)

    # ---- constructors ---------------------------------------------------------------------
    @classmethod
    def _make(cls, kind: str, rho, rho_b=None, value=None, sigma=None, sigma_angle=None):
        n = len(rho)
        k = np.full(n, KINDS.index(kind), dtype=np.int32)
        rb = np.full((n, 3), np.nan) if rho_b is None else rho_b
        sa = np.full(n, np.nan) if sigma_angle is None else sigma_angle
        return cls(k, rho, rb, value, sigma, sa)

    @classmethod
    def positions(cls, rho: npt.ArrayLike, p: npt.ArrayLike, sigma: npt.ArrayLike) -> Measurements:
        """Measured platform positions.

        Parameters
        ----------
        rho : array_like
            Commanded joint coordinates (N, 3), mm.
        p : array_like
            The measured positions (N, 3), mm.
        sigma : float or array_like
            Standard deviation (mm), a scalar or (N,).

        Returns
        -------
        Measurements

        Raises
        ------
        ValueError
            Wrong shapes, non-finite values or sigma <= 0.
        """
        R = _rows(rho, "rho")
        P = _rows(p, "p", n=len(R))
        value = np.full((len(R), 6), np.nan)
        value[:, :3] = P
        return cls._make("position", R, value=value, sigma=_sigma(sigma, len(R), "sigma"))

    @classmethod
    def poses(
        cls,
        rho: npt.ArrayLike,
        p: npt.ArrayLike,
        theta: npt.ArrayLike,
        sigma: npt.ArrayLike,
        sigma_angle: npt.ArrayLike,
    ) -> Measurements:
        """Measured platform poses: positions and rotation vectors.

        Parameters
        ----------
        rho : array_like
            Commanded joint coordinates (N, 3), mm.
        p : array_like
            The measured positions (N, 3), mm.
        theta : array_like
            The measured rotation vectors (N, 3), rad.
        sigma : float or array_like
            Standard deviation of the positions (mm), a scalar or (N,).
        sigma_angle : float or array_like
            Of the angles (rad), a scalar or (N,).

        Returns
        -------
        Measurements

        Raises
        ------
        ValueError
            Wrong shapes, non-finite values or sigmas <= 0.
        """
        R = _rows(rho, "rho")
        value = np.hstack([_rows(p, "p", n=len(R)), _rows(theta, "theta", n=len(R))])
        return cls._make(
            "pose",
            R,
            value=value,
            sigma=_sigma(sigma, len(R), "sigma"),
            sigma_angle=_sigma(sigma_angle, len(R), "sigma_angle"),
        )

    @classmethod
    def heights(cls, rho: npt.ArrayLike, z: npt.ArrayLike, sigma: npt.ArrayLike) -> Measurements:
        """Heights of the platform touching a flat bed (probing).

        Parameters
        ----------
        rho : array_like
            Commanded joint coordinates (N, 3), mm.
        z : array_like
            The measured heights (N,), mm.
        sigma : float or array_like
            Standard deviation (mm), a scalar or (N,).

        Returns
        -------
        Measurements

        Raises
        ------
        ValueError
            Wrong shapes, non-finite values or sigma <= 0.

        Examples
        --------
        >>> import pkmsens
        >>> pkmsens.Measurements.heights([[1.0, 2.0, 3.0]], [0.01], 0.005).kinds
        ('height',)
        """
        R = _rows(rho, "rho")
        value = np.full((len(R), 6), np.nan)
        value[:, 0] = _column(z, "z", len(R))
        return cls._make("height", R, value=value, sigma=_sigma(sigma, len(R), "sigma"))

    @classmethod
    def distances(
        cls, rho_a: npt.ArrayLike, rho_b: npt.ArrayLike, d: npt.ArrayLike, sigma: npt.ArrayLike
    ) -> Measurements:
        """Distances between the platform positions at two commanded points (a printed object measured
        with a caliper, a ball bar...).

        Parameters
        ----------
        rho_a : array_like
            The first commanded points (N, 3), mm.
        rho_b : array_like
            The second commanded points (N, 3), mm.
        d : array_like
            The measured distances (N,), mm (>= 0).
        sigma : float or array_like
            Standard deviation (mm), a scalar or (N,).

        Returns
        -------
        Measurements

        Raises
        ------
        ValueError
            Wrong shapes, non-finite values, negative distances or sigma <= 0.
        """
        A = _rows(rho_a, "rho_a")
        B = _rows(rho_b, "rho_b", n=len(A))
        dd = _column(d, "d", len(A))
        if np.any(dd < 0):
            raise ValueError("d must be >= 0 (distances in mm)")
        value = np.full((len(A), 6), np.nan)
        value[:, 0] = dd
        return cls._make("distance", A, rho_b=B, value=value, sigma=_sigma(sigma, len(A), "sigma"))

    # ---- container ------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.kind)

    def __add__(self, other: Measurements) -> Measurements:
        if not isinstance(other, Measurements):
            return NotImplemented
        return Measurements(
            np.concatenate([self.kind, other.kind]),
            np.vstack([self.rho, other.rho]),
            np.vstack([self.rho_b, other.rho_b]),
            np.vstack([self.value, other.value]),
            np.concatenate([self.sigma, other.sigma]),
            np.concatenate([self.sigma_angle, other.sigma_angle]),
        )

    def __getitem__(self, index) -> Measurements:
        idx = np.arange(len(self))[index]
        idx = np.atleast_1d(idx)
        return Measurements(
            self.kind[idx], self.rho[idx], self.rho_b[idx], self.value[idx], self.sigma[idx], self.sigma_angle[idx]
        )

    @property
    def kinds(self) -> tuple:
        """The kind name of each measurement."""
        return tuple(KINDS[k] for k in self.kind)

    @property
    def rows(self) -> int:
        """Number of residual rows (3 per position, 6 per pose, 1 per height or distance)."""
        return int(sum(ROWS[KINDS[k]] for k in self.kind))

    def counts(self) -> dict[str, int]:
        """The number of measurements of each kind present.

        Returns
        -------
        dict
            {kind name: count}.
        """
        return {k: int(np.sum(self.kind == i)) for i, k in enumerate(KINDS) if np.any(self.kind == i)}

    def of_kind(self, kind: str) -> Measurements:
        """Only the measurements of one kind.

        Parameters
        ----------
        kind : {"position", "pose", "height", "distance"}
            The kind.

        Returns
        -------
        Measurements

        Raises
        ------
        ValueError
            An unknown kind.
        """
        v.choice(kind, "kind", KINDS)
        return self[np.flatnonzero(self.kind == KINDS.index(kind))]

    def _arrays(self):
        return self.kind, self.rho, self.rho_b, self.value, self.sigma, self.sigma_angle

    def __repr__(self):
        what = ", ".join(f"{n} {k}" for k, n in self.counts().items()) or "empty"
        return f"Measurements({what})"

    def _repr_html_(self) -> str:
        rows = "".join(
            f"<tr><th style='text-align:left'>{html.escape(k)}</th><td>{n}</td></tr>" for k, n in self.counts().items()
        )
        return f"<table><caption>Measurements ({len(self)})</caption>{rows}</table>"

    def __eq__(self, other: object) -> bool:
        """The same measurements in the same order (arrays equal, NaN equal to NaN)."""
        if not isinstance(other, Measurements):
            return NotImplemented
        return all(
            a.shape == b.shape and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
            for a, b in zip(self._arrays(), other._arrays())
        )

    __hash__ = None  # type: ignore[assignment]

    def to_dict(self) -> dict:
        """The measurements as JSON data: kind names and the arrays as lists (NaN as None), with their
        units under "units".

        Returns
        -------
        dict
        """
        return {
            "kind": list(self.kinds),
            "rho": _result.plain(self.rho),
            "rho_b": _result.plain(self.rho_b),
            "value": _result.plain(self.value),
            "sigma": _result.plain(self.sigma),
            "sigma_angle": _result.plain(self.sigma_angle),
            "units": {
                "rho": "mm",
                "rho_b": "mm",
                "value": "mm (positions, heights, distances), rad (the rotation vector of poses)",
                "sigma": "mm",
                "sigma_angle": "rad",
            },
        }

    def to_dataframe(self) -> Any:
        """One row per measurement: kind, rho_1..3, rho_b_1..3 (mm), value_1..6 (mm, rad), sigma (mm),
        sigma_angle (rad).

        Returns
        -------
        pandas.DataFrame

        Raises
        ------
        ImportError
            pandas is not installed (``pip install "pkmsens[pandas]"``).
        """
        pd = pandas()
        cols: dict[str, Any] = {"kind": list(self.kinds)}
        for name, a in (("rho", self.rho), ("rho_b", self.rho_b), ("value", self.value)):
            for j in range(a.shape[1]):
                cols[f"{name}_{j + 1}"] = a[:, j]
        cols["sigma"], cols["sigma_angle"] = self.sigma, self.sigma_angle
        return pd.DataFrame(cols)

    # ---- CSV ------------------------------------------------------------------------------
    def save_csv(self, path: str | os.PathLike[str]) -> None:
        """Write the measurements to a CSV file: a banner line, then a header with units; every number as
        the shortest text that reads back to the same float. Written to a temporary file beside it and
        moved into place (os.replace).

        Parameters
        ----------
        path : str or os.PathLike
            The file to write.

        Raises
        ------
        ValueError
            A symbolic link, folder or device at path (refused), or another output-policy refusal.

        Examples
        --------
        >>> import pkmsens
        >>> meas = pkmsens.Measurements.heights([[1.0, 2.0, 3.0]], [0.01], 0.005)
        >>> meas.save_csv("heights.csv")
        >>> pkmsens.Measurements.load_csv("heights.csv") == meas
        True
        """

        def cell(x):
            return "" if not np.isfinite(x) else repr(float(x))

        buf = io.StringIO(newline="")
        buf.write(CSV_BANNER + "\n")
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(CSV_COLUMNS)
        for i in range(len(self)):
            kind = KINDS[self.kind[i]]
            val = self.value[i]
            xyz = val[:3] if kind in ("position", "pose") else [np.nan] * 3
            th = val[3:6] if kind == "pose" else [np.nan] * 3
            h = val[0] if kind == "height" else np.nan
            d = val[0] if kind == "distance" else np.nan
            rb = self.rho_b[i] if kind == "distance" else [np.nan] * 3
            w.writerow(
                [
                    kind,
                    *map(cell, self.rho[i]),
                    *map(cell, rb),
                    *map(cell, xyz),
                    *map(cell, th),
                    cell(h),
                    cell(d),
                    cell(self.sigma[i]),
                    cell(self.sigma_angle[i]) if kind == "pose" else "",
                ]
            )
        _files.write_file_atomic(path, buf.getvalue().encode("utf-8"))

    @classmethod
    def load_csv(cls, path: str | os.PathLike[str]) -> Measurements:
        """Read measurements written by ``save_csv`` (or by hand in the same format: the header row must
        name the columns with their units exactly; lines starting with # are comments).

        The file must be a regular file of at most CSV_LIMIT bytes (a FIFO or device is refused at
        once), UTF-8 with or without a byte-order mark (Excel's "CSV UTF-8"); numbers are plain
        decimals (``-12.5``, ``1e-3``; no ``nan``, ``inf``, ``0x1p3``, ``1_000`` or non-ASCII digits).
        Linear in the number of rows.

        Parameters
        ----------
        path : str or os.PathLike
            The file to read.

        Returns
        -------
        Measurements

        Raises
        ------
        TypeError
            path is not a file name.
        ValueError
            A bad file (the message names the line and what is wrong).
        """
        if not isinstance(path, (str, os.PathLike)) or isinstance(path, bytes):
            raise TypeError(f"path must be a file name, got {type(path).__name__}")
        text = _files.read_text(path, limit=CSV_LIMIT, what="measurements file")
        all_lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
        numbered = [(no, line) for no, line in enumerate(all_lines, start=1) if _is_data(line)]
        if not numbered:
            raise ValueError(f"{path}: no header row; expected the columns {','.join(CSV_COLUMNS)}")
        header = tuple(c.strip() for c in _csv_row(path, numbered[0]))
        if header != CSV_COLUMNS:
            raise ValueError(f"{path}: line {numbered[0][0]}: {_header_problem(header)}")
        n = len(numbered) - 1
        if n == 0:
            raise ValueError(f"{path}: no measurements after the header")
        kind, values = _fast_rows([line for _, line in numbered[1:]])
        if kind is None:  # quoted cells, spaces in empty cells, or a bad row: cell by cell
            kind = np.empty(n, dtype=np.int32)
            values = []
            for r in range(n):
                cells = _check_row(path, numbered[r + 1])
                kind[r] = _KIND_INDEX[cells[0]]
                values.append([float(c) if c else math.nan for c in cells[1:]])
        table = np.full((n, len(CSV_COLUMNS)), np.nan)
        table[:, 1:] = np.array(values, dtype=float)
        table[~_NEED[kind]] = np.nan  # the columns a kind does not use are ignored
        lines = np.array([no for no, _ in numbered[1:]])
        missing = np.argwhere(np.isnan(table) & _NEED[kind])  # empty cells are NaN; none is parsed as NaN
        if len(missing):
            r, j = missing[0]
            raise ValueError(
                f"{path}: line {lines[r]}: column {CSV_COLUMNS[j]} is required for a {KINDS[kind[r]]} measurement"
            )
        over = np.argwhere(np.isinf(table))
        if len(over):
            r, j = over[0]
            raise ValueError(
                f"{path}: line {lines[r]}: column {CSV_COLUMNS[j]} must be finite, got {float(table[r, j])!r}"
            )
        sigma = table[:, 15]
        _positive_column(path, lines, sigma, "sigma_mm", np.ones(n, bool))
        is_pose = kind == KINDS.index("pose")
        _positive_column(path, lines, table[:, 16], "sigma_angle_rad", is_pose)
        is_dist = kind == KINDS.index("distance")
        bad = np.flatnonzero(is_dist & (table[:, 14] < 0))
        if len(bad):
            raise ValueError(
                f"{path}: line {lines[bad[0]]}: distance_mm must be >= 0 (mm), got {float(table[bad[0], 14])!r}"
            )
        rho = table[:, 1:4]
        rho_b = np.where(is_dist[:, None], table[:, 4:7], np.nan)
        value = np.full((n, 6), np.nan)
        is_pos = kind == KINDS.index("position")
        value[is_pos | is_pose, :3] = table[is_pos | is_pose, 7:10]
        value[is_pose, 3:6] = table[is_pose, 10:13]
        is_h = kind == KINDS.index("height")
        value[is_h, 0] = table[is_h, 13]
        value[is_dist, 0] = table[is_dist, 14]
        sigma_angle = np.where(is_pose, table[:, 16], np.nan)
        return cls(kind, rho, rho_b, value, sigma, sigma_angle)


CSV_LIMIT = 1 << 28  # bytes (256 MiB, about 1.7 million rows) read by Measurements.load_csv

# A plain decimal number: ASCII digits, one optional sign, point and exponent (no inf/nan, hex,
# underscores or other digits, which float() would take).
_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)

# The columns each kind needs (the others are ignored and may be empty).
_REQUIRED = {
    KINDS.index("position"): frozenset({1, 2, 3, 7, 8, 9, 15}),
    KINDS.index("pose"): frozenset({1, 2, 3, 7, 8, 9, 10, 11, 12, 15, 16}),
    KINDS.index("height"): frozenset({1, 2, 3, 13, 15}),
    KINDS.index("distance"): frozenset({1, 2, 3, 4, 5, 6, 14, 15}),
}


_KIND_INDEX = {k: i for i, k in enumerate(KINDS)}
_NEED = np.zeros((len(KINDS), len(CSV_COLUMNS)), dtype=bool)
for _k, _cols in _REQUIRED.items():
    _NEED[_k, sorted(_cols)] = True


def _is_data(line: str) -> bool:
    """Not blank, not a comment (# after optional spaces)."""
    stripped = line.lstrip()
    return bool(stripped) and stripped[0] != "#"


_PLAIN_TEXT = re.compile(r"[0-9eE+\-., \t]*", re.ASCII)


def _fast_rows(lines: list[str]):
    """(kind (n,), values (n, 16)) of data rows in the plain format save_csv writes, in linear
    time with a few passes at C speed; (None, None) if any row needs the cell-by-cell check (a
    quoted or empty required cell, a filled unused one, a bad number, a wrong count of cells).
    It accepts exactly what the check accepts: only ASCII digits, signs, points, e/E, spaces
    and commas reach float(), which then reads plain decimals only (no inf, nan, hex or _)."""
    n, width = len(lines), len(CSV_COLUMNS)
    flat = ",".join(lines).split(",")
    if len(flat) != n * width:
        return None, None
    # A row with a cell too many or too few shifts a kind name into a number column (or a
    # number into the kind column) of a later row: the checks below send the file to the
    # cell-by-cell path, which names the row.
    cells = np.array(flat, dtype=object).reshape(n, width)
    kind = np.array([_KIND_INDEX.get(k, -1) for k in cells[:, 0].tolist()], dtype=np.int32)
    if np.any(kind < 0):
        return None, None
    numbers = cells[:, 1:]
    values = np.full((n, width - 1), np.nan)
    for k in range(len(KINDS)):
        rows = np.flatnonzero(kind == k)
        if not len(rows):
            continue
        need = _NEED[k, 1:]
        mine = numbers[rows]
        if not np.all(mine[:, ~need] == ""):
            return None, None
        texts = mine[:, need].ravel().tolist()
        if not _PLAIN_TEXT.fullmatch(",".join(texts)):
            return None, None
        try:
            vals = list(map(float, texts))
        except ValueError:  # an empty required cell, or a malformed number
            return None, None
        values[np.ix_(rows, np.flatnonzero(need))] = np.array(vals, dtype=float).reshape(len(rows), -1)
    return kind, values


def _csv_row(path, numbered_line) -> list[str]:
    """One line parsed as CSV (quotes allowed); an error names the line."""
    line_no, line = numbered_line
    try:
        rows = list(csv.reader([line], strict=True))
    except csv.Error as exc:
        raise ValueError(f"{path}: line {line_no}: not valid CSV: {exc}") from None
    if len(rows) != 1:
        raise ValueError(f"{path}: line {line_no}: not one CSV row (a quoted cell must not span lines)")
    return rows[0]


def _check_row(path, numbered_line) -> list[str]:
    """The cells of a data row that the one-regex check did not take; raises ValueError naming
    the line, the column and what is allowed for the first bad cell."""
    line_no = numbered_line[0]
    row = _csv_row(path, numbered_line)
    where = f"{path}: line {line_no}"
    if len(row) != len(CSV_COLUMNS):
        raise ValueError(f"{where}: expected {len(CSV_COLUMNS)} cells, got {len(row)}")
    k = _KIND_INDEX.get(row[0].strip())
    if k is None:
        raise ValueError(f"{where}: kind must be one of {', '.join(KINDS)}, got {ascii(row[0].strip())}")
    for j in range(1, len(CSV_COLUMNS)):
        cell = row[j].strip()
        if not cell:
            if j in _REQUIRED[k]:
                raise ValueError(f"{where}: column {CSV_COLUMNS[j]} is required for a {KINDS[k]} measurement")
        elif not _NUMBER.fullmatch(cell):
            raise ValueError(
                f"{where}: column {CSV_COLUMNS[j]} must be a plain decimal number (e.g. -12.5 or 1e-3), "
                f"got {ascii(cell)}"
            )
    return [c.strip() for c in row]


def _positive_column(path, lines, values, name: str, where) -> None:
    bad = np.flatnonzero(where & ~(values > 0))
    if len(bad):
        raise ValueError(f"{path}: line {lines[bad[0]]}: {name} must be > 0, got {float(values[bad[0]])!r}")


def _header_problem(header: tuple) -> str:
    """What is wrong with a header row, the differing cells shown with ascii() (an invisible or
    look-alike character shows as an escape, never as a header identical to the expected one)."""
    expected = ",".join(CSV_COLUMNS)
    if len(header) != len(CSV_COLUMNS):
        return (
            f"the header must be exactly {expected} (units in the names: mm and rad); got {len(header)} "
            f"columns: {ascii(','.join(header))}"
        )
    diffs = [
        f"column {j + 1} is {ascii(h)}, expected {ascii(e)}"
        for j, (h, e) in enumerate(zip(header, CSV_COLUMNS))
        if h != e
    ]
    return (
        f"the header must be exactly {expected} (units in the names: mm and rad); "
        + "; ".join(diffs[:3])
        + (f"; and {len(diffs) - 3} more" if len(diffs) > 3 else "")
    )
