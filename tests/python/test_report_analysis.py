"""The report's analyses against independent computations."""

import numpy as np
import pytest

import pkmsens
from pkmsens.report import analysis as A

pytest.importorskip("scipy")


def _brute_force(m, n=41):
    """rho over a dense grid of the cube that contains every coordinate where an interior extremum
    of rho_i can lie: the grid of each axis, plus 0 and the coordinates of the machine's named points."""
    lo, hi = m.workspace
    axes = []
    for k in range(3):
        extra = [0.0] + [float(m.points[name][k]) for name in m.points]
        extra = [x for x in extra if lo[k] <= x <= hi[k]]
        axes.append(np.union1d(np.linspace(lo[k], hi[k], n), extra))
    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    rho = m.inverse_kinematics(np.column_stack([X.ravel(), Y.ravel(), Z.ravel()]))
    return float(rho.min()), float(rho.max())


@pytest.mark.parametrize("dims", [{}, {"L": 400.0}, {"a": 600.0}])
def test_stroke_is_exact(dims):
    # The report's machine is the Orthoglide (its workspace is a box; the linear Delta's box has
    # unreachable corners), at the paper's and at other dimensions.
    m = pkmsens.Orthoglide(**dims)
    lo, hi = A.stroke(m)
    blo, bhi = _brute_force(m)
    # The search is at least as good as the dense grid, and no better than what exists (it
    # returns values of rho at points inside the cube).
    assert lo <= blo + 1e-9 and hi >= bhi - 1e-9
    assert lo >= blo - 0.05 and hi <= bhi + 0.05  # the grid is dense: its extremes are close


def test_orthoglide_stroke_starts_at_zero_inside_a_face():
    # a = r + L + 73.21 puts rho_1 = 0 at (-73.21, 0, 0) (docs/math.md#machine-model): the minimum
    # over the cube is 0 there, not at the corner Q1 (1.74 mm), which a corner sample reports.
    m = pkmsens.Orthoglide()
    lo, hi = A.stroke(m)
    x0 = float(m.workspace[0][0])
    assert m.inverse_kinematics(np.array([x0, 0.0, 0.0]))[0] == pytest.approx(0.0, abs=1e-9)
    assert lo == pytest.approx(0.0, abs=1e-7)
    assert float(m.inverse_kinematics(m.Q1).min()) > 1.0  # the corner is not the minimum
    assert hi == pytest.approx(float(m.inverse_kinematics(m.Q2).max()), abs=1e-9)


def test_grids_are_bounded():
    """Grid sizes are bounded everywhere a grid is built from a count (hardening: a grid of 2000
    per axis asked for 60 GiB): a clear error instead of a MemoryError."""
    m = pkmsens.Orthoglide()
    for build in (m.workspace_grid, m.calibration_grid):
        with pytest.raises(ValueError, match="<= 201"):
            build(2000)
        assert len(build(3)) == 27
