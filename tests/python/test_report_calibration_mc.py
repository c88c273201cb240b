"""The calibration Monte Carlo of the report (analysis.calibration_monte_carlo): its unmodelled effects
against closed forms at O, and its results against what they must be."""

import numpy as np
import pytest

import pkmsens
from pkmsens.report import analysis as A


def test_dp_drho_is_the_inverse_of_the_velocity_relation():
    # drho_i = (w_i . dP) / (w_i . u_i) (docs/math.md#kinematics)
    m = pkmsens.Orthoglide()
    for p in (m.O, m.Q2, np.array([100.0, -50.0, 20.0])):
        g = A.geometry(m, p)
        Minv = np.array([w / np.dot(w, u) for w, u in zip(g["w"], g["u"])])
        np.testing.assert_allclose(A._dp_drho(m, p[None])[0], np.linalg.inv(Minv), rtol=1e-6, atol=1e-8)


def test_unmodelled_effects_at_O_in_closed_form():
    m = pkmsens.Orthoglide()
    U = A.Unmodelled(play_mm=0.0, ball_mm=0.0, payload_N=30.0, stiffness_N_per_mm=1500.0, drift_K=0.0)
    bars = [j for j, lab in enumerate(pkmsens.RAW_PARAMETERS) if lab[:-1] in ("dL1", "dL2")]
    P = m.O[None]
    rho = m.inverse_kinematics(P)
    Jb = m.raw_jacobian(P)[:, :3, bars]
    rng = np.random.default_rng(0)
    # at O dP/drho = I: the payload sags by F / k
    d = A._effects(m, rho, P, U, rng, np.zeros(1), Jb)
    np.testing.assert_allclose(d[0], [0.0, 0.0, -30.0 / 1500.0], atol=1e-9)
    # the bars' expansion alpha L dT moves P along (1, 1, 1) by it (each bar of leg i moves p_i by 1/2)
    d = A._effects(m, rho, P, U, rng, np.array([2.0]), Jb) - d
    np.testing.assert_allclose(d[0], np.full(3, A.ALPHA_STEEL * m.L * 2.0), rtol=1e-9)
    # play is bounded: at O the joint play moves P by at most play per axis, the ball by at most its radius
    U2 = A.Unmodelled(play_mm=0.004, ball_mm=0.0, payload_N=0.0, drift_K=0.0)
    d = A._effects(m, np.repeat(rho, 500, 0), np.repeat(P, 500, 0), U2, rng, np.zeros(500), np.repeat(Jb, 500, 0))
    assert np.all(np.abs(d) <= 0.004 + 1e-12) and np.max(np.abs(d)) > 0.003
    U3 = A.Unmodelled(play_mm=0.0, ball_mm=0.003, payload_N=0.0, drift_K=0.0)
    d = A._effects(m, np.repeat(rho, 500, 0), np.repeat(P, 500, 0), U3, rng, np.zeros(500), np.repeat(Jb, 500, 0))
    assert np.all(np.linalg.norm(d, axis=1) <= 0.003 + 1e-12)


def test_calibration_monte_carlo_results():
    m = pkmsens.Orthoglide()
    R = A.calibration_monte_carlo(m, n_machines=4, k=30, check_grid=3, seed=1)
    assert len(R["before"]) == 4
    # the best case compensates down to the noise level; unmodelled effects leave more
    assert np.all(R["after_best"] < 2.5 * R["noise"]) and np.all(R["after_best"] < 0.3 * R["before"])
    assert np.mean(R["after_real"]) > np.mean(R["after_best"])
    # the orientation error is left by the compensation (to the linearisation error)
    np.testing.assert_allclose(R["ori_after"], R["ori_before"], rtol=0.02)
    # what turns the platform is not identified by position measurements: dthBy and dthCy are no base
    # parameter, and their estimates are no better than their tolerance
    assert R["orientation_identifiable"]["dthBy"] == [] and R["orientation_identifiable"]["dthCy"] == []
    assert R["estimate_rms_over_sigma"]["dthBy"] > 0.4 and R["estimate_rms_over_sigma"]["dl = dL1 - dL2"] > 1.0
    assert len(R["base_parameters"]) == R["rank"] < 60
    with pytest.raises(ValueError):
        A.calibration_monte_carlo(m, n_machines=1, k=5)  # fewer rows than base parameters
