"""Statement 12 (the report's check of the paper's assumption that Q2 bounds C_u) against a numpy
re-implementation of the linkage model C = -A^-1 B on a dense grid (docs/math.md#linkage-method)."""

import numpy as np
import pytest

import pkmsens
from pkmsens.report import analysis as A
from pkmsens.report import checks

pytest.importorskip("scipy")

LO, HI = -73.21, 126.79


def linkage_C(P, a=414.79, L=310.58, r=31.0):
    """C = -A^-1 B for the Orthoglide written from the implicit equations F_i = |C_i - B_i|^2 - L_i^2
    (B_1 = (-a + rho, h, k), C_1 = P - (r, 0, 0), legs 2 and 3 by the axis permutation)."""
    P = np.atleast_2d(P)
    n = len(P)
    Cm = np.zeros((n, 3, 18))
    # per leg: axis along the guide, the axes of h and k
    legs = ((0, 1, 2), (1, 0, 2), (2, 0, 1))
    Amat = np.zeros((n, 3, 3))
    Bmat = np.zeros((n, 3, 18))
    for i, (g, ih, ik) in enumerate(legs):
        q = P.copy()
        q[:, g] -= r  # C_i
        # nominal rho from |C_i - B_i| = L with h = k = 0, carriage behind the platform joint
        perp = np.delete(q, g, axis=1)
        rho = a + q[:, g] - np.sqrt(L**2 - np.sum(perp**2, axis=1))
        B = np.zeros((n, 3))
        B[:, g] = -a + rho
        v = q - B  # C_i - B_i
        Amat[:, i, :] = 2 * v  # dF/dP
        # dF/d(a, h, k, rho, L, r)
        Bmat[:, i, 6 * i + 0] = 2 * v[:, g]  # dB_g/da = -1
        Bmat[:, i, 6 * i + 1] = -2 * v[:, ih]
        Bmat[:, i, 6 * i + 2] = -2 * v[:, ik]
        Bmat[:, i, 6 * i + 3] = -2 * v[:, g]
        Bmat[:, i, 6 * i + 4] = -2 * L
        Bmat[:, i, 6 * i + 5] = -2 * v[:, g]
    Cm = -np.linalg.solve(Amat, Bmat)
    return Cm


def grid(n):
    ax = np.linspace(LO, HI, n)
    X, Y, Z = np.meshgrid(ax, ax, ax, indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])


def test_numpy_linkage_model_matches_the_library():
    m = pkmsens.Orthoglide()
    P = grid(5)
    np.testing.assert_allclose(linkage_C(P), m.linkage_sensitivity(P), atol=1e-10)


def test_coefficient_maxima_against_a_dense_grid():
    m = pkmsens.Orthoglide()
    R = A.coefficient_maxima(m, n=11)
    P = grid(41)
    C = np.abs(linkage_C(P)).reshape(len(P), 54)
    dense = C.max(axis=0)
    mx = R["max"][:54]
    # the search is at least as good as a 41^3 grid and never better than a value that exists
    assert np.all(mx >= dense - 1e-9)
    Cat = np.abs(linkage_C(R["argmax"][:54])).reshape(54, 54)[np.arange(54), np.arange(54)]
    np.testing.assert_allclose(Cat, mx, rtol=1e-12, atol=1e-12)
    # the numbers of the issue: |dp_x/dL_2| 0.728 at (126.79, 126.79, -73.21) vs 0.612 at Q2,
    # |dp_x/da_2| 0.642 vs 0.500
    lab = R["labels"]
    i = lab.index("|dp_x/dL2|")
    q2 = np.abs(linkage_C(np.array([HI, HI, HI]))[0]).reshape(54)
    assert mx[i] == pytest.approx(0.728, abs=5e-4) and q2[i] == pytest.approx(0.612, abs=5e-4)
    np.testing.assert_allclose(R["argmax"][i], [HI, HI, LO], atol=1e-9)
    j = lab.index("|dp_x/da2|")
    assert mx[j] == pytest.approx(0.642, abs=5e-4) and q2[j] == pytest.approx(0.5, abs=1e-3)
    # 30 of the 36 cross-leg coefficients peak away from Q2 (dense grid, independent model)
    own = np.array([(k // 6) == (mi) for mi in range(3) for k in range(18)])
    off_q2 = dense > q2 * (1 + 1e-6) + 1e-9
    assert int(np.sum(off_q2[~own])) == 30 and not np.any(off_q2[own])
    np.testing.assert_array_equal(~R["peaks_at_Q2"][:54], off_q2)
    # column norms and per-axis worst cases peak at Q2
    norms = np.linalg.norm(linkage_C(P), axis=1)
    qn = np.linalg.norm(linkage_C(np.array([HI, HI, HI]))[0], axis=0)
    assert np.all(norms.max(axis=0) <= qn + 1e-9)
    wc = 0.05 * np.abs(linkage_C(P)).sum(axis=2)
    assert np.all(wc.max(axis=0) <= 0.05 * np.abs(linkage_C(np.array([HI, HI, HI]))[0]).sum(axis=1) + 1e-9)
    assert np.all(R["peaks_at_Q2"][54:])


def test_statement_12_verdict_and_that_it_says_it_samples():
    m = pkmsens.Orthoglide()
    R = A.coefficient_maxima(m, n=5)
    v = checks.item12(R)
    assert v.verdict == "partly holds"
    assert "sampled" in v.headline and "sampled" in v.evidence[0]
    assert "30 of 36 cross-leg" in v.headline


def test_every_range_over_the_workspace_says_how_it_was_found():
    flag = checks.unlabelled_ranges
    assert flag("Over the grid of C_u the largest |C|_F is 3.2 at Q2.")
    assert flag("| rho_i over C_u (mm) | 0.00 .. 256.99 | ours |")
    assert not flag("| rho_i over C_u (mm) | 0.00 .. 256.99 | ours (exact: convexity) |")
    assert not flag("Over the 21^3 grid of C_u (sampled) the largest |C|_F is 3.2 at Q2.")
    assert not flag("Mean over C_u of |dp/dq_k|: largest relative spread between legs 1e-16.")
    # the texts the report builds from its analyses (statements 11, 12 and the machine table's stroke)
    m = pkmsens.Orthoglide()
    vt = A.vtf_over_cube(m, A.Settings.make(True))
    texts = []
    for v in (checks.item12(A.coefficient_maxima(m, n=5)), checks.vtf_bounds(m, vt, 7)):
        texts += [v.headline, v.why, *v.evidence]
    assert not [t for t in texts if flag(t)], [t for t in texts if flag(t)]
