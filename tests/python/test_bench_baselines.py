"""The numpy baselines of bench/ compute what they claim (so the benchmark ratios compare like
with like): the vectorised exact Newton against scipy's per-sample solve of the reference
model, and the chunked same-algorithm linear Monte Carlo against the plain one."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import reference as ref

HERE = Path(__file__).resolve().parent


def _load(name):
    spec = importlib.util.spec_from_file_location(name, HERE.parents[1] / "bench" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


nb = _load("numpy_baseline")


def test_vectorised_newton_matches_scipy_per_sample():
    rng = np.random.default_rng(5)
    e = rng.standard_normal((6, 60)) * nb.raw_sigma() * 3  # 3x the paper tolerances
    p = np.array([10.0, -20.0, 30.0])
    dp, th, ok = nb.exact_newton_batch(p, e)
    assert ok.all()
    for k in range(len(e)):
        dp_ref, th_ref = ref.pose_error(p, e[k])
        np.testing.assert_allclose(dp[k], dp_ref, atol=1e-10)
        np.testing.assert_allclose(th[k], th_ref, atol=1e-12)


def test_same_algorithm_linear_mc_matches_plain():
    J6, sigma = nb.J6_at(ref.Q2), nb.raw_sigma()
    a = nb.linear_mc_same(J6, sigma, 20_000, 0.3, np.deg2rad(0.25), (1.0, 0.01), seed=4, chunk=777)
    b = nb.linear_mc(J6, sigma, 20_000, 0.3, np.deg2rad(0.25), seed=4, chunk=20_000)
    # the same normals in the same order (default_rng fills sequentially), the same counts
    assert abs(a[0] - b[0]) <= 1 / 20_000 and abs(a[1] - b[1]) <= 1 / 20_000


def test_batched_rotations_are_rotations():
    rng = np.random.default_rng(1)
    v = rng.standard_normal((50, 3)) * np.r_[np.full(25, 1e-6), np.full(25, 0.5)][:, None]
    R = nb._rot_batch(v)
    for k in (0, 30):
        np.testing.assert_allclose(R[k], ref.rot(v[k]), atol=1e-14)
    np.testing.assert_allclose(nb._log_batch(R), v, atol=1e-13)
