"""The designer's summary against independent computations: variance shares from the raw Jacobian,
the bar-pair mismatch, quantiles by a Monte Carlo of the linear model, the synthesis' tolerances."""

import numpy as np
import pytest

import pkmsens
from pkmsens.report import analysis as A

pytest.importorskip("scipy")
DEG = np.pi / 180


def shares(m, pose):
    J = m.raw_jacobian(pose)
    sig = np.array([(0.03 * DEG if lab.startswith("dth") else 0.05) / 3 for lab in pkmsens.RAW_PARAMETERS])
    v = np.sum(J[:3] ** 2, axis=0) * sig**2
    out = {}
    for lab, x in zip(pkmsens.RAW_PARAMETERS, v):
        out[lab[:-1]] = out.get(lab[:-1], 0.0) + x
    return {k: x / v.sum() for k, x in out.items()}


def test_position_shares_ties_and_their_dependence_on_a():
    m = pkmsens.Orthoglide()
    sp, so = A.variance_shares(m, m.Q2)
    ref = shares(m, m.Q2)
    for k, v in ref.items():
        assert sp[k] == pytest.approx(v, abs=1e-12)
    # dCx ties dax and drho at 11 %, and the ranking shows the tie instead of cutting it
    assert sp["dCx"] == pytest.approx(sp["dax"], abs=1e-6) == pytest.approx(sp["drho"], abs=1e-6)
    assert round(100 * sp["dax"]) == 11
    top = A.ranked_with_ties(sp, 4)
    assert top[:2] == ["dthAy", "dthAz"] and {"dax", "drho", "dCx"} <= set(top)
    # dthAy's share at Q2 depends on the guide pivot a: 24 % at 415 mm, 31 % at 500, about 0 near 158
    for a, want, tol in ((414.79, 0.24, 0.01), (500.0, 0.31, 0.01), (158.0, 0.0, 0.012)):
        mm = pkmsens.Orthoglide(a=a)
        assert shares(mm, mm.Q2)["dthAy"] == pytest.approx(want, abs=tol)


def test_bar_pair_mismatch_is_what_turns_the_platform():
    m = pkmsens.Orthoglide()
    rng = np.random.default_rng(0)
    lo, hi = m.workspace
    L = pkmsens.RAW_PARAMETERS
    for p in [m.Q2, m.O, rng.uniform(lo, hi)]:
        J = m.raw_jacobian(p)
        for i in (1, 2, 3):
            a, b = L.index(f"dL1{i}"), L.index(f"dL2{i}")
            np.testing.assert_allclose(J[3:, a], -J[3:, b], atol=1e-12)  # they turn it by their difference
    _, so = A.variance_shares(m, m.Q2)
    assert A.PAIR_LABEL in so and "dL1" not in so and sum(so.values()) == pytest.approx(1.0)
    assert max(so, key=so.get) == A.PAIR_LABEL


def test_quantiles_and_allocations_of_the_summary():
    m = pkmsens.Orthoglide()
    D = A.designer(m, A.Settings.make(True))
    # the 99.73 % quantile of |dp| at Q2 against a Monte Carlo of the linear model written here
    J = m.raw_jacobian(m.Q2)
    sig = np.array([(0.03 * DEG if lab.startswith("dth") else 0.05) / 3 for lab in pkmsens.RAW_PARAMETERS])
    E = np.random.default_rng(3).standard_normal((150_000, 60)) * sig
    x = E @ J.T
    assert np.quantile(np.linalg.norm(x[:, :3], axis=1), 0.9973) == pytest.approx(
        D["quantile_position"]["Q2"], rel=0.015
    )
    assert np.quantile(np.linalg.norm(x[:, 3:], axis=1), 0.9973) == pytest.approx(
        D["quantile_orientation"]["Q2"], rel=0.015
    )
    # the allocations meet their requirement at every corner (closed form) and, once position is
    # calibrated, leave the position-only kinds at their upper bound
    for case, al in D["allocation"].items():
        pp, po = m.probability(D["corners"], al.tolerances, position=0.1, orientation=0.05 * DEG)
        assert np.all(po >= 0.9973 - 1e-6)
        if case == "uncalibrated":
            assert np.all(pp >= 0.9973 - 1e-6)
    free = D["allocation"]["position calibrated"].groups
    assert all(free[k] == pytest.approx(5.0) for k in ("dax", "drho", "dCx", "day"))
