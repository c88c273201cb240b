"""Reading and validating machine description files (TOML).

A machine file describes the architecture of a 3-DOF Delta-linear PKM: per leg the
frame R_i, the vectors a0 and c0 (in the leg frame, in terms of named dimensions), the
branch of the inverse kinematics and the base-frame offset directions of the linkage
parameters h_i, k_i; plus the dimensions with their defaults, and the workspace with its
named points. Every problem is reported as a :class:`MachineFileError` naming the key.
"""
from __future__ import annotations

import dataclasses
import re
import tomllib
from pathlib import Path

import sympy as sp

BRANCHES = {"behind": -1, "ahead": +1}
WORKSPACE_TYPES = ("box", "cylinder")
REQUIRED_DIMENSIONS = ("L", "d")
_IDENT = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_CXX_RESERVED = {"e", "p", "rho", "dims", "Rp", "rot", "S", "I", "E", "N", "O", "Q", "pi"}
_CXX_KEYWORDS = set("""alignas alignof and and_eq asm auto bitand bitor bool break case catch char char16_t
char32_t char8_t class compl concept const consteval constexpr constinit const_cast continue co_await
co_return co_yield decltype default delete do double dynamic_cast else enum explicit export extern false
float for friend goto if inline int long mutable namespace new noexcept not not_eq nullptr operator or
or_eq private protected public register reinterpret_cast requires return short signed sizeof static
static_assert static_cast struct switch template this thread_local throw true try typedef typeid
typename union unsigned using virtual void volatile wchar_t while xor xor_eq std pkmsens gen detail
Eigen""".split())
# Expression strings are parsed by sympy; only these names may appear in them.
_FUNCTIONS = {"sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sqrt", "pi", "Rational"}
_EXPR_CHARS = re.compile(r"^[0-9A-Za-z_+\-*/().,\s]*$")


class MachineFileError(ValueError):
    """A machine file is malformed; the message names the file and the key."""


@dataclasses.dataclass(frozen=True)
class Dimension:
    name: str
    default: float
    doc: str
    derived: sp.Expr | None  # default expression in the other dimensions, or None


@dataclasses.dataclass(frozen=True)
class Leg:
    R: sp.Matrix       # 3x3, leg frame -> base frame, exact entries
    a0: sp.Matrix      # 3x1 in the leg frame, in the dimension symbols
    c0: sp.Matrix      # 3x1 in the leg frame
    branch: int        # -1 'behind' (w.u > 0), +1 'ahead' (w.u < 0)
    h: sp.Matrix       # 3x1 base-frame direction of the linkage offset h_i
    k: sp.Matrix       # 3x1 base-frame direction of the linkage offset k_i


@dataclasses.dataclass(frozen=True)
class Workspace:
    type: str
    lo: tuple[float, float, float]     # bounding box
    hi: tuple[float, float, float]
    radius: float                      # cylinder only (0 for a box)
    points: dict[str, tuple[float, float, float]]


@dataclasses.dataclass(frozen=True)
class Machine:
    path: Path
    name: str
    class_name: str
    description: str
    dimensions: tuple[Dimension, ...]
    linkage_a: str
    linkage_r: str
    legs: tuple[Leg, Leg, Leg]
    workspace: Workspace

    @property
    def symbols(self) -> dict[str, sp.Symbol]:
        return {dim.name: sp.Symbol(dim.name, positive=True) for dim in self.dimensions}


def _err(path, key, msg):
    return MachineFileError(f"{path}: [{key}] {msg}")


def _get(table, key, path, where, kind=None):
    if key not in table:
        raise _err(path, f"{where}.{key}" if where else key, "missing required key")
    value = table[key]
    if kind is not None and not isinstance(value, kind):
        names = kind.__name__ if isinstance(kind, type) else "/".join(k.__name__ for k in kind)
        raise _err(path, f"{where}.{key}" if where else key,
                   f"must be a {names}, got {type(value).__name__}")
    return value


def _number(value, path, key):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _err(path, key, f"must be a number, got {value!r}")
    if value != value or value in (float("inf"), float("-inf")):
        raise _err(path, key, "must be finite")
    return float(value)


def _expr(value, path, key, symbols, allow_symbols=True):
    """A number or an expression string (sympy syntax) in the dimension symbols."""
    if isinstance(value, bool):
        raise _err(path, key, f"must be a number or an expression string, got {value!r}")
    if isinstance(value, int):
        return sp.Integer(value)
    if isinstance(value, float):
        if value != value or value in (float("inf"), float("-inf")):
            raise _err(path, key, f"must be finite, got {value!r}")
        return sp.nsimplify(value, rational=True) if value == int(value) else sp.Float(value, 17)
    if not isinstance(value, str):
        raise _err(path, key, f"must be a number or an expression string, got {value!r}")
    names = set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", value))
    allowed_names = _FUNCTIONS | (set(symbols) if allow_symbols else set())
    if not _EXPR_CHARS.match(value) or names - allowed_names:
        bad = sorted(names - allowed_names)
        allowed = ", ".join(sorted(allowed_names))
        if bad:
            raise _err(path, key, f"unknown symbol(s) {bad} in {value!r}; allowed names: {allowed}")
        raise _err(path, key, f"expression {value!r} may only use numbers, + - * / ( ) , and the names {allowed}")
    local = dict(symbols) if allow_symbols else {}
    try:
        expr = sp.sympify(value, locals=local, rational=True)
    except (sp.SympifyError, SyntaxError, TypeError, ValueError, ZeroDivisionError) as exc:
        raise _err(path, key, f"cannot parse expression {value!r}: {exc}") from None
    unknown = {s.name for s in expr.free_symbols} - (set(local) if allow_symbols else set())
    if unknown:
        allowed = ", ".join(local) if allow_symbols else "none (numbers only)"
        raise _err(path, key, f"unknown symbol(s) {sorted(unknown)} in {value!r}; allowed: {allowed}")
    if expr.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
        raise _err(path, key, f"expression {value!r} is not finite")
    return expr


def _only(table, allowed, path, where):
    for key in table:
        if key not in allowed:
            raise _err(path, f"{where}.{key}", f"unknown key; allowed: {', '.join(allowed)}")


def _vector(value, path, key, symbols, allow_symbols=True):
    if not isinstance(value, list) or len(value) != 3:
        raise _err(path, key, f"must be a list of 3 entries, got {value!r}")
    return sp.Matrix([_expr(v, path, f"{key}[{j}]", symbols, allow_symbols) for j, v in enumerate(value)])


def _point(value, path, key):
    if not isinstance(value, list) or len(value) != 3:
        raise _err(path, key, f"must be a list of 3 numbers, got {value!r}")
    return tuple(_number(v, path, f"{key}[{j}]") for j, v in enumerate(value))


def load(path: str | Path) -> Machine:
    """Read and validate a machine file."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise MachineFileError(f"{path}: no such machine file") from None
    except tomllib.TOMLDecodeError as exc:
        raise MachineFileError(f"{path}: not valid TOML: {exc}") from None

    known_top = {"machine", "dimensions", "linkage", "legs", "workspace"}
    for key in data:
        if key not in known_top:
            raise _err(path, key, f"unknown key; allowed: {', '.join(sorted(known_top))}")

    meta = _get(data, "machine", path, "", dict)
    name = _get(meta, "name", path, "machine", str)
    if not re.fullmatch(r"[a-z][a-z0-9_]*", name) or name in _CXX_KEYWORDS or name == "machines":
        raise _err(path, "machine.name", "must be a lower-case identifier, not a C++ keyword and not "
                   f"'machines' (the registry's file name), got {name!r}")
    class_name = _get(meta, "class_name", path, "machine", str)
    if not re.fullmatch(r"[A-Z][A-Za-z0-9]*", class_name) or class_name in _CXX_KEYWORDS | {"Machine"}:
        raise _err(path, "machine.class_name", f"must be a CamelCase identifier, got {class_name!r}")
    description = meta.get("description", "")
    _only(meta, ("name", "class_name", "description"), path, "machine")

    dims_table = _get(data, "dimensions", path, "", dict)
    names = list(dims_table)
    for req in REQUIRED_DIMENSIONS:
        if req not in names:
            raise _err(path, f"dimensions.{req}", "missing required dimension (every machine has L and d)")
    for nm in names:
        if not _IDENT.match(nm) or nm in _CXX_RESERVED:
            raise _err(path, f"dimensions.{nm}", "must be an identifier and not one of "
                       + ", ".join(sorted(_CXX_RESERVED)))
    symbols = {nm: sp.Symbol(nm, positive=True) for nm in names}
    dimensions = []
    for nm in names:
        entry = dims_table[nm]
        where = f"dimensions.{nm}"
        if not isinstance(entry, dict):
            raise _err(path, where, "must be a table {default = ..., doc = ...}")
        _only(entry, ("default", "doc", "derived"), path, where)
        default = _number(_get(entry, "default", path, where), path, f"{where}.default")
        if default <= 0:
            raise _err(path, f"{where}.default", f"must be > 0, got {default}")
        derived = None
        if "derived" in entry:
            # Derived defaults read only dimensions that are not derived themselves.
            others = {k: v for k, v in symbols.items() if k != nm and "derived" not in dims_table[k]}
            derived = _expr(_get(entry, "derived", path, where, str), path, f"{where}.derived", others)
        dimensions.append(Dimension(nm, default, str(entry.get("doc", "")), derived))

    link = _get(data, "linkage", path, "", dict)
    _only(link, ("a", "r"), path, "linkage")
    linkage = {}
    for key in ("a", "r"):
        value = _get(link, key, path, "linkage", str)
        if value not in names:
            raise _err(path, f"linkage.{key}", f"must name a dimension ({', '.join(names)}), got {value!r}")
        linkage[key] = value

    legs_raw = _get(data, "legs", path, "", list)
    if len(legs_raw) != 3:
        raise _err(path, "legs", f"a Delta-linear machine has exactly 3 legs, got {len(legs_raw)}")
    legs = []
    for i, leg in enumerate(legs_raw):
        where = f"legs[{i}]"
        if not isinstance(leg, dict):
            raise _err(path, where, "must be a table")
        rows = _get(leg, "R", path, where, list)
        if len(rows) != 3:
            raise _err(path, f"{where}.R", "must be 3 rows of 3 entries")
        R = sp.Matrix([_vector(row, path, f"{where}.R[{j}]", symbols, allow_symbols=False).T
                       for j, row in enumerate(rows)])
        Rn = R.evalf(30)
        ortho = max(abs(float(v)) for v in (Rn.T * Rn - sp.eye(3)))
        if ortho > 1e-12:
            raise _err(path, f"{where}.R", f"is not orthonormal (|R^T R - I| = {ortho:.3g})")
        if float(Rn.det()) < 0:
            raise _err(path, f"{where}.R", "has determinant -1; it must be a rotation (right-handed frame)")
        branch_name = _get(leg, "branch", path, where, str)
        if branch_name not in BRANCHES:
            raise _err(path, f"{where}.branch", f"unknown branch {branch_name!r}; allowed: "
                       + ", ".join(BRANCHES))
        h = _vector(_get(leg, "h", path, where), path, f"{where}.h", symbols, allow_symbols=False)
        k = _vector(_get(leg, "k", path, where), path, f"{where}.k", symbols, allow_symbols=False)
        for key, vec in (("h", h), ("k", k)):
            if abs(float(vec.norm().evalf()) - 1) > 1e-12:
                raise _err(path, f"{where}.{key}", "must be a unit vector")
        legs.append(Leg(R, _vector(_get(leg, "a0", path, where), path, f"{where}.a0", symbols),
                        _vector(_get(leg, "c0", path, where), path, f"{where}.c0", symbols),
                        BRANCHES[branch_name], h, k))
        for key in leg:
            if key not in ("R", "a0", "c0", "branch", "h", "k"):
                raise _err(path, f"{where}.{key}", "unknown key; allowed: R, a0, c0, branch, h, k")

    ws = _get(data, "workspace", path, "", dict)
    wtype = _get(ws, "type", path, "workspace", str)
    if wtype not in WORKSPACE_TYPES:
        raise _err(path, "workspace.type", f"unknown workspace type {wtype!r}; allowed: "
                   + ", ".join(WORKSPACE_TYPES))
    _only(ws, ("type", "lo", "hi", "points") if wtype == "box" else ("type", "radius", "z", "points"),
          path, "workspace")
    if wtype == "box":
        lo = _point(_get(ws, "lo", path, "workspace"), path, "workspace.lo")
        hi = _point(_get(ws, "hi", path, "workspace"), path, "workspace.hi")
        if not all(l < h for l, h in zip(lo, hi)):
            raise _err(path, "workspace", "lo must be below hi in every coordinate")
        radius = 0.0
    else:
        radius = _number(_get(ws, "radius", path, "workspace"), path, "workspace.radius")
        z = _get(ws, "z", path, "workspace", list)
        if len(z) != 2:
            raise _err(path, "workspace.z", "must be [z_min, z_max]")
        zmin, zmax = (_number(v, path, f"workspace.z[{j}]") for j, v in enumerate(z))
        if radius <= 0 or zmin >= zmax:
            raise _err(path, "workspace", "needs radius > 0 and z_min < z_max")
        lo, hi = (-radius, -radius, zmin), (radius, radius, zmax)
    pts = _get(ws, "points", path, "workspace", dict)
    points = {}
    for pname, value in pts.items():
        if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", pname):
            raise _err(path, f"workspace.points.{pname}", "point names must be identifiers")
        points[pname] = _point(value, path, f"workspace.points.{pname}")
    if not points:
        raise _err(path, "workspace.points", "give at least one named point")

    return Machine(path, name, class_name, str(description), tuple(dimensions),
                   linkage["a"], linkage["r"], tuple(legs), Workspace(wtype, lo, hi, radius, points))


def machine_files(directory: str | Path) -> list[Path]:
    return sorted(Path(directory).glob("*.toml"))
