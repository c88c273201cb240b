"""Split Monte Carlo runs (first_sample) merge to the statistics of one run, bit for bit;
results are plain data (pickle, to_dict); threads=0 follows the affinity mask and
PKMSENS_NUM_THREADS. mean and std are checked against exact rational arithmetic on the kept
samples (an independent computation, not the code's own output)."""

from __future__ import annotations

import math
import os
import pickle
import subprocess
import sys
from fractions import Fraction

import numpy as np
import pytest

import pkmsens
from pkmsens._mc_result import MonteCarloResult

STATS = (
    "n",
    "n_ok",
    "n_failed",
    "mean",
    "std",
    "max",
    "p_position",
    "p_orientation",
    "se_position",
    "se_orientation",
    "overflow",
)


@pytest.fixture(scope="module")
def m():
    return pkmsens.Orthoglide()


def same_stats(a: MonteCarloResult, b: MonteCarloResult):
    for k in STATS:
        x, y = getattr(a, k), getattr(b, k)
        assert np.array_equal(np.asarray(x, float), np.asarray(y, float), equal_nan=True), (k, x, y)
    assert np.array_equal(a.failed_indices, b.failed_indices)
    assert a.position_data == b.position_data and a.orientation_data == b.orientation_data
    for h in ("histogram_position", "histogram_orientation"):
        for u, v in zip(getattr(a, h), getattr(b, h)):
            assert np.array_equal(u, v)
    qs = [0.0, 0.01, 0.5, 0.9, 0.999, 1.0]
    assert np.array_equal(np.array(a.quantile(qs)), np.array(b.quantile(qs)))


@pytest.mark.parametrize(
    "kw",
    [
        dict(),
        dict(gaussian_shortcut=False),
        dict(model="exact"),
        dict(distribution="uniform"),
        dict(distribution="truncnormal"),
    ],
)
def test_split_anywhere_any_order_is_bit_identical(m, kw):
    kw = dict(kw)
    tol = pkmsens.Tolerances(distribution=kw.pop("distribution", "normal"))
    n = 30_000 if kw.get("model") != "exact" else 6_000
    whole = m.monte_carlo(m.Q2, tol, n=n, seed=11, threads=2, **kw)
    rng = np.random.default_rng(1)
    cuts = np.sort(rng.choice(np.arange(1, n), size=4, replace=False))  # cuts anywhere, not at chunk edges
    bounds = [0, *cuts.tolist(), n]
    parts = [
        m.monte_carlo(m.Q2, tol, n=b - a, seed=11, threads=1 + (i % 2), first_sample=a, **kw)
        for i, (a, b) in enumerate(zip(bounds[:-1], bounds[1:]))
    ]
    order = rng.permutation(len(parts))
    merged = MonteCarloResult.merge(*[parts[i] for i in order])
    same_stats(merged, whole)
    # nested merges in another order
    nested = MonteCarloResult.merge(
        MonteCarloResult.merge(parts[4], parts[0]), MonteCarloResult.merge(parts[2], parts[1], parts[3])
    )
    same_stats(nested, whole)
    assert merged.sample_ranges == ((0, n),) and merged.first_sample == 0


def test_mean_and_std_are_correctly_rounded_from_the_samples(m):
    r = m.monte_carlo(m.Q2, pkmsens.Tolerances(), n=3000, seed=5, keep_samples=True, first_sample=12345)
    s = r.samples
    for cols, mean, std in ((slice(0, 3), r.mean[0], r.std[0]), (slice(3, 6), r.mean[1], r.std[1])):
        norms = np.sqrt(np.sum(s[:, cols] ** 2, axis=1))  # the engine's order of operations
        exact = [Fraction(float(x)) for x in norms]
        n = len(exact)
        mu = sum(exact) / n
        var = (sum(Fraction(float(x) * float(x)) for x in norms) - sum(exact) ** 2 / n) / (n - 1)
        assert mean == float(mu)
        assert std == math.sqrt(float(var))
        assert std == pytest.approx(np.std(norms, ddof=1), rel=1e-12)


def test_first_sample_selects_the_stream(m):
    tol = pkmsens.Tolerances()
    a = m.monte_carlo(m.Q2, tol, n=100, seed=3, keep_samples=True)
    b = m.monte_carlo(m.Q2, tol, n=40, seed=3, keep_samples=True, first_sample=60)
    assert np.array_equal(a.samples[60:], b.samples)
    merged = MonteCarloResult.merge(m.monte_carlo(m.Q2, tol, n=60, seed=3, keep_samples=True), b)
    assert np.array_equal(merged.samples, a.samples)


def test_merge_refuses_overlaps_and_different_analyses(m):
    tol = pkmsens.Tolerances()
    a = m.monte_carlo(m.Q2, tol, n=100, seed=3)
    with pytest.raises(ValueError, match="overlap"):
        MonteCarloResult.merge(a, m.monte_carlo(m.Q2, tol, n=100, seed=3, first_sample=50))
    with pytest.raises(ValueError, match="seed"):
        MonteCarloResult.merge(a, m.monte_carlo(m.Q2, tol, n=100, seed=4, first_sample=100))
    with pytest.raises(ValueError, match="pose"):
        MonteCarloResult.merge(a, m.monte_carlo(m.Q1, tol, n=100, seed=3, first_sample=100))
    with pytest.raises(ValueError, match="tolerances"):
        MonteCarloResult.merge(
            a,
            m.monte_carlo(
                m.Q2, pkmsens.Tolerances(length=0.02), n=100, seed=3, first_sample=100, histogram_range=a.ranges
            ),
        )
    with pytest.raises(TypeError):
        MonteCarloResult.merge(a, 3)
    with pytest.raises(ValueError, match="first_sample"):
        m.monte_carlo(m.Q2, tol, n=10, first_sample=-1)


def test_result_is_plain_data_that_pickles(m):
    r = m.monte_carlo(m.Q2, pkmsens.Tolerances(), n=2000, seed=1, keep_samples=True)
    r2 = pickle.loads(pickle.dumps(r))
    assert r2 == r and r2 is not r
    d = r.to_dict()
    assert set(d) >= {"model", "pose", "seed", "first_sample", "n", "position_data", "orientation_data"}
    assert isinstance(d["position_data"]["sum"], int)
    assert MonteCarloResult.from_dict(d) == r
    other = m.monte_carlo(m.Q2, pkmsens.Tolerances(), n=2000, seed=2)
    assert other != r


def _threads_in_child(env_extra, affinity):
    code = (
        "import os, pkmsens; os.sched_setaffinity(0, %r); m = pkmsens.Orthoglide();"
        "print(m.monte_carlo(m.Q2, pkmsens.Tolerances(), n=200000, seed=0).threads)" % (affinity,)
    )
    env = {k: v for k, v in os.environ.items() if k != "PKMSENS_NUM_THREADS"}
    env.update(env_extra)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    return out


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="needs sched_setaffinity (Linux)")
def test_threads_zero_follows_affinity_and_environment():
    cpus = sorted(os.sched_getaffinity(0))
    one = _threads_in_child({}, {cpus[0]})
    assert one.returncode == 0 and one.stdout.strip() == "1", one.stderr
    if len(cpus) >= 2:
        two = _threads_in_child({}, set(cpus[:2]))
        assert two.stdout.strip() == "2", two.stderr
    env = _threads_in_child({"PKMSENS_NUM_THREADS": "3"}, {cpus[0]})
    assert env.stdout.strip() == "3", env.stderr
    bad = _threads_in_child({"PKMSENS_NUM_THREADS": "lots"}, {cpus[0]})
    assert bad.returncode != 0 and "PKMSENS_NUM_THREADS" in bad.stderr


# ---- provenance (issue 26, H5): a result knows its machine; merge refuses runs of others -----------
HR = (0.6, 0.006)  # a fixed histogram range, so that only what the test changes differs


def _part(m, first, **kw):
    kw = {"n": 200, "seed": 3, "histogram_range": HR, "first_sample": first, **kw}
    return m.monte_carlo(kw.pop("pose", np.zeros(3)), kw.pop("tol", pkmsens.Tolerances()), **kw)


def test_result_records_its_machine(m):
    r = _part(m, 0)
    assert r.machine == "orthoglide" and r.dimensions == m.dimensions and r.machine_errors is None
    back = pickle.loads(pickle.dumps(r))
    assert back == r and back.dimensions == m.dimensions
    assert MonteCarloResult.from_dict(r.to_dict()) == r
    # a result of a pkmsens that recorded no machine (from_dict without the keys) still loads
    d = r.to_dict()
    for k in ("machine", "dimensions", "machine_errors"):
        del d[k]
    old = MonteCarloResult.from_dict(d)
    assert old.machine is None and old != r
    # and a result pickled before the fields existed (no such attributes) unpickles with None
    legacy = pickle.loads(pickle.dumps(r))
    for k in ("machine", "dimensions", "machine_errors"):
        del legacy.__dict__[k]
    legacy = pickle.loads(pickle.dumps(legacy))
    assert legacy.machine is None and legacy.dimensions is None and legacy.machine_errors is None
    d2 = _part(m, 200).to_dict()
    for k in ("machine", "dimensions", "machine_errors"):
        del d2[k]
    assert MonteCarloResult.merge(legacy, MonteCarloResult.from_dict(d2)).machine is None  # as before


def test_merge_refuses_other_dimensions_and_machines(m):
    a = _part(m, 0)
    # the reproducer: the same machine with another bar length, at the same (fixed) range
    with pytest.raises(ValueError, match=r"dimensions differ: L 400 != 310\.58, a 504\.21 != 414\.79 \(mm\)"):
        MonteCarloResult.merge(a, _part(pkmsens.Orthoglide(L=400), 200))
    with pytest.raises(ValueError, match="machine 'linear_delta' != 'orthoglide'"):
        MonteCarloResult.merge(a, _part(pkmsens.LinearDelta(), 200))
    # the machine's built-in raw errors are part of its identity
    with_errors = pkmsens.Orthoglide()
    with_errors._errors = np.full(60, 1e-3)
    with pytest.raises(ValueError, match="raw errors differ"):
        MonteCarloResult.merge(a, _part(with_errors, 200))
    # a result of unknown provenance does not merge with a known one
    d = _part(m, 200).to_dict()
    d.update(machine=None, dimensions=None)
    with pytest.raises(ValueError, match="records no machine"):
        MonteCarloResult.merge(a, MonteCarloResult.from_dict(d))
    # an equal machine (another object) merges: the statistics of the whole run, bit for bit
    merged = MonteCarloResult.merge(a, _part(pkmsens.Orthoglide(), 200))
    same_stats(merged, _part(m, 0, n=400))
    assert merged.machine == "orthoglide" and merged.dimensions == m.dimensions


@pytest.mark.parametrize(
    "change, match",
    [
        (dict(model="exact"), "model 'exact' != 'linear'"),
        (dict(gaussian_shortcut=False), "gaussian_shortcut False != True"),
        (dict(tol=pkmsens.Tolerances(distribution="uniform")), "tolerances: distribution 'uniform' != 'normal'"),
        (dict(tol=pkmsens.Tolerances(k_sigma=2.0)), "tolerances: k_sigma 2.0 != 3.0"),
        (
            dict(tol=pkmsens.Tolerances(length=0.04)),
            r"tolerances: values differ \(first at index 0, dax1: 0\.04 != 0\.05\)",
        ),
        (dict(seed=4), "seed 4 != 3"),
        (dict(position=0.2), r"thresholds \(0\.2, "),
        (dict(bins=100), "bins 100 != 200"),
        (dict(histogram_range=(0.5, 0.006)), r"ranges \(0\.5, 0\.006\) != \(0\.6, 0\.006\)"),
        (dict(pose=np.array([1.0, 0, 0])), "pose"),
    ],
)
def test_merge_names_what_differs(m, change, match):
    a = _part(m, 0)
    with pytest.raises(ValueError, match=match) as info:
        MonteCarloResult.merge(a, _part(m, 200, **change))
    assert "results[0] and results[1]" in str(info.value)


def test_merge_refuses_overlaps_of_split_runs_in_any_order(m):
    parts = [_part(m, 0, n=100), _part(m, 100, n=100), _part(m, 150, n=100)]
    for order in ((0, 1, 2), (2, 0, 1), (1, 2, 0)):
        with pytest.raises(ValueError, match=r"overlap: \[100, 200\) and \[150, 250\)|overlap: \[0, 200\) and \[150"):
            MonteCarloResult.merge(*[parts[i] for i in order])
    # the same run twice is an overlap too
    with pytest.raises(ValueError, match="overlap"):
        MonteCarloResult.merge(parts[0], parts[0])
