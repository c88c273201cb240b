"""Tests of the numpy reference implementation (reference.py) against facts of docs/math.md:
closed-form values at O, Q1, Q2, finite differences of the exact model, exact rigid-motion
facts, symmetry between legs - never against its own recorded output."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import reference as ref  # noqa: E402


def _load_bench():
    spec = importlib.util.spec_from_file_location("numpy_baseline", HERE.parents[1] / "bench" / "numpy_baseline.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


bench = _load_bench()

LEG = {name: k for k, name in enumerate(ref.POSITION_LEG)}
OLEG = {name: k for k, name in enumerate(ref.ORIENTATION_LEG)}
RAW = {name: k for k, name in enumerate(ref.RAW_PARAMETERS)}


def cube_grid(n):
    g = np.linspace(ref.CUBE_LO, ref.CUBE_HI, n)
    return np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)


def random_poses(n, seed):
    return np.random.default_rng(seed).uniform(ref.CUBE_LO, ref.CUBE_HI, size=(n, 3))


# --- labels and maps ----------------------------------------------------------------------


def test_labels():
    assert len(ref.RAW_PARAMETERS) == 60 and len(set(ref.RAW_PARAMETERS)) == 60
    assert ref.RAW_PARAMETERS[:4] == ("dax1", "day1", "daz1", "drho1")
    assert ref.RAW_PARAMETERS[11:13] == ("dL11", "dL21")
    assert ref.RAW_PARAMETERS[20 + 5] == "dthAy2" and ref.RAW_PARAMETERS[-1] == "dCz3"
    assert len(ref.POSITION_PARAMETERS) == 33 and ref.POSITION_PARAMETERS[11:13] == ("dL2", "dex2")
    assert ref.POSITION_PARAMETERS[:11] == (
        "dL1",
        "dex1",
        "dey1",
        "dez1",
        "dthAx1",
        "dthAy1",
        "dthAz1",
        "dl1",
        "dm1",
        "dgx1",
        "dgy1",
    )
    assert ref.ORIENTATION_PARAMETERS[:6] == ("dl1", "dm1", "dthAx1", "dthAy1", "dgx1", "dgy1")
    assert ref.LINKAGE_PARAMETERS[:7] == ("a1", "h1", "k1", "rho1", "L1", "r1", "a2")
    assert ref.RAW_IS_ANGLE.sum() == 27  # dthA, dthB, dthC: 9 per leg


def test_maps_follow_the_definitions():
    """docs/math.md#closed-forms: de = da + drho e1 - dC, dgamma = dthB - dthC, dm = db - dc,
    dl = dL1 - dL2, dL = (dL1 + dL2)/2; evaluated on a random raw error vector."""
    e = np.random.default_rng(3).standard_normal(60)
    q, t = ref.M33 @ e, ref.M18 @ e
    for i in (1, 2, 3):
        g = {name: e[RAW[f"{name}{i}"]] for name in ref.RAW_LEG}
        qi = dict(zip(ref.POSITION_LEG, q[11 * (i - 1) : 11 * i]))
        ti = dict(zip(ref.ORIENTATION_LEG, t[6 * (i - 1) : 6 * i]))
        assert qi["dL"] == pytest.approx((g["dL1"] + g["dL2"]) / 2)
        assert qi["dex"] == pytest.approx(g["dax"] + g["drho"] - g["dCx"])
        assert qi["dey"] == pytest.approx(g["day"] - g["dCy"])
        assert qi["dez"] == pytest.approx(g["daz"] - g["dCz"])
        assert qi["dthAz"] == pytest.approx(g["dthAz"])
        for s in (qi, ti):
            assert s["dl"] == pytest.approx(g["dL1"] - g["dL2"])
            assert s["dm"] == pytest.approx(g["db"] - g["dc"])
            assert s["dthAx"] == pytest.approx(g["dthAx"]) and s["dthAy"] == pytest.approx(g["dthAy"])
            assert s["dgx"] == pytest.approx(g["dthBx"] - g["dthCx"])
            assert s["dgy"] == pytest.approx(g["dthBy"] - g["dthCy"])


# --- kinematics (docs/math.md#machine-model) ------------------------------------------------------------------


def test_ik_fk_round_trip():
    P = np.vstack([cube_grid(5), random_poses(50, 1)])
    rho = ref.inverse_kinematics(P)
    np.testing.assert_allclose(ref.forward_kinematics(rho), P, atol=1e-9)
    for p, r in zip(P[::17], rho[::17]):  # single-pose calls agree
        np.testing.assert_allclose(ref.forward_kinematics(ref.inverse_kinematics(p)), p, atol=1e-9)
        np.testing.assert_allclose(ref.inverse_kinematics(p), r, atol=1e-12)
    # bars of length L, on the branch w_i . u_i > 0; rho runs over [0, 256.99] in C_u
    w, _ = ref.bar_directions(P)
    np.testing.assert_allclose(np.linalg.norm(w, axis=-1), 1.0, atol=1e-12)
    assert np.all(np.einsum("nkx,kx->nk", w, ref.U) > 0)
    np.testing.assert_allclose(ref.inverse_kinematics([ref.CUBE_LO, 0, 0])[0], 0.0, atol=1e-9)
    grid_rho = ref.inverse_kinematics(cube_grid(9))
    assert grid_rho.min() > 0
    assert grid_rho.max() == pytest.approx(256.99, abs=5e-3)  # at Q2


def test_ik_unreachable_raises():
    with pytest.raises(ValueError):
        ref.inverse_kinematics([0.0, 400.0, 0.0])  # leg 1: q_y = 400 > L
    with pytest.raises(ValueError):
        ref.inverse_kinematics(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 311.0]]))


def test_transmission_factors():
    np.testing.assert_allclose(ref.velocity_transmission_factors(ref.O), [1, 1, 1], atol=1e-12)
    assert ref.velocity_transmission_factors(ref.Q1).max() == pytest.approx(2.000, abs=5e-4)
    np.testing.assert_allclose(ref.velocity_transmission_factors(ref.Q2), [2, 2, 0.5], atol=5e-4)
    s = ref.velocity_transmission_factors(cube_grid(11))
    # the dimensions are rounded to 0.01 mm: the bounds hold to 3 decimals (max 2.00017 at Q1)
    assert s.min() >= 0.5 - 5e-4 and s.max() <= 2 + 5e-4


def test_transmission_factors_against_fk_finite_differences():
    """dP/drho from central differences of the forward kinematics."""
    for p in random_poses(3, 2):
        rho, h = ref.inverse_kinematics(p), 1e-5
        Jfd = np.column_stack(
            [(ref.forward_kinematics(rho + h * e) - ref.forward_kinematics(rho - h * e)) / (2 * h) for e in np.eye(3)]
        )
        np.testing.assert_allclose(
            np.linalg.svd(Jfd, compute_uv=False), ref.velocity_transmission_factors(p), rtol=1e-7
        )


# --- linkage method (docs/math.md#linkage-method) --------------------------------------------------------------


def test_linkage_C_at_O():
    expected = np.zeros((3, 18))
    for i in range(3):
        expected[i, 6 * i : 6 * i + 6] = [-1, 0, 0, 1, 1, 1]
    np.testing.assert_allclose(ref.linkage_C(ref.O), expected, atol=1e-12)


def test_linkage_C_at_Q2():
    c_L1 = ref.linkage_C(ref.Q2)[:, ref.LINKAGE_PARAMETERS.index("L1")]
    assert round(c_L1[0], 3) == 1.837
    assert round(np.linalg.norm(c_L1), 3) == 2.031


def test_linkage_C_against_fk_finite_differences():
    """The rho, a, L, r columns of C from central differences of the forward kinematics
    (the leg's a_i, r_i move S_i along u_i like rho_i: S_i = (rho_i + r - a) u_i)."""
    h = 1e-5
    for p in random_poses(3, 4):
        rho, C = ref.inverse_kinematics(p), ref.linkage_C(p)
        for i in range(3):
            e = np.eye(3)[i] * h
            d_rho = (ref.forward_kinematics(rho + e) - ref.forward_kinematics(rho - e)) / (2 * h)
            np.testing.assert_allclose(C[:, 6 * i + 3], d_rho, atol=1e-7)
            np.testing.assert_allclose(C[:, 6 * i + 5], d_rho, atol=1e-7)  # r_i
            np.testing.assert_allclose(C[:, 6 * i + 0], -d_rho, atol=1e-7)  # a_i
        # a common change of L: sum of the three L_i columns
        d_L = (ref.forward_kinematics(rho, L=ref.L0 + h) - ref.forward_kinematics(rho, L=ref.L0 - h)) / (2 * h)
        np.testing.assert_allclose(C[:, 4::6].sum(axis=1), d_L, atol=1e-7)


def test_linkage_agrees_with_differential_vector_method():
    """docs/math.md#linkage-method and docs/math.md#closed-forms are independent derivations of the
    same first-order model for
    translations of B_i, C_i and bar lengths: C's columns must equal J's.
    a_i = -dex_i, rho_i = r_i = dex_i, L_i = dL_i; h_i, k_i are base-frame offsets of B_i
    (h: y, x, x; k: z, z, y for legs 1, 2, 3), i.e. de_i = R_i^T (offset direction)."""
    hdir = np.array([[0, 1, 0], [1, 0, 0], [1, 0, 0]], float)
    kdir = np.array([[0, 0, 1], [0, 0, 1], [0, 1, 0]], float)
    for p in np.vstack([ref.Q1, ref.Q2, random_poses(4, 5)]):
        C, Jq = ref.linkage_C(p), ref.J(p)
        for i in range(3):
            Je = Jq[:, 11 * i + 1 : 11 * i + 4]  # dex, dey, dez of leg i
            np.testing.assert_allclose(C[:, 6 * i + 0], -Je[:, 0], atol=1e-12)
            np.testing.assert_allclose(C[:, 6 * i + 1], Je @ (ref.R_LEGS[i].T @ hdir[i]), atol=1e-12)
            np.testing.assert_allclose(C[:, 6 * i + 2], Je @ (ref.R_LEGS[i].T @ kdir[i]), atol=1e-12)
            np.testing.assert_allclose(C[:, 6 * i + 3], Je[:, 0], atol=1e-12)
            np.testing.assert_allclose(C[:, 6 * i + 4], Jq[:, 11 * i], atol=1e-12)
            np.testing.assert_allclose(C[:, 6 * i + 5], Je[:, 0], atol=1e-12)


# --- differential vector method (docs/math.md#closed-forms) --------------------------------------------------


def test_position_at_O_only_dL_and_dex():
    m = ref.mu(ref.O)
    np.testing.assert_allclose(m[[LEG["dL"], LEG["dex"]]], np.sqrt(3), atol=1e-12)
    np.testing.assert_allclose(np.delete(m, [LEG["dL"], LEG["dex"]]), 0, atol=1e-12)


def test_orientation_at_O_only_dl_dthAy_dgy():
    Jt = ref.J_tt(ref.O).reshape(3, 3, 6)  # [m, leg, r]
    moving = [OLEG["dl"], OLEG["dthAy"], OLEG["dgy"]]
    assert np.all(np.linalg.norm(Jt[:, :, moving], axis=0) > 1e-3)
    np.testing.assert_allclose(np.delete(Jt, moving, axis=2), 0, atol=1e-12)
    # magnitudes: dl turns by 1/d about n_i, dthAy and dgy by 1 rad/rad
    np.testing.assert_allclose(np.linalg.norm(Jt[:, :, OLEG["dl"]], axis=0), 1 / ref.D0, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(Jt[:, :, OLEG["dthAy"]], axis=0), 1, rtol=1e-12)


def test_at_Q2_every_parameter_matters():
    assert np.all(ref.mu(ref.Q2) > 1e-2)
    assert np.all(ref.nu(ref.Q2) > 1e-3)


def test_nu_is_the_angle_of_Q():
    """Q_r as printed is Rz(nu_z) Ry(nu_y) Rx(nu_x); nu_r is its rotation angle; for small
    components it tends to the small-angle index."""
    c = np.random.default_rng(6).uniform(0, 1, size=(5, 3))
    for nx, ny, nz in c:
        Q = ref.Q_matrix(nx, ny, nz)
        np.testing.assert_allclose(Q, Rotation.from_euler("ZYX", [nz, ny, nx]).as_matrix(), atol=1e-14)
    for p in (ref.O, ref.Q2):
        comp = ref.nu_components(p)
        angles = Rotation.from_euler("ZYX", np.stack([comp[2], comp[1], comp[0]], -1)).magnitude()
        np.testing.assert_allclose(ref.nu(p), angles, atol=1e-7)
    small = ref.nu_small_angle(ref.O)[OLEG["dl"]]
    assert small == pytest.approx(np.sqrt(3) / ref.D0, rel=1e-12)
    # Rz Ry Rx of three equal small angles c (here c = 1/d): by Baker-Campbell-Hausdorff
    # the angle is sqrt(3) c (1 - c/6 + O(c^2)), slightly below the small-angle index
    c = 1 / ref.D0
    assert ref.nu(ref.O)[OLEG["dl"]] == pytest.approx(small * (1 - c / 6), rel=1e-4)


def test_exact_model_is_consistent_at_zero_error():
    for p in (ref.O, ref.Q2):
        rho = ref.inverse_kinematics(p)
        np.testing.assert_allclose(ref.residual(p, np.eye(3), rho, np.zeros(60)), 0, atol=1e-10)
        dp, theta = ref.pose_error(p, np.zeros(60))
        np.testing.assert_allclose(np.r_[dp, theta], 0, atol=1e-12)


def test_exact_model_rigid_translations():
    """Exact facts: moving every guide origin by t (da_i = R_i^T t) moves the platform by t;
    moving every platform joint by s relative to P (dC_i = R_i^T s) moves P by -s; neither
    rotates the platform."""
    t, s = np.array([0.3, -0.2, 0.5]), np.array([-0.1, 0.4, 0.2])
    p = np.array([50.0, -20.0, 100.0])
    e = np.zeros(60)
    for i in range(3):
        e[20 * i : 20 * i + 3] = ref.R_LEGS[i].T @ t
    dp, theta = ref.pose_error(p, e)
    np.testing.assert_allclose(dp, t, atol=1e-10)
    np.testing.assert_allclose(theta, 0, atol=1e-12)
    e = np.zeros(60)
    for i in range(3):
        e[20 * i + 17 : 20 * i + 20] = ref.R_LEGS[i].T @ s
    dp, theta = ref.pose_error(p, e)
    np.testing.assert_allclose(dp, -s, atol=1e-10)
    np.testing.assert_allclose(theta, 0, atol=1e-12)


@pytest.mark.parametrize("p", [ref.Q2, ref.Q1, *random_poses(2, 7)], ids=["Q2", "Q1", "rand0", "rand1"])
def test_linear_model_is_the_jacobian_of_the_exact_model(p):
    """Central finite differences (step 1e-6 mm or rad) of the exact model, raw error by raw
    error, against J_raw = J M33 and J_theta_raw = J_tt M18; then J and J_tt themselves
    (J = J_raw pinv(M33): M33 has full row rank). Each column to 1e-6 relative (floors:
    1 mm per unit for position, 0.01 rad per unit for orientation)."""
    h = 1e-6
    fd_p, fd_t = np.zeros((3, 60)), np.zeros((3, 60))
    for k in range(60):
        e = np.zeros(60)
        e[k] = h
        (pp, tp), (pm, tm) = ref.pose_error(p, e), ref.pose_error(p, -e)
        fd_p[:, k], fd_t[:, k] = (pp - pm) / (2 * h), (tp - tm) / (2 * h)
    m = ref.dvm(p)

    def check(fd, lin, floor):
        scale = np.maximum(np.abs(lin).max(axis=0), floor)
        err = np.abs(fd - lin).max(axis=0) / scale
        assert err.max() < 1e-6, f"worst column {np.argmax(err)}: relative error {err.max():.2e}"

    check(fd_p, m.J_raw, 1.0)
    check(fd_t, m.J_theta_raw, 1e-2)
    check(fd_p @ np.linalg.pinv(ref.M33), m.J, 1.0)
    check(fd_t @ np.linalg.pinv(ref.M18), m.J_tt, 1e-2)
    # the dropped dthAz, dgz columns of D^{-1} E are zero (n_i is orthogonal to R_i e_2)
    np.testing.assert_allclose(m.J_tt_full[:, [8 * i + k for i in range(3) for k in (4, 7)]], 0, atol=1e-12)


def test_symmetry_on_the_diagonal():
    """On x = y = z the three legs are images of each other (R_3 = Pi^2, R_2 = Pi diag(1,-1,-1),
    Pi the cyclic permutation): same-type parameters of different legs contribute equally."""
    for t in np.linspace(ref.CUBE_LO, ref.CUBE_HI, 5):
        p = np.full(3, t)
        mu_legs = np.sum(ref.J(p).reshape(3, 3, 11) ** 2, axis=0)  # [leg, k]
        np.testing.assert_allclose(mu_legs, np.broadcast_to(mu_legs[0], (3, 11)), rtol=1e-10, atol=1e-14)
        nu_legs = np.sum(ref.J_tt(p).reshape(3, 3, 6) ** 2, axis=0)
        np.testing.assert_allclose(nu_legs, np.broadcast_to(nu_legs[0], (3, 6)), rtol=1e-10, atol=1e-14)
        c_legs = np.linalg.norm(ref.linkage_C(p).reshape(3, 3, 6), axis=0)
        np.testing.assert_allclose(c_legs, np.broadcast_to(c_legs[0], (3, 6)), rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(ref.mu(p) ** 2, 3 * mu_legs[0], rtol=1e-10)


# --- batch version ------------------------------------------------------------------------


def test_batch_equals_single_pose():
    P = np.vstack([ref.O, ref.Q1, ref.Q2, random_poses(20, 8)])
    C, Jr, Jt = bench.batch_jacobians(P, chunk=7)  # chunk boundaries inside the batch
    for k, p in enumerate(P):
        np.testing.assert_allclose(C[k], ref.linkage_C(p), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(Jr[k], ref.J_raw(p), rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(Jt[k], ref.J_theta_raw(p), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(ref.mu(P)[5], ref.mu(P[5]), rtol=1e-13)
    np.testing.assert_allclose(ref.nu(P)[5], ref.nu(P[5]), rtol=1e-13)


def test_linear_mc_baseline():
    """Chunking does not change the numbers; isotropic case against the chi-square CDF."""
    J6 = bench.J6_at(ref.Q2)
    sigma = bench.raw_sigma()
    a = bench.linear_mc(J6, sigma, 20_000, 0.3, np.deg2rad(0.25), seed=4, chunk=20_000)
    b = bench.linear_mc(J6, sigma, 20_000, 0.3, np.deg2rad(0.25), seed=4, chunk=999)
    assert a == b
    # J6 = [I3 0; 0 I3] on 6 of the 60 errors, sigma = 1: |dp|^2 ~ chi2(3)
    from scipy.stats import chi2

    J6 = np.zeros((6, 60))
    J6[:, :6] = np.eye(6)
    pp, po = bench.linear_mc(J6, np.ones(60), 200_000, 1.5, 1.5, seed=1)
    assert pp == pytest.approx(chi2.cdf(1.5**2, 3), abs=5e-3)
    assert po == pytest.approx(chi2.cdf(1.5**2, 3), abs=5e-3)


def test_exact_mc_baseline_close_to_linear():
    """With the paper's small tolerances the exact and linear probabilities agree closely."""
    sigma = bench.raw_sigma()
    ex = bench.exact_mc(ref.Q2, sigma, 200, 0.3, np.deg2rad(0.25), seed=9)
    rng = np.random.default_rng(9)
    e = rng.standard_normal((200, 60)) * sigma  # the same samples, mapped linearly
    y = e @ bench.J6_at(ref.Q2).T
    lin = (
        np.mean(np.linalg.norm(y[:, :3], axis=1) <= 0.3),
        np.mean(np.linalg.norm(y[:, 3:], axis=1) <= np.deg2rad(0.25)),
    )
    assert abs(ex[0] - lin[0]) <= 0.02 and abs(ex[1] - lin[1]) <= 0.02
