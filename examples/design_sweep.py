"""Design sweep on a Dask cluster: which Orthoglide (bar length L, guide offset a) keeps the worst
position error over its workspace smallest, for the paper's tolerances?

    python examples/design_sweep.py [--out sweep.png] [--quick] [--address tcp://host:8786] [--workers N]

Every (L, a) of the grid is evaluated at every pose of a workspace grid (the exact worst case over
the tolerance box, max |dp| in mm), one task per design, on a LocalCluster (or the scheduler at
--address). The figure shows the worst error over the workspace per design, the best design
marked, and the map of its worst-case error on the workspace's mid-plane. Needs
pip install pkmsens[dask,report].
"""

from __future__ import annotations

import argparse
import time

import matplotlib

matplotlib.use("Agg")  # a script may choose the backend
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import pkmsens  # noqa: E402
import pkmsens.distributed as pkd  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="design_sweep.png", help="the figure (PNG)")
    ap.add_argument("--quick", action="store_true", help="a small grid (for tests)")
    ap.add_argument("--address", default=None, help="a Dask scheduler address (default: a LocalCluster)")
    ap.add_argument("--workers", type=int, default=2, help="workers of the LocalCluster")
    args = ap.parse_args(argv)

    m = pkmsens.Orthoglide()
    tol = pkmsens.Tolerances(length=0.05, angle=np.deg2rad(0.03))
    k = 3 if args.quick else 9
    L = np.linspace(0.8, 1.2, k) * m.L
    a = np.linspace(m.a - 60.0, m.a + 60.0, k)  # the guide offset |O A_i| (default r + L + 73.21)
    poses = m.workspace_grid(3 if args.quick else 7)

    t0 = time.perf_counter()
    if args.address is None:
        with pkd.local_client(n_workers=args.workers) as client:
            sweep = pkd.design_sweep("orthoglide", {"L": L, "a": a}, poses, tol, client=client)
    else:
        sweep = pkd.design_sweep("orthoglide", {"L": L, "a": a}, poses, tol, address=args.address)
    elapsed = time.perf_counter() - t0

    best = sweep.best("position")
    worst = sweep.worst_position.reshape(len(L), len(a))
    masked = np.where(sweep.reachable.all(axis=1).reshape(worst.shape), worst, np.nan)
    print(
        f"{len(sweep.designs)} designs x {len(poses)} poses in {elapsed:.1f} s; best: L = {best['L']:.2f} mm, "
        f"a = {best['a']:.2f} mm, worst |dp| = {np.nanmin(masked) * 1000:.1f} um"
    )

    mb = pkmsens.Orthoglide(**best)
    lo, hi = mb.workspace
    x = np.linspace(lo[0], hi[0], 21 if not args.quick else 7)
    X, Y = np.meshgrid(x, x, indexing="ij")
    plane = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, 0.5 * (lo[2] + hi[2]))])
    wc = mb.worst_case(plane, tol).position.reshape(X.shape)

    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4.4))
    im = ax0.pcolormesh(L, a, masked.T * 1000, shading="nearest")
    ax0.plot(best["L"], best["a"], "r*", ms=14, label="best")
    ax0.set(xlabel="bar length L (mm)", ylabel="guide offset a (mm)", title="worst |dp| over the workspace")
    ax0.legend()
    fig.colorbar(im, ax=ax0, label="um")
    im1 = ax1.pcolormesh(X, Y, wc * 1000, shading="nearest")
    ax1.set(
        xlabel="x (mm)",
        ylabel="y (mm)",
        title=f"best design (L = {best['L']:.0f}, a = {best['a']:.0f} mm): worst |dp| at mid-height",
        aspect="equal",
    )
    fig.colorbar(im1, ax=ax1, label="um")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    plt.close(fig)
    print(f"figure: {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
