"""Plain numpy / scipy baselines for the pkmsens benchmarks.

The formulas themselves live once, in ``tests/python/reference.py`` (vectorised over a
batch of poses); this module only drives them at scale and times them:

* ``batch_jacobians``  - C (linkage, docs/math.md#linkage-method), J_raw and J_theta_raw
  (docs/math.md#closed-forms) for N poses
  at once (numpy broadcasting, processed in cache-sized chunks of poses, no Python loop
  over poses);
* ``linear_mc``        - linear Monte Carlo: n x 60 normal raw errors mapped through J6;
* ``exact_mc``         - exact Monte Carlo: one scipy.optimize solve of the exact model
  (docs/math.md#exact-model) per sample;
* ``linear_mc_same`` / ``gauss6_same`` / ``exact_mc_vectorised`` - numpy running pkmsens'
  own algorithms (chunked, same statistics; the vectorised Newton over all samples);
* ``time_*``           - CPU-time timings (time.process_time, best of repeats).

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
    t_angle (rad) on the angles, sigma = t / k_sigma (docs/math.md#tolerance-analysis)."""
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
    Ms = (J6 * sigma).T  # z @ Ms = (z * sigma) @ J6.T, z standard normal
    rng = np.random.default_rng(seed)
    inside_p = inside_o = 0
    for start in range(0, n, chunk):
        m = min(chunk, n - start)
        y = rng.standard_normal((m, 60)) @ Ms  # (m, 6): dp, dtheta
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
# Statistics as pkmsens streams them (norms, counts, moments, extremes, histogram)
# ---------------------------------------------------------------------------------------


class NormStats:
    """What the pkmsens engine accumulates for one norm: count <= threshold, sum, sum of
    squares, min, max and a fine histogram on [0, range] (np.bincount). Chunked updates."""

    def __init__(self, threshold, hist_range, bins=16400):
        self.t, self.r, self.bins = threshold, hist_range, bins
        self.n = self.le = 0
        self.s = self.s2 = 0.0
        self.lo, self.hi = np.inf, -np.inf
        self.hist = np.zeros(bins + 1, dtype=np.int64)

    def add(self, x):
        self.n += len(x)
        self.le += np.count_nonzero(x <= self.t)
        self.s += x.sum()
        self.s2 += np.dot(x, x)
        self.lo, self.hi = min(self.lo, x.min()), max(self.hi, x.max())
        idx = np.minimum((x * (self.bins / self.r)).astype(np.int64), self.bins)
        self.hist += np.bincount(idx, minlength=self.bins + 1)

    def p(self):
        return self.le / self.n


def _norm_stats_of(y, sp, so):
    sp.add(np.sqrt(np.einsum("ij,ij->i", y[:, :3], y[:, :3])))
    so.add(np.sqrt(np.einsum("ij,ij->i", y[:, 3:], y[:, 3:])))


def linear_mc_same(J6, sigma, n, t_p, t_o, ranges, seed=0, k=None, chunk=1 << 14):
    """pkmsens' linear algorithm in numpy: per chunk, z (chunk, 60) standard normals, y = z M
    (GEMM), both norms, counts, moments, extremes and a fine histogram; memory flat in n.
    With k = 6 and J6 replaced by the covariance factor, the 6-D Gaussian shortcut."""
    M = (np.asarray(J6, float) * np.asarray(sigma, float)).T  # (m, 6)
    m = M.shape[0]
    rng = np.random.default_rng(seed)
    sp, so = NormStats(t_p, ranges[0]), NormStats(t_o, ranges[1])
    for start in range(0, n, chunk):
        c = min(chunk, n - start)
        _norm_stats_of(rng.standard_normal((c, m)) @ M, sp, so)
    return sp.p(), so.p()


def gauss6_same(J6, sigma, n, t_p, t_o, ranges, seed=0):
    """The 6-D Gaussian shortcut in numpy: y = z L^T with L the Cholesky factor of
    C = J6 S J6^T, z (n, 6) standard normals, then the same statistics."""
    J6 = np.asarray(J6, float)
    C = (J6 * np.asarray(sigma, float) ** 2) @ J6.T
    Lc = np.linalg.cholesky(C + 1e-300 * np.eye(6))
    return linear_mc_same(Lc, np.ones(6), n, t_p, t_o, ranges, seed)


def linear_mc_naive(J6, sigma, n, t_p, t_o, seed=0):
    """What a notebook user writes: all samples at once (memory grows with n)."""
    rng = np.random.default_rng(seed)
    e = rng.normal(0.0, sigma, size=(n, len(sigma)))
    y = e @ np.asarray(J6, float).T
    dp = np.linalg.norm(y[:, :3], axis=1)
    dt = np.linalg.norm(y[:, 3:], axis=1)
    np.histogram(dp, bins=200)
    np.histogram(dt, bins=200)
    return np.mean(dp <= t_p), np.mean(dt <= t_o), dp.mean(), dp.std(), dt.mean(), dt.std()


def _rot_batch(v):
    """Rot(v) for v (..., 3): Rodrigues, series below 1e-4 rad."""
    th2 = np.einsum("...i,...i->...", v, v)
    th = np.sqrt(th2)
    small = th < 1e-4
    ths = np.where(small, 1.0, th)
    a = np.where(small, 1 - th2 / 6, np.sin(ths) / ths)
    b = np.where(small, 0.5 - th2 / 24, (1 - np.cos(ths)) / ths**2)
    K = np.zeros(v.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return np.eye(3) + a[..., None, None] * K + b[..., None, None] * (K @ K)


def _log_batch(R):
    """Rotation vectors of rotation matrices R (..., 3, 3) (angles < pi)."""
    w = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1) / 2
    s = np.linalg.norm(w, axis=-1)
    c = (np.trace(R, axis1=-2, axis2=-1) - 1) / 2
    th = np.arctan2(s, c)
    f = np.where(s < 1e-12, 1.0, th / np.where(s < 1e-12, 1.0, s))
    return w * f[..., None]


def exact_points_batch(p, errors, dims=None):
    """Batched bar geometry of the exact model for errors (n, 60): B (n, 3, 2, 3) base joint
    points, Cp (n, 3, 2, 3) platform points relative to P, lengths (n, 3, 2)."""
    dm = ref.as_dims(dims)
    e = np.asarray(errors, float).reshape(-1, 3, 20)
    n = e.shape[0]
    rho = ref.inverse_kinematics(np.asarray(p, float), dm.L, dm.r, dm.a)
    B = np.empty((n, 3, 2, 3))
    Cp = np.empty((n, 3, 2, 3))
    for i in range(3):
        Ri = ref.R_LEGS[i]
        Ra = Ri @ _rot_batch(e[:, i, 4:7])  # (n, 3, 3)
        Ai = (ref.a0_vec(dm.a) + e[:, i, 0:3]) @ Ri.T
        Bi = Ai + Ra[..., 0] * (rho[i] + e[:, i, 3])[:, None]  # Ra e1
        side = (Ra @ _rot_batch(e[:, i, 8:11]))[..., 2] * ((dm.d + e[:, i, 7]) / 2)[:, None]
        Ci = (ref.c0_vec(dm.r) + e[:, i, 17:20]) @ Ri.T
        sideC = (_rot_batch(e[:, i, 14:17])[..., 2] @ Ri.T) * ((dm.d + e[:, i, 13]) / 2)[:, None]
        for j, xi in enumerate(ref.XI):
            B[:, i, j] = Bi + xi * side
            Cp[:, i, j] = Ci + xi * sideC
    lengths = dm.L + e[:, :, 11:13]
    return B, Cp, lengths


def exact_newton_batch(p, errors, dims=None, tol=1e-10, max_iter=30):
    """Exact model for all samples at once: Newton on (P, R) with batched residuals
    g_ij = |P + R c_ij - B_ij| - L_ij, Jacobian rows (u_ij, (R c_ij) x u_ij) for the update
    R <- Rot(delta) R, np.linalg.solve on (n, 6, 6). Returns dp (n, 3), theta (n, 3), ok (n,)."""
    p = np.asarray(p, float)
    B, Cp, lengths = exact_points_batch(p, errors, dims)
    n = B.shape[0]
    B, Cp, lengths = B.reshape(n, 6, 3), Cp.reshape(n, 6, 3), lengths.reshape(n, 6)
    P = np.tile(p, (n, 1))
    R = np.tile(np.eye(3), (n, 1, 1))
    ok = np.zeros(n, bool)
    active = np.arange(n)
    for _ in range(max_iter):
        Rc = np.einsum("nab,njb->nja", R[active], Cp[active])
        d = P[active, None, :] + Rc - B[active]
        dist = np.linalg.norm(d, axis=-1)
        g = dist - lengths[active]
        done = np.max(np.abs(g), axis=1) <= tol
        ok[active[done]] = True
        keep = ~done
        active, d, dist, g, Rc = active[keep], d[keep], dist[keep], g[keep], Rc[keep]
        if active.size == 0:
            break
        u = d / dist[..., None]
        Jm = np.concatenate([u, np.cross(Rc, u)], axis=-1)  # (k, 6, 6)
        step = np.linalg.solve(Jm, -g[..., None])[..., 0]
        P[active] += step[:, :3]
        R[active] = _rot_batch(step[:, 3:]) @ R[active]
    return P - p, _log_batch(R), ok


def exact_mc_vectorised(p, sigma, n, t_p, t_o, seed=0, dims=None, chunk=1 << 14):
    """Exact-model Monte Carlo with the vectorised numpy Newton (chunks of samples)."""
    rng = np.random.default_rng(seed)
    le_p = le_o = 0
    for start in range(0, n, chunk):
        c = min(chunk, n - start)
        e = rng.standard_normal((c, 60)) * np.asarray(sigma, float)
        dp, th, ok = exact_newton_batch(p, e, dims)
        le_p += np.count_nonzero(np.einsum("ij,ij->i", dp, dp)[ok] <= t_p**2)
        le_o += np.count_nonzero(np.einsum("ij,ij->i", th, th)[ok] <= t_o**2)
    return le_p / n, le_o / n


# ---------------------------------------------------------------------------------------
# Timings
# ---------------------------------------------------------------------------------------


def _best(fn, repeats):
    """Minimum process CPU time (s) of `repeats` calls after a warm-up."""
    fn()  # warm-up (allocations, BLAS threads)
    best = np.inf
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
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
