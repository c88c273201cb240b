"""One validation layer (docs/api/python.md#error-messages): the C++ core checks the values and
raises pkmsens::InvalidArgument (ValueError) with messages "<name> must be <what is allowed>,
got <value>"; the Python layer converts types and shapes only.

Each case calls a public entry point with one bad value and checks (1) ValueError, (2) that the
message names the argument, says what is allowed and shows the value, and (3) that the very same
message comes from the C++ module pkmsens._core called directly (so it was not written in Python).
"""

import ast
import inspect
import math
import textwrap

import numpy as np
import pytest

import pkmsens
from pkmsens import _core, _machine, _tolerance

OG = pkmsens.Orthoglide()
POSE = np.ascontiguousarray(OG.Q2, dtype=float)
POSES = POSE.reshape(1, 3)
TOL = pkmsens.Tolerances()
ARGS = TOL._args()  # (values, distribution, k_sigma, parameters) of a valid Tolerances
LENGTH, ANGLE = 0.05, math.radians(0.03)


def _tol(**kw):
    return lambda: pkmsens.Tolerances(**kw)


def _by_kind(length=LENGTH, angle=ANGLE, distribution="normal", k_sigma=3.0, parameters="raw"):
    return lambda: _core.Tolerances.by_kind(length, angle, distribution, k_sigma, parameters)


def _mc(**kw):
    return lambda: OG.monte_carlo(POSE, TOL, **{"n": 10, **kw})


def _core_mc(n=10, seed=0, threads=0, model="linear", position=0.3, orientation=0.004, bins=200, hr=None, first=0):
    return lambda: _core.monte_carlo(
        OG._core, POSE, *ARGS, model, n, seed, threads, position, orientation, bins, False, None, True, hr, first
    )


# (id, public call, the same check through _core, fragments the message must hold)
CASES = [
    (
        "length<0",
        _tol(length=-0.1),
        _by_kind(length=-0.1),
        ["length must be finite and >= 0 (the tolerance of every length, mm), got -0.1"],
    ),
    (
        "length>max",
        _tol(length=2e6),
        _by_kind(length=2e6),
        ["length must be <= 1e+06 (the tolerance of every length, mm), got 2e+06"],
    ),
    (
        "angle=nan",
        _tol(angle=np.nan),
        _by_kind(angle=np.nan),
        ["angle must be finite and >= 0 (the tolerance of every angle, rad), got nan"],
    ),
    (
        "distribution",
        _tol(distribution="cauchy"),
        _by_kind(distribution="cauchy"),
        ["distribution must be one of 'normal', 'uniform', 'truncnormal', got 'cauchy'"],
    ),
    (
        "parameters",
        _tol(parameters="mine"),
        _by_kind(parameters="mine"),
        ["parameters must be one of 'raw', 'paper'", "got 'mine'"],
    ),
    (
        "parameters+values",
        _tol(parameters="mine", values=np.ones(60)),
        lambda: _core.parameter_count("mine"),
        ["parameters must be one of 'raw', 'paper'", "got 'mine'"],
    ),
    (
        "values<0",
        _tol(values=np.r_[np.full(3, 0.01), -1.0, np.full(56, 0.01)]),
        lambda: _core.Tolerances("raw", np.r_[np.full(3, 0.01), -1.0, np.full(56, 0.01)], "normal", 3.0),
        ["values[3] (drho1) must be finite and >= 0 (a tolerance in mm), got -1"],
    ),
    (
        "values=nan",
        _tol(values=[np.nan] * 33, parameters="paper"),
        lambda: _core.Tolerances("paper", np.full(33, np.nan), "normal", 3.0),
        ["values[0] (dL1) must be finite and >= 0 (a tolerance in mm), got nan"],
    ),
    (
        "values>max angle",
        _tol(values=np.r_[np.zeros(4), 1e7, np.zeros(55)]),
        lambda: _core.Tolerances("raw", np.r_[np.zeros(4), 1e7, np.zeros(55)], "normal", 3.0),
        ["values[4] (dthAx1) must be <= 1e+06 (a tolerance in rad), got 1e+07"],
    ),
    ("k_sigma=0", _tol(k_sigma=0), _by_kind(k_sigma=0.0), ["k_sigma must be finite and > 0", "got 0"]),
    ("k_sigma=inf", _tol(k_sigma=np.inf), _by_kind(k_sigma=np.inf), ["k_sigma must be finite and > 0", "got inf"]),
    (
        "k_sigma tiny",
        _tol(length=1e6, k_sigma=1e-310),
        _by_kind(length=1e6, k_sigma=1e-310),
        ["k_sigma must be large enough that sigma = t / k_sigma is finite, got 1e-310"],
    ),
    (
        "dimension=0",
        lambda: pkmsens.Orthoglide(L=0),
        lambda: _core.Machine("orthoglide", {"L": 0.0}),
        ["L must be in (0, 1e9]", "got 0"],
    ),
    (
        "dimension=nan",
        lambda: pkmsens.LinearDelta(r_e=np.nan),
        lambda: _core.Machine("linear_delta", {"r_e": np.nan}),
        ["r_e must be in (0, 1e9] (a dimension in mm), got nan"],
    ),
    (
        "probability distribution",
        lambda: OG.probability(POSE, pkmsens.Tolerances(distribution="uniform")),
        lambda: _core.probability(OG._core, POSES, ARGS[0], "uniform", 3.0, "raw", 0.3, 0.004),
        ["distribution must be 'normal' for the closed-form probability", "got 'uniform'"],
    ),
    (
        "probability position",
        lambda: OG.probability(POSE, TOL, position=-1),
        lambda: _core.probability(OG._core, POSES, *ARGS, -1.0, 0.0),
        ["position must be finite and >= 0 (a threshold in mm), got -1"],
    ),
    (
        "probability orientation array",
        lambda: OG.probability(POSE, TOL, orientation=[0.01, np.inf]),
        lambda: _core.probability(OG._core, POSES, *ARGS, 0.0, np.inf),
        ["orientation must be finite and >= 0 (a threshold in rad), got inf"],
    ),
    ("mc n=0", _mc(n=0), _core_mc(n=0), ["MonteCarloOptions.n must be >= 1, got 0"]),
    ("mc n<0", _mc(n=-5), _core_mc(n=-5), ["MonteCarloOptions.n must be in [1, 2^53], got -5"]),
    ("mc n>2^53", _mc(n=2**53 + 1), _core_mc(n=2**53 + 1), ["MonteCarloOptions.n must be <= 2^53"]),
    ("mc seed<0", _mc(seed=-1), _core_mc(seed=-1), ["MonteCarloOptions.seed must be in [0, 2^64), got -1"]),
    ("mc seed>=2^64", _mc(seed=2**64), _core_mc(seed=2**64), ["MonteCarloOptions.seed must be in [0, 2^64)"]),
    (
        "mc first_sample<0",
        _mc(first_sample=-1),
        _core_mc(first=-1),
        ["MonteCarloOptions.first_sample must be in [0, 2^62]"],
    ),
    (
        "mc first_sample>2^62",
        _mc(first_sample=2**62 + 1),
        _core_mc(first=2**62 + 1),
        ["MonteCarloOptions.first_sample must be <= 2^62"],
    ),
    (
        "mc threads<0",
        _mc(threads=-1),
        _core_mc(threads=-1),
        ["MonteCarloOptions.threads must be in [0, 4096]", "got -1"],
    ),
    (
        "mc threads huge",
        _mc(threads=2**40),
        _core_mc(threads=2**40),
        ["MonteCarloOptions.threads must be in [0, 4096]"],
    ),
    ("mc bins=0", _mc(bins=0), _core_mc(bins=0), ["MonteCarloOptions.bins must be in [1, 1000000], got 0"]),
    (
        "mc model",
        _mc(model="quadratic"),
        _core_mc(model="quadratic"),
        ["model must be one of 'linear', 'exact', got 'quadratic'"],
    ),
    (
        "mc position<0",
        _mc(position=-0.1),
        _core_mc(position=-0.1),
        ["MonteCarloOptions.position must be finite and >= 0 (a threshold in mm, or None), got -0.1"],
    ),
    (
        "mc orientation=nan",
        _mc(orientation=np.nan),
        _core_mc(orientation=np.nan),
        ["MonteCarloOptions.orientation must be finite and >= 0", "got nan"],
    ),
    (
        "mc histogram_range",
        _mc(histogram_range=(1.0, 0.0)),
        _core_mc(hr=(1.0, 0.0)),
        ["MonteCarloOptions.histogram_range[1] must be finite and >= 1e-250 (rad), got 0"],
    ),
    (
        "mc exact needs raw",
        lambda: OG.monte_carlo(POSE, pkmsens.Tolerances(parameters="paper"), n=10, model="exact"),
        lambda: _core.monte_carlo(
            OG._core,
            POSE,
            *pkmsens.Tolerances(parameters="paper")._args(),
            "exact",
            10,
            0,
            0,
            0.3,
            0.004,
            200,
            False,
            None,
            True,
            None,
            0,
        ),
        ["model='exact' needs parameters='raw'"],
    ),
    (
        "allocate distribution",
        lambda: OG.allocate_tolerances(position=0.05, probability=None, distribution="cauchy"),
        _by_kind(distribution="cauchy"),
        ["distribution must be one of 'normal', 'uniform', 'truncnormal', got 'cauchy'"],
    ),
    (
        "allocate k_sigma",
        lambda: OG.allocate_tolerances(position=0.05, k_sigma=-3),
        _by_kind(k_sigma=-3.0),
        ["k_sigma must be finite and > 0, got -3"],
    ),
]


@pytest.mark.parametrize("public, core, fragments", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_value_raises_the_core_message(public, core, fragments):
    with pytest.raises(ValueError) as public_error:
        public()
    message = str(public_error.value)
    for fragment in fragments:
        assert fragment in message
    assert (" must be " in message and ", got " in message) or " needs " in message  # the vocabulary
    with pytest.raises(ValueError) as core_error:
        core()
    assert str(core_error.value) == message  # the message is the core's, unchanged


@pytest.mark.parametrize(
    "call, name",
    [
        (_tol(distribution=3), "distribution"),
        (_tol(parameters=None), "parameters"),
        (_tol(k_sigma="3"), "k_sigma"),
        (_tol(length=None), "length"),
        (_mc(n=1.5), "n"),
        (_mc(seed="0"), "seed"),
        (_mc(model=1), "model"),
        (_mc(position="0.3"), "position"),
        (lambda: pkmsens.Orthoglide(L="x"), "L"),
    ],
)
def test_wrong_types_stay_type_errors(call, name):
    with pytest.raises(TypeError, match=rf"^{name} must be "):
        call()


def test_shape_errors_stay_in_python():
    with pytest.raises(ValueError, match=r"values must have shape \(60,\), got shape \(59,\)"):
        pkmsens.Tolerances(values=np.ones(59))
    # The core says the same for a shape that reaches it.
    with pytest.raises(ValueError, match=r"values must be of shape \(33,\) for parameters='paper', got shape \(60,\)"):
        _core.Tolerances("paper", np.ones(60), "normal", 3.0)


def test_valid_values_reach_the_core_unchanged():
    tol = pkmsens.Tolerances(length=0.02, angle=1e-4, k_sigma=2.0)
    core = _core.Tolerances.by_kind(0.02, 1e-4, "normal", 2.0, "raw")
    assert np.array_equal(tol.values, core.values)
    angles = np.array([s.startswith(("dth", "dg")) for s in pkmsens.RAW_PARAMETERS])
    assert np.all(tol.values[angles] == 1e-4) and np.all(tol.values[~angles] == 0.02)
    assert core.k_sigma == 2.0 and core.distribution == "normal" and core.parameters == "raw"
    edge = pkmsens.Tolerances(length=1e6, angle=0.0)  # the bounds themselves are allowed
    assert edge.values.max() == 1e6 == _core.MAX_TOLERANCE


# The functions whose arguments the core checks: no value check may be left in them.
CHECKED_BY_CORE = [
    _tolerance.Tolerances.__init__,
    _machine.Machine.__init__,
    _machine.Machine.probability,
    _machine.Machine.monte_carlo,
]
VALUE_HELPERS = {"positive", "nonnegative", "choice", "thresholds_nonnegative"}


def _is_number(node):
    return isinstance(node, ast.Constant) and type(node.value) in (int, float)


def _value_checks(func):
    """The value checks in func's source: calls of the value helpers of _validate, integer()
    with minimum=, raises of ValueError before the core is called, and comparisons of an
    argument with a number."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(func)))
    fn = tree.body[0]
    args = {a.arg for a in fn.args.args + fn.args.kwonlyargs}
    found = []
    for node in ast.walk(fn):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            if node.func.attr in VALUE_HELPERS:
                found.append(f"v.{node.func.attr}(...)")
            if node.func.attr == "integer" and any(k.arg == "minimum" for k in node.keywords):
                found.append("v.integer(..., minimum=)")
        if isinstance(node, ast.Compare) and isinstance(node.left, ast.Name) and node.left.id in args:
            numbers = [c for c in node.comparators if isinstance(c, ast.BinOp) or _is_number(c)]
            if numbers:
                found.append(f"compare {node.left.id}")
        if isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call):
            exc = node.exc.func
            # The re-raise with the pose index and the result checks of a finished run are not argument checks.
            text = ast.unparse(node.exc)
            if isinstance(exc, ast.Name) and exc.id == "ValueError" and "exc" not in text and "every one" not in text:
                found.append(text[:60])
    return found


@pytest.mark.parametrize("func", CHECKED_BY_CORE, ids=lambda f: f.__qualname__)
def test_python_layer_has_no_value_checks_left(func):
    assert _value_checks(func) == []


def test_the_audit_sees_value_checks():
    # The audit above can fail: it finds the checks of a function that still has them.
    def old(self, n, k_sigma, distribution):
        n = pkmsens._validate.integer(n, "n", minimum=1)
        k_sigma = pkmsens._validate.positive(k_sigma, "k_sigma")
        if n > 2**53:
            raise ValueError("n must be <= 2**53")

    assert len(_value_checks(old)) == 4


# ---- issue 26, L7: Measurements' kind codes --------------------------------------------------------
@pytest.mark.parametrize(
    "kind, error, match",
    [
        (
            [-1],
            ValueError,
            r"kind\[0\] = -1 is not a kind code; allowed: 0 \(position\), 1 \(pose\), 2 \(height\), 3 \(distance\)",
        ),
        ([0, 4], ValueError, r"kind\[1\] = 4 is not a kind code"),
        ([0.0], TypeError, "integer kind codes: 0 \\(position\\)"),
        (["pose"], TypeError, "integer kind codes"),
        ([[0]], TypeError, "1-D array"),
    ],
)
def test_measurements_refuse_unknown_kinds(kind, error, match):
    from pkmsens.measurements import KINDS, Measurements

    n = len(kind)
    args = (np.zeros((n, 3)), np.full((n, 3), np.nan), np.zeros((n, 6)), np.full(n, 1e-3), np.full(n, np.nan))
    with pytest.raises(error, match=match):
        Measurements(kind, *args)
    # every allowed code is accepted, and names its kind (a -1 was read as "distance" before)
    ok = Measurements(np.arange(len(KINDS)), *(np.resize(a, (len(KINDS),) + a.shape[1:]) for a in args))
    assert ok.kinds == KINDS
