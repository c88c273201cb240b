"""mypy --strict must accept this file (scripts/check_types.sh): the overloads of the pose-batched
methods resolve to the single result for one pose, to the batched result for a batch, and to the
union of the two for an array whose shape the type checker does not know."""

from typing import Any, assert_type

import numpy as np
import numpy.typing as npt

import pkmsens
from pkmsens._typing import Array, Array1, Array2, Array3, BoolArray1, Point, PoseGrid

MC = pkmsens.MonteCarloResult

m = pkmsens.Orthoglide()
tol = pkmsens.Tolerances()
one = m.Q2  # a named point
assert_type(one, Point)
assert_type(m.point("Q1"), Point)
grid = m.workspace_grid(3)  # a batch
assert_type(grid, PoseGrid)

# One pose (a named point, a list or a tuple of numbers) -> the single result.
assert_type(m.inverse_kinematics(one), Array1)
assert_type(m.inverse_kinematics([0.0, 0.0, 0.0]), Array1)
assert_type(m.forward_kinematics((100.0, 100.0, 100.0)), Array1)
assert_type(m.linkage_sensitivity(one), Array2)
assert_type(m.raw_jacobian(one), Array2)
assert_type(m.mu(one), Array1)
assert_type(m.probability(one, tol), tuple[float, float])
assert_type(m.probability(one, tol, position=0.1, orientation=None), tuple[float, float])
assert_type(m.quantile(one, tol, 0.99), tuple[float, float])
assert_type(m.contains(one), bool)
assert_type(m.monte_carlo(one, tol, n=10), MC)
assert_type(m.pose_error(one, np.zeros(60)), tuple[Array1, Array1])

# A batch (a pose grid or a list of triples) -> the batched result.
assert_type(m.inverse_kinematics(grid), Array2)
assert_type(m.inverse_kinematics([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]), Array2)
assert_type(m.linkage_sensitivity(grid), Array3)
assert_type(m.nu(grid), Array2)
assert_type(m.probability(grid, tol), tuple[Array1, Array1])
assert_type(m.contains(grid), BoolArray1)
assert_type(m.monte_carlo(grid, tol, n=10), list[MC])

# An array of unknown shape -> the union, until it is said what it is.
unknown: npt.NDArray[np.float64] = np.asarray(grid)
assert_type(m.inverse_kinematics(unknown), Array)
assert_type(m.probability(unknown, tol), tuple[Any, Any])
assert_type(m.monte_carlo(unknown, tol, n=10), MC | list[MC])
assert_type(m.monte_carlo(Point(unknown[0]), tol, n=10), MC)
assert_type(m.monte_carlo(PoseGrid(unknown), tol, n=10), list[MC])

# Used as their types say.
p_position: float = m.probability(one, tol)[0]
first: float = m.monte_carlo(grid, tol, n=10)[0].p_position

# issue 27: every kind of seed numpy has; the machine's default thresholds
r_gen: pkmsens.MonteCarloResult = m.monte_carlo(m.Q2, tol, n=10, seed=np.random.default_rng(1))
r_ss: pkmsens.MonteCarloResult = m.monte_carlo(m.Q2, tol, n=10, seed=np.random.SeedSequence(1))
r_none: pkmsens.MonteCarloResult = m.monte_carlo(m.Q2, tol, n=10, seed=None, position="machine")
