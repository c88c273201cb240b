"""Machine-file expressions, parsed by whitelist (machine files are untrusted input).

An expression string is parsed with Python's :mod:`ast` (never evaluated by Python) and the
tree is checked node by node against a small grammar before any sympy object is built:

    expr := number | name | expr (+ | - | * | /) expr | expr ** integer | (+ | -) expr
          | function(expr, ...) | Rational(integer[, integer])

with numbers of magnitude at most :data:`MAX_LITERAL`, integer exponents of magnitude at most
:data:`MAX_EXPONENT`, at most :data:`MAX_CHARS` characters, :data:`MAX_NODES` tree nodes and a
nesting depth of :data:`MAX_DEPTH`. The sympy expression is then built directly from the tree
(sympify is never called, so no attribute access, string argument or keyword reaches sympy),
exact rationals are kept below :data:`MAX_BITS` bits, and the construction and the numerical
checks run under a CPU-time limit (:func:`time_limit`). Every failure is a :class:`ExprError`;
:mod:`derive.machine` adds the file and the key. See docs/math.md#machine-files.
"""

from __future__ import annotations

import ast
import builtins
import contextlib
import keyword
import math
import signal
import threading
import time

import sympy as sp

MAX_CHARS = 400  # characters of one expression string
MAX_NODES = 200  # nodes of its syntax tree
MAX_DEPTH = 24  # nesting depth of its syntax tree
MAX_EXPONENT = 8  # |n| of an integer exponent x**n
MAX_LITERAL = 1e9  # magnitude of a number literal (the core bounds dimensions by 1e9 mm)
MAX_VALUE = 1e12  # magnitude of a value at the default dimensions
MAX_BITS = 512  # numerator and denominator bits of any exact rational in an expression
MAX_POWER = 64  # |exponent| of any power in the built expression (a**8)**8 = a**64
TIME_LIMIT = 2.0  # CPU seconds to build and check one expression

# The functions an expression may call: name -> (sympy function, allowed argument counts).
FUNCTIONS = {
    "sin": (sp.sin, (1,)),
    "cos": (sp.cos, (1,)),
    "tan": (sp.tan, (1,)),
    "asin": (sp.asin, (1,)),
    "acos": (sp.acos, (1,)),
    "atan": (sp.atan, (1,)),
    "atan2": (sp.atan2, (2,)),
    "sqrt": (sp.sqrt, (1,)),
    "Rational": (sp.Rational, (1, 2)),
}
CONSTANTS = {"pi": sp.pi}
_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}


class ExprError(ValueError):
    """An expression is rejected; the message says why (the caller adds file and key)."""


def shadowed_names() -> frozenset[str]:
    """Names a dimension may not take: the expression functions and constants, Python keywords
    and builtins, the attributes of Python strings, numbers and bytes and of sympy symbols and
    expressions, and the public names of the sympy module."""
    names = set(FUNCTIONS) | set(CONSTANTS) | set(keyword.kwlist) | set(keyword.softkwlist)
    names |= set(dir(builtins))
    for obj in (
        "",
        b"",
        0,
        0.0,
        sp.Symbol("x"),
        sp.Symbol("x") + 1,
        sp.Integer(2),
        sp.Rational(1, 2),
        sp.Float(1.5),
        sp.pi,
        sp.sin(sp.Symbol("x")),
        sp.Matrix([1]),
    ):
        names |= set(dir(obj))
    names |= set(dir(sp))
    return frozenset(n for n in names if not n.startswith("_"))


SHADOWED = shadowed_names()


class Timeout(Exception):
    pass


@contextlib.contextmanager
def time_limit(seconds: float):
    """Raise :class:`Timeout` in the body after `seconds` of CPU time of this process
    (ITIMER_VIRTUAL, so a busy machine does not make a valid file fail; only in the main thread,
    elsewhere the size bounds alone keep the work small). Limits nest: an inner limit never
    extends an outer one, and the outer one keeps running (minus the time spent) afterwards."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "setitimer"):
        yield
        return

    def on_alarm(signum, frame):
        # Fire again soon in case this exception is swallowed (a __del__ or a gc callback).
        signal.setitimer(signal.ITIMER_VIRTUAL, 0.05)
        raise Timeout()

    outer = signal.getitimer(signal.ITIMER_VIRTUAL)[0]
    start = time.process_time()
    previous = signal.signal(signal.SIGVTALRM, on_alarm)
    signal.setitimer(signal.ITIMER_VIRTUAL, min(seconds, outer) if outer > 0 else seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_VIRTUAL, 0)
        signal.signal(signal.SIGVTALRM, previous)
        if outer > 0:
            signal.setitimer(signal.ITIMER_VIRTUAL, max(outer - (time.process_time() - start), 1e-3))


def _check_size(value, what):
    """Exact rationals stay below MAX_BITS bits, powers below MAX_POWER."""
    for atom in value.atoms(sp.Rational):
        if max(abs(atom.p).bit_length(), atom.q.bit_length()) > MAX_BITS:
            raise ExprError(f"{what} has a number beyond {MAX_BITS} bits")
    for pw in value.atoms(sp.Pow):
        e = pw.exp
        if not e.is_Rational or abs(e.p) > MAX_POWER or e.q > 2:
            raise ExprError(f"{what} has a power beyond the allowed exponents (|n| <= {MAX_POWER})")
    return value


# What the generated code may compute with a dimension, for every number type the core
# instantiates it with (double, the dual numbers of include/pkmsens/detail/dual.hpp, the SIMD
# lanes of src/simd/exact_kernels.hpp): +, -, *, / and sqrt, the only functions all of them
# have. derive.emit prints an integer power as products (ipow for |n| > 4) and a half power
# with one sqrt; a function of numbers alone (cos(4*pi/180), atan2(1, 2)) is printed as its
# value. sin, cos, tan, asin, acos, atan and atan2 of a dimension have no implementation for
# the lanes (and most none for the dual numbers), so they are refused.
SUPPORTED = (sp.Add, sp.Mul, sp.Pow, sp.Symbol, sp.Rational, sp.Float, sp.NumberSymbol)
SUPPORTED_TEXT = (
    "+, -, *, /, integer powers (|n| <= 8), sqrt, and the functions "
    + ", ".join(sorted(n for n in FUNCTIONS if n not in ("sqrt", "Rational")))
    + " of numbers only (such as cos(210*pi/180))"
)


def unsupported(value: sp.Expr) -> str | None:
    """Why the generated code cannot compute `value` for every number type, or None when it can
    (the whitelist :data:`SUPPORTED`; functions of numbers only; powers with an integer or half-
    integer exponent)."""
    stack = [value]
    while stack:
        node = stack.pop()
        if isinstance(node, sp.core.function.Application) and not node.free_symbols:
            continue  # a number: printed as its value
        if isinstance(node, sp.core.function.Application):
            return f"{node.func.__name__}() of a dimension ({node})"
        if not isinstance(node, SUPPORTED):
            return f"{type(node).__name__} ({node})"
        if isinstance(node, sp.Pow) and not (node.exp.is_Rational and node.exp.q in (1, 2)):
            return f"the power {node}"
        stack.extend(node.args)
    return None


def _literal(node, what) -> int | float:
    """An int or float literal (with an optional sign), within MAX_LITERAL."""
    sign = 1
    while isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        sign = -sign if isinstance(node.op, ast.USub) else sign
        node = node.operand
    if not isinstance(node, ast.Constant) or isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
        raise ExprError(f"{what} must be a number")
    v = node.value
    if isinstance(v, float) and not math.isfinite(v) or abs(v) > MAX_LITERAL:
        raise ExprError(f"number {v!r} is out of range (magnitude at most {MAX_LITERAL:g})")
    return sign * v


class _Builder:
    def __init__(self, symbols: dict[str, sp.Symbol], text: str):
        self.symbols = symbols
        self.text = text

    def build(self, node):
        if isinstance(node, ast.Constant):
            v = _literal(node, "a constant")
            if isinstance(v, int):
                return sp.Integer(v)
            return sp.Rational(repr(v))  # the decimal as written (73.21 -> 7321/100)
        if isinstance(node, ast.Name):
            if node.id in CONSTANTS:
                return CONSTANTS[node.id]
            if node.id in self.symbols:
                return self.symbols[node.id]
            raise ExprError(f"unknown symbol(s) [{node.id!r}]")
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = self.build(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            left = self.build(node.left)
            if isinstance(node.op, ast.Pow):
                try:
                    n = _literal(node.right, "an exponent")
                except ExprError:
                    n = None
                if not isinstance(n, int) or abs(n) > MAX_EXPONENT:
                    raise ExprError(
                        f"the exponent of ** must be an integer literal of magnitude at most {MAX_EXPONENT}"
                    ) from None
                if left.is_Rational:
                    bits = max(abs(left.p).bit_length(), left.q.bit_length())
                    if bits * abs(n) > MAX_BITS:
                        raise ExprError(f"a power beyond {MAX_BITS} bits")
                if left == 0 and n < 0:
                    raise ExprError("division by zero")
                return _check_size(left**n, "the expression")
            right = self.build(node.right)
            if isinstance(node.op, ast.Div):
                if right == 0:
                    raise ExprError("division by zero")
                return _check_size(left / right, "the expression")
            op = {ast.Add: sp.Add, ast.Sub: lambda a, b: a - b, ast.Mult: sp.Mul}[type(node.op)]
            return _check_size(op(left, right), "the expression")
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
                name = node.func.id if isinstance(node.func, ast.Name) else None
                if name is not None and name not in self.symbols and name not in CONSTANTS:
                    raise ExprError(
                        f"unknown symbol(s) [{name!r}]: not a function; functions: " + ", ".join(sorted(FUNCTIONS))
                    )
                raise ExprError("only the functions " + ", ".join(sorted(FUNCTIONS)) + " may be called")
            fname = node.func.id
            func, counts = FUNCTIONS[fname]
            if node.keywords or any(isinstance(a, ast.Starred) for a in node.args):
                raise ExprError(f"{fname}() takes positional arguments only")
            if len(node.args) not in counts:
                raise ExprError(f"{fname}() takes {' or '.join(map(str, counts))} argument(s), got {len(node.args)}")
            if fname == "Rational":
                args = [_literal(a, "an argument of Rational()") for a in node.args]
                if not all(isinstance(a, int) for a in args):
                    raise ExprError("Rational() takes integer literals")
                if len(args) == 2 and args[1] == 0:
                    raise ExprError("division by zero")
                return sp.Rational(*args)
            args = [self.build(a) for a in node.args]
            return _check_size(func(*args), "the expression")
        raise ExprError(f"{type(node).__name__} is not allowed")


def _chain(node) -> type | None:
    """Sums and products chain without nesting: a + b + c is one level, not two."""
    if isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Add, ast.Sub)):
        return ast.Add
    if isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Mult, ast.Div)):
        return ast.Mult
    return None


def _validate_tree(tree):
    """Node count, nesting depth and node types, before anything is built."""
    count = 0
    stack = [(tree, 0)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, ast.expr):
            count += 1
        if count > MAX_NODES:
            raise ExprError(f"too long: more than {MAX_NODES} terms")
        if depth > MAX_DEPTH:
            raise ExprError(f"nested too deeply (more than {MAX_DEPTH} levels)")
        if isinstance(node, ast.Attribute):
            raise ExprError(f"attribute access ('.{node.attr}') is not allowed")
        if isinstance(node, ast.Subscript):
            raise ExprError("subscripts ('[...]') are not allowed")
        if isinstance(node, ast.Constant) and (
            isinstance(node.value, bool) or not isinstance(node.value, (int, float))
        ):
            raise ExprError(f"only numbers may appear as constants, got {node.value!r}")
        if isinstance(
            node,
            (
                ast.Lambda,
                ast.keyword,
                ast.Starred,
                ast.JoinedStr,
                ast.Compare,
                ast.BoolOp,
                ast.IfExp,
                ast.NamedExpr,
                ast.Tuple,
                ast.List,
                ast.Dict,
                ast.Set,
            ),
        ):
            raise ExprError(f"{type(node).__name__} is not allowed")
        kind = _chain(node)
        for child in ast.iter_child_nodes(node):
            step = 0 if kind is not None and _chain(child) is kind else 1
            stack.append((child, depth + step))


def parse(text: str, symbols: dict[str, sp.Symbol]) -> sp.Expr:
    """The sympy expression of an expression string in the given symbols (by whitelist).

    Raises :class:`ExprError` with the reason; never evaluates Python code."""
    if len(text) > MAX_CHARS:
        raise ExprError(f"expression longer than {MAX_CHARS} characters")
    if not text.isascii() or not all(c.isprintable() for c in text):
        raise ExprError("expression may only hold printable ASCII characters")
    if not text.strip():
        raise ExprError("cannot parse expression: empty")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError) as exc:
        raise ExprError(f"cannot parse expression {text!r}: {type(exc).__name__}: {getattr(exc, 'msg', exc)}") from None
    _validate_tree(tree)
    try:
        with time_limit(TIME_LIMIT):
            expr = _Builder(symbols, text).build(tree.body)
    except Timeout:
        raise ExprError(f"expression {text!r} took more than {TIME_LIMIT} s of CPU time to build") from None
    except ExprError as exc:
        raise ExprError(f"{exc} in {text!r}") from None
    except (ArithmeticError, TypeError, ValueError, RecursionError, MemoryError) as exc:
        raise ExprError(f"cannot build expression {text!r}: {type(exc).__name__}: {exc}") from None
    return expr


def real_value(expr: sp.Expr, values: dict[sp.Symbol, float]) -> float:
    """The value of expr at the given symbol values as a finite real double (within MAX_VALUE).

    Raises :class:`ExprError` when it is complex, not finite, out of range, or slow."""
    if expr.is_Rational:  # exact numbers (most entries): no evaluation needed
        try:
            z = complex(float(expr))
        except OverflowError:
            raise ExprError(f"is out of range (|value| > {MAX_VALUE:g})") from None
        if abs(z.real) > MAX_VALUE:
            raise ExprError(f"is out of range (|value| = {abs(z.real):.3g} > {MAX_VALUE:g})")
        return z.real
    try:
        with time_limit(TIME_LIMIT):
            used = expr.free_symbols
            num = expr.xreplace({s: sp.Float(v, 30) for s, v in values.items() if s in used}) if used else expr
            if num.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
                raise ExprError("is not finite")
            z = complex(sp.N(num, 30))
    except Timeout:
        raise ExprError(f"took more than {TIME_LIMIT} s of CPU time to evaluate") from None
    except ExprError:
        raise
    except (ArithmeticError, TypeError, ValueError, RecursionError, MemoryError) as exc:
        raise ExprError(f"cannot be evaluated to a number ({type(exc).__name__})") from None
    if not (math.isfinite(z.real) and math.isfinite(z.imag)):
        raise ExprError("is not finite")
    if z.imag != 0 and abs(z.imag) > 1e-15 * max(1.0, abs(z.real)):
        raise ExprError(f"is not a real number (evaluates to {z})")
    if abs(z.real) > MAX_VALUE:
        raise ExprError(f"is out of range (|value| = {abs(z.real):.3g} > {MAX_VALUE:g})")
    return z.real
