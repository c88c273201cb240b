"""Benchmark of the calibration (every figure measured in this one run; CPU time, BLAS pinned to
one thread, repetitions interleaved, min and median reported):

* identification of all identifiable parameters of the Orthoglide from 100 and from 1000 position
  measurements (targets 20 ms and 200 ms), against the baseline of one exact-model evaluation of
  the same measurements (forward kinematics of the real machine, no Jacobian);
* identifiability of 10^4 candidate poses (target 0.5 s) and design of 30 of them (target 2 s);
* the delta-printer comparison: RMS 3-D position error over the bed (z = 0 and 60 mm) after
  pkmsens' calibration with a prior / after the 9-parameter firmware-style fit of the same data
  (target <= 0.6).

    python bench/bench_calibration.py [--quick]

Prints the figures; asserts nothing.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

import pkmsens  # noqa: E402
from pkmsens import calibration_study as cs  # noqa: E402


def timed(fns: dict, repeats: int) -> dict:
    """CPU time of each function, repetitions interleaved: {name: (min, median)} in seconds."""
    times = {k: [] for k in fns}
    for _ in range(repeats):
        for k, fn in fns.items():
            t0 = time.process_time()
            fn()
            times[k].append(time.process_time() - t0)
    return {k: (min(t), float(np.median(t))) for k, t in times.items()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer repetitions and printers")
    ap.add_argument("--json", default=None, help="also write the figures to this JSON file")
    args = ap.parse_args(argv)
    reps = 3 if args.quick else 7
    m = pkmsens.Orthoglide()
    rng = np.random.default_rng(0)
    tol = pkmsens.Tolerances(length=0.05, angle=np.deg2rad(0.03))
    e = rng.normal(size=60) * tol.sigma
    real = m.with_errors(e)
    grid = m.calibration_grid(22)  # 10648 candidate poses
    res = {}

    meas = {}
    for n in (100, 1000):
        idx = rng.choice(len(grid), n, replace=False)
        meas[n] = real.measure("position", m.inverse_kinematics(grid[idx]), noise=0.005, seed=n)
    fit = m.identify(meas[100])
    res["identify_iterations_100"] = fit.iterations
    res["identify_rank"] = fit.identifiability.rank
    fns = {}
    for n in (100, 1000):
        fns[f"identify_{n}"] = lambda n=n: m.identify(meas[n])
        fns[f"evaluate_{n}"] = lambda n=n: real.forward_kinematics(meas[n].rho)
    t = timed(fns, reps)
    for n in (100, 1000):
        res[f"identify_{n}_s"] = t[f"identify_{n}"]
        res[f"evaluate_{n}_s"] = t[f"evaluate_{n}"]
        res[f"identify_{n}_over_evaluate"] = t[f"identify_{n}"][0] / t[f"evaluate_{n}"][0]

    cand = grid[:10_000]
    cand_meas = m.with_errors(np.zeros(60)).measure("position", m.inverse_kinematics(cand), sigma=1.0)
    t = timed(
        {
            "identifiability_1e4": lambda: m.identifiability(cand_meas),
            "design_30_of_1e4": lambda: m.design_calibration(cand, kind="position", k=30),
            "fk_1e4": lambda: real.forward_kinematics(cand_meas.rho),
        },
        max(2, reps // 2),
    )
    res.update({f"{k}_s": val for k, val in t.items()})
    res["identifiability_over_fk"] = t["identifiability_1e4"][0] / t["fk_1e4"][0]

    pr = cs.printer_study(printers=5 if args.quick else 20, seed=0)
    res["printer_ratio"] = pr["ratio"]
    res["printer_ratio_mean_of_ratios"] = pr["ratio_mean"]
    res["printer_rms_before_mm"] = float(np.mean(pr["rms_before"]))
    res["printer_rms_fw6_mm"] = float(np.mean(pr["rms_fw6"]))
    res["printer_rms_fw9_mm"] = float(np.mean(pr["rms_fw9"]))
    res["printer_rms_pkmsens_mm"] = float(np.mean(pr["rms_ours"]))
    res["printer_ratio_vs_fw6"] = res["printer_rms_pkmsens_mm"] / res["printer_rms_fw6_mm"]
    res["printers"] = len(pr["rms_ours"])

    targets = {
        "identify_100_s": 0.020,
        "identify_1000_s": 0.200,
        "identifiability_1e4_s": 0.5,
        "design_30_of_1e4_s": 2.0,
    }
    for k, val in res.items():
        if isinstance(val, tuple):
            extra = (
                f"   (target {targets[k] * 1e3:g} ms: {'met' if val[0] <= targets[k] else 'MISSED'})"
                if k in targets
                else ""
            )
            print(f"{k:34s} min {val[0] * 1e3:9.2f} ms   median {val[1] * 1e3:9.2f} ms{extra}")
        else:
            print(f"{k:34s} {val:.4g}" if isinstance(val, float) else f"{k:34s} {val}")
    print(
        f"printer comparison: pkmsens / firmware-9 RMS ratio {res['printer_ratio']:.3f} (target <= 0.6: "
        f"{'met' if res['printer_ratio'] <= 0.6 else 'MISSED'})"
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
