"""Benchmark of the tolerance analysis, every ratio measured in this one run:

* linear Monte Carlo with 60 normal raw parameters per sample, one thread, against the numpy
  vectorised implementation of the same model and n, and against the bare cost of drawing the
  60 normals (C++ micro-benchmark bench_mc_engine, when built);
* the 6-D Gaussian shortcut (6 normals per sample);
* exact Monte Carlo (a Newton solve per sample) against scipy.optimize on the same model;
* 1 against 2 threads;
* peak memory (max RSS of a fresh process) at n = 1e6 and n = 1e8.

    python bench/bench_tolerance.py [--quick]

Prints the figures; asserts nothing.
"""
from __future__ import annotations

import argparse
import json
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import numpy_baseline as nb
import pkmsens

ROOT = Path(__file__).resolve().parents[1]



def best(fn, repeats=3):
    return nb._best(fn, repeats)


def peak_rss_mb(n: int) -> float:
    code = (f"import resource, pkmsens; m = pkmsens.Orthoglide(); "
            f"m.monte_carlo(m.Q2, pkmsens.Tolerances(), n={n}, seed=0); "
            f"print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="smaller n (a rough run)")
    ap.add_argument("--engine", type=Path, default=ROOT / "build" / "cpp" / "bench" / "bench_mc_engine")
    args = ap.parse_args(argv)
    n = 200_000 if args.quick else 2_000_000
    n_exact = 20_000 if args.quick else 200_000
    m = pkmsens.Orthoglide()
    tol = pkmsens.Tolerances()
    p = m.Q2
    res = {}

    run = lambda **kw: m.monte_carlo(p, tol, seed=0, **kw)  # noqa: E731
    res["linear60_1t"] = n / best(lambda: run(n=n, threads=1, gaussian_shortcut=False))
    res["linear60_2t"] = n / best(lambda: run(n=n, threads=2, gaussian_shortcut=False))
    res["gauss6_1t"] = 5 * n / best(lambda: run(n=5 * n, threads=1))
    res["gauss6_2t"] = 5 * n / best(lambda: run(n=5 * n, threads=2))
    J6 = np.vstack(m.dvm(p).J_raw[None], ) if False else np.vstack([m.dvm(p).J_raw, m.dvm(p).J_theta_raw])
    sigma = tol.sigma
    res["numpy_linear60"] = n / best(lambda: nb.linear_mc(J6, sigma, n, 0.3, np.deg2rad(0.25), seed=0), repeats=2)
    res["exact_1t"] = n_exact / best(lambda: run(n=n_exact, threads=1, model="exact"), repeats=2)
    res["exact_2t"] = n_exact / best(lambda: run(n=n_exact, threads=2, model="exact"), repeats=2)
    n_scipy = 30 if args.quick else 200
    res["scipy_exact"] = n_scipy / best(lambda: nb.exact_mc(p, sigma, n_scipy, 0.3, np.deg2rad(0.25), seed=0), repeats=1)
    if args.engine.exists():
        out = subprocess.run([str(args.engine), str(n)], capture_output=True, text=True).stdout
        mt = re.search(r"draw_errors_block normal\s+m=60, 1 thread:\s+([0-9.]+) M samples/s", out)
        if mt:
            res["bare_draw60_1t"] = float(mt.group(1)) * 1e6
    res["rss_mb_1e6"] = peak_rss_mb(10 ** 6)
    res["rss_mb_1e8"] = peak_rss_mb(10 ** 7 if args.quick else 10 ** 8)

    M = 1e6
    print(f"Monte Carlo at Q2, paper tolerances (0.05 mm, 0.03 deg), normal, sigma = t/3")
    print(f"  linear, 60 raw draws/sample, 1 thread   {res['linear60_1t'] / M:8.2f} M samples/s")
    print(f"  linear, 60 raw draws/sample, 2 threads  {res['linear60_2t'] / M:8.2f} M samples/s "
          f"(x{res['linear60_2t'] / res['linear60_1t']:.2f})")
    print(f"  numpy vectorised, same model            {res['numpy_linear60'] / M:8.2f} M samples/s "
          f"-> pkmsens (1 thread) is {res['linear60_1t'] / res['numpy_linear60']:.1f}x numpy")
    if "bare_draw60_1t" in res:
        print(f"  bare draw of 60 normals (C++), 1 thread {res['bare_draw60_1t'] / M:8.2f} M samples/s "
              f"-> linear MC costs {res['bare_draw60_1t'] / res['linear60_1t']:.2f}x the bare draw")
    print(f"  6-D Gaussian shortcut, 1 thread         {res['gauss6_1t'] / M:8.2f} M samples/s")
    print(f"  6-D Gaussian shortcut, 2 threads        {res['gauss6_2t'] / M:8.2f} M samples/s "
          f"(x{res['gauss6_2t'] / res['gauss6_1t']:.2f})")
    print(f"  exact model, 1 thread                   {res['exact_1t'] / 1e3:8.1f} k samples/s")
    print(f"  exact model, 2 threads                  {res['exact_2t'] / 1e3:8.1f} k samples/s "
          f"(x{res['exact_2t'] / res['exact_1t']:.2f})")
    print(f"  scipy.optimize exact baseline           {res['scipy_exact'] / 1e3:8.3f} k samples/s "
          f"-> pkmsens (1 thread) is {res['exact_1t'] / res['scipy_exact']:.0f}x scipy")
    print(f"  peak RSS: n=1e6 {res['rss_mb_1e6']:.0f} MB, n={'1e7' if args.quick else '1e8'} {res['rss_mb_1e8']:.0f} MB")
    print(json.dumps(res))
    return res


if __name__ == "__main__":
    main()
