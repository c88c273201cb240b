"""generated/ must be what derive produces from machines/ (fails with a diff when stale), and
what derive writes is valid, formatted C++ whose numbers are faithful double literals."""

import math
import pathlib
import re
import shutil
import subprocess
import sys

import pytest
import sympy as sp

ROOT = pathlib.Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:  # derive/ lives at the repository root
    sys.path.insert(0, str(ROOT))


def test_generated_code_is_up_to_date(root):
    proc = subprocess.run(
        [sys.executable, "-m", "derive", "--check"], cwd=root, capture_output=True, text=True, timeout=1200
    )
    assert proc.returncode == 0, (
        "generated/ is stale; run `python -m derive` and commit. Diff:\n" + proc.stdout[-20000:] + proc.stderr
    )


def test_generated_banner_has_no_timestamp(root):
    for path in (root / "generated" / "pkmsens" / "gen").glob("*.hpp"):
        head = path.read_text().splitlines()[:6]
        assert any("DO NOT EDIT" in line for line in head), path
        assert any("python -m derive" in line for line in head), path
        assert not any(any(w in line.lower() for w in ("date", "time:", "20", "utc")) for line in head[1:2]), path


# ---- generated C++ is valid and faithful (docs/math.md#machine-files) -----------------------------


def _headers(root):
    return sorted((root / "generated" / "pkmsens" / "gen").glob("*.hpp")) + [
        root / "generated" / "pkmsens" / "machine_code.hpp"
    ]


def test_generated_headers_are_formatted_and_at_most_120_columns(root):
    from derive import emit

    for path in _headers(root):
        text = path.read_text()
        assert text.isascii(), path
        width = max(len(line) for line in text.splitlines())
        assert width <= 120, (path, width)
        assert emit.format_cxx(text) == text, f"{path} is not in derive's clang-format style"


def test_generated_numbers_are_double_literals(root):
    """No integer literal carries a value: every Scalar(...) and every table number is a double."""
    for path in _headers(root)[:-1]:
        text = path.read_text()
        assert not re.search(r"Scalar\(-?\d+\)", text), path
        numbers = re.findall(
            r"^\s+t\.(?:workspace\.(?:lo|hi)\[\d\]|workspace\.radius|leg_frames\[\d\]\[\d\]\[\d\])"
            r" = ([^;]+);$",
            text,
            re.M,
        )
        numbers += re.findall(r"^    \{\"\w+\", ([^,]+), \"", text, re.M)  # dimension defaults
        for xyz in re.findall(r"^    \{\"\w+\", \{([^}]+)\}\},$", text, re.M):  # named points
            numbers += xyz.split(", ")
        if path.name != "machines.hpp":
            assert len(numbers) >= 3 + 3 + 1 + 27 + 2, (path, numbers)
        for literal in numbers:
            assert re.fullmatch(r"-?\d+\.\d+(e[-+]\d+)?|-?\d+(\.\d+)?e[-+]\d+", literal), (path, literal)
            assert math.isfinite(float(literal))


def test_the_table_is_filled_by_name_from_the_one_function_list(root):
    """Each function of derive/specs.py is defined in every machine header with the signature the
    spec gives, assigned to its MachineCode member by name, and declared in machine_code.hpp with
    the pointer type the same spec gives (machine_code.hpp is rendered by derive)."""
    from derive import emit, specs

    interface = (root / "generated" / "pkmsens" / "machine_code.hpp").read_text()
    assert emit.GENERATOR in interface
    flat = re.sub(r"\s+", " ", interface)
    for path in _headers(root)[:-1]:
        if path.name == "machines.hpp":
            continue
        text = path.read_text()
        one_line = re.sub(r"\s+", " ", text)
        for f in specs.FUNCTIONS:
            assert f"{f.signature('Scalar')} {{" in one_line, (path, f.name)
            assert f"t.{f.name} = &{f.name}<double>;" in text, (path, f.name)
        assert len(re.findall(r"t\.\w+ = &\w+<double>;", text)) == len(specs.FUNCTIONS)
    for f in specs.FUNCTIONS:
        assert f"{f.pointer('double')};" in flat, f.name
    assert len(re.findall(r"\(\*\w+\)\(", interface)) == len(specs.FUNCTIONS)


HOSTILE_TEXT = [
    'x");\nint evil = 1; //',
    "ends with a backslash \\",
    'quote " and ??/ trigraph',
    "tab\there",
    "caf\u00e9 \u2013 \U0001f600",
    "\\\n#error spliced",
    "\x00nul",
    "*/ /* //",
]


@pytest.mark.skipif(shutil.which("g++") is None, reason="needs g++")
def test_cxx_string_escapes_every_text_completely(tmp_path):
    """Each hostile text compiles to a literal holding exactly its UTF-8 bytes."""
    import subprocess

    from derive import emit

    lines = ["#include <cstdio>", "#include <cstring>", "int main() {"]
    for k, text in enumerate(HOSTILE_TEXT):
        literal = emit.cxx_string(text)
        assert literal.isascii() and "\n" not in literal and all(" " <= c <= "~" for c in literal)
        expected = ", ".join(str(b) for b in text.encode()) or "0"
        lines.append(f"  {{ static const unsigned char want[] = {{{expected}}}; const char s[] = {literal};")
        lines.append(
            f"    if (sizeof(s) - 1 != {len(text.encode())} || std::memcmp(s, want, sizeof(s) - 1) != 0) "
            f'{{ std::printf("mismatch {k}\\n"); return 1; }} }}'
        )
    lines.append("  return 0;\n}")
    src = tmp_path / "strings.cpp"
    src.write_text("\n".join(lines) + "\n")
    exe = tmp_path / "strings"
    proc = subprocess.run(
        ["g++", "-std=c++17", "-Wall", "-Werror", "-Wno-trigraphs", str(src), "-o", str(exe)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=30)
    assert run.returncode == 0, run.stdout


def test_banner_and_comments_cannot_hold_code():
    from derive import emit

    for text in HOSTILE_TEXT + ["machines/a\n#error x.toml", "a\\"]:
        lines = emit.banner(f"Machine 'x' from {text}.").splitlines()
        assert len(lines) == 5 and all(line.startswith("//") and not line.endswith("\\") for line in lines), lines


@pytest.mark.parametrize(
    "value, message",
    [
        (sp.I * sp.Symbol("x"), "finite real"),
        (sp.oo, "finite real"),
        (sp.zoo, "finite real"),
        (sp.nan, "finite real"),
        (sp.Integer(10) ** 400, "finite"),
        (sp.Function("foo")(sp.Symbol("x")), "cannot print"),
    ],
    ids=["complex", "oo", "zoo", "nan", "10**400", "unsupported function"],
)
def test_printer_rejects_what_is_not_a_finite_real_number(value, message):
    from derive import emit

    printer = emit.ScalarPrinter({sp.Symbol("x"): "dims[0]"})
    with pytest.raises(emit.CodegenError, match=message):
        printer.doprint(value)


def test_printer_writes_round_trip_double_literals():
    """-1e20 was an integer literal that GCC wraps modulo 2^64; every number is now a double
    literal whose value round-trips."""
    from derive import emit

    printer = emit.ScalarPrinter({sp.Symbol("x"): "dims[0]"})
    assert printer.doprint(-(sp.Integer(10) ** 20)) == "Scalar(-1e+20)"
    assert printer.doprint(sp.Integer(3) * sp.Symbol("x")) == "Scalar(3.0)*dims[0]"
    for v in (sp.Rational(1, 3), sp.Rational(7321, 100), sp.pi, sp.Float("0.1", 30), sp.Integer(2) ** 60 + 1):
        code = printer.doprint(v)
        literal = re.fullmatch(r"Scalar\((.*)\)", code).group(1)
        assert float(literal) == float(v) and ("." in literal or "e" in literal), code
    assert emit.cxx_double(5) == "5.0" and emit.cxx_double(-0.0) == "-0.0"
    with pytest.raises(emit.CodegenError):
        emit.cxx_double(math.inf)


def test_the_spec_aliases_are_the_cores_types(root):
    """The pointer types of MachineCode use the core's aliases; each one derive/specs.py names is
    declared in include/pkmsens/types.hpp with the same shape."""
    from derive import specs

    types = (root / "include" / "pkmsens" / "types.hpp").read_text()
    for (rows, cols), name in specs.ALIASES.items():
        assert f"using {name} = Eigen::Matrix<double, {rows}, {cols}>;" in types, name
