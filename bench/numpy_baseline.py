"""Plain numpy / scipy baselines for the pkmsens benchmarks.

The formulas themselves live once, in ``tests/python/reference.py`` (vectorised over a
batch of poses); this module only drives them at scale and times them:

* ``batch_jacobians``  - C (linkage, SPEC 2), J_raw and J_theta_raw (SPEC 3.3) for N poses
  at once (numpy broadcasting, processed in cache-sized chunks of poses, no Python loop
  over poses);
* ``linear_mc``        - linear Monte Carlo: n x 60 normal raw errors mapped through J6;
* ``exact_mc``         - exact Monte Carlo: one scipy.optimize solve of the exact model
  (SPEC 3.2) per sample;
* ``time_*``           - wall-clock timings (time.perf_counter, best of repeats).

Run ``python bench/numpy_baseline.py --help``. Benchmarks never assert timings.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "python"))
import reference as ref  # noqa: E402


# ---------------------------------------------------------------------------------------
# Batched Jacobians
# ---------------------------------------------------------------------------------------

def batch_jacobians(P, dims=None, chunk=2048):
    """C (N, 3, 18), J_raw (N, 3, 60), J_theta_raw (N, 3, 60) at the N poses P (N, 3).

    Each chunk of poses is one vectorised call of the reference formulas; chunking only
    keeps the intermediates in cache (about 20% faster at N = 1e5 than one huge batch)."""
    dm = ref.as_dims(dims)
    P = np.asarray(P, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3:
        raise ValueError(f"expected poses of shape (N, 3), got {P.shape}")
    N = len(P)
    C = np.empty((N, 3, 18))
    J_raw = np.empty((N, 3, 60))
    J_theta_raw = np.empty((N, 3, 60))
    for start in range(0, N, chunk):
        sl = slice(start, start + chunk)
        C[sl] = ref.linkage_C(P[sl], dm.L, dm.r, dm.a)
        m = ref.dvm(P[sl], dm.L, dm.d, dm.r, dm.a)
        J_raw[sl] = m.J_raw
        J_theta_raw[sl] = m.J_theta_raw
    return C, J_raw, J_theta_raw


# ---------------------------------------------------------------------------------------
# Monte Carlo
# ---------------------------------------------------------------------------------------

def raw_sigma(t_length=0.05, t_angle=np.deg2rad(0.03), k_sigma=3.0):
    """sigma (60,) of normal raw errors with tolerances t_length (mm) on the lengths and
    t_angle (rad) on the angles, sigma = t / k_sigma (SPEC 4)."""
    return np.where(ref.RAW_IS_ANGLE, t_angle, t_length) / k_sigma


def J6_at(p, dims=None):
    """[J_raw; J_theta_raw] (6, 60) at the pose p."""
    dm = ref.as_dims(dims)
    m = ref.dvm(p, dm.L, dm.d, dm.r, dm.a)
    return np.vstack([m.J_raw, m.J_theta_raw])


def linear_mc(J6, sigma, n, t_p, t_o, seed=0, chunk=1 << 16):
    """Linear-model Monte Carlo: e ~ N(0, diag(sigma^2)) (n x 60, numpy default_rng(seed)),
    (dp, dtheta) = J6 e; returns (P(|dp| <= t_p), P(|dtheta| <= t_o)).

    Drawn in chunks of samples (memory independent of n); default_rng fills arrays
    sequentially, so the chunk size does not change the numbers."""
    J6 = np.asarray(J6, dtype=float)
    sigma = np.asarray(sigma, dtype=float)
    if J6.shape != (6, 60) or sigma.shape != (60,):
        raise ValueError("expected J6 of shape (6, 60) and sigma of shape (60,)")
    Ms = (J6 * sigma).T                      # z @ Ms = (z * sigma) @ J6.T, z standard normal
    rng = np.random.default_rng(seed)
    inside_p = inside_o = 0
    for start in range(0, n, chunk):
        m = min(chunk, n - start)
        y = rng.standard_normal((m, 60)) @ Ms           # (m, 6): dp, dtheta
        inside_p += np.count_nonzero(np.einsum("ij,ij->i", y[:, :3], y[:, :3]) <= t_p**2)
        inside_o += np.count_nonzero(np.einsum("ij,ij->i", y[:, 3:], y[:, 3:]) <= t_o**2)
    return inside_p / n, inside_o / n


def exact_mc(p, sigma, n, t_p, t_o, seed=0, dims=None):
    """Exact-model Monte Carlo (scipy baseline): for each of n normal raw-error samples,
    solve the exact model (reference.pose_error); orientation error = |theta|.
    Returns (P(|dp| <= t_p), P(|theta| <= t_o))."""
    rng = np.random.default_rng(seed)
    errors = rng.standard_normal((n, 60)) * np.asarray(sigma, dtype=float)
    inside_p = inside_o = 0
    for e in errors:  # one nonlinear solve per sample: this is the baseline being timed
        dp, theta = ref.pose_error(p, e, dims)
        inside_p += np.dot(dp, dp) <= t_p**2
        inside_o += np.dot(theta, theta) <= t_o**2
    return inside_p / n, inside_o / n


# ---------------------------------------------------------------------------------------
# Timings
# ---------------------------------------------------------------------------------------

def _best(fn, repeats):
    fn()  # warm-up (allocations, BLAS threads)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def time_batch_jacobians(N=100_000, repeats=3, seed=0, chunk=2048):
    """Seconds per pose of batch_jacobians (C + J_raw + J_theta_raw) at N random poses of C_u."""
    P = np.random.default_rng(seed).uniform(ref.CUBE_LO, ref.CUBE_HI, size=(N, 3))
    return _best(lambda: batch_jacobians(P, chunk=chunk), repeats) / N


def time_linear_mc(n=1_000_000, repeats=3, p=ref.Q2, seed=0):
    """Seconds per sample of linear_mc (60 normals per sample) at p."""
    J6, sigma = J6_at(p), raw_sigma()
    return _best(lambda: linear_mc(J6, sigma, n, 0.3, np.deg2rad(0.25), seed), repeats) / n


def time_exact_mc(n=200, repeats=1, p=ref.Q2, seed=0):
    """Seconds per sample of exact_mc (one scipy least_squares solve per sample) at p."""
    sigma = raw_sigma()
    return _best(lambda: exact_mc(p, sigma, n, 0.3, np.deg2rad(0.25), seed), repeats) / n


def main(argv=None):
    ap = argparse.ArgumentParser(description="Time the plain numpy/scipy baselines of pkmsens.")
    ap.add_argument("--poses", type=int, default=100_000, help="N for the batched Jacobians (default 1e5)")
    ap.add_argument("--samples", type=int, default=1_000_000, help="linear Monte Carlo samples (default 1e6)")
    ap.add_argument("--exact-samples", type=int, default=200, help="exact Monte Carlo samples (default 200)")
    ap.add_argument("--repeats", type=int, default=3, help="best of this many runs (default 3)")
    args = ap.parse_args(argv)
    jac = time_batch_jacobians(args.poses, args.repeats)
    lin = time_linear_mc(args.samples, args.repeats)
    exa = time_exact_mc(args.exact_samples)
    result = {
        "batch_jacobians_s_per_pose": jac,
        "linear_mc_s_per_sample": lin,
        "linear_mc_samples_per_s": 1 / lin,
        "exact_mc_s_per_sample": exa,
        "exact_mc_samples_per_s": 1 / exa,
        "numpy": np.__version__,
    }
    print(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()
