"""The shared layer of the property-based fuzzing of the public Python API (hypothesis):
test_fuzz_kinematics.py and test_fuzz_tolerance.py.

Every call goes through ``api()``, which counts it and enforces the contract of the API: a call
either returns finite numbers (every output is checked) or raises ValueError / TypeError with a
non-empty message. Anything else (another exception type, a non-finite output) fails the test;
a crash of the interpreter or a hang fails the run (ctest's timeout); Monte Carlo n stays small.
Each fuzz file ends with ``test_zz_call_count``, which checks the calls that file made
(``check_call_count``).

Defects the fuzzing found (KD1-KD6) are logged in CHANGELOG.md; ``test_fixed_defect_*`` in
test_fuzz_tolerance.py keep them fixed. The range caps below date from then and are kept to keep
the run fast: n stays small (KD1), ints within +-2**64 (KD2), magnitudes <= 1e100 (KD3, KD6),
k_sigma >= 1e-3 (KD4); the checker exempts a NaN std for n_ok == 1 and NaN statistics for
n_ok == 0 (KD5).
"""

from __future__ import annotations

import collections
import dataclasses
import decimal
import fractions
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import pkmsens

# ---------------------------------------------------------------------------------------------
# settings, counter, machines
# ---------------------------------------------------------------------------------------------

FUZZ = settings(
    deadline=None,
    derandomize=True,
    database=None,
    print_blob=False,
    suppress_health_check=[
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
        HealthCheck.filter_too_much,
        HealthCheck.large_base_example,
    ],
)

CALLS = {"total": 0}
OUTCOMES: collections.Counter = collections.Counter()  # (function, "ok" / exception type) -> count

OG = pkmsens.Orthoglide()
LD = pkmsens.LinearDelta()
OG2 = pkmsens.Orthoglide(L=300.0, d=70.0, r=25.0, a=450.0)
LD2 = pkmsens.LinearDelta(L=250.0, R_a=150.0, r_e=25.0, d=40.0)
MACHINES = [OG, LD, OG2, LD2]
TOL = pkmsens.Tolerances(length=0.05, angle=np.deg2rad(0.03))
TOLS = [
    TOL,
    pkmsens.Tolerances(length=0.02, angle=1e-4, distribution="uniform"),
    pkmsens.Tolerances(length=0.01, angle=2e-4, distribution="truncnormal", k_sigma=2.0),
    pkmsens.Tolerances(length=0.05, angle=5e-4, parameters="paper"),
]

POSE_WIDTHS = {
    "inverse_kinematics": (3,),
    "forward_kinematics": (3,),
    "velocity_transmission_factors": (3,),
    "linkage_sensitivity": (3, 18),
    "raw_jacobian": (6, 60),
    "mu": (11,),
    "nu": (6,),
    "nu_small_angle": (6,),
}
DVM_SHAPES = {
    "J": (3, 33),
    "J_theta": (3, 18),
    "J_pp": (3, 21),
    "J_ptheta": (3, 18),
    "J_raw": (3, 60),
    "J_theta_raw": (3, 60),
}


class Raised:
    """What api() returns when the call raised the allowed ValueError / TypeError."""

    def __init__(self, exc):
        self.exc = exc

    def __bool__(self):
        return False


def api(fn, *args, **kwargs):
    """Call the API; return its result (checked finite) or a Raised (ValueError/TypeError with a
    message). Any other exception propagates and fails the test."""
    CALLS["total"] += 1
    name = getattr(fn, "__name__", repr(fn))
    if name in ("probability", "monte_carlo"):
        # One requirement for every machine (the Orthoglide's default; machines without a
        # documented requirement default to none, NaN probabilities): the probabilities are fuzzed.
        kwargs = {"position": 0.3, "orientation": np.deg2rad(0.25), **kwargs}
    try:
        out = fn(*args, **kwargs)
    except (ValueError, TypeError) as exc:
        assert str(exc).strip(), f"{name} raised {type(exc).__name__} with an empty message"
        OUTCOMES[name, type(exc).__name__] += 1
        return Raised(exc)
    OUTCOMES[name, "ok"] += 1
    check_finite(out, name)
    return out


def ok(x) -> bool:
    return not isinstance(x, Raised)


# ---------------------------------------------------------------------------------------------
# output checks
# ---------------------------------------------------------------------------------------------


def _finite_array(a, where):
    a = np.asarray(a)
    assert a.dtype.kind in "fiu", f"{where}: dtype {a.dtype}"
    assert np.all(np.isfinite(a)), f"{where}: non-finite output {a!r}"


def check_finite(out, where="result"):
    if isinstance(out, (int, np.integer)) and not isinstance(out, (bool, np.bool_)):
        return
    if isinstance(out, (float, np.floating)):
        assert math.isfinite(out), f"{where}: non-finite output {out!r}"
        return
    if isinstance(out, np.ndarray):
        _finite_array(out, where)
        return
    if isinstance(out, (tuple, list)):
        for k, item in enumerate(out):
            check_finite(item, f"{where}[{k}]")
        return
    if isinstance(out, (pkmsens.DvmResult, pkmsens.WorstCase)):
        for f in dataclasses.fields(out):
            check_finite(getattr(out, f.name), f"{where}.{f.name}")
        if isinstance(out, pkmsens.WorstCase):
            check_worst_case_self(out, where)
        return
    if isinstance(out, pkmsens.MonteCarloResult):
        check_mc(out, where)
        return
    if isinstance(out, pkmsens.Tolerances):
        _finite_array(out.values, f"{where}.values")
        assert np.all(out.values >= 0)
        assert out.values.shape == ((60,) if out.parameters == "raw" else (33,))
        _finite_array(out.sigma, f"{where}.sigma")
        assert math.isfinite(out.k_sigma) and out.k_sigma > 0
        return
    if isinstance(out, pkmsens.Machine):
        for k, val in out.dimensions.items():
            assert math.isfinite(val) and val > 0, f"{where}: dimension {k} = {val}"
        return
    raise AssertionError(f"{where}: unexpected output type {type(out).__name__}")


def check_worst_case_self(wc, where):
    pos, ori = np.asarray(wc.position), np.asarray(wc.orientation)
    assert np.all(pos >= 0) and np.all(ori >= 0), where
    # the exact maximum lies under the two cheap upper bounds
    slack = 1e-12
    assert np.all(pos <= np.min(wc.position_bounds, axis=-1) * (1 + slack) + 1e-300), where
    assert np.all(ori <= np.min(wc.orientation_bounds, axis=-1) * (1 + slack) + 1e-300), where


def check_mc(r, where="monte_carlo"):
    assert r.n >= 1 and r.n_ok + r.n_failed == r.n and r.n_failed >= 0, where
    if r.model == "linear":
        assert r.n_failed == 0, where
    fi = r.failed_indices
    assert len(fi) == min(r.n_failed, 1000), where
    assert np.all((fi >= 0) & (fi < r.n)) and np.all(np.diff(fi) > 0), where
    if r.n_ok == 0:
        # KD5: no sample succeeded; every statistic is NaN (exempted, see test_known_defect_all_failed).
        assert r.model == "exact"
        return
    for name in ("mean", "max"):
        val = getattr(r, name)
        assert all(math.isfinite(x) and x >= 0 for x in val), f"{where}.{name} = {val}"
    assert r.mean[0] <= r.max[0] * (1 + 1e-12) and r.mean[1] <= r.max[1] * (1 + 1e-12), where
    if r.n_ok >= 2:  # KD5: std is NaN for n_ok == 1
        assert all(math.isfinite(x) and x >= 0 for x in r.std), f"{where}.std = {r.std}"
    thresholds = r.thresholds
    for thr, p, se in zip(thresholds, (r.p_position, r.p_orientation), (r.se_position, r.se_orientation)):
        if math.isnan(thr):  # no threshold given: documented NaN
            assert math.isnan(p)
        else:
            assert 0 <= p <= 1 and math.isfinite(se) and se >= 0, where
    for (edges, dens), overflow in zip((r.histogram_position, r.histogram_orientation), r.overflow):
        _finite_array(edges, f"{where} edges")
        _finite_array(dens, f"{where} density")
        assert np.all(np.diff(edges) > 0) and np.all(dens >= 0), where
        counts = dens * np.diff(edges) * r.n_ok
        assert abs(counts.sum() + overflow - r.n_ok) < 1e-6 * r.n_ok + 1e-6, where
    CALLS["total"] += 1
    try:
        qp, qo = r.quantile([0.0, 0.5, 1.0])
    except ValueError as exc:
        # Documented refusal: norms that all lie in the first bin cannot be ordered
        # (MonteCarloResult.quantile says so instead of guessing). That is every norm below the
        # smallest histogram range (1e-250), or, for the distributions whose automatic range is
        # the worst case (uniform, truncnormal), samples far inside it (a huge k_sigma: hypothesis
        # found truncnormal with k_sigma = 1e100, norms 1e-101 mm in a 1.6 mm range).
        first_bin = [mx <= h[0][1] for mx, h in zip(r.max, (r.histogram_position, r.histogram_orientation))]
        assert "lies in one bin" in str(exc) and (min(r.max) < 1e-240 or any(first_bin)), (where, str(exc))
    else:
        _finite_array(qp, f"{where} quantile")
        _finite_array(qo, f"{where} quantile")
        assert np.all(np.diff(qp) >= 0) and np.all(np.diff(qo) >= 0), where
    if r.kept_samples is not None:
        s = r.samples
        assert s.shape == (r.n, 6), where
        bad = ~np.all(np.isfinite(s), axis=1)
        assert bad.sum() == r.n_failed, where  # failed samples are the NaN rows, nothing else
        if r.n_failed <= 1000:
            assert np.array_equal(np.flatnonzero(bad), fi), where


def expected_single(p) -> bool:
    return np.asarray(p).ndim == 1


def check_pose_shape(name, p, out):
    tail = POSE_WIDTHS[name]
    if expected_single(p):
        assert out.shape == tail, (name, out.shape)
    else:
        assert out.shape == (np.asarray(p).shape[0],) + tail, (name, out.shape)


# ---------------------------------------------------------------------------------------------
# strategies
# ---------------------------------------------------------------------------------------------

HUGE = 1e100  # KD3: magnitudes of 1e154 and more give inf outputs (tested separately)
special_floats = st.sampled_from(
    [0.0, -0.0, 1e-320, 5e-324, -1e-300, 1e100, -1e100, 1e12, -1e12, math.nan, math.inf, -math.inf]
)
ws_float = st.floats(-450.0, 450.0)
any_float = st.one_of(
    ws_float,
    special_floats,
    st.floats(allow_nan=True, allow_infinity=True, min_value=None, max_value=None).filter(
        lambda x: not math.isfinite(x) or abs(x) <= HUGE
    ),
)
safe_int = st.integers(-(2**64), 2**64)  # KD2: larger ints raise OverflowError
REAL_DTYPES = ["<f8", ">f8", "<f4", ">f4", "<f2", "<i4", ">i8", "<i2", "<u1", "<u8", ">u4"]
OTHER_DTYPES = ["?", "<c16", "<U3", "<M8[D]", "<m8[s]", "S2"]


def bounded_array(dtype, shape):
    dt = np.dtype(dtype)
    if dt.kind == "f" and dt.itemsize == 8:  # float32 / float16 are bounded far below HUGE
        return hnp.arrays(
            dt,
            shape,
            elements=hnp.from_dtype(dt, allow_nan=True, allow_infinity=True).filter(
                lambda x: not math.isfinite(x) or abs(float(x)) <= HUGE
            ),
        )
    return hnp.arrays(dt, shape)


def pose_like(width=3, scale=450.0):
    """Hostile pose arguments: valid poses and batches, and everything that is not."""
    good = st.floats(-scale, scale)
    shape_ok = st.one_of(st.just((width,)), st.tuples(st.integers(0, 5), st.just(width)))
    shape_any = hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=4)
    elems = st.one_of(good, any_float)
    return st.one_of(
        hnp.arrays(np.float64, shape_ok, elements=good),  # valid (often reachable)
        hnp.arrays(np.float64, shape_ok, elements=elems),  # NaN, inf, huge
        st.sampled_from(REAL_DTYPES).flatmap(lambda dt: bounded_array(dt, st.one_of(shape_ok, shape_any))),
        st.sampled_from(OTHER_DTYPES).flatmap(lambda dt: hnp.arrays(np.dtype(dt), st.one_of(shape_ok, shape_any))),
        hnp.arrays(np.float64, st.tuples(st.integers(0, 4), st.just(2 * width)), elements=good).map(
            lambda a: a[:, ::2]
        ),  # non-contiguous
        hnp.arrays(np.float64, st.tuples(st.just(width), st.integers(0, 4)), elements=good).map(
            lambda a: a.T
        ),  # Fortran order view
        hnp.arrays(np.float64, st.tuples(st.integers(0, 4), st.just(width)), elements=good).map(
            lambda a: a[::-1]
        ),  # negative strides
        hnp.arrays(np.float64, shape_ok, elements=good).map(lambda a: a.astype(np.longdouble)),
        st.lists(
            st.one_of(good, any_float, safe_int, st.booleans(), st.none(), st.text(max_size=2)), max_size=4
        ),  # lists, mixed
        st.lists(st.lists(st.one_of(good, safe_int), min_size=0, max_size=4), max_size=3),  # ragged
        st.lists(st.one_of(good, st.none(), st.text(max_size=2), safe_int), min_size=width, max_size=width).map(
            lambda x: np.array(x, dtype=object)
        ),  # object arrays
        st.lists(good, min_size=width, max_size=width).map(lambda x: [fractions.Fraction(v) for v in x]),
        st.lists(good, min_size=width, max_size=width).map(lambda x: memoryview(np.array(x))),
        st.one_of(
            good,
            safe_int,
            st.booleans(),
            st.none(),
            st.text(max_size=3),
            st.binary(max_size=3),
            st.just({1: 2}),
            st.just({1.0, 2.0, 3.0}),
            st.complex_numbers(max_magnitude=10),
            st.just(object()),
        ),
        hnp.arrays(np.float64, (), elements=good),  # 0-d arrays
        st.just(np.zeros((0, width))),
        st.just(np.zeros((0, width), dtype=">f8")),  # empty batches
    )


def hostile_real(valid=st.floats(0.0, 0.2), small=False):  # noqa: B008  (a strategy, built once)
    """Scalars for tolerances, thresholds, dimensions: mostly valid, some hostile."""
    return st.one_of(
        valid,
        valid,
        any_float if not small else special_floats,
        st.integers(-3, 3),
        st.booleans(),
        st.none(),
        st.text(max_size=3),
        st.complex_numbers(max_magnitude=1),
        st.just([0.05]),
        st.just(np.float32(0.01)),
        st.just(np.array(0.01)),
        st.just(fractions.Fraction(1, 50)),
        st.just(decimal.Decimal("0.02")),
    )


def machine_choice():
    return st.sampled_from(MACHINES)


def near_workspace(m):
    lo, hi = m.workspace
    span = hi - lo
    return hnp.arrays(np.float64, 3, elements=st.floats(0, 1)).map(lambda u: lo - 0.15 * span + 1.3 * span * u)


def in_workspace(m, margin=0.0):
    lo, hi = m.workspace
    span = hi - lo
    info = m.workspace_info

    def build(u):
        p = lo + margin * span + (1 - 2 * margin) * span * u
        if info["type"] == "cylinder":  # squeeze into the cylinder
            rad = np.hypot(p[0], p[1])
            lim = info["radius"] * (1 - margin)
            if rad > lim:
                p[:2] *= lim / rad
        return p

    return hnp.arrays(np.float64, 3, elements=st.floats(0, 1)).map(build)


# ---------------------------------------------------------------------------------------------
# the call count of one fuzz file (its last test)
# ---------------------------------------------------------------------------------------------


@pytest.fixture(autouse=True, scope="module")
def fuzz_calls_at_start(request):
    """CALLS["total"] when a fuzz file's first test runs (import this autouse fixture into the file)."""
    request.module.__dict__.setdefault("_FUZZ_START", CALLS["total"])


def check_call_count(request, minimum: int) -> None:
    """The calls the file made since its first test (fuzz_calls_at_start) are at least ``minimum``;
    skipped when only some of the file's tests were selected."""
    module = request.module
    mine = [item for item in request.session.items if getattr(item, "module", None) is module]
    expected = {name for name, obj in vars(module).items() if name.startswith("test_") and callable(obj)}
    if {getattr(item, "originalname", item.name) for item in mine} != expected:
        pytest.skip("the call count needs the whole file (a subset of its tests was selected)")
    made = CALLS["total"] - module._FUZZ_START
    assert made >= minimum, f"only {made} API calls were made"
    print(f"\n{made} API calls; outcomes per function so far:")
    for fn in sorted({k[0] for k in OUTCOMES}):
        print(f"  {fn:32s}", ", ".join(f"{what} {n}" for (f, what), n in sorted(OUTCOMES.items()) if f == fn))
