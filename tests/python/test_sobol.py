"""pkmsens.sobol_indices against independent computations: a plain pick-freeze estimator on the exact model
written here, closed forms of degenerate cases, and SALib on the same function (test-only dependency)."""

import numpy as np
import pytest

import pkmsens

DEG = np.pi / 180


def tol(scale=1.0, **kw):
    return pkmsens.Tolerances(length=0.05 * scale, angle=0.03 * DEG * scale, distribution="normal", k_sigma=3, **kw)


def exact_norms(m, pose, E):
    dp, th = m.pose_error(np.repeat(np.asarray(pose, float)[None], len(E), axis=0), E)
    return np.linalg.norm(dp, axis=1), np.linalg.norm(th, axis=1)


def test_against_a_plain_pick_freeze_estimator_on_the_exact_model():
    # groups by type (20 inputs) keep the plain estimator cheap: 6000 * 22 exact solves
    m = pkmsens.Orthoglide()
    t = tol()
    R = pkmsens.sobol_indices(m, m.Q2, t, n=1000, n_linear=100_000, groups="type", bootstrap=100, seed=1)
    rng = np.random.default_rng(5)
    N = 6000
    A = rng.standard_normal((N, 60)) * t.sigma
    B = rng.standard_normal((N, 60)) * t.sigma
    kinds = list(dict.fromkeys(lab[:-1] for lab in pkmsens.RAW_PARAMETERS))
    fA, fB = exact_norms(m, m.Q2, A), exact_norms(m, m.Q2, B)
    for q in (0, 1):
        yA, yB = fA[q], fB[q]
        mu = np.mean(np.concatenate([yA, yB]))
        V = np.var(np.concatenate([yA, yB]))
        for g, k in enumerate(kinds):
            if k not in ("dthAy", "dthAz", "dax", "dL2", "dthBy", "db"):
                continue
            cols = [j for j, lab in enumerate(pkmsens.RAW_PARAMETERS) if lab[:-1] == k]
            E = A.copy()
            E[:, cols] = B[:, cols]
            yAB = exact_norms(m, m.Q2, E)[q]
            S = np.mean((yB - mu) * (yAB - yA)) / V
            ST = 0.5 * np.mean((yA - yAB) ** 2) / V
            assert R.labels[g] == k
            # the plain estimator's own sampling error (N = 6000) dominates: 0.03
            assert R.first[q, g] == pytest.approx(S, abs=0.03), (q, k)
            assert R.total[q, g] == pytest.approx(ST, abs=0.03), (q, k)
    assert R.half_width < 0.02


def test_degenerate_cases_have_closed_forms():
    m = pkmsens.Orthoglide()
    # one group holding every input explains everything alone (S = ST = 1, to the sampling error, which the
    # bootstrap interval covers)
    R = pkmsens.sobol_indices(
        m, m.O, tol(), n=300, n_linear=20_000, groups={"all": list(pkmsens.RAW_PARAMETERS)}, bootstrap=100
    )
    np.testing.assert_allclose(R.first, 1.0, atol=0.04)
    np.testing.assert_allclose(R.total, 1.0, atol=0.04)
    assert np.all((R.first_ci[..., 0] <= 1.0 + 0.01) & (R.first_ci[..., 1] >= 1.0 - 0.01))
    # only dL1 of leg 1 toleranced: |dp| depends on it alone (S = ST = 1), the rest is 0
    v = np.zeros(60)
    v[pkmsens.RAW_PARAMETERS.index("dL11")] = 0.05
    v[pkmsens.RAW_PARAMETERS.index("dthAy2")] = 0.03 * DEG
    t = pkmsens.Tolerances(values=v, distribution="normal", k_sigma=3)
    R = pkmsens.sobol_indices(m, m.Q2, t, n=300, n_linear=3000, bootstrap=0)
    i, j = R.labels.index("dL11"), R.labels.index("dthAy2")
    others = [k for k in range(60) if k not in (i, j)]
    np.testing.assert_allclose(R.first[:, others], 0.0, atol=1e-12)
    np.testing.assert_allclose(R.total[:, others], 0.0, atol=1e-12)
    assert R.first[0, i] + R.first[0, j] <= 1 + 1e-9 and R.total[0, i] + R.total[0, j] >= 1 - 1e-9


@pytest.mark.parametrize(
    "kw,err",
    [
        (dict(n=10), ValueError),
        (dict(n=500, n_linear=100), ValueError),
        (dict(groups="leg"), ValueError),
        (dict(groups={"x": ["nope"]}), ValueError),
        (dict(groups={"x": ["dax1"], "y": ["dax1"]}), ValueError),
        (dict(confidence=1.5), ValueError),
        (dict(bootstrap=-1), ValueError),
    ],
)
def test_bad_arguments(kw, err):
    m = pkmsens.Orthoglide()
    with pytest.raises(err):
        pkmsens.sobol_indices(m, m.O, tol(), **kw)


def test_bad_tolerances_and_poses():
    m = pkmsens.Orthoglide()
    with pytest.raises(TypeError):
        pkmsens.sobol_indices(m, m.O, {"length": 0.05})
    with pytest.raises(ValueError, match="raw"):
        pkmsens.sobol_indices(m, m.O, tol(parameters="paper"))
    with pytest.raises(ValueError, match="pose"):
        pkmsens.sobol_indices(m, [0.0, np.nan, 0.0], tol())


@pytest.mark.parametrize("pose", ["Q2", (100.0, -50.0, 20.0)])
def test_against_salib_on_the_same_function(pose):
    pytest.importorskip("SALib")
    from SALib.analyze import sobol as salib_sobol
    from SALib.sample import sobol as salib_sample

    m = pkmsens.Orthoglide()
    p = m.points[pose] if isinstance(pose, str) else np.array(pose)
    t = tol()
    kinds = list(dict.fromkeys(lab[:-1] for lab in pkmsens.RAW_PARAMETERS))
    problem = {
        "num_vars": 60,
        "names": list(pkmsens.RAW_PARAMETERS),
        "bounds": [[0.0, s] for s in t.sigma],
        "dists": ["norm"] * 60,
        "groups": [lab[:-1] for lab in pkmsens.RAW_PARAMETERS],
    }
    X = salib_sample.sample(problem, 2**10, calc_second_order=False, seed=3)
    Y = exact_norms(m, p, X)
    R = pkmsens.sobol_indices(m, p, t, n=500, n_linear=50_000, groups="type", bootstrap=50, seed=2)
    for q in (0, 1):
        Si = salib_sobol.analyze(problem, Y[q], calc_second_order=False, num_resamples=30, seed=4)
        names = list(Si["names"]) if "names" in Si else kinds
        for g, k in enumerate(R.labels):
            h = names.index(k)
            tol_s = 3 * max(float(Si["S1_conf"][h]) / 1.96, 0.004) + 0.01
            tol_t = 3 * max(float(Si["ST_conf"][h]) / 1.96, 0.004) + 0.01
            assert R.first[q, g] == pytest.approx(Si["S1"][h], abs=tol_s), (q, k)
            assert R.total[q, g] == pytest.approx(Si["ST"][h], abs=tol_t), (q, k)
