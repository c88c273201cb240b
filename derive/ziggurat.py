"""The ziggurat of random stream 2's normals (docs/math.md#random-stream-2), computed in 60-digit
arithmetic (mpmath) and written as correctly rounded doubles into generated/pkmsens/ziggurat_table.hpp,
so that every build, on every machine, draws with the same table.

The construction is Marsaglia and Tsang's ("The ziggurat method for generating random variables",
J. Stat. Softw. 5(8), 2000) for f(x) = exp(-x^2/2) on x >= 0 with N layers of equal area v:
x_1 = r, x_(i+1) = f^-1(v / x_i + f(x_i)) for i = 1 .. N - 1, x_N = 0, and the base layer's width
x_0 = v / f(r), where r solves the closing condition v / x_(N-1) + f(x_(N-1)) = 1 with
v = r f(r) + int_r^inf f. Layer i (0 <= i < N) is [0, x_i] x [f(x_i), f(x_(i+1))] (the base layer:
[0, r] x [0, f(r)] and the tail beyond r, area v in total).
"""

from __future__ import annotations

import mpmath

LAYERS = 1024  # 10 bits of the 64-bit value pick the layer (docs/math.md#random-stream-2)
DIGITS = 60


def _f(x):
    return mpmath.exp(-x * x / 2)


def _layers(r, n: int):
    """(x_0 .. x_n, closing residual) for the right end r, or (None, +) when r is too small."""
    v = r * _f(r) + mpmath.sqrt(mpmath.pi / 2) * mpmath.erfc(r / mpmath.sqrt(2))
    xs = [v / _f(r), r]
    for _ in range(1, n - 1):
        a = v / xs[-1] + _f(xs[-1])
        if a >= 1:
            return None, a
        xs.append(mpmath.sqrt(-2 * mpmath.log(a)))
    return xs + [mpmath.mpf(0)], v / xs[-1] + _f(xs[-1]) - 1


def table(n: int = LAYERS):
    """r, v, the widths x_0 .. x_n, the heights f(x_0) .. f(x_n) (f(x_0) := 0: the base layer starts
    at 0), and the probability that a candidate is accepted by the rectangle test alone."""
    lo, hi = mpmath.mpf(2), mpmath.mpf(6)
    with mpmath.workdps(30):  # bisection to 2^-80, then a bracketing solver at full precision
        for _ in range(80):
            mid = (lo + hi) / 2
            xs, g = _layers(mid, n)
            if xs is None or g > 0:
                lo = mid
            else:
                hi = mid
    with mpmath.workdps(DIGITS):
        r = mpmath.findroot(
            lambda x: _layers(x, n)[1],
            (mpmath.mpf(lo), mpmath.mpf(hi)),
            solver="illinois",
            tol=mpmath.mpf(10) ** (-2 * DIGITS + 10),
        )
        xs, _ = _layers(r, n)
        v = r * _f(r) + mpmath.sqrt(mpmath.pi / 2) * mpmath.erfc(r / mpmath.sqrt(2))
        fs = [mpmath.mpf(0)] + [_f(x) for x in xs[1:]]
        fast = sum(xs[i + 1] / xs[i] for i in range(n)) / n
        return r, v, xs, fs, fast


def _double(x) -> str:
    """The double nearest to x as a C++ hexadecimal literal (exact)."""
    return float(x).hex()


def header(banner: str) -> str:
    """generated/pkmsens/ziggurat_table.hpp (unformatted C++; derive formats it)."""
    r, v, xs, fs, fast = table()
    n = LAYERS
    out = [banner.rstrip("\n"), "#pragma once", "/// \\file"]
    out += [
        f"/// The {n}-layer ziggurat of random stream 2's standard normals (docs/math.md#random-stream-2),",
        f"/// from derive/ziggurat.py in {DIGITS}-digit arithmetic, each value the double nearest to it.",
        f"/// The rectangle test alone accepts a candidate with probability {mpmath.nstr(fast, 8)}.",
        "",
        "namespace pkmsens {",
        "namespace detail {",
        "",
        f"inline constexpr int kZigguratLayers = {n};",
        f"/// r = x_1, the start of the tail: {mpmath.nstr(r, 20)}",
        f"inline constexpr double kZigguratR = {_double(r)};",
        f"/// v, the area of every layer: {mpmath.nstr(v, 20)}",
        f"inline constexpr double kZigguratV = {_double(v)};",
        "/// x_0 .. x_N: layer i spans [0, x_i] (x_0 = v / f(r) for the base layer, x_N = 0).",
        f"alignas(64) inline constexpr double kZigguratX[{n + 1}] = {{",
    ]
    out += [f"    {_double(x)}," for x in xs]
    out += [
        "};",
        "/// f(x_0) .. f(x_N) with f(x) = exp(-x^2 / 2) and f(x_0) := 0: layer i spans [f(x_i), f(x_(i+1))].",
        f"alignas(64) inline constexpr double kZigguratF[{n + 1}] = {{",
    ]
    out += [f"    {_double(f)}," for f in fs]
    out += ["};", "", "}  // namespace detail", "}  // namespace pkmsens"]
    return "\n".join(out) + "\n"
