"""Property-based fuzzing of the public Python API (hypothesis).

Every call goes through ``api()``, which counts it and enforces the contract of the API: a call
either returns finite numbers (every output is checked) or raises ValueError / TypeError with a
non-empty message. Anything else (another exception type, a non-finite output) fails the test;
a crash of the interpreter or a hang fails the run (ctest's timeout); Monte Carlo n stays small.
``test_zz_call_count`` checks that the file made at least
10,000 such calls.

Invariants checked along the way: batch == loop (bit for bit) and shapes; linear Monte Carlo
samples scale exactly with the tolerances (same seed); the worst case bounds every sampled error
and every vertex of the tolerance box, is attained by the maximising error vector and lies under
the two cheap bounds; the three legs of the Orthoglide are interchangeable (diagonal, cyclic
permutation of the axes), as are the three towers of the linear Delta (rotation by 120 degrees);
the same seed gives the same Monte Carlo results for any thread count; the exact model agrees
with its linearisation for small errors.

Defects the fuzzing found (KD1-KD6) are logged in CHANGELOG.md; ``test_fixed_defect_*`` at the
end keep them fixed. The range caps below date from then and are kept to keep the run fast: n
stays small (KD1), ints within +-2**64 (KD2), magnitudes <= 1e100 (KD3, KD6), k_sigma >= 1e-3
(KD4); the checker exempts a NaN std for n_ok == 1 and NaN statistics for n_ok == 0 (KD5).
"""

from __future__ import annotations

import collections
import concurrent.futures
import dataclasses
import decimal
import fractions
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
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
MIN_CALLS = 10_000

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
        # Documented refusal: norms below the smallest histogram range (1e-250) lie in one bin,
        # which cannot order them (MonteCarloResult.quantile says so instead of guessing).
        assert "lies in one bin" in str(exc) and min(r.max) < 1e-240, (where, str(exc))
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
# 1. hostile poses through every pose method
# ---------------------------------------------------------------------------------------------


def call_every_pose_method(m, p):
    results = {}
    for name in POSE_WIDTHS:
        out = api(getattr(m, name), p)
        if ok(out):
            check_pose_shape(name, p, out)
        results[name] = out
    d = api(m.dvm, p)
    if ok(d):
        single = expected_single(p)
        for k, shape in DVM_SHAPES.items():
            got = getattr(d, k).shape
            assert got == (shape if single else (np.asarray(p).shape[0],) + shape), (k, got)
    results["dvm"] = d
    results["pose_error"] = api(m.pose_error, p, np.zeros(60))
    results["worst_case"] = api(m.worst_case, p, TOL)
    results["probability"] = api(m.probability, p, TOL)
    mc = api(m.monte_carlo, p, TOL, n=16, seed=1)
    if ok(mc) and not expected_single(p):
        assert isinstance(mc, list) and len(mc) == np.asarray(p).shape[0]
    results["monte_carlo"] = mc
    # a valid pose input fails everywhere or nowhere (modulo singularity checks): IK decides reach
    if not ok(results["inverse_kinematics"]):
        for name in ("mu", "linkage_sensitivity", "dvm", "worst_case", "probability"):
            assert not ok(results[name]), f"{name} accepted what inverse_kinematics rejected: {p!r}"
    return results


@settings(FUZZ, max_examples=450)
@given(m=machine_choice(), p=pose_like())
def test_hostile_poses(m, p):
    call_every_pose_method(m, p)


@settings(FUZZ, max_examples=120)
@given(m=machine_choice(), p=st.one_of(pose_like(width=3, scale=2000.0)))
def test_hostile_joint_inputs(m, p):
    # forward kinematics from hostile rho; and round trip when it succeeds
    out = api(m.forward_kinematics, p)
    if ok(out) and np.asarray(p).size:
        back = api(m.inverse_kinematics, out)
        if ok(back):
            fwd = api(m.forward_kinematics, back)
            assert ok(fwd)
            np.testing.assert_allclose(fwd, out, atol=1e-6 * (1 + np.abs(out).max()))


# ---------------------------------------------------------------------------------------------
# 2. batch == loop
# ---------------------------------------------------------------------------------------------


@settings(FUZZ, max_examples=150)
@given(data=st.data(), m=machine_choice(), n=st.integers(0, 6))
def test_batch_equals_loop(data, m, n):
    P = np.array([data.draw(near_workspace(m)) for _ in range(n)]).reshape(n, 3)
    E = data.draw(hnp.arrays(np.float64, (n, 60), elements=st.floats(-1e-3, 1e-3)))
    singles = {}
    for name in list(POSE_WIDTHS) + ["dvm", "worst_case", "probability", "pose_error"]:
        fn = getattr(m, name)
        if name in ("worst_case", "probability"):
            batch = api(fn, P, TOL)
            loop = [api(fn, p, TOL) for p in P]
        elif name == "pose_error":
            batch = api(fn, P, E)
            loop = [api(fn, p, e) for p, e in zip(P, E)]
        else:
            batch = api(fn, P)
            loop = [api(fn, p) for p in P]
        singles[name] = loop
        if not all(ok(x) for x in loop):
            assert not ok(batch), f"{name}: the batch succeeded although pose(s) failed alone"
            k = next(i for i, x in enumerate(loop) if not ok(x))
            if name != "pose_error":
                assert f"p[{k}]" in str(batch.exc) or str(loop[k].exc) in str(batch.exc), (name, batch.exc)
            continue
        assert ok(batch), f"{name}: batch failed ({batch.exc}) although every pose succeeded alone"
        if name in POSE_WIDTHS:
            assert batch.shape == (n,) + POSE_WIDTHS[name]
            assert np.array_equal(batch, np.array(loop).reshape(batch.shape)), name
        elif name == "dvm":
            for k in DVM_SHAPES:
                assert np.array_equal(
                    getattr(batch, k), np.array([getattr(x, k) for x in loop]).reshape((n,) + DVM_SHAPES[k])
                ), k
        elif name == "worst_case":
            for f in dataclasses.fields(batch):
                a = np.asarray(getattr(batch, f.name))
                b = np.array([getattr(x, f.name) for x in loop]).reshape(a.shape)
                assert np.array_equal(a, b), f.name
        elif name == "probability":
            assert np.array_equal(batch[0], [x[0] for x in loop]) and np.array_equal(batch[1], [x[1] for x in loop])
        else:
            assert np.array_equal(batch[0], np.array([x[0] for x in loop]).reshape(n, 3))
            assert np.array_equal(batch[1], np.array([x[1] for x in loop]).reshape(n, 3))
    # one error vector broadcast over the batch
    if n and all(ok(x) for x in singles["inverse_kinematics"]):
        b = api(m.pose_error, P, E[0])
        loop = [api(m.pose_error, p, E[0]) for p in P]
        if ok(b) and all(ok(x) for x in loop):
            assert np.array_equal(b[0], np.array([x[0] for x in loop]))
    # a batch of Monte Carlo poses gives the results of the single calls
    if 0 < n <= 3 and all(ok(x) for x in singles["worst_case"]):
        rs = api(m.monte_carlo, P, TOL, n=64, seed=3)
        for p, r in zip(P, rs):
            r1 = api(m.monte_carlo, p, TOL, n=64, seed=3)
            assert r.mean == r1.mean and r.std == r1.std and r.p_position == r1.p_position


# ---------------------------------------------------------------------------------------------
# 3. the exact model: hostile errors, and agreement with the linearisation
# ---------------------------------------------------------------------------------------------


@pytest.mark.filterwarnings("ignore:.*angles are in radians:UserWarning")
@settings(FUZZ, max_examples=250)
@given(data=st.data(), m=machine_choice())
def test_hostile_pose_errors(data, m):
    p = data.draw(in_workspace(m, margin=0.02))
    errors = data.draw(
        st.one_of(
            hnp.arrays(np.float64, 60, elements=st.floats(-1e-3, 1e-3)),
            hnp.arrays(np.float64, 60, elements=st.one_of(st.floats(-10, 10), any_float)),
            hnp.arrays(
                np.float64,
                st.sampled_from([(59,), (61,), (0,), (1, 60), (2, 60), (0, 60), (60, 1), ()]),
                elements=st.floats(-1e-3, 1e-3),
            ),
            pose_like(width=60, scale=1e-3),
        )
    )
    out = api(m.pose_error, p, errors)
    if not ok(out):
        return
    e = np.asarray(errors)  # the API accepted it, so it converts
    if e.dtype.kind == "f" and e.shape == (60,) and np.all(np.abs(e) <= 1e-3):
        # first order: dp = J_raw e + O(|e|^2)
        J = api(m.raw_jacobian, p)
        if ok(J):
            lin = J @ e
            scale = np.abs(J).max() + 1
            err = np.abs(np.concatenate(out) - lin).max()
            # (observed: err < 10 scale^2 max|e|^2 over the workspaces). Newton stops at residuals of
            # 1e-12 mm, which move the pose by up to |J| times that: the floor is 1e-12 scale.
            assert err <= 100 * scale**2 * np.abs(e).max() ** 2 + 1e-12 * scale, (err, np.abs(e).max())


# ---------------------------------------------------------------------------------------------
# 4. hostile dimensions
# ---------------------------------------------------------------------------------------------

DIMS_VALID = {
    "orthoglide": {
        "L": st.floats(150.0, 800.0),
        "d": st.floats(1.0, 200.0),
        "r": st.floats(1.0, 100.0),
        "a": st.one_of(st.none(), st.floats(300.0, 2000.0)),
    },
    "linear_delta": {
        "L": st.floats(150.0, 600.0),
        "R_a": st.floats(50.0, 300.0),
        "r_e": st.floats(1.0, 100.0),
        "d": st.floats(1.0, 100.0),
    },
}
hostile_dim = st.one_of(
    special_floats,
    st.floats(-1e3, 1e3),
    st.floats(1e-300, 1e-3),
    st.floats(1e3, HUGE),
    st.integers(-3, 3),
    st.booleans(),
    st.none(),
    st.text(max_size=3),
    st.complex_numbers(max_magnitude=1),
    st.just([300.0]),
    st.just(np.float32(300.0)),
    st.just(np.array(300.0)),
    st.just(fractions.Fraction(600, 2)),
    st.just(decimal.Decimal("300")),
)


@st.composite
def dims_strategy(draw):
    """(class or machine name, dimensions, unknown keys): valid dimensions but at most two hostile ones."""
    name = draw(st.sampled_from(["orthoglide", "linear_delta"]))
    valid = DIMS_VALID[name]
    dims = {k: draw(valid[k]) for k in valid if draw(st.booleans())}
    for k in draw(st.lists(st.sampled_from(sorted(valid)), max_size=2, unique=True)):
        dims[k] = draw(hostile_dim)
    extra = draw(st.sampled_from([{}, {}, {}, {}, {"q": 1.0}, {"e": 2.0}, {"dims": 1.0}]))
    how = draw(st.sampled_from(["class", "class", "name", "bad name"]))
    if how == "class":
        cls = pkmsens.Orthoglide if name == "orthoglide" else pkmsens.LinearDelta
    elif how == "name":
        cls = name
    else:
        cls = draw(st.sampled_from(["nope", "", "Orthoglide", "linear-delta", "orthoglide "]))
    return cls, dims, extra


@settings(FUZZ, max_examples=220)
@given(spec=dims_strategy(), data=st.data())
def test_hostile_dimensions(spec, data):
    cls, dims, extra = spec
    kwargs = {**dims, **extra}
    if isinstance(cls, str):
        m = api(pkmsens.machine, cls, **kwargs)
    else:
        m = api(cls, **kwargs)
    if not ok(m):
        return
    assert not extra, "an unknown dimension was accepted"
    for key, val in dims.items():
        if val is not None:
            assert m.dimensions[key] == float(val)
    points = list(m.points.values())
    points.append(data.draw(near_workspace(m)))
    for p in points:
        res = {}
        for name in (
            "inverse_kinematics",
            "mu",
            "nu",
            "nu_small_angle",
            "linkage_sensitivity",
            "velocity_transmission_factors",
            "raw_jacobian",
            "dvm",
        ):
            res[name] = api(getattr(m, name), p)
        res["pose_error"] = api(m.pose_error, p, np.full(60, 1e-5))
        res["worst_case"] = api(m.worst_case, p, TOL)
        res["probability"] = api(m.probability, p, TOL)
        res["monte_carlo"] = api(m.monte_carlo, p, TOL, n=8, seed=0)
        if ok(res["inverse_kinematics"]):
            fk = api(m.forward_kinematics, res["inverse_kinematics"])
            # FK(IK(p)) == p does not hold for every design (Orthoglide(L=150) at Q1: a second
            # assembly mode with w_i . u_i > 0 on every leg, see the report), but IK(FK(rho)) == rho does
            if ok(fk):
                back = api(m.inverse_kinematics, fk)
                assert ok(back), back.exc
                np.testing.assert_allclose(
                    back, res["inverse_kinematics"], atol=1e-6 * max(1.0, *m.dimensions.values())
                )


# ---------------------------------------------------------------------------------------------
# 5. hostile tolerances
# ---------------------------------------------------------------------------------------------


def values_strategy():
    lengths = st.sampled_from([(60,), (33,), (0,), (1,), (32,), (34,), (59,), (61,), (60, 1), (2, 60), ()])
    return st.one_of(
        st.none(),
        st.none(),
        hnp.arrays(np.float64, st.sampled_from([(60,), (33,)]), elements=st.floats(0.0, 0.1)),
        hnp.arrays(np.float64, lengths, elements=st.one_of(st.floats(-0.1, 0.1), any_float)),
        hnp.arrays(np.float64, st.sampled_from([(60,), (33,)]), elements=st.floats(0.0, HUGE)),
        st.sampled_from(REAL_DTYPES).flatmap(lambda dt: bounded_array(dt, st.sampled_from([(60,), (33,)]))),
        st.just([0.05] * 60),
        st.just(np.zeros(60, dtype=bool)),
        st.just("0.05"),
        st.just(np.zeros(60, dtype=object)),
        st.just(np.array([None] * 60)),
        st.just(0.05),
    )


def tolerance_kwargs():
    return st.fixed_dictionaries(
        {},
        optional={
            "length": hostile_real(),
            "angle": hostile_real(st.floats(0.0, 0.01)),
            "distribution": st.sampled_from(["normal", "uniform", "truncnormal", "Normal", "gauss", "", None, 1]),
            "k_sigma": st.one_of(
                st.floats(1e-3, 1e3),
                st.sampled_from([3.0, 0.0, -1.0, math.nan, math.inf, 1e100]),
                st.booleans(),
                st.none(),
                st.text(max_size=2),
                st.integers(-2, 6),
            ),  # KD4: >= 1e-3
            "parameters": st.sampled_from(["raw", "paper", "raw", "paper", "Raw", "foo", None, 3]),
            "values": values_strategy(),
        },
    )


@pytest.mark.filterwarnings("ignore:.*angles are in radians:UserWarning")
@pytest.mark.filterwarnings("ignore:.*exact-model samples failed:UserWarning")
@settings(FUZZ, max_examples=500)
@given(
    kw=tolerance_kwargs(),
    m=machine_choice(),
    which=st.sampled_from(["Q", "O", "rand"]),
    data=st.data(),
    model=st.sampled_from(["linear", "exact"]),
)
def test_hostile_tolerances(kw, m, which, data, model):
    tol = api(pkmsens.Tolerances, **kw)
    if not ok(tol):
        return
    count = 60 if kw.get("parameters", "raw") == "raw" else 33
    assert tol.values.shape == (count,)
    p = list(m.points.values())[-1] if which == "Q" else (m.O if which == "O" else data.draw(in_workspace(m, 0.02)))
    wc = api(m.worst_case, p, tol)
    pr = api(m.probability, p, tol)
    if ok(pr):
        assert tol.distribution == "normal" and all(0 <= x <= 1 for x in pr)
    else:
        assert tol.distribution != "normal" or any(w in str(pr.exc) for w in ("cov", "singular", "unreachable")), pr.exc
    mc = api(m.monte_carlo, p, tol, n=24, seed=5, model=model, keep_samples=True)
    if ok(mc) and model == "linear" and ok(wc) and tol.distribution != "normal":
        s = mc.samples
        assert np.linalg.norm(s[:, :3], axis=1).max() <= wc.position * (1 + 1e-9) + 1e-300
        assert np.linalg.norm(s[:, 3:], axis=1).max() <= wc.orientation * (1 + 1e-9) + 1e-300


# ---------------------------------------------------------------------------------------------
# 6. hostile Monte Carlo options, thresholds, quantiles
# ---------------------------------------------------------------------------------------------

MC_VALID = {
    "n": st.one_of(st.integers(1, 300), st.integers(1, 3)),
    "seed": st.integers(0, 2**64 - 1),
    "threads": st.integers(0, 4),
    "model": st.sampled_from(["linear", "exact"]),
    "position": st.one_of(st.none(), st.floats(0.0, 2.0)),
    "orientation": st.one_of(st.none(), st.floats(0.0, 0.02)),
    "bins": st.integers(1, 400),
    "keep_samples": st.booleans(),
    "gaussian_shortcut": st.booleans(),
    "histogram_range": st.one_of(st.none(), st.tuples(st.floats(1e-4, 5.0), st.floats(1e-6, 0.05))),
}
MC_HOSTILE = {
    # KD1: n never in [2**64 - 8191, 2**64); the default n = 10**6 is too slow to fuzz
    "n": st.one_of(
        st.sampled_from([0, -1, -(2**70), 2**64, 2**70]),
        st.just(1.0),
        st.just(True),
        st.just("10"),
        st.none(),
        st.just(np.int64(7)),
        st.just(np.uint8(5)),
    ),
    "seed": st.one_of(
        st.sampled_from([-1, 2**64, 2**100]), st.just(1.5), st.just(False), st.none(), st.just(np.uint64(2**63))
    ),
    "threads": st.one_of(st.sampled_from([-1, 64, 2**31 - 1, 2**31, 2**40]), st.just(1.0), st.none(), st.just(True)),
    "model": st.sampled_from(["Linear", "", None, "exact ", 0]),
    "position": hostile_real(st.floats(0.0, 2.0)),
    "orientation": hostile_real(st.floats(0.0, 0.02)),
    "bins": st.one_of(st.sampled_from([0, -5, 10**6, 10**6 + 1, 2**40]), st.just(2.0), st.none()),
    "keep_samples": st.sampled_from([None, "yes", 0, 1.0]),
    "gaussian_shortcut": st.sampled_from([None, "no", 0]),
    "histogram_range": st.one_of(
        st.tuples(hostile_real(st.floats(1e-4, 5.0)), hostile_real(st.floats(1e-6, 0.05))),
        st.lists(st.floats(0.01, 1.0), max_size=3),
        st.just(np.array([0.5, 0.01])),
        st.just("1,1"),
        st.just(1.0),
    ),
}


@st.composite
def mc_kwargs(draw):
    """Valid options for every key but at most two, which get hostile values (n always given)."""
    keys = [k for k in MC_VALID if k == "n" or draw(st.booleans())]
    kw = {k: draw(MC_VALID[k]) for k in keys}
    for k in draw(st.lists(st.sampled_from(sorted(MC_HOSTILE)), max_size=2, unique=True)):
        kw[k] = draw(MC_HOSTILE[k])
    return kw


@settings(FUZZ, max_examples=400)
@given(
    kw=mc_kwargs(),
    m=machine_choice(),
    tol=st.sampled_from(TOLS),
    q=st.one_of(
        st.floats(0, 1),
        hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=2, max_side=3), elements=st.floats(0, 1)),
        any_float,
        st.none(),
        st.text(max_size=2),
        st.booleans(),
        st.lists(st.floats(-1, 2), max_size=3),
    ),
)
def test_hostile_monte_carlo_options(kw, m, tol, q):
    p = list(m.points.values())[-1]
    r = api(m.monte_carlo, p, tol, **kw)
    if not ok(r):
        return
    n = kw["n"]
    assert r.n == n
    hr = kw.get("histogram_range")
    if hr is not None:  # the histograms span exactly [0, range]
        assert r.histogram_position[0][-1] == float(hr[0]) and r.histogram_orientation[0][-1] == float(hr[1])
    if kw.get("keep_samples"):
        assert r.samples.shape == (n, 6)
    else:
        with pytest.raises(ValueError, match="keep_samples"):
            r.samples
    if r.n_ok >= 1:
        out = api(r.quantile, q)
        if ok(out):
            qa = np.asarray(q, dtype=float)
            assert np.shape(out[0]) == qa.shape and np.shape(out[1]) == qa.shape


# ---------------------------------------------------------------------------------------------
# 7. linearity of the linear model in the tolerances (same seed)
# ---------------------------------------------------------------------------------------------


@pytest.mark.filterwarnings("ignore:.*angles are in radians:UserWarning")
@pytest.mark.filterwarnings("ignore:.*exact-model samples failed:UserWarning")
@settings(FUZZ, max_examples=120)
@given(
    data=st.data(),
    m=machine_choice(),
    dist=st.sampled_from(["normal", "uniform", "truncnormal"]),
    parameters=st.sampled_from(["raw", "paper"]),
    seed=st.integers(0, 2**64 - 1),
    factor=st.sampled_from([2.0, 0.5, 4.0, 0.25]),
    k_sigma=st.sampled_from([3.0, 2.0, 1.5, 6.0]),
    threads=st.integers(0, 3),
)
def test_linear_samples_scale_with_tolerances(data, m, dist, parameters, seed, factor, k_sigma, threads):
    count = 60 if parameters == "raw" else 33
    # no subnormal tolerances: there, scaling by a power of two is not exact
    values = data.draw(hnp.arrays(np.float64, count, elements=st.one_of(st.floats(1e-9, 0.2), st.just(0.0))))
    p = data.draw(in_workspace(m, 0.02))
    kw = dict(n=200, seed=seed, keep_samples=True, gaussian_shortcut=False, threads=threads)
    t1 = api(pkmsens.Tolerances, values=values, distribution=dist, parameters=parameters, k_sigma=k_sigma)
    t2 = api(pkmsens.Tolerances, values=factor * values, distribution=dist, parameters=parameters, k_sigma=k_sigma)
    r1 = api(m.monte_carlo, p, t1, **kw)
    r2 = api(m.monte_carlo, p, t2, **kw)
    assume(ok(r1))  # a singular pose raises for both
    assert ok(r2)
    # a power of two scales every floating-point operation exactly: bit-identical samples
    assert np.array_equal(factor * r1.samples, r2.samples)
    # any factor: equal to round-off
    c = data.draw(st.floats(0.1, 10.0))
    r3 = api(
        m.monte_carlo,
        p,
        api(pkmsens.Tolerances, values=c * values, distribution=dist, parameters=parameters, k_sigma=k_sigma),
        **kw,
    )
    ref = c * r1.samples
    atol = 1e-13 * np.abs(ref).max(axis=0)  # per output (mm, rad): sums of 60 terms cancel
    assert np.all(np.abs(r3.samples - ref) <= 1e-12 * np.abs(ref) + atol)
    # the norms' statistics follow
    assert math.isclose(r2.mean[0], factor * r1.mean[0], rel_tol=1e-12, abs_tol=1e-300)
    assert math.isclose(r2.max[1], factor * r1.max[1], rel_tol=1e-12, abs_tol=1e-300)


# ---------------------------------------------------------------------------------------------
# 8. the worst case bounds every sample and every vertex
# ---------------------------------------------------------------------------------------------


@settings(FUZZ, max_examples=120)
@given(
    data=st.data(),
    m=machine_choice(),
    dist=st.sampled_from(["uniform", "truncnormal"]),
    parameters=st.sampled_from(["raw", "paper"]),
    seed=st.integers(0, 2**32),
)
def test_worst_case_bounds_every_sample(data, m, dist, parameters, seed):
    count = 60 if parameters == "raw" else 33
    values = data.draw(hnp.arrays(np.float64, count, elements=st.one_of(st.floats(0.0, 0.1), st.just(0.0))))
    p = data.draw(in_workspace(m, 0.02))
    tol = api(pkmsens.Tolerances, values=values, distribution=dist, parameters=parameters)
    wc = api(m.worst_case, p, tol)
    assume(ok(wc))
    r = api(m.monte_carlo, p, tol, n=400, seed=seed, keep_samples=True)
    s = r.samples
    slack = 1 + 1e-9
    assert np.linalg.norm(s[:, :3], axis=1).max() <= wc.position * slack + 1e-300
    assert np.linalg.norm(s[:, 3:], axis=1).max() <= wc.orientation * slack + 1e-300
    # the maximising error vectors are in the box and attain the maximum
    d = api(m.dvm, p)
    Jp, Jo = (d.J_raw, d.J_theta_raw) if parameters == "raw" else (d.J, _paper_theta_map(d.J_theta))
    for e, J, val in ((wc.position_errors, Jp, wc.position), (wc.orientation_errors, Jo, wc.orientation)):
        assert np.all(np.abs(e) <= values * slack)
        assert math.isclose(np.linalg.norm(J @ e), val, rel_tol=1e-9, abs_tol=1e-15)
    # every vertex of the box, sampled by direction
    G = data.draw(hnp.arrays(np.float64, (3, 3), elements=st.floats(-1, 1)))
    for g in G:
        for J, val in ((Jp, wc.position), (Jo, wc.orientation)):
            vertex = values * np.where(J.T @ g >= 0, 1.0, -1.0)
            assert np.linalg.norm(J @ vertex) <= val * slack + 1e-300


@pytest.mark.filterwarnings("ignore:.*angles are in radians:UserWarning")
@pytest.mark.filterwarnings("ignore:.*exact-model samples failed:UserWarning")
@settings(FUZZ, max_examples=100)
@given(data=st.data(), m=machine_choice(), parameters=st.sampled_from(["raw", "paper"]), exponent=st.integers(-900, 20))
def test_worst_case_is_homogeneous(data, m, parameters, exponent):
    """wc(c t) = c wc(t), from the cap of 1e6 down to the smallest floats (no underflow to 0)."""
    count = 60 if parameters == "raw" else 33
    values = data.draw(hnp.arrays(np.float64, count, elements=st.one_of(st.floats(1e-6, 0.1), st.just(0.0))))
    assume(values.max() > 0)
    p = data.draw(in_workspace(m, 0.02))
    c = 2.0**exponent
    w1 = api(m.worst_case, p, api(pkmsens.Tolerances, values=values, parameters=parameters))
    assume(ok(w1))
    big = values * c
    # Tolerances are capped at 1e6 (mm or rad); below that, any scale down to 1e-290.
    assume(np.all(np.isfinite(big)) and big.max() <= 1e6 and big[values > 0].min() > 1e-290)
    w2 = api(m.worst_case, p, api(pkmsens.Tolerances, values=big, parameters=parameters))
    assert ok(w2)
    for a, b in ((w1.position, w2.position), (w1.orientation, w2.orientation)):
        assert math.isclose(b, c * a, rel_tol=1e-9, abs_tol=0.0) or (a == 0 and b == 0), (a, b, c)
    np.testing.assert_allclose(w2.position_bounds, c * w1.position_bounds, rtol=1e-9)


def _paper_theta_map(J_theta):
    """J_theta (3, 18) on ORIENTATION_PARAMETERS, spread onto the 33 POSITION_PARAMETERS."""
    J = np.zeros(J_theta.shape[:-1] + (33,))
    pos = list(pkmsens.POSITION_PARAMETERS)
    for k, label in enumerate(pkmsens.ORIENTATION_PARAMETERS):
        J[..., pos.index(label)] = J_theta[..., k]
    return J


# ---------------------------------------------------------------------------------------------
# 9. symmetry between the legs
# ---------------------------------------------------------------------------------------------


def _flipped_legs(m):
    """Legs whose frame is the image of R_1 under the cyclic symmetry x -> y -> z, turned by 180
    degrees about the guide (R_i = S^i R_1 diag(1, -1, -1))."""
    S = np.array([[0.0, 0, 1], [1, 0, 0], [0, 1, 0]])
    R = m.leg_frames
    out = []
    for i in (1, 2):
        image = np.linalg.matrix_power(S, i) @ R[0]
        if np.allclose(R[i], image @ np.diag([1.0, -1, -1])):
            out.append(i)
        else:
            assert np.allclose(R[i], image), f"leg {i + 1} is not a symmetric image of leg 1"
    return out


FLIPPED_LEGS = _flipped_legs(OG)


def per_leg_norms(M, per_leg):
    return np.linalg.norm(M.reshape(M.shape[0], 3, per_leg), axis=0)  # (3 legs, per_leg)


@settings(FUZZ, max_examples=150)
@given(
    t=st.floats(-73.21, 126.79),
    data=st.data(),
    dims=st.fixed_dictionaries(
        {},
        optional={
            "L": st.floats(290.0, 400.0),
            "d": st.floats(20.0, 120.0),
            "r": st.floats(5.0, 60.0),
            "a": st.floats(420.0, 800.0),
        },
    ),
)
def test_orthoglide_legs_are_symmetric(t, data, dims):
    m = api(pkmsens.Orthoglide, **dims)
    p = np.array([t, t, t])
    rho = api(m.inverse_kinematics, p)
    assume(ok(rho))
    assert np.ptp(rho) <= 1e-12 * (1 + np.abs(rho).max())
    C = api(m.linkage_sensitivity, p)
    d = api(m.dvm, p)
    assume(ok(C) and ok(d))
    for M, per_leg in ((C, 6), (d.J, 11), (d.J_theta, 6), (d.J_raw, 20), (d.J_theta_raw, 20), (d.J_pp, 7)):
        norms = per_leg_norms(M, per_leg)
        if per_leg == 20:
            # R_2 is the cyclic image of R_1 turned by 180 degrees about its guide (docs/math.md#machine-model): its bar
            # j = 1 is where the image of bar 2 of leg 1 is, so dL1 and dL2 swap on that leg
            for leg in FLIPPED_LEGS:
                norms[leg, [11, 12]] = norms[leg, [12, 11]]
        np.testing.assert_allclose(norms[1], norms[0], rtol=1e-9, atol=1e-12 * (1 + norms.max()))
        np.testing.assert_allclose(norms[2], norms[0], rtol=1e-9, atol=1e-12 * (1 + norms.max()))
    # the three velocity transmission factors on the diagonal: two equal ones
    vtf = api(m.velocity_transmission_factors, p)
    assert min(abs(vtf[0] - vtf[1]), abs(vtf[1] - vtf[2])) <= 1e-9 * vtf[0]
    # off the diagonal: a cyclic permutation of the axes permutes the legs
    q = data.draw(in_workspace(m, 0.0))
    qc = q[[2, 0, 1]]
    tol = data.draw(st.sampled_from(TOLS[:3]))
    for name in ("mu", "nu", "nu_small_angle", "velocity_transmission_factors"):
        a, b = api(getattr(m, name), q), api(getattr(m, name), qc)
        if ok(a):
            np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-12 * (1 + np.abs(a).max()))
    a, b = api(m.worst_case, q, tol), api(m.worst_case, qc, tol)
    if ok(a):
        assert math.isclose(a.position, b.position, rel_tol=1e-9) and math.isclose(
            a.orientation, b.orientation, rel_tol=1e-9
        )
    if tol.distribution == "normal":
        a, b = api(m.probability, q, tol), api(m.probability, qc, tol)
        if ok(a):
            np.testing.assert_allclose(b, a, atol=1e-7)


@settings(FUZZ, max_examples=100)
@given(data=st.data(), m=st.sampled_from([LD, LD2]), turns=st.integers(1, 2))
def test_linear_delta_towers_are_symmetric(data, m, turns):
    q = data.draw(in_workspace(m, 0.0))
    c, s = math.cos(2 * math.pi * turns / 3), math.sin(2 * math.pi * turns / 3)
    qr = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ q
    for name in ("mu", "nu_small_angle", "velocity_transmission_factors"):  # nu is frame-dependent
        a, b = api(getattr(m, name), q), api(getattr(m, name), qr)
        if ok(a):
            np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-9 * (1 + np.abs(a).max()))
    a, b = api(m.worst_case, q, TOL), api(m.worst_case, qr, TOL)
    if ok(a):
        assert math.isclose(a.position, b.position, rel_tol=1e-9)
    # on the axis the three towers see the same joint value and the same sensitivities
    axis = np.array([0.0, 0.0, q[2]])
    rho, d = api(m.inverse_kinematics, axis), api(m.dvm, axis)
    if ok(rho) and ok(d):
        assert np.ptp(rho) <= 1e-9 * (1 + np.abs(rho).max())
        norms = per_leg_norms(d.J, 11)
        np.testing.assert_allclose(norms[1:], norms[[0, 0]], rtol=1e-9, atol=1e-12 * (1 + norms.max()))


# ---------------------------------------------------------------------------------------------
# 10. reproducibility across thread counts, and concurrent callers
# ---------------------------------------------------------------------------------------------


@settings(FUZZ, max_examples=40)
@given(
    m=machine_choice(),
    tol=st.sampled_from(TOLS),
    seed=st.integers(0, 2**64 - 1),
    threads=st.integers(2, 5),
    model=st.sampled_from(["linear", "exact"]),
    n=st.integers(8193, 20000),
    shortcut=st.booleans(),
)
def test_same_seed_any_thread_count(m, tol, seed, threads, model, n, shortcut):
    assume(not (model == "exact" and tol.parameters == "paper"))
    p = list(m.points.values())[-1]
    kw = dict(n=n, seed=seed, model=model, gaussian_shortcut=shortcut, keep_samples=True)
    r1 = api(m.monte_carlo, p, tol, threads=1, **kw)
    r2 = api(m.monte_carlo, p, tol, threads=threads, **kw)
    assert r1.mean == r2.mean and r1.std == r2.std and r1.p_position == r2.p_position
    assert np.array_equal(r1.samples, r2.samples, equal_nan=True)
    assert np.array_equal(r1.histogram_position[1], r2.histogram_position[1])


def test_concurrent_callers_get_the_sequential_results():
    rng = np.random.default_rng(2024)
    lo, hi = OG.workspace
    batches = [rng.uniform(lo, hi, size=(50, 3)) for _ in range(8)]
    expected = [(api(OG.mu, P), api(OG.dvm, P).J_raw, api(OG.worst_case, P, TOL).position) for P in batches]

    def work(P):
        return api(OG.mu, P), api(OG.dvm, P).J_raw, api(OG.worst_case, P, TOL).position

    with concurrent.futures.ThreadPoolExecutor(4) as pool:
        got = list(pool.map(work, batches * 3))
    for k, g in enumerate(got):
        for a, b in zip(g, expected[k % len(batches)]):
            assert np.array_equal(a, b)


# ---------------------------------------------------------------------------------------------
# 11. empty batches: what the API does today (consistent empty results, no garbage)
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("m", [OG, LD], ids=["orthoglide", "linear_delta"])
def test_empty_batches(m):
    E = np.zeros((0, 3))
    for name, tail in POSE_WIDTHS.items():
        out = api(getattr(m, name), E)
        assert out.shape == (0,) + tail and out.dtype == np.float64
    d = api(m.dvm, E)
    for k, shape in DVM_SHAPES.items():
        assert getattr(d, k).shape == (0,) + shape
    for errors in (np.zeros(60), np.zeros((0, 60))):
        dp, th = api(m.pose_error, E, errors)
        assert dp.shape == th.shape == (0, 3)
    assert not ok(api(m.pose_error, E, np.zeros((2, 60))))
    wc = api(m.worst_case, E, TOL)
    assert wc.position.shape == wc.orientation.shape == (0,)
    assert wc.position_bounds.shape == (0, 2) and wc.position_errors.shape == (0, 60)
    pp, po = api(m.probability, E, TOL)
    assert pp.shape == po.shape == (0,)
    assert api(m.monte_carlo, E, TOL, n=10) == []


# ---------------------------------------------------------------------------------------------
# defects the fuzzing found, fixed since: kept as regression tests
# ---------------------------------------------------------------------------------------------


def _run(code):
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=120)


def test_fixed_defect_huge_n_segfaults():
    res = _run("""
        import pkmsens
        m = pkmsens.Orthoglide()
        try:
            m.monte_carlo(m.Q2, pkmsens.Tolerances(), n=2**64 - 1)
        except (ValueError, TypeError, MemoryError) as exc:
            print("raised", type(exc).__name__)
        """)
    assert res.returncode == 0 and "raised" in res.stdout, (res.returncode, res.stderr[-500:])


@pytest.mark.parametrize(
    "call",
    [
        lambda: OG.mu([10**400, 0, 0]),
        lambda: pkmsens.Orthoglide(L=10**400),
        lambda: pkmsens.Tolerances(length=10**400),
        lambda: OG.probability(OG.O, TOL, position=10**400),
        lambda: OG.pose_error(OG.O, [10**400] + [0] * 59),
    ],
    ids=["pose", "dimension", "tolerance", "threshold", "errors"],
)
def test_fixed_defect_big_int_overflow(call):
    with pytest.raises((ValueError, TypeError)):
        call()


@pytest.mark.parametrize(
    "call",
    [
        lambda: pkmsens.Orthoglide(a=1e200).mu(OG.Q2),
        lambda: pkmsens.Orthoglide(r=1e200).mu(OG.Q2),
    ],
    ids=["mu-a", "mu-r"],
)
def test_fixed_defect_huge_magnitudes_give_inf(call):
    try:
        out = call()
    except ValueError:
        return
    assert np.all(np.isfinite(out))


def test_fixed_defect_tiny_k_sigma():
    try:
        tol = pkmsens.Tolerances(k_sigma=1e-310)
    except ValueError:
        return
    assert np.all(np.isfinite(tol.sigma))


def test_fixed_defect_std_nan_for_one_sample():
    r = OG.monte_carlo(OG.Q2, TOL, n=1)
    assert np.all(np.isfinite(r.std))


@pytest.mark.filterwarnings("ignore:.*angles are in radians:UserWarning")
@pytest.mark.filterwarnings("ignore:.*exact-model samples failed:UserWarning")
def test_fixed_defect_all_failed():
    try:
        r = OG.monte_carlo(OG.Q2, pkmsens.Tolerances(length=1000.0, angle=3.0), n=5, model="exact")
    except ValueError:
        return
    assert r.n_ok == 0 and np.all(np.isfinite(r.mean + r.std + (r.p_position,)))


@pytest.mark.parametrize("dist", ["uniform", "truncnormal"])
def test_fixed_defect_linear_mc_overflow(dist):
    try:
        r = OG.monte_carlo(OG.Q2, pkmsens.Tolerances(length=1e200, distribution=dist), n=10)
    except ValueError:
        return
    assert r.n_failed == 0 and np.all(np.isfinite(r.mean))


# ---------------------------------------------------------------------------------------------
# the call count (runs last in file order)
# ---------------------------------------------------------------------------------------------


def test_zz_call_count(request):
    mine = [item for item in request.session.items if getattr(item, "module", None) is request.module]
    expected = {name for name, obj in globals().items() if name.startswith("test_") and callable(obj)}
    if {getattr(item, "originalname", item.name) for item in mine} != expected:
        pytest.skip("the call count needs the whole file (a subset of its tests was selected)")
    assert CALLS["total"] >= MIN_CALLS, f"only {CALLS['total']} API calls were made"
    print(f"\n{CALLS['total']} API calls; outcomes per function:")
    for fn in sorted({k[0] for k in OUTCOMES}):
        print(f"  {fn:32s}", ", ".join(f"{what} {n}" for (f, what), n in sorted(OUTCOMES.items()) if f == fn))
