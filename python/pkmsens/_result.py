"""What every result class of pkmsens shares (``Result``): a compact ``repr`` (shapes and key
numbers, never an array dump), ``_repr_html_`` (a table in Jupyter), a JSON-serialisable
``to_dict()`` (plain floats, ints, str, lists and dicts; NaN and inf become None; the units
stated under "units") and equality by the fields' values (``_labels.ArrayEq``)."""

from __future__ import annotations

import dataclasses
import html
import math
from typing import Any

import numpy as np

from . import _labels

REPR_LIMIT = 480  # characters of a repr, at most


def plain(x: Any) -> Any:
    """x as JSON data: numpy arrays and tuples as (nested) lists, numpy scalars as Python
    numbers, NaN and infinities as None, objects of pkmsens by their own to_dict() (a machine by
    its name, dimensions and raw errors)."""
    if x is None or isinstance(x, (bool, str)):
        return x
    if isinstance(x, (np.bool_,)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, np.ndarray):
        if x.dtype.kind in "fc":
            return plain(x.tolist())
        return x.tolist() if x.dtype.kind in "biu" else [plain(e) for e in x.tolist()]
    if isinstance(x, dict):
        return {str(k): plain(val) for k, val in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(e) for e in x]
    to_dict = getattr(x, "to_dict", None)
    if callable(to_dict):
        return plain(to_dict())
    as_plain = getattr(type(x), "_plain_dict", None)  # Tolerances, Machine, RealMachine
    if callable(as_plain):
        return plain(as_plain(x))
    return repr(x)


def summary(x: Any, width: int = 60) -> str:
    """A short text for a field value: arrays by shape (and their value when tiny), floats to 4
    significant digits, nested results by class name."""
    if isinstance(x, np.ndarray):
        if x.size <= 3 and x.ndim <= 1:
            return "[" + ", ".join(summary(e) for e in x.tolist()) + "]"
        return f"<array {tuple(x.shape)}>"
    if isinstance(x, (float, np.floating)):
        return f"{float(x):.4g}"
    if isinstance(x, (bool, np.bool_, int, np.integer)) or x is None:
        return repr(x.item() if isinstance(x, np.generic) else x)
    if isinstance(x, str):
        s = repr(x)
        return s if len(s) <= width else s[: width - 4] + "...'"
    if isinstance(x, (tuple, list)):
        if len(x) <= 3 and all(isinstance(e, (int, float, str, np.floating, np.integer)) for e in x):
            inner = ", ".join(summary(e, width // 3) for e in x)
            s = f"({inner})" if isinstance(x, tuple) else f"[{inner}]"
            if len(s) <= width:
                return s
        return f"<{len(x)} items>"
    if isinstance(x, dict):
        if len(x) <= 3 and all(isinstance(e, (int, float, np.floating)) for e in x.values()):
            s = "{" + ", ".join(f"{k}: {summary(e)}" for k, e in x.items()) + "}"
            if len(s) <= width:
                return s
        return f"<{len(x)} entries>"
    return f"<{type(x).__name__}>"


class Result(_labels.ArrayEq):
    """The shared behaviour of the dataclass results (see the module docstring). A class may set
    ``_UNITS`` ({field: unit}) and ``_REPR`` (the fields its repr shows, default all public)."""

    _UNITS: dict = {}
    _REPR: tuple = ()

    def _public_fields(self) -> list[str]:
        return [f.name for f in dataclasses.fields(self) if not f.name.startswith("_")]

    def to_dict(self) -> dict:
        """The public fields as JSON data: ``json.dumps(r.to_dict(), allow_nan=False)`` works (arrays as
        lists, NaN and inf as None, nested results as their dicts); "units" names the unit of each
        field that has one (mm, rad, ...).

        Returns
        -------
        dict

        Examples
        --------
        >>> import json, pkmsens
        >>> m = pkmsens.Orthoglide()
        >>> d = m.worst_case(m.Q2, pkmsens.Tolerances()).to_dict()
        >>> d["units"]["position"], len(json.dumps(d, allow_nan=False)) > 0
        ('mm', True)
        """
        out = {name: plain(getattr(self, name)) for name in self._public_fields()}
        if self._UNITS:
            out["units"] = dict(self._UNITS)
        return out

    def _shown(self) -> list[tuple[str, str]]:
        names = self._REPR or tuple(self._public_fields())
        return [(n, summary(getattr(self, n))) for n in names]

    def __repr__(self) -> str:
        parts, total = [], len(type(self).__name__) + 2
        for n, s in self._shown():
            item = f"{n}={s}"
            if total + len(item) + 2 > REPR_LIMIT - 5:
                parts.append("...")
                break
            parts.append(item)
            total += len(item) + 2
        return f"{type(self).__name__}({', '.join(parts)})"

    def _repr_html_(self) -> str:
        rows = "".join(
            f"<tr><th style='text-align:left'>{html.escape(n)}</th><td>{html.escape(s)}</td>"
            f"<td>{html.escape(self._UNITS.get(n, ''))}</td></tr>"
            for n, s in self._shown()
        )
        return f"<table><caption>{html.escape(type(self).__name__)}</caption>{rows}</table>"

    def to_dataframe(self) -> Any:
        """The public scalar fields as a one-row DataFrame; classes with per-parameter or per-pose data
        override it.

        Returns
        -------
        pandas.DataFrame

        Raises
        ------
        ImportError
            pandas is not installed (``pip install "pkmsens[pandas]"``).
        """
        pd = _labels.pandas()
        row = {}
        for n in self._public_fields():
            val = getattr(self, n)
            if isinstance(val, (int, float, str, bool, np.floating, np.integer, np.bool_)):
                row[n] = val
        return pd.DataFrame([row])
