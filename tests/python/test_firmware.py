"""Firmware values (pkmsens.firmware): absolute Klipper values checked through a test copy of
Klipper-style kinematics, independence of what the data cannot see, never worse than the current
configuration, Marlin / RepRapFirmware lines, shape error; the checks after a fit
(CalibrationWarning) on the three conversion mistakes of issue 20."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import pkmsens
from pkmsens import _calibration, firmware, priors
from pkmsens import calibration_study as cs
from pkmsens._calibration import CalibrationWarning

STEP = 40.0 / (200 * 16)  # rotation_distance / (full_steps_per_rotation * microsteps), mm


# ---- Klipper-style kinematics, written here from Klipper's documented behaviour ------------------
def towers(cfg):
    th = np.deg2rad(cfg.angles)
    return np.column_stack([cfg.delta_radius * np.cos(th), cfg.delta_radius * np.sin(th)])


def abs_endstops(cfg):
    # The carriage height at the endstop: position_endstop + sqrt(arm^2 - radius^2).
    return np.array(
        [pe + math.sqrt(a * a - cfg.delta_radius**2) for pe, a in zip(cfg.position_endstops, cfg.arm_lengths)]
    )


def stable_position(cfg, xyz):
    """Steps down from the endstops for an effector point (Klipper's calc_stable_position)."""
    t = towers(cfg)
    h = [xyz[2] + math.sqrt(a * a - (tx - xyz[0]) ** 2 - (ty - xyz[1]) ** 2) for (tx, ty), a in zip(t, cfg.arm_lengths)]
    return (abs_endstops(cfg) - np.array(h)) / STEP


def position_from_stable(cfg, steps):
    """Trilateration of the three spheres (tower, carriage height) of radius arm: the effector
    below the carriages (Klipper's get_position_from_stable)."""
    t = towers(cfg)
    S = np.column_stack([t, abs_endstops(cfg) - np.asarray(steps) * STEP])
    r = np.array(cfg.arm_lengths)
    ex = (S[1] - S[0]) / np.linalg.norm(S[1] - S[0])
    i = ex @ (S[2] - S[0])
    ey = S[2] - S[0] - i * ex
    ey /= np.linalg.norm(ey)
    ez = np.cross(ex, ey)
    d = np.linalg.norm(S[1] - S[0])
    j = ey @ (S[2] - S[0])
    x = (r[0] ** 2 - r[1] ** 2 + d * d) / (2 * d)
    y = (r[0] ** 2 - r[2] ** 2 + i * i + j * j) / (2 * j) - i * x / j
    z = math.sqrt(r[0] ** 2 - x * x - y * y)
    cands = [S[0] + x * ex + y * ey + s * z * ez for s in (1, -1)]
    return min(cands, key=lambda p: p[2])


@pytest.fixture(scope="module")
def delta():
    return pkmsens.LinearDelta()


def test_klipper_copy_matches_the_nominal_machine(delta):
    cfg = firmware.FirmwareConfig.nominal(delta)
    p = np.array([20.0, -35.0, 12.0])
    steps = stable_position(cfg, p)
    np.testing.assert_allclose(np.array(cfg.endstop_heights) - steps * STEP, delta.inverse_kinematics(p), atol=1e-9)
    np.testing.assert_allclose(position_from_stable(cfg, steps), p, atol=1e-9)


@pytest.mark.parametrize("nonnominal", [False, True])
def test_absolute_values_reproduce_the_firmware_machine_through_klipper_kinematics(delta, nonnominal):
    fm = firmware.FirmwareModel(delta)
    q = np.array([0.6, np.deg2rad(0.3), np.deg2rad(-0.25), 0.0, 0.9, -0.7, 0.4, 0.8, -0.6, 0.3])
    current = None
    if nonnominal:  # a configuration already changed by an earlier calibration
        current = firmware.FirmwareConfig(134.9, (210.2, 329.7, 90.0), (269.4, 268.8, 269.1), (295.1, 296.2, 295.7))
    cur = current or firmware.FirmwareConfig.nominal(delta)
    # The real printer is a firmware-type machine; the owner's firmware believes in `cur`.
    real = delta.with_errors(fm.errors(q))
    believed = cur.believed_machine(delta)
    probe = cs.probe_points(3)
    a, b = cs.calibration_object()
    meas = real.measure("height", believed.inverse_kinematics(probe)) + real.measure(
        "distance", believed.inverse_kinematics(a), rho_b=believed.inverse_kinematics(b)
    )
    fit = firmware.fit(delta, meas, n=9, current=current)
    new = fit.config
    abs_old = abs_endstops(cur)
    rng = np.random.default_rng(1)
    for _ in range(5):
        p = np.array([*rng.uniform(-70, 70, 2), rng.uniform(0, 100)])
        # The new configuration commands steps for p; the real carriages go to the old firmware's
        # heights for those steps plus the real endstop offsets, i.e. real.FK(abs_old - steps * step).
        steps = stable_position(new, p)
        np.testing.assert_allclose(real.forward_kinematics(abs_old - steps * STEP), p, atol=2e-6)
        # And the new configuration's forward kinematics is where the real printer is.
        steps = rng.uniform(-20, 20, 3) + stable_position(new, [0, 0, 50])
        np.testing.assert_allclose(
            position_from_stable(new, steps), real.forward_kinematics(abs_old - steps * STEP), atol=2e-6
        )
    # position_endstop is not "old + drho" once arm lengths and radius change.
    naive = np.array(cur.position_endstops) + [fit.values[f"endstop_{t}"] for t in "abc"]
    assert np.max(np.abs(naive - np.array(new.position_endstops))) > 0.05
    k = fit.klipper
    assert k["stepper_a"]["position_endstop"] == pytest.approx(new.position_endstops[0])
    assert k["stepper_b"]["position_endstop_change"] == pytest.approx(
        new.position_endstops[1] - cur.position_endstops[1]
    )
    text = fit.klipper_config()
    assert "[stepper_c]" in text and f"position_endstop: {new.position_endstops[2]:.4f}" in text


def _leaning_printer(delta, seed):
    tol = priors.delta_printer()
    e = np.random.default_rng(seed).normal(size=60) * tol.sigma
    real = delta.with_errors(e)
    return tol, real, cs.klipper_measurements(delta, real, seed=seed + 7)


def test_two_machines_with_the_same_predictions_give_the_same_values(delta):
    tol, real, meas = _leaning_printer(delta, 11)
    fit = delta.identify(meas, prior=tol)
    # Shift every tower by 1 mm in x: the effector follows, heights and distances cannot see it.
    shift = np.zeros(60)
    for i, th in enumerate(np.deg2rad(firmware.NOMINAL_ANGLES_DEG)):
        shift[pkmsens.RAW_PARAMETERS.index(f"day{i + 1}")] = math.cos(th)
        shift[pkmsens.RAW_PARAMETERS.index(f"daz{i + 1}")] = -math.sin(th)
    other = delta.with_errors(fit.errors + shift)
    p1 = firmware.predictions(fit.machine, meas).value[:, 0]
    p2 = firmware.predictions(other, meas).value[:, 0]
    np.testing.assert_allclose(p1, p2, atol=1e-9)
    for method in ("shape", "predictions", "min-norm"):
        a = firmware.project(fit.machine, measurements=meas, method=method).config
        b = firmware.project(other, measurements=meas, method=method).config
        for f in ("arm_lengths", "position_endstops", "angles"):
            np.testing.assert_allclose(getattr(a, f), getattr(b, f), atol=1e-6, err_msg=f"{method} {f}")
        assert a.delta_radius == pytest.approx(b.delta_radius, abs=1e-6)
    # The plain workspace projection is the bug: it depends on the unseen shift.
    a = firmware.project(fit.machine).config
    b = firmware.project(other).config
    assert (
        max(abs(x - y) for x, y in zip(a.arm_lengths + a.position_endstops, b.arm_lengths + b.position_endstops)) > 0.1
    )


def test_values_are_never_worse_than_the_current_config(delta):
    cur = firmware.FirmwareConfig.nominal(delta)
    for seed in range(2):
        tol, real, meas = _leaning_printer(delta, 40 + seed)
        fit = delta.identify(meas, prior=tol)
        before = firmware.data_rms(delta, meas)
        pts = firmware.bed_points(delta, (0.0, 60.0), 7, radius=80.0)
        shape_before = firmware.shape_error(pts, firmware.position_error_map(real, delta, pts))["shape_rms"]
        for method in ("shape", "predictions", "data", "min-norm"):
            fw = fit.firmware(method=method)
            assert firmware.data_rms(fw.machine, meas) <= before
            # the absolute values, through the test's Klipper copy, give the same machine
            p = np.array([10.0, 20.0, 5.0])
            steps = stable_position(fw.config, p)
            np.testing.assert_allclose(
                fw.machine.forward_kinematics(np.array(cur.endstop_heights) - steps * STEP), p, atol=1e-6
            )
            err = firmware.position_error_map(real, fw.machine, pts)
            assert firmware.shape_error(pts, err)["shape_rms"] < shape_before
        fw9 = firmware.fit(delta, meas, n=9)
        assert firmware.data_rms(fw9.machine, meas) <= before


def test_recommend_falls_back_when_the_projection_is_worse(delta, monkeypatch):
    tol, real, meas = _leaning_printer(delta, 5)
    fit = delta.identify(meas, prior=tol)
    bad = firmware.project(delta.with_errors(np.full(60, 0.0)), method="workspace")
    original = firmware.project

    def fake(calibrated, **kw):
        return bad if kw.get("method") == "shape" else original(calibrated, **kw)

    bad.machine = delta.with_errors(firmware.FirmwareModel(delta).errors(np.r_[2.0, np.zeros(9)]))
    monkeypatch.setattr(firmware, "project", fake)
    with pytest.warns(CalibrationWarning, match="worse than the current"):
        fw = fit.firmware(method="shape")
    assert fw.method == "data"
    assert firmware.data_rms(fw.machine, meas) <= firmware.data_rms(delta, meas)


def test_marlin_and_reprap_lines_follow_their_conventions():
    cfg = firmware.FirmwareConfig(135.2, (210.3, 329.6, 90.1), (269.5, 268.9, 269.2), (295.1, 296.4, 295.8), 115.0)

    def fields(line):
        return {w[0]: w[1:] for w in line.split()[1:]}

    m665, m666 = cfg.marlin().splitlines()
    f, g = fields(m665), fields(m666)
    # Marlin: tower angle 210 + X ..., rod L + A ..., home carriage height delta_height + sqrt(rod^2 - R^2)
    # after backing off by the M666 adjustment (<= 0) = the real carriage height
    # position_endstop_i + sqrt(rod^2 - R^2) + adj_i: position_endstop_i = H - adj_i.
    H = float(f["H"])
    for i, (t, tr, ad) in enumerate(zip("ABC", "XYZ", "XYZ")):
        assert float(f["L"]) + float(f[t]) == pytest.approx(cfg.arm_lengths[i], abs=1e-4)
        assert firmware.NOMINAL_ANGLES_DEG[i] + float(f[tr]) == pytest.approx(cfg.angles[i], abs=1e-4)
        assert float(g[ad]) <= 0
        assert H - float(g[ad]) == pytest.approx(cfg.position_endstops[i], abs=1e-4)
    assert float(f["R"]) == pytest.approx(135.2)
    m665, m666 = cfg.reprap().splitlines()
    f, g = fields(m665), fields(m666)
    arms = [float(a) for a in f["L"].split(":")]
    np.testing.assert_allclose(arms, cfg.arm_lengths, atol=1e-4)
    H = float(f["H"])
    adj = [float(g[a]) for a in "XYZ"]
    assert sum(adj) == pytest.approx(0, abs=2e-4)  # RRF normalises the adjustments to mean 0
    np.testing.assert_allclose(H + np.array(adj), cfg.position_endstops, atol=1e-4)
    # RRF tower A at -(R cos(30 + X), R sin(30 + X)) is Klipper's angle 210 + X; B at
    # (R cos(30 - Y), -R sin(30 - Y)) is 330 + Y; C at (-R sin Z, R cos Z) is 90 + Z.
    X, Y, Z = (math.radians(float(f[k])) for k in "XYZ")
    R = float(f["R"])
    rrf = [
        (-R * math.cos(math.radians(30) + X), -R * math.sin(math.radians(30) + X)),
        (R * math.cos(math.radians(30) - Y), -R * math.sin(math.radians(30) - Y)),
        (-R * math.sin(Z), R * math.cos(Z)),
    ]
    np.testing.assert_allclose(rrf, towers(cfg), atol=1e-3)
    assert f["B"] == "115.0" and g["A"] == "0.00"
    with pytest.raises(ValueError, match="exceed"):
        firmware.FirmwareConfig(300.0, arm_lengths=269.0)
    with pytest.raises(ValueError, match="3 finite"):
        firmware.FirmwareConfig(134.4, angles=(1.0, 2.0))


def test_shape_error_removes_translation_and_rotation_about_z():
    rng = np.random.default_rng(0)
    P = np.column_stack([rng.uniform(-80, 80, (50, 2)), rng.choice([0.0, 60.0], 50)])
    phi, t = 1e-3, np.array([0.3, -0.2, 0.05])
    rot = np.column_stack(
        [np.cos(phi) * P[:, 0] - np.sin(phi) * P[:, 1], np.sin(phi) * P[:, 0] + np.cos(phi) * P[:, 1], P[:, 2]]
    )
    rigid = rot - P + t
    s = firmware.shape_error(P, rigid)
    assert s["shape_rms"] < 1e-9 and s["absolute_rms"] > 0.3
    assert s["rotation_z"] == pytest.approx(phi, rel=1e-6)
    noise = rng.normal(size=P.shape) * 0.01
    s = firmware.shape_error(P, rigid + noise)
    # brute force: the best rotation on a fine grid, the best translation the mean for each
    best = np.inf
    for ph in phi + np.linspace(-2e-4, 2e-4, 2001):
        r = (
            np.column_stack(
                [np.cos(ph) * P[:, 0] - np.sin(ph) * P[:, 1], np.sin(ph) * P[:, 0] + np.cos(ph) * P[:, 1], P[:, 2]]
            )
            - P
        )
        left = rigid + noise - r
        left = left - left.mean(axis=0)
        best = min(best, float(np.sqrt(np.mean(np.sum(left**2, axis=1)))))
    assert s["shape_rms"] == pytest.approx(best, rel=1e-4)


# ---- conversions that cannot pass silently (issue 20 part 2) ---------------------------------------
def _klipper_data(delta, conv, swap_saved=False):
    """A Klipper owner's data (SAVE_CONFIG: 7 heights and 12 distances as stable positions, plus a
    37-point bed mesh at known x, y), converted to joint coordinates by ``conv(steps)``."""
    cfg = firmware.FirmwareConfig.nominal(delta)
    A = np.array(cfg.endstop_heights)
    tol = priors.delta_printer()
    real = delta.with_errors(np.random.default_rng(3).normal(size=60) * tol.sigma)
    rng = np.random.default_rng(4)

    def steps(p):
        return np.array([stable_position(cfg, q) for q in p])

    def heights(p, c):
        s = steps(p)
        z = real.forward_kinematics(A - s * STEP)[:, 2] + 0.01 * rng.standard_normal(len(p))
        return pkmsens.Measurements.heights(c(s), z, 0.01)

    a, b = cs.calibration_object()
    sa, sb = steps(a), steps(b)
    d = np.linalg.norm(real.forward_kinematics(A - sa * STEP) - real.forward_kinematics(A - sb * STEP), axis=1)
    saved = conv if not swap_saved else (lambda s: conv(s)[:, [1, 0, 2]])
    meas = heights(cs.probe_points(1), saved)
    meas = meas + pkmsens.Measurements.distances(saved(sa), saved(sb), d + 0.01 * rng.standard_normal(12), 0.01)
    return tol, meas + heights(cs.probe_points(3), conv), cfg


def _first_cause(delta, meas, tol):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        delta.identify(meas, prior=tol)
    msgs = [str(w.message) for w in caught if issubclass(w.category, CalibrationWarning)]
    assert len(msgs) == 1, msgs
    return msgs[0].split("most likely first: ")[1].split(" | ")[0], msgs[0]


def test_a_correct_conversion_raises_no_warning(delta):
    cfg = firmware.FirmwareConfig.nominal(delta)
    tol, meas, _ = _klipper_data(delta, lambda s: np.array(cfg.endstop_heights) - s * STEP)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fit = delta.identify(meas, prior=tol)
    assert fit.warnings == () and fit.converged


def test_steps_times_step_distance_as_rho_is_named(delta):
    tol, meas, _ = _klipper_data(delta, lambda s: s * STEP)
    cause, msg = _first_cause(delta, meas, tol)
    assert "steps *down* from the endstop" in cause and "wrong way" in cause
    assert "did not converge" in msg or "chi-square" in msg


def test_forgotten_sqrt_term_is_named(delta):
    cfg = firmware.FirmwareConfig.nominal(delta)
    tol, meas, _ = _klipper_data(delta, lambda s: np.array(cfg.position_endstops) - s * STEP)
    cause, msg = _first_cause(delta, meas, tol)
    s0 = math.sqrt(delta.L**2 - (delta.R_a - delta.r_e) ** 2)
    assert "sqrt term" in cause and f"{s0:.1f} mm" in cause
    assert "prior sigmas" in msg


def test_swapped_tower_order_is_named(delta):
    """Heights and distances alone cannot see a swapped tower order (a swap is a mirror image of
    the printer, which fits as well); the bed mesh, converted from x, y, disagrees with the swapped
    SAVE_CONFIG data in a pattern the model cannot absorb."""
    cfg = firmware.FirmwareConfig.nominal(delta)
    conv = lambda s: np.array(cfg.endstop_heights) - s * STEP  # noqa: E731
    tol, meas, _ = _klipper_data(delta, conv, swap_saved=True)
    cause, msg = _first_cause(delta, meas, tol)
    assert cause.startswith("tower order") and "chi-square" in msg
    # Without the mesh, the mirror image fits: nothing to warn about.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        delta.identify(meas[:19], prior=tol)


def test_poses_in_degrees_are_flagged():
    m = pkmsens.Orthoglide()
    real = m.with_errors(np.zeros(60))
    rho = m.inverse_kinematics(m.calibration_grid(3))
    good = real.measure("pose", rho, noise=0.005, noise_angle=1e-5, seed=1)
    bad = pkmsens.Measurements.poses(good.rho, good.value[:, :3], np.rad2deg(good.value[:, 3:] + 0.01), 0.005, 1e-5)
    with pytest.warns(CalibrationWarning, match="units"):
        fit = m.identify(bad)
    assert fit.warnings


def test_bed_error_maps_and_plot(delta, tmp_path):
    tol, real, meas = _leaning_printer(delta, 21)
    fit = delta.identify(meas, prior=tol)
    maps = firmware.bed_error_maps(fit, reference=real, n=15)
    pts = maps["points"]
    assert np.all(np.hypot(pts[:, 0], pts[:, 1]) <= 80 + 1e-9) and len(pts) == maps["mask"].sum()
    # the maps are real.FK(model.IK(p)) - p for the three controllers (independent recomputation)
    np.testing.assert_allclose(maps["before"], real.forward_kinematics(delta.inverse_kinematics(pts)) - pts, atol=1e-9)
    fw = fit.firmware()
    np.testing.assert_allclose(
        maps["firmware"], real.forward_kinematics(fw.machine.inverse_kinematics(pts)) - pts, atol=1e-9
    )
    sh = {k: maps["shape"][k]["shape_rms"] for k in ("before", "firmware", "module")}
    assert sh["module"] < sh["firmware"] < sh["before"]
    own = firmware.bed_error_maps(fit, n=9)
    assert own["shape"]["module"]["absolute_rms"] < 1e-8  # the model against itself
    fig = firmware.plot_bed_error_maps(maps, tmp_path / "bed.png")
    assert (tmp_path / "bed.png").stat().st_size > 1000 and len(fig.axes) == 4
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_klipper_weighted_fit_minimises_delta_analyze_objective(delta):
    """firmware.fit(n=9, weights='klipper') is the minimum of Klipper's DELTA_ANALYZE error
    function as its documentation describes it: z_weight * sum of squared height errors + sum of
    squared distance errors, z_weight = len(distances) / (0.5 * len(heights)), over radius,
    angle_a, angle_b, the three endstops and the three arm lengths, positions from stable
    positions by trilateration (this file's copy)."""
    tol, real, meas = _leaning_printer(delta, 31)
    cur = firmware.FirmwareConfig.nominal(delta)
    A = np.array(cur.endstop_heights)
    h = meas.of_kind("height")
    d = meas.of_kind("distance")
    sh = (A - h.rho) / STEP
    sa, sb = (A - d.rho) / STEP, (A - d.rho_b) / STEP
    zw = len(d) / (0.5 * len(h))

    def objective(p):
        cfg = firmware.FirmwareConfig(p[0], (p[1], p[2], 90.0), tuple(p[6:9]), tuple(p[3:6]))
        z = np.array([position_from_stable(cfg, s)[2] for s in sh])
        dd = np.array(
            [np.linalg.norm(position_from_stable(cfg, x) - position_from_stable(cfg, y)) for x, y in zip(sa, sb)]
        )
        return zw * np.sum((z - h.value[:, 0]) ** 2) + np.sum((dd - d.value[:, 0]) ** 2)

    fw = firmware.fit(delta, meas, n=9, weights="klipper").config
    p = np.array([fw.delta_radius, fw.angles[0], fw.angles[1], *fw.position_endstops, *fw.arm_lengths])
    f0 = objective(p)
    start = np.array([cur.delta_radius, 210.0, 330.0, *cur.position_endstops, *cur.arm_lengths])
    assert f0 < 0.01 * objective(start)
    for k in range(9):
        for step in (1e-3, -1e-3):
            q = p.copy()
            q[k] += step
            assert objective(q) >= f0 * (1 - 1e-9)


def test_identify_from_a_changed_configuration(delta):
    """A printer whose configuration was changed by an earlier calibration (angles, per-tower arm
    lengths): its data are commanded through that configuration; identify(base_errors=the
    configuration) centres the prior there, and the firmware values stay absolute."""
    cfg = firmware.FirmwareConfig(134.7, (210.4, 329.7, 90.0), (269.5, 268.7, 269.2), (295.3, 296.1, 295.8))
    tol = priors.delta_printer()
    base = firmware.FirmwareModel(delta).errors(cfg.values(delta))
    real = delta.with_errors(base + np.random.default_rng(8).normal(size=60) * tol.sigma)
    believed = cfg.believed_machine(delta)
    np.testing.assert_allclose(
        believed.inverse_kinematics([[10.0, 5.0, 3.0]])[0], cfg.carriage_heights([[10, 5, 3]])[0]
    )
    meas = real.measure("height", believed.inverse_kinematics(cs.probe_points(3)), noise=0.01, seed=1)
    a, b = cs.calibration_object()
    meas = meas + real.measure(
        "distance", believed.inverse_kinematics(a), rho_b=believed.inverse_kinematics(b), noise=0.01, seed=2
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fit = delta.identify(meas, prior=tol, base_errors=base)
    np.testing.assert_array_equal(fit.base_errors, base)
    fw = fit.firmware(current=cfg)
    assert firmware.data_rms(fw.machine, meas) <= firmware.data_rms(believed, meas)
    pts = firmware.bed_points(delta, (0.0, 60.0), 7, radius=80.0)
    before = firmware.shape_error(pts, firmware.position_error_map(real, believed, pts))["shape_rms"]
    after = firmware.shape_error(pts, firmware.position_error_map(real, fw.machine, pts))["shape_rms"]
    full = firmware.shape_error(pts, firmware.position_error_map(real, fit.machine, pts))["shape_rms"]
    assert full < after < before
    # the pasted values, through the Klipper copy, reproduce the firmware machine
    steps = stable_position(fw.config, np.array([15.0, -25.0, 10.0]))
    np.testing.assert_allclose(
        fw.machine.forward_kinematics(np.array(cfg.endstop_heights) - steps * STEP), [15.0, -25.0, 10.0], atol=1e-6
    )


def test_wrong_dimensions_are_named(delta):
    """Data of a printer with 3 mm longer rods fitted with the default dimensions: the estimates
    lie far outside the prior and the first cause named is the dimensions, with the rod offset."""
    tol = priors.delta_printer()
    e = np.random.default_rng(6).normal(size=60) * tol.sigma
    for label in ("dL1", "dL2"):
        for i in (1, 2, 3):
            e[pkmsens.RAW_PARAMETERS.index(f"{label}{i}")] += 3.0
    meas = cs.klipper_measurements(delta, delta.with_errors(e), seed=4)
    cause, msg = _first_cause(delta, meas, tol)
    assert cause.startswith("wrong dimensions") and "prior sigmas" in msg
    rods = float(cause.split("rods are ")[1].split(" mm")[0])
    assert rods > 0.5  # the MAP shrinks it (rods and radius act partly as one), but it points there


def test_full_compensation_reaches_the_floor_of_any_calibration(delta):
    """shape_error_floor against a simulation of the linear-Gaussian posterior (errors drawn from the
    prior, data K e + unit noise, the posterior mean from numpy), and the calibrated machines of the
    firmware study (identify: Levenberg-Marquardt on the exact model) at that floor: the full
    compensation's shortfall against the target ratio is what the data cannot tell, not the fit."""
    m = delta
    tol = priors.delta_printer(m)
    pts = firmware.bed_points(m, (0.0, 60.0), 9, radius=80.0)
    meas = cs.klipper_measurements(m, m.with_errors(np.zeros(60)), 0, 0.01)
    floor = cs.shape_error_floor(m, meas, tol, pts)
    # the same expectation by sampling (independent of the trace formula)
    K = _calibration._jacobian_for(m, meas)[:, :60]
    sig = tol.sigma
    rng = np.random.default_rng(3)
    E = rng.normal(size=(4000, 60)) * sig
    Y = E @ K.T + rng.normal(size=(4000, len(K)))
    post = np.linalg.solve(K.T @ K + np.diag(1 / sig**2), K.T @ Y.T).T
    G = m.raw_jacobian(pts)[:, :3, :]
    D = np.einsum("nij,sj->sni", G, E - post)  # (samples, points, 3)
    shape2 = []
    for d in D[:400]:
        shape2.append(firmware.shape_error(pts, d)["shape_rms"] ** 2)
    assert math.sqrt(np.mean(shape2)) == pytest.approx(floor, rel=0.05)
    s = cs.firmware_study(printers=8, seed=1)
    assert s["floor"] == pytest.approx(floor, rel=1e-9)
    full = math.sqrt(np.mean(s["shape"]["full"] ** 2))
    assert 0.7 * floor < full < 1.4 * floor
    assert s["floor_ratio"] == pytest.approx(floor / np.mean(s["shape"]["klipper9"]))
