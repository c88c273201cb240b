"""Benchmark of the tolerance synthesis (allocate_tolerances); every ratio is measured in this run.

The problem of the issue: 0.05 mm at 99 % over the whole declared workspace, 20 type groups,
reciprocal cost, for the Orthoglide and the linear Delta. Printed:

* time of one allocation (CPU seconds of the process and wall seconds, min and median over
  interleaved rounds; the exact-model Monte Carlo check of 20000 samples per active pose included),
  against the target of 10 s, and against a hand-written scipy version of the same problem
  (SLSQP on log t with the closed-form probability at every grid pose as constraints and
  finite-difference gradients, as a notebook user would write it; --no-naive skips it);
* the cost ratio against uniform scaling (target <= 0.8) and the feasibility on a finer grid
  (the largest 99 % quantile of |dp| over a 21^3 grid or 21-level cylinder grid, over eps);
* the worst-case allocation (probability=None) from a second start and on a finer grid: the
  relative differences of the cost (a convex program: they must agree within 1 %).

    python bench/bench_synthesis.py [--quick] [--rounds 3] [--json out.json]

BLAS on one thread. Asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import timing  # noqa: E402

timing.pin_blas()

import numpy as np  # noqa: E402
from scipy.optimize import minimize  # noqa: E402

import pkmsens  # noqa: E402

EPS, PROB = 0.05, 0.99
REF = np.where([s.startswith("dth") for s in pkmsens.RAW_PARAMETERS], math.radians(0.03), 0.05)
TYPES = list(dict.fromkeys(s[:-1] for s in pkmsens.RAW_PARAMETERS))
A = np.array([[1.0 if s[:-1] == t else 0.0 for t in TYPES] for s in pkmsens.RAW_PARAMETERS])  # (60, 20)


def naive(m, grid):
    """The hand-written version: uniform scaling by bisection, then SLSQP with one constraint per grid pose."""

    def pmin(t):
        return m.probability(grid, pkmsens.Tolerances(values=t), position=EPS, orientation=None)[0]

    lo, hi = 1e-3, 10.0
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if pmin(mid * REF).min() >= PROB else (lo, mid)
    x0 = np.log(lo * (A.T @ REF) / A.sum(axis=0))
    ref_g = A.T @ REF

    def cost(u):
        return float(np.sum(ref_g / np.exp(u)))

    res = minimize(
        cost,
        x0,
        method="SLSQP",
        bounds=[(math.log(r / 100), math.log(r * 100)) for r in REF @ A / A.sum(0)],
        constraints=[{"type": "ineq", "fun": lambda u: pmin(A @ np.exp(u)) - PROB}],
        options={"maxiter": 100, "ftol": 1e-10},
    )
    return cost(res.x), lo


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="one round, no naive version (a rough run)")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds (>= 3 unless --quick)")
    ap.add_argument("--no-naive", action="store_true", help="skip the hand-written scipy version")
    ap.add_argument("--json", type=Path, help="also write the figures to this file")
    args = ap.parse_args(argv)
    rounds = 1 if args.quick else max(3, args.rounds)
    machines = {"orthoglide": pkmsens.Orthoglide(), "linear_delta": pkmsens.LinearDelta()}
    results, out = {}, {}

    cases = {}
    for name, m in machines.items():
        cases[f"{name} allocate"] = (
            lambda m=m, name=name: results.__setitem__(name, m.allocate_tolerances(position=EPS, probability=PROB)),
            1,
        )
        if not (args.quick or args.no_naive):
            grid = m.workspace_grid(11)
            cases[f"{name} hand-written scipy"] = (
                lambda m=m, grid=grid, name=name: results.__setitem__(name + " naive", naive(m, grid)),
                1,
            )
    times = timing.interleaved(cases, rounds=rounds, warmup=False)

    print(
        f"Allocation: |dp| <= {EPS} mm at {PROB:.0%} over the workspace, 20 type groups, reciprocal cost "
        f"({rounds} interleaved rounds; CPU s of the process, wall s)"
    )
    print(f"{'case':34s} {'CPU min':>9s} {'CPU med':>9s} {'wall min':>9s} {'wall med':>9s}")
    for k, t in times.items():
        print(f"{k:34s} {t['cpu_min']:9.3f} {t['cpu_med']:9.3f} {t['wall_min']:9.3f} {t['wall_med']:9.3f}")
    print()
    for name, m in machines.items():
        a = results[name]
        t = times[f"{name} allocate"]
        fine = m.workspace_grid(21)
        q = m.quantile(fine, a.tolerances, PROB)[0]
        row = {
            "cpu_min_s": t["cpu_min"],
            "cpu_median_s": t["cpu_med"],
            "wall_min_s": t["wall_min"],
            "wall_median_s": t["wall_med"],
            "cost": a.cost,
            "baseline_cost": a.baseline.cost,
            "cost_ratio": a.cost_ratio,
            "iterations": a.iterations,
            "active_poses": len(a.active_poses),
            "fine_grid_max_over_eps": float(q.max() / EPS),
            "fine_grid_poses": len(fine),
            "check_holds": a.check.holds,
        }
        print(
            f"{name}: cost {a.cost:.2f} / uniform {a.baseline.cost:.2f} = ratio {a.cost_ratio:.3f} (target <= 0.8); "
            f"{a.iterations} iterations, {len(a.active_poses)} active poses; finer grid ({len(fine)} poses): "
            f"max 99 % quantile / eps = {q.max() / EPS:.6f}; "
            f"Monte Carlo check {'holds' if a.check.holds else 'FAILS'}; "
            f"time {t['wall_med']:.2f} s wall, {t['cpu_med']:.2f} s CPU (target <= 10 s)"
        )
        if f"{name} naive" in results:
            c_naive, _ = results[f"{name} naive"]
            tn = times[f"{name} hand-written scipy"]
            row.update(
                naive_cost=c_naive,
                naive_cpu_median_s=tn["cpu_med"],
                naive_over_pkmsens_cpu=tn["cpu_med"] / t["cpu_med"],
            )
            print(
                f"  hand-written scipy: cost {c_naive:.2f} (pkmsens {a.cost:.2f}), "
                f"{tn['cpu_med']:.2f} s CPU = {tn['cpu_med'] / t['cpu_med']:.1f}x pkmsens"
            )
        out[name] = row

    print("\nWorst-case allocation (convex): second start and finer grid")
    for name, m in machines.items():
        a = m.allocate_tolerances(position=EPS, probability=None, check_samples=2000)
        b = m.allocate_tolerances(
            position=EPS, probability=None, check_samples=2000, start={g: 5 * x for g, x in a.groups.items()}
        )
        c = m.allocate_tolerances(position=EPS, probability=None, check_samples=2000, grid=16)
        wc = m.worst_case(m.workspace_grid(21), a.tolerances).position
        d_start, d_grid = b.cost / a.cost - 1, c.cost / a.cost - 1
        print(
            f"{name}: cost {a.cost:.3f} (ratio to uniform {a.cost_ratio:.3f}); second start {b.cost:.3f} "
            f"({d_start:+.2e}); grid 16 {c.cost:.3f} ({d_grid:+.2e}); finer grid max worst case / eps "
            f"{wc.max() / EPS:.6f}"
        )
        out[name + " worst_case"] = {
            "cost": a.cost,
            "cost_ratio": a.cost_ratio,
            "second_start_rel": d_start,
            "finer_grid_rel": d_grid,
            "fine_grid_max_over_eps": float(wc.max() / EPS),
        }
    if args.json:
        args.json.write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
