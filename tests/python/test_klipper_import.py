"""pkmsens.klipper.load: a Klipper printer.cfg (includes, comments, SAVE_CONFIG) into pkmsens.

The conventions are checked against a delta printer simulated here with Klipper's documented
kinematics (klippy/kinematics/delta.py's behaviour, written for this test): a tower at `angle`
stands at delta_radius (cos, sin); the carriage height over a nozzle point is z + sqrt(arm^2 -
dxy^2); a stable position counts steps down from the endstop, whose carriage height is
position_endstop + sqrt(arm^2 - delta_radius^2); the nozzle position of carriage heights is the
lower intersection of the three arm spheres (solved here by Newton's method). Klipper's own
repository is not needed."""

from __future__ import annotations

import math
import os
import random
import re
import warnings

import numpy as np
import pytest

import pkmsens
from pkmsens import klipper

R = 134.2
ANGLES = (210.3, 329.8, 90.1)
ARMS = (268.5, 269.2, 269.0)
ENDSTOPS = (295.1, 294.8, 295.3)
STEPS = (40 / (200 * 16), 40 / (400 * 8 * 2.0), 0.01)  # rotation_distance; with gear_ratio 2:1; legacy step_distance
Z_OFFSET = 1.25


# ---- the test's own Klipper kinematics ----------------------------------------------------------
def towers():
    return [(R * math.cos(math.radians(a)), R * math.sin(math.radians(a))) for a in ANGLES]


def carriage(p):
    return [p[2] + math.sqrt(arm**2 - (t[0] - p[0]) ** 2 - (t[1] - p[1]) ** 2) for t, arm in zip(towers(), ARMS)]


def endstop_heights():
    return [e + math.sqrt(a**2 - R**2) for e, a in zip(ENDSTOPS, ARMS)]


def stable(p):
    return [(h0 - h) / sd for h0, h, sd in zip(endstop_heights(), carriage(p), STEPS)]


def nozzle(heights):
    """Newton on |p - (tower_i, h_i)|^2 = arm_i^2 from below the carriages."""
    p = np.array([0.0, 0.0, min(heights) - min(ARMS)])
    C = np.array([[t[0], t[1], h] for t, h in zip(towers(), heights)])
    for _ in range(50):
        F = ((p - C) ** 2).sum(axis=1) - np.array(ARMS) ** 2
        J = 2 * (p - C)
        step = np.linalg.solve(J, F)
        p = p - step
        if np.abs(step).max() < 1e-13:
            break
    return p


# ---- config text ------------------------------------------------------------------------------------
def base_config(points, distances=(), extra="", saved_extra=""):
    """A printer.cfg with SAVE_CONFIG heights at the nozzle points (probe at z = Z_OFFSET)."""
    lines = [
        "# a Kossel",
        "[printer]",
        "kinematics: delta",
        "max_velocity: 300",
        "; a full-line comment",
        "print_radius: 100",
        "",
        "[stepper_a]",
        "step_pin: PA1",
        "rotation_distance: 40   ; inline comment",
        "microsteps: 16",
        f"arm_length: {ARMS[0]}",
        f"angle: {ANGLES[0]}",
        "",
        "[stepper_b]",
        "rotation_distance = 40",
        "microsteps = 8",
        "full_steps_per_rotation = 400",
        "gear_ratio = 2:1",
        f"arm_length = {ARMS[1]}",
        f"angle = {ANGLES[1]}",
        "[stepper_c]",
        "step_distance: 0.01",
        f"arm_length: {ARMS[2]}",
        f"angle: {ANGLES[2]}",
        "",
        "[probe]",
        "pin: ^PB1",
        "x_offset: 5.0",
        "y_offset: -3.0",
        f"z_offset: {Z_OFFSET}",
        "",
        "[delta_calibrate]",
        "radius: 80",
        extra,
        "",
        "#*# <---------------------- SAVE_CONFIG ---------------------->",
        "#*# DO NOT EDIT THIS BLOCK OR BELOW. The contents are auto-generated.",
        "#*#",
        "#*# [printer]",
        f"#*# delta_radius = {R}",
        "#*#",
    ]
    for i, t in enumerate(("stepper_a", "stepper_b", "stepper_c")):
        lines += [f"#*# [{t}]", f"#*# position_endstop = {ENDSTOPS[i]}", "#*#"]
    lines += ["#*# [delta_calibrate]"]
    for i, p in enumerate(points):
        lines += [f"#*# height{i} = {Z_OFFSET}", "#*# height%d_pos = %.3f,%.3f,%.3f" % (i, *stable(p))]
    for i, (d, a, b) in enumerate(distances):
        lines += [f"#*# distance{i} = {d}"]
        lines += ["#*# distance%d_pos1 = %.3f,%.3f,%.3f" % (i, *stable(a))]
        lines += ["#*# distance%d_pos2 = %.3f,%.3f,%.3f" % (i, *stable(b))]
    lines += saved_extra.splitlines()
    return "\n".join(lines) + "\n"


def probe_points(n=7, radius=80.0):
    pts = [(0.0, 0.0, Z_OFFSET)]
    for i in range(n - 1):
        a = math.radians(90 + 60 * i)
        pts.append((radius * math.cos(a), radius * math.sin(a), Z_OFFSET))
    return pts


def write(tmp_path, text, name="printer.cfg"):
    path = tmp_path / name
    path.write_text(text)
    return path


def load(path, **kw):
    kw.setdefault("effector_radius", 30.0)
    kw.setdefault("rod_spacing", 50.0)
    return klipper.load(path, **kw)


# ---- the conventions -------------------------------------------------------------------------------------
def test_firmware_values_and_step_distances(tmp_path):
    pr = load(write(tmp_path, base_config(probe_points())))
    fw = pr.firmware
    assert fw.delta_radius == R and fw.angles == ANGLES and fw.arm_lengths == ARMS and fw.position_endstops == ENDSTOPS
    assert fw.step_distances == pytest.approx(STEPS, rel=1e-15)
    assert fw.print_radius == 100 and fw.minimum_z_position == 0
    assert pr.probe == {"section": "probe", "x_offset": 5.0, "y_offset": -3.0, "z_offset": Z_OFFSET}
    assert pr.calibrate_radius == 80
    m = pr.machine
    assert isinstance(m, pkmsens.LinearDelta)
    assert m.R_a - m.r_e == pytest.approx(R) and m.r_e == 30 and m.d == 50 and m.L == pytest.approx(np.mean(ARMS))


def test_stable_positions_round_trip_through_klipper_kinematics(tmp_path):
    """Klipper's position of each stable position (the test's trilateration of the raw config
    values) is the firmware machine's forward kinematics of the loaded rho, and the heights are the
    nozzle's height above the bed (z = 0) there."""
    pts = probe_points() + [(30.0, -40.0, 20.0), (-60.0, 10.0, 75.0)]
    pr = load(write(tmp_path, base_config(pts)))
    meas = pr.calibrate_measurements
    assert meas.counts() == {"height": len(pts)}
    steps = np.array([h[1] for h in pr.heights])
    heights = np.array([[h0 - s * sd for h0, s, sd in zip(endstop_heights(), st, STEPS)] for st in steps])
    np.testing.assert_allclose(meas.rho, heights, atol=1e-9)
    klipper_xyz = np.array([nozzle(h) for h in heights])
    np.testing.assert_allclose(klipper_xyz, pts, atol=2e-5)  # the %.3f steps of SAVE_CONFIG
    np.testing.assert_allclose(pr.firmware_machine.forward_kinematics(meas.rho), klipper_xyz, atol=1e-9)
    predicted = pr.firmware_machine.measure("height", meas.rho).value[:, 0]
    np.testing.assert_allclose(predicted, klipper_xyz[:, 2], atol=1e-9)
    np.testing.assert_allclose(meas.value[:, 0], Z_OFFSET)


def test_firmware_machine_is_klipper_kinematics_everywhere(tmp_path):
    pr = load(write(tmp_path, base_config(probe_points())))
    rng = np.random.default_rng(3)
    r = 100 * np.sqrt(rng.random(40))
    th = 2 * np.pi * rng.random(40)
    P = np.column_stack([r * np.cos(th), r * np.sin(th), 200 * rng.random(40)])
    rho = np.array([carriage(p) for p in P])
    np.testing.assert_allclose(pr.firmware_machine.forward_kinematics(rho), P, atol=1e-9)
    np.testing.assert_allclose(pr.firmware.inverse(P), rho, atol=1e-10)
    np.testing.assert_allclose(pr.firmware.forward(rho), P, atol=1e-9)
    np.testing.assert_allclose(pr.firmware.stable_positions(rho), [stable(p) for p in P], rtol=1e-12, atol=1e-7)


def test_tower_order_and_angle_sense(tmp_path):
    """More steps down on tower a (stepper_a, 210 degrees) lowers carriage 1 (pkmsens' leg 1),
    whose rods then push the nozzle away from tower a: along -(cos 210, sin 210) (x > 0, y > 0);
    the same for towers b (330) and c (90)."""
    pr = load(write(tmp_path, base_config(probe_points())))
    centre = np.array(stable((0.0, 0.0, 50.0)))
    for i, a in enumerate(ANGLES):
        st = centre.copy()
        st[i] += 400  # 400 steps further down on tower i
        rho = pr.carriage_heights(st)
        assert rho[i] < pr.carriage_heights(centre)[i]
        p = pr.firmware_machine.forward_kinematics(rho)
        direction = p[:2] / np.linalg.norm(p[:2])
        assert direction @ [math.cos(math.radians(a)), math.sin(math.radians(a))] < -0.999


def test_distances(tmp_path):
    a, b = (10.0, 20.0, 0.0), (60.0, -15.0, 0.0)
    d = math.dist(a, b) + 0.02
    pr = load(write(tmp_path, base_config(probe_points(), distances=[(d, a, b)])))
    meas = pr.calibrate_measurements.of_kind("distance")
    assert len(meas) == 1 and meas.value[0, 0] == d
    fm = pr.firmware_machine
    got = np.linalg.norm(fm.forward_kinematics(meas.rho[0]) - fm.forward_kinematics(meas.rho_b[0]))
    assert got == pytest.approx(math.dist(a, b), abs=2e-5)
    assert pr.measurements.counts() == {"height": 7, "distance": 1}
    assert pr.measurements.sigma[-1] == 0.05 and pr.measurements.sigma[0] == 0.01


def test_manual_heights(tmp_path):
    p = (20.0, 30.0, 0.4)
    saved = "#*# manual_height0 = 0.4\n#*# manual_height0_pos = %.3f,%.3f,%.3f\n" % tuple(stable(p))
    pr = load(write(tmp_path, base_config(probe_points(), saved_extra=saved)), sigma_height=0.03)
    assert len(pr.manual_heights) == 1 and pr.manual_heights[0][0] == 0.4
    meas = pr.calibrate_measurements
    assert meas.counts() == {"height": 8} and np.all(meas.sigma == 0.03)
    np.testing.assert_allclose(pr.firmware_machine.forward_kinematics(meas.rho[-1]), p, atol=2e-5)


def mesh_text(name, xs, ys, Z, version=1):
    rows = "\n".join("#*# \t" + ", ".join("%.6f" % z for z in row) for row in Z)
    return (
        f"#*#\n#*# [bed_mesh {name}]\n#*# version = {version}\n#*# points =\n{rows}\n"
        f"#*# x_count = {len(xs)}\n#*# y_count = {len(ys)}\n#*# mesh_x_pps = 2\n#*# mesh_y_pps = 2\n"
        f"#*# algo = lagrange\n#*# tension = 0.2\n#*# min_x = {xs[0]}\n#*# max_x = {xs[-1]}\n"
        f"#*# min_y = {ys[0]}\n#*# max_y = {ys[-1]}\n"
    )


def bed(x, y):
    return 0.05 + 0.001 * x - 0.0005 * y + 1e-5 * x * y


def test_bed_mesh_points_are_heights(tmp_path):
    """A mesh value z at probe position (x, y): the nozzle was at (x - x_offset, y - y_offset,
    z + z_offset) of the firmware's kinematics, z_offset above the bed."""
    xs, ys = np.linspace(-60, 60, 5), np.linspace(-40, 50, 4)
    Z = np.array([[bed(x, y) for x in xs] for y in ys])  # Klipper's rows: one per y
    pr = load(write(tmp_path, base_config(probe_points(), saved_extra=mesh_text("default", xs, ys, Z))))
    mm = pr.mesh_measurements
    assert len(mm) == 20 and pr.mesh["x_count"] == 5 and pr.mesh["points"].shape == (4, 5)
    p = pr.firmware_machine.forward_kinematics(mm.rho)
    X, Y = np.meshgrid(xs, ys)
    np.testing.assert_allclose(p[:, 0], X.ravel() - 5.0, atol=1e-9)
    np.testing.assert_allclose(p[:, 1], Y.ravel() + 3.0, atol=1e-9)
    residual = pr.firmware_machine.measure("height", mm.rho).value[:, 0] - mm.value[:, 0]
    np.testing.assert_allclose(residual, Z.ravel(), atol=1e-9)
    assert pr.measurements.counts() == {"height": 27}
    assert (
        load(write(tmp_path, base_config(probe_points(), saved_extra=mesh_text("default", xs, ys, Z))), mesh=None).mesh
        is None
    )


def test_round_bed_mesh_skips_the_padding(tmp_path):
    xs = ys = np.linspace(-50, 50, 5)
    Z = np.array([[bed(x, y) for x in xs] for y in ys])
    text = base_config(probe_points(), extra="[bed_mesh]\nmesh_radius: 50\nround_probe_count: 5\n")
    pr = load(write(tmp_path, text + mesh_text("default", xs, ys, Z)))
    assert len(pr.mesh_measurements) == 13  # 1 + 3 + 5 + 3 + 1 probed points


def test_relative_mesh_is_left_out(tmp_path):
    xs = ys = np.linspace(-50, 50, 3)
    Z = np.zeros((3, 3))
    text = base_config(probe_points(), extra="[bed_mesh]\nzero_reference_position: 0, 0\n") + mesh_text(
        "default", xs, ys, Z
    )
    with pytest.warns(UserWarning, match="zero_reference_position"):
        pr = load(write(tmp_path, text))
    assert pr.mesh_measurements is None and pr.mesh is not None and "relative" in pr.notes[0]
    assert pr.measurements.counts() == {"height": 7}


def test_other_mesh_profile_and_missing_profile(tmp_path):
    xs = ys = np.linspace(-50, 50, 3)
    text = base_config(probe_points()) + mesh_text("cold", xs, ys, np.zeros((3, 3)))
    pr = load(write(tmp_path, text))
    assert pr.mesh is None and "cold" in pr.notes[0]
    assert len(load(write(tmp_path, text), mesh="cold").mesh_measurements) == 9


# ---- the reader: includes, comments, continuation, SAVE_CONFIG ---------------------------------------------
def test_includes_glob_relative_and_in_order(tmp_path):
    text = base_config(probe_points()).replace("[probe]", "[include parts/*.cfg]\n[probe]")
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "a.cfg").write_text("[stepper_c]\narm_length: 270.0\n[include ../more/c.cfg]\n")
    (tmp_path / "parts" / "b.cfg").write_text("[stepper_c]\narm_length: 270.5  # b wins over a (sorted)\n")
    (tmp_path / "more").mkdir()
    (tmp_path / "more" / "c.cfg").write_text("[printer]\nminimum_z_position: -2\n")
    pr = load(write(tmp_path, text))
    assert pr.firmware.arm_lengths[2] == 270.5 and pr.firmware.minimum_z_position == -2
    assert [os.path.basename(f) for f in pr.files] == ["printer.cfg", "a.cfg", "c.cfg", "b.cfg"]


def test_multiline_values_and_comments(tmp_path):
    cfg = klipper.parse_config(
        write(
            tmp_path,
            "[printer]\nkinematics: delta\nlong: first\n  second # gone\n\n  third ; gone\n;c\n"
            "  fourth\nnext = 1;kept\n",
        )
    )
    assert cfg.get("printer", "long") == "first\nsecond\nthird\nfourth"
    assert cfg.get("printer", "next") == "1;kept"
    assert cfg.where("printer", "next").endswith("printer.cfg:9: [printer] next")
    (tmp_path / "bom.cfg").write_bytes(b"\xef\xbb\xbf[printer]\r\nkinematics: delta\r\n")  # a BOM, CRLF lines
    assert klipper.parse_config(tmp_path / "bom.cfg").get("printer", "kinematics") == "delta"


def test_save_config_adds_values_and_the_regular_config_wins(tmp_path):
    text = base_config(probe_points()).replace("[stepper_a]\n", "[stepper_a]\nposition_endstop: 290.0\n", 1)
    with pytest.warns(UserWarning, match=r"SAVE_CONFIG \[stepper_a\] position_endstop is ignored"):
        pr = load(write(tmp_path, text))
    assert pr.firmware.position_endstops == (290.0, ENDSTOPS[1], ENDSTOPS[2])
    assert pr.firmware.delta_radius == R  # only in SAVE_CONFIG


def test_default_dimensions_warn(tmp_path):
    path = write(tmp_path, base_config(probe_points()))
    with pytest.warns(UserWarning) as rec:
        pr = klipper.load(path)
    text = " ".join(str(w.message) for w in rec)
    assert (
        "effector_radius not given" in text and "30 mm" in text and "rod_spacing not given" in text and "50 mm" in text
    )
    assert pr.effector_radius == 30 and pr.rod_spacing == 50
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pr = klipper.load(path, effector_radius=25.0, rod_spacing=40.0)
    assert pr.machine.r_e == 25 and pr.machine.R_a == pytest.approx(R + 25) and pr.machine.d == 40


def test_defaults_of_towers_b_and_c(tmp_path):
    text = (
        "[printer]\nkinematics: delta\ndelta_radius: 134.4\n"
        "[stepper_a]\nrotation_distance: 40\nmicrosteps: 16\narm_length: 269\nposition_endstop: 300\n"
        "[stepper_b]\nrotation_distance: 40\nmicrosteps: 16\n[stepper_c]\nrotation_distance: 40\nmicrosteps: 16\n"
    )
    pr = load(write(tmp_path, text))
    assert pr.firmware.angles == (210, 330, 90) and pr.firmware.arm_lengths == (269, 269, 269)
    assert pr.firmware.position_endstops == (300, 300, 300) and pr.firmware.print_radius == 134.4
    assert pr.measurements is None and pr.probe is None
    np.testing.assert_allclose(pr.firmware_errors, 0, atol=1e-12)


def test_stray_indices_warn(tmp_path):
    text = base_config(probe_points(3), saved_extra="#*# height5 = 1.0\n#*# height5_pos = 1,2,3\n")
    with pytest.warns(UserWarning, match="height5"):
        pr = load(write(tmp_path, text))
    assert len(pr.heights) == 3


# ---- errors ------------------------------------------------------------------------------------------------
def replace(old, new):
    return lambda t: t.replace(old, new, 1)


BAD = [
    (replace("kinematics: delta", "kinematics: corexy"), r"\[printer\] kinematics: .*kinematics: delta.*'corexy'"),
    (replace(f"#*# delta_radius = {R}", "#*# foo = 1"), r"\[printer\]: option 'delta_radius' is required"),
    (
        replace(f"#*# delta_radius = {R}", "#*# delta_radius = abc"),
        r"\[printer\] delta_radius: must be a finite number",
    ),
    (replace(f"#*# delta_radius = {R}", "#*# delta_radius = nan"), r"delta_radius: must be a finite number.*'nan'"),
    (replace("microsteps: 16", "microsteps: 16.5"), r"\[stepper_a\] microsteps: must be an integer, got '16.5'"),
    (replace("rotation_distance: 40   ; inline comment\n", ""), r"\[stepper_a\] microsteps|rotation_distance"),
    (replace("full_steps_per_rotation = 400", "full_steps_per_rotation = 402"), r"multiple of 4"),
    (replace("gear_ratio = 2:1", "gear_ratio = 2-1"), r"\[stepper_b\] gear_ratio: must be 'a:b' pairs"),
    (replace("step_distance: 0.01", "step_distance: -0.01"), r"\[stepper_c\] step_distance: must be above 0"),
    (
        replace("step_distance: 0.01", "stepdistance: 0.01"),
        r"\[stepper_c\]: rotation_distance .* or the legacy step_distance",
    ),
    (replace(f"angle: {ANGLES[0]}", "angle: 30"), r"\[stepper_a\] angle: 30 degrees; .*210, 330, 90"),
    (replace(f"arm_length: {ARMS[0]}", "arm_length: 100"), r"\[stepper_a\] arm_length: must be above 134.2"),
    (replace("[stepper_c]", "[stepper_x]"), r"\[stepper_c\]: rotation_distance"),
    (replace("height0_pos = ", "height0_pos = 1,"), r"\[delta_calibrate\] height0_pos: must be 3 numbers"),
    (replace("height0_pos = ", "height0_xpos = "), r"\[delta_calibrate\] height0: has no height0_pos"),
    (replace("height1_pos = ", "height1_pos = x"), r"height1_pos: must be finite numbers"),
    (replace("height1_pos = ", "height1_pos = 90000"), r"height1_pos: the stable position .* out of reach"),
    (replace(f"z_offset: {Z_OFFSET}", "zoffset: 1"), r"\[probe\]: option 'z_offset' is required"),
    (replace("[probe]", "[printer\n[probe]"), r"printer.cfg:\d+: a section header must be '\[name\]'"),
    (lambda t: "stray: 1\n" + t, r"printer.cfg:1: option 'stray' outside a section"),
    (replace("max_velocity: 300", "max_velocity 300"), r"printer.cfg:4: expected 'option: value'"),
    (replace("[probe]", "[include missing.cfg]\n[probe]"), r"include file .*missing.cfg' does not exist"),
    (replace("#*# [delta_calibrate]", "# [delta_calibrate]"), r"SAVE_CONFIG header"),
    (replace("[probe]", "[bltouch]\nz_offset: 1\n[probe]"), r"two probes"),
    (replace("radius: 80", "radius: -80"), r"\[delta_calibrate\] radius: must be above 0"),
]


@pytest.mark.parametrize("mutate, message", BAD, ids=[m for _, m in BAD])
def test_bad_configs_raise_clear_errors(tmp_path, mutate, message):
    text = mutate(base_config(probe_points()))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ValueError, match=message) as exc:
            load(write(tmp_path, text))
    assert "printer.cfg" in str(exc.value)


def test_bad_mesh_profiles(tmp_path):
    xs = ys = np.linspace(-50, 50, 3)
    good = mesh_text("default", xs, ys, np.zeros((3, 3)))
    for text, message in [
        (good.replace("#*# \t0.000000, 0.000000, 0.000000\n", "", 1), r"\[bed_mesh default\] points: 2 rows"),
        (good.replace("0.000000, 0.000000, 0.000000", "0.0, zz, 0.0", 1), r"points: each row must be x_count = 3"),
        (good.replace("version = 1", "version = 0"), r"version: bed mesh profile version 0"),
        (good.replace("max_x = 50.0", "max_x = -50.0"), r"max_x > min_x"),
    ]:
        with pytest.raises(ValueError, match=message):
            load(write(tmp_path, base_config(probe_points()) + text))


def test_include_cycles_depth_and_special_files(tmp_path):
    write(tmp_path, "[include b.cfg]\n", "a.cfg")
    write(tmp_path, "[include a.cfg]\n", "b.cfg")
    with pytest.raises(ValueError, match="include cycle"):
        klipper.parse_config(tmp_path / "a.cfg")
    for i in range(40):
        write(tmp_path, f"[include d{i + 1}.cfg]\n", f"d{i}.cfg")
    write(tmp_path, "[printer]\n", "d40.cfg")
    with pytest.raises(ValueError, match="nested deeper than"):
        klipper.parse_config(tmp_path / "d0.cfg")
    # The same file included twice (not a cycle) is fine, as in Klipper.
    write(tmp_path, "[include x.cfg]\n[include x.cfg]\n", "twice.cfg")
    write(tmp_path, "[printer]\nk: 1\n", "x.cfg")
    assert klipper.parse_config(tmp_path / "twice.cfg").get("printer", "k") == "1"
    fifo = tmp_path / "fifo.cfg"
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match="not a regular file"):  # refused at once, not waited on
        klipper.parse_config(fifo)
    with pytest.raises(ValueError, match="not a regular file"):
        klipper.parse_config(tmp_path)
    (tmp_path / "bin.cfg").write_bytes(b"[printer]\n\xff\xfe\n")
    with pytest.raises(ValueError, match="not UTF-8"):
        klipper.parse_config(tmp_path / "bin.cfg")
    with pytest.raises(ValueError, match="cannot open"):
        klipper.parse_config(tmp_path / "nope.cfg")
    with pytest.raises(TypeError):
        klipper.load(3)


def test_bad_arguments(tmp_path):
    path = write(tmp_path, base_config(probe_points()))
    for kw, msg in [
        ({"effector_radius": -1.0}, "effector_radius must be a number > 0"),
        ({"rod_spacing": float("nan")}, "rod_spacing must be a number > 0"),
        ({"sigma_height": 0}, "sigma_height must be a number > 0"),
        ({"sigma_distance": "1"}, "sigma_distance must be a number > 0"),
    ]:
        with pytest.raises(ValueError, match=msg):
            load(path, **kw)
    with pytest.raises(TypeError, match="mesh must be"):
        load(path, mesh=1)


def test_fuzz_mutated_configs(tmp_path):
    """Random edits of a valid config: load returns a valid printer or raises ValueError, never
    another exception (a fast, small count)."""
    xs = ys = np.linspace(-50, 50, 3)
    base = base_config(probe_points(), distances=[(50.0, (0, 0, 0), (50, 0, 0))]) + mesh_text(
        "default", xs, ys, np.zeros((3, 3))
    )
    lines = base.split("\n")
    junk = ["[", "]", ":", "=", "#", ";", "#*# ", "\t", "  ", "nan", "-", "1e999", ",", "[include *]", "\x00", "é"]
    rng = random.Random(7)
    outcomes = {"ok": 0, "ValueError": 0}
    for k in range(120):
        ls = list(lines)
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(ls))
            op = rng.randrange(5)
            if op == 0:
                del ls[i]
            elif op == 1:
                ls.insert(i, ls[rng.randrange(len(ls))])
            elif op == 2 and ls[i]:
                j = rng.randrange(len(ls[i]))
                ls[i] = ls[i][:j] + rng.choice(junk) + ls[i][j + 1 :]
            elif op == 3:
                ls[i] = re.sub(r"\d+\.?\d*", lambda m: rng.choice(["0", "-5", "1e6", "x", "300"]), ls[i], count=1)
            else:
                ls[i] = " " + ls[i]
        path = tmp_path / f"f{k}.cfg"
        path.write_text("\n".join(ls), encoding="utf-8")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                pr = load(path)
            except ValueError as exc:
                assert str(exc), "an empty error message"
                outcomes["ValueError"] += 1
                continue
        outcomes["ok"] += 1
        fw = pr.firmware
        assert all(map(math.isfinite, (fw.delta_radius, *fw.angles, *fw.arm_lengths, *fw.position_endstops)))
        if pr.measurements is not None:
            assert np.all(np.isfinite(pr.measurements.rho))
    assert outcomes["ok"] > 10 and outcomes["ValueError"] > 10, outcomes
