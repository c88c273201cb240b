"""Benchmark of the foundation: C + J_raw + J_theta_raw per pose, pkmsens against the plain
numpy implementation of the same formulas (docs/math.md) (bench/numpy_baseline.py), in one run.

    python bench/bench_foundation.py [--n 100000] [--cpp build/cpp/bench/bench_kinematics]

Prints CPU seconds per pose (interleaved rounds, min and median; numpy on one BLAS thread)
and the ratios; asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import timing  # noqa: E402

timing.pin_blas()

import numpy as np  # noqa: E402
import numpy_baseline as nb  # noqa: E402

import pkmsens  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--cpp", type=Path, default=ROOT / "build" / "cpp" / "bench" / "bench_kinematics")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    P = rng.uniform(-73.21, 126.79, size=(args.n, 3))
    m = pkmsens.Orthoglide()

    one = P[:1]
    r = timing.interleaved(
        {
            "np": (lambda: nb.batch_jacobians(P), args.n),
            "py": (lambda: (m.linkage_sensitivity(P), m.raw_jacobian(P)), args.n),
            "np_one": (lambda: [nb.batch_jacobians(one) for _ in range(200)], 200),
            "py_one": (lambda: [(m.linkage_sensitivity(one[0]), m.raw_jacobian(one[0])) for _ in range(2000)], 2000),
        },
        rounds=3,
    )
    t_np, t_py, t_np_one, t_py_one = (r[k]["cpu_min"] for k in ("np", "py", "np_one", "py_one"))
    res = {
        "n": args.n,
        "numpy_batch_s_per_pose": t_np,
        "pkmsens_python_batch_s_per_pose": t_py,
        "numpy_one_pose_s": t_np_one,
        "pkmsens_python_one_pose_s": t_py_one,
    }
    if args.cpp.exists():
        out = json.loads(
            subprocess.run([str(args.cpp), str(args.n)], capture_output=True, text=True, check=True).stdout
        )
        res["cpp_one_pose_s"] = out["one_pose_ns"] * 1e-9
        res["cpp_batch_s_per_pose"] = out["batch_ns_per_pose"] * 1e-9
    print(f"C + J_raw + J_theta_raw, N = {args.n} random poses of C_u")
    print(f"  numpy (vectorised batch)        {t_np * 1e6:9.3f} us/pose")
    print(f"  pkmsens from Python (batch)     {t_py * 1e6:9.3f} us/pose   numpy/pkmsens = {t_np / t_py:7.1f}x")
    if "cpp_batch_s_per_pose" in res:
        c = res["cpp_batch_s_per_pose"]
        print(f"  pkmsens C++ loop (batch)        {c * 1e6:9.3f} us/pose   numpy/C++     = {t_np / c:7.1f}x")
        print(f"  pkmsens C++ at one pose         {res['cpp_one_pose_s'] * 1e6:9.3f} us/pose")
    print(
        f"  one pose: numpy {t_np_one * 1e6:.1f} us, pkmsens from Python {t_py_one * 1e6:.1f} us "
        f"(ratio {t_np_one / t_py_one:.1f}x; Python call overhead included)"
    )
    print(json.dumps(res))
    return res


if __name__ == "__main__":
    main()
