"""Table 1's bounds under their assumptions (independent and shared draws), the sampled maximum of
statement 8, and the smaller points of the review, against independent computations (Monte Carlo of
the linear model written in the test, closed forms)."""

import numpy as np
import pytest

import pkmsens
from pkmsens.report import analysis as A
from pkmsens.report import checks, paper
from pkmsens.report.page import colour_verdicts

pytest.importorskip("scipy")
DEG = np.pi / 180
TP, TO = 0.3, 0.25 * DEG


def shared_samples(m, pose, quantity, sigma_by_kind, n, rng, parameters="paper"):
    """Monte Carlo of the shared-draw reading written from the DVM Jacobians: one normal draw per kind,
    copied onto the three legs' parameters of that kind."""
    d = m.dvm(pose)
    if parameters == "paper":
        J, labels = (
            (d.J, pkmsens.POSITION_PARAMETERS)
            if quantity == "position"
            else (d.J_theta, pkmsens.ORIENTATION_PARAMETERS)
        )
    else:
        J, labels = (d.J_raw if quantity == "position" else d.J_theta_raw), pkmsens.RAW_PARAMETERS
    kinds = sorted({lab[:-1] for lab in labels})
    Z = rng.standard_normal((n, len(kinds)))
    E = np.zeros((n, len(labels)))
    for j, lab in enumerate(labels):
        E[:, j] = Z[:, kinds.index(lab[:-1])] * sigma_by_kind.get(lab[:-1], 0.0)
    return np.linalg.norm(E @ J.T, axis=1)


@pytest.mark.parametrize(
    "quantity,t,ref,expect",
    [("orientation", TO, paper.TABLE1_ORIENTATION, 0.973), ("position", TP, paper.TABLE1_POSITION, 1.0)],
)
def test_shared_draw_bound_against_a_monte_carlo(quantity, t, ref, expect):
    m = pkmsens.Orthoglide()
    b = A.shared_draw_bound(m, "paper", quantity, "norm", "Q2", ref[1], t)
    assert b["bound"] == pytest.approx(expect, abs=1.5e-3)
    rng = np.random.default_rng(1)
    n = 200_000
    # the maximising sigmas give the paper's P at O and the bound at Q2 (Monte Carlo, 4 SE)
    x_o = shared_samples(m, m.O, quantity, b["sigma"], n, rng)
    x_q2 = shared_samples(m, m.Q2, quantity, b["sigma"], n, rng)
    for x, p in ((x_o, ref[1]), (x_q2, b["bound"])):
        se = np.sqrt(max(p * (1 - p), 1e-4) / n)
        assert np.mean(x <= t) == pytest.approx(p, abs=4 * se + 2e-4)
    # random shared-draw conventions matched to P at O never exceed the bound
    d0 = m.dvm(m.O)
    J0, lab0 = (
        (d0.J, pkmsens.POSITION_PARAMETERS) if quantity == "position" else (d0.J_theta, pkmsens.ORIENTATION_PARAMETERS)
    )
    kinds = sorted({lab[:-1] for lab in lab0})
    for _ in range(4):
        sig = dict(zip(kinds, rng.uniform(0, 1, len(kinds)) * (0.05 if quantity == "position" else 0.03 * DEG)))
        # at O the shared draws act along one direction: x = v z with |v|^2 = sum_k sigma_k^2 |sum_i J_O[:, k_i]|^2
        v2 = sum(
            sig[k] ** 2 * np.sum(J0[:, [lab0.index(f"{k}{i}") for i in (1, 2, 3)]].sum(axis=1) ** 2) for k in kinds
        )
        from scipy import special

        # scale so that P(|x| <= t) = erf(t / (sqrt(2) |v|)) equals the paper's P at O
        s_target = t / (np.sqrt(2) * special.erfinv(ref[1]))
        f = s_target / np.sqrt(v2)
        sig = {k: v * f for k, v in sig.items()}
        x = shared_samples(m, m.Q2, quantity, sig, 50_000, rng)
        assert np.mean(x <= t) <= b["bound"] + 4 * np.sqrt(0.25 / 50_000)


def test_shared_draw_fit_against_a_monte_carlo():
    F = A.shared_draw_fit(np.array([400.0, 440.0, 480.0]), np.array([1.4, 1.5, 1.6]))
    br = F["best_rms"]
    assert br["rms"] == pytest.approx(0.022, abs=2e-3)
    assert 150 < br["chi2"] < 300 and F["within_2se"] == 0
    m = pkmsens.Orthoglide(a=br["a"])
    rng = np.random.default_rng(2)
    n = 100_000
    P = []
    for q, t in (("position", TP), ("orientation", TO)):
        for pose in A.POSES:
            d = m.dvm(m.points[pose])
            labels = pkmsens.RAW_PARAMETERS
            sig = {lab[:-1]: (0.03 * DEG if lab.startswith(("dth", "dg")) else 0.05) / br["k_sigma"] for lab in labels}
            P.append(np.mean(shared_samples(m, m.points[pose], q, sig, n, rng, parameters="raw") <= t))
            assert d is not None
    np.testing.assert_allclose(P, br["P"], atol=4 * np.sqrt(0.25 / n))
    ref = np.array(paper.TABLE1_POSITION + paper.TABLE1_ORIENTATION)
    assert np.sqrt(np.mean((np.array(P) - ref) ** 2)) == pytest.approx(br["rms"], abs=2e-3)


def test_margins_of_the_independent_draw_bound():
    m = pkmsens.Orthoglide()
    se = A.paper_se
    # the margin of the 2-SE criterion: paper - 2 SE - (the bound for P at O raised by 2 SE), in SE
    o, p = paper.TABLE1_ORIENTATION, paper.TABLE1_POSITION
    bo = A.anderson_bound(m, "paper", "orientation", "norm", (1, 2, 3), "Q2", o[1] + 2 * se(o[1]), TO)
    bp = A.anderson_bound(m, "paper", "position", "norm", (1, 2, 3), "Q2", p[1] + 2 * se(p[1]), TP)
    mo = (o[2] - 2 * se(o[2]) - bo["bound"]) / se(o[2])
    mp = (p[2] - 2 * se(p[2]) - bp["bound"]) / se(p[2])
    assert 19 < mo < 25 and 3 < mp < 5  # the review's "about 20 SE" and "4 SE"


def test_sampled_vertex_maximum_of_statement_8():
    a = np.array([158.0, 300.0, 415.0])
    SV = A.sampled_vertex_max(a, n=3000, seed=0)
    rng = np.random.default_rng(0)  # the same draws, the errors computed here from the DVM Jacobians
    col = [pkmsens.POSITION_PARAMETERS.index(lab) for lab in pkmsens.ORIENTATION_PARAMETERS]
    for i, ai in enumerate(a):
        m = pkmsens.Orthoglide(a=float(ai))
        d = m.dvm(m.Q2)
        t = np.array([0.03 * DEG if lab.startswith(("dth", "dg")) else 0.05 for lab in pkmsens.POSITION_PARAMETERS])
        S = rng.choice((-1.0, 1.0), size=(3000, 33))
        E = S * t
        own_p = max(np.linalg.norm(d.J @ e) for e in E)
        own_o = max(np.linalg.norm(d.J_theta @ e[col]) for e in E)
        assert SV["position"][i] == pytest.approx(own_p, rel=1e-12)
        assert SV["orientation"][i] == pytest.approx(own_o, rel=1e-12)
        # a sampled maximum stays below the exact worst case (a vertex of the same box)
        w = m.worst_case(m.Q2, A.tolerances("paper"))
        assert SV["position"][i] <= w.position + 1e-12 and SV["orientation"][i] <= w.orientation + 1e-12
        assert w.position > 0.7 and np.degrees(w.orientation) > 0.4  # the exact maximum is above the paper's
    # the review's ranges: 0.60-0.96 mm and 0.45-0.49 deg for a = 158-415 mm (sampled, so approximately)
    assert 0.55 < SV["position"][0] < 0.68 and 0.9 < SV["position"][-1] < 1.02
    assert np.all((np.degrees(SV["orientation"]) > 0.4) & (np.degrees(SV["orientation"]) < 0.52))


def test_statement_2_partly_holds():
    m = pkmsens.Orthoglide()
    L = A.linkage(m, A.Settings.make(True))
    v = checks.item2(L, (3.0, m.Q2), [0.5, 0.5, 0.5], [0.5, 2, 2])
    assert v.verdict == "partly holds"
    assert "holds for L1 only" in v.evidence[2] and "h1, k1: 0.83" in v.evidence[2]
    # the column norms at Q2 behind it, from the closed form of C at Q2 (docs/math.md#linkage-method)
    n = np.linalg.norm(m.linkage_sensitivity(m.Q2), axis=0)[:6]
    np.testing.assert_allclose(n[[0, 3, 5]], 1.658, atol=2e-3)
    np.testing.assert_allclose(n[[1, 2]], 0.829, atol=2e-3)


def test_nu_is_not_a_linear_gain():
    # nu_r = angle of Rz(nu_z) Ry(nu_y) Rx(nu_x) (docs/math.md#sensitivity-indices): scaling the per-axis
    # gains by lambda does not scale the angle by lambda
    m = pkmsens.Orthoglide()
    d = m.dvm(m.Q2)
    j = [pkmsens.ORIENTATION_PARAMETERS.index(f"dthAy{i}") for i in (1, 2, 3)]
    comp = np.sqrt(np.sum(d.J_theta[:, j] ** 2, axis=1))

    def angle(v):
        cx, sx, cy, sy, cz, sz = np.cos(v[0]), np.sin(v[0]), np.cos(v[1]), np.sin(v[1]), np.cos(v[2]), np.sin(v[2])
        Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
        Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
        Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
        return np.arccos(np.clip((np.trace(Rz @ Ry @ Rx) - 1) / 2, -1, 1))

    nu = m.nu(m.Q2)[A.NU_NAMES.index("dthAy")]
    assert nu == pytest.approx(angle(comp), rel=1e-9)
    lam = 0.03 * DEG
    assert angle(lam * comp) / lam == pytest.approx(np.linalg.norm(comp), rel=1e-3)  # small-angle limit
    assert abs(angle(lam * comp) / lam - nu) > 0.01 * nu


def test_verdicts_are_coloured():
    html = "<h3>Statement 2: x — <strong>PARTLY HOLDS</strong></h3><td>differs</td><td>holds</td><td>other</td>"
    out = colour_verdicts(html)
    assert '<strong class="verdict v-partly">PARTLY HOLDS</strong>' in out
    assert (
        '<span class="verdict v-differs">differs</span>' in out and '<span class="verdict v-holds">holds</span>' in out
    )
    assert "<td>other</td>" in out
