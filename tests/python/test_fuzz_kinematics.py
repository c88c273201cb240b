"""Property-based fuzzing of the kinematics API (hypothesis; the shared layer is fuzz_api.py):
hostile poses through every pose method, batch == loop (bit for bit) and shapes, hostile pose
errors and the exact model's agreement with its linearisation for small errors, hostile
dimensions, the symmetry of the legs (the three legs of the Orthoglide are interchangeable, as are
the three towers of the linear Delta), and empty batches.
"""

from __future__ import annotations

import dataclasses
import decimal
import fractions
import math

import numpy as np
import pytest
from fuzz_api import (
    DVM_SHAPES,
    FUZZ,
    HUGE,
    LD,
    LD2,
    OG,
    POSE_WIDTHS,
    TOL,
    TOLS,
    any_float,
    api,
    check_call_count,
    check_pose_shape,
    expected_single,
    fuzz_calls_at_start,  # noqa: F401  (an autouse fixture: the call count's start)
    in_workspace,
    machine_choice,
    near_workspace,
    ok,
    pose_like,
    special_floats,
)
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import pkmsens

MIN_CALLS = 20_000  # about 80 % of what the file makes (26,146 when written)

# ---------------------------------------------------------------------------------------------
# 1. hostile poses through every pose method
# ---------------------------------------------------------------------------------------------


def call_every_pose_method(m, p):
    results = {}
    for name in POSE_WIDTHS:
        out = api(getattr(m, name), p)
        if ok(out):
            check_pose_shape(name, p, out)
        results[name] = out
    d = api(m.dvm, p)
    if ok(d):
        single = expected_single(p)
        for k, shape in DVM_SHAPES.items():
            got = getattr(d, k).shape
            assert got == (shape if single else (np.asarray(p).shape[0],) + shape), (k, got)
    results["dvm"] = d
    results["pose_error"] = api(m.pose_error, p, np.zeros(60))
    results["worst_case"] = api(m.worst_case, p, TOL)
    results["probability"] = api(m.probability, p, TOL)
    mc = api(m.monte_carlo, p, TOL, n=16, seed=1)
    if ok(mc) and not expected_single(p):
        assert isinstance(mc, list) and len(mc) == np.asarray(p).shape[0]
    results["monte_carlo"] = mc
    # a valid pose input fails everywhere or nowhere (modulo singularity checks): IK decides reach
    if not ok(results["inverse_kinematics"]):
        for name in ("mu", "linkage_sensitivity", "dvm", "worst_case", "probability"):
            assert not ok(results[name]), f"{name} accepted what inverse_kinematics rejected: {p!r}"
    return results


@settings(FUZZ, max_examples=450)
@given(m=machine_choice(), p=pose_like())
def test_hostile_poses(m, p):
    call_every_pose_method(m, p)


@settings(FUZZ, max_examples=120)
@given(m=machine_choice(), p=st.one_of(pose_like(width=3, scale=2000.0)))
def test_hostile_joint_inputs(m, p):
    # forward kinematics from hostile rho; and round trip when it succeeds
    out = api(m.forward_kinematics, p)
    if ok(out) and np.asarray(p).size:
        back = api(m.inverse_kinematics, out)
        if ok(back):
            fwd = api(m.forward_kinematics, back)
            assert ok(fwd)
            np.testing.assert_allclose(fwd, out, atol=1e-6 * (1 + np.abs(out).max()))


# ---------------------------------------------------------------------------------------------
# 2. batch == loop
# ---------------------------------------------------------------------------------------------


@settings(FUZZ, max_examples=150)
@given(data=st.data(), m=machine_choice(), n=st.integers(0, 6))
def test_batch_equals_loop(data, m, n):
    P = np.array([data.draw(near_workspace(m)) for _ in range(n)]).reshape(n, 3)
    E = data.draw(hnp.arrays(np.float64, (n, 60), elements=st.floats(-1e-3, 1e-3)))
    singles = {}
    for name in list(POSE_WIDTHS) + ["dvm", "worst_case", "probability", "pose_error"]:
        fn = getattr(m, name)
        if name in ("worst_case", "probability"):
            batch = api(fn, P, TOL)
            loop = [api(fn, p, TOL) for p in P]
        elif name == "pose_error":
            batch = api(fn, P, E)
            loop = [api(fn, p, e) for p, e in zip(P, E)]
        else:
            batch = api(fn, P)
            loop = [api(fn, p) for p in P]
        singles[name] = loop
        if not all(ok(x) for x in loop):
            assert not ok(batch), f"{name}: the batch succeeded although pose(s) failed alone"
            k = next(i for i, x in enumerate(loop) if not ok(x))
            if name != "pose_error":
                assert f"p[{k}]" in str(batch.exc) or str(loop[k].exc) in str(batch.exc), (name, batch.exc)
            continue
        assert ok(batch), f"{name}: batch failed ({batch.exc}) although every pose succeeded alone"
        if name in POSE_WIDTHS:
            assert batch.shape == (n,) + POSE_WIDTHS[name]
            assert np.array_equal(batch, np.array(loop).reshape(batch.shape)), name
        elif name == "dvm":
            for k in DVM_SHAPES:
                assert np.array_equal(
                    getattr(batch, k), np.array([getattr(x, k) for x in loop]).reshape((n,) + DVM_SHAPES[k])
                ), k
        elif name == "worst_case":
            for f in dataclasses.fields(batch):
                a = np.asarray(getattr(batch, f.name))
                b = np.array([getattr(x, f.name) for x in loop]).reshape(a.shape)
                assert np.array_equal(a, b), f.name
        elif name == "probability":
            assert np.array_equal(batch[0], [x[0] for x in loop]) and np.array_equal(batch[1], [x[1] for x in loop])
        else:
            assert np.array_equal(batch[0], np.array([x[0] for x in loop]).reshape(n, 3))
            assert np.array_equal(batch[1], np.array([x[1] for x in loop]).reshape(n, 3))
    # one error vector broadcast over the batch
    if n and all(ok(x) for x in singles["inverse_kinematics"]):
        b = api(m.pose_error, P, E[0])
        loop = [api(m.pose_error, p, E[0]) for p in P]
        if ok(b) and all(ok(x) for x in loop):
            assert np.array_equal(b[0], np.array([x[0] for x in loop]))
    # a batch of Monte Carlo poses gives the results of the single calls
    if 0 < n <= 3 and all(ok(x) for x in singles["worst_case"]):
        rs = api(m.monte_carlo, P, TOL, n=64, seed=3)
        for p, r in zip(P, rs):
            r1 = api(m.monte_carlo, p, TOL, n=64, seed=3)
            assert r.mean == r1.mean and r.std == r1.std and r.p_position == r1.p_position


# ---------------------------------------------------------------------------------------------
# 3. the exact model: hostile errors, and agreement with the linearisation
# ---------------------------------------------------------------------------------------------


@pytest.mark.filterwarnings("ignore:.*angles are in radians:UserWarning")
@settings(FUZZ, max_examples=250)
@given(data=st.data(), m=machine_choice())
def test_hostile_pose_errors(data, m):
    p = data.draw(in_workspace(m, margin=0.02))
    errors = data.draw(
        st.one_of(
            hnp.arrays(np.float64, 60, elements=st.floats(-1e-3, 1e-3)),
            hnp.arrays(np.float64, 60, elements=st.one_of(st.floats(-10, 10), any_float)),
            hnp.arrays(
                np.float64,
                st.sampled_from([(59,), (61,), (0,), (1, 60), (2, 60), (0, 60), (60, 1), ()]),
                elements=st.floats(-1e-3, 1e-3),
            ),
            pose_like(width=60, scale=1e-3),
        )
    )
    out = api(m.pose_error, p, errors)
    if not ok(out):
        return
    e = np.asarray(errors)  # the API accepted it, so it converts
    if e.dtype.kind == "f" and e.shape == (60,) and np.all(np.abs(e) <= 1e-3):
        # first order: dp = J_raw e + O(|e|^2)
        J = api(m.raw_jacobian, p)
        if ok(J):
            lin = J @ e
            scale = np.abs(J).max() + 1
            err = np.abs(np.concatenate(out) - lin).max()
            # (observed: err < 10 scale^2 max|e|^2 over the workspaces). Newton stops at residuals of
            # 1e-12 mm, which move the pose by up to |J| times that: the floor is 1e-12 scale.
            assert err <= 100 * scale**2 * np.abs(e).max() ** 2 + 1e-12 * scale, (err, np.abs(e).max())


# ---------------------------------------------------------------------------------------------
# 4. hostile dimensions
# ---------------------------------------------------------------------------------------------

DIMS_VALID = {
    "orthoglide": {
        "L": st.floats(150.0, 800.0),
        "d": st.floats(1.0, 200.0),
        "r": st.floats(1.0, 100.0),
        "a": st.one_of(st.none(), st.floats(300.0, 2000.0)),
    },
    "linear_delta": {
        "L": st.floats(150.0, 600.0),
        "R_a": st.floats(50.0, 300.0),
        "r_e": st.floats(1.0, 100.0),
        "d": st.floats(1.0, 100.0),
    },
}
hostile_dim = st.one_of(
    special_floats,
    st.floats(-1e3, 1e3),
    st.floats(1e-300, 1e-3),
    st.floats(1e3, HUGE),
    st.integers(-3, 3),
    st.booleans(),
    st.none(),
    st.text(max_size=3),
    st.complex_numbers(max_magnitude=1),
    st.just([300.0]),
    st.just(np.float32(300.0)),
    st.just(np.array(300.0)),
    st.just(fractions.Fraction(600, 2)),
    st.just(decimal.Decimal("300")),
)


@st.composite
def dims_strategy(draw):
    """(class or machine name, dimensions, unknown keys): valid dimensions but at most two hostile ones."""
    name = draw(st.sampled_from(["orthoglide", "linear_delta"]))
    valid = DIMS_VALID[name]
    dims = {k: draw(valid[k]) for k in valid if draw(st.booleans())}
    for k in draw(st.lists(st.sampled_from(sorted(valid)), max_size=2, unique=True)):
        dims[k] = draw(hostile_dim)
    extra = draw(st.sampled_from([{}, {}, {}, {}, {"q": 1.0}, {"e": 2.0}, {"dims": 1.0}]))
    how = draw(st.sampled_from(["class", "class", "name", "bad name"]))
    if how == "class":
        cls = pkmsens.Orthoglide if name == "orthoglide" else pkmsens.LinearDelta
    elif how == "name":
        cls = name
    else:
        cls = draw(st.sampled_from(["nope", "", "Orthoglide", "linear-delta", "orthoglide "]))
    return cls, dims, extra


@settings(FUZZ, max_examples=220)
@given(spec=dims_strategy(), data=st.data())
def test_hostile_dimensions(spec, data):
    cls, dims, extra = spec
    kwargs = {**dims, **extra}
    if isinstance(cls, str):
        m = api(pkmsens.machine, cls, **kwargs)
    else:
        m = api(cls, **kwargs)
    if not ok(m):
        return
    assert not extra, "an unknown dimension was accepted"
    for key, val in dims.items():
        if val is not None:
            assert m.dimensions[key] == float(val)
    points = list(m.points.values())
    points.append(data.draw(near_workspace(m)))
    for p in points:
        res = {}
        for name in (
            "inverse_kinematics",
            "mu",
            "nu",
            "nu_small_angle",
            "linkage_sensitivity",
            "velocity_transmission_factors",
            "raw_jacobian",
            "dvm",
        ):
            res[name] = api(getattr(m, name), p)
        res["pose_error"] = api(m.pose_error, p, np.full(60, 1e-5))
        res["worst_case"] = api(m.worst_case, p, TOL)
        res["probability"] = api(m.probability, p, TOL)
        res["monte_carlo"] = api(m.monte_carlo, p, TOL, n=8, seed=0)
        if ok(res["inverse_kinematics"]):
            fk = api(m.forward_kinematics, res["inverse_kinematics"])
            # FK(IK(p)) == p does not hold for every design (Orthoglide(L=150) at Q1: a second
            # assembly mode with w_i . u_i > 0 on every leg, see the report), but IK(FK(rho)) == rho does
            if ok(fk):
                back = api(m.inverse_kinematics, fk)
                assert ok(back), back.exc
                np.testing.assert_allclose(
                    back, res["inverse_kinematics"], atol=1e-6 * max(1.0, *m.dimensions.values())
                )


# ---------------------------------------------------------------------------------------------
# 9. symmetry between the legs
# ---------------------------------------------------------------------------------------------


def _flipped_legs(m):
    """Legs whose frame is the image of R_1 under the cyclic symmetry x -> y -> z, turned by 180
    degrees about the guide (R_i = S^i R_1 diag(1, -1, -1))."""
    S = np.array([[0.0, 0, 1], [1, 0, 0], [0, 1, 0]])
    R = m.leg_frames
    out = []
    for i in (1, 2):
        image = np.linalg.matrix_power(S, i) @ R[0]
        if np.allclose(R[i], image @ np.diag([1.0, -1, -1])):
            out.append(i)
        else:
            assert np.allclose(R[i], image), f"leg {i + 1} is not a symmetric image of leg 1"
    return out


FLIPPED_LEGS = _flipped_legs(OG)


def per_leg_norms(M, per_leg):
    return np.linalg.norm(M.reshape(M.shape[0], 3, per_leg), axis=0)  # (3 legs, per_leg)


@settings(FUZZ, max_examples=150)
@given(
    t=st.floats(-73.21, 126.79),
    data=st.data(),
    dims=st.fixed_dictionaries(
        {},
        optional={
            "L": st.floats(290.0, 400.0),
            "d": st.floats(20.0, 120.0),
            "r": st.floats(5.0, 60.0),
            "a": st.floats(420.0, 800.0),
        },
    ),
)
def test_orthoglide_legs_are_symmetric(t, data, dims):
    m = api(pkmsens.Orthoglide, **dims)
    p = np.array([t, t, t])
    rho = api(m.inverse_kinematics, p)
    assume(ok(rho))
    assert np.ptp(rho) <= 1e-12 * (1 + np.abs(rho).max())
    C = api(m.linkage_sensitivity, p)
    d = api(m.dvm, p)
    assume(ok(C) and ok(d))
    for M, per_leg in ((C, 6), (d.J, 11), (d.J_theta, 6), (d.J_raw, 20), (d.J_theta_raw, 20), (d.J_pp, 7)):
        norms = per_leg_norms(M, per_leg)
        if per_leg == 20:
            # R_2 is the cyclic image of R_1 turned by 180 degrees about its guide (docs/math.md#machine-model): its bar
            # j = 1 is where the image of bar 2 of leg 1 is, so dL1 and dL2 swap on that leg
            for leg in FLIPPED_LEGS:
                norms[leg, [11, 12]] = norms[leg, [12, 11]]
        np.testing.assert_allclose(norms[1], norms[0], rtol=1e-9, atol=1e-12 * (1 + norms.max()))
        np.testing.assert_allclose(norms[2], norms[0], rtol=1e-9, atol=1e-12 * (1 + norms.max()))
    # the three velocity transmission factors on the diagonal: two equal ones
    vtf = api(m.velocity_transmission_factors, p)
    assert min(abs(vtf[0] - vtf[1]), abs(vtf[1] - vtf[2])) <= 1e-9 * vtf[0]
    # off the diagonal: a cyclic permutation of the axes permutes the legs
    q = data.draw(in_workspace(m, 0.0))
    qc = q[[2, 0, 1]]
    tol = data.draw(st.sampled_from(TOLS[:3]))
    for name in ("mu", "nu", "nu_small_angle", "velocity_transmission_factors"):
        a, b = api(getattr(m, name), q), api(getattr(m, name), qc)
        if ok(a):
            np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-12 * (1 + np.abs(a).max()))
    a, b = api(m.worst_case, q, tol), api(m.worst_case, qc, tol)
    if ok(a):
        assert math.isclose(a.position, b.position, rel_tol=1e-9) and math.isclose(
            a.orientation, b.orientation, rel_tol=1e-9
        )
    if tol.distribution == "normal":
        a, b = api(m.probability, q, tol), api(m.probability, qc, tol)
        if ok(a):
            np.testing.assert_allclose(b, a, atol=1e-7)


@settings(FUZZ, max_examples=100)
@given(data=st.data(), m=st.sampled_from([LD, LD2]), turns=st.integers(1, 2))
def test_linear_delta_towers_are_symmetric(data, m, turns):
    q = data.draw(in_workspace(m, 0.0))
    c, s = math.cos(2 * math.pi * turns / 3), math.sin(2 * math.pi * turns / 3)
    qr = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ q
    for name in ("mu", "nu_small_angle", "velocity_transmission_factors"):  # nu is frame-dependent
        a, b = api(getattr(m, name), q), api(getattr(m, name), qr)
        if ok(a):
            np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-9 * (1 + np.abs(a).max()))
    a, b = api(m.worst_case, q, TOL), api(m.worst_case, qr, TOL)
    if ok(a):
        assert math.isclose(a.position, b.position, rel_tol=1e-9)
    # on the axis the three towers see the same joint value and the same sensitivities
    axis = np.array([0.0, 0.0, q[2]])
    rho, d = api(m.inverse_kinematics, axis), api(m.dvm, axis)
    if ok(rho) and ok(d):
        assert np.ptp(rho) <= 1e-9 * (1 + np.abs(rho).max())
        norms = per_leg_norms(d.J, 11)
        np.testing.assert_allclose(norms[1:], norms[[0, 0]], rtol=1e-9, atol=1e-12 * (1 + norms.max()))


# ---------------------------------------------------------------------------------------------
# 11. empty batches: what the API does today (consistent empty results, no garbage)
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("m", [OG, LD], ids=["orthoglide", "linear_delta"])
def test_empty_batches(m):
    E = np.zeros((0, 3))
    for name, tail in POSE_WIDTHS.items():
        out = api(getattr(m, name), E)
        assert out.shape == (0,) + tail and out.dtype == np.float64
    d = api(m.dvm, E)
    for k, shape in DVM_SHAPES.items():
        assert getattr(d, k).shape == (0,) + shape
    for errors in (np.zeros(60), np.zeros((0, 60))):
        dp, th = api(m.pose_error, E, errors)
        assert dp.shape == th.shape == (0, 3)
    assert not ok(api(m.pose_error, E, np.zeros((2, 60))))
    wc = api(m.worst_case, E, TOL)
    assert wc.position.shape == wc.orientation.shape == (0,)
    assert wc.position_bounds.shape == (0, 2) and wc.position_errors.shape == (0, 60)
    pp, po = api(m.probability, E, TOL)
    assert pp.shape == po.shape == (0,)
    assert api(m.monte_carlo, E, TOL, n=10) == []


# ---------------------------------------------------------------------------------------------
# the call count (runs last in file order)
# ---------------------------------------------------------------------------------------------


def test_zz_call_count(request):
    check_call_count(request, MIN_CALLS)
