"""The Orthoglide model through the Python API: docs/math.md checks against closed-form facts,
the two DVM routes against each other, and both against finite differences of the exact model."""

import numpy as np
import pytest
from conftest import random_poses

import pkmsens


def test_names_and_shapes(og):
    assert len(pkmsens.LINKAGE_PARAMETERS) == 18 and pkmsens.LINKAGE_PARAMETERS[:6] == (
        "a1",
        "h1",
        "k1",
        "rho1",
        "L1",
        "r1",
    )
    assert len(pkmsens.RAW_PARAMETERS) == 60 and pkmsens.RAW_PARAMETERS[5] == "dthAy1"
    assert pkmsens.RAW_PARAMETERS[20 + 11] == "dL12"
    assert len(pkmsens.POSITION_PARAMETERS) == 33 and pkmsens.POSITION_PARAMETERS[11] == "dL2"
    assert pkmsens.ORIENTATION_PARAMETERS[:6] == ("dl1", "dm1", "dthAx1", "dthAy1", "dgx1", "dgy1")
    assert (og.L, og.d, og.r) == (310.58, 80.0, 31.0)
    assert og.a == pytest.approx(31.0 + 310.58 + 73.21)
    np.testing.assert_allclose(og.Q1, [-73.21] * 3)
    np.testing.assert_allclose(og.Q2, [126.79] * 3)
    np.testing.assert_allclose(og.O, [0, 0, 0])
    lo, hi = og.workspace
    np.testing.assert_allclose(lo, og.Q1)
    np.testing.assert_allclose(hi, og.Q2)
    p = og.Q2
    assert og.inverse_kinematics(p).shape == (3,)
    assert og.forward_kinematics(og.inverse_kinematics(p)).shape == (3,)
    assert og.velocity_transmission_factors(p).shape == (3,)
    assert og.linkage_sensitivity(p).shape == (3, 18)
    s = og.dvm(p)
    shapes = {
        "J": (3, 33),
        "J_theta": (3, 18),
        "J_pp": (3, 21),
        "J_ptheta": (3, 18),
        "J_raw": (3, 60),
        "J_theta_raw": (3, 60),
    }
    for k, shape in shapes.items():
        assert getattr(s, k).shape == shape
    assert og.mu(p).shape == (11,) and og.nu(p).shape == (6,) and og.nu_small_angle(p).shape == (6,)
    dp, th = og.pose_error(p, np.zeros(60))
    assert dp.shape == (3,) and th.shape == (3,)


def test_a_none_is_start_of_stroke():
    m = pkmsens.Orthoglide(L=300.0, r=25.0)
    assert m.a == pytest.approx(25.0 + 300.0 + 73.21)
    rho = m.inverse_kinematics([-73.21, 0, 0])
    assert rho[0] == pytest.approx(0.0, abs=1e-9)
    assert pkmsens.Orthoglide(a=500.0).a == 500.0


def test_batch_equals_loop(og, rng):
    P = random_poses(rng, 7)
    for name in (
        "inverse_kinematics",
        "velocity_transmission_factors",
        "linkage_sensitivity",
        "mu",
        "nu",
        "nu_small_angle",
    ):
        batch = getattr(og, name)(P)
        assert batch.shape[0] == 7
        for i in range(7):
            np.testing.assert_array_equal(batch[i], getattr(og, name)(P[i]))
    s = og.dvm(P)
    for i in range(7):
        si = og.dvm(P[i])
        for k in ("J", "J_theta", "J_pp", "J_ptheta", "J_raw", "J_theta_raw"):
            np.testing.assert_array_equal(getattr(s, k)[i], getattr(si, k))
    E = rng.normal(scale=1e-3, size=(7, 60))
    dp, th = og.pose_error(P, E)
    for i in range(7):
        dpi, thi = og.pose_error(P[i], E[i])
        np.testing.assert_array_equal(dp[i], dpi)
        np.testing.assert_array_equal(th[i], thi)


def test_transmission_factors(og):
    g = np.linspace(-73.21, 126.79, 9)
    P = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    f = og.velocity_transmission_factors(P)
    assert f.min() >= 0.5 - 1e-3 and f.max() <= 2 + 1e-3
    np.testing.assert_allclose(og.velocity_transmission_factors(og.O), [1, 1, 1], atol=1e-12)
    assert og.velocity_transmission_factors(og.Q1)[0] == pytest.approx(2.0, abs=5e-4)
    np.testing.assert_allclose(og.velocity_transmission_factors(og.Q2), [2, 2, 0.5], atol=5e-4)
    # O is isotropic: condition number 1.
    f0 = og.velocity_transmission_factors(og.O)
    assert f0.max() / f0.min() == pytest.approx(1.0, abs=1e-12)


def test_linkage_C_at_O_and_Q2(og):
    C = og.linkage_sensitivity(og.O)
    expected = np.zeros((3, 18))
    for i in range(3):
        expected[i, 6 * i : 6 * i + 6] = [-1, 0, 0, 1, 1, 1]
    np.testing.assert_allclose(C, expected, atol=1e-12)
    C2 = og.linkage_sensitivity(og.Q2)
    L1 = pkmsens.LINKAGE_PARAMETERS.index("L1")
    assert round(C2[0, L1], 3) == 1.837
    assert round(np.linalg.norm(C2[:, L1]), 3) == 2.031


def _linkage_fd(m, p, h=1e-6):
    """dp/dq by re-solving F_i(p, q) = 0 (docs/math.md#linkage-method) for perturbed q with a small Newton."""
    rho = m.inverse_kinematics(p)
    a, r, L = m.a, m.r, m.L

    def solve(q):
        x = np.array(p, dtype=float)
        for _ in range(50):
            F, A = np.zeros(3), np.zeros((3, 3))
            for i in range(3):
                ai, hi, ki, rhoi, Li, ri = q[6 * i : 6 * i + 6]
                B = np.zeros(3)
                C = x.copy()
                B[i] = -ai + rhoi
                C[i] -= ri
                others = [j for j in range(3) if j != i]
                B[others[0]], B[others[1]] = hi, ki
                v = C - B
                F[i] = v @ v - Li**2
                A[i] = 2 * v
            dx = np.linalg.solve(A, -F)
            x += dx
            if np.abs(dx).max() < 1e-14:
                break
        return x

    q0 = np.concatenate([[a, 0, 0, rho[i], L, r] for i in range(3)])
    cols = []
    for k in range(18):
        dq = np.zeros(18)
        dq[k] = h
        cols.append((solve(q0 + dq) - solve(q0 - dq)) / (2 * h))
    return np.array(cols).T


def test_linkage_C_against_finite_differences(og, rng):
    for p in list(random_poses(rng, 4)) + [og.Q1, og.Q2]:
        np.testing.assert_allclose(og.linkage_sensitivity(p), _linkage_fd(og, p), atol=2e-6)


def test_generated_linearisation_equals_closed_forms(rng):
    """The symbolic linearisation of the exact closure (generated code) equals the paper's
    closed forms mapped through M33, M18, at 120 random poses and random dimensions."""
    checked = 0
    while checked < 120:
        dims = dict(L=rng.uniform(280, 340), d=rng.uniform(60, 100), r=rng.uniform(20, 40), a=rng.uniform(380, 450))
        m = pkmsens.Orthoglide(**dims)
        p = random_poses(rng, 1)[0]
        try:
            s = m.dvm(p)
        except ValueError:
            continue
        closed_p = s.J @ pkmsens.M33
        closed_t = s.J_theta @ pkmsens.M18
        assert np.linalg.norm(s.J_raw - closed_p) <= 1e-9 * np.linalg.norm(closed_p)
        assert np.linalg.norm(s.J_theta_raw - closed_t) <= 1e-9 * np.linalg.norm(closed_t)
        # J = [J_pp J_pt] rearranged (docs/math.md#closed-forms).
        np.testing.assert_allclose(s.J_ptheta, np.linalg.solve(_F(m, p), _H(m, p)) @ s.J_theta, rtol=1e-9, atol=1e-12)
        checked += 1


def _w(m, p):
    rho = m.inverse_kinematics(p)
    R = m.leg_frames
    W = []
    for i in range(3):
        B = R[i] @ np.array([-m.a + rho[i], 0, 0])
        C = p + R[i] @ np.array([-m.r, 0, 0])
        W.append((C - B) / m.L)
    return np.array(W)


def _F(m, p):
    return _w(m, p)


def _H(m, p):
    R = m.leg_frames
    w = _w(m, p)
    return -np.array([np.cross(R[i] @ np.array([-m.r, 0, 0]), w[i]) for i in range(3)])


def test_mu_nu_at_O(og):
    mu = og.mu(og.O)
    names = [n[:-1] for n in pkmsens.POSITION_PARAMETERS[:11]]
    for k, name in enumerate(names):
        if name in ("dL", "dex"):
            assert mu[k] == pytest.approx(np.sqrt(3), rel=1e-12)
        else:
            assert abs(mu[k]) < 1e-12, name
    Jt = og.dvm(og.O).J_theta
    active = {n[:-1] for k, n in enumerate(pkmsens.ORIENTATION_PARAMETERS) if np.abs(Jt[:, k]).max() > 1e-12}
    assert active == {"dl", "dthAy", "dgy"}


def test_every_parameter_matters_at_Q2(og):
    assert np.all(og.mu(og.Q2) > 1e-3)
    assert np.all(og.nu(og.Q2) > 1e-4)


def test_nu_small_angle_limit(og):
    # nu -> nu_small_angle when the map is scaled down (first order).
    from pkmsens import _core  # noqa: F401

    nu, nus = og.nu(og.Q2), og.nu_small_angle(og.Q2)
    assert np.all(nu <= nus * (1 + 1e-12))
    assert np.all(np.abs(nu - nus) <= 0.5 * nus)


def test_symmetry_between_legs(og):
    """Same-type parameters of different legs act the same: on the diagonal (s, s, s) the legs
    are exchanged by the cyclic permutation of the axes, so their columns are permutations."""
    for s in np.linspace(-73.21, 126.79, 5):
        p = np.array([s, s, s])
        C = og.linkage_sensitivity(p)
        J = og.dvm(p).J
        for leg in (1, 2):
            for k in range(6):
                np.testing.assert_allclose(np.sort(np.abs(C[:, 6 * leg + k])), np.sort(np.abs(C[:, k])), atol=1e-12)
            norms0 = np.linalg.norm(J[:, :11], axis=0)
            np.testing.assert_allclose(
                np.linalg.norm(J[:, 11 * leg : 11 * leg + 11], axis=0), norms0, rtol=1e-9, atol=1e-12
            )


def test_exact_model_zero_and_rotation_angle(og, rng):
    dp, th = og.pose_error(og.Q2, np.zeros(60))
    assert np.abs(dp).max() < 1e-11 and np.abs(th).max() < 1e-14
    e = rng.normal(scale=1e-3, size=60)
    dp, th = og.pose_error(og.Q2, e)
    s = og.dvm(og.Q2)
    # Linear and exact models agree to first order.
    assert np.linalg.norm(dp - s.J_raw @ e) < 0.05 * np.linalg.norm(s.J_raw @ e)
    assert np.linalg.norm(th - s.J_theta_raw @ e) < 0.05 * np.linalg.norm(s.J_theta_raw @ e)


def test_same_drho_on_one_leg_at_O_moves_along_its_axis(og):
    e = np.zeros(60)
    e[pkmsens.RAW_PARAMETERS.index("drho2")] = 0.01
    dp, th = og.pose_error(og.O, e)
    # Exactly: legs 1 and 3 keep their bars of length L, now tilted by 0.01 along y, so the
    # platform also moves by sqrt(L^2 - 0.01^2) - L along x and z (second order).
    second = np.sqrt(og.L**2 - 0.01**2) - og.L
    np.testing.assert_allclose(dp, [second, 0.01, second], rtol=1e-9, atol=1e-13)
    assert np.abs(th).max() < 1e-14


def test_exact_model_converges_for_large_machines():
    """The Newton tolerance never sits below the rounding floor of the lengths (30x machine)."""
    s = 30
    m = pkmsens.Orthoglide(L=310.58 * s, d=80.0 * s, r=31.0 * s)
    rng = np.random.default_rng(4)
    lo, hi = -73.21 * s, 126.79 * s
    for p in rng.uniform(lo, hi, size=(20, 3)):
        try:
            m.inverse_kinematics(p)
        except ValueError:
            continue
        dp, th = m.pose_error(p, np.zeros(60))
        assert np.abs(dp).max() < 1e-9 and np.abs(th).max() < 1e-12


def test_pose_error_near_a_singularity_raises_instead_of_jumping(og):
    """At a parallel singularity of the Orthoglide (det F ~ 1e-16, outside C_u) the exact model
    must not return another assembly of the machine."""
    p = [113.3187677, 286.9960314, -35.38461879]
    with pytest.raises(ValueError, match="singular"):
        og.pose_error(p, np.zeros(60))
    with pytest.raises(ValueError, match="singular|neighbourhood"):
        og.pose_error(p, np.full(60, 1e-9))
