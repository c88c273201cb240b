"""Data by label: tolerance values given as a mapping or a pandas Series, results as pandas
DataFrames (pandas is optional: ``pip install pkmsens[pandas]``), and equality of results that
hold numpy arrays (so that a result equals its pickled copy)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from . import _core
from ._optional import require

# Labels of the sensitivity indices: mu_k over the 11 position parameters of one leg (the
# POSITION_PARAMETERS of leg 1 without the leg number), nu_r over its 6 orientation parameters.
MU_LABELS: tuple = tuple(s[:-1] for s in _core.POSITION_PARAMETERS[:11])
NU_LABELS: tuple = tuple(s[:-1] for s in _core.ORIENTATION_PARAMETERS[:6])
POSITION_ROWS: tuple = ("p_x", "p_y", "p_z")
ORIENTATION_ROWS: tuple = ("theta_x", "theta_y", "theta_z")


def _angle_table() -> dict:
    """{label or type: is an angle} for the raw and the paper parameters, from the core's
    parameter_is_angle (a type is a label without its leg number: dthAx, dgx, ...)."""
    out: dict = {}
    for parameters, labels in (("raw", _core.RAW_PARAMETERS), ("paper", _core.POSITION_PARAMETERS)):
        for label, angle in zip(labels, _core.parameter_is_angle(parameters)):
            for key in (label, label[:-1]):
                if out.setdefault(key, bool(angle)) != bool(angle):
                    raise AssertionError(f"the core calls {key} both an angle and a length")
    return out


_ANGLE = _angle_table()


def is_angle(label: str) -> bool:
    """Whether the parameter (a label such as 'dthAx1' or 'dgx2', or a type such as 'dthAx') is an
    angle (rad) rather than a length (mm). Raises KeyError for an unknown label."""
    return _ANGLE[label]


def angle_mask(parameters: str = "raw") -> np.ndarray:
    """(K,) bool: which parameters of the set ('raw' or 'paper') are angles."""
    return np.array(_core.parameter_is_angle(parameters), dtype=bool)


def _is_series(obj) -> bool:
    return type(obj).__module__.split(".")[0] == "pandas" and type(obj).__name__ == "Series"


def by_label(values, labels: tuple, name: str = "values"):
    """values given by label (a mapping or a pandas Series) as an array in the order of labels;
    any other input is returned as it is (read by position). Unknown or missing labels, and
    duplicates in a Series, raise ValueError naming them."""
    if _is_series(values):
        index = list(values.index)
        if len(set(index)) != len(index):
            dup = sorted({str(k) for k in index if index.count(k) > 1})
            raise ValueError(f"{name}: the Series has duplicate labels {', '.join(dup)}")
        items = dict(zip(index, values.to_numpy()))
    elif isinstance(values, Mapping):
        items = dict(values)
    else:
        return values
    unknown = [k for k in items if k not in labels]
    if unknown:
        shown = ", ".join(map(repr, unknown[:8])) + (" ..." if len(unknown) > 8 else "")
        raise ValueError(
            f"{name}: unknown labels {shown}; the {len(labels)} labels are "
            f"{labels[0]}, {labels[1]}, ... {labels[-1]} (pkmsens.RAW_PARAMETERS for "
            "parameters='raw', pkmsens.POSITION_PARAMETERS for parameters='paper'); "
            "a Series or mapping is read by label, an array by position"
        )
    missing = [k for k in labels if k not in items]
    if missing:
        shown = ", ".join(missing[:8]) + (" ..." if len(missing) > 8 else "")
        raise ValueError(
            f"{name}: {len(missing)} labels missing: {shown}; every one of the {len(labels)} parameters needs a value"
        )
    out = []
    for k in labels:
        x = items[k]
        if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.integer, np.floating)):
            raise TypeError(f"{name}[{k!r}] must be a real number, got {type(x).__name__}")
        out.append(float(x))
    return np.array(out)


def pandas():
    """The pandas module, or ImportError saying how to get it."""
    return require("pandas", "pandas", "to_dataframe()")


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return (
            a.shape == b.shape
            and a.dtype.kind == b.dtype.kind
            and bool(np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))
        )
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (np.isnan(a) and np.isnan(b))
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return type(a) is type(b) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return bool(a == b)


def same(a, b) -> bool:
    """Equality of values that may hold numpy arrays (exact, NaN equal to NaN, shapes and kinds
    compared), of tuples, lists and dicts of them."""
    return _same(a, b)


class ArrayEq:
    """Equality for dataclasses whose fields hold numpy arrays: same type and every field equal
    (arrays exactly, NaN equal to NaN). Such results are unhashable, like numpy arrays."""

    def __eq__(self, other):
        if type(other) is not type(self):
            return NotImplemented
        return all(
            _same(getattr(self, f.name), getattr(other, f.name))
            for f in dataclasses.fields(self)
            if not f.name.startswith("_")  # private fields are working data (a cache, a model)
        )

    __hash__ = None
