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
import os

import numpy as np

from . import _validate as v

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

    Build them with ``Measurements.positions(rho, p, sigma)``, ``.poses(rho, p, theta, sigma,
    sigma_angle)``, ``.heights(rho, z, sigma)``, ``.distances(rho_a, rho_b, d, sigma)``, combine
    with ``+``, save with ``save_csv(path)`` and read with ``Measurements.load_csv(path)``. A real
    machine simulates them: ``m.with_errors(e).measure(kind, rho, ...)``."""

    def __init__(self, kind, rho, rho_b, value, sigma, sigma_angle):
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
    def positions(cls, rho, p, sigma) -> Measurements:
        """Positions p (N, 3) in mm measured at commanded rho (N, 3); sigma (mm) scalar or (N,)."""
        R = _rows(rho, "rho")
        P = _rows(p, "p", n=len(R))
        value = np.full((len(R), 6), np.nan)
        value[:, :3] = P
        return cls._make("position", R, value=value, sigma=_sigma(sigma, len(R), "sigma"))

    @classmethod
    def poses(cls, rho, p, theta, sigma, sigma_angle) -> Measurements:
        """Poses: positions p (N, 3) in mm and rotation vectors theta (N, 3) in rad at commanded
        rho (N, 3); sigma (mm) and sigma_angle (rad) scalars or (N,)."""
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
    def heights(cls, rho, z, sigma) -> Measurements:
        """Heights z (N,) in mm of the platform touching a flat bed at commanded rho (N, 3)."""
        R = _rows(rho, "rho")
        value = np.full((len(R), 6), np.nan)
        value[:, 0] = _column(z, "z", len(R))
        return cls._make("height", R, value=value, sigma=_sigma(sigma, len(R), "sigma"))

    @classmethod
    def distances(cls, rho_a, rho_b, d, sigma) -> Measurements:
        """Distances d (N,) in mm between the platform positions at commanded rho_a and rho_b (N, 3)."""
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
        """Number of measurements of each kind present."""
        return {k: int(np.sum(self.kind == i)) for i, k in enumerate(KINDS) if np.any(self.kind == i)}

    def of_kind(self, kind: str) -> Measurements:
        """Only the measurements of one kind."""
        v.choice(kind, "kind", KINDS)
        return self[np.flatnonzero(self.kind == KINDS.index(kind))]

    def _arrays(self):
        return self.kind, self.rho, self.rho_b, self.value, self.sigma, self.sigma_angle

    def __repr__(self):
        what = ", ".join(f"{n} {k}" for k, n in self.counts().items()) or "empty"
        return f"Measurements({what})"

    # ---- CSV ------------------------------------------------------------------------------
    def save_csv(self, path) -> None:
        """Write the measurements to a CSV file (a banner line, then a header with units)."""

        def cell(x):
            return "" if not np.isfinite(x) else repr(float(x))

        with open(path, "w", newline="") as f:
            f.write(CSV_BANNER + "\n")
            w = csv.writer(f)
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

    @classmethod
    def load_csv(cls, path) -> Measurements:
        """Read measurements written by save_csv (or by hand in the same format: the header row
        must name the columns with their units exactly; lines starting with # are comments)."""
        if not isinstance(path, (str, os.PathLike)):
            raise TypeError(f"path must be a file name, got {type(path).__name__}")
        with open(path, newline="") as f:
            lines = [line for line in f if line.strip() and not line.lstrip().startswith("#")]
        rows = list(csv.reader(lines))
        if not rows:
            raise ValueError(f"{path}: no header row; expected the columns {', '.join(CSV_COLUMNS)}")
        header = tuple(s.strip() for s in rows[0])
        if header != CSV_COLUMNS:
            raise ValueError(
                f"{path}: the header must be exactly {','.join(CSV_COLUMNS)} (units in the "
                f"names: mm and rad), got {','.join(header)}"
            )
        parts = []
        for line_no, row in enumerate(rows[1:], start=2):
            where = f"{path}: data row {line_no - 1}"
            if len(row) != len(CSV_COLUMNS):
                raise ValueError(f"{where}: expected {len(CSV_COLUMNS)} cells, got {len(row)}")
            kind = row[0].strip()
            if kind not in KINDS:
                raise ValueError(f"{where}: kind must be one of {', '.join(KINDS)}, got {kind!r}")

            def num(j, required=True):
                text = row[j].strip()
                if text == "":
                    if required:
                        raise ValueError(f"{where}: column {CSV_COLUMNS[j]} is required for a {kind} measurement")
                    return np.nan
                try:
                    x = float(text)
                except ValueError:
                    raise ValueError(f"{where}: column {CSV_COLUMNS[j]} must be a number, got {text!r}") from None
                if not np.isfinite(x):
                    raise ValueError(f"{where}: column {CSV_COLUMNS[j]} must be finite, got {text!r}")
                return x

            rho = [[num(1), num(2), num(3)]]
            sigma = num(15)
            if kind == "position":
                parts.append(cls.positions(rho, [[num(7), num(8), num(9)]], sigma))
            elif kind == "pose":
                parts.append(cls.poses(rho, [[num(7), num(8), num(9)]], [[num(10), num(11), num(12)]], sigma, num(16)))
            elif kind == "height":
                parts.append(cls.heights(rho, [num(13)], sigma))
            else:
                parts.append(cls.distances(rho, [[num(4), num(5), num(6)]], [num(14)], sigma))
        if not parts:
            raise ValueError(f"{path}: no measurements after the header")
        out = parts[0]
        for p in parts[1:]:
            out = out + p
        return out
