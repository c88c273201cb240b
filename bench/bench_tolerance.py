"""Benchmark of the tolerance analysis; every ratio is measured in this one run.

For each Monte Carlo path it times, on one thread, in CPU time (process CPU seconds, so a
loaded machine does not make a run look slower than the work it did), with interleaved rounds
(every case once per round) and the min and median over the rounds:

* pkmsens;
* numpy running the *same* algorithm (chunked, the same statistics: counts, moments,
  extremes, fine histogram);
* numpy as a notebook user would write it (all samples at once, np.linalg.norm, np.histogram),
  or for the exact model scipy.optimize per sample;

and prints both ratios (same algorithm / pkmsens, naive / pkmsens), for random stream 1 (the
default) and stream 2 (docs/math.md#random-stream-2; numpy's baselines are the same). Paths: linear with 60
normal draws per sample, the 6-D Gaussian shortcut (numpy: 6 normals through the Cholesky
factor), the exact model (numpy: Newton vectorised over all samples, batched residuals and
np.linalg.solve on (n, 6, 6)). Then 1 against 2 threads (wall and CPU time), the fixed cost of
a call, and the peak memory (VmHWM of a fresh child process) against n.

    python bench/bench_tolerance.py [--quick] [--rounds 3] [--json out.json]

numpy runs on one BLAS thread. Asserts nothing. On a shared machine figures are noisy: compare
ratios from the same run, and the medians with the minima.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import timing  # noqa: E402

timing.pin_blas()

import numpy as np  # noqa: E402
import numpy_baseline as nb  # noqa: E402

import pkmsens  # noqa: E402

T_P, T_O = 0.3, float(np.deg2rad(0.25))


def table(rows, res):
    """rows: (label, pkmsens key, same key, naive key)."""
    print(
        f"{'path':34s} {'pkmsens us/sample':>19s} {'numpy same':>12s} {'numpy naive':>12s} "
        f"{'same/pk':>8s} {'naive/pk':>9s}"
    )
    print(f"{'':34s} {'min / median':>19s} {'min':>12s} {'min':>12s} {'(min)':>8s} {'(min)':>9s}")
    out = {}
    for label, kp, ks, kn in rows:
        a, s, nv = res[kp], res[ks], res[kn]
        r_same, r_naive = s["cpu_min"] / a["cpu_min"], nv["cpu_min"] / a["cpu_min"]
        r_same_med, r_naive_med = s["cpu_med"] / a["cpu_med"], nv["cpu_med"] / a["cpu_med"]
        print(
            f"{label:34s} {a['cpu_min'] * 1e6:8.4f} / {a['cpu_med'] * 1e6:8.4f} {s['cpu_min'] * 1e6:12.4f} "
            f"{nv['cpu_min'] * 1e6:12.4f} {r_same:7.2f}x {r_naive:8.1f}x   (medians: {r_same_med:.2f}x, "
            f"{r_naive_med:.1f}x)"
        )
        out[label] = {
            "same_over_pkmsens": r_same,
            "naive_over_pkmsens": r_naive,
            "same_over_pkmsens_median": r_same_med,
            "naive_over_pkmsens_median": r_naive_med,
        }
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="smaller n (a rough run)")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds (>= 3)")
    ap.add_argument("--json", type=Path, help="also write the figures to this file")
    args = ap.parse_args(argv)
    rounds = max(3, args.rounds)
    q = 10 if args.quick else 1
    n60, n6, nex = 1_000_000 // q, 4_000_000 // q, 100_000 // q
    n_np_ex, n_scipy = 20_000 // q, 300 // q
    m = pkmsens.Orthoglide()
    tol = pkmsens.Tolerances()
    p = m.Q2
    d = m.dvm(p)
    J6 = np.vstack([d.J_raw, d.J_theta_raw])
    sigma = tol.sigma
    ranges = (
        m.monte_carlo(p, tol, n=1000, seed=0).histogram_position[0][-1],
        m.monte_carlo(p, tol, n=1000, seed=0).histogram_orientation[0][-1],
    )

    def repeat(fn, k):
        def run():
            for _ in range(k):
                fn()

        return run

    def mc(n, **kw):
        return lambda: m.monte_carlo(p, tol, n=n, seed=0, position=T_P, orientation=T_O, **kw)

    cases = {
        "pk_linear60": (mc(n60, threads=1, gaussian_shortcut=False), n60),
        "pk2_linear60": (mc(n60, threads=1, gaussian_shortcut=False, stream=2), n60),
        "np_linear60_same": (lambda: nb.linear_mc_same(J6, sigma, n60, T_P, T_O, ranges), n60),
        "np_linear60_naive": (lambda: nb.linear_mc_naive(J6, sigma, n60, T_P, T_O), n60),
        "pk_gauss6": (mc(n6, threads=1), n6),
        "pk2_gauss6": (mc(n6, threads=1, stream=2), n6),
        "np_gauss6_same": (lambda: nb.gauss6_same(J6, sigma, n6 // 4, T_P, T_O, ranges), n6 // 4),
        "pk_exact": (mc(nex, threads=1, model="exact"), nex),
        "pk2_exact": (mc(nex, threads=1, model="exact", stream=2), nex),
        "np_exact_same": (lambda: nb.exact_mc_vectorised(p, sigma, n_np_ex, T_P, T_O), n_np_ex),
        "scipy_exact_naive": (lambda: nb.exact_mc(p, sigma, n_scipy, T_P, T_O), n_scipy),
    }
    res = timing.interleaved(cases, rounds=rounds)
    res["np_gauss6_naive"] = res["np_linear60_naive"]  # a notebook user draws the 60 raw errors

    print("Monte Carlo at Q2 of the Orthoglide, paper tolerances (0.05 mm, 0.03 deg), normal, sigma = t/3")
    print(f"CPU time per sample, one thread, {rounds} interleaved rounds (numpy on one BLAS thread)")
    ratios = table(
        [
            ("linear, 60 draws/sample", "pk_linear60", "np_linear60_same", "np_linear60_naive"),
            ("6-D Gaussian shortcut", "pk_gauss6", "np_gauss6_same", "np_gauss6_naive"),
            ("exact model (Newton per sample)", "pk_exact", "np_exact_same", "scipy_exact_naive"),
            ("stream 2: linear, 60 draws/sample", "pk2_linear60", "np_linear60_same", "np_linear60_naive"),
            ("stream 2: 6-D Gaussian shortcut", "pk2_gauss6", "np_gauss6_same", "np_gauss6_naive"),
            ("stream 2: exact model", "pk2_exact", "np_exact_same", "scipy_exact_naive"),
        ],
        res,
    )
    print(
        "  naive for the 6-D path = numpy's 60-draw notebook code (a better algorithm against a naive one);"
        " naive for the exact path = scipy.optimize per sample"
    )

    # Threads: wall and CPU time per sample, 1 against 2.
    thr = timing.interleaved(
        {
            "gauss6_1t": (mc(n6, threads=1), n6),
            "gauss6_2t": (mc(n6, threads=2), n6),
            "linear60_1t": (mc(n60, threads=1, gaussian_shortcut=False), n60),
            "linear60_2t": (mc(n60, threads=2, gaussian_shortcut=False), n60),
            "exact_1t": (mc(nex, threads=1, model="exact"), nex),
            "exact_2t": (mc(nex, threads=2, model="exact"), nex),
        },
        rounds=rounds,
    )
    print(
        "\nThreads (wall speed-up 2 vs 1; CPU time per sample should stay equal; the machine is shared,"
        " so the wall figure is only meaningful when it is idle)"
    )
    for path in ("gauss6", "linear60", "exact"):
        a, b = thr[f"{path}_1t"], thr[f"{path}_2t"]
        print(
            f"  {path:9s} wall x{a['wall_min'] / b['wall_min']:.2f} (median x{a['wall_med'] / b['wall_med']:.2f}),"
            f" CPU/sample 2t/1t = {b['cpu_min'] / a['cpu_min']:.2f}"
        )

    # Fixed cost of a call and batches of poses.
    rng = np.random.default_rng(0)
    # The batch: 10^4 poses x 10^3 samples against one pose x 10^7 (--quick: 500 poses).
    poses = rng.uniform(-73.21, 126.79, size=(500 if args.quick else 10_000, 3))
    fixed = timing.interleaved(
        {
            # 200 calls in a row per timing (a call repeated, as in a loop over poses), per call
            "n1": (repeat(mc(1, threads=1), 200), 200),
            "n1000": (repeat(mc(1000, threads=1), 200), 200),
            "batch_poses_x1000": (lambda: m.monte_carlo(poses, tol, n=1000, seed=0, threads=1), len(poses) * 1000),
            "one_pose_big": (mc(len(poses) * 1000, threads=1), len(poses) * 1000),
            "batch_poses_x1000_s2": (
                lambda: m.monte_carlo(poses, tol, n=1000, seed=0, threads=1, stream=2),
                len(poses) * 1000,
            ),
            "one_pose_big_s2": (mc(len(poses) * 1000, threads=1, stream=2), len(poses) * 1000),
        },
        rounds=max(rounds, 5),
    )
    per_sample = res["pk_gauss6"]["cpu_min"]
    print("\nFixed cost of a call (Gaussian path, 1 thread)")
    print(
        f"  n = 1: {fixed['n1']['cpu_min'] * 1e6:.1f} us (median {fixed['n1']['cpu_med'] * 1e6:.1f}); n = 1000: "
        f"{fixed['n1000']['cpu_min'] * 1e6:.1f} us = {fixed['n1000']['cpu_min'] * 1e6 - 1000 * per_sample * 1e6:.1f} us"
        f" beyond its samples"
    )
    print(
        f"  {len(poses)} poses x 1000 samples: {fixed['batch_poses_x1000']['cpu_min'] * 1e9:.1f} ns/sample "
        f"vs one pose x "
        f"{len(poses) * 1000}: {fixed['one_pose_big']['cpu_min'] * 1e9:.1f} ns/sample "
        f"(x{fixed['batch_poses_x1000']['cpu_min'] / fixed['one_pose_big']['cpu_min']:.2f}); stream 2: "
        f"{fixed['batch_poses_x1000_s2']['cpu_min'] * 1e9:.1f} vs {fixed['one_pose_big_s2']['cpu_min'] * 1e9:.1f} "
        f"(x{fixed['batch_poses_x1000_s2']['cpu_min'] / fixed['one_pose_big_s2']['cpu_min']:.2f})"
    )

    # Per SIMD dispatch target (a fresh process each, PKMSENS_SIMD forces the target).
    print("\nPer SIMD target (CPU us/sample, min of 3; a child process per target)")
    child = (
        "import json, os, sys; sys.path.insert(0, %r); import timing; import pkmsens; m = pkmsens.Orthoglide(); "
        "t = pkmsens.Tolerances(); mc = lambda **k: (lambda: m.monte_carlo(m.Q2, t, seed=0, threads=1, **k)); "
        "r = timing.interleaved({'gauss6': (mc(n=%d), %d), 'linear60': (mc(n=%d, gaussian_shortcut=False), %d), "
        "'exact': (mc(n=%d, model='exact'), %d), 'gauss6_s2': (mc(n=%d, stream=2), %d), "
        "'linear60_s2': (mc(n=%d, gaussian_shortcut=False, stream=2), %d), "
        "'exact_s2': (mc(n=%d, model='exact', stream=2), %d)}, rounds=3); print(json.dumps(r))"
        % ((str(Path(__file__).resolve().parent),) + (n6 // 2, n6 // 2, n60 // 2, n60 // 2, nex // 2, nex // 2) * 2)
    )
    simd = {}
    import os
    import subprocess

    for target in ("sse2", "avx2", "avx512"):
        env = dict(os.environ, PKMSENS_SIMD=target)
        out = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True, env=env)
        if out.returncode != 0:
            print(f"  {target}: failed ({out.stderr.strip()[-200:]})")
            continue
        simd[target] = json.loads(out.stdout)
        print(
            f"  {target:7s} "
            + "  ".join(f"{k} {v['cpu_min'] * 1e6:.4f}" for k, v in simd[target].items())
            + "   (an unsupported target falls back to the best supported)"
        )

    # The exact model on SIMD lanes against pkmsens' own scalar path (PKMSENS_EXACT_LANES=0: every
    # sample through Machine::pose_error), a child process per setting, alternated.
    lanes_child = (
        "import json, sys; sys.path.insert(0, %r); import timing; import pkmsens; m = pkmsens.Orthoglide(); "
        "t = pkmsens.Tolerances(); r = timing.interleaved({'exact': (lambda: m.monte_carlo(m.Q2, t, n=%d, seed=0, "
        "threads=1, model='exact'), %d), 'exact_s2': (lambda: m.monte_carlo(m.Q2, t, n=%d, seed=0, threads=1, "
        "model='exact', stream=2), %d)}, rounds=3); print(json.dumps(r))"
        % (str(Path(__file__).resolve().parent), nex // 2, nex // 2, nex // 2, nex // 2)
    )
    lanes = {"lanes": [], "scalar": [], "lanes_s2": [], "scalar_s2": []}
    for _ in range(3):
        for name, flag in (("lanes", "1"), ("scalar", "0")):
            env = dict(os.environ, PKMSENS_EXACT_LANES=flag)
            out = subprocess.run([sys.executable, "-c", lanes_child], capture_output=True, text=True, env=env)
            if out.returncode == 0:
                got = json.loads(out.stdout)
                lanes[name].append(got["exact"]["cpu_min"])
                lanes[name + "_s2"].append(got["exact_s2"]["cpu_min"])
    for suffix, what in (("", "stream 1"), ("_s2", "stream 2")):
        if lanes["lanes" + suffix] and lanes["scalar" + suffix]:
            lo, so = sorted(lanes["lanes" + suffix]), sorted(lanes["scalar" + suffix])
            lm, sm = lo[len(lo) // 2], so[len(so) // 2]
            print(
                f"\nExact model ({what}), lanes against pkmsens' own scalar path (CPU us/sample; min / median of 3 "
                f"children): lanes {lo[0] * 1e6:.4f} / {lm * 1e6:.4f}, scalar {so[0] * 1e6:.4f} / "
                f"{sm * 1e6:.4f}: x{so[0] / lo[0]:.2f} (median x{sm / lm:.2f})"
            )

    # Peak memory of a fresh process (VmHWM) against n.
    mem = {}
    for n in (10**5, 10**6, 10**7 if args.quick else 10**8):
        mem[n] = timing.vmhwm_mb(
            f"import pkmsens; m = pkmsens.Orthoglide(); "
            f"m.monte_carlo(m.Q2, pkmsens.Tolerances(), n={n}, seed=0, threads=1)"
        )
    print(
        "\nPeak memory (VmHWM of a fresh process, Gaussian path): "
        + ", ".join(f"n={n:.0e} {v:.0f} MB" for n, v in mem.items())
    )
    out = {
        "per_sample": res,
        "ratios": ratios,
        "threads": thr,
        "fixed": fixed,
        "vmhwm_mb": mem,
        "simd": simd,
        "exact_lanes": lanes,
    }
    if args.json:
        args.json.write_text(json.dumps(out, indent=1, default=float))
    return out


if __name__ == "__main__":
    main()
