"""The report's curves of the paper's results against the dimensions (analysis.dimension_sweep)."""

import numpy as np
import pytest

import pkmsens
from pkmsens.report import analysis as A


def test_nu_dl_at_O_is_sqrt3_over_d():
    m = pkmsens.Orthoglide()
    R = A.dimension_sweep(m, np.array([0.8, 1.0, 1.25]))
    d = R["d"]["value"]
    np.testing.assert_allclose(d, 80.0 * np.array([0.8, 1.0, 1.25]))
    # closed form of the small-angle index at O: one unit 1/d per leg, three legs
    np.testing.assert_allclose(R["d"]["nu_dl_O"], np.sqrt(3) / d, rtol=1e-9)
    # the other dimensions leave it alone
    for dim in ("a", "L", "r"):
        np.testing.assert_allclose(R[dim]["nu_dl_O"], np.sqrt(3) / 80.0, rtol=1e-9)
    # the paper's nu (the angle of Rz Ry Rx of the per-axis values 1/d) is not sqrt(3)/d
    c = 1 / 80.0
    Rx = np.array([[1, 0, 0], [0, np.cos(c), -np.sin(c)], [0, np.sin(c), np.cos(c)]])
    Ry = np.array([[np.cos(c), 0, np.sin(c)], [0, 1, 0], [-np.sin(c), 0, np.cos(c)]])
    Rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    assert m.nu(m.O)[A.NU_NAMES.index("dl")] == pytest.approx(np.arccos((np.trace(Rz @ Ry @ Rx) - 1) / 2), rel=1e-9)


def test_worst_case_against_the_dimensions_by_a_vertex_search():
    # the exact worst case at Q2 of a scaled machine against the best of the box's vertices sampled
    # through the raw Jacobian, and mu_dthAy against its definition (docs/math.md#sensitivity-indices)
    m = pkmsens.Orthoglide()
    f = np.array([0.9, 1.1])
    R = A.dimension_sweep(m, f)
    t = np.array([(0.03 * np.pi / 180 if lab.startswith("dth") else 0.05) for lab in pkmsens.RAW_PARAMETERS])
    rng = np.random.default_rng(0)
    for dim in ("a", "L"):
        for i, fi in enumerate(f):
            dims = dict(m.dimensions)
            dims[dim] = m.dimensions[dim] * fi
            mm = pkmsens.Orthoglide(**dims)
            J = mm.raw_jacobian(mm.Q2)[:3]
            # the vertex t * sign(J^T u) is the maximiser of u . (J e): over many directions u it reaches
            # the maximum of |J e| over the box (a zonotope's support points are its vertices)
            U = rng.standard_normal((4000, 3))
            U /= np.linalg.norm(U, axis=1, keepdims=True)
            E = np.sign(U @ J) * t
            sampled = np.max(np.linalg.norm(E @ J.T, axis=1))
            assert sampled <= R[dim]["wc_position"][i] + 1e-12
            assert sampled >= (1 - 2e-3) * R[dim]["wc_position"][i]
            Jp = mm.dvm(mm.Q2).J
            cols = [pkmsens.POSITION_PARAMETERS.index(f"dthAy{k}") for k in (1, 2, 3)]
            assert R[dim]["mu_dthAy_Q2"][i] == pytest.approx(np.sqrt(np.sum(Jp[:, cols] ** 2)), rel=1e-12)
    # a longer lever arm (larger a) raises the position worst case; the orientation one does not move
    assert R["a"]["wc_position"][1] > R["a"]["wc_position"][0]
    assert R["a"]["wc_orientation"][1] == pytest.approx(R["a"]["wc_orientation"][0], rel=1e-9)
