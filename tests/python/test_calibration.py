"""Calibration: the real machine (exact model with errors), its exact Jacobian, compensation,
measurements, identifiability, design and identification.

Every number is checked against an independent computation: central finite differences of the
exact model, the nominal linearisation at zero error, the forward kinematics of the real machine,
numpy's SVD, chi-square statistics of simulated noise, random designs."""

from __future__ import annotations

import numpy as np
import pytest

import pkmsens
from pkmsens import Measurements, _calibration

MACHINES = ["orthoglide", "linear_delta"]


def machine(name):
    return pkmsens.machine(name)


def random_errors(rng, length=0.1, angle=np.deg2rad(0.1)):
    is_angle = np.array([s.startswith("dth") for s in pkmsens.RAW_PARAMETERS])
    return rng.normal(size=60) * np.where(is_angle, angle, length)


def sample_poses(m, rng, n):
    grid = m.calibration_grid(7)
    return grid[rng.choice(len(grid), n, replace=False)]


# ---- the real machine -------------------------------------------------------------------------
@pytest.mark.parametrize("name", MACHINES)
def test_jacobian_matches_finite_differences_away_from_zero(name):
    rng = np.random.default_rng(1)
    m = machine(name)
    e = random_errors(rng, 0.3, np.deg2rad(0.3))
    real = m.with_errors(e)
    rho = m.inverse_kinematics(sample_poses(m, rng, 3))
    J, Jr = real.jacobian(rho)
    h = 1e-6
    for k in range(60):
        ep, em = e.copy(), e.copy()
        ep[k] += h
        em[k] -= h
        Pp, tp = m.with_errors(ep).pose(rho)
        Pm, tm = m.with_errors(em).pose(rho)
        fd = np.hstack([(Pp - Pm), (tp - tm)]) / (2 * h)
        np.testing.assert_allclose(
            J[:, :, k], fd, atol=2e-6 * max(1.0, np.abs(fd).max()), err_msg=pkmsens.RAW_PARAMETERS[k]
        )
    for i in range(3):
        rp, rm = rho.copy(), rho.copy()
        rp[:, i] += h
        rm[:, i] -= h
        fd = (real.forward_kinematics(rp) - real.forward_kinematics(rm)) / (2 * h)
        np.testing.assert_allclose(Jr[:, :, i], fd, atol=1e-6)


@pytest.mark.parametrize("name", MACHINES)
def test_jacobian_at_zero_error_is_the_linearisation(name):
    rng = np.random.default_rng(2)
    m = machine(name)
    p = sample_poses(m, rng, 4)
    J, _ = m.with_errors(np.zeros(60)).jacobian(m.inverse_kinematics(p))
    np.testing.assert_allclose(J, m.raw_jacobian(p), atol=1e-10)


@pytest.mark.parametrize("name", MACHINES)
def test_forward_kinematics_is_the_exact_pose_error(name):
    rng = np.random.default_rng(3)
    m = machine(name)
    e = random_errors(rng)
    p = sample_poses(m, rng, 5)
    P, theta = m.with_errors(e).pose(m.inverse_kinematics(p))
    dp, th = m.pose_error(p, e)
    np.testing.assert_allclose(P, p + dp, atol=1e-10)
    np.testing.assert_allclose(theta, th, atol=1e-12)
    assert np.abs(P - p).max() > 1e-3  # the errors really move the platform


@pytest.mark.parametrize("name", MACHINES)
def test_compensation_round_trip(name):
    rng = np.random.default_rng(4)
    m = machine(name)
    real = m.with_errors(random_errors(rng, 0.2, np.deg2rad(0.2)))
    p = sample_poses(m, rng, 20)
    rho = real.inverse_kinematics(p)
    np.testing.assert_allclose(real.forward_kinematics(rho), p, atol=1e-9)
    assert np.abs(rho - m.inverse_kinematics(p)).max() > 1e-3  # it did compensate something
    one = real.inverse_kinematics(p[0])
    assert one.shape == (3,)


def test_real_machine_bad_input():
    m = pkmsens.Orthoglide()
    with pytest.raises(ValueError, match="errors"):
        m.with_errors(np.full(60, np.nan))
    with pytest.raises(ValueError, match="errors"):
        m.with_errors(np.zeros(59))
    real = m.with_errors(np.zeros(60))
    with pytest.raises(ValueError, match="p"):
        real.inverse_kinematics([1000.0, 0, 0])
    with pytest.raises(ValueError, match="rho"):
        real.forward_kinematics(np.zeros((2, 4)))
    with pytest.raises(ValueError, match="rho"):
        real.forward_kinematics([np.nan, 0, 0])
    with pytest.raises(ValueError):
        real.forward_kinematics([1e4, -1e4, 0])  # no assembly


# ---- measurements -----------------------------------------------------------------------------
def test_measurements_constructors_add_and_csv(tmp_path):
    rng = np.random.default_rng(5)
    rho = rng.uniform(50, 200, (4, 3))
    a = Measurements.positions(rho, rng.normal(size=(4, 3)), 0.005)
    b = Measurements.poses(rho[:2], rng.normal(size=(2, 3)), rng.normal(size=(2, 3)) * 1e-3, 0.005, [1e-5, 2e-5])
    c = Measurements.heights(rho[:3], rng.normal(size=3), 0.01)
    d = Measurements.distances(rho[:2], rho[2:], [50.0, 60.0], 0.01)
    allm = a + b + c + d
    assert len(allm) == 11 and allm.rows == 4 * 3 + 2 * 6 + 3 + 2
    assert allm.counts() == {"position": 4, "pose": 2, "height": 3, "distance": 2}
    path = tmp_path / "m.csv"
    allm.save_csv(path)
    text = path.read_text()
    assert "mm" in text.splitlines()[1] and "rad" in text.splitlines()[1]
    back = Measurements.load_csv(path)
    for x, y in zip(allm._arrays(), back._arrays()):
        np.testing.assert_array_equal(x, y)


def test_measurements_bad_input(tmp_path):
    with pytest.raises(ValueError, match="sigma"):
        Measurements.positions(np.zeros((2, 3)), np.zeros((2, 3)), -1.0)
    with pytest.raises(ValueError, match="p"):
        Measurements.positions(np.zeros((2, 3)), np.zeros((3, 3)), 1.0)
    with pytest.raises(ValueError, match="rho"):
        Measurements.heights(np.full((2, 3), np.nan), [0, 0], 1.0)
    with pytest.raises(ValueError, match="d"):
        Measurements.distances(np.zeros((1, 3)), np.ones((1, 3)), [-1.0], 1.0)
    bad = tmp_path / "bad.csv"
    bad.write_text("kind,rho1,rho2\nposition,1,2\n")
    with pytest.raises(ValueError, match="header"):
        Measurements.load_csv(bad)
    good = tmp_path / "g.csv"
    Measurements.heights(np.ones((1, 3)), [0.0], 0.01).save_csv(good)
    good.write_text(good.read_text().replace("height,", "velocity,"))
    with pytest.raises(ValueError, match="kind"):
        Measurements.load_csv(good)
    good.write_text(good.read_text().replace("velocity,", "height,").replace(",0.01,", ",__import__('os'),"))
    with pytest.raises(ValueError, match="number"):
        Measurements.load_csv(good)


@pytest.mark.parametrize("name", MACHINES)
def test_measure_is_the_real_machine(name):
    rng = np.random.default_rng(6)
    m = machine(name)
    real = m.with_errors(random_errors(rng))
    rho = m.inverse_kinematics(sample_poses(m, rng, 6))
    P, th = real.pose(rho)
    meas = real.measure("pose", rho)
    np.testing.assert_allclose(meas.value[:, :3], P, atol=1e-12)
    np.testing.assert_allclose(meas.value[:, 3:], th, atol=1e-12)
    np.testing.assert_allclose(real.measure("height", rho).value[:, 0], P[:, 2], atol=1e-12)
    dist = real.measure("distance", rho[:3], rho_b=rho[3:]).value[:, 0]
    np.testing.assert_allclose(dist, np.linalg.norm(P[:3] - P[3:], axis=1), atol=1e-12)
    # An instrument frame (t, phi): the instrument sees Rot(phi) P + t.
    frame = np.array([1.0, -2.0, 0.5, 0.01, -0.02, 0.03])
    seen = real.measure("position", rho, instrument_frame=frame).value[:, :3]
    from scipy.spatial.transform import Rotation

    np.testing.assert_allclose(seen, Rotation.from_rotvec(frame[3:]).apply(P) + frame[:3], atol=1e-10)
    noisy = real.measure("position", rho, noise=0.01, seed=3)
    assert noisy.sigma[0] == 0.01 and 0 < np.abs(noisy.value[:, :3] - P).max() < 0.1
    with pytest.raises(ValueError, match="kind"):
        real.measure("velocity", rho)
    with pytest.raises(ValueError, match="rho_b"):
        real.measure("distance", rho)


# ---- identifiability --------------------------------------------------------------------------
def test_identifiability_orthoglide_positions():
    rng = np.random.default_rng(7)
    m = pkmsens.Orthoglide()
    rho = m.inverse_kinematics(sample_poses(m, rng, 40))
    meas = m.with_errors(np.zeros(60)).measure("position", rho, sigma=0.005)
    ident = m.identifiability(meas)
    # Independent: numpy's SVD of the finite-difference Jacobian, columns scaled like pkmsens'.
    L = m.L
    scale = np.where([s.startswith("dth") for s in pkmsens.RAW_PARAMETERS], 1 / L, 1.0)
    h = 1e-6
    K = np.zeros((meas.rows, 60))
    for k in range(60):
        e = np.zeros(60)
        e[k] = h
        K[:, k] = (m.with_errors(e).forward_kinematics(rho) - m.with_errors(-e).forward_kinematics(rho)).ravel() / (
            2 * h
        )
    s = np.linalg.svd(K / 0.005 * scale, compute_uv=False)
    r = int(np.sum(s > 1e-6 * s[0]))
    assert ident.rank == r == len(ident.base_parameters)
    np.testing.assert_allclose(ident.singular_values[:r], s[:r], rtol=1e-5)
    sr = s[:r]
    np.testing.assert_allclose(ident.observability["O1"], np.prod(sr ** (1 / r)) / np.sqrt(meas.rows), rtol=1e-5)
    np.testing.assert_allclose(ident.observability["O2"], sr[-1] / sr[0], rtol=1e-5)
    np.testing.assert_allclose(ident.observability["O3"], sr[-1], rtol=1e-5)
    np.testing.assert_allclose(ident.observability["O4"], sr[-1] ** 2 / sr[0], rtol=1e-5)
    np.testing.assert_allclose(ident.observability["O5"], 1 / np.sqrt(np.sum(1 / sr**2)), rtol=1e-5)
    np.testing.assert_allclose(ident.condition_number, sr[0] / sr[-1], rtol=1e-5)
    # The paper's combination de_i = da_i + drho_i e_1 - dC_i: dax1, drho1, dCx1 act as one.
    text = "\n".join(ident.combinations)
    assert "dax1 + drho1 - dCx1" in text.replace("drho1 + dax1", "dax1 + drho1")
    assert any("dthBx1" in c for c in ident.combinations)
    assert ident.covariance.shape == (r, r) and np.all(np.linalg.eigvalsh(ident.covariance) > 0)


@pytest.mark.parametrize(
    "name,kind", [("orthoglide", "position"), ("linear_delta", "height"), ("linear_delta", "pose")]
)
def test_null_space_leaves_the_measurements_unchanged(name, kind):
    rng = np.random.default_rng(8)
    m = machine(name)
    rho = m.inverse_kinematics(sample_poses(m, rng, 30))
    meas = m.with_errors(np.zeros(60)).measure(kind, rho)
    ident = m.identifiability(meas)
    N = ident._null_space
    assert N.shape == (60, 60 - ident.rank) and N.shape[1] > 0
    t = 1e-4
    base = m.with_errors(np.zeros(60)).measure(kind, rho).value
    for j in range(N.shape[1]):
        n = N[:, j] / np.abs(N[:, j]).max()
        moved = m.with_errors(t * n).measure(kind, rho).value
        change = np.nanmax(np.abs(moved - base))
        assert change < 1e-6, (j, change)  # second order in t (the first-order change is zero)
    # A direction outside the null space changes them at first order.
    e = np.zeros(60)
    e[pkmsens.RAW_PARAMETERS.index("drho1")] = t
    assert np.nanmax(np.abs(m.with_errors(e).measure(kind, rho).value - base)) > 1e-5


# ---- identification ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "name,kind", [("orthoglide", "position"), ("linear_delta", "position"), ("linear_delta", "pose")]
)
def test_noise_free_identification_recovers_the_errors(name, kind):
    rng = np.random.default_rng(9)
    m = machine(name)
    rho = m.inverse_kinematics(sample_poses(m, rng, 50))
    probe = m.with_errors(np.zeros(60)).measure(kind, rho)
    base = [pkmsens.RAW_PARAMETERS.index(b) for b in m.identifiability(probe).base_parameters]
    e = np.zeros(60)
    e[base] = random_errors(rng, 0.2, np.deg2rad(0.2))[base]
    meas = m.with_errors(e).measure(kind, rho, sigma=0.001)
    fit = m.identify(meas)
    np.testing.assert_allclose(fit.errors, e, atol=1e-9)
    assert fit.rms < 1e-5
    # Quadratic convergence: each Gauss-Newton step squares the previous one (scaled units).
    steps = [s for _, s in fit.history[1:] if s > 1e-13]
    assert len(steps) >= 3
    for a, b in zip(steps, steps[1:]):
        if b > 1e-8:  # above the round-off floor
            assert b < 10 * a**2 / steps[0], steps


@pytest.mark.parametrize("name,kind", [("orthoglide", "position"), ("linear_delta", "position")])
def test_noisy_recovery_within_three_sigma(name, kind):
    rng = np.random.default_rng(10)
    m = machine(name)
    e = random_errors(rng, 0.05, np.deg2rad(0.03))
    rho = m.inverse_kinematics(sample_poses(m, rng, 120))
    noise = 0.005
    real = m.with_errors(e)
    meas = real.measure(kind, rho, noise=noise, seed=11)
    fit = m.identify(meas)
    # chi-square of the residuals consistent with the noise: within 4 standard deviations.
    assert abs(fit.chi2 - fit.dof) < 4 * np.sqrt(2 * fit.dof), (fit.chi2, fit.dof)
    assert 0.8 < fit.rms < 1.2
    # Identifiable combinations: c = V_r^T (e / s), V_r the right singular vectors of the scaled
    # Jacobian at the true errors (computed here with numpy); their estimation errors, whitened
    # by their covariance (propagated from the fit's), are standard normals.
    s = np.where([lab.startswith("dth") for lab in pkmsens.RAW_PARAMETERS], 1 / m.L, 1.0)
    K = _calibration._jacobian_for(m, meas)[:, :60] * s
    _, S, Vt = np.linalg.svd(K, full_matrices=False)
    r = int(np.sum(S > 1e-8 * S[0]))
    assert r == fit.identifiability.rank
    Vr = Vt[:r]
    idx = [pkmsens.RAW_PARAMETERS.index(b) for b in fit.estimated]
    C = np.zeros((60, 60))
    C[np.ix_(idx, idx)] = fit.covariance
    c = Vr @ ((fit.errors - e) / s)
    Cc = Vr @ (C / np.outer(s, s)) @ Vr.T
    z = np.linalg.solve(np.linalg.cholesky(Cc), c)
    assert np.abs(z).max() < 4.0, np.abs(z).max()  # the max of r standard normals
    assert abs(z @ z - r) < 5 * np.sqrt(2 * r), (z @ z, r)
    # Compensation with the calibrated machine: the position error falls to about the noise.
    p = sample_poses(m, rng, 30)
    before = np.linalg.norm(real.forward_kinematics(m.inverse_kinematics(p)) - p, axis=1)
    after = np.linalg.norm(real.forward_kinematics(fit.machine.inverse_kinematics(p)) - p, axis=1)
    if kind == "position":
        assert np.sqrt(np.mean(after**2)) < 0.2 * np.sqrt(np.mean(before**2))


def test_map_with_prior_and_nuisance_frame():
    rng = np.random.default_rng(12)
    m = pkmsens.Orthoglide()
    tol = pkmsens.Tolerances(length=0.05, angle=np.deg2rad(0.03))
    e = rng.normal(size=60) * tol.sigma
    frame = np.array([0.5, -0.3, 0.2, 1e-3, -2e-3, 1.5e-3])
    rho = m.inverse_kinematics(sample_poses(m, rng, 60))
    meas = m.with_errors(e).measure("position", rho, noise=0.005, seed=2, instrument_frame=frame)
    fit = m.identify(meas, prior=tol, nuisance="frame")
    assert len(fit.estimated) == 66
    est = np.array([fit.nuisance[k] for k in pkmsens.NUISANCE_PARAMETERS[:6]])
    sd = np.array([fit.nuisance_std[k] for k in pkmsens.NUISANCE_PARAMETERS[:6]])
    assert np.all(np.abs(est - frame) < 4 * sd + 1e-9), (est - frame) / sd
    # The MAP estimate is closer to the truth than the prior mean (zero) in the prior's metric.
    assert np.sum(((fit.errors - e) / tol.sigma) ** 2) < np.sum((e / tol.sigma) ** 2)
    # The errors that act like a rigid motion are absorbed by the instrument frame: what the fit
    # must get right is the shape: the compensated positions, after the best rigid fit, are close.
    p = sample_poses(m, rng, 30)
    real = m.with_errors(e)
    got = real.forward_kinematics(fit.machine.inverse_kinematics(p))
    nominal = real.forward_kinematics(m.inverse_kinematics(p))

    def rigid_residual(x):
        xc, pc = x - x.mean(0), p - p.mean(0)
        U, _, Wt = np.linalg.svd(xc.T @ pc)
        R = (U @ Wt).T
        return np.sqrt(np.mean(np.sum((xc @ R.T - pc) ** 2, axis=1)))

    assert rigid_residual(got) < 0.3 * rigid_residual(nominal), (rigid_residual(got), rigid_residual(nominal))


def test_identify_bad_input():
    m = pkmsens.Orthoglide()
    real = m.with_errors(np.zeros(60))
    rho = m.inverse_kinematics(m.calibration_grid(3))
    few = real.measure("position", rho[:3])
    with pytest.raises(ValueError, match="measurements"):
        m.identify(few)
    with pytest.raises(TypeError, match="measurements"):
        m.identify(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="bed"):
        m.identify(real.measure("position", rho), nuisance="bed")
    with pytest.raises(ValueError, match="parameters"):
        m.identify(real.measure("position", rho), parameters=["dfoo1"])
    far = Measurements.positions([[1e5, 0, 0]], [[0, 0, 0]], 0.01) + real.measure("position", rho)
    with pytest.raises(ValueError, match="measurement 0"):
        m.identify(far)
    with pytest.raises(ValueError, match="prior"):
        m.identify(real.measure("position", rho), prior=pkmsens.Tolerances(parameters="paper"))


# ---- design -----------------------------------------------------------------------------------
@pytest.mark.parametrize("criterion", ["D", "E"])
def test_design_beats_random_points(criterion):
    m = pkmsens.Orthoglide()
    cand = m.calibration_grid(7)
    design = m.design_calibration(cand, kind="position", k=12, criterion=criterion)
    assert len(set(design.indices.tolist())) == 12
    np.testing.assert_allclose(design.points, cand[design.indices])
    rng = np.random.default_rng(13)
    key = "O1" if criterion == "D" else "O3"
    rand = []
    for _ in range(10):
        idx = rng.choice(len(cand), 12, replace=False)
        meas = m.with_errors(np.zeros(60)).measure("position", m.inverse_kinematics(cand[idx]), sigma=1.0)
        rand.append(m.identifiability(meas).observability[key])
    ident = m.identifiability(design)
    np.testing.assert_allclose(ident.observability[key], design.observability[key], rtol=1e-6)
    assert design.observability[key] > max(rand), (design.observability[key], rand)
    with pytest.raises(ValueError, match="k"):
        m.design_calibration(cand, k=2)
    with pytest.raises(ValueError, match="kind"):
        m.design_calibration(cand, kind="distance")


# ---- firmware (linear Delta) ------------------------------------------------------------------
def test_firmware_fits_recover_firmware_type_errors():
    from pkmsens import calibration_study as cs
    from pkmsens import firmware

    d = pkmsens.LinearDelta()
    q = np.array([0.3, np.deg2rad(0.1), np.deg2rad(-0.15), 0.0, 0.2, -0.1, 0.25, 0.4, -0.3, 0.1])
    fm = firmware.FirmwareModel(d)
    e = fm.errors(q)
    # The mapping is the firmwares' geometry: tower i's effective joint line moves to radius R0 + dR
    # at angle theta_i + beta_i (checked against plain trigonometry).
    R0 = d.R_a - d.r_e
    for i, th in enumerate(np.deg2rad([210, 330, 90])):
        frame = d.leg_frames[i]
        pos = frame @ np.array([0.0, d.R_a, 0.0]) + frame @ e[20 * i : 20 * i + 3] - frame @ np.array([0.0, d.r_e, 0.0])
        want = (R0 + q[0]) * np.array([np.cos(th + q[1 + i]), np.sin(th + q[1 + i]), 0.0])
        np.testing.assert_allclose(pos[:2], want[:2], atol=1e-12)
    # Finite differences of the mapping.
    h = 1e-7
    D = np.column_stack(
        [(fm.errors(q + h * np.eye(10)[k]) - fm.errors(q - h * np.eye(10)[k])) / (2 * h) for k in range(10)]
    )
    np.testing.assert_allclose(fm.jacobian(q), D, atol=1e-6)
    real = d.with_errors(e)
    # Projection of a firmware-type machine: the 10 parameters back, nothing left over.
    proj = firmware.project(real)
    np.testing.assert_allclose(list(proj.values.values()), q, atol=1e-7)
    assert proj.residual_rms < 1e-6
    assert proj.klipper["stepper_b"]["angle"] == pytest.approx(330 + np.rad2deg(q[2]))
    assert proj.klipper["printer"]["delta_radius"] == pytest.approx(R0 + q[0])
    # The 9-parameter fit of heights and distances of a machine with tower c as angle reference.
    q9 = q.copy()
    q9[3] = 0.0
    real9 = d.with_errors(fm.errors(q9))
    meas = cs.printer_measurements(d, real9, seed=0, noise=0.0, rings=3)
    fit9 = firmware.fit(d, meas, n=9, reference=real9)
    np.testing.assert_allclose([fit9.values[k] for k in firmware.PARAMETERS], q9, atol=1e-6)
    assert fit9.residual_rms < 1e-5
    with pytest.raises(ValueError, match="linear Delta"):
        firmware.fit(pkmsens.Orthoglide(), meas, n=9)
    with pytest.raises(ValueError, match="n must be"):
        firmware.fit(d, meas, n=7)


def test_printer_study_pkmsens_beats_the_firmware_fit():
    from pkmsens import calibration_study as cs

    s = cs.printer_study(printers=2, seed=5, bed_grid=7)
    assert np.all(s["rms_ours"] < s["rms_before"])
    assert s["ratio"] < 0.6, s["ratio"]
    fit = s["last"]["fit"]
    assert fit.prior is not None and len(fit.estimated) == 60
