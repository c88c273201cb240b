"""Property-based fuzzing of the tolerance API (hypothesis; the shared layer is fuzz_api.py):
hostile tolerances and Monte Carlo options, thresholds and quantiles; linear Monte Carlo samples
scale exactly with the tolerances (same seed); the worst case bounds every sampled error and every
vertex of the tolerance box, is attained by the maximising error vector and lies under the two
cheap bounds; the same seed gives the same Monte Carlo results for any thread count; and the
defects the fuzzing found (KD1-KD6), kept fixed.
"""

from __future__ import annotations

import concurrent.futures
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from fuzz_api import (
    FUZZ,
    HUGE,
    OG,
    REAL_DTYPES,
    TOL,
    TOLS,
    any_float,
    api,
    bounded_array,
    check_call_count,
    fuzz_calls_at_start,  # noqa: F401  (an autouse fixture: the call count's start)
    hostile_real,
    in_workspace,
    machine_choice,
    ok,
)
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import pkmsens

MIN_CALLS = 3_500  # about 80 % of what the file makes (4,614 when written)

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
    check_call_count(request, MIN_CALLS)
