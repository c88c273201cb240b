"""C++ code generation: sympy expressions -> Eigen headers (one per machine), the registry and
the core's interface header, rendered from Jinja2 templates (derive/templates) and formatted by
the pinned clang-format in the repository's style (.clang-format).

The functions, their signatures and the function-pointer table of MachineCode all come from one
list (:data:`derive.specs.FUNCTIONS`). The printer follows SymForce's habits: literals wrapped as
Scalar(...) and always written as finite double literals with round-trip precision, small integer
and half powers as products and sqrt, matrices written element by element through (i, j), common
subexpressions shared per function, and a fixed banner without timestamps so that the output is
byte-stable for a pinned sympy and clang-format. Everything a machine file contributes reaches
the C++ text through :func:`cxx_string`, :func:`cxx_double` or a checked identifier.
"""

from __future__ import annotations

import math
import re
import subprocess
import time
from pathlib import Path

import jinja2
import sympy as sp
from sympy.printing.codeprinter import PrintMethodNotImplementedError
from sympy.printing.cxx import CXX17CodePrinter

from . import drawing, elastic, model, specs, values, ziggurat
from . import expr as expr_rules
from .machine import Machine

_NOT_FINITE = (sp.I, sp.oo, sp.S.NegativeInfinity, sp.zoo, sp.nan)

GENERATOR = "derive (python -m derive)"
REGENERATE = "python -m derive            # from the repository root; --check verifies"
CLANG_FORMAT_VERSION = "23.1.5"  # pinned in requirements-dev.txt; its output is committed
STYLE = Path(__file__).resolve().parent.parent / ".clang-format"  # the repository's C++ style
TEMPLATES = Path(__file__).with_name("templates")


class CodegenError(ValueError):
    """A value cannot be written as valid, faithful C++ (non-finite, complex, unsupported)."""


class ToolError(RuntimeError):
    """The pinned formatter is missing or has another version."""


# ---- text and numbers ---------------------------------------------------------------------------
def cxx_string(s: str) -> str:
    """A C++ string literal of pure printable ASCII for any text: backslash, quote and question
    mark escaped, every other byte outside printable ASCII (newlines, UTF-8) as an octal escape."""
    out = []
    for ch in str(s):
        if ch in '\\"?':
            out.append("\\" + ch)
        elif " " <= ch <= "~":
            out.append(ch)
        else:
            out.extend(f"\\{b:03o}" for b in ch.encode("utf-8"))
    return '"' + "".join(out) + '"'


def comment_text(s: str) -> str:
    """Text safe inside a // comment: only letters, digits, spaces and . _ / + - ' ( ) , : = (no
    backslash that would splice the next line into the comment, no control character)."""
    return re.sub(r"[^A-Za-z0-9 ._/+'(),:=-]", "?", str(s))


def cxx_double(v) -> str:
    """A finite C++ double literal with round-trip precision (never an integer literal)."""
    try:
        x = float(v)
    except (TypeError, ValueError, OverflowError):
        raise CodegenError(f"{v} is not a finite real number") from None
    if not math.isfinite(x):
        raise CodegenError(f"{v} is not a finite double")
    s = repr(x)
    return s if ("." in s or "e" in s) else s + ".0"


cxx_number = cxx_double  # the name of earlier versions


class ScalarPrinter(CXX17CodePrinter):
    """Prints expressions templated on Scalar, with input symbols mapped to C++ accessors."""

    def __init__(self, symbol_map, features: set | None = None):
        super().__init__({"math_macros": {}, "inline": True, "strict": True})
        self.symbol_map = symbol_map
        # Helpers the printed code uses ("ipow"), shared by the printers of one header.
        self.features = set() if features is None else features

    def doprint(self, expr, assign_to=None):
        if isinstance(expr, sp.Basic) and not expr.has(*_NOT_FINITE):
            why = expr_rules.unsupported(expr)
            if why is not None:
                raise CodegenError(
                    f"cannot print {expr} as C++ for every number type (double, dual numbers, SIMD lanes): "
                    f"{why} is not supported; allowed: {expr_rules.SUPPORTED_TEXT}"
                )
        try:
            code = super().doprint(expr, assign_to)
        except PrintMethodNotImplementedError as exc:
            raise CodegenError(f"cannot print {expr} as C++: {str(exc).splitlines()[0]}") from None
        if "\n" in code or "//" in code:
            raise CodegenError(f"cannot print {expr} as one C++ expression")
        return code

    def _print_Symbol(self, expr):
        return self.symbol_map.get(expr, expr.name)

    def _print_Integer(self, expr):
        return f"Scalar({cxx_double(int(expr))})"

    def _print_Rational(self, expr):
        return f"Scalar({cxx_double(expr)})"

    def _print_Float(self, expr):
        return f"Scalar({cxx_double(expr)})"

    def _print_NumberSymbol(self, expr):  # pi, E, ...
        return f"Scalar({cxx_double(expr.evalf(30))})"

    _print_Pi = _print_Exp1 = _print_NumberSymbol

    def _not_finite(self, expr):
        raise CodegenError(f"a generated expression holds {expr}, which is not a finite real number")

    _print_ImaginaryUnit = _print_Infinity = _print_NegativeInfinity = _not_finite
    _print_ComplexInfinity = _print_NaN = _not_finite

    def _print(self, expr, **kwargs):
        # A function of numbers alone (cos(4*pi/180), atan2(1, 2)) is a number: its value, so
        # that no number type needs the function (docs/machine-files.md).
        if isinstance(expr, sp.core.function.Application) and not expr.free_symbols:
            return f"Scalar({cxx_double(_number_value(expr))})"
        return super()._print(expr, **kwargs)

    def _power(self, base, n: int) -> str:
        """base**n for an integer n >= 1: products up to n = 4, ipow<n> above (repeated squaring;
        every number type has *, none has pow)."""
        b = self.parenthesize(base, sp.printing.precedence.PRECEDENCE["Mul"])
        if n == 1:
            return b
        if n <= 4:
            return "(" + " * ".join([b] * n) + ")"
        self.features.add("ipow")
        return f"ipow<{n}>({self._print(base)})"

    def _print_Pow(self, expr):
        base, exp = expr.as_base_exp()
        b = self.parenthesize(base, sp.printing.precedence.PRECEDENCE["Mul"])
        if exp == sp.S.Half:
            return f"sqrt({self._print(base)})"
        if exp == -sp.S.Half:
            return f"(Scalar(1.0) / sqrt({self._print(base)}))"
        if exp.is_Integer and 1 < abs(int(exp)) <= 4:
            prod = " * ".join([b] * abs(int(exp)))
            return f"({prod})" if exp > 0 else f"(Scalar(1.0) / ({prod}))"
        if exp == -1:
            return f"(Scalar(1.0) / {b})"
        if exp.is_Integer:
            code = self._power(base, abs(int(exp)))
            return code if exp > 0 else f"(Scalar(1.0) / {code})"
        if exp.is_Rational and exp.q == 2:  # base**(n/2), n odd: base**((|n| - 1)/2) sqrt(base)
            code = f"{self._power(base, (abs(exp.p) - 1) // 2)} * sqrt({self._print(base)})"
            return f"({code})" if exp > 0 else f"(Scalar(1.0) / ({code}))"
        raise CodegenError(
            f"cannot print {expr} as C++ for every number type: only integer and half-integer powers are supported"
        )


def symbol_map(machine: Machine, x: model.Inputs):
    m = {}
    for k, s in enumerate(x.p):
        m[s] = f"p({k})"
    for k, s in enumerate(x.rho):
        m[s] = f"rho({k})"
    for k, dim in enumerate(machine.dimensions):
        m[x.dims[dim.name]] = f"dims[{k}]"
    for i in range(3):
        for k, s in enumerate(x.errors[i]):
            m[s] = f"e({20 * i + k})"
        for blk in range(3):
            for r in range(3):
                for c in range(3):
                    m[x.rot[i][blk][r, c]] = f"rot[{3 * i + blk}]({r}, {c})"
    for r in range(3):
        for c in range(3):
            m[x.Rp[r, c]] = f"Rp({r}, {c})"
    return m


# ---- functions ----------------------------------------------------------------------------------
def _number_value(node) -> sp.Float:
    value = node.evalf(30)
    if not value.is_Float:
        raise CodegenError(f"{node} is not a finite real number")
    return value


def fold_numbers(value: sp.Expr) -> sp.Expr:
    """`value` with every function of numbers alone (cos(pi/45), atan2(1, 2)) replaced by its value
    to 30 digits (no number type needs the function then); other expressions are unchanged."""
    if not value.has(sp.core.function.Application):
        return value
    return value.replace(lambda n: isinstance(n, sp.core.function.Application) and not n.free_symbols, _number_value)


def function(printer, spec: specs.FunctionSpec, matrices) -> tuple[dict, int]:
    """Template data of one generated function: CSE over all outputs, each output written if
    non-null, zeros only through setZero()."""
    exprs, outputs = [], []
    for out, mat in zip(spec.outputs, matrices, strict=True):
        if (mat.rows, mat.cols) != (out.rows, out.cols):
            raise CodegenError(f"{spec.name}.{out.name}: derived {mat.rows}x{mat.cols}, declared {out.rows}x{out.cols}")
        nz = [(r, c) for r in range(mat.rows) for c in range(mat.cols) if mat[r, c] != 0]
        outputs.append((out, nz, mat.rows * mat.cols))
        exprs.extend(mat[r, c] for r, c in nz)
    # Functions of numbers alone become their values first (else cse may share a part of their
    # argument: cos(t0) of a temporary is no number).
    exprs = [fold_numbers(e) for e in exprs]
    temps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("t"), optimizations="basic", order="canonical")
    # Drop temporaries no output reads (cse can leave some; they would be unused C++ variables).
    needed = set().union(*(v.free_symbols for v in reduced)) if reduced else set()
    kept = []
    for sym, val in reversed(temps):
        if sym in needed:
            kept.append((sym, val))
            needed |= val.free_symbols
    temps = kept[::-1]
    ops = sum(sp.count_ops(v) for _, v in temps) + sum(sp.count_ops(v) for v in reduced)
    local = dict(printer.symbol_map)
    local.update({sym: sym.name for sym, _ in temps})
    pr = ScalarPrinter(local, printer.features)
    data_out, pos = [], 0
    for out, nz, size in outputs:
        entries = []
        for r, c in nz:
            entries.append((f"({r})" if out.is_vector else f"({r}, {c})", pr.doprint(reduced[pos])))
            pos += 1
        data_out.append({"name": out.name, "set_zero": len(nz) < size, "entries": entries})
    doc = spec.doc.splitlines() + [f"Operation count (after CSE): {ops}."]
    return {
        "spec": spec,
        "signature": spec.signature("Scalar"),
        "doc": doc,
        "temps": [(sym.name, pr.doprint(val)) for sym, val in temps],
        "outputs": data_out,
    }, ops


def _derived_default(machine: Machine, x: model.Inputs, spec: specs.FunctionSpec, features: set) -> dict:
    derived = model.derived_defaults(machine)
    pr = ScalarPrinter({x.dims[d.name]: f"dims[{k}]" for k, d in enumerate(machine.dimensions)}, features)
    cases = [
        {"index": k, "code": pr.doprint(derived[d.name]), "name": d.name}
        for k, d in enumerate(machine.dimensions)
        if d.name in derived
    ]
    return {"spec": spec, "signature": spec.signature("Scalar"), "doc": spec.doc.splitlines(), "cases": cases}


def workspace_names(machine: Machine) -> list[str]:
    """The machine-file key of each value of workspace_value, in its index order."""
    ws = machine.workspace
    if ws.type == "box":
        keys = [f"workspace.lo[{c}]" for c in range(3)] + [f"workspace.hi[{c}]" for c in range(3)]
        keys.append("workspace.radius (0 for a box)")
    else:
        keys = ["-workspace.radius", "-workspace.radius", "workspace.z[0]"]
        keys += ["workspace.radius", "workspace.radius", "workspace.z[1]", "workspace.radius"]
    for name in ws.points:
        keys += [f"workspace.points.{name}[{c}]" for c in range(3)]
    return keys


def _workspace_value(machine: Machine, x: model.Inputs, spec: specs.FunctionSpec, features: set) -> dict:
    pr = ScalarPrinter({x.dims[d.name]: f"dims[{k}]" for k, d in enumerate(machine.dimensions)}, features)
    cases = [
        {"index": k, "code": pr.doprint(fold_numbers(e)), "name": comment_text(key.replace("[", " ").rstrip("]"))}
        for k, (e, key) in enumerate(zip(machine.workspace.exprs, workspace_names(machine), strict=True))
    ]
    return {"spec": spec, "signature": spec.signature("Scalar"), "doc": spec.doc.splitlines(), "cases": cases}


_CUSTOM = {"derived_default": _derived_default, "workspace_value": _workspace_value}


# ---- rendering and formatting -------------------------------------------------------------------
def _environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATES),
        undefined=jinja2.StrictUndefined,
        autoescape=False,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    env.filters["cxx_string"] = cxx_string
    env.filters["cxx_double"] = cxx_double
    return env


def _banner_data(what: str) -> dict:
    return {
        "generator": GENERATOR,
        "sympy_version": sp.__version__,
        "what": comment_text(what),
        "regenerate": REGENERATE,
    }


def banner(what: str) -> str:
    return _environment().get_template("banner.j2").render(**_banner_data(what))


def clang_format_executable() -> str:
    """The pinned clang-format (the `clang-format` wheel of requirements-dev.txt)."""
    try:
        import clang_format
    except ImportError:
        raise ToolError(
            f"derive needs clang-format=={CLANG_FORMAT_VERSION} from PyPI (pip install -r requirements-dev.txt)"
        ) from None
    get = getattr(clang_format, "get_executable", None) or getattr(clang_format, "_get_executable", None)
    if get is None:
        raise ToolError("the clang_format package does not say where its executable is")
    exe = get("clang-format")
    proc = subprocess.run([exe, "--version"], capture_output=True, text=True)
    if CLANG_FORMAT_VERSION not in proc.stdout.split():
        raise ToolError(
            f"derive needs clang-format {CLANG_FORMAT_VERSION} (its output is committed), found "
            f"{proc.stdout.strip() or exe}; pip install clang-format=={CLANG_FORMAT_VERSION}"
        )
    return exe


def format_cxx(text: str) -> str:
    """`text` formatted in the repository's style by the pinned clang-format (lines <= 120)."""
    if not STYLE.is_file():
        raise ToolError(f"{STYLE} is missing: derive formats the headers in the repository's C++ style")
    proc = subprocess.run(
        [clang_format_executable(), f"--style=file:{STYLE}", "--assume-filename=generated.hpp"],
        input=text,
        capture_output=True,
        text=True,
        timeout=600,
    )
    if proc.returncode != 0:
        raise ToolError(f"clang-format failed: {proc.stderr.strip()}")
    return proc.stdout


def machine_header(
    machine: Machine, source: str, collect: dict | None = None, formatted: bool = True
) -> tuple[str, dict]:
    """The complete generated header of one machine and a few statistics; with `collect`, the
    derived sympy matrices are stored in it by (function name, output name). `formatted=False`
    skips clang-format (a plugin's header is compiled, never committed: the same code)."""
    t0 = time.perf_counter()
    x = model.make_inputs(machine)
    pr = ScalarPrinter(symbol_map(machine, x))
    ops, functions = {}, []
    for spec in specs.FUNCTIONS:
        if spec.derive is None:
            functions.append(_CUSTOM[spec.name](machine, x, spec, pr.features))
            continue
        matrices = spec.derive(machine, x)
        if collect is not None:
            collect.update({(spec.name, out.name): mat for out, mat in zip(spec.outputs, matrices)})
        data, ops[spec.name] = function(pr, spec, matrices)
        functions.append(data)
        if spec.name == "leg_vectors":  # before the costly functions: the values the core starts from
            by_name = {f["spec"].name: f for f in functions}
            values.check_values(machine, by_name["derived_default"], data)
            values.check_workspace(machine, by_name["derived_default"], by_name["workspace_value"])
    names = [d.name for d in machine.dimensions]
    frames = [(i, [[float(leg.R[r, c]) for c in range(3)] for r in range(3)]) for i, leg in enumerate(machine.legs)]
    text = (
        _environment()
        .get_template("machine.hpp.j2")
        .render(
            **_banner_data(f"Machine '{machine.name}' from {source}."),
            m=machine,
            source=source,
            functions=functions,
            features=sorted(pr.features),
            dimensions=machine.dimensions,
            dimension_names=names,
            points=list(machine.workspace.points.items()),
            frames=frames,
            linkage_a=names.index(machine.linkage_a),
            linkage_r=names.index(machine.linkage_r),
        )
    )
    header = format_cxx(text) if formatted else text
    stats = {"seconds": time.perf_counter() - t0, "ops": ops, "bytes": len(header.encode())}
    return header, stats


def registry_header(machines: list[Machine]) -> str:
    return format_cxx(
        _environment()
        .get_template("machines.hpp.j2")
        .render(**_banner_data("Registry of every machine in machines/."), machines=machines)
    )


def interface_header() -> str:
    """generated/pkmsens/machine_code.hpp: the MachineCode table type, from the same spec list."""
    functions = [{"pointer": f.pointer("double"), "table_doc": f.table_doc.splitlines()} for f in specs.FUNCTIONS]
    return format_cxx(
        _environment()
        .get_template("machine_code.hpp.j2")
        .render(
            **_banner_data("The table type of the generated machine code (from derive/specs.py)."),
            functions=functions,
        )
    )


def drawing_header(machines: list[Machine]) -> str:
    """generated/pkmsens/drawing_table.hpp: the drawing names of every machine's raw errors."""
    return format_cxx(
        drawing.header(machines, banner("Drawing names of the machines' raw errors (derive/drawing.py)."), cxx_string)
    )


def elastic_header(machines: list[Machine]) -> str:
    """generated/pkmsens/elastic.hpp: the default elastic data of every machine that has it."""
    return format_cxx(
        elastic.header(
            machines, banner("Default elastic data of the machines (derive/elastic.py)."), cxx_string, cxx_double
        )
    )


def ziggurat_header() -> str:
    """generated/pkmsens/ziggurat_table.hpp: the ziggurat of random stream 2 (derive/ziggurat.py)."""
    return format_cxx(ziggurat.header(banner("The ziggurat of random stream 2 (derive/ziggurat.py).")))
