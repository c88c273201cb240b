"""Timing helpers shared by the benchmarks: CPU time, interleaved repetitions, min and median.

On a shared machine the wall time of a run depends on what else runs; the CPU time of the
process (all its threads) is the work the run cost. ``interleaved`` runs every case once per
round, round after round, so that a burst of load hits all cases alike, and reports the min
and the median over the rounds. ``pin_blas`` must run before numpy is imported.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time


def pin_blas() -> None:
    """One BLAS/OpenMP thread for the numpy baselines (set before numpy is imported)."""
    for var in (
        "OMP_NUM_THREADS",
        "OPENBLAS_NUM_THREADS",
        "MKL_NUM_THREADS",
        "BLIS_NUM_THREADS",
        "NUMEXPR_NUM_THREADS",
        "VECLIB_MAXIMUM_THREADS",
    ):
        os.environ[var] = "1"


def cpu_and_wall(fn):
    """(process CPU seconds, wall seconds) of one call of fn()."""
    c0, w0 = time.process_time(), time.perf_counter()
    fn()
    return time.process_time() - c0, time.perf_counter() - w0


def interleaved(cases: dict, rounds: int = 3, warmup: bool = True) -> dict:
    """cases: name -> (fn, units). Returns name -> dict(cpu_min, cpu_med, wall_min, wall_med)
    in seconds per unit, from `rounds` interleaved rounds (each case once per round)."""
    if warmup:
        for fn, _ in cases.values():
            fn()
    cpu = {k: [] for k in cases}
    wall = {k: [] for k in cases}
    for _ in range(rounds):
        for name, (fn, units) in cases.items():
            c, w = cpu_and_wall(fn)
            cpu[name].append(c / units)
            wall[name].append(w / units)
    return {
        k: {
            "cpu_min": min(cpu[k]),
            "cpu_med": statistics.median(cpu[k]),
            "wall_min": min(wall[k]),
            "wall_med": statistics.median(wall[k]),
        }
        for k in cases
    }


def vmhwm_mb(code: str) -> float:
    """Peak resident memory (VmHWM, MB) of a fresh Python process that runs `code`."""
    prog = (
        code
        + "\nfor _l in open('/proc/self/status'):\n    if _l.startswith('VmHWM'):\n"
        + "        print(int(_l.split()[1]) / 1024)\n"
    )
    out = subprocess.run([sys.executable, "-c", prog], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])
