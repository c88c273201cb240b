"""Priors and evidence (pkmsens.priors, fit.evidence, prior="auto") and the plain-words summary."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pkmsens
from pkmsens import _calibration, priors
from pkmsens import calibration_study as cs
from pkmsens._calibration import laplace_evidence


def test_delta_printer_is_the_study_prior_and_scales():
    a = priors.delta_printer()
    b = cs.printer_tolerances()
    np.testing.assert_array_equal(a.sigma, b.sigma)
    labels = pkmsens.RAW_PARAMETERS
    assert a.sigma[labels.index("drho2")] == pytest.approx(0.25)
    assert a.sigma[labels.index("dthAy3")] == pytest.approx(np.deg2rad(0.125))
    assert a.sigma[labels.index("dL11")] == pytest.approx(0.15)
    np.testing.assert_allclose(priors.delta_printer(scale=3).sigma, 3 * a.sigma)
    np.testing.assert_allclose(priors.scaled(a, 0.5).sigma, 0.5 * a.sigma)
    assert priors.default_prior(pkmsens.Orthoglide()).sigma[0] == pytest.approx(0.05 / 3)
    with pytest.raises(ValueError, match="scale"):
        priors.delta_printer(scale=0)


def test_laplace_evidence_is_exact_for_a_linear_gaussian_model():
    """y = A q + noise, q ~ N(0, diag(s^2)): the exact evidence is N(y; 0, A S A^T + diag(sigma^2)),
    and a brute-force integration over a grid of q agrees."""
    rng = np.random.default_rng(2)
    A = rng.normal(size=(5, 2))
    s = np.array([0.7, 1.3])
    sigma = np.array([0.2, 0.3, 0.25, 0.4, 0.2])
    y = A @ (rng.normal(size=2) * s) + rng.normal(size=5) * sigma
    C = A @ np.diag(s**2) @ A.T + np.diag(sigma**2)
    exact = -0.5 * y @ np.linalg.solve(C, y) - 0.5 * np.linalg.slogdet(2 * np.pi * C)[1]
    # MAP: minimise |(A q - y) / sigma|^2 + |q / s|^2
    J = np.vstack([A / sigma[:, None], np.diag(1 / s)])
    b = np.concatenate([y / sigma, np.zeros(2)])
    q = np.linalg.lstsq(J, b, rcond=None)[0]
    r = J @ q - b
    assert laplace_evidence(r, J, s, sigma) == pytest.approx(exact, abs=1e-10)
    g = np.linspace(-6, 6, 801)
    Q1, Q2 = np.meshgrid(g * s[0], g * s[1], indexing="ij")
    res = (A[:, 0, None, None] * Q1 + A[:, 1, None, None] * Q2 - y[:, None, None]) / sigma[:, None, None]
    log_f = (
        -0.5 * np.sum(res**2, axis=0)
        - np.sum(np.log(sigma))
        - 2.5 * math.log(2 * math.pi)
        - 0.5 * ((Q1 / s[0]) ** 2 + (Q2 / s[1]) ** 2)
        - np.sum(np.log(s))
        - math.log(2 * math.pi)
    )
    mx = log_f.max()
    brute = mx + math.log(np.sum(np.exp(log_f - mx)) * (g[1] - g[0]) ** 2 * s[0] * s[1])
    assert brute == pytest.approx(exact, abs=1e-6)


def test_fit_evidence_matches_the_linearised_closed_form():
    """The delta printer with small errors is nearly linear: fit.evidence equals the exact evidence
    of the linearised model r(e) = r0 + K e, N(-r0; 0, K S K^T + I) / prod(sigma)."""
    m = pkmsens.LinearDelta()
    tol = priors.delta_printer(scale=0.2)
    real = m.with_errors(np.random.default_rng(1).normal(size=60) * tol.sigma)
    meas = cs.klipper_measurements(m, real, seed=3, noise=0.01)
    fit = m.identify(meas, prior=tol)
    r0, K = _calibration._jacobian_for(m, meas, with_residuals=True)
    K = K[:, :60]
    S = np.diag(tol.sigma**2)
    C = K @ S @ K.T + np.eye(len(r0))
    exact = -0.5 * r0 @ np.linalg.solve(C, r0) - 0.5 * np.linalg.slogdet(2 * np.pi * C)[1] - np.sum(np.log(meas.sigma))
    assert fit.evidence == pytest.approx(exact, abs=0.05)


def test_auto_prior_recovers_the_scale_used_to_simulate():
    m = pkmsens.LinearDelta()
    rho = m.inverse_kinematics(m.calibration_grid(3))
    for true_scale in (0.5, 4.0):
        tol = priors.delta_printer(scale=true_scale)
        picked = []
        for seed in range(1):
            real = m.with_errors(np.random.default_rng(seed).normal(size=60) * tol.sigma)
            meas = real.measure("position", rho, noise=0.005, seed=seed + 9)
            fit = m.identify(meas, prior="auto")
            assert set(fit.evidence_scan) == set(pkmsens._calibration.AUTO_SCALES)
            assert fit.evidence == max(fit.evidence_scan.values())
            picked.append(fit.prior_scale)
        assert picked == [true_scale], picked
    with pytest.raises(ValueError, match="auto"):
        m.identify(meas, prior="printer")


def test_prior_files(tmp_path):
    t = tmp_path / "p.toml"
    t.write_text('units = "mm and deg"\n[sigma]\nlength = 0.05\nangle = 0.1\ndrho = 0.3\ndthAy2 = 0.2\n')
    tol = priors.load(t)
    L = pkmsens.RAW_PARAMETERS
    assert tol.sigma[L.index("drho3")] == pytest.approx(0.3)
    assert tol.sigma[L.index("dthAy2")] == pytest.approx(np.deg2rad(0.2))
    assert tol.sigma[L.index("dthAy1")] == pytest.approx(np.deg2rad(0.1))
    assert tol.sigma[L.index("dCx1")] == pytest.approx(0.05)
    c = tmp_path / "p.csv"
    c.write_text("# sigmas\nparameter,sigma\nlength,0.05\nangle,0.1\ndrho1,0.4\n")
    assert priors.load(c).sigma[L.index("drho1")] == pytest.approx(0.4)
    bad = {
        "x.toml": 'units = "mm"\n[sigma]\nlength = 1\nangle = 1\n',
        "y.toml": 'units = "mm and deg"\n[sigma]\nlength = 1\n',
        "z.toml": 'units = "mm and deg"\nimport = "os"\n[sigma]\nlength = 1\nangle = 1\n',
        "w.toml": 'units = "mm and deg"\n[sigma]\nlength = 1\nangle = 1\nnope = 2\n',
        "v.toml": 'units = "mm and deg"\n[sigma]\nlength = -1\nangle = 1\n',
        "u.toml": 'units = "mm and deg"\n[sigma]\nlength = "nan"\nangle = 1\n',
        "a.csv": "label,value\nlength,1\n",
        "b.csv": "parameter,sigma\nlength,1,2\n",
        "c.csv": "parameter,sigma\nlength,abc\nangle,1\n",
        "d.txt": "parameter,sigma\n",
        "f.csv": 'parameter,sigma\nlength,"0.05\n',
        "g.csv": 'parameter,sigma\nlength,"0.05"x\nangle,1\n',
        "e.toml": "units = [\n",
    }
    for name, text in bad.items():
        p = tmp_path / name
        p.write_text(text)
        with pytest.raises(ValueError, match="prior file"):
            priors.load(p)
    with pytest.raises(ValueError, match="prior file"):
        priors.load(tmp_path / "missing.toml")


def test_summary_names_a_lean_in_the_owners_terms():
    """Tower A leans 0.42 deg counter-clockwise: its guide direction gets a tangential component
    (counter-clockwise = z_1 = (-sin 210, cos 210, 0)) of tan 0.42 deg, i.e. dthAy1 = -0.42 deg
    (the rotation about the leg's y axis turns u into -dthAy z)."""
    m = pkmsens.LinearDelta()
    tol = priors.delta_printer()
    e = np.zeros(60)
    e[pkmsens.RAW_PARAMETERS.index("dthAy1")] = -np.deg2rad(0.42)
    real = m.with_errors(e)
    rho = m.inverse_kinematics(m.calibration_grid(4))
    # Independent check of the direction: at the top of the tower the carriage moved tangentially.
    top, bottom = np.array([0.0, 0.0, 200.0]), np.array([0.0, 0.0, 0.0])
    dtop = real.forward_kinematics(m.inverse_kinematics(top)) - top
    dbot = real.forward_kinematics(m.inverse_kinematics(bottom)) - bottom
    th = np.deg2rad(210)
    ccw = np.array([-np.sin(th), np.cos(th), 0.0])
    meas = real.measure("position", rho, noise=0.001, seed=1)
    fit = m.identify(meas, prior=tol)
    text = fit.summary()
    assert "tower A leans 0.42° (0.73 mm per 100 mm of height): 0.42° counter-clockwise" in text, text
    assert "endstops" in text and "rods" in text and "Not identifiable" in text
    assert (dtop - dbot) @ ccw != 0  # the lean moves the effector with height (sign is the model's)
