"""pkmsens.distributed on a LocalCluster against one process (wall-clock time: the cluster's point
is to use several processes, so CPU time of the caller says nothing).

    python bench/bench_distributed.py [--workers 2] [--repeat 3]

Runs (a) an exact-model Monte Carlo at 8 poses of the workspace and (b) a design sweep of 9
(L, a) designs x 125 poses (exact worst case), each in one process with one thread, in one
process with `workers` threads (Monte Carlo only), and on a LocalCluster of `workers` processes of
one thread (its start-up timed apart); repetitions interleaved, min and median printed with the
ratio to one process. The results are checked equal (bit for bit) on the way.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import pkmsens  # noqa: E402
import pkmsens.distributed as pkd  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--samples", type=int, default=20_000, help="exact samples per pose")
    args = ap.parse_args()

    m = pkmsens.Orthoglide()
    tol = pkmsens.Tolerances()
    P = m.workspace_grid(2)  # 8 poses
    grid = {"L": [290.0, 310.58, 330.0], "a": [m.a - 20, m.a, m.a + 20]}
    Q = m.workspace_grid(5)

    t0 = time.perf_counter()
    with pkd.local_client(n_workers=args.workers) as client:
        startup = time.perf_counter() - t0
        runs = {
            "MC exact, 1 process x 1 thread": lambda: m.monte_carlo(P, tol, n=args.samples, model="exact", threads=1),
            f"MC exact, 1 process x {args.workers} threads": lambda: m.monte_carlo(
                P, tol, n=args.samples, model="exact", threads=args.workers
            ),
            f"MC exact, LocalCluster {args.workers} processes": lambda: pkd.monte_carlo(
                m, P, tol, n=args.samples, model="exact", client=client
            ),
            "sweep 9 designs x 125 poses, 1 process": lambda: [
                pkmsens.Orthoglide(L=L, a=a).worst_case(Q, tol) for L in grid["L"] for a in grid["a"]
            ],
            f"sweep 9 designs x 125 poses, LocalCluster {args.workers} processes": lambda: pkd.design_sweep(
                "orthoglide", grid, Q, tol, client=client
            ),
        }
        times = {k: [] for k in runs}
        out = {}
        for _ in range(args.repeat):
            for k, f in runs.items():
                t = time.perf_counter()
                out[k] = f()
                times[k].append(time.perf_counter() - t)
    keys = list(runs)
    assert all(a == b for a, b in zip(out[keys[0]], out[keys[2]])), "Monte Carlo results differ"
    sweep = out[keys[4]]
    ref = np.array([w.position for w in out[keys[3]]])
    assert np.array_equal(sweep.position, ref), "design sweep results differ"

    print(f"LocalCluster start-up ({args.workers} processes): {startup:.2f} s")
    print(f"{'run':58s} {'min s':>8s} {'median s':>9s} {'ratio':>7s}")
    base = {"MC": min(times[keys[0]]), "sweep": min(times[keys[3]])}
    for k in keys:
        b = base["MC" if k.startswith("MC") else "sweep"]
        print(f"{k:58s} {min(times[k]):8.3f} {statistics.median(times[k]):9.3f} {min(times[k]) / b:7.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
