"""The sparse fine histogram of a Monte Carlo result: against the histogram of the kept samples'
norms computed here with numpy (independent of the engine), its quantiles against the empirical
quantiles, its size bounded by the samples, and a batch of poses identical to one run per pose."""

from __future__ import annotations

import numpy as np
import pytest

import pkmsens


@pytest.fixture(scope="module")
def m():
    return pkmsens.Orthoglide()


@pytest.mark.parametrize("n", [1, 5, 1000, 30000])
def test_fine_histogram_is_the_histogram_of_the_kept_norms(m, n):
    tol = pkmsens.Tolerances()
    r = m.monte_carlo(m.Q2, tol, n=n, seed=3, threads=2, keep_samples=True, histogram_range=(0.05, 4e-4))
    for d, cols, rng in ((r.position_data, slice(0, 3), r.ranges[0]), (r.orientation_data, slice(3, 6), r.ranges[1])):
        x = np.linalg.norm(r.samples[:, cols], axis=1)
        inside = x[x <= rng]
        expect = np.bincount(
            np.minimum((inside * (d.fine_bins / rng)).astype(np.int64), d.fine_bins - 1), minlength=d.fine_bins
        )
        assert np.array_equal(d.fine_counts, expect.astype(np.uint64))
        assert d.overflow == int(np.sum(x > rng))
        assert len(d.fine_index) <= n and np.all(np.diff(d.fine_index.astype(np.int64)) > 0)
        assert np.all(d.fine_count > 0)


def test_quantiles_from_the_sparse_histogram_match_the_samples(m):
    tol = pkmsens.Tolerances()
    r = m.monte_carlo(m.Q2, tol, n=50000, seed=1, threads=1, keep_samples=True)
    x = np.sort(np.linalg.norm(r.samples[:, :3], axis=1))
    width = r.ranges[0] / r.position_data.fine_bins
    for q in (0.01, 0.25, 0.5, 0.9, 0.99):
        qp, _ = r.quantile(q)
        k = q * len(x)  # the fine-histogram quantile lies between the order statistics around q n
        lo, hi = x[max(int(np.floor(k)) - 1, 0)], x[min(int(np.ceil(k)), len(x) - 1)]
        assert lo - width <= qp <= hi + width


def test_a_batch_of_poses_equals_a_run_per_pose(m):
    tol = pkmsens.Tolerances()
    rng = np.random.default_rng(4)
    poses = rng.uniform(-40, 40, size=(7, 3))
    for n, threads in ((300, 2), (300, 1), (9000, 2)):
        batch = m.monte_carlo(poses, tol, n=n, seed=5, threads=threads)
        assert len(batch) == len(poses)
        for k, pose in enumerate(poses):
            assert batch[k] == m.monte_carlo(pose, tol, n=n, seed=5, threads=threads)
