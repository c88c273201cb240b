"""The linear Delta (docs/math.md#linear-delta): the known facts of delta-printer calibration on the exact and the
linear model, kinematics against the closed-form inverse kinematics, and the command line. The
generic checks (finite differences, both DVM routes, round trips, the threefold symmetry) run on
every machine in test_machine_battery.py."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import pkmsens

RAW = pkmsens.RAW_PARAMETERS
THETA_DEG = (210.0, 330.0, 90.0)  # tower angles (docs/math.md#linear-delta)


@pytest.fixture(scope="module")
def ld():
    return pkmsens.LinearDelta()


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


def col(name, leg):
    """Index of raw parameter `name` of leg 1, 2 or 3."""
    return RAW.index(f"{name}{leg}")


def errors(**by_name):
    """60 raw errors; keys like drho=0.1 (all legs) or daz1=0.2 (one leg)."""
    e = np.zeros(60)
    for key, value in by_name.items():
        legs = (int(key[-1]),) if key[-1] in "123" and key[:-1] in {n[:-1] for n in RAW} else (1, 2, 3)
        name = key[:-1] if len(legs) == 1 else key
        for leg in legs:
            e[col(name, leg)] += value
    return e


def cylinder_poses(rng, n, radius=115.0, z=(0.0, 250.0)):
    """Uniform random poses in the cylinder x^2 + y^2 <= radius^2, z in [z0, z1]."""
    r = radius * np.sqrt(rng.uniform(size=n))
    a = rng.uniform(0, 2 * np.pi, size=n)
    return np.column_stack([r * np.cos(a), r * np.sin(a), rng.uniform(*z, size=n)])


def Rz(deg):
    c, s = np.cos(np.deg2rad(deg)), np.sin(np.deg2rad(deg))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def s0(m):
    """Height of a rod at the centre: sqrt(L^2 - (R_a - r_e)^2)."""
    return np.sqrt(m.L**2 - (m.R_a - m.r_e) ** 2)


# ---- the machine of docs/math.md#linear-delta --------------------------------------------------------------------
def test_machine_file_is_spec_6_1(ld):
    assert ld.name == "linear_delta" and isinstance(pkmsens.machine("linear_delta"), pkmsens.LinearDelta)
    assert ld.dimensions == {"L": 269.0, "R_a": 164.4, "r_e": 30.0, "d": 50.0}
    assert ld.R_a - ld.r_e == pytest.approx(134.4)  # firmware delta_radius
    ws = ld.workspace_info
    assert ws["type"] == "cylinder" and ws["radius"] == 115.0
    assert tuple(ws["lo"]) == (-115.0, -115.0, 0.0) and tuple(ws["hi"]) == (115.0, 115.0, 250.0)
    for i, th in enumerate(np.deg2rad(THETA_DEG)):
        R = ld.leg_frames[i]
        np.testing.assert_allclose(R[:, 0], [0, 0, 1], atol=1e-15)  # guide u
        np.testing.assert_allclose(R[:, 1], [np.cos(th), np.sin(th), 0], atol=1e-15)  # radial
        np.testing.assert_allclose(R[:, 2], [-np.sin(th), np.cos(th), 0], atol=1e-15)  # tangential
    m = pkmsens.machine("linear_delta", L=250.0, d=40.0)
    assert m.dimensions == {"L": 250.0, "R_a": 164.4, "r_e": 30.0, "d": 40.0}


def closed_form_ik(m, P):
    """rho_i = u.(C_i - A_i) + sqrt(L^2 - |perpendicular part|^2), the carriage above (docs/math.md#linear-delta)."""
    P = np.atleast_2d(P)
    rho = []
    for th in np.deg2rad(THETA_DEG):
        y = np.array([np.cos(th), np.sin(th)])
        perp = P[:, :2] - (m.R_a - m.r_e) * y
        rho.append(P[:, 2] + np.sqrt(m.L**2 - (perp**2).sum(axis=1)))
    return np.column_stack(rho)


def test_inverse_and_forward_kinematics_over_the_cylinder(ld, rng):
    P = np.vstack([cylinder_poses(rng, 300), list(ld.points.values())])
    rho = ld.inverse_kinematics(P)
    np.testing.assert_allclose(rho, closed_form_ik(ld, P), rtol=1e-13, atol=1e-10)
    np.testing.assert_allclose(ld.forward_kinematics(rho), P, atol=1e-9)
    # The working branch: every carriage above the effector joint (w_i . u_i < 0).
    assert np.all(rho > P[:, 2:3])
    with pytest.raises(ValueError, match="unreachable"):
        ld.inverse_kinematics([400.0, 0.0, 0.0])


def test_velocity_transmission_factors_over_the_workspace(ld):
    r, a, z = np.meshgrid(np.linspace(0, 115, 12), np.linspace(0, 2 * np.pi, 25), np.linspace(0, 250, 6))
    P = np.column_stack([(r * np.cos(a)).ravel(), (r * np.sin(a)).ravel(), z.ravel()])
    f = ld.velocity_transmission_factors(P)
    assert f.shape == (P.shape[0], 3)
    assert np.all(np.isfinite(f)) and np.all(f > 0)
    assert np.all(np.diff(f, axis=1) <= 1e-12)  # descending
    # On the axis: the common joint mode moves z 1:1, so one factor is 1/sqrt(3); xy isotropic.
    for zc in (0.0, 125.0, 250.0):
        f0 = ld.velocity_transmission_factors([0, 0, zc])
        assert f0[2] == pytest.approx(1 / np.sqrt(3), rel=1e-12)
        assert f0[0] == pytest.approx(f0[1], rel=1e-12)


# ---- docs/math.md#linear-delta facts -------------------------------------------------------------------------------
FACT_POSES = [(0, 0, 0), (0, 0, 125), (0, 0, 250), (50, -30, 20), (-80, 40, 200), (99.6, 57.5, 0), (0, -115, 125)]


@pytest.mark.parametrize("p", FACT_POSES)
def test_common_drho_moves_along_z_by_exactly_drho(ld, p):
    """The same endstop error on the three towers shifts the effector by exactly drho along z and
    nothing else (exact model, several drho), and J_raw says the same."""
    for drho in (0.1, -0.37, 2.0):
        dp, theta = ld.pose_error(p, errors(drho=drho))
        np.testing.assert_allclose(dp, [0, 0, drho], atol=1e-10)
        np.testing.assert_allclose(theta, 0, atol=1e-12)
    s = ld.dvm(p)
    np.testing.assert_allclose(s.J_raw @ errors(drho=1.0), [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(s.J_theta_raw @ errors(drho=1.0), 0, atol=1e-12)


@pytest.mark.parametrize("z", [20.0, 125.0, 230.0])
def test_common_rod_length_error_scales_xy_radially(ld, z):
    """dL1 = dL2 = dL on every leg: near the centre the xy plane scales radially by L dL / s0^2,
    s0 = sqrt(L^2 - (R_a - r_e)^2); z moves by -L dL / s0 at the centre."""
    dL = 0.05
    e = errors(dL1=dL, dL2=dL)
    scale = ld.L * dL / s0(ld) ** 2
    for r in (1.0, 3.0):
        for ang in np.deg2rad([0.0, 50.0, 137.0, 200.0, 290.0]):
            radial_dir = np.array([np.cos(ang), np.sin(ang), 0.0])
            p = np.array([0.0, 0.0, z]) + r * radial_dir
            dp, theta = ld.pose_error(p, e)
            radial = dp @ radial_dir
            tangential = dp @ np.array([-np.sin(ang), np.cos(ang), 0.0])
            assert radial == pytest.approx(r * scale, rel=3e-3), (r, ang)
            assert abs(tangential) < 0.01 * abs(radial)
            np.testing.assert_allclose(theta, 0, atol=1e-12)
            # The linear model at a smaller radius: the first-order statement, tighter.
            q = np.array([0.0, 0.0, z]) + 0.2 * r * radial_dir
            dq = ld.dvm(q).J_raw @ e
            assert dq @ radial_dir == pytest.approx(0.2 * r * scale, rel=1e-3)
    dp0, _ = ld.pose_error([0, 0, z], e)
    np.testing.assert_allclose(dp0[:2], 0, atol=1e-12)
    assert dp0[2] == pytest.approx(-ld.L * dL / s0(ld), rel=2e-3)
    assert ld.dvm([0, 0, z]).J_raw @ e == pytest.approx([0, 0, -ld.L * dL / s0(ld)], rel=1e-12, abs=1e-14)


def test_common_rod_length_error_bows_z(ld):
    """z does not just shift: |dz| falls off from the centre (a bowl), to second order in r."""
    dL = 0.05
    e = errors(dL1=dL, dL2=dL)
    dz0 = ld.pose_error([0, 0, 100], e)[0][2]
    for ang in np.deg2rad([0.0, 90.0, 210.0]):
        u = np.array([np.cos(ang), np.sin(ang), 0.0])
        dz = np.array([ld.pose_error(np.array([0, 0, 100]) + r * u, e)[0][2] for r in (25, 50, 100)])
        bow = dz - dz0
        assert np.all(np.sign(bow) == -np.sign(dz0)) and np.all(np.diff(np.abs(dz)) < 0)
        assert abs(bow[-1]) > 0.05 * abs(dz0)
        assert bow[1] / bow[0] == pytest.approx(4, rel=0.1)  # quadratic near the centre


@pytest.mark.parametrize("leg", [1, 2, 3])
def test_tower_angle_error_has_no_first_order_effect_at_the_centre(ld, leg):
    """Tower angle correction beta = daz / (R_a - r_e) (tangential, to first order): its column of
    J_raw vanishes on the axis at every height, its effect there is second order (doubling beta
    quadruples dp), and off the axis it is first order."""
    D = ld.R_a - ld.r_e
    for z in (0.0, 125.0, 250.0):
        s = ld.dvm([0, 0, z])
        assert np.abs(s.J_raw[:, col("daz", leg)]).max() < 1e-12
        assert np.abs(s.J_theta_raw[:, col("daz", leg)]).max() < 1e-12
        beta = np.deg2rad(0.1)
        dp1, th1 = ld.pose_error([0, 0, z], errors(**{f"daz{leg}": D * beta}))
        dp2, _ = ld.pose_error([0, 0, z], errors(**{f"daz{leg}": 2 * D * beta}))
        assert np.linalg.norm(dp1) < 1e-3 * D * beta
        assert np.linalg.norm(dp2) / np.linalg.norm(dp1) == pytest.approx(4, rel=1e-2)
        np.testing.assert_allclose(th1, 0, atol=1e-12)
    # Off the axis, along the tower's tangential direction: first order, growing with the offset.
    th = np.deg2rad(THETA_DEG[leg - 1])
    tangential = np.array([-np.sin(th), np.cos(th), 0.0])
    off = [
        np.linalg.norm(ld.dvm(np.array([0, 0, 100]) + t * tangential).J_raw[:, col("daz", leg)]) for t in (10.0, 30.0)
    ]
    assert off[0] > 0.01 and off[1] / off[0] == pytest.approx(3, rel=0.05)


def test_tangential_and_radial_axes_of_the_towers(ld):
    """In the leg frame, y_i is radial (delta radius = day) and z_i tangential (tower angle = daz):
    at the centre a common day moves only z, a single daz nothing (first order), a single day the
    effector in the vertical plane of its tower."""
    for leg, th in enumerate(np.deg2rad(THETA_DEG), start=1):
        J = ld.dvm([0, 0, 100]).J_raw
        dp = J[:, col("day", leg)]
        tangential = np.array([-np.sin(th), np.cos(th), 0])
        assert abs(dp @ tangential) < 1e-12 and np.linalg.norm(dp) > 0.1
    dp = ld.dvm([0, 0, 100]).J_raw @ errors(day=1.0)
    np.testing.assert_allclose(dp[:2], 0, atol=1e-12)
    assert abs(dp[2]) > 0.1


# ---- the firmware model: its calibration parameters are raw parameters (docs/math.md#linear-delta) -------------------
def firmware_forward(rho, radius, angle_deg, arm, endstop):
    """Delta-printer firmware kinematics, written independently: towers at radius[i] (the
    firmware's delta_radius), angle_deg[i]; carriage i at height rho[i] + endstop[i]; arms arm[i];
    effector below the carriages. Returns the effector position (trilateration)."""
    th = np.deg2rad(angle_deg)
    T = np.column_stack([radius * np.cos(th), radius * np.sin(th), np.asarray(rho) + endstop])
    A = 2 * (T[1:] - T[0])
    b = (T[1:] ** 2).sum(axis=1) - (T[0] ** 2).sum() - arm[1:] ** 2 + arm[0] ** 2
    P0 = np.linalg.lstsq(A, b, rcond=None)[0]
    n = np.cross(T[1] - T[0], T[2] - T[0])
    q = P0 - T[0]
    qa, qb, qc = n @ n, 2 * n @ q, q @ q - arm[0] ** 2
    roots = (-qb + np.array([1, -1]) * np.sqrt(qb * qb - 4 * qa * qc)) / (2 * qa)
    candidates = [P0 + t * n for t in roots]
    return min(candidates, key=lambda P: P[2])


def test_firmware_calibration_parameters_are_raw_parameters(ld, rng):
    """Endstop offset = drho, delta radius = day, tower angle beta = daz / (R_a - r_e), arm length =
    dL1 = dL2: the firmware model's derivatives (central differences) equal the J_raw columns."""
    D = ld.R_a - ld.r_e
    nominal = dict(radius=np.full(3, D), angle_deg=np.array(THETA_DEG), arm=np.full(3, ld.L), endstop=np.zeros(3))
    h = 1e-6
    for p in np.vstack([[[0, 0, 100]], cylinder_poses(rng, 6)]):
        rho = ld.inverse_kinematics(p)
        np.testing.assert_allclose(firmware_forward(rho, **nominal), p, atol=1e-9)
        J = ld.dvm(p).J_raw
        for leg in range(3):

            def fd(key, step):
                plus = {k: v.copy() for k, v in nominal.items()}
                minus = {k: v.copy() for k, v in nominal.items()}
                plus[key][leg] += step
                minus[key][leg] -= step
                return (firmware_forward(rho, **plus) - firmware_forward(rho, **minus)) / (2 * h)

            i = leg + 1
            np.testing.assert_allclose(fd("endstop", h), J[:, col("drho", i)], atol=1e-6)
            np.testing.assert_allclose(fd("radius", h), J[:, col("day", i)], atol=1e-6)
            np.testing.assert_allclose(fd("angle_deg", np.rad2deg(h)), D * J[:, col("daz", i)], atol=1e-4)
            np.testing.assert_allclose(fd("arm", h), J[:, col("dL1", i)] + J[:, col("dL2", i)], atol=1e-6)


# ---- command line -------------------------------------------------------------------------------------
def run(*args):
    return subprocess.run([sys.executable, "-m", "pkmsens", *args], capture_output=True, text=True, timeout=300)


def test_cli_sensitivity_of_the_linear_delta():
    out = run("sensitivity", "--machine", "linear_delta", "--pose", "0,0,100")
    assert out.returncode == 0, out.stderr
    assert "LinearDelta(L=269, R_a=164.4, r_e=30, d=50)" in out.stdout
    assert "p = (0, 0, 100)" in out.stdout
    for label in ("a1", "rho1", "L1", "r3", "dthAy", "dgy", "mu", "nu", "velocity transmission factors"):
        assert label in out.stdout
    named = run("sensitivity", "--machine", "linear_delta", "--pose", "center")
    assert named.returncode == 0 and "p = (0, 0, 125)" in named.stdout, named.stderr


def test_cli_machines_lists_both_machines():
    out = run("machines")
    assert out.returncode == 0, out.stderr
    assert "orthoglide" in out.stdout and "Q2" in out.stdout
    assert "linear_delta" in out.stdout and "pkmsens.LinearDelta" in out.stdout
    assert "cylinder radius 115, z in [0, 250]" in out.stdout and "toward_tower1" in out.stdout
    assert "machines/linear_delta.toml" in out.stdout
