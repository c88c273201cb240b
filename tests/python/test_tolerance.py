"""Tolerance analysis (docs/math.md#tolerance-analysis): worst case against brute force, closed form against
independent computations and Monte Carlo, exact against linear model, reproducibility."""

import itertools
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from scipy import stats

import pkmsens

DEG = np.pi / 180


@pytest.fixture(scope="module")
def m():
    return pkmsens.Orthoglide()


def brute_force_max(G):
    best = 0.0
    for s in itertools.product((-1.0, 1.0), repeat=G.shape[1]):
        best = max(best, np.linalg.norm(G @ np.array(s)))
    return best


@pytest.mark.parametrize("pose", ["Q1", "O", "Q2"])
def test_worst_case_against_brute_force_on_subsets(m, pose):
    rng = np.random.default_rng(1)
    p = getattr(m, pose)
    s = m.dvm(p)
    for _trial in range(4):
        subset = rng.choice(60, size=12, replace=False)
        values = np.zeros(60)
        values[subset] = rng.uniform(0.01, 0.1, size=12) * np.where(
            np.array([pkmsens.RAW_PARAMETERS[k].startswith("dth") for k in subset]), 0.01, 1.0
        )
        wc = m.worst_case(p, pkmsens.Tolerances(values=values))
        Gp = s.J_raw[:, subset] * values[subset]
        Go = s.J_theta_raw[:, subset] * values[subset]
        assert wc.position == pytest.approx(brute_force_max(Gp), rel=1e-12, abs=1e-15)
        assert wc.orientation == pytest.approx(brute_force_max(Go), rel=1e-12, abs=1e-18)
        # The maximising errors are a vertex of the box and reproduce the value.
        assert np.all(np.isin(np.abs(wc.position_errors[subset]), values[subset]))
        assert np.linalg.norm(s.J_raw @ wc.position_errors) == pytest.approx(wc.position, rel=1e-12)
        assert wc.position <= wc.position_bounds[1] * (1 + 1e-12) <= wc.position_bounds[0] * (1 + 1e-12)


def test_worst_case_paper_parameters_brute_force(m):
    values = np.zeros(33)
    idx = [0, 1, 5, 6, 7, 9, 11, 12, 16, 18, 22, 27, 28]
    values[idx] = 0.05
    values[[5, 6, 16, 27]] = 0.03 * DEG
    wc = m.worst_case(m.Q2, pkmsens.Tolerances(values=values, parameters="paper"))
    J = m.dvm(m.Q2).J
    assert wc.position == pytest.approx(brute_force_max(J[:, idx] * values[idx]), rel=1e-12)


@pytest.mark.parametrize("dist", ["uniform", "truncnormal"])
def test_no_sample_exceeds_the_worst_case(m, dist):
    tol = pkmsens.Tolerances(distribution=dist)
    for p in (m.Q1, m.O, m.Q2):
        wc = m.worst_case(p, tol)
        r = m.monte_carlo(p, tol, n=200_000, seed=3, keep_samples=True)
        assert np.linalg.norm(r.samples[:, :3], axis=1).max() <= wc.position * (1 + 1e-12)
        assert np.linalg.norm(r.samples[:, 3:], axis=1).max() <= wc.orientation * (1 + 1e-12)
        assert r.max[0] <= wc.position * (1 + 1e-12)


def test_closed_form_isotropic_case_equals_chi_square(m):
    """At O the position covariance is isotropic (the legs are decoupled and alike): then
    P(|dp| <= t) is a chi-square(3) CDF."""
    tol = pkmsens.Tolerances(k_sigma=1.0)
    s = m.dvm(m.O)
    cov = (s.J_raw * tol.sigma) @ (s.J_raw * tol.sigma).T
    lam = np.linalg.eigvalsh(cov)
    assert np.ptp(lam) < 1e-12 * lam.max()
    for t in (0.01, 0.05, 0.1, 0.3):
        P, _ = m.probability(m.O, tol, position=t)
        assert P == pytest.approx(stats.chi2.cdf(t**2 / lam[0], 3), abs=1e-9)


def test_closed_form_against_numerical_integration(m):
    """P(|X| <= t) for X ~ N(0, cov) by scipy integration in the eigenbasis (independent)."""
    from scipy import integrate

    tol = pkmsens.Tolerances(k_sigma=1.0)
    s = m.dvm(m.Q2)
    cov = (s.J_raw * tol.sigma) @ (s.J_raw * tol.sigma).T
    lam = np.linalg.eigvalsh(cov)
    t = 0.3

    # Condition on x2, x3: P = E[ P(|x1| <= sqrt(t^2 - l2 z2^2 - l3 z3^2)) ].
    def inner(z3, z2):
        rest = t**2 - lam[1] * z2**2 - lam[2] * z3**2
        if rest <= 0:
            return 0.0
        return (2 * stats.norm.cdf(np.sqrt(rest / lam[0])) - 1) * stats.norm.pdf(z2) * stats.norm.pdf(z3)

    b2, b3 = t / np.sqrt(lam[1]), t / np.sqrt(lam[2])
    ref, _ = integrate.dblquad(inner, -b2, b2, lambda z2: -b3, lambda z2: b3, epsabs=1e-10)
    P, _ = m.probability(m.Q2, tol, position=t)
    assert P == pytest.approx(ref, abs=1e-6)


@pytest.mark.parametrize("pose", ["Q1", "O", "Q2"])
def test_linear_monte_carlo_agrees_with_closed_form(m, pose):
    p = getattr(m, pose)
    tol = pkmsens.Tolerances(k_sigma=1.0)
    # Thresholds at which neither probability is 0 or 1, so the standard errors are meaningful.
    for tp, to in ((0.3, 0.25 * DEG), (0.15, 0.1 * DEG)):
        Pp, Po = m.probability(p, tol, position=tp, orientation=to)
        r = m.monte_carlo(p, tol, n=1_000_000, seed=11, position=tp, orientation=to)
        assert abs(r.p_position - Pp) <= 4 * max(r.se_position, 1e-7)
        assert abs(r.p_orientation - Po) <= 4 * max(r.se_orientation, 1e-7)
        # The 60-draw path samples the same distribution.
        r60 = m.monte_carlo(p, tol, n=300_000, seed=12, position=tp, orientation=to, gaussian_shortcut=False)
        assert abs(r60.p_position - Pp) <= 4 * max(r60.se_position, 1e-7)
        assert abs(r60.p_orientation - Po) <= 4 * max(r60.se_orientation, 1e-7)


def test_exact_against_linear_at_paper_tolerances(m):
    """Same seed, 60 raw draws on both: the per-sample difference is second order."""
    tol = pkmsens.Tolerances()
    for p in (m.Q1, m.O, m.Q2):
        lin = m.monte_carlo(p, tol, n=5_000, seed=5, keep_samples=True, gaussian_shortcut=False)
        ex = m.monte_carlo(p, tol, n=5_000, seed=5, keep_samples=True, model="exact")
        assert ex.n_failed == 0
        d = np.linalg.norm(ex.samples[:, :3] - lin.samples[:, :3], axis=1)
        assert np.max(d) < 0.02 * np.linalg.norm(lin.samples[:, :3], axis=1).max()
        dth = np.linalg.norm(ex.samples[:, 3:] - lin.samples[:, 3:], axis=1)
        assert np.max(dth) < 0.02 * np.linalg.norm(lin.samples[:, 3:], axis=1).max()
        assert abs(ex.mean[0] - lin.mean[0]) < 0.01 * lin.mean[0]


def test_exact_orientation_error_is_the_rotation_angle(m):
    tol = pkmsens.Tolerances(length=0.5, angle=0.5 * DEG)
    r = m.monte_carlo(m.Q2, tol, n=2000, seed=2, keep_samples=True, model="exact")
    theta = r.samples[:, 3:]
    assert r.mean[1] == pytest.approx(np.linalg.norm(theta, axis=1).mean(), rel=1e-12)
    # theta is the rotation vector of the platform: its norm is the angle of Rot(theta).
    from scipy.spatial.transform import Rotation

    angles = Rotation.from_rotvec(theta).magnitude()
    np.testing.assert_allclose(angles, np.linalg.norm(theta, axis=1), rtol=1e-12)


def test_bit_identical_for_any_thread_count(m):
    tol = pkmsens.Tolerances(distribution="truncnormal")
    for model, n in (("linear", 100_000), ("exact", 20_000)):
        runs = [m.monte_carlo(m.Q2, tol, n=n, seed=42, threads=t, model=model, keep_samples=True) for t in (1, 2, 4, 8)]
        for r in runs[1:]:
            np.testing.assert_array_equal(r.samples, runs[0].samples)
            assert (r.p_position, r.p_orientation, r.mean, r.std) == (
                runs[0].p_position,
                runs[0].p_orientation,
                runs[0].mean,
                runs[0].std,
            )
            np.testing.assert_array_equal(r.histogram_position[1], runs[0].histogram_position[1])
    a = m.monte_carlo(m.Q2, tol, n=10_000, seed=1)
    b = m.monte_carlo(m.Q2, tol, n=10_000, seed=2)
    assert a.mean != b.mean


def test_statistics_against_kept_samples(m):
    tol = pkmsens.Tolerances(k_sigma=2.0)
    r = m.monte_carlo(m.Q1, tol, n=100_000, seed=9, keep_samples=True)
    norms = np.linalg.norm(r.samples[:, :3], axis=1)
    assert r.mean[0] == pytest.approx(norms.mean(), rel=1e-12)
    assert r.std[0] == pytest.approx(norms.std(ddof=1), rel=1e-9)
    assert r.p_position == pytest.approx(np.mean(norms <= 0.3), abs=1e-12)
    qp, qo = r.quantile(0.9)
    assert qp == pytest.approx(np.quantile(norms, 0.9), rel=2e-3)
    edges, density = r.histogram_position
    counts, _ = np.histogram(norms, bins=edges)
    np.testing.assert_allclose(density, counts / (len(norms) * np.diff(edges)), rtol=1e-12)


def test_memory_does_not_grow_with_n(m):
    tol = pkmsens.Tolerances()
    small = m.monte_carlo(m.O, tol, n=10_000, seed=0, threads=2)
    large = m.monte_carlo(m.O, tol, n=3_000_000, seed=0, threads=2)
    assert small.working_bytes == large.working_bytes


def test_batch_of_poses(m):
    tol = pkmsens.Tolerances()
    P = np.array([m.Q1, m.O, m.Q2])
    wc = m.worst_case(P, tol)
    assert wc.position.shape == (3,) and wc.position_bounds.shape == (3, 2)
    for i in range(3):
        assert wc.position[i] == m.worst_case(P[i], tol).position
    pp, po = m.probability(P, tol)
    assert pp.shape == (3,) and pp[1] == m.probability(P[1], tol)[0]
    rs = m.monte_carlo(P, tol, n=1000)
    assert len(rs) == 3 and rs[2].mean == m.monte_carlo(P[2], tol, n=1000).mean


def test_progress_and_ctrl_c(tmp_path):
    script = textwrap.dedent("""
        import sys, time
        import pkmsens
        m = pkmsens.Orthoglide()
        print("ready", flush=True)
        t0 = time.time()
        try:
            m.monte_carlo(m.Q2, pkmsens.Tolerances(), n=10**9, model="exact", progress=True)
        except KeyboardInterrupt:
            print("interrupted after %.2f s" % (time.time() - t0), flush=True)
            sys.exit(3)
        sys.exit(0)
    """)
    # stderr is a terminal (a pseudo-terminal read by a thread): bars are drawn only there.
    import fcntl
    import pty
    import struct
    import termios
    import threading

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # a new pty has 0 columns
    proc = subprocess.Popen(
        [sys.executable, "-c", script],
        stdout=subprocess.PIPE,
        stderr=slave,
        text=True,
        env={k: v for k, v in os.environ.items() if k != "TQDM_DISABLE"},
    )
    os.close(slave)
    chunks = []

    def drain():
        while True:
            try:
                data = os.read(master, 4096)
            except OSError:
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    assert proc.stdout.readline().strip() == "ready"
    time.sleep(1.5)
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=30)
    reader.join(timeout=10)
    os.close(master)
    err = b"".join(chunks).decode(errors="replace")
    assert proc.returncode == 3, err
    assert "interrupted" in out
    assert "samples" in err  # the tqdm bar was drawn


@pytest.mark.parametrize(
    "kwargs, words",
    [
        (dict(length=-0.1), "length"),
        (dict(angle=np.nan), "angle"),
        (dict(distribution="cauchy"), "distribution"),
        (dict(parameters="mine"), "parameters"),
        (dict(values=np.ones(59)), "values"),
        (dict(values=np.ones(60) * -1), "values"),
        (dict(values=np.ones(60), parameters="paper"), "values"),
        (dict(k_sigma=0), "k_sigma"),
        (dict(values=[np.nan] * 60), "values"),
    ],
)
def test_bad_tolerances(kwargs, words):
    with pytest.raises((ValueError, TypeError), match=words):
        pkmsens.Tolerances(**kwargs)


@pytest.mark.parametrize(
    "kwargs, words",
    [
        (dict(n=0), "n"),
        (dict(n=-5), "n"),
        (dict(n=1.5), "n"),
        (dict(model="quadratic"), "model"),
        (dict(position=-0.1), "position"),
        (dict(orientation=np.nan), "orientation"),
        (dict(bins=0), "bins"),
        (dict(threads=-1), "threads"),
        (dict(seed=-1), "seed"),
    ],
)
def test_bad_monte_carlo_arguments(m, kwargs, words):
    with pytest.raises((ValueError, TypeError), match=words):
        m.monte_carlo(m.O, pkmsens.Tolerances(), **{"n": 100, **kwargs})


def test_bad_probability_and_worst_case_arguments(m):
    with pytest.raises(ValueError, match="normal"):
        m.probability(m.O, pkmsens.Tolerances(distribution="uniform"))
    with pytest.raises(ValueError, match="position"):
        m.probability(m.O, pkmsens.Tolerances(), position=-1)
    with pytest.raises(TypeError, match="tol"):
        m.worst_case(m.O, {"length": 0.05})
    with pytest.raises(ValueError, match="exact"):
        m.monte_carlo(m.O, pkmsens.Tolerances(parameters="paper"), n=10, model="exact")
    with pytest.raises(ValueError, match="q"):
        m.monte_carlo(m.O, pkmsens.Tolerances(), n=10).quantile(1.5)
    with pytest.raises(ValueError, match="keep_samples"):
        m.monte_carlo(m.O, pkmsens.Tolerances(), n=10).samples


def test_absurd_tolerances_on_exact_model_report_failures(m):
    with pytest.warns(UserWarning, match="exact-model samples failed"):
        r = m.monte_carlo(m.Q2, pkmsens.Tolerances(length=20.0, angle=0.05), n=200, seed=0, model="exact")
    assert r.n_failed > 0 and r.n_failed + r.n_ok == 200
    assert len(r.failed_indices) == r.n_failed
    assert np.isfinite(r.mean[0])
    with pytest.raises(ValueError, match="every one of the"), pytest.warns(UserWarning, match="angles are in radians"):
        m.monte_carlo(m.Q2, pkmsens.Tolerances(length=500.0, angle=1.0), n=20, seed=0, model="exact")


def test_tolerances_copy_the_callers_values():
    vals = np.full(60, 0.01)
    tol = pkmsens.Tolerances(values=vals)
    vals[0] = 1.0  # the caller's array stays writable and does not alias the spec
    assert tol.values[0] == 0.01
    with pytest.raises(ValueError):
        tol.values[1] = 2.0


def test_tolerances_are_immutable_after_validation():
    """Regression: reassigning an attribute bypassed the bounds checked at construction."""
    tol = pkmsens.Tolerances(length=0.05, angle=0.001, distribution="uniform")
    for name, bad in [
        ("length", -1.0),
        ("angle", float("nan")),
        ("k_sigma", 0.0),
        ("distribution", "cauchy"),
        ("parameters", "paper"),
        ("values", np.full(60, -1.0)),
    ]:
        with pytest.raises(AttributeError):
            setattr(tol, name, bad)
    with pytest.raises(AttributeError):
        tol.extra = 1  # no new attributes either
    with pytest.raises(ValueError):
        tol.values[0] = -1.0
    assert tol.length == 0.05 and tol.distribution == "uniform" and np.all(tol.values >= 0)
    import pickle

    back = pickle.loads(pickle.dumps(tol))
    assert np.array_equal(back.values, tol.values) and back.distribution == "uniform"
    with pytest.raises(ValueError):
        back.values[0] = 1.0


@pytest.mark.parametrize("scale", [1e-200, 1e-250])
def test_monte_carlo_statistics_at_extreme_scales(m, scale):
    """Regression: tolerances <= 1e-200 gave mean = std = 0 (|dp|^2 underflowed). The linear
    model is linear, so every statistic scales with the tolerances (same draws)."""
    p = np.array([40.0, -25.0, 60.0])
    for shortcut in (True, False):
        base = m.monte_carlo(
            p,
            pkmsens.Tolerances(length=0.05, angle=0.001),
            n=20000,
            seed=2,
            position=0.05,
            orientation=0.001,
            gaussian_shortcut=shortcut,
        )
        tiny = m.monte_carlo(
            p,
            pkmsens.Tolerances(length=0.05 * scale, angle=0.001 * scale),
            n=20000,
            seed=2,
            position=0.05 * scale,
            orientation=0.001 * scale,
            gaussian_shortcut=shortcut,
        )
        rtol = 1e-7 if shortcut else 1e-12
        np.testing.assert_allclose(np.array(tiny.mean) / scale, base.mean, rtol=rtol)
        np.testing.assert_allclose(np.array(tiny.std) / scale, base.std, rtol=rtol)
        assert 0 < base.p_position < 1
        assert abs(tiny.p_position - base.p_position) <= 2 / 20000
        assert abs(tiny.p_orientation - base.p_orientation) <= 2 / 20000


def test_probability_at_tiny_thresholds(m):
    """Regression: probability(position=1e-301) gave 1.0 (the covariance underflowed). The
    closed form is scale-invariant; far below the error scale P is ~t^3 (0 in double)."""
    tol = pkmsens.Tolerances(length=0.05, angle=0.001)
    p_pos, p_ori = m.probability(m.Q1, tol, position=0.1, orientation=0.002)
    assert 0.01 < p_pos < 0.99 and 0.01 < p_ori < 0.99
    for scale in (1e-300, 1e-200, 1e-5):
        small = pkmsens.Tolerances(length=0.05 * scale, angle=0.001 * scale)
        np.testing.assert_allclose(
            m.probability(m.Q1, small, position=0.1 * scale, orientation=0.002 * scale), (p_pos, p_ori), rtol=1e-9
        )
    assert m.probability(m.Q1, tol, position=1e-301, orientation=1e-301) == (0.0, 0.0)
    # Small ball probability: P(|X| <= t) -> (4/3) pi t^3 / ((2 pi)^(3/2) sqrt(det C)) as t -> 0.
    J = m.raw_jacobian(m.Q1)[:3]
    C = J @ np.diag(tol.sigma**2) @ J.T
    t = 1e-4
    expected = 4 / 3 * np.pi * t**3 / ((2 * np.pi) ** 1.5 * np.sqrt(np.linalg.det(C)))
    np.testing.assert_allclose(m.probability(m.Q1, tol, position=t)[0], expected, rtol=1e-4)


# ---- issue 26 ------------------------------------------------------------------------------------------
def test_monte_carlo_quantile_refuses_an_unresolving_histogram(m):
    """L3: norms of 1e-300 mm all land in the first bin of the smallest histogram range (1e-250):
    quantile(0.5) returned the max. It says so now; q = 0 and 1 (min, max) and the closed-form
    quantile (computed in a scaled unit) stay exact at that scale."""
    s = 1e-300
    tol = pkmsens.Tolerances(length=0.05 * s, angle=0.0005 * s)
    r = m.monte_carlo(m.Q2, tol, n=2000, seed=1, gaussian_shortcut=False)
    with pytest.raises(ValueError, match=r"lies in one bin .* histogram ranges cannot go below 1e-250"):
        r.quantile(0.5)
    assert r.quantile(0.0) == (r.position_data.min, r.orientation_data.min) and r.quantile(1.0) == r.max
    base = m.monte_carlo(m.Q2, pkmsens.Tolerances(length=0.05, angle=0.0005), n=2000, seed=1, gaussian_shortcut=False)
    np.testing.assert_allclose(np.array(r.max) / s, base.max, rtol=1e-9)  # the samples scale
    q_small, q_base = m.quantile(m.Q2, tol, 0.5), m.quantile(m.Q2, base.tolerances, 0.5)
    np.testing.assert_allclose(np.array(q_small) / s, q_base, rtol=1e-9)
    # the usual scale resolves: the quantile lies strictly between min and max
    assert base.position_data.min < base.quantile(0.5)[0] < base.max[0]


def test_units_warning_settings_are_per_thread(m):
    import threading

    from pkmsens import _tolerance as t

    seen = {}

    def other():
        with pytest.warns(UserWarning, match="angles are in radians"):
            pkmsens.Tolerances(angle=0.5)
        seen["hint"] = t.units_hint.get()

    with t._context(t.units_warning, False), t._context(t.units_hint, "the CLI takes --angle-deg in degrees"):
        th = threading.Thread(target=other)
        th.start()
        th.join()
        pkmsens.Tolerances(angle=0.5)  # no warning in this context (pytest -W error would raise)
    assert seen["hint"].startswith("angles are in radians")  # the other thread kept the default
    with t._context(t.units_hint, "use --angle-deg in degrees"):
        with pytest.warns(UserWarning, match=r"0\.5 rad .*above 0\.1 rad; use --angle-deg in degrees"):
            pkmsens.Tolerances(angle=0.5)
    with pytest.warns(UserWarning, match=r"angles are in radians \(np\.deg2rad converts degrees\)"):
        pkmsens.Tolerances(angle=0.5)


@pytest.mark.parametrize("parameters", ["raw", "paper"])
def test_probability_at_many_thresholds_is_one_crossing_of_the_same_numbers(m, parameters):
    """m.probability with arrays of thresholds makes one core call (probabilities); every entry
    is bit-identical to the one-threshold core function called once per threshold, and to the
    generalized chi-square CDF of the covariance's eigenvalues (numpy) to 1e-10."""
    tol = pkmsens.Tolerances(length=0.05, angle=5e-4, parameters=parameters)
    P = np.array([m.Q1, m.Q2, [10.0, -20.0, 5.0]])
    tp = np.array([[0.05, 0.1, 0.2], [0.3, 0.5, 1.0]])
    to = np.array([1e-4, 5e-4, 2e-3, 1e-2])
    pp, po = m.probability(P, tol, tp, to)
    assert pp.shape == (3, 2, 3) and po.shape == (3, 4)
    Pc = np.ascontiguousarray(P, dtype=float)
    for (i, j), x in np.ndenumerate(tp):
        assert np.array_equal(pp[:, i, j], pkmsens._core.probability(m._core, Pc, *tol._args(), float(x), 0.0)[:, 0])
    for j, x in enumerate(to):
        assert np.array_equal(po[:, j], pkmsens._core.probability(m._core, Pc, *tol._args(), 0.0, float(x))[:, 1])
    G = m.raw_jacobian(P) if parameters == "raw" else None
    if G is not None:
        for k in range(len(P)):
            lam = np.clip(np.linalg.eigvalsh(G[k, :3] @ np.diag(tol.sigma**2) @ G[k, :3].T), 0, None)
            x = tp.ravel()
            ref = pkmsens._core.gchisq_cdf_batch(np.ascontiguousarray(np.tile(lam, (len(x), 1))), x**2)
            np.testing.assert_allclose(pp[k].ravel(), ref, rtol=1e-10, atol=1e-12)
    # One kind only: the other is NaN and not computed (a uniform distribution is still refused).
    only_p, none_o = m.probability(P, tol, tp, None)
    assert np.array_equal(only_p, pp) and np.all(np.isnan(none_o))
    with pytest.raises(ValueError, match="orientation"):
        m.probability(P, tol, tp, np.array([1e-3, -1e-3]))
    with pytest.raises(ValueError, match="normal"):
        m.probability(P, pkmsens.Tolerances(distribution="uniform", parameters=parameters), tp, None)
