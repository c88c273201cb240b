"""Benchmark of the Sobol indices (every figure measured in this one run; CPU time, BLAS pinned to one
thread, repetitions interleaved, min and median reported):

* pkmsens.sobol_indices: first-order and total indices of |dp| and |dtheta| for all 60 raw errors of the
  Orthoglide at Q2 (paper's tolerances, normal sigma = t/3), exact model, to a bootstrap 95 % half-width
  <= 0.01 (target <= 10 s CPU);
* SALib on the same function (Saltelli sampling without second order, pkmsens' exact model evaluated on
  its sample in one batch, sobol.analyze of both outputs) at the smallest power-of-two N whose 95 %
  intervals are as narrow (equal accuracy); target: pkmsens >= 10x faster.

    python bench/bench_sobol.py [--quick]

Prints the figures; asserts nothing.
"""

from __future__ import annotations

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import timing  # noqa: E402

timing.pin_blas()  # before numpy is imported

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

import pkmsens  # noqa: E402

DEG = np.pi / 180
TARGET = 0.01


def timed(fns: dict, repeats: int) -> dict:
    """CPU time of each function, repetitions interleaved (bench/timing.py): {name: (min, median)} s."""
    res = timing.interleaved({k: (fn, 1) for k, fn in fns.items()}, rounds=repeats, warmup=False)
    return {k: (r["cpu_min"], r["cpu_med"]) for k, r in res.items()}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="one repetition")
    args = ap.parse_args()
    m = pkmsens.Orthoglide()
    tol = pkmsens.Tolerances(length=0.05, angle=0.03 * DEG, distribution="normal", k_sigma=3)
    p = m.Q2
    kw = dict(n=500, n_linear=20_000, bootstrap=200)

    def ours():
        return pkmsens.sobol_indices(m, p, tol, **kw)

    r = ours()
    print(f"pkmsens.sobol_indices {kw}: largest 95 % half-width {r.half_width:.4f} (target {TARGET})", flush=True)
    try:
        from SALib.analyze import sobol as sa
        from SALib.sample import sobol as ss
    except ImportError:
        print("SALib is not installed: no comparison (pip install SALib, requirements-dev.txt)")
        print(f"pkmsens CPU {timed({'pkmsens': ours}, 1 if args.quick else 3)['pkmsens']} s (min, median)")
        return
    problem = {
        "num_vars": 60,
        "names": list(pkmsens.RAW_PARAMETERS),
        "bounds": [[0.0, s] for s in tol.sigma],
        "dists": ["norm"] * 60,
    }

    parts = {}

    def salib(N):
        t0 = time.process_time()
        X = ss.sample(problem, N, calc_second_order=False, seed=1)
        t1 = time.process_time()
        dp, th = m.pose_error(np.repeat(p[None], len(X), axis=0), X)
        t2 = time.process_time()
        hw = 0.0
        for Y in (np.linalg.norm(dp, axis=1), np.linalg.norm(th, axis=1)):
            Si = sa.analyze(problem, Y, calc_second_order=False, num_resamples=100, seed=2)
            hw = max(hw, float(np.nanmax(Si["S1_conf"])), float(np.nanmax(Si["ST_conf"])))
        parts[N] = (t1 - t0, t2 - t1, time.process_time() - t2)
        return hw

    # the smallest power of two (from 2^14; 2^10 .. 2^13 give 0.041, 0.027, 0.021, 0.015 here) at which SALib's
    # intervals are as narrow as ours (equal accuracy)
    N = 2**14
    while True:
        hw = salib(N)
        s_, e_, a_ = parts[N]
        print(
            f"SALib N = {N} ({N * 62} exact solves): largest 95 % half-width {hw:.4f}; CPU sample {s_:.1f} s, "
            f"exact model {e_:.1f} s, analyze {a_:.1f} s",
            flush=True,
        )
        if hw <= max(r.half_width, 1e-9) or N >= 2**15:
            break
        N *= 2
    reps = 1 if args.quick else 2
    t = timed({"pkmsens": ours, "SALib": lambda: salib(N)}, reps)
    t_ours = timed({"pkmsens": ours}, 5)["pkmsens"]
    print(f"pkmsens: {kw['n'] * 62} exact + {kw['n_linear'] * 62} linear evaluations")
    print(f"pkmsens: CPU min {min(t['pkmsens'][0], t_ours[0]):.2f} s, median {t_ours[1]:.2f} s (5 more runs)")
    for k, (mn, md) in t.items():
        print(f"{k} (interleaved, {reps} repetitions): CPU min {mn:.2f} s, median {md:.2f} s", flush=True)
    print(f"ratio (SALib / pkmsens, median CPU, equal accuracy): {t['SALib'][1] / t['pkmsens'][1]:.1f}x")


if __name__ == "__main__":
    main()
