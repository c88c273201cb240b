"""Machine files are untrusted input (docs/math.md#machine-files): derive parses expressions by
whitelist and never executes them, rejects what would break or falsify the generated C++, and
turns every failure into exit status 2 with a message naming the key, fast, without a traceback.

Every reproducer of the attack report on the earlier derive is a case here: the attribute chain
through dimensions named like string methods, text with newlines, identifiers that are macros or
registry names, sqrt(-1) and asin(2), 10**400 and -1e20, the hangs (10**10**10, 9**9**9*a,
sin(10**10**5), pi.evalf(100000000)), huge integers, long and deep expressions, non-UTF-8 files
and complex rotations.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import time

import pytest
from test_machine_files import ROOT, _set, dumps, orthoglide_data, write

from derive import expr, names
from derive import machine as mf

PAYLOAD = "__import__('pathlib').Path('{canary}').write_text('pwned')"


def attack(canary, dims=("name", "encode", "fromhex", "decode", "strip")):
    """The reported attack: sympify keeps attribute access, and sin() sympifies a string; the
    dimension names make the old name guard accept the chain."""

    def mutate(d):
        for nm in dims:
            d["dimensions"][nm] = {"default": 1.0, "doc": "attack"}
        hexed = PAYLOAD.format(canary=canary).encode().hex()
        d["legs"][0]["a0"] = [f"sin(L.name.encode().fromhex('{hexed}').decode().strip())", 0, 0]

    return mutate


def _leg_entry(leg, key, j, value):
    def mutate(d):
        d["legs"][leg][key][j] = value

    return mutate


def _r_entry(value):
    def mutate(d):
        d["legs"][0]["R"][0][0] = value

    return mutate


def _dim(nm, entry=None):
    return _set(["dimensions", nm], entry or {"default": 5.0, "doc": "x"})


# (id, mutation, key the message names, a word of the explanation)
HOSTILE = [
    ("attack: dimension named like a str method", attack("CANARY"), "dimensions.name", "attribute"),
    ("attack: attribute chain", attack("CANARY", dims=()), "legs[0].a0[0]", "attribute"),
    ("pi.evalf(100000000)", _leg_entry(0, "a0", 1, "pi.evalf(100000000)"), "legs[0].a0[1]", "attribute"),
    ("subscript", _leg_entry(0, "a0", 1, "L[0]"), "legs[0].a0[1]", "subscript"),
    ("string argument", _leg_entry(0, "a0", 1, "sin('L')"), "legs[0].a0[1]", "numbers"),
    ("keyword argument", _leg_entry(0, "a0", 1, "sin(x=L)"), "legs[0].a0[1]", "keyword"),
    ("lambda", _leg_entry(0, "a0", 1, "(lambda: L)()"), "legs[0].a0[1]", "Lambda"),
    ("unlisted call", _leg_entry(0, "a0", 1, "exp(L)"), "legs[0].a0[1]", "unknown symbol"),
    ("call of a dimension", _leg_entry(0, "a0", 1, "L(2)"), "legs[0].a0[1]", "may be called"),
    ("xor", _leg_entry(0, "a0", 1, "L ^ 2"), "legs[0].a0[1]", "not allowed"),
    ("dimension named sin", _dim("sin"), "dimensions.sin", "function"),
    ("dimension named Symbol", _dim("Symbol"), "dimensions.Symbol", "sympy"),
    ("dimension named exec", _dim("exec"), "dimensions.exec", "Python"),
    ("dimension named subs", _dim("subs"), "dimensions.subs", "attribute"),
    (
        "newline in description",
        _set(["machine", "description"], 'x");\nint evil = 1; //'),
        "machine.description",
        "single line",
    ),
    ("carriage return in doc", _set(["dimensions", "r", "doc"], "a\rb"), "dimensions.r.doc", "single line"),
    ("description not a string", _set(["machine", "description"], 5), "machine.description", "string"),
    ("long description", _set(["machine", "description"], "x" * 5000), "machine.description", "at most"),
    ("dimension name with a final newline", _dim("r2\n"), "dimensions.r2\\n", "identifier"),
    ("machine named linux", _set(["machine", "name"], "linux"), "machine.name", "macro"),
    ("machine named unix", _set(["machine", "name"], "unix"), "machine.name", "macro"),
    ("machine named errno", _set(["machine", "name"], "errno"), "machine.name", "macro"),
    ("machine named all_machines", _set(["machine", "name"], "all_machines"), "machine.name", "registry"),
    ("machine named class", _set(["machine", "name"], "class"), "machine.name", "keyword"),
    ("class named MachineCode", _set(["machine", "class_name"], "MachineCode"), "machine.class_name", "registry"),
    ("machine name with a final newline", _set(["machine", "name"], "ortho\n"), "machine.name", "identifier"),
    ("dimension named linux", _dim("linux"), "dimensions.linux", "macro"),
    ("sqrt(-1) in h", _leg_entry(0, "h", 0, "sqrt(-1)"), "legs[0].h[0]", "not a real number"),
    ("asin(2) in a0", _leg_entry(1, "a0", 1, "asin(2)"), "legs[1].a0[1]", "not a real number"),
    (
        "complex where only the defaults tell",
        _leg_entry(1, "a0", 1, "sqrt(r - L)"),
        "legs[1].a0[1]",
        "not a real number",
    ),
    ("complex rotation", _r_entry("sqrt(-1)"), "legs[0].R[0][0]", "not a real number"),
    ("10**400", _leg_entry(0, "a0", 1, "10**400"), "legs[0].a0[1]", "exponent"),
    ("-1e20 (TOML float)", _leg_entry(0, "a0", 1, -1e20), "legs[0].a0[1]", "out of range"),
    ("-1e20 (expression)", _leg_entry(0, "a0", 1, "-1e20"), "legs[0].a0[1]", "out of range"),
    ("1e400 (expression, inf)", _leg_entry(0, "a0", 1, "1e400"), "legs[0].a0[1]", "out of range"),
    ("huge TOML integer", _leg_entry(0, "a0", 1, 10**18), "legs[0].a0[1]", "out of range"),
    ("huge TOML default", _set(["dimensions", "r", "default"], 1e300), "dimensions.r.default", "at most"),
    ("huge integer literal", _leg_entry(0, "a0", 1, "9" * 300), "legs[0].a0[1]", "out of range"),
    ("10**10**10", _leg_entry(0, "a0", 1, "10**10**10"), "legs[0].a0[1]", "exponent"),
    ("9**9**9*a", _leg_entry(0, "a0", 1, "9**9**9*a"), "legs[0].a0[1]", "exponent"),
    ("sin(10**10**5)", _leg_entry(0, "a0", 1, "sin(10**10**5)"), "legs[0].a0[1]", "exponent"),
    ("tower of powers", _leg_entry(0, "a0", 1, "((((((((9**8)**8)**8)**8)**8)**8)**8)**8)"), "legs[0].a0[1]", "bits"),
    ("tower of symbolic powers", _leg_entry(0, "a0", 1, "(((a**8)**8)**8)"), "legs[0].a0[1]", "power"),
    ("fractional exponent", _leg_entry(0, "a0", 1, "a**0.5"), "legs[0].a0[1]", "exponent"),
    ("10^5 characters", _leg_entry(0, "a0", 1, "+".join(["a"] * 50000)), "legs[0].a0[1]", "longer"),
    ("deep nesting", _leg_entry(0, "a0", 1, "sin(" * 60 + "a" + ")" * 60), "legs[0].a0[1]", "deeply"),
    ("deep unary minus", _leg_entry(0, "a0", 1, "-" * 300 + "a"), "legs[0].a0[1]", "deeply"),
    ("many terms", _leg_entry(0, "a0", 1, "+".join(["a"] * 150)), "legs[0].a0[1]", "terms"),
    ("division by zero", _leg_entry(0, "a0", 1, "a/(r-r)"), "legs[0].a0[1]", "division by zero"),
    ("zoo", _leg_entry(0, "a0", 1, "tan(pi/2)"), "legs[0].a0[1]", "finite"),
    ("non-printable character", _leg_entry(0, "a0", 1, "a\x00"), "legs[0].a0[1]", "printable"),
    ("non-positive derived default", _set(["dimensions", "a", "derived"], "r - L"), "dimensions.a.derived", "> 0"),
    (
        "too many dimensions",
        lambda d: d["dimensions"].update({f"x{k}": {"default": 1.0} for k in range(40)}),
        "dimensions",
        "at most",
    ),
    (
        "too many points",
        lambda d: d["workspace"]["points"].update({f"P{k}": [0, 0, 0] for k in range(70)}),
        "workspace.points",
        "at most",
    ),
]


@pytest.mark.parametrize("mutate, key, why", [c[1:] for c in HOSTILE], ids=[c[0] for c in HOSTILE])
def test_hostile_machine_file_is_rejected_naming_the_key(tmp_path, mutate, key, why):
    data = orthoglide_data()
    mutate(data)
    path = write(tmp_path, data)
    t0 = time.perf_counter()
    with pytest.raises(mf.MachineFileError) as exc:
        mf.load(path)
    seconds = time.perf_counter() - t0
    msg = str(exc.value)
    assert f"[{key}]" in msg, msg
    assert why in msg, msg
    assert "\n" not in msg and "\r" not in msg, msg
    assert seconds < 2 * expr.TIME_LIMIT + 1, seconds
    assert not (tmp_path / "CANARY").exists() and not (ROOT / "CANARY").exists()


def test_files_that_are_not_text_are_rejected(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(dumps(orthoglide_data()).replace("parallelogram", "parall\xe9logram").encode("latin-1"))
    with pytest.raises(mf.MachineFileError, match="not UTF-8"):
        mf.load(path)
    deep = tmp_path / "deep.toml"
    deep.write_text("x = " + "[" * 100000 + "]" * 100000 + "\n")
    with pytest.raises(mf.MachineFileError, match="TOML"):
        mf.load(deep)
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * (mf.MAX_FILE_BYTES + 10) + "\n")
    with pytest.raises(mf.MachineFileError, match="larger than"):
        mf.load(big)


def test_expressions_never_reach_python_eval(monkeypatch):
    """The parser builds sympy objects from the checked tree itself: sympy's string parser,
    eval and exec are never called (they raise here), yet the expressions get their values."""
    import builtins

    import sympy
    from sympy.parsing import sympy_parser

    def forbidden(*args, **kwargs):
        raise AssertionError("derive evaluated a string")

    monkeypatch.setattr(sympy_parser, "parse_expr", forbidden)
    monkeypatch.setattr(sympy_parser, "eval_expr", forbidden)
    monkeypatch.setattr(builtins, "eval", forbidden)
    monkeypatch.setattr(builtins, "exec", forbidden)
    a, r, L = sympy.symbols("a r L", positive=True)
    got = expr.parse("-(r + L + 73.21)", {"a": a, "r": r, "L": L})
    assert got == -(r + L + sympy.Rational(7321, 100))
    assert expr.parse("cos(210*pi/180)", {}) == -sympy.sqrt(3) / 2
    assert expr.parse("Rational(76, 1445)", {}) == sympy.Rational(76, 1445)
    assert expr.parse("atan2(1, 1) * 4", {}) == sympy.pi
    assert expr.parse("(a + 1)**2 - a**-1", {"a": a}) == (a + 1) ** 2 - 1 / a


def test_shipped_dimension_names_are_not_shadowed():
    assert not {"L", "d", "r", "a", "R_a", "r_e"} & expr.SHADOWED
    assert {"name", "encode", "fromhex", "decode", "strip", "evalf", "subs", "sin", "pi"} <= expr.SHADOWED


def test_every_macro_of_the_installed_compilers_is_listed():
    """derive/predefined_macros.txt is the list derive checks; the compilers in use define no
    other macro (refresh with `python -m derive.names`)."""
    listed = names.PREDEFINED_MACROS
    compilers = [c for c in ("g++", "clang++") if shutil.which(c)]
    if not compilers:
        pytest.skip("no C++ compiler installed")
    for cc in compilers:
        missing = names.compiler_macros(cc) - listed
        assert not missing, f"{cc} predefines macros derive does not know: {sorted(missing)[:20]}"
    assert {"linux", "unix", "errno", "stderr"} <= listed


def test_derive_command_on_the_attack_exits_2_without_running_it(tmp_path):
    """`python -m derive --check` (the test suite runs it) and plain derive on the attack file:
    exit status 2, the key named, no traceback, the canary never written, nothing written."""
    canary = tmp_path / "canary.txt"
    data = orthoglide_data()
    attack(str(canary))(data)
    path = write(tmp_path, data)
    data2 = orthoglide_data()
    attack(str(canary), dims=())(data2)
    path2 = write(tmp_path, data2, "attack2.toml")
    out = tmp_path / "out"
    for args, key in ((["--check"], "dimensions.name"), ([], "dimensions.name")):
        proc = subprocess.run(
            [sys.executable, "-m", "derive", "--machines", str(path), "--out", str(out), *args],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
        assert f"[{key}]" in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    proc = subprocess.run(
        [sys.executable, "-m", "derive", "--machines", str(path2), "--out", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and "[legs[0].a0[0]]" in proc.stderr and "attribute" in proc.stderr, proc.stderr
    assert not canary.exists()
    assert not out.exists() or not any(out.iterdir())
