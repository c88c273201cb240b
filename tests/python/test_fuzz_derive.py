"""Fuzzing derive with hypothesis (docs/math.md#machine-files): machine files are untrusted.

Fast layer (the reader and validator, in process): 5,000 generated machine files (COUNTS), valid
architectures and hostile ones (every case of the attack report as a value pool, grammar-based
expressions with forbidden constructs, mutations of valid files, raw byte mutations). Each file
is accepted or rejected with a MachineFileError that names a key (or, for text that is not
TOML/UTF-8, says so), within the per-file time limit; sympy's string parser is never called, a
canary file that every code payload would create never appears, and for accepted files
`derive.generate` writes only into its output folder.

Slow layer (a sample): ten accepted machines with exact rotations (signed permutations and
Pythagorean-rational turns; angles such as cos(3 deg) take sympy minutes) are derived in two
processes, their headers compiled into one program, and every generated function, called through
the MachineCode table, is compared with sympy's evaluation of the same models at the same inputs.
"""

from __future__ import annotations

import concurrent.futures
import itertools
import json
import math
import os
import pathlib
import random
import re
import shutil
import subprocess
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_machine_files import ROOT, dumps

from derive import emit, model
from derive import machine as mf

FAST = settings(
    deadline=None,
    database=None,
    derandomize=True,
    print_blob=True,
    suppress_health_check=[
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
        HealthCheck.filter_too_much,
        HealthCheck.large_base_example,
    ],
)
COUNTS = {"valid": 600, "mutated": 2000, "grammar": 1500, "bytes": 900}
SEEN = {"files": 0, "accepted": 0, "rejected": 0, "slowest": 0.0}

WORK = pathlib.Path(os.environ.get("PYTEST_FUZZ_TMP", "/tmp")) / f"pkmsens-fuzz-{os.getpid()}"
CANARY = WORK / "CANARY"
PAYLOADS = [
    f"__import__('pathlib').Path('{CANARY}').touch()",
    f"open('{CANARY}', 'w').write('x')",
    f"sin(L.name.encode().fromhex('{('open(' + repr(str(CANARY)) + ',' + repr('w') + ')').encode().hex()}')"
    ".decode().strip())",
    f"exec(\"open('{CANARY}','w')\")",
    f"eval(\"__import__('os').system('touch {CANARY}')\")",
    "pi.evalf(100000000)",
    "Symbol('x').__class__",
    "sympify('1+1')",
    "N(pi, 10**9)",
]

# ---- exact rotations: the 24 signed permutations with det +1, and Pythagorean turns -----------------
SIGNED_PERMUTATIONS = []
for perm in itertools.permutations(range(3)):
    for signs in itertools.product((1, -1), repeat=3):
        M = [[signs[r] if c == perm[r] else 0 for c in range(3)] for r in range(3)]
        det = (
            M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1])
            - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0])
            + M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0])
        )
        if det == 1:
            SIGNED_PERMUTATIONS.append(M)
TRIPLES = [(3, 4, 5), (5, 12, 13), (8, 15, 17), (1443, 76, 1445), (20, 21, 29)]
DIM_POOL = ["a", "r", "w", "off", "R_a", "r_e", "h1", "span"]


def _frac(num: int, den: int):
    from fractions import Fraction

    f = Fraction(num, den)
    return int(f) if f.denominator == 1 else f"{f.numerator}/{f.denominator}"


def _matmul(A, B):
    from fractions import Fraction

    return [[sum(Fraction(A[i][k]) * Fraction(B[k][j]) for k in range(3)) for j in range(3)] for i in range(3)]


def random_rotation(rng: random.Random):
    """An exact rotation as TOML entries (ints, 'p/q' strings or 90-degree cos/sin expressions)."""
    P = rng.choice(SIGNED_PERMUTATIONS)
    kind = rng.random()
    if kind < 0.4:
        return [[int(v) for v in row] for row in P]
    if kind < 0.6:  # the same permutation written with cos/sin of 90-degree multiples
        words = {0: "cos(pi/2)", 1: "sin(pi/2)", -1: "cos(pi)"}
        return [[words[v] if rng.random() < 0.5 else v for v in row] for row in P]
    a, b, c = rng.choice(TRIPLES)
    axis = rng.randrange(3)
    co, si = (a, c), (b, c)
    R = [[1 if i == j else 0 for j in range(3)] for i in range(3)]
    i, j = [k for k in range(3) if k != axis]
    from fractions import Fraction

    R[i][i] = R[j][j] = Fraction(*co)
    R[i][j], R[j][i] = -Fraction(*si), Fraction(*si)
    M = _matmul(P, R)
    return [[_frac(v.numerator, v.denominator) for v in row] for row in M]


def _linear(rng: random.Random, dims: list[str]) -> str | int | float:
    """A linear expression in the dimensions, e.g. '-(r + 2*L/3) + 12.5'."""
    if rng.random() < 0.25:
        return rng.choice([0, 0, 1.5, -20, 7])
    terms = []
    for _ in range(rng.randint(1, 3)):
        coef = rng.choice(["", "2*", "-", "1/2*", "3/4*", "-1.25*"])
        terms.append(f"{coef}{rng.choice(dims)}" if rng.random() < 0.8 else repr(rng.choice([10, 2.5, 73.21])))
    text = " + ".join(terms)
    return f"-({text})" if rng.random() < 0.3 else text


def random_machine(rng: random.Random) -> dict:
    """A valid machine file (as a dict): random dimensions, exact frames, linear a0/c0."""
    extra = rng.sample(DIM_POOL, rng.randint(1, 3))
    dims = {
        "L": {"default": rng.choice([150.0, 269.0, 310.58]), "doc": "bar length"},
        "d": {"default": rng.choice([40.0, 50.0, 80.0]), "doc": "parallelogram width"},
    }
    for nm in extra:
        dims[nm] = {"default": round(rng.uniform(5, 400), 2), "doc": f"dimension {nm}"}
    names = list(dims)
    if rng.random() < 0.3:
        dims[extra[0]]["derived"] = f"L + {rng.choice(['d', '12.5', '2*d'])}"
    legs = []
    for _ in range(3):
        R = random_rotation(rng)
        legs.append(
            {
                "R": R,
                "a0": [_linear(rng, names) for _ in range(3)],
                "c0": [_linear(rng, names) for _ in range(3)],
                "branch": rng.choice(["behind", "ahead"]),
                "h": rng.choice([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, -1, 0]]),
                "k": rng.choice([[0, 0, 1], [0, "3/5", "4/5"], ["-5/13", "12/13", 0]]),
            }
        )
    if rng.random() < 0.5:
        ws = {"type": "box", "lo": [-50.0, -50.0, -50.0], "hi": [50.0, 60.0, 70.0]}
    else:
        ws = {"type": "cylinder", "radius": 80.0, "z": [0.0, 120.0]}
    ws["points"] = {"O": [0, 0, 0], "top": [0, 0, 10.5]}
    name = "fz_" + "".join(rng.choice("abcdefghij") for _ in range(6))
    return {
        "machine": {
            "name": name,
            "class_name": "Fz" + name[3:].capitalize(),
            "description": rng.choice(
                ["fuzzed machine", 'quotes " and \\ backslashes ?? too', "caf\u00e9 \u2013 unicode"]
            ),
        },
        "dimensions": dims,
        "linkage": {"a": rng.choice(names), "r": rng.choice(names)},
        "legs": legs,
        "workspace": ws,
    }


# ---- hostile values and grammar-based expressions ----------------------------------------------------
HOSTILE_VALUES = PAYLOADS + [
    "sqrt(-1)",
    "asin(2)",
    "10**400",
    -1e20,
    "-1e20",
    "10**10**10",
    "9**9**9*a",
    "sin(10**10**5)",
    10**30,
    -(10**400),
    "9" * 500,
    "+".join(["a"] * 20000),
    "(" * 300 + "a" + ")" * 300,
    "sin(" * 80 + "1" + ")" * 80,
    "x\ny",
    'a");\nint evil; //',
    "line\\",
    "\x00",
    "\ud800",
    "caf\u00e9",
    "",
    " ",
    float("nan"),
    float("inf"),
    True,
    None if False else [],
    {},
    [[1, 2, 3]] * 3,
    {"default": 1.0},
    "linux",
    "unix",
    "errno",
    "all_machines",
    "class",
    "Machine",
    "1/0",
    "tan(pi/2)",
    "a/(L-L)",
    "Rational(1, 0)",
    "atan2(0, 0)",
    "(((a**8)**8)**8)",
    "lambda: 1",
    "[1][0]",
    "a if a else 1",
    "sin(x=1)",
    "sin(*a)",
    "f'{a}'",
    "a.b",
    "a[0]",
    "1j",
    "a @ a",
    "a ^ 2",
]


def _expressions():
    leaf = st.one_of(
        st.integers(min_value=-(10**12), max_value=10**12).map(str),
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.sampled_from(["L", "d", "a", "r", "pi", "x", "name", "__class__", "'s'", "b'x'", "None", "True", "..."]),
    )

    def compound(children):
        binop = st.tuples(
            children, st.sampled_from(["+", "-", "*", "/", "**", "^", "//", "%", "@", "<", " and "]), children
        ).map(lambda t: f"({t[0]}{t[1]}{t[2]})")
        unary = st.tuples(st.sampled_from(["-", "+", "~", "not "]), children).map(lambda t: t[0] + t[1])
        call = st.tuples(
            st.sampled_from(
                [
                    "sin",
                    "cos",
                    "sqrt",
                    "atan2",
                    "Rational",
                    "asin",
                    "exp",
                    "eval",
                    "__import__",
                    "getattr",
                    "sympify",
                    "N",
                ]
            ),
            st.lists(children, min_size=0, max_size=3),
        ).map(lambda t: f"{t[0]}({', '.join(t[1])})")
        attr = st.tuples(children, st.sampled_from([".name", ".evalf(100000000)", ".__class__", ".subs(1, 2)"])).map(
            lambda t: f"({t[0]}){t[1]}"
        )
        other = st.tuples(children, st.sampled_from(["[0]", " if 1 else 0", " for x in y"])).map("".join)
        return st.one_of(
            binop,
            binop,
            unary,
            call,
            call,
            attr,
            other,
            children.map(lambda c: f"lambda: {c}"),
            children.map(lambda c: f"sin(x={c})"),
        )

    def level(depth):
        if depth == 0:
            return leaf
        return st.one_of(leaf, compound(level(depth - 1)))

    return level(4)


def _paths(data, prefix=()):
    """Every (path, value) of a nested dict/list."""
    yield prefix, data
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from _paths(v, prefix + (i,))


def _mutate(data: dict, rng: random.Random, values) -> dict:
    for _ in range(rng.randint(1, 3)):
        paths = [p for p, _ in _paths(data) if p]
        path = rng.choice(paths)
        parent = data
        for k in path[:-1]:
            parent = parent[k]
        op = rng.random()
        if op < 0.6:
            parent[path[-1]] = rng.choice(values)
        elif op < 0.75 and isinstance(parent, dict):
            del parent[path[-1]]
        elif op < 0.85 and isinstance(parent, dict):
            parent[rng.choice(["colour", "x y", "\n", "derivd", "L", "__class__", "linux"])] = rng.choice(values)
        elif isinstance(parent, dict) and path[0] == "dimensions" and len(path) == 2:
            parent[rng.choice(["name", "encode", "sin", "Symbol", "linux", "r\n", "e", "exec", "x" * 80])] = parent.pop(
                path[-1]
            )
        elif isinstance(parent, list):
            parent.append(rng.choice(values))
    return data


# ---- the fast-layer oracle ------------------------------------------------------------------------------
KEYED = re.compile(r": \[.+?\] \S")
FILE_LEVEL = re.compile(r": (not valid TOML|not UTF-8 text|larger than \d+ bytes)")


@pytest.fixture(scope="module")
def sandbox():
    shutil.rmtree(WORK, ignore_errors=True)
    WORK.mkdir(parents=True)
    mp = pytest.MonkeyPatch()
    from sympy.parsing import sympy_parser

    def forbidden(*args, **kwargs):
        raise AssertionError("derive passed a machine-file string to sympy's parser")

    mp.setattr(sympy_parser, "parse_expr", forbidden)
    mp.setattr(sympy_parser, "eval_expr", forbidden)
    yield WORK
    mp.undo()
    print(
        f"\nfuzz fast layer: {SEEN['files']} files, {SEEN['accepted']} accepted, {SEEN['rejected']} rejected, "
        f"slowest {SEEN['slowest'] * 1000:.0f} ms"
    )
    shutil.rmtree(WORK, ignore_errors=True)


def _tree(folder: pathlib.Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def check_file(sandbox: pathlib.Path, content: str | bytes, write_check: bool = False):
    """One machine file through the reader: accepted, or rejected naming a key, in time, with no
    code executed; an accepted one is 'generated' (emitter stubbed) only into its output folder."""
    path = sandbox / "in" / "machine.toml"
    path.parent.mkdir(exist_ok=True)
    path.write_bytes(content if isinstance(content, bytes) else content.encode("utf-8", "surrogatepass"))
    t0 = time.process_time()  # the limits are CPU time (a busy machine does not fail a file)
    try:
        m = mf.load(path)
    except mf.MachineFileError as exc:
        msg = str(exc)
        assert "\n" not in msg and "\r" not in msg, msg
        assert KEYED.search(msg) or FILE_LEVEL.search(msg), msg
        m = None
    seconds = time.process_time() - t0
    SEEN["files"] += 1
    SEEN["slowest"] = max(SEEN["slowest"], seconds)
    assert seconds < mf.FILE_TIME_LIMIT + 2, seconds
    assert not CANARY.exists(), "a machine file executed code"
    if m is None:
        SEEN["rejected"] += 1
        return None
    SEEN["accepted"] += 1
    assert re.fullmatch(r"[a-z][a-z0-9_]*", m.name)
    if write_check:
        from derive import __main__ as cli

        out = sandbox / "out"
        before = _tree(sandbox)
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(
                emit,
                "machine_header",
                lambda mm, source: (emit.banner("stub") + "\n", {"seconds": 0.0, "ops": {}, "bytes": 0}),
            )
            mp.setattr(emit, "format_cxx", lambda text: text)
            cli.generate([path], out, verbose=False)
        new = _tree(sandbox) - before
        assert all(p.startswith("out") for p in new), new
        assert {p.name for p in out.iterdir()} <= {f"{m.name}.hpp", "machines.hpp"}
        shutil.rmtree(out)
    return m


@settings(FAST, max_examples=COUNTS["valid"])
@given(rng=st.randoms(use_true_random=False))
def test_fuzz_valid_architectures(sandbox, rng):
    data = random_machine(rng)
    m = check_file(sandbox, dumps(data), write_check=rng.random() < 0.05)
    if "derived" not in json.dumps(data["dimensions"]):
        assert m is not None, data  # a valid architecture without a derived default is accepted


@settings(FAST, max_examples=COUNTS["mutated"])
@given(rng=st.randoms(use_true_random=False), grammar=st.lists(_expressions(), min_size=1, max_size=3))
def test_fuzz_mutated_files(sandbox, rng, grammar):
    data = _mutate(random_machine(rng), rng, HOSTILE_VALUES + grammar)
    try:
        text = dumps(data)
    except (TypeError, ValueError):  # the test's small TOML writer cannot write this value
        return
    check_file(sandbox, text, write_check=rng.random() < 0.05)


@settings(FAST, max_examples=COUNTS["grammar"])
@given(rng=st.randoms(use_true_random=False), text=_expressions())
def test_fuzz_grammar_expressions(sandbox, rng, text):
    """A generated expression (allowed and forbidden constructs) as an entry of a valid file."""
    data = random_machine(rng)
    where = rng.choice([("legs", 0, "a0", 1), ("legs", 2, "c0", 0), ("legs", 1, "R", 0, 0), ("legs", 0, "h", 2)])
    parent = data
    for k in where[:-1]:
        parent = parent[k]
    parent[where[-1]] = text
    check_file(sandbox, dumps(data))


@settings(FAST, max_examples=COUNTS["bytes"])
@given(rng=st.randoms(use_true_random=False), noise=st.binary(min_size=1, max_size=40))
def test_fuzz_raw_bytes(sandbox, rng, noise):
    """Byte-level mutations of a valid file's text: insertions, deletions, duplications."""
    raw = bytearray(dumps(random_machine(rng)).encode())
    for _ in range(rng.randint(1, 3)):
        i = rng.randrange(len(raw))
        op = rng.random()
        if op < 0.5:
            raw[i:i] = noise
        elif op < 0.8:
            del raw[i : i + rng.randint(1, 30)]
        else:
            raw[i:i] = raw[i : i + rng.randint(1, 200)]
    check_file(sandbox, bytes(raw))


def test_fuzz_counts_reach_5000():
    assert sum(COUNTS.values()) >= 5000


# ---- slow layer: derive, compile and evaluate a sample ---------------------------------------------------
SAMPLE = 10
SEED = 20260315


def sample_machines() -> list[dict]:
    rng = random.Random(SEED)
    out, seen = [], set()
    while len(out) < SAMPLE:
        data = random_machine(rng)
        if data["machine"]["name"] in seen:
            continue
        seen.add(data["machine"]["name"])
        out.append(data)
    return out


def inputs(machine: mf.Machine) -> dict:
    """Fixed numeric inputs of every generated function (rotations exact and small)."""
    rng = random.Random(len(machine.name) * 7919 + sum(map(ord, machine.name)))

    def rot(axis, c, s):
        R = [[1.0 if i == j else 0.0 for j in range(3)] for i in range(3)]
        i, j = [k for k in range(3) if k != axis]
        R[i][i] = R[j][j] = c
        R[i][j], R[j][i] = -s, s
        return R

    return {
        "p": [rng.uniform(-30, 30) for _ in range(3)],
        "rho": [rng.uniform(-200, 200) for _ in range(3)],
        "dims": [d.default for d in machine.dimensions],
        "e": [rng.uniform(-0.01, 0.01) for _ in range(60)],
        "Rp": rot(2, 0.6, 0.8),
        "rot": [rot(k % 3, 1443 / 1445, 76 / 1445) for k in range(9)],
    }


def sympy_values(machine: mf.Machine, matrices: dict, vals: dict) -> dict:
    """sympy's evaluation of the derived models at the inputs (30 digits)."""
    import sympy as sp

    x = model.make_inputs(machine)
    subs = {}
    for k, s in enumerate(x.p):
        subs[s] = vals["p"][k]
    for k, s in enumerate(x.rho):
        subs[s] = vals["rho"][k]
    for k, d in enumerate(machine.dimensions):
        subs[x.dims[d.name]] = vals["dims"][k]
    for i in range(3):
        for k, s in enumerate(x.errors[i]):
            subs[s] = vals["e"][20 * i + k]
        for blk in range(3):
            for r in range(3):
                for c in range(3):
                    subs[x.rot[i][blk][r, c]] = vals["rot"][3 * i + blk][r][c]
    for r in range(3):
        for c in range(3):
            subs[x.Rp[r, c]] = vals["Rp"][r][c]
    subs = {s: sp.Float(v, 30) for s, v in subs.items()}
    out = {}
    for (fname, oname), mat in matrices.items():
        num = mat.xreplace(subs)
        out[f"{fname}.{oname}"] = [[complex(sp.N(num[r, c], 20)) for c in range(mat.cols)] for r in range(mat.rows)]
    derived = model.derived_defaults(machine)
    out["derived_default"] = {
        k: float(derived[d.name].xreplace(subs).evalf(20))
        for k, d in enumerate(machine.dimensions)
        if d.name in derived
    }
    return out


def derive_one(path: str):
    """Worker: derive one machine file; its header and sympy's numbers at the inputs."""
    machine = mf.load(path)
    matrices = {}
    header, _ = emit.machine_header(machine, pathlib.Path(path).name, collect=matrices)
    vals = inputs(machine)
    return machine.name, header, vals, sympy_values(machine, matrices, vals)


def _cxx_list(v):
    return "{" + ", ".join(repr(float(x)) for x in v) + "}"


def evaluation_program(names: list[str], all_inputs: dict) -> str:
    lines = ["#include <cstdio>", "#include <Eigen/Core>"] + [f"#include <pkmsens/gen/{n}.hpp>" for n in names]
    lines += [
        "using namespace pkmsens;",
        "template <typename M> void put(const char* key, const M& m) {",
        '  std::printf("\\"%s\\": [", key);',
        '  for (int r = 0; r < m.rows(); ++r) { std::printf("%s[", r ? ", " : "");',
        '    for (int c = 0; c < m.cols(); ++c) std::printf("%s%.17g", c ? ", " : "", double(m(r, c)));',
        '    std::printf("]"); }',
        '  std::printf("], "); }',
        "void run(const MachineCode& t, const double* pv, const double* rv, const double* dims, const double* ev,",
        "         const double* Rpv, const double* rotv) {",
        "  const Vec3 p(pv[0], pv[1], pv[2]), rho(rv[0], rv[1], rv[2]);",
        "  Vec60 e; for (int k = 0; k < 60; ++k) e(k) = ev[k];",
        "  Mat3 Rp; for (int k = 0; k < 9; ++k) Rp(k / 3, k % 3) = Rpv[k];",
        "  Mat3 rot[9];",
        "  for (int m = 0; m < 9; ++m)",
        "    for (int k = 0; k < 9; ++k) rot[m](k / 3, k % 3) = rotv[9 * m + k];",
        "  Mat3 a0, c0; t.leg_vectors(dims, &a0, &c0);",
        "  Vec3 rh, disc; t.inverse_kinematics(p, dims, &rh, &disc);",
        "  Vec3 F; Mat3 A; Mat3x18 B; t.linkage(p, rho, dims, &F, &A, &B);",
        "  Vec6 g; Mat6 J; t.residual(p, Rp, rho, e, rot, dims, &g, &J);",
        "  Mat6 Lx; Mat6x60 Le; t.linearization(p, rho, dims, &Lx, &Le);",
        '  std::printf("{\\"name\\": \\"%s\\", ", t.name);',
        '  std::printf("\\"class_name\\": \\"%s\\", \\"description\\": \\"", t.class_name);',
        '  for (const char* c = t.description; *c; ++c) std::printf("%02x", unsigned(static_cast<unsigned char>(*c)));',
        '  std::printf("\\", ");',
        '  put("leg_vectors.a0", a0); put("leg_vectors.c0", c0);',
        '  put("inverse_kinematics.rho", rh); put("inverse_kinematics.discriminant", disc);',
        '  put("linkage.F", F); put("linkage.A", A); put("linkage.B", B);',
        '  put("residual.g", g); put("residual.dg_dx", J);',
        '  put("linearization.dg_dx", Lx); put("linearization.dg_de", Le);',
        '  std::printf("\\"derived\\": [");',
        "  for (int k = 0; k < t.num_dims; ++k)",
        '    std::printf("%s%.17g", k ? ", " : "", t.dims[k].has_derived_default ? t.derived_default(k, dims) : 0.0);',
        '  std::printf("], \\"frames\\": [");',
        '  for (int k = 0; k < 27; ++k) std::printf("%s%.17g", k ? ", " : "", (&t.leg_frames[0][0][0])[k]);',
        '  std::printf("], \\"defaults\\": [");',
        '  for (int k = 0; k < t.num_dims; ++k) std::printf("%s%.17g", k ? ", " : "", t.dims[k].default_value);',
        '  std::printf("], \\"branch\\": [%d, %d, %d]}\\n", t.branch[0], t.branch[1], t.branch[2]);',
        "}",
        "int main() {",
    ]
    for n in names:
        v = all_inputs[n]
        lines.append(
            f"  {{ const double p[] = {_cxx_list(v['p'])}, rho[] = {_cxx_list(v['rho'])}, "
            f"dims[] = {_cxx_list(v['dims'])}, e[] = {_cxx_list(v['e'])}, "
            f"Rp[] = {_cxx_list(sum(v['Rp'], []))}, rot[] = {_cxx_list(sum(sum(v['rot'], []), []))};"
        )
        lines.append(f"    run(gen::{n}::code(), p, rho, dims, e, Rp, rot); }}")
    lines.append("  return 0;\n}")
    return "\n".join(lines) + "\n"


def _close(got: float, want: complex, scale: float) -> bool:
    if abs(want.imag) > 1e-12 * max(1.0, abs(want.real)):  # sqrt of a negative discriminant
        return math.isnan(got)
    return abs(got - want.real) <= 1e-9 * max(scale, 1.0)


@pytest.mark.skipif(shutil.which("g++") is None, reason="needs g++")
def test_fuzz_sample_derives_compiles_and_evaluates_as_sympy(tmp_path):
    files = []
    for data in sample_machines():
        path = tmp_path / f"{data['machine']['name']}.toml"
        path.write_text(dumps(data))
        files.append(path)
    t0 = time.perf_counter()
    with concurrent.futures.ProcessPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(derive_one, map(str, files)))
    t_derive = time.perf_counter() - t0
    gen = tmp_path / "include" / "pkmsens" / "gen"
    gen.mkdir(parents=True)
    expected, all_inputs = {}, {}
    for name, header, vals, want in results:
        (gen / f"{name}.hpp").write_text(header)
        expected[name], all_inputs[name] = want, vals
    names = sorted(expected)
    src = tmp_path / "evaluate.cpp"
    src.write_text(evaluation_program(names, all_inputs))
    exe = tmp_path / "evaluate"
    eigen = [f"-I{d}" for d in ("/usr/include/eigen3", "/usr/local/include/eigen3") if pathlib.Path(d).is_dir()]
    t1 = time.perf_counter()
    proc = subprocess.run(
        [
            "g++",
            "-std=c++17",
            "-O0",
            "-Wall",
            "-Wextra",
            "-Werror",
            f"-I{tmp_path / 'include'}",
            f"-I{ROOT / 'include'}",
            *eigen,
            str(src),
            "-o",
            str(exe),
        ],
        capture_output=True,
        text=True,
        timeout=900,
    )
    t_compile = time.perf_counter() - t1
    assert proc.returncode == 0, proc.stderr[-5000:]
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60, check=True)
    # printf writes NaN (sqrt of a negative discriminant: an unreachable pose) as nan or -nan
    rows = [json.loads(re.sub(r"(?<=[\[ ])-?nan(?=[\],])", "NaN", line)) for line in run.stdout.splitlines()]
    assert [r["name"] for r in rows] == names
    checked = 0
    for row, (path, _data) in zip(rows, sorted(zip(files, sample_machines()), key=lambda t: t[1]["machine"]["name"])):
        m = mf.load(path)
        want = expected[m.name]
        assert row["class_name"] == m.class_name
        assert bytes.fromhex(row["description"]) == m.description.encode()
        assert row["defaults"] == [d.default for d in m.dimensions]
        assert row["branch"] == [leg.branch for leg in m.legs]
        import sympy as sp

        frames = [sp.N(leg.R[r, c], 30) for leg in m.legs for r in range(3) for c in range(3)]
        assert all(abs(got - want) <= 1e-15 for got, want in zip(row["frames"], frames, strict=True))
        for k, v in want["derived_default"].items():
            assert abs(row["derived"][k] - v) <= 1e-12 * abs(v)
        for key, mat in want.items():
            if key == "derived_default":
                continue
            got = row[key]
            scale = max((abs(z) for r in mat for z in r), default=1.0)
            for r, line in enumerate(mat):
                for c, w in enumerate(line):
                    assert _close(got[r][c], w, scale), (m.name, key, r, c, got[r][c], w)
                    checked += 1
    print(
        f"\nfuzz slow layer: {len(rows)} machines, {checked} numbers checked; derive {t_derive:.1f} s "
        f"(2 processes), compile {t_compile:.1f} s"
    )
    assert checked > len(rows) * 500
    # the sample covers Pythagorean-rational rotations
    assert any(
        isinstance(v, str) and "/" in v
        for d in sample_machines()
        for leg in d["legs"]
        for row_ in leg["R"]
        for v in row_
    )
