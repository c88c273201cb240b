"""pkmsens.klipper.write_module: the Klipper extras module that runs the full compensation.

The module is loaded from the written file (importlib) and driven through stand-ins of Klipper's
printer / config / gcode / gcode_move / toolhead objects (tests/python/klipper_standin.py). What
the real nozzle does is computed here: the module's command q goes through Klipper's kinematics
(the carriage heights z + sqrt(arm^2 - dxy^2) of the config's values, written in this test) and
then through the real machine (a LinearDelta with leaning towers and other errors)."""

from __future__ import annotations

import importlib.util
import json
import math
import os
import subprocess
import sys
import time
import warnings

import klipper_standin as kl
import numpy as np
import pytest

import pkmsens
from pkmsens import calibration_study, klipper

CONFIG = """[printer]
kinematics: delta
delta_radius: 134.4
print_radius: 100
[stepper_a]
rotation_distance: 40
microsteps: 16
arm_length: 269.0
position_endstop: 295.0
angle: 210.1
[stepper_b]
rotation_distance: 40
microsteps: 16
arm_length: 269.3
position_endstop: 295.4
angle: 329.8
[stepper_c]
rotation_distance: 40
microsteps: 16
arm_length: 268.8
position_endstop: 294.7
"""
TOL = 0.005  # mm: the bound on the compensated position and on straightness


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    folder = tmp_path_factory.mktemp("klipper")
    cfg = folder / "printer.cfg"
    cfg.write_text(CONFIG)
    t0, c0 = time.perf_counter(), time.process_time()
    printer = klipper.load(cfg, effector_radius=30.0, rod_spacing=50.0)
    m = printer.machine
    sigma = calibration_study.printer_tolerances(m, lean_deg=0.4).sigma
    real = m.with_errors(printer.firmware_errors + np.random.default_rng(11).normal(size=60) * sigma)
    out = folder / "out"
    res = klipper.write_module(real, printer, out)
    elapsed = (time.perf_counter() - t0, time.process_time() - c0)
    spec = importlib.util.spec_from_file_location("pkmsens_correction_under_test", res.module_path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    grid = mod.read_grid(res.data_path)
    return {"printer": printer, "real": real, "res": res, "mod": mod, "grid": grid, "elapsed": elapsed, "dir": folder}


def carriage_heights(fw, q):
    """Klipper's carriage heights for the toolhead position q (its delta kinematics)."""
    out = []
    for angle, arm in zip(fw.angles, fw.arm_lengths):
        tx, ty = fw.delta_radius * math.cos(math.radians(angle)), fw.delta_radius * math.sin(math.radians(angle))
        out.append(q[2] + math.sqrt(arm**2 - (tx - q[0]) ** 2 - (ty - q[1]) ** 2))
    return out


def where_the_nozzle_goes(s, q):
    """Real nozzle position (mm) when the toolhead is commanded to q."""
    return s["real"].forward_kinematics(carriage_heights(s["printer"].firmware, q))


def volume_points(s, n, seed):
    rng = np.random.default_rng(seed)
    res = s["res"]
    r = res.radius * np.sqrt(rng.random(n))
    th = 2 * np.pi * rng.random(n)
    z = res.z_range[0] + (res.z_range[1] - res.z_range[0]) * rng.random(n)
    return np.column_stack([r * np.cos(th), r * np.sin(th), z])


def test_compensated_positions_within_5um(setup):
    """At random points of the print volume the module's command puts the real nozzle within
    5 um of the requested point (max stated in the report); without it the error is ~1 mm."""
    s = setup
    P = volume_points(s, 300, seed=5)
    achieved = np.array([where_the_nozzle_goes(s, s["grid"].forward(list(p))) for p in P])
    err = np.linalg.norm(achieved - P, axis=1)
    uncorrected = np.linalg.norm(np.array([where_the_nozzle_goes(s, p) for p in P]) - P, axis=1)
    print(f"compensated max {err.max() * 1e3:.3f} um (uncorrected max {uncorrected.max():.3f} mm)")
    assert err.max() <= TOL
    assert uncorrected.max() > 0.3  # the errors are there to be corrected
    # The same against the exact command (the calibrated inverse kinematics).
    exact = s["printer"].firmware_machine.forward_kinematics(s["real"].inverse_kinematics(P))
    cmd = np.array([s["grid"].forward(list(p)) for p in P])
    assert np.abs(cmd - exact).max() <= s["res"].max_interpolation_error * 3 + 1e-6
    assert s["res"].max_interpolation_error <= TOL / 2


def test_get_position_inverts_move(setup):
    g = setup["grid"]
    for p in volume_points(setup, 50, seed=6):
        q = g.forward([*p, 12.5])
        assert q[3] == 12.5
        np.testing.assert_allclose(g.inverse(q)[:3], p, atol=1e-9)


def connected(s, options=None, toolhead=None):
    if toolhead is None:
        fw = s["printer"].firmware
        cal = kl.Calibration(fw.delta_radius, fw.angles, fw.arm_lengths, fw.position_endstops)
        toolhead = kl.Toolhead((0.0, 0.0, 200.0, 0.0), kl.Kinematics(cal))
    cfg_file = s["dir"] / "printer.cfg"
    printer = kl.Printer(config_file=str(cfg_file), toolhead=toolhead)
    opts = {"grid_file": os.path.relpath(s["res"].data_path, s["dir"])}
    opts.update(options or {})
    obj = s["mod"].load_config(kl.StandinConfig(printer, "pkmsens_correction", opts))
    printer.add_object("pkmsens_correction", obj)
    printer.send_event("klippy:connect")
    return printer, obj


def test_module_against_klipper_standins(setup):
    s = setup
    fw = s["printer"].firmware
    cal = kl.Calibration(fw.delta_radius, fw.angles, fw.arm_lengths, fw.position_endstops)
    toolhead = kl.Toolhead((0.0, 0.0, 200.0, 0.0), kl.Kinematics(cal))
    printer, obj = connected(s, toolhead=toolhead)
    gm = printer.lookup_object("gcode_move")
    assert gm.move_transform is obj and obj.next_transform is toolhead  # chained like skew_correction
    gcode = printer.lookup_object("gcode")
    assert "PKMSENS_CORRECTION" in gcode.commands and gcode.help["PKMSENS_CORRECTION"]
    assert gcode.run("PKMSENS_CORRECTION").startswith("pkmsens correction: enabled")
    # A move: the toolhead gets the corrected point, get_position gives back the requested one.
    gm.G1([10.0, -20.0, 5.0, 1.0], 50.0)
    q, speed = toolhead.moves[-1]
    assert speed == 50.0 and q[3] == 1.0
    np.testing.assert_allclose(q[:3], s["grid"].forward([10.0, -20.0, 5.0]), atol=1e-12)
    np.testing.assert_allclose(obj.get_position(), [10.0, -20.0, 5.0, 1.0], atol=1e-9)
    # Switched off: moves pass through unchanged, the last position is re-read.
    gm.last_position = None
    assert gcode.run("PKMSENS_CORRECTION", ENABLE=0).startswith("pkmsens correction: disabled")
    assert gm.last_position == toolhead.get_position()
    gm.G1([1.0, 2.0, 3.0, 4.0])
    assert toolhead.moves[-1][0] == [1.0, 2.0, 3.0, 4.0] and obj.get_position() == [1.0, 2.0, 3.0, 4.0]
    assert obj.get_status(0.0)["enabled"] is False
    gcode.run("PKMSENS_CORRECTION", ENABLE=1)
    assert obj.enabled and obj.get_status(0.0)["enabled"] is True
    with pytest.raises(kl.CommandError):
        gcode.run("PKMSENS_CORRECTION", ENABLE=2)
    text = gcode.run("PKMSENS_CORRECTION", X=10, Y=-20, Z=5)
    c = np.array(s["grid"].forward([10.0, -20.0, 5.0])) - [10.0, -20.0, 5.0]
    assert text == "pkmsens correction at (10.000, -20.000, 5.000): (%.4f, %.4f, %.4f) mm" % tuple(c)
    with pytest.raises(kl.CommandError, match="X, Y and Z together"):
        gcode.run("PKMSENS_CORRECTION", X=10)
    # Starting switched off from the config.
    _, off = connected(s, {"enable": "False"})
    assert off.enabled is False


def small_grid(f, n=6, h=2.0, origin=(-5.0, -4.0, -1.0)):
    """A grid file's data with the values f(x, y, z) at the nodes."""
    vals = []
    for i in range(n):
        for j in range(n):
            for k in range(n):
                vals.extend(f(origin[0] + i * h, origin[1] + j * h, origin[2] + k * h))
    return {"format": "pkmsens-klipper-correction", "version": 1, "origin": list(origin), "step": h}, vals


def test_interpolation_reproduces_quadratics(setup):
    """Tricubic Catmull-Rom reproduces polynomials of degree 2 in each variable exactly (a
    closed-form check of the module's pure-Python interpolation), and clamps outside the grid."""
    rng = np.random.default_rng(13)
    A = rng.normal(size=(3, 10)) * 1e-3

    def f(x, y, z):
        return tuple(A[c] @ [1, x, y, z, x * x, y * y, z * z, x * y, y * z, x * z] for c in range(3))

    head, vals = small_grid(f)
    g = setup["mod"].CorrectionGrid(dict(head, shape=[6, 6, 6], correction=vals, segment_length=5.0))
    lo, hi = np.array([-3.0, -2.0, 1.0]), np.array([3.0, 4.0, 7.0])  # the inner domain: nodes 1 .. n-2
    for p in lo + (hi - lo) * rng.random((50, 3)):
        np.testing.assert_allclose(g.correction(*p), f(*p), atol=1e-12)
    np.testing.assert_allclose(g.correction(-100.0, 50.0, 3.0), f(-3.0, 4.0, 3.0), atol=1e-12)


def test_module_refuses_other_firmware_values_and_bad_files(setup, tmp_path):
    s = setup
    fw = s["printer"].firmware
    cal = kl.Calibration(fw.delta_radius + 0.1, fw.angles, fw.arm_lengths, fw.position_endstops)
    with pytest.raises(kl.ConfigError, match=r"delta_radius is 134.500000, the grid was made for 134.400000"):
        connected(s, toolhead=kl.Toolhead(kinematics=kl.Kinematics(cal)))
    head, vals = small_grid(lambda x, y, z: (0.0, 0.0, 0.0), n=4)
    data = dict(head, shape=[4, 4, 4], correction=vals, segment_length=5.0)
    good = tmp_path / "good.json"
    good.write_text(json.dumps(data))
    connected(s, {"grid_file": str(good)})  # a valid file is accepted
    for change, msg in [
        (lambda d: d.update(format="x"), "not a pkmsens correction grid"),
        (lambda d: d.update(version=2), "grid version 2"),
        (lambda d: d["correction"].pop(), "3 \\* nx \\* ny \\* nz"),
        (lambda d: d["correction"].__setitem__(5, 1e9), "out of range"),
        (lambda d: d["correction"].__setitem__(5, "1"), "must be numbers"),
        (lambda d: d.pop("step"), "missing or malformed"),
        (lambda d: d.update(shape=[2, 4, 4]), "at least 4 nodes"),
    ]:
        d = json.loads(json.dumps(data))
        change(d)
        bad = tmp_path / "bad.json"
        bad.write_text(json.dumps(d))
        with pytest.raises(kl.ConfigError, match=msg):
            connected(s, {"grid_file": str(bad)})
    (tmp_path / "notjson.json").write_text("{")
    with pytest.raises(kl.ConfigError, match="not JSON"):
        connected(s, {"grid_file": str(tmp_path / "notjson.json")})
    with pytest.raises(kl.ConfigError, match="not a regular file"):
        connected(s, {"grid_file": str(tmp_path / "missing.json")})


def deviation_from_line(s, a, b, commands, samples=9):
    """Largest distance (mm) of the real nozzle's path from the straight segment a-b, while the
    toolhead moves in straight lines (its own frame) through the commanded points."""
    a, b = np.asarray(a[:3]), np.asarray(b[:3])
    u = (b - a) / np.linalg.norm(b - a)
    worst = 0.0
    pts = [np.asarray(c[:3]) for c in commands]
    for q0, q1 in zip(pts[:-1], pts[1:]):
        for t in np.linspace(0, 1, samples):
            p = where_the_nozzle_goes(s, q0 + t * (q1 - q0)) - a
            worst = max(worst, float(np.linalg.norm(p - (p @ u) * u)))
    return worst


@pytest.mark.parametrize(
    "a, b",
    [([-95.0, -20.0, 0.3, 0.0], [95.0, 25.0, 0.3, 8.0]), ([0.0, -95.0, 5.0, 0.0], [10.0, 95.0, 180.0, 0.0])],
    ids=["across the bed", "up through the volume"],
)
def test_long_moves_are_split_and_stay_straight(setup, a, b):
    s = setup
    printer, obj = connected(s)
    toolhead = printer.lookup_object("toolhead")
    gm = printer.lookup_object("gcode_move")
    gm.G1(a)
    start = s["grid"].forward(a)
    toolhead.moves.clear()
    gm.G1(b)
    cmds = [start] + [m[0] for m in toolhead.moves]
    n = len(toolhead.moves)
    length = math.dist(a[:3], b[:3])
    assert n == math.ceil(length / obj.max_segment) and n > 1
    np.testing.assert_allclose(cmds[-1], s["grid"].forward(b), atol=1e-12)
    e = [c[3] for c in cmds[1:]]
    np.testing.assert_allclose(e, np.linspace(a[3], b[3], n + 1)[1:], atol=1e-12)  # extrusion spread evenly
    dev = deviation_from_line(s, a, b, cmds)
    unsplit = deviation_from_line(s, a, b, [start, cmds[-1]], samples=41)
    print(f"{n} segments of {length / n:.2f} mm: {dev * 1e3:.3f} um off the line (one segment: {unsplit * 1e3:.1f} um)")
    assert dev <= TOL
    assert unsplit > 3 * TOL  # splitting is needed


def test_module_imports_with_the_standard_library_only(setup):
    """`python -I -S` with only the written folder on sys.path: the module imports, loads its grid
    and computes the same correction; every module it loaded is in the standard library."""
    res = setup["res"]
    folder = os.path.dirname(res.module_path)
    code = (
        "import sys\n"
        f"sys.path.insert(0, {folder!r})\n"
        "import pkmsens_correction as m\n"
        f"g = m.read_grid({res.data_path!r})\n"
        "print(repr(g.forward([12.0, -7.0, 30.0])))\n"
        "names = {n.split('.')[0] for n in sys.modules} - {'pkmsens_correction', '__main__'}\n"
        "print(sorted(names - set(sys.stdlib_module_names)))\n"
    )
    out = subprocess.run([sys.executable, "-I", "-S", "-c", code], capture_output=True, text=True, timeout=60, cwd="/")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    assert lines[1] == "[]", f"non-standard modules imported: {lines[1]}"
    np.testing.assert_allclose(eval(lines[0], {}), setup["grid"].forward([12.0, -7.0, 30.0]), atol=0)  # repr of a list


def test_transform_time_per_call(setup):
    """CPython, no numpy: the correction of one requested point. CPU time of this process
    (process_time: not the time spent waiting for a shared CPU), best of 20 runs of 200 calls."""
    g = setup["grid"]
    pts = [[float(x) for x in p] + [0.0] for p in volume_points(setup, 200, seed=8)]  # Klipper's floats
    best = math.inf
    for _ in range(20):
        t0 = time.process_time()
        for p in pts:
            g.forward(p)
        best = min(best, (time.process_time() - t0) / len(pts))
    t0 = time.process_time()
    for p in pts:
        g.inverse(p)
    inv = (time.process_time() - t0) / len(pts)
    print(f"forward {best * 1e6:.1f} us per call, get_position inverse {inv * 1e6:.1f} us")
    assert best <= 50e-6


def test_load_and_write_time(setup):
    wall, cpu = setup["elapsed"]
    print(f"load + write_module: {wall:.2f} s wall, {cpu:.2f} s CPU, grid {setup['res'].shape}")
    assert cpu <= 2.0


def test_new_firmware_values_in_the_old_rho(setup):
    """printer.firmware_machine_for(new values): at the same step counts, the position Klipper
    computes with the new config (its kinematics here, from the new values)."""
    pr = setup["printer"]
    old = pr.firmware
    new = klipper.KlipperDelta(
        134.9, (210.3, 329.6, 90.2), (269.4, 269.1, 268.2), (296.0, 294.1, 295.5), old.step_distances, 100.0
    )
    fm = pr.firmware_machine_for(new)
    steps = old.stable_positions(old.inverse(volume_points(setup, 20, seed=9)))
    rho_old = pr.carriage_heights(steps)
    h_new = [e + math.sqrt(a**2 - new.delta_radius**2) for e, a in zip(new.position_endstops, new.arm_lengths)]
    expected = []
    for st in steps:
        heights = [h - s_ * sd for h, s_, sd in zip(h_new, st, new.step_distances)]
        expected.append(new.forward(heights))
    np.testing.assert_allclose(fm.forward_kinematics(rho_old), expected, atol=1e-9)
    # The same values as plain dicts (flat, and by section as in printer.cfg).
    flat = {"delta_radius": 134.9, "angles": new.angles, "arm_lengths": new.arm_lengths}
    flat["position_endstops"] = new.position_endstops
    by_section = {"printer": {"delta_radius": 134.9}}
    for i, t in enumerate(("stepper_a", "stepper_b", "stepper_c")):
        by_section[t] = {"angle": new.angles[i], "arm_length": new.arm_lengths[i]}
        by_section[t]["position_endstop"] = new.position_endstops[i]
    for d in (flat, by_section):
        got = klipper.KlipperDelta.from_dict(d, old.step_distances, 100.0)
        assert got == new
    del by_section["stepper_b"]["position_endstop"]
    with pytest.raises(ValueError, match="absolute position_endstop"):
        klipper.KlipperDelta.from_dict(by_section)
    with pytest.raises(ValueError, match="missing position_endstops"):
        klipper.KlipperDelta.from_dict({k: flat[k] for k in list(flat)[:3]})
    # KlipperDelta.forward against the test's own carriage heights (inverse) at random points.
    P = volume_points(setup, 10, seed=10)
    np.testing.assert_allclose(new.forward(np.array([carriage_heights(new, p) for p in P])), P, atol=1e-9)


def test_bed_plane_and_other_firmware_forms(setup, tmp_path):
    s = setup
    real, pr = s["real"], s["printer"]
    bed = (0.2, 1e-3, -2e-3)

    class Fit:  # a FirmwareFit-like object: its machine is the firmware's
        machine = pr.firmware_machine

    res = klipper.write_module(real, Fit(), tmp_path / "b", bed=bed, radius=80.0, z_range=(0.0, 100.0))
    with open(res.data_path) as f:
        assert json.load(f)["firmware"] is None
    g = s["mod"].read_grid(res.data_path)
    for p in ([0.0, 0.0, 0.0], [50.0, -30.0, 0.0], [-20.0, 60.0, 10.0]):
        got = where_the_nozzle_goes(s, g.forward(p))
        plane = bed[0] + math.tan(bed[1]) * p[1] - math.tan(bed[2]) * p[0]
        np.testing.assert_allclose(got, [p[0], p[1], p[2] + plane], atol=TOL)

    class FitWithConfig(Fit):  # with the absolute values (pkmsens.firmware's FirmwareConfig fields)
        config = pr.firmware

    res = klipper.write_module(real, FitWithConfig(), tmp_path / "c", printer=pr, grid=20.0, tolerance=0.05)
    with open(res.data_path) as f:
        assert json.load(f)["firmware"]["position_endstops"] == list(pr.firmware.position_endstops)
    assert res.radius == pr.firmware.print_radius
    values = {"delta_radius": pr.firmware.delta_radius, "angles": pr.firmware.angles}
    values.update(arm_lengths=pr.firmware.arm_lengths, position_endstops=pr.firmware.position_endstops)
    res = klipper.write_module(real, values, tmp_path / "d", printer=pr, grid=20.0, tolerance=0.05)
    with open(res.data_path) as f:
        assert json.load(f)["firmware"]["arm_lengths"] == list(pr.firmware.arm_lengths)


def test_coarse_grid_is_refined(setup, tmp_path):
    """A first grid too coarse for the tolerance is refined until the check points agree."""
    s = setup
    res = klipper.write_module(s["real"], s["printer"], tmp_path, grid=40.0, radius=60.0, z_range=(0.0, 60.0))
    assert res.grid < 40.0 / 0.7 / 0.7 and res.max_interpolation_error <= TOL / 2
    g = s["mod"].read_grid(res.data_path)
    P = volume_points(s, 100, seed=12) * [0.6, 0.6, 60 / s["res"].z_range[1]]
    achieved = np.array([where_the_nozzle_goes(s, g.forward(list(p))) for p in P])
    assert np.linalg.norm(achieved - P, axis=1).max() <= TOL


def test_write_module_bad_arguments(setup, tmp_path):
    s = setup
    real, pr = s["real"], s["printer"]
    with pytest.raises(TypeError, match="calibrated must be a RealMachine"):
        klipper.write_module(pr, pr, tmp_path)
    with pytest.raises(TypeError, match="firmware must be"):
        klipper.write_module(real, "klipper", tmp_path)
    with pytest.raises(TypeError, match="needs printer="):
        klipper.write_module(real, pr.firmware, tmp_path)
    other = pr.machine.__class__(L=270.0).with_errors(np.zeros(60))
    with pytest.raises(ValueError, match="same nominal machine"):
        klipper.write_module(real, other, tmp_path)
    for kw, msg in [
        ({"grid": 0.1}, "grid"),
        ({"radius": 140.0}, "below the arms' reach"),
        ({"z_range": (10.0, 5.0)}, "z_max > z_min"),
        ({"z_range": "ab"}, "z_range"),
        ({"bed": (1.0, 2.0)}, "bed must be"),
        ({"tolerance": -1.0}, "tolerance"),
        ({"check_points": 3}, "check_points"),
    ]:
        with pytest.raises(ValueError, match=msg):
            klipper.write_module(real, pr, tmp_path / "x", **kw)
    target = tmp_path / "sym"
    target.mkdir()
    os.symlink(tmp_path / "elsewhere.json", target / "pkmsens_correction.json")
    with pytest.raises(ValueError, match="symbolic link"):
        klipper.write_module(real, pr, target, grid=20.0, tolerance=1.0)
    assert not (tmp_path / "elsewhere.json").exists()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert klipper.module_source().startswith("# pkmsens full compensation")


def test_pipeline_on_a_simulated_printer(setup, tmp_path):
    """printer.cfg with DELTA_CALIBRATE / DELTA_ANALYZE-like data of the simulated printer (probe
    triggering 1 mm above the bed, 5 um noise) -> load -> identify -> write_module: the fit
    explains the data to its noise (the conventions are right: with the towers' order swapped it
    does not), and the module moves the real nozzle as the calibrated model says."""
    s = setup
    real, fw = s["real"], s["printer"].firmware
    rng = np.random.default_rng(21)

    def probe(x, y):  # descend at (x, y) until the real nozzle is 1 mm above the bed
        z = 1.0
        for _ in range(8):
            z -= real.forward_kinematics(fw.inverse([x, y, z]))[2] - (1.0 + 0.005 * rng.normal())
        return fw.stable_positions(fw.inverse([x, y, z]))

    pts = [(0.0, 0.0)] + [
        (r * math.cos(a), r * math.sin(a)) for r in (35, 60, 85) for a in np.radians(np.arange(0, 360, 30) + 7)
    ]
    saved = ["#*# [delta_calibrate]"]
    for i, (x, y) in enumerate(pts):
        saved += ["#*# height%d = 1.0" % i, "#*# height%d_pos = %.3f,%.3f,%.3f" % (i, *probe(x, y))]
    for i, a in enumerate(np.radians(np.arange(0, 360, 30))):  # 12 distances on the bed
        q1, q2 = [5 * math.cos(a), 5 * math.sin(a), 0.0], [70 * math.cos(a), 70 * math.sin(a), 0.0]
        s1, s2 = fw.stable_positions(fw.inverse(q1)), fw.stable_positions(fw.inverse(q2))
        p1, p2 = (real.forward_kinematics(fw.carriage_heights(st)) for st in (s1, s2))
        saved += ["#*# distance%d = %.4f" % (i, np.linalg.norm(p1 - p2) + 0.005 * rng.normal())]
        saved += ["#*# distance%d_pos1 = %.3f,%.3f,%.3f" % (i, *s1), "#*# distance%d_pos2 = %.3f,%.3f,%.3f" % (i, *s2)]
    header = "\n#*# <---------------------- SAVE_CONFIG ---------------------->\n"
    header += "#*# DO NOT EDIT THIS BLOCK OR BELOW. The contents are auto-generated.\n#*#\n"
    cfg = tmp_path / "printer.cfg"
    cfg.write_text(CONFIG + header + "\n".join(saved) + "\n")
    pr = klipper.load(cfg, effector_radius=30.0, rod_spacing=50.0, sigma_height=0.005, sigma_distance=0.005)
    assert pr.measurements.counts() == {"height": 37, "distance": 12}
    prior = calibration_study.printer_tolerances(pr.machine, lean_deg=0.4)
    fit = pr.machine.identify(pr.measurements, prior=prior, nuisance="bed")
    assert fit.converged and fit.rms < 1.5, fit.rms
    # rho taken as steps x step_distance (counted up, from zero): the model cannot explain the
    # data (a tower swap, by contrast, heights cannot see; the bed height absorbs a common offset).
    kind, rho, rho_b, value, sigma, sigma_angle = pr.measurements._arrays()
    H = fw.endstop_heights()
    wrong = pkmsens.Measurements(kind, H - rho, H - rho_b, value, sigma, sigma_angle)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the fit may warn about it
        assert pr.machine.identify(wrong, prior=prior, nuisance="bed", max_iterations=8).rms > 5
    res = klipper.write_module(fit.machine, pr, tmp_path / "k", bed=fit.nuisance)
    g = s["mod"].read_grid(res.data_path)
    P = volume_points(s, 40, seed=22) * [0.8, 0.8, 60 / res.z_range[1]]
    got = np.array([where_the_nozzle_goes(s, g.forward(list(p))) for p in P])
    b = fit.nuisance
    plane = b["bed_z0"] + math.tan(b["bed_tilt_x"]) * P[:, 1] - math.tan(b["bed_tilt_y"]) * P[:, 0]
    Q = P + np.column_stack([0 * plane, 0 * plane, plane])
    model = real.forward_kinematics(fit.machine.inverse_kinematics(Q))  # where the calibrated model's command goes
    assert np.abs(got - model).max() <= TOL
