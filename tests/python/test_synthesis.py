"""Tolerance synthesis: allocation against independent computations (the core's closed-form
probability and exact worst case, brute force, finite differences, KKT conditions), the workspace
tools, contributions and quantiles, the units guard and bad input."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.optimize import minimize_scalar, nnls

import pkmsens
from pkmsens import _calibration

RAW = pkmsens.RAW_PARAMETERS
IS_ANGLE = np.array([s.startswith("dth") for s in RAW])
REF = np.where(IS_ANGLE, math.radians(0.03), 0.05)


@pytest.fixture(scope="module")
def og():
    return pkmsens.Orthoglide()


@pytest.fixture(scope="module")
def ld():
    return pkmsens.LinearDelta()


@pytest.fixture(scope="module")
def og_prob(og):
    return og.allocate_tolerances(position=0.05, probability=0.99, grid=6, check_samples=4000)


def _diag(m):
    return np.array([m.Q1, m.O, m.Q2, 0.5 * (m.Q1 + m.Q2)])


# ---- feasibility on a finer grid -------------------------------------------------------------------
@pytest.mark.parametrize("name", ["orthoglide", "linear_delta"])
@pytest.mark.parametrize("probability", [0.99, None])
def test_feasible_on_a_finer_grid(name, probability):
    m = pkmsens.machine(name)
    a = m.allocate_tolerances(position=0.05, probability=probability, grid=6, check_samples=2000)
    fine = m.workspace_grid(15)
    rng = np.random.default_rng(1)
    lo, hi = m.workspace
    rand = lo + (hi - lo) * rng.random((400, 3))
    fine = np.vstack([fine, rand[m.contains(rand)]])
    if probability is None:
        wc = m.worst_case(fine, a.tolerances).position  # the core's exact zonotope
        assert wc.max() <= 1.01 * 0.05
        assert wc.max() >= 0.99 * 0.05  # and the requirement binds somewhere
    else:
        P, _ = m.probability(fine, a.tolerances, position=1.01 * 0.05, orientation=None)  # core closed form
        assert P.min() >= 0.99
        P0, _ = m.probability(fine, a.tolerances, position=0.05, orientation=None)
        assert P0.min() <= 0.99 + 1e-4
    assert a.check.holds
    assert a.cost < a.baseline.cost


# ---- brute force on a 2-group problem --------------------------------------------------------------
def test_two_groups_against_brute_force(og):
    poses = _diag(og)
    groups = {"lengths": [s for s in RAW if not s.startswith("dth")], "angles": [s for s in RAW if s.startswith("dth")]}
    a = og.allocate_tolerances(
        position=0.05, orientation=math.radians(0.01), probability=0.99, poses=poses, groups=groups, check_samples=2000
    )
    n_len, n_ang = int((~IS_ANGLE).sum()), int(IS_ANGLE.sum())
    ref_l, ref_a = 0.05, math.radians(0.03)

    def ok(tl, ta):
        tol = pkmsens.Tolerances(length=tl, angle=ta)
        pp, po = og.probability(poses, tol, position=0.05, orientation=math.radians(0.01))
        return min(pp.min(), po.min()) >= 0.99

    def best_angle(tl):  # the largest feasible angle tolerance for this length tolerance (bisection)
        lo, hi = ref_a / 100, ref_a * 100
        if not ok(tl, lo):
            return None
        for _ in range(60):
            mid = math.sqrt(lo * hi)
            lo, hi = (mid, hi) if ok(tl, mid) else (lo, mid)
        return lo

    def cost(log_tl):
        tl = math.exp(log_tl)
        ta = best_angle(tl)
        return np.inf if ta is None else n_len * ref_l / tl + n_ang * ref_a / ta

    grid = np.linspace(math.log(ref_l / 100), math.log(ref_l), 25)
    costs = [cost(g) for g in grid]
    k = int(np.argmin(costs))
    res = minimize_scalar(
        cost, bounds=(grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]), method="bounded", options={"xatol": 1e-7}
    )
    assert a.cost == pytest.approx(res.fun, rel=2e-4)
    assert a.groups["lengths"] == pytest.approx(math.exp(res.x), rel=5e-3)


# ---- KKT conditions ----------------------------------------------------------------------------------
def test_kkt(og, og_prob):
    a = og_prob
    names = list(a.groups)
    x = np.array([a.groups[n] for n in names])
    members = [np.array([RAW.index(s) for s in a.group_members[n]]) for n in names]
    ref = np.array([REF[mm[0]] for mm in members])
    grad_f = np.array([-len(mm) * r / xg for mm, r, xg in zip(members, ref, x)])  # d cost / d log x_g
    lo, hi = ref / 100, ref * 100

    def q_at(xx):
        t = np.zeros(60)
        for mm, xg in zip(members, xx):
            t[mm] = xg
        return og.quantile(a.active_poses, pkmsens.Tolerances(values=t), 0.99)[0]

    h = 1e-5
    grads = []
    for g in range(len(x)):
        xp, xm = x.copy(), x.copy()
        xp[g] *= math.exp(h)
        xm[g] *= math.exp(-h)
        grads.append((q_at(xp) - q_at(xm)) / (2 * h))
    grad_q = np.array(grads).T  # (active, G)
    assert np.all(q_at(x) <= 0.05 * (1 + 1e-6)) and np.all(q_at(x) >= 0.05 * (1 - 1e-3))
    free = (x > lo * 1.001) & (x < hi * 0.999)
    mu, resid = nnls(grad_q[:, free].T, -grad_f[free])
    assert resid <= 1e-3 * np.linalg.norm(grad_f[free])
    assert np.all(mu > 0)
    lagr = grad_f + mu @ grad_q
    at_hi = x >= hi * 0.999
    assert np.all(lagr[at_hi] <= 1e-6 * np.linalg.norm(grad_f))  # would go further up if it could
    assert at_hi.sum() >= 2  # dthBz, dthCz do not move the platform


# ---- monotonicity --------------------------------------------------------------------------------------
def test_a_tighter_target_never_lowers_the_cost(og):
    poses = _diag(og)
    costs = [
        og.allocate_tolerances(position=e, probability=0.99, poses=poses, check_samples=500).cost
        for e in (0.08, 0.05, 0.03)
    ]
    assert costs[0] < costs[1] < costs[2]
    c999 = og.allocate_tolerances(position=0.05, probability=0.999, poses=poses, check_samples=500).cost
    assert c999 > costs[1]
    # homogeneity: the requirement scales with t, so the reciprocal cost scales with 1 / eps
    assert costs[2] == pytest.approx(costs[1] * 0.05 / 0.03, rel=1e-3)


# ---- symmetry ------------------------------------------------------------------------------------------
def test_symmetry(og, og_prob):
    t = np.array(og_prob.tolerances.values).reshape(3, 20)
    assert np.all(t == t[0])  # type groups: the same on every leg
    # per parameter on poses of the diagonal (invariant under the machine's 3-fold symmetry): the optimum
    # is unique (convex worst-case program, strictly convex cost), so it is symmetric by itself
    a = og.allocate_tolerances(position=0.05, probability=None, poses=_diag(og), groups="parameter", check_samples=500)
    x = np.array(a.tolerances.values).reshape(3, 20)
    bars = [RAW.index("dL11"), RAW.index("dL21")]
    others = [k for k in range(20) if k not in bars]
    np.testing.assert_allclose(x[:, others], np.broadcast_to(x[0, others], (3, 18)), rtol=2e-3)
    # leg 2's frame turns its small-side axis over (R_2 = P R_1 diag(1, -1, -1)): its two bars swap
    pairs = np.sort(x[:, bars], axis=1)
    np.testing.assert_allclose(pairs, np.broadcast_to(pairs[0], (3, 2)), rtol=2e-3)
    assert a.cost <= og.allocate_tolerances(
        position=0.05, probability=None, poses=_diag(og), check_samples=500
    ).cost * (1 + 1e-6)


# ---- worst case: convex, so a second start and a finer grid agree ---------------------------------------
def test_worst_case_second_start_and_finer_grid(ld):
    a = ld.allocate_tolerances(position=0.05, probability=None, grid=6, check_samples=500)
    b = ld.allocate_tolerances(
        position=0.05, probability=None, grid=9, check_samples=500, start={n: 3 * x for n, x in a.groups.items()}
    )
    assert b.cost == pytest.approx(a.cost, rel=0.01)
    wc = ld.worst_case(a.active_poses, a.tolerances)
    np.testing.assert_allclose(wc.position, 0.05, rtol=1e-3)


# ---- cost models and bounds ------------------------------------------------------------------------------
def test_cost_models_and_bounds(og):
    poses = _diag(og)
    base = og.allocate_tolerances(position=0.05, probability=0.99, poses=poses, check_samples=500)
    # a callable equal to the reciprocal cost gives the same optimum
    f = og.allocate_tolerances(
        position=0.05, probability=0.99, poses=poses, check_samples=500, cost=lambda t: float(np.sum(REF / t))
    )
    assert f.cost == pytest.approx(base.cost, rel=1e-4)
    # doubling the price of the bars tightens everything else and loosens nothing of the bars
    d = og.allocate_tolerances(
        position=0.05,
        probability=0.99,
        poses=poses,
        check_samples=500,
        cost={"model": "reciprocal", "b": {"dL1": 0.1, "dL2": 0.1}},
    )
    assert d.groups["dL1"] > base.groups["dL1"] and d.groups["dex" if "dex" in d.groups else "dax"] < base.groups["dax"]
    # bounds are respected
    b = og.allocate_tolerances(
        position=0.05, probability=0.99, poses=poses, check_samples=500, bounds={"dax": (0.009, 0.02)}
    )
    assert 0.009 <= b.groups["dax"] <= 0.02 and b.cost >= base.cost
    e = og.allocate_tolerances(
        position=0.05, probability=0.99, poses=poses, check_samples=500, cost={"model": "exponential"}
    )
    assert e.cost < e.baseline.cost


# ---- bad input ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(position=-0.05), "position must be a finite number > 0"),
        (dict(position=0.05, orientation=-1e-4), "orientation must be a finite number > 0"),
        (dict(), "give a requirement"),
        (dict(position=0.05, probability=1.0), r"probability must be in \(0, 1\)"),
        (dict(position=0.05, probability=0.0), r"probability must be in \(0, 1\)"),
        (dict(position=0.05, groups="legs"), "groups must be one of"),
        (dict(position=0.05, groups={"a": ["dax", "nope"]}), "unknown parameter 'nope'"),
        (dict(position=0.05, groups={"a": ["dax"]}), "groups must cover every parameter; missing: day1"),
        (
            dict(position=0.05, bounds={"length": (0.1, 0.01)}),
            r"bounds\['length'\] is infeasible: lower 0.1 > upper 0.01",
        ),
        (
            dict(position=0.05, bounds={"length": (0.04, 0.1)}),
            "infeasible: even with every tolerance at its lower bound",
        ),
        (dict(position=0.05, bounds={"wheels": (0.04, 0.1)}), "bounds: unknown key 'wheels'"),
        (dict(position=0.05, distribution="cauchy"), "distribution must be one of"),
        (dict(position=0.05, shift=1.5), r"shift .* must be in \[0, 1\)"),
        (dict(position=0.05, probability=None, shift=0.2), "shift needs a probabilistic requirement"),
        (dict(position=0.05, cost="cheap"), "cost must be one of"),
        (dict(position=0.05, cost={"model": "log"}), "cost\\['model'\\] must be one of"),
        (dict(position=0.05, start={"nope": 1.0}), "start: unknown groups"),
        (dict(position=0.05, start=np.ones(3)), r"start must have shape \(20,\)"),
        (dict(position=0.05, check_samples=0), "check_samples must be >= 1"),
        (dict(position=0.05, poses=[[5000.0, 0, 0]]), "unreachable"),
    ],
)
def test_bad_input(og, kwargs, match):
    kwargs = {"poses": _diag(og), "check_samples": 100, **kwargs}
    with pytest.raises(ValueError, match=match), warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the pose outside the workspace
        og.allocate_tolerances(**kwargs)


def test_infeasible_message_names_pose_and_value(og):
    with pytest.raises(ValueError) as info:
        og.allocate_tolerances(position=0.01, probability=None, poses=_diag(og), bounds={"angle": (1e-3, 1e-2)})
    msg = str(info.value)
    assert "worst case of the position error" in msg and "above the required position = 0.01 mm" in msg


# ---- workspace tools ---------------------------------------------------------------------------------------
def test_workspace_grid_and_contains(og, ld):
    g = og.workspace_grid(5)
    assert g.shape == (125, 3) and og.contains(g).all()
    np.testing.assert_allclose(g.min(axis=0), og.workspace[0])
    np.testing.assert_allclose(g.max(axis=0), og.workspace[1])
    c = ld.workspace_grid(5)
    assert c.shape == (5 * (1 + 3 * 5 * 4), 3) and ld.contains(c).all()
    assert np.isclose(np.hypot(c[:, 0], c[:, 1]).max(), 115.0)
    assert not ld.contains([116.0, 0.0, 10.0]) and not ld.contains([0.0, 0.0, 251.0]) and ld.contains([0, 0, 250])
    assert list(og.contains(np.array([og.O, og.Q2 + 1e-3]))) == [True, False]


def test_outside_the_workspace_warns_once_per_call(og):
    tol = pkmsens.Tolerances()
    P = np.array([[200.0, 0, 0], [0, 200.0, 0], [0, 0, 0]])
    with pytest.warns(UserWarning, match="2 of the 3 poses") as rec:
        og.contributions(P, tol)
    assert len([w for w in rec if issubclass(w.category, UserWarning)]) == 1
    with pytest.warns(UserWarning, match="outside the declared workspace"):
        og.quantile(P[0], tol, 0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        og.quantile(og.Q2, tol, 0.5)


def test_worst_pose_against_a_fine_grid(og, ld):
    tol = pkmsens.Tolerances()
    for m in (og, ld):
        w = m.worst_pose(tol, n=5)
        fine = m.workspace_grid(17)
        wc = m.worst_case(fine, tol).position
        assert w.value >= wc.max() * (1 - 1e-9) and m.contains(w.pose)
        assert w.value == pytest.approx(m.worst_case(w.pose, tol).position, rel=1e-12)
    w = ld.worst_pose(tol, measure="orientation", kind="probability", threshold=math.radians(0.05), n=5)
    fine = ld.workspace_grid(13)
    P = ld.probability(fine, tol, position=None, orientation=math.radians(0.05))[1]
    assert w.value <= P.min() + 1e-9
    with pytest.raises(ValueError, match="needs threshold="):
        og.worst_pose(tol, kind="probability")
    with pytest.raises(ValueError, match="measure must be one of"):
        og.worst_pose(tol, measure="speed")


# ---- contributions and quantiles -------------------------------------------------------------------------
def test_contributions_against_the_exact_model(og):
    tol = pkmsens.Tolerances(values=np.where(IS_ANGLE, math.radians(0.02), 0.04) * (1 + np.arange(60) / 60))
    c = og.contributions(og.Q2, tol)
    t = np.array(tol.values)
    h = 1e-6
    J = np.zeros((6, 60))
    for k in range(60):  # central differences of the exact model
        e = np.zeros(60)
        e[k] = h
        dp1, th1 = og.pose_error(og.Q2, e)
        dp0, th0 = og.pose_error(og.Q2, -e)
        J[:, k] = np.concatenate([dp1 - dp0, th1 - th0]) / (2 * h)
    col_p = np.linalg.norm(J[:3], axis=0) * t
    np.testing.assert_allclose(c.worst_case_position, col_p, rtol=1e-5, atol=1e-12)
    np.testing.assert_allclose(c.variance_position, col_p**2 / np.sum(col_p**2), atol=1e-8)
    col_o = np.linalg.norm(J[3:], axis=0) * t
    np.testing.assert_allclose(c.variance_orientation, col_o**2 / np.sum(col_o**2), atol=1e-8)
    assert c.worst_case_position.sum() == pytest.approx(og.worst_case(og.Q2, tol).position_bounds[0], rel=1e-9)
    rank = c.ranking(top=5)
    assert [r[0] for r in rank] == [RAW[k] for k in c.order_position[:5]]
    assert all(rank[i][1] >= rank[i + 1][1] for i in range(4))
    cb = og.contributions(_diag(og), tol)
    assert cb.variance_position.shape == (4, 60)
    np.testing.assert_allclose(cb.variance_position[2], c.variance_position)
    np.testing.assert_allclose(cb.variance_orientation.sum(axis=1), 1.0)


def test_quantile_inverts_the_closed_form_probability(og, ld):
    tol = pkmsens.Tolerances()
    for m, P in ((og, _diag(og)), (ld, ld.workspace_grid(3))):
        q = np.array([0.1, 0.5, 0.99, 0.999999])
        qp, qo = m.quantile(P, tol, q)
        assert qp.shape == (len(P), 4)
        for j, qq in enumerate(q):
            pp, po = m.probability(P, tol, position=qp[:, j], orientation=None)[0], None
            pp = np.array([m.probability(P[i], tol, position=qp[i, j])[0] for i in range(len(P))])
            po = np.array([m.probability(P[i], tol, orientation=qo[i, j])[1] for i in range(len(P))])
            np.testing.assert_allclose(pp, qq, atol=1e-9)
            np.testing.assert_allclose(po, qq, atol=1e-9)
    a, b = og.quantile(og.Q2, tol, 0.5)
    assert isinstance(a, float) and isinstance(b, float)
    with pytest.raises(ValueError, match=r"q must be in \(0, 1\)"):
        og.quantile(og.Q2, tol, 1.0)


# ---- array-friendly probabilities and the units guard -----------------------------------------------------
def test_probability_arrays_and_none(og):
    tol = pkmsens.Tolerances()
    th = np.array([[0.1, 0.2], [0.3, 0.4]])
    pp, po = og.probability(og.Q2, tol, position=th, orientation=None)
    assert pp.shape == (2, 2) and np.isnan(po)
    for i in range(2):
        for j in range(2):
            assert pp[i, j] == og.probability(og.Q2, tol, position=float(th[i, j]))[0]
    pb, ob = og.probability(_diag(og), tol, position=[0.1, 0.3], orientation=math.radians(0.1))
    assert pb.shape == (4, 2) and ob.shape == (4,)
    assert pb[2, 1] == og.probability(og.Q2, tol, position=0.3)[0]
    pn, on = og.probability(_diag(og), tol, position=None)
    assert np.isnan(pn).all() and on.shape == (4,)
    with pytest.raises(ValueError, match="position must be finite and >= 0"):
        og.probability(og.Q2, tol, position=[0.1, -0.1])


def test_units_guard(og):
    with pytest.raises(TypeError):
        pkmsens.Tolerances(0.03, 0.05)
    with pytest.warns(UserWarning, match=r"0\.5 rad .*angles are in radians"):
        pkmsens.Tolerances(angle=0.5)
    with pytest.warns(UserWarning, match=r"dthAy1 = 0\.2 rad"):
        e = np.zeros(60)
        e[RAW.index("dthAy1")] = 0.2
        og.pose_error(og.O, e)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pkmsens.Tolerances(angle=0.1)
    big = pkmsens.Tolerances(length=20.0, angle=0.05)
    with pytest.warns(UserWarning, match=r"\d+ of the 2000 exact-model samples failed") as rec:
        r = og.monte_carlo(og.Q2, big, n=2000, model="exact")
    assert r.n_failed > 0 and str(r.n_failed) in str(rec[0].message)


# ---- issue 26: the baseline, the check, SLSQP, degenerate costs, threads, extreme scales ------------------
def _baseline_by_bisection(m, poses, eps, P):
    """The uniform factor f of the reference tolerances with min over poses P(|dp| <= eps) = P,
    by bisection on the core's closed-form probability (monotone in f)."""

    def worst(f):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # angles far above 0.1 rad: on purpose
            tol = pkmsens.Tolerances(values=f * REF)
        return m.probability(poses, tol, position=eps, orientation=None)[0].min()

    lo, hi = 1e-3, 1e6
    assert worst(lo) > P > worst(hi)
    for _ in range(80):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if worst(mid) >= P else (lo, mid)
    return math.sqrt(lo * hi)


@pytest.mark.parametrize("P, factor", [(1e-3, 10.2), (1e-6, 102.8), (1e-12, 10280), (0.99, None)])
def test_baseline_is_exact_for_every_probability(og, P, factor):
    # the reproducer: every small probability reported factor 3.56 (placeholder scores)
    poses = og.workspace_grid(3)
    a = og.allocate_tolerances(position=0.1, probability=P, poses=poses, check_samples=200)
    ref = _baseline_by_bisection(og, poses, 0.1, P)
    assert a.baseline.factor == pytest.approx(ref, rel=1e-7)
    if factor is not None:
        assert a.baseline.factor == pytest.approx(factor, rel=2e-3)
    pp = og.probability(poses, a.baseline.tolerances, position=0.1, orientation=None)[0]
    assert pp.min() == pytest.approx(P, rel=1e-6) and np.all(pp >= P * (1 - 1e-6))


def test_baseline_of_the_workspace_at_a_small_probability(og):
    a = og.allocate_tolerances(position=0.1, probability=1e-6, grid=3, check_samples=200)
    grid = og.workspace_grid(3)
    # the local search may find a worse pose than the grid's: the factor is at most the grid's
    assert a.baseline.factor <= _baseline_by_bisection(og, grid, 0.1, 1e-6) * (1 + 1e-7)
    assert a.baseline.factor == pytest.approx(102.8, rel=2e-3)


def test_check_without_an_active_pose_says_what_it_did(og):
    # P = 1e-12: every tolerance reaches its upper bound before the requirement binds anywhere
    a = og.allocate_tolerances(position=0.1, probability=1e-12, poses=_diag(og), check_samples=300)
    assert len(a.active_poses) == 0
    ch = a.check
    assert len(ch.poses) >= 1 and np.all(np.isfinite(ch.p_position)) and np.all(ch.max_position > 0)
    assert "no active pose" in ch.note and "worst pose" in ch.note and "too few samples" in ch.note
    # the sampled pose is the worst one at the allocated tolerances (largest 1e-12 quantile)
    q = og.quantile(_diag(og), a.tolerances, 1e-12)[0]
    np.testing.assert_array_equal(ch.poses[0], _diag(og)[int(np.argmax(q))])
    b = og.allocate_tolerances(position=0.05, probability=0.99, poses=_diag(og), check_samples=2000)
    assert len(b.active_poses) >= 1 and b.check.note == f"Monte Carlo at the {len(b.active_poses)} active pose(s)"


def test_slsqp_failure_is_raised(og, monkeypatch):
    import scipy.optimize

    real = scipy.optimize.minimize

    def failing(*args, **kwargs):
        res = real(*args, **kwargs)
        if kwargs.get("method") == "SLSQP":
            res.success, res.status, res.message = False, 8, "Positive directional derivative for linesearch"
        return res

    monkeypatch.setattr(scipy.optimize, "minimize", failing)
    with pytest.raises(ValueError, match=r"SLSQP stopped with status 8 \(Positive directional derivative"):
        og.allocate_tolerances(position=0.05, poses=_diag(og), check_samples=100)


@pytest.mark.parametrize(
    "cost, match",
    [
        ({"model": "power", "k": 1e308}, r"power cost a \+ b / t\^k is not finite .* k = 1e\+308"),
        ({"model": "reciprocal", "b": 0}, "does not depend on the tolerances"),
        ({"model": "exponential", "c": 1e308}, "does not depend on the tolerances"),
        (lambda t: -float(np.sum(REF / t)), "cost of the uniform baseline .* is -"),
    ],
)
def test_degenerate_costs_are_refused(og, cost, match):
    with pytest.raises(ValueError, match=match):
        og.allocate_tolerances(position=0.05, poses=_diag(og), cost=cost, check_samples=100)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(poses=np.empty((0, 3))), "no poses"),
        (dict(position=1e9), r"met by any tolerance.*give a smaller position \(now 1e\+09 mm\)"),
    ],
)
def test_unclear_errors_are_clear(og, kwargs, match):
    kwargs = {"position": 0.05, "poses": _diag(og), "check_samples": 100, **kwargs}
    with pytest.raises(ValueError, match=match):
        og.allocate_tolerances(**kwargs)


def test_concurrent_allocations_leave_the_warnings_filters_alone(og, monkeypatch):
    import threading

    before = list(warnings.filters)
    errors = []

    def run():
        try:
            og.allocate_tolerances(position=0.05, poses=_diag(og), check_samples=100)
        except Exception as e:  # pragma: no cover - reported below
            errors.append(e)

    threads = [threading.Thread(target=run) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and warnings.filters == before

    # and no allocation touches the process-wide filters at all (catch_warnings is not thread-safe):
    # every use of warnings.catch_warnings from pkmsens' modules is recorded
    import sys

    real, used = warnings.catch_warnings, []

    def recording(*a, **k):
        caller = sys._getframe(1).f_globals.get("__name__", "")
        if caller.startswith("pkmsens"):
            used.append(caller)
        return real(*a, **k)

    monkeypatch.setattr(warnings, "catch_warnings", recording)
    og.allocate_tolerances(position=0.05, poses=_diag(og), check_samples=200)
    og.allocate_tolerances(position=0.05, probability=None, poses=_diag(og), check_samples=200)
    monkeypatch.undo()
    assert used == []
    # the units warning still shows: the current filters (without pytest's "error"), then "always"
    with warnings.catch_warnings(record=True) as rec:
        warnings.filters[:] = [f for f in warnings.filters if f[0] != "error"]
        warnings.simplefilter("always", append=True)  # after any filter left behind, which would win
        pkmsens.Tolerances(angle=0.5)
    assert any("angles are in radians" in str(w.message) for w in rec)


@pytest.mark.parametrize("scale", [1e-160, 2.0**-700, 1e-300, 2.0**-1000])
def test_quantile_and_contributions_scale_with_the_tolerances(og, scale):
    tol = pkmsens.Tolerances(values=np.where(IS_ANGLE, math.radians(0.02), 0.04) * (1 + np.arange(60) / 60))
    small = pkmsens.Tolerances(values=np.array(tol.values) * scale)
    q = np.array([1e-6, 0.5, 0.99])
    rtol = 1e-12 if math.frexp(scale)[0] == 0.5 else 1e-9  # a power of two scales exactly
    for a, b in zip(og.quantile(_diag(og), small, q), og.quantile(_diag(og), tol, q)):
        assert np.all(a > 0)
        np.testing.assert_allclose(a / scale, b, rtol=1e-6 if scale < 1e-307 else rtol)  # subnormal inputs
    c, c0 = og.contributions(og.Q2, small), og.contributions(og.Q2, tol)
    np.testing.assert_allclose(c.variance_position.sum(), 1.0, rtol=1e-12)
    np.testing.assert_allclose(c.variance_position, c0.variance_position, rtol=1e-6 if scale < 1e-307 else rtol)
    np.testing.assert_allclose(
        c.variance_orientation, c0.variance_orientation, rtol=1e-6 if scale < 1e-307 else rtol, atol=1e-300
    )
    np.testing.assert_array_equal(c.order_position[:10], c0.order_position[:10])


def test_concurrent_allocations_restore_the_blas_threads():
    """The BLAS limit of an allocation is process-wide: two allocations whose contexts exit out
    of order (thread A in, B in, A out, B out) left BLAS at one thread with threadpool_limits."""
    threadpoolctl = pytest.importorskip("threadpoolctl")
    from pkmsens._synthesis import _one_blas_thread

    def blas_threads():
        return [i["num_threads"] for i in threadpoolctl.threadpool_info() if i["user_api"] == "blas"]

    if not blas_threads():
        pytest.skip("no BLAS library seen by threadpoolctl")
    with threadpoolctl.threadpool_limits(limits=2, user_api="blas"):
        before = blas_threads()
        a, b = _one_blas_thread(), _one_blas_thread()
        a.__enter__()
        b.__enter__()
        assert set(blas_threads()) == {1}
        a.__exit__(None, None, None)
        assert set(blas_threads()) == {1}  # b still runs
        b.__exit__(None, None, None)
        assert blas_threads() == before


# ---- unit-free cost defaults (docs/math.md#cost-model) -------------------------------------------------
def _unit_free_cost(model, k, f_length, f_angle):
    """The unit-free recipe written in other units (lengths times f_length, angles times f_angle):
    power sum (t_ref / t)^k, exponential sum e exp(-t / t_ref), both in those units."""
    f = np.where(IS_ANGLE, f_angle, f_length)

    def cost(t):
        tu, ru = t * f, REF * f
        if model == "power":
            return float(np.sum((ru / tu) ** k))
        return float(np.sum(math.e * np.exp(-tu / ru)))

    return cost


@pytest.mark.parametrize("model, k", [("power", 2.0), ("exponential", None)])
def test_cost_defaults_are_unit_free(og, model, k):
    poses = np.array([og.Q1, og.Q2, [0.0, 0.0, 0.0]])
    spec = {"model": model} if k is None else {"model": model, "k": k}
    a = og.allocate_tolerances(position=0.05, probability=0.99, poses=poses, check_samples=200, cost=spec)
    for f_length, f_angle in ((1000.0, 1000.0), (1000.0, 180.0 / math.pi)):  # um and mrad; um and deg
        b = og.allocate_tolerances(
            position=0.05,
            probability=0.99,
            poses=poses,
            check_samples=200,
            cost=_unit_free_cost(model, k, f_length, f_angle),
        )
        f = _unit_free_cost(model, k, f_length, f_angle)
        assert abs(f(a.tolerances.values) - f(b.tolerances.values)) <= 1e-4 * f(b.tolerances.values)
        assert abs(a.cost - f(b.tolerances.values)) <= 1e-4 * a.cost  # the library's cost is that function
        if model == "power":  # a curved cost: the optimum itself is the same
            np.testing.assert_allclose(a.tolerances.values, b.tolerances.values, rtol=2e-3)
    # at the reference every parameter costs 1 (the reciprocal's 60), whatever the model
    assert abs(og.allocate_tolerances(position=0.05, poses=poses, check_samples=200, cost=spec).baseline.cost) > 0
    ref_cost = _unit_free_cost(model, k, 1.0, 1.0)(REF)
    assert abs(ref_cost - 60.0) < 1e-9
    assert a.cost_model["model"] == model and "unit-free" in a.cost_model["b"]
    # the former default b = t_ref (a length for power k = 2) is not unit-free: written in um and deg it
    # weights lengths and angles differently, and the allocation moves (the test can fail)
    fa = np.where(IS_ANGLE, 180.0 / math.pi, 1000.0)
    if model == "power":
        old = og.allocate_tolerances(
            position=0.05,
            probability=0.99,
            poses=poses,
            check_samples=200,
            cost=lambda t: float(np.sum((REF * fa) / (t * fa) ** 2)),
        )
        assert np.max(np.abs(np.log(old.tolerances.values / a.tolerances.values))) > 0.1


# ---- distributions in synthesis (docs/math.md#distributions) ---------------------------------------------
def test_truncnormal_std_factor_against_scipy():
    from scipy.stats import truncnorm

    from pkmsens._synthesis import _std_factor

    for k in (0.5, 1.0, 2.0, 3.0):
        assert abs(_std_factor("truncnormal", k) - truncnorm.std(-k, k) / k) < 1e-12
    assert _std_factor("uniform", 3.0) == 1 / math.sqrt(3)


def _linear_mc(og, pose, t, draw, n, rng, mean=0.0):
    J = np.asarray(og._core.raw_jacobian(np.asarray([pose], float)))[0]
    E = mean + draw(rng, (n, 60)) * t
    X = E @ J.T
    return np.linalg.norm(X[:, :3], axis=1), np.linalg.norm(X[:, 3:], axis=1)


@pytest.mark.parametrize("distribution, shift", [("uniform", 0.0), ("normal", 0.2)])
def test_allocation_under_other_distributions_meets_the_requirement(og, distribution, shift):
    eo = math.radians(0.05)
    a = og.allocate_tolerances(
        position=0.05,
        orientation=eo,
        probability=0.99,
        poses=[og.Q2],
        distribution=distribution,
        shift=shift,
        check_samples=500,
        verify_samples=20000,
    )
    assert a.requirement["distribution"] == distribution and a.requirement["shift"] == shift
    assert a.tolerances.distribution == distribution and distribution.split()[0] in a.check.note
    t = np.asarray(a.tolerances.values)
    rng = np.random.default_rng(11)
    mean = 0.0
    if shift:  # the worst signs of |dp| at the pose, as documented
        signs = np.sign(og.worst_case(og.Q2, pkmsens.Tolerances(values=t)).position_errors)
        mean = shift * t * np.where(signs < 0, -1.0, 1.0)
    draw = (lambda r, s: r.uniform(-1, 1, s)) if distribution == "uniform" else (lambda r, s: r.standard_normal(s) / 3)
    n = 200_000
    dp, dt = _linear_mc(og, og.Q2, t, draw, n, rng, mean)  # independent: linear model, numpy draws
    se = math.sqrt(0.99 * 0.01 / n)
    worst = min(np.mean(dp <= 0.05), np.mean(dt <= eo))
    assert abs(worst - 0.99) < 5 * se + 5e-4  # binds (the verification's 20000 samples allow 5e-4)
    assert np.mean(dp <= 0.05) >= 0.99 - 5 * se - 5e-4 and np.mean(dt <= eo) >= 0.99 - 5 * se - 5e-4
    # the normal shortcut would be wrong here: it is tighter or looser than the honest allocation
    g = og.allocate_tolerances(position=0.05, orientation=eo, probability=0.99, poses=[og.Q2], check_samples=500)
    assert np.max(np.abs(np.log(g.tolerances.values / t))) > 0.05


# ---- correlated and calibrated errors (docs/math.md#calibrated-errors) -------------------------------------
def _groups_with(name, members):
    types = list(dict.fromkeys(s[:-1] for s in RAW))
    return {name: members, **{ty: [ty] for ty in types if ty not in members}}


def test_fully_correlated_bars_are_one_draw(og):
    poses = np.array([og.Q1, og.Q2, [0.0, 0.0, 0.0]])
    groups = _groups_with("bars", ["dL1", "dL2"])
    a = og.allocate_tolerances(
        position=0.05,
        probability=0.99,
        poses=poses,
        groups=groups,
        check_samples=20000,
        correlation={"bars": (["dL1", "dL2"], 1.0)},
    )
    assert "correlation 1" in a.requirement["errors"]
    t = np.asarray(a.tolerances.values)
    sig = t / 3
    # independent: the six bars are one normal variable (column sum), the rest independent
    bars = [k for k, s in enumerate(RAW) if s[:-1] in ("dL1", "dL2")]
    worst = 1.0
    for pose in poses:
        J = np.asarray(og._core.raw_jacobian(np.array([pose])))[0, :3]
        others = [k for k in range(60) if k not in bars]
        C = (J[:, others] * sig[others] ** 2) @ J[:, others].T
        col = J[:, bars].sum(axis=1) * sig[bars[0]]
        C = C + np.outer(col, col)
        lam = np.linalg.eigvalsh(C)
        worst = min(worst, float(pkmsens._core.gchisq_cdf_batch(lam[None].copy(), np.array([0.05**2]))[0]))
    assert abs(worst - 0.99) < 1e-6
    # numpy Monte Carlo with one draw for the bars agrees
    rng = np.random.default_rng(5)
    e = rng.standard_normal((200_000, 60)) * sig
    e[:, bars] = rng.standard_normal((200_000, 1)) * sig[bars[0]]
    J = np.asarray(og._core.raw_jacobian(np.array([og.Q2])))[0, :3]
    p = np.mean(np.linalg.norm(e @ J.T, axis=1) <= 0.05)
    assert p >= 0.99 - 4 * math.sqrt(0.99 * 0.01 / len(e))
    assert a.check.holds
    # rho = 0: the independent allocation
    b = og.allocate_tolerances(
        position=0.05,
        probability=0.99,
        poses=poses,
        groups=groups,
        check_samples=300,
        correlation={"bars": (["dL1", "dL2"], 0.0)},
    )
    c = og.allocate_tolerances(position=0.05, probability=0.99, poses=poses, groups=groups, check_samples=300)
    np.testing.assert_allclose(b.tolerances.values, c.tolerances.values, rtol=1e-6)


def test_planned_position_calibration_makes_the_specification_cheaper(og):
    eo = math.radians(0.05)
    poses = np.array([og.Q1, og.Q2, [0.0, 0.0, 0.0], [og.Q1[0], og.Q2[1], og.Q1[2]]])
    bounds = {"length": (0.0005, 0.2), "angle": (math.radians(0.0003), math.radians(0.12))}
    plain = og.allocate_tolerances(
        position=0.05, orientation=eo, probability=0.99, poses=poses, bounds=bounds, check_samples=300
    )
    from pkmsens._calibration import _check_measurements

    design = og.design_calibration(kind="position", k=20, candidates=og.calibration_grid(5))
    cal = og.allocate_tolerances(
        position=0.05,
        orientation=eo,
        probability=0.99,
        poses=poses,
        bounds=bounds,
        check_samples=20000,
        calibrated=design,
    )
    assert cal.cost <= 0.7 * plain.cost
    assert "calibration measurements" in cal.requirement["errors"]
    # independent: simulate the calibration (least squares of the base parameters on the design's
    # identification Jacobian), then the compensated pose error by numpy Monte Carlo
    base = [RAW.index(b) for b in og.identifiability(design).base_parameters]
    H = np.asarray(_calibration._jacobian_for(og, _check_measurements(design)))[:, :60]
    t = np.asarray(cal.tolerances.values)
    rng = np.random.default_rng(6)
    e = rng.standard_normal((20_000, 60)) * (t / 3)
    fit = np.linalg.lstsq(H[:, base], (e @ H.T).T, rcond=None)[0].T  # (n, |B|)
    res = e.copy()
    res[:, base] -= fit
    for pose in cal.active_poses[:2]:
        J = np.asarray(og._core.raw_jacobian(np.array([pose])))[0]
        X = res @ J.T
        assert np.max(np.linalg.norm(X[:, :3], axis=1)) < 1e-6  # the position error is compensated
        p = np.mean(np.linalg.norm(X[:, 3:], axis=1) <= eo)
        assert abs(p - 0.99) < 4 * math.sqrt(0.99 * 0.01 / len(e)) + 2e-3
        # without the calibration these tolerances would miss the requirement by far
        assert np.mean(np.linalg.norm(e @ J[:3].T, axis=1) <= 0.05) < 0.9


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(correlation={"x": (["dL1", "dax"], 1.0)}), "must share one tolerance group"),
        (dict(correlation={"x": (["dL1"], 2.0)}), r"rho must be in \[0, 1\]"),
        (dict(correlation={"x": (["nope"], 1.0)}), "unknown parameter 'nope'"),
        (dict(correlation={"x": (["dL11", "dL12"], 1.0)}, probability=None), "need a probabilistic requirement"),
        (dict(calibrated="laser"), "calibrated must be one of"),
    ],
)
def test_correlation_and_calibration_bad_input(og, kwargs, match):
    args = dict(position=0.05, poses=[og.Q2], check_samples=100)
    args.update(kwargs)
    with pytest.raises((ValueError, TypeError), match=match):
        og.allocate_tolerances(**args)


# ---- deflection as a requirement: allocate_tolerances(..., wrench=) ---------------------------------------
def _elastic_norms(m, P, w):
    """|dp|, |dtheta| of the linear deflection K^-1 w at the poses P (numpy on m.stiffness)."""
    x = np.linalg.solve(m.stiffness(np.atleast_2d(P)), np.asarray(w, float))
    return np.linalg.norm(x[:, :3], axis=1), np.linalg.norm(x[:, 3:], axis=1)


W_CUT = np.array([60.0, -40.0, -80.0, 0.0, 0.0, 0.0])  # N: a machining load, no moment


@pytest.mark.parametrize("probability", [None, 0.99])
def test_wrench_at_one_pose_is_the_reduced_threshold(og, probability):
    """At one pose the deflection is one number: the allocation under the load equals the
    allocation without it at the threshold eps - |dp_el| (the same optimum: only the scaling of the
    error map differs)."""
    P = np.array([og.Q2])
    eps = 0.3
    dp, _ = _elastic_norms(og, P, W_CUT)
    kw = dict(probability=probability, poses=P, check_samples=500)
    a = og.allocate_tolerances(position=eps, wrench=W_CUT, **kw)
    b = og.allocate_tolerances(position=eps - dp[0], **kw)
    np.testing.assert_allclose(a.tolerances.values, b.tolerances.values, rtol=1e-6)
    assert a.cost == pytest.approx(b.cost, rel=1e-6)
    assert a.baseline.factor == pytest.approx(b.baseline.factor, rel=1e-9)
    assert a.requirement["position"] == eps and a.requirement["wrench"] == list(W_CUT)
    el = a.requirement["elastic"]
    assert el["position_max"] == pytest.approx(dp[0], rel=1e-12)
    assert el["position_share"] == pytest.approx(dp[0] / eps, rel=1e-12)
    assert el["orientation_share"] is None
    assert a.check.holds


def test_wrench_none_changes_nothing(og):
    kw = dict(position=0.2, orientation=math.radians(0.2), poses=_diag(og), check_samples=300)
    a = og.allocate_tolerances(**kw)
    b = og.allocate_tolerances(wrench=None, **kw)
    assert a == b
    assert "wrench" not in a.requirement and "elastic" not in a.requirement


def test_wrench_per_pose_thresholds_and_monte_carlo(og):
    """Several poses, position and orientation: at each pose the geometric worst case of the
    allocated tolerances is within eps - |d_el(p)| (binding at the active poses), and uniform draws
    on the tolerance box through the exact model, plus the deflection vector, stay within eps."""
    P = _diag(og)
    eps_p, eps_o = 0.3, math.radians(0.25)
    w = np.array([80.0, 60.0, -100.0, 5.0e3, 0.0, -2.5e3])  # with a moment: the platform turns
    a = og.allocate_tolerances(
        position=eps_p, orientation=eps_o, probability=None, poses=P, wrench=w, check_samples=500
    )
    dp, dt = _elastic_norms(og, P, w)
    wc = og.worst_case(P, a.tolerances)
    assert np.all(wc.position <= (eps_p - dp) * (1 + 1e-6))
    assert np.all(wc.orientation <= (eps_o - dt) * (1 + 1e-6))
    ratio = np.max(np.column_stack([wc.position / (eps_p - dp), wc.orientation / (eps_o - dt)]), axis=1)
    assert ratio.max() == pytest.approx(1.0, abs=1e-3)  # the requirement binds somewhere
    assert a.requirement["elastic"]["position_max"] == pytest.approx(dp.max(), rel=1e-12)
    assert a.requirement["elastic"]["orientation_max"] == pytest.approx(dt.max(), rel=1e-12)
    # Exact-model Monte Carlo (numpy draws, uniform on the box) of the total error geometric + elastic.
    rng = np.random.default_rng(7)
    t = np.asarray(a.tolerances.values)
    x = np.linalg.solve(og.stiffness(P), w)
    for j, p in enumerate(P):
        E = rng.uniform(-1.0, 1.0, (4000, 60)) * t
        E[:8] = np.sign(rng.standard_normal((8, 60))) * t  # some vertices of the box
        g_p, g_t = og.pose_error(np.repeat(p[None], len(E), axis=0), E)
        assert np.max(np.linalg.norm(g_p + x[j, :3], axis=1)) <= eps_p * (1 + 1e-3)
        assert np.max(np.linalg.norm(g_t + x[j, 3:], axis=1)) <= eps_o * (1 + 1e-3)
    # the load costs: tighter tolerances than without it
    b = og.allocate_tolerances(position=eps_p, orientation=eps_o, probability=None, poses=P, check_samples=300)
    assert a.cost > b.cost


def test_wrench_probabilistic_check_at_the_reduced_thresholds(og):
    """A probabilistic requirement under a load over the workspace grid: the closed-form probability
    of the geometric error within eps - |dp_el(p)| is >= P at every grid pose, and exact-model normal
    draws plus the deflection meet eps with probability P at the active poses."""
    eps, P_req = 0.2, 0.99
    w = np.array([0.0, 0.0, -100.0, 0.0, 0.0, 0.0])
    a = og.allocate_tolerances(position=eps, probability=P_req, grid=4, wrench=w, check_samples=4000)
    G = og.workspace_grid(4)
    dp, _ = _elastic_norms(og, G, w)
    pp = np.array([og.probability(g, a.tolerances, position=eps - d)[0] for g, d in zip(G, dp)])
    assert pp.min() >= P_req - 1e-6
    assert a.check.holds
    x = np.linalg.solve(og.stiffness(a.active_poses), w)
    rng = np.random.default_rng(3)
    t = np.asarray(a.tolerances.values)
    for j, p in enumerate(a.active_poses):
        E = rng.standard_normal((20000, 60)) * (t / 3.0)
        g_p, _ = og.pose_error(np.repeat(p[None], len(E), axis=0), E)
        hit = np.mean(np.linalg.norm(g_p + x[j, :3], axis=1) <= eps)
        assert hit >= P_req - 3 * math.sqrt(P_req * (1 - P_req) / len(E))


def test_wrench_refused_when_the_deflection_alone_fails(og):
    w = np.array([0.0, 0.0, -1.0e4, 0.0, 0.0, 0.0])  # 10 kN: about 7 mm at Q2
    dp, _ = _elastic_norms(og, og.Q2, w)
    assert dp[0] > 0.3
    with pytest.raises(ValueError, match=r"deflection alone.*reaches the required position = 0.3 mm"):
        og.allocate_tolerances(position=0.3, probability=None, poses=np.array([og.O, og.Q2]), wrench=w)
    with pytest.raises(ValueError, match="deflection alone"):  # over the workspace: found on the grid
        og.allocate_tolerances(position=0.3, grid=3, wrench=w)
    with pytest.raises(ValueError, match=r"wrench must have shape \(6,\)"):
        og.allocate_tolerances(position=0.3, poses=np.array([og.O]), wrench=np.zeros((2, 6)))
    with pytest.raises(ValueError, match="no elastic data"):
        pkmsens.machine("urane_sx").allocate_tolerances(position=0.3, grid=2, wrench=W_CUT)


@pytest.mark.parametrize("name,force", [("orthoglide", 150.0), ("linear_delta", 1.0)])
def test_wrench_feasible_on_a_finer_grid(name, force):
    """Over the workspace (grid 5 and the local search): on a finer grid and random poses the exact
    geometric worst case stays within eps - |dp_el(p)| (1 % slack, as without a load) and binds."""
    m = pkmsens.machine(name)
    eps = 0.3
    w = np.array([force, -0.5 * force, -force, 0.0, 0.0, 0.0])
    a = m.allocate_tolerances(position=eps, probability=None, grid=5, wrench=w, check_samples=500)
    fine = np.asarray(m.workspace_grid(11))
    rng = np.random.default_rng(2)
    lo, hi = m.workspace
    rand = lo + (hi - lo) * rng.random((300, 3))
    fine = np.vstack([fine, rand[m.contains(rand)]])
    dp, _ = _elastic_norms(m, fine, w)
    ratio = m.worst_case(fine, a.tolerances).position / (eps - dp)
    assert ratio.max() <= 1.01
    assert ratio.max() >= 0.99
    assert 0 < a.requirement["elastic"]["position_share"] < 1
    assert a.check.holds


def test_wrench_joint_and_uniform_requirements(og):
    """The joint requirement and uniform errors under a load: the closed-form joint probability at
    the reduced thresholds, and uniform draws through the exact model plus the deflection vector."""
    P = np.array([og.O, og.Q2])
    eps_p, eps_o = 0.3, math.radians(0.25)
    w = np.array([50.0, 0.0, -60.0, 2.0e3, 0.0, 0.0])
    dp, dt = _elastic_norms(og, P, w)
    a = og.allocate_tolerances(
        position=eps_p, orientation=eps_o, probability=0.99, poses=P, joint=True, wrench=w, check_samples=4000
    )
    pj = [og.joint_probability(p, a.tolerances, eps_p - d, eps_o - t) for p, d, t in zip(P, dp, dt)]
    assert min(pj) >= 0.99 - 1e-6 and min(pj) <= 0.99 + 1e-3  # met, and binding
    assert a.requirement["joint"] is True and a.requirement["wrench"] == list(w)
    u = og.allocate_tolerances(
        position=eps_p,
        probability=0.99,
        poses=P,
        distribution="uniform",
        wrench=w,
        verify_samples=20000,
        check_samples=500,
    )
    assert u.check.holds and u.requirement["distribution"] == "uniform"
    rng = np.random.default_rng(11)
    t = np.asarray(u.tolerances.values)
    x = np.linalg.solve(og.stiffness(P), w)
    for j, p in enumerate(P):
        E = rng.uniform(-1.0, 1.0, (20000, 60)) * t
        g_p, _ = og.pose_error(np.repeat(p[None], len(E), axis=0), E)
        hit = np.mean(np.linalg.norm(g_p + x[j, :3], axis=1) <= eps_p)
        assert hit >= 0.99 - 3 * math.sqrt(0.99 * 0.01 / len(E))


def test_an_allocation_that_misses_its_check_warns_with_the_cause(og):
    """A planned position calibration leaves the orientation errors of the compensated parameters
    free: at the default bounds (100 x t_ref) they leave the linear range and the exact-model check
    misses; the call says so (AllocationWarning at the caller's line, the poses and the cause), and
    an independent exact-model Monte Carlo at the first pose it names confirms the miss. Within
    the linear range (bounds of 0.5 mm, 0.005 rad) nothing is said and the check holds."""
    import re

    kw = dict(position=0.05, orientation=np.radians(0.05), probability=0.99, calibrated="position")
    with pytest.warns(pkmsens.AllocationWarning, match=r"linear range") as rec:
        a = og.allocate_tolerances(**kw)
    assert rec[0].filename == __file__
    assert not a.check.holds
    at = re.search(r"at \(([-\d.]+), ([-\d.]+), ([-\d.]+)\)", str(rec[0].message))
    pose = np.array([float(x) for x in at.groups()])
    r = og.monte_carlo(pose, a.tolerances, n=20000, seed=77, model="exact", orientation=np.radians(0.05))
    assert r.p_orientation < 0.99 - 3 * np.sqrt(0.99 * 0.01 / 20000)
    bounds = {"length": (5e-4, 0.5), "angle": (np.radians(3e-4), 0.005)}
    with warnings.catch_warnings():
        warnings.simplefilter("error", pkmsens.AllocationWarning)
        b = og.allocate_tolerances(bounds=bounds, **kw)
    assert b.check.holds
