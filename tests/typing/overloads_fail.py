"""mypy --strict must reject exactly the lines marked "# error" (scripts/check_types.sh): wrong
uses of the single-pose and batch overloads are type errors."""

import pkmsens

m = pkmsens.Orthoglide()
tol = pkmsens.Tolerances()
grid = m.workspace_grid(3)

single: float = m.probability(grid, tol)[0]  # error
batch: list[pkmsens.MonteCarloResult] = m.monte_carlo(m.Q2, tol, n=10)  # error
inside: bool = m.contains(grid)  # error
m.monte_carlo(m.Q2, tol, n=10)[0]  # error
m.inverse_kinematics(tol)  # error
ok: float = m.probability(m.Q2, tol)[1]
m.identify(None)  # error
m.monte_carlo(m.Q2, tol, n=10, seed=1.5)  # error
pkmsens.Tolerances(angle="0.5")  # error
