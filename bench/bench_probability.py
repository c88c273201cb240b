"""Benchmark of the closed-form probabilities at many thresholds (docs/math.md#closed-form-probability):
``m.probability(p, tol, thresholds)`` for 100 position thresholds against one threshold, and
against the baseline that computes the same numbers one threshold at a time (one core call per
threshold, each computing both probabilities: what ``m.probability`` did before it made one
crossing), all measured in this run.

    python bench/bench_probability.py [--rounds 7]

Prints CPU microseconds per call (interleaved rounds, min and median; BLAS on one thread) and
the ratios; asserts nothing. Most of the time of many thresholds is the generalized chi-square CDF
itself (one Laplace inversion per threshold, gchisq.hpp), which no sharing removes.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import timing  # noqa: E402

timing.pin_blas()

import numpy as np  # noqa: E402

import pkmsens  # noqa: E402
from pkmsens import _core  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args(argv)
    m = pkmsens.Orthoglide()
    tol = pkmsens.Tolerances()
    P = np.ascontiguousarray(np.atleast_2d(m.Q2), dtype=float)
    th = np.linspace(0.05, 0.5, 100)

    def one_at_a_time():  # the baseline: the same numbers, one crossing per threshold
        return np.array([_core.probability(m._core, P, *tol._args(), float(x), 0.0)[0, 0] for x in th])

    new = m.probability(m.Q2, tol, th, None)[0]
    assert np.array_equal(new, one_at_a_time()), "the two disagree"
    reps = {"one": 200, "hundred": 5, "baseline": 5}
    cases = {
        "one threshold": (lambda: [m.probability(m.Q2, tol, 0.3, None) for _ in range(reps["one"])], reps["one"]),
        "100 thresholds": (
            lambda: [m.probability(m.Q2, tol, th, None) for _ in range(reps["hundred"])],
            reps["hundred"],
        ),
        "100 thresholds, one at a time (baseline)": (
            lambda: [one_at_a_time() for _ in range(reps["baseline"])],
            reps["baseline"],
        ),
    }
    r = timing.interleaved(cases, rounds=args.rounds)
    for name, v in r.items():
        print(f"{name:42s} min {v['cpu_min'] * 1e6:9.1f} us   median {v['cpu_med'] * 1e6:9.1f} us")
    one, hundred, base = (r[k]["cpu_min"] for k in cases)
    print(f"100 thresholds / one threshold            {hundred / one:6.2f}  (issue 22's target: 2)")
    print(f"baseline / 100 thresholds                 {base / hundred:6.2f}")
    print(f"100 thresholds per threshold              {hundred / 100 * 1e6:6.1f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
